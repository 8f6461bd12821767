//! Unit tests of the core: box-spline table checks, rule constants, mesh validation.

extern crate std;
use crate::boxspline::basis;
use crate::buffer::Buffer;
use crate::mesh::{ControlMesh, MeshError, MeshIndex, MeshLayout, TagOptions, NONE};
use crate::rules::{gamma_of_theta, Beta};
use std::vec;
use std::vec::Vec;

const LATTICE: [[f64; 2]; 12] = [
    [0.0, -1.0],
    [1.0, -1.0],
    [2.0, -1.0],
    [-1.0, 0.0],
    [0.0, 0.0],
    [1.0, 0.0],
    [2.0, 0.0],
    [-1.0, 1.0],
    [0.0, 1.0],
    [1.0, 1.0],
    [-1.0, 2.0],
    [0.0, 2.0],
];

#[test]
fn box_spline_partition_positivity_linear_precision() {
    let n = 40;
    for i in 0..=n {
        for j in 0..=(n - i) {
            let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
            let b = basis::<f64>(s, t);
            let mut sum = [0.0; 6];
            let mut lin = [[0.0; 2]; 3];
            for (k, row) in b.iter().enumerate() {
                assert!(row[0] >= -1e-16, "B{k}({s},{t}) = {}", row[0]);
                for d in 0..6 {
                    sum[d] += row[d];
                }
                for c in 0..2 {
                    lin[0][c] += row[0] * LATTICE[k][c];
                    lin[1][c] += row[1] * LATTICE[k][c];
                    lin[2][c] += row[2] * LATTICE[k][c];
                }
            }
            assert!((sum[0] - 1.0).abs() < 1e-15);
            for d in 1..6 {
                assert!(sum[d].abs() < 1e-14, "derivative {d} sums to {}", sum[d]);
            }
            assert!((lin[0][0] - s).abs() < 1e-15 && (lin[0][1] - t).abs() < 1e-15);
            assert!((lin[1][0] - 1.0).abs() < 1e-14 && lin[1][1].abs() < 1e-14);
            assert!(lin[2][0].abs() < 1e-14 && (lin[2][1] - 1.0).abs() < 1e-14);
        }
    }
    let b = basis::<f64>(0.0, 0.0);
    assert_eq!(b[4][0], 0.5);
    for k in [0, 1, 3, 5, 7, 8] {
        assert!((b[k][0] - 1.0 / 12.0).abs() < 1e-16);
    }
    for k in [2, 6, 9, 10, 11] {
        assert_eq!(b[k][0], 0.0);
    }
}

#[test]
fn box_spline_derivatives_match_finite_differences() {
    let h = 1e-6;
    for &(s, t) in &[(0.2, 0.3), (0.6, 0.1), (0.05, 0.9)] {
        let c = basis::<f64>(s, t);
        let (ps, ms) = (basis::<f64>(s + h, t), basis::<f64>(s - h, t));
        let (pt, mt) = (basis::<f64>(s, t + h), basis::<f64>(s, t - h));
        for k in 0..12 {
            assert!(((ps[k][0] - ms[k][0]) / (2.0 * h) - c[k][1]).abs() < 1e-8);
            assert!(((pt[k][0] - mt[k][0]) / (2.0 * h) - c[k][2]).abs() < 1e-8);
            assert!(((ps[k][1] - ms[k][1]) / (2.0 * h) - c[k][3]).abs() < 1e-7);
            assert!(((pt[k][1] - mt[k][1]) / (2.0 * h) - c[k][4]).abs() < 1e-7);
            assert!(((pt[k][2] - mt[k][2]) / (2.0 * h) - c[k][5]).abs() < 1e-7);
        }
    }
}

#[test]
fn gamma_values_of_math_md() {
    let expect = [
        (2, 0.5),
        (3, 0.375),
        (4, 0.323223),
        (5, 0.297746),
        (6, 0.283494),
    ];
    for (k, g) in expect {
        let got = gamma_of_theta(core::f64::consts::PI / k as f64);
        assert!((got - g).abs() < 5e-7, "k = {k}: {got}");
    }
    // Loop's beta for valence 6 is 1/16, Warren's 3/48.
    assert!((Beta::Loop.weight::<f64>(6) - 1.0 / 16.0).abs() < 1e-16);
    assert_eq!(Beta::Warren.weight::<f64>(3), 3.0 / 16.0);
}

/// Builds the mesh with `u32` and with `u16` indices: both must agree on the outcome.
fn build(
    positions: &[[f64; 3]],
    faces: &[[u32; 3]],
    tags: &TagOptions<'_>,
) -> Result<(), MeshError> {
    let wide = build_as::<u32>(positions, faces, tags);
    let narrow = build_as::<u16>(positions, faces, tags);
    assert_eq!(wide, narrow, "u32 and u16 meshes disagree");
    wide
}

fn build_as<I: MeshIndex>(
    positions: &[[f64; 3]],
    faces: &[[u32; 3]],
    tags: &TagOptions<'_>,
) -> Result<(), MeshError> {
    let l = MeshLayout::new(positions.len(), faces.len());
    let mut p: Vec<[f64; 3]> = positions.to_vec();
    let f: Vec<[I; 3]> = faces.iter().map(|t| t.map(I::store)).collect();
    let mut w = vec![I::default(); l.words()];
    let mut b = vec![0u8; l.bytes()];
    let mut s = vec![0.0f64; l.scalars()];
    ControlMesh::new(&mut p, &f, &mut w, &mut b, &mut s, tags).map(|_| ())
}

/// A `n x n` grid of squares split along one diagonal, gently curved.
fn grid_mesh(n: usize) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut p = vec![];
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f64, j as f64);
            p.push([x, y, 0.1 * libm::sin(x + 2.0 * y)]);
        }
    }
    let mut f = vec![];
    for j in 0..n {
        for i in 0..n {
            f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (p, f)
}

#[test]
fn u16_and_u32_meshes_have_the_same_topology() {
    let (p, f) = grid_mesh(7);
    let l = MeshLayout::new(p.len(), f.len());
    let mut p32 = p.clone();
    let mut w32 = vec![0u32; l.words()];
    let (mut b32, mut s32) = (vec![0u8; l.bytes()], vec![0.0; l.scalars()]);
    let tags = TagOptions {
        corners: &[0, 7, 63],
        ..Default::default()
    };
    let m32 = ControlMesh::new(&mut p32, &f, &mut w32, &mut b32, &mut s32, &tags).unwrap();
    let f16: Vec<[u16; 3]> = f.iter().map(|t| t.map(|x| x as u16)).collect();
    let mut p16 = p.clone();
    // Storage that held something else before: nothing of it may show through.
    let mut w16 = vec![0x5a5a_u16; l.words()];
    let (mut b16, mut s16) = (vec![0xffu8; l.bytes()], vec![7.0; l.scalars()]);
    let m16 = ControlMesh::new(&mut p16, &f16, &mut w16, &mut b16, &mut s16, &tags).unwrap();
    let mut boundary = 0;
    for h in 0..3 * f.len() as u32 {
        assert_eq!(m32.twin(h), m16.twin(h), "half-edge {h}");
        assert_eq!(m32.origin(h), m16.origin(h));
        assert_eq!(m32.is_crease(h), m16.is_crease(h));
        assert_eq!(m32.corner_gamma(h), m16.corner_gamma(h));
        let t = m32.twin(h);
        if t == NONE {
            boundary += 1;
        } else {
            // Twins are each other's, run the other way.
            assert_eq!(m32.twin(t), h);
            assert_eq!(
                (m32.origin(t), m32.target(t)),
                (m32.target(h), m32.origin(h))
            );
        }
    }
    assert_eq!(boundary, 4 * 7, "the grid's boundary edges");
    for v in 0..p.len() as u32 {
        assert_eq!(m32.vertex_edge(v), m16.vertex_edge(v));
        assert_eq!(m32.tag(v), m16.tag(v));
    }
    for face in 0..f.len() {
        assert_eq!(m32.is_regular_face(face), m16.is_regular_face(face));
    }
    // Too many half-edges for u16 indices: rejected, not wrapped.
    let (p, f) = grid_mesh(105);
    assert_eq!(build_as::<u32>(&p, &f, &TagOptions::default()), Ok(()));
    assert_eq!(
        build_as::<u16>(&p, &f, &TagOptions::default()),
        Err(MeshError::TooLarge)
    );
}

#[test]
fn accessors_answer_none_past_the_mesh() {
    let (p, f) = grid_mesh(3);
    let l = MeshLayout::new(p.len(), f.len());
    let mut p = p.clone();
    let mut w = vec![0u16; l.words()];
    let (mut b, mut s) = (vec![0u8; l.bytes()], vec![0.0; l.scalars()]);
    let f16: Vec<[u16; 3]> = f.iter().map(|t| t.map(|x| x as u16)).collect();
    let tags = TagOptions::default();
    let m = ControlMesh::new(&mut p, &f16, &mut w, &mut b, &mut s, &tags).unwrap();
    let (nv, nh) = (m.vertex_count() as u32, 3 * m.face_count() as u32);
    for h in [nh, nh + 1, nh + 2, 1 << 20, NONE - 1, NONE] {
        assert_eq!((m.twin(h), m.origin(h), m.target(h)), (NONE, NONE, NONE));
        assert!(!m.is_crease(h));
        assert_eq!(m.corner_gamma(h), 0.375);
    }
    for v in [nv, NONE] {
        assert_eq!(m.vertex_edge(v), NONE);
        assert_eq!(m.tag(v), crate::rules::VertexTag::Smooth);
        assert!(!m.is_boundary_vertex(v));
        assert_eq!(m.for_each_outgoing(v, |_, _| panic!("no outgoing edge")), 0);
        assert_eq!(m.find_half_edge(v, 0), None);
    }
    let nf = m.face_count();
    assert_eq!(m.face(nf), [NONE; 3]);
    assert!(!m.is_regular_face(nf) && !m.is_lattice_face(nf));
    assert_eq!(m.lattice_stencil(nf), None);
    // A lattice point names a vertex with no position: the vertex, not a panic.
    let pos = m.positions();
    let o = pos[0];
    let ok = crate::mesh::LatticePoint::phantom(1, 2, 0);
    let d = |v: usize| crate::scalar::sub(pos[v], o);
    let want = crate::scalar::sub(crate::scalar::add(d(1), d(2)), d(0));
    assert_eq!(ok.checked_relative_to(pos, o), Ok(want));
    let bad = crate::mesh::LatticePoint::phantom(1, nv, 0);
    assert_eq!(bad.checked_relative_to(pos, o), Err(nv));
    // The last real elements still answer.
    assert_ne!(m.target(nh - 1), NONE);
    assert!(m.is_boundary_vertex(nv - 1));
}

#[test]
fn validation_names_the_problem() {
    let sq = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let t = TagOptions::default();
    assert_eq!(build(&sq, &[[0, 1, 2], [0, 2, 3]], &t), Ok(()));
    assert_eq!(build(&sq, &[], &t), Err(MeshError::Empty));
    assert_eq!(
        build(&sq, &[[0, 1, 9]], &t),
        Err(MeshError::IndexOutOfRange { face: 0, index: 9 })
    );
    assert_eq!(
        build(&sq, &[[0, 1, 1]], &t),
        Err(MeshError::RepeatedIndex { face: 0 })
    );
    assert_eq!(
        build(&sq, &[[0, 1, 2], [0, 3, 2]], &t),
        Err(MeshError::InconsistentOrientation { a: 0, b: 2 })
    );
    let five = [
        [0.0; 3],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    assert_eq!(
        build(&five, &[[0, 1, 2], [1, 0, 3], [0, 1, 4]], &t),
        Err(MeshError::NonManifoldEdge { a: 0, b: 1 })
    );
    // Bow tie: two triangles sharing only vertex 0.
    let bow = [
        [0.0; 3],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
        [-1.0, -1.0, 0.0],
    ];
    assert_eq!(
        build(&bow, &[[0, 1, 2], [0, 3, 4]], &t),
        Err(MeshError::NonManifoldVertex { vertex: 0 })
    );
    let mut nan = sq;
    nan[2][1] = f64::NAN;
    assert_eq!(
        build(&nan, &[[0, 1, 2], [0, 2, 3]], &t),
        Err(MeshError::NonFinite { vertex: 2 })
    );
    assert_eq!(
        build(&sq, &[[0, 1, 2]], &t),
        Err(MeshError::UnusedVertex { vertex: 3 })
    );
    let bad_crease = TagOptions {
        creases: &[[1, 3]],
        ..Default::default()
    };
    assert_eq!(
        build(&sq, &[[0, 1, 2], [0, 2, 3]], &bad_crease),
        Err(MeshError::NotAnEdge { a: 1, b: 3 })
    );
    let bad_corner = TagOptions {
        corners: &[7],
        ..Default::default()
    };
    assert_eq!(
        build(&sq, &[[0, 1, 2], [0, 2, 3]], &bad_corner),
        Err(MeshError::NotAVertex { vertex: 7 })
    );
    // Corner angles: only at corners (vertex 1 has one face: a corner; vertex 0 two: a
    // crease), and only in (0, 4 pi).
    let angle = |v: u32, a: f64| {
        let list = [(v, a)];
        let tags = TagOptions {
            corner_angles: &list,
            ..Default::default()
        };
        build(&sq, &[[0, 1, 2], [0, 2, 3]], &tags)
    };
    assert_eq!(angle(1, 1.0), Ok(()));
    assert_eq!(
        angle(0, 1.0),
        Err(MeshError::AngleNotAtCorner { vertex: 0 })
    );
    assert_eq!(angle(1, 7.0), Ok(()));
    assert_eq!(angle(1, 13.0), Err(MeshError::BadCornerAngle { vertex: 1 }));
    // A fan of 17 triangles: the centre has 18 edges, above MAX_VALENCE.
    let mut fan = vec![[0.0, 0.0, 0.0]];
    let mut ff = vec![];
    for i in 0..18 {
        let a = i as f64 * 0.3;
        fan.push([libm::cos(a), libm::sin(a), 0.0]);
        if i > 0 {
            ff.push([0, i as u32, i as u32 + 1]);
        }
    }
    assert_eq!(
        build(&fan, &ff, &t),
        Err(MeshError::UnsupportedValence {
            vertex: 0,
            valence: 18
        })
    );
    // A closed fan of 70 triangles: too many faces to walk around, named as such (not
    // as a non-manifold vertex).
    let mut fan = vec![[0.0, 0.0, 1.0]];
    let mut ff = vec![];
    for i in 0..70u32 {
        let a = i as f64 * core::f64::consts::TAU / 70.0;
        fan.push([libm::cos(a), libm::sin(a), 0.0]);
        ff.push([0, i + 1, (i + 1) % 70 + 1]);
    }
    assert_eq!(
        build(&fan, &ff, &t),
        Err(MeshError::UnsupportedValence {
            vertex: 0,
            valence: 70
        })
    );
    // Buffers too small.
    let l = MeshLayout::new(4, 2);
    let mut p = sq.to_vec();
    let mut w = vec![0u32; l.words() - 1];
    let mut b = vec![0u8; l.bytes()];
    let mut s = vec![0.0f64; l.scalars()];
    assert!(matches!(
        ControlMesh::new(&mut p, &[[0, 1, 2], [0, 2, 3]], &mut w, &mut b, &mut s, &t),
        Err(MeshError::Capacity {
            buffer: Buffer::Words,
            ..
        })
    ));
}

/// A mesh built in slices (one item per call, or a few thousand instructions' worth) is
/// the one-shot mesh to the bit: the same words, bytes and scalars in every buffer.
#[test]
fn a_mesh_built_in_slices_is_the_one_shot_mesh() {
    use crate::grid::{grid_from, Grid};
    use crate::mesh::MeshBuild;
    use crate::work::Budget;
    let g = Grid::new(5, 4);
    let l = g.mesh_layout();
    let point = |k: usize| {
        let (i, j) = g.boundary_coordinates(k);
        let (x, y) = (i as f64 / 5.0, j as f64 / 4.0);
        [x, y, 0.3 * x * x - 0.2 * y + 0.1 * x * y]
    };
    let mut positions = vec![[0.0f64; 3]; g.vertices()];
    let mut faces = vec![[0u16; 3]; g.faces()];
    grid_from(g, point, &mut positions, &mut faces).unwrap();
    let corners = g.corners();
    // Two corners at right angles (no trigonometry), two measured from the mesh.
    let angles = [
        (corners[0], core::f64::consts::FRAC_PI_2),
        (corners[2], 1.2),
    ];
    let creases = [[g.vertex(2, 0), g.vertex(2, 1)]];
    let tags = TagOptions {
        corners: &corners,
        corner_angles: &angles,
        creases: &creases,
        ..TagOptions::default()
    };
    let build = |units: Option<u32>| {
        let mut p = positions.clone();
        let mut words = vec![0u16; l.words()];
        let mut bytes = vec![0u8; l.bytes()];
        let mut scalars = vec![0.0f64; l.scalars()];
        let mut calls = 0;
        {
            let mut b =
                MeshBuild::start(&mut p, &faces, &mut words, &mut bytes, &mut scalars, &tags)
                    .unwrap();
            loop {
                calls += 1;
                let mut budget = units.map_or(Budget::unlimited(), Budget::units);
                if b.advance(&mut budget, &tags).unwrap() {
                    break;
                }
                assert!(!b.is_done());
            }
            assert!(b.is_done());
            b.finish().unwrap();
        }
        (
            words,
            bytes,
            scalars.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            calls,
        )
    };
    let (w, b, s, one) = build(None);
    assert_eq!(one, 1);
    let direct = {
        let mut p = positions.clone();
        let mut words = vec![0u16; l.words()];
        let mut bytes = vec![0u8; l.bytes()];
        let mut scalars = vec![0.0f64; l.scalars()];
        ControlMesh::new(&mut p, &faces, &mut words, &mut bytes, &mut scalars, &tags).unwrap();
        (
            words,
            bytes,
            scalars.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        )
    };
    assert_eq!((&w, &b, &s), (&direct.0, &direct.1, &direct.2));
    for units in [0, 1, 7, 100] {
        let (w2, b2, s2, calls) = build(Some(units));
        assert_eq!((&w2, &b2, &s2), (&w, &b, &s), "{units} units per call");
        assert!(calls > 1, "{units} units: {calls} calls");
    }
    // An unfinished build is not a mesh.
    let mut p = positions.clone();
    let mut words = vec![0u16; l.words()];
    let mut bytes = vec![0u8; l.bytes()];
    let mut scalars = vec![0.0f64; l.scalars()];
    let mut b =
        MeshBuild::start(&mut p, &faces, &mut words, &mut bytes, &mut scalars, &tags).unwrap();
    assert_eq!(b.advance(&mut Budget::units(0), &tags), Ok(false));
    assert_eq!(b.finish().err(), Some(MeshError::Unfinished));
}
