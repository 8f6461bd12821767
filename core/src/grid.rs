//! Grid control meshes spanning a four-sided boundary loop (a panel): `m x n` squares,
//! each split along one diagonal, the interior the Coons patch of the boundary polygon.
//!
//! The job class of roof panels and moulds: every size is a `const fn` of `m` and `n`, so
//! firmware declares its storage from the grid alone. Vertex `(i, j)`, `0 <= i <= m`,
//! `0 <= j <= n`, is number `j (m + 1) + i`; square `(i, j)` holds faces `2 (j m + i)`
//! (`(i, j), (i + 1, j), (i + 1, j + 1)`) and `2 (j m + i) + 1` (`(i, j), (i + 1, j + 1),
//! (i, j + 1)`). Every interior vertex has valence 6 and every boundary vertex but the
//! corners three faces (a regular crease), so only the faces at the four corners are not
//! one box-spline patch ([`crate::ControlMesh::lattice_stencil`]). The corners `(0, 0)`
//! and `(m, n)` have two faces, `(m, 0)` and `(0, n)` one.

use crate::buffer::Buffer;
use crate::mesh::{MeshIndex, MeshLayout};
use crate::scalar::{add, scale, sub, Scalar, Vec3};

/// A grid of `m x n` squares (`m` along the loop's first side).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grid {
    /// Squares along the first (and third) side.
    pub m: usize,
    /// Squares along the second (and fourth) side.
    pub n: usize,
}

/// Why a grid could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridError {
    /// A side has fewer than [`MIN_SQUARES`] squares.
    TooSmall,
    /// More vertices or half-edges than the mesh's index type holds.
    TooLarge,
    /// The boundary loop does not have `2 (m + n)` points.
    LoopLength {
        /// Points the grid needs.
        needed: usize,
        /// Points given.
        given: usize,
    },
    /// A boundary point has a NaN or infinite coordinate.
    NonFinite {
        /// The point's index in the loop.
        point: u32,
    },
    /// A caller buffer is too short.
    Capacity {
        /// Which buffer: [`Buffer::Positions`] or [`Buffer::Faces`] ([`grid`]),
        /// [`Buffer::Loop`] ([`refine_loop`]).
        buffer: Buffer,
        /// Elements needed.
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
}

impl core::fmt::Display for GridError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            GridError::TooSmall => write!(f, "a grid needs at least {MIN_SQUARES} squares per side"),
            GridError::TooLarge => write!(f, "the grid is too large for the mesh's index type"),
            GridError::LoopLength { needed, given } => write!(
                f,
                "the boundary loop has {given} points; the grid needs {needed}"
            ),
            GridError::NonFinite { point } => {
                write!(f, "boundary point {point} has a NaN or infinite coordinate")
            }
            GridError::Capacity {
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

/// Fewest squares per side: with two, every side has an interior point.
pub const MIN_SQUARES: usize = 2;

impl Grid {
    /// A grid of `m x n` squares.
    pub const fn new(m: usize, n: usize) -> Self {
        Grid { m, n }
    }
    /// Control vertices: `(m + 1) (n + 1)`.
    pub const fn vertices(&self) -> usize {
        (self.m + 1) * (self.n + 1)
    }
    /// Triangles: `2 m n`.
    pub const fn faces(&self) -> usize {
        2 * self.m * self.n
    }
    /// Points of the boundary loop: `2 (m + n)`.
    pub const fn boundary_points(&self) -> usize {
        2 * (self.m + self.n)
    }
    /// Interior vertices (the unknowns of a solve with a fixed boundary).
    pub const fn interior_vertices(&self) -> usize {
        self.m.saturating_sub(1) * self.n.saturating_sub(1)
    }
    /// The mesh buffers' layout ([`crate::ControlMesh::new`]).
    pub const fn mesh_layout(&self) -> MeshLayout {
        MeshLayout::new(self.vertices(), self.faces())
    }
    /// Vertex `(i, j)`.
    pub const fn vertex(&self, i: usize, j: usize) -> u32 {
        (j * (self.m + 1) + i) as u32
    }
    /// The four corners, in loop order: `(0, 0)`, `(m, 0)`, `(m, n)`, `(0, n)`.
    pub const fn corners(&self) -> [u32; 4] {
        [
            self.vertex(0, 0),
            self.vertex(self.m, 0),
            self.vertex(self.m, self.n),
            self.vertex(0, self.n),
        ]
    }
    /// The face holding grid parameter `(s, t)` in `[0, m] x [0, n]` (the grid's own
    /// coordinates: vertex `(i, j)` at `(i, j)`), the point's `(u, v)` in it, and whether
    /// it is the first (lower) face of its square. Outside points are clamped.
    pub fn locate<T: Scalar>(&self, s: T, t: T) -> (usize, T, T, bool) {
        let clamp = |x: T, hi: usize| {
            let hi_t = T::from_usize(hi);
            if x < T::ZERO {
                T::ZERO
            } else if x > hi_t {
                hi_t
            } else {
                x
            }
        };
        let (s, t) = (clamp(s, self.m), clamp(t, self.n));
        // `x` is in `[0, hi]`: its integer part, the last square taking `x = hi`.
        let cell = |x: T, hi: usize| (x.to_f64() as usize).min(hi - 1);
        let (i, j) = (cell(s, self.m), cell(t, self.n));
        let (fs, ft) = (s - T::from_usize(i), t - T::from_usize(j));
        let square = j * self.m + i;
        if fs >= ft {
            let u = fs - ft;
            let v = if ft < T::ONE - u { ft } else { T::ONE - u };
            (2 * square, u, v, true)
        } else {
            let u = fs;
            let w = ft - fs;
            let v = if w < T::ONE - u { w } else { T::ONE - u };
            (2 * square + 1, u, v, false)
        }
    }

    /// Grid coordinates `(i, j)` of point `k` of the boundary loop: counter-clockwise
    /// from `(0, 0)`, first along `j = 0`, then `i = m`, `j = n` and `i = 0`.
    pub const fn boundary_coordinates(&self, k: usize) -> (usize, usize) {
        let (m, n) = (self.m, self.n);
        if k < m {
            (k, 0)
        } else if k < m + n {
            (m, k - m)
        } else if k < 2 * m + n {
            (m - (k - m - n), n)
        } else {
            (0, n - (k - 2 * m - n))
        }
    }
}

/// One cubic B-spline subdivision of a panel's boundary loop, side by side: `boundary`
/// (the `2 (m + n)` control points of grid `g`, in the order of
/// [`Grid::boundary_coordinates`]) becomes the loop of the grid with twice the squares
/// per side, written into `out`, whose limit curve is the same (each side is a cubic
/// B-spline with its ends interpolated, as Loop refinement treats a crease; corners
/// stay). A new vertex point is `(l + 6 c + r) / 8` of its neighbours, an edge point the
/// middle of its edge. Returns the refined grid.
pub fn refine_loop<T: Scalar>(
    g: Grid,
    boundary: &[Vec3<T>],
    out: &mut [Vec3<T>],
) -> Result<Grid, GridError> {
    let total = g.boundary_points();
    if boundary.len() != total {
        return Err(GridError::LoopLength {
            needed: total,
            given: boundary.len(),
        });
    }
    if out.len() < 2 * total {
        return Err(GridError::Capacity {
            buffer: Buffer::Loop,
            needed: 2 * total,
            provided: out.len(),
        });
    }
    let corners = [0, g.m, g.m + g.n, 2 * g.m + g.n, total];
    let (six, eighth, half) = (T::from_f64(6.0), T::from_f64(0.125), T::from_f64(0.5));
    let mut at = 0;
    for side in 0..4 {
        let (a, b) = (corners[side], corners[side + 1]);
        let p = |i: usize| boundary[(a + i) % total];
        for i in 0..b - a {
            out[at] = if i == 0 {
                p(0)
            } else {
                let (l, c, r) = (p(i - 1), p(i), p(i + 1));
                [0, 1, 2].map(|d| (l[d] + six * c[d] + r[d]) * eighth)
            };
            let (c, r) = (p(i), p(i + 1));
            out[at + 1] = [0, 1, 2].map(|d| (c[d] + r[d]) * half);
            at += 2;
        }
    }
    Ok(Grid::new(2 * g.m, 2 * g.n))
}

/// Writes the grid spanning `boundary` (its `2 (m + n)` control points in the order of
/// [`Grid::boundary_coordinates`]) into `positions` and `faces` (at least
/// [`Grid::vertices`] and [`Grid::faces`] long; the first that many are written).
///
/// Interior points are the discrete Coons patch of the boundary polygon at uniform
/// parameters `s = i / m`, `t = j / n`: the boundary's two ruled surfaces less the
/// bilinear surface of the corners. For a planar rectangle that is the uniform grid.
pub fn grid<T: Scalar, I: MeshIndex>(
    g: Grid,
    boundary: &[Vec3<T>],
    positions: &mut [Vec3<T>],
    faces: &mut [[I; 3]],
) -> Result<(), GridError> {
    if g.m < MIN_SQUARES || g.n < MIN_SQUARES {
        return Err(GridError::TooSmall);
    }
    if boundary.len() != g.boundary_points() {
        return Err(GridError::LoopLength {
            needed: g.boundary_points(),
            given: boundary.len(),
        });
    }
    grid_from(g, |k| boundary[k], positions, faces)
}

/// [`grid`] with the boundary loop given point by point: `boundary(k)` for `k` in
/// `0..2 (m + n)` (no buffer for the loop).
pub fn grid_from<T: Scalar, I: MeshIndex>(
    g: Grid,
    boundary: impl Fn(usize) -> Vec3<T>,
    positions: &mut [Vec3<T>],
    faces: &mut [[I; 3]],
) -> Result<(), GridError> {
    if g.m < MIN_SQUARES || g.n < MIN_SQUARES {
        return Err(GridError::TooSmall);
    }
    if !g.mesh_layout().fits::<I>() {
        return Err(GridError::TooLarge);
    }
    let short_positions = GridError::Capacity {
        buffer: Buffer::Positions,
        needed: g.vertices(),
        provided: positions.len(),
    };
    let short_faces = GridError::Capacity {
        buffer: Buffer::Faces,
        needed: g.faces(),
        provided: faces.len(),
    };
    let Some((positions, _)) = positions.split_at_mut_checked(g.vertices()) else {
        return Err(short_positions);
    };
    if faces.len() < g.faces() {
        return Err(short_faces);
    }
    let (m, n) = (g.m, g.n);
    // Vertex `(i, j)` of the grid (`i <= m`, `j <= n`: below `g.vertices()`, the length
    // of `positions`; the error is not reached).
    let vertex = |i: usize, j: usize| g.vertex(i, j) as usize;
    for k in 0..g.boundary_points() {
        let p = boundary(k);
        if !(p[0].is_finite() && p[1].is_finite() && p[2].is_finite()) {
            return Err(GridError::NonFinite { point: k as u32 });
        }
        let (i, j) = g.boundary_coordinates(k);
        *positions.get_mut(vertex(i, j)).ok_or(short_positions)? = p;
    }
    let at = |positions: &[Vec3<T>], i: usize, j: usize| {
        positions.get(vertex(i, j)).copied().ok_or(short_positions)
    };
    let corner = |c: u32| positions.get(c as usize).copied().ok_or(short_positions);
    let [c00, cm0, cmn, c0n] = g.corners().map(corner);
    let (c00, cm0, cmn, c0n) = (c00?, cm0?, cmn?, c0n?);
    for j in 1..n {
        let t = T::from_usize(j) / T::from_usize(n);
        let (left, right) = (at(positions, 0, j)?, at(positions, m, j)?);
        for i in 1..m {
            let s = T::from_usize(i) / T::from_usize(m);
            let (bottom, top) = (at(positions, i, 0)?, at(positions, i, n)?);
            let (rs, rt) = (T::ONE - s, T::ONE - t);
            let ruled = add(
                add(scale(rs, left), scale(s, right)),
                add(scale(rt, bottom), scale(t, top)),
            );
            let bilinear = add(
                add(scale(rs * rt, c00), scale(s * rt, cm0)),
                add(scale(rs * t, c0n), scale(s * t, cmn)),
            );
            *positions.get_mut(vertex(i, j)).ok_or(short_positions)? = sub(ruled, bilinear);
        }
    }
    let id = |i: usize, j: usize| I::store(g.vertex(i, j));
    // Square `(i, j)`'s two faces are `2 (j m + i)` and the next: squares in row order.
    let (squares, _) = faces.as_chunks_mut::<2>();
    let mut squares = squares.iter_mut();
    for j in 0..n {
        for i in 0..m {
            let square = squares.next().ok_or(short_faces)?;
            square[0] = [id(i, j), id(i + 1, j), id(i + 1, j + 1)];
            square[1] = [id(i, j), id(i + 1, j + 1), id(i, j + 1)];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::mesh::{ControlMesh, TagOptions};
    use crate::VertexTag;
    use std::vec;
    use std::vec::Vec;

    /// The loop of a planar `w x d` rectangle with a saddle lift at the corners.
    fn rectangle(g: Grid, w: f64, d: f64) -> Vec<[f64; 3]> {
        (0..g.boundary_points())
            .map(|k| {
                let (i, j) = g.boundary_coordinates(k);
                let (x, y) = (i as f64 / g.m as f64, j as f64 / g.n as f64);
                [w * x, d * y, 0.3 * (x - 0.5) * (y - 0.5)]
            })
            .collect()
    }

    #[test]
    fn coons_interior_reproduces_bilinear_surfaces_and_the_mesh_is_valid() {
        for (m, n) in [(2, 2), (3, 5), (8, 4)] {
            let g = Grid::new(m, n);
            let b = rectangle(g, 1.5, 0.8);
            let mut p = vec![[0.0; 3]; g.vertices()];
            let mut f = vec![[0u16; 3]; g.faces()];
            grid(g, &b, &mut p, &mut f).unwrap();
            // A hyperbolic paraboloid over a rectangle is bilinear: the Coons patch is it.
            for j in 0..=n {
                for i in 0..=m {
                    let (x, y) = (i as f64 / m as f64, j as f64 / n as f64);
                    let want = [1.5 * x, 0.8 * y, 0.3 * (x - 0.5) * (y - 0.5)];
                    let got = p[g.vertex(i, j) as usize];
                    for d in 0..3 {
                        assert!((got[d] - want[d]).abs() < 1e-15, "({i}, {j})");
                    }
                }
            }
            let l = g.mesh_layout();
            let (mut w, mut by, mut s) = (
                vec![0u16; l.words()],
                vec![0; l.bytes()],
                vec![0.0; l.scalars()],
            );
            let corners = g.corners();
            let tags = TagOptions {
                corners: &corners,
                ..Default::default()
            };
            let mesh = ControlMesh::new(&mut p, &f, &mut w, &mut by, &mut s, &tags).unwrap();
            let mut boundary = 0;
            for v in 0..g.vertices() as u32 {
                if mesh.is_boundary_vertex(v) {
                    boundary += 1;
                    let want = if corners.contains(&v) {
                        VertexTag::Corner
                    } else {
                        VertexTag::Crease
                    };
                    assert_eq!(mesh.tag(v), want, "vertex {v}");
                }
            }
            assert_eq!(boundary, g.boundary_points());
            // Every face is one box-spline patch but those in a corner's neighbourhood:
            // six at a two-face corner, two at a one-face corner, once the grid is large
            // enough for the corners not to share faces.
            let irregular = (0..g.faces()).filter(|&x| !mesh.is_lattice_face(x)).count();
            if m >= 4 && n >= 4 {
                assert_eq!(irregular, 16);
            }
        }
    }

    #[test]
    fn the_loop_runs_counter_clockwise_from_the_first_corner() {
        let g = Grid::new(3, 2);
        let walk: Vec<(usize, usize)> = (0..g.boundary_points())
            .map(|k| g.boundary_coordinates(k))
            .collect();
        assert_eq!(
            walk,
            [
                (0, 0),
                (1, 0),
                (2, 0),
                (3, 0),
                (3, 1),
                (3, 2),
                (2, 2),
                (1, 2),
                (0, 2),
                (0, 1)
            ]
        );
    }

    #[test]
    fn bad_grids_are_errors() {
        let g = Grid::new(3, 3);
        let b = rectangle(g, 1.0, 1.0);
        let mut p = vec![[0.0; 3]; g.vertices()];
        let mut f = vec![[0u32; 3]; g.faces()];
        assert_eq!(
            grid(Grid::new(1, 3), &b, &mut p, &mut f),
            Err(GridError::TooSmall)
        );
        assert_eq!(
            grid(g, &b[1..], &mut p, &mut f),
            Err(GridError::LoopLength {
                needed: 12,
                given: 11
            })
        );
        let mut nan = b.clone();
        nan[5][2] = f64::NAN;
        assert_eq!(
            grid(g, &nan, &mut p, &mut f),
            Err(GridError::NonFinite { point: 5 })
        );
        assert_eq!(
            grid(g, &b, &mut p[1..], &mut f),
            Err(GridError::Capacity {
                buffer: Buffer::Positions,
                needed: 16,
                provided: 15
            })
        );
        let big = Grid::new(200, 200);
        let mut f16 = vec![[0u16; 3]; 1];
        assert_eq!(
            grid(big, &rectangle(big, 1.0, 1.0), &mut p, &mut f16),
            Err(GridError::TooLarge)
        );
    }

    #[test]
    fn a_refined_loop_keeps_its_limit_curve() {
        // A wavy loop: each side's limit points (l + 4 c + r) / 6 at its control points,
        // and the corners, are the refined loop's at the even points.
        let g = Grid::new(5, 3);
        let boundary: Vec<[f64; 3]> = (0..g.boundary_points())
            .map(|k| {
                let (i, j) = g.boundary_coordinates(k);
                let (x, y) = (i as f64 / 5.0, j as f64 / 3.0);
                [
                    x + 0.03 * (7.0 * y).sin(),
                    y,
                    (3.0 * x).sin() * (2.0 * y).cos(),
                ]
            })
            .collect();
        let mut fine = vec![[0.0; 3]; 2 * boundary.len()];
        let f = refine_loop(g, &boundary, &mut fine).unwrap();
        assert_eq!(f, Grid::new(10, 6));
        assert_eq!(fine.len(), f.boundary_points());
        let corners = |g: Grid| [0, g.m, g.m + g.n, 2 * g.m + g.n];
        let limit = |pts: &[[f64; 3]], g: Grid, k: usize| {
            if corners(g).contains(&k) {
                return pts[k];
            }
            let n = pts.len();
            let (l, c, r) = (pts[(k + n - 1) % n], pts[k], pts[(k + 1) % n]);
            [0, 1, 2].map(|d| (l[d] + 4.0 * c[d] + r[d]) / 6.0)
        };
        for k in 0..boundary.len() {
            let (a, b) = (limit(&boundary, g, k), limit(&fine, f, 2 * k));
            for d in 0..3 {
                assert!((a[d] - b[d]).abs() < 1e-15, "point {k}: {a:?} {b:?}");
            }
        }
        // The grid of the refined loop is the grid with twice the squares.
        let (i, j) = f.boundary_coordinates(2 * (g.m + 1));
        assert_eq!((i, j), (10, 2));
        // Errors.
        assert_eq!(
            refine_loop(g, &boundary[1..], &mut fine),
            Err(GridError::LoopLength {
                needed: 16,
                given: 15
            })
        );
        assert!(matches!(
            refine_loop(g, &boundary, &mut fine[1..]),
            Err(GridError::Capacity {
                buffer: Buffer::Loop,
                ..
            })
        ));
    }
}
