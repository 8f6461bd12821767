//! The paper's example models, as control meshes built from their boundaries, with their
//! analytic references where they exist.

use crate::obj::ObjMesh;
use crate::solve::Exact;
use anyhow::{bail, Result};
use std::f64::consts::PI;

/// A triangulated band between two rings of `n` control points, `rings` rings between
/// them; every vertex regular (boundary vertices on 3 faces, interior valence 6).
fn band(n: usize, rings: usize, rho: f64, h: f64) -> ObjMesh {
    let mut positions = vec![];
    for j in 0..=rings + 1 {
        let z = -h + 2.0 * h * j as f64 / (rings + 1) as f64;
        for i in 0..n {
            let a = 2.0 * PI * (i as f64 + 0.5 * j as f64) / n as f64;
            positions.push([rho * a.cos(), rho * a.sin(), z]);
        }
    }
    let id = |i: usize, j: usize| (j * n + i % n) as u32;
    let mut faces = vec![];
    for j in 0..=rings {
        for i in 0..n {
            faces.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
            faces.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    ObjMesh { positions, faces }
}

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
/// of the circle between them).
pub fn catenoid(segments: usize) -> Result<(ObjMesh, Exact)> {
    if segments < 6 {
        bail!("catenoid: --segments must be at least 6");
    }
    let rho = 3.0 / (2.0 + (2.0 * PI / segments as f64).cos());
    let rings = ((segments as f64 / (2.0 * PI)).round() as usize).max(3) - 1;
    let mesh = band(segments, rings, rho, 0.5);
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
    Ok((mesh, exact))
}

/// The names `soapfilm example` knows.
pub const NAMES: &[&str] = &["catenoid"];
