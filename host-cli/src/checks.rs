//! What is checked on every solved surface before anything is written (folds, degenerate
//! faces, curvature blowing up, where the normals point), and the causes named when a solve fails.
//!
//! The samples are the seven degree-5 points of every control face (the paper's
//! "Gaussian quadrature knots"): their mean curvature gives the summary's `max |H|`
//! figures, their normals `du x dv` the fold checks. A limit surface folds where its
//! parametrization's Jacobian changes sign: there the normals of neighbouring samples
//! point against each other. A minimal surface never does that, and no honest
//! discretization of one at the resolutions the solver accepts has neighbouring face
//! normals more than 90 degrees apart, so a reversal is reported, never smoothed over.

use anyhow::{anyhow, Result};
use serde_json::{json, Value};
use soapfilm_core::mesh::{ControlMesh, NONE};
use soapfilm_core::quadrature::RULE7;
use soapfilm_core::{evaluate, Scalar, VertexTag};

/// Distances from the fixed control points, as fractions of the boundary's size, at which
/// the summary's `max_abs_h_by_distance` is taken (the first is `INTERIOR_DISTANCE`).
pub const PROFILE_DISTANCES: [f64; 5] = [
    soapfilm_core::flow::INTERIOR_DISTANCE,
    0.07,
    0.10,
    0.15,
    0.20,
];

/// `|H|` times the boundary's size, at least `INTERIOR_DISTANCE` times the size from every
/// corner, above which a solved surface counts as blowing up. Minimal surfaces stay far
/// below it: the nine models at levels 0 to 2 and the files in `data/` at most 47 (the
/// helicoid at level 1, at its boundary). At a re-entrant corner the film's own curvature
/// grows without bound and with the level (`data/roof-two-skylights.obj`, its skylight
/// corners: 369, 135, 512, 8987 at levels 0 to 3, and 7.3 at most away from them), so
/// corners are left out. Away from the boundary the core's own pinch test (100) already
/// stops a run.
pub const BLOW_UP_CURVATURE: f64 = 1000.0;

/// Neighbouring triangles of the fold check's grid (a quarter of a control face's edge
/// apart) whose normals' cosine is below this, away from corners, are a wrinkle: the
/// surface creases between samples where a smooth film does not. On the nine models at
/// levels 0 to 2 and the files in `data/` the smallest is 0.96 (the freeform annulus at
/// level 0; 0.62 at the re-entrant skylight corners of `data/roof-two-skylights.obj`,
/// which are left out); a twisted annulus mesh solved reaches 0.26.
pub const WRINKLE_COS: f64 = 0.5;

/// A sample's metric `|du x dv|` below this fraction of its face's largest counts as
/// degenerate (the parametrization collapses there).
pub const DEGENERATE_METRIC: f64 = 1e-8;

/// An annulus whose area at a failure is at least this fraction of the loops' own
/// spanning areas (the films spanning each loop on its own, bounded below by the loops'
/// vector areas) was becoming two disks joined by a thread: the film breaks.
pub const BREAKING_AREA_FRACTION: f64 = 0.97;

/// The distance from a point to the nearest of a set of points, exactly as the brute
/// force minimum over all of them, in about `O(sqrt n)` per query for points along
/// curves: the points sorted by `x`, scanned outward from the query's `x` until the gap
/// in `x` alone exceeds the best distance found.
pub struct Nearest {
    points: Vec<[f64; 3]>,
}

impl Nearest {
    pub fn new(mut points: Vec<[f64; 3]>) -> Nearest {
        points.sort_by(|a, b| a[0].total_cmp(&b[0]));
        Nearest { points }
    }

    pub fn distance(&self, p: [f64; 3]) -> f64 {
        let d = |q: &[f64; 3]| len(sub(*q, p));
        // The computed distance is at least the x gap up to rounding; the margin keeps
        // the nearest point inside the scan, so the minimum is the brute force one.
        let beyond = |gap: f64, best: f64| gap > best * (1.0 + 1e-9);
        let k = self.points.partition_point(|q| q[0] < p[0]);
        let mut best = f64::INFINITY;
        for q in &self.points[k..] {
            if beyond(q[0] - p[0], best) {
                break;
            }
            best = best.min(d(q));
        }
        for q in self.points[..k].iter().rev() {
            if beyond(p[0] - q[0], best) {
                break;
            }
            best = best.min(d(q));
        }
        best
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn len(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = len(a);
    if l > 0.0 {
        a.map(|c| c / l)
    } else {
        [0.0; 3]
    }
}

/// The boundary loops of `mesh`, each as its vertices along the boundary half-edges,
/// numbered as the input's loops are: by their smallest vertex (the meshes built from
/// loops put loop 1's points first, then loop 2's, ...; refinement keeps the numbers).
pub fn boundary_loops<T: Scalar>(mesh: &ControlMesh<'_, T>) -> Vec<Vec<u32>> {
    let halves = 3 * mesh.face_count() as u32;
    let mut seen = vec![false; halves as usize];
    let mut next_of = std::collections::HashMap::new();
    for h in 0..halves {
        if mesh.twin(h) == NONE {
            next_of.insert(mesh.origin(h), h);
        }
    }
    let mut loops = vec![];
    for h in 0..halves {
        if mesh.twin(h) != NONE || seen[h as usize] {
            continue;
        }
        let mut l = vec![];
        let mut e = h;
        while !seen[e as usize] {
            seen[e as usize] = true;
            l.push(mesh.origin(e));
            match next_of.get(&mesh.target(e)) {
                Some(&n) => e = n,
                None => break,
            }
        }
        loops.push(l);
    }
    loops.sort_by_key(|l| l.iter().copied().min().unwrap_or(u32::MAX));
    loops
}

/// The vector area of a closed polygon (half the sum of `p_i x p_{i+1}`).
fn vector_area(points: &[[f64; 3]]) -> [f64; 3] {
    let n = points.len();
    let mut a = [0.0; 3];
    for i in 0..n {
        let c = cross(points[i], points[(i + 1) % n]);
        for d in 0..3 {
            a[d] += 0.5 * c[d];
        }
    }
    a
}

/// The boundary of a mesh, for naming places and causes.
pub struct Boundary {
    /// Each loop's points.
    loops: Vec<Vec<[f64; 3]>>,
    /// Each loop's points, for distances.
    nearest: Vec<Nearest>,
}

impl Boundary {
    pub fn of<T: Scalar>(mesh: &ControlMesh<'_, T>) -> Boundary {
        let pos = |v: u32| mesh.positions()[v as usize].map(|c| c.to_f64());
        let loops: Vec<Vec<[f64; 3]>> = boundary_loops(mesh)
            .iter()
            .map(|l| l.iter().map(|&v| pos(v)).collect())
            .collect();
        let nearest = loops.iter().map(|l| Nearest::new(l.clone())).collect();
        Boundary { loops, nearest }
    }

    /// The loops by distance from `p`, nearest first (0-based).
    fn by_distance(&self, p: [f64; 3]) -> Vec<(usize, f64)> {
        let mut d: Vec<(usize, f64)> = self
            .nearest
            .iter()
            .enumerate()
            .map(|(i, n)| (i, n.distance(p)))
            .collect();
        d.sort_by(|a, b| a.1.total_cmp(&b.1));
        d
    }

    /// "at (x, y, z), 0.12 from loop 2" (the nearest loop named when there are several).
    pub fn place(&self, p: [f64; 3]) -> String {
        let near = self.by_distance(p);
        let at = format!("at ({:.4}, {:.4}, {:.4})", p[0], p[1], p[2]);
        match near.first() {
            Some(&(l, d)) if self.loops.len() > 1 => format!("{at}, {d:.3} from loop {}", l + 1),
            Some(&(_, d)) => format!("{at}, {d:.3} from the boundary"),
            None => at,
        }
    }

    /// The sum of the loops' vector-area magnitudes: a lower bound of the area of films
    /// spanning each loop on its own.
    fn separate_area(&self) -> f64 {
        self.loops.iter().map(|l| len(vector_area(l))).sum()
    }
}

/// Largest `|H|` and where, with the count of samples that reached it.
#[derive(Clone, Copy, Debug)]
pub struct Max {
    pub value: f64,
    pub at: [f64; 3],
    pub samples: usize,
}

impl Max {
    fn new() -> Max {
        Max {
            value: 0.0,
            at: [0.0; 3],
            samples: 0,
        }
    }
    fn take(&mut self, h: f64, p: [f64; 3]) {
        self.samples += 1;
        if h > self.value {
            self.value = h;
            self.at = p;
        }
    }
    /// The value, or `null` when no sample counted.
    pub fn json(&self) -> Value {
        if self.samples == 0 {
            Value::Null
        } else {
            json!(self.value)
        }
    }
    /// Where, or `null` when no sample counted.
    pub fn at_json(&self) -> Value {
        if self.samples == 0 {
            Value::Null
        } else {
            json!(self.at)
        }
    }
}

/// Where a fold was found, and how many faces take part.
#[derive(Clone, Copy, Debug)]
pub struct Folds {
    /// Faces whose samples' normals turn against each other, or against a neighbour's.
    pub faces: usize,
    /// The smallest cosine between neighbouring normals, and where.
    pub min_cos: f64,
    pub at: [f64; 3],
    /// Grid triangles turned against the surface's normals, and the first.
    pub turned: usize,
    pub turned_at: [f64; 3],
    /// The smallest cosine between neighbouring grid triangles, and where.
    pub min_grid_cos: f64,
    pub min_grid_cos_at: [f64; 3],
    /// The same away from corners (faces with no corner vertex), and where.
    pub wrinkle_cos: f64,
    pub wrinkle_at: [f64; 3],
}

impl Folds {
    /// Where the fold shows first: the first turned grid triangle, else the sharpest
    /// angle between neighbouring normals.
    pub fn first(&self) -> [f64; 3] {
        if self.turned > 0 {
            self.turned_at
        } else {
            self.at
        }
    }
}

/// What the samples of every face of a surface say.
pub struct SurfaceChecks {
    /// Over all samples.
    pub all: Max,
    /// Over samples at least `INTERIOR_DISTANCE` times the boundary's size from every
    /// corner (where a re-entrant corner's own curvature grows without bound).
    pub off_corners: Max,
    /// Over samples at least `INTERIOR_DISTANCE` times the boundary's size from every fixed
    /// control point.
    pub interior: Max,
    /// Over samples at least `PROFILE_DISTANCES[i]` times the boundary's size from every
    /// fixed control point.
    pub by_distance: [Max; 5],
    pub folds: Folds,
    /// Samples whose metric degenerates (or whose curvature is not finite), and the first.
    pub degenerate: (usize, [f64; 3]),
    /// The area-weighted mean unit normal.
    pub mean_normal: [f64; 3],
    /// The area-weighted mean of `n . (p - c)` over the samples, `c` their centroid, over
    /// the mean `|p - c|`: positive when the normals point away from the centroid.
    pub outwardness: f64,
    /// The boundary's size (the diagonal of its bounding box).
    pub size: f64,
}

/// Samples per face edge of the grid the fold check triangulates.
const GRID: usize = 4;

/// The grid's points of face `f`, `(i, j)` at `(u, v) = (i, j) / GRID` in rows of
/// increasing `j`: positions and unit normals.
fn face_grid<T: Scalar>(mesh: &ControlMesh<'_, T>, f: usize) -> Result<Vec<([f64; 3], [f64; 3])>> {
    let mut out = Vec::with_capacity((GRID + 1) * (GRID + 2) / 2);
    for j in 0..=GRID {
        for i in 0..=GRID - j {
            let (u, v) = (i as f64 / GRID as f64, j as f64 / GRID as f64);
            let lp = evaluate(mesh, f, T::from_f64(u), T::from_f64(v))
                .map_err(|e| anyhow!("face {f}: {e}"))?
                .to_f64();
            out.push((lp.position, unit(cross(lp.du, lp.dv))));
        }
    }
    Ok(out)
}

/// The triangles of the grid, each `[a, b, c]` ordered as the face `(0,0), (1,0), (0,1)`,
/// row by row, alternating up and down within a row.
fn grid_triangles() -> impl Iterator<Item = [usize; 3]> {
    // Index of grid point (i, j).
    let at = |i: usize, j: usize| j * (GRID + 1) - j * j.saturating_sub(1) / 2 + i;
    (0..GRID).flat_map(move |j| {
        (0..2 * (GRID - j) - 1).map(move |k| {
            let i = k / 2;
            if k % 2 == 0 {
                [at(i, j), at(i + 1, j), at(i, j + 1)]
            } else {
                [at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]
            }
        })
    })
}

/// Samples every face of `mesh` at the seven degree-5 points; `size` is the boundary's
/// size. `curvature` off: only the normals (a cheaper look at an unsolved mesh).
pub fn sample<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    size: T,
    curvature: bool,
) -> Result<SurfaceChecks> {
    let fixed = Nearest::new(
        (0..mesh.vertex_count() as u32)
            .filter(|&v| !soapfilm_core::flow::is_free(mesh, v))
            .map(|v| mesh.positions()[v as usize].map(|c| c.to_f64()))
            .collect(),
    );
    let corners = Nearest::new(
        (0..mesh.vertex_count() as u32)
            .filter(|&v| mesh.tag(v) == VertexTag::Corner)
            .map(|v| mesh.positions()[v as usize].map(|c| c.to_f64()))
            .collect(),
    );
    let size = size.to_f64();
    let min_d = soapfilm_core::flow::INTERIOR_DISTANCE * size;
    let mut out = SurfaceChecks {
        all: Max::new(),
        off_corners: Max::new(),
        interior: Max::new(),
        by_distance: [Max::new(); 5],
        folds: Folds {
            faces: 0,
            min_cos: 1.0,
            at: [0.0; 3],
            turned: 0,
            turned_at: [0.0; 3],
            min_grid_cos: 1.0,
            min_grid_cos_at: [0.0; 3],
            wrinkle_cos: 1.0,
            wrinkle_at: [0.0; 3],
        },
        degenerate: (0, [0.0; 3]),
        mean_normal: [0.0; 3],
        outwardness: 0.0,
        size,
    };
    let nf = mesh.face_count();
    // Per face: the unit normal at its centre, and where the centre is.
    let mut centre_normal = vec![[0.0f64; 3]; nf];
    let mut centre = vec![[0.0f64; 3]; nf];
    let mut folded = vec![false; nf];
    // Weighted samples for the normals' direction: (weight, unit normal, position).
    let mut weighted: Vec<(f64, [f64; 3], [f64; 3])> = Vec::with_capacity(RULE7.len() * nf);
    let rule: &[([f64; 3], f64)] = if curvature { &RULE7 } else { &RULE7[..1] };
    for f in 0..nf {
        let mut normals = [[0.0f64; 3]; 7];
        let mut metric = [0.0f64; 7];
        for (k, (b, w)) in rule.iter().enumerate() {
            let lp = evaluate(mesh, f, T::from_f64(b[1]), T::from_f64(b[2]))
                .map_err(|e| anyhow!("face {f}: {e}"))?
                .to_f64();
            let p = lp.position;
            let n = cross(lp.du, lp.dv);
            metric[k] = len(n);
            normals[k] = unit(n);
            weighted.push((w * metric[k], normals[k], p));
            if k == 0 {
                centre[f] = p;
            }
            if !curvature {
                continue;
            }
            let Some(h) = lp.mean_curvature().filter(|h| h.is_finite()).map(f64::abs) else {
                if out.degenerate.0 == 0 {
                    out.degenerate.1 = p;
                }
                out.degenerate.0 += 1;
                continue;
            };
            out.all.take(h, p);
            if corners.distance(p) >= min_d {
                out.off_corners.take(h, p);
            }
            let nearest = fixed.distance(p);
            if nearest >= min_d {
                out.interior.take(h, p);
            }
            for (m, c) in out.by_distance.iter_mut().zip(PROFILE_DISTANCES) {
                if nearest >= c * size {
                    m.take(h, p);
                }
            }
        }
        centre_normal[f] = normals[0];
        let largest = metric.iter().copied().fold(0.0, f64::max);
        for k in 0..rule.len() {
            if curvature && metric[k] <= DEGENERATE_METRIC * largest && out.degenerate.0 == 0 {
                out.degenerate = (1, centre[f]);
            }
            let c = dot(normals[k], normals[0]);
            if c < 0.0 {
                folded[f] = true;
            }
            if c < out.folds.min_cos {
                out.folds.min_cos = c;
                out.folds.at = centre[f];
            }
        }
    }
    // Neighbouring faces: the normals at their centres.
    for f in 0..nf {
        for k in 0..3u32 {
            let t = mesh.twin(3 * f as u32 + k);
            if t == NONE || (t / 3) as usize <= f {
                continue;
            }
            let g = (t / 3) as usize;
            let c = dot(centre_normal[f], centre_normal[g]);
            if c < 0.0 {
                folded[f] = true;
                folded[g] = true;
            }
            if c < out.folds.min_cos {
                out.folds.min_cos = c;
                out.folds.at = centre[f];
            }
        }
    }
    // Within each face: the triangles of a grid of samples, each against the normals at
    // its corners. A triangle turned against them is where the surface folds over
    // between samples; sharp angles between neighbouring ones are wrinkles.
    let triangles: Vec<[usize; 3]> = grid_triangles().collect();
    // Pairs of grid triangles sharing an edge.
    let mut pairs = vec![];
    for (i, s) in triangles.iter().enumerate() {
        for (j, t) in triangles.iter().enumerate().skip(i + 1) {
            if s.iter().filter(|v| t.contains(v)).count() == 2 {
                pairs.push((i, j));
            }
        }
    }
    for f in 0..nf {
        let grid = face_grid(mesh, f)?;
        // Faces at a corner: a re-entrant corner bends the surface sharply there.
        let at_corner = mesh
            .face(f)
            .iter()
            .any(|&v| mesh.tag(v) == VertexTag::Corner);
        let mut normals = Vec::with_capacity(triangles.len());
        for &[a, b, c] in &triangles {
            let (pa, pb, pc) = (grid[a].0, grid[b].0, grid[c].0);
            let n = cross(sub(pb, pa), sub(pc, pa));
            let limit = [0, 1, 2].map(|d| grid[a].1[d] + grid[b].1[d] + grid[c].1[d]);
            if dot(n, limit) < 0.0 {
                folded[f] = true;
                if out.folds.turned == 0 {
                    out.folds.turned_at = pa;
                }
                out.folds.turned += 1;
            }
            normals.push((unit(n), pa));
        }
        for &(i, j) in &pairs {
            let c = dot(normals[i].0, normals[j].0);
            if c < out.folds.min_grid_cos {
                out.folds.min_grid_cos = c;
                out.folds.min_grid_cos_at = normals[i].1;
            }
            if !at_corner && c < out.folds.wrinkle_cos {
                out.folds.wrinkle_cos = c;
                out.folds.wrinkle_at = normals[i].1;
            }
        }
    }
    out.folds.faces = folded.iter().filter(|&&x| x).count();
    // Which way the normals point.
    let total: f64 = weighted.iter().map(|s| s.0).sum();
    if total > 0.0 {
        let mut m = [0.0; 3];
        let mut c = [0.0; 3];
        for (w, n, p) in &weighted {
            for d in 0..3 {
                m[d] += w * n[d];
                c[d] += w * p[d];
            }
        }
        out.mean_normal = m.map(|x| x / total);
        let c = c.map(|x| x / total);
        let (mut s, mut r) = (0.0, 0.0);
        for (w, n, p) in &weighted {
            s += w * dot(*n, sub(*p, c));
            r += w * len(sub(*p, c));
        }
        out.outwardness = if r > 0.0 { s / r } else { 0.0 };
    }
    Ok(out)
}

impl SurfaceChecks {
    /// The direction the normals point, in words: "+z" (the mean normal's largest
    /// component, when the mean normal is at least half a unit long), "outward" or
    /// "inward" (from the surface's centroid, for closed-around films such as rings).
    pub fn normals_point(&self) -> String {
        let m = self.mean_normal;
        if len(m) >= 0.5 {
            let k = (0..3)
                .max_by(|&a, &b| m[a].abs().total_cmp(&m[b].abs()))
                .unwrap_or(2);
            format!(
                "{}{}",
                if m[k] >= 0.0 { "+" } else { "-" },
                ["x", "y", "z"][k]
            )
        } else if self.outwardness > 0.25 {
            "outward".into()
        } else if self.outwardness < -0.25 {
            "inward".into()
        } else {
            "mixed".into()
        }
    }

    /// The first problem found, as one line naming where and the likely cause; `None`
    /// when the surface passes. `initial` is the same check of the mesh before the flow
    /// (its folds are the input's).
    pub fn failure(&self, boundary: &Boundary, initial: Option<&SurfaceChecks>) -> Option<String> {
        if self.folds.faces > 0 {
            let cause = match initial {
                Some(i) if i.folds.faces > 0 => format!(
                    "the initial control mesh folds already ({} faces, the first {}): its faces turn over; check the mesh's orientation, or whether its rows twist around a hole",
                    i.folds.faces,
                    boundary.place(i.folds.first())
                ),
                _ => "the flow folded it: the boundary spans no minimal surface of this topology near there, the initial mesh twists (its rows turn around a hole), or the mesh is too coarse (try --level 1 or --normal-only)".into(),
            };
            let how = if self.folds.turned > 0 {
                format!(
                    "{} grid triangles in {} faces turn against the surface's normals",
                    self.folds.turned, self.folds.faces
                )
            } else {
                format!(
                    "{} faces turn over (neighbouring normals up to {:.0} degrees apart)",
                    self.folds.faces,
                    self.folds.min_cos.clamp(-1.0, 1.0).acos().to_degrees()
                )
            };
            return Some(format!(
                "the surface folds: {how}, the first {}; {cause}",
                boundary.place(self.folds.first())
            ));
        }
        if self.folds.wrinkle_cos < WRINKLE_COS {
            return Some(format!(
                "the surface wrinkles: neighbouring grid triangles {:.0} degrees apart {} (a smooth film bends less than {:.0} degrees there); the initial mesh twists (its rows turn around a hole) or the control points slid into a crease (try --level 1 or --normal-only)",
                self.folds.wrinkle_cos.clamp(-1.0, 1.0).acos().to_degrees(),
                boundary.place(self.folds.wrinkle_at),
                WRINKLE_COS.acos().to_degrees()
            ));
        }
        if self.degenerate.0 > 0 {
            return Some(format!(
                "the surface is degenerate at {} samples, the first {}: its parametrization collapses there (the mesh is too coarse or the control points slid together)",
                self.degenerate.0,
                boundary.place(self.degenerate.1)
            ));
        }
        if self.off_corners.value * self.size > BLOW_UP_CURVATURE {
            return Some(format!(
                "the mean curvature blows up: |H| {:.3e} {} is {:.0} over the boundary's size, against {:.3e} in the interior (a minimal surface stays below {BLOW_UP_CURVATURE:.0} away from corners); the film pinches there or the boundary has a kink that is not a corner (see --kink)",
                self.off_corners.value,
                boundary.place(self.off_corners.at),
                self.off_corners.value * self.size,
                self.interior.value
            ));
        }
        None
    }

    /// The summary's `checks` object.
    pub fn json(&self, boundary: &Boundary) -> Value {
        json!({
            "passed": self.failure(boundary, None).is_none(),
            "folded_faces": self.folds.faces,
            "min_neighbour_normal_cos": self.folds.min_cos,
            "min_neighbour_normal_cos_at": self.folds.at,
            "turned_triangles": self.folds.turned,
            "min_grid_cos": self.folds.min_grid_cos,
            "min_grid_cos_at": self.folds.min_grid_cos_at,
            "min_grid_cos_off_corners": self.folds.wrinkle_cos,
            "wrinkle_limit_cos": WRINKLE_COS,
            "degenerate_samples": self.degenerate.0,
            "max_abs_h_times_size": self.all.value * self.size,
            "max_abs_h_off_corners_times_size": self.off_corners.value * self.size,
            "blow_up_limit": BLOW_UP_CURVATURE,
            "boundary_loops": boundary.loops.len(),
            "normals": self.normals_point(),
            "mean_normal": self.mean_normal,
        })
    }
}

/// What the flow had done when it failed.
pub struct FailedRun {
    /// The area at the last step.
    pub area: Option<f64>,
    /// Tangential motion was on (not `--normal-only` and not yet switched to it).
    pub sliding_steps: u32,
    /// Where the failure was found, if at a face.
    pub at: Option<[f64; 3]>,
}

/// The cause of a failed solve, in words, for the error line after the failure `what`
/// (the core's message): a film that breaks, a parametrization that slid until it
/// degenerated, or the core's message when it is the cause.
pub fn failure_cause(what: &str, run: &FailedRun, boundary: &Boundary) -> String {
    let loops = boundary.loops.len();
    let separate = boundary.separate_area();
    if loops >= 2 {
        if let Some(area) = run.area.filter(|&a| a >= BREAKING_AREA_FRACTION * separate) {
            let between = match run.at {
                Some(p) => {
                    let near = boundary.by_distance(p);
                    let (a, b) = (near[0].0.min(near[1].0), near[0].0.max(near[1].0));
                    format!("between loops {} and {}", a + 1, b + 1)
                }
                None if loops == 2 => "between loops 1 and 2".into(),
                None => "between the loops".into(),
            };
            return format!(
                "the film breaks {between}: they are too far apart for this topology (its area, {area:.6}, reached {:.0}% of {separate:.6}, a lower bound of the areas of films spanning each loop on its own; no film of one piece spans them) [{what}]",
                100.0 * area / separate
            );
        }
    }
    let pinched = what.contains("pinched") || what.contains("collapsed");
    if pinched && run.sliding_steps >= 20 {
        return format!(
            "the parametrization degenerated after {} steps of tangential sliding: the control points slid along the surface until it pinched, not the film (--normal-only, or a finer --level, keeps them in place) [{what}]",
            run.sliding_steps
        );
    }
    what.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_triangles_tile_the_face_in_its_orientation() {
        // The grid's points in face_grid's order, as (u, v).
        let mut uv = vec![];
        for j in 0..=GRID {
            for i in 0..=GRID - j {
                uv.push([i as f64 / GRID as f64, j as f64 / GRID as f64]);
            }
        }
        let triangles: Vec<[usize; 3]> = grid_triangles().collect();
        assert_eq!(triangles.len(), GRID * GRID);
        let mut area = 0.0;
        let mut edges = std::collections::HashMap::new();
        for t in &triangles {
            let [a, b, c] = t.map(|k| uv[k]);
            let signed = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
            assert!(signed > 0.0, "{t:?} turns against the face");
            area += signed;
            for k in 0..3 {
                let (p, q) = (t[k], t[(k + 1) % 3]);
                *edges.entry((p.min(q), p.max(q))).or_insert(0) += 1;
            }
        }
        assert!((area - 0.5).abs() < 1e-12, "area {area}");
        // Every edge inside the face is shared by two triangles, every edge on its
        // sides by one.
        let side = |a: [f64; 2], b: [f64; 2]| {
            let diagonal = |p: [f64; 2]| (p[0] + p[1] - 1.0).abs() < 1e-12;
            (a[1] == 0.0 && b[1] == 0.0)
                || (a[0] == 0.0 && b[0] == 0.0)
                || (diagonal(a) && diagonal(b))
        };
        for (&(p, q), &n) in &edges {
            assert_eq!(n, if side(uv[p], uv[q]) { 1 } else { 2 }, "edge {p}-{q}");
        }
    }

    #[test]
    fn nearest_is_the_brute_force_minimum() {
        // Points on a wavy ring and queries inside, on and outside it, with ties in x.
        let ring: Vec<[f64; 3]> = (0..400)
            .map(|i| {
                let a = i as f64 * 0.0157;
                [a.cos(), a.sin(), 0.2 * (3.0 * a).cos()]
            })
            .chain([[0.5, 0.0, 0.0], [0.5, 0.1, 0.0], [0.5, -0.3, 0.2]])
            .collect();
        let near = Nearest::new(ring.clone());
        for k in 0..2000 {
            let t = k as f64 * 0.731;
            let p = [1.3 * t.sin(), 1.1 * (0.7 * t).cos(), 0.3 * (1.3 * t).sin()];
            let brute = ring
                .iter()
                .map(|q| len(sub(*q, p)))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(near.distance(p).to_bits(), brute.to_bits(), "query {p:?}");
        }
        assert_eq!(Nearest::new(vec![]).distance([0.0; 3]), f64::INFINITY);
    }
}
