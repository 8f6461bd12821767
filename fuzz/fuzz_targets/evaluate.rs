//! Exact limit evaluation on decoded control meshes (when the core accepts them):
//! `evaluate` and `evaluate_refined` at fuzz-chosen face points (corners, edges, points
//! within a few ulps of an irregular vertex, points outside), `vertex_limit` and its
//! stencil with any buffer length, positions moved between evaluations (as the flow
//! moves them), and the same on the mesh refined once (Loop or linear). Contract: `Ok` or
//! a typed error.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use soapfilm_core::eval::{evaluate_refined, vertex_limit_stencil};
use soapfilm_core::mesh::{ControlMesh, MeshIndex};
use soapfilm_core::refine::{refine, refined_size, Refinement};
use soapfilm_core::{evaluate, vertex_limit, Scalar};
use soapfilm_fuzz::{Coord, MeshSpec, Param, Store, TagSpec};

#[derive(Debug, Arbitrary)]
enum Query {
    Eval {
        face: u16,
        u: Param,
        v: Param,
    },
    /// The general path even where the face is one patch.
    Refined {
        face: u16,
        u: Param,
        v: Param,
    },
    Vertex {
        v: u16,
    },
    Stencil {
        v: u16,
        len: u8,
    },
    Move {
        v: u16,
        to: [Coord; 3],
    },
}

#[derive(Debug, Arbitrary)]
struct Input {
    mesh: MeshSpec,
    tags: TagSpec,
    f32: bool,
    u16: bool,
    queries: Vec<Query>,
    /// Refine once (Loop, or linear) and ask the refined mesh too.
    refine: Option<bool>,
}

/// Asks `queries` of `m`. Without the flatness modification every point of a face and
/// every vertex has a limit (`strict`: a region overflow is then a finding).
fn ask<T: Scalar, I: MeshIndex>(m: &mut ControlMesh<'_, T, I>, queries: &[Query]) {
    let strict = !m.concave_flatness();
    let nf = m.face_count();
    let nv = m.vertex_count();
    for q in queries.iter().take(24) {
        match *q {
            Query::Eval { face, u, v } => {
                let f = usize::from(face) % (nf + 1);
                let r = evaluate(m, f, T::from_f64(u.0), T::from_f64(v.0));
                if strict && f < nf && u.0 >= 0.0 && v.0 >= 0.0 && u.0 + v.0 <= 0.5 {
                    assert!(r.is_ok(), "face {f} at ({}, {}): {r:?}", u.0, v.0);
                }
            }
            Query::Refined { face, u, v } => {
                let f = usize::from(face) % (nf + 1);
                let _ = evaluate_refined(m, f, T::from_f64(u.0), T::from_f64(v.0));
            }
            Query::Vertex { v } => {
                let v = u32::from(v) % (nv as u32 + 1);
                let r = vertex_limit(m, v);
                if strict && (v as usize) < nv {
                    assert!(r.is_ok(), "vertex {v}: {r:?}");
                }
            }
            Query::Stencil { v, len } => {
                let v = u32::from(v) % (nv as u32 + 1);
                let n = usize::from(len);
                let mut vs = vec![0u32; n];
                let mut ws = vec![[T::ZERO; 3]; n];
                if let Ok(k) = vertex_limit_stencil(m, v, &mut vs, &mut ws) {
                    assert!(k <= n);
                    assert!(vs[..k].iter().all(|&x| (x as usize) < nv));
                }
            }
            Query::Move { v, to } => {
                let v = usize::from(v) % nv;
                m.positions_mut()[v] = to.map(|c| T::from_f64(c.0));
            }
        }
    }
}

fn run<T: Scalar, I: MeshIndex>(input: &Input) {
    let d = input.mesh.data();
    let t = input.tags.for_mesh(d.positions.len());
    let tags = input.tags.options(&t);
    let mut s = Store::<T, I>::new(&d, 9, 0);
    let Ok(mut m) = s.mesh(&tags) else {
        return;
    };
    ask(&mut m, &input.queries);
}

/// As [`run`], then once more on the mesh refined once (`u32` indices only).
fn run_refined<T: Scalar>(input: &Input, loop_rules: bool) {
    let d = input.mesh.data();
    let t = input.tags.for_mesh(d.positions.len());
    let tags = input.tags.options(&t);
    let mut s = Store::<T, u32>::new(&d, 9, 0);
    let Ok(mut m) = s.mesh(&tags) else {
        return;
    };
    ask(&mut m, &input.queries);
    let l = refined_size(&m);
    let mut p = vec![[T::ZERO; 3]; l.vertices];
    let mut f = vec![[0u32; 3]; l.faces];
    let mut w = vec![0u32; l.words()];
    let mut b = vec![0u8; l.bytes()];
    let mut sc = vec![T::ZERO; l.scalars()];
    let kind = if loop_rules {
        Refinement::Loop
    } else {
        Refinement::Linear
    };
    if let Ok(mut r) = refine(&m, kind, &mut p, &mut f, &mut w, &mut b, &mut sc) {
        assert_eq!(r.face_count(), 4 * m.face_count());
        ask(&mut r, &input.queries);
    }
}

fuzz_target!(|input: Input| {
    match (input.refine, input.f32, input.u16) {
        (Some(k), false, _) => run_refined::<f64>(&input, k),
        (Some(k), true, _) => run_refined::<f32>(&input, k),
        (None, false, false) => run::<f64, u32>(&input),
        (None, false, true) => run::<f64, u16>(&input),
        (None, true, false) => run::<f32, u32>(&input),
        (None, true, true) => run::<f32, u16>(&input),
    }
});
