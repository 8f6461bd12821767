//! Stencil tables (the Far layer): for fixed parameter points, the weights of every
//! control vertex in the limit position and derivatives, built once, reused as points move.
//!
//! A table is compressed rows: `offsets[p] .. offsets[p + 1]` index the entries of point
//! `p`, each a control vertex and six weights `[w, w_u, w_v, w_uu, w_uv, w_vv]`. A point in
//! a regular patch has 12 entries; near an irregular vertex, up to the size of the face's
//! neighbourhood (at most [`REGION_VERTICES`]). Memory: `4 (P + 1)` bytes of offsets plus
//! `4 + 6 size_of::<T>()` bytes per entry: 52 bytes per entry in `f64`, 28 in `f32`.

use crate::buffer::Buffer;
use crate::eval::{evaluate_local, EvalError, LimitPoint, LocalBasis};
use crate::mesh::{ControlMesh, MeshIndex};
use crate::region::{Region, REGION_VERTICES};
use crate::scalar::{Scalar, Vec3};

/// Most stencil classes the flow can share between faces (see [`crate::flow`]); faces
/// of further classes keep their own copy.
pub const STENCIL_CLASSES: usize = 256;

/// Scratch for computing one stencil: two `REGION_VERTICES^2` weight blocks
/// (43 KiB in `f64`, 22 KiB in `f32`), plus the hashes of up to [`STENCIL_CLASSES`]
/// shared stencil classes (2 KiB). Keep one and reuse it.
pub struct StencilWorkspace<T: Scalar> {
    a: [T; REGION_VERTICES * REGION_VERTICES],
    b: [T; REGION_VERTICES * REGION_VERTICES],
    /// Hashes of the shared stencil classes found so far (the flow's table sharing).
    pub(crate) class_hashes: [u64; STENCIL_CLASSES],
}

impl<T: Scalar> StencilWorkspace<T> {
    /// A zeroed workspace.
    pub fn new() -> Self {
        StencilWorkspace {
            a: [T::ZERO; REGION_VERTICES * REGION_VERTICES],
            b: [T::ZERO; REGION_VERTICES * REGION_VERTICES],
            class_hashes: [0; STENCIL_CLASSES],
        }
    }
}

impl<T: Scalar> Default for StencilWorkspace<T> {
    fn default() -> Self {
        Self::new()
    }
}

/// One parameter point: a face and `(u, v)` in it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FacePoint<T> {
    /// Face number.
    pub face: u32,
    /// First parameter.
    pub u: T,
    /// Second parameter.
    pub v: T,
}

/// The stencil of one point: writes its control vertices and weights into `vertices`,
/// `weights` (at least [`REGION_VERTICES`] long) and returns the number of entries.
/// Entries whose six weights are all zero are left out; the order is fixed by the mesh.
pub fn point_stencil<T: Scalar, I: MeshIndex>(
    mesh: &ControlMesh<'_, T, I>,
    point: FacePoint<T>,
    vertices: &mut [u32],
    weights: &mut [[T; 6]],
    ws: &mut StencilWorkspace<T>,
) -> Result<(usize, bool), EvalError> {
    let face = point.face as usize;
    if face >= mesh.face_count() {
        return Err(EvalError::FaceOutOfRange { face: point.face });
    }
    let (u, v) = (point.u, point.v);
    if !(u.is_finite() && v.is_finite()) || u < T::ZERO || v < T::ZERO || u + v > T::ONE {
        return Err(EvalError::PointOutsideFace);
    }
    if mesh.is_regular_face(face) {
        // One regular box-spline patch: its 12 control vertices' basis weights. (A face
        // next to a crease is a patch too, but its stencil is built through the
        // neighbourhood, as before that was known: the flow's tables, and the solves
        // built on them, keep their bits.)
        if vertices.len() < 12 || weights.len() < 12 {
            return Err(EvalError::Capacity {
                buffer: Buffer::Stencil,
                needed: 12,
                provided: vertices.len().min(weights.len()),
            });
        }
        let st = mesh.regular_stencil(face);
        let b = crate::boxspline::basis(u, v);
        let mut n = 0;
        for i in 0..12 {
            if b[i].iter().any(|&x| x != T::ZERO) {
                vertices[n] = st[i];
                weights[n] = b[i];
                n += 1;
            }
        }
        return Ok((n, false));
    }
    let region = Region::from_mesh(mesh, face)?;
    let n0 = region.vertex_count();
    let origins = region.origin;
    if vertices.len() < n0 || weights.len() < n0 {
        return Err(EvalError::Capacity {
            buffer: Buffer::Stencil,
            needed: n0,
            provided: vertices.len().min(weights.len()),
        });
    }
    let dim = n0;
    for x in ws.a[..n0 * dim].iter_mut() {
        *x = T::ZERO;
    }
    for i in 0..n0 {
        ws.a[i * dim + i] = T::ONE;
    }
    let mut offset = [T::ZERO; REGION_VERTICES];
    let mut regions = [region, Region::empty(mesh.beta())];
    let mut basis = LocalBasis::new();
    let in_b = evaluate_local(
        &mut regions,
        u,
        v,
        dim,
        &mut ws.a,
        &mut ws.b,
        &mut offset[..dim],
        &mut basis,
    )?;
    let data = if in_b { &ws.b } else { &ws.a };
    let mut acc = [[T::ZERO; 6]; REGION_VERTICES];
    for j in 0..n0 {
        acc[j][0] = offset[j];
    }
    for q in 0..basis.n {
        for k in 0..6 {
            let w = basis.w[q][k];
            if w != T::ZERO {
                let row = &data[q * dim..(q + 1) * dim];
                for j in 0..n0 {
                    acc[j][k] += w * row[j];
                }
            }
        }
    }
    let mut n = 0;
    for j in 0..n0 {
        if acc[j].iter().any(|&x| x != T::ZERO) {
            vertices[n] = origins[j];
            weights[n] = acc[j];
            n += 1;
        }
    }
    Ok((n, basis.singular))
}

/// Stencils for many points in caller storage.
pub struct StencilTable<'a, T: Scalar> {
    offsets: &'a mut [u32],
    vertices: &'a mut [u32],
    weights: &'a mut [[T; 6]],
    points: usize,
}

/// Why a table could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TableError {
    /// A point could not be evaluated.
    Eval {
        /// The point's index.
        point: u32,
        /// Why.
        error: EvalError,
    },
    /// A buffer is too short: `offsets` ([`Buffer::Offsets`]) must hold one more
    /// element than there are points; the entry buffers `vertices` and `weights`
    /// ([`Buffer::Entries`]) fill as the points are built, so for them `needed` is the
    /// entries needed so far, a lower bound.
    Capacity {
        /// Which buffer: [`Buffer::Offsets`] or [`Buffer::Entries`].
        buffer: Buffer,
        /// Elements needed (for entries, at least).
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
}

impl core::fmt::Display for TableError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            TableError::Eval { point, error } => write!(f, "point {point}: {error}"),
            TableError::Capacity {
                buffer,
                needed,
                provided,
            } => write!(
                f,
                "stencil table capacity exceeded: the {buffer} buffer holds {provided} elements, at least {needed} are needed"
            ),
        }
    }
}

impl<'a, T: Scalar> StencilTable<'a, T> {
    /// The most entries a table of `points` points can need: `REGION_VERTICES` each.
    /// Regular points need 12; [`Self::build`] reports the exact count by its result.
    pub const fn max_entries(points: usize) -> usize {
        points * REGION_VERTICES
    }

    /// Builds the stencils of `points`; `offsets` needs `points.len() + 1` elements,
    /// `vertices` and `weights` one element per entry.
    pub fn build<I: MeshIndex>(
        mesh: &ControlMesh<'_, T, I>,
        points: &[FacePoint<T>],
        offsets: &'a mut [u32],
        vertices: &'a mut [u32],
        weights: &'a mut [[T; 6]],
        ws: &mut StencilWorkspace<T>,
    ) -> Result<Self, TableError> {
        if offsets.len() < points.len() + 1 {
            return Err(TableError::Capacity {
                buffer: Buffer::Offsets,
                needed: points.len() + 1,
                provided: offsets.len(),
            });
        }
        let cap = vertices.len().min(weights.len());
        let mut vbuf = [0u32; REGION_VERTICES];
        let mut wbuf = [[T::ZERO; 6]; REGION_VERTICES];
        let mut at = 0usize;
        offsets[0] = 0;
        for (i, p) in points.iter().enumerate() {
            let (n, _) = point_stencil(mesh, *p, &mut vbuf, &mut wbuf, ws).map_err(|error| {
                TableError::Eval {
                    point: i as u32,
                    error,
                }
            })?;
            if at + n > cap {
                return Err(TableError::Capacity {
                    buffer: Buffer::Entries,
                    needed: at + n,
                    provided: cap,
                });
            }
            vertices[at..at + n].copy_from_slice(&vbuf[..n]);
            weights[at..at + n].copy_from_slice(&wbuf[..n]);
            at += n;
            offsets[i + 1] = at as u32;
        }
        Ok(StencilTable {
            offsets,
            vertices,
            weights,
            points: points.len(),
        })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points
    }
    /// Whether the table has no points.
    pub fn is_empty(&self) -> bool {
        self.points == 0
    }
    /// Total entries.
    pub fn entries(&self) -> usize {
        self.offsets[self.points] as usize
    }
    /// The entries of point `p`: control vertices and their six weights.
    pub fn row(&self, p: usize) -> (&[u32], &[[T; 6]]) {
        let (a, b) = (self.offsets[p] as usize, self.offsets[p + 1] as usize);
        (&self.vertices[a..b], &self.weights[a..b])
    }
    /// Position, `d/du` and `d/dv` of point `p` (half the work of [`Self::evaluate`]).
    pub fn evaluate_first(&self, positions: &[Vec3<T>], p: usize) -> [Vec3<T>; 3] {
        let (vs, ws) = self.row(p);
        let mut acc = [[T::ZERO; 3]; 3];
        for (&v, w) in vs.iter().zip(ws) {
            let x = positions[v as usize];
            for k in 0..3 {
                for d in 0..3 {
                    acc[k][d] += w[k] * x[d];
                }
            }
        }
        acc
    }

    /// The limit point `p` for control points `positions` (dot products only).
    pub fn evaluate(&self, positions: &[Vec3<T>], p: usize) -> LimitPoint<T> {
        let (vs, ws) = self.row(p);
        let mut acc = [[T::ZERO; 3]; 6];
        for (&v, w) in vs.iter().zip(ws) {
            let x = positions[v as usize];
            for k in 0..6 {
                for d in 0..3 {
                    acc[k][d] += w[k] * x[d];
                }
            }
        }
        LimitPoint::from_rows(acc, false)
    }
}
