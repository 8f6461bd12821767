//! Issue 22: the corners of a face mesh's boundary are kept and listed, and what the points
//! of `l` loops mean (`# points:` line, `--points`, the on-curve default).

mod common;

use common::{run, scratch, write_file};
use std::path::PathBuf;

fn file(name: &str, text: &str) -> PathBuf {
    write_file(&scratch("corners-points"), name, text)
}

/// The vertices of a file or of a written surface (`v` records).
fn vertices(path: &std::path::Path) -> Vec<[f64; 3]> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let n: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [n[0], n[1], n[2]]
        })
        .collect()
}

/// The distance from `p` to the nearest of `q`.
fn nearest(p: [f64; 3], q: &[[f64; 3]]) -> f64 {
    q.iter()
        .map(|a| ((a[0] - p[0]).powi(2) + (a[1] - p[1]).powi(2) + (a[2] - p[2]).powi(2)).sqrt())
        .fold(f64::INFINITY, f64::min)
}

/// `soapfilm solve INPUT ARGS --json -q -o OUT`: the summary and the surface's vertices.
fn solve(input: &std::path::Path, args: &[&str]) -> (serde_json::Value, Vec<[f64; 3]>, String) {
    let out = input.with_extension("surface.obj");
    let mut all = vec!["solve", input.to_str().unwrap(), "--json", "-q", "-o"];
    all.push(out.to_str().unwrap());
    all.extend_from_slice(args);
    let o = run(&all);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{args:?}: {stderr}");
    let text = String::from_utf8(o.stdout).unwrap();
    let s = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    (s, vertices(&out), stderr)
}

/// A 10 x 10 m tent: 6 x 6 vertices, triangulated with alternating diagonals (two of the
/// four corners have one triangle, two have two), the interior lifted to a pyramid 3 m
/// high; `with_line` adds the boundary polyline as an `l` record (a crease chain).
fn tent(with_line: bool) -> String {
    let n = 6;
    let id = |i: usize, j: usize| i * n + j + 1;
    let mut s = String::new();
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (10.0 * j as f64 / 5.0, 10.0 * i as f64 / 5.0);
            let interior = i > 0 && i < n - 1 && j > 0 && j < n - 1;
            let d = (x - 5.0).abs().max((y - 5.0).abs());
            let z = if interior { 3.0 * (1.0 - d / 5.0) } else { 0.0 };
            s += &format!("v {x} {y} {z}\n");
        }
    }
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let (a, b, c, d) = (id(i, j), id(i, j + 1), id(i + 1, j + 1), id(i + 1, j));
            if (i + j) % 2 == 0 {
                s += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
            } else {
                s += &format!("f {a} {b} {d}\nf {b} {c} {d}\n");
            }
        }
    }
    if with_line {
        let mut b: Vec<usize> = (0..n).map(|j| id(0, j)).collect();
        b.extend((1..n).map(|i| id(i, n - 1)));
        b.extend((0..n - 1).rev().map(|j| id(n - 1, j)));
        b.extend((1..n - 1).rev().map(|i| id(i, 0)));
        b.push(b[0]);
        let b: Vec<String> = b.iter().map(|v| v.to_string()).collect();
        s += &format!("l {}\n", b.join(" "));
    }
    s
}

/// The corners of a CAD face mesh are where the limit surface's corners are: before,
/// the two corners of two triangles were rounded off 0.47 m on this 10 m tent.
#[test]
fn a_face_meshs_corners_are_kept_and_listed() {
    let corners = [
        [0.0, 0.0, 0.0],
        [10.0, 0.0, 0.0],
        [0.0, 10.0, 0.0],
        [10.0, 10.0, 0.0],
    ];
    for with_line in [false, true] {
        let input = file(&format!("tent-{with_line}.obj"), &tent(with_line));
        let (s, surface, _) = solve(&input, &[]);
        for c in corners {
            let d = nearest(c, &surface);
            assert!(d < 1e-9, "line {with_line}: corner {c:?} is {d} m off");
        }
        let listed = s["corners"].as_array().unwrap();
        let vertices: Vec<u64> = listed
            .iter()
            .map(|c| c["vertex"].as_u64().unwrap())
            .collect();
        assert_eq!(vertices, [0, 5, 30, 35], "{s}");
        for c in listed {
            assert_eq!(c["from"], "kink", "{c}");
            assert!(
                (c["turn_degrees"].as_f64().unwrap() - 90.0).abs() < 1e-9,
                "{c}"
            );
            let at: Vec<f64> = c["at"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            assert!(corners.iter().any(|k| k[..] == at[..]), "{c}");
        }
        // `--kink 0` finds none (the old surface: the corners of two triangles rounded).
        let (s, surface, _) = solve(&input, &["--kink", "0"]);
        assert_eq!(s["corners"], serde_json::json!([]), "{s}");
        let d = nearest(corners[0], &surface);
        assert!(d > 0.1, "without kinks the corner is {d} m off");
    }
    // A `# corners:` line and `--corner` are listed as such.
    let input = file("tent-tagged.obj", &(tent(false) + "# corners: 13\n"));
    let (s, _, _) = solve(&input, &["--kink", "0", "--corner", "1"]);
    assert_eq!(
        s["corners"],
        serde_json::json!([
            {"vertex": 1, "at": [2.0, 0.0, 0.0], "from": "option"},
            {"vertex": 12, "at": [0.0, 4.0, 0.0], "from": "file"},
        ]),
        "{s}"
    );
}

/// A sail's edge as 32 points on the wanted curve.
fn sail(points_line: &str) -> String {
    let mut s = String::from(points_line);
    let n = 32;
    for i in 0..n {
        let t = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        let r = 2.0 * (1.0 - 0.08 * (2.0 * t).cos().powi(2));
        s += &format!(
            "v {} {} {}\n",
            r * t.cos(),
            r * t.sin(),
            0.8 * (2.0 * t).cos()
        );
    }
    let ids: Vec<String> = (1..=n).map(|i| i.to_string()).collect();
    s + &format!("l {} 1\n", ids.join(" "))
}

/// The largest distance from a point of `input` to the surface.
fn off(input: &std::path::Path, surface: &[[f64; 3]]) -> f64 {
    vertices(input)
        .into_iter()
        .map(|p| nearest(p, surface))
        .fold(0.0, f64::max)
}

/// Without `# points:` or `--points`, a loop's points are on the curve: the surface passes
/// through every one (as control points, up to 21 mm off on this 4 m sail). The option
/// overrides the file's line.
#[test]
fn the_points_of_loops_are_on_the_curve_unless_told() {
    let plain = file("sail.obj", &sail(""));
    let (_, surface, _) = solve(&plain, &[]);
    let d = off(&plain, &surface);
    assert!(d < 1e-9, "default: points {d} m off the surface");
    let (_, surface, _) = solve(&plain, &["--points", "control"]);
    let d = off(&plain, &surface);
    assert!(d > 0.01, "--points control: points only {d} m off");

    let control = file("sail-control.obj", &sail("# points: control\n"));
    let (_, surface, _) = solve(&control, &[]);
    let d = off(&control, &surface);
    assert!(d > 0.01, "# points: control: points only {d} m off");
    let (_, surface, _) = solve(&control, &["--points", "on-curve"]);
    let d = off(&control, &surface);
    assert!(
        d < 1e-9,
        "--points on-curve over the file's line: {d} m off"
    );

    let on = file("sail-on.obj", &sail("# points: on-curve\n"));
    let (_, surface, _) = solve(&on, &[]);
    assert!(off(&on, &surface) < 1e-9);

    let bad = file("sail-bad.obj", &sail("# points: spline\n"));
    let o = run(&["solve", bad.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("line 1: points `spline` is not `control` or `on-curve`"),
        "{err}"
    );
}

/// The first point repeated as the last vertex of a closed loop (another `v` at the same
/// place) is dropped with a note, in both meanings of the points.
#[test]
fn a_repeated_closing_point_is_dropped_with_a_note() {
    let text = sail("").replace(" 1\n", " 33\n");
    let first = text.lines().next().unwrap().to_string();
    let text = text.replacen("l ", &format!("{first}\nl "), 1);
    let input = file("sail-closed.obj", &text);
    let name = input.display().to_string();
    for points in ["on-curve", "control"] {
        let o = run(&["solve", &name, "--points", points, "--max-steps", "2"]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "{points}: {stderr}");
        assert!(
            stderr.contains(&format!(
                "soapfilm: note: {name}: loop 1: the last point repeats the first; dropped"
            )),
            "{points}: {stderr}"
        );
    }
}
