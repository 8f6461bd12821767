//! Evaluation throughput: direct `evaluate` vs a prebuilt stencil table, on a closed mesh
//! of more than 10,000 faces with extraordinary vertices of valence 3..=9.
//!
//!     cargo bench -p soapfilm-tests --bench evaluation
//!
//! Environment:
//! * `SOAPFILM_BENCH_DUMP=DIR` writes `DIR/mesh.obj` (v/f lines, 1-based) and
//!   `DIR/points.txt` (lines `face u v`) before timing, for `tests/opensubdiv/bench.sh`.
//! * `SOAPFILM_BENCH_REPS=N` repetitions of each timed pass (default 7).
//!
//! The points are the 7-point degree-5 triangle quadrature rule on every face. Times are
//! wall-clock (`std::time::Instant`), single-threaded; best and median are reported.

use std::collections::HashMap;
use std::hint::black_box;
use std::io::Write;
use std::time::{Duration, Instant};

use soapfilm_core::mesh::TagOptions;
use soapfilm_core::refine::Refinement;
use soapfilm_core::tables::{FacePoint, StencilTable, StencilWorkspace};
use soapfilm_core::{evaluate, ControlMesh};
use soapfilm_tests::{perturb, torus, with_refined, MeshData, Rng, Store};

/// Base torus size and Loop levels: 24 x 16 x 2 = 768 faces, times 4^2 = 12,288 faces.
const TORUS: (usize, usize) = (24, 16);
const LEVELS: u32 = 2;
/// Random edge flips on the base torus (valences kept within 3..=9).
const FLIPS: usize = 48;

/// Directed edge -> (face, slot of its origin).
fn half_edges(faces: &[[u32; 3]]) -> HashMap<(u32, u32), (usize, usize)> {
    let mut m = HashMap::with_capacity(3 * faces.len());
    for (f, t) in faces.iter().enumerate() {
        for k in 0..3 {
            m.insert((t[k], t[(k + 1) % 3]), (f, k));
        }
    }
    m
}

fn valences(nv: usize, faces: &[[u32; 3]]) -> Vec<usize> {
    let mut val = vec![0; nv];
    for t in faces {
        for &v in t {
            val[v as usize] += 1; // closed mesh: faces at a vertex = edges at it
        }
    }
    val
}

/// Flips edge `(a, b)` of face `f` (slot `k` = a) if the result stays manifold and every
/// valence stays in `3..=9`. Faces `[a, b, c]`, `[b, a, d]` become `[a, d, c]`, `[d, b, c]`.
fn try_flip(faces: &mut [[u32; 3]], val: &mut [usize], f: usize, k: usize) -> bool {
    let he = half_edges(faces);
    let t = faces[f];
    let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
    let Some(&(g, j)) = he.get(&(b, a)) else {
        return false;
    };
    let d = faces[g][(j + 2) % 3];
    if c == d || he.contains_key(&(c, d)) || he.contains_key(&(d, c)) {
        return false;
    }
    let (va, vb, vc, vd) = (a as usize, b as usize, c as usize, d as usize);
    if val[va] <= 3 || val[vb] <= 3 || val[vc] >= 9 || val[vd] >= 9 {
        return false;
    }
    faces[f] = [a, d, c];
    faces[g] = [d, b, c];
    val[va] -= 1;
    val[vb] -= 1;
    val[vc] += 1;
    val[vd] += 1;
    true
}

/// A torus with random edge flips until every valence 3..=9 occurs (and at least
/// `FLIPS` flips were made), slightly perturbed.
fn base_mesh() -> MeshData {
    let mut m = torus(TORUS.0, TORUS.1);
    let mut val = valences(m.positions.len(), &m.faces);
    let mut rng = Rng::new(2024);
    let mut flips = 0;
    let covered = |val: &[usize]| (3..=9).all(|n| val.contains(&n));
    for _ in 0..200_000 {
        if flips >= FLIPS && covered(&val) {
            break;
        }
        let f = (rng.next_f64() * m.faces.len() as f64) as usize;
        let k = (rng.next_f64() * 3.0) as usize;
        if try_flip(&mut m.faces, &mut val, f, k) {
            flips += 1;
        }
    }
    assert!(covered(&val), "flips did not produce every valence 3..=9");
    perturb(m, 0.05, 7)
}

/// The bench mesh: the base mesh Loop-refined `LEVELS` times, as plain data.
fn bench_mesh() -> MeshData {
    let base = base_mesh();
    let mut store = Store::<f64>::new(&base);
    let mesh = store.mesh(&TagOptions::default()).expect("valid base mesh");
    with_refined(
        &mesh,
        Refinement::Loop,
        LEVELS,
        |fine: &ControlMesh<'_, f64>| MeshData {
            positions: fine.positions().to_vec(),
            faces: (0..fine.face_count()).map(|f| fine.face(f)).collect(),
        },
    )
}

/// Barycentric 7-point degree-5 rule, as `(u, v)` = weights of the face's 2nd and 3rd
/// vertices.
fn rule7() -> [(f64, f64); 7] {
    let a = 0.470142064105115;
    let b = 0.101286507323456;
    let third = 1.0 / 3.0;
    [
        (third, third),
        (a, a),
        (a, 1.0 - 2.0 * a),
        (1.0 - 2.0 * a, a),
        (b, b),
        (b, 1.0 - 2.0 * b),
        (1.0 - 2.0 * b, b),
    ]
}

fn dump(dir: &str, data: &MeshData, points: &[FacePoint<f64>]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut w = std::io::BufWriter::new(std::fs::File::create(format!("{dir}/mesh.obj"))?);
    writeln!(w, "# soapfilm evaluation benchmark mesh")?;
    for p in &data.positions {
        writeln!(w, "v {:?} {:?} {:?}", p[0], p[1], p[2])?;
    }
    for f in &data.faces {
        writeln!(w, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
    }
    w.flush()?;
    let mut w = std::io::BufWriter::new(std::fs::File::create(format!("{dir}/points.txt"))?);
    for p in points {
        writeln!(w, "{} {:?} {:?}", p.face, p.u, p.v)?;
    }
    w.flush()
}

struct Stats {
    best: Duration,
    median: Duration,
}

fn time_reps(reps: usize, mut f: impl FnMut()) -> Stats {
    let mut t: Vec<Duration> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed()
        })
        .collect();
    t.sort();
    Stats {
        best: t[0],
        median: t[t.len() / 2],
    }
}

fn rate(n: usize, d: Duration) -> f64 {
    n as f64 / d.as_secs_f64()
}

fn fmt_rate(r: f64) -> String {
    if r >= 1e6 {
        format!("{:.2} M/s", r / 1e6)
    } else {
        format!("{:.1} k/s", r / 1e3)
    }
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument is accepted and ignored.
    let reps: usize = std::env::var("SOAPFILM_BENCH_REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(7)
        .max(1);

    let t0 = Instant::now();
    let data = bench_mesh();
    let val = valences(data.positions.len(), &data.faces);
    let mut hist = [0usize; 17];
    for &n in &val {
        hist[n.min(16)] += 1;
    }
    let ev_faces: Vec<bool> = data
        .faces
        .iter()
        .map(|t| t.iter().any(|&v| val[v as usize] != 6))
        .collect();
    let n_ev_faces = ev_faces.iter().filter(|&&x| x).count();

    let rule = rule7();
    let points: Vec<FacePoint<f64>> = (0..data.faces.len() as u32)
        .flat_map(|f| rule.iter().map(move |&(u, v)| FacePoint { face: f, u, v }))
        .collect();
    let np = points.len();
    let (pts_ev, pts_reg): (Vec<FacePoint<f64>>, Vec<FacePoint<f64>>) =
        points.iter().partition(|p| ev_faces[p.face as usize]);

    println!("soapfilm evaluation benchmark (f64, single thread, {reps} reps)");
    println!(
        "mesh: torus {}x{} + edge flips, Loop x{LEVELS}: {} vertices, {} faces",
        TORUS.0,
        TORUS.1,
        data.positions.len(),
        data.faces.len()
    );
    let hs: Vec<String> = (3..=16)
        .filter(|&n| hist[n] > 0)
        .map(|n| format!("{n}:{}", hist[n]))
        .collect();
    println!("valences (count): {}", hs.join(" "));
    println!(
        "points: {np} (7 per face); {} in the {n_ev_faces} faces touching an extraordinary vertex",
        pts_ev.len()
    );

    if let Ok(dir) = std::env::var("SOAPFILM_BENCH_DUMP") {
        dump(&dir, &data, &points).expect("writing the dump");
        println!("dumped {dir}/mesh.obj and {dir}/points.txt");
    }

    let mut store = Store::<f64>::new(&data);
    let mesh = store
        .mesh(&TagOptions::default())
        .expect("valid bench mesh");
    println!("setup: {:.2} s", t0.elapsed().as_secs_f64());

    // (c) stencil table build: once, plus repetitions for a stable figure.
    let mut ws = Box::new(StencilWorkspace::<f64>::new());
    let cap = StencilTable::<f64>::max_entries(np);
    let mut offsets = vec![0u32; np + 1];
    let mut tverts = vec![0u32; cap];
    let mut tweights = vec![[0.0f64; 6]; cap];
    let build_reps = reps.min(3);
    let build = time_reps(build_reps, || {
        let t = StencilTable::build(
            &mesh,
            &points,
            &mut offsets,
            &mut tverts,
            &mut tweights,
            &mut ws,
        )
        .expect("stencil table");
        black_box(t.entries());
    });
    let table = StencilTable::build(
        &mesh,
        &points,
        &mut offsets,
        &mut tverts,
        &mut tweights,
        &mut ws,
    )
    .expect("stencil table");
    let entries = table.entries();
    let bytes = entries * (4 + 6 * 8) + 4 * (np + 1);
    let max_row = (0..np).map(|p| table.row(p).0.len()).max().unwrap_or(0);

    // Correctness cross-check (untimed): the table reproduces direct evaluation.
    let positions = mesh.positions();
    let mut worst: f64 = 0.0;
    for (i, p) in points.iter().enumerate() {
        let a = evaluate(&mesh, p.face as usize, p.u, p.v).expect("evaluate");
        let b = table.evaluate(positions, i);
        for d in 0..3 {
            worst = worst
                .max((a.position[d] - b.position[d]).abs())
                .max((a.du[d] - b.du[d]).abs())
                .max((a.dv[d] - b.dv[d]).abs());
        }
    }

    // (a) direct evaluation.
    let direct_pass = |pts: &[FacePoint<f64>]| {
        let mut s = 0.0;
        for p in pts {
            let lp = evaluate(
                &mesh,
                black_box(p.face as usize),
                black_box(p.u),
                black_box(p.v),
            )
            .expect("evaluate");
            s += lp.position[0] + lp.du[1] + lp.dv[2];
        }
        black_box(s);
    };
    let direct = time_reps(reps, || direct_pass(&points));
    let direct_reg = time_reps(reps, || direct_pass(&pts_reg));
    let direct_ev = time_reps(reps, || direct_pass(&pts_ev));

    // (b) stencil-table evaluation.
    let stencil = time_reps(reps.max(5), || {
        let mut s = 0.0;
        for p in 0..np {
            let lp = table.evaluate(positions, black_box(p));
            s += lp.position[0] + lp.du[1] + lp.dv[2];
        }
        black_box(s);
    });

    let stencil_first = time_reps(reps.max(5), || {
        let mut s = 0.0;
        for p in 0..np {
            let [x, du, dv] = table.evaluate_first(positions, black_box(p));
            s += x[0] + du[1] + dv[2];
        }
        black_box(s);
    });

    let r_direct = rate(np, direct.median);
    println!();
    println!(
        "{:<34} {:>12} {:>12} {:>14} {:>9}",
        "pass", "best", "median", "points/s (med)", "vs direct"
    );
    let row = |name: &str, n: usize, s: &Stats| {
        let r = rate(n, s.median);
        println!(
            "{:<34} {:>9.2} ms {:>9.2} ms {:>14} {:>8.2}x",
            name,
            s.best.as_secs_f64() * 1e3,
            s.median.as_secs_f64() * 1e3,
            fmt_rate(r),
            r / r_direct
        );
    };
    row(&format!("direct evaluate ({np} pts)"), np, &direct);
    row(
        &format!("  regular faces ({})", pts_reg.len()),
        pts_reg.len(),
        &direct_reg,
    );
    row(
        &format!("  faces at an EV ({})", pts_ev.len()),
        pts_ev.len(),
        &direct_ev,
    );
    row("stencil table evaluate", np, &stencil);
    row("  position + du + dv only", np, &stencil_first);
    row(
        &format!("stencil table build ({build_reps} reps)"),
        np,
        &build,
    );
    println!();
    println!(
        "stencil table: {entries} entries ({:.2} per point, max {max_row}), {:.2} MB \
         (52 B/entry + 4 B/offset), build {:.1} ms = {:.2}x one direct pass",
        entries as f64 / np as f64,
        bytes as f64 / 1e6,
        build.median.as_secs_f64() * 1e3,
        build.median.as_secs_f64() / direct.median.as_secs_f64()
    );
    println!(
        "break-even: the table pays for itself after {:.2} evaluations of all points",
        build.median.as_secs_f64()
            / (direct.median.as_secs_f64() - stencil.median.as_secs_f64()).max(1e-12)
    );
    println!("table vs direct, max |diff| of position/du/dv: {worst:.1e}");
    // One machine-readable line (read by tests/opensubdiv/bench.sh).
    println!(
        "summary: points={np} direct_pts_per_s={:.0} stencil_pts_per_s={:.0} build_s={:.6} table_bytes={bytes}",
        rate(np, direct.median),
        rate(np, stencil.median),
        build.median.as_secs_f64()
    );
    println!("total: {:.1} s", t0.elapsed().as_secs_f64());
}
