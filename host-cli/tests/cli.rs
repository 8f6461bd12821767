//! The `soapfilm` command from outside: output formats, options, and one clear error with
//! a non-zero exit code (and nothing on stdout) for every bad input.

mod common;

use common::{bin, data, run, scratch, stdout_of, write_file};
use std::path::PathBuf;
use std::process::Output;

fn tmp(name: &str, text: &str) -> PathBuf {
    write_file(&scratch("cli"), name, text)
}

/// The summary (last JSON line) of a run that must have succeeded; `what` names it in
/// failure messages.
fn summary(o: Output, what: &str) -> serde_json::Value {
    assert!(
        o.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8(o.stdout).unwrap();
    serde_json::from_str(text.lines().last().unwrap()).unwrap()
}

fn numbers(line: &str) -> Vec<f64> {
    line.split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect()
}

const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0\nf 1 2 3\nf 1 3 4\n";

#[test]
fn limit_prints_one_line_per_vertex() {
    let out = run(&["limit", data("saddle.obj").to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 37);
    for (i, l) in lines.iter().enumerate() {
        let n = numbers(l);
        assert_eq!(n.len(), 7);
        assert_eq!(n[0], i as f64);
        let len = (n[4] * n[4] + n[5] * n[5] + n[6] * n[6]).sqrt();
        assert!(
            (len - 1.0).abs() < 1e-12,
            "normal of vertex {i} has length {len}"
        );
    }
}

#[test]
fn eval_prints_position_and_derivatives() {
    let mesh = data("saddle.obj");
    let pts = data("saddle.points.txt");
    let out = run(&[
        "eval",
        mesh.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let first = text.lines().next().unwrap();
    assert_eq!(numbers(first).len(), 12);
    let out2 = run(&[
        "eval",
        mesh.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
        "--second",
    ]);
    let text2 = String::from_utf8(out2.stdout).unwrap();
    for (a, b) in text.lines().zip(text2.lines()) {
        assert_eq!(numbers(b).len(), 21);
        assert!(b.starts_with(a), "--second must only append numbers");
    }
    // Shortest round-trip form: parsing and printing again changes nothing.
    for l in text.lines() {
        for tok in l.split_whitespace().skip(3) {
            let x: f64 = tok.parse().unwrap();
            assert_eq!(format!("{x}"), tok);
        }
    }
}

/// A whole solve in f32 ends at the f64 surface to f32 precision, also where the stiffness
/// matrix is large and ill-conditioned (catenoid, 64 segments, level 1: 3,200 control
/// vertices). Solving for positions stopped at 9e-6 of the boundary's size here; solving
/// for displacements with the residual in edge differences reaches 7e-8 (2.4e-8 with
/// regular patches evaluated relative to a control point).
#[test]
fn an_f32_solve_ends_at_the_f64_surface_to_f32_precision() {
    let args = "example catenoid --segments 64 --level 1 --compare --json -q";
    let s = summary(run(&args.split(' ').collect::<Vec<_>>()), "compare");
    assert_eq!(s["f32_converged"], true);
    let surface = s["limit_surface"]["relative_distance"].as_f64().unwrap();
    let points = s["control_points"]["relative_difference"].as_f64().unwrap();
    assert!(surface < 5e-7, "surfaces {surface}");
    assert!(points < 1e-6, "control points {points}");
    assert!(surface > 0.0, "the f32 run must really run in f32");
}

/// Evaluation in f32 far from the origin: a regular grid at x, y around 1024 whose
/// coordinates are exact in f32 (multiples of 1/64), so the inputs agree bit for bit and
/// the difference is the evaluation's own. Summed relative to a vertex of the patch, the
/// derivatives keep f32's relative precision; summed from the absolute coordinates, they
/// lost 1024 times f32's epsilon per unit weight (about 1e-3 in the second derivatives).
#[test]
fn f32_evaluation_far_from_the_origin_keeps_its_precision() {
    let mut obj = String::new();
    for i in 0..9 {
        for j in 0..9 {
            let z = ((i * i) as f64 - (j * j) as f64) / 64.0;
            let (x, y) = (1024.0 + i as f64 / 8.0, 1024.0 + j as f64 / 8.0);
            obj += &format!("v {x} {y} {z}\n");
        }
    }
    for i in 0..8 {
        for j in 0..8 {
            let v = |a: usize, b: usize| 9 * a + b + 1;
            obj += &format!("f {} {} {}\n", v(i, j), v(i + 1, j), v(i + 1, j + 1));
            obj += &format!("f {} {} {}\n", v(i, j), v(i + 1, j + 1), v(i, j + 1));
        }
    }
    let mesh = tmp("far-grid.obj", &obj);
    // The two faces of the centre quad (4, 4): valence 6 two rings around.
    let pts = tmp(
        "far-grid.points.txt",
        "72 0.2 0.3\n72 0.6 0.1\n73 0.25 0.25\n",
    );
    let eval = |precision: &str| -> Vec<Vec<f64>> {
        stdout_of(&[
            "eval",
            mesh.to_str().unwrap(),
            "--points",
            pts.to_str().unwrap(),
            "--second",
            "--precision",
            precision,
        ])
        .lines()
        .map(numbers)
        .collect()
    };
    let (single, double) = (eval("f32"), eval("f64"));
    let mut worst: f64 = 0.0;
    for (a, b) in single.iter().zip(&double) {
        // Derivatives (first and second): columns 6 onward.
        for (x, y) in a[6..].iter().zip(&b[6..]) {
            worst = worst.max((x - y).abs());
        }
    }
    assert!(worst < 1e-5, "f32 derivatives off by {worst}");
}

#[test]
fn f32_agrees_with_f64_to_f32_precision() {
    let mesh = data("saddle.obj");
    let pts = data("saddle.points.txt");
    let a = run(&[
        "eval",
        mesh.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
    ]);
    let b = run(&[
        "eval",
        mesh.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
        "--precision",
        "f32",
    ]);
    assert!(b.status.success());
    let (ta, tb) = (
        String::from_utf8(a.stdout).unwrap(),
        String::from_utf8(b.stdout).unwrap(),
    );
    let mut worst: f64 = 0.0;
    for (la, lb) in ta.lines().zip(tb.lines()) {
        for (x, y) in numbers(la).iter().zip(numbers(lb)) {
            worst = worst.max((x - y).abs() / (1.0 + x.abs()));
        }
    }
    assert!(worst < 1e-5, "f32 vs f64: {worst}");
    assert!(worst > 0.0, "the f32 run must really run in f32");
}

#[test]
fn creases_and_corners_change_the_surface() {
    let mesh = tmp("square.obj", SQUARE);
    let pts = tmp("square.txt", "0 0.3 0.3\n");
    let plain = run(&[
        "eval",
        mesh.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
    ]);
    let creased = run(&[
        "eval",
        mesh.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
        "--crease",
        "0-2",
    ]);
    assert!(plain.status.success() && creased.status.success());
    assert_ne!(plain.stdout, creased.stdout);
}

/// `limit` and `eval` read a control mesh as `solve` does: a file's crease chains, corners
/// and corner angles are the command line's, polygons are fan-triangulated in file order,
/// and glTF control meshes read too.
#[test]
fn limit_and_eval_read_a_files_tags_as_solve_does() {
    let limit = |args: &[&str]| {
        let out = run(&[&["limit"], args].concat());
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let eval = |mesh: &std::path::Path, extra: &[&str]| {
        let pts = tmp("tags.txt", "0 0.3 0.3\n1 0.2 0.5\n");
        let args = [
            &[
                "eval",
                mesh.to_str().unwrap(),
                "--points",
                pts.to_str().unwrap(),
            ],
            extra,
        ]
        .concat();
        let out = run(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let plain = tmp("plain.obj", SQUARE);
    // A corner in the file is `--corner`, and the limit interpolates it.
    let cornered = tmp("cornered.obj", &format!("{SQUARE}# corners: 3\n"));
    let tagged = limit(&[cornered.to_str().unwrap()]);
    assert_eq!(tagged, limit(&[plain.to_str().unwrap(), "--corner", "2"]));
    assert_ne!(tagged, limit(&[plain.to_str().unwrap()]));
    assert_eq!(
        &numbers(tagged.lines().nth(2).unwrap())[..4],
        &[2.0, 1.0, 1.0, 0.5]
    );
    // A corner angle in the file is `--corner-angle`; the command line replaces it.
    let angled = tmp(
        "angled.obj",
        &format!("{SQUARE}# corners: 3\n# corner-angles: 3:60\n"),
    );
    assert_eq!(
        eval(&angled, &[]),
        eval(&cornered, &["--corner-angle", "2:60"])
    );
    assert_eq!(
        eval(&angled, &["--corner-angle", "2:120"]),
        eval(&cornered, &["--corner-angle", "2:120"])
    );
    assert_ne!(eval(&angled, &[]), eval(&cornered, &[]));
    // A crease chain in the file is `--crease`.
    let creased = tmp("creased.obj", &format!("{SQUARE}l 1 3\n"));
    assert_eq!(eval(&creased, &[]), eval(&plain, &["--crease", "0-2"]));
    // A quad is its fan's two triangles.
    let quad = tmp(
        "quad.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n",
    );
    let fan = tmp(
        "fan.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n",
    );
    assert_eq!(eval(&quad, &[]), eval(&fan, &[]));
    // A solved control mesh written as OBJ and as glTF reads back with its corners.
    let dir = plain.parent().unwrap();
    let (o, g) = (dir.join("pavilion.obj"), dir.join("pavilion.glb"));
    for out in [&o, &g] {
        let r = run(&[
            "solve",
            data("pavilion.obj").to_str().unwrap(),
            "--max-steps",
            "2",
            "-q",
            "--control-mesh",
            out.to_str().unwrap(),
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    let (lo, lg) = (limit(&[o.to_str().unwrap()]), limit(&[g.to_str().unwrap()]));
    assert_eq!(lo.lines().count(), lg.lines().count());
    let mut worst: f64 = 0.0;
    for (a, b) in lo.lines().zip(lg.lines()) {
        for (x, y) in numbers(a).iter().zip(numbers(b)) {
            worst = worst.max((x - y).abs());
        }
    }
    assert!(
        worst < 1e-6,
        "OBJ and glTF control meshes differ by {worst}"
    );
    // The pavilion's first corner (file vertex 1) is its own limit.
    let first = numbers(lo.lines().next().unwrap());
    let v1: Vec<f64> = std::fs::read_to_string(&o)
        .unwrap()
        .lines()
        .find(|l| l.starts_with("v "))
        .map(numbers_after_tag)
        .unwrap();
    assert_eq!(&first[1..4], &v1[..]);
}

/// A solved control mesh (`--control-mesh`) reads back as the surface that was solved:
/// its corners keep the sector angles of the solve (measured on the initial mesh for the
/// pavilion, from the file for the umbrella), not the ones its moved control points
/// would measure (before they were written, the limit moved by 7e-4 and 1.5e-3), and a
/// solve with `--concave-flatness` keeps the modification.
#[test]
fn a_solved_control_mesh_reads_back_as_the_solved_surface() {
    let dir = tmp("readback.txt", "").parent().unwrap().to_path_buf();
    let l_saddle = tmp("l-saddle-readback.obj", &l_saddle_obj());
    for (model, input, extra) in [
        ("pavilion", data("pavilion.obj"), None),
        ("umbrella", data("umbrella.obj"), None),
        ("l-saddle", l_saddle, Some("--concave-flatness")),
    ] {
        let surface = dir.join(format!("{model}-surface.obj"));
        let mut written = vec![];
        for ext in ["obj", "glb"] {
            let control = dir.join(format!("{model}-control.{ext}"));
            let mut args = vec![
                "solve",
                input.to_str().unwrap(),
                "-q",
                "-o",
                surface.to_str().unwrap(),
                "--tessellate",
                "1",
                "--control-mesh",
                control.to_str().unwrap(),
            ];
            args.extend(extra);
            let r = run(&args);
            assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
            written.push(control);
        }
        // With one sample per edge the surface's vertices are the control vertices' limits.
        let samples: Vec<Vec<f64>> = std::fs::read_to_string(&surface)
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("v "))
            .map(numbers_after_tag)
            .collect();
        let text = std::fs::read_to_string(&written[0]).unwrap();
        assert!(
            text.contains("# corner-angles:"),
            "{model}: no angles written"
        );
        assert_eq!(
            text.contains("# concave-flatness: on"),
            extra.is_some(),
            "{model}: the flatness modification is not recorded"
        );
        // OBJ keeps every bit of the positions; glTF stores them as f32.
        for (control, tol) in written.iter().zip([1e-12, 1e-6]) {
            let out = run(&["limit", control.to_str().unwrap()]);
            assert!(out.status.success());
            let mut worst: f64 = 0.0;
            for l in String::from_utf8(out.stdout).unwrap().lines() {
                let p = &numbers(l)[1..4];
                let d = samples
                    .iter()
                    .map(|q| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt())
                    .fold(f64::INFINITY, f64::min);
                worst = worst.max(d);
            }
            assert!(
                worst < tol,
                "{model}: {} reads back {worst} away from the solved surface",
                control.display()
            );
        }
    }
}

fn numbers_after_tag(line: &str) -> Vec<f64> {
    numbers(line.split_once(' ').unwrap().1)
}

fn assert_fails(args: &[&str], needle: &str) {
    let out = run(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure for {args:?}");
    assert!(out.stdout.is_empty(), "no partial output for {args:?}");
    assert!(
        err.contains(needle),
        "stderr `{err}` should mention `{needle}`"
    );
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
}

#[test]
fn bad_inputs_give_one_clear_error() {
    let ok_pts = tmp("ok.txt", "0 0.1 0.1\n");
    let p = ok_pts.to_str().unwrap();
    let cases: Vec<(&str, &str, &str)> = vec![
        (
            "dart.obj",
            "v 1 0 0\nv 0.2 0.2 0\nv 0 1 0\nv 0 0 0\nf 1 2 3 4\n",
            "not convex",
        ),
        (
            "nan.obj",
            "v 0 0 nan\nv 1 0 0\nv 1 1 0\nf 1 2 3\n",
            "not finite",
        ),
        ("junk.obj", "v 0 0 0\nv 1 zero 0\n", "not a number"),
        ("range.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n", "out of range"),
        ("empty.obj", "# nothing\n", "no faces"),
        (
            "nonmanifold.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
            "non-manifold edge",
        ),
        (
            "flipped.obj",
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 4 3\n",
            "orientation",
        ),
    ];
    for (name, text, needle) in cases {
        let m = tmp(name, text);
        assert_fails(&["eval", m.to_str().unwrap(), "--points", p], needle);
        assert_fails(&["limit", m.to_str().unwrap()], needle);
    }
    assert_fails(&["limit", "/nonexistent/mesh.obj"], "cannot read");
    assert_fails(
        &["limit", data("umbrella.obj").to_str().unwrap()],
        "only boundary loops",
    );
    let sq = tmp("sq.obj", SQUARE);
    let s = sq.to_str().unwrap();
    for (pts, needle) in [
        ("0 0.8 0.3\n", "outside the face"),
        ("0 -0.1 0.3\n", "outside the face"),
        ("5 0.1 0.1\n", "does not exist"),
        ("0 0.1\n", "expected `face u v`"),
        ("0 x 0.1\n", "bad u"),
    ] {
        let q = tmp("q.txt", pts);
        assert_fails(&["eval", s, "--points", q.to_str().unwrap()], needle);
    }
    assert_fails(&["limit", s, "--crease", "1-3"], "not an edge");
    assert_fails(&["limit", s, "--corner", "9"], "not a vertex");
}

/// Coarse catenoids converge too (Anderson's extrapolation once led the 12-segment one
/// into a fold, caught since by `ANDERSON_STEP_LIMIT` and by the interior pinch test).
/// Measured distances: 2.3e-3, 8.5e-4, 1.3e-3, 3.0e-4, 5.1e-5.
#[test]
fn example_catenoid_converges_at_every_resolution() {
    for (segments, bound) in [
        ("8", 3e-3),
        ("12", 2e-3),
        ("16", 2e-3),
        ("24", 5e-4),
        ("32", 1e-4),
    ] {
        let o = run(&[
            "example",
            "catenoid",
            "--segments",
            segments,
            "--json",
            "-q",
        ]);
        let last = summary(o, &format!("{segments} segments"));
        assert_eq!(last["converged"], true, "{segments} segments: {last}");
        let d = last["max_distance"].as_f64().unwrap();
        let h = last["max_abs_h"].as_f64().unwrap();
        assert!(h < 1.0, "{segments} segments: max|H| {h}");
        assert!(
            d < bound,
            "{segments} segments: distance {d}, bound {bound}"
        );
    }
}

#[test]
fn example_enneper_converges_with_the_level() {
    // Distance to Enneper's surface and interior max|H| fall with every level at 48
    // boundary control points (8 lattice rings). At 32 (5 rings) level 0 is poor (max|H|
    // 1.6: the graded first row is too thin for so few rings).
    let mut last_d = f64::INFINITY;
    let mut last_h = f64::INFINITY;
    for level in ["0", "1", "2"] {
        let o = run(&[
            "example",
            "enneper",
            "--segments",
            "48",
            "--level",
            level,
            "--json",
            "-q",
        ]);
        let s = summary(o, &format!("level {level}"));
        // At level 0 the full update slides and the criterion is met only after the
        // normal-only fallback, which does not count as converged.
        let converged = if level == "0" {
            &s["criterion"]["met"]
        } else {
            &s["converged"]
        };
        assert_eq!(converged, true, "level {level}: {s}");
        let d = s["max_distance"].as_f64().unwrap();
        let h = s["max_abs_h_interior"].as_f64().unwrap();
        assert!(
            d < last_d && h < last_h,
            "level {level}: distance {d}, max|H| {h}"
        );
        (last_d, last_h) = (d, h);
    }
    assert!(last_d < 3e-5, "level 2: distance {last_d}");
}

#[test]
fn example_catenoid_reports_and_writes_a_surface() {
    let dir = std::env::temp_dir().join(format!("soapfilm-cat-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("cat.obj");
    let o = run(&[
        "example",
        "catenoid",
        "--segments",
        "64",
        "--json",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let last: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    for key in [
        "model",
        "level",
        "precision",
        "control_vertices",
        "faces",
        "steps",
        "converged",
        "max_abs_h",
        "area",
        "seconds",
        "max_distance",
        "boundary_distance",
        "area_exact",
    ] {
        assert!(last.get(key).is_some(), "summary lacks {key}: {last}");
    }
    assert_eq!(last["converged"], true);
    let area = last["area"].as_f64().unwrap();
    let exact = last["area_exact"].as_f64().unwrap();
    assert!(
        (area - exact).abs() < 1e-3 * exact,
        "area {area} vs {exact}"
    );
    // Every step line parses; the OBJ has vertices, normals and faces.
    for l in text.lines() {
        let _: serde_json::Value = serde_json::from_str(l).unwrap();
    }
    let obj = std::fs::read_to_string(&out).unwrap();
    assert!(obj.lines().any(|l| l.starts_with("vn ")));
    assert!(obj.lines().filter(|l| l.starts_with("f ")).count() > 1000);
}

#[test]
fn solve_refuses_a_closed_mesh_and_writes_nothing() {
    let closed = tmp(
        "tet.obj",
        "v 1 1 1\nv 1 -1 -1\nv -1 1 -1\nv -1 -1 1\nf 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n",
    );
    let out = std::env::temp_dir().join(format!("soapfilm-none-{}.obj", std::process::id()));
    let o = run(&[
        "solve",
        closed.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no boundary"));
    assert!(!out.exists(), "no output file on failure");
    assert_fails(&["example", "nosuchmodel"], "unknown model");
    assert_fails(
        &["example", "catenoid", "--tau=-1"],
        "--tau must be positive",
    );
}

#[test]
fn solve_flattens_a_planar_boundary() {
    // A 3x3 grid with a lifted centre: the minimal surface is the plane.
    let mut text = String::new();
    for j in 0..4 {
        for i in 0..4 {
            let z = if (1..3).contains(&i) && (1..3).contains(&j) {
                0.4
            } else {
                0.0
            };
            text.push_str(&format!("v {i} {j} {z}\n"));
        }
    }
    for j in 0..3 {
        for i in 0..3 {
            let a = j * 4 + i + 1;
            text.push_str(&format!(
                "f {} {} {}\nf {} {} {}\n",
                a,
                a + 1,
                a + 5,
                a,
                a + 5,
                a + 4
            ));
        }
    }
    let input = tmp("lifted.obj", &text);
    let out = std::env::temp_dir().join(format!("soapfilm-flat-{}.obj", std::process::id()));
    let o = run(&[
        "solve",
        input.to_str().unwrap(),
        "--anderson",
        "0",
        "--json",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let obj = std::fs::read_to_string(&out).unwrap();
    let zmax = obj
        .lines()
        .filter(|l| l.starts_with("v "))
        .map(|l| {
            l.split_whitespace()
                .nth(3)
                .unwrap()
                .parse::<f64>()
                .unwrap()
                .abs()
        })
        .fold(0.0, f64::max);
    assert!(zmax < 1e-12, "surface off the plane by {zmax}");
}

#[test]
fn solve_spans_boundary_files() {
    // The pavilion at level 0 meets the criterion only after the normal-only fallback
    // (not converged); at level 1 the full update settles.
    for (name, level) in [("pavilion.obj", "1"), ("freeform-annulus.obj", "0")] {
        let o = run(&[
            "solve",
            data(name).to_str().unwrap(),
            "--json",
            "--level",
            level,
        ]);
        let last = summary(o, name);
        assert_eq!(last["converged"], true, "{name}: {last}");
    }
}

#[test]
fn degenerate_boundaries_are_errors() {
    let dup = tmp(
        "dup.obj",
        "v 0 0 0\nv 1 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3 4 1\n",
    );
    assert_fails(&["solve", dup.to_str().unwrap()], "dup.obj");
    let line = tmp(
        "line.obj",
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nl 1 2 3 4 1\n",
    );
    assert_fails(&["solve", line.to_str().unwrap()], "line.obj");
    let short = tmp("short.obj", "v 0 0 0\nv 1 0 0\nl 1 2 1\n");
    assert_fails(&["solve", short.to_str().unwrap()], "at least 3 points");
    let three = tmp(
        "three.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\nv 0 0 2\nv 1 0 2\nv 0 1 2\nl 1 2 3 1\nl 4 5 6 4\nl 7 8 9 7\n",
    );
    assert_fails(&["solve", three.to_str().unwrap()], "3 boundary loops");
}

/// `--corner-angle` shapes the surface at a corner (Biermann's corner rule uses the
/// sector angle), and is refused at a vertex that is not a corner.
#[test]
fn corner_angle_shapes_the_corner_and_is_checked() {
    let mut text = String::new();
    for j in 0..4 {
        for i in 0..4 {
            let z = if (1..3).contains(&i) && (1..3).contains(&j) {
                0.3
            } else {
                0.0
            };
            text += &format!("v {i} {j} {z}\n");
        }
    }
    for j in 0..3 {
        for i in 0..3 {
            let a = j * 4 + i + 1;
            text += &format!("f {a} {} {}\nf {a} {} {}\n", a + 1, a + 5, a + 5, a + 4);
        }
    }
    let mesh = tmp("corner-grid.obj", &text);
    let pts = tmp("corner-grid.pts", "0 0.2 0.1\n");
    let eval = |extra: &[&str]| {
        let mut args = vec![
            "eval",
            mesh.to_str().unwrap(),
            "--points",
            pts.to_str().unwrap(),
            "--corner",
            "0",
        ];
        args.extend_from_slice(extra);
        numbers(stdout_of(&args).trim())
    };
    let (right, sharp) = (
        eval(&["--corner-angle", "0:90"]),
        eval(&["--corner-angle", "0:45"]),
    );
    let moved = (0..3)
        .map(|k| (right[3 + k] - sharp[3 + k]).abs())
        .fold(0.0, f64::max);
    assert!(
        moved > 1e-3,
        "the angle did not change the surface: {moved}"
    );
    let out = run(&[
        "eval",
        mesh.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
        "--corner-angle",
        "5:90",
    ]);
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a corner"));
    let out = run(&[
        "eval",
        mesh.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
        "--corner-angle",
        "0:800",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_closed_stdout_stops_the_json_lines_but_not_the_job() {
    use std::io::{BufRead, BufReader};
    let dir = std::env::temp_dir().join(format!("soapfilm-pipe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("catenoid.obj");
    let _ = std::fs::remove_file(&out);
    let mut child = bin()
        .args([
            "example",
            "catenoid",
            "--segments",
            "64",
            "--level",
            "1",
            "--json",
            "-q",
            "-o",
        ])
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Read the first step's line, then hang up (as `| head -1` does).
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("{\"area\""), "{first}");
    let done = child.wait_with_output().unwrap();
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    assert!(
        done.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    assert!(std::fs::metadata(&out).unwrap().len() > 0);
}

#[test]
fn coarse_to_fine_runs_every_level_and_reports_its_steps() {
    let o = run(&[
        "example",
        "catenoid",
        "--segments",
        "32",
        "--level",
        "2",
        "--coarse-to-fine",
        "--json",
        "-q",
    ]);
    let s = summary(o, "coarse-to-fine");
    assert_eq!(s["coarse_to_fine"], true);
    let coarse = s["coarse_steps"].as_array().unwrap();
    assert_eq!(coarse.len(), 2, "{s}");
    assert!(coarse.iter().all(|n| n.as_u64().unwrap() > 0));
    assert_eq!(s["converged"], true);
    assert_eq!(s["control_vertices"], 3200);
    // Started from the refined level-1 solution, the last level needs few steps.
    assert!(s["steps"].as_u64().unwrap() <= 4, "{s}");
    let d = s["max_distance"].as_f64().unwrap();
    assert!(d < 1e-5, "distance {d}");
}

/// An L-shaped saddle `z = 0.3 x y` over `[-1, 1]^2` without its `x, y > 0` quarter, 4 x 4
/// squares per quarter, its re-entrant vertex tagged as a corner (270 degrees).
fn l_saddle_obj() -> String {
    let (m, n) = (4usize, 8usize);
    let mut ids = std::collections::HashMap::new();
    let mut text = String::new();
    for j in 0..=n {
        for i in 0..=n {
            if !(i > m && j > m) {
                ids.insert((i, j), ids.len() + 1);
                let (x, y) = (i as f64 / m as f64 - 1.0, j as f64 / m as f64 - 1.0);
                text += &format!("v {x} {y} {}\n", 0.3 * x * y);
            }
        }
    }
    for j in 0..n {
        for i in 0..n {
            if i >= m && j >= m {
                continue;
            }
            let v = |a: usize, b: usize| ids[&(a, b)];
            text += &format!("f {} {} {}\n", v(i, j), v(i + 1, j), v(i + 1, j + 1));
            text += &format!("f {} {} {}\n", v(i, j), v(i + 1, j + 1), v(i, j + 1));
        }
    }
    text + &format!("# corners: {}\n", ids[&(m, m)])
}

#[test]
fn concave_flatness_is_opt_in_and_reported() {
    let input = tmp("l-saddle.obj", &l_saddle_obj());
    let input = input.to_str().unwrap();
    let run_with = |extra: &[&str]| {
        let mut args = vec!["solve", input, "--level", "1", "--json", "-q"];
        args.extend_from_slice(extra);
        summary(run(&args), "L-shaped saddle")
    };
    let plain = run_with(&[]);
    let flat = run_with(&["--concave-flatness"]);
    assert_eq!(plain["concave_flatness"], false);
    assert_eq!(flat["concave_flatness"], true);
    assert_eq!(plain["converged"], true);
    assert_eq!(flat["converged"], true);
    // The modification changes the basis next to the corner, so the solution moves.
    assert_ne!(plain["positions_hash"], flat["positions_hash"]);
    let (hp, hf) = (
        plain["max_abs_h_interior"].as_f64().unwrap(),
        flat["max_abs_h_interior"].as_f64().unwrap(),
    );
    assert!(hp < 0.1 && hf < 0.1, "interior max|H| {hp} / {hf}");
}

/// A square boundary loop of 16 control points, corners at its four vertices (1-based 1,
/// 5, 9, 13), the middle of each side raised; `extra` is appended (tag lines).
fn square_loop(extra: &str) -> String {
    let mut text = String::new();
    let side = |t: f64| 0.3 * (std::f64::consts::PI * t).sin();
    for (k, (x0, y0, dx, dy)) in [
        (-1.0, -1.0, 1.0, 0.0),
        (1.0, -1.0, 0.0, 1.0),
        (1.0, 1.0, -1.0, 0.0),
        (-1.0, 1.0, 0.0, -1.0),
    ]
    .into_iter()
    .enumerate()
    {
        for j in 0..4 {
            let t = j as f64 / 4.0;
            let z = side(t) * if k % 2 == 0 { 1.0 } else { -1.0 };
            text += &format!("v {} {} {z}\n", x0 + 2.0 * t * dx, y0 + 2.0 * t * dy);
        }
    }
    text += "l 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 1\n# corners: 1 5 9 13\n";
    text + extra + "# points: control\n"
}

#[test]
fn corner_angles_in_a_file_are_the_command_line_ones() {
    let solve = |file: &str, extra: &[&str]| {
        let p = tmp(
            file,
            &square_loop(if file.contains("tagged") {
                "# corner-angles: 1:60 9:60\n"
            } else {
                ""
            }),
        );
        let mut args = vec!["solve", p.to_str().unwrap(), "--json", "-q"];
        args.extend_from_slice(extra);
        summary(run(&args), file)["positions_hash"].clone()
    };
    let plain = solve("square-plain.obj", &[]);
    let tagged = solve("square-tagged.obj", &[]);
    let by_flag = solve("square-plain.obj", &["--corner-angle", "0:60,8:60"]);
    assert_ne!(
        plain, tagged,
        "the file's angles did not change the surface"
    );
    assert_eq!(tagged, by_flag, "file and command line disagree");
    // The command line replaces the file's angle vertex by vertex.
    let overridden = solve("square-tagged.obj", &["--corner-angle", "0:60,8:75"]);
    let by_flags = solve("square-plain.obj", &["--corner-angle", "0:60,8:75"]);
    assert_eq!(overridden, by_flags);
    for (tag, needle) in [
        (
            "# corner-angles: 1:800\n",
            "line 19: corner angle 800 is not between 0 and 720",
        ),
        (
            "# corner-angles: 1-90\n",
            "line 19: corner angle `1-90` is not `vertex:degrees`",
        ),
        (
            "# corner-angles: 1:wide\n",
            "line 19: corner angle `wide` is not a number",
        ),
        (
            "# corner-angles: 99:90\n",
            "line 19: vertex index 99 out of range",
        ),
        ("# corner-angles: 2:90\n", "not a corner"),
        (
            "# concave-flatness: maybe\n",
            "line 19: concave-flatness `maybe` is not `on` or `off`",
        ),
    ] {
        let p = tmp("square-bad.obj", &square_loop(tag));
        assert_fails(&["solve", p.to_str().unwrap(), "-q"], needle);
    }
}

/// The table resolves the analytic models at one boundary control spacing by default (the
/// catenoid's 64 per ring), or at one count with `--segments`; the data-file models keep
/// their own; a spacing that is not a positive number is a usage error.
#[test]
fn the_table_gives_the_analytic_models_one_boundary_spacing() {
    let segments = |extra: &[&str]| -> Vec<(String, serde_json::Value)> {
        let mut args = vec![
            "table",
            "--models",
            "helicoid,enneper,catenoid,pavilion",
            "--max-level",
            "0",
            "--max-steps",
            "1",
            "--json",
        ];
        args.extend_from_slice(extra);
        stdout_of(&args)
            .lines()
            .map(|l| {
                let row: serde_json::Value = serde_json::from_str(l).unwrap();
                (
                    row["model"].as_str().unwrap().to_string(),
                    row["segments"].clone(),
                )
            })
            .collect()
    };
    let names = ["helicoid", "enneper", "catenoid", "pavilion"];
    let expect = |n: [Option<u64>; 4]| -> Vec<(String, serde_json::Value)> {
        names
            .iter()
            .zip(n)
            .map(|(m, n)| (m.to_string(), n.into()))
            .collect()
    };
    assert_eq!(segments(&[]), expect([Some(112), Some(84), Some(64), None]));
    assert_eq!(
        segments(&["--spacing", "0.19635"]),
        expect([Some(56), Some(42), Some(32), None])
    );
    assert_eq!(
        segments(&["--segments", "48"]),
        expect([Some(48), Some(48), Some(48), None])
    );
    for bad in [
        "--spacing=0",
        "--spacing=-0.1",
        "--spacing=nan",
        "--spacing=inf",
    ] {
        for args in [
            &["table", "--models", "enneper", "--max-level", "0", bad][..],
            &["example", "enneper", bad][..],
        ] {
            let out = run(args);
            assert_eq!(out.status.code(), Some(2), "{args:?}");
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(
                err.contains("--spacing") && err.contains("positive"),
                "{bad}: {err}"
            );
        }
    }
    // `example --spacing` picks the table's count: the same solve as `--segments 84`.
    let hash = |args: &str| {
        let args: Vec<&str> = args.split(' ').collect();
        summary(run(&args), "example")["positions_hash"].clone()
    };
    let h = "0.0981747704";
    assert_eq!(
        hash(&format!(
            "example enneper --max-steps 2 --json -q --spacing {h}"
        )),
        hash("example enneper --max-steps 2 --json -q --segments 84")
    );
    assert_ne!(
        hash(&format!(
            "example enneper --max-steps 2 --json -q --spacing {h}"
        )),
        hash("example enneper --max-steps 2 --json -q")
    );
    let both = run(&["example", "enneper", "--segments", "84", "--spacing", h]);
    assert_eq!(both.status.code(), Some(2));
}

/// The summary's `max_abs_h_by_distance` against an independent computation: the solved
/// control mesh (`--control-mesh`) evaluated by `eval --second` at the seven degree-5
/// points of every face, `H` from the fundamental forms, distances to the boundary's
/// control points (the fixed ones of a boundary-only input) computed here.
#[test]
fn the_curvature_profile_is_the_eval_commands_curvature() {
    let dir = tmp("profile.txt", "").parent().unwrap().to_path_buf();
    let control = dir.join("pavilion-profile-control.obj");
    let s = summary(
        run(&[
            "example",
            "pavilion",
            "--json",
            "-q",
            "--control-mesh",
            control.to_str().unwrap(),
        ]),
        "pavilion",
    );
    let profile: Vec<(f64, f64)> = s["max_abs_h_by_distance"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e[0].as_f64().unwrap(), e[1].as_f64().unwrap()))
        .collect();
    let cuts: Vec<f64> = profile.iter().map(|e| e.0).collect();
    assert_eq!(cuts, [0.05, 0.07, 0.10, 0.15, 0.20]);
    assert_eq!(profile[0].1, s["max_abs_h_interior"].as_f64().unwrap());

    let text = std::fs::read_to_string(&control).unwrap();
    let positions: Vec<[f64; 3]> = text
        .lines()
        .filter(|l| l.starts_with("v "))
        .map(|l| numbers_after_tag(l).try_into().unwrap())
        .collect();
    let faces: Vec<[usize; 3]> = text
        .lines()
        .filter(|l| l.starts_with("f "))
        .map(|l| {
            let v: Vec<usize> = l[2..]
                .split_whitespace()
                .map(|t| t.split('/').next().unwrap().parse::<usize>().unwrap() - 1)
                .collect();
            v.try_into().unwrap()
        })
        .collect();
    let mut edges = std::collections::HashMap::new();
    for f in &faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let fixed: std::collections::BTreeSet<usize> = edges
        .iter()
        .filter(|e| *e.1 == 1)
        .flat_map(|e| [e.0 .0, e.0 .1])
        .collect();
    let (a1, b1, a2, b2) = (
        0.059715871789770,
        0.470142064105115,
        0.797426985353087,
        0.101286507323456,
    );
    let rule = [
        (1.0 / 3.0, 1.0 / 3.0),
        (b1, a1),
        (a1, b1),
        (b1, b1),
        (b2, a2),
        (a2, b2),
        (b2, b2),
    ];
    let points: String = (0..faces.len())
        .flat_map(|f| rule.iter().map(move |(u, v)| format!("{f} {u} {v}\n")))
        .collect();
    let pts = tmp("profile-points.txt", &points);
    let out = stdout_of(&[
        "eval",
        control.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
        "--second",
    ]);
    let dot = |a: &[f64], b: &[f64]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let size = s["boundary_size"].as_f64().unwrap();
    let mut expected = [0.0f64; 5];
    for line in out.lines() {
        let x = numbers(line);
        let (p, du, dv) = (&x[3..6], &x[6..9], &x[9..12]);
        let (duu, duv, dvv) = (&x[12..15], &x[15..18], &x[18..21]);
        let n = [
            du[1] * dv[2] - du[2] * dv[1],
            du[2] * dv[0] - du[0] * dv[2],
            du[0] * dv[1] - du[1] * dv[0],
        ];
        let len = dot(&n, &n).sqrt();
        let n = n.map(|c| c / len);
        let (e, f, g) = (dot(du, du), dot(du, dv), dot(dv, dv));
        let (l, m, nn) = (dot(duu, &n), dot(duv, &n), dot(dvv, &n));
        let h = ((e * nn - 2.0 * f * m + g * l) / (2.0 * (e * g - f * f))).abs();
        let nearest = fixed
            .iter()
            .map(|&v| {
                let q = positions[v];
                let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
                dot(&d, &d).sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        for (m, c) in expected.iter_mut().zip(&cuts) {
            if nearest >= c * size {
                *m = m.max(h);
            }
        }
    }
    for ((c, got), want) in profile.iter().zip(expected) {
        assert!(
            (got - want).abs() <= 1e-9 * want,
            "at {c}: summary {got}, eval {want}"
        );
    }
    // The profile falls away from the boundary (the crease boundary layer).
    assert!(profile[4].1 < 0.5 * profile[0].1, "{profile:?}");
}

/// A vertex on no face is dropped with a note: prefixed, after the run succeeded, not
/// with `-q`, and never beside an error line.
#[test]
fn the_welding_note_is_prefixed_quiet_with_q_and_never_before_an_error() {
    let fan = "v 0 0 0.1\nv 1 0 0\nv 0 1 0\nv -1 0 0\nv 0 -1 0\nv 5 5 5\n\
               f 1 2 3\nf 1 3 4\nf 1 4 5\nf 1 5 2\n";
    let square = tmp("isolated.obj", fan);
    let closed = tmp(
        "isolated-closed.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 9 9 9\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n",
    );
    let note = "soapfilm: note: ";
    let o = run(&["solve", square.to_str().unwrap(), "--max-steps", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let last = err.lines().last().unwrap_or("");
    assert!(
        last.starts_with(note) && last.contains("1 vertices merged"),
        "{err}"
    );
    let o = run(&["solve", square.to_str().unwrap(), "--max-steps", "1", "-q"]);
    assert!(o.status.success() && o.stderr.is_empty(), "{:?}", o.stderr);
    let o = run(&["limit", square.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && err.starts_with(note), "{err}");
    // Failures after the reading: a closed mesh to solve, a corner that does not exist.
    let failing = [
        vec!["solve", closed.to_str().unwrap()],
        vec!["limit", square.to_str().unwrap(), "--corner", "50"],
    ];
    for args in failing {
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_ne!(o.status.code(), Some(0), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("soapfilm: error: "), "{args:?}: {err}");
    }
}

/// A manifold fan of any valence past the supported one gets the valence message, not a
/// non-manifold one (from valence 66 it used to say "its faces form more than one fan").
#[test]
fn a_fan_of_any_high_valence_names_its_valence() {
    for n in [17usize, 65, 66, 200] {
        let mut s = String::from("v 0 0 0.1\n");
        for i in 0..n {
            let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            s += &format!("v {} {} 0\n", a.cos(), a.sin());
        }
        for i in 0..n {
            s += &format!("f 1 {} {}\n", i + 2, (i + 1) % n + 2);
        }
        let fan = tmp(&format!("fan-{n}.obj"), &s);
        for cmd in ["limit", "solve"] {
            let o = run(&[cmd, fan.to_str().unwrap()]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(3), "{cmd} {n}: {err}");
            assert_eq!(err.lines().count(), 1, "{cmd} {n}: {err}");
            assert!(
                err.contains(&format!("vertex 0 has {n} edges; supported: 3..=16")),
                "{cmd} {n}: {err}"
            );
        }
    }
}
