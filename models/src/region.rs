//! Folds of a region's initial control mesh, and the smoothing that opens them.
//!
//! The lattice region ([`soapfilm_core::boundary::LatticeRegion`]) places its interior at
//! the harmonic extension of the loops. Where a hole's lattice polygon turns away from
//! the hole's corners (a square hole turned against the lattice), the vertices next to a
//! corner crowd against the hole's side: every control face keeps its orientation, yet
//! the limit surface folds there. [`folds`] finds such folds as the solver's checks do
//! (a grid of limit points per face, at levels 0 and 1); [`smooth`] moves the interior
//! so that the angles about each vertex's neighbours are even (angle-based smoothing),
//! which opens the crowded corners.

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

/// Samples per face edge of the grid [`folds`] tests (as the solver's checks).
const GRID: usize = 4;

/// Whether the limit surface of `control` folds on the grid seen along `normal`: a grid
/// triangle turned against it, or of no area.
fn grid_folds(control: &ControlMesh<'_, f64>, normal: [f64; 3]) -> bool {
    let at = |i: usize, j: usize| j * (GRID + 1) - j * j.saturating_sub(1) / 2 + i;
    for f in 0..control.face_count() {
        let mut grid = Vec::with_capacity((GRID + 1) * (GRID + 2) / 2);
        for j in 0..=GRID {
            for i in 0..=GRID - j {
                let (u, v) = (i as f64 / GRID as f64, j as f64 / GRID as f64);
                let Ok(lp) = evaluate(control, f, u, v) else {
                    return true;
                };
                grid.push(lp.position);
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
                let d = dot(cross(sub(b, a), sub(c, a)), normal);
                if d <= 0.0 || d.is_nan() {
                    return true;
                }
            }
        }
    }
    false
}

/// Whether the limit surface of `mesh` (faces counter-clockwise about `normal`), with
/// corners `corners`, folds seen along `normal` at level 0 or 1 (the solver's tags, a
/// 4-per-edge grid of limit points per face); a mesh the core refuses folds too.
pub(crate) fn folds(mesh: &ObjMesh, corners: &[u32], normal: [f64; 3]) -> bool {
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
        return true;
    };
    if grid_folds(&base, normal) {
        return true;
    }
    let size = refined_size(&base);
    let mut p1 = vec![[0.0f64; 3]; size.vertices];
    let mut f1 = vec![[0u32; 3]; size.faces];
    let mut w1 = vec![0u32; size.words()];
    let mut b1 = vec![0u8; size.bytes()];
    let mut s1 = vec![0.0f64; size.scalars()];
    match refine(
        &base,
        Refinement::Loop,
        &mut p1,
        &mut f1,
        &mut w1,
        &mut b1,
        &mut s1,
    ) {
        Ok(child) => grid_folds(&child, normal),
        Err(_) => true,
    }
}

/// Angle-based smoothing of the vertices from `first_interior` on (Zhou and Shimada):
/// each moves to the mean, over its neighbours `w`, of the point at its distance from
/// `w` on the bisector of the angle its two ring neighbours make at `w`, seen along
/// `normal`; its height along `normal` goes to its neighbours' mean. `sweeps` sweeps.
pub(crate) fn smooth(mesh: &mut ObjMesh, first_interior: usize, normal: [f64; 3], sweeps: usize) {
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
            if x >= first_interior {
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
    for _ in 0..sweeps {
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
            let c = k as f64;
            q[x] = [sx / c, sy / c, sh / c];
        }
    }
    for x in first_interior..nv {
        let [a, b, h] = q[x];
        mesh.positions[x] = [0, 1, 2].map(|i| a * u[i] + b * v[i] + h * n[i]);
    }
}
