//! glTF 2.0 output: the limit surface (positions, normals, mean curvature, its colour map)
//! and the control mesh with its tags, as `.glb` or as `.gltf` with a `.bin` side file.

use crate::atomic::{write_atomically, write_pair};
use crate::extension;
use crate::surface::{curvature_colour_linear, curvature_scale, Tessellation};
use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const LINES: u32 = 1;
const TRIANGLES: u32 = 4;

/// The control mesh and its tags, as written (and read back by `input`).
pub struct ControlOut<'a> {
    /// Control points.
    pub positions: &'a [[f64; 3]],
    /// Control triangles.
    pub faces: &'a [[u32; 3]],
    /// Corner vertices.
    pub corners: &'a [u32],
    /// Per corner: the sector angle its rules were built with (radians), if it has one.
    pub corner_angles: &'a [Option<f64>],
    /// Whether concave corners have the flatness modification.
    pub concave_flatness: bool,
    /// Crease edges inside the mesh (boundary edges are creases anyway).
    pub creases: &'a [[u32; 2]],
}

impl ControlOut<'_> {
    /// Per corner: its sector angle as the files write it (degrees chosen so that
    /// reading them back gives the same radians), or `None` if a file cannot carry it
    /// (sectors of different angles, or outside the angles files accept).
    fn written_degrees(&self) -> impl Iterator<Item = (u32, Option<f64>)> + '_ {
        self.corners.iter().zip(self.corner_angles).map(|(&v, a)| {
            let d = a.map(crate::obj::degrees_reading_back_as);
            (v, d.filter(|&d| crate::obj::is_corner_degrees(d)))
        })
    }

    /// The corners whose sector angle a file can carry, as `(vertex, degrees)` (0-based
    /// vertices).
    pub fn angle_entries(&self) -> Vec<(u32, f64)> {
        self.written_degrees()
            .filter_map(|(v, d)| Some((v, d?)))
            .collect()
    }

    /// The corners whose angle a file cannot carry (interior creases through the corner).
    /// Read back, their angles are measured on the written points.
    pub fn unwritten_angles(&self) -> Vec<u32> {
        self.written_degrees()
            .filter_map(|(v, d)| d.is_none().then_some(v))
            .collect()
    }
}

impl<'a> ControlOut<'a> {
    /// The control mesh of a tessellation, with its corners and inner creases.
    pub fn of(t: &'a Tessellation) -> Self {
        ControlOut {
            positions: &t.control_positions,
            faces: &t.control_faces,
            corners: &t.control_corners,
            corner_angles: &t.control_corner_angles,
            concave_flatness: t.control_concave_flatness,
            creases: &t.control_creases,
        }
    }
}

/// The binary buffer and the JSON arrays that describe it.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    fn view(&mut self, bytes: &[u8], target: u32) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views.push(json!({
            "buffer": 0,
            "byteOffset": offset,
            "byteLength": bytes.len(),
            "target": target,
        }));
        self.views.len() - 1
    }

    /// A float accessor of `width` components per element; `bounds` adds `min`/`max`.
    fn floats(&mut self, data: &[f32], width: usize, bounds: bool) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes, ARRAY_BUFFER);
        let kind = match width {
            1 => "SCALAR",
            3 => "VEC3",
            _ => "VEC4",
        };
        let mut a = json!({
            "bufferView": view,
            "componentType": FLOAT,
            "count": data.len() / width,
            "type": kind,
        });
        if bounds {
            let mut lo = vec![f32::INFINITY; width];
            let mut hi = vec![f32::NEG_INFINITY; width];
            for e in data.chunks_exact(width) {
                for d in 0..width {
                    lo[d] = lo[d].min(e[d]);
                    hi[d] = hi[d].max(e[d]);
                }
            }
            // The f32 values widened exactly: the validator compares them bit for bit.
            a["min"] = json!(lo.iter().map(|&x| f64::from(x)).collect::<Vec<_>>());
            a["max"] = json!(hi.iter().map(|&x| f64::from(x)).collect::<Vec<_>>());
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn indices(&mut self, data: &[u32]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.view(&bytes, ELEMENT_ARRAY_BUFFER);
        self.accessors.push(json!({
            "bufferView": view,
            "componentType": UNSIGNED_INT,
            "count": data.len(),
            "type": "SCALAR",
        }));
        self.accessors.len() - 1
    }
}

fn to_f32(what: &str, p: &[[f64; 3]]) -> Result<Vec<f32>> {
    let mut out = Vec::with_capacity(3 * p.len());
    for (i, q) in p.iter().enumerate() {
        for &c in q {
            // -0.0 is written as 0.0 (readers weld and hash equal coordinates alike).
            let x = c as f32;
            let x = if x == 0.0 { 0.0 } else { x };
            if !x.is_finite() {
                bail!("{what} vertex {i}: coordinate {c} does not fit in a 32-bit float");
            }
            out.push(x);
        }
    }
    Ok(out)
}

fn material(name: &str, colour: [f64; 4], blend: bool) -> Value {
    let mut m = json!({
        "name": name,
        "pbrMetallicRoughness": {
            "baseColorFactor": colour,
            "metallicFactor": 0.0,
            "roughnessFactor": 0.6,
        },
        "doubleSided": true,
    });
    if blend {
        m["alphaMode"] = json!("BLEND");
    }
    m
}

/// Adds the control mesh as a mesh of two primitives over one POSITION accessor: its
/// triangles (a translucent hull) and its edges (lines); tags in the mesh's `extras`.
fn control_mesh(b: &mut Builder, c: &ControlOut<'_>, materials: &mut Vec<Value>) -> Result<Value> {
    let pos = b.floats(&to_f32("control mesh", c.positions)?, 3, true);
    let tri: Vec<u32> = c.faces.iter().flatten().copied().collect();
    let tri = b.indices(&tri);
    let mut edges: Vec<[u32; 2]> = c
        .faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| [f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3])]))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let lines: Vec<u32> = edges.iter().flatten().copied().collect();
    let lines = b.indices(&lines);
    materials.push(material(
        "control mesh faces",
        [0.55, 0.65, 0.9, 0.25],
        true,
    ));
    let faces_material = materials.len() - 1;
    materials.push(material(
        "control mesh edges",
        [0.05, 0.05, 0.05, 1.0],
        false,
    ));
    let edges_material = materials.len() - 1;
    Ok(json!({
        "name": "control mesh",
        "primitives": [
            {"attributes": {"POSITION": pos}, "indices": tri, "mode": TRIANGLES,
             "material": faces_material},
            {"attributes": {"POSITION": pos}, "indices": lines, "mode": LINES,
             "material": edges_material},
        ],
        "extras": {"soapfilm": {
            "role": "control mesh",
            "corners": c.corners,
            "corner_angles": c.angle_entries().iter()
                .map(|&(v, d)| json!([v, d]))
                .collect::<Vec<_>>(),
            "creases": c.creases,
            "concave_flatness": c.concave_flatness,
        }},
    }))
}

/// The glTF JSON and binary buffer of the limit surface (mesh 0), the control mesh
/// (mesh 1) and the boundary curves (mesh 2, lines); of the control mesh alone when
/// `surface` is `None`.
fn document(surface: Option<&Tessellation>, control: &ControlOut<'_>) -> Result<(Value, Vec<u8>)> {
    let mut b = Builder::default();
    let mut meshes = vec![];
    let mut materials = vec![];
    let mut nodes = vec![];
    let mut boundary = None;
    if let Some(t) = surface {
        let pos = b.floats(&to_f32("limit surface", &t.positions)?, 3, true);
        let mut normals = Vec::with_capacity(3 * t.normals.len());
        for n in &t.normals {
            let m = n.map(|c| c as f32);
            let len = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
            normals.extend(m.map(|c| c / len));
        }
        let nrm = b.floats(&normals, 3, false);
        let scale = curvature_scale(&t.mean_curvature);
        let colours: Vec<f32> = t
            .mean_curvature
            .iter()
            .flat_map(|&h| curvature_colour_linear(h, scale))
            .collect();
        let col = b.floats(&colours, 3, false);
        let h: Vec<f32> = t.mean_curvature.iter().map(|&h| h as f32).collect();
        let hh = b.floats(&h, 1, true);
        let tri: Vec<u32> = t.triangles.iter().flatten().copied().collect();
        let tri = b.indices(&tri);
        materials.push(material("limit surface", [1.0, 1.0, 1.0, 1.0], false));
        meshes.push(json!({
            "name": "limit surface",
            "primitives": [{
                "attributes": {"POSITION": pos, "NORMAL": nrm, "COLOR_0": col,
                               "_MEAN_CURVATURE": hh},
                "indices": tri,
                "mode": TRIANGLES,
                "material": materials.len() - 1,
            }],
            "extras": {"soapfilm": {
                "role": "limit surface",
                "samples_per_edge": t.samples_per_edge,
                "colour_map": "ColorBrewer RdBu: blue at -scale, white at 0, red at +scale",
                "colour_scale": scale,
                "colour_scale_percentile": crate::surface::CURVATURE_SCALE_PERCENTILE,
                "max_abs_mean_curvature": t.max_abs_mean_curvature(),
                "min": t.min,
                "max": t.max,
            }},
        }));
        nodes.push(json!({"name": "limit surface", "mesh": meshes.len() - 1}));
        let mut lines = vec![];
        for l in &t.boundary {
            for k in 0..l.len() {
                lines.extend([l[k], l[(k + 1) % l.len()]]);
            }
        }
        boundary = Some((pos, lines));
    }
    meshes.push(control_mesh(&mut b, control, &mut materials)?);
    nodes.push(json!({"name": "control mesh", "mesh": meshes.len() - 1}));
    // The boundary curves as lines over the surface's samples.
    if let Some((pos, lines)) = boundary.filter(|(_, l)| !l.is_empty()) {
        let lines = b.indices(&lines);
        materials.push(material("boundary", [0.0, 0.0, 0.0, 1.0], false));
        meshes.push(json!({
            "name": "boundary",
            "primitives": [{"attributes": {"POSITION": pos}, "indices": lines,
                            "mode": LINES, "material": materials.len() - 1}],
        }));
        nodes.push(json!({"name": "boundary", "mesh": meshes.len() - 1}));
    }
    while b.bin.len() % 4 != 0 {
        b.bin.push(0);
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": concat!("soapfilm ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": "soapfilm", "nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{"byteLength": b.bin.len()}],
    });
    Ok((doc, b.bin))
}

/// The binary glTF container: header, JSON chunk (space padded), BIN chunk (zero padded).
pub fn glb(doc: &Value, bin: &[u8]) -> Result<Vec<u8>> {
    let mut js = serde_json::to_vec(doc)?;
    while js.len() % 4 != 0 {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let total32 = u32::try_from(total).context("the glTF is larger than 4 GiB")?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    Ok(out)
}

/// The `.bin` side file written next to a `.gltf`.
pub fn side_file(path: &Path) -> PathBuf {
    path.with_extension("bin")
}

/// Percent-encodes a file name for a relative URI (RFC 3986 unreserved kept).
fn uri_of(name: &str) -> String {
    let mut s = String::new();
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
            s.push(b as char);
        } else {
            s.push_str(&format!("%{b:02X}"));
        }
    }
    s
}

/// Writes the document to `path`: `.glb` as one file, `.gltf` with its buffer in the
/// side file `<stem>.bin`; both through temporary files renamed only when both are
/// complete, so a failure leaves neither.
fn write(path: &Path, doc: Value, bin: Vec<u8>) -> Result<()> {
    match extension(path).as_deref() {
        Some("glb") => write_atomically(path, &glb(&doc, &bin)?),
        Some("gltf") => {
            let side = side_file(path);
            let name = side
                .file_name()
                .with_context(|| format!("{}: not a file name", path.display()))?
                .to_string_lossy()
                .to_string();
            let mut doc = doc;
            doc["buffers"][0]["uri"] = json!(uri_of(&name));
            let text = serde_json::to_vec_pretty(&doc)?;
            write_pair(&side, &bin, path, &text)
        }
        _ => bail!("{}: a glTF file must end in .glb or .gltf", path.display()),
    }
}

/// Writes the limit surface and the control mesh to `path` (`.glb` or `.gltf`).
pub fn write_surface(t: &Tessellation, path: &Path) -> Result<()> {
    let (doc, bin) = document(Some(t), &ControlOut::of(t))?;
    write(path, doc, bin)
}

/// Writes a control mesh with its tags alone to `path` (`.glb` or `.gltf`).
pub fn write_control(c: &ControlOut<'_>, path: &Path) -> Result<()> {
    let (doc, bin) = document(None, c)?;
    write(path, doc, bin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glb_chunks_are_aligned_and_sized() {
        let c = ControlOut {
            positions: &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.25]],
            faces: &[[0, 1, 2]],
            corners: &[0, 1, 2],
            corner_angles: &[Some(1.0), None, Some(0.5)],
            concave_flatness: false,
            creases: &[],
        };
        let (doc, bin) = document(None, &c).unwrap();
        let g = glb(&doc, &bin).unwrap();
        assert_eq!(&g[0..4], b"glTF");
        assert_eq!(
            u32::from_le_bytes(g[8..12].try_into().unwrap()) as usize,
            g.len()
        );
        let jl = u32::from_le_bytes(g[12..16].try_into().unwrap()) as usize;
        assert_eq!(jl % 4, 0);
        assert_eq!(&g[16..20], b"JSON");
        let js: Value = serde_json::from_slice(&g[20..20 + jl]).unwrap();
        assert_eq!(js["accessors"][0]["max"], json!([1.0, 1.0, 0.25]));
        assert_eq!(
            js["buffers"][0]["byteLength"].as_u64().unwrap() as usize,
            bin.len()
        );
        assert_eq!(&g[24 + jl..28 + jl], b"BIN\0");
        assert_eq!(uri_of("a b+c.bin"), "a%20b%2Bc.bin");
    }
}
