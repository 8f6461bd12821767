//! One level of refinement of a whole tagged mesh, 1-to-4 triangles: extended Loop (same
//! limit surface, four times the faces) or linear midpoint refinement; tags carry over.

use crate::buffer::Buffer;
use crate::mesh::{next, prev, ConcaveSector, ControlMesh, MeshError, MeshLayout, NONE};
use crate::rules::{
    concave_flat_weights, interior_edge_weights, VertexTag, CONCAVE_FLATNESS, MAX_VALENCE,
    REGULAR_GAMMA,
};
use crate::scalar::{add, scale, Scalar, Vec3};

/// Which rules make the new points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refinement {
    /// Biermann's extended Loop rules: the limit surface stays the same.
    Loop,
    /// Midpoints, old vertices kept: the control polyhedron stays the same (the paper's
    /// way of making an initial surface finer before the flow).
    Linear,
}

/// Vertex and face counts after one level: `V + E` vertices, `4 F` faces.
pub fn refined_size<T: Scalar>(mesh: &ControlMesh<'_, T>) -> MeshLayout {
    let nf = mesh.face_count();
    let mut edges = 0;
    for h in 0..3 * nf as u32 {
        let t = mesh.twin(h);
        if t == NONE || h < t {
            edges += 1;
        }
    }
    MeshLayout::new(mesh.vertex_count() + edges, 4 * nf)
}

/// The neighbours of `v` (counter-clockwise from its first half-edge) and whether the
/// edge to each is a crease.
fn neighbours<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    v: u32,
) -> ([u32; MAX_VALENCE + 1], [bool; MAX_VALENCE + 1], usize) {
    let mut p = [0u32; MAX_VALENCE + 1];
    let mut c = [false; MAX_VALENCE + 1];
    let mut n = 0;
    let mut last = NONE;
    mesh.for_each_outgoing(v, |m, h| {
        if n <= MAX_VALENCE {
            p[n] = m.target(h);
            c[n] = m.is_crease(h);
            n += 1;
        }
        last = h;
    });
    let pl = prev(last);
    if mesh.twin(pl) == NONE && n <= MAX_VALENCE {
        p[n] = mesh.origin(pl);
        c[n] = true;
        n += 1;
    }
    (p, c, n)
}

/// Refines `parent` once into caller storage: `positions` (`V + E` points) and `faces`
/// (`4 F` triangles) receive the new mesh, `words`, `bytes`, `scalars` its topology (as
/// [`MeshLayout`] says for [`refined_size`]). Child face `4 f + k` is the corner child at
/// corner `k` of face `f` (`k < 3`) or its middle child (`k = 3`); new vertex `V + e` is
/// the point on edge `e` (edges numbered by first half-edge).
pub fn refine<'b, T: Scalar>(
    parent: &ControlMesh<'_, T>,
    kind: Refinement,
    positions: &'b mut [Vec3<T>],
    faces: &'b mut [[u32; 3]],
    words: &'b mut [u32],
    bytes: &'b mut [u8],
    scalars: &'b mut [T],
) -> Result<ControlMesh<'b, T>, MeshError> {
    let size = refined_size(parent);
    let nv = parent.vertex_count();
    let nf = parent.face_count();
    if positions.len() < size.vertices {
        return Err(MeshError::Capacity {
            buffer: Buffer::Positions,
            needed: size.vertices,
            provided: positions.len(),
        });
    }
    if faces.len() < size.faces {
        return Err(MeshError::Capacity {
            buffer: Buffer::Faces,
            needed: size.faces,
            provided: faces.len(),
        });
    }
    if words.len() < size.words() {
        return Err(MeshError::Capacity {
            buffer: Buffer::Words,
            needed: size.words(),
            provided: words.len(),
        });
    }
    let positions = &mut positions[..size.vertices];
    let faces = &mut faces[..size.faces];
    // Edge numbers per half-edge, kept in the child's word buffer until it is built.
    let edge_of = &mut words[..3 * nf];
    let mut e = 0u32;
    for h in 0..3 * nf as u32 {
        let t = parent.twin(h);
        if t == NONE || h < t {
            edge_of[h as usize] = e;
            e += 1;
        } else {
            edge_of[h as usize] = edge_of[t as usize];
        }
    }
    let pos = parent.positions();
    // Vertex points.
    for v in 0..nv as u32 {
        let c = pos[v as usize];
        positions[v as usize] = match kind {
            Refinement::Linear => c,
            Refinement::Loop => match parent.tag(v) {
                VertexTag::Corner => c,
                VertexTag::Crease => {
                    let (p, cr, n) = neighbours(parent, v);
                    let mut acc = scale(T::from_f64(0.75), c);
                    for i in 0..n {
                        if cr[i] {
                            acc = add(acc, scale(T::from_f64(0.125), pos[p[i] as usize]));
                        }
                    }
                    acc
                }
                VertexTag::Smooth | VertexTag::Dart => {
                    let (p, _, n) = neighbours(parent, v);
                    let beta: T = parent.beta().weight(n);
                    let mut acc = scale(T::ONE - T::from_usize(n) * beta, c);
                    for &q in &p[..n] {
                        acc = add(acc, scale(beta, pos[q as usize]));
                    }
                    acc
                }
            },
        };
    }
    // Edge points.
    for h in 0..3 * nf as u32 {
        let t = parent.twin(h);
        if !(t == NONE || h < t) {
            continue;
        }
        let (a, b) = (parent.origin(h), parent.target(h));
        let (pa, pb) = (pos[a as usize], pos[b as usize]);
        let half = T::from_f64(0.5);
        let p = if kind == Refinement::Linear || parent.is_crease(h) || t == NONE {
            scale(half, add(pa, pb))
        } else {
            let c = parent.origin(prev(h));
            let d = parent.origin(prev(t));
            let (wa, wb) = interior_edge_weights(
                parent.tag(a).is_tagged(),
                parent.corner_gamma(h),
                parent.tag(b).is_tagged(),
                parent.corner_gamma(next(h)),
            );
            let e8 = T::from_f64(0.125);
            let plain = add(
                add(scale(wa, pa), scale(wb, pb)),
                scale(e8, add(pos[c as usize], pos[d as usize])),
            );
            // Biermann's flatness modification on the spokes of a concave corner (an edge
            // joining two concave corners keeps the plain rule; from the next level on its
            // halves have one concave end each).
            match (parent.concave_sector(h), parent.concave_sector(t)) {
                (Some(cs), None) => flatten(plain, a, &cs, parent.corner_gamma(h), pos),
                (None, Some(cs)) => flatten(plain, b, &cs, parent.corner_gamma(t), pos),
                _ => plain,
            }
        };
        positions[nv + edge_of[h as usize] as usize] = p;
    }
    // Faces.
    for f in 0..nf {
        let v = parent.face(f);
        let m = |k: usize| nv as u32 + edge_of[3 * f + k];
        let (ab, bc, ca) = (m(0), m(1), m(2));
        faces[4 * f] = [v[0], ab, ca];
        faces[4 * f + 1] = [v[1], bc, ab];
        faces[4 * f + 2] = [v[2], ca, bc];
        faces[4 * f + 3] = [bc, ca, ab];
    }
    let mut child =
        ControlMesh::build_topology(positions, faces, words, bytes, scalars, parent.beta())?;
    child.set_concave_flatness(parent.concave_flatness());
    // Tags: child half-edges along parent edges inherit creases; vertex points keep
    // their tag and their corner's gamma; points on crease edges are regular creases.
    child.set_tags(
        |h| {
            let cf = (h / 3) as usize;
            let (f, k) = (cf / 4, cf % 4);
            let i = h % 3;
            if k == 3 {
                return false;
            }
            // Corner child (VP, EP(k), EP(k+2)): edge 0 on parent edge k, edge 2 on k+2.
            match i {
                0 => parent.is_crease((3 * f + k) as u32),
                2 => parent.is_crease((3 * f + (k + 2) % 3) as u32),
                _ => false,
            }
        },
        |v| {
            if (v as usize) < nv {
                parent.tag(v)
            } else {
                VertexTag::Smooth
            }
        },
        |h| {
            let cf = (h / 3) as usize;
            let (f, k) = (cf / 4, cf % 4);
            if k < 3 && h % 3 == 0 {
                parent.corner_gamma((3 * f + k) as u32)
            } else {
                T::from_f64(REGULAR_GAMMA)
            }
        },
    );
    // Edge points on crease edges are crease vertices.
    for h in 0..3 * nf as u32 {
        if parent.is_crease(h) {
            let (f, k) = ((h / 3) as usize, (h % 3) as usize);
            let ev = child.face(4 * f + k)[1];
            child.set_vertex_tag(ev, VertexTag::Crease);
        }
    }
    child.classify_faces();
    Ok(child)
}

/// The flatness-modified spoke point `(1 - s) plain + s P` of concave corner `corner`
/// (see [`concave_flat_weights`]).
fn flatten<T: Scalar>(
    plain: Vec3<T>,
    corner: u32,
    cs: &ConcaveSector,
    gamma: T,
    pos: &[Vec3<T>],
) -> Vec3<T> {
    let (wc, w0, wk) = concave_flat_weights(cs.k, cs.i, gamma.to_f64());
    let tangent = add(
        add(
            scale(T::from_f64(wc), pos[corner as usize]),
            scale(T::from_f64(w0), pos[cs.spokes[0] as usize]),
        ),
        scale(T::from_f64(wk), pos[cs.spokes[cs.k] as usize]),
    );
    let s = T::from_f64(CONCAVE_FLATNESS);
    add(scale(T::ONE - s, plain), scale(s, tangent))
}
