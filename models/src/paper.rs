//! The paper's nine example models (Pan & Xu 2011, Figs 4.1 to 4.3 and Table 4.1): the
//! three analytic minimal surfaces (helicoid, catenoid, Enneper) built in code as control
//! meshes with fitted B-spline boundaries and exact references, and six boundary-only
//! models read from the `data/*.obj` files (written by `data/make_models.py`).
//!
//! Boundary fitting: along a crease chain the limit curve is the uniform cubic B-spline of
//! the control polygon, so the limit at a boundary control vertex `p_i` is
//! `(p_{i-1} + 4 p_i + p_{i+1}) / 6`, and a corner is interpolated. The analytic models
//! place their boundary control points so that these limits are points of the exact
//! boundary curve (one tridiagonal solve per span between corners, a cyclic one for a
//! closed loop). Between control vertices the limit stays within `O(h^4)` of the curve,
//! except next to a corner: there the scheme's end condition (the phantom point
//! `2 p_0 - p_1`) makes the limit's curvature vanish, so a curved span leaves its curve by
//! `O(kappa h^2)` in its first and last intervals (the helicoid's helix arcs on a uniform
//! grid: 4.9e-3 at 32 segments, 1.2e-3 at 64; hence its grid graded toward the corners).

use anyhow::{anyhow, bail, Result};
use soapfilm_core::boundary::{annulus, annulus_size};
use soapfilm_io::obj::{ObjFile, ObjMesh};
use std::f64::consts::PI;

/// An analytic reference surface.
pub struct Exact {
    /// Distance from a point to the exact minimal surface.
    pub distance: Box<dyn Fn([f64; 3]) -> f64>,
    /// Distance of a point of the limit boundary to the exact boundary curve.
    pub boundary_distance: Box<dyn Fn([f64; 3]) -> f64>,
    /// Exact area.
    pub area: f64,
}

/// Boundary control points per loop of the analytic models, by default (`example`,
/// `bench`).
pub const DEFAULT_SEGMENTS: usize = 32;

/// One of the paper's models.
pub struct Model {
    /// The input: a control mesh (`faces`, for the analytic models) or boundary loops.
    pub file: ObjFile,
    /// Analytic reference (helicoid, catenoid, Enneper).
    pub exact: Option<Exact>,
    /// The paper's Table 4.1: max |H| after `k = 0..=5` subdivisions.
    pub paper: [f64; 6],
}

impl Model {
    /// The kink angle (degrees) its initial mesh is built with: the default for the
    /// boundary files; 0 (none) for the analytic models' control meshes, whose boundaries
    /// are smooth curves however coarse their polygons (45-degree turns at 8 segments)
    /// and whose corners the construction names.
    pub fn kink_degrees(&self) -> f64 {
        if self.file.faces.is_empty() {
            crate::initial::DEFAULT_KINK_DEGREES
        } else {
            0.0
        }
    }
}

/// The names `soapfilm example` knows, in the order of the rows of the paper's Table 4.1
/// (Fig 4.1(a) to Fig 4.3(c)).
pub const NAMES: &[&str] = &[
    "freeform-kinks",
    "freeform-annulus",
    "freeform-saddle",
    "helicoid",
    "catenoid",
    "enneper",
    "pavilion",
    "umbrella",
    "palace",
];

/// Table 4.1 of the paper, rows in the order of [`NAMES`].
const PAPER: [[f64; 6]; 9] = [
    [1.225e-1, 5.941e-2, 2.945e-2, 1.586e-2, 9.616e-3, 6.587e-3],
    [5.882e-1, 3.700e-1, 2.344e-1, 1.547e-1, 1.082e-1, 9.678e-2],
    [1.361e-1, 7.227e-2, 4.238e-2, 2.546e-2, 1.546e-2, 9.837e-3],
    [9.981e-2, 5.345e-2, 2.934e-2, 1.773e-2, 1.163e-2, 7.916e-3],
    [2.218e-1, 5.501e-2, 1.373e-2, 3.181e-3, 6.394e-4, 1.580e-4],
    [3.702e-2, 1.553e-2, 6.441e-3, 2.584e-3, 1.018e-3, 4.089e-4],
    [1.670e-1, 8.159e-2, 4.030e-2, 2.001e-2, 1.006e-2, 5.161e-3],
    [1.140e-1, 5.601e-2, 2.782e-2, 1.359e-2, 6.844e-3, 3.690e-3],
    [7.260e-2, 3.385e-2, 1.664e-2, 8.057e-3, 4.054e-3, 2.202e-3],
];

/// Builds model `name`; `segments` is the number of boundary control points per loop of
/// the analytic models (the data-file models have their own and ignore it).
pub fn model(name: &str, segments: usize) -> Result<Model> {
    let row = NAMES
        .iter()
        .position(|&n| n == name)
        .ok_or_else(|| anyhow!("unknown model `{name}`; known: {}", NAMES.join(", ")))?;
    let analytic = |(file, exact): (ObjFile, Exact)| (file, Some(exact));
    let (file, exact) = match name {
        "catenoid" => analytic(catenoid(segments)?),
        "helicoid" => analytic(helicoid(segments)?),
        "enneper" => analytic(enneper(segments)?),
        _ => (data_file(name)?, None),
    };
    Ok(Model {
        file,
        exact,
        paper: PAPER[row],
    })
}

/// Length of one boundary loop of an analytic model's exact curve: a catenoid ring, the
/// helicoid's four sides, Enneper's image of the parameter circle (`ds = (1 + r^2) |dw|`);
/// `None` for the data-file models, whose boundaries are their files'.
pub fn boundary_loop_length(name: &str) -> Option<f64> {
    match name {
        "catenoid" => Some(2.0 * PI),
        "helicoid" => Some(2.0 * PI * (1.0 + HELICOID_C * HELICOID_C).sqrt() + 4.0),
        "enneper" => Some(2.0 * PI * ENNEPER_R * (1.0 + ENNEPER_R * ENNEPER_R)),
        _ => None,
    }
}

/// Boundary control points per loop (`--segments`) that give analytic model `name` a
/// boundary control spacing of about `spacing` (each model then rounds it as its mesh
/// needs: Enneper to a multiple of 6, the helicoid to an even count); `None` for the
/// data-file models or a spacing that is not a positive finite number.
pub fn segments_for_spacing(name: &str, spacing: f64) -> Option<usize> {
    if !(spacing.is_finite() && spacing > 0.0) {
        return None;
    }
    let n = (boundary_loop_length(name)? / spacing).round();
    (n < 1e6).then_some(n as usize)
}

/// The boundary file of a data-file model, as shipped in `data/`.
fn data_file(name: &str) -> Result<ObjFile> {
    let text = match name {
        "freeform-kinks" => include_str!("../../data/freeform-kinks.obj"),
        "freeform-annulus" => include_str!("../../data/freeform-annulus.obj"),
        "freeform-saddle" => include_str!("../../data/freeform-saddle.obj"),
        "pavilion" => include_str!("../../data/pavilion.obj"),
        "umbrella" => include_str!("../../data/umbrella.obj"),
        "palace" => include_str!("../../data/palace.obj"),
        other => bail!("no data file for model `{other}`"),
    };
    soapfilm_io::obj::parse_any(text).map_err(|e| anyhow!("data/{name}.obj: {e:#}"))
}

fn mesh_file(mesh: ObjMesh, corners: Vec<u32>) -> ObjFile {
    ObjFile {
        positions: mesh.positions,
        faces: mesh.faces,
        loops: vec![],
        corners,
        corner_angles: vec![],
        concave_flatness: false,
        points: None,
        kinked: vec![],
        notes: vec![],
    }
}

// ---------------------------------------------------------------------------------------
// Small vector helpers.

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

// ---------------------------------------------------------------------------------------
// Fitting B-spline control points to curve points.

// `crate::on_curve::fit_open` / `fit_closed`: the core's `soapfilm_core::fit`, host-side.
use crate::on_curve::{fit_closed, fit_open};

// ---------------------------------------------------------------------------------------
// Catenoid.

/// The catenoid spanning rings of radius 1 at `z = +-0.5`: the larger root `a` of
/// `a cosh(0.5 / a) = 1`.
pub fn catenoid_a() -> f64 {
    let f = |a: f64| a * (0.5 / a).cosh() - 1.0;
    let (mut lo, mut hi) = (0.55, 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// `catenoid`: two rings of `segments` control points, scaled so that the B-spline limit
/// passes through radius 1 at the control points (it stays within about `(2 pi / n)^4 / 20`
/// of the circle between them); the interior starts as a cylinder.
fn catenoid(segments: usize) -> Result<(ObjFile, Exact)> {
    if segments < 6 {
        bail!("catenoid: --segments must be at least 6");
    }
    let rho = 3.0 / (2.0 + (2.0 * PI / segments as f64).cos());
    // Rows about as tall as equilateral triangles on the unit circle's spacing (64
    // segments: 12 rows); more rows lower the error further, fewer raise it.
    let rings = ((segments as f64 / (PI * 3f64.sqrt())).round() as usize).max(3) - 1;
    let ring = |z: f64| -> Vec<[f64; 3]> {
        (0..segments)
            .map(|i| {
                let t = 2.0 * PI * i as f64 / segments as f64;
                [rho * t.cos(), rho * t.sin(), z]
            })
            .collect()
    };
    // The core's annulus: cosine-spaced rows turned so that the lattice edges leaving
    // every ring are conjugate (`conjugate_row_shift`), as for any two loops.
    let (nv, nf) = annulus_size(segments, segments, rings);
    let mut positions = vec![[0.0f64; 3]; nv];
    let mut faces = vec![[0u32; 3]; nf];
    annulus(&ring(-0.5), &ring(0.5), rings, &mut positions, &mut faces)
        .map_err(|e| anyhow!("catenoid: {e}"))?;
    let mesh = ObjMesh { positions, faces };
    let a = catenoid_a();
    let exact = Exact {
        distance: Box::new(move |p: [f64; 3]| {
            let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
            let c = (p[2] / a).cosh();
            (r - a * c).abs() / c
        }),
        boundary_distance: Box::new(|p: [f64; 3]| {
            let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
            ((r - 1.0).powi(2) + (p[2].abs() - 0.5).powi(2)).sqrt()
        }),
        area: PI * a * (1.0 + a * (1.0 / a).sinh()),
    };
    Ok((mesh_file(mesh, vec![]), exact))
}

// ---------------------------------------------------------------------------------------
// Helicoid.

/// Pitch of the helicoid `(t cos s, t sin s, C s)`.
const HELICOID_C: f64 = 0.5;

fn helicoid_point(s: f64, t: f64) -> [f64; 3] {
    [t * s.cos(), t * s.sin(), HELICOID_C * s]
}

/// Grid intervals `(along s, along t)` for `segments` boundary control points: the four
/// sides share them in proportion to their lengths (helix arcs `pi sqrt(1 + C^2)`,
/// straight sides 2).
fn helicoid_grid(segments: usize) -> (usize, usize) {
    let ls = PI * (1.0 + HELICOID_C * HELICOID_C).sqrt();
    let half = segments / 2;
    let n = ((half as f64 * ls / (ls + 2.0)).round() as usize).max(3);
    (n, half.saturating_sub(n).max(2))
}

/// The grid spacing of the helicoid's parameter rectangle (`x` in `[0, 1]`): graded toward
/// the corners, where the scheme's end condition (zero curvature at a corner) pulls the
/// limit boundary off a curved side, and toward the boundary, where the cross-boundary
/// second derivative vanishes. Three quarters cosine, one quarter uniform: measured best
/// for the distance and for max|H| away from the boundary at levels 1..3 (32 segments,
/// level 3: 1.2e-4 and 2.6e-3, against 3.7e-4 at level 2 and 6.0e-2 uniformly).
fn helicoid_warp(x: f64) -> f64 {
    0.25 * x + 0.75 * (0.5 - 0.5 * (PI * x).cos())
}

/// Closest point of the helix `t = tt`, `s` in `[0, pi]`, to `p`: its distance.
fn helix_distance(p: [f64; 3], tt: f64) -> f64 {
    let mut s = (p[2] / HELICOID_C).clamp(0.0, PI);
    for _ in 0..50 {
        let r = sub(helicoid_point(s, tt), p);
        let d = [-tt * s.sin(), tt * s.cos(), HELICOID_C];
        let step = dot(r, d) / dot(d, d);
        let next = (s - step).clamp(0.0, PI);
        let done = (next - s).abs() < 1e-16;
        s = next;
        if done {
            break;
        }
    }
    norm(sub(helicoid_point(s, tt), p))
}

/// Distance from `p` to the segment `a b`.
fn segment_distance(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub(b, a);
    let u = (dot(sub(p, a), d) / dot(d, d)).clamp(0.0, 1.0);
    norm(sub(p, [a[0] + u * d[0], a[1] + u * d[1], a[2] + u * d[2]]))
}

/// Distance from `p` to the (whole) helicoid `(t cos s, t sin s, C s)`: Gauss-Newton in
/// `(s, t)` (the tangents are orthogonal, so each step is two projections) from
/// `s = z / C` and the signed distance from the axis.
fn helicoid_distance(p: [f64; 3]) -> f64 {
    let mut s = p[2] / HELICOID_C;
    let mut t = p[0] * s.cos() + p[1] * s.sin();
    for _ in 0..100 {
        let r = sub(helicoid_point(s, t), p);
        let xs = [-t * s.sin(), t * s.cos(), HELICOID_C];
        let xt = [s.cos(), s.sin(), 0.0];
        let ds = dot(r, xs) / dot(xs, xs);
        let dt = dot(r, xt);
        s -= ds;
        t -= dt;
        if ds.abs() < 1e-16 && dt.abs() < 1e-16 {
            break;
        }
    }
    norm(sub(helicoid_point(s, t), p))
}

/// `helicoid`: `(t cos s, t sin s, s / 2)` over `s` in `[0, pi]`, `t` in `[-1, 1]`,
/// bounded by two helix arcs (`t = +-1`) and two segments (`s = 0, pi`) meeting at four
/// corners. The control mesh is the triangulated `(s, t)` grid with its interior vertices
/// on the helicoid and its boundary control points fitted so that the limit boundary
/// interpolates the four curves at the control vertices; every boundary vertex but the
/// corners lies on three faces, every interior vertex has valence 6. The `segments`
/// boundary control points are shared by the sides in proportion to their lengths
/// ([`helicoid_grid`]: 32 give a 10 x 6 grid of 120 faces).
fn helicoid(segments: usize) -> Result<(ObjFile, Exact)> {
    if segments < 10 {
        bail!("helicoid: --segments must be at least 10");
    }
    let (n, m) = helicoid_grid(segments);
    let s_of = |i: usize| PI * helicoid_warp(i as f64 / n as f64);
    let t_of = |j: usize| -1.0 + 2.0 * helicoid_warp(j as f64 / m as f64);
    let id = |i: usize, j: usize| j * (n + 1) + i;
    let mut positions = vec![[0.0; 3]; (n + 1) * (m + 1)];
    for j in 0..=m {
        for i in 0..=n {
            positions[id(i, j)] = helicoid_point(s_of(i), t_of(j));
        }
    }
    // The four sides, each an open span between two corners.
    for j in [0, m] {
        let curve: Vec<_> = (0..=n).map(|i| positions[id(i, j)]).collect();
        for (i, p) in fit_open(&curve)
            .map_err(|e| anyhow!("helicoid: fitting a side: {e}"))?
            .into_iter()
            .enumerate()
        {
            positions[id(i, j)] = p;
        }
    }
    for i in [0, n] {
        let curve: Vec<_> = (0..=m).map(|j| positions[id(i, j)]).collect();
        for (j, p) in fit_open(&curve)
            .map_err(|e| anyhow!("helicoid: fitting a side: {e}"))?
            .into_iter()
            .enumerate()
        {
            positions[id(i, j)] = p;
        }
    }
    let mut faces = vec![];
    for j in 0..m {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            faces.push([a as u32, b as u32, c as u32]);
            faces.push([a as u32, c as u32, d as u32]);
        }
    }
    let corners = vec![id(0, 0), id(n, 0), id(n, m), id(0, m)]
        .into_iter()
        .map(|v| v as u32)
        .collect();
    let c = HELICOID_C;
    let q = (1.0 + c * c).sqrt();
    let exact = Exact {
        distance: Box::new(helicoid_distance),
        boundary_distance: Box::new(|p: [f64; 3]| {
            let top = HELICOID_C * PI;
            helix_distance(p, 1.0)
                .min(helix_distance(p, -1.0))
                .min(segment_distance(p, [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]))
                .min(segment_distance(p, [1.0, 0.0, top], [-1.0, 0.0, top]))
        }),
        // pi * int_{-1}^{1} sqrt(t^2 + c^2) dt.
        area: PI * (q + c * c * ((1.0 + q) / c).ln()),
    };
    Ok((mesh_file(ObjMesh { positions, faces }, corners), exact))
}

// ---------------------------------------------------------------------------------------
// Enneper.

/// Radius of the parameter disk of the Enneper patch (stable for radii below 1).
const ENNEPER_R: f64 = 0.8;

fn enneper_point(u: f64, v: f64) -> [f64; 3] {
    [
        u - u * u * u / 3.0 + u * v * v,
        v - v * v * v / 3.0 + v * u * u,
        u * u - v * v,
    ]
}

/// `(E_u, E_v)`: orthogonal, both of length `1 + u^2 + v^2` (the map is conformal).
fn enneper_tangents(u: f64, v: f64) -> ([f64; 3], [f64; 3]) {
    (
        [1.0 - u * u + v * v, 2.0 * u * v, 2.0 * u],
        [2.0 * u * v, 1.0 - v * v + u * u, -2.0 * v],
    )
}

/// Parameters `(u, v)` whose image projects onto `(p_x, p_y)`: Newton on the planar part
/// of the map (a diffeomorphism of the unit disk: its Jacobian is `1 - (u^2 + v^2)^2`),
/// from `(p_x, p_y)`.
fn enneper_planar_inverse(p: [f64; 3]) -> (f64, f64) {
    let (mut u, mut v) = (p[0], p[1]);
    for _ in 0..50 {
        let e = enneper_point(u, v);
        let (fx, fy) = (e[0] - p[0], e[1] - p[1]);
        let (a, b, d) = (1.0 - u * u + v * v, 2.0 * u * v, 1.0 + u * u - v * v);
        let det = a * d - b * b;
        if det.abs() < 1e-12 {
            break;
        }
        let du = (d * fx - b * fy) / det;
        let dv = (a * fy - b * fx) / det;
        u -= du;
        v -= dv;
        if du.abs() < 1e-16 && dv.abs() < 1e-16 {
            break;
        }
    }
    (u, v)
}

/// Distance from `p` to Enneper's surface: Gauss-Newton in `(u, v)` (orthogonal tangents
/// of equal length) from the planar inverse.
fn enneper_distance(p: [f64; 3]) -> f64 {
    let (mut u, mut v) = enneper_planar_inverse(p);
    for _ in 0..100 {
        let r = sub(enneper_point(u, v), p);
        let (eu, ev) = enneper_tangents(u, v);
        let l = dot(eu, eu);
        let (du, dv) = (dot(r, eu) / l, dot(r, ev) / l);
        u -= du;
        v -= dv;
        if du.abs() < 1e-16 && dv.abs() < 1e-16 {
            break;
        }
    }
    norm(sub(enneper_point(u, v), p))
}

/// Distance from `p` to the boundary curve `E(R cos th, R sin th)`: Gauss-Newton in `th`.
fn enneper_boundary_distance(p: [f64; 3]) -> f64 {
    let (u, v) = enneper_planar_inverse(p);
    let mut th = v.atan2(u);
    let at = |th: f64| enneper_point(ENNEPER_R * th.cos(), ENNEPER_R * th.sin());
    for _ in 0..100 {
        let (u, v) = (ENNEPER_R * th.cos(), ENNEPER_R * th.sin());
        let (eu, ev) = enneper_tangents(u, v);
        let d: [f64; 3] = std::array::from_fn(|k| -v * eu[k] + u * ev[k]);
        let step = dot(sub(at(th), p), d) / dot(d, d);
        th -= step;
        if step.abs() < 1e-16 {
            break;
        }
    }
    norm(sub(at(th), p))
}

/// The parameter circle of the Enneper patch: `n` points, counter-clockwise.
fn enneper_circle(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let th = 2.0 * PI * i as f64 / n as f64;
            (ENNEPER_R * th.cos(), ENNEPER_R * th.sin())
        })
        .collect()
}

/// Rings of the hexagonal lattice patch for `segments` boundary control points: the
/// boundary has `6 rings` of them.
fn enneper_rings(segments: usize) -> usize {
    ((segments + 3) / 6).max(2)
}

// The conformal map of the regular hexagon onto the unit disk (inverse Schwarz-Christoffel):
// `f(w) = int_0^w (1 - t^6)^(-1/3) dt` maps the unit disk onto the hexagon with corners
// `f(1) e^(i pi j / 3)`, `f(1) = Gamma(1/6) Gamma(2/3) / (6 Gamma(5/6))`.

type Complex = (f64, f64);

fn cmul(a: Complex, b: Complex) -> Complex {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

fn cdiv(a: Complex, b: Complex) -> Complex {
    let d = b.0 * b.0 + b.1 * b.1;
    ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
}

/// `int_0^phi (2 sin 3 psi)^(-1/3) d psi`, `0 <= phi <= pi/3`: the distance along a side
/// of the hexagon from its corner `f(1)` to `f(e^(i phi))` (`|f'| = |1 - w^6|^(-1/3)` on the
/// circle). Substituting `psi = phi t^3` removes the corner's singularity; the far half
/// comes from the side's symmetry.
fn hex_side_arc(phi: f64) -> f64 {
    if phi > PI / 6.0 {
        return 2.0 * hex_side_arc(PI / 6.0) - hex_side_arc(PI / 3.0 - phi);
    }
    if phi <= 0.0 {
        return 0.0;
    }
    let g = |t: f64| {
        if t == 0.0 {
            0.0
        } else {
            (2.0 * (3.0 * phi * t * t * t).sin()).powf(-1.0 / 3.0) * 3.0 * phi * t * t
        }
    };
    const N: usize = 512;
    let h = 1.0 / N as f64;
    let mut sum = g(0.0) + g(1.0);
    for i in 1..N {
        sum += if i % 2 == 1 { 4.0 } else { 2.0 } * g(i as f64 * h);
    }
    sum * h / 3.0
}

/// The angle `phi` in `[0, pi/3]` whose image lies a fraction `s` of the side (length
/// `side`) from the corner `f(1)`: bisection on [`hex_side_arc`].
#[cfg(test)]
fn hex_side_angle(s: f64, side: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, PI / 3.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if hex_side_arc(mid) < s * side {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// `(f(w), f'(w))` by the series `f(w) = sum_k (1/3)_k / k! w^(6k+1) / (6k+1)` (inside the
/// disk, where `|w|^6` keeps the tail small).
fn hex_map(w: Complex) -> (Complex, Complex) {
    let w6 = {
        let w2 = cmul(w, w);
        cmul(cmul(w2, w2), w2)
    };
    let (mut f, mut term, mut c) = ((0.0, 0.0), w, 1.0);
    for k in 0..2000 {
        let t = cmul(term, (c / (6 * k + 1) as f64, 0.0));
        f = (f.0 + t.0, f.1 + t.1);
        if t.0.abs() + t.1.abs() < 1e-18 {
            break;
        }
        c *= (k as f64 + 1.0 / 3.0) / (k as f64 + 1.0);
        term = cmul(term, w6);
    }
    let one = (1.0 - w6.0, -w6.1);
    let (rho, arg) = ((one.0 * one.0 + one.1 * one.1).sqrt(), one.1.atan2(one.0));
    let d = (
        rho.powf(-1.0 / 3.0) * (-arg / 3.0).cos(),
        rho.powf(-1.0 / 3.0) * (-arg / 3.0).sin(),
    );
    (f, d)
}

/// The point `w` of the unit disk that the hexagon's conformal map sends to `z` (corners
/// of the hexagon at `e^(i pi j / 3)`): Newton on `f(w) = f(1) z`, from `w = z`.
fn hex_to_disk(z: Complex) -> Complex {
    let side = hex_side_arc(PI / 3.0);
    let target = (side * z.0, side * z.1);
    let mut w = z;
    for _ in 0..100 {
        let (f, d) = hex_map(w);
        let step = cdiv((f.0 - target.0, f.1 - target.1), d);
        let mut next = (w.0 - step.0, w.1 - step.1);
        let r = (next.0 * next.0 + next.1 * next.1).sqrt();
        if r > 0.999 {
            next = (
                0.5 * (w.0 + next.0 * 0.999 / r),
                0.5 * (w.1 + next.1 * 0.999 / r),
            );
        }
        w = next;
        if step.0.abs() + step.1.abs() < 1e-15 {
            break;
        }
    }
    w
}

/// Sine coefficients `b_k` (`k = 1..`) of `delta(phi) = uniform(phi) - phi` on the unit
/// circle, where `uniform` turns the conformal map's boundary correspondence (points
/// crowded toward the hexagon's corners as `s^(3/2)`) into equal angles for equal lattice
/// steps. `delta` has period 60 degrees and is odd about the corners, so
/// `delta = sum b_k sin(6 k phi)`.
fn hex_angle_correction() -> Vec<f64> {
    let side = hex_side_arc(PI / 3.0);
    const SAMPLES: usize = 4000;
    let mut b = vec![0.0; 200];
    for i in 0..SAMPLES {
        let phi = (i as f64 + 0.5) / SAMPLES as f64 * PI / 3.0;
        let delta = hex_side_arc(phi) / side * PI / 3.0 - phi;
        for (k, bk) in b.iter_mut().enumerate() {
            let f = 6.0 * (k + 1) as f64;
            *bk += 6.0 / PI * delta * (f * phi).sin() * (PI / 3.0 / SAMPLES as f64);
        }
    }
    b
}

/// The harmonic extension of `delta` (see [`hex_angle_correction`]) at polar `(rho, phi)`:
/// the angle by which an interior point is turned so that the rows next to the boundary
/// line up with its equally spaced points, fading toward the centre as `rho^(6k)`.
fn hex_angle_shift(b: &[f64], rho: f64, phi: f64) -> f64 {
    b.iter()
        .enumerate()
        .map(|(k, bk)| {
            let f = 6.0 * (k + 1) as f64;
            bk * rho.powf(f) * (f * phi).sin()
        })
        .sum()
}

/// How close the first lattice row comes to the boundary, as a fraction of the ungraded
/// distance (see [`enneper_graded_radius`]).
const ENNEPER_FIRST_ROW: f64 = 0.3;

/// Grades the rows toward the boundary: distance `t = 1 - rho` from the unit circle
/// becomes `t (c + (1 - c) t)`, `c = ENNEPER_FIRST_ROW` (the centre stays, the spacing
/// grows to `2 - c` times there). The crease boundary layer (`II(e2, e3) = 0` on the
/// boundary for the lattice directions leaving it) is as wide as the first rows, so
/// thinner rows confine it. Interior `max|H|` at 64 segments, k = 0..3, for `c` = 1,
/// 0.5, 0.3, 0.25: 0.104, 0.065, 0.0116, 7.9e-4; 0.080, 0.030, 2.5e-3, 3.6e-4; 0.055,
/// 0.0136, 1.8e-3, 4.5e-4; 0.068, 7.6e-3, 1.9e-3, 4.7e-4; the distance to the surface
/// falls 2-4x at k = 1..3.
fn enneper_graded_radius(rho: f64) -> f64 {
    let t = 1.0 - rho;
    1.0 - t * (ENNEPER_FIRST_ROW + (1.0 - ENNEPER_FIRST_ROW) * t)
}

/// `enneper`: Enneper's surface over the parameter disk of radius 0.8. The control mesh
/// is a hexagonal patch of the triangular lattice with `R = round(segments / 6)` rings
/// (`6 R` boundary control points, `6 R^2` faces): every interior vertex has valence 6,
/// every boundary vertex three faces except the hexagon's six corners, which have two
/// (crease sectors, not corners: the boundary stays smooth). The interior lattice goes to
/// the parameter disk by the conformal map of the hexagon onto the disk, so the initial
/// control net is a smooth parametrization of the surface (Enneper's map is conformal
/// too), with no kinks along the hexagon's spokes; the boundary ring's points sit at
/// equal angles (the subdivision's own parametrization at a two-face boundary vertex is
/// linear along the boundary, where the conformal map would crowd them as `s^(3/2)`),
/// and the interior is turned by the harmonic extension of that change of angle, so the
/// rows next to the boundary line up with it, and graded toward the boundary
/// ([`enneper_graded_radius`]). The boundary control points are fitted
/// (closed B-spline) so that the limit boundary interpolates their images. (The core's disk builder would put extraordinary vertices
/// of valence 5, 7 and 8 inside, where Loop surfaces cannot carry a saddle's curvature.)
fn enneper(segments: usize) -> Result<(ObjFile, Exact)> {
    if segments < 8 {
        bail!("enneper: --segments must be at least 8");
    }
    let rings = enneper_rings(segments);
    let n = 6 * rings;
    // Axial lattice directions at 0, 60, ..., 300 degrees.
    const D: [(i64, i64); 6] = [(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)];
    let mut index = std::collections::HashMap::new();
    let mut p = vec![];
    let correction = hex_angle_correction();
    for m in (1..=rings).rev() {
        for (j, &(da, db)) in D.iter().enumerate() {
            let (sa, sb) = D[(j + 2) % 6];
            for k in 0..m {
                let (a, b) = (m as i64 * da + k as i64 * sa, m as i64 * db + k as i64 * sb);
                let w = if m == rings {
                    let th = PI / 3.0 * (j as f64 + k as f64 / m as f64);
                    (th.cos(), th.sin())
                } else {
                    let z = (a as f64 + 0.5 * b as f64, 0.75f64.sqrt() * b as f64);
                    let w = hex_to_disk((z.0 / rings as f64, z.1 / rings as f64));
                    let (rho, phi) = (w.0.hypot(w.1), w.1.atan2(w.0));
                    let phi = phi + hex_angle_shift(&correction, rho, phi);
                    let rho = enneper_graded_radius(rho);
                    (rho * phi.cos(), rho * phi.sin())
                };
                index.insert((a, b), p.len() as u32);
                p.push(enneper_point(ENNEPER_R * w.0, ENNEPER_R * w.1));
            }
        }
    }
    index.insert((0, 0), p.len() as u32);
    p.push(enneper_point(0.0, 0.0));
    let r = rings as i64;
    let mut f = vec![];
    for a in -r..=r {
        for b in -r..=r {
            for tri in [
                [(a, b), (a + 1, b), (a, b + 1)],
                [(a + 1, b), (a + 1, b + 1), (a, b + 1)],
            ] {
                if let [Some(&x), Some(&y), Some(&z)] = tri.map(|q| index.get(&q)) {
                    f.push([x, y, z]);
                }
            }
        }
    }
    let circle = enneper_circle(n);
    let curve: Vec<[f64; 3]> = circle.iter().map(|&(u, v)| enneper_point(u, v)).collect();
    p[..n].copy_from_slice(
        &fit_closed(&curve).map_err(|e| anyhow!("enneper: fitting the boundary: {e}"))?,
    );
    let r2 = ENNEPER_R * ENNEPER_R;
    let exact = Exact {
        distance: Box::new(enneper_distance),
        boundary_distance: Box::new(enneper_boundary_distance),
        area: PI * (r2 + r2 * r2 + r2 * r2 * r2 / 3.0),
    };
    Ok((
        mesh_file(
            ObjMesh {
                positions: p,
                faces: f,
            },
            vec![],
        ),
        exact,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use soapfilm_core::mesh::{ControlMesh, MeshLayout, TagOptions};
    use soapfilm_core::VertexTag;

    /// The B-spline limit at control vertex `v` of a chain `a v b`.
    fn limit(a: [f64; 3], v: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| (a[k] + 4.0 * v[k] + b[k]) / 6.0)
    }

    /// The boundary lengths against fine polylines of the exact curves.
    #[test]
    fn boundary_loop_lengths_are_the_exact_curves_lengths() {
        fn polyline(n: usize, f: impl Fn(f64) -> [f64; 3]) -> f64 {
            (0..n)
                .map(|i| norm(sub(f((i + 1) as f64 / n as f64), f(i as f64 / n as f64))))
                .sum()
        }
        let n = 200_000;
        let ring = polyline(n, |x| [(2.0 * PI * x).cos(), (2.0 * PI * x).sin(), 0.5]);
        let enneper = polyline(n, |x| {
            let th = 2.0 * PI * x;
            enneper_point(ENNEPER_R * th.cos(), ENNEPER_R * th.sin())
        });
        let helix = polyline(n, |x| helicoid_point(PI * x, 1.0));
        let side = polyline(n, |x| helicoid_point(0.0, 2.0 * x - 1.0));
        let helicoid = 2.0 * helix + 2.0 * side;
        for (name, measured) in [
            ("catenoid", ring),
            ("enneper", enneper),
            ("helicoid", helicoid),
        ] {
            let l = boundary_loop_length(name).unwrap();
            assert!(
                (l - measured).abs() < 1e-8 * l,
                "{name}: {l} against {measured}"
            );
        }
        assert!((enneper - 8.2435).abs() < 1e-4, "{enneper}");
        assert_eq!(boundary_loop_length("pavilion"), None);
        let h = 2.0 * PI / 64.0;
        assert_eq!(segments_for_spacing("catenoid", h), Some(64));
        assert_eq!(segments_for_spacing("enneper", h), Some(84));
        assert_eq!(segments_for_spacing("helicoid", h), Some(112));
        assert_eq!(segments_for_spacing("pavilion", h), None);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-300] {
            assert_eq!(segments_for_spacing("enneper", bad), None, "{bad}");
        }
    }

    /// Builds the initial mesh and tags it with the core; returns the corners it tagged.
    fn tagged(m: &Model, name: &str) -> Vec<u32> {
        let init = crate::initial::build(&m.file, m.kink_degrees(), name).unwrap();
        let l = MeshLayout::new(init.mesh.positions.len(), init.mesh.faces.len());
        let mut p = init.mesh.positions.clone();
        let mut w = vec![0u32; l.words()];
        let mut b = vec![0u8; l.bytes()];
        let mut s = vec![0.0f64; l.scalars()];
        let tags = TagOptions {
            corners: &init.corners,
            ..Default::default()
        };
        let mesh = ControlMesh::new(&mut p, &init.mesh.faces, &mut w, &mut b, &mut s, &tags)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        (0..mesh.vertex_count() as u32)
            .filter(|&v| mesh.tag(v) == VertexTag::Corner)
            .collect()
    }

    #[test]
    fn every_model_builds_and_tags() {
        for (row, &name) in NAMES.iter().enumerate() {
            let m = model(name, 32).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(m.paper, PAPER[row]);
            assert_eq!(
                m.exact.is_some(),
                ["helicoid", "catenoid", "enneper"].contains(&name)
            );
            let corners = tagged(&m, name);
            let want = match name {
                "helicoid" | "pavilion" | "palace" => 4,
                "freeform-kinks" => 3,
                "umbrella" => 8,
                _ => 0,
            };
            assert_eq!(corners.len(), want, "{name}: corners {corners:?}");
            // Only the umbrella's file gives its corners' angles: the 91.4 degrees between
            // the two hem arcs' tangents at each rib tip.
            let angles = &m.file.corner_angles;
            if name == "umbrella" {
                assert_eq!(angles.len(), 8);
                for &(_, a) in angles {
                    assert!((a.to_degrees() - 91.4).abs() < 1e-9, "{name}: angle {a}");
                }
            } else {
                assert!(angles.is_empty(), "{name}: corner angles {angles:?}");
            }
            if m.file.faces.is_empty() {
                let n = m.file.loops[0].len();
                assert!((16..=48).contains(&n), "{name}: {n} points per loop");
            }
        }
        assert!(model("nosuch", 32).is_err());
        assert!(model("helicoid", 4).is_err());
    }

    #[test]
    fn fits_solve_their_systems() {
        let curve: Vec<[f64; 3]> = (0..9)
            .map(|i| {
                let x = i as f64 * 0.3;
                [x.sin(), x * x, (2.0 * x).cos()]
            })
            .collect();
        let p = fit_open(&curve).unwrap();
        assert_eq!(p[0], curve[0]);
        assert_eq!(p[8], curve[8]);
        for i in 1..8 {
            let l = limit(p[i - 1], p[i], p[i + 1]);
            assert!(norm(sub(l, curve[i])) < 1e-14, "open {i}");
        }
        let p = fit_closed(&curve).unwrap();
        let n = p.len();
        for i in 0..n {
            let l = limit(p[(i + n - 1) % n], p[i], p[(i + 1) % n]);
            assert!(norm(sub(l, curve[i])) < 1e-14, "closed {i}");
        }
    }

    #[test]
    fn helicoid_boundary_interpolates_its_curves() {
        for segments in [12, 32, 48] {
            let (file, ex) = helicoid(segments).unwrap();
            let (n, m) = helicoid_grid(segments);
            let id = |i: usize, j: usize| j * (n + 1) + i;
            let p = &file.positions;
            assert_eq!(p.len(), (n + 1) * (m + 1));
            let check = |i: usize, j: usize, l: [f64; 3]| {
                let c = helicoid_point(
                    PI * helicoid_warp(i as f64 / n as f64),
                    -1.0 + 2.0 * helicoid_warp(j as f64 / m as f64),
                );
                assert!(norm(sub(l, c)) < 1e-12, "({i}, {j}): {l:?} vs {c:?}");
                assert!((ex.boundary_distance)(l) < 1e-12);
                assert!((ex.distance)(l) < 1e-12);
            };
            for (i, j) in [(0, 0), (n, 0), (0, m), (n, m)] {
                check(i, j, p[id(i, j)]);
            }
            for j in [0, m] {
                for i in 1..n {
                    check(i, j, limit(p[id(i - 1, j)], p[id(i, j)], p[id(i + 1, j)]));
                }
            }
            for i in [0, n] {
                for j in 1..m {
                    check(i, j, limit(p[id(i, j - 1)], p[id(i, j)], p[id(i, j + 1)]));
                }
            }
            // Interior vertices on the surface; boundary vertices on three faces.
            let mut count = vec![0; p.len()];
            for f in &file.faces {
                for &v in f {
                    count[v as usize] += 1;
                }
            }
            for j in 0..=m {
                for i in 0..=n {
                    let on_side = i == 0 || i == n || j == 0 || j == m;
                    let corner = (i == 0 || i == n) && (j == 0 || j == m);
                    if !on_side {
                        assert!((ex.distance)(p[id(i, j)]) < 1e-12);
                        assert_eq!(count[id(i, j)], 6);
                    } else if !corner {
                        assert_eq!(count[id(i, j)], 3);
                    }
                }
            }
        }
    }

    #[test]
    fn hexagon_map_is_conformal_onto_the_disk() {
        // Side length (= circumradius) against Gamma(1/6) Gamma(2/3) / (6 Gamma(5/6)).
        assert!((hex_side_arc(PI / 3.0) - 1.112912674522306).abs() < 1e-9);
        // Centre and corners' directions are kept; points inside stay inside.
        let w = hex_to_disk((0.0, 0.0));
        assert!(w.0.abs() + w.1.abs() < 1e-15);
        let w = hex_to_disk((0.9, 0.0));
        assert!(w.1.abs() < 1e-14 && w.0 > 0.9 && w.0 < 1.0, "{w:?}");
        // Cauchy-Riemann by central differences, and the same stretch in both directions.
        for &z in &[(0.3, 0.2), (-0.5, 0.4), (0.1, -0.7), (0.8, 0.05)] {
            let h = 1e-5;
            let d = |a: Complex, b: Complex| ((a.0 - b.0) / (2.0 * h), (a.1 - b.1) / (2.0 * h));
            let wx = d(hex_to_disk((z.0 + h, z.1)), hex_to_disk((z.0 - h, z.1)));
            let wy = d(hex_to_disk((z.0, z.1 + h)), hex_to_disk((z.0, z.1 - h)));
            assert!(
                (wx.0 - wy.1).abs() < 1e-6 && (wx.1 + wy.0).abs() < 1e-6,
                "{z:?}"
            );
            let (f, _) = hex_map(hex_to_disk(z));
            let side = hex_side_arc(PI / 3.0);
            assert!((f.0 - side * z.0).abs() + (f.1 - side * z.1).abs() < 1e-12);
        }
        // Near a side's midpoint the image approaches the circle at 30 degrees.
        let mid = 0.75f64.sqrt() * 0.995;
        let w = hex_to_disk((mid * (PI / 6.0).cos(), mid * (PI / 6.0).sin()));
        assert!((w.1.atan2(w.0) - PI / 6.0).abs() < 1e-12);
        assert!((w.0.hypot(w.1) - 1.0).abs() < 0.01, "{w:?}");
    }

    #[test]
    fn angle_correction_reaches_equal_angles_at_the_circle() {
        let b = hex_angle_correction();
        let side = hex_side_arc(PI / 3.0);
        for s in [0.1, 0.25, 0.4, 0.5, 0.7, 0.9] {
            let phi = hex_side_angle(s, side);
            let turned = phi + hex_angle_shift(&b, 1.0, phi);
            assert!((turned - s * PI / 3.0).abs() < 2e-3, "s {s}: {turned}");
        }
        // No turn at the corners, the mid-sides and the centre.
        for phi in [0.0, PI / 6.0, PI / 3.0] {
            assert!(hex_angle_shift(&b, 1.0, phi).abs() < 1e-12);
        }
        assert_eq!(hex_angle_shift(&b, 0.0, 0.3), 0.0);
    }

    #[test]
    fn enneper_boundary_interpolates_its_curve() {
        for segments in [8, 16, 32, 48] {
            let (file, ex) = enneper(segments).unwrap();
            let rings = enneper_rings(segments);
            let n = 6 * rings;
            let p = &file.positions;
            assert_eq!(p.len(), 3 * rings * (rings + 1) + 1);
            assert_eq!(file.faces.len(), 6 * rings * rings);
            for (i, &(u, v)) in enneper_circle(n).iter().enumerate() {
                let l = limit(p[(i + n - 1) % n], p[i], p[(i + 1) % n]);
                assert!(norm(sub(l, enneper_point(u, v))) < 1e-12, "vertex {i}");
                assert!((ex.boundary_distance)(l) < 1e-12);
            }
            for q in &p[n..] {
                assert!((ex.distance)(*q) < 1e-12);
            }
            // Interior valence 6; boundary vertices on 3 faces, the six corners on 2.
            let mut count = vec![0; p.len()];
            for f in &file.faces {
                for &v in f {
                    count[v as usize] += 1;
                }
            }
            for (v, &c) in count.iter().enumerate() {
                let want = match v {
                    v if v >= n => 6,
                    v if v % rings == 0 => 2,
                    _ => 3,
                };
                assert_eq!(c, want, "vertex {v}");
            }
            // Consecutive boundary vertices share a boundary edge, in loop order.
            for i in 0..n {
                let (a, b) = (i as u32, ((i + 1) % n) as u32);
                assert!(file
                    .faces
                    .iter()
                    .any(|f| (0..3).any(|k| f[k] == a && f[(k + 1) % 3] == b)));
            }
        }
    }

    /// Points `X(a, b) + d N` for a grid of parameters: distance `|d|`, to `curv d^2`
    /// (0 for an exact closest-point distance).
    fn check_distance(
        x: impl Fn(f64, f64) -> [f64; 3],
        dist: &dyn Fn([f64; 3]) -> f64,
        params: &[(f64, f64)],
        curv: f64,
    ) {
        for &(a, b) in params {
            let p = x(a, b);
            assert!(dist(p) < 1e-12, "on the surface at ({a}, {b}): {}", dist(p));
            let h = 1e-6;
            let da = sub(x(a + h, b), x(a - h, b));
            let db = sub(x(a, b + h), x(a, b - h));
            let nrm = [
                da[1] * db[2] - da[2] * db[1],
                da[2] * db[0] - da[0] * db[2],
                da[0] * db[1] - da[1] * db[0],
            ];
            let l = norm(nrm);
            for d in [1e-3, -2e-2] {
                let q: [f64; 3] = std::array::from_fn(|k| p[k] + d * nrm[k] / l);
                assert!(
                    (dist(q) - d.abs()).abs() < 1e-9 + curv * d * d,
                    "offset {d} at ({a}, {b}): {}",
                    dist(q)
                );
            }
        }
    }

    #[test]
    fn distances_vanish_on_the_exact_surfaces() {
        let grid = |a0: f64, a1: f64, b0: f64, b1: f64| -> Vec<(f64, f64)> {
            let mut v = vec![];
            for i in 0..=6 {
                for j in 0..=6 {
                    v.push((
                        a0 + (a1 - a0) * i as f64 / 6.0,
                        b0 + (b1 - b0) * j as f64 / 6.0,
                    ));
                }
            }
            v
        };
        let (_, ex) = helicoid(32).unwrap();
        check_distance(helicoid_point, &ex.distance, &grid(0.0, PI, -1.0, 1.0), 0.0);
        let (_, ex) = enneper(32).unwrap();
        let disk: Vec<(f64, f64)> = grid(0.0, 0.8, 0.0, 2.0 * PI)
            .into_iter()
            .map(|(r, th)| (r * th.cos(), r * th.sin()))
            .collect();
        check_distance(enneper_point, &ex.distance, &disk, 0.0);
        let (_, ex) = catenoid(32).unwrap();
        let a = catenoid_a();
        check_distance(
            |th, z| {
                let r = a * (z / a).cosh();
                [r * th.cos(), r * th.sin(), z]
            },
            &ex.distance,
            &grid(0.0, 2.0 * PI, -0.5, 0.5),
            // The catenoid's distance is first order: radial gap over cosh.
            1.0 / a,
        );
        // Boundary curves.
        let (_, ex) = helicoid(32).unwrap();
        for k in 0..=10 {
            let u = k as f64 / 10.0;
            for p in [
                helicoid_point(PI * u, 1.0),
                helicoid_point(PI * u, -1.0),
                helicoid_point(0.0, 2.0 * u - 1.0),
                helicoid_point(PI, 2.0 * u - 1.0),
            ] {
                assert!((ex.boundary_distance)(p) < 1e-12);
            }
        }
        assert!(((ex.boundary_distance)([0.0, 0.0, 0.3]) - 0.3).abs() < 1e-12);
    }

    /// Midpoint rule on a fine grid.
    fn integrate(f: impl Fn(f64, f64) -> f64, a: (f64, f64), b: (f64, f64)) -> f64 {
        let k = 800;
        let (ha, hb) = ((a.1 - a.0) / k as f64, (b.1 - b.0) / k as f64);
        let mut sum = 0.0;
        for i in 0..k {
            for j in 0..k {
                sum += f(a.0 + (i as f64 + 0.5) * ha, b.0 + (j as f64 + 0.5) * hb);
            }
        }
        sum * ha * hb
    }

    #[test]
    fn exact_areas_match_quadrature() {
        let (_, ex) = helicoid(32).unwrap();
        let c = HELICOID_C;
        let q = integrate(|_, t| (t * t + c * c).sqrt(), (0.0, PI), (-1.0, 1.0));
        assert!((q - ex.area).abs() < 1e-5 * ex.area, "{q} vs {}", ex.area);
        let (_, ex) = enneper(32).unwrap();
        let q = integrate(
            |r, _| r * (1.0 + r * r).powi(2),
            (0.0, ENNEPER_R),
            (0.0, 2.0 * PI),
        );
        assert!((q - ex.area).abs() < 1e-5 * ex.area, "{q} vs {}", ex.area);
    }
}
