//! Initial control meshes from closed boundary control polygons: a disk spanning one loop
//! ([`disk`], [`disk_sectors`], [`LatticeDisk`]), an annulus spanning two ([`annulus`]) and
//! an outer loop around holes ([`LatticeRegion`]), written into caller storage; and the
//! loops none of them spans without crossing itself ([`self_crossing`], [`linking_number`]:
//! call them first).
//!
//! The boundary points are the cubic B-spline control points of the boundary curve. They
//! become the mesh's boundary vertices in the given order (the first `n` vertices, and for
//! the annulus also the last `n`); [`crate::ControlMesh::new`] makes the boundary edges
//! creases, so the limit surface's boundary is that closed cubic B-spline, and the flow
//! keeps those vertices fixed. Every boundary vertex lies on exactly three faces, so the
//! boundary patches are regular crease patches; interior vertices have valence 4 to 8
//! (disk: 6 except on the rings beside a halving strip, which have 5, 6 or 7, and the
//! centre) or exactly 6 (annulus).
//!
//! The interior is only the flow's initial surface, but it is a sound triangulation:
//! manifold, consistently oriented, and without degenerate or folded triangles (checked on
//! the result, see [`BoundaryError::Folded`]).
//!
//! ## The disk
//!
//! Topology lives on a parameter disk of concentric rings. Ring 0 is the boundary (`n`
//! points at angles `2 pi i / n`); ring `k` has `a_k` points at angles
//! `2 pi (phi_k + j / a_k)` and radius `r_k`. Consecutive rings are joined by one strip of
//! `a_k + a_{k+1}` triangles, either
//!
//! * *regular*: same count, the inner ring turned by half a spacing (a vertex between two
//!   regular strips has valence 6), or
//! * *halving*: `a_{k+1} = ceil(a_k / 2)`, vertex 0 kept in place (each outer vertex is
//!   the apex of at most one inner edge, each inner vertex of one or two outer edges, so
//!   the vertices on either side have valence 5, 6 or 7).
//!
//! The triangles of a strip follow the angular order of the edge midpoints of both rings
//! (compared in exact integer arithmetic), so each outer edge's apex is the inner vertex
//! nearest in angle and vice versa; no triangle is flipped in the parameter disk. The
//! outermost two strips are regular (ring 1 has `n` points, so each boundary vertex has
//! three faces, and each ring-1 vertex valence 6); further in, a level has two regular
//! strips before its halving strip for counts of at least 28, one for 20 to 27, none
//! below. Triangles therefore grow toward the centre (about twice per three rings), the
//! graded mesh has about `6 n` vertices and `11 n` faces, and a ring of at most 8 points
//! is closed by a centre vertex of that valence (a single triangle for `n = 3`).
//!
//! Radii follow conformal (log-polar) spacing: `r_{k+1} = r_k exp(-pi sqrt(3) / a)` for a
//! regular strip (equilateral triangles in `(ln r, angle)`), `r_k exp(-2 pi / a)` for a
//! halving strip (right isosceles ones), 10% more before the centre fan, and fixed
//! radii of ring 1 for `n <= 8`. On a circle the smallest angle is 20 degrees for `n = 3`,
//! 30 for `n = 4` and at least 30 (usually 35 to 45) otherwise.
//!
//! Positions map the parameter disk onto the loop: with `c` the area centroid of the loop
//! projected onto its plane (through the mean of the points, normal `N` along the loop's
//! vector area, Newell's normal), `B(phi)` the boundary polygon at index parameter
//! `phi n` (linear between consecutive points) and `h(phi) = (B(phi) - c) . N` its height,
//!
//! `P(r, phi) = c + r (B(phi) - c) + (r^2 - r) h(phi) N`:
//!
//! in the plane, concentric scaled copies of the loop toward `c`; out of it, heights
//! decaying as `r^2` (the harmonic extension of a loop's `cos 2 phi` saddle mode), so the
//! surface is flat at its centre instead of a cone. The centre's height is the points'
//! mean height.
//!
//! Faces are counter-clockwise in the parameter disk, so normals point to the side from
//! which the boundary loop runs counter-clockwise (along `N`).
//!
//! ### Limitations
//!
//! The parameter angle is the point index, so the points should be spread fairly evenly
//! around `c` (as the control points of a uniformly parametrized curve are). The loop's
//! projection onto its plane must be star-shaped about `c` (every ray from `c` crosses it
//! once) and free of sharp reflex corners: three faces cannot turn an L-shape's 270-degree
//! inner corner between scaled copies of the loop. Otherwise some triangle folds, and
//! [`disk`] reports [`BoundaryError::Folded`] instead of returning a folded mesh. Such
//! loops, and arbitrary ones (non-star-shaped, knotted, far from planar), need a control
//! mesh made by the user.
//!
//! ## The annulus
//!
//! Two loops of `n` points each are joined by `rings` interior rings of `n` points placed
//! linearly between corresponding points, and `rings + 1` regular strips: quads
//! `(i, i+1)` between consecutive rings, each split by the diagonal from ring `k`, point
//! `i + 1` to ring `k + 1`, point `i`. Every interior vertex has valence 6, every boundary
//! vertex three faces.
//!
//! Loops of different counts are joined by strips that grow: a strip adds a point at each
//! of its seams, where one inner point is the apex of two outer edges. When the strips
//! share the difference evenly, the seams run straight from loop to loop and the mesh is
//! a triangle lattice on a cone, every interior vertex regular; otherwise one strip beside
//! the smaller loop grows by the whole difference ([`AnnulusPlan`]).

use crate::buffer::Buffer;
use crate::scalar::{add, cross, dot, norm, scale, sub, Scalar, Vec3};

pub mod crossing;
pub mod holes;
pub mod lattice;
pub use crossing::{linking_number, self_crossing};
pub use holes::{LatticeRegion, RegionError};
pub use lattice::LatticeDisk;

/// What [`disk`] or [`annulus`] built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Built {
    /// Vertices written to the front of `positions`.
    pub vertices: usize,
    /// Triangles written to the front of `faces`.
    pub faces: usize,
    /// Boundary vertices among them (`n` for a disk, `2 n` for an annulus).
    pub boundary: usize,
}

/// Why a boundary could not be spanned. Small and `Copy`; points are numbered as the
/// mesh vertices they would become.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoundaryError {
    /// A loop has fewer than three points.
    TooFewPoints,
    /// A coordinate is NaN or infinite.
    NonFinite {
        /// The point (mesh vertex number).
        point: u32,
    },
    /// A point coincides with the one before it (a zero-length edge); for the closing
    /// edge, the last point (a loop must not repeat its first point at the end).
    Degenerate {
        /// The point (mesh vertex number).
        point: u32,
    },
    /// The loop encloses no area: its vector area is zero (collinear points, or lobes
    /// of opposite sense that cancel, as in a figure eight).
    ZeroArea,
    /// [`disk_sectors`]: the loop's point count is not a multiple of the sector count with
    /// at least two intervals a sector.
    CountMismatch,
    /// A caller buffer is too short: `positions` is checked first, then `faces`. (A mesh
    /// with more vertices than `u32` indices address is reported as [`Buffer::Positions`]
    /// with `provided` equal to `u32::MAX`.)
    Capacity {
        /// Which buffer: [`Buffer::Positions`] or [`Buffer::Faces`].
        buffer: Buffer,
        /// Elements needed.
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
    /// A triangle of the result is folded or degenerate: for a disk, its projected area
    /// on the loop's plane is not positive (equivalently, its normal does not point along
    /// the average normal, the loop's vector area), which happens when the loop is not
    /// star-shaped about its centroid, has a sharp reflex corner or very uneven spacing
    /// (see the [module documentation](self)); for an annulus, its area is zero.
    Folded {
        /// The face.
        face: u32,
    },
}

impl core::fmt::Display for BoundaryError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            BoundaryError::TooFewPoints => {
                write!(f, "a boundary loop needs at least three points")
            }
            BoundaryError::NonFinite { point } => {
                write!(f, "boundary point {point} has a NaN or infinite coordinate")
            }
            BoundaryError::Degenerate { point } => write!(
                f,
                "boundary point {point} coincides with the previous one (zero-length edge; do not repeat the first point at the end)"
            ),
            BoundaryError::ZeroArea => write!(
                f,
                "the boundary loop encloses no area (collinear points, or lobes that cancel)"
            ),
            BoundaryError::CountMismatch => {
                write!(
                    f,
                    "the loop's points do not divide into the sectors (at least two intervals each)"
                )
            }
            BoundaryError::Capacity {
                buffer,
                needed,
                provided,
            } => write!(
                f,
                "capacity exceeded: the {buffer} buffer holds {provided} elements, {needed} are needed"
            ),
            BoundaryError::Folded { face } => write!(
                f,
                "face {face} of the initial mesh folds over or is degenerate (a disk needs a loop star-shaped about its centroid, without sharp reflex corners); supply a control mesh"
            ),
        }
    }
}

/// A ring of at most this many points is closed by a centre vertex.
const CLOSE_AT: usize = 8;

/// Radius of ring 1 for `n = 3..=8` (then closed): maximizes the smallest angle for a
/// regular `n`-gon.
const CLOSING_RADIUS: [f64; 6] = [0.37, 0.425, 0.475, 0.515, 0.555, 0.585];

/// A halving strip to a ring that is then closed takes this many outer spacings (one
/// otherwise): the centre fan wants a slightly smaller ring.
const CLOSING_HALVING_STEP: f64 = 1.1;

/// How ring `k` is joined to what lies inside it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Step {
    /// A regular strip to a ring of the same count.
    Regular,
    /// A halving strip to a ring of `ceil(count / 2)` points.
    Halve,
    /// A centre vertex with a fan of `count` triangles.
    Fan,
    /// One triangle (the ring has three points).
    Triangle,
}

/// The ring schedule of a disk: the count of the current ring and how many regular strips
/// its level has had. Integer-only, so that [`disk_size`] is a `const fn`.
#[derive(Clone, Copy, Debug)]
struct Rings {
    count: usize,
    done: usize,
    level0: bool,
}

impl Rings {
    const fn new(n: usize) -> Self {
        Rings {
            count: n,
            done: 0,
            level0: true,
        }
    }

    /// Regular strips per level: two at the boundary; further in, at most two, and only as
    /// many as keep the triangles from shrinking toward the centre (a regular strip
    /// shrinks the radius by `exp(-5.44 / a)`, a halving one by `exp(-6.28 / a)`; a level
    /// that halves the count may shrink it by at most one half).
    const fn regular_strips(&self) -> usize {
        if self.level0 || self.count >= 28 {
            2
        } else if self.count >= 20 {
            1
        } else {
            0
        }
    }

    const fn step(&self) -> Step {
        if self.level0 && self.done == 0 {
            Step::Regular
        } else if self.count <= CLOSE_AT {
            if self.count == 3 {
                Step::Triangle
            } else {
                Step::Fan
            }
        } else if self.done < self.regular_strips() {
            Step::Regular
        } else {
            Step::Halve
        }
    }

    const fn advance(self) -> Self {
        match self.step() {
            Step::Regular => Rings {
                count: self.count,
                done: self.done + 1,
                level0: self.level0,
            },
            Step::Halve => Rings {
                count: self.count.div_ceil(2),
                done: 0,
                level0: false,
            },
            Step::Fan | Step::Triangle => self,
        }
    }
}

/// `(vertices, faces)` of the mesh [`disk`] builds for a loop of `n` points (exact; zero
/// for `n < 3`): about `6 n` vertices and `11 n` faces (3001 and 5488 for `n = 512`).
pub const fn disk_size(n: usize) -> (usize, usize) {
    if n < 3 {
        return (0, 0);
    }
    let mut s = Rings::new(n);
    let mut v = n;
    let mut f = 0usize;
    loop {
        let a = s.count;
        match s.step() {
            Step::Regular => {
                v = v.saturating_add(a);
                f = f.saturating_add(a.saturating_mul(2));
            }
            Step::Halve => {
                let b = a.div_ceil(2);
                v = v.saturating_add(b);
                f = f.saturating_add(a).saturating_add(b);
            }
            Step::Fan => return (v.saturating_add(1), f.saturating_add(a)),
            Step::Triangle => return (v, f.saturating_add(1)),
        }
        s = s.advance();
    }
}

/// How far (in spacings along the rows) the next row of a regular band of triangles should
/// be turned so that the limit surface has no boundary layer, for a surface whose second
/// fundamental form is proportional to `dt^2 - dm^2` (`t` along the rows, `m` across:
/// a minimal surface whose principal directions follow the rows, such as a catenoid).
///
/// `rise` is the row's height divided by the spacing along it, both in lengths on the
/// surface. With the next row turned by `s` spacings the two lattice edges leaving a row
/// vertex are `a = (s, rise)` and `b = (s - 1, rise)`, and the result,
/// `s = (1 + sqrt(1 + 4 rise^2)) / 2`, makes them conjugate: `II(a, b) = 0`.
///
/// Why it matters: along a crease edge of regular crease vertices the extended Loop rules
/// build the limit from phantom points that are parallelogram reflections, and the limit
/// then satisfies `D_a D_b x = 0` on the boundary (`a`, `b` the two lattice directions
/// leaving it; a quadratic `q` is reproduced there except for `q(a, b)`). A surface with
/// `II(a, b) != 0` is therefore missed by `O(h^2)` in the first row of faces, whatever the
/// level. The usual band (rows turned by half a spacing, `a` and `b` symmetric about the
/// normal to the rows) is the worst case: `II(a, b) = -(1/4 + rise^2)`.
pub fn conjugate_row_shift(rise: f64) -> f64 {
    0.5 * (1.0 + libm::sqrt(1.0 + 4.0 * rise * rise))
}

/// A strip of an unequal annulus grows by at most this many points (its seams) when the
/// growth is spread over every strip ([`AnnulusPlan::Seams`]); past it the strips would
/// be squeezed along the loops, and [`AnnulusPlan::Transition`] is used instead.
pub const ANNULUS_MAX_SEAMS: usize = 12;

/// How [`annulus`] joins loops of `first` and `second` points by `rings` interior rings
/// (`rings + 1` strips); [`annulus_plan`] decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AnnulusPlan {
    /// Equal counts: regular strips, rows turned to be conjugate. Every interior vertex
    /// has valence 6, every boundary vertex three faces.
    Regular,
    /// The difference `d` spread over the strips, `seams = d / (rings + 1)` new points in
    /// each: a lattice on a cone, seams running straight from loop to loop. Every
    /// interior vertex has valence 6; a seam's end on the smaller loop has four faces
    /// (valence 5), on the larger two (valence 3).
    Seams {
        /// Points each strip adds.
        seams: usize,
    },
    /// The strip beside the smaller loop grows by the whole difference, to a ring of the
    /// larger count; regular strips (turned, as [`AnnulusPlan::Regular`]) join that ring to
    /// the larger loop. The `d` seam ends on the first ring are interior vertices of
    /// valence 5; on the smaller loop they have four faces.
    Transition,
}

/// Which [`AnnulusPlan`] [`annulus`] uses: `Regular` for equal counts; `Seams` when
/// `rings + 1` divides the difference `d` and each strip grows by at most
/// [`ANNULUS_MAX_SEAMS`] (or there is one strip); otherwise `Transition`.
/// [`annulus_rings`] picks a ring count for which `Seams` applies.
pub const fn annulus_plan(first: usize, second: usize, rings: usize) -> AnnulusPlan {
    let d = first.abs_diff(second);
    let strips = rings.saturating_add(1);
    if d == 0 {
        AnnulusPlan::Regular
    } else if d.is_multiple_of(strips) && (d / strips <= ANNULUS_MAX_SEAMS || rings == 0) {
        AnnulusPlan::Seams { seams: d / strips }
    } else {
        AnnulusPlan::Transition
    }
}

/// A ring count near `target` for loops of `first` and `second` points whose
/// [`annulus_plan`] has no irregular interior vertex: `target` itself for equal counts;
/// otherwise the ring count whose strip count divides the difference, with at most
/// [`ANNULUS_MAX_SEAMS`] seams a strip, nearest to `target + 1` strips by ratio, if one is
/// within a factor of 1.5 (`target` otherwise, a [`AnnulusPlan::Transition`]).
pub fn annulus_rings(first: usize, second: usize, target: usize) -> usize {
    let d = first.abs_diff(second);
    if d == 0 {
        return target;
    }
    let want = (target + 1) as f64;
    let mut best: Option<(f64, usize)> = None;
    for strips in 1..=d {
        if !d.is_multiple_of(strips) || d / strips > ANNULUS_MAX_SEAMS {
            continue;
        }
        let off = libm::fabs(libm::log(strips as f64 / want));
        if off <= libm::log(1.5) && best.is_none_or(|(b, _)| off < b) {
            best = Some((off, strips));
        }
    }
    match best {
        Some((_, strips)) => strips - 1,
        None => target,
    }
}

/// `(vertices, faces)` of the mesh [`annulus`] builds for loops of `first` and `second`
/// points and `rings` interior rings (zero if a loop has fewer than 3 points): with
/// `n_s <= n_l` the two counts and `S = rings + 1` strips,
///
/// * equal counts: `(n (rings + 2), 2 n (rings + 1))`;
/// * [`AnnulusPlan::Seams`] (`q` seams): rings of `n_s + q k` points, `k = 0..=S`;
/// * [`AnnulusPlan::Transition`]: `n_s + n_l (rings + 1)` vertices, `n_s + n_l (2 rings + 1)`
///   faces.
pub const fn annulus_size(first: usize, second: usize, rings: usize) -> (usize, usize) {
    if first < 3 || second < 3 {
        return (0, 0);
    }
    let ns = if first < second { first } else { second };
    let nl = if first < second { second } else { first };
    let strips = rings.saturating_add(1);
    match annulus_plan(first, second, rings) {
        AnnulusPlan::Regular => (
            ns.saturating_mul(rings.saturating_add(2)),
            ns.saturating_mul(2).saturating_mul(strips),
        ),
        AnnulusPlan::Seams { seams } => {
            let mut v = 0usize;
            let mut f = 0usize;
            let mut k = 0;
            while k <= strips {
                let c = ns.saturating_add(seams.saturating_mul(k));
                v = v.saturating_add(c);
                if k < strips {
                    f = f.saturating_add(c.saturating_mul(2)).saturating_add(seams);
                }
                k += 1;
            }
            (v, f)
        }
        AnnulusPlan::Transition => (
            ns.saturating_add(nl.saturating_mul(strips)),
            ns.saturating_add(nl.saturating_mul(rings.saturating_mul(2).saturating_add(1))),
        ),
    }
}

fn check_capacity(
    vertices: usize,
    faces: usize,
    positions: usize,
    face_buf: usize,
) -> Result<(), BoundaryError> {
    if positions < vertices {
        return Err(BoundaryError::Capacity {
            buffer: Buffer::Positions,
            needed: vertices,
            provided: positions,
        });
    }
    if face_buf < faces {
        return Err(BoundaryError::Capacity {
            buffer: Buffer::Faces,
            needed: faces,
            provided: face_buf,
        });
    }
    if vertices >= u32::MAX as usize {
        return Err(BoundaryError::Capacity {
            buffer: Buffer::Positions,
            needed: vertices,
            provided: u32::MAX as usize,
        });
    }
    Ok(())
}

/// Finite coordinates, no zero-length edge. `first` is the mesh number of point 0.
fn check_loop<T: Scalar>(pts: &[Vec3<T>], first: usize) -> Result<(), BoundaryError> {
    let n = pts.len();
    let mut big = T::ZERO;
    for (i, p) in pts.iter().enumerate() {
        for &x in p {
            if !x.is_finite() {
                return Err(BoundaryError::NonFinite {
                    point: (first + i) as u32,
                });
            }
            if x.abs() > big {
                big = x.abs();
            }
        }
    }
    // Points closer than a few units in the last place of the coordinates coincide.
    let tol = T::from_f64(4.0) * T::EPSILON * big;
    for i in 0..n {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let e = sub(pts[j], pts[i]);
        if e[0].abs() <= tol && e[1].abs() <= tol && e[2].abs() <= tol {
            let point = if j == 0 { n - 1 } else { j };
            return Err(BoundaryError::Degenerate {
                point: (first + point) as u32,
            });
        }
    }
    Ok(())
}

/// The loop's centre `c` and unit normal `N` (along its vector area).
struct Frame<T> {
    centre: Vec3<T>,
    normal: Vec3<T>,
}

fn frame<T: Scalar>(pts: &[Vec3<T>]) -> Result<Frame<T>, BoundaryError> {
    let n = pts.len();
    let mut mean = [T::ZERO; 3];
    for &p in pts {
        mean = add(mean, p);
    }
    mean = scale(T::ONE / T::from_usize(n), mean);
    let q = |i: usize| sub(pts[i % n], mean);
    let mut va = [T::ZERO; 3];
    let mut mag = T::ZERO;
    for i in 0..n {
        let (a, b) = (q(i), q(i + 1));
        va = add(va, cross(a, b));
        mag += norm(a) * norm(b);
    }
    let len = norm(va);
    if !len.is_finite() || len <= T::from_f64(64.0) * T::EPSILON * mag {
        return Err(BoundaryError::ZeroArea);
    }
    let normal = scale(T::ONE / len, va);
    // Area centroid of the projected polygon (a fan of triangles from the mean).
    let mut acc = [T::ZERO; 3];
    let mut area = T::ZERO;
    for i in 0..n {
        let (a, b) = (q(i), q(i + 1));
        let w = dot(cross(a, b), normal);
        area += w;
        acc = add(acc, scale(w, add(a, b)));
    }
    let cen = scale(T::ONE / (T::from_f64(3.0) * area), acc);
    let cen = sub(cen, scale(dot(cen, normal), normal));
    Ok(Frame {
        centre: add(mean, cen),
        normal,
    })
}

/// Appends one strip joining an outer ring (`a` points from `outer`) to an inner ring
/// (`b` points from `inner`) to `faces[*nf..]`. `halving`: the inner ring keeps the
/// outer ring's phase; otherwise `a == b` and it is turned by half a spacing. The inner
/// ring's point `j` in the strip is its stored point `(j + inner_shift) % b` (the
/// annulus's last strip, whose turns add up to `inner_shift` points).
///
/// Triangles follow the angular order of edge midpoints: outer edge `i` at
/// `(2 i + 1) / (2 a)`, inner edge `j` at `(2 j + 1) / (2 b)` (halving) or `(j + 1) / a`
/// (regular), in turns from the outer ring's phase; ties go to the outer edge.
fn strip(
    faces: &mut [[u32; 3]],
    nf: &mut usize,
    outer: usize,
    a: usize,
    inner: usize,
    b: usize,
    halving: bool,
    inner_shift: usize,
) {
    let key_outer = |i: usize| -> u128 {
        if halving {
            (2 * i as u128 + 1) * b as u128
        } else {
            2 * i as u128 + 1
        }
    };
    let key_inner = |j: usize| -> u128 {
        if halving {
            (2 * j as u128 + 1) * a as u128
        } else {
            2 * j as u128 + 2
        }
    };
    let o = |i: usize| (outer + i % a) as u32;
    let p = |j: usize| (inner + (j + inner_shift) % b) as u32;
    let (mut i, mut j) = (0, 0);
    while i < a || j < b {
        if j == b || (i < a && key_outer(i) <= key_inner(j)) {
            faces[*nf] = [o(i), o(i + 1), p(j)];
            i += 1;
        } else {
            faces[*nf] = [p(j), o(i), p(j + 1)];
            j += 1;
        }
        *nf += 1;
    }
}

/// Rejects a face with `sin(angle) <= 16 eps` between its edges at vertex 0, or (when
/// `normal` is given) a non-positive projected area along `normal`.
fn check_faces<T: Scalar>(
    positions: &[Vec3<T>],
    faces: &[[u32; 3]],
    normal: Option<Vec3<T>>,
) -> Result<(), BoundaryError> {
    let tol = T::from_f64(16.0) * T::EPSILON;
    let tol2 = tol * tol;
    for (f, tri) in faces.iter().enumerate() {
        let p0 = positions[tri[0] as usize];
        let e1 = sub(positions[tri[1] as usize], p0);
        let e2 = sub(positions[tri[2] as usize], p0);
        let x = cross(e1, e2);
        let bound = tol2 * dot(e1, e1) * dot(e2, e2);
        let ok = match normal {
            Some(nrm) => {
                let a = dot(x, nrm);
                a > T::ZERO && a * a > bound
            }
            None => dot(x, x) > bound,
        };
        if !ok {
            return Err(BoundaryError::Folded { face: f as u32 });
        }
    }
    Ok(())
}

/// Builds a disk-like control mesh spanning the closed loop `boundary` (cubic B-spline
/// control points, not repeating the first point at the end) into `positions` and
/// `faces`, which must hold at least [`disk_size`]`(boundary.len())` elements.
///
/// Vertices `0..n` are the boundary points in the given order; the loop should run
/// counter-clockwise seen from the side the normals are to point to (faces are
/// counter-clockwise from there). See the [module documentation](self) for the scheme.
/// Errors: [`BoundaryError::TooFewPoints`], [`BoundaryError::Capacity`],
/// [`BoundaryError::NonFinite`], [`BoundaryError::Degenerate`],
/// [`BoundaryError::ZeroArea`], and [`BoundaryError::Folded`] when the loop is not
/// star-shaped enough for the interpolation (then a user control mesh is needed).
/// On error, the buffers' contents are unspecified.
pub fn disk<T: Scalar>(
    boundary: &[Vec3<T>],
    positions: &mut [Vec3<T>],
    faces: &mut [[u32; 3]],
) -> Result<Built, BoundaryError> {
    let n = boundary.len();
    if n < 3 {
        return Err(BoundaryError::TooFewPoints);
    }
    let (vertices, face_count) = disk_size(n);
    check_capacity(vertices, face_count, positions.len(), faces.len())?;
    check_loop(boundary, 0)?;
    let fr = frame(boundary)?;
    let (c, nrm) = (fr.centre, fr.normal);

    // The map from the parameter disk: ring radius `r`, angle `phi` in turns.
    let place = |r: f64, phi: f64| -> Vec3<T> {
        let u = phi - libm::floor(phi);
        let t = u * n as f64;
        let fl = libm::floor(t);
        let i = (fl as usize) % n;
        let j = if i + 1 == n { 0 } else { i + 1 };
        let f = T::from_f64(t - fl);
        let b = add(boundary[i], scale(f, sub(boundary[j], boundary[i])));
        let d = sub(b, c);
        let h = dot(d, nrm);
        let r = T::from_f64(r);
        add(add(c, scale(r, d)), scale((r * r - r) * h, nrm))
    };

    positions[..n].copy_from_slice(boundary);
    let sqrt3_pi = libm::sqrt(3.0) * core::f64::consts::PI;
    let mut nv = n;
    let mut nf = 0;
    let mut base = 0;
    let mut phase = 0.0f64;
    let mut lambda = 0.0f64; // -ln r
    let mut s = Rings::new(n);
    loop {
        let a = s.count;
        let step = s.step();
        let closing = matches!(s.advance().step(), Step::Fan | Step::Triangle);
        let b = match step {
            Step::Regular => {
                phase += 0.5 / a as f64;
                if closing {
                    // Only for n <= 8, from the boundary: radii maximizing the smallest
                    // angle of a regular n-gon's mesh.
                    lambda = -libm::log(CLOSING_RADIUS[a.min(8) - 3]);
                } else {
                    lambda += sqrt3_pi / a as f64;
                }
                a
            }
            Step::Halve => {
                let b = a.div_ceil(2);
                let k = if closing { CLOSING_HALVING_STEP } else { 1.0 };
                lambda += k * 2.0 * core::f64::consts::PI / a as f64;
                b
            }
            Step::Fan => {
                positions[nv] = c;
                for j in 0..a {
                    let k = if j + 1 == a { 0 } else { j + 1 };
                    faces[nf] = [(base + j) as u32, (base + k) as u32, nv as u32];
                    nf += 1;
                }
                nv += 1;
                break;
            }
            Step::Triangle => {
                faces[nf] = [base as u32, base as u32 + 1, base as u32 + 2];
                nf += 1;
                break;
            }
        };
        let r = libm::exp(-lambda);
        for j in 0..b {
            positions[nv + j] = place(r, phase + j as f64 / b as f64);
        }
        strip(faces, &mut nf, base, a, nv, b, step == Step::Halve, 0);
        base = nv;
        nv += b;
        s = s.advance();
    }
    check_faces(&positions[..nv], &faces[..nf], Some(nrm))?;
    Ok(Built {
        vertices: nv,
        faces: nf,
        boundary: n,
    })
}

/// The point at fractional index `t` of a closed polygon (linear between its points).
fn along<T: Scalar>(pts: &[Vec3<T>], t: f64) -> Vec3<T> {
    let n = pts.len();
    let fl = libm::floor(t);
    let i = (fl as i64).rem_euclid(n as i64) as usize;
    let j = if i + 1 == n { 0 } else { i + 1 };
    let a = pts[i];
    add(a, scale(T::from_f64(t - fl), sub(pts[j], a)))
}

/// Where ring `k` of `levels` rows sits between the two loops (0: the first, 1: the
/// second): the cosine rule, rows finer next to the loops.
fn ring_parameter(k: usize, levels: usize) -> f64 {
    0.5 - 0.5 * libm::cos(core::f64::consts::PI * k as f64 / levels as f64)
}

/// How far the rows of an annulus turn (in point spacings): each row by
/// [`conjugate_row_shift`] of its rise over its spacing (measured on the straight lines
/// between corresponding points), so that the lattice edges leaving every ring are
/// conjugate for a surface whose second fundamental form is `k (dt^2 - dm^2)` along and
/// across the loops (a minimal surface of revolution; for other annuli an estimate). The
/// rows between the first and the last share a correction that makes the turns add up to
/// a whole number of points, because the second loop's points are fixed: the last strip
/// joins them shifted by that number.
struct RowTurns {
    gap: f64,
    spacing_first: f64,
    spacing_second: f64,
    levels: usize,
    correction: f64,
    total: usize,
}

impl RowTurns {
    fn new<T: Scalar>(first: &[Vec3<T>], second: &[Vec3<T>], levels: usize) -> Self {
        let n = first.len();
        let f = |p: Vec3<T>| [p[0].to_f64(), p[1].to_f64(), p[2].to_f64()];
        let dist = |a: [f64; 3], b: [f64; 3]| {
            let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            libm::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        };
        let (mut gap, mut s1, mut s2) = (0.0, 0.0, 0.0);
        for j in 0..n {
            let k = if j + 1 == n { 0 } else { j + 1 };
            gap += dist(f(first[j]), f(second[j]));
            s1 += dist(f(first[j]), f(first[k]));
            s2 += dist(f(second[j]), f(second[k]));
        }
        let mut turns = RowTurns {
            gap: gap / n as f64,
            spacing_first: s1 / n as f64,
            spacing_second: s2 / n as f64,
            levels,
            correction: 0.0,
            total: 0,
        };
        let ideal: f64 = (0..levels).map(|k| turns.row(k)).sum();
        let total = libm::round(ideal);
        turns.correction = if levels >= 3 {
            (total - ideal) / (levels - 2) as f64
        } else {
            (total - ideal) / levels as f64
        };
        turns.total = total as usize;
        turns
    }

    /// The conjugate turn of row `k` (between rings `k` and `k + 1`).
    fn row(&self, k: usize) -> f64 {
        let (t0, t1) = (
            ring_parameter(k, self.levels),
            ring_parameter(k + 1, self.levels),
        );
        let spacing =
            self.spacing_first + (self.spacing_second - self.spacing_first) * 0.5 * (t0 + t1);
        conjugate_row_shift(self.gap * (t1 - t0) / spacing)
    }

    /// The turn of row `k` with its share of the correction.
    fn corrected(&self, k: usize) -> f64 {
        let boundary_row = k == 0 || k + 1 == self.levels;
        if boundary_row && self.levels >= 3 {
            self.row(k)
        } else {
            self.row(k) + self.correction
        }
    }
}

/// Builds an annulus spanning two closed loops into `positions` and `faces`, which must
/// hold at least [`annulus_size`]`(first, second, rings)` elements.
///
/// Vertices `0..n_1` are `outer_or_first`, the last `n_2` are `second`, both in the given
/// order; `rings` interior rings lie between them (`rings = 0` joins the loops by one
/// strip), spaced by the cosine rule (finer next to the loops). Both loops run the same
/// way round and start at about the same place: point 0 of each, and points at the same
/// fraction of their count, are joined. Face normals follow `(first loop's direction) x
/// (toward the second loop)`: for coaxial loops both counter-clockwise seen from `+z`,
/// the first below (a catenoid), normals point away from the axis; for concentric loops
/// in a plane, both counter-clockwise, the outer one first, normals point to `+z`.
///
/// **Equal counts** ([`AnnulusPlan::Regular`]): each ring interpolates linearly between
/// corresponding points, turned along the loops so that the lattice edges leaving every
/// ring are conjugate directions of a minimal surface of revolution (see
/// [`conjugate_row_shift`]; the last strip joins the second loop shifted by the whole
/// number of points the turns add up to). That removes most of the boundary layer the
/// crease rules leave: two coaxial rings of 64 points at distance 1 (a catenoid) come
/// within 1.2e-5 of the exact surface at level 0 and 1.9e-6 at level 1, against 3.3e-5
/// and 7.6e-5 with rows that are not turned.
///
/// **Unequal counts**, `n_s < n_l` points, difference `d`: see [`annulus_plan`].
/// [`AnnulusPlan::Seams`] grows every strip by `q = d / (rings + 1)` points along `q`
/// seams that run from loop to loop, each strip a row of lattice trapezoids, so no
/// interior vertex is irregular; the seams start at the smaller loop's points nearest
/// `s n_s / q` and the rings' points are spaced evenly between them, at fractions of the
/// loops interpolated from one loop's spacing to the other's. [`AnnulusPlan::Transition`]
/// puts all `d` seams in the strip beside the smaller loop and joins the ring it ends on to
/// the larger loop as equal counts are joined (turned rows). Rows are not turned where
/// they have seams.
///
/// Errors: [`BoundaryError::TooFewPoints`], [`BoundaryError::Capacity`],
/// [`BoundaryError::NonFinite`], [`BoundaryError::Degenerate`] (points numbered as mesh
/// vertices), and [`BoundaryError::Folded`] for a zero-area triangle (e.g. corresponding
/// points that coincide).
pub fn annulus<T: Scalar>(
    outer_or_first: &[Vec3<T>],
    second: &[Vec3<T>],
    rings: usize,
    positions: &mut [Vec3<T>],
    faces: &mut [[u32; 3]],
) -> Result<Built, BoundaryError> {
    let (n1, n2) = (outer_or_first.len(), second.len());
    if n1 < 3 || n2 < 3 {
        return Err(BoundaryError::TooFewPoints);
    }
    let (vertices, face_count) = annulus_size(n1, n2, rings);
    check_capacity(vertices, face_count, positions.len(), faces.len())?;
    check_loop(outer_or_first, 0)?;
    check_loop(second, vertices - n2)?;
    let nf = match annulus_plan(n1, n2, rings) {
        AnnulusPlan::Regular => {
            let n = n1;
            positions[..n].copy_from_slice(outer_or_first);
            let total = equal_rows(
                outer_or_first,
                second,
                rings,
                &mut positions[n..(rings + 1) * n],
            );
            positions[(rings + 1) * n..vertices].copy_from_slice(second);
            let mut nf = 0;
            equal_strips(faces, &mut nf, 0, n, rings + 1, total);
            nf
        }
        AnnulusPlan::Seams { seams } => {
            seam_annulus(outer_or_first, second, rings + 1, seams, positions, faces)
        }
        AnnulusPlan::Transition => {
            transition_annulus(outer_or_first, second, rings, positions, faces)
        }
    };
    check_faces(&positions[..vertices], &faces[..nf], None)?;
    Ok(Built {
        vertices,
        faces: nf,
        boundary: n1 + n2,
    })
}

/// The interior rings (`rings` of `n` points, into `rows`) of an annulus of equal counts,
/// turned to be conjugate; returns the whole number of points the turns add up to.
fn equal_rows<T: Scalar>(
    first: &[Vec3<T>],
    second: &[Vec3<T>],
    rings: usize,
    rows: &mut [Vec3<T>],
) -> usize {
    let n = first.len();
    let levels = rings + 1;
    let turns = RowTurns::new(first, second, levels);
    let mut turn = 0.0;
    for k in 1..levels {
        turn += turns.corrected(k - 1);
        let row = &mut rows[(k - 1) * n..k * n];
        let t = T::from_f64(ring_parameter(k, levels));
        for (j, p) in row.iter_mut().enumerate() {
            let a = along(first, j as f64 + turn);
            let b = along(second, j as f64 + turn);
            *p = add(a, scale(t, sub(b, a)));
        }
    }
    turns.total
}

/// The `levels` regular strips of an annulus of equal counts `n` whose rows start at
/// vertex `base`, the last joined with the rows' `total` turn.
fn equal_strips(
    faces: &mut [[u32; 3]],
    nf: &mut usize,
    base: usize,
    n: usize,
    levels: usize,
    total: usize,
) {
    for k in 0..levels {
        let shift = if k + 1 == levels { total % n } else { 0 };
        strip(
            faces,
            nf,
            base + k * n,
            n,
            base + (k + 1) * n,
            n,
            false,
            shift,
        );
    }
}

/// Appends a growing strip: an inner ring of `a` points at vertex `inner` to an outer ring
/// of `a + seams` at `outer`. Inner point `i` is the apex of one outer edge, and of one
/// more for every seam at it (`seam_at(s)`: the inner point of seam `s`, non-decreasing
/// in `s`); between the two, the outer ring has a point on only two faces of the strip.
/// Each inner edge's apex is the outer point after its start's outer edges. `flip`
/// reverses every face (the outer ring is on the first loop's side).
#[allow(clippy::too_many_arguments)]
fn growing_strip(
    faces: &mut [[u32; 3]],
    nf: &mut usize,
    inner: usize,
    a: usize,
    outer: usize,
    seams: usize,
    seam_at: impl Fn(usize) -> usize,
    flip: bool,
) {
    let b = a + seams;
    let i_ = |i: usize| (inner + i % a) as u32;
    let o_ = |o: usize| (outer + o % b) as u32;
    let mut emit = |f: [u32; 3]| {
        faces[*nf] = if flip { [f[0], f[2], f[1]] } else { f };
        *nf += 1;
    };
    let mut o = 0;
    let mut s = 0;
    for i in 0..a {
        emit([o_(o), i_(i), o_(o + 1)]);
        o += 1;
        while s < seams && seam_at(s) == i {
            emit([o_(o), i_(i), o_(o + 1)]);
            o += 1;
            s += 1;
        }
        emit([i_(i), i_(i + 1), o_(o)]);
    }
}

/// The smaller loop's point where seam `s` of `seams` starts (nearest `s n / seams`).
fn seam_start(s: usize, n: usize, seams: usize) -> usize {
    (2 * s * n + seams) / (2 * seams)
}

/// Ring `k` of an annulus's rows, numbered from the smaller loop, as a vertex range of
/// the mesh: rows are stored from the first loop to the second.
struct Rows {
    /// Points of row `k` from the smaller loop, `count(k)`.
    small: usize,
    growth: usize,
    /// The first row's growth (a transition) instead of `growth` per row.
    transition: bool,
    large: usize,
    strips: usize,
    /// The smaller loop is the second.
    reversed: bool,
}

impl Rows {
    fn count(&self, k: usize) -> usize {
        if self.transition {
            if k == 0 {
                self.small
            } else {
                self.large
            }
        } else {
            self.small + self.growth * k
        }
    }

    /// First vertex of row `k` (from the smaller loop).
    fn base(&self, k: usize) -> usize {
        let r = if self.reversed { self.strips - k } else { k };
        // Rows 0..r in storage order.
        (0..r)
            .map(|q| self.count(if self.reversed { self.strips - q } else { q }))
            .sum()
    }
}

/// The smaller loop, the larger, and whether the smaller is the second.
fn by_size<'a, T>(
    first: &'a [Vec3<T>],
    second: &'a [Vec3<T>],
) -> (&'a [Vec3<T>], &'a [Vec3<T>], bool) {
    if second.len() < first.len() {
        (second, first, true)
    } else {
        (first, second, false)
    }
}

/// [`AnnulusPlan::Seams`]: `strips` strips each growing by `seams`; returns the faces.
fn seam_annulus<T: Scalar>(
    first: &[Vec3<T>],
    second: &[Vec3<T>],
    strips: usize,
    seams: usize,
    positions: &mut [Vec3<T>],
    faces: &mut [[u32; 3]],
) -> usize {
    let (small, large, reversed) = by_size(first, second);
    let (ns, nl) = (small.len(), large.len());
    let rows = Rows {
        small: ns,
        growth: seams,
        transition: false,
        large: nl,
        strips,
        reversed,
    };
    // Seam `s` meets row `k` at its point `start + (s + 1) k`.
    let seam_point = |s: usize, k: usize| seam_start(s, ns, seams) + (s + 1) * k;
    for k in 0..=strips {
        let base = rows.base(k);
        let c = rows.count(k);
        if k == 0 {
            positions[base..base + c].copy_from_slice(small);
            continue;
        }
        if k == strips {
            positions[base..base + c].copy_from_slice(large);
            continue;
        }
        let tau = ring_parameter(k, strips);
        // Seam `s` at the fraction of the loops interpolated between its two ends.
        let angle = |s: usize| -> f64 {
            let a0 = seam_start(s, ns, seams) as f64 / ns as f64;
            let a1 = seam_point(s, strips) as f64 / nl as f64;
            a0 + (a1 - a0) * tau
        };
        let t = T::from_f64(tau);
        let mut s = 0;
        for x in 0..c {
            // The seam before x (the last one, turned back a whole turn, before seam 0).
            while s < seams && seam_point(s, k) <= x {
                s += 1;
            }
            let (x0, a0, x1, a1) = if s == 0 {
                let l = seams - 1;
                (
                    seam_point(l, k) as f64 - c as f64,
                    angle(l) - 1.0,
                    seam_point(0, k) as f64,
                    angle(0),
                )
            } else if s == seams {
                (
                    seam_point(s - 1, k) as f64,
                    angle(s - 1),
                    (seam_point(0, k) + c) as f64,
                    angle(0) + 1.0,
                )
            } else {
                (
                    seam_point(s - 1, k) as f64,
                    angle(s - 1),
                    seam_point(s, k) as f64,
                    angle(s),
                )
            };
            let phi = a0 + (a1 - a0) * (x as f64 - x0) / (x1 - x0);
            let phi = phi - libm::floor(phi);
            let p = along(small, phi * ns as f64);
            let q = along(large, phi * nl as f64);
            positions[base + x] = add(p, scale(t, sub(q, p)));
        }
    }
    let mut nf = 0;
    for k in 0..strips {
        growing_strip(
            faces,
            &mut nf,
            rows.base(k),
            rows.count(k),
            rows.base(k + 1),
            seams,
            |s| seam_point(s, k),
            reversed,
        );
    }
    nf
}

/// [`AnnulusPlan::Transition`]: a strip growing by the whole difference beside the smaller
/// loop, then `rings` regular strips; returns the faces.
fn transition_annulus<T: Scalar>(
    first: &[Vec3<T>],
    second: &[Vec3<T>],
    rings: usize,
    positions: &mut [Vec3<T>],
    faces: &mut [[u32; 3]],
) -> usize {
    let (small, large, reversed) = by_size(first, second);
    let (ns, nl) = (small.len(), large.len());
    let d = nl - ns;
    let strips = rings + 1;
    let rows = Rows {
        small: ns,
        growth: d,
        transition: true,
        large: nl,
        strips,
        reversed,
    };
    // Ring 1 (from the smaller loop), point x at the larger loop's fraction x / n_l.
    let (b0, b1) = (rows.base(0), rows.base(1));
    positions[b0..b0 + ns].copy_from_slice(small);
    let t = T::from_f64(ring_parameter(1, strips));
    for x in 0..nl {
        let phi = x as f64 / nl as f64;
        let p = along(small, phi * ns as f64);
        let q = along(large, x as f64);
        positions[b1 + x] = add(p, scale(t, sub(q, p)));
    }
    // Rings 2.. and the larger loop: an annulus of equal counts from ring 1.
    let mut nf = 0;
    if reversed {
        // Storage: the larger loop, rings strips-1 .. 2, ring 1, the smaller loop.
        let (head, tail) = positions.split_at_mut(b1);
        head[..nl].copy_from_slice(large);
        let total = equal_rows(large, &tail[..nl], rings - 1, &mut head[nl..]);
        equal_strips(faces, &mut nf, 0, nl, rings, total);
    } else {
        let (head, tail) = positions.split_at_mut(b1 + nl);
        let ring1 = &head[b1..];
        let total = equal_rows(ring1, large, rings - 1, &mut tail[..(rings - 1) * nl]);
        tail[(rings - 1) * nl..rings * nl].copy_from_slice(large);
        equal_strips(faces, &mut nf, b1, nl, rings, total);
    }
    growing_strip(
        faces,
        &mut nf,
        b0,
        ns,
        b1,
        d,
        |s| seam_start(s, ns, d),
        reversed,
    );
    nf
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::mesh::{ControlMesh, MeshLayout, TagOptions};
    use crate::rules::VertexTag;
    use crate::scalar::normalize;
    use std::vec;
    use std::vec::Vec;

    #[test]
    fn conjugate_row_shift_makes_the_row_edges_conjugate() {
        for rise in [0.0, 0.1, 0.5, 0.87, 1.0, 3.0] {
            let s = conjugate_row_shift(rise);
            // a = (s, rise), b = (s - 1, rise); II = dt^2 - dm^2.
            let ii = s * (s - 1.0) - rise * rise;
            assert!(ii.abs() < 1e-12, "rise {rise}: shift {s}, II(a, b) = {ii}");
            assert!(s >= 1.0, "rise {rise}: shift {s}");
        }
    }

    fn circle(n: usize) -> Vec<Vec3<f64>> {
        ellipse(n, 1.0, 1.0)
    }

    fn ellipse(n: usize, a: f64, b: f64) -> Vec<Vec3<f64>> {
        (0..n)
            .map(|i| {
                let t = 2.0 * core::f64::consts::PI * i as f64 / n as f64;
                [a * t.cos(), b * t.sin(), 0.0]
            })
            .collect()
    }

    fn saddle(n: usize) -> Vec<Vec3<f64>> {
        (0..n)
            .map(|i| {
                let t = 2.0 * core::f64::consts::PI * i as f64 / n as f64;
                [t.cos(), t.sin(), 0.3 * (2.0 * t).cos()]
            })
            .collect()
    }

    /// Star-shaped, non-convex: `r = 1 + 0.3 cos 5t`.
    fn star(n: usize) -> Vec<Vec3<f64>> {
        (0..n)
            .map(|i| {
                let t = 2.0 * core::f64::consts::PI * i as f64 / n as f64;
                let r = 1.0 + 0.3 * (5.0 * t).cos();
                [r * t.cos(), r * t.sin(), 0.0]
            })
            .collect()
    }

    fn build_disk(b: &[Vec3<f64>]) -> (Vec<Vec3<f64>>, Vec<[u32; 3]>) {
        let (nv, nf) = disk_size(b.len());
        let mut pos = vec![[0.0; 3]; nv];
        let mut faces = vec![[0u32; 3]; nf];
        let built = disk(b, &mut pos, &mut faces).unwrap();
        assert_eq!(
            built,
            Built {
                vertices: nv,
                faces: nf,
                boundary: b.len()
            }
        );
        (pos, faces)
    }

    fn min_angle_deg(pos: &[Vec3<f64>], faces: &[[u32; 3]]) -> f64 {
        let mut min = 180.0f64;
        for tri in faces {
            for k in 0..3 {
                let p = |i: usize| pos[tri[(k + i) % 3] as usize];
                let (e1, e2) = (sub(p(1), p(0)), sub(p(2), p(0)));
                min = min.min(libm::atan2(norm(cross(e1, e2)), dot(e1, e2)).to_degrees());
            }
        }
        min
    }

    #[derive(Debug, Default)]
    struct Stats {
        valence: [usize; 17],
        /// Faces per boundary vertex.
        boundary_faces: [usize; 17],
        /// Evaluated points (not singular) whose limit normal faces the `z` axis.
        facing_axis: usize,
        min_angle_deg: f64,
        irregular: usize,
    }

    /// Validates with `ControlMesh::new`, checks the boundary (Crease, 3 faces), interior
    /// valences in `lo..=hi`, positive projected areas along `normal` (if given), evaluates
    /// every face. Returns valence statistics.
    fn check<T: Scalar>(
        pos: &mut [Vec3<T>],
        faces: &[[u32; 3]],
        boundary: &[usize],
        lo: usize,
        hi: usize,
        normal: Option<Vec3<f64>>,
    ) -> Stats {
        check_with(pos, faces, boundary, lo, hi, normal, &[3])
    }

    /// [`check`] with the faces a boundary vertex may have.
    fn check_with<T: Scalar>(
        pos: &mut [Vec3<T>],
        faces: &[[u32; 3]],
        boundary: &[usize],
        lo: usize,
        hi: usize,
        normal: Option<Vec3<f64>>,
        boundary_faces: &[usize],
    ) -> Stats {
        let mut st = Stats::default();
        let to64 = |p: Vec3<T>| [p[0].to_f64(), p[1].to_f64(), p[2].to_f64()];
        for tri in faces {
            let p: Vec<Vec3<f64>> = tri.iter().map(|&i| to64(pos[i as usize])).collect();
            if let Some(nrm) = normal {
                let a = dot(cross(sub(p[1], p[0]), sub(p[2], p[0])), nrm);
                assert!(a > 0.0, "face {tri:?} has projected area {a}");
            }
        }
        let p64: Vec<Vec3<f64>> = pos.iter().map(|&p| to64(p)).collect();
        st.min_angle_deg = min_angle_deg(&p64, faces);
        let layout = MeshLayout::new(pos.len(), faces.len());
        let mut words = vec![0u32; layout.words()];
        let mut bytes = vec![0u8; layout.bytes()];
        let mut scalars = vec![T::ZERO; layout.scalars()];
        let mesh = ControlMesh::new(
            pos,
            faces,
            &mut words,
            &mut bytes,
            &mut scalars,
            &TagOptions::default(),
        )
        .unwrap();
        for v in 0..mesh.vertex_count() as u32 {
            let count = mesh.for_each_outgoing(v, |_, _| {});
            if boundary.contains(&(v as usize)) {
                assert!(mesh.is_boundary_vertex(v), "vertex {v}");
                assert_eq!(mesh.tag(v), VertexTag::Crease, "vertex {v}");
                assert!(
                    boundary_faces.contains(&count),
                    "boundary vertex {v} has {count} faces"
                );
                st.boundary_faces[count] += 1;
            } else {
                assert!(!mesh.is_boundary_vertex(v), "vertex {v}");
                assert_eq!(mesh.tag(v), VertexTag::Smooth, "vertex {v}");
                assert!(
                    (lo..=hi).contains(&count),
                    "interior vertex {v} has valence {count}"
                );
                st.valence[count] += 1;
                if count != 6 {
                    st.irregular += 1;
                }
            }
        }
        let third = T::from_f64(1.0 / 3.0);
        for f in 0..mesh.face_count() {
            for (u, v) in [
                (third, third),
                (T::ZERO, T::ZERO),
                (T::from_f64(0.5), T::ZERO),
            ] {
                let lp = crate::evaluate(&mesh, f, u, v).unwrap();
                let ok = lp
                    .position
                    .iter()
                    .chain(&lp.du)
                    .chain(&lp.dv)
                    .all(|x| x.is_finite());
                assert!(ok, "face {f} at ({u:?}, {v:?}): {lp:?}");
                if let (Some(nrm), false) = (normal, lp.singular) {
                    let d = dot(to64(lp.normal()), nrm);
                    assert!(d > 0.0, "face {f}: limit normal against the loop's normal");
                }
                let radial = [lp.position[0].to_f64(), lp.position[1].to_f64(), 0.0];
                if !lp.singular && dot(to64(lp.normal()), radial) <= 0.0 {
                    st.facing_axis += 1;
                }
            }
        }
        st
    }

    fn check_disk(b: &[Vec3<f64>]) -> Stats {
        let (mut pos, faces) = build_disk(b);
        let nrm = normalize((0..b.len()).fold([0.0; 3], |acc, i| {
            add(acc, cross(b[i], b[(i + 1) % b.len()]))
        }));
        let boundary: Vec<usize> = (0..b.len()).collect();
        check(&mut pos, &faces, &boundary, 4, 8, Some(nrm))
    }

    #[test]
    fn disk_sizes_are_exact_and_euler() {
        for n in 3..2100 {
            let (v, f) = disk_size(n);
            // A disk: V - E + F = 1 with 2 E = 3 F + n.
            assert_eq!(3 * f + n, 2 * (v + f - 1), "n = {n}");
            assert!(v <= 12 * n + 10, "n = {n}: {v} vertices");
        }
        assert_eq!(disk_size(2), (0, 0));
        assert_eq!(disk_size(3), (6, 7));
        assert_eq!(disk_size(4), (9, 12));
        const SIZE: (usize, usize) = disk_size(64);
        assert!(SIZE.0 > 128);
    }

    #[test]
    fn disks_of_circles_validate_and_evaluate() {
        for n in [
            3, 4, 5, 6, 7, 8, 9, 12, 16, 17, 20, 27, 28, 33, 64, 100, 127, 512,
        ] {
            let st = check_disk(&circle(n));
            assert!(st.min_angle_deg > 10.0, "n = {n}: {st:?}");
        }
    }

    #[test]
    fn many_counts_validate() {
        for n in (3..300).chain([1023, 1024, 2049, 4096]) {
            let b = circle(n);
            let (mut pos, faces) = build_disk(&b);
            let layout = MeshLayout::new(pos.len(), faces.len());
            let mut words = vec![0u32; layout.words()];
            let mut bytes = vec![0u8; layout.bytes()];
            let mut scalars = vec![0.0f64; layout.scalars()];
            let mesh = ControlMesh::new(
                &mut pos,
                &faces,
                &mut words,
                &mut bytes,
                &mut scalars,
                &TagOptions::default(),
            )
            .unwrap();
            for v in 0..mesh.vertex_count() as u32 {
                let c = mesh.for_each_outgoing(v, |_, _| {});
                if (v as usize) < n {
                    assert_eq!(c, 3, "n = {n}, vertex {v}");
                } else {
                    assert!((4..=8).contains(&c), "n = {n}, vertex {v}: valence {c}");
                }
            }
        }
    }

    #[test]
    fn triangle_shapes_on_circles() {
        for n in (3..200).chain([255, 256, 257, 511, 512, 513, 1000]) {
            let (pos, faces) = build_disk(&circle(n));
            let min = min_angle_deg(&pos, &faces);
            let bound = match n {
                3 => 19.9,
                4 => 29.8,
                _ => 30.0,
            };
            assert!(min >= bound, "n = {n}: smallest angle {min}");
        }
    }

    /// Points along a closed polyline, `per[k]` evenly spaced on side `k` (corners included
    /// once, at the start of each side).
    fn polyline(corners: &[[f64; 2]], per: &[usize]) -> Vec<Vec3<f64>> {
        let mut out = Vec::new();
        for k in 0..corners.len() {
            let (a, b) = (corners[k], corners[(k + 1) % corners.len()]);
            for i in 0..per[k] {
                let t = i as f64 / per[k] as f64;
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), 0.0]);
            }
        }
        out
    }

    #[test]
    fn disks_of_other_loops() {
        check_disk(&ellipse(40, 2.0, 0.7));
        check_disk(&ellipse(200, 1.0, 0.25));
        for n in [4, 16, 64, 512] {
            check_disk(&saddle(n));
        }
        for n in [40, 100, 512] {
            check_disk(&star(n));
        }
        // Squares, evenly and unevenly sampled.
        let sq = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
        for per in [
            [1, 1, 1, 1],
            [4, 4, 4, 4],
            [8, 2, 2, 2],
            [12, 3, 3, 3],
            [6, 3, 6, 3],
        ] {
            check_disk(&polyline(&sq, &per));
        }
        // Clockwise in xy: the normal points to -z.
        let mut cw = circle(30);
        cw.reverse();
        check_disk(&cw);
        // A tilted, translated circle.
        let tilted: Vec<Vec3<f64>> = circle(50)
            .iter()
            .map(|p| [p[0] + 10.0, p[1] * 0.6 + 5.0, p[1] * 0.8 - 3.0])
            .collect();
        check_disk(&tilted);
    }

    #[test]
    fn saddle_heights_decay_toward_the_centre() {
        let b = saddle(64);
        let (pos, _) = build_disk(&b);
        let c = pos.last().unwrap();
        assert!(c[2].abs() < 1e-12 && c[0].abs() < 1e-12 && c[1].abs() < 1e-12);
        // Interior points stay below the boundary's height amplitude.
        assert!(pos[64..].iter().all(|p| p[2].abs() < 0.3));
    }

    #[test]
    fn planar_disk_has_planar_limit_surface() {
        let b = circle(16);
        let (mut pos, faces) = build_disk(&b);
        let layout = MeshLayout::new(pos.len(), faces.len());
        let mut words = vec![0u32; layout.words()];
        let mut bytes = vec![0u8; layout.bytes()];
        let mut scalars = vec![0.0f64; layout.scalars()];
        let mesh = ControlMesh::new(
            &mut pos,
            &faces,
            &mut words,
            &mut bytes,
            &mut scalars,
            &TagOptions::default(),
        )
        .unwrap();
        for f in 0..mesh.face_count() {
            let lp = crate::evaluate(&mesh, f, 0.2, 0.3).unwrap();
            assert!(lp.position[2].abs() < 1e-14);
            let nz = lp.normal()[2];
            assert!(
                (nz - 1.0).abs() < 1e-12,
                "face {f}: normal {:?}",
                lp.normal()
            );
            assert!(norm(lp.position) < 1.0);
        }
    }

    #[test]
    fn disk_in_f32() {
        for n in [5, 64, 512] {
            let b: Vec<Vec3<f32>> = saddle(n)
                .iter()
                .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
                .collect();
            let (nv, nf) = disk_size(n);
            let mut pos = vec![[0.0f32; 3]; nv];
            let mut faces = vec![[0u32; 3]; nf];
            disk(&b, &mut pos, &mut faces).unwrap();
            let boundary: Vec<usize> = (0..n).collect();
            check(&mut pos, &faces, &boundary, 4, 8, Some([0.0, 0.0, 1.0]));
        }
    }

    #[test]
    fn valence_statistics() {
        for n in [64, 512] {
            let st = check_disk(&circle(n));
            let (v, f) = disk_size(n);
            std::println!(
                "n = {n}: {v} vertices, {f} faces, interior valences {:?} (4..=8), {} irregular, min angle {:.1} deg",
                &st.valence[4..=8],
                st.irregular,
                st.min_angle_deg
            );
        }
    }

    #[test]
    fn non_star_shaped_loop_is_reported() {
        // A "C": a thick ring sector of 300 degrees, centroid outside the material.
        let mut c = Vec::new();
        let m = 60;
        for i in 0..=m {
            let t = (30.0 + 300.0 * i as f64 / m as f64).to_radians();
            c.push([t.cos(), t.sin(), 0.0]);
        }
        for i in (0..=m).rev() {
            let t = (30.0 + 300.0 * i as f64 / m as f64).to_radians();
            c.push([0.6 * t.cos(), 0.6 * t.sin(), 0.0]);
        }
        let (nv, nf) = disk_size(c.len());
        let mut pos = vec![[0.0; 3]; nv];
        let mut faces = vec![[0u32; 3]; nf];
        let e = disk(&c, &mut pos, &mut faces).unwrap_err();
        assert!(matches!(e, BoundaryError::Folded { .. }), "{e:?}");
        let msg = std::format!("{e}");
        assert!(msg.contains("star-shaped"), "{msg}");
        // An L-shape is star-shaped about its centroid, but the inner corner folds the
        // strips through it (three faces cannot turn a 270 degree corner inside scaled
        // copies of the loop).
        let l = [
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ];
        for k in [1, 4, 16] {
            let b = polyline(&l, &[2 * k, k, k, k, k, 2 * k]);
            let (nv, nf) = disk_size(b.len());
            let mut pos = vec![[0.0; 3]; nv];
            let mut faces = vec![[0u32; 3]; nf];
            let e = disk(&b, &mut pos, &mut faces).unwrap_err();
            assert!(matches!(e, BoundaryError::Folded { .. }), "{e:?}");
        }
        // Very uneven sampling: 20 points on one side of a square, one on each other.
        let sq = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
        let b = polyline(&sq, &[20, 1, 1, 1]);
        let (nv, nf) = disk_size(b.len());
        let mut pos = vec![[0.0; 3]; nv];
        let mut faces = vec![[0u32; 3]; nf];
        let e = disk(&b, &mut pos, &mut faces).unwrap_err();
        assert!(matches!(e, BoundaryError::Folded { .. }), "{e:?}");
    }

    #[test]
    fn disk_errors() {
        let mut pos = vec![[0.0; 3]; 1000];
        let mut faces = vec![[0u32; 3]; 1000];
        let two = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        assert_eq!(
            disk(&two, &mut pos, &mut faces),
            Err(BoundaryError::TooFewPoints)
        );
        assert_eq!(
            disk(&[], &mut pos, &mut faces),
            Err(BoundaryError::TooFewPoints)
        );
        let mut b = circle(8);
        b[5][1] = f64::NAN;
        assert_eq!(
            disk(&b, &mut pos, &mut faces),
            Err(BoundaryError::NonFinite { point: 5 })
        );
        b[5][1] = f64::INFINITY;
        assert_eq!(
            disk(&b, &mut pos, &mut faces),
            Err(BoundaryError::NonFinite { point: 5 })
        );
        let mut b = circle(8);
        b[3] = b[2];
        assert_eq!(
            disk(&b, &mut pos, &mut faces),
            Err(BoundaryError::Degenerate { point: 3 })
        );
        let mut b = circle(8);
        b.push(b[0]);
        assert_eq!(
            disk(&b, &mut pos, &mut faces),
            Err(BoundaryError::Degenerate { point: 8 })
        );
        let line: Vec<Vec3<f64>> = (0..6).map(|i| [i as f64, 2.0 * i as f64, 0.0]).collect();
        assert_eq!(
            disk(&line, &mut pos, &mut faces),
            Err(BoundaryError::ZeroArea)
        );
        // A figure eight: two lobes of opposite sense.
        let eight: Vec<Vec3<f64>> = (0..40)
            .map(|i| {
                let t = 2.0 * core::f64::consts::PI * i as f64 / 40.0;
                [t.sin(), (2.0 * t).sin(), 0.0]
            })
            .collect();
        assert_eq!(
            disk(&eight, &mut pos, &mut faces),
            Err(BoundaryError::ZeroArea)
        );
        let b = circle(64);
        let (nv, nf) = disk_size(64);
        let mut small = vec![[0.0; 3]; nv - 1];
        let mut enough = vec![[0.0; 3]; nv];
        let mut few = vec![[0u32; 3]; nf - 1];
        let mut all = vec![[0u32; 3]; nf];
        assert_eq!(
            disk(&b, &mut small, &mut all),
            Err(BoundaryError::Capacity {
                buffer: Buffer::Positions,
                needed: nv,
                provided: nv - 1
            })
        );
        assert_eq!(
            disk(&b, &mut enough, &mut few),
            Err(BoundaryError::Capacity {
                buffer: Buffer::Faces,
                needed: nf,
                provided: nf - 1
            })
        );
        // Larger buffers are fine; only the front is written.
        let mut big = vec![[7.0; 3]; nv + 5];
        let mut bigf = vec![[9u32; 3]; nf + 5];
        let built = disk(&b, &mut big, &mut bigf).unwrap();
        assert_eq!((built.vertices, built.faces), (nv, nf));
        assert_eq!(big[nv], [7.0; 3]);
        assert_eq!(bigf[nf], [9; 3]);
        for e in [
            BoundaryError::TooFewPoints,
            BoundaryError::NonFinite { point: 1 },
            BoundaryError::Degenerate { point: 1 },
            BoundaryError::ZeroArea,
            BoundaryError::CountMismatch,
            BoundaryError::Capacity {
                buffer: Buffer::Faces,
                needed: 2,
                provided: 1,
            },
            BoundaryError::Folded { face: 3 },
        ] {
            assert!(!std::format!("{e}").is_empty());
        }
    }

    fn catenoid_loops(n: usize, h: f64) -> (Vec<Vec3<f64>>, Vec<Vec3<f64>>) {
        let c = circle(n);
        (
            c.iter().map(|p| [p[0], p[1], -h]).collect(),
            c.iter().map(|p| [p[0], p[1], h]).collect(),
        )
    }

    #[test]
    fn annulus_catenoid_is_regular_and_outward() {
        for (n, rings) in [(3, 0), (4, 1), (12, 3), (32, 8), (64, 5)] {
            let (a, b) = catenoid_loops(n, 0.4);
            let (nv, nf) = annulus_size(n, n, rings);
            assert_eq!((nv, nf), (n * (rings + 2), 2 * n * (rings + 1)));
            let st = check_annulus(&a, &b, rings, 6, &[3]);
            assert_eq!(st.boundary_faces[3], 2 * n, "n = {n}: {st:?}");
        }
    }

    /// The rows of an annulus between coaxial circles are turned so that the two lattice
    /// edges leaving every vertex of the first and the last loop are conjugate for
    /// `II = dt^2 - dm^2` (along the circle, along the axis).
    #[test]
    fn annulus_rows_are_conjugate_at_both_loops() {
        for (n, rings) in [(64, 11), (32, 5), (48, 2)] {
            let (a, b) = catenoid_loops(n, 0.5);
            let (nv, nf) = annulus_size(n, n, rings);
            let mut pos = vec![[0.0; 3]; nv];
            let mut faces = vec![[0u32; 3]; nf];
            annulus(&a, &b, rings, &mut pos, &mut faces).unwrap();
            // Faces [o(i), o(i + 1), p(i)] join loop vertex o(i) to the next ring's p(i).
            let next_of = |o: u32, o1: u32| {
                faces
                    .iter()
                    .find(|f| f[0] == o && f[1] == o1)
                    .map(|f| f[2])
                    .unwrap()
            };
            for (first, sign) in [(0usize, 1.0), (nv - n, -1.0)] {
                for j in [0, n / 3] {
                    let (o, o1) = ((first + j) as u32, (first + (j + 1) % n) as u32);
                    // At the second loop the last strip's faces are [q(j), o(i), q(j + 1)],
                    // q the second loop.
                    let p = if sign > 0.0 {
                        next_of(o, o1)
                    } else {
                        faces
                            .iter()
                            .find(|f| f[0] == o && f[2] == o1)
                            .map(|f| f[1])
                            .unwrap()
                    };
                    let x = pos[o as usize];
                    let t = normalize(sub(pos[o1 as usize], x));
                    let m = [0.0, 0.0, 1.0];
                    let ea = sub(pos[p as usize], x);
                    let eb = sub(pos[p as usize], pos[o1 as usize]);
                    let ii = dot(ea, t) * dot(eb, t) - dot(ea, m) * dot(eb, m);
                    let scale_ = norm(ea) * norm(eb);
                    assert!(
                        ii.abs() < 0.02 * scale_,
                        "n {n}, rings {rings}, loop at {first}, vertex {j}: II(a, b) = {ii:.3e} of {scale_:.3e}"
                    );
                }
            }
        }
    }

    /// Coaxial circles of `n1` and `n2` points, radii 1 and `r2`, at heights `-h`, `h`.
    fn rings_of(n1: usize, n2: usize, r2: f64, h: f64) -> (Vec<Vec3<f64>>, Vec<Vec3<f64>>) {
        let a = circle(n1).iter().map(|p| [p[0], p[1], -h]).collect();
        let b = circle(n2)
            .iter()
            .map(|p| [r2 * p[0], r2 * p[1], h])
            .collect();
        (a, b)
    }

    /// Builds an annulus of coaxial loops `a` (lower) and `b`, checks its size, boundary,
    /// Euler characteristic, valences (interior at least `lo`, boundary faces in
    /// `boundary_faces`) and orientation: every face of the control net and every limit
    /// normal faces away from the axis. Returns the statistics.
    fn check_annulus(
        a: &[Vec3<f64>],
        b: &[Vec3<f64>],
        rings: usize,
        lo: usize,
        boundary_faces: &[usize],
    ) -> Stats {
        let (n1, n2) = (a.len(), b.len());
        let (nv, nf) = annulus_size(n1, n2, rings);
        let mut pos = vec![[0.0; 3]; nv];
        let mut faces = vec![[0u32; 3]; nf];
        let built = annulus(a, b, rings, &mut pos, &mut faces).unwrap();
        let what = std::format!("{n1}, {n2}, rings {rings}");
        assert_eq!(
            built,
            Built {
                vertices: nv,
                faces: nf,
                boundary: n1 + n2
            },
            "{what}"
        );
        assert_eq!(&pos[..n1], a);
        assert_eq!(&pos[nv - n2..], b);
        // Euler: an annulus has V - E + F = 0, and E = (3 F + boundary edges) / 2.
        assert_eq!(nv + nf, (3 * nf + n1 + n2) / 2, "{what}: Euler");
        for tri in &faces {
            let p: Vec<Vec3<f64>> = tri.iter().map(|&i| pos[i as usize]).collect();
            let nrm = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            let mid = scale(1.0 / 3.0, add(add(p[0], p[1]), p[2]));
            assert!(
                dot(nrm, [mid[0], mid[1], 0.0]) > 0.0,
                "{what}: face {tri:?} inward"
            );
        }
        let boundary: Vec<usize> = (0..n1).chain(nv - n2..nv).collect();
        let st = check_with(&mut pos, &faces, &boundary, lo, 6, None, boundary_faces);
        assert_eq!(st.facing_axis, 0, "{what}: {st:?}");
        st
    }

    /// [`check_annulus`] on rings of `n1` points (radius 1) and `n2` (radius `r2`).
    fn check_unequal(n1: usize, n2: usize, r2: f64, rings: usize) -> Stats {
        let (a, b) = rings_of(n1, n2, r2, 0.4);
        check_annulus(&a, &b, rings, 5, &[2, 3, 4, 5, 6])
    }

    /// Unequal loops whose difference the strips share: a lattice on a cone, every
    /// interior vertex regular; the seams end on two-face vertices of the larger loop and
    /// four-face vertices of the smaller, one of each per point a strip adds.
    #[test]
    fn unequal_annulus_with_seams_is_regular_inside() {
        for (n1, n2, r2, rings) in [
            (48usize, 32usize, 0.6, 3usize),
            (32, 48, 1.5, 3),
            (64, 16, 0.3, 5),
            (16, 64, 3.0, 5),
            (33, 32, 0.95, 0),
            (40, 16, 0.4, 1),
        ] {
            let d = n1.abs_diff(n2);
            let q = d / (rings + 1);
            assert_eq!(annulus_plan(n1, n2, rings), AnnulusPlan::Seams { seams: q });
            let st = check_unequal(n1, n2, r2, rings);
            assert_eq!(st.irregular, 0, "{n1}, {n2}, rings {rings}: {st:?}");
            if q <= n1.min(n2) {
                assert_eq!(st.boundary_faces[2], q, "{n1}, {n2}: {st:?}");
                assert_eq!(st.boundary_faces[4], q, "{n1}, {n2}: {st:?}");
            }
            // (The equal annulus of one strip between these rings: 11.9 degrees.)
            assert!(st.min_angle_deg > 10.0, "{n1}, {n2}, rings {rings}: {st:?}");
        }
    }

    /// A difference the strips cannot share: one growing strip beside the smaller loop,
    /// its `d` seam ends on the first ring the only irregular vertices (valence 5).
    #[test]
    fn unequal_annulus_transition_has_d_valence_5_vertices() {
        for (n1, n2, rings) in [(33usize, 32usize, 4usize), (32, 35, 5), (40, 24, 2)] {
            assert_eq!(annulus_plan(n1, n2, rings), AnnulusPlan::Transition);
            let st = check_unequal(n1, n2, n2 as f64 / n1 as f64, rings);
            let d = n1.abs_diff(n2);
            assert_eq!(st.valence[5], d, "{n1}, {n2}, rings {rings}: {st:?}");
            assert_eq!(st.irregular, d, "{n1}, {n2}, rings {rings}: {st:?}");
            assert_eq!(st.boundary_faces[4], d, "{n1}, {n2}: {st:?}");
            // (An equal annulus of 40 points between rings of radii 1 and 0.6, 2 rings:
            // 6.3 degrees, its rows turned.)
            assert!(st.min_angle_deg > 8.0, "{n1}, {n2}, rings {rings}: {st:?}");
        }
    }

    #[test]
    fn annulus_rings_prefers_a_divisor_of_the_difference() {
        // 48 - 32 = 16: 4 strips (3 rings) for a target of 3 rings.
        assert_eq!(annulus_rings(48, 32, 3), 3);
        // target 5 rings (6 strips): 8 strips (q = 2) is within 1.5 of 6, 4 is not.
        assert_eq!(annulus_rings(48, 32, 5), 7);
        // 33 - 32 = 1: one strip only; far from 5 rings, so 5 (a transition).
        assert_eq!(annulus_rings(33, 32, 5), 5);
        assert_eq!(annulus_plan(33, 32, 5), AnnulusPlan::Transition);
        // Equal counts keep the target.
        assert_eq!(annulus_rings(40, 40, 7), 7);
        // 200 points apart, target 1 ring: 2 strips would need 100 seams each.
        assert_eq!(annulus_rings(264, 64, 1), 1);
    }

    /// Concentric planar loops of different counts, the outer first: normals up, every
    /// projected area positive.
    #[test]
    fn planar_unequal_annulus_normals_point_up() {
        for (no, ni, rings) in [(48, 24, 5), (48, 40, 3), (60, 20, 4)] {
            let outer = circle(no);
            let inner: Vec<Vec3<f64>> = circle(ni).iter().map(|p| scale(0.4, *p)).collect();
            let (nv, nf) = annulus_size(no, ni, rings);
            let mut pos = vec![[0.0; 3]; nv];
            let mut faces = vec![[0u32; 3]; nf];
            annulus(&outer, &inner, rings, &mut pos, &mut faces).unwrap();
            let boundary: Vec<usize> = (0..no).chain(nv - ni..nv).collect();
            check_with(
                &mut pos,
                &faces,
                &boundary,
                5,
                6,
                Some([0.0, 0.0, 1.0]),
                &[2, 3, 4],
            );
        }
    }

    #[test]
    fn planar_annulus_normals_point_up() {
        let outer = circle(24);
        let inner: Vec<Vec3<f64>> = outer.iter().map(|p| scale(0.4, *p)).collect();
        let (nv, nf) = annulus_size(24, 24, 2);
        let mut pos = vec![[0.0; 3]; nv];
        let mut faces = vec![[0u32; 3]; nf];
        annulus(&outer, &inner, 2, &mut pos, &mut faces).unwrap();
        let boundary: Vec<usize> = (0..24).chain(nv - 24..nv).collect();
        check(&mut pos, &faces, &boundary, 6, 6, Some([0.0, 0.0, 1.0]));
    }

    #[test]
    fn annulus_errors() {
        let (a, b) = catenoid_loops(10, 0.5);
        let mut pos = vec![[0.0; 3]; 1000];
        let mut faces = vec![[0u32; 3]; 1000];
        assert_eq!(
            annulus(&a[..2], &b[..2], 1, &mut pos, &mut faces),
            Err(BoundaryError::TooFewPoints)
        );
        let (nv, nf) = annulus_size(10, 10, 3);
        assert_eq!(
            annulus(&a, &b, 3, &mut pos[..nv - 1], &mut faces),
            Err(BoundaryError::Capacity {
                buffer: Buffer::Positions,
                needed: nv,
                provided: nv - 1
            })
        );
        assert_eq!(
            annulus(&a, &b, 3, &mut pos, &mut faces[..nf - 1]),
            Err(BoundaryError::Capacity {
                buffer: Buffer::Faces,
                needed: nf,
                provided: nf - 1
            })
        );
        let mut bad = b.clone();
        bad[4][2] = f64::NAN;
        assert_eq!(
            annulus(&a, &bad, 3, &mut pos, &mut faces),
            Err(BoundaryError::NonFinite {
                point: (nv - 10 + 4) as u32
            })
        );
        let mut dup = a.clone();
        dup[7] = dup[6];
        assert_eq!(
            annulus(&dup, &b, 3, &mut pos, &mut faces),
            Err(BoundaryError::Degenerate { point: 7 })
        );
        // Identical loops: every triangle is flat.
        assert!(matches!(
            annulus(&a, &a, 3, &mut pos, &mut faces),
            Err(BoundaryError::Folded { .. })
        ));
    }
}

/// How [`disk_sectors`] places the interior vertices.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SectorInterior {
    /// Ring `r` of the lattice at `r / K` of the way from the loop's centroid to the
    /// boundary polygon (straight spokes). Measured better for loops with corners
    /// (`soapfilm table`: pavilion, palace, umbrella, freeform-kinks).
    Radial,
    /// The discrete harmonic extension of the boundary (uniform weights on the lattice),
    /// started from the radial map; falls back to it if the result folds. A smooth
    /// parametrization with no kinks along the sector spokes, which the flow keeps at
    /// every level because it barely moves control points along the surface: measured
    /// better for smooth loops (freeform-saddle's interior `max|H|` at k = 1 and 2:
    /// 7.1e-2 and 2.8e-2 against 8.7e-2 and 6.3e-2).
    Harmonic,
}

/// Over-relaxation sweeps per lattice ring of [`disk_sectors`]'s harmonic extension of the
/// boundary (with the optimal factor for the ring count the error falls about `e^-2` per
/// `K` sweeps).
pub const SECTOR_DISK_SWEEPS_PER_RING: usize = 40;

/// `(vertices, faces)` of [`disk_sectors`] for `n` boundary points in `sectors` sectors
/// (`n` must be a multiple of `sectors`; `K = n / sectors`): `n + sectors K (K - 1) / 2 + 1`
/// vertices and `sectors K^2` faces.
pub const fn disk_sectors_size(n: usize, sectors: usize) -> (usize, usize) {
    if sectors == 0 {
        return (0, 0);
    }
    let k = n / sectors;
    (
        n + sectors * k * (k.saturating_sub(1)) / 2 + 1,
        sectors * k * k,
    )
}

/// Builds a disk from `sectors` (3..=6) triangular pieces of the regular triangle lattice
/// meeting at a centre of valence `sectors`, each piece spanning `K = n / sectors`
/// consecutive boundary intervals. Every other interior vertex has valence 6 — no
/// extraordinary vertex of valence 7 or more, where a Loop surface's curvature is
/// unbounded — every boundary vertex lies on 3 faces except the `sectors` piece corners
/// (2 faces, vertices `0, K, 2K, ...`). Vertices `0..n` are the boundary points; the
/// interior is placed as `interior` says. Errors as for [`disk`], and
/// [`BoundaryError::CountMismatch`] when `n` is not a multiple of `sectors` with `K >= 2`.
pub fn disk_sectors<T: Scalar>(
    boundary: &[Vec3<T>],
    sectors: usize,
    interior: SectorInterior,
    positions: &mut [Vec3<T>],
    faces: &mut [[u32; 3]],
) -> Result<Built, BoundaryError> {
    let n = boundary.len();
    if n < 3 {
        return Err(BoundaryError::TooFewPoints);
    }
    if !(3..=6).contains(&sectors) || !n.is_multiple_of(sectors) || n / sectors < 2 {
        return Err(BoundaryError::CountMismatch);
    }
    let k = n / sectors;
    let (nv, nf) = disk_sectors_size(n, sectors);
    check_capacity(nv, nf, positions.len(), faces.len())?;
    check_loop(boundary, 0)?;
    let fr = frame(boundary)?;
    let c = fr.centre;
    // Ring r (1..K-1) holds sectors * r vertices after the boundary; the centre is last.
    let ring_base = |r: usize| n + sectors * r * (r - 1) / 2;
    let centre = nv - 1;
    let id = |sec: usize, r: usize, j: usize| -> usize {
        let (sec, j) = if j == r && r > 0 {
            ((sec + 1) % sectors, 0)
        } else {
            (sec, j)
        };
        if r == 0 {
            centre
        } else if r == k {
            (sec * k + j) % n
        } else {
            ring_base(r) + sec * r + j
        }
    };
    let radial = |positions: &mut [Vec3<T>]| {
        positions[..n].copy_from_slice(boundary);
        positions[centre] = c;
        for r in 1..k {
            let s = T::from_f64(r as f64 / k as f64);
            for sec in 0..sectors {
                for j in 0..r {
                    let b = along(boundary, (sec * k) as f64 + j as f64 * k as f64 / r as f64);
                    positions[id(sec, r, j)] = add(c, scale(s, sub(b, c)));
                }
            }
        }
    };
    radial(positions);
    // The lattice neighbours of interior vertex (sec, r, j), 1 <= r < K, j < r.
    let neighbours = |sec: usize, r: usize, j: usize| -> [usize; 6] {
        let before = (sec + sectors - 1) % sectors;
        let (left, down_left, down) = if j > 0 {
            (id(sec, r, j - 1), id(sec, r - 1, j - 1), id(sec, r - 1, j))
        } else {
            (
                id(before, r, r - 1),
                id(before, r + 1, r),
                id(sec, r - 1, 0),
            )
        };
        [
            id(sec, r + 1, j),
            id(sec, r + 1, j + 1),
            id(sec, r, j + 1),
            left,
            down_left,
            down,
        ]
    };
    // Discrete harmonic extension of the boundary (uniform weights on the lattice):
    // successive over-relaxation from the radial start, a fixed number of sweeps in a fixed
    // order (same bits everywhere); a folded result (a strongly non-convex loop) falls back
    // to the radial map.
    let sweeps = match interior {
        SectorInterior::Radial => 0,
        SectorInterior::Harmonic => SECTOR_DISK_SWEEPS_PER_RING * (k + 1),
    };
    let omega = T::from_f64(2.0 / (1.0 + libm::sin(core::f64::consts::PI / (k as f64 + 1.0))));
    let sixth = T::from_f64(1.0 / 6.0);
    let centre_weight = T::from_f64(1.0 / sectors as f64);
    for _ in 0..sweeps {
        for r in 1..k {
            for sec in 0..sectors {
                for j in 0..r {
                    let v = id(sec, r, j);
                    let mut mean = [T::ZERO; 3];
                    for w in neighbours(sec, r, j) {
                        mean = add(mean, positions[w]);
                    }
                    let x = positions[v];
                    positions[v] = add(x, scale(omega, sub(scale(sixth, mean), x)));
                }
            }
        }
        let mut mean = [T::ZERO; 3];
        for sec in 0..sectors {
            mean = add(mean, positions[id(sec, 1, 0)]);
        }
        let x = positions[centre];
        positions[centre] = add(x, scale(omega, sub(scale(centre_weight, mean), x)));
    }
    let mut f = 0;
    for sec in 0..sectors {
        for r in 0..k {
            for j in 0..=r {
                faces[f] =
                    [id(sec, r, j), id(sec, r + 1, j), id(sec, r + 1, j + 1)].map(|x| x as u32);
                f += 1;
                if j < r {
                    faces[f] =
                        [id(sec, r, j), id(sec, r + 1, j + 1), id(sec, r, j + 1)].map(|x| x as u32);
                    f += 1;
                }
            }
        }
    }
    if check_faces(&positions[..nv], &faces[..f], Some(fr.normal)).is_err() {
        radial(positions);
        check_faces(&positions[..nv], &faces[..f], Some(fr.normal))?;
    }
    Ok(Built {
        vertices: nv,
        faces: f,
        boundary: n,
    })
}

#[cfg(test)]
mod sector_tests {
    extern crate std;
    use super::*;
    use crate::mesh::{ControlMesh, MeshLayout, TagOptions};
    use crate::rules::VertexTag;
    use std::vec;
    use std::vec::Vec;

    /// `n` points on `(cos t, b sin t, c cos 3t)`.
    fn wavy_loop(n: usize, b: f64, c: f64) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let t = 2.0 * core::f64::consts::PI * i as f64 / n as f64;
                [libm::cos(t), b * libm::sin(t), c * libm::cos(3.0 * t)]
            })
            .collect()
    }

    /// Tags the mesh `(p, f)` with the default options and hands it to `run`.
    fn tagged<R>(
        p: &mut [[f64; 3]],
        f: &[[u32; 3]],
        run: impl FnOnce(&ControlMesh<'_, f64>) -> R,
    ) -> R {
        let l = MeshLayout::new(p.len(), f.len());
        let mut w = vec![0u32; l.words()];
        let mut by = vec![0u8; l.bytes()];
        let mut sc = vec![0.0f64; l.scalars()];
        let mesh =
            ControlMesh::new(p, f, &mut w, &mut by, &mut sc, &TagOptions::default()).unwrap();
        run(&mesh)
    }

    #[test]
    fn harmonic_sector_interior_is_the_mean_of_its_neighbours() {
        for (n, s) in [(36usize, 6usize), (32, 4), (30, 5), (48, 6), (96, 6)] {
            let pts = wavy_loop(n, 0.8, 0.35);
            let (nv, nf) = disk_sectors_size(n, s);
            let mut p = vec![[0.0f64; 3]; nv];
            let mut f = vec![[0u32; 3]; nf];
            disk_sectors(&pts, s, SectorInterior::Harmonic, &mut p, &mut f).unwrap();
            let mut radial = vec![[0.0f64; 3]; nv];
            disk_sectors(&pts, s, SectorInterior::Radial, &mut radial, &mut f).unwrap();
            let mut q = p.clone();
            let (worst, worst_radial) = tagged(&mut q, &f, |mesh| {
                let (mut worst, mut worst_radial) = (0.0f64, 0.0f64);
                for v in n..nv {
                    let (mut mean, mut mean_radial, mut k) = ([0.0; 3], [0.0; 3], 0.0);
                    mesh.for_each_outgoing(v as u32, |m, h| {
                        let t = m.target(h) as usize;
                        mean = add(mean, p[t]);
                        mean_radial = add(mean_radial, radial[t]);
                        k += 1.0;
                    });
                    worst = worst.max(norm(sub(scale(1.0 / k, mean), p[v])));
                    worst_radial =
                        worst_radial.max(norm(sub(scale(1.0 / k, mean_radial), radial[v])));
                }
                (worst, worst_radial)
            });
            // The sweeps converge; the radial map is far from harmonic (its spokes kink).
            assert!(worst < 1e-9, "n {n}: residual {worst}");
            assert!(worst_radial > 1e-3, "n {n}: radial residual {worst_radial}");
            assert_eq!(p[..n], pts[..]);
        }
    }

    #[test]
    fn sector_disks_are_regular_but_for_the_centre() {
        for (n, s) in [(36usize, 6usize), (32, 4), (30, 5), (12, 3), (48, 6)] {
            let pts = wavy_loop(n, 1.0, 0.3);
            let (nv, nf) = disk_sectors_size(n, s);
            let mut p = vec![[0.0f64; 3]; nv];
            let mut f = vec![[0u32; 3]; nf];
            let b = disk_sectors(&pts, s, SectorInterior::Harmonic, &mut p, &mut f).unwrap();
            assert_eq!((b.vertices, b.faces), (nv, nf));
            tagged(&mut p, &f, |mesh| {
                for v in 0..nv as u32 {
                    let faces = mesh.for_each_outgoing(v, |_, _| {});
                    if (v as usize) < n {
                        let expect = if (v as usize).is_multiple_of(n / s) {
                            2
                        } else {
                            3
                        };
                        assert_eq!(faces, expect, "n {n}: boundary vertex {v}");
                        assert_eq!(mesh.tag(v), VertexTag::Crease);
                    } else if v as usize == nv - 1 {
                        assert_eq!(faces, s);
                    } else {
                        assert_eq!(faces, 6, "n {n}: interior vertex {v}");
                    }
                }
            });
        }
        let pts = [[0.0f64; 3]; 10];
        let mut p = [[0.0f64; 3]; 64];
        let mut f = [[0u32; 3]; 64];
        assert_eq!(
            disk_sectors(&pts, 4, SectorInterior::Radial, &mut p, &mut f),
            Err(BoundaryError::CountMismatch)
        );
    }
}
