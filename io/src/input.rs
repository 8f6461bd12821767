//! Reading the `solve` input by extension: OBJ control meshes (one line-numbered pass,
//! with `l` crease chains and `# corners:` tags) or boundary loops, and glTF 2.0 meshes.

use crate::gltf_in::{det3, Document, IDENTITY};
use crate::obj::{self, ObjFile};
use anyhow::{anyhow, bail, Context, Result};
use serde_json::Value;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// What the input file gave: a control mesh (or boundary loops) and its tags.
pub struct Input {
    /// Vertices, faces, boundary loops (only for files without faces) and corners, in the
    /// welded numbering.
    pub file: ObjFile,
    /// Crease edges from the file (OBJ `l` chains in a face file, glTF extras).
    pub creases: Vec<[u32; 2]>,
    /// Every file read (the input and any external glTF buffers): outputs must not be these.
    pub sources: Vec<PathBuf>,
    /// Vertices of the file that are not vertices of the mesh: merged into an earlier
    /// vertex with the same coordinates, or used by no triangle.
    pub dropped_vertices: usize,
}

/// Reads `path` as glTF (`.gltf`, `.glb`) or OBJ (anything else).
pub fn read_input(path: &Path) -> Result<Input> {
    match crate::extension(path).as_deref() {
        Some("gltf" | "glb") => read_gltf(path),
        _ => read_obj(path),
    }
}

/// The key of a position for exact welding (`-0.0` and `0.0` are one).
fn weld_key(p: [f64; 3]) -> [u64; 3] {
    p.map(|c| if c == 0.0 { 0u64 } else { c.to_bits() })
}

/// A welded mesh: its positions (first occurrences, file order), its faces, and for each
/// file vertex its mesh vertex (`None` if it is not one).
struct Welded {
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
    map: Vec<Option<u32>>,
}

/// Merges vertices with identical coordinates into the first and drops those no triangle
/// uses; `positions` are the file's vertices in order, `faces` index them. Zero
/// coordinates come out as `+0.0`.
fn weld(positions: &[[f64; 3]], faces: &[[u32; 3]]) -> Welded {
    let mut first: HashMap<[u64; 3], usize> = HashMap::new();
    let canon: Vec<usize> = positions
        .iter()
        .enumerate()
        .map(|(i, &p)| *first.entry(weld_key(p)).or_insert(i))
        .collect();
    let mut used = vec![false; positions.len()];
    for f in faces {
        for &v in f {
            used[canon[v as usize]] = true;
        }
    }
    let mut new_index = vec![None; positions.len()];
    let mut out = vec![];
    for i in 0..positions.len() {
        if canon[i] == i && used[i] {
            new_index[i] = Some(out.len() as u32);
            // -0.0 becomes 0.0: equal coordinates have equal bits.
            out.push(positions[i].map(|c| if c == 0.0 { 0.0 } else { c }));
        }
    }
    let map: Vec<Option<u32>> = (0..positions.len()).map(|i| new_index[canon[i]]).collect();
    let faces = faces
        .iter()
        .map(|f| f.map(|v| map[v as usize].expect("a face's vertex is used")))
        .collect();
    Welded {
        positions: out,
        faces,
        map,
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Faces whose corners coincide after welding, or whose corners are collinear (the sine
/// of the corner angle below 1e-12): one error naming the face via `describe`.
fn check_faces(
    positions: &[[f64; 3]],
    faces: &[[u32; 3]],
    describe: impl Fn(usize) -> String,
) -> Result<()> {
    for (k, f) in faces.iter().enumerate() {
        if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
            bail!(
                "{}: two of its corners are the same point (vertices {} {} {})",
                describe(k),
                f[0],
                f[1],
                f[2]
            );
        }
        let [a, b, c] = f.map(|v| positions[v as usize]);
        let (e1, e2) = (sub(b, a), sub(c, a));
        let area2 = norm(cross(e1, e2));
        // (NaN fails the test too.)
        if area2.partial_cmp(&(1e-12 * norm(e1) * norm(e2))) != Some(std::cmp::Ordering::Greater) {
            bail!(
                "{}: zero area (vertices {} {} {} are collinear)",
                describe(k),
                f[0],
                f[1],
                f[2]
            );
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// OBJ

/// Whether an OBJ text has `f` records (a control mesh) rather than only `l` loops.
fn has_faces(text: &str) -> bool {
    text.lines()
        .any(|l| l.split('#').next().unwrap_or("").split_whitespace().next() == Some("f"))
}

fn resolve_index(tok: &str, nv: usize, line: usize) -> Result<usize> {
    let first = tok.split('/').next().unwrap_or("");
    let i: i64 = first
        .parse()
        .map_err(|_| anyhow!("line {line}: bad vertex index `{tok}`"))?;
    let idx = match i {
        0 => bail!("line {line}: vertex index 0 (OBJ indices start at 1)"),
        i if i > 0 => i - 1,
        i => nv as i64 + i,
    };
    if idx < 0 || idx as usize >= nv {
        bail!("line {line}: vertex index {i} out of range (the file has {nv} vertices so far)");
    }
    Ok(idx as usize)
}

/// The line-numbered pass over an OBJ face file: vertices, face records, crease chains,
/// corners and corner angles, in file numbering.
struct ObjScan {
    positions: Vec<[f64; 3]>,
    /// Per `f` record: its line and file vertex indices.
    faces: Vec<(usize, Vec<usize>)>,
    /// Per `l` record: its line and file vertex indices.
    chains: Vec<(usize, Vec<usize>)>,
    /// Per `# corners:` entry: its line and file vertex index.
    corners: Vec<(usize, usize)>,
    /// Per `# corner-angles:` entry: its line, file vertex index and angle (radians).
    corner_angles: Vec<(usize, usize, f64)>,
    /// The last `# concave-flatness:` line's value.
    concave_flatness: bool,
    /// The last `# points:` line's value.
    points: Option<obj::Points>,
}

fn scan_obj(text: &str) -> Result<ObjScan> {
    let mut s = ObjScan {
        positions: vec![],
        faces: vec![],
        chains: vec![],
        corners: vec![],
        corner_angles: vec![],
        concave_flatness: false,
        points: None,
    };
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        if raw.trim_end().ends_with('\\') {
            bail!("line {line}: line continuations (`\\`) are not supported");
        }
        if let Some(rest) = raw.trim().strip_prefix('#') {
            if let Some(list) = rest.trim().strip_prefix("corners:") {
                for tok in list.split_whitespace() {
                    s.corners
                        .push((line, resolve_index(tok, s.positions.len(), line)?));
                }
            }
            if let Some(list) = rest.trim().strip_prefix("corner-angles:") {
                for (v, a) in crate::obj::parse_corner_angle_list(list, s.positions.len(), line)? {
                    s.corner_angles.push((line, v, a));
                }
            }
            if let Some(value) = rest.trim().strip_prefix("concave-flatness:") {
                s.concave_flatness = crate::obj::parse_switch(value, line)?;
            }
            if let Some(value) = rest.trim().strip_prefix("points:") {
                s.points = Some(crate::obj::parse_points(value, line)?);
            }
            continue;
        }
        let l = raw.split('#').next().unwrap_or("").trim();
        let mut it = l.split_whitespace();
        match it.next() {
            None => {}
            Some("v") => {
                let toks: Vec<&str> = it.collect();
                let mut x = [0.0f64; 4];
                if !matches!(toks.len(), 3 | 4 | 6) {
                    bail!(
                        "line {line}: a vertex has 3 coordinates (4 with w, 6 with a colour), not {}",
                        toks.len()
                    );
                }
                for (k, tok) in toks.iter().enumerate().take(4) {
                    x[k] = tok.parse().map_err(|_| {
                        anyhow!("line {line}: coordinate {} `{tok}` is not a number", k + 1)
                    })?;
                }
                let mut p = [x[0], x[1], x[2]];
                if toks.len() == 4 {
                    if x[3] == 0.0 {
                        bail!("line {line}: vertex weight w is 0");
                    }
                    p = p.map(|c| c / x[3]);
                }
                if let Some(k) = p.iter().position(|c| !c.is_finite()) {
                    bail!("line {line}: coordinate {} is not finite", k + 1);
                }
                s.positions.push(p);
            }
            Some("f") => {
                let toks: Vec<&str> = it.collect();
                if toks.len() < 3 {
                    bail!(
                        "line {line}: a face needs at least 3 vertices, this one has {}",
                        toks.len()
                    );
                }
                let idx = toks
                    .iter()
                    .map(|t| resolve_index(t, s.positions.len(), line))
                    .collect::<Result<Vec<_>>>()?;
                s.faces.push((line, idx));
            }
            Some("l") => {
                let idx = it
                    .map(|t| resolve_index(t, s.positions.len(), line))
                    .collect::<Result<Vec<_>>>()?;
                if idx.len() < 2 {
                    bail!("line {line}: a crease chain needs at least 2 vertices");
                }
                s.chains.push((line, idx));
            }
            Some("vt" | "vn" | "vp" | "o" | "g" | "s" | "usemtl" | "mtllib") => {}
            Some(other) => bail!("line {line}: unknown OBJ record `{other}`"),
        }
    }
    Ok(s)
}

/// A polygon of more than three vertices is fan-triangulated from its first vertex; that
/// is only right when every fan triangle turns like the polygon.
fn check_fan(p: &[[f64; 3]], line: usize) -> Result<()> {
    let n = p.len();
    if n <= 3 {
        return Ok(());
    }
    // Newell's normal of the polygon.
    let mut nn = [0.0f64; 3];
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        nn[0] += (a[1] - b[1]) * (a[2] + b[2]);
        nn[1] += (a[2] - b[2]) * (a[0] + b[0]);
        nn[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    for i in 1..n - 1 {
        let c = cross(sub(p[i], p[0]), sub(p[i + 1], p[0]));
        if c[0] * nn[0] + c[1] * nn[1] + c[2] * nn[2] <= 0.0 {
            bail!(
                "line {line}: polygon of {n} vertices cannot be triangulated as a fan from its first vertex (not convex); triangulate it first"
            );
        }
    }
    Ok(())
}

fn read_obj(path: &Path) -> Result<Input> {
    let name = path.display();
    let text = std::fs::read_to_string(path).with_context(|| format!("{name}: cannot read"))?;
    let mut input = obj_from_text(&text, &name.to_string())?;
    input.sources = vec![path.to_path_buf()];
    Ok(input)
}

/// Reads an OBJ text as [`read_input`] reads an OBJ file named `name` (for messages);
/// `sources` is left empty.
pub fn obj_from_text(text: &str, name: &str) -> Result<Input> {
    let sources = vec![];
    if !has_faces(text) {
        // Boundary loops: the strict reader, numbering as in the file.
        let file = obj::parse_any(text).with_context(|| name.to_string())?;
        return Ok(Input {
            file,
            creases: vec![],
            sources,
            dropped_vertices: 0,
        });
    }
    let scan = scan_obj(text).with_context(|| name.to_string())?;
    for (line, idx) in &scan.faces {
        let p: Vec<[f64; 3]> = idx.iter().map(|&i| scan.positions[i]).collect();
        check_fan(&p, *line).with_context(|| name.to_string())?;
    }
    // Faces fan-triangulated from their first vertex, in file order, each triangle
    // remembering its `f` record's line.
    let mut faces: Vec<[u32; 3]> = vec![];
    let mut lines = vec![];
    for (line, idx) in &scan.faces {
        for k in 1..idx.len() - 1 {
            faces.push([idx[0], idx[k], idx[k + 1]].map(|i| i as u32));
            lines.push(*line);
        }
    }
    let w = weld(&scan.positions, &faces);
    check_faces(&w.positions, &w.faces, |k| {
        format!("{name}: line {}: face {k}", lines[k])
    })?;
    let edges: HashSet<[u32; 2]> = w
        .faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| [f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3])]))
        .collect();
    let mesh_vertex = |line: usize, i: usize| -> Result<u32> {
        w.map[i].ok_or_else(|| anyhow!("{name}: line {line}: vertex {} is on no face", i + 1))
    };
    let mut creases = vec![];
    for (line, idx) in &scan.chains {
        for pair in idx.windows(2) {
            let (a, b) = (mesh_vertex(*line, pair[0])?, mesh_vertex(*line, pair[1])?);
            if !edges.contains(&[a.min(b), a.max(b)]) {
                bail!(
                    "{name}: line {line}: crease segment {}-{} is not an edge of the mesh",
                    pair[0] + 1,
                    pair[1] + 1
                );
            }
            creases.push([a, b]);
        }
    }
    let mut corners = vec![];
    for &(line, i) in &scan.corners {
        corners.push(mesh_vertex(line, i)?);
    }
    let mut corner_angles = vec![];
    for &(line, i, a) in &scan.corner_angles {
        corner_angles.push((mesh_vertex(line, i)?, a));
    }
    let dropped = scan.positions.len() - w.positions.len();
    Ok(Input {
        file: ObjFile {
            positions: w.positions,
            faces: w.faces,
            loops: vec![],
            corners,
            corner_angles,
            concave_flatness: scan.concave_flatness,
            points: scan.points,
            kinked: vec![],
            notes: vec![],
        },
        creases,
        sources,
        dropped_vertices: dropped,
    })
}

// ---------------------------------------------------------------------------------------
// glTF

fn index_list(v: &Value, what: &str) -> Result<Vec<u32>> {
    let arr = v
        .as_array()
        .ok_or_else(|| anyhow!("{what}: expected an array of vertex numbers"))?;
    arr.iter()
        .map(|x| {
            x.as_u64()
                .and_then(|x| u32::try_from(x).ok())
                .ok_or_else(|| anyhow!("{what}: `{x}` is not a vertex number"))
        })
        .collect()
}

fn read_gltf(path: &Path) -> Result<Input> {
    let mut sources = vec![path.to_path_buf()];
    let name = path.display().to_string();
    let g = Document::read(path, &mut sources).map_err(|e| anyhow!("{name}: {e:#}"))?;
    let mut input = gltf_document(&g, &name)?;
    input.sources = sources;
    Ok(input)
}

/// Reads a glTF document as [`read_input`] reads a glTF file named `name` (for
/// messages); `sources` is left empty.
pub fn gltf_document(g: &Document, name: &str) -> Result<Input> {
    let sources = vec![];
    let mut positions: Vec<[f64; 3]> = vec![];
    let mut faces: Vec<[u32; 3]> = vec![];
    // Per face: its primitive (in `primitive_names`) and its number there.
    let mut primitive_names: Vec<String> = vec![];
    let mut face_names: Vec<(usize, usize)> = vec![];
    let mut tag_sets: Vec<(String, Value)> = vec![];
    let instances = g.mesh_instances().map_err(|e| anyhow!("{name}: {e:#}"))?;
    // The document's budget before any read: every instance of every mesh reads its
    // positions again.
    let mut total = 0u64;
    for (mi, _, via) in &instances {
        let own_surface = g.soapfilm_extras(*mi, name).ok().flatten().and_then(|e| {
            e.get("role")
                .and_then(Value::as_str)
                .map(|r| r == "limit surface")
        }) == Some(true);
        if own_surface {
            continue;
        }
        total = total.saturating_add(g.positions_in(*mi));
        if total > crate::gltf_in::MAX_VERTICES {
            bail!(
                "{name}: mesh {mi} ({via}): its instance takes the document past {} vertices in all (each primitive of each mesh instance counts)",
                crate::gltf_in::MAX_VERTICES
            );
        }
    }
    for (mi, matrix, via) in instances {
        let what_mesh = format!("{name}: mesh {mi} ({via})");
        let extras = g.soapfilm_extras(mi, &what_mesh)?;
        if extras
            .as_ref()
            .and_then(|e| e.get("role"))
            .and_then(Value::as_str)
            == Some("limit surface")
        {
            // soapfilm's own output: read its control mesh, not the tessellated surface.
            continue;
        }
        let mut read_any = false;
        for prim in g.triangle_primitives(mi, &what_mesh)? {
            let what = format!("{what_mesh} primitive {}", prim.index);
            let (mode, local, index) = (prim.mode, prim.positions, prim.indices);
            let tris: Vec<[u32; 3]> = match mode {
                4 => {
                    if !index.len().is_multiple_of(3) {
                        bail!(
                            "{what}: {} indices is not a whole number of triangles",
                            index.len()
                        );
                    }
                    index.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
                }
                5 => (0..index.len().saturating_sub(2))
                    .map(|k| {
                        if k % 2 == 0 {
                            [index[k], index[k + 1], index[k + 2]]
                        } else {
                            [index[k + 1], index[k], index[k + 2]]
                        }
                    })
                    .collect(),
                _ => (1..index.len().saturating_sub(1))
                    .map(|k| [index[0], index[k], index[k + 1]])
                    .collect(),
            };
            for (k, t) in tris.iter().enumerate() {
                if let Some(&v) = t.iter().find(|&&v| v as usize >= local.len()) {
                    bail!(
                        "{what}: triangle {k} refers to vertex {v}, but POSITION has {}",
                        local.len()
                    );
                }
            }
            let flip = det3(&matrix) < 0.0;
            let base = positions.len() as u32;
            for (k, p) in local.iter().enumerate() {
                if let Some(c) = p.iter().position(|c| !c.is_finite()) {
                    bail!("{what}: vertex {k}: coordinate {} is not finite", c + 1);
                }
                let p = p.map(f64::from);
                let q = if matrix == IDENTITY {
                    p
                } else {
                    let m = &matrix;
                    [0, 1, 2].map(|r| m[0][r] * p[0] + m[1][r] * p[1] + m[2][r] * p[2] + m[3][r])
                };
                if q.iter().any(|c| !c.is_finite()) {
                    bail!("{what}: vertex {k}: not finite after the node transform");
                }
                positions.push(q);
            }
            for (k, t) in tris.iter().enumerate() {
                let t = if flip { [t[0], t[2], t[1]] } else { *t };
                faces.push(t.map(|v| base + v));
                face_names.push((primitive_names.len(), k));
            }
            primitive_names.push(what);
            read_any = true;
        }
        if read_any {
            if let Some(e) = extras {
                tag_sets.push((what_mesh, e));
            }
        }
    }
    if faces.is_empty() {
        bail!("{name}: no triangles (no mesh has a triangle primitive)");
    }
    let w = weld(&positions, &faces);
    check_faces(&w.positions, &w.faces, |k| {
        format!(
            "{}: triangle {}",
            primitive_names[face_names[k].0], face_names[k].1
        )
    })?;
    let nv = w.positions.len() as u32;
    let mut corners = vec![];
    let mut creases = vec![];
    let mut corner_angles = vec![];
    let mut concave_flatness = false;
    for (what, e) in &tag_sets {
        if let Some(c) = e.get("concave_flatness") {
            concave_flatness |= c.as_bool().ok_or_else(|| {
                anyhow!("{what}: extras.soapfilm.concave_flatness: expected true or false")
            })?;
        }
        if let Some(c) = e.get("corner_angles") {
            let what = format!("{what}: extras.soapfilm.corner_angles");
            let arr = c
                .as_array()
                .ok_or_else(|| anyhow!("{what}: expected an array of [vertex, degrees] pairs"))?;
            for pair in arr {
                let (v, d) = match pair.as_array().map(|p| p.as_slice()) {
                    Some([v, d]) => (v.as_u64(), d.as_f64()),
                    _ => (None, None),
                };
                let (Some(v), Some(d)) = (v, d) else {
                    bail!("{what}: `{pair}` is not a [vertex, degrees] pair");
                };
                if v >= u64::from(nv) {
                    bail!("{what}: vertex {v} does not exist (the mesh has {nv} vertices)");
                }
                if !crate::obj::is_corner_degrees(d) {
                    bail!(
                        "{what}: corner angle {d} is not between 0 and {} degrees",
                        crate::obj::MAX_CORNER_DEGREES
                    );
                }
                corner_angles.push((v as u32, d.to_radians()));
            }
        }
        if let Some(c) = e.get("corners") {
            let what = format!("{what}: extras.soapfilm.corners");
            for v in index_list(c, &what)? {
                if v >= nv {
                    bail!("{what}: vertex {v} does not exist (the mesh has {nv} vertices)");
                }
                corners.push(v);
            }
        }
        if let Some(c) = e.get("creases") {
            let what = format!("{what}: extras.soapfilm.creases");
            let arr = c
                .as_array()
                .ok_or_else(|| anyhow!("{what}: expected an array of [a, b] pairs"))?;
            for pair in arr {
                let ab = index_list(pair, &what)?;
                if ab.len() != 2 {
                    bail!("{what}: `{pair}` is not an [a, b] pair");
                }
                if let Some(&v) = ab.iter().find(|&&v| v >= nv) {
                    bail!("{what}: vertex {v} does not exist (the mesh has {nv} vertices)");
                }
                creases.push([ab[0], ab[1]]);
            }
        }
    }
    let dropped = positions.len() - w.positions.len();
    Ok(Input {
        file: ObjFile {
            positions: w.positions,
            faces: w.faces,
            loops: vec![],
            corners,
            corner_angles,
            concave_flatness,
            points: None,
            kinked: vec![],
            notes: vec![],
        },
        creases,
        sources,
        dropped_vertices: dropped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_text(name: &str, text: &str) -> Result<Input> {
        let path = std::env::temp_dir().join(format!("soapfilm-io-{}-{name}", std::process::id()));
        std::fs::write(&path, text).unwrap();
        let r = read_obj(&path);
        let _ = std::fs::remove_file(&path);
        r
    }

    #[test]
    fn obj_faces_are_read_in_the_one_pass_with_their_records_meaning() {
        // Weights divide, `v/vt/vn` and negative indices resolve, a pentagon is a fan from
        // its first vertex in file order, and a duplicate vertex welds into the first.
        let text = "v 0 0 0\nv 2 0 0 2\nv 2 1 0\nv 1 2 0\nv 0 1 0\nv 1 0 0\nvt 0 0\nvn 0 0 1\n\
                    o a\nf 1/1/1 2/1/1 3 4 -2\n";
        let r = read_text("fan.obj", text)
            .map_err(|e| format!("{e:#}"))
            .unwrap();
        assert_eq!(r.file.positions[1], [1.0, 0.0, 0.0]);
        assert_eq!(r.file.faces, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
        // Vertex 6 equals vertex 2 once divided by its weight, and is on no face.
        assert_eq!(r.dropped_vertices, 1);
        // A face's line is the `f` record's, whichever fan triangle fails.
        let bad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 2 2 0\n\nf 1 2 3\nf 1 3 4\n";
        let e = read_text("bad.obj", bad)
            .err()
            .expect("a collinear face is an error");
        assert!(
            format!("{e:#}").contains("line 7: face 1: zero area"),
            "{e:#}"
        );
    }

    #[test]
    fn welding_merges_equal_positions_and_drops_unused() {
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [9.0, 9.0, 9.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, -0.0],
        ];
        let w = weld(&p, &[[0, 1, 2], [4, 5, 2]]);
        assert_eq!(w.positions.len(), 4);
        assert_eq!(w.faces, vec![[0, 1, 2], [1, 3, 2]]);
        assert_eq!(
            w.map,
            vec![Some(0), Some(1), Some(2), None, Some(1), Some(3)]
        );
    }

    #[test]
    fn fans_of_non_convex_polygons_are_refused() {
        let square = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        assert!(check_fan(&square, 1).is_ok());
        // An arrow head: the fan from its first vertex folds.
        let dart = [
            [0.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [0.0, 2.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        assert!(check_fan(&dart, 1).is_err());
    }
}
