//! Every result is right or says it is not: the checks made on every solved surface, the
//! causes named when a solve fails, and a summary that does not call a run converged
//! when it is not.

mod common;
use common::*;
use serde_json::Value;
use std::f64::consts::PI;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// A file of closed `l` loops of control points.
fn loops_file(dir: &Path, name: &str, loops: &[Vec<[f64; 3]>]) -> PathBuf {
    let mut t = String::from("# points: control\n");
    for l in loops {
        for p in l {
            writeln!(t, "v {:.15} {:.15} {:.15}", p[0], p[1], p[2]).unwrap();
        }
    }
    let mut first = 1;
    for l in loops {
        let idx: Vec<String> = (first..first + l.len())
            .chain([first])
            .map(|i| i.to_string())
            .collect();
        writeln!(t, "l {}", idx.join(" ")).unwrap();
        first += l.len();
    }
    write_file(dir, name, &t)
}

/// A pair of loops, the options they are solved with, and the variants solved: each
/// loop's new start and whether it is reversed.
type Case = (
    &'static str,
    &'static [&'static str],
    Vec<[f64; 3]>,
    Vec<[f64; 3]>,
    Vec<(usize, bool, usize, bool)>,
);

/// The loop started `k` points later, and run the other way round when `reverse`.
fn restarted(l: &[[f64; 3]], k: usize, reverse: bool) -> Vec<[f64; 3]> {
    let n = l.len();
    let mut out: Vec<[f64; 3]> = (0..n).map(|i| l[(i + k) % n]).collect();
    if reverse {
        out.reverse();
    }
    out
}

/// `soapfilm solve FILE --json ARGS`: the exit code, the summary (when it succeeded) and
/// stderr.
fn solve(file: &Path, args: &[&str]) -> (Option<i32>, Value, String) {
    let mut all = vec!["solve", s(file), "--json", "--quiet"];
    all.extend_from_slice(args);
    let out = run(&all);
    let stdout = text(&out.stdout);
    let summary = stdout
        .lines()
        .last()
        .and_then(|l| serde_json::from_str(l).ok())
        .unwrap_or(Value::Null);
    (out.status.code(), summary, text(&out.stderr))
}

/// A square roof of side 10 (24 points a side, a gentle saddle) around a round skylight
/// of radius 1 (24 points) lifted 0.5, centred at `(cx, cy)`.
fn skylight(cx: f64, cy: f64) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let corners = [[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]];
    let mut outer = vec![];
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        for i in 0..24 {
            let t = i as f64 / 24.0;
            let (x, y) = (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
            outer.push([x, y, 0.02 * x * y]);
        }
    }
    let hole = (0..24)
        .map(|i| {
            let t = -0.75 * PI + 2.0 * PI * i as f64 / 24.0;
            [cx + t.cos(), cy + t.sin(), 0.5]
        })
        .collect();
    (outer, hole)
}

#[test]
fn loops_give_one_surface_whatever_their_starts_and_directions() {
    let dir = fresh_scratch("honest-starts");
    // Two skylights off centre and two rings of different sizes, each loop restarted
    // and reversed in turn: the same boundary, so the same surface.
    let (outer, hole) = skylight(0.0, 0.0);
    let (outer2, hole2) = skylight(1.5, -0.8);
    let ring = |n: usize, r: f64, z: f64, c: f64| -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let t = 2.0 * PI * i as f64 / n as f64;
                [
                    r * t.cos() + c,
                    r * (1.0 + 0.2 * c) * t.sin(),
                    z + 0.1 * (2.0 * t).cos(),
                ]
            })
            .collect()
    };
    let cases: Vec<Case> = vec![
        (
            "sky",
            &[],
            outer,
            hole,
            vec![
                (0, false, 0, false),
                (0, false, 2, false),
                (0, false, 6, false),
                (0, false, 0, true),
                (13, true, 17, true),
            ],
        ),
        (
            "sky-off",
            &[],
            outer2,
            hole2,
            vec![
                (0, false, 0, false),
                (5, false, 9, true),
                (40, true, 3, false),
            ],
        ),
        (
            "rings",
            // At level 0 the full update slides and stops only at the fallback, where
            // runs differ by the solver's noise (1e-7 of the area); along the normals
            // they converge.
            &["--normal-only"],
            ring(32, 1.0, 0.0, 0.0),
            ring(24, 0.8, 0.7, 0.1),
            vec![
                (0, false, 0, false),
                (0, false, 7, false),
                (11, true, 0, false),
                (3, false, 19, true),
            ],
        ),
    ];
    for (name, args, a, b, variants) in cases {
        let mut reference: Option<(f64, f64)> = None;
        for (i, &(ka, ra, kb, rb)) in variants.iter().enumerate() {
            let f = loops_file(
                &dir,
                &format!("{name}-{i}.obj"),
                &[restarted(&a, ka, ra), restarted(&b, kb, rb)],
            );
            let (code, v, err) = solve(&f, args);
            assert_eq!(code, Some(0), "{name} {i}: {err}");
            assert_eq!(v["converged"], true, "{name} {i}: {v}");
            // Loops run opposite ways round in the file: joined reversed, and said so.
            let made = v["initial_mesh"].as_str().unwrap();
            assert_eq!(
                made.contains("loop 2 runs the other way round to loop 1"),
                ra != rb,
                "{name} {i}: {made}"
            );
            assert_eq!(v["checks"]["folded_faces"], 0, "{name} {i}: {v}");
            assert_eq!(v["checks"]["turned_triangles"], 0, "{name} {i}: {v}");
            // A twisted mesh wrinkles: |H| far above a clean surface's.
            let h = v["max_abs_h_interior"].as_f64().unwrap();
            let area = v["area"].as_f64().unwrap();
            match reference {
                None => reference = Some((area, h)),
                Some((r, h0)) => {
                    assert!(
                        (area - r).abs() <= 1e-10 * r,
                        "{name} {i}: area {area} against {r}"
                    );
                    assert!(
                        (h - h0).abs() <= 1e-3 * h0,
                        "{name} {i}: interior max |H| {h} against {h0}"
                    );
                }
            }
        }
    }
}

/// An annulus control mesh whose rows of points turn by `twist` radians from the outer
/// ring (radius 2) to the inner (radius 1): a strip whose triangles turn over.
fn twisted_annulus(dir: &Path, twist: f64) -> PathBuf {
    let (n, rows) = (24, 3);
    let mut t = String::new();
    for j in 0..=rows {
        let f = j as f64 / rows as f64;
        let r = 2.0 - f;
        for i in 0..n {
            let a = 2.0 * PI * i as f64 / n as f64 + twist * f;
            writeln!(
                t,
                "v {:.15} {:.15} {:.15}",
                r * a.cos(),
                r * a.sin(),
                0.3 * f
            )
            .unwrap();
        }
    }
    for j in 0..rows {
        for i in 0..n {
            let v = |jj: usize, ii: usize| jj * n + ii % n + 1;
            let (a, b, c, d) = (v(j, i), v(j, i + 1), v(j + 1, i + 1), v(j + 1, i));
            writeln!(t, "f {a} {b} {c}\nf {a} {c} {d}").unwrap();
        }
    }
    write_file(dir, "twisted.obj", &t)
}

#[test]
fn a_folded_surface_exits_4_and_says_where() {
    let dir = fresh_scratch("honest-folds");
    let f = twisted_annulus(&dir, 0.0);
    let (code, v, err) = solve(&f, &[]);
    assert_eq!(code, Some(0), "untwisted: {err}");
    assert_eq!(v["checks"]["folded_faces"], 0);
    assert_eq!(v["checks"]["passed"], true);

    let f = twisted_annulus(&dir, 0.75 * PI);
    let out_file = dir.join("twisted-out.obj");
    let (code, v, err) = solve(&f, &["-o", s(&out_file)]);
    assert_eq!(code, Some(4), "{v}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("folds") && err.contains("at ("), "{err}");
    assert!(!out_file.exists(), "a failed run wrote its output");
}

#[test]
fn a_film_that_cannot_exist_says_it_breaks() {
    let dir = fresh_scratch("honest-breaks");
    let ring = |z: f64| -> Vec<[f64; 3]> {
        (0..32)
            .map(|i| {
                let t = 2.0 * PI * i as f64 / 32.0;
                [t.cos(), t.sin(), z]
            })
            .collect()
    };
    let f = loops_file(&dir, "far.obj", &[ring(0.0), ring(1.6)]);
    let (code, _, err) = solve(&f, &[]);
    assert_eq!(code, Some(4), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("the film breaks between loops 1 and 2"),
        "{err}"
    );
}

#[test]
fn converged_means_the_criterion_was_met_without_a_fallback() {
    // Stopped at --max-steps: not converged, with a warning.
    let (code, v, err) = solve(&data("pavilion.obj"), &["--max-steps", "3"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(v["converged"], false);
    assert_eq!(v["criterion"]["met"], false);
    assert!(
        v["criterion"]["value"].as_f64().unwrap() > v["criterion"]["threshold"].as_f64().unwrap()
    );
    assert!(
        v["warnings"][0].as_str().unwrap().contains("--max-steps"),
        "{v}"
    );
    // Not quiet: the warning reaches stderr.
    let out = run(&[
        "solve",
        s(&data("pavilion.obj")),
        "--max-steps",
        "3",
        "--json",
    ]);
    assert!(
        text(&out.stderr).contains("soapfilm: warning:"),
        "{}",
        text(&out.stderr)
    );

    // The pavilion at level 0 slides for half its steps and meets the criterion only
    // along the normals: the fallback is named and the run not called converged.
    let (code, v, err) = solve(&data("pavilion.obj"), &[]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(v["criterion"]["met"], true, "{v}");
    assert_eq!(v["criterion"]["fallback"], "normal-only", "{v}");
    assert_eq!(v["converged"], false);
    assert!(!v["warnings"].as_array().unwrap().is_empty());

    // Met by the full update: converged, no warning.
    let (code, v, err) = solve(&data("pavilion.obj"), &["--level", "1"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(v["converged"], true, "{v}");
    assert_eq!(v["criterion"]["fallback"], Value::Null);
    assert_eq!(v["warnings"].as_array().unwrap().len(), 0);
}

#[test]
fn max_abs_h_by_distance_is_null_where_no_sample_is_that_far() {
    // A strip 8 x 2 (size about 8.2): its middle is 0.12 of the size from the
    // boundary, so no sample is 0.15 or 0.2 of it away.
    let dir = fresh_scratch("honest-profile");
    let mut l = vec![];
    for i in 0..32 {
        l.push([-4.0 + 0.25 * i as f64, -1.0, 0.0]);
    }
    for i in 0..8 {
        l.push([4.0, -1.0 + 0.25 * i as f64, 0.1]);
    }
    for i in 0..32 {
        l.push([4.0 - 0.25 * i as f64, 1.0, 0.0]);
    }
    for i in 0..8 {
        l.push([-4.0, 1.0 - 0.25 * i as f64, -0.1]);
    }
    let f = loops_file(&dir, "strip.obj", &[l]);
    let (code, v, err) = solve(&f, &[]);
    assert_eq!(code, Some(0), "{err}");
    let profile = v["max_abs_h_by_distance"].as_array().unwrap();
    let at = |c: f64| profile.iter().find(|p| p[0].as_f64() == Some(c)).unwrap()[1].clone();
    assert!(at(0.05).is_number(), "{v}");
    assert_eq!(at(0.15), Value::Null, "{v}");
    assert_eq!(at(0.2), Value::Null, "{v}");
}

#[test]
fn flip_reverses_the_normals_and_the_summary_says_which_way() {
    let (_, up, _) = solve(&data("pavilion.obj"), &["--max-steps", "5"]);
    let (code, down, err) = solve(&data("pavilion.obj"), &["--max-steps", "5", "--flip"]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(up["normals"], "+z");
    assert_eq!(down["normals"], "-z");
    let (a, b) = (up["area"].as_f64().unwrap(), down["area"].as_f64().unwrap());
    assert!((a - b).abs() <= 1e-12 * a, "{a} {b}");
}

#[test]
fn the_terminal_gets_a_short_summary_not_json() {
    let dir = fresh_scratch("honest-text");
    let out_file = dir.join("pavilion.obj");
    let out = run(&[
        "solve",
        s(&data("pavilion.obj")),
        "--level",
        "1",
        "-o",
        s(&out_file),
    ]);
    assert!(out.status.success());
    let err = text(&out.stderr);
    assert!(!err.contains('{'), "{err}");
    let tail: Vec<&str> = err
        .lines()
        .skip_while(|l| !l.starts_with("soapfilm: "))
        .collect();
    assert!(tail.len() <= 6, "{err}");
    let all = tail.join("\n");
    for want in [
        "area 3.59",
        "steps",
        "converged",
        "max |H|",
        "interior",
        "checks passed",
        "normals point +z",
        "pavilion.obj (surface)",
    ] {
        assert!(all.contains(want), "{want}: {all}");
    }
    assert!(text(&out.stdout).is_empty());
}

/// The loops of an OBJ file of `v` and closed `l` records.
fn read_loops(path: &Path) -> Vec<Vec<[f64; 3]>> {
    let t = std::fs::read_to_string(path).unwrap();
    let v: Vec<[f64; 3]> = t
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let c: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [c[0], c[1], c[2]]
        })
        .collect();
    t.lines()
        .filter_map(|l| l.strip_prefix("l "))
        .map(|l| {
            let mut idx: Vec<usize> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            if idx.len() > 1 && idx.first() == idx.last() {
                idx.pop();
            }
            idx.iter().map(|&i| v[i - 1]).collect()
        })
        .collect()
}

#[test]
fn an_outer_loop_and_holes_give_one_surface_whatever_their_starts_directions_and_order() {
    let dir = fresh_scratch("honest-regions");
    let loops = read_loops(&data("roof-two-skylights.obj"));
    assert_eq!(loops.len(), 3);
    let variants: [[(usize, usize, bool); 3]; 4] = [
        [(0, 0, false), (1, 0, false), (2, 0, false)],
        [(0, 5, false), (1, 3, false), (2, 7, true)],
        [(0, 11, true), (2, 1, false), (1, 0, true)],
        [(1, 2, false), (0, 9, false), (2, 4, false)],
    ];
    let mut reference = None;
    for (i, v) in variants.iter().enumerate() {
        let ls: Vec<Vec<[f64; 3]>> = v
            .iter()
            .map(|&(l, k, r)| restarted(&loops[l], k, r))
            .collect();
        let f = loops_file(&dir, &format!("region-{i}.obj"), &ls);
        // Along the normals the level-0 run converges (the full update slides).
        let (code, s, err) = solve(&f, &["--normal-only"]);
        assert_eq!(code, Some(0), "{i}: {err}");
        assert_eq!(s["converged"], true, "{i}: {s}");
        assert_eq!(s["checks"]["passed"], true, "{i}: {s}");
        let area = s["area"].as_f64().unwrap();
        match reference {
            None => reference = Some(area),
            Some(r) => assert!(
                (area - r).abs() <= 1e-10 * r,
                "{i}: area {area} against {r}"
            ),
        }
    }
}

#[test]
fn random_annuli_give_one_surface_whatever_their_starts_and_directions() {
    let dir = fresh_scratch("honest-random");
    // A fixed linear congruential sequence in [0, 1): the same cases on every run.
    let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for case in 0..4 {
        // An outer ellipse, tilted and waved, around a smaller, offset, lifted one.
        let (n, m) = (20 + (rnd() * 24.0) as usize, 12 + (rnd() * 16.0) as usize);
        let (a, b) = (2.0 + rnd(), 1.5 + rnd());
        let (r, cx, cy, lift) = (
            0.4 + 0.3 * rnd(),
            0.6 * rnd() - 0.3,
            0.6 * rnd() - 0.3,
            0.2 + 0.4 * rnd(),
        );
        let tilt = 0.2 * rnd();
        let outer: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let t = 2.0 * PI * i as f64 / n as f64;
                let (x, y) = (a * t.cos(), b * t.sin());
                [x, y, tilt * x + 0.1 * (3.0 * t).sin()]
            })
            .collect();
        let hole: Vec<[f64; 3]> = (0..m)
            .map(|i| {
                let t = 2.0 * PI * i as f64 / m as f64;
                let (x, y) = (cx + r * t.cos(), cy + r * t.sin());
                [x, y, lift + tilt * x]
            })
            .collect();
        let mut reference = None;
        for i in 0..4 {
            let (ka, kb) = ((rnd() * n as f64) as usize, (rnd() * m as f64) as usize);
            let (ra, rb) = (rnd() < 0.5, rnd() < 0.5);
            let (ka, kb, ra, rb) = if i == 0 {
                (0, 0, false, false)
            } else {
                (ka, kb, ra, rb)
            };
            let f = loops_file(
                &dir,
                &format!("random-{case}-{i}.obj"),
                &[restarted(&outer, ka, ra), restarted(&hole, kb, rb)],
            );
            let (code, s, err) = solve(&f, &["--normal-only"]);
            assert_eq!(code, Some(0), "case {case} variant {i}: {err}");
            assert_eq!(s["converged"], true, "case {case} variant {i}: {s}");
            assert_eq!(s["checks"]["passed"], true, "case {case} variant {i}: {s}");
            let area = s["area"].as_f64().unwrap();
            match reference {
                None => reference = Some(area),
                Some(r) => assert!(
                    (area - r).abs() <= 1e-10 * r,
                    "case {case} variant {i} ({ka} {ra} {kb} {rb}): area {area} against {r}"
                ),
            }
        }
    }
}
