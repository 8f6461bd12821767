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

#[cfg(test)]
mod tests {
    extern crate std;
    use super::super::fixtures::{Arenas, Owned};
    use super::super::FlowOptions;
    use super::*;
    use crate::scalar::norm;

    #[test]
    fn a_flat_triangle_has_its_exact_area_and_no_curvature() {
        let n = 6;
        let mut owned = Owned::triangle(n);
        let mut mesh = owned.mesh();
        let mut arenas = Arenas::new(&mesh, FlowOptions::default());
        let flow = arenas.flow(&mut mesh);
        // The bounding box of the fixed vertices (the whole boundary): n by n sqrt(3) / 2.
        let size = libm::sqrt(1.75) * n as f64;
        assert!((flow.boundary_size() - size).abs() < 1e-15 * size);
        let m = flow.measures().unwrap();
        let exact = libm::sqrt(3.0) / 4.0 * (n * n) as f64;
        assert!(
            (m.area - exact).abs() < 1e-14 * exact,
            "{} vs {exact}",
            m.area
        );
        assert_eq!((m.max_abs_h, m.max_abs_h_interior), (0.0, 0.0));
    }

    /// On a curved surface the measures are those of direct evaluation at every
    /// quadrature point, `max |H|` away from the fixed points over the points at least
    /// `INTERIOR_DISTANCE` of the boundary's size from each of them.
    #[test]
    fn the_measures_are_those_of_every_quadrature_point() {
        // Bent most at the corner (0, 0), a fixed point, less inside.
        let bump = |x: f64, y: f64| 0.2 * libm::sin(0.5 * x + 0.3 * y) + libm::exp(-x * x - y * y);
        let mut owned = Owned::triangle(6).lift(bump);
        let mut mesh = owned.mesh();
        let opts = FlowOptions::default();
        let mut arenas = Arenas::new(&mesh, opts);
        let flow = arenas.flow(&mut mesh);
        let mesh = flow.mesh();
        let fixed: std::vec::Vec<_> = (0..mesh.vertex_count())
            .filter(|&v| !super::super::is_free(mesh, v as u32))
            .map(|v| mesh.positions()[v])
            .collect();
        let near = INTERIOR_DISTANCE * flow.boundary_size();
        let (mut area, mut h_all, mut h_far, mut points, mut far_points) =
            (0.0, 0.0f64, 0.0f64, 0, 0);
        for f in 0..mesh.face_count() {
            for_each_point(mesh, f, opts.quadrature, |u, v, w| {
                let p = evaluate(mesh, f, u, v).unwrap();
                area += w * p.area_element().unwrap();
                let h = p.mean_curvature().unwrap_or(0.0).abs();
                h_all = h_all.max(h);
                points += 1;
                if fixed.iter().all(|&q| norm(sub(q, p.position)) >= near) {
                    h_far = h_far.max(h);
                    far_points += 1;
                }
            });
        }
        assert!(far_points > 0 && far_points < points);
        let m = flow.measures().unwrap();
        assert_eq!(m.area, area);
        assert_eq!(m.max_abs_h, h_all);
        assert_eq!(m.max_abs_h_interior, h_far);
        assert!(h_far > 0.0 && h_far < h_all, "{h_far} {h_all}");
    }

    /// Where the limit is one box-spline patch, control points sampled from
    /// `z = c (x^2 + y^2)` give the graph of `c (x^2 + y^2) + k` (the box spline
    /// reproduces quadratics up to a constant), whose mean curvature is known: the
    /// formula the measures use gives it.
    #[test]
    fn the_mean_curvature_of_a_paraboloid_is_the_graph_s() {
        let c = 0.15;
        let mut owned = Owned::grid(6).lift(|x, y| c * (x * x + y * y));
        let mesh = owned.mesh();
        let mut regular = 0;
        for f in (0..mesh.face_count()).filter(|&f| mesh.is_regular_face(f)) {
            regular += 1;
            for_each_point(&mesh, f, FlowOptions::default().quadrature, |u, v, _| {
                let p = evaluate(&mesh, f, u, v).unwrap();
                let [x, y, _] = p.position;
                let s = 4.0 * c * c * (x * x + y * y);
                let want = c * (2.0 + s) / libm::pow(1.0 + s, 1.5);
                let h = p.mean_curvature().unwrap();
                assert_eq!(p.to_f64(), p);
                assert!(
                    (h - want).abs() < 1e-13,
                    "face {f} at ({x}, {y}): {h} vs {want}"
                );
            });
        }
        assert!(regular > 0);
    }

    #[test]
    fn a_collapsed_or_pinched_surface_is_an_error() {
        // Every control point in one place: no tangent plane anywhere.
        let mut owned = Owned::triangle(4);
        let mut mesh = owned.mesh();
        for p in mesh.positions_mut() {
            *p = [1.0, 2.0, 3.0];
        }
        let mut arenas = Arenas::new(&mesh, FlowOptions::default());
        let flow = arenas.flow(&mut mesh);
        assert_eq!(
            flow.measures(),
            Err(MeasureError::Collapsed { step: 0, face: 0 })
        );
        // One control point pulled far out of a flat triangle: a needle about one edge
        // wide (|H| about 7) in a boundary of size 21, far from the fixed points.
        let mut owned = Owned::triangle(16);
        let mut mesh = owned.mesh();
        let tip = (0..mesh.vertex_count())
            .find(|&v| super::super::is_free(&mesh, v as u32))
            .unwrap();
        mesh.positions_mut()[tip][2] = 1000.0;
        let mut arenas = Arenas::new(&mesh, FlowOptions::default());
        let flow = arenas.flow(&mut mesh);
        let r = flow.measures();
        assert!(matches!(r, Err(MeasureError::Pinched { .. })), "{r:?}");
    }
}
