//! Refinement keeps tags: after one level of extended Loop refinement the limit surface is
//! the same at every (non-dyadic) point, creases stay creases and corners corners; linear
//! refinement keeps the control polyhedron and the boundary polygon's vertices.

use proptest::prelude::*;
use soapfilm_core::mesh::TagOptions;
use soapfilm_core::refine::Refinement;
use soapfilm_core::{evaluate, ControlMesh, VertexTag};
use soapfilm_tests::*;

/// Parameters in the parent face of a point `(u, v)` of child `4 f + k`, whose corners are
/// `(v0, ab, ca)`, `(v1, bc, ab)`, `(v2, ca, bc)`, `(bc, ca, ab)`.
fn to_parent(k: usize, u: f64, v: f64) -> (f64, f64) {
    match k {
        0 => (u / 2.0, v / 2.0),
        1 => (1.0 - u / 2.0 - v / 2.0, u / 2.0),
        2 => (v / 2.0, 1.0 - u / 2.0 - v / 2.0),
        _ => ((1.0 - u) / 2.0, (1.0 - v) / 2.0),
    }
}

fn same_limit_after_loop_refinement(data: &MeshData, tags: &TagOptions<'_>, seed: u64) -> f64 {
    let mut store = Store::<f64>::new(data);
    let base = store.mesh(tags).unwrap();
    with_refined(&base, Refinement::Loop, 1, |fine: &ControlMesh<'_, f64>| {
        let mut r = soapfilm_tests::Rng::new(seed);
        let mut worst: f64 = 0.0;
        for cf in 0..fine.face_count() {
            let (mut u, mut v) = (r.next_f64(), r.next_f64());
            if u + v > 1.0 {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            let (pu, pv) = to_parent(cf % 4, u, v);
            let a = evaluate(fine, cf, u, v).unwrap();
            let b = evaluate(&base, cf / 4, pu, pv).unwrap();
            for d in 0..3 {
                worst = worst.max((a.position[d] - b.position[d]).abs());
            }
        }
        worst
    })
}

#[test]
fn loop_refinement_keeps_the_limit_surface() {
    let g = grid(4, 4, |x, y| 0.2 * (x - 2.0) * (y - 1.5));
    let creases: Vec<[u32; 2]> = (10..14).map(|i| [i, i + 1]).collect();
    let tags = TagOptions {
        creases: &creases,
        corners: &[12],
        ..Default::default()
    };
    let cases: Vec<(&str, MeshData, TagOptions<'_>)> = vec![
        (
            "icosahedron",
            perturb(icosahedron(), 0.1, 1),
            TagOptions::default(),
        ),
        ("fan k=2", open_fan(7, 2), TagOptions::default()),
        ("fan k=5", open_fan(7, 5), TagOptions::default()),
        (
            "grid",
            grid(3, 3, |x, y| 0.1 * x * y),
            TagOptions::default(),
        ),
        ("grid crease corner", g, tags),
    ];
    for (name, data, tags) in cases {
        let e = same_limit_after_loop_refinement(&data, &tags, 3);
        println!("{name}: {e:.1e}");
        assert!(e < 1e-12, "{name}: limit moved by {e} under refinement");
    }
}

#[test]
fn refinement_keeps_crease_and_corner_tags() {
    let g = grid(4, 4, |x, y| 0.2 * (x - 2.0) * (y - 1.5));
    let creases: Vec<[u32; 2]> = (10..14).map(|i| [i, i + 1]).collect();
    let tags = TagOptions {
        creases: &creases,
        corners: &[12],
        ..Default::default()
    };
    let mut store = Store::<f64>::new(&g);
    let base = store.mesh(&tags).unwrap();
    for kind in [Refinement::Loop, Refinement::Linear] {
        with_refined(&base, kind, 2, |fine| {
            let nv = base.vertex_count() as u32;
            for v in 0..nv {
                assert_eq!(fine.tag(v), base.tag(v), "vertex {v} changed its tag");
            }
            // Every new vertex on the old crease row y = 2 is a crease vertex; the row
            // stays a chain of crease edges.
            let mut crease_vertices = 0;
            for v in nv..fine.vertex_count() as u32 {
                let p = fine.positions()[v as usize];
                if kind == Refinement::Linear
                    && (p[1] - 2.0).abs() < 1e-12
                    && p[0] > 0.0
                    && p[0] < 4.0
                {
                    assert_eq!(fine.tag(v), VertexTag::Crease, "vertex {v} at {p:?}");
                    crease_vertices += 1;
                }
            }
            if kind == Refinement::Linear {
                assert_eq!(crease_vertices, 12);
                // Linear refinement leaves the control polyhedron where it was.
                for (v, p) in base.positions().iter().enumerate() {
                    assert_eq!(fine.positions()[v], *p);
                }
            }
        });
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    /// On random bipyramids (apex valence 3..=9) with random perturbations, the stencil
    /// table and direct evaluation agree and refinement does not move the limit.
    #[test]
    fn random_closed_meshes(n in 3usize..=9, seed in 0u64..1000, amount in 0.0f64..0.3) {
        let data = perturb(bipyramid(n), amount, seed);
        let e = same_limit_after_loop_refinement(&data, &TagOptions::default(), seed);
        prop_assert!(e < 1e-12, "limit moved by {}", e);
    }

    /// Random fans: an open boundary with a crease sector of k faces, and random points.
    #[test]
    fn random_open_fans(k in 1usize..=6, seed in 0u64..1000, amount in 0.0f64..0.2) {
        let data = perturb(open_fan(7, k), amount, seed);
        let e = same_limit_after_loop_refinement(&data, &TagOptions::default(), seed);
        prop_assert!(e < 1e-12, "limit moved by {}", e);
    }
}

/// The angle between two edges from `c`.
fn angle_at(c: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let (u, v) = (
        [a[0] - c[0], a[1] - c[1], a[2] - c[2]],
        [b[0] - c[0], b[1] - c[1], b[2] - c[2]],
    );
    let dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    let n = |w: [f64; 3]| (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    (dot / (n(u) * n(v))).acos()
}

/// `corner_sector_angle` gives back the angle the rules were built with (measured on the
/// control mesh, or given), at every level, so a written control mesh can be tagged again
/// with it; a corner whose sectors differ, and a vertex that is not a corner, have none.
#[test]
fn corner_sector_angles_are_the_rules_angles_at_every_level() {
    let data = grid(3, 3, |x, y| 0.1 * x * y - 0.05 * x * x);
    let p = &data.positions;
    // Vertex 0 = (0, 0): faces (0, 1, 5) and (0, 5, 4); vertex 3 = (3, 0): face (2, 3, 7).
    let measured0 = angle_at(p[0], p[1], p[5]) + angle_at(p[0], p[5], p[4]);
    let measured3 = angle_at(p[3], p[7], p[2]);
    // Vertex 5 = (1, 1) with creases to 4 (left) and 9 (up): sectors of about 90 and 270
    // degrees.
    let tags = TagOptions {
        corners: &[0, 15, 5],
        creases: &[[4, 5], [5, 9]],
        corner_angles: &[(15, 2.0)],
        ..Default::default()
    };
    let mut store = Store::<f64>::new(&data);
    let base = store.mesh(&tags).unwrap();
    let want = [
        (0, Some(measured0)),
        (3, Some(measured3)),
        (15, Some(2.0)),
        (5, None),
        (1, None),
        (6, None),
    ];
    for (v, a) in want {
        match (base.corner_sector_angle(v), a) {
            (Some(got), Some(a)) => assert!((got - a).abs() < 1e-12, "vertex {v}: {got} vs {a}"),
            (None, None) => {}
            (got, a) => panic!("vertex {v}: {got:?} vs {a:?}"),
        }
    }
    let at_base: Vec<Option<f64>> = (0..16).map(|v| base.corner_sector_angle(v)).collect();
    with_refined(&base, Refinement::Loop, 2, |fine: &ControlMesh<'_, f64>| {
        for v in 0..16u32 {
            assert_eq!(
                fine.corner_sector_angle(v),
                at_base[v as usize],
                "vertex {v}"
            );
        }
    });
}
