//! The glTF 2.0 document, read by soapfilm itself: the GLB container, the JSON's
//! references, types, offsets, strides and lengths all checked before a byte is read.
//!
//! Only what a control mesh needs is read: buffers (GLB chunk, `data:` URI or a file
//! beside the document), buffer views, float `VEC3` positions and unsigned integer
//! indices, triangle primitives, the node tree with its transforms, scenes and mesh
//! `extras`. Every index into an array is checked against the array; every accessor is
//! checked against its view and the view against its buffer, so a malformed file is one
//! error naming the element, never a panic or a read out of bounds.

use anyhow::{anyhow, bail, Context, Result};
use serde_json::Value;
use std::cell::Cell;
use std::path::{Path, PathBuf};

/// GLB magic, `glTF`.
const GLB_MAGIC: &[u8; 4] = b"glTF";
/// GLB chunk type of the JSON chunk, `JSON`.
const CHUNK_JSON: u32 = 0x4E4F_534A;
/// GLB chunk type of the binary chunk, `BIN\0`.
const CHUNK_BIN: u32 = 0x004E_4942;

/// Component types (`accessor.componentType`).
const UNSIGNED_BYTE: u64 = 5121;
const UNSIGNED_SHORT: u64 = 5123;
const UNSIGNED_INT: u64 = 5125;
const FLOAT: u64 = 5126;

/// The most POSITION elements [`Document::triangle_primitives`] reads from one document
/// in all, over every call: every primitive of every instance of a mesh counts, since
/// each is read anew. Bounds what a small file that names one large accessor many times
/// (from many primitives or many nodes) makes the reader allocate.
pub const MAX_VERTICES: u64 = 1 << 22;
/// The most indices (with `MAX_VERTICES`) read from one document in all.
pub const MAX_INDICES: u64 = 3 << 22;

/// A column-major 4x4 matrix, `m[column][row]`, as glTF stores it.
pub type Matrix = [[f64; 4]; 4];

/// The identity.
pub const IDENTITY: Matrix = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// A glTF document with its buffers loaded.
pub struct Document {
    json: Value,
    buffers: Vec<Vec<u8>>,
    /// Positions and indices read so far (see [`MAX_VERTICES`]).
    read: Cell<[u64; 2]>,
}

/// One triangle primitive: its positions (as stored) and its vertex indices, in the
/// primitive's mode.
pub struct Primitive {
    /// The primitive's place in its mesh.
    pub index: usize,
    /// `mode`: 4 triangles, 5 strip, 6 fan.
    pub mode: u64,
    /// POSITION, float VEC3.
    pub positions: Vec<[f32; 3]>,
    /// The indices, or `0..positions.len()` when the primitive has none.
    pub indices: Vec<u32>,
}

/// Element `i` of the document's top-level array `array` (checked by the caller).
fn element<'a>(v: &'a Value, array: &str, i: usize) -> &'a Value {
    &v[array][i]
}

/// A non-negative integer at `v[key]`, or `default` when absent.
fn uint(v: &Value, key: &str, default: Option<u64>, what: &str) -> Result<u64> {
    match v.get(key) {
        None => default.ok_or_else(|| anyhow!("{what}: `{key}` is missing")),
        Some(x) => x
            .as_u64()
            .ok_or_else(|| anyhow!("{what}: `{key}` is `{x}`, not a non-negative integer")),
    }
}

/// `v[key]` as an index into the top-level array `array` of `doc` (checked), or `None`
/// when absent.
fn reference(doc: &Value, v: &Value, key: &str, array: &str, what: &str) -> Result<Option<usize>> {
    let Some(x) = v.get(key) else {
        return Ok(None);
    };
    Ok(Some(index_into(
        doc,
        x,
        array,
        &format!("{what}: `{key}`"),
    )?))
}

/// `x` as an index into the top-level array `array`.
fn index_into(doc: &Value, x: &Value, array: &str, what: &str) -> Result<usize> {
    let len = doc.get(array).and_then(Value::as_array).map_or(0, Vec::len);
    match x.as_u64() {
        Some(i) if (i as u128) < len as u128 => Ok(i as usize),
        Some(i) => bail!("{what}: {array} {i} does not exist (the file has {len})"),
        None => bail!("{what}: `{x}` is not an index into {array}"),
    }
}

/// The array at `v[key]` (empty when absent).
fn array<'a>(v: &'a Value, key: &str, what: &str) -> Result<&'a [Value]> {
    match v.get(key) {
        None => Ok(&[]),
        Some(Value::Array(a)) => Ok(a),
        Some(x) => bail!("{what}: `{key}` is `{}`, not an array", short(x)),
    }
}

/// A value for a message, cut short.
fn short(x: &Value) -> String {
    let s = x.to_string();
    match s.char_indices().nth(40) {
        Some((k, _)) => format!("{}...", &s[..k]),
        None => s,
    }
}

/// `n` numbers at `v[key]`, rounded to `f32` as glTF stores them, or `None` if absent.
fn numbers(v: &Value, key: &str, n: usize, what: &str) -> Result<Option<Vec<f64>>> {
    let Some(x) = v.get(key) else {
        return Ok(None);
    };
    let a = x
        .as_array()
        .filter(|a| a.len() == n)
        .ok_or_else(|| anyhow!("{what}: `{key}` is not {n} numbers"))?;
    a.iter()
        .map(|c| {
            c.as_f64()
                .filter(|c| c.is_finite())
                .map(|c| f64::from(c as f32))
                .ok_or_else(|| anyhow!("{what}: `{key}` holds `{c}`, not a finite number"))
        })
        .collect::<Result<Vec<_>>>()
        .map(Some)
}

/// `a b` for column-major matrices.
pub fn mat_mul(a: &Matrix, b: &Matrix) -> Matrix {
    let mut c = [[0.0; 4]; 4];
    for col in 0..4 {
        for row in 0..4 {
            c[col][row] = (0..4).map(|k| a[k][row] * b[col][k]).sum();
        }
    }
    c
}

/// The determinant of the upper-left 3x3 block.
pub fn det3(m: &Matrix) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2])
        - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2])
        + m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2])
}

/// A node's local transform: `matrix`, or `translation * rotation * scale`.
fn local_transform(node: &Value, what: &str) -> Result<Matrix> {
    if let Some(m) = numbers(node, "matrix", 16, what)? {
        if ["translation", "rotation", "scale"]
            .iter()
            .any(|k| node.get(*k).is_some())
        {
            bail!("{what}: has both `matrix` and translation, rotation or scale");
        }
        let mut out = IDENTITY;
        for (k, x) in m.iter().enumerate() {
            out[k / 4][k % 4] = *x;
        }
        return Ok(out);
    }
    let t = numbers(node, "translation", 3, what)?.unwrap_or(vec![0.0; 3]);
    let q = numbers(node, "rotation", 4, what)?.unwrap_or(vec![0.0, 0.0, 0.0, 1.0]);
    let s = numbers(node, "scale", 3, what)?.unwrap_or(vec![1.0; 3]);
    let n = (q.iter().map(|c| c * c).sum::<f64>()).sqrt();
    if !(n > 0.5 && n < 2.0) {
        bail!("{what}: `rotation` is not a unit quaternion (norm {n})");
    }
    let [x, y, z, w] = [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
    // Rotation columns, scaled.
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y + z * w),
            2.0 * (x * z - y * w),
        ],
        [
            2.0 * (x * y - z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z + x * w),
        ],
        [
            2.0 * (x * z + y * w),
            2.0 * (y * z - x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    let mut m = IDENTITY;
    for col in 0..3 {
        for row in 0..3 {
            m[col][row] = r[col][row] * s[col];
        }
        m[3][col] = t[col];
    }
    Ok(m)
}

/// Decodes `%XX` escapes of a relative URI.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let hex = |c: u8| (c as char).to_digit(16);
    let mut out = vec![];
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// A little-endian `u32` at `at` (the caller checked the length).
fn le32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// Splits a GLB file into its JSON text and its binary chunk.
fn glb_chunks(bytes: &[u8]) -> Result<(&[u8], Option<&[u8]>)> {
    if bytes.len() < 20 {
        bail!(
            "a GLB file of {} bytes is shorter than its headers",
            bytes.len()
        );
    }
    let version = le32(bytes, 4);
    if version != 2 {
        bail!("GLB version {version}: only glTF 2.0 is supported");
    }
    let length = le32(bytes, 8) as usize;
    if length != bytes.len() {
        bail!(
            "the GLB header gives a length of {length} bytes, the file has {}",
            bytes.len()
        );
    }
    let mut at = 12;
    let mut json = None;
    let mut bin = None;
    let mut k = 0;
    while at < bytes.len() {
        if bytes.len() - at < 8 {
            bail!("GLB chunk {k}: its header runs past the end of the file");
        }
        let len = le32(bytes, at) as usize;
        let kind = le32(bytes, at + 4);
        let start = at + 8;
        if len > bytes.len() - start {
            bail!("GLB chunk {k}: its length {len} runs past the end of the file");
        }
        let data = &bytes[start..start + len];
        match (k, kind) {
            (0, CHUNK_JSON) => json = Some(data),
            (0, _) => bail!("GLB chunk 0 is not the JSON chunk"),
            (1, CHUNK_BIN) => bin = Some(data),
            (_, CHUNK_JSON) => bail!("GLB chunk {k}: a second JSON chunk"),
            (_, CHUNK_BIN) => bail!("GLB chunk {k}: a binary chunk other than the second"),
            // Chunks of other types are to be ignored (glTF 2.0, 4.4.3).
            _ => {}
        }
        at = start + len.next_multiple_of(4).min(bytes.len() - start);
        k += 1;
    }
    Ok((json.unwrap_or(&[]), bin))
}

/// An accessor's elements: the bytes from its first element with the stride, the element
/// size and the count.
struct Elements<'a> {
    data: (&'a [u8], usize),
    elem: u64,
    count: usize,
}

impl Document {
    /// Reads the document at `path` (GLB by its magic, else glTF JSON) with its buffers;
    /// `sources` gets every further file read. Errors name the element at fault (the
    /// caller adds the file's name).
    pub fn read(path: &Path, sources: &mut Vec<PathBuf>) -> Result<Document> {
        let bytes = std::fs::read(path).context("cannot read")?;
        Self::from_bytes(&bytes, Some(path), sources)
    }

    /// Reads a document from its bytes; buffers in files are looked for beside `path`,
    /// and refused when it is `None`.
    pub fn from_bytes(
        bytes: &[u8],
        path: Option<&Path>,
        sources: &mut Vec<PathBuf>,
    ) -> Result<Document> {
        let (text, bin) = if bytes.starts_with(GLB_MAGIC) {
            glb_chunks(bytes).map_err(|e| anyhow!("not a valid glTF 2.0 file: {e}"))?
        } else {
            (bytes, None)
        };
        let json: Value = serde_json::from_slice(text)
            .map_err(|e| anyhow!("not a valid glTF 2.0 file: the JSON does not parse: {e}"))?;
        if !json.is_object() {
            bail!("not a valid glTF 2.0 file: the JSON is not an object");
        }
        let version = json["asset"]["version"].as_str().unwrap_or("");
        let major = version.split('.').next().unwrap_or("");
        if major != "2" || !version.split('.').all(|p| p.parse::<u32>().is_ok()) {
            bail!(
                "asset.version is {}: only glTF 2.0 is supported",
                short(&json["asset"]["version"])
            );
        }
        let required = array(&json, "extensionsRequired", "the document")?;
        if let Some(e) = required.first() {
            bail!("the file requires the extension {e}, which soapfilm does not read");
        }
        let buffers = Self::load_buffers(&json, path, bin, sources)?;
        let doc = Document {
            json,
            buffers,
            read: Cell::new([0, 0]),
        };
        doc.check_views()?;
        Ok(doc)
    }

    fn load_buffers(
        json: &Value,
        path: Option<&Path>,
        bin: Option<&[u8]>,
        sources: &mut Vec<PathBuf>,
    ) -> Result<Vec<Vec<u8>>> {
        use base64::Engine as _;
        let mut out = vec![];
        for (i, b) in array(json, "buffers", "the document")?.iter().enumerate() {
            let what = format!("buffer {i}");
            let length = uint(b, "byteLength", None, &what)?;
            if length == 0 {
                bail!("{what}: `byteLength` is 0");
            }
            let data = match b.get("uri") {
                None if i == 0 => bin
                    .ok_or_else(|| anyhow!("{what}: has no uri and the file no binary chunk"))?
                    .to_vec(),
                None => bail!("{what}: has no uri (only buffer 0 can be the GLB chunk)"),
                Some(Value::String(uri)) if uri.starts_with("data:") => {
                    let (_, payload) = uri
                        .split_once(";base64,")
                        .ok_or_else(|| anyhow!("{what}: only base64 data URIs are supported"))?;
                    base64::engine::general_purpose::STANDARD
                        .decode(payload)
                        .map_err(|e| anyhow!("{what}: bad base64 data: {e}"))?
                }
                Some(Value::String(uri)) => {
                    let rel = percent_decode(uri);
                    if rel.contains("://") {
                        bail!("{what}: `{uri}` is not a local file");
                    }
                    let Some(path) = path else {
                        bail!("{what}: `{uri}` is a file, and this document has no folder");
                    };
                    let file = path.parent().unwrap_or(Path::new("")).join(&rel);
                    let data = std::fs::read(&file)
                        .map_err(|e| anyhow!("{what}: cannot read {}: {e}", file.display()))?;
                    sources.push(file);
                    data
                }
                Some(x) => bail!("{what}: `uri` is `{}`, not a string", short(x)),
            };
            if (data.len() as u64) < length {
                bail!(
                    "{what}: holds {} bytes, the glTF declares {length} (truncated?)",
                    data.len()
                );
            }
            let mut data = data;
            data.truncate(length as usize);
            out.push(data);
        }
        Ok(out)
    }

    /// Checks every buffer view: its buffer exists, it lies inside it, its stride is
    /// one glTF allows.
    fn check_views(&self) -> Result<()> {
        for (i, v) in array(&self.json, "bufferViews", "the document")?
            .iter()
            .enumerate()
        {
            let what = format!("bufferView {i}");
            let b = reference(&self.json, v, "buffer", "buffers", &what)?
                .ok_or_else(|| anyhow!("{what}: `buffer` is missing"))?;
            let offset = uint(v, "byteOffset", Some(0), &what)?;
            let length = uint(v, "byteLength", None, &what)?;
            let blen = self.buffers[b].len() as u64;
            if length == 0 || offset.checked_add(length).is_none_or(|end| end > blen) {
                bail!("{what}: bytes {offset}..+{length} are not inside buffer {b} ({blen} bytes)");
            }
            if let Some(s) = v.get("byteStride") {
                match s.as_u64() {
                    Some(s) if (4..=252).contains(&s) && s % 4 == 0 => {}
                    _ => bail!("{what}: `byteStride` {s} is not a multiple of 4 in 4..=252"),
                }
            }
        }
        Ok(())
    }

    /// The document's meshes.
    pub fn mesh_count(&self) -> usize {
        self.json["meshes"].as_array().map_or(0, Vec::len)
    }

    /// The meshes to read with their world matrices: the default scene's (else the first
    /// scene's, else every root node's) node tree, then meshes no node uses,
    /// untransformed. A node reached twice (a cycle, or two parents) is an error.
    pub fn mesh_instances(&self) -> Result<Vec<(usize, Matrix, String)>> {
        let j = &self.json;
        let nodes = array(j, "nodes", "the document")?;
        let mut out = vec![];
        let mut seen = vec![false; nodes.len()];
        let mut stack: Vec<(usize, Matrix)> = vec![];
        let scenes = array(j, "scenes", "the document")?;
        let scene = match j.get("scene") {
            Some(x) => Some(index_into(j, x, "scenes", "`scene`")?),
            None => (!scenes.is_empty()).then_some(0),
        };
        let roots: Vec<usize> = match scene {
            Some(s) => array(&scenes[s], "nodes", &format!("scene {s}"))?
                .iter()
                .map(|x| index_into(j, x, "nodes", &format!("scene {s}: `nodes`")))
                .collect::<Result<_>>()?,
            None => {
                let mut child = vec![false; nodes.len()];
                for (i, n) in nodes.iter().enumerate() {
                    for c in array(n, "children", &format!("node {i}"))? {
                        child[index_into(j, c, "nodes", &format!("node {i}: `children`"))?] = true;
                    }
                }
                (0..nodes.len()).filter(|&i| !child[i]).collect()
            }
        };
        for r in roots.into_iter().rev() {
            stack.push((r, IDENTITY));
        }
        while let Some((i, parent)) = stack.pop() {
            let what = format!("node {i}");
            if std::mem::replace(&mut seen[i], true) {
                bail!("{what}: reached twice in the node tree (a cycle, or two parents)");
            }
            let n = &nodes[i];
            let m = mat_mul(&parent, &local_transform(n, &what)?);
            if let Some(mesh) = reference(j, n, "mesh", "meshes", &what)? {
                out.push((mesh, m, what.clone()));
            }
            let children = array(n, "children", &what)?;
            for c in children.iter().rev() {
                stack.push((
                    index_into(j, c, "nodes", &format!("{what}: `children`"))?,
                    m,
                ));
            }
        }
        let mut used = vec![false; self.mesh_count()];
        for (m, _, _) in &out {
            used[*m] = true;
        }
        for (m, u) in used.iter().enumerate() {
            if !u {
                out.push((m, IDENTITY, "no node".to_string()));
            }
        }
        Ok(out)
    }

    /// The `extras.soapfilm` object of mesh `m`, if any (present, it must be an object).
    pub fn soapfilm_extras(&self, m: usize, what: &str) -> Result<Option<Value>> {
        match self.json["meshes"][m]
            .get("extras")
            .and_then(|e| e.get("soapfilm"))
        {
            None => Ok(None),
            Some(v @ Value::Object(_)) => Ok(Some(v.clone())),
            Some(v) => bail!("{what}: extras.soapfilm is `{}`, not an object", short(v)),
        }
    }

    /// The positions reading mesh `m`'s triangle primitives would take (their POSITION
    /// accessors' counts; malformed ones count 0, their read reports them): lets a caller
    /// refuse a document past [`MAX_VERTICES`] before reading anything.
    pub fn positions_in(&self, m: usize) -> u64 {
        let mesh = element(&self.json, "meshes", m);
        let Some(prims) = mesh.get("primitives").and_then(Value::as_array) else {
            return 0;
        };
        prims
            .iter()
            .filter(|p| matches!(p.get("mode").map_or(Some(4), Value::as_u64), Some(4..=6)))
            .filter_map(|p| p["attributes"]["POSITION"].as_u64())
            .filter_map(|a| {
                self.json["accessors"]
                    .get(a as usize)
                    .and_then(|acc| acc.get("count"))
                    .and_then(Value::as_u64)
            })
            .fold(0u64, u64::saturating_add)
    }

    /// The triangle primitives of mesh `m` (points and lines are skipped). Over all
    /// calls, at most [`MAX_VERTICES`] positions and [`MAX_INDICES`] indices are read:
    /// past them is an error.
    pub fn triangle_primitives(&self, m: usize, what: &str) -> Result<Vec<Primitive>> {
        let mesh = element(&self.json, "meshes", m);
        let mut out = vec![];
        for (k, p) in array(mesh, "primitives", what)?.iter().enumerate() {
            let what = format!("{what} primitive {k}");
            let mode = uint(p, "mode", Some(4), &what)?;
            match mode {
                0..=3 => continue,
                4..=6 => {}
                m => bail!("{what}: mode {m} is not a glTF primitive mode"),
            }
            let pa = reference(&self.json, &p["attributes"], "POSITION", "accessors", &what)?
                .ok_or_else(|| anyhow!("{what}: no POSITION attribute"))?;
            let positions = self.read_positions(pa, &what)?;
            let indices = match reference(&self.json, p, "indices", "accessors", &what)? {
                Some(ia) => self.read_indices(ia, &what)?,
                None => (0..positions.len() as u32).collect(),
            };
            out.push(Primitive {
                index: k,
                mode,
                positions,
                indices,
            });
        }
        Ok(out)
    }

    /// Accessor `a`'s elements, after checking type, alignment, stride and bounds.
    fn elements(
        &self,
        a: usize,
        component: &[u64],
        kind: &str,
        what: &str,
    ) -> Result<Elements<'_>> {
        let acc = element(&self.json, "accessors", a);
        let what = format!("{what}: accessor {a}");
        if acc.get("sparse").is_some() {
            bail!("{what}: sparse accessors are not supported");
        }
        let ctype = uint(acc, "componentType", None, &what)?;
        let ty = acc["type"].as_str().unwrap_or("");
        if !component.contains(&ctype) || ty != kind {
            bail!(
                "{what}: is {} of component type {ctype}; expected {kind} of {}",
                short(&acc["type"]),
                component
                    .iter()
                    .map(|c| c.to_string())
                    .collect::<Vec<_>>()
                    .join(" or ")
            );
        }
        let csize: u64 = match ctype {
            UNSIGNED_BYTE => 1,
            UNSIGNED_SHORT => 2,
            _ => 4,
        };
        let elem = csize * if kind == "VEC3" { 3 } else { 1 };
        let count = uint(acc, "count", None, &what)?;
        if count == 0 {
            bail!("{what}: has no elements");
        }
        // The document's budget: positions (VEC3) or indices.
        let (slot, max, name) = if kind == "VEC3" {
            (0, MAX_VERTICES, "vertices")
        } else {
            (1, MAX_INDICES, "indices")
        };
        let mut read = self.read.get();
        if count > max - read[slot] {
            bail!(
                "{what}: {count} more elements would take the document past {max} {name} in all \
                 (each primitive of each mesh instance counts)"
            );
        }
        read[slot] += count;
        self.read.set(read);
        let Some(vi) = reference(&self.json, acc, "bufferView", "bufferViews", &what)? else {
            // No view: all zeros (glTF 2.0, 3.6.2.3), with no sparse values (refused
            // above): positions all at the origin, or indices all naming vertex 0, make
            // every triangle degenerate. Refused before anything is read, so a small file
            // cannot make the reader build millions of zeros.
            bail!(
                "{what}: has no bufferView, so its {count} elements are all zero and every triangle on them is degenerate"
            );
        };
        let v = element(&self.json, "bufferViews", vi);
        let offset = uint(acc, "byteOffset", Some(0), &what)?;
        let stride = uint(v, "byteStride", Some(elem), &what)?;
        if stride < elem {
            bail!("{what}: bufferView {vi}'s byteStride {stride} is below the element size {elem}");
        }
        if offset % csize != 0 {
            bail!("{what}: byteOffset {offset} is not a multiple of the component size {csize}");
        }
        let vlen = uint(v, "byteLength", None, &what)?;
        let end = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(offset))
            .and_then(|x| x.checked_add(elem));
        if end.is_none_or(|e| e > vlen) {
            bail!("{what}: {count} elements read past the end of bufferView {vi} ({vlen} bytes)");
        }
        let b = v["buffer"].as_u64().unwrap_or(0) as usize;
        let voff = uint(v, "byteOffset", Some(0), &what)? as usize;
        let data = &self.buffers[b][voff..voff + vlen as usize];
        Ok(Elements {
            data: (&data[offset as usize..], stride as usize),
            elem,
            count: count as usize,
        })
    }

    fn read_positions(&self, a: usize, what: &str) -> Result<Vec<[f32; 3]>> {
        let Elements { data, count, .. } = self
            .elements(a, &[FLOAT], "VEC3", &format!("{what}: POSITION"))
            .map_err(|e| anyhow!("{e:#} (POSITION must be float VEC3)"))?;
        let (bytes, stride) = data;
        Ok((0..count)
            .map(|k| {
                let at = k * stride;
                [0, 1, 2].map(|c| f32::from_bits(le32(bytes, at + 4 * c)))
            })
            .collect())
    }

    fn read_indices(&self, a: usize, what: &str) -> Result<Vec<u32>> {
        let Elements { data, elem, count } = self.elements(
            a,
            &[UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT],
            "SCALAR",
            &format!("{what}: indices"),
        )?;
        let (bytes, stride) = data;
        Ok((0..count)
            .map(|k| {
                let at = k * stride;
                match elem {
                    1 => u32::from(bytes[at]),
                    2 => u32::from(u16::from_le_bytes([bytes[at], bytes[at + 1]])),
                    _ => le32(bytes, at),
                }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A 6-triangle fan (centre and a hexagon) as a glTF document with its buffer in a
    /// data URI: positions at bytes 0..84, u16 indices at 84..120.
    fn fan() -> (Value, Vec<u8>) {
        let mut bin = vec![];
        let mut p = vec![[0.0f32, 0.0, 0.0]];
        for k in 0..6 {
            let a = std::f32::consts::PI / 3.0 * k as f32;
            p.push([a.cos(), a.sin(), 0.1]);
        }
        for q in &p {
            for c in q {
                bin.extend(c.to_le_bytes());
            }
        }
        for k in 0..6u16 {
            for v in [0, 1 + k, 1 + (k + 1) % 6] {
                bin.extend(v.to_le_bytes());
            }
        }
        let doc = json!({
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": 7, "type": "VEC3"},
                {"bufferView": 1, "componentType": 5123, "count": 18, "type": "SCALAR"}
            ],
            "bufferViews": [
                {"buffer": 0, "byteOffset": 0, "byteLength": 84},
                {"buffer": 0, "byteOffset": 84, "byteLength": 36}
            ],
            "buffers": [{"byteLength": 120}]
        });
        (doc, bin)
    }

    fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
        crate::gltf_out::glb(doc, bin).unwrap()
    }

    /// Reads `bytes` as a file: the document's first mesh's primitives, or the error.
    fn read(bytes: &[u8]) -> Result<Vec<Primitive>> {
        let path = std::env::temp_dir().join(format!(
            "soapfilm-gltf-in-{}-{:?}.glb",
            std::process::id(),
            std::thread::current().id()
        ));
        std::fs::write(&path, bytes).unwrap();
        let doc = Document::read(&path, &mut vec![]);
        let _ = std::fs::remove_file(&path);
        let doc = doc?;
        let instances = doc.mesh_instances()?;
        doc.soapfilm_extras(instances[0].0, "mesh")?;
        doc.triangle_primitives(instances[0].0, "mesh")
    }

    /// The error message of reading the fan after `change`.
    fn error_after(change: impl FnOnce(&mut Value, &mut Vec<u8>)) -> String {
        let (mut doc, mut bin) = fan();
        change(&mut doc, &mut bin);
        match read(&glb(&doc, &bin)) {
            Ok(_) => "no error".to_string(),
            Err(e) => format!("{e:#}"),
        }
    }

    #[test]
    fn the_fan_reads_back() {
        let (doc, bin) = fan();
        let p = read(&glb(&doc, &bin)).unwrap();
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].positions.len(), 7);
        assert_eq!(p[0].positions[1], [1.0, 0.0, 0.1]);
        assert_eq!(&p[0].indices[..6], &[0, 1, 2, 0, 2, 3]);
    }

    #[test]
    fn every_malformed_reference_type_stride_and_length_is_one_error() {
        // Each case: the change, and what the message must say. Before soapfilm read
        // glTF itself, the first five panicked inside the gltf crates and the next four
        // were accepted as if the file were valid.
        type Change = fn(&mut Value, &mut Vec<u8>);
        let cases: [(Change, &str); 16] = [
            (|d, _| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(7),
             "accessors 7 does not exist (the file has 2)"),
            (|d, _| d["accessors"] = json!([]), "accessors 0 does not exist (the file has 0)"),
            (|d, _| d["accessors"][1]["componentType"] = json!(5126),
             "indices: accessor 1: is \"SCALAR\" of component type 5126; expected SCALAR of 5121 or 5123 or 5125"),
            (|d, _| d["meshes"][0]["primitives"][0]["indices"] = json!(0),
             "indices: accessor 0: is \"VEC3\""),
            (|d, _| d["bufferViews"][0]["byteStride"] = json!(4),
             "byteStride 4 is below the element size 12"),
            (|d, _| d["accessors"][0]["bufferView"] = json!(4294967296u64),
             "bufferViews 4294967296 does not exist"),
            (|d, _| d["meshes"][0]["extras"] = json!({"soapfilm": [1, 2]}),
             "extras.soapfilm is `[1,2]`, not an object"),
            (|d, _| d["asset"]["version"] = json!("1.0"),
             "asset.version is \"1.0\": only glTF 2.0 is supported"),
            (|d, _| d["bufferViews"][1]["byteLength"] = json!(30),
             "18 elements read past the end of bufferView 1 (30 bytes)"),
            (|d, _| d["bufferViews"][1]["byteOffset"] = json!(100),
             "bufferView 1: bytes 100..+36 are not inside buffer 0 (120 bytes)"),
            (|d, _| d["bufferViews"][0]["byteStride"] = json!(13),
             "`byteStride` 13 is not a multiple of 4 in 4..=252"),
            (|d, _| d["accessors"][0]["byteOffset"] = json!(2),
             "byteOffset 2 is not a multiple of the component size 4"),
            (|d, _| d["accessors"][0]["sparse"] = json!({}), "sparse accessors are not supported"),
            (|d, _| d["nodes"] = json!([{"mesh": 0, "children": [0]}]),
             "node 0: reached twice in the node tree"),
            (|d, _| d["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]),
             "requires the extension \"KHR_draco_mesh_compression\""),
            (|d, _| d["accessors"][0]["count"] = json!(1.5),
             "`count` is `1.5`, not a non-negative integer"),
        ];
        for (k, (change, want)) in cases.into_iter().enumerate() {
            let got = error_after(change);
            assert!(got.contains(want), "case {k}: `{got}` lacks `{want}`");
        }
    }

    #[test]
    fn the_glb_container_is_checked() {
        let (doc, bin) = fan();
        let good = glb(&doc, &bin);
        // The header's length field smaller than the file (was accepted).
        let mut b = good.clone();
        b[8..12].copy_from_slice(&20u32.to_le_bytes());
        let e = format!("{:#}", read(&b).err().unwrap());
        assert!(
            e.contains("the GLB header gives a length of 20 bytes, the file has"),
            "{e}"
        );
        // A chunk length past the end.
        let mut b = good.clone();
        b[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = format!("{:#}", read(&b).err().unwrap());
        assert!(
            e.contains("GLB chunk 0: its length 4294967295 runs past the end"),
            "{e}"
        );
        // Every truncation is an error, never a panic.
        for n in 0..good.len() {
            assert!(read(&good[..n]).is_err(), "truncated to {n} bytes");
        }
        // Version 1 containers.
        let mut b = good;
        b[4..8].copy_from_slice(&1u32.to_le_bytes());
        assert!(format!("{:#}", read(&b).err().unwrap()).contains("GLB version 1"));
    }

    #[test]
    fn one_large_accessor_named_many_times_is_refused_at_the_document_limit() {
        // 822 bytes: 60 nodes instancing a mesh of 1048575 zero positions (no buffer
        // view). Before the limit the reader took 27 s and 4.6 GB to refuse it; counted
        // per read, 0.3 s and 160 MB (over 10 s in the fuzz build); counted before any
        // read, nothing.
        let zeros = json!({"componentType": 5126, "count": 1048575, "type": "VEC3"});
        let doc = json!({
            "asset": {"version": "2.0"},
            "nodes": vec![json!({"mesh": 0}); 60],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "accessors": [zeros],
        });
        let bytes = serde_json::to_vec(&doc).unwrap();
        assert!(bytes.len() < 900);
        let g = Document::from_bytes(&bytes, None, &mut vec![]).unwrap();
        let e = match crate::input::gltf_document(&g, "z.gltf") {
            Ok(_) => panic!("zero positions make no mesh"),
            Err(e) => format!("{e:#}"),
        };
        assert!(
            e.contains("mesh 0 (node 4): its instance takes the document past 4194304 vertices"),
            "{e}"
        );
        // Indices without a view: three real positions, and 13 primitives of 1048575 zero
        // indices each.
        let (mut doc, bin) = fan();
        doc["accessors"][1] = json!({"componentType": 5125, "count": 1048575, "type": "SCALAR"});
        doc["meshes"][0]["primitives"] = json!(vec![
            json!({"attributes": {"POSITION": 0}, "indices": 1});
            13
        ]);
        let e = format!("{:#}", read(&glb(&doc, &bin)).err().unwrap());
        assert!(
            e.contains("primitive 0: indices: accessor 1: has no bufferView, so its 1048575 elements are all zero"),
            "{e}"
        );
        // Under the document's limit, zero positions are refused before any is read.
        let four = json!({
            "asset": {"version": "2.0"},
            "nodes": vec![json!({"mesh": 0}); 4],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "accessors": [{"componentType": 5126, "count": 1048575, "type": "VEC3"}],
        });
        let g =
            Document::from_bytes(&serde_json::to_vec(&four).unwrap(), None, &mut vec![]).unwrap();
        let e = format!(
            "{:#}",
            crate::input::gltf_document(&g, "z.gltf").err().unwrap()
        );
        assert!(
            e.contains(
                "POSITION: accessor 0: has no bufferView, so its 1048575 elements are all zero"
            ),
            "{e}"
        );
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b.bin"), "a b.bin");
        assert_eq!(percent_decode("100%"), "100%");
    }

    #[test]
    fn node_transforms_compose() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let node = json!({"translation": [1.0, 2.0, 3.0], "rotation": [0.0, 0.0, h, h], "scale": [2.0, 2.0, 2.0]});
        let m = local_transform(&node, "node").unwrap();
        // x goes to 2 y, then is translated.
        let p = [0, 1, 2].map(|r| m[0][r] + m[3][r]);
        assert!(
            (p[0] - 1.0).abs() < 1e-6 && (p[1] - 4.0).abs() < 1e-6 && (p[2] - 3.0).abs() < 1e-6,
            "{p:?}"
        );
        assert!(det3(&m) > 0.0);
    }
}
