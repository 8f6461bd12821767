//! Quadrature on the limit surface's parameter triangles: a degree-5 seven-point rule on
//! every face, on sub-triangles graded toward irregular corners where the basis is only C1.

use crate::mesh::{ControlMesh, MeshIndex};
use crate::rules::{VertexTag, REGULAR_GAMMA};
use crate::scalar::Scalar;

/// The degree-5 seven-point rule (barycentric coordinates, weights summing to 1).
pub const RULE7: [([f64; 3], f64); 7] = {
    const A1: f64 = 0.470142064105115;
    const W1: f64 = 0.132394152788506;
    const A2: f64 = 0.101286507323456;
    const W2: f64 = 0.125939180544827;
    [
        ([1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0], 9.0 / 40.0),
        ([A1, A1, 1.0 - 2.0 * A1], W1),
        ([A1, 1.0 - 2.0 * A1, A1], W1),
        ([1.0 - 2.0 * A1, A1, A1], W1),
        ([A2, A2, 1.0 - 2.0 * A2], W2),
        ([A2, 1.0 - 2.0 * A2, A2], W2),
        ([1.0 - 2.0 * A2, A2, A2], W2),
    ]
};

/// How faces at irregular vertices are integrated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QuadratureOptions {
    /// Levels of graded sub-triangles toward each irregular corner of a face: the corner
    /// child is split again `grading` times, the other children take the seven-point
    /// rule. `0` integrates every face with one seven-point rule.
    pub grading: u8,
}

impl Default for QuadratureOptions {
    fn default() -> Self {
        QuadratureOptions { grading: 2 }
    }
}

/// Whether corner `k` of face `f` is a vertex where the basis is only C1 (extraordinary
/// valence, dart, crease sector with k != 3, corner).
pub fn is_irregular_corner<T: Scalar, I: MeshIndex>(
    mesh: &ControlMesh<'_, T, I>,
    f: usize,
    k: usize,
) -> bool {
    let h = (3 * f + k) as u32;
    let v = mesh.origin(h);
    match mesh.tag(v) {
        VertexTag::Corner | VertexTag::Dart => true,
        VertexTag::Smooth => mesh.for_each_outgoing(v, |_, _| {}) != 6,
        VertexTag::Crease => mesh.corner_gamma(h) != T::from_f64(REGULAR_GAMMA),
    }
}

/// Number of quadrature points on face `f`.
pub fn points_on_face<T: Scalar, I: MeshIndex>(
    mesh: &ControlMesh<'_, T, I>,
    f: usize,
    opts: QuadratureOptions,
) -> usize {
    let mut n = 0;
    for_each_point(mesh, f, opts, |_, _, _| n += 1);
    n
}

/// Calls `visit(u, v, w)` for each quadrature point of face `f`; the weights sum to the
/// parameter triangle's area 1/2, so `sum w g(u, v) sqrt(det I)` integrates `g` over the
/// limit patch.
pub fn for_each_point<T: Scalar, I: MeshIndex>(
    mesh: &ControlMesh<'_, T, I>,
    f: usize,
    opts: QuadratureOptions,
    visit: impl FnMut(T, T, T),
) {
    points(mesh, f, opts, false, visit)
}

/// [`for_each_point`], but a face that is not one box-spline patch is always split into
/// its four children (corner children at irregular vertices graded further, as there).
///
/// A face next to a vertex whose edge rules a tagged neighbour's gamma changes (the
/// interior spoke of a corner, say) is not one patch, yet none of its corners is
/// irregular: [`for_each_point`] integrates it whole, across the seams of the patches it
/// is made of. Split, its children are patches (but those still touching such a vertex
/// at the next level), and the quadrature is consistent to the precision of the corner
/// sub-triangles: on a panel a plane is recovered to 4e-7 instead of 6.4e-6.
pub fn for_each_patch_point<T: Scalar, I: MeshIndex>(
    mesh: &ControlMesh<'_, T, I>,
    f: usize,
    opts: QuadratureOptions,
    visit: impl FnMut(T, T, T),
) {
    points(mesh, f, opts, !mesh.is_lattice_face(f), visit)
}

fn points<T: Scalar, I: MeshIndex>(
    mesh: &ControlMesh<'_, T, I>,
    f: usize,
    opts: QuadratureOptions,
    split: bool,
    mut visit: impl FnMut(T, T, T),
) {
    let corners = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let irregular = if mesh.is_regular_face(f) || opts.grading == 0 {
        [false; 3]
    } else {
        [0, 1, 2].map(|k| is_irregular_corner(mesh, f, k))
    };
    let mut rule = |tri: [[f64; 2]; 3], area: f64| {
        for (b, w) in RULE7 {
            let u = b[0] * tri[0][0] + b[1] * tri[1][0] + b[2] * tri[2][0];
            let v = b[0] * tri[0][1] + b[1] * tri[1][1] + b[2] * tri[2][1];
            visit(T::from_f64(u), T::from_f64(v), T::from_f64(0.5 * area * w));
        }
    };
    let split = split && opts.grading > 0;
    if !(split || irregular.iter().any(|&x| x)) {
        rule(corners, 1.0);
        return;
    }
    let mid = |a: [f64; 2], b: [f64; 2]| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    // Level 1: the middle child, and each corner child (graded further if irregular).
    let (m01, m12, m20) = (
        mid(corners[0], corners[1]),
        mid(corners[1], corners[2]),
        mid(corners[2], corners[0]),
    );
    rule([m12, m20, m01], 0.25);
    let children = [
        [corners[0], m01, m20],
        [corners[1], m12, m01],
        [corners[2], m20, m12],
    ];
    for k in 0..3 {
        let mut tri = children[k];
        let mut area = 0.25;
        if irregular[k] {
            // tri[0] is the irregular corner: keep splitting toward it.
            for _ in 1..opts.grading {
                let (a, b, c) = (tri[0], tri[1], tri[2]);
                let (ab, bc, ca) = (mid(a, b), mid(b, c), mid(c, a));
                area *= 0.25;
                rule([b, bc, ab], area);
                rule([c, ca, bc], area);
                rule([bc, ca, ab], area);
                tri = [a, ab, ca];
            }
        }
        rule(tri, area);
    }
}
