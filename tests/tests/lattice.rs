//! Faces next to a regular crease are one box-spline patch over a lattice with phantom
//! points: the mesh finds exactly the faces the evaluator's neighbourhood finds, and the
//! direct patch equals evaluation through the refined neighbourhood.

use soapfilm_core::eval::evaluate_refined;
use soapfilm_core::mesh::TagOptions;
use soapfilm_core::refine::Refinement;
use soapfilm_core::region::Region;
use soapfilm_core::region::REGION_VERTICES;
use soapfilm_core::tables::{point_stencil, FacePoint, StencilWorkspace};
use soapfilm_core::{evaluate, ControlMesh, LimitPoint};
use soapfilm_tests::*;

/// Largest difference of position, first and second derivatives.
fn gap(a: &LimitPoint<f64>, b: &LimitPoint<f64>) -> f64 {
    let rows = |p: &LimitPoint<f64>| [p.position, p.du, p.dv, p.duu, p.duv, p.dvv];
    let (ra, rb) = (rows(a), rows(b));
    let mut g: f64 = 0.0;
    for k in 0..6 {
        for d in 0..3 {
            g = g.max((ra[k][d] - rb[k][d]).abs());
        }
    }
    g
}

const POINTS: [(f64, f64); 6] = [
    (0.2, 0.3),
    (0.0, 0.0),
    (1.0, 0.0),
    (0.5, 0.5),
    (0.05, 0.9),
    (0.7, 0.1),
];

/// Checks every face of `mesh`; returns (lattice faces with phantoms, all lattice faces).
fn check(name: &str, mesh: &ControlMesh<'_, f64>) -> (usize, usize) {
    let mut ws = Box::new(StencilWorkspace::<f64>::new());
    let (mut crease, mut lattice) = (0, 0);
    for f in 0..mesh.face_count() {
        let region = Region::from_mesh(mesh, f).unwrap();
        assert_eq!(
            mesh.is_lattice_face(f),
            region.is_box_spline_patch(),
            "{name}: face {f}: the mesh and its neighbourhood disagree"
        );
        let Some(st) = mesh.lattice_stencil(f) else {
            continue;
        };
        lattice += 1;
        if st.iter().any(|p| p.is_phantom()) {
            crease += 1;
            assert!(!mesh.is_regular_face(f));
        }
        // The lattice's corners 4, 5, 8 are the face's.
        assert_eq!(
            [st[4].a, st[5].a, st[8].a],
            mesh.face(f),
            "{name}: face {f}"
        );
        for (u, v) in POINTS {
            let direct = evaluate(mesh, f, u, v).unwrap();
            let refined = evaluate_refined(mesh, f, u, v).unwrap();
            let g = gap(&direct, &refined);
            assert!(g < 1e-12, "{name}: face {f} at ({u}, {v}): {g:e}");
            // The stencil's weights reproduce the same point.
            let mut vs = [0u32; REGION_VERTICES];
            let mut wt = [[0.0; 6]; REGION_VERTICES];
            let p = FacePoint {
                face: f as u32,
                u,
                v,
            };
            let (n, _) = point_stencil(mesh, p, &mut vs, &mut wt, &mut ws).unwrap();
            let pos = mesh.positions();
            for k in 0..6 {
                let mut x = [0.0; 3];
                for e in 0..n {
                    for d in 0..3 {
                        x[d] += wt[e][k] * pos[vs[e] as usize][d];
                    }
                }
                let want = [
                    refined.position,
                    refined.du,
                    refined.dv,
                    refined.duu,
                    refined.duv,
                    refined.dvv,
                ][k];
                for d in 0..3 {
                    assert!((x[d] - want[d]).abs() < 1e-12, "{name}: face {f} row {k}");
                }
            }
        }
    }
    (crease, lattice)
}

#[test]
fn grids_with_corners_have_crease_lattice_faces() {
    for (m, n) in [(2, 2), (3, 5), (8, 8)] {
        let data = perturb(grid(m, n, |x, y| 0.1 * (x * y).sin()), 0.05, 7);
        let mut store = Store::<f64>::new(&data);
        let mesh = store.mesh(&TagOptions::default()).unwrap();
        let (crease, lattice) = check("grid", &mesh);
        if m >= 8 {
            // Every boundary-ring face but those at the corners.
            assert!(crease > 4 * 8, "{crease} crease faces of {lattice}");
        }
        // Right-angled corners tagged at every grid corner.
        let nv = (m + 1) * (n + 1);
        let corners = [0, m as u32, nv as u32 - 1, (n * (m + 1)) as u32];
        let angles = corners.map(|c| (c, std::f64::consts::FRAC_PI_2));
        let tags = TagOptions {
            corners: &corners,
            corner_angles: &angles,
            ..Default::default()
        };
        let mut store = Store::<f64>::new(&data);
        let mesh = store.mesh(&tags).unwrap();
        check("grid with corners", &mesh);
    }
}

#[test]
fn fans_creases_and_refined_meshes() {
    for n in 3..=8 {
        for k in 1..=n {
            let data = open_fan(n, k);
            let mut store = Store::<f64>::new(&data);
            let mesh = store.mesh(&TagOptions::default()).unwrap();
            check("fan", &mesh);
            // Two levels finer: regular crease vertices appear along the boundary.
            with_refined(&mesh, Refinement::Loop, 2, |fine: &ControlMesh<'_, f64>| {
                check("refined fan", fine);
            });
        }
    }
    // An interior crease across a grid: crease vertices with two sectors of three faces.
    let data = perturb(grid(6, 6, |x, y| 0.05 * (x + 2.0 * y).sin()), 0.05, 3);
    let creases: Vec<[u32; 2]> = (0..6).map(|i| [7 * 3 + i, 7 * 3 + i + 1]).collect();
    let tags = TagOptions {
        creases: &creases,
        ..Default::default()
    };
    let mut store = Store::<f64>::new(&data);
    let mesh = store.mesh(&tags).unwrap();
    let (crease, _) = check("interior crease", &mesh);
    assert!(crease > 0);
    let (l, corner) = l_shape(4, |x, y| 0.1 * (x - y).sin());
    let mut store = Store::<f64>::new(&l);
    let mesh = store
        .mesh(&TagOptions {
            corners: &[corner],
            ..Default::default()
        })
        .unwrap();
    check("L", &mesh);
}
