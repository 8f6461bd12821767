//! Exact limit evaluation (the Bfr layer): local refinement of a face's neighbourhood until
//! the point lies in a box-spline sub-patch, and the limit masks at control vertices.

use crate::boxspline;
use crate::buffer::Buffer;
use crate::mesh::{ControlMesh, MeshIndex};
use crate::region::{Region, RegionOverflow, REGION_VERTICES};
use crate::rules::{theta_of_gamma, VertexTag, MAX_VALENCE, REGULAR_GAMMA};
use crate::scalar::{add, cross, dot, normalize, scale, sub, Scalar, Vec3};

/// Why a limit evaluation failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvalError {
    /// The face number is not below the mesh's face count.
    FaceOutOfRange {
        /// The face asked for.
        face: u32,
    },
    /// `u < 0`, `v < 0`, `u + v > 1`, or a parameter is NaN.
    PointOutsideFace,
    /// The vertex number is not below the mesh's vertex count.
    VertexOutOfRange {
        /// The vertex asked for.
        vertex: u32,
    },
    /// A neighbourhood exceeded the fixed region capacity. It cannot happen for meshes
    /// that passed validation, unless [`crate::TagOptions::concave_flatness`] adds the
    /// whole fans of concave corners to regions whose corners have high valences; it is
    /// reported instead of a panic.
    RegionOverflow,
    /// A caller-provided buffer is too small.
    Capacity {
        /// Which buffer: [`Buffer::Stencil`] (the stencil's vertices and weights).
        buffer: Buffer,
        /// Elements needed.
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
}

impl From<RegionOverflow> for EvalError {
    fn from(_: RegionOverflow) -> Self {
        EvalError::RegionOverflow
    }
}

impl core::fmt::Display for EvalError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            EvalError::FaceOutOfRange { face } => write!(f, "face {face} does not exist"),
            EvalError::PointOutsideFace => {
                write!(f, "point outside the face: need u >= 0, v >= 0, u + v <= 1")
            }
            EvalError::VertexOutOfRange { vertex } => write!(f, "vertex {vertex} does not exist"),
            EvalError::RegionOverflow => {
                write!(f, "local neighbourhood exceeds the fixed capacity")
            }
            EvalError::Capacity {
                buffer,
                needed,
                provided,
            } => write!(
                f,
                "capacity exceeded: the {buffer} buffer holds {provided} elements, {needed} are needed"
            ),
        }
    }
}

/// A point of the limit surface with its parametric derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitPoint<T> {
    /// Position.
    pub position: Vec3<T>,
    /// `d/du`.
    pub du: Vec3<T>,
    /// `d/dv`.
    pub dv: Vec3<T>,
    /// `d2/du2`.
    pub duu: Vec3<T>,
    /// `d2/du dv`.
    pub duv: Vec3<T>,
    /// `d2/dv2`.
    pub dvv: Vec3<T>,
    /// The point is an irregular vertex (extraordinary, dart, irregular crease, corner):
    /// there the parametric derivatives of the limit are 0 or unbounded, so `du`, `dv`
    /// hold the limit-mask tangents toward the face's two other corners (they span the
    /// exact tangent plane; for valence 6 and regular creases they are the derivatives)
    /// and the second derivatives are zero.
    pub singular: bool,
}

impl<T: Scalar> LimitPoint<T> {
    /// From the rows `[position, du, dv, duu, duv, dvv]`.
    pub fn from_rows(r: [Vec3<T>; 6], singular: bool) -> Self {
        LimitPoint {
            position: r[0],
            du: r[1],
            dv: r[2],
            duu: r[3],
            duv: r[4],
            dvv: r[5],
            singular,
        }
    }

    /// Unit normal `du x dv / |du x dv|`.
    pub fn normal(&self) -> Vec3<T> {
        normalize(cross(self.du, self.dv))
    }

    /// The first fundamental form `(g11, g12, g22)` and its determinant, or `None` where
    /// the determinant is not positive (a degenerate metric, or NaN).
    fn first_form(&self) -> Option<([T; 3], T)> {
        let (g11, g12, g22) = (
            dot(self.du, self.du),
            dot(self.du, self.dv),
            dot(self.dv, self.dv),
        );
        let det = g11 * g22 - g12 * g12;
        if det.partial_cmp(&T::ZERO) != Some(core::cmp::Ordering::Greater) {
            return None;
        }
        Some(([g11, g12, g22], det))
    }

    /// The area element `|du x dv| = sqrt(det g)`, from the first fundamental form;
    /// `None` where the metric degenerates (determinant zero, negative or NaN).
    pub fn area_element(&self) -> Option<T> {
        self.first_form().map(|(_, det)| det.sqrt())
    }

    /// Mean curvature `H = (b11 g22 - 2 b12 g12 + b22 g11) / (2 det g)` from the first
    /// and second fundamental forms (`b_ij` the second derivatives along the unit normal
    /// `du x dv / |du x dv|`, so `H > 0` where the surface bends toward that normal);
    /// `None` where the metric degenerates or the point is singular (no second
    /// derivatives there). The core's one formula for `H` at a limit point: the flow's
    /// measures and the minimal-graph solve both use it.
    pub fn mean_curvature(&self) -> Option<T> {
        if self.singular {
            return None;
        }
        let ([g11, g12, g22], det) = self.first_form()?;
        let n = scale(T::ONE / det.sqrt(), cross(self.du, self.dv));
        let (b11, b12, b22) = (dot(self.duu, n), dot(self.duv, n), dot(self.dvv, n));
        let two = T::from_f64(2.0);
        Some((b11 * g22 - two * b12 * g12 + b22 * g11) / (two * det))
    }

    /// The point in `f64`, every coordinate converted: for reports that want `f64`
    /// whatever the scalar type (for instance [`Self::mean_curvature`] in `f64`).
    pub fn to_f64(&self) -> LimitPoint<f64> {
        let f = |a: Vec3<T>| a.map(|c| c.to_f64());
        LimitPoint {
            position: f(self.position),
            du: f(self.du),
            dv: f(self.dv),
            duu: f(self.duu),
            duv: f(self.duv),
            dvv: f(self.dvv),
            singular: self.singular,
        }
    }
}

/// Value and derivative weights of the final sub-patch over its local vertices:
/// `[w, w_u, w_v, w_uu, w_uv, w_vv]` per local vertex, already in the face's `(u, v)`.
pub(crate) struct LocalBasis<T> {
    pub w: [[T; 6]; REGION_VERTICES],
    pub n: usize,
    pub singular: bool,
}

impl<T: Scalar> LocalBasis<T> {
    pub(crate) fn new() -> Self {
        LocalBasis {
            w: [[T::ZERO; 6]; REGION_VERTICES],
            n: 0,
            singular: false,
        }
    }
    /// Zero weights for `n` vertices.
    fn reset(&mut self, n: usize, singular: bool) {
        for w in self.w.iter_mut().take(n) {
            *w = [T::ZERO; 6];
        }
        self.n = n;
        self.singular = singular;
    }
}

/// Where a lattice vertex of the box-spline stencil comes from.
#[derive(Clone, Copy)]
pub(crate) enum Src {
    Real(u8),
    /// The phantom `x_a + x_b - x_m` reflected across a crease.
    Phantom(u8, u8, u8),
}

impl<T: Scalar> Region<T> {
    fn is_smooth_regular(&self, x: u8) -> bool {
        // (Not a local vertex, which cannot be, is not regular either.)
        if self.tag.get(x as usize) != Some(&VertexTag::Smooth) {
            return false;
        }
        let (ring, len, faces) = self.ring(x);
        len == 6 && faces == 6 && ring[..len].iter().all(|&p| self.edge_is_standard(x, p))
    }

    /// Crease vertex whose sector holding face 0's corner `slot` is regular (k = 3), with
    /// Loop's rule on the sector's interior edges.
    fn is_crease_regular(&self, slot: usize) -> bool {
        let x = self.faces[0][slot];
        if self.tag.get(x as usize) != Some(&VertexTag::Crease)
            || self.gamma[0][slot] != T::from_f64(REGULAR_GAMMA)
        {
            return false;
        }
        let (p, k, _) = self.sector(slot);
        k == 3 && self.edge_is_standard(x, p[1]) && self.edge_is_standard(x, p[2])
    }

    /// The sector of face 0's corner `slot`: its vertices `p_0 .. p_k` counter-clockwise,
    /// `k`, and the index of the face's next corner in it.
    pub(crate) fn sector(&self, slot: usize) -> ([u8; MAX_VALENCE + 1], usize, usize) {
        self.sector_at(self.faces[0][slot], self.faces[0][(slot + 1) % 3])
    }

    /// The box-spline stencil of face 0 if the patch is regular, with the rotation `r`
    /// (lattice vertices 4, 5, 8 are face corners `r, r + 1, r + 2`).
    /// Whether face 0 is one quartic box-spline patch as it stands (regular, or with
    /// phantoms across a regular crease): what [`ControlMesh::lattice_stencil`] finds on
    /// the mesh itself.
    pub fn is_box_spline_patch(&self) -> bool {
        self.regular_stencil().is_some()
    }

    pub(crate) fn regular_stencil(&self) -> Option<(usize, [Src; 12])> {
        let (r, st) = self.regular_stencil_of_tags()?;
        // A concave corner's spokes follow the flatness rule, not the box spline's.
        // A local vertex past the region (there is none) would count as concave: the
        // general path, which reports it.
        let concave = |v: u8| self.concave.get(v as usize).copied().unwrap_or(true);
        let touches_concave = st.iter().any(|s| match *s {
            Src::Real(a) => concave(a),
            Src::Phantom(a, b, m) => concave(a) || concave(b) || concave(m),
        });
        (!touches_concave).then_some((r, st))
    }

    fn regular_stencil_of_tags(&self) -> Option<(usize, [Src; 12])> {
        use Src::{Phantom, Real};
        let smooth = self.faces[0].map(|x| self.is_smooth_regular(x));
        let mut crease = [false; 3];
        for (k, (c, &s)) in crease.iter_mut().zip(&smooth).enumerate() {
            *c = !s && self.is_crease_regular(k);
        }
        if !(0..3).all(|k| smooth[k] || crease[k]) {
            return None;
        }
        for r in 0..3 {
            let s4 = r;
            let s5 = (r + 1) % 3;
            let s8 = (r + 2) % 3;
            let (v4, v5, v8) = (self.faces[0][s4], self.faces[0][s5], self.faces[0][s8]);
            let (sm4, sm5, sm8) = (smooth[s4], smooth[s5], smooth[s8]);
            if sm4 && sm5 && sm8 {
                let v9 = self.opp(v8, v5)?;
                let v7 = self.opp(v4, v8)?;
                let v1 = self.opp(v5, v4)?;
                let v0 = self.opp(v1, v4)?;
                let v3 = self.opp(v4, v7)?;
                let v2 = self.opp(v5, v1)?;
                let v6 = self.opp(v9, v5)?;
                let v10 = self.opp(v7, v8)?;
                let v11 = self.opp(v8, v9)?;
                let st = [v0, v1, v2, v3, v4, v5, v6, v7, v8, v9, v10, v11].map(Real);
                return Some((r, st));
            }
            // One crease edge along 4-5.
            if sm8
                && self.crease[0] & (1 << s4) != 0
                && crease[s4]
                && crease[s5]
                && self.edge_is_standard(v4, v8)
                && self.edge_is_standard(v5, v8)
            {
                let v7 = self.opp(v4, v8)?;
                let v3 = self.opp(v4, v7)?;
                let v9 = self.opp(v8, v5)?;
                let v6 = self.opp(v9, v5)?;
                let v10 = self.opp(v7, v8)?;
                let v11 = self.opp(v8, v9)?;
                if !self.is_crease(v4, v3) || !self.is_crease(v5, v6) {
                    continue;
                }
                let st = [
                    Phantom(v3, v4, v7),
                    Phantom(v4, v5, v8),
                    Phantom(v5, v6, v9),
                    Real(v3),
                    Real(v4),
                    Real(v5),
                    Real(v6),
                    Real(v7),
                    Real(v8),
                    Real(v9),
                    Real(v10),
                    Real(v11),
                ];
                return Some((r, st));
            }
            // One crease vertex at 4, crease running 1-4-7.
            if sm5 && sm8 && self.crease[0] == 0 && crease[s4] {
                let v7 = self.opp(v4, v8)?;
                let v1 = self.opp(v5, v4)?;
                if !self.is_crease(v4, v7) || !self.is_crease(v4, v1) {
                    continue;
                }
                let v9 = self.opp(v8, v5)?;
                let v2 = self.opp(v5, v1)?;
                let v6 = self.opp(v9, v5)?;
                let v10 = self.opp(v7, v8)?;
                let v11 = self.opp(v8, v9)?;
                let st = [
                    Phantom(v1, v4, v5),
                    Real(v1),
                    Real(v2),
                    Phantom(v4, v7, v8),
                    Real(v4),
                    Real(v5),
                    Real(v6),
                    Real(v7),
                    Real(v8),
                    Real(v9),
                    Real(v10),
                    Real(v11),
                ];
                return Some((r, st));
            }
        }
        None
    }

    /// Whether face 0's corner `slot` is a vertex that local refinement never makes
    /// regular: extraordinary, dart, irregular crease sector, or corner.
    fn is_singular_corner(&self, slot: usize) -> bool {
        let x = self.faces[0][slot % 3];
        // A local vertex past the region (there is none) is singular: its masks report it.
        match self
            .tag
            .get(x as usize)
            .copied()
            .unwrap_or(VertexTag::Corner)
        {
            VertexTag::Corner | VertexTag::Dart => true,
            VertexTag::Smooth => {
                let (_, len, _) = self.ring(x);
                len != 6
            }
            VertexTag::Crease => self.gamma[0][slot % 3] != T::from_f64(REGULAR_GAMMA),
        }
    }

    /// Limit-mask weights at face 0's corner `slot`: position, and the tangents toward
    /// the face's next and previous corners (`D_a`, `D_b`), as `[w, D_a, D_b]` rows.
    ///
    /// A local vertex past the region's capacity (a region never holds one) is
    /// [`RegionOverflow`].
    pub(crate) fn vertex_masks(
        &self,
        slot: usize,
        out: &mut [[T; 3]; REGION_VERTICES],
    ) -> Result<(), RegionOverflow> {
        for o in out.iter_mut() {
            *o = [T::ZERO; 3];
        }
        let slot = slot % 3;
        let x = self.faces[0][slot];
        let xi = local(x)?;
        let pi = core::f64::consts::PI;
        match self.tag[xi] {
            VertexTag::Smooth | VertexTag::Dart => {
                let (ring, n, _) = self.ring(x);
                let ring = ring.get(..n).ok_or(RegionOverflow)?;
                let y = self.faces[0][(slot + 1) % 3];
                let j0 = ring.iter().position(|&p| p == y).unwrap_or(0);
                let w: T = self.beta.limit_ring_weight(n);
                out[xi][0] = T::ONE - T::from_usize(n) * w;
                let c = 2.0 / n as f64;
                for m in 0..n {
                    let p = local(ring[(j0 + m) % n])?;
                    out[p][0] += w;
                    let ang = 2.0 * pi * m as f64 / n as f64;
                    out[p][1] += T::from_f64(c * libm::cos(ang));
                    out[p][2] += T::from_f64(c * libm::cos(ang - 2.0 * pi / n as f64));
                }
            }
            VertexTag::Crease | VertexTag::Corner => {
                let (p, k, j) = self.sector(slot);
                let tag = self.tag[xi];
                let p0 = local(p[0])?;
                let pk = local(*p.get(k).ok_or(RegionOverflow)?)?;
                if tag == VertexTag::Crease {
                    // Position: the B-spline limit of the crease through x.
                    let (ring, len, _) = self.ring(x);
                    out[xi][0] = T::from_f64(2.0 / 3.0);
                    for &q in ring.get(..len).ok_or(RegionOverflow)? {
                        if self.is_crease(x, q) {
                            out[local(q)?][0] += T::from_f64(1.0 / 6.0);
                        }
                    }
                } else {
                    out[xi][0] = T::ONE;
                }
                // Tangent basis (L_a, L_c) of the sector and the angle of each ring vertex.
                let g = self.gamma[0][slot].to_f64();
                let theta_geom = theta_of_gamma(g);
                let mut la = [0.0f64; REGION_VERTICES];
                let mut lc = [0.0f64; REGION_VERTICES];
                let theta;
                let corner_form = tag == VertexTag::Corner
                    && k >= 1
                    && (k == 1 || libm::fabs(libm::sin(theta_geom * k as f64)) > 1e-6);
                if corner_form {
                    // T(phi) = [(p0 - c) sin(alpha - phi) + (pk - c) sin(phi)] / sin(alpha):
                    // with phi = i theta, expressed on the basis a = p0 - c, b = pk - c.
                    theta = if k == 1 { pi / 2.0 } else { theta_geom };
                    let alpha = if k == 1 { pi / 2.0 } else { theta * k as f64 };
                    // Store a = p0 - c in la and b = pk - c in lc; the angles are mapped
                    // below through the sine weights.
                    la[p0] += 1.0;
                    la[xi] -= 1.0;
                    lc[pk] += 1.0;
                    lc[xi] -= 1.0;
                    let sa = libm::sin(alpha);
                    let tangent = |phi: f64| -> (f64, f64) {
                        (libm::sin(alpha - phi) / sa, libm::sin(phi) / sa)
                    };
                    let (a1, b1) = tangent(j as f64 * theta);
                    let (a2, b2) = tangent((j + 1) as f64 * theta);
                    for ((o, &a), &c) in out.iter_mut().zip(&la).zip(&lc).take(self.nv) {
                        o[1] = T::from_f64(a1 * a + b1 * c);
                        o[2] = T::from_f64(a2 * a + b2 * c);
                    }
                    return Ok(());
                }
                theta = pi / k as f64;
                la[p0] += 0.5;
                la[pk] -= 0.5;
                if k >= 2 {
                    let st = libm::sin(theta);
                    let mut sum = 0.0;
                    for i in 1..k {
                        sum += libm::sin(i as f64 * theta);
                    }
                    let e = st / 4.0 - (1.0 + libm::cos(theta)) / 4.0 * sum;
                    let nrm = 2.0 / k as f64;
                    lc[xi] += -st * nrm;
                    lc[p0] += e * nrm;
                    lc[pk] += e * nrm;
                    for (i, &q) in p.iter().enumerate().take(k).skip(1) {
                        lc[local(q)?] += libm::sin(i as f64 * theta) * nrm;
                    }
                } else {
                    // A one-face sector has no interior: its far corner gives the direction.
                    let y = local(self.faces[0][(slot + 2) % 3])?;
                    lc[y] += 1.0;
                    lc[xi] -= 1.0;
                }
                let (c1, s1) = (libm::cos(j as f64 * theta), libm::sin(j as f64 * theta));
                let (c2, s2) = (
                    libm::cos((j + 1) as f64 * theta),
                    libm::sin((j + 1) as f64 * theta),
                );
                for ((o, &a), &c) in out.iter_mut().zip(&la).zip(&lc).take(self.nv) {
                    o[1] = T::from_f64(c1 * a + s1 * c);
                    o[2] = T::from_f64(c2 * a + s2 * c);
                }
            }
        }
        Ok(())
    }
}

/// Local vertex `x` as an index into the region's arrays, checked once against their
/// capacity (every local vertex is below it: [`RegionOverflow`] otherwise).
#[inline]
fn local(x: u8) -> Result<usize, RegionOverflow> {
    let i = usize::from(x);
    if i < REGION_VERTICES {
        Ok(i)
    } else {
        Err(RegionOverflow)
    }
}

/// Which child of the face holds `(u, v)`, the point's coordinates in it, and the factor
/// `d(child coords) / d(parent coords)` (2 for corner children, -2 for the middle one).
fn locate<T: Scalar>(u: T, v: T) -> (usize, T, T, T) {
    let half = T::from_f64(0.5);
    let two = T::from_f64(2.0);
    if u >= half {
        (1, two * u - T::ONE, two * v, two)
    } else if v >= half {
        (2, two * u, two * v - T::ONE, two)
    } else if u + v <= half {
        (0, two * u, two * v, two)
    } else {
        (3, T::ONE - two * u, T::ONE - two * v, -two)
    }
}

/// Subtracts row 0 from every row of `data` (`n` rows of `dim`) and adds it to `offset`.
///
/// The refinement rules are affine, so data relative to a nearby point refine the same
/// way; keeping rows small keeps round-off small where derivatives are scaled by `2^L`.
fn recenter<T: Scalar>(data: &mut [T], n: usize, dim: usize, offset: &mut [T]) {
    if dim == 0 {
        return;
    }
    // Column `d` of the rows: every `dim`-th entry from `d` (the callers' buffers hold
    // `n` rows and `dim` offsets, so no `take` stops short).
    for (d, o) in offset.iter_mut().enumerate().take(dim) {
        let Some(&r) = data.get(d) else {
            return;
        };
        *o += r;
        for x in data.iter_mut().skip(d).step_by(dim).take(n) {
            *x -= r;
        }
    }
}

/// Evaluates the basis of face 0 of `regions[0]` at `(u, v)`, refining `payload` (`dim`
/// scalars per local vertex, held in `buf_a`; `buf_b` is scratch of the same size) along
/// the way; the two regions are the refinement's buffers (both overwritten, the face's
/// neighbourhood given in the first). The payload is kept relative to `offset` (`dim`
/// scalars, zero on entry): the value is `offset + sum w q`, derivatives `sum w' q` (the
/// offset is constant). Writes the basis into `basis` and returns which buffer holds the
/// final payload (false: `buf_a`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn evaluate_local<T: Scalar>(
    regions: &mut [Region<T>; 2],
    u: T,
    v: T,
    dim: usize,
    buf_a: &mut [T],
    buf_b: &mut [T],
    offset: &mut [T],
    basis: &mut LocalBasis<T>,
) -> Result<bool, EvalError> {
    recenter(buf_a, regions[0].vertex_count(), dim, offset);
    let (mut u, mut v) = (u, v);
    let mut factor = T::ONE;
    let mut in_b = false;
    let cap = T::MANTISSA_BITS as usize + 4;
    let mut depth = 0;
    loop {
        // The current level is in `regions[depth % 2]`, the next goes to the other.
        let (first, second) = regions.split_at_mut(1);
        let (cur, next) = if depth % 2 == 0 {
            (&first[0], &mut second[0])
        } else {
            (&second[0], &mut first[0])
        };
        if let Some((r, st)) = cur.regular_stencil() {
            box_basis(cur, r, &st, u, v, factor, basis)?;
            return Ok(in_b);
        }
        // The point is exactly on an irregular corner, or too close to tell apart.
        let zero = T::ZERO;
        let corner = if u == zero && v == zero {
            Some(0)
        } else if u == T::ONE && v == zero {
            Some(1)
        } else if u == zero && v == T::ONE {
            Some(2)
        } else {
            None
        };
        // Limit masks need standard edge rules around the vertex, which holds from
        // level 1 on (a tagged neighbour's gamma may enter the rules at level 0).
        let singular_here = corner.filter(|&c| depth >= 1 && cur.is_singular_corner(c));
        if singular_here.is_some() || depth >= cap {
            let slot = singular_here.unwrap_or_else(|| {
                let w0 = T::ONE - u - v;
                if w0 >= u && w0 >= v {
                    0
                } else if u >= v {
                    1
                } else {
                    2
                }
            });
            vertex_basis(cur, slot, factor, basis)?;
            return Ok(in_b);
        }
        let (child, cu, cv, f) = locate(u, v);
        let children = cur.refine_into(child, next)?;
        if in_b {
            cur.apply(&children, buf_b, buf_a, dim)?;
            recenter(buf_a, next.vertex_count(), dim, offset);
        } else {
            cur.apply(&children, buf_a, buf_b, dim)?;
            recenter(buf_b, next.vertex_count(), dim, offset);
        }
        in_b = !in_b;
        u = cu;
        v = cv;
        factor *= f;
        depth += 1;
    }
}

fn box_basis<T: Scalar>(
    region: &Region<T>,
    r: usize,
    st: &[Src; 12],
    u: T,
    v: T,
    factor: T,
    out: &mut LocalBasis<T>,
) -> Result<(), RegionOverflow> {
    // Lattice coordinates of the rotated patch and the Jacobian d(s, t) / d(u, v).
    let one = T::ONE;
    let z = T::ZERO;
    let (s, t, su, sv, tu, tv) = match r {
        0 => (u, v, one, z, z, one),
        1 => (v, one - u - v, z, one, -one, -one),
        _ => (one - u - v, u, -one, -one, one, z),
    };
    let b = boxspline::basis(s, t);
    let f2 = factor * factor;
    out.reset(region.nv, false);
    for (&[w, ws, wt, wss, wst, wtt], &src) in b.iter().zip(st) {
        let row = [
            w,
            factor * (su * ws + tu * wt),
            factor * (sv * ws + tv * wt),
            f2 * (su * su * wss + T::from_f64(2.0) * su * tu * wst + tu * tu * wtt),
            f2 * (su * sv * wss + (su * tv + sv * tu) * wst + tu * tv * wtt),
            f2 * (sv * sv * wss + T::from_f64(2.0) * sv * tv * wst + tv * tv * wtt),
        ];
        match src {
            Src::Real(a) => {
                let a = local(a)?;
                for k in 0..6 {
                    out.w[a][k] += row[k];
                }
            }
            Src::Phantom(a, bb, m) => {
                let (a, bb, m) = (local(a)?, local(bb)?, local(m)?);
                for k in 0..6 {
                    out.w[a][k] += row[k];
                    out.w[bb][k] += row[k];
                    out.w[m][k] -= row[k];
                }
            }
        }
    }
    Ok(())
}

fn vertex_basis<T: Scalar>(
    region: &Region<T>,
    slot: usize,
    factor: T,
    out: &mut LocalBasis<T>,
) -> Result<(), RegionOverflow> {
    let mut m = [[T::ZERO; 3]; REGION_VERTICES];
    region.vertex_masks(slot, &mut m)?;
    out.reset(region.nv, true);
    // D_a, D_b are derivatives along the edges toward the next and previous corners;
    // express them as d/du, d/dv of the face (see the module docs for the convention).
    for (w, mq) in out.w.iter_mut().zip(&m).take(region.nv) {
        let (da, db) = (mq[1], mq[2]);
        let (fu, fv) = match slot {
            0 => (da, db),
            1 => (-db, da - db),
            _ => (db - da, -da),
        };
        w[0] = mq[0];
        w[1] = factor * fu;
        w[2] = factor * fv;
    }
    Ok(())
}

/// Control point `v` (the mesh's stencils name only its vertices; a number past them is
/// [`EvalError::VertexOutOfRange`]).
#[inline]
fn position<T: Scalar>(pos: &[Vec3<T>], v: u32) -> Result<Vec3<T>, EvalError> {
    pos.get(v as usize)
        .copied()
        .ok_or(EvalError::VertexOutOfRange { vertex: v })
}

fn check_point<T: Scalar>(u: T, v: T) -> Result<(), EvalError> {
    if !(u.is_finite() && v.is_finite()) || u < T::ZERO || v < T::ZERO || u + v > T::ONE {
        return Err(EvalError::PointOutsideFace);
    }
    Ok(())
}

/// Evaluates the limit surface of `mesh` on face `face` at `(u, v)`: `(0, 0)` is the
/// face's first vertex, `(1, 0)` its second, `(0, 1)` its third.
///
/// Exact for every configuration: the face's neighbourhood is refined with the extended
/// Loop rules until the point lies in a quartic box-spline sub-patch (regular interior,
/// regular crease edge, or regular crease vertex, with phantom vertices across the
/// crease). At most `MANTISSA_BITS + 4` levels are taken; a point that close to an
/// irregular vertex is that vertex, evaluated by its limit masks.
pub fn evaluate<T: Scalar, I: MeshIndex>(
    mesh: &ControlMesh<'_, T, I>,
    face: usize,
    u: T,
    v: T,
) -> Result<LimitPoint<T>, EvalError> {
    if face >= mesh.face_count() {
        return Err(EvalError::FaceOutOfRange { face: face as u32 });
    }
    check_point(u, v)?;
    let pos = mesh.positions();
    if mesh.is_regular_face(face) {
        // One regular box-spline patch: no neighbourhood to build.
        // Relative to the stencil's first vertex, as the refined path is (`recenter`): the
        // derivative weights sum to zero, so the sums are of patch-sized differences, and
        // f32 second derivatives keep their precision on fine meshes.
        let st = mesh.regular_stencil(face);
        let b = boxspline::basis(u, v);
        let origin = position(pos, st[0])?;
        let mut acc = [[T::ZERO; 3]; 6];
        for (bi, &c) in b.iter().zip(&st) {
            let x = sub(position(pos, c)?, origin);
            for k in 0..6 {
                for d in 0..3 {
                    acc[k][d] += bi[k] * x[d];
                }
            }
        }
        acc[0] = add(origin, acc[0]);
        return Ok(LimitPoint::from_rows(acc, false));
    }
    if let Some(st) = mesh.lattice_stencil(face) {
        // One box-spline patch with phantoms across a regular crease, relative to its
        // first control vertex in the same way.
        let b = boxspline::basis(u, v);
        let first = st.iter().find(|p| !p.is_phantom()).map_or(st[4].a, |p| p.a);
        let origin = position(pos, first)?;
        let mut acc = [[T::ZERO; 3]; 6];
        for (bi, p) in b.iter().zip(&st) {
            let x = p
                .checked_relative_to(pos, origin)
                .map_err(|vertex| EvalError::VertexOutOfRange { vertex })?;
            for k in 0..6 {
                for d in 0..3 {
                    acc[k][d] += bi[k] * x[d];
                }
            }
        }
        acc[0] = add(origin, acc[0]);
        return Ok(LimitPoint::from_rows(acc, false));
    }
    evaluate_refined(mesh, face, u, v)
}

/// [`evaluate`] through the face's neighbourhood, refined until the point lies in a
/// box-spline sub-patch, even where the face is one patch already: the general path, a
/// reference for the direct one.
pub fn evaluate_refined<T: Scalar, I: MeshIndex>(
    mesh: &ControlMesh<'_, T, I>,
    face: usize,
    u: T,
    v: T,
) -> Result<LimitPoint<T>, EvalError> {
    if face >= mesh.face_count() {
        return Err(EvalError::FaceOutOfRange { face: face as u32 });
    }
    check_point(u, v)?;
    let pos = mesh.positions();
    let mut regions = [Region::empty(mesh.beta()), Region::empty(mesh.beta())];
    regions[0].build(mesh, face)?;
    let mut a = [T::ZERO; 3 * REGION_VERTICES];
    let mut b = [T::ZERO; 3 * REGION_VERTICES];
    for (i, row) in a
        .chunks_exact_mut(3)
        .enumerate()
        .take(regions[0].vertex_count())
    {
        row.copy_from_slice(&position(pos, regions[0].origin(i))?);
    }
    let mut offset = [T::ZERO; 3];
    let mut basis = LocalBasis::new();
    let in_b = evaluate_local(
        &mut regions,
        u,
        v,
        3,
        &mut a,
        &mut b,
        &mut offset,
        &mut basis,
    )?;
    let data = if in_b { &b } else { &a };
    let mut acc = [[T::ZERO; 3]; 6];
    // The basis's first `n` points against the data's (zipped: no index to check).
    for (w, x) in basis.w.iter().zip(data.chunks_exact(3)).take(basis.n) {
        for k in 0..6 {
            if w[k] != T::ZERO {
                for d in 0..3 {
                    acc[k][d] += w[k] * x[d];
                }
            }
        }
    }
    acc[0] = add(offset, acc[0]);
    Ok(LimitPoint::from_rows(acc, basis.singular))
}

/// The limit masks of control vertex `v` as weights over control vertices: for each
/// entry `[position, tangent_a, tangent_b]` (the tangents toward the next two corners of
/// the vertex's first face). Writes at most [`REGION_VERTICES`] entries into `vertices` and
/// `weights` and returns their number. The masks are exact for every vertex class (the
/// neighbourhood is refined once first, so a tagged neighbour's gamma is accounted for).
pub fn vertex_limit_stencil<T: Scalar, I: MeshIndex>(
    mesh: &ControlMesh<'_, T, I>,
    v: u32,
    vertices: &mut [u32],
    weights: &mut [[T; 3]],
) -> Result<usize, EvalError> {
    if v as usize >= mesh.vertex_count() {
        return Err(EvalError::VertexOutOfRange { vertex: v });
    }
    let h = mesh.vertex_edge(v);
    let face = (h / 3) as usize;
    let slot = (h % 3) as usize;
    let region = Region::from_mesh(mesh, face)?;
    let n0 = region.vertex_count();
    if vertices.len() < n0 || weights.len() < n0 {
        return Err(EvalError::Capacity {
            buffer: Buffer::Stencil,
            needed: n0,
            provided: vertices.len().min(weights.len()),
        });
    }
    // One level of local refinement first: the masks assume standard edge rules around
    // the vertex, which a tagged neighbour's gamma can break at level 0.
    let mut child = Region::empty(mesh.beta());
    let children = region.refine_into(slot, &mut child)?;
    let mut m = [[T::ZERO; 3]; REGION_VERTICES];
    child.vertex_masks(slot, &mut m)?;
    let mut acc = [[T::ZERO; 3]; REGION_VERTICES];
    for q in 0..child.vertex_count() {
        let rule = region.rule(&children, q);
        for k in 0..rule.len {
            let j = rule.idx[k] as usize;
            let w = rule.w[k];
            for c in 0..3 {
                acc[j][c] += m[q][c] * w;
            }
        }
    }
    let mut n = 0;
    for j in 0..n0 {
        if acc[j].iter().any(|&x| x != T::ZERO) {
            vertices[n] = region.origin(j);
            weights[n] = acc[j];
            n += 1;
        }
    }
    Ok(n)
}

/// The limit position and unit normal at control vertex `v` (limit masks: Loop's for
/// interior vertices, the cubic B-spline's along creases, the vertex itself at corners;
/// at a crease or corner inside the mesh, the normal of the sector of its first face).
pub fn vertex_limit<T: Scalar, I: MeshIndex>(
    mesh: &ControlMesh<'_, T, I>,
    v: u32,
) -> Result<(Vec3<T>, Vec3<T>), EvalError> {
    let mut vs = [0u32; REGION_VERTICES];
    let mut ws = [[T::ZERO; 3]; REGION_VERTICES];
    let n = vertex_limit_stencil(mesh, v, &mut vs, &mut ws)?;
    let pos = mesh.positions();
    let mut p = [T::ZERO; 3];
    let mut ta = [T::ZERO; 3];
    let mut tb = [T::ZERO; 3];
    for i in 0..n {
        let x = pos[vs[i] as usize];
        p = add(p, scale(ws[i][0], x));
        ta = add(ta, scale(ws[i][1], x));
        tb = add(tb, scale(ws[i][2], x));
    }
    Ok((p, normalize(cross(ta, tb))))
}
