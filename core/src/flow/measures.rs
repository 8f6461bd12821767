//! What the flow reports on a surface: its area and mean curvature at the quadrature
//! points, and how far from the fixed control points (the boundary's size) they are.

use super::solve::write_collapsed;
use super::Flow;
use crate::eval::{evaluate, EvalError};
use crate::mesh::{ControlMesh, NONE};
use crate::quadrature::for_each_point;
use crate::scalar::{bounding_diagonal, dot, sub, Scalar};

/// How far from the fixed control points (relative to the boundary's size) a quadrature
/// point must be to count for [`Measures::max_abs_h_interior`].
pub const INTERIOR_DISTANCE: f64 = 0.05;

/// `|H|` times the boundary's size above which [`Flow::measures`] reports the surface as
/// pinched ([`MeasureError::Pinched`]); smooth minimal surfaces, corners included, stay
/// orders of magnitude below it.
pub const PINCH_CURVATURE: f64 = 1e6;

/// `|H|` times the boundary's size, at the points that count for
/// [`Measures::max_abs_h_interior`], above which [`Flow::measures`] reports the surface as
/// pinched: a neck thinner than about 1/200 of the boundary's size. Away from the fixed
/// control points (no corners there) minimal surfaces stay near zero; the nine models
/// stay below 2 at every level, a film that breaks into two disks joined by a thread
/// reaches thousands.
pub const PINCH_CURVATURE_INTERIOR: f64 = 100.0;

/// Why the surface could not be measured: a point could not be evaluated, or the
/// surface degenerated or pinched.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeasureError {
    /// A point could not be evaluated.
    Eval(EvalError),
    /// The limit surface degenerated (zero or negative metric determinant).
    Collapsed {
        /// Steps taken before (0 for the initial surface).
        step: u32,
        /// Face where it was found.
        face: u32,
    },
    /// The surface pinched: somewhere `|H|` times the boundary's size exceeds
    /// [`PINCH_CURVATURE`], or [`PINCH_CURVATURE_INTERIOR`] away from the fixed control
    /// points. The boundary spans no minimal surface of the mesh's topology
    /// (two rings too far apart: the film breaks), or the mesh is far too coarse.
    Pinched {
        /// Face where `|H|` is largest.
        face: u32,
    },
}

impl From<EvalError> for MeasureError {
    fn from(e: EvalError) -> Self {
        MeasureError::Eval(e)
    }
}

impl core::fmt::Display for MeasureError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            MeasureError::Eval(e) => write!(f, "{e}"),
            MeasureError::Collapsed { step, face } => write_collapsed(f, step, face),
            MeasureError::Pinched { face } => write!(
                f,
                "the surface pinched at face {face} (|H| above {PINCH_CURVATURE:.0e} over the boundary's size, or above {PINCH_CURVATURE_INTERIOR} away from the fixed control points): the boundary spans no minimal surface of this topology, or the mesh is far too coarse"
            ),
        }
    }
}

/// Area and mean curvature of the limit surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measures<T> {
    /// Area (quadrature over the limit surface).
    pub area: T,
    /// Largest `|H|` over all quadrature points.
    pub max_abs_h: T,
    /// Largest `|H|` over the quadrature points at least [`INTERIOR_DISTANCE`] times the
    /// boundary's size away from every fixed control point.
    ///
    /// At the boundary itself the extended Loop rules make the limit's second derivative
    /// across a crease vanish (the phantom control points are a linear extrapolation), so
    /// the normal curvature across the boundary is zero there and `|H|` equals half the
    /// normal curvature of the boundary curve, whatever the level. `max_abs_h` includes
    /// that boundary layer; this measure does not, and it falls with the level.
    pub max_abs_h_interior: T,
}

impl<T: Scalar> Flow<'_, '_, '_, T> {
    /// Area and `max |H|` of the current limit surface, by direct evaluation at every
    /// quadrature point (the tables hold no second derivatives).
    pub fn measures(&self) -> Result<Measures<T>, MeasureError> {
        let pos = self.mesh.positions();
        let mut area = T::ZERO;
        let mut hmax = T::ZERO;
        let mut hmax_in = T::ZERO;
        let mut bad = None;
        let unknown_of = &*self.unknown_of;
        let min_d = T::from_f64(INTERIOR_DISTANCE) * self.boundary_size;
        let min_d2 = min_d * min_d;
        let mut eval_err = None;
        let mut hmax_face = 0u32;
        let mut hmax_in_face = 0u32;
        for face in 0..self.mesh.face_count() {
            for_each_point(self.mesh, face, self.opts.quadrature, |u, v, wq| {
                if bad.is_some() || eval_err.is_some() {
                    return;
                }
                let lp = match evaluate(self.mesh, face, u, v) {
                    Ok(lp) => lp,
                    Err(e) => {
                        eval_err = Some(e);
                        return;
                    }
                };
                let face = face as u32;
                let Some(sq) = lp.area_element() else {
                    bad = Some(face);
                    return;
                };
                area += wq * sq;
                // A singular point (on an irregular vertex) has no second derivatives:
                // `H` counts as zero there, which no maximum takes.
                let Some(h) = lp.mean_curvature() else {
                    return;
                };
                if h.abs() > hmax {
                    hmax = h.abs();
                    hmax_face = face;
                }
                if h.abs() > hmax_in {
                    let far = (0..pos.len()).all(|v| {
                        unknown_of[v] != NONE || {
                            let e = sub(pos[v], lp.position);
                            dot(e, e) >= min_d2
                        }
                    });
                    if far {
                        hmax_in = h.abs();
                        hmax_in_face = face;
                    }
                }
            });
        }
        if let Some(e) = eval_err {
            return Err(e.into());
        }
        if let Some(f) = bad {
            return Err(MeasureError::Collapsed {
                step: self.steps,
                face: f,
            });
        }
        // NaN counts as pinched.
        let bound = T::from_f64(PINCH_CURVATURE);
        if (hmax * self.boundary_size).partial_cmp(&bound) != Some(core::cmp::Ordering::Less) {
            return Err(MeasureError::Pinched { face: hmax_face });
        }
        if hmax_in * self.boundary_size >= T::from_f64(PINCH_CURVATURE_INTERIOR) {
            return Err(MeasureError::Pinched { face: hmax_in_face });
        }
        Ok(Measures {
            area,
            max_abs_h: hmax,
            max_abs_h_interior: hmax_in,
        })
    }
}

/// The diagonal of the bounding box of the fixed control vertices (those with no unknown
/// number in `unknown_of`): the boundary's size, the scale of tolerances and measures.
pub(super) fn boundary_size<T: Scalar>(mesh: &ControlMesh<'_, T>, unknown_of: &[u32]) -> T {
    let pos = mesh.positions();
    bounding_diagonal(
        (0..unknown_of.len())
            .filter(|&v| unknown_of[v] == NONE)
            .map(|v| pos[v]),
    )
}
