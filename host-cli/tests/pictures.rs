//! Pictures, plots, comparisons and progress from outside: `--preview` writes a real PNG,
//! `--plot` and `table --plot` SVG (or PNG) with the expected series, `compare` reports
//! f32 against f64 and flags non-convergence, `--quiet` and `--json` keep their streams,
//! and `--points on-curve` makes the limit boundary pass through the given points.

mod common;

use common::{data, run, scratch, text, write_file};
use std::path::PathBuf;
use std::process::Output;

fn dir() -> PathBuf {
    scratch("pictures")
}

fn tmp(name: &str, text: &str) -> PathBuf {
    write_file(&dir(), name, text)
}

/// A closed loop of `n` points on a saddle-shaped curve, as OBJ `v` and `l` records.
fn saddle_loop(n: usize) -> String {
    // The points are the B-spline's control points (what these tests were measured on).
    let mut s = String::from("# points: control\n");
    for i in 0..n {
        let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        s += &format!("v {} {} {}\n", a.cos(), a.sin(), 0.25 * (2.0 * a).cos());
    }
    s += "l";
    for i in 0..n {
        s += &format!(" {}", i + 1);
    }
    s + " 1\n"
}

/// Width and height from a PNG's IHDR chunk, after checking the signature.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert!(bytes.len() > 33, "PNG too short");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |o: usize| u32::from_be_bytes(bytes[o..o + 4].try_into().unwrap());
    (be(16), be(20))
}

/// Number of distinct colours in a PNG.
fn colours(bytes: &[u8]) -> usize {
    let p = tiny_skia::Pixmap::decode_png(bytes).unwrap();
    let mut c: Vec<[u8; 4]> = p
        .pixels()
        .iter()
        .map(|x| [x.red(), x.green(), x.blue(), x.alpha()])
        .collect();
    c.sort_unstable();
    c.dedup();
    c.len()
}

#[test]
fn preview_is_a_shaded_png_of_the_asked_size() {
    let png = dir().join("catenoid.png");
    let out = run(&[
        "example",
        "catenoid",
        "--segments",
        "16",
        "--preview",
        png.to_str().unwrap(),
        "--preview-size",
        "200x150",
        "-q",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(out.stderr.is_empty(), "--quiet: {}", text(&out.stderr));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(png_size(&bytes), (200, 150));
    // Shading and colour: far more than background, surface and line colours.
    let n = colours(&bytes);
    assert!(n > 200, "only {n} colours");
    // Not all background: the corners are, the centre is not.
    let p = tiny_skia::Pixmap::decode_png(&bytes).unwrap();
    let at = |x, y| p.pixel(x, y).unwrap();
    assert_eq!(at(0, 0), at(199, 149));
    assert_ne!(at(100, 40), at(0, 0));
}

#[test]
fn preview_of_a_solved_loop_is_written_and_bad_names_write_nothing() {
    let input = tmp("loop24.obj", &saddle_loop(24));
    let png = dir().join("loop.png");
    let out = run(&[
        "solve",
        input.to_str().unwrap(),
        "--preview",
        png.to_str().unwrap(),
        "-q",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(png_size(&std::fs::read(&png).unwrap()), (640, 480));
    // A preview is PNG only; a plot SVG or PNG: refused before anything runs.
    for (opt, name) in [
        ("--preview", "x.jpg"),
        ("--plot", "x.pdf"),
        ("--preview", "x"),
    ] {
        let bad = dir().join(name);
        let out = run(&["solve", input.to_str().unwrap(), opt, bad.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2));
        let err = text(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(name), "{err}");
        assert!(!bad.exists());
        assert!(out.stdout.is_empty());
    }
    // Never over the input.
    let out = run(&[
        "solve",
        input.to_str().unwrap(),
        "--plot",
        input.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = run(&["solve", input.to_str().unwrap(), "--preview-size", "10"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--preview-size"));
}

#[test]
fn convergence_plot_has_its_series() {
    let svg = dir().join("pavilion.svg");
    let out = run(&["example", "pavilion", "--plot", svg.to_str().unwrap(), "-q"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
    for label in [
        "max change",
        "max normal change",
        "stop tolerance",
        "area",
        "step",
    ] {
        assert!(
            s.contains(&format!("\n{label}\n</text>")),
            "no `{label}` in the plot"
        );
    }
    assert!(s.contains("pavilion: level 0, f64"));
    // Three line series (changes, normal changes, area) and dashes for the tolerance.
    assert!(s.matches("<polyline").count() >= 3 + 2);
    let png = dir().join("pavilion-plot.png");
    let out = run(&["example", "pavilion", "--plot", png.to_str().unwrap(), "-q"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(png_size(&bytes), (800, 600));
    assert!(colours(&bytes) > 20);
}

#[test]
fn table_plot_shows_every_model_run_with_the_papers_values() {
    let svg = dir().join("table.svg");
    let out = run(&[
        "table",
        "--models",
        "pavilion,umbrella",
        "--max-level",
        "1",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = std::fs::read_to_string(&svg).unwrap();
    assert!(s.starts_with("<svg"));
    for label in ["\npavilion\n", "\numbrella\n", "max |H|", "Pan &amp; Xu"] {
        assert!(s.contains(label), "no `{label}` in the table plot");
    }
    assert!(!s.contains("\ncatenoid\n"));
    // A plot file of no known kind is a usage error (exit code 2).
    let out = run(&["table", "--models", "pavilion", "--plot", "t.txt"]);
    assert_eq!(out.status.code(), Some(2));
}

fn json_lines(out: &Output) -> Vec<serde_json::Value> {
    text(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn compare_reports_f32_against_f64() {
    let input = tmp("loop24c.obj", &saddle_loop(24));
    // Level 2 converges without a tangential slide (4 steps). On coarser levels the
    // default full-update flow can slide along the surface for tens of steps, and f32 and
    // f64 then stop at different points of the slide (this loop at level 1: 2.8e-5; at
    // level 0: 1.4e-4); `--normal-only` has no slide, and agrees to f32 precision there
    // (checked below).
    let out = run(&["compare", input.to_str().unwrap(), "--level", "2", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let lines = json_lines(&out);
    assert_eq!(lines.len(), 1, "only the comparison: {lines:?}");
    let c = &lines[0];
    assert_eq!(c["comparison"], "f32 vs f64");
    assert_eq!(c["f32_converged"], true);
    assert_eq!(c["f64"]["converged"], true);
    // The shapes agree to about the stop tolerance (1e-6 of the boundary's size, times
    // the distance the slow iteration still had to go); control points and same-parameter
    // points differ more, because the two runs stop at different tangential
    // parametrizations of that shape (the flow judges only the normal change).
    let d = c["limit_surface"]["relative_distance"].as_f64().unwrap();
    assert!(d > 0.0 && d < 1e-5, "shape {d}");
    for d in [
        c["limit_surface"]["relative_difference"].as_f64().unwrap(),
        c["control_points"]["relative_difference"].as_f64().unwrap(),
    ] {
        assert!(d > 0.0 && d < 1e-3, "parametrization {d}");
    }
    // Seven points on every control face.
    let samples = c["limit_surface"]["samples"].as_u64().unwrap();
    assert!(samples > 0 && samples.is_multiple_of(7));
    for level in ["0", "1"] {
        let out = run(&[
            "compare",
            input.to_str().unwrap(),
            "--level",
            level,
            "--normal-only",
            "--json",
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        let c = &json_lines(&out)[0];
        let d = c["limit_surface"]["relative_distance"].as_f64().unwrap();
        assert!(d > 0.0 && d < 1e-6, "normal-only level {level}: shape {d}");
    }
    // Human text on stderr, nothing on stdout.
    let out = run(&["compare", input.to_str().unwrap()]);
    assert!(out.status.success());
    assert!(out.stdout.is_empty());
    let err = text(&out.stderr);
    assert!(
        err.contains("f32 against f64") && err.contains("control points"),
        "{err}"
    );
    assert!(!err.contains("warning"), "{err}");
}

#[test]
fn compare_flags_an_f32_run_that_did_not_converge() {
    let input = tmp("loop24n.obj", &saddle_loop(24));
    let out = run(&[
        "compare",
        input.to_str().unwrap(),
        "--max-steps",
        "1",
        "--json",
    ]);
    assert!(out.status.success());
    let c = &json_lines(&out)[0];
    assert_eq!(c["f32_converged"], false);
    assert_eq!(c["f32"]["steps"], 1);
    let out = run(&["compare", input.to_str().unwrap(), "--max-steps", "1"]);
    let err = text(&out.stderr);
    assert!(err.contains("did not converge"), "{err}");
    // `solve --compare`: the run's own records first, the comparison last.
    let out = run(&[
        "solve",
        input.to_str().unwrap(),
        "--compare",
        "--json",
        "--max-steps",
        "3",
    ]);
    assert!(out.status.success());
    let lines = json_lines(&out);
    assert!(lines[0].get("step").is_some());
    assert!(lines[lines.len() - 2].get("positions_hash").is_some());
    assert_eq!(lines[lines.len() - 1]["comparison"], "f32 vs f64");
}

#[test]
fn quiet_and_json_keep_their_streams() {
    let input = tmp("loop24q.obj", &saddle_loop(24));
    let out = run(&["solve", input.to_str().unwrap(), "--quiet"]);
    assert!(out.status.success());
    assert!(out.stdout.is_empty() && out.stderr.is_empty());
    let out = run(&["solve", input.to_str().unwrap(), "--quiet", "--json"]);
    assert!(out.status.success());
    assert!(out.stderr.is_empty(), "{}", text(&out.stderr));
    let lines = json_lines(&out);
    let steps = lines.iter().filter(|l| l.get("step").is_some()).count();
    assert!(steps >= 1);
    assert_eq!(lines.len(), steps + 1);
    // Not a terminal: one text line per step (no progress bar), then the summary.
    let out = run(&["solve", input.to_str().unwrap()]);
    assert!(out.stdout.is_empty());
    let err = text(&out.stderr);
    assert_eq!(
        err.lines().filter(|l| l.starts_with("step ")).count(),
        steps
    );
    assert!(
        !err.contains('\r') && !err.contains("\x1b["),
        "no bar drawing off a terminal"
    );
}

#[test]
fn on_curve_points_are_on_the_limit_boundary() {
    let n = 20;
    let input = tmp("loop20.obj", &saddle_loop(n));
    let obj = dir().join("loop20-out.obj");
    let out = run(&[
        "solve",
        input.to_str().unwrap(),
        "--points",
        "on-curve",
        "--max-steps",
        "2",
        "--tessellate",
        "2",
        "-o",
        obj.to_str().unwrap(),
        "-q",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let verts: Vec<[f64; 3]> = std::fs::read_to_string(&obj)
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    let near = |p: [f64; 3]| {
        verts
            .iter()
            .map(|q| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min)
    };
    for i in 0..n {
        let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        let p = [a.cos(), a.sin(), 0.25 * (2.0 * a).cos()];
        assert!(near(p) < 1e-9, "point {i} is {} off the surface", near(p));
    }
    // As control points (the default), the same points are not on the limit boundary.
    let out = run(&[
        "solve",
        input.to_str().unwrap(),
        "--max-steps",
        "2",
        "--tessellate",
        "2",
        "-o",
        obj.to_str().unwrap(),
        "-q",
    ]);
    assert!(out.status.success());
    let text_out = std::fs::read_to_string(&obj).unwrap();
    assert!(!text_out.contains("v 1 0 0.25\n"));
}

#[test]
fn on_curve_errors_name_the_file_loop_and_vertex() {
    let input = tmp(
        "repeated.obj",
        "v 0 0 0\nv 1 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nl 1 2 3 4 5 1\n",
    );
    let out = run(&["solve", input.to_str().unwrap(), "--points", "on-curve"]);
    // An input error (exit code 3).
    assert_eq!(out.status.code(), Some(3));
    let err = text(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("repeated.obj") && err.contains("loop 1") && err.contains("vertex 3"),
        "{err}"
    );
    let out = run(&[
        "solve",
        data("saddle.obj").to_str().unwrap(),
        "--points",
        "on-curve",
    ]);
    assert_eq!(out.status.code(), Some(3));
    assert!(text(&out.stderr).contains("on-curve"));
}
