//! Folds of a region's initial control mesh, and the smoothing that opens them.
//!
//! The lattice region ([`soapfilm_core::boundary::LatticeRegion`]) places its interior at
//! the harmonic extension of the loops. Where a hole's lattice polygon does not match
//! the hole's shape (a square hole turned against the lattice is a squat or stretched
//! hexagon in it), the vertices next to a corner crowd against the hole's side or fan
//! out unevenly about the corner: every control face keeps its orientation, yet the
//! limit surface folds there. [`clean_levels`] finds such folds as the solver's checks
//! do (a grid of limit points per face turned against the limit normals; levels 0 to 2
//! for planar regions, 0 for lifted ones); [`smooth`] moves the interior so that the angles at each vertex's neighbours
//! are even (angle-based smoothing) and, with a weight, the fan about each boundary
//! corner shares the corner's angle evenly.

use soapfilm_core::evaluate;
use soapfilm_core::mesh::{ControlMesh, MeshLayout, TagOptions};
use soapfilm_core::refine::{refine, refined_size, Refinement};
use soapfilm_io::obj::ObjMesh;

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Sweeps of [`smooth`] on a mesh that folds.
pub(crate) const SWEEPS: usize = 200;

/// The weights of the corners' even fans [`smooth`] is tried with, in turn, the first
/// whose mesh does not fold kept. Measured on two squares in a 3 x 2 rectangle: turned
/// 30 degrees, 0.1 to 0.5 pass levels 0 and 1, 0 only level 0, 0.7 and 1 fold; turned
/// 10 degrees, 0 folds and 1 passes; turned 40 degrees (outer loop of 8 x 6 points,
/// holes of 8 and 5 a side) only 0.2, 0.7 or 5 pass. A mesh none opens costs about 2 s.
pub(crate) const FAN_WEIGHTS: [f64; 10] = [0.3, 1.0, 0.1, 0.0, 0.5, 2.0, 3.0, 0.2, 0.7, 5.0];

/// Samples per face edge of the grid [`clean_levels`] tests (as the solver's checks).
const GRID: usize = 4;

/// Whether the limit surface of `control` folds on the grid: a grid triangle turned
/// against the limit normals at its corners (as the solver's checks), or of no area.
fn grid_folds(control: &ControlMesh<'_, f64>) -> bool {
    let at = |i: usize, j: usize| j * (GRID + 1) - j * j.saturating_sub(1) / 2 + i;
    for f in 0..control.face_count() {
        let mut grid = Vec::with_capacity((GRID + 1) * (GRID + 2) / 2);
        for j in 0..=GRID {
            for i in 0..=GRID - j {
                let (u, v) = (i as f64 / GRID as f64, j as f64 / GRID as f64);
                let Ok(lp) = evaluate(control, f, u, v) else {
                    return true;
                };
                grid.push((lp.position, cross(lp.du, lp.dv)));
            }
        }
        for j in 0..GRID {
            for k in 0..2 * (GRID - j) - 1 {
                let i = k / 2;
                let t = if k % 2 == 0 {
                    [at(i, j), at(i + 1, j), at(i, j + 1)]
                } else {
                    [at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]
                };
                let [a, b, c] = t.map(|x| grid[x]);
                let m = [0, 1, 2].map(|x| a.1[x] + b.1[x] + c.1[x]);
                let d = dot(cross(sub(b.0, a.0), sub(c.0, a.0)), m);
                if d <= 0.0 || d.is_nan() {
                    return true;
                }
            }
        }
    }
    false
}

/// How many of the levels `0..levels` (at most 3) the limit surface of `mesh`, with
/// corners `corners`, does not fold at, from level 0 on (the solver's tags and test: a
/// 4-per-edge grid of limit points per face; a mesh the core refuses has none). Levels
/// past 0 are for planar regions: their initial mesh is already the film, so its folds
/// stay (a fold at level 2 of the initial mesh became one of the level-1 solution: two
/// squares in an outer loop of 8 x 6 points, holes of 4 and 6 a side), where a lifted
/// film's flow moves the interior off them (roof-two-skylights' initial mesh folds at
/// level 1, its solution does not).
pub(crate) fn clean_levels(mesh: &ObjMesh, corners: &[u32], levels: usize) -> usize {
    let tags = TagOptions {
        corners,
        ..Default::default()
    };
    let l = MeshLayout::new(mesh.positions.len(), mesh.faces.len());
    let mut p = mesh.positions.clone();
    let mut w = vec![0u32; l.words()];
    let mut b = vec![0u8; l.bytes()];
    let mut s = vec![0.0f64; l.scalars()];
    let Ok(base) = ControlMesh::new(&mut p, &mesh.faces, &mut w, &mut b, &mut s, &tags) else {
        return 0;
    };
    if levels < 1 || grid_folds(&base) {
        return 0;
    }
    if levels < 2 {
        return 1;
    }
    let size = refined_size(&base);
    let mut p1 = vec![[0.0f64; 3]; size.vertices];
    let mut f1 = vec![[0u32; 3]; size.faces];
    let mut w1 = vec![0u32; size.words()];
    let mut b1 = vec![0u8; size.bytes()];
    let mut s1 = vec![0.0f64; size.scalars()];
    let Ok(child) = refine(
        &base,
        Refinement::Loop,
        &mut p1,
        &mut f1,
        &mut w1,
        &mut b1,
        &mut s1,
    ) else {
        return 1;
    };
    if grid_folds(&child) {
        return 1;
    }
    if levels < 3 {
        return 2;
    }
    let size = refined_size(&child);
    let mut p2 = vec![[0.0f64; 3]; size.vertices];
    let mut f2 = vec![[0u32; 3]; size.faces];
    let mut w2 = vec![0u32; size.words()];
    let mut b2 = vec![0u8; size.bytes()];
    let mut s2 = vec![0.0f64; size.scalars()];
    match refine(
        &child,
        Refinement::Loop,
        &mut p2,
        &mut f2,
        &mut w2,
        &mut b2,
        &mut s2,
    ) {
        Ok(c2) if !grid_folds(&c2) => 3,
        _ => 2,
    }
}

/// Whether every point of `loops` lies on one plane of normal `normal` (to 1e-9 of
/// their extent).
pub(crate) fn planar(loops: &[Vec<[f64; 3]>], normal: [f64; 3]) -> bool {
    let nl = dot(normal, normal).sqrt();
    if nl.is_nan() || nl <= 0.0 {
        return false;
    }
    let n = normal.map(|x| x / nl);
    let heights = loops.iter().flatten().map(|&p| dot(p, n));
    let (lo, hi) = heights.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), h| {
        (a.min(h), b.max(h))
    });
    let mut extent: f64 = 0.0;
    for k in 0..3 {
        let c = loops.iter().flatten().map(|p| p[k]);
        let (a, b) = c.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        extent = extent.max(b - a);
    }
    hi - lo <= 1e-9 * extent
}

/// Angle-based smoothing of the vertices from `first_interior` on (Zhou and Shimada):
/// each moves to the mean, over its neighbours `w`, of the point at its distance from
/// `w` on the bisector of the angle its two ring neighbours make at `w`, seen along
/// `normal`; its height along `normal` goes to its neighbours' mean. A vertex in the fan
/// of a boundary corner (`corners`) is drawn, with `fan_weight` times the bisectors'
/// weight, to its place at even angles about the corner (at the corner's boundary edge
/// length). `sweeps` Gauss-Seidel sweeps.
pub(crate) fn smooth(
    mesh: &mut ObjMesh,
    first_interior: usize,
    corners: &[u32],
    fan_weight: f64,
    normal: [f64; 3],
    sweeps: usize,
) {
    let nl = dot(normal, normal).sqrt();
    let n = normal.map(|x| x / nl);
    let helper = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = cross(n, helper);
    let ul = dot(u, u).sqrt();
    let u = u.map(|x| x / ul);
    let v = cross(n, u);
    let nv = mesh.positions.len();
    // Each interior vertex's ring, counter-clockwise (faces run counter-clockwise).
    let mut next: Vec<Vec<(usize, usize)>> = vec![vec![]; nv];
    for f in &mesh.faces {
        for k in 0..3 {
            let (x, a, b) = (
                f[k] as usize,
                f[(k + 1) % 3] as usize,
                f[(k + 2) % 3] as usize,
            );
            if x >= first_interior || corners.contains(&(x as u32)) {
                next[x].push((a, b));
            }
        }
    }
    let rings: Vec<Vec<usize>> = next
        .iter()
        .map(|pairs| {
            let Some(&(start, _)) = pairs.first() else {
                return vec![];
            };
            let mut ring = vec![start];
            let mut at = start;
            for _ in 0..pairs.len() {
                let Some(&(_, b)) = pairs.iter().find(|&&(a, _)| a == at) else {
                    return vec![];
                };
                if b == start {
                    break;
                }
                ring.push(b);
                at = b;
            }
            if ring.len() == pairs.len() {
                ring
            } else {
                vec![]
            }
        })
        .collect();
    let flat = |p: [f64; 3]| [dot(p, u), dot(p, v), dot(p, n)];
    let mut q: Vec<[f64; 3]> = mesh.positions.iter().map(|&p| flat(p)).collect();
    // Each boundary corner's fan, counter-clockwise from its boundary neighbour after it
    // to the one before: (corner, fan, the corner's boundary edges' mean length).
    let fans: Vec<(usize, Vec<usize>, f64)> = corners
        .iter()
        .map(|&c| c as usize)
        .filter(|&c| c < first_interior && c < nv)
        .filter_map(|c| {
            let pairs = &next[c];
            let &(start, _) = pairs
                .iter()
                .find(|&&(a, _)| pairs.iter().all(|&(_, b)| b != a))?;
            let mut fan = vec![start];
            let mut at = start;
            while let Some(&(_, b)) = pairs.iter().find(|&&(a, _)| a == at) {
                fan.push(b);
                at = b;
                if fan.len() > pairs.len() + 1 {
                    return None;
                }
            }
            let d = |w: usize| ((q[w][0] - q[c][0]).powi(2) + (q[w][1] - q[c][1]).powi(2)).sqrt();
            let r = 0.5 * (d(fan[0]) + d(fan[fan.len() - 1]));
            (fan.len() >= 3).then_some((c, fan, r))
        })
        .collect();
    for _ in 0..sweeps {
        // The interior vertices of each corner's fan at even angles about it, at the
        // corner's edge length: their sectors share the corner's angle evenly.
        let mut even: Vec<Vec<[f64; 2]>> = vec![vec![]; nv];
        for (c, fan, r) in &fans {
            let o = q[*c];
            let angle = |w: usize| (q[w][1] - o[1]).atan2(q[w][0] - o[0]);
            let t0 = angle(fan[0]);
            let mut span = angle(fan[fan.len() - 1]) - t0;
            if span <= 0.0 {
                span += 2.0 * std::f64::consts::PI;
            }
            let m = fan.len() - 1;
            for (j, &w) in fan.iter().enumerate().take(m).skip(1) {
                if w >= first_interior {
                    let t = t0 + span * j as f64 / m as f64;
                    even[w].push([o[0] + r * t.cos(), o[1] + r * t.sin()]);
                }
            }
        }
        for x in first_interior..nv {
            let ring = &rings[x];
            let k = ring.len();
            if k < 3 {
                continue;
            }
            let (mut sx, mut sy, mut sh) = (0.0, 0.0, 0.0);
            for j in 0..k {
                let w = q[ring[j]];
                let (a, b) = (q[ring[(j + k - 1) % k]], q[ring[(j + 1) % k]]);
                // Bisector at w of the directions to its ring neighbours before and after.
                let unit2 = |d: [f64; 2]| {
                    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
                    [d[0] / l, d[1] / l]
                };
                let da = unit2([a[0] - w[0], a[1] - w[1]]);
                let db = unit2([b[0] - w[0], b[1] - w[1]]);
                // The angle from db to da counter-clockwise is the one x sits in.
                let t0 = db[1].atan2(db[0]);
                let mut span = da[1].atan2(da[0]) - t0;
                if span <= 0.0 {
                    span += 2.0 * std::f64::consts::PI;
                }
                let t = t0 + 0.5 * span;
                let r = ((q[x][0] - w[0]).powi(2) + (q[x][1] - w[1]).powi(2)).sqrt();
                sx += w[0] + r * t.cos();
                sy += w[1] + r * t.sin();
                sh += w[2];
            }
            // A corner's even place weighs `fan_weight` times all the bisectors.
            let c = k as f64;
            for e in &even[x] {
                sx += fan_weight * c * e[0];
                sy += fan_weight * c * e[1];
            }
            let w = c * (1.0 + fan_weight * even[x].len() as f64);
            q[x] = [sx / w, sy / w, sh / c];
        }
    }
    for x in first_interior..nv {
        let [a, b, h] = q[x];
        mesh.positions[x] = [0, 1, 2].map(|i| a * u[i] + b * v[i] + h * n[i]);
    }
}
