//! Genus-0 surfaces with `k >= 3` boundaries: an outer loop around holes, cut from one
//! triangle lattice so that every interior vertex has valence 6 ([`LatticeRegion`]).
//!
//! The outer loop and each hole are planned as [`LatticeDisk`]s on one plane (the outer
//! loop's) with one lattice rotation, so their polygons share the lattice's directions.
//! Each hole's polygon is placed at the lattice translation that an affine fit of the
//! outer polygon onto the outer loop's projection maps nearest the hole's points. The
//! region is the outer polygon minus the holes' interiors: its six outer turns are
//! boundary vertices of two faces, each hole's six turns boundary vertices of four, which
//! is Euler's count `6 (2 - k)` with no interior term. The interior starts at the mean of
//! the linear interpolations along the three lattice directions (to whichever boundary
//! each line meets first) and relaxes toward the harmonic extension of all the loops.
//!
//! The outer loop's projection and each hole's must be convex, the holes inside the outer
//! polygon and apart from each other and from it by at least one lattice row; otherwise
//! [`LatticeRegion::plan`] says which, and a user control mesh is needed.

use super::lattice::{LatticeDisk, DIRS, SWEEPS_PER_ROW};
use super::{check_capacity, check_faces, check_loop, frame, BoundaryError, Built};
use crate::scalar::{add, dot, scale, sub, Scalar, Vec3};

/// The most holes a region has.
pub const MAX_HOLES: usize = 8;

/// The most lattice rows a region spans (the interior numbering keeps a row table).
pub const MAX_ROWS: usize = 2048;

/// The most points the outer loop of a region has (the relaxation's cost grows as its
/// cube: 512 points take about two seconds).
pub const MAX_OUTER_POINTS: usize = 512;

/// Why loops could not be spanned by a lattice region. Small and `Copy`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RegionError {
    /// A loop is bad as [`super::disk`] would say (numbered as the loop's points).
    Loop {
        /// The loop: 0 the outer one, 1.. the holes.
        r#loop: usize,
        /// What is wrong with it.
        error: BoundaryError,
    },
    /// No convex lattice polygon fits this loop (its projection on the outer loop's plane
    /// is not convex, or no polygon near its turns closes).
    NotConvex {
        /// The loop: 0 the outer one, 1.. the holes.
        r#loop: usize,
    },
    /// A hole's polygon is not inside the outer one with a lattice row to spare.
    HoleOutside {
        /// The hole (1..).
        hole: usize,
    },
    /// Two holes' polygons touch or overlap.
    HolesMeet {
        /// The first hole (1..).
        first: usize,
        /// The second.
        second: usize,
    },
    /// More holes than [`MAX_HOLES`], or more rows than [`MAX_ROWS`].
    TooLarge,
}

impl core::fmt::Display for RegionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            RegionError::Loop { r#loop, error } => write!(f, "loop {}: {error}", r#loop + 1),
            RegionError::NotConvex { r#loop } => write!(
                f,
                "loop {}: its projection on the outer loop's plane is not convex enough for a lattice region",
                r#loop + 1
            ),
            RegionError::HoleOutside { hole } => write!(
                f,
                "loop {}: a hole must lie inside the outer loop, a lattice row from it",
                hole + 1
            ),
            RegionError::HolesMeet { first, second } => write!(
                f,
                "loops {} and {}: holes must lie apart from each other",
                first + 1,
                second + 1
            ),
            RegionError::TooLarge => write!(
                f,
                "more than {MAX_HOLES} holes, {MAX_OUTER_POINTS} outer points or {MAX_ROWS} lattice rows"
            ),
        }
    }
}

/// Where a lattice point lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Class {
    /// Outside the outer polygon or strictly inside a hole.
    Outside,
    /// On a loop: the mesh vertex.
    Boundary(usize),
    /// An interior point of the region.
    Interior,
}

/// A region of the triangle lattice: the outer loop's polygon minus the holes'. Small and
/// `Copy`; [`LatticeRegion::plan`] makes one, [`LatticeRegion::build`] writes the mesh.
#[derive(Clone, Copy, Debug)]
pub struct LatticeRegion {
    outer: LatticeDisk,
    holes: [Option<(LatticeDisk, (i64, i64))>; MAX_HOLES],
    /// The first mesh vertex of each loop: the outer loop's points, then each hole's.
    first: [usize; MAX_HOLES + 1],
    boundary: usize,
    vertices: usize,
    faces: usize,
}

/// `(a, b)` in axial lattice coordinates to the plane (unit spacing).
fn cartesian(a: i64, b: i64) -> [f64; 2] {
    [
        a as f64 + 0.5 * b as f64,
        0.866_025_403_784_438_6 * b as f64,
    ]
}

/// Solves the 3x3 system `m x = r` (Cramer's rule; `None` when singular).
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    if d.abs() < 1e-300 || !d.is_finite() {
        return None;
    }
    let mut x = [0.0; 3];
    for (c, xc) in x.iter_mut().enumerate() {
        let mut mc = m;
        for row in 0..3 {
            mc[row][c] = r[row];
        }
        *xc = det(mc) / d;
    }
    Some(x)
}

impl LatticeRegion {
    /// Plans the region spanning `outer` (corners `corners`, loop positions) around
    /// `holes`. Every loop runs counter-clockwise about the outer loop's normal (its
    /// vector area): reverse a hole given the other way. Mesh vertices: the outer loop's
    /// points, then each hole's in turn, then the interior.
    pub fn plan<T: Scalar>(
        outer: &[Vec3<T>],
        corners: &[u32],
        holes: &[&[Vec3<T>]],
    ) -> Result<Self, RegionError> {
        if holes.len() > MAX_HOLES || outer.len() > MAX_OUTER_POINTS {
            return Err(RegionError::TooLarge);
        }
        let loop_err = |l: usize| move |error| RegionError::Loop { r#loop: l, error };
        check_loop(outer, 0).map_err(loop_err(0))?;
        let not_convex = |l: usize| {
            move |e| match e {
                BoundaryError::Folded { .. } => RegionError::NotConvex { r#loop: l },
                e => RegionError::Loop {
                    r#loop: l,
                    error: e,
                },
            }
        };
        let (_, plane, psi) = LatticeDisk::plan_in(outer, corners, None).map_err(not_convex(0))?;
        // Planned again on its own plane and rotation: the same turns, its sides now
        // along the lattice directions the holes share.
        let (disk, _, _) =
            LatticeDisk::plan_in(outer, corners, Some((plane, psi))).map_err(not_convex(0))?;
        let f = |p: Vec3<T>| [p[0].to_f64(), p[1].to_f64(), p[2].to_f64()];
        let centre = f(frame(outer).map_err(loop_err(0))?.centre);
        let project = |p: Vec3<T>| {
            let d = sub(f(p), centre);
            [dot(d, plane.u), dot(d, plane.v)]
        };
        // The affine map from the outer polygon's lattice onto its loop's projection:
        // least squares over its points, [x y 1] -> (p, q).
        let mut g = [[0.0f64; 3]; 3];
        let (mut rp, mut rq) = ([0.0f64; 3], [0.0f64; 3]);
        for (i, &p) in outer.iter().enumerate() {
            let (a, b) = disk.point(i);
            let [x, y] = cartesian(a, b);
            let row = [x, y, 1.0];
            let [pp, pq] = project(p);
            for r in 0..3 {
                for c in 0..3 {
                    g[r][c] += row[r] * row[c];
                }
                rp[r] += row[r] * pp;
                rq[r] += row[r] * pq;
            }
        }
        let (Some(mp), Some(mq)) = (solve3(g, rp), solve3(g, rq)) else {
            return Err(RegionError::NotConvex { r#loop: 0 });
        };
        // Its inverse on the plane's points.
        let det = mp[0] * mq[1] - mp[1] * mq[0];
        if det.abs() < 1e-300 {
            return Err(RegionError::NotConvex { r#loop: 0 });
        }
        let to_lattice = |p: [f64; 2]| {
            let (dp, dq) = (p[0] - mp[2], p[1] - mq[2]);
            [
                (mq[1] * dp - mp[1] * dq) / det,
                (-mq[0] * dp + mp[0] * dq) / det,
            ]
        };
        let mut region = LatticeRegion {
            outer: disk,
            holes: [None; MAX_HOLES],
            first: [0; MAX_HOLES + 1],
            boundary: outer.len(),
            vertices: 0,
            faces: 0,
        };
        for (j, hole) in holes.iter().enumerate() {
            check_loop(hole, 0).map_err(loop_err(j + 1))?;
            let (hd, _, _) =
                LatticeDisk::plan_in(hole, &[], Some((plane, psi))).map_err(not_convex(j + 1))?;
            // The translation: the mean of (loop point in lattice coordinates - its
            // polygon point), rounded to the lattice point of least misfit.
            let (mut tx, mut ty) = (0.0, 0.0);
            for (i, &p) in hole.iter().enumerate() {
                let l = to_lattice(project(p));
                let (a, b) = hd.point(i);
                let c = cartesian(a, b);
                tx += l[0] - c[0];
                ty += l[1] - c[1];
            }
            let m = hole.len() as f64;
            let (tx, ty) = (tx / m, ty / m);
            let bt = ty / 0.866_025_403_784_438_6;
            let at = tx - 0.5 * bt;
            let mut best: Option<(f64, (i64, i64))> = None;
            for da in [libm::floor(at) as i64, libm::ceil(at) as i64] {
                for db in [libm::floor(bt) as i64, libm::ceil(bt) as i64] {
                    let mut misfit = 0.0;
                    for (i, &p) in hole.iter().enumerate() {
                        let l = to_lattice(project(p));
                        let (a, b) = hd.point(i);
                        let c = cartesian(a + da, b + db);
                        misfit += (l[0] - c[0]) * (l[0] - c[0]) + (l[1] - c[1]) * (l[1] - c[1]);
                    }
                    if best.is_none_or(|(x, _)| misfit < x) {
                        best = Some((misfit, (da, db)));
                    }
                }
            }
            let Some((_, offset)) = best else {
                return Err(RegionError::HoleOutside { hole: j + 1 });
            };
            region.first[j + 1] = region.boundary;
            region.boundary += hole.len();
            region.holes[j] = Some((hd, offset));
        }
        region.check()?;
        region.measure()?;
        Ok(region)
    }

    /// The holes strictly inside the outer polygon, and apart from each other.
    fn check(&self) -> Result<(), RegionError> {
        let [a0, a1, b0, b1, c0, c1] = self.outer.bounds();
        for (j, h) in self.holes.iter().enumerate() {
            let Some((hd, (oa, ob))) = h else { continue };
            let [ha0, ha1, hb0, hb1, hc0, hc1] = hd.bounds();
            let inside = ha0 + oa > a0
                && ha1 + oa < a1
                && hb0 + ob > b0
                && hb1 + ob < b1
                && hc0 + oa + ob > c0
                && hc1 + oa + ob < c1;
            // Strict inequalities keep its boundary off the outer one; the outer polygon
            // is convex, so the bounding strips inside it put the hexagon inside.
            if !inside || !self.in_outer_strictly(hd, (*oa, *ob)) {
                return Err(RegionError::HoleOutside { hole: j + 1 });
            }
            for (k, other) in self.holes.iter().enumerate().skip(j + 1) {
                let Some((od, (pa, pb))) = other else {
                    continue;
                };
                if Self::polygons_meet(hd, (*oa, *ob), od, (*pa, *pb)) {
                    return Err(RegionError::HolesMeet {
                        first: j + 1,
                        second: k + 1,
                    });
                }
            }
        }
        Ok(())
    }

    /// Every boundary point of hole `hd` at `offset` strictly inside the outer polygon.
    fn in_outer_strictly(&self, hd: &LatticeDisk, offset: (i64, i64)) -> bool {
        let [a0, a1, b0, b1, c0, c1] = self.outer.bounds();
        (0..hd_len(hd)).all(|i| {
            let (a, b) = hd.point(i);
            let (a, b) = (a + offset.0, b + offset.1);
            a > a0 && a < a1 && b > b0 && b < b1 && a + b > c0 && a + b < c1
        })
    }

    /// Two convex lattice polygons share a lattice point (their edges lie on lattice
    /// lines, which cross at lattice points, so disjoint polygons share none).
    fn polygons_meet(p: &LatticeDisk, po: (i64, i64), q: &LatticeDisk, qo: (i64, i64)) -> bool {
        let inside = |d: &LatticeDisk, o: (i64, i64), a: i64, b: i64| {
            let [a0, a1, b0, b1, c0, c1] = d.bounds();
            let (a, b) = (a - o.0, b - o.1);
            a >= a0 && a <= a1 && b >= b0 && b <= b1 && a + b >= c0 && a + b <= c1
        };
        (0..hd_len(p)).any(|i| {
            let (a, b) = p.point(i);
            inside(q, qo, a + po.0, b + po.1)
        }) || (0..hd_len(q)).any(|i| {
            let (a, b) = q.point(i);
            inside(p, po, a + qo.0, b + qo.1)
        })
    }

    /// Where lattice point `(a, b)` lies.
    fn class(&self, a: i64, b: i64) -> Class {
        let [a0, a1, b0, b1, c0, c1] = self.outer.bounds();
        if a < a0 || a > a1 || b < b0 || b > b1 || a + b < c0 || a + b > c1 {
            return Class::Outside;
        }
        if let Some(i) = self.outer.boundary_index(a, b) {
            return Class::Boundary(i);
        }
        for (j, h) in self.holes.iter().enumerate() {
            let Some((hd, (oa, ob))) = h else { continue };
            let (ha, hb) = (a - oa, b - ob);
            let [ha0, ha1, hb0, hb1, hc0, hc1] = hd.bounds();
            if ha >= ha0 && ha <= ha1 && hb >= hb0 && hb <= hb1 && ha + hb >= hc0 && ha + hb <= hc1
            {
                return match hd.boundary_index(ha, hb) {
                    Some(i) => Class::Boundary(self.first[j + 1] + i),
                    None => Class::Outside,
                };
            }
        }
        Class::Interior
    }

    /// Hole `j`'s closed polygon's range of `a` in row `b` (empty when first > last).
    fn hole_row(&self, j: usize, b: i64) -> (i64, i64) {
        let Some(Some((hd, (oa, ob)))) = self.holes.get(j) else {
            return (1, 0);
        };
        let [ha0, ha1, hb0, hb1, hc0, hc1] = hd.bounds();
        let hb = b - ob;
        if hb < hb0 || hb > hb1 {
            return (1, 0);
        }
        (ha0.max(hc0 - hb) + oa, ha1.min(hc1 - hb) + oa)
    }

    /// Whether `(a, b)` is an interior point, and its rank among row `b`'s interior points
    /// (the holes' ranges taken out of the outer polygon's open row).
    fn interior_rank(&self, a: i64, b: i64) -> Option<usize> {
        let [_, _, b0, b1, _, _] = self.outer.bounds();
        let (lo, hi) = self.row(b);
        if b <= b0 || b >= b1 || a <= lo || a >= hi {
            return None;
        }
        let mut before = a - (lo + 1);
        for j in 0..MAX_HOLES {
            let (x0, x1) = self.hole_row(j, b);
            if x0 > x1 {
                continue;
            }
            if a >= x0 && a <= x1 {
                return None;
            }
            if x1 < a {
                before -= x1 - x0 + 1;
            }
        }
        Some(before as usize)
    }

    /// Row `b`'s interior points.
    fn interior_count(&self, b: i64) -> usize {
        let [_, _, b0, b1, _, _] = self.outer.bounds();
        let (lo, hi) = self.row(b);
        if b <= b0 || b >= b1 || hi - lo < 2 {
            return 0;
        }
        let mut count = hi - lo - 1;
        for j in 0..MAX_HOLES {
            let (x0, x1) = self.hole_row(j, b);
            if x0 <= x1 {
                count -= x1 - x0 + 1;
            }
        }
        count.max(0) as usize
    }

    /// The hole whose closed polygon holds `(a, b)`, if any.
    fn hole_of(&self, a: i64, b: i64) -> Option<usize> {
        self.holes.iter().enumerate().find_map(|(j, h)| {
            let (hd, (oa, ob)) = h.as_ref()?;
            let (ha, hb) = (a - oa, b - ob);
            let [ha0, ha1, hb0, hb1, hc0, hc1] = hd.bounds();
            (ha >= ha0 && ha <= ha1 && hb >= hb0 && hb <= hb1 && ha + hb >= hc0 && ha + hb <= hc1)
                .then_some(j)
        })
    }

    /// A lattice triangle of the region: no corner outside it, not all three in one hole.
    fn triangle_in(&self, t: [(i64, i64); 3]) -> bool {
        if t.iter().any(|&(a, b)| self.class(a, b) == Class::Outside) {
            return false;
        }
        let h = self.hole_of(t[0].0, t[0].1);
        !(h.is_some() && t.iter().all(|&(a, b)| self.hole_of(a, b) == h))
    }

    /// Row `b`'s range of `a` in the outer polygon.
    fn row(&self, b: i64) -> (i64, i64) {
        let [a0, a1, _, _, c0, c1] = self.outer.bounds();
        (a0.max(c0 - b), a1.min(c1 - b))
    }

    fn measure(&mut self) -> Result<(), RegionError> {
        let [_, _, b0, b1, _, _] = self.outer.bounds();
        if (b1 - b0 + 1) as usize > MAX_ROWS {
            return Err(RegionError::TooLarge);
        }
        let (mut interior, mut faces) = (0usize, 0usize);
        for b in b0..=b1 {
            let (lo, hi) = self.row(b);
            for a in lo..=hi {
                if self.class(a, b) == Class::Interior {
                    interior += 1;
                }
                if b < b1 {
                    if self.triangle_in([(a, b), (a + 1, b), (a, b + 1)]) {
                        faces += 1;
                    }
                    if self.triangle_in([(a + 1, b), (a + 1, b + 1), (a, b + 1)]) {
                        faces += 1;
                    }
                }
            }
            // A down triangle left of the row's first point.
            if b < b1 && self.triangle_in([(lo, b), (lo, b + 1), (lo - 1, b + 1)]) {
                faces += 1;
            }
        }
        self.vertices = self.boundary + interior;
        self.faces = faces;
        Ok(())
    }

    /// `(vertices, faces)` [`LatticeRegion::build`] writes.
    pub fn size(&self) -> (usize, usize) {
        (self.vertices, self.faces)
    }

    /// Writes the region's mesh: vertices `0..n` the outer loop's points, then each
    /// hole's (the loops it was planned for), then the interior. Faces run
    /// counter-clockwise about the outer loop's normal. Errors:
    /// [`BoundaryError::Capacity`], [`BoundaryError::Folded`] when the positions fold,
    /// [`BoundaryError::CountMismatch`] for loops of other sizes than planned.
    pub fn build<T: Scalar>(
        &self,
        outer: &[Vec3<T>],
        holes: &[&[Vec3<T>]],
        positions: &mut [Vec3<T>],
        faces: &mut [[u32; 3]],
    ) -> Result<Built, BoundaryError> {
        let (nv, nf) = self.size();
        check_capacity(nv, nf, positions.len(), faces.len())?;
        let planned = self.holes.iter().filter(|h| h.is_some()).count();
        if planned != holes.len() || outer.len() != hd_len(&self.outer) {
            return Err(BoundaryError::CountMismatch);
        }
        positions[..outer.len()].copy_from_slice(outer);
        for (j, hole) in holes.iter().enumerate() {
            let (hd, _) = self.holes[j].as_ref().ok_or(BoundaryError::CountMismatch)?;
            if hd_len(hd) != hole.len() {
                return Err(BoundaryError::CountMismatch);
            }
            let s = self.first[j + 1];
            positions[s..s + hole.len()].copy_from_slice(hole);
        }
        let fr = frame(outer)?;
        let [_, _, b0, b1, _, _] = self.outer.bounds();
        let rows = (b1 - b0 + 1) as usize;
        // First interior vertex of each row.
        let mut start = [0usize; MAX_ROWS + 1];
        let mut next = self.boundary;
        for (r, b) in (b0..=b1).enumerate() {
            start[r] = next;
            next += self.interior_count(b);
        }
        start[rows] = next;
        let vertex = |a: i64, b: i64| -> Option<usize> {
            if let Some(rank) = self.interior_rank(a, b) {
                return Some(start[(b - b0) as usize] + rank);
            }
            match self.class(a, b) {
                Class::Boundary(i) => Some(i),
                _ => None,
            }
        };
        // Start: the mean over the three lattice directions of the linear interpolation
        // between the boundary points its line meets first on either side.
        const LINES: [(i64, i64); 3] = [(1, 0), (0, 1), (-1, 1)];
        for b in b0..=b1 {
            let (lo, hi) = self.row(b);
            for a in lo..=hi {
                if self.class(a, b) != Class::Interior {
                    continue;
                }
                let mut p = [T::ZERO; 3];
                for (da, db) in LINES {
                    let walk = |sign: i64| -> (usize, i64) {
                        let mut k = 1;
                        loop {
                            match self.class(a + sign * k * da, b + sign * k * db) {
                                Class::Interior => k += 1,
                                Class::Boundary(i) => return (i, k),
                                Class::Outside => return (0, k),
                            }
                        }
                    };
                    let ((i0, k0), (i1, k1)) = (walk(-1), walk(1));
                    let t = T::from_f64(k0 as f64 / (k0 + k1) as f64);
                    p = add(
                        p,
                        add(positions[i0], scale(t, sub(positions[i1], positions[i0]))),
                    );
                }
                if let Some(v) = vertex(a, b) {
                    positions[v] = scale(T::from_f64(1.0 / 3.0), p);
                }
            }
        }
        // Over-relaxation toward the harmonic interior.
        let omega = T::from_f64(2.0 / (1.0 + libm::sin(core::f64::consts::PI / rows as f64)));
        let sixth = T::from_f64(1.0 / 6.0);
        for _ in 0..SWEEPS_PER_ROW * rows {
            for b in b0..=b1 {
                let (lo, hi) = self.row(b);
                for a in lo..=hi {
                    let Some(rank) = self.interior_rank(a, b) else {
                        continue;
                    };
                    let v = start[(b - b0) as usize] + rank;
                    let mut mean = [T::ZERO; 3];
                    for (na, nb) in DIRS.map(|(da, db)| (a + da, b + db)) {
                        if let Some(w) = vertex(na, nb) {
                            mean = add(mean, positions[w]);
                        }
                    }
                    let x = positions[v];
                    positions[v] = add(x, scale(omega, sub(scale(sixth, mean), x)));
                }
            }
        }
        let mut f = 0;
        let mut emit = |t: [(i64, i64); 3], faces: &mut [[u32; 3]]| {
            if self.triangle_in(t) {
                if let (Some(x), Some(y), Some(z)) = (
                    vertex(t[0].0, t[0].1),
                    vertex(t[1].0, t[1].1),
                    vertex(t[2].0, t[2].1),
                ) {
                    if let Some(slot) = faces.get_mut(f) {
                        *slot = [x as u32, y as u32, z as u32];
                        f += 1;
                    }
                }
            }
        };
        for b in b0..b1 {
            let (lo, hi) = self.row(b);
            emit([(lo, b), (lo, b + 1), (lo - 1, b + 1)], faces);
            for a in lo..=hi {
                emit([(a, b), (a + 1, b), (a, b + 1)], faces);
                emit([(a + 1, b), (a + 1, b + 1), (a, b + 1)], faces);
            }
        }
        check_faces(&positions[..nv], &faces[..f], Some(fr.normal))?;
        Ok(Built {
            vertices: nv,
            faces: f,
            boundary: self.boundary,
        })
    }
}

/// A polygon's loop length.
fn hd_len(d: &LatticeDisk) -> usize {
    (0..6).map(|k| d.side(k)).sum::<i64>() as usize
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec;
    use std::vec::Vec;

    /// `n` points counter-clockwise on the circle of radius `r` about `(x, y)`, heights
    /// `z(x, y)`.
    fn circle(n: usize, r: f64, x: f64, y: f64, z: impl Fn(f64, f64) -> f64) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let t = 2.0 * core::f64::consts::PI * i as f64 / n as f64;
                let (px, py) = (x + r * libm::cos(t), y + r * libm::sin(t));
                [px, py, z(px, py)]
            })
            .collect()
    }

    /// Builds the region; checks Euler's characteristic `2 - k`, the valences (interior
    /// all 6) and the turns (outer loop +6, each hole -6); returns the positions.
    fn check(outer: &[[f64; 3]], holes: &[&[[f64; 3]]]) -> Vec<[f64; 3]> {
        let plan = LatticeRegion::plan(outer, &[], holes).unwrap();
        let (nv, nf) = plan.size();
        let mut p = vec![[0.0; 3]; nv];
        let mut f = vec![[0u32; 3]; nf];
        let built = plan.build(outer, holes, &mut p, &mut f).unwrap();
        assert_eq!((built.vertices, built.faces), (nv, nf));
        let nb: usize = outer.len() + holes.iter().map(|h| h.len()).sum::<usize>();
        assert_eq!(built.boundary, nb);
        let k = 1 + holes.len() as i64;
        let edges = (3 * nf + nb) / 2;
        assert_eq!(nv as i64 - edges as i64 + nf as i64, 2 - k, "Euler");
        let positions = p.clone();
        let around = super::super::lattice::test_support::faces_around(&mut p, &f);
        let mut first = 0;
        for (li, len) in core::iter::once(outer.len())
            .chain(holes.iter().map(|h| h.len()))
            .enumerate()
        {
            let turns: i64 = (first..first + len).map(|v| 3 - around[v].0 as i64).sum();
            assert_eq!(turns, if li == 0 { 6 } else { -6 }, "loop {li}");
            first += len;
        }
        for v in nb..nv {
            assert!(!around[v].1, "vertex {v}");
            assert_eq!(around[v].0, 6, "vertex {v}");
        }
        positions
    }

    #[test]
    fn a_roof_with_two_skylights_is_regular_inside() {
        let z = |x: f64, y: f64| 0.1 * (x * x - y * y);
        let outer = circle(60, 3.0, 0.0, 0.0, z);
        let left = circle(12, 0.6, -1.3, 0.0, z);
        let right = circle(12, 0.6, 1.3, 0.2, z);
        check(&outer, &[&left, &right]);
        // Three holes.
        let top = circle(12, 0.6, 0.0, 1.5, z);
        check(&outer, &[&left, &right, &top]);
    }

    #[test]
    fn holes_that_meet_or_leave_the_outer_loop_are_refused() {
        let z = |_: f64, _: f64| 0.0;
        let outer = circle(60, 3.0, 0.0, 0.0, z);
        let a = circle(12, 0.6, -0.4, 0.0, z);
        let b = circle(12, 0.6, 0.4, 0.0, z);
        assert!(matches!(
            LatticeRegion::plan(&outer, &[], &[&a, &b]),
            Err(RegionError::HolesMeet {
                first: 1,
                second: 2
            })
        ));
        let far = circle(12, 0.6, 2.9, 0.0, z);
        assert!(matches!(
            LatticeRegion::plan(&outer, &[], &[&a, &far]),
            Err(RegionError::HoleOutside { hole: 2 })
        ));
    }
}
