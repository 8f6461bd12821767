//! Boundary fitting on real control meshes: points sampled on analytic curves are fitted
//! (`soapfilm_core::fit`), a disk is spanned over the fitted control polygon, and the
//! mesh's exact limit boundary (`vertex_limit`, `evaluate`) must pass through the points
//! and converge to the curve at fourth order; bad inputs are errors.

use soapfilm_core::boundary::{disk, disk_size};
use soapfilm_core::fit::{fit_closed, fit_loop, fit_open, work_len, FitError};
use soapfilm_core::mesh::TagOptions;
use soapfilm_core::{evaluate, vertex_limit, ControlMesh, Scalar};
use soapfilm_tests::{MeshData, Store};
use std::f64::consts::PI;

type Curve = fn(f64) -> [f64; 3];

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn circle(t: f64) -> [f64; 3] {
    let a = 2.0 * PI * t;
    [1.5 * a.cos(), 1.5 * a.sin(), 0.0]
}

fn ellipse(t: f64) -> [f64; 3] {
    let a = 2.0 * PI * t;
    [2.0 * a.cos(), 0.8 * a.sin(), 0.3]
}

/// A non-planar closed curve: a wavy ring with a saddle.
fn saddle_ring(t: f64) -> [f64; 3] {
    let a = 2.0 * PI * t;
    let r = 1.0 + 0.2 * (3.0 * a).cos();
    [
        r * a.cos(),
        r * a.sin(),
        0.4 * (2.0 * a).sin() + 0.1 * (3.0 * a).cos(),
    ]
}

/// Corners of the square pillow loops, at `t = 0, 1/4, 1/2, 3/4`.
const SQUARE: [[f64; 3]; 4] = [
    [1.0, -1.0, 0.0],
    [1.0, 1.0, 0.0],
    [-1.0, 1.0, 0.0],
    [-1.0, -1.0, 0.0],
];

/// A loop of four curved sides between the corners of [`SQUARE`]: side `k` runs from
/// corner `k` to corner `k + 1` with bulge `b(s)` outward and `w(s)` in height.
fn pillow(t: f64, b: fn(f64) -> f64, w: fn(f64) -> f64) -> [f64; 3] {
    let t = t.rem_euclid(1.0) * 4.0;
    let k = (t.floor() as usize).min(3);
    let s = t - k as f64;
    let (p, q) = (SQUARE[k], SQUARE[(k + 1) % 4]);
    let out = [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0];
    [
        p[0] + s * (q[0] - p[0]) + b(s) * out[0],
        p[1] + s * (q[1] - p[1]) + b(s) * out[1],
        w(s),
    ]
}

/// Sides whose second derivative vanishes at the corners (`sin(pi s)`, `sin(2 pi s)`).
fn pillow_flat_ends(t: f64) -> [f64; 3] {
    pillow(t, |s| 0.2 * (PI * s).sin(), |s| 0.15 * (2.0 * PI * s).sin())
}

/// Sides curved at the corners: the scheme's natural end condition cannot follow them.
fn pillow_curved_ends(t: f64) -> [f64; 3] {
    pillow(
        t,
        |s| 0.2 * (PI * s).sin() * s.exp(),
        |s| 0.1 * s * (1.0 - s),
    )
}

/// What a fitted boundary achieves on a real mesh.
#[derive(Debug)]
struct Report {
    /// Largest distance of the limit at a boundary control vertex to its point
    /// (`vertex_limit` and `evaluate` at the edge's ends).
    at_points: f64,
    /// Largest distance of the limit at boundary edge midpoints to the curve at the
    /// midpoint parameter, over edges not touching a corner.
    midpoints_inner: f64,
    /// The same over edges touching a corner.
    midpoints_at_corners: f64,
}

/// Samples `curve` at `t = i / n`, fits the loop (corners at `corners`), spans it with
/// the core's disk and measures its limit boundary.
fn fitted_boundary<T: Scalar>(curve: Curve, n: usize, corners: &[u32]) -> Report {
    let points: Vec<[T; 3]> = (0..n)
        .map(|i| curve(i as f64 / n as f64).map(T::from_f64))
        .collect();
    let mut control = vec![[T::ZERO; 3]; n];
    let mut work = vec![T::ZERO; work_len(n)];
    fit_loop(&points, corners, &mut control, &mut work).unwrap();
    let (nv, nf) = disk_size(n);
    let mut p = vec![[T::ZERO; 3]; nv];
    let mut f = vec![[0u32; 3]; nf];
    let built = disk(&control, &mut p, &mut f).unwrap();
    let data = MeshData {
        positions: p[..built.vertices]
            .iter()
            .map(|q| q.map(|c| c.to_f64()))
            .collect(),
        faces: f[..built.faces].to_vec(),
    };
    let mut store = Store::<T>::new(&data);
    let mesh = store
        .mesh(&TagOptions {
            corners,
            ..Default::default()
        })
        .unwrap();
    measure(&mesh, curve, n, corners)
}

/// The face and the `(u, v)` of the start, end and middle of boundary edge `a -> b`.
fn edge_points<T: Scalar>(mesh: &ControlMesh<'_, T>, a: u32, b: u32) -> (usize, [[f64; 2]; 3]) {
    let h = mesh.find_half_edge(a, b).expect("boundary edge");
    let corner_uv = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let slot = (h % 3) as usize;
    let (mut s, mut e) = (corner_uv[slot], corner_uv[(slot + 1) % 3]);
    if mesh.origin(h) != a {
        std::mem::swap(&mut s, &mut e);
    }
    let m = [(s[0] + e[0]) / 2.0, (s[1] + e[1]) / 2.0];
    ((h / 3) as usize, [s, e, m])
}

fn measure<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    curve: Curve,
    n: usize,
    corners: &[u32],
) -> Report {
    let mut r = Report {
        at_points: 0.0,
        midpoints_inner: 0.0,
        midpoints_at_corners: 0.0,
    };
    let f64p = |p: [T; 3]| p.map(|c| c.to_f64());
    for i in 0..n {
        let (a, b) = (i as u32, ((i + 1) % n) as u32);
        let c = curve(i as f64 / n as f64);
        let (v, _) = vertex_limit(mesh, a).unwrap();
        r.at_points = r.at_points.max(dist(f64p(v), c));
        let (face, [s, e, m]) = edge_points(mesh, a, b);
        let at = |uv: [f64; 2]| {
            f64p(
                evaluate(mesh, face, T::from_f64(uv[0]), T::from_f64(uv[1]))
                    .unwrap()
                    .position,
            )
        };
        r.at_points = r.at_points.max(dist(at(s), c));
        r.at_points = r
            .at_points
            .max(dist(at(e), curve(((i + 1) % n) as f64 / n as f64)));
        let err = dist(at(m), curve((i as f64 + 0.5) / n as f64));
        if corners.contains(&a) || corners.contains(&b) {
            r.midpoints_at_corners = r.midpoints_at_corners.max(err);
        } else {
            r.midpoints_inner = r.midpoints_inner.max(err);
        }
    }
    r
}

/// Fitted boundaries at `n`, `2 n`, `4 n` points; each must pass through its points to
/// `1e-12`. Returns the reports.
fn sweep(curve: Curve, n: usize, corners: fn(usize) -> Vec<u32>) -> [Report; 3] {
    [n, 2 * n, 4 * n].map(|m| {
        let r = fitted_boundary::<f64>(curve, m, &corners(m));
        assert!(r.at_points < 1e-12, "{m} points: {r:?}");
        r
    })
}

/// Asserts that each refinement of the sampling divides the error by a factor in
/// `[lo, hi]`.
fn assert_order(name: &str, errors: [f64; 3], lo: f64, hi: f64) {
    for k in 0..2 {
        let ratio = errors[k] / errors[k + 1];
        assert!(
            (lo..=hi).contains(&ratio),
            "{name}: errors {errors:?}, ratio {ratio} not in [{lo}, {hi}]"
        );
    }
}

fn no_corners(_: usize) -> Vec<u32> {
    vec![]
}

fn four_corners(n: usize) -> Vec<u32> {
    (0..4).map(|k| (k * n / 4) as u32).collect()
}

#[test]
fn closed_curves_are_interpolated_and_converge_at_fourth_order() {
    for (name, curve) in [
        ("circle", circle as Curve),
        ("ellipse", ellipse),
        ("saddle ring", saddle_ring),
    ] {
        let r = sweep(curve, 32, no_corners);
        let e = r.each_ref().map(|r| r.midpoints_inner);
        eprintln!("{name}: midpoint errors {e:?}");
        assert_order(name, e, 14.0, 18.0);
    }
}

#[test]
fn open_spans_between_corners_are_interpolated() {
    // Sides with zero second derivative at the corners: fourth order inside the spans,
    // and at least that in the intervals next to a corner (measured: ratios 35 and 33).
    let r = sweep(pillow_flat_ends, 32, four_corners);
    let inner = r.each_ref().map(|r| r.midpoints_inner);
    let ends = r.each_ref().map(|r| r.midpoints_at_corners);
    eprintln!("flat ends: inner {inner:?}, at corners {ends:?}");
    assert_order("flat ends, inner", inner, 14.0, 18.0);
    assert_order("flat ends, at corners", ends, 14.0, 64.0);
    // Sides curved at the corners: fourth order inside a span, but second order in the
    // intervals next to a corner, where the limit's second derivative is zero (the
    // scheme's natural end condition, which the fit must honour to interpolate).
    let r = sweep(pillow_curved_ends, 32, four_corners);
    let ends = r.each_ref().map(|r| r.midpoints_at_corners);
    eprintln!("curved ends: at corners {ends:?}");
    assert_order("curved ends, at corners", ends, 3.5, 4.5);
}

#[test]
fn inner_midpoints_of_curved_spans_converge_at_fourth_order() {
    // Away from the corners the end effect decays like (2 - sqrt 3)^k with the distance
    // k in intervals: measure the middle half of each span only, on samplings fine
    // enough for that decay to be below the h^4 error.
    let errors = [96usize, 192, 384].map(|n| {
        let points: Vec<[f64; 3]> = (0..n)
            .map(|i| pillow_curved_ends(i as f64 / n as f64))
            .collect();
        let mut control = vec![[0.0; 3]; n];
        let mut work = vec![0.0; work_len(n)];
        fit_loop(&points, &four_corners(n), &mut control, &mut work).unwrap();
        let (nv, nf) = disk_size(n);
        let mut p = vec![[0.0; 3]; nv];
        let mut f = vec![[0u32; 3]; nf];
        let b = disk(&control, &mut p, &mut f).unwrap();
        let data = MeshData {
            positions: p[..b.vertices].to_vec(),
            faces: f[..b.faces].to_vec(),
        };
        let mut store = Store::<f64>::new(&data);
        let corners = four_corners(n);
        let mesh = store
            .mesh(&TagOptions {
                corners: &corners,
                ..Default::default()
            })
            .unwrap();
        let side = n / 4;
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let k = i % side;
            if k < side / 4 || k >= side - side / 4 {
                continue;
            }
            let (face, [_, _, m]) = edge_points(&mesh, i as u32, ((i + 1) % n) as u32);
            let lp = evaluate(&mesh, face, m[0], m[1]).unwrap();
            worst = worst.max(dist(
                lp.position,
                pillow_curved_ends((i as f64 + 0.5) / n as f64),
            ));
        }
        worst
    });
    eprintln!("curved ends, middle half of the spans: {errors:?}");
    // Measured: ratios 20.2 (the end effect still shows at 96 points) and 15.8.
    assert_order("curved ends, middle half", errors, 14.0, 22.0);
}

#[test]
fn f32_fits_pass_through_their_points_to_rounding() {
    let r = fitted_boundary::<f32>(saddle_ring, 48, &[]);
    assert!(r.at_points < 2e-6, "{r:?}");
    let r = fitted_boundary::<f32>(pillow_curved_ends, 48, &four_corners(48));
    assert!(r.at_points < 2e-6, "{r:?}");
}

#[test]
fn bad_points_are_errors() {
    let pts: Vec<[f64; 3]> = (0..8).map(|i| circle(i as f64 / 8.0)).collect();
    let mut control = vec![[0.0; 3]; 8];
    let mut work = vec![0.0; 8];
    assert!(matches!(
        fit_closed(&pts[..2], &mut control),
        Err(FitError::TooFewPoints { needed: 3, .. })
    ));
    assert!(matches!(
        fit_open(&pts[..1], &mut control, &mut work),
        Err(FitError::TooFewPoints { needed: 2, .. })
    ));
    let mut repeated = pts.clone();
    repeated[5] = repeated[4];
    assert_eq!(
        fit_loop(&repeated, &[0, 4], &mut control, &mut work),
        Err(FitError::Repeated { point: 5 })
    );
    let mut closing = pts.clone();
    closing.push(pts[0]);
    let mut control9 = vec![[0.0; 3]; 9];
    assert_eq!(
        fit_closed(&closing, &mut control9),
        Err(FitError::Repeated { point: 0 })
    );
    for bad in [f64::NAN, f64::INFINITY] {
        let mut p = pts.clone();
        p[6][2] = bad;
        assert_eq!(
            fit_loop(&p, &[], &mut control, &mut work),
            Err(FitError::NonFinite { point: 6 })
        );
        assert_eq!(
            fit_open(&p, &mut control, &mut work),
            Err(FitError::NonFinite { point: 6 })
        );
    }
    assert_eq!(
        fit_loop(&pts, &[2, 2], &mut control, &mut work),
        Err(FitError::Corner { corner: 2 })
    );
    assert_eq!(
        fit_loop(&pts, &[9], &mut control, &mut work),
        Err(FitError::Corner { corner: 9 })
    );
    // Errors say what is wrong in words.
    let text = FitError::Repeated { point: 5 }.to_string();
    assert!(text.contains("point 5"), "{text}");
}
