//! Direct evaluation at dyadic points equals refinement followed by the limit masks, on
//! closed meshes with valences 3..=9, open meshes with creases and corners, and both betas.

use soapfilm_core::mesh::TagOptions;
use soapfilm_core::refine::Refinement;
use soapfilm_core::{evaluate, vertex_limit, Beta, ControlMesh};
use soapfilm_tests::*;

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Returns (worst position error, worst normal error) over all dyadic points.
fn check_dyadic(data: &MeshData, tags: &TagOptions<'_>, levels: u32) -> (f64, f64) {
    let mut store = Store::<f64>::new(data);
    let base = store.mesh(tags).expect("valid mesh");
    let corners = dyadic_corners(base.face_count(), levels);
    with_refined(
        &base,
        Refinement::Loop,
        levels,
        |fine: &ControlMesh<'_, f64>| {
            let mut worst_p: f64 = 0.0;
            let mut worst_n: f64 = 0.0;
            for (cf, (f0, uv)) in corners.iter().enumerate() {
                let verts = fine.face(cf);
                for k in 0..3 {
                    let (p_ref, n_ref) = vertex_limit(fine, verts[k]).unwrap();
                    let lp = evaluate(&base, *f0 as usize, uv[k][0], uv[k][1]).unwrap();
                    worst_p = worst_p.max(dist(p_ref, lp.position));
                    let n = lp.normal();
                    // Normals at tagged vertices inside the mesh depend on the sector chosen.
                    if fine.is_boundary_vertex(verts[k])
                        || fine.tag(verts[k]) == soapfilm_core::VertexTag::Smooth
                    {
                        worst_n = worst_n.max(
                            dist(n, n_ref)
                                .min(dist(n, n_ref.map(|x| -x)))
                                .min(dist(n, n_ref)),
                        );
                    }
                }
            }
            (worst_p, worst_n)
        },
    )
}

fn assert_dyadic(name: &str, data: MeshData, tags: TagOptions<'_>, levels: u32) {
    let (p, n) = check_dyadic(&data, &tags, levels);
    println!("{name}: position {p:.3e}, normal {n:.3e}");
    assert!(p < 1e-12, "{name}: position error {p:e}");
    assert!(n < 1e-9, "{name}: normal error {n:e}");
}

#[test]
fn closed_meshes_valence_3_to_9() {
    assert_dyadic(
        "tetrahedron",
        perturb(tetrahedron(), 0.1, 1),
        TagOptions::default(),
        3,
    );
    assert_dyadic(
        "octahedron",
        perturb(octahedron(), 0.1, 2),
        TagOptions::default(),
        3,
    );
    assert_dyadic(
        "icosahedron",
        perturb(icosahedron(), 0.1, 3),
        TagOptions::default(),
        2,
    );
    for n in [3, 5, 6, 7, 8, 9] {
        assert_dyadic(
            &format!("bipyramid {n}"),
            perturb(bipyramid(n), 0.1, n as u64),
            TagOptions::default(),
            3,
        );
    }
    assert_dyadic(
        "torus",
        perturb(torus(6, 5), 0.1, 9),
        TagOptions::default(),
        2,
    );
}

#[test]
fn warren_beta() {
    let tags = TagOptions {
        beta: Beta::Warren,
        ..Default::default()
    };
    assert_dyadic(
        "icosahedron warren",
        perturb(icosahedron(), 0.1, 3),
        tags,
        2,
    );
    assert_dyadic("bipyramid 7 warren", perturb(bipyramid(7), 0.1, 3), tags, 3);
}

#[test]
fn open_meshes_with_creases_and_corners() {
    assert_dyadic(
        "grid",
        grid(4, 3, |x, y| 0.1 * x * y - 0.05 * x * x),
        TagOptions::default(),
        3,
    );
    for k in 1..=6 {
        assert_dyadic(
            &format!("fan sector k={k}"),
            open_fan(7, k),
            TagOptions::default(),
            3,
        );
    }
    assert_dyadic(
        "open fan closed ring",
        open_fan(5, 5),
        TagOptions::default(),
        3,
    );
}

#[test]
fn interior_creases_and_user_corners() {
    let data = grid(4, 4, |x, y| 0.2 * (x - 2.0) * (y - 1.5));
    // Crease along the row y = 2 (vertices 10..=14), a corner in its middle.
    let creases: Vec<[u32; 2]> = (10..14).map(|i| [i, i + 1]).collect();
    let tags = TagOptions {
        creases: &creases,
        corners: &[12],
        ..Default::default()
    };
    assert_dyadic("grid with interior crease and corner", data, tags, 3);
}

#[test]
fn concave_corner_with_the_flatness_modification() {
    // The re-entrant corner of an L: 4 faces over 270 degrees, tagged as a corner.
    let (data, corner) = l_shape(2, |x, y| 0.1 * x * y - 0.03 * x * x + 0.02 * y * y);
    let tags = TagOptions {
        corners: &[corner],
        concave_flatness: true,
        ..Default::default()
    };
    assert_dyadic("L-shape concave corner", data.clone(), tags, 3);
    // The same with a 300-degree sector forced on a corner of 4 faces.
    let angles = [(corner, 300f64.to_radians())];
    let tags = TagOptions {
        corners: &[corner],
        corner_angles: &angles,
        concave_flatness: true,
        ..Default::default()
    };
    assert_dyadic("L-shape 300-degree corner", data, tags, 3);
}
