//! An outer loop around holes: the region's initial control mesh (the loops refined
//! where their spacings differ, the refusals that name a loop), its folds and the
//! smoothing that opens them.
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

use anyhow::{anyhow, bail, Result};
use soapfilm_core::boundary::crossing::vector_area;
use soapfilm_core::boundary::{self_crossing, LatticeRegion, RegionError};
use soapfilm_core::evaluate;
use soapfilm_core::mesh::{ControlMesh, MeshLayout, TagOptions};
use soapfilm_core::refine::{refine, refined_size, Refinement};
use soapfilm_io::obj::{ObjFile, ObjMesh};

use crate::initial::{kinks, len, MAX_CHECKED_POINTS};
use crate::resample;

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

/// What [`region`] built.
pub(crate) struct RegionMesh {
    /// The mesh: each loop's points in file order from its first vertex, then the
    /// interior.
    pub(crate) mesh: ObjMesh,
    /// The first vertex of each loop.
    pub(crate) firsts: Vec<usize>,
    /// The outer loop's number.
    pub(crate) outer: usize,
    /// Each loop's point `k` of the file is its mesh point `stride * k` (refined loops).
    pub(crate) strides: Vec<usize>,
    /// Which loops were refined, for the summary (empty when none).
    pub(crate) note: String,
}

/// Lattices tried when the loops at their own points fit no region: steps of the finest
/// loop's spacing over 1, 2, .. up to this (each loop refined by the whole factor nearest
/// its spacing over the step), the first that fits kept.
const FINER: usize = 3;

/// The largest factor the outer loop alone, the holes alone, or every loop is refined by
/// after the [`FINER`] lattices.
const MORE_FACTORS: usize = 4;

/// The largest factor a loop is refined by.
const MAX_FACTOR: usize = 64;

/// Three or more loops: `outer_loop` if given, else the loop of largest vector area, is
/// the outer loop, the others its holes, spanned by a lattice region
/// (`boundary::LatticeRegion`) on the outer loop's plane. Loops that fit a region at
/// their own points are built as given. Otherwise loops no such surface spans (crossing,
/// a hole outside the outer loop or inside another: [`unspannable`]) are refused by name;
/// for the others, as the lattice has one step per boundary point, each loop is refined
/// exactly ([`resample::refine_loop_by`]: `k` times the points, the same limit curve,
/// corners kept) by the whole factor that brings its spacing nearest the finest loop's,
/// then nearest a half and a third of it ([`FINER`]), then by 2 to [`MORE_FACTORS`] the
/// outer loop alone, the holes alone and every loop, the first region that fits kept,
/// within `max_vertices`. Corners (kinks and `# corners:`) are found on the given
/// polygons. A candidate whose limit surface folds ([`clean_levels`]: holes turned
/// against the lattice) is smoothed ([`smooth`]); when none is clean, the first
/// clean at the most levels is kept.
pub(crate) fn region(
    file: &ObjFile,
    loops: &[Vec<[f64; 3]>],
    kink_deg: f64,
    name: &str,
    max_vertices: usize,
    outer_loop: Option<usize>,
    extra_corners: &[u32],
) -> Result<RegionMesh> {
    // Corners of each loop, in file order, on the given polygon; with the command
    // line's (numbered as the loops as given: each loop's points after the one before).
    let mut before = 0;
    let corner: Vec<Vec<bool>> = loops
        .iter()
        .enumerate()
        .map(|(l, points)| {
            let mut c = vec![false; points.len()];
            for k in kinks(points, kink_deg) {
                c[k] = true;
            }
            for x in &file.corners {
                if let Some(k) = file.loops[l].iter().position(|v| v == x) {
                    c[k] = true;
                }
            }
            for &v in extra_corners {
                if let Some(k) = (v as usize).checked_sub(before) {
                    if k < points.len() {
                        c[k] = true;
                    }
                }
            }
            before += points.len();
            c
        })
        .collect();
    let spacing: Vec<f64> = loops
        .iter()
        .map(|l| {
            let n = l.len();
            (0..n).map(|i| len(sub(l[(i + 1) % n], l[i]))).sum::<f64>() / n as f64
        })
        .collect();
    let finest = spacing.iter().copied().fold(f64::INFINITY, f64::min);
    // The loops as given first: whatever fits at their own points is built as it always
    // was (the outer loop's corners in the order the region has always been given them).
    let given = |outer: usize, op: &[[f64; 3]], rev: bool| {
        let n = op.len();
        let mut c: Vec<u32> = kinks(op, kink_deg).into_iter().map(|k| k as u32).collect();
        for x in &file.corners {
            if let Some(k) = file.loops[outer].iter().position(|v| v == x) {
                c.push(if rev { n - 1 - k } else { k } as u32);
            }
        }
        c
    };
    // A candidate whose limit folds is smoothed; one still folded is kept only when no
    // other candidate folds at fewer levels. Each comes with the levels it is clean at.
    let mut folded: Option<(RegionMesh, usize)> = None;
    let settle = |m: RegionMesh| -> (RegionMesh, usize, bool) {
        let mut corners = vec![];
        for (l, c) in corner.iter().enumerate() {
            for k in (0..c.len()).filter(|&k| c[k]) {
                corners.push((m.firsts[l] + m.strides[l] * k) as u32);
            }
        }
        let normal = vector_area(&loops[m.outer]);
        let levels = if planar(loops, normal) { 3 } else { 1 };
        let clean = clean_levels(&m.mesh, &corners, levels);
        if clean == levels {
            return (m, clean, true);
        }
        let boundary: usize = loops.iter().zip(&m.strides).map(|(l, s)| l.len() * s).sum();
        let mut best: Option<(ObjMesh, usize)> = None;
        for weight in FAN_WEIGHTS {
            let mut smoothed = ObjMesh {
                positions: m.mesh.positions.clone(),
                faces: m.mesh.faces.clone(),
            };
            smooth(&mut smoothed, boundary, &corners, weight, normal, SWEEPS);
            let c = clean_levels(&smoothed, &corners, levels);
            if c == levels {
                return (
                    RegionMesh {
                        mesh: smoothed,
                        ..m
                    },
                    c,
                    true,
                );
            }
            if c > best.as_ref().map_or(clean, |b| b.1) {
                best = Some((smoothed, c));
            }
        }
        match best {
            Some((mesh, c)) => (RegionMesh { mesh, ..m }, c, false),
            None => (m, clean, false),
        }
    };
    // The better of two folded candidates: the one clean at more levels, else the first.
    let keep = |folded: &mut Option<(RegionMesh, usize)>, m: RegionMesh, clean: usize| {
        if folded.as_ref().is_none_or(|f| clean > f.1) {
            *folded = Some((m, clean));
        }
    };
    let first_error = match region_at(loops, name, max_vertices, outer_loop, "", &given) {
        Ok((mesh, firsts, outer)) => {
            match settle(RegionMesh {
                mesh,
                firsts,
                outer,
                strides: vec![1; loops.len()],
                note: String::new(),
            }) {
                (m, _, true) => return Ok(m),
                (m, clean, false) => {
                    keep(&mut folded, m, clean);
                    anyhow!("{name}: the lattice region's limit surface folds")
                }
            }
        }
        Err((e, false, _)) => return Err(e),
        Err((e, true, _)) => e,
    };
    // Refused: loops that no film of an outer loop around holes spans are refused by
    // name; the others are refined until one lattice fits them.
    let outer = outer_loop.unwrap_or_else(|| largest_area(loops));
    if let Some(why) = unspannable(loops, outer) {
        bail!(
            "{name}: {} boundary loops, spanned as loop {} around the others as holes: {why}: no surface of the outer loop around holes spans them (--outer-loop names the outer loop); otherwise give an initial control mesh",
            loops.len(),
            outer + 1
        );
    }
    let mut first_refined = None;
    // Each loop refined by the whole factor that brings its spacing nearest the lattice's
    // (the finest loop's spacing over 1, 2, .. FINER); then the outer loop alone, the
    // holes alone, and every loop, refined by 2 to MORE_FACTORS (a turned hole's lattice
    // polygon may need a finer outer loop, or finer holes, than the spacings ask).
    let mut candidates: Vec<Vec<usize>> = (1..=FINER)
        .map(|finer| {
            let step = finest / finer as f64;
            spacing
                .iter()
                .map(|&s| {
                    let k = (s / step).round();
                    if k.is_finite() && k >= 1.0 {
                        (k as usize).min(MAX_FACTOR)
                    } else {
                        1
                    }
                })
                .collect()
        })
        .collect();
    for k in 2..=MORE_FACTORS {
        let by = |outer_k: usize, hole_k: usize| -> Vec<usize> {
            (0..loops.len())
                .map(|l| if l == outer { outer_k } else { hole_k })
                .collect()
        };
        candidates.push(by(k, 1));
        candidates.push(by(1, k));
        candidates.push(by(k, k));
    }
    let mut tried: Vec<Vec<usize>> = vec![];
    for factors in candidates {
        if factors.iter().all(|&k| k == 1) || tried.contains(&factors) {
            continue;
        }
        tried.push(factors.clone());
        // A finer lattice only while it stays within the limits.
        let total: usize = loops.iter().zip(&factors).map(|(l, &k)| l.len() * k).sum();
        if total * total / 12 > max_vertices {
            continue;
        }
        let refined: Vec<Vec<[f64; 3]>> = loops
            .iter()
            .zip(&corner)
            .zip(&factors)
            .map(|((l, c), &k)| resample::refine_loop_by(l, c, k))
            .collect();
        let outer_corners = |outer: usize, op: &[[f64; 3]], rev: bool| {
            let n = op.len();
            let s = factors[outer];
            let mut c: Vec<u32> = (0..corner[outer].len())
                .filter(|&k| corner[outer][k])
                .map(|k| if rev { n - 1 - s * k } else { s * k } as u32)
                .collect();
            c.sort_unstable();
            c
        };
        let note = refined_note(loops, &factors);
        match region_at(
            &refined,
            name,
            max_vertices,
            outer_loop,
            &note,
            &outer_corners,
        ) {
            Ok((mesh, firsts, outer)) => {
                match settle(RegionMesh {
                    mesh,
                    firsts,
                    outer,
                    strides: factors,
                    note,
                }) {
                    (m, _, true) => return Ok(m),
                    (m, clean, false) => {
                        keep(&mut folded, m, clean);
                    }
                }
            }
            Err((_, _, why)) => {
                first_refined.get_or_insert((note, why));
            }
        }
    }
    if let Some((m, _)) = folded {
        return Ok(m);
    }
    // Say what the loops refined to the finest spacing met too (a fold, the limits),
    // not only the given points' refusal.
    match first_refined {
        Some((note, why)) => Err(anyhow!("{first_error}; refined ({note}): {why}")),
        None => Err(first_error),
    }
}

/// The loop of largest vector area.
fn largest_area(loops: &[Vec<[f64; 3]>]) -> usize {
    (0..loops.len())
        .max_by(|&a, &b| len(vector_area(&loops[a])).total_cmp(&len(vector_area(&loops[b]))))
        .unwrap_or(0)
}

/// Why no surface of loop `outer` around the others as holes spans `loops`, seen along
/// the outer loop's normal: a loop crossing itself or another, a hole outside the outer
/// loop, a hole inside another ("loop N ..", numbered from 1). `None` when none is, or
/// when the loops are not checked (fewer than 3 or more than [`MAX_CHECKED_POINTS`]
/// points, an outer loop of no area).
fn unspannable(loops: &[Vec<[f64; 3]>], outer: usize) -> Option<String> {
    // Loops too short or too long to check, or an outer loop of no area, keep the
    // lattice's own refusal.
    if loops
        .iter()
        .any(|l| l.len() < 3 || l.len() > MAX_CHECKED_POINTS)
    {
        return None;
    }
    let a = vector_area(&loops[outer]);
    let nz = len(a);
    if nz.is_nan() || nz <= 0.0 {
        return None;
    }
    let n = a.map(|x| x / nz);
    // An orthonormal frame of the outer loop's plane.
    let helper = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let u = cross(n, helper);
    let u = u.map(|x| x / len(u));
    let v = cross(n, u);
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let flat: Vec<Vec<[f64; 2]>> = loops
        .iter()
        .map(|l| l.iter().map(|&p| [dot(p, u), dot(p, v)]).collect())
        .collect();
    let orient = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    // Closed segments that share a point (collinear overlaps included).
    let meet = |p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]| {
        let (d1, d2) = (orient(p, q, r), orient(p, q, s));
        let (d3, d4) = (orient(r, s, p), orient(r, s, q));
        let within = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
            c[0] >= a[0].min(b[0])
                && c[0] <= a[0].max(b[0])
                && c[1] >= a[1].min(b[1])
                && c[1] <= a[1].max(b[1])
        };
        if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
            && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
        {
            return true;
        }
        (d1 == 0.0 && within(p, q, r))
            || (d2 == 0.0 && within(p, q, s))
            || (d3 == 0.0 && within(r, s, p))
            || (d4 == 0.0 && within(r, s, q))
    };
    let crosses = |x: &[[f64; 2]], y: &[[f64; 2]]| {
        let (nx, ny) = (x.len(), y.len());
        (0..nx).any(|i| (0..ny).any(|j| meet(x[i], x[(i + 1) % nx], y[j], y[(j + 1) % ny])))
    };
    // Even-odd rule.
    let inside = |p: [f64; 2], poly: &[[f64; 2]]| {
        let m = poly.len();
        let mut c = false;
        for i in 0..m {
            let (a, b) = (poly[i], poly[(i + 1) % m]);
            if (a[1] > p[1]) != (b[1] > p[1])
                && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0])
            {
                c = !c;
            }
        }
        c
    };
    for (l, points) in loops.iter().enumerate() {
        if let Some((i, j)) = self_crossing(points) {
            return Some(format!(
                "loop {}: crosses itself (its edges from point {} and from point {})",
                l + 1,
                i + 1,
                j + 1
            ));
        }
    }
    let holes: Vec<usize> = (0..loops.len()).filter(|&l| l != outer).collect();
    for &h in &holes {
        if crosses(&flat[h], &flat[outer]) {
            return Some(format!(
                "loop {}: a hole must lie inside the outer loop, and it crosses loop {} (seen along its normal)",
                h + 1,
                outer + 1
            ));
        }
        if !inside(flat[h][0], &flat[outer]) {
            let how = if inside(flat[outer][0], &flat[h]) {
                "encloses"
            } else {
                "lies outside"
            };
            return Some(format!(
                "loop {}: a hole must lie inside the outer loop, and it {how} loop {}",
                h + 1,
                outer + 1
            ));
        }
    }
    for (i, &h) in holes.iter().enumerate() {
        for &k in &holes[i + 1..] {
            if crosses(&flat[h], &flat[k]) {
                return Some(format!(
                    "loops {} and {}: holes must lie apart from each other, and these cross",
                    h + 1,
                    k + 1
                ));
            }
            for (a, b) in [(h, k), (k, h)] {
                if inside(flat[a][0], &flat[b]) {
                    return Some(format!(
                        "loops {} and {}: holes must lie apart from each other, and loop {} lies inside loop {}",
                        h + 1,
                        k + 1,
                        a + 1,
                        b + 1
                    ));
                }
            }
        }
    }
    None
}

/// Which loops `factors` refines, as the summary says it ("" when none).
fn refined_note(loops: &[Vec<[f64; 3]>], factors: &[usize]) -> String {
    let parts: Vec<String> = loops
        .iter()
        .zip(factors)
        .enumerate()
        .filter(|(_, (_, &k))| k > 1)
        .map(|(l, (p, &k))| format!("loop {} from {} to {} points", l + 1, p.len(), p.len() * k))
        .collect();
    if parts.is_empty() {
        String::new()
    } else {
        format!(
            "{} (the same limit curves: exact B-spline knot refinement, to one lattice spacing)",
            parts.join(", ")
        )
    }
}

/// [`region`] on loops as refined, `corner` their corners (file order): the mesh, the
/// first vertex of each loop and the outer loop's number; or the refusal and whether a
/// finer lattice may still fit (false when the mesh would be too large).
#[allow(clippy::type_complexity)]
fn region_at(
    loops: &[Vec<[f64; 3]>],
    name: &str,
    max_vertices: usize,
    outer_loop: Option<usize>,
    note: &str,
    outer_corners: &dyn Fn(usize, &[[f64; 3]], bool) -> Vec<u32>,
) -> std::result::Result<(ObjMesh, Vec<usize>, usize), (anyhow::Error, bool, String)> {
    let areas: Vec<[f64; 3]> = loops.iter().map(|l| vector_area(l)).collect();
    let outer = outer_loop.unwrap_or_else(|| {
        (0..loops.len())
            .max_by(|&a, &b| len(areas[a]).total_cmp(&len(areas[b])))
            .unwrap_or(0)
    });
    let normal = areas[outer];
    let dotn = |a: [f64; 3]| a[0] * normal[0] + a[1] * normal[1] + a[2] * normal[2];
    // Each loop counter-clockwise about the outer loop's normal, and which were reversed.
    let planned: Vec<(Vec<[f64; 3]>, bool)> = loops
        .iter()
        .zip(&areas)
        .map(|(l, &a)| {
            if dotn(a) < 0.0 {
                (l.iter().rev().copied().collect(), true)
            } else {
                (l.clone(), false)
            }
        })
        .collect();
    let order: Vec<usize> = std::iter::once(outer)
        .chain((0..loops.len()).filter(|&l| l != outer))
        .collect();
    // The outer loop's corners, in its planned order.
    let (op, orev) = &planned[outer];
    let corners = outer_corners(outer, op, *orev);
    let holes: Vec<&[[f64; 3]]> = order[1..]
        .iter()
        .map(|&l| planned[l].0.as_slice())
        .collect();
    // The core numbers the loops outer first; the messages number them as the file does.
    let refuse = |e: RegionError| {
        let file_loop = |l: usize| order.get(l).copied().unwrap_or(l);
        let e = match e {
            RegionError::Loop { r#loop, error } => RegionError::Loop {
                r#loop: file_loop(r#loop),
                error,
            },
            RegionError::NotConvex { r#loop } => RegionError::NotConvex {
                r#loop: file_loop(r#loop),
            },
            RegionError::HoleOutside { hole } => RegionError::HoleOutside {
                hole: file_loop(hole),
            },
            RegionError::HolesMeet { first, second } => RegionError::HolesMeet {
                first: file_loop(first),
                second: file_loop(second),
            },
            RegionError::TooLarge => RegionError::TooLarge,
        };
        let refined = if note.is_empty() {
            String::new()
        } else {
            format!(" ({note})")
        };
        (
            anyhow!(
                "{name}: {} boundary loops, spanned as loop {} around the others as holes{refined}: {e}; the outer loop and the holes must be convex in the outer loop's projection, the holes inside it and apart (--outer-loop names the outer loop); otherwise give an initial control mesh",
                loops.len(),
                outer + 1
            ),
            true,
            e.to_string(),
        )
    };
    let plan = LatticeRegion::plan(op, &corners, &holes).map_err(refuse)?;
    let (nv, nf) = plan.size();
    if nv > max_vertices {
        return Err((
            anyhow!(
                "{name}: {} boundary loops would span a control mesh of {nv} vertices, more than the limit of {max_vertices} (--max-vertices raises it)",
                loops.len()
            ),
            false,
            format!("a control mesh of {nv} vertices, more than the limit of {max_vertices}"),
        ));
    }
    let mut p = vec![[0.0f64; 3]; nv];
    let mut f = vec![[0u32; 3]; nf];
    let b = plan.build(op, &holes, &mut p, &mut f).map_err(|e| {
        (
            anyhow!("{name}: {} boundary loops: {e}", loops.len()),
            true,
            e.to_string(),
        )
    })?;
    p.truncate(b.vertices);
    f.truncate(b.faces);
    // Renumber: loops in file order, each from its first point in file order.
    let mut firsts = vec![0usize; loops.len()];
    let mut next = 0;
    for (l, fl) in firsts.iter_mut().enumerate() {
        *fl = next;
        next += loops[l].len();
    }
    let mut perm = vec![0usize; nv];
    let mut core_first = 0;
    for &l in &order {
        let (pl, rev) = &planned[l];
        for i in 0..pl.len() {
            let k = if *rev { pl.len() - 1 - i } else { i };
            perm[core_first + i] = firsts[l] + k;
        }
        core_first += pl.len();
    }
    for (v, slot) in perm.iter_mut().enumerate().skip(core_first) {
        *slot = v;
    }
    let mut positions = vec![[0.0f64; 3]; nv];
    for (v, &q) in p.iter().enumerate() {
        positions[perm[v]] = q;
    }
    let faces = f
        .iter()
        .map(|t| t.map(|v| perm[v as usize] as u32))
        .collect();
    Ok((ObjMesh { positions, faces }, firsts, outer))
}
