//! Issue 22: the corners of a face mesh's boundary are kept and listed.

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
