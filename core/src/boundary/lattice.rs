//! Disks cut from the regular triangle lattice: a convex lattice polygon whose boundary has
//! the loop's points, so that every interior vertex has valence 6 ([`LatticeDisk`]).
//!
//! A disk's vertices satisfy `sum over interior (6 - valence) + sum over boundary
//! (4 - valence) = 6`. Loop's rules make the curvature at an interior vertex of valence 4
//! or 5 miss a minimal surface's saddle and diverge from valence 7 on, so this disk puts
//! all of the 6 on the boundary: the loop's boundary vertices lie on 3 faces, except at six
//! *turns* of the lattice polygon (a turn of 60 degrees: 2 faces, valence 3; two turns at
//! one vertex, 120 degrees: 1 face, valence 2). A convex lattice polygon with sides along
//! the six lattice directions (a hexagon; a pentagon, rhombus or triangle where sides
//! have length 0) is the set `a0 <= a <= a1`, `b0 <= b <= b1`, `c0 <= a + b <= c1` in
//! axial coordinates (`e0 = (1, 0)`, `e1 = (0, 1)` at 60 degrees), so the plan is six
//! turn positions on the loop.
//!
//! ## The plan
//!
//! The turns follow the loop's tangent: with `alpha` the direction of the projected
//! control polygon (onto the plane of its vector area), unwrapped, the lattice direction
//! of edge `i` should be `alpha_i` rounded to a multiple of 60 degrees (after a rotation
//! `psi`), so the ideal turn `k` is where `alpha` crosses `psi + (k + 1/2) 60` degrees: a
//! corner of 90 degrees or more takes a turn, a sharp one (120 degrees of turning) two.
//! The polygon must close, `s0 + s5 = s2 + s3` and `s1 + s2 = s4 + s5` for the side
//! lengths `s_k = u_{k+1} - u_k` (turn positions `u_k`), which fixes `u4` and `u5` from
//! `u0..u3`; the plan moves `u0..u3` by at most [`MAX_SHIFT`] points from their ideal
//! positions and keeps the closing polygon nearest the ideal turns (sum of the distances),
//! over 12 rotations `psi`.
//!
//! ## Positions
//!
//! Interior vertices start at the mean over the three lattice directions of the linear
//! interpolation between the two boundary points the lattice line through them meets (for a
//! loop that is an affine image of a lattice polygon, the affine map), then take
//! [`SWEEPS_PER_ROW`] sweeps of successive over-relaxation per lattice row toward the
//! discrete harmonic extension (uniform weights), in a fixed order.

use super::{check_capacity, check_faces, check_loop, frame, BoundaryError, Built};
use crate::scalar::{add, dot, scale, sub, Scalar, Vec3};

/// How far (in loop points) the plan moves a turn from its ideal position to close the
/// polygon.
pub const MAX_SHIFT: i64 = 6;

/// Corners sharper than 120 degrees lean toward one turn (two faces) by this many turns:
/// a corner of 90 degrees takes one turn (two faces of 45 degrees) rather than two (one
/// face of 90), and one face only goes to corners below about 42 degrees. Measured on the pavilion (four
/// corners of about 90 degrees): one face at two corners left interior max |H| at 5% of
/// the boundary's size from the fixed points at 1.8e-2 at level 3, against 2.0e-3 with
/// the 4-sector disk.
pub const CORNER_BIAS: f64 = 0.8;

/// How far (in turns) the projected loop may turn back at a point and still count as
/// convex: 1e-4 turns (0.036 degrees), rounding in a straight side's points.
pub const CONCAVE_TOLERANCE: f64 = 1e-4;

/// Over-relaxation sweeps per lattice row toward the harmonic interior.
pub const SWEEPS_PER_ROW: usize = 4;

/// The most loop points [`LatticeDisk::plan`] plans for (a disk of about 87,000
/// vertices).
pub const MAX_POINTS: usize = 1024;

/// The most corners [`LatticeDisk::plan`] weighs.
pub const MAX_CORNERS: usize = 64;

/// Axial lattice directions `e0..e5`, 60 degrees apart (and a point's six neighbours).
pub(super) const DIRS: [(i64, i64); 6] = [(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)];

/// A disk on a convex lattice polygon: where its six turns lie on the loop, and its size.
/// Small and `Copy`; [`LatticeDisk::plan`] makes one from the loop, [`LatticeDisk::build`]
/// writes the mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LatticeDisk {
    n: usize,
    /// Turn `k` at loop point `turns[k] mod n` (non-decreasing, `turns[5] < turns[0] + n`):
    /// edges from point `turns[k]` to `turns[k + 1]` run along `e_k`.
    turns: [i64; 6],
    /// The region: `a0 <= a <= a1`, `b0 <= b <= b1`, `c0 <= a + b <= c1`; loop point
    /// `turns[0]` at `(0, 0)`.
    bounds: [i64; 6],
    vertices: usize,
    faces: usize,
    /// Side `k` runs along `DIRS[(dir0 + k) % 6]` (0 for a disk on its own; a hole's
    /// polygon shares its outer loop's lattice directions).
    dir0: usize,
}

/// A plane to project loops on: its unit axes `u`, `v = n x u` (`n` its normal).
#[derive(Clone, Copy, Debug)]
pub(super) struct Plane {
    pub(super) u: [f64; 3],
    pub(super) v: [f64; 3],
}

impl Plane {
    /// The plane through normal `n` with `u` along `e`'s projection.
    pub(super) fn along(n: [f64; 3], e: [f64; 3]) -> Plane {
        let mut u = sub(e, scale(dot(e, n), n));
        let lu = libm::sqrt(dot(u, u));
        u = scale(1.0 / lu, u);
        let v = [
            n[1] * u[2] - n[2] * u[1],
            n[2] * u[0] - n[0] * u[2],
            n[0] * u[1] - n[1] * u[0],
        ];
        Plane { u, v }
    }
}

/// The projected direction of edge `i` of the loop, in turns (1 = 360 degrees),
/// unwrapped from edge 0: `alpha[i]`, for `i in 0..n`, into `out` (`n` values); returns the
/// total turning (about 1 for a loop counter-clockwise about its normal).
fn directions<T: Scalar>(pts: &[Vec3<T>], plane: &Plane, out: &mut [f64]) -> f64 {
    let n = pts.len();
    let f = |p: Vec3<T>| [p[0].to_f64(), p[1].to_f64(), p[2].to_f64()];
    let (u, v) = (plane.u, plane.v);
    let mut prev = 0.0;
    for i in 0..n {
        let e = sub(f(pts[(i + 1) % n]), f(pts[i]));
        let a = libm::atan2(dot(e, v), dot(e, u)) / (2.0 * core::f64::consts::PI);
        // Unwrap: the turn at a vertex is in (-1/2, 1/2].
        let mut d = a - (prev - libm::floor(prev));
        if d > 0.5 {
            d -= 1.0;
        } else if d <= -0.5 {
            d += 1.0;
        }
        let cur = if i == 0 { a } else { prev + d };
        out[i] = cur;
        prev = cur;
    }
    // The closing turn, from the last edge back to the first.
    let mut d = out[0] - (prev - libm::floor(prev));
    if d > 0.5 {
        d -= 1.0;
    } else if d <= -0.5 {
        d += 1.0;
    }
    prev + d - out[0]
}

/// Where `alpha` (edge directions, non-decreasing in the ideal case) first reaches
/// `threshold`, as a real position among the loop's points: `i - 1/2 + fraction` (so it
/// rounds to `i`) when edge `i - 1` is below it and edge `i` is not: the turn at point `i`,
/// `fraction` of the way through that point's turning.
fn crossing(alpha: &[f64], threshold: f64, total: f64) -> f64 {
    let n = alpha.len();
    for i in 0..=n {
        let cur = if i < n { alpha[i] } else { alpha[0] + total };
        if cur >= threshold {
            if i == 0 {
                return 0.0;
            }
            let before = alpha[i - 1];
            let t = if cur > before {
                (threshold - before) / (cur - before)
            } else {
                1.0
            };
            return i as f64 - 0.5 + t;
        }
    }
    n as f64
}

impl LatticeDisk {
    /// Plans the disk for `boundary` (as [`super::disk`] takes it) whose points `corners`
    /// (loop positions) are corners: only a corner may take two turns (a point on one
    /// face is a corner of the surface's boundary). `Err` as [`super::disk`] for a bad
    /// loop, and [`BoundaryError::Folded`] (face 0) when no convex lattice polygon fits:
    /// the projected loop is not convex (it turns back somewhere by more than
    /// [`CONCAVE_TOLERANCE`]), or no polygon with turns near the loop's closes.
    pub fn plan<T: Scalar>(boundary: &[Vec3<T>], corners: &[u32]) -> Result<Self, BoundaryError> {
        Self::plan_in(boundary, corners, None).map(|(d, _, _)| d)
    }

    /// [`LatticeDisk::plan`]; with `common`, projected on that plane and with its lattice
    /// rotation `psi` (a hole's polygon then shares the outer loop's lattice). Returns
    /// the plan, the plane and the rotation used.
    pub(super) fn plan_in<T: Scalar>(
        boundary: &[Vec3<T>],
        corners: &[u32],
        common: Option<(Plane, f64)>,
    ) -> Result<(Self, Plane, f64), BoundaryError> {
        let n = boundary.len();
        if n < 3 {
            return Err(BoundaryError::TooFewPoints);
        }
        check_loop(boundary, 0)?;
        let fr = frame(boundary)?;
        // The directions and the corners' wishes live in fixed scratch on the stack
        // (8.5 KB): longer loops, or more corners, get no lattice disk.
        if n > MAX_POINTS {
            return Err(BoundaryError::Folded { face: 0 });
        }
        let mut alpha = [0.0f64; MAX_POINTS];
        let f = |p: Vec3<T>| [p[0].to_f64(), p[1].to_f64(), p[2].to_f64()];
        let plane = match common {
            Some((plane, _)) => plane,
            // u along the first edge's projection.
            None => Plane::along(f(fr.normal), sub(f(boundary[1 % n]), f(boundary[0]))),
        };
        let total = directions(boundary, &plane, &mut alpha[..n]);
        let alpha = &alpha[..n];
        // A loop of total turning other than one turn, or whose projection turns back
        // anywhere (a concave stretch, which the convex polygon's rows would cross), is
        // not a convex lattice polygon's.
        if libm::fabs(total - 1.0) > 1e-6 {
            return Err(BoundaryError::Folded { face: 0 });
        }
        for i in 0..n {
            let next = if i + 1 < n {
                alpha[i + 1]
            } else {
                alpha[0] + total
            };
            if next < alpha[i] - CONCAVE_TOLERANCE {
                return Err(BoundaryError::Folded { face: 0 });
            }
        }
        // A corner of angle theta wants 3 - theta / 60 degrees turns (theta / 60 faces);
        // missing that by one turn costs as much as moving a turn a third of the loop.
        if corners.len() > MAX_CORNERS {
            return Err(BoundaryError::Folded { face: 0 });
        }
        let mut wanted = [0.0f64; MAX_CORNERS];
        for (w, &c) in wanted.iter_mut().zip(corners) {
            let c = c as usize % n;
            let f = |p: Vec3<T>| [p[0].to_f64(), p[1].to_f64(), p[2].to_f64()];
            let p = f(boundary[c]);
            let a = sub(f(boundary[(c + n - 1) % n]), p);
            let b = sub(f(boundary[(c + 1) % n]), p);
            let cos = dot(a, b) / libm::sqrt(dot(a, a) * dot(b, b));
            let theta = libm::acos(cos.clamp(-1.0, 1.0)) * 3.0 / core::f64::consts::PI;
            let turns = (3.0 - theta).max(0.0);
            *w = if turns > 1.0 {
                (turns - CORNER_BIAS).clamp(1.0, 2.0)
            } else {
                turns
            };
        }
        let corner_weight = n as f64 / 3.0;
        let mut best: Option<(f64, [i64; 6], f64)> = None;
        // The rotations tried: 12 from the first edge's direction, or the common one
        // turned by the sixth of a turn that brings it within 1/12 of that direction.
        let fixed = common.map(|(_, psi)| psi + libm::round((alpha[0] - psi) * 6.0) / 6.0);
        let rotations = if fixed.is_some() { 1 } else { 12 };
        for rot in 0..rotations {
            let psi = fixed.unwrap_or(alpha[0] - 1.0 / 12.0 + rot as f64 / 72.0);
            let mut ideal = [0.0f64; 6];
            for (k, x) in ideal.iter_mut().enumerate() {
                *x = crossing(alpha, psi + (k as f64 + 0.5) / 6.0, total);
            }
            let round = |x: f64| libm::round(x) as i64;
            let n_ = n as i64;
            for d0 in -MAX_SHIFT..=MAX_SHIFT {
                for d1 in -MAX_SHIFT..=MAX_SHIFT {
                    for d2 in -MAX_SHIFT..=MAX_SHIFT {
                        for d3 in -MAX_SHIFT..=MAX_SHIFT {
                            let u0 = round(ideal[0]) + d0;
                            let u1 = round(ideal[1]) + d1;
                            let u2 = round(ideal[2]) + d2;
                            let u3 = round(ideal[3]) + d3;
                            let u4 = u0 + u1 + n_ - u3;
                            let u5 = u2 + u3 - u0;
                            let u = [u0, u1, u2, u3, u4, u5];
                            if !Self::valid(&u, n_, corners) {
                                continue;
                            }
                            let mut cost = 0.0;
                            for k in 0..6 {
                                cost += libm::fabs(u[k] as f64 - ideal[k]);
                            }
                            for (&c, &want) in corners.iter().zip(&wanted[..corners.len()]) {
                                let at = u.iter().filter(|&&x| x.rem_euclid(n_) == c as i64);
                                cost += corner_weight * libm::fabs(at.count() as f64 - want);
                            }
                            if best.is_none_or(|(c, _, _)| cost < c) {
                                best = Some((cost, u, psi));
                            }
                        }
                    }
                }
            }
        }
        let Some((_, turns, psi)) = best else {
            return Err(BoundaryError::Folded { face: 0 });
        };
        // With a common lattice, side k's direction is absolute: edges whose angle is
        // within 1/12 turn of `psi + j / 6` run along `e_j`; side 0 follows turn 0.
        let dir0 = match fixed {
            Some(_) => {
                let base = libm::round((alpha[0] - common.map_or(0.0, |c| c.1)) * 6.0) as i64;
                (base + 1).rem_euclid(6) as usize
            }
            None => 0,
        };
        let mut d = LatticeDisk {
            n,
            turns,
            bounds: [0; 6],
            vertices: 0,
            faces: 0,
            dir0,
        };
        d.measure();
        Ok((d, plane, psi))
    }

    /// Turn positions that make a convex lattice polygon: non-decreasing within one turn
    /// of the loop, no three turns at one point (a point on no face), at least three
    /// sides, two turns only at corners.
    fn valid(u: &[i64; 6], n: i64, corners: &[u32]) -> bool {
        for k in 0..5 {
            if u[k + 1] < u[k] {
                return false;
            }
        }
        if u[5] >= u[0] + n {
            return false;
        }
        let side = |k: usize| {
            if k == 5 {
                u[0] + n - u[5]
            } else {
                u[k + 1] - u[k]
            }
        };
        let mut sides = 0;
        for k in 0..6 {
            if side(k) == 0 && side((k + 1) % 6) == 0 {
                return false;
            }
            if side(k) == 0 {
                // Turns k and k + 1 at one point.
                let at = u[(k + 1) % 6].rem_euclid(n) as u32;
                if !corners.contains(&at) {
                    return false;
                }
            }
            if side(k) > 0 {
                sides += 1;
            }
        }
        sides >= 3
    }

    /// Side `k`'s length in lattice edges.
    pub(super) fn side(&self, k: usize) -> i64 {
        if k == 5 {
            self.turns[0] + self.n as i64 - self.turns[5]
        } else {
            self.turns[k + 1] - self.turns[k]
        }
    }

    /// Side `k`'s lattice direction.
    pub(super) fn dir(&self, k: usize) -> (i64, i64) {
        DIRS[(self.dir0 + k) % 6]
    }

    /// The lattice point of turn `k`'s loop point.
    pub(super) fn corner(&self, k: usize) -> (i64, i64) {
        let (mut a, mut b) = (0, 0);
        for j in 0..k {
            let dir = self.dir(j);
            a += dir.0 * self.side(j);
            b += dir.1 * self.side(j);
        }
        (a, b)
    }

    /// The lattice point of loop point `i`.
    pub(super) fn point(&self, i: usize) -> (i64, i64) {
        let n = self.n as i64;
        // Steps from turn 0's point.
        let mut steps = (i as i64 - self.turns[0]).rem_euclid(n);
        let (mut a, mut b) = (0, 0);
        for k in 0..6 {
            let s = self.side(k).min(steps);
            let dir = self.dir(k);
            a += dir.0 * s;
            b += dir.1 * s;
            steps -= s;
        }
        (a, b)
    }

    /// The region's bounds `[a0, a1, b0, b1, c0, c1]`.
    pub(super) fn bounds(&self) -> [i64; 6] {
        self.bounds
    }

    fn measure(&mut self) {
        let (mut a0, mut a1, mut b0, mut b1, mut c0, mut c1) = (0, 0, 0, 0, 0, 0);
        for k in 0..6 {
            let (a, b) = self.corner(k);
            a0 = a0.min(a);
            a1 = a1.max(a);
            b0 = b0.min(b);
            b1 = b1.max(b);
            c0 = c0.min(a + b);
            c1 = c1.max(a + b);
        }
        self.bounds = [a0, a1, b0, b1, c0, c1];
        let (mut v, mut f) = (0usize, 0usize);
        for b in b0..=b1 {
            let (lo, hi) = self.row(b);
            v += (hi - lo + 1) as usize;
            if b < b1 {
                let (lo1, hi1) = self.row(b + 1);
                // Up triangles (a, b), (a + 1, b), (a, b + 1); down ones (a + 1, b),
                // (a + 1, b + 1), (a, b + 1).
                for a in lo.min(lo1) - 1..=hi.max(hi1) {
                    if Self::up(a, (lo, hi), (lo1, hi1)) {
                        f += 1;
                    }
                    if Self::down(a, (lo, hi), (lo1, hi1)) {
                        f += 1;
                    }
                }
            }
        }
        self.vertices = v;
        self.faces = f;
    }

    /// The up triangle `(a, b), (a + 1, b), (a, b + 1)` lies in the region, rows `b` and
    /// `b + 1` spanning `row` and `next`.
    fn up(a: i64, row: (i64, i64), next: (i64, i64)) -> bool {
        a >= row.0 && a < row.1 && a >= next.0 && a <= next.1
    }

    /// The down triangle `(a + 1, b), (a + 1, b + 1), (a, b + 1)` lies in the region.
    fn down(a: i64, row: (i64, i64), next: (i64, i64)) -> bool {
        a + 1 >= row.0 && a < row.1 && a >= next.0 && a < next.1
    }

    /// Row `b`'s range of `a`.
    fn row(&self, b: i64) -> (i64, i64) {
        let [a0, a1, _, _, c0, c1] = self.bounds;
        (a0.max(c0 - b), a1.min(c1 - b))
    }

    /// `(vertices, faces)` [`LatticeDisk::build`] writes.
    pub fn size(&self) -> (usize, usize) {
        (self.vertices, self.faces)
    }

    /// Loop points (mesh vertices `0..n`) with two faces (one lattice turn) or one (two).
    pub fn turns(&self) -> [usize; 6] {
        self.turns.map(|u| (u.rem_euclid(self.n as i64)) as usize)
    }

    /// The loop point at lattice point `(a, b)`, if it is on the polygon's boundary.
    pub(super) fn boundary_index(&self, a: i64, b: i64) -> Option<usize> {
        for k in 0..6 {
            let (ca, cb) = self.corner(k);
            let (da, db) = self.dir(k);
            let s = self.side(k);
            let (ra, rb) = (a - ca, b - cb);
            // On side k: (ra, rb) = j (da, db), 0 <= j <= s.
            let j = if da != 0 { ra / da } else { rb / db };
            if j >= 0 && j <= s && ra == j * da && rb == j * db {
                let i = (self.turns[k] + j).rem_euclid(self.n as i64);
                return Some(i as usize);
            }
        }
        None
    }

    /// Interior points of row `b`: `(first a, last a)`, empty when first > last.
    fn interior_row(&self, b: i64) -> (i64, i64) {
        let [a0, a1, b0, b1, c0, c1] = self.bounds;
        if b <= b0 || b >= b1 {
            return (1, 0);
        }
        ((a0 + 1).max(c0 + 1 - b), (a1 - 1).min(c1 - 1 - b))
    }

    /// Writes the disk spanning `boundary` (the loop it was planned for) into `positions`
    /// and `faces`, which must hold at least [`LatticeDisk::size`] elements. Vertices `0..n`
    /// are the loop's points; faces are counter-clockwise about the loop's normal.
    /// Errors: [`BoundaryError::Capacity`], [`BoundaryError::Folded`] when the positions
    /// fold (a projected area along the loop's normal that is not positive), and those of
    /// [`LatticeDisk::plan`] for a different loop.
    pub fn build<T: Scalar>(
        &self,
        boundary: &[Vec3<T>],
        positions: &mut [Vec3<T>],
        faces: &mut [[u32; 3]],
    ) -> Result<Built, BoundaryError> {
        let n = self.n;
        if boundary.len() != n {
            return Err(BoundaryError::CountMismatch);
        }
        let (nv, nf) = self.size();
        check_capacity(nv, nf, positions.len(), faces.len())?;
        let fr = frame(boundary)?;
        positions[..n].copy_from_slice(boundary);
        let [_, _, b0, b1, _, _] = self.bounds;
        // Interior vertex numbers: n + rank in row order.
        let interior_start = |b: i64| -> usize {
            let mut s = n;
            for r in b0..b {
                let (lo, hi) = self.interior_row(r);
                if hi >= lo {
                    s += (hi - lo + 1) as usize;
                }
            }
            s
        };
        // `start`: row b's first interior vertex number (unused for boundary points).
        let index = |a: i64, b: i64, start: usize| -> usize {
            let (lo, hi) = self.interior_row(b);
            if a >= lo && a <= hi {
                return start + (a - lo) as usize;
            }
            // A lattice point of the region that is not interior is on the boundary.
            self.boundary_index(a, b).unwrap_or(0)
        };
        // Start: the mean over the three lattice directions of the linear interpolation
        // between the boundary points the lattice line through the point meets.
        let [_, _, _, _, c0, c1] = self.bounds;
        for b in b0..=b1 {
            let (lo, hi) = self.interior_row(b);
            let start = interior_start(b);
            for a in lo..=hi {
                let mut p = [T::ZERO; 3];
                // Along e0 (b fixed), e1 (a fixed), e2 (a + b fixed).
                let (rl, rh) = self.row(b);
                let (cl, ch) = (b0.max(c0 - a), b1.min(c1 - a));
                let lines = [
                    ((rl, b), (rh, b), (a - rl) as f64 / (rh - rl) as f64),
                    ((a, cl), (a, ch), (b - cl) as f64 / (ch - cl) as f64),
                    self.diagonal(a, b),
                ];
                for (s, e, t) in lines {
                    let ps = positions[index(s.0, s.1, 0)];
                    let pe = positions[index(e.0, e.1, 0)];
                    p = add(p, add(ps, scale(T::from_f64(t), sub(pe, ps))));
                }
                positions[start + (a - lo) as usize] = scale(T::from_f64(1.0 / 3.0), p);
            }
        }
        // Over-relaxation toward the harmonic interior.
        let rows = (b1 - b0 + 1) as usize;
        let omega = T::from_f64(2.0 / (1.0 + libm::sin(core::f64::consts::PI / (rows as f64))));
        let sixth = T::from_f64(1.0 / 6.0);
        for _ in 0..SWEEPS_PER_ROW * rows {
            for b in b0..=b1 {
                let (lo, hi) = self.interior_row(b);
                if hi < lo {
                    continue;
                }
                let (s0, sm, sp) = (
                    interior_start(b),
                    interior_start(b - 1),
                    interior_start(b + 1),
                );
                for a in lo..=hi {
                    let mut mean = [T::ZERO; 3];
                    for (na, nb) in DIRS.map(|(da, db)| (a + da, b + db)) {
                        let st = if nb == b {
                            s0
                        } else if nb < b {
                            sm
                        } else {
                            sp
                        };
                        mean = add(mean, positions[index(na, nb, st)]);
                    }
                    let v = s0 + (a - lo) as usize;
                    let x = positions[v];
                    positions[v] = add(x, scale(omega, sub(scale(sixth, mean), x)));
                }
            }
        }
        // Faces, counter-clockwise in the lattice (and so about the loop's normal).
        let mut f = 0;
        for b in b0..b1 {
            let (lo, hi) = self.row(b);
            let (lo1, hi1) = self.row(b + 1);
            let (s0, s1) = (interior_start(b), interior_start(b + 1));
            for a in lo.min(lo1) - 1..=hi.max(hi1) {
                if Self::up(a, (lo, hi), (lo1, hi1)) {
                    faces[f] = [index(a, b, s0), index(a + 1, b, s0), index(a, b + 1, s1)]
                        .map(|x| x as u32);
                    f += 1;
                }
                if Self::down(a, (lo, hi), (lo1, hi1)) {
                    faces[f] = [
                        index(a + 1, b, s0),
                        index(a + 1, b + 1, s1),
                        index(a, b + 1, s1),
                    ]
                    .map(|x| x as u32);
                    f += 1;
                }
            }
        }
        check_faces(&positions[..nv], &faces[..f], Some(fr.normal))?;
        Ok(Built {
            vertices: nv,
            faces: f,
            boundary: n,
        })
    }

    /// The lattice line through `(a, b)` along `e2` (`a + b` fixed): its two boundary
    /// points and the fraction of the way `(a, b)` lies from the first.
    fn diagonal(&self, a: i64, b: i64) -> ((i64, i64), (i64, i64), f64) {
        let [a0, a1, b0, b1, _, _] = self.bounds;
        let c = a + b;
        // Points (a', c - a'): a0 <= a' <= a1 and b0 <= c - a' <= b1.
        let lo = a0.max(c - b1);
        let hi = a1.min(c - b0);
        (
            (lo, c - lo),
            (hi, c - hi),
            (a - lo) as f64 / (hi - lo) as f64,
        )
    }
}

/// What the tests of this module and of the regions share.
#[cfg(test)]
pub(super) mod test_support {
    extern crate std;
    use crate::mesh::{ControlMesh, MeshLayout, TagOptions};
    use std::vec::Vec;

    /// Validates `(p, f)` with `ControlMesh::new`; each vertex's faces and whether it is
    /// on the boundary.
    pub(in crate::boundary) fn faces_around(
        p: &mut [[f64; 3]],
        f: &[[u32; 3]],
    ) -> Vec<(usize, bool)> {
        let l = MeshLayout::new(p.len(), f.len());
        let (mut w, mut by, mut sc) = (
            std::vec![0u32; l.words()],
            std::vec![0u8; l.bytes()],
            std::vec![0.0; l.scalars()],
        );
        let m = ControlMesh::new(p, f, &mut w, &mut by, &mut sc, &TagOptions::default()).unwrap();
        (0..m.vertex_count() as u32)
            .map(|v| (m.for_each_outgoing(v, |_, _| {}), m.is_boundary_vertex(v)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec;
    use std::vec::Vec;

    /// A polygon of `corners` corners on the unit circle, `per_side` intervals a side,
    /// heights `h cos 2 theta` at the corners and `bump sin(pi t)` along each side.
    fn polygon(corners: usize, per_side: usize, h: f64, bump: f64) -> Vec<[f64; 3]> {
        let c: Vec<[f64; 3]> = (0..corners)
            .map(|i| {
                let t = 2.0 * core::f64::consts::PI * i as f64 / corners as f64;
                [libm::cos(t), libm::sin(t), h * libm::cos(2.0 * t)]
            })
            .collect();
        let mut pts = vec![];
        for i in 0..corners {
            let (a, b) = (c[i], c[(i + 1) % corners]);
            for j in 0..per_side {
                let t = j as f64 / per_side as f64;
                let z = bump * libm::sin(core::f64::consts::PI * t);
                pts.push([
                    a[0] + (b[0] - a[0]) * t,
                    a[1] + (b[1] - a[1]) * t,
                    a[2] + (b[2] - a[2]) * t + z,
                ]);
            }
        }
        pts
    }

    /// Plans and builds the disk, validates it with `ControlMesh::new`; returns the faces
    /// of each boundary vertex and the valence of each interior one.
    fn build(pts: &[[f64; 3]], corners: &[u32]) -> (Vec<usize>, Vec<usize>, Vec<[f64; 3]>) {
        let plan = LatticeDisk::plan(pts, corners)
            .unwrap_or_else(|e| panic!("{} points, corners {corners:?}: {e:?}", pts.len()));
        let (nv, nf) = plan.size();
        let mut p = vec![[0.0; 3]; nv];
        let mut f = vec![[0u32; 3]; nf];
        let built = plan.build(pts, &mut p, &mut f).unwrap();
        assert_eq!(
            (built.vertices, built.faces, built.boundary),
            (nv, nf, pts.len())
        );
        assert_eq!(&p[..pts.len()], pts);
        // Euler: a disk has V - E + F = 1 with 2 E = 3 F + n.
        assert_eq!(2 * (nv + nf) - (3 * nf + pts.len()), 2);
        let positions = p.clone();
        let mut boundary = vec![];
        let mut interior = vec![];
        for (v, (count, on_boundary)) in super::test_support::faces_around(&mut p, &f)
            .into_iter()
            .enumerate()
        {
            assert_eq!(on_boundary, v < pts.len(), "vertex {v}");
            if on_boundary {
                boundary.push(count);
            } else {
                interior.push(count);
            }
        }
        (boundary, interior, positions)
    }

    /// Every interior vertex is regular; the boundary's six turns are vertices of two faces
    /// (or one, two turns at a sharp corner), the rest lie on three.
    #[test]
    fn polygons_and_circles_are_regular_inside() {
        let mut cases: Vec<(Vec<[f64; 3]>, Vec<u32>)> = vec![];
        for corners in 3..=6 {
            let pts = polygon(corners, 8, 0.3, 0.0);
            cases.push((pts, (0..corners as u32).map(|c| 8 * c).collect()));
        }
        for n in [12, 24, 37, 50, 64] {
            cases.push((polygon(n, 1, 0.2, 0.0), vec![]));
        }
        for (pts, corners) in &cases {
            let (boundary, interior, _) = build(pts, corners);
            assert!(
                interior.iter().all(|&v| v == 6),
                "{} points: {interior:?}",
                pts.len()
            );
            let turns: usize = boundary.iter().map(|&f| 3 - f).sum();
            assert_eq!(turns, 6, "{} points: {boundary:?}", pts.len());
            for (i, &f) in boundary.iter().enumerate() {
                assert!(f == 3 || f == 2 || (f == 1 && corners.contains(&(i as u32))));
            }
        }
    }

    /// A 90-degree corner takes two faces and a sharp one (30 degrees), named a corner, one;
    /// not named a corner, it keeps two.
    #[test]
    fn only_corners_take_one_face() {
        let square = polygon(4, 8, 0.0, 0.0);
        let (b, _, _) = build(&square, &[0, 8, 16, 24]);
        assert_eq!([b[0], b[8], b[16], b[24]], [2, 2, 2, 2]);
        // An isosceles triangle with a 30-degree apex at point 0, 10 intervals a leg.
        let (apex, l) = ([0.0, 0.0, 0.0], 1.0f64);
        let half = 15f64.to_radians();
        let p1 = [l * libm::cos(half), -l * libm::sin(half), 0.1];
        let p2 = [l * libm::cos(half), l * libm::sin(half), -0.1];
        let mut tri = vec![];
        for (a, b, k) in [(apex, p1, 10), (p1, p2, 3), (p2, apex, 10)] {
            for j in 0..k {
                let t = j as f64 / k as f64;
                tri.push([
                    a[0] + (b[0] - a[0]) * t,
                    a[1] + (b[1] - a[1]) * t,
                    a[2] + (b[2] - a[2]) * t,
                ]);
            }
        }
        let (b, _, _) = build(&tri, &[0, 10, 13]);
        assert_eq!(b[0], 1, "{b:?}");
        let (b, _, _) = build(&tri, &[10, 13]);
        assert!(b[0] >= 2, "{b:?}");
    }

    /// The interior of a loop that is an affine image of a lattice polygon's boundary is
    /// that affine image of the lattice: in the image's plane, and each interior vertex
    /// the mean of its six neighbours (the start is exact, the harmonic sweeps keep it).
    #[test]
    fn affine_images_of_lattice_polygons_are_reproduced() {
        // The hexagon of sides 5, 3, 4, 5, 3, 4 in axial coordinates, from (0, 0).
        let sides = [5i64, 3, 4, 5, 3, 4];
        let map = |a: i64, b: i64| -> [f64; 3] {
            let (x, y) = (
                a as f64 + 0.5 * b as f64,
                0.866_025_403_784_438_6 * b as f64,
            );
            [
                1.3 * x + 0.4 * y + 2.0,
                -0.2 * x + 0.9 * y - 1.0,
                0.3 * x - 0.5 * y + 0.25,
            ]
        };
        let (mut a, mut b) = (0i64, 0i64);
        let mut pts = vec![];
        for (k, &s) in sides.iter().enumerate() {
            for _ in 0..s {
                pts.push(map(a, b));
                a += DIRS[k].0;
                b += DIRS[k].1;
            }
        }
        assert_eq!((a, b), (0, 0));
        let plan = LatticeDisk::plan(&pts, &[]).unwrap();
        let (nv, nf) = plan.size();
        let mut p = vec![[0.0; 3]; nv];
        let mut f = vec![[0u32; 3]; nf];
        plan.build(&pts, &mut p, &mut f).unwrap();
        // The plane of the map: normal u x v for its images of e0 and e1.
        let (o, u, v) = (map(0, 0), map(1, 0), map(0, 1));
        let (u, v) = (sub(u, o), sub(v, o));
        let nrm = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let mut sum = vec![[0.0; 3]; nv];
        let mut count = vec![0usize; nv];
        for t in &f {
            for k in 0..3 {
                let (x, y) = (t[k] as usize, t[(k + 1) % 3] as usize);
                sum[x] = add(sum[x], p[y]);
                count[x] += 1;
                sum[y] = add(sum[y], p[x]);
                count[y] += 1;
            }
        }
        for q in pts.len()..nv {
            assert!(
                dot(sub(p[q], o), nrm).abs() < 1e-12,
                "vertex {q} off the plane"
            );
            // Each interior edge was counted twice (once per face).
            assert_eq!(count[q], 12, "vertex {q}");
            let mean = scale(1.0 / 12.0, sum[q]);
            let d = sub(mean, p[q]);
            assert!(
                dot(d, d).sqrt() < 1e-12,
                "vertex {q}: {d:?} from its neighbours' mean"
            );
        }
    }

    #[test]
    fn loops_no_lattice_polygon_fits_are_refused() {
        // A star with deep reflex turns.
        let star: Vec<[f64; 3]> = (0..40)
            .map(|i| {
                let t = 2.0 * core::f64::consts::PI * i as f64 / 40.0;
                let r = if i % 2 == 0 { 1.0 } else { 0.4 };
                [r * libm::cos(t), r * libm::sin(t), 0.0]
            })
            .collect();
        assert_eq!(
            LatticeDisk::plan(&star, &[]),
            Err(BoundaryError::Folded { face: 0 })
        );
        // A figure eight turns by zero in all.
        let eight: Vec<[f64; 3]> = (0..40)
            .map(|i| {
                let t = 2.0 * core::f64::consts::PI * i as f64 / 40.0;
                [
                    libm::sin(t),
                    libm::sin(t) * libm::cos(t) + 0.01 * libm::cos(t),
                    0.0,
                ]
            })
            .collect();
        assert!(LatticeDisk::plan(&eight, &[]).is_err());
        assert_eq!(
            LatticeDisk::plan(&star[..2], &[]),
            Err(BoundaryError::TooFewPoints)
        );
    }
}
