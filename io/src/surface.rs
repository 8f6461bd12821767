//! The tessellated limit surface of a solved control mesh, in `f64`: welded samples with
//! normals and signed mean curvature, triangles, boundary polylines and the control mesh.

use anyhow::{bail, Result};
use soapfilm_core::eval::LimitPoint;
use soapfilm_core::mesh::{ControlMesh, NONE};
use soapfilm_core::rules::VertexTag;
use soapfilm_core::{evaluate, Scalar};
use std::collections::HashMap;

/// The limit surface sampled on an `n`-per-edge triangular grid over every control face.
///
/// Samples shared by control faces (control vertices, points on control edges) are one
/// vertex: they are keyed topologically (control vertex; half-edge and grid step), never
/// by comparing coordinates. A shared vertex takes its position from the first face that
/// reaches it (faces in order) and the mean of all faces' unit normals and curvatures
/// (equal up to rounding on smooth edges; the mean of both sides across a crease).
#[derive(Clone, Debug)]
pub struct Tessellation {
    /// Samples per control-face edge (`n >= 1`).
    pub samples_per_edge: usize,
    /// Limit positions, one per welded sample.
    pub positions: Vec<[f64; 3]>,
    /// Unit limit normals (`du x dv`, oriented by the control faces' counter-clockwise order).
    pub normals: Vec<[f64; 3]>,
    /// Signed mean curvature `H = (L g22 - 2 M g12 + N g11) / (2 det g)` with
    /// `L = x_uu . n` etc.: positive where the surface bends toward its normal. At irregular
    /// control vertices (where the limit has no second parametric derivatives) it is the
    /// mean of the neighbouring samples' values.
    pub mean_curvature: Vec<f64>,
    /// Triangles of sample indices, counter-clockwise like the control faces.
    pub triangles: Vec<[u32; 3]>,
    /// The control face each triangle lies on.
    #[allow(dead_code)] // for callers that map back to control faces
    pub triangle_faces: Vec<u32>,
    /// Boundary loops as sample indices along the mesh-boundary control edges, in the
    /// boundary's direction; each loop is closed (its last sample connects to its first).
    pub boundary: Vec<Vec<u32>>,
    /// The control vertex each control-vertex sample came from: `control_samples[v]` is
    /// the sample index of control vertex `v`.
    #[allow(dead_code)] // for callers that map back to control faces
    pub control_samples: Vec<u32>,
    /// Control points.
    pub control_positions: Vec<[f64; 3]>,
    /// Control triangles.
    pub control_faces: Vec<[u32; 3]>,
    /// Control vertices tagged as corners (automatic ones included), ascending.
    pub control_corners: Vec<u32>,
    /// Per entry of `control_corners`: the sector angle (radians) its rules were built
    /// with, or `None` for a corner whose sectors have different ones
    /// ([`ControlMesh::corner_sector_angle`]).
    pub control_corner_angles: Vec<Option<f64>>,
    /// Whether concave corners have the flatness modification (a rule of the mesh).
    pub control_concave_flatness: bool,
    /// Crease edges of the control mesh that are not on the mesh boundary, as
    /// `[low, high]` vertex pairs, ascending.
    pub control_creases: Vec<[u32; 2]>,
    /// Smallest coordinates of the surface samples.
    pub min: [f64; 3],
    /// Largest coordinates of the surface samples.
    pub max: [f64; 3],
}

impl Tessellation {
    /// The boundary loops as points.
    #[allow(dead_code)] // for the preview renderer
    pub fn boundary_points(&self) -> Vec<Vec<[f64; 3]>> {
        self.boundary
            .iter()
            .map(|l| l.iter().map(|&i| self.positions[i as usize]).collect())
            .collect()
    }

    /// Largest `|H|` over the samples.
    pub fn max_abs_mean_curvature(&self) -> f64 {
        self.mean_curvature
            .iter()
            .fold(0.0, |m: f64, h: &f64| m.max(h.abs()))
    }

    /// Smallest and largest coordinates of the control points.
    #[allow(dead_code)] // for the preview renderer
    pub fn control_bounds(&self) -> ([f64; 3], [f64; 3]) {
        bounds(&self.control_positions)
    }
}

/// Which fraction of the samples' `|H|` sets the colour scale: the scale is this
/// percentile (nearest rank), so a few spikes at boundary corners do not wash out the map.
pub const CURVATURE_SCALE_PERCENTILE: f64 = 98.0;

/// The symmetric colour scale of `h`: the [`CURVATURE_SCALE_PERCENTILE`]th percentile of
/// `|H|` (1 when all are zero, so a flat surface maps to the middle colour).
pub fn curvature_scale(h: &[f64]) -> f64 {
    let mut a: Vec<f64> = h
        .iter()
        .map(|x| x.abs())
        .filter(|x| x.is_finite())
        .collect();
    if a.is_empty() {
        return 1.0;
    }
    a.sort_by(f64::total_cmp);
    let rank =
        ((CURVATURE_SCALE_PERCENTILE / 100.0 * a.len() as f64).ceil() as usize).clamp(1, a.len());
    let s = a[rank - 1];
    if s > 0.0 {
        s
    } else {
        1.0
    }
}

/// The colour of mean curvature `h` on scale `scale` as sRGB bytes: ColorBrewer's
/// diverging RdBu (through colorous), blue at `-scale`, near-white at 0, red at `+scale`,
/// clamped beyond.
pub fn curvature_colour_srgb(h: f64, scale: f64) -> [u8; 3] {
    let t = if scale > 0.0 && h.is_finite() {
        0.5 - 0.5 * (h / scale).clamp(-1.0, 1.0)
    } else {
        0.5
    };
    let c = colorous::RED_BLUE.eval_continuous(t);
    [c.r, c.g, c.b]
}

/// [`curvature_colour_srgb`] in linear RGB (what glTF's `COLOR_0` holds).
pub fn curvature_colour_linear(h: f64, scale: f64) -> [f32; 3] {
    curvature_colour_srgb(h, scale).map(|c| {
        let x = f64::from(c) / 255.0;
        let lin = if x <= 0.04045 {
            x / 12.92
        } else {
            ((x + 0.055) / 1.055).powf(2.4)
        };
        lin as f32
    })
}

#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum SampleKey {
    /// A control vertex.
    Vertex(u32),
    /// Grid step `k` (1..n-1) from the origin of the half-edge (the lower-numbered of a
    /// twin pair).
    Edge(u32, u32),
    /// An interior grid point `(i, j)` of a face.
    Inside(u32, u32, u32),
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn bounds(p: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for q in p {
        for d in 0..3 {
            lo[d] = lo[d].min(q[d]);
            hi[d] = hi[d].max(q[d]);
        }
    }
    (lo, hi)
}

/// Signed mean curvature of a limit point in `f64`: the core's
/// [`LimitPoint::mean_curvature`] (the one formula) on the point's derivatives widened
/// to `f64`, so an `f32` run's curvature is not rounded twice. `None` where the first
/// fundamental form degenerates, the point is singular, or `H` is not finite.
pub fn mean_curvature<T: Scalar>(lp: &LimitPoint<T>) -> Option<f64> {
    lp.to_f64().mean_curvature().filter(|h| h.is_finite())
}

/// The key of grid point `(i, j)` (`u = j / n`, `v = i / n`) of face `f`.
fn key<T: Scalar>(mesh: &ControlMesh<'_, T>, f: u32, i: u32, j: u32, n: u32) -> SampleKey {
    let c = mesh.face(f as usize);
    let on_edge = |h: u32, k: u32| {
        let t = mesh.twin(h);
        if t != NONE && t < h {
            SampleKey::Edge(t, n - k)
        } else {
            SampleKey::Edge(h, k)
        }
    };
    match (i, j) {
        (0, 0) => SampleKey::Vertex(c[0]),
        (0, j) if j == n => SampleKey::Vertex(c[1]),
        (i, 0) if i == n => SampleKey::Vertex(c[2]),
        // Half-edge 3f runs c0 -> c1 (u grows), 3f+1 runs c1 -> c2 (v grows), 3f+2 runs
        // c2 -> c0 (v shrinks).
        (0, j) => on_edge(3 * f, j),
        (i, j) if i + j == n => on_edge(3 * f + 1, i),
        (i, 0) => on_edge(3 * f + 2, n - i),
        (i, j) => SampleKey::Inside(f, i, j),
    }
}

/// Tessellates the limit surface of `mesh` with `n` samples per control edge (`n` below 1
/// is taken as 1). Fails, naming the face and point, where the limit is not finite or
/// degenerate.
pub fn tessellate<T: Scalar>(mesh: &ControlMesh<'_, T>, n: usize) -> Result<Tessellation> {
    let n = n.max(1);
    let Ok(nn) = u32::try_from(n) else {
        bail!("--tessellate {n}: too many samples per edge");
    };
    let faces = mesh.face_count();
    let per_face = (n + 1) * (n + 2) / 2;
    if faces.saturating_mul(per_face) >= u32::MAX as usize {
        bail!("--tessellate {n}: {faces} faces give more samples than 32-bit indices hold");
    }
    let mut index: HashMap<SampleKey, u32> = HashMap::new();
    let mut positions: Vec<[f64; 3]> = vec![];
    let mut normal_sum: Vec<[f64; 3]> = vec![];
    let mut h_sum: Vec<(f64, u32)> = vec![];
    let mut triangles = vec![];
    let mut triangle_faces = vec![];
    let mut grid = vec![0u32; per_face];
    let row = |i: usize, j: usize| i * (n + 1) - i * (i.saturating_sub(1)) / 2 + j;
    for f in 0..faces {
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (u, v) = (j as f64 / n as f64, i as f64 / n as f64);
                let lp = evaluate(mesh, f, T::from_f64(u), T::from_f64(v))
                    .map_err(|e| anyhow::anyhow!("face {f} at ({u}, {v}): {e}"))?;
                let p = lp.position.map(|c| c.to_f64());
                let nrm = lp.normal().map(|c| c.to_f64());
                if p.iter().chain(nrm.iter()).any(|c| !c.is_finite()) {
                    bail!("face {f} at ({u}, {v}): the limit surface is not finite");
                }
                let h = if lp.singular {
                    None
                } else {
                    Some(mean_curvature(&lp).ok_or_else(|| {
                        anyhow::anyhow!("face {f} at ({u}, {v}): the limit surface is degenerate")
                    })?)
                };
                let k = key(mesh, f as u32, i as u32, j as u32, nn);
                let s = *index.entry(k).or_insert_with(|| {
                    positions.push(p);
                    normal_sum.push([0.0; 3]);
                    h_sum.push((0.0, 0));
                    (positions.len() - 1) as u32
                });
                let ns = &mut normal_sum[s as usize];
                for d in 0..3 {
                    ns[d] += nrm[d];
                }
                if let Some(h) = h {
                    h_sum[s as usize].0 += h;
                    h_sum[s as usize].1 += 1;
                }
                grid[row(i, j)] = s;
            }
        }
        for i in 0..n {
            for j in 0..(n - i) {
                let a = grid[row(i, j)];
                let b = grid[row(i, j + 1)];
                let c = grid[row(i + 1, j)];
                triangles.push([a, b, c]);
                triangle_faces.push(f as u32);
                if j + 1 < n - i {
                    let d = grid[row(i + 1, j + 1)];
                    triangles.push([b, d, c]);
                    triangle_faces.push(f as u32);
                }
            }
        }
    }
    let mut normals = Vec::with_capacity(normal_sum.len());
    for (s, m) in normal_sum.iter().enumerate() {
        let len = dot(*m, *m).sqrt();
        if !(len > 0.0 && len.is_finite()) {
            bail!(
                "sample {s} at {:?}: the faces meeting there have opposite normals",
                positions[s]
            );
        }
        normals.push(m.map(|c| c / len));
    }
    let mut mean_curvature: Vec<Option<f64>> = h_sum
        .iter()
        .map(|&(sum, count)| (count > 0).then(|| sum / f64::from(count)))
        .collect();
    // Irregular vertices: the mean of the neighbouring samples that have a value.
    let missing: Vec<usize> = (0..mean_curvature.len())
        .filter(|&s| mean_curvature[s].is_none())
        .collect();
    if !missing.is_empty() {
        let mut around: HashMap<u32, (f64, u32)> = HashMap::new();
        for t in &triangles {
            for k in 0..3 {
                let s = t[k];
                if mean_curvature[s as usize].is_some() {
                    continue;
                }
                for q in [t[(k + 1) % 3], t[(k + 2) % 3]] {
                    if let Some(h) = mean_curvature[q as usize] {
                        let e = around.entry(s).or_insert((0.0, 0));
                        e.0 += h;
                        e.1 += 1;
                    }
                }
            }
        }
        for s in missing {
            let (sum, count) = around.get(&(s as u32)).copied().unwrap_or((0.0, 0));
            mean_curvature[s] = Some(if count > 0 {
                sum / f64::from(count)
            } else {
                0.0
            });
        }
    }
    let mean_curvature: Vec<f64> = mean_curvature
        .into_iter()
        .map(|h| h.unwrap_or(0.0))
        .collect();
    let control_samples: Vec<u32> = (0..mesh.vertex_count() as u32)
        .map(|v| index.get(&SampleKey::Vertex(v)).copied().unwrap_or(NONE))
        .collect();
    let boundary = boundary_loops(mesh, &index, nn);
    let control_positions: Vec<[f64; 3]> = mesh
        .positions()
        .iter()
        .map(|p| p.map(|c| c.to_f64()))
        .collect();
    if let Some(v) = control_positions
        .iter()
        .position(|p| p.iter().any(|c| !c.is_finite()))
    {
        bail!("control vertex {v}: position is not finite");
    }
    let control_faces: Vec<[u32; 3]> = (0..faces).map(|f| mesh.face(f)).collect();
    let control_corners: Vec<u32> = (0..mesh.vertex_count() as u32)
        .filter(|&v| mesh.tag(v) == VertexTag::Corner)
        .collect();
    let control_corner_angles = control_corners
        .iter()
        .map(|&v| mesh.corner_sector_angle(v))
        .collect();
    let mut control_creases: Vec<[u32; 2]> = (0..3 * faces as u32)
        .filter(|&h| mesh.is_crease(h) && mesh.twin(h) != NONE && mesh.twin(h) > h)
        .map(|h| {
            let (a, b) = (mesh.origin(h), mesh.target(h));
            [a.min(b), a.max(b)]
        })
        .collect();
    control_creases.sort_unstable();
    let (min, max) = bounds(&positions);
    Ok(Tessellation {
        samples_per_edge: n,
        positions,
        normals,
        mean_curvature,
        triangles,
        triangle_faces,
        boundary,
        control_samples,
        control_positions,
        control_faces,
        control_corners,
        control_corner_angles,
        control_concave_flatness: mesh.concave_flatness(),
        control_creases,
        min,
        max,
    })
}

/// Chains the samples along mesh-boundary half-edges into closed loops.
fn boundary_loops<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    index: &HashMap<SampleKey, u32>,
    n: u32,
) -> Vec<Vec<u32>> {
    let halfedges = 3 * mesh.face_count() as u32;
    let mut seen = vec![false; halfedges as usize];
    let mut loops = vec![];
    for start in 0..halfedges {
        if mesh.twin(start) != NONE || seen[start as usize] {
            continue;
        }
        let mut chain = vec![];
        let mut h = start;
        while !seen[h as usize] {
            seen[h as usize] = true;
            chain.push(index[&SampleKey::Vertex(mesh.origin(h))]);
            for k in 1..n {
                chain.push(index[&SampleKey::Edge(h, k)]);
            }
            // A boundary vertex's first outgoing half-edge is its boundary edge.
            h = mesh.vertex_edge(mesh.target(h));
            if mesh.twin(h) != NONE {
                break;
            }
        }
        loops.push(chain);
    }
    loops
}

/// The tessellation as OBJ text: a header comment, `v` and `vn` per sample, then
/// `f a//a b//b c//c` per triangle (1-based).
pub fn obj_text(t: &Tessellation) -> String {
    use std::fmt::Write as _;
    let mut text = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(
        text,
        "# soapfilm limit surface: {} control faces, {} samples per edge, {} vertices",
        t.control_faces.len(),
        t.samples_per_edge,
        t.positions.len()
    );
    for (p, n) in t.positions.iter().zip(&t.normals) {
        let _ = writeln!(text, "v {} {} {}", p[0], p[1], p[2]);
        let _ = writeln!(text, "vn {} {} {}", n[0], n[1], n[2]);
    }
    for f in &t.triangles {
        let [a, b, c] = f.map(|i| i + 1);
        let _ = writeln!(text, "f {a}//{a} {b}//{b} {c}//{c}");
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use soapfilm_core::mesh::{MeshLayout, TagOptions};
    use std::collections::HashMap;

    fn with_saddle(f: impl FnOnce(&ControlMesh<'_, f64>)) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/saddle.obj");
        let m = crate::input::read_input(&path).unwrap().file;
        let l = MeshLayout::new(m.positions.len(), m.faces.len());
        let mut p = m.positions.clone();
        let mut w = vec![0u32; l.words()];
        let mut b = vec![0u8; l.bytes()];
        let mut s = vec![0.0f64; l.scalars()];
        let tags = TagOptions::default();
        let mesh = ControlMesh::new(&mut p, &m.faces, &mut w, &mut b, &mut s, &tags).unwrap();
        f(&mesh);
    }

    #[test]
    fn samples_are_welded_topologically() {
        with_saddle(|mesh| {
            let (v, f) = (mesh.vertex_count(), mesh.face_count());
            let mut edges = HashMap::new();
            for h in 0..3 * f as u32 {
                let (a, b) = (mesh.origin(h), mesh.target(h));
                *edges.entry([a.min(b), a.max(b)]).or_insert(0) += 1;
            }
            let e = edges.len();
            let boundary_edges = edges.values().filter(|&&c| c == 1).count();
            for n in [1usize, 2, 4, 7] {
                let t = tessellate(mesh, n).unwrap();
                assert_eq!(
                    t.positions.len(),
                    v + e * (n - 1) + f * (n - 1) * n.saturating_sub(2) / 2,
                    "n = {n}"
                );
                assert_eq!(t.triangles.len(), f * n * n);
                // Every tessellation edge is shared by two triangles, or lies on the boundary.
                let mut te = HashMap::new();
                for tri in &t.triangles {
                    for k in 0..3 {
                        let (a, b) = (tri[k], tri[(k + 1) % 3]);
                        *te.entry((a, b)).or_insert(0) += 1;
                    }
                }
                assert!(
                    te.values().all(|&c| c == 1),
                    "n = {n}: a directed edge twice"
                );
                let open = te
                    .keys()
                    .filter(|&&(a, b)| !te.contains_key(&(b, a)))
                    .count();
                assert_eq!(open, boundary_edges * n);
                let loop_len: usize = t.boundary.iter().map(|l| l.len()).sum();
                assert_eq!(loop_len, boundary_edges * n);
                assert_eq!(t.boundary.len(), 1);
                // Loops follow the open edges' direction.
                for l in &t.boundary {
                    for k in 0..l.len() {
                        let (a, b) = (l[k], l[(k + 1) % l.len()]);
                        assert!(te.contains_key(&(a, b)) && !te.contains_key(&(b, a)));
                    }
                }
                for (s, nrm) in t.normals.iter().enumerate() {
                    assert!((dot(*nrm, *nrm).sqrt() - 1.0).abs() < 1e-12, "normal {s}");
                }
                assert!(t.mean_curvature.iter().all(|h| h.is_finite()));
                for p in &t.positions {
                    for d in 0..3 {
                        assert!(t.min[d] <= p[d] && p[d] <= t.max[d]);
                    }
                }
                // Control-vertex samples are the vertices' limit points.
                for vtx in 0..v as u32 {
                    let (lp, _) = soapfilm_core::vertex_limit(mesh, vtx).unwrap();
                    let q = t.positions[t.control_samples[vtx as usize] as usize];
                    for d in 0..3 {
                        assert!((lp[d] - q[d]).abs() < 1e-12, "vertex {vtx}");
                    }
                }
            }
        });
    }

    #[test]
    fn a_flat_grid_has_zero_mean_curvature() {
        with_saddle(|mesh| {
            let t = tessellate(mesh, 3).unwrap();
            assert!(t.max_abs_mean_curvature() > 0.0);
        });
        // A flat grid: H = 0 everywhere (up to rounding).
        let k = 4usize;
        let mut p = vec![];
        for i in 0..=k {
            for j in 0..=k {
                p.push([j as f64, i as f64, 0.0]);
            }
        }
        let id = |i: usize, j: usize| (i * (k + 1) + j) as u32;
        let mut faces = vec![];
        for i in 0..k {
            for j in 0..k {
                faces.push([id(i, j), id(i, j + 1), id(i + 1, j + 1)]);
                faces.push([id(i, j), id(i + 1, j + 1), id(i + 1, j)]);
            }
        }
        let l = MeshLayout::new(p.len(), faces.len());
        let mut w = vec![0u32; l.words()];
        let mut b = vec![0u8; l.bytes()];
        let mut s = vec![0.0f64; l.scalars()];
        let tags = TagOptions::default();
        let mesh = ControlMesh::new(&mut p, &faces, &mut w, &mut b, &mut s, &tags).unwrap();
        let t = tessellate(&mesh, 4).unwrap();
        assert!(t.max_abs_mean_curvature() < 1e-12);
        assert!(t.normals.iter().all(|n| (n[2] - 1.0).abs() < 1e-12));
        // Boundary vertices with one face are corners (the diagonal gives 0 and the last
        // vertex two faces).
        assert_eq!(t.control_corners, vec![id(0, k), id(k, 0)]);
        assert!(t.control_creases.is_empty());
    }
}
