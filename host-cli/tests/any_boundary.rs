//! `solve` on boundary loops of every topology the initial meshes cover: two loops of any
//! counts (an annulus), a disk of any polygon, an outer loop around holes; checked against
//! independent computations of the surface.

mod common;

use common::{run, scratch, write_file};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// An OBJ file of `l` loops, each a list of B-spline control points (`# points: control`;
/// a test that means points on the curve says `--points on-curve`).
fn loops_file(name: &str, loops: &[Vec<[f64; 3]>]) -> PathBuf {
    let mut text = String::new();
    let mut first = 1;
    let mut records = String::new();
    for l in loops {
        for p in l {
            text += &format!("v {} {} {}\n", p[0], p[1], p[2]);
        }
        records += "l";
        for i in 0..l.len() {
            records += &format!(" {}", first + i);
        }
        records += "\n";
        first += l.len();
    }
    text += "# points: control\n";
    write_file(&scratch("any-boundary"), name, &(text + &records))
}

/// `n` points on the circle of radius `r` at height `z`, counter-clockwise from `+z`.
fn circle(n: usize, r: f64, z: f64) -> Vec<[f64; 3]> {
    (0..n)
        .map(|i| {
            let t = 2.0 * PI * i as f64 / n as f64;
            [r * t.cos(), r * t.sin(), z]
        })
        .collect()
}

/// The summary of `soapfilm solve FILE ARGS --json`, which must succeed and meet its stop
/// criterion (these tests are about the meshes: a run that met it only after the
/// normal-only fallback counts; `honest_results.rs` tests what `converged` says).
fn solve(file: &Path, args: &[&str]) -> serde_json::Value {
    let mut all = vec!["solve", file.to_str().unwrap(), "--json"];
    all.extend_from_slice(args);
    let out = run(&all);
    assert!(
        out.status.success(),
        "solve {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(v["criterion"]["met"], true, "{args:?}: {v}");
    v
}

/// `soapfilm ARGS` exits 3 with one line of stderr holding every one of `want`.
fn assert_refused(args: &[&str], want: &[&str]) {
    let out = run(args);
    assert_eq!(out.status.code(), Some(3), "{args:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    for w in want {
        assert!(err.contains(w), "{args:?}: {err}");
    }
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
}

/// Interior max |H| at least `fraction` of the boundary's size from every fixed point.
fn max_h_at(summary: &serde_json::Value, fraction: f64) -> f64 {
    summary["max_abs_h_by_distance"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| (e[0].as_f64().unwrap() - fraction).abs() < 1e-12)
        .map(|e| e[1].as_f64().unwrap())
        .unwrap()
}

/// The area a closed uniform cubic B-spline with control points `p` (in the plane z = 0)
/// encloses: Green's theorem, `1/2 \oint (x dy - y dx)`, each segment integrated exactly
/// (the integrand is a polynomial of degree 5: 3-point Gauss-Legendre).
fn spline_area(p: &[[f64; 3]]) -> f64 {
    let n = p.len();
    let basis = |t: f64| {
        let s = 1.0 - t;
        [
            s * s * s / 6.0,
            (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0,
            (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0,
            t * t * t / 6.0,
        ]
    };
    let deriv = |t: f64| {
        let s = 1.0 - t;
        [
            -s * s / 2.0,
            (3.0 * t * t - 4.0 * t) / 2.0,
            (-3.0 * t * t + 2.0 * t + 1.0) / 2.0,
            t * t / 2.0,
        ]
    };
    let g = (0.6f64).sqrt();
    let nodes = [
        (0.5 - 0.5 * g, 5.0 / 18.0),
        (0.5, 8.0 / 18.0),
        (0.5 + 0.5 * g, 5.0 / 18.0),
    ];
    let mut area = 0.0;
    for i in 0..n {
        for &(t, w) in &nodes {
            let (b, d) = (basis(t), deriv(t));
            let (mut x, mut y, mut dx, mut dy) = (0.0, 0.0, 0.0, 0.0);
            for k in 0..4 {
                let q = p[(i + k) % n];
                x += b[k] * q[0];
                y += b[k] * q[1];
                dx += d[k] * q[0];
                dy += d[k] * q[1];
            }
            area += 0.5 * w * (x * dy - y * dx);
        }
    }
    area
}

/// Two coaxial rings of 48 and 32 points (radii 1 and 0.7, 0.7 apart), as the boundary
/// curve's points (`--points on-curve`): the surface is the stable catenoid through both
/// circles, `r = a cosh((z - z0) / a)` with `a = 0.69635`, `z0 = 0.27873`, of area
/// `pi a^2 [u + sinh u cosh u]` between the rings' `u = (z - z0) / a`. The mesh between
/// unequal loops has no irregular interior vertex, so curvature converges with the level.
#[test]
fn unequal_coaxial_rings_span_the_catenoid() {
    let (a, z0) = (0.696_349_440_476_878_3_f64, 0.278_728_026_774_776_15_f64);
    let u = |z: f64| (z - z0) / a;
    let prim = |u: f64| u + u.sinh() * u.cosh();
    let exact = PI * a * a * (prim(u(0.35)) - prim(u(-0.35)));
    assert!((exact - 3.943_091_618_166_676).abs() < 1e-12);
    for (name, loops) in [
        (
            "large-first.obj",
            [circle(48, 1.0, -0.35), circle(32, 0.7, 0.35)],
        ),
        (
            "small-first.obj",
            [circle(32, 0.7, 0.35), circle(48, 1.0, -0.35)],
        ),
    ] {
        let file = loops_file(name, &loops);
        let mut h = vec![];
        for level in ["1", "2"] {
            let s = solve(&file, &["--points", "on-curve", "--level", level]);
            let area = s["area"].as_f64().unwrap();
            // The boundary is a spline through points of the circles, not the circles:
            // about 1e-6 of the area at this spacing.
            assert!(
                (area - exact).abs() < 3e-6 * exact,
                "{name}, level {level}: area {area}, the catenoid's {exact}"
            );
            h.push(max_h_at(&s, 0.1));
        }
        // Measured 0.135 and 0.039 (and 0.0095 at level 3).
        assert!(h[1] < h[0] / 3.0, "{name}: interior max |H| {h:?}");
    }
}

/// A flat washer between rings of 64 and 24 control points: the surface stays in the
/// plane, and its area converges to the area between the two boundary splines (Green's
/// theorem on the splines, independently of the mesh) as fast as the area quadrature's
/// error falls (measured 1.2e-6, 8.4e-8 and 8.0e-9 of it at levels 0, 1, 2).
#[test]
fn planar_unequal_annulus_is_the_region_between_its_splines() {
    let outer = circle(64, 1.0, 0.0);
    let inner = circle(24, 0.35, 0.0);
    let exact = spline_area(&outer) - spline_area(&inner);
    let file = loops_file("washer.obj", &[outer, inner]);
    let mut errors = vec![];
    for level in ["0", "1", "2"] {
        let s = solve(&file, &["--level", level]);
        errors.push((s["area"].as_f64().unwrap() - exact).abs() / exact);
        assert_eq!(s["max_abs_h"].as_f64().unwrap(), 0.0, "level {level}: {s}");
    }
    assert!(
        errors[1] < errors[0] / 8.0,
        "relative area errors {errors:?}"
    );
    assert!(
        errors[2] < errors[1] / 8.0,
        "relative area errors {errors:?}"
    );
    assert!(errors[2] < 2e-8, "relative area errors {errors:?}");
}

/// Loops whose difference no strip count near the loops' distance shares (33 and 32
/// points, far apart) still solve: one growing strip beside the smaller loop.
#[test]
fn nearly_equal_loops_solve() {
    let file = loops_file("near.obj", &[circle(33, 1.0, -0.4), circle(32, 1.0, 0.4)]);
    let s = solve(&file, &["--level", "1"]);
    assert!(s["area"].as_f64().unwrap() > 0.0);
}

/// A polygon of `corners` corners on the unit circle, 8 control intervals a side: the
/// corners at heights `0.3 cos 2 theta`, straight sides (so four or more corners make a
/// skew polygon); three corners get sides bowed out of their plane instead.
fn polygon(corners: usize) -> Vec<[f64; 3]> {
    let c: Vec<[f64; 3]> = (0..corners)
        .map(|i| {
            let t = 2.0 * PI * i as f64 / corners as f64;
            [t.cos(), t.sin(), 0.3 * (2.0 * t).cos()]
        })
        .collect();
    let bumps = [0.35, -0.2, 0.1];
    let mut pts = vec![];
    for i in 0..corners {
        let (a, b) = (c[i], c[(i + 1) % corners]);
        for j in 0..8 {
            let t = j as f64 / 8.0;
            let bump = if corners == 3 {
                bumps[i] * (PI * t).sin()
            } else {
                0.0
            };
            pts.push([
                a[0] + (b[0] - a[0]) * t,
                a[1] + (b[1] - a[1]) * t,
                a[2] + (b[2] - a[2]) * t + bump,
            ]);
        }
    }
    pts
}

/// The valences of an OBJ control mesh's interior vertices (those on no edge with only one
/// face), by vertex number.
fn interior_valences(obj: &str) -> Vec<(usize, usize)> {
    let nv = obj.lines().filter(|l| l.starts_with("v ")).count();
    let mut faces = vec![0; nv];
    let mut edges = std::collections::HashMap::new();
    for l in obj.lines().filter(|l| l.starts_with("f ")) {
        let f: Vec<usize> = l
            .split_whitespace()
            .skip(1)
            .map(|t| t.split('/').next().unwrap().parse::<usize>().unwrap() - 1)
            .collect();
        for k in 0..f.len() {
            faces[f[k]] += 1;
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let mut boundary = vec![false; nv];
    for (&(a, b), &uses) in &edges {
        if uses == 1 {
            boundary[a] = true;
            boundary[b] = true;
        }
    }
    (0..nv)
        .filter(|&v| !boundary[v])
        .map(|v| (v, faces[v]))
        .collect()
}

/// Polygons of 3 to 6 corners: every interior control vertex is regular (for 4 and 5
/// corners the disk is a convex piece of the lattice, the sector disk's centre would have
/// valence 4 or 5), and interior max |H| at 20 % of the boundary's size from the fixed
/// points falls at least fourfold from level 1 to level 3 (measured 15, 1300, 91 and 19
/// times; with the 4- and 5-sector disks 1.1 and 1.0 times).
#[test]
fn polygons_have_regular_interiors_and_converging_curvature() {
    for corners in 3..=6 {
        let pts = polygon(corners);
        let n = pts.len();
        let file = loops_file(&format!("polygon-{corners}.obj"), &[pts]);
        let control = scratch("any-boundary").join(format!("polygon-{corners}-control.obj"));
        let mut h = vec![];
        for level in ["1", "3"] {
            let mut args = vec!["--level", level];
            if level == "1" {
                args.extend(["--control-mesh", control.to_str().unwrap()]);
            }
            let s = solve(&file, &args);
            assert_eq!(s["extraordinary_vertices"]["interior"], 0, "{corners}: {s}");
            let made = s["initial_mesh"].as_str().unwrap();
            assert!(made.contains("every interior vertex regular"), "{made}");
            h.push(max_h_at(&s, 0.2));
        }
        // The control mesh written at level 1 is the initial mesh refined once: its
        // interior vertices are regular if the initial mesh's are.
        let interior = interior_valences(&std::fs::read_to_string(&control).unwrap());
        assert!(
            interior.len() > n,
            "{corners} corners: {} interior",
            interior.len()
        );
        let irregular: Vec<_> = interior.iter().filter(|v| v.1 != 6).collect();
        assert!(
            irregular.is_empty(),
            "{corners} corners: irregular {irregular:?}"
        );
        assert!(h[1] < h[0] / 4.0, "{corners} corners: max |H| {h:?}");
    }
}

/// With the 4-sector disk the summary says why the centre is irregular, and that the
/// interior max |H| sits next to it.
#[test]
fn the_summary_names_an_irregular_centre_next_to_the_maximum() {
    let file = loops_file("polygon-4-sectors.obj", &[polygon(4)]);
    let s = solve(&file, &["--disk", "sectors", "--level", "1"]);
    let made = s["initial_mesh"].as_str().unwrap();
    assert!(made.contains("its centre has valence 4"), "{made}");
    assert!(made.contains("--disk sectors"), "{made}");
    assert_eq!(s["extraordinary_vertices"]["interior"], 1, "{s}");
    let near = &s["max_abs_h_interior_nearest_extraordinary"];
    assert_eq!(near["valence"], 4, "{s}");
    assert_eq!(near["boundary"], false, "{s}");
    assert_eq!(near["next_to"], true, "{s}");
}

/// `n` points on the circle of radius `r` about `(x, y)` at heights `0.1 (x^2 - y^2)`,
/// counter-clockwise (or clockwise with `reversed`).
fn saddle_circle(n: usize, r: f64, x: f64, y: f64, reversed: bool) -> Vec<[f64; 3]> {
    let mut pts: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let t = 2.0 * PI * i as f64 / n as f64;
            let (px, py) = (x + r * t.cos(), y + r * t.sin());
            [px, py, 0.1 * (px * px - py * py)]
        })
        .collect();
    if reversed {
        pts.reverse();
    }
    pts
}

/// Three loops are an outer loop around two holes (whatever the loops' order and
/// direction): every interior vertex regular, and interior max |H| at 10 % of the
/// boundary's size from the fixed points falls with the level (measured on the square
/// roof 1.5e-2, 4.6e-3, 2.3e-4 at levels 1 to 3).
#[test]
fn an_outer_loop_around_holes_is_spanned() {
    let roof = common::data("roof-two-skylights.obj");
    let mut h = vec![];
    for level in ["1", "3"] {
        let s = solve(&roof, &["--level", level]);
        let made = s["initial_mesh"].as_str().unwrap();
        assert!(
            made.contains("lattice region: loop 1 around 2 holes"),
            "{made}"
        );
        assert_eq!(s["extraordinary_vertices"]["interior"], 0, "{s}");
        h.push(max_h_at(&s, 0.1));
    }
    assert!(h[1] < h[0] / 4.0, "roof: max |H| {h:?}");
    // A hole first and clockwise, the outer loop second: the same surface as in order.
    let (outer, left, right) = (
        saddle_circle(60, 3.0, 0.0, 0.0, false),
        saddle_circle(12, 0.6, -1.3, 0.0, false),
        saddle_circle(12, 0.6, 1.3, 0.2, false),
    );
    let in_order = loops_file(
        "skylights.obj",
        &[outer.clone(), left.clone(), right.clone()],
    );
    let mixed = loops_file(
        "skylights-mixed.obj",
        &[saddle_circle(12, 0.6, -1.3, 0.0, true), outer, right],
    );
    let a = solve(&in_order, &["--level", "1"]);
    let b = solve(&mixed, &["--level", "1"]);
    let (a, b) = (a["area"].as_f64().unwrap(), b["area"].as_f64().unwrap());
    assert!((a - b).abs() < 1e-9 * a, "areas {a} and {b}");
}

/// Loops no outer-loop-around-holes surface fits get one line naming the loops.
#[test]
fn loops_that_overlap_or_fold_are_refused_by_name() {
    let outer = saddle_circle(60, 3.0, 0.0, 0.0, false);
    let cases = [
        (
            "overlapping.obj",
            vec![
                outer.clone(),
                saddle_circle(12, 0.6, -0.4, 0.0, false),
                saddle_circle(12, 0.6, 0.4, 0.0, false),
            ],
            "loops 2 and 3: holes must lie apart from each other",
        ),
        (
            "outside.obj",
            vec![
                outer.clone(),
                saddle_circle(12, 0.6, -1.3, 0.0, false),
                saddle_circle(12, 0.6, 2.9, 0.0, false),
            ],
            "loop 3: a hole must lie inside the outer loop",
        ),
    ];
    for (name, loops, want) in cases {
        let file = loops_file(name, &loops);
        assert_refused(
            &["solve", file.to_str().unwrap(), "-o", "/dev/null/x.obj"],
            &[want, "give an initial control mesh"],
        );
    }
}

/// `--outer-loop N` names the outer loop: the default's own loop builds the default's
/// surface, a hole named as the outer loop is refused naming it, and a number that names
/// no loop, or a file of fewer than three loops, gets one line saying so.
#[test]
fn the_outer_loop_can_be_named() {
    let roof = common::data("roof-two-skylights.obj");
    let roof = roof.to_str().unwrap();
    let default = solve(Path::new(roof), &[]);
    let named = solve(Path::new(roof), &["--outer-loop", "1"]);
    assert_eq!(default["positions_hash"], named["positions_hash"]);
    let rings = common::data("rings-48-32.obj");
    let cases = [
        (
            roof,
            "2",
            "3 boundary loops, spanned as loop 2 around the others as holes: loop 1: a hole must lie inside the outer loop",
        ),
        (roof, "4", "--outer-loop 4 names no loop; the file has 3"),
        (
            rings.to_str().unwrap(),
            "1",
            "--outer-loop chooses among three or more loops; the file has 2",
        ),
    ];
    for (file, n, want) in cases {
        assert_refused(
            &["solve", file, "--outer-loop", n, "-o", "/dev/null/x.obj"],
            &[want],
        );
    }
}

/// A knotted loop (a trefoil crosses itself in every projection) and two linked rings
/// (no disk or annulus of ours spans them without passing through itself) are refused in
/// one line that says to give a control mesh, and nothing is written. (Unlinked pairs,
/// the coaxial rings above, pass the same check.)
#[test]
fn knotted_and_linked_loops_are_refused() {
    let trefoil: Vec<[f64; 3]> = (0..90)
        .map(|i| {
            let t = 2.0 * PI * i as f64 / 90.0;
            [
                t.sin() + 2.0 * (2.0 * t).sin(),
                t.cos() - 2.0 * (2.0 * t).cos(),
                -(3.0 * t).sin(),
            ]
        })
        .collect();
    let ring = circle(48, 1.0, 0.0);
    // Through the first ring's disk, in the plane y = 0.
    let through: Vec<[f64; 3]> = ring.iter().map(|p| [1.0 + p[0], 0.0, p[1]]).collect();
    let cases = [
        (
            "trefoil.obj",
            vec![trefoil],
            "boundary loop 1 crosses itself",
        ),
        (
            "linked.obj",
            vec![ring, through],
            "the two boundary loops are linked (linking number",
        ),
    ];
    let dir = scratch("any-boundary-refused");
    for (name, loops, want) in cases {
        let file = loops_file(name, &loops);
        let out_file = dir.join(format!("{name}.out.obj"));
        assert_refused(
            &[
                "solve",
                file.to_str().unwrap(),
                "-o",
                out_file.to_str().unwrap(),
            ],
            &[want, "give an initial control mesh"],
        );
        assert!(!out_file.exists(), "{name}: wrote {}", out_file.display());
    }
}

/// The rectangle `[-w, w] x [-h, h]` about `(cx, cy)` turned by `turn` degrees, `nx` and
/// `ny` intervals a side, counter-clockwise, at heights `z(x, y)`.
fn rectangle(
    (w, h, nx, ny): (f64, f64, usize, usize),
    (cx, cy, turn): (f64, f64, f64),
    z: impl Fn(f64, f64) -> f64,
) -> Vec<[f64; 3]> {
    let corners = [[-w, -h], [w, -h], [w, h], [-w, h]];
    let (c, s) = (turn.to_radians().cos(), turn.to_radians().sin());
    let mut p = vec![];
    for k in 0..4 {
        let (a, b) = (corners[k], corners[(k + 1) % 4]);
        let n = if k % 2 == 0 { nx } else { ny };
        for i in 0..n {
            let t = i as f64 / n as f64;
            let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            let (x, y) = (cx + c * x - s * y, cy + s * x + c * y);
            p.push([x, y, z(x, y)]);
        }
    }
    p
}

/// An outer loop coarser than its holes (issue 22): a 3 x 2 rectangle of 40 points
/// (spacing 0.25) around two squares of side 0.6 of 32 points (0.075) was refused ("a hole
/// must lie inside the outer loop, a lattice row from it"); its loops are now refined
/// exactly (knots split in 3: 120 points) to about the holes' spacing. Planar, the
/// surface is the region: area 5.28 to the quadrature's error at the corners (measured
/// 5.2800022; the rectangle alone spans 5.9999976 for 6), max |H| 0; so with the outer
/// loop of 16 points, holes of unequal counts, turned 30 degrees (5.28000, smoothed:
/// [`turned_holes_do_not_fold`]) or 0.15 from the outer loop. Smooth loops (an ellipse of 24 points around circles of 32 and 40)
/// give the area between their splines to 1.4e-6. Lifted (heights 0.1 x y outside, 0.2 on
/// the holes) it converges, interior max |H| at 10 % 0.113 (0.082 for the same curves at
/// matched spacing).
#[test]
fn holes_of_any_spacing_are_spanned() {
    let flat = |_: f64, _: f64| 0.0;
    let square = |n: usize, (cx, cy, turn): (f64, f64, f64), z: f64| {
        rectangle((0.3, 0.3, n, n), (cx, cy, turn), move |_, _| z)
    };
    let (left, right) = ((-0.75, 0.0, 0.0), (0.75, 0.0, 0.0));
    let cases = [
        (
            "fine-holes.obj",
            (12, 8),
            [(8, left), (8, right)],
            "loop 1 from 40 to 120 points",
        ),
        (
            "coarse-outer.obj",
            (4, 4),
            [(8, left), (8, right)],
            "loop 1 from 16 to 128 points",
        ),
        (
            "unequal-holes.obj",
            (12, 8),
            [(8, left), (5, right)],
            "loop 1 from 40 to 120 points, loop 3 from 20 to 40 points",
        ),
        (
            "turned-holes.obj",
            (12, 8),
            [(8, (-0.75, 0.0, 30.0)), (8, (0.75, 0.0, 30.0))],
            "loop 1 from 40 to 120 points",
        ),
        (
            "near-holes.obj",
            (12, 8),
            [(8, (-0.75, -0.25, 0.0)), (8, (1.05, 0.55, 0.0))],
            "loop 1 from 40 to 120 points",
        ),
    ];
    for (name, (nx, ny), holes, refined) in cases {
        let loops = [
            rectangle((1.5, 1.0, nx, ny), (0.0, 0.0, 0.0), flat),
            square(holes[0].0, holes[0].1, 0.0),
            square(holes[1].0, holes[1].1, 0.0),
        ];
        let s = solve(&loops_file(name, &loops), &[]);
        let made = s["initial_mesh"].as_str().unwrap();
        assert!(made.contains(refined), "{name}: {made}");
        assert_eq!(s["extraordinary_vertices"]["interior"], 0, "{name}: {s}");
        let area = s["area"].as_f64().unwrap();
        assert!((area - 5.28).abs() < 1e-3, "{name}: area {area}");
        assert!(s["max_abs_h"].as_f64().unwrap() < 1e-9, "{name}: {s}");
    }
    // Smooth loops: the region between the splines, the outer one refined 24 -> 168.
    let ellipse = |n: usize, cx: f64, rx: f64, ry: f64| -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let t = 2.0 * PI * i as f64 / n as f64;
                [cx + rx * t.cos(), ry * t.sin(), 0.0]
            })
            .collect()
    };
    let loops = [
        ellipse(24, 0.0, 1.5, 1.0),
        ellipse(32, -0.7, 0.3, 0.3),
        ellipse(40, 0.7, 0.3, 0.3),
    ];
    let s = solve(&loops_file("smooth-holes.obj", &loops), &[]);
    let made = s["initial_mesh"].as_str().unwrap();
    assert!(made.contains("loop 1 from 24 to 168 points"), "{made}");
    let want = spline_area(&loops[0]) - spline_area(&loops[1]) - spline_area(&loops[2]);
    let area = s["area"].as_f64().unwrap();
    assert!(
        (area - want).abs() < 3e-6,
        "area {area}, between the splines {want}"
    );
    // Lifted: a saddle outside, the holes at 0.2.
    let loops = [
        rectangle((1.5, 1.0, 12, 8), (0.0, 0.0, 0.0), |x, y| 0.1 * x * y),
        square(8, left, 0.2),
        square(8, right, 0.2),
    ];
    let s = solve(&loops_file("lifted-holes.obj", &loops), &[]);
    let h = max_h_at(&s, 0.1);
    assert!(h < 0.2, "lifted: interior max |H| {h}: {s}");
}

/// Square holes turned against the lattice: the lattice region's harmonic interior
/// crowded the vertices next to their corners, and the limit surface folded (turned 30
/// degrees: 6 grid triangles in 4 faces, exit 4, area 5.28054 after the flow). Such meshes
/// are now smoothed until their limit does not fold; planar, the film is the region to
/// the quadrature's error, at levels 0 and 1.
#[test]
fn turned_holes_do_not_fold() {
    let flat = |_: f64, _: f64| 0.0;
    for turn in [30.0, 10.0, 15.0] {
        let loops = [
            rectangle((1.5, 1.0, 12, 8), (0.0, 0.0, 0.0), flat),
            rectangle((0.3, 0.3, 8, 8), (-0.75, 0.0, turn), flat),
            rectangle((0.3, 0.3, 8, 8), (0.75, 0.0, turn), flat),
        ];
        let file = loops_file(&format!("turned-{turn}.obj"), &loops);
        for level in ["0", "1"] {
            let s = solve(&file, &["--level", level]);
            assert_eq!(
                s["checks"]["passed"], true,
                "turned {turn}, level {level}: {s}"
            );
            let area = s["area"].as_f64().unwrap();
            assert!(
                (area - 5.28).abs() < 1e-5,
                "turned {turn}, level {level}: area {area}"
            );
        }
    }
}

/// Turned holes in a coarse outer loop (4 points a side): no lattice fits the loops
/// refined to the holes' spacing, but one fits with the outer loop alone refined (or every
/// loop): refused before, now spanned.
#[test]
fn turned_holes_in_a_coarse_outer_loop_are_spanned() {
    let flat = |_: f64, _: f64| 0.0;
    for (turn, n1, n2) in [(20.0, 4, 6), (35.0, 4, 6), (45.0, 4, 6)] {
        let loops = [
            rectangle((1.5, 1.0, 4, 4), (0.0, 0.0, 0.0), flat),
            rectangle((0.3, 0.3, n1, n1), (-0.75, 0.0, turn), flat),
            rectangle((0.3, 0.3, n2, n2), (0.75, 0.0, turn), flat),
        ];
        let file = loops_file(&format!("coarse-turned-{turn}.obj"), &loops);
        for level in ["0", "1"] {
            let s = solve(&file, &["--level", level]);
            assert_eq!(
                s["checks"]["passed"], true,
                "turned {turn}, level {level}: {s}"
            );
            let area = s["area"].as_f64().unwrap();
            assert!(
                (area - 5.28).abs() < 1e-5,
                "turned {turn}, level {level}: area {area}"
            );
        }
    }
}

/// A hole outside the outer loop or across it, or holes across each other, get one line
/// naming the loop and why.
#[test]
fn holes_outside_or_across_the_outer_loop_are_refused() {
    let flat = |_: f64, _: f64| 0.0;
    let outer = rectangle((1.5, 1.0, 12, 8), (0.0, 0.0, 0.0), flat);
    let square = |cx: f64, cy: f64| rectangle((0.3, 0.3, 8, 8), (cx, cy, 0.0), flat);
    let cases = [
        (
            "hole-outside.obj",
            square(2.5, 0.0),
            "loop 3: a hole must lie inside the outer loop, and it lies outside loop 1",
        ),
        (
            "hole-across.obj",
            square(1.5, 0.0),
            "loop 3: a hole must lie inside the outer loop, and it crosses loop 1",
        ),
        (
            "holes-across.obj",
            square(-0.2, 0.0),
            "loops 2 and 3: holes must lie apart from each other, and these cross",
        ),
    ];
    for (name, hole, want) in cases {
        let file = loops_file(name, &[outer.clone(), square(-0.75, 0.0), hole]);
        assert_refused(
            &["solve", file.to_str().unwrap(), "-o", "/dev/null/x.obj"],
            &[want, "give an initial control mesh"],
        );
    }
}

/// `--corner` and `--corner-angle` number the vertices as the loops give them, also when
/// a region refines the loops: the rectangle's and squares' corners named on the command
/// line with `--kink 0` give the surface the kinks give (the same positions hash), and
/// the refinement keeps them as it keeps the file's.
#[test]
fn command_line_corners_follow_refined_loops() {
    let flat = |_: f64, _: f64| 0.0;
    let square = |cx: f64| rectangle((0.3, 0.3, 8, 8), (cx, 0.0, 0.0), flat);
    let file = loops_file(
        "corners-refined.obj",
        &[
            rectangle((1.5, 1.0, 12, 8), (0.0, 0.0, 0.0), flat),
            square(-0.75),
            square(0.75),
        ],
    );
    let corners: Vec<String> = [0, 12, 20, 32, 40, 48, 56, 64, 72, 80, 88, 96]
        .iter()
        .map(|k| k.to_string())
        .collect();
    let corners = corners.join(",");
    let kinks = solve(&file, &["--corner-angle", "0:80"]);
    let named = solve(
        &file,
        &[
            "--kink",
            "0",
            "--corner",
            &corners,
            "--corner-angle",
            "0:80",
        ],
    );
    assert!(
        kinks["initial_mesh"]
            .as_str()
            .unwrap()
            .contains("loop 1 from 40 to 120 points"),
        "{kinks}"
    );
    assert!(kinks["positions_hash"].is_string(), "{kinks}");
    assert_eq!(kinks["positions_hash"], named["positions_hash"]);
    assert_eq!(kinks["area"], named["area"]);
}
