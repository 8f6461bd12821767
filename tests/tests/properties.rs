//! Properties of the basis that any correct evaluation must have: partition of unity,
//! linear precision, non-negativity, B-spline boundaries, agreement with finite
//! differences, C1 continuity across edges, convergence of refinement, f32 against f64.

use soapfilm_core::mesh::TagOptions;
use soapfilm_core::refine::Refinement;
use soapfilm_core::tables::{point_stencil, FacePoint, StencilWorkspace};
use soapfilm_core::{evaluate, vertex_limit, ControlMesh, VertexTag};
use soapfilm_tests::*;

/// A named mesh with its extra creases and corners.
type Sample = (&'static str, MeshData, Vec<[u32; 2]>, Vec<u32>);

fn sample_meshes() -> Vec<Sample> {
    let g = grid(4, 4, |x, y| 0.2 * (x - 2.0) * (y - 1.5));
    let crease: Vec<[u32; 2]> = (10..14).map(|i| [i, i + 1]).collect();
    let (l, l_corner) = l_shape(2, |x, y| 0.1 * x * y - 0.03 * x * x + 0.02 * y * y);
    vec![
        (
            "tetrahedron",
            perturb(tetrahedron(), 0.1, 1),
            vec![],
            vec![],
        ),
        (
            "icosahedron",
            perturb(icosahedron(), 0.1, 2),
            vec![],
            vec![],
        ),
        ("bipyramid 9", perturb(bipyramid(9), 0.1, 3), vec![], vec![]),
        ("torus", perturb(torus(6, 5), 0.05, 4), vec![], vec![]),
        (
            "grid",
            grid(4, 3, |x, y| 0.1 * x * y - 0.05 * x * x),
            vec![],
            vec![],
        ),
        ("fan k=1", open_fan(7, 1), vec![], vec![]),
        ("fan k=2", open_fan(7, 2), vec![], vec![]),
        ("fan k=4", open_fan(7, 4), vec![], vec![]),
        ("fan k=6", open_fan(7, 6), vec![], vec![]),
        ("closed fan 5", open_fan(5, 5), vec![], vec![]),
        ("grid crease corner", g, crease, vec![12]),
        ("L concave corner", l, vec![], vec![l_corner]),
    ]
}

/// Parameter points: random, near corners (1e-3 .. 2^-12 away), on edges and corners.
fn sample_points(faces: usize, seed: u64) -> Vec<(usize, f64, f64)> {
    let mut r = Rng::new(seed);
    let mut pts = vec![];
    for f in 0..faces {
        for _ in 0..4 {
            let (mut u, mut v) = (r.next_f64(), r.next_f64());
            if u + v > 1.0 {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            pts.push((f, u, v));
        }
        for s in [1e-3, 2f64.powi(-12)] {
            pts.push((f, s, 0.5 * s));
            pts.push((f, 1.0 - 1.5 * s, 0.5 * s));
            pts.push((f, 0.3 * s, 1.0 - s));
        }
        pts.push((f, 0.0, 0.0));
        pts.push((f, 1.0, 0.0));
        pts.push((f, 0.0, 1.0));
        pts.push((f, 0.5, 0.0));
        pts.push((f, 0.25, 0.75));
        pts.push((f, 0.0, 0.375));
    }
    pts
}

#[test]
fn partition_of_unity_linear_precision_non_negativity() {
    let mut ws = StencilWorkspace::<f64>::new();
    let mut verts = [0u32; 64];
    let mut wts = [[0.0f64; 6]; 64];
    for (name, data, creases, corners) in sample_meshes() {
        let tags = TagOptions {
            creases: &creases,
            corners: &corners,
            // Only the L's concave corner is affected.
            concave_flatness: true,
            ..Default::default()
        };
        let mut store = Store::<f64>::new(&data);
        let mesh = store.mesh(&tags).unwrap();
        let mut worst = [0.0f64; 3];
        let corners_concave = name.contains("concave");
        let mut most_negative = 0.0f64;
        for (f, u, v) in sample_points(mesh.face_count(), 7) {
            let (n, singular) = point_stencil(
                &mesh,
                FacePoint {
                    face: f as u32,
                    u,
                    v,
                },
                &mut verts,
                &mut wts,
                &mut ws,
            )
            .unwrap();
            let mut sum = [0.0f64; 6];
            let mut lin = [[0.0f64; 3]; 6];
            for i in 0..n {
                for k in 0..6 {
                    sum[k] += wts[i][k];
                    for d in 0..3 {
                        lin[k][d] += wts[i][k] * mesh.positions()[verts[i] as usize][d];
                    }
                }
                // The flatness modification projects a concave corner's spokes onto its
                // tangent plane, which extrapolates from the two boundary tangents: its
                // weights are signed, so non-negativity holds everywhere else.
                if corners_concave {
                    most_negative = most_negative.min(wts[i][0]);
                } else {
                    assert!(
                        wts[i][0] >= -1e-14,
                        "{name}: negative basis value {} at {f} {u} {v}",
                        wts[i][0]
                    );
                }
            }
            worst[0] = worst[0].max((sum[0] - 1.0).abs());
            let kmax = if singular { 3 } else { 6 };
            for k in 1..kmax {
                worst[1] = worst[1].max(sum[k].abs());
            }
            // Linear precision: the weights reproduce a linear function of the control
            // points, so the limit of a linear field equals the field at the limit point.
            let lp = evaluate(&mesh, f, u, v).unwrap();
            for d in 0..3 {
                worst[2] = worst[2].max((lin[0][d] - lp.position[d]).abs());
                worst[2] = worst[2].max((lin[1][d] - lp.du[d]).abs());
            }
        }
        println!(
            "{name}: unity {:.1e}, derivative sums {:.1e}, table vs direct {:.1e}, \
             most negative value {most_negative:.1e}",
            worst[0], worst[1], worst[2]
        );
        assert!(worst[0] < 1e-13, "{name}: sum of basis {}", worst[0]);
        assert!(worst[1] < 1e-9, "{name}: derivative sums {}", worst[1]);
        assert!(worst[2] < 1e-11, "{name}: table vs direct {}", worst[2]);
    }
}

#[test]
fn linear_precision_on_planar_meshes() {
    // Control points sampled from an affine map of the plane: the limit is the same plane,
    // and along every face the limit of the affine field is affine in the control values.
    let affine = |x: f64, y: f64| [1.0 + 2.0 * x - y, 0.5 * x + 3.0 * y, -x + 0.25 * y + 2.0];
    let base = grid(5, 4, |_, _| 0.0);
    let mut data = base.clone();
    for p in &mut data.positions {
        *p = affine(p[0], p[1]);
    }
    let mut store = Store::<f64>::new(&data);
    let mesh = store.mesh(&TagOptions::default()).unwrap();
    // The plane through the affine image: n . x = c.
    let e1: [f64; 3] = [2.0, 0.5, -1.0];
    let e2 = [-1.0, 3.0, 0.25];
    let n = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    let o = affine(0.0, 0.0);
    let nn = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let (mut worst_p, mut worst_d): (f64, f64) = (0.0, 0.0);
    for (f, u, v) in sample_points(mesh.face_count(), 3) {
        let lp = evaluate(&mesh, f, u, v).unwrap();
        let d = (0..3).map(|i| n[i] * (lp.position[i] - o[i])).sum::<f64>() / nn;
        worst_p = worst_p.max(d.abs());
        // Derivatives of a planar surface lie in the plane.
        for s in [lp.du, lp.dv, lp.duu, lp.duv, lp.dvv] {
            let len = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
            let off = (0..3).map(|i| n[i] * s[i]).sum::<f64>().abs() / nn;
            worst_d = worst_d.max(off / (1.0 + len));
        }
    }
    println!("planar grid: off-plane position {worst_p:.1e}, derivatives {worst_d:.1e}");
    // Coordinates reach 20; second derivatives near corners carry 4^L round-off.
    assert!(worst_p < 1e-13 * 20.0, "off-plane position {worst_p}");
    assert!(worst_d < 1e-9, "off-plane derivatives {worst_d}");
}

fn boundary_chains(mesh: &ControlMesh<'_, f64>) -> Vec<Vec<u32>> {
    // Boundary half-edges in order, split into chains at corners.
    let nf = mesh.face_count() as u32;
    let mut next_of = std::collections::HashMap::new();
    for h in 0..3 * nf {
        if mesh.twin(h) == soapfilm_core::mesh::NONE {
            next_of.insert(mesh.origin(h), mesh.target(h));
        }
    }
    let mut chains = vec![];
    let mut seen = std::collections::HashSet::new();
    let corners: Vec<u32> = next_of
        .keys()
        .copied()
        .filter(|&v| mesh.tag(v) == VertexTag::Corner)
        .collect();
    for &c in &corners {
        let mut chain = vec![c];
        let mut v = c;
        loop {
            let w = next_of[&v];
            chain.push(w);
            seen.insert(v);
            if mesh.tag(w) == VertexTag::Corner {
                break;
            }
            v = w;
        }
        chains.push(chain);
    }
    // Closed loops without corners.
    for (&s, _) in next_of.iter() {
        if seen.contains(&s) {
            continue;
        }
        let mut chain = vec![s];
        let mut v = s;
        loop {
            seen.insert(v);
            let w = next_of[&v];
            chain.push(w);
            if w == s {
                break;
            }
            v = w;
        }
        chains.push(chain);
    }
    chains
}

fn bspline(p: [[f64; 3]; 4], t: f64) -> [f64; 3] {
    let b = [
        (1.0 - t).powi(3) / 6.0,
        (3.0 * t.powi(3) - 6.0 * t * t + 4.0) / 6.0,
        (-3.0 * t.powi(3) + 3.0 * t * t + 3.0 * t + 1.0) / 6.0,
        t.powi(3) / 6.0,
    ];
    let mut out = [0.0; 3];
    for j in 0..4 {
        for d in 0..3 {
            out[d] += b[j] * p[j][d];
        }
    }
    out
}

/// The point at parameter `t` along the half-edge from `a` to `b`, as (face, u, v).
fn on_edge(mesh: &ControlMesh<'_, f64>, a: u32, b: u32, t: f64) -> (usize, f64, f64) {
    let h = mesh.find_half_edge(a, b).unwrap();
    let f = (h / 3) as usize;
    let forward = mesh.origin(h) == a;
    let s = if forward { t } else { 1.0 - t };
    match h % 3 {
        0 => (f, s, 0.0),
        1 => (f, 1.0 - s, s),
        _ => (f, 0.0, 1.0 - s),
    }
}

#[test]
fn boundary_is_the_cubic_bspline_of_its_polygon() {
    for (name, data, creases, corners) in sample_meshes() {
        let tags = TagOptions {
            creases: &creases,
            corners: &corners,
            // Only the L's concave corner is affected.
            concave_flatness: true,
            ..Default::default()
        };
        let data = perturb(data, 0.05, 11);
        let mut store = Store::<f64>::new(&data);
        let mesh = store.mesh(&tags).unwrap();
        let pos = |v: u32| mesh.positions()[v as usize];
        let mut worst: f64 = 0.0;
        let mut count = 0;
        for chain in boundary_chains(&mesh) {
            let closed = chain.first() == chain.last() && mesh.tag(chain[0]) != VertexTag::Corner;
            let m = chain.len() - 1; // edges
            let ctrl = |i: isize| -> [f64; 3] {
                if closed {
                    pos(chain[(i.rem_euclid(m as isize)) as usize])
                } else if i < 0 {
                    let (c, p) = (pos(chain[0]), pos(chain[1]));
                    [2.0 * c[0] - p[0], 2.0 * c[1] - p[1], 2.0 * c[2] - p[2]]
                } else if i as usize > m {
                    let (c, p) = (pos(chain[m]), pos(chain[m - 1]));
                    [2.0 * c[0] - p[0], 2.0 * c[1] - p[1], 2.0 * c[2] - p[2]]
                } else {
                    pos(chain[i as usize])
                }
            };
            for i in 0..m {
                let p = [
                    ctrl(i as isize - 1),
                    ctrl(i as isize),
                    ctrl(i as isize + 1),
                    ctrl(i as isize + 2),
                ];
                for t in [0.0, 0.001, 0.1, 0.25, 0.5, 0.77, 0.999, 1.0] {
                    let (f, u, v) = on_edge(&mesh, chain[i], chain[i + 1], t);
                    let lp = evaluate(&mesh, f, u, v).unwrap();
                    let b = bspline(p, t);
                    worst = worst.max(
                        (0..3)
                            .map(|d| (b[d] - lp.position[d]).abs())
                            .fold(0.0, f64::max),
                    );
                    count += 1;
                }
            }
        }
        println!("{name}: {count} boundary points, worst {worst:.2e}");
        assert!(
            worst < 1e-12,
            "{name}: boundary off the B-spline by {worst}"
        );
    }
}

#[test]
fn derivatives_agree_with_finite_differences() {
    for (name, data, creases, corners) in sample_meshes() {
        let tags = TagOptions {
            creases: &creases,
            corners: &corners,
            // Only the L's concave corner is affected.
            concave_flatness: true,
            ..Default::default()
        };
        let mut store = Store::<f64>::new(&data);
        let mesh = store.mesh(&tags).unwrap();
        let mut r = Rng::new(5);
        let h: f64 = 1e-5;
        let mut worst = [0.0f64; 2];
        for f in 0..mesh.face_count() {
            for i in 0..6 {
                // Interior points, some near corners, away from the edges by > 2h.
                let s = if i < 3 {
                    0.05 + 0.9 * r.next_f64()
                } else {
                    0.02 * r.next_f64() + 1e-3
                };
                let (mut u, mut v) = (s * r.next_f64(), s * r.next_f64());
                if u + v > 1.0 - 1e-3 {
                    u *= 0.5;
                    v *= 0.5;
                }
                let (u, v) = (u.max(3e-5), v.max(3e-5));
                // Near an irregular corner the limit is only C1 there: the step shrinks
                // with the distance to the nearest corner, as truncation error demands.
                let w = 1.0 - u - v;
                let near = (u * u + v * v)
                    .sqrt()
                    .min(((1.0 - u).powi(2) + v * v).sqrt())
                    .min((u * u + (1.0 - v).powi(2)).sqrt());
                let h = (h * near.min(1.0) * 10.0).min(h).min(0.3 * u.min(v).min(w));
                let e = |u: f64, v: f64| evaluate(&mesh, f, u, v).unwrap();
                let c = e(u, v);
                let (pu, mu, pv, mv) = (e(u + h, v), e(u - h, v), e(u, v + h), e(u, v - h));
                for d in 0..3 {
                    let fdu = (pu.position[d] - mu.position[d]) / (2.0 * h);
                    let fdv = (pv.position[d] - mv.position[d]) / (2.0 * h);
                    let scale = 1.0 + c.du[d].abs().max(c.dv[d].abs());
                    worst[0] = worst[0]
                        .max((fdu - c.du[d]).abs() / scale)
                        .max((fdv - c.dv[d]).abs() / scale);
                    let fduu = (pu.du[d] - mu.du[d]) / (2.0 * h);
                    let fduv = (pv.du[d] - mv.du[d]) / (2.0 * h);
                    let fdvv = (pv.dv[d] - mv.dv[d]) / (2.0 * h);
                    let s2 = 1.0 + c.duu[d].abs().max(c.duv[d].abs()).max(c.dvv[d].abs());
                    worst[1] = worst[1]
                        .max((fduu - c.duu[d]).abs() / s2)
                        .max((fduv - c.duv[d]).abs() / s2)
                        .max((fdvv - c.dvv[d]).abs() / s2);
                }
            }
        }
        println!("{name}: first {:.1e}, second {:.1e}", worst[0], worst[1]);
        assert!(
            worst[0] < 1e-6,
            "{name}: first derivatives off by {}",
            worst[0]
        );
        assert!(
            worst[1] < 1e-4,
            "{name}: second derivatives off by {}",
            worst[1]
        );
    }
}

#[test]
fn c1_across_every_shared_edge() {
    for (name, data, creases, corners) in sample_meshes() {
        let tags = TagOptions {
            creases: &creases,
            corners: &corners,
            // Only the L's concave corner is affected.
            concave_flatness: true,
            ..Default::default()
        };
        let mut store = Store::<f64>::new(&data);
        let mesh = store.mesh(&tags).unwrap();
        let nf = mesh.face_count() as u32;
        let mut worst = [0.0f64; 2];
        for h in 0..3 * nf {
            let t = mesh.twin(h);
            if t == soapfilm_core::mesh::NONE || t < h {
                continue;
            }
            let (a, b) = (mesh.origin(h), mesh.target(h));
            for s in [1e-4, 0.01, 0.2, 0.5, 0.9, 0.9999] {
                let (f1, u1, v1) = {
                    let f = (h / 3) as usize;
                    match h % 3 {
                        0 => (f, s, 0.0),
                        1 => (f, 1.0 - s, s),
                        _ => (f, 0.0, 1.0 - s),
                    }
                };
                // Same point from the twin's face: the twin runs b -> a.
                let (f2, u2, v2) = {
                    let f = (t / 3) as usize;
                    let s = 1.0 - s;
                    match t % 3 {
                        0 => (f, s, 0.0),
                        1 => (f, 1.0 - s, s),
                        _ => (f, 0.0, 1.0 - s),
                    }
                };
                let p1 = evaluate(&mesh, f1, u1, v1).unwrap();
                let p2 = evaluate(&mesh, f2, u2, v2).unwrap();
                let dp = (0..3)
                    .map(|d| (p1.position[d] - p2.position[d]).abs())
                    .fold(0.0, f64::max);
                worst[0] = worst[0].max(dp);
                if !mesh.is_crease(h) {
                    let (n1, n2) = (p1.normal(), p2.normal());
                    let dn = (0..3).map(|d| (n1[d] - n2[d]).abs()).fold(0.0, f64::max);
                    worst[1] = worst[1].max(dn);
                }
                let _ = (a, b);
            }
        }
        println!(
            "{name}: position jump {:.1e}, normal jump {:.1e}",
            worst[0], worst[1]
        );
        assert!(
            worst[0] < 1e-12,
            "{name}: positions differ across an edge by {}",
            worst[0]
        );
        assert!(
            worst[1] < 1e-10,
            "{name}: normals differ across an edge by {}",
            worst[1]
        );
    }
}

#[test]
fn refinement_converges_to_the_limit() {
    // Control points of a refined regular mesh approach the limit surface at O(4^-L).
    let data = perturb(torus(6, 6), 0.1, 8);
    let mut store = Store::<f64>::new(&data);
    let base = store.mesh(&TagOptions::default()).unwrap();
    let mut errors = vec![];
    for levels in 1..=4 {
        let corners = dyadic_corners(base.face_count(), levels);
        let e = with_refined(&base, Refinement::Loop, levels, |fine| {
            let mut worst: f64 = 0.0;
            for (cf, (f0, uv)) in corners.iter().enumerate() {
                let v = fine.face(cf)[0];
                let p = fine.positions()[v as usize];
                let lp = evaluate(&base, *f0 as usize, uv[0][0], uv[0][1]).unwrap();
                worst = worst.max(
                    (0..3)
                        .map(|d| (p[d] - lp.position[d]).abs())
                        .fold(0.0, f64::max),
                );
            }
            worst
        });
        errors.push(e);
    }
    println!("control points vs limit: {errors:?}");
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!(ratio > 3.5 && ratio < 4.5, "convergence ratio {ratio}");
    }
}

#[test]
fn f32_agrees_with_f64() {
    for (name, data, creases, corners) in sample_meshes() {
        let tags = TagOptions {
            creases: &creases,
            corners: &corners,
            // Only the L's concave corner is affected.
            concave_flatness: true,
            ..Default::default()
        };
        let mut s64 = Store::<f64>::new(&data);
        let mut s32 = Store::<f32>::new(&data);
        let m64 = s64.mesh(&tags).unwrap();
        let m32 = s32.mesh(&tags).unwrap();
        let mut worst: f64 = 0.0;
        for (f, u, v) in sample_points(m64.face_count(), 9) {
            let (u32_, v32_) = (u as f32, v as f32);
            if u32_ + v32_ > 1.0 {
                continue;
            }
            let a = evaluate(&m64, f, u32_ as f64, v32_ as f64).unwrap();
            let b = evaluate(&m32, f, u32_, v32_).unwrap();
            for d in 0..3 {
                let ep = (a.position[d] - b.position[d] as f64).abs() / (1.0 + a.position[d].abs());
                // At an irregular vertex `du` is the limit-mask tangent; at a corner whose
                // sector angle is near pi that formula divides by sin(alpha), so it is
                // compared in the refinement tests, not here.
                let ed = if a.singular {
                    0.0
                } else {
                    (a.du[d] - b.du[d] as f64).abs() / (1.0 + a.du[d].abs())
                };
                if ep.max(ed) > worst && std::env::var("SOAPFILM_DEBUG").is_ok() {
                    println!("  face {f} ({u32_}, {v32_}) d{d}: position {ep:.1e} du {ed:.1e}");
                }
                worst = worst.max(ep).max(ed);
            }
        }
        println!("{name}: f32 vs f64 {worst:.1e}");
        // About 16 f32 ulps at unit scale: f32 precision, not a loose bound.
        assert!(worst < 2e-6, "{name}: f32 differs from f64 by {worst}");
    }
}

/// Angle between the limit normal at `2^-level` from the corner, on each face of its
/// sector, and the corner's normal (the plane of its two boundary tangents); the worst
/// over the faces, per level.
fn corner_normal_defects(data: &MeshData, tags: &TagOptions<'_>, corner: u32) -> Vec<f64> {
    let mut store = Store::<f64>::new(data);
    let mesh = store.mesh(tags).unwrap();
    let (_, n0) = vertex_limit(&mesh, corner).unwrap();
    let mut out = vec![];
    for level in [3, 6, 9, 12, 15, 18] {
        let t = 2f64.powi(-level);
        let mut worst: f64 = 0.0;
        for f in 0..mesh.face_count() {
            let Some(slot) = mesh.face(f).iter().position(|&v| v == corner) else {
                continue;
            };
            let (u, v) = match slot {
                0 => (t, t),
                1 => (1.0 - 2.0 * t, t),
                _ => (t, 1.0 - 2.0 * t),
            };
            let n = evaluate(&mesh, f, u, v).unwrap().normal();
            let c = n[0] * n0[0] + n[1] * n0[1] + n[2] * n0[2];
            worst = worst.max(c.clamp(-1.0, 1.0).acos());
        }
        out.push(worst);
    }
    out
}

#[test]
fn concave_corners_have_a_tangent_plane() {
    // Biermann's rules alone leave the interior spokes of a sector wider than pi with an
    // eigenvalue above the tangent pair's 1/2, so the normals next to the corner do not
    // tend to the plane of the two boundary tangents; the flatness modification does.
    let (data, corner) = l_shape(2, |x, y| 0.1 * x * y - 0.03 * x * x + 0.02 * y * y);
    for degrees in [270.0, 300.0, 330.0] {
        let angles = [(corner, f64::to_radians(degrees))];
        let tags = TagOptions {
            corners: &[corner],
            corner_angles: &angles,
            concave_flatness: true,
            ..Default::default()
        };
        let d = corner_normal_defects(&data, &tags, corner);
        println!("{degrees} degrees: normal defects at 2^-3 .. 2^-18: {d:?}");
        for w in d.windows(2) {
            assert!(w[1] < w[0], "{degrees} degrees: defects do not fall: {d:?}");
        }
        assert!(d[5] < 1e-3, "{degrees} degrees: no tangent plane: {d:?}");
    }
}
