//! Which faces share which stencils: the regular faces' one block of basis weights at the
//! seven points, and the classes of the other faces (stencils stored once per class).

use super::{FlowLayout, FlowOptions, LayoutError};
use crate::boxspline;
use crate::eval::EvalError;
use crate::mesh::ControlMesh;
use crate::quadrature::{for_each_point, RULE7};
use crate::region::REGION_VERTICES;
use crate::scalar::Scalar;
use crate::tables::{point_stencil, FacePoint, StencilWorkspace, STENCIL_CLASSES};

/// The regular faces: their 12 control vertices each, and the basis weights (value and
/// derivatives) of the 12 at the seven quadrature points, shared by all of them.
pub(super) struct Regular<'b, T> {
    /// The regular faces, in mesh order.
    pub faces: &'b mut [u32],
    /// 12 control vertices per regular face.
    pub stencils: &'b mut [u32],
    /// `[point][vertex][value, d/du, d/dv, ...]`: 7 x 12 x 6 basis weights.
    pub block: &'b mut [T],
    /// The seven quadrature weights (over the unit triangle's area, 1/2).
    pub weights: &'b mut [T],
}

impl<T: Scalar> Regular<'_, T> {
    /// Fills the shared block and the faces' stencils.
    pub fn fill(&mut self, mesh: &ControlMesh<'_, T>) {
        // Shared regular block: basis weights at the seven points.
        for (q, (b, wq)) in RULE7.iter().enumerate() {
            let bs = boxspline::basis(T::from_f64(b[1]), T::from_f64(b[2]));
            for i in 0..12 {
                for c in 0..6 {
                    self.block[(q * 12 + i) * 6 + c] = bs[i][c];
                }
            }
            self.weights[q] = T::from_f64(0.5 * wq);
        }
        let mut r = 0;
        for f in 0..mesh.face_count() {
            if mesh.is_regular_face(f) {
                self.stencils[12 * r..12 * r + 12].copy_from_slice(&mesh.regular_stencil(f));
                self.faces[r] = f as u32;
                r += 1;
            }
        }
    }
}

/// The faces that are not one regular patch, each through its class: a CSR table of
/// classes over points over entries (class-local vertex, value and first derivatives),
/// and per face its class and its map from class-local to mesh vertices.
pub(super) struct Classes<'b, T> {
    /// The faces, in mesh order.
    pub faces: &'b mut [u32],
    /// Each face's class.
    pub face_class: &'b mut [u32],
    /// Where each face's vertex map starts in `map` (one more than faces).
    pub map_offsets: &'b mut [u32],
    /// The faces' maps from class-local vertex numbers to mesh vertices.
    pub map: &'b mut [u32],
    /// Where each class's points start (one more than classes).
    pub class_points: &'b mut [u32],
    /// Where each point's entries start (one more than points).
    pub point_entries: &'b mut [u32],
    /// Each entry's class-local vertex.
    pub entry_local: &'b mut [u32],
    /// Each point's quadrature weight.
    pub point_weights: &'b mut [T],
    /// Each entry's value, d/du and d/dv weights.
    pub entry_weights: &'b mut [T],
}

impl<T: Scalar> Classes<'_, T> {
    /// Finds the classes of `mesh`'s non-regular faces and stores each once.
    ///
    /// One class per distinct stencil set, one vertex map per face. The first
    /// `STENCIL_CLASSES` classes are looked up by hash, in the same order as
    /// [`FlowLayout::new`] counted them; a face whose hash matches is checked entry by
    /// entry against its class. The tables are sized by `l`; counts other than `l`'s
    /// are [`LayoutError::Mismatch`]. `l.irregular_faces` must be the mesh's.
    pub fn fill(
        &mut self,
        mesh: &ControlMesh<'_, T>,
        opts: &FlowOptions,
        l: &FlowLayout,
        ws: &mut StencilWorkspace<T>,
    ) -> Result<(), LayoutError> {
        let Classes {
            faces: irr_faces,
            face_class: irr_face_class,
            map_offsets: irr_map_offsets,
            map: irr_map,
            class_points,
            point_entries,
            entry_local,
            point_weights,
            entry_weights,
        } = self;
        let (mut r, mut map_at, mut classes, mut shared) = (0usize, 0usize, 0usize, 0usize);
        let (mut pt_at, mut e_at) = (0usize, 0usize);
        let (mut points, mut entries) = (0usize, 0usize);
        let mut map = [0u32; REGION_VERTICES];
        irr_map_offsets[0] = 0;
        class_points[0] = 0;
        point_entries[0] = 0;
        for f in 0..mesh.face_count() {
            if mesh.is_regular_face(f) {
                continue;
            }
            let sig = face_signature(mesh, f, opts, ws, &mut map)?;
            points += sig.points;
            entries += sig.entries;
            irr_faces[r] = f as u32;
            irr_map
                .get_mut(map_at..map_at + sig.map_len)
                .ok_or(LayoutError::Mismatch)?
                .copy_from_slice(&map[..sig.map_len]);
            map_at += sig.map_len;
            irr_map_offsets[r + 1] = map_at as u32;
            let local = |g: u32| map[..sig.map_len].iter().position(|&x| x == g);
            if let Some(c) = find_class(ws, shared, sig.hash) {
                // Same hash: the stencils must be the class's, bit for bit.
                let (pa, pb) = (class_points[c] as usize, class_points[c + 1] as usize);
                let mut p = pa;
                let mut same = pb - pa == sig.points;
                face_stencils(mesh, f, opts, ws, |wq, vs, wx| {
                    if !same || p >= pb {
                        same = false;
                        return;
                    }
                    let (ea, eb) = (point_entries[p] as usize, point_entries[p + 1] as usize);
                    same = point_weights[p] == wq && eb - ea == vs.len();
                    for (i, (&g, w)) in vs.iter().zip(wx).enumerate() {
                        if !same {
                            break;
                        }
                        same = local(g) == Some(entry_local[ea + i] as usize)
                            && entry_weights[3 * (ea + i)..3 * (ea + i) + 3] == w[..3];
                    }
                    p += 1;
                })?;
                if !same {
                    return Err(LayoutError::ClassCollision { face: f as u32 });
                }
                irr_face_class[r] = c as u32;
            } else {
                if classes >= l.classes {
                    return Err(LayoutError::Mismatch);
                }
                let mut fits = true;
                face_stencils(mesh, f, opts, ws, |wq, vs, wx| {
                    let (e0, e1) = (e_at, e_at + vs.len());
                    match (
                        point_weights.get_mut(pt_at),
                        entry_local.get_mut(e0..e1),
                        entry_weights.get_mut(3 * e0..3 * e1),
                    ) {
                        (Some(pw), Some(el), Some(ew)) if fits => {
                            *pw = wq;
                            for (k, (&g, w)) in vs.iter().zip(wx).enumerate() {
                                el[k] = local(g).unwrap_or(0) as u32;
                                ew[3 * k..3 * k + 3].copy_from_slice(&w[..3]);
                            }
                        }
                        _ => {
                            fits = false;
                            return;
                        }
                    }
                    e_at = e1;
                    pt_at += 1;
                    point_entries[pt_at] = e_at as u32;
                })?;
                if !fits {
                    return Err(LayoutError::Mismatch);
                }
                class_points[classes + 1] = pt_at as u32;
                if shared < STENCIL_CLASSES {
                    ws.class_hashes[shared] = sig.hash;
                    shared += 1;
                }
                irr_face_class[r] = classes as u32;
                classes += 1;
            }
            r += 1;
        }
        let counted = (classes, pt_at, e_at, map_at, points, entries);
        let laid_out = (
            l.classes,
            l.class_points,
            l.class_entries,
            l.map_entries,
            l.irregular_points,
            l.irregular_entries,
        );
        if counted != laid_out {
            return Err(LayoutError::Mismatch);
        }
        Ok(())
    }
}

/// Calls `visit(weight, vertices, weights)` for every quadrature point of face `f` (not
/// one regular patch), in order, with its stencil.
pub(super) fn face_stencils<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    f: usize,
    opts: &FlowOptions,
    ws: &mut StencilWorkspace<T>,
    mut visit: impl FnMut(T, &[u32], &[[T; 6]]),
) -> Result<(), LayoutError> {
    let mut vbuf = [0u32; REGION_VERTICES];
    let mut wbuf = [[T::ZERO; 6]; REGION_VERTICES];
    let mut err = None;
    for_each_point(mesh, f, opts.quadrature, |u, v, wq| {
        if err.is_some() {
            return;
        }
        let point = FacePoint {
            face: f as u32,
            u,
            v,
        };
        match point_stencil(mesh, point, &mut vbuf, &mut wbuf, ws) {
            Ok((n, _)) => visit(wq, &vbuf[..n], &wbuf[..n]),
            Err(e) => err = Some(e),
        }
    });
    match err {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}

/// What identifies a face's stencil class: a hash of its points' weights and stencils in
/// face-local vertex numbers (vertices numbered in order of first use), and its sizes.
pub(super) struct FaceSignature {
    pub hash: u64,
    pub points: usize,
    pub entries: usize,
    pub map_len: usize,
}

/// 64-bit FNV-1a, one `u64` at a time.
fn mix(h: u64, x: u64) -> u64 {
    let mut h = h;
    for k in 0..8 {
        h ^= (x >> (8 * k)) & 0xff;
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    h
}

/// The local number of mesh vertex `g` in `map[..*len]`, appending it if new.
fn local_of(map: &mut [u32; REGION_VERTICES], len: &mut usize, g: u32) -> Option<u32> {
    if let Some(i) = map[..*len].iter().position(|&x| x == g) {
        return Some(i as u32);
    }
    if *len == map.len() {
        return None;
    }
    map[*len] = g;
    *len += 1;
    Some(*len as u32 - 1)
}

/// The signature of non-regular face `f`; `map` receives its local-to-mesh vertex map.
pub(super) fn face_signature<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    f: usize,
    opts: &FlowOptions,
    ws: &mut StencilWorkspace<T>,
    map: &mut [u32; REGION_VERTICES],
) -> Result<FaceSignature, LayoutError> {
    let mut sig = FaceSignature {
        hash: 0xcbf2_9ce4_8422_2325,
        points: 0,
        entries: 0,
        map_len: 0,
    };
    let mut overflow = false;
    face_stencils(mesh, f, opts, ws, |wq, vs, wx| {
        sig.points += 1;
        sig.entries += vs.len();
        let mut h = mix(sig.hash, wq.to_f64().to_bits());
        h = mix(h, vs.len() as u64);
        for (&g, w) in vs.iter().zip(wx) {
            match local_of(map, &mut sig.map_len, g) {
                Some(i) => h = mix(h, u64::from(i)),
                None => overflow = true,
            }
            for x in &w[..3] {
                h = mix(h, x.to_f64().to_bits());
            }
        }
        sig.hash = h;
    })?;
    if overflow {
        return Err(LayoutError::Eval(EvalError::RegionOverflow));
    }
    Ok(sig)
}

/// The shared class among the first `shared` with hash `h`.
pub(super) fn find_class<T: Scalar>(
    ws: &StencilWorkspace<T>,
    shared: usize,
    h: u64,
) -> Option<usize> {
    ws.class_hashes[..shared].iter().position(|&x| x == h)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::super::fixtures::{Arenas, Owned};
    use super::*;
    use std::vec::Vec;

    /// Every face that is not one regular patch reads, through its class and its vertex
    /// map, exactly the stencils built for it directly: the same points, weights,
    /// vertices and value and first-derivative weights, bit for bit.
    #[test]
    fn every_face_reads_its_own_stencils_through_its_class() {
        // A grid (its boundary runs share classes), fans of valence 5 and 7, lifted so
        // that no two faces have the same geometry (stencils depend on topology only).
        let bump = |x: f64, y: f64| 0.1 * libm::sin(x + 2.0 * y);
        for mut owned in [
            Owned::grid(6).lift(bump),
            Owned::fan(5).lift(bump),
            Owned::fan(7).lift(bump),
        ] {
            let mut mesh = owned.mesh();
            let opts = FlowOptions::default();
            let mut a = Arenas::new(&mesh, opts);
            let mut ws = StencilWorkspace::new();
            let flow = a.flow(&mut mesh);
            let (l, cl) = (flow.layout, &flow.classes);
            assert_eq!(cl.faces.len(), l.irregular_faces);
            assert!(l.classes < l.irregular_faces, "shared: {l:?}");
            for r in 0..cl.faces.len() {
                let f = cl.faces[r] as usize;
                assert!(!flow.mesh.is_regular_face(f));
                let c = cl.face_class[r] as usize;
                let map = &cl.map[cl.map_offsets[r] as usize..cl.map_offsets[r + 1] as usize];
                let mut direct = Vec::new();
                face_stencils(flow.mesh, f, &opts, &mut ws, |wq, vs, wx| {
                    direct.push((
                        wq,
                        vs.to_vec(),
                        wx.iter().map(|w| [w[0], w[1], w[2]]).collect::<Vec<_>>(),
                    ));
                })
                .unwrap();
                let points = cl.class_points[c] as usize..cl.class_points[c + 1] as usize;
                assert_eq!(points.len(), direct.len(), "face {f}");
                for (p, (wq, vs, wx)) in points.zip(&direct) {
                    assert_eq!(cl.point_weights[p].to_bits(), wq.to_bits(), "face {f}");
                    let e = cl.point_entries[p] as usize..cl.point_entries[p + 1] as usize;
                    let got_v: Vec<u32> =
                        e.clone().map(|i| map[cl.entry_local[i] as usize]).collect();
                    let got_w: Vec<[f64; 3]> = e
                        .map(|i| {
                            [
                                cl.entry_weights[3 * i],
                                cl.entry_weights[3 * i + 1],
                                cl.entry_weights[3 * i + 2],
                            ]
                        })
                        .collect();
                    assert_eq!(&got_v, vs, "face {f}");
                    assert_eq!(&got_w, wx, "face {f}");
                }
            }
        }
    }

    /// The regular faces' shared block holds the box-spline basis at the seven points,
    /// with weights summing to the unit triangle's area; each face its 12 vertices.
    #[test]
    fn the_regular_block_is_the_box_spline_at_the_seven_points() {
        let mut owned = Owned::grid(6);
        let mut mesh = owned.mesh();
        let mut a = Arenas::new(&mesh, FlowOptions::default());
        let flow = a.flow(&mut mesh);
        let reg = &flow.regular;
        assert!(!reg.faces.is_empty());
        for (q, (b, _)) in RULE7.iter().enumerate() {
            let bs = boxspline::basis(b[1], b[2]);
            for i in 0..12 {
                assert_eq!(reg.block[(q * 12 + i) * 6..(q * 12 + i) * 6 + 6], bs[i]);
            }
        }
        let total: f64 = reg.weights.iter().sum();
        assert!((total - 0.5).abs() < 1e-15, "{total}");
        for (r, &f) in reg.faces.iter().enumerate() {
            assert!(flow.mesh.is_regular_face(f as usize));
            assert_eq!(
                reg.stencils[12 * r..12 * r + 12],
                flow.mesh.regular_stencil(f as usize)
            );
        }
    }
}
