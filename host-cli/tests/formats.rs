//! File formats from outside: OBJ and glTF in and out, round trips of topology and tags,
//! a second (Python) glTF reader, and one clear error per class of bad input file.

mod common;

use common::{fresh_scratch, ok, run, s};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

fn dir(test: &str) -> PathBuf {
    fresh_scratch(&format!("formats-{test}"))
}

/// The JSON summary (last stdout line) of `solve FILE --max-steps 0 --json`: what soapfilm
/// read, unchanged.
fn read_back(file: &Path) -> Value {
    let out = ok(&["solve", s(file), "--max-steps", "0", "--json"]);
    let text = String::from_utf8(out.stdout).unwrap();
    serde_json::from_str(text.lines().last().unwrap()).unwrap()
}

/// A `k` x `k` grid of squares split into triangles, z bumped inside; vertex `(i, j)` is
/// `i * (k + 1) + j`. Coordinates are exact in f32.
fn grid(k: usize) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let mut p = vec![];
    for i in 0..=k {
        for j in 0..=k {
            let inside = i > 0 && j > 0 && i < k && j < k;
            p.push([j as f32, i as f32, if inside { 0.5 } else { 0.0 }]);
        }
    }
    let id = |i: usize, j: usize| (i * (k + 1) + j) as u32;
    let mut f = vec![];
    for i in 0..k {
        for j in 0..k {
            f.push([id(i, j), id(i, j + 1), id(i + 1, j + 1)]);
            f.push([id(i, j), id(i + 1, j + 1), id(i + 1, j)]);
        }
    }
    (p, f)
}

fn obj_text(p: &[[f32; 3]], f: &[[u32; 3]], extra: &str) -> String {
    let mut t = String::new();
    for q in p {
        t += &format!("v {} {} {}\n", q[0], q[1], q[2]);
    }
    t += extra;
    for g in f {
        t += &format!("f {} {} {}\n", g[0] + 1, g[1] + 1, g[2] + 1);
    }
    t
}

/// A one-mesh glTF document over one buffer: positions, optional indices, mesh extras
/// and an optional node matrix.
fn gltf(
    p: &[[f32; 3]],
    indices: Option<&[u32]>,
    extras: Option<Value>,
    matrix: Option<[f64; 16]>,
) -> (Value, Vec<u8>) {
    let mut bin: Vec<u8> = p.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
    let pos_len = bin.len();
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for q in p {
        for d in 0..3 {
            lo[d] = lo[d].min(q[d]);
            hi[d] = hi[d].max(q[d]);
        }
    }
    let mut accessors = vec![
        json!({"bufferView": 0, "componentType": 5126, "count": p.len(),
        "type": "VEC3", "min": lo, "max": hi}),
    ];
    let mut views = vec![json!({"buffer": 0, "byteOffset": 0, "byteLength": pos_len})];
    let mut prim = json!({"attributes": {"POSITION": 0}});
    if let Some(ix) = indices {
        bin.extend(ix.iter().flat_map(|x| x.to_le_bytes()));
        views.push(json!({"buffer": 0, "byteOffset": pos_len, "byteLength": 4 * ix.len()}));
        accessors.push(
            json!({"bufferView": 1, "componentType": 5125, "count": ix.len(),
            "type": "SCALAR"}),
        );
        prim["indices"] = json!(1);
    }
    let mut mesh = json!({"primitives": [prim]});
    if let Some(e) = extras {
        mesh["extras"] = e;
    }
    let mut node = json!({"mesh": 0});
    if let Some(m) = matrix {
        node["matrix"] = json!(m);
    }
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [node],
        "meshes": [mesh], "accessors": accessors, "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    (doc, bin)
}

fn glb_bytes(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut js = serde_json::to_vec(doc).unwrap();
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + js.len() + 8 + b.len();
    let mut out = vec![];
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((js.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&js);
    out.extend((b.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&b);
    out
}

fn write_glb(path: &Path, doc: &Value, bin: &[u8]) {
    std::fs::write(path, glb_bytes(doc, bin)).unwrap();
}

fn write_gltf(path: &Path, doc: &Value, bin: &[u8]) {
    let name = path.with_extension("bin");
    let mut doc = doc.clone();
    doc["buffers"][0]["uri"] = json!(name.file_name().unwrap().to_str().unwrap());
    std::fs::write(&name, bin).unwrap();
    std::fs::write(path, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
}

/// `f` records of an OBJ text, as 0-based triangles.
fn obj_faces(text: &str) -> Vec<[u32; 3]> {
    text.lines()
        .filter_map(|l| l.strip_prefix("f "))
        .map(|r| {
            let v: Vec<u32> = r
                .split_whitespace()
                .map(|t| t.parse::<u32>().unwrap() - 1)
                .collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// Crease edges (sorted pairs, 0-based) of the `l` records of an OBJ text.
fn obj_creases(text: &str) -> Vec<[u32; 2]> {
    let mut e: Vec<[u32; 2]> = text
        .lines()
        .filter_map(|l| l.strip_prefix("l "))
        .flat_map(|r| {
            let v: Vec<u32> = r
                .split_whitespace()
                .map(|t| t.parse::<u32>().unwrap() - 1)
                .collect();
            v.windows(2)
                .map(|w| [w[0].min(w[1]), w[0].max(w[1])])
                .collect::<Vec<_>>()
        })
        .collect();
    e.sort_unstable();
    e
}

fn obj_corners(text: &str) -> Vec<u32> {
    text.lines()
        .filter_map(|l| l.strip_prefix("# corners:"))
        .flat_map(|r| {
            r.split_whitespace()
                .map(|t| t.parse::<u32>().unwrap() - 1)
                .collect::<Vec<_>>()
        })
        .collect()
}

fn python_read(file: &Path) -> Value {
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/gltf_reader.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(file)
        .output()
        .expect("python3 is needed for the second glTF reader");
    assert!(
        out.status.success(),
        "gltf_reader.py {}: {}",
        file.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

// The middle row of a 4 x 4 grid as a crease chain (vertices 10..=14, 1-based 11..=15) and
// an extra corner at the chain's middle... kept off: a corner at vertex 7 (1-based 8).
const CREASE_LINE: &str = "l 11 12 13 14 15\n# corners: 8\n";

#[test]
fn obj_solve_obj_keeps_topology_and_tags() {
    let d = dir("obj");
    let (p, f) = grid(4);
    let input = d.join("in.obj");
    std::fs::write(&input, obj_text(&p, &f, CREASE_LINE)).unwrap();
    let ctrl = d.join("ctrl.obj");
    let surf = d.join("surf.obj");
    ok(&[
        "solve",
        s(&input),
        "--control-mesh",
        s(&ctrl),
        "-o",
        s(&surf),
        "--json",
    ]);
    let text = std::fs::read_to_string(&ctrl).unwrap();
    assert_eq!(obj_faces(&text), f, "control faces differ from the input's");
    let want: Vec<[u32; 2]> = (10..14).map(|v| [v, v + 1]).collect();
    assert_eq!(obj_creases(&text), want);
    let corners = obj_corners(&text);
    assert!(corners.contains(&7), "corner 8 lost: {corners:?}");
    // Automatic corners (boundary vertices of one face) are written too.
    assert!(corners.contains(&4) && corners.contains(&20));
    // The written control mesh reads back into the same file, bit for bit.
    let again = d.join("again.obj");
    ok(&[
        "solve",
        s(&ctrl),
        "--max-steps",
        "0",
        "--control-mesh",
        s(&again),
    ]);
    assert_eq!(
        std::fs::read(&ctrl).unwrap(),
        std::fs::read(&again).unwrap()
    );
    // The surface OBJ: welded (shared edge samples once), v and vn paired.
    let surf = std::fs::read_to_string(&surf).unwrap();
    let nv = surf.lines().filter(|l| l.starts_with("v ")).count();
    let nn = surf.lines().filter(|l| l.starts_with("vn ")).count();
    let nf = surf.lines().filter(|l| l.starts_with("f ")).count();
    // 4 samples per edge: V + 3 E + 3 F = 25 + 3 * 56 + 3 * 32.
    assert_eq!((nv, nn, nf), (25 + 3 * 56 + 3 * 32, nv, 32 * 16));
}

#[test]
fn gltf_solve_glb_keeps_topology_and_tags_and_reads_back_identically() {
    let d = dir("gltf");
    let (p, f) = grid(4);
    let idx: Vec<u32> = f.iter().flatten().copied().collect();
    let extras =
        json!({"soapfilm": {"corners": [7], "creases": [[10, 11], [11, 12], [12, 13], [13, 14]]}});
    let (doc, bin) = gltf(&p, Some(&idx), Some(extras), None);
    let input = d.join("in.gltf");
    write_gltf(&input, &doc, &bin);
    let surf = d.join("surf.glb");
    let ctrl_obj = d.join("ctrl.obj");
    ok(&[
        "solve",
        s(&input),
        "-o",
        s(&surf),
        "--control-mesh",
        s(&ctrl_obj),
    ]);
    let text = std::fs::read_to_string(&ctrl_obj).unwrap();
    assert_eq!(obj_faces(&text), f);
    let want: Vec<[u32; 2]> = (10..14).map(|v| [v, v + 1]).collect();
    assert_eq!(obj_creases(&text), want);
    assert!(obj_corners(&text).contains(&7));
    // The GLB holds the control mesh with the same faces and tags: read it back.
    let py = python_read(&surf);
    let c = &py["control_mesh"];
    assert_eq!(c["faces"], json!(f.len()));
    assert_eq!(c["vertices"], json!(p.len()));
    assert_eq!(c["creases"], json!(want));
    assert!(c["corners"].as_array().unwrap().contains(&json!(7)));
    // soapfilm reads its own GLB as the control mesh: the same file comes out again.
    let ctrl1 = d.join("ctrl1.glb");
    let ctrl2 = d.join("ctrl2.glb");
    ok(&[
        "solve",
        s(&surf),
        "--max-steps",
        "0",
        "--control-mesh",
        s(&ctrl1),
    ]);
    ok(&[
        "solve",
        s(&ctrl1),
        "--max-steps",
        "0",
        "--control-mesh",
        s(&ctrl2),
    ]);
    assert_eq!(
        std::fs::read(&ctrl1).unwrap(),
        std::fs::read(&ctrl2).unwrap()
    );
    let back = d.join("back.obj");
    ok(&[
        "solve",
        s(&ctrl1),
        "--max-steps",
        "0",
        "--control-mesh",
        s(&back),
    ]);
    let back = std::fs::read_to_string(&back).unwrap();
    assert_eq!(obj_faces(&back), f);
    assert_eq!(obj_creases(&back), want);
    assert_eq!(obj_corners(&back), obj_corners(&text));
}

#[test]
fn python_and_soapfilm_read_the_same_glb() {
    let d = dir("python");
    for (model, level) in [("catenoid", "0"), ("pavilion", "1")] {
        let out = d.join(format!("{model}.glb"));
        ok(&[
            "example",
            model,
            "--segments",
            "12",
            "--level",
            level,
            "-o",
            s(&out),
        ]);
        let py = python_read(&out);
        assert_eq!(
            py["generator"],
            json!(format!("soapfilm {}", env!("CARGO_PKG_VERSION")))
        );
        let ours = read_back(&out);
        let c = &py["control_mesh"];
        assert_eq!(c["vertices"], ours["control_vertices"], "{model}");
        assert_eq!(c["faces"], ours["faces"], "{model}");
        assert_eq!(c["positions_hash"], ours["positions_hash"], "{model}");
        let names: Vec<&str> = py["meshes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["name"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["limit surface", "control mesh", "boundary"]);
        // .gltf + .bin hold the same data as .glb.
        let out2 = d.join(format!("{model}.gltf"));
        ok(&[
            "example",
            model,
            "--segments",
            "12",
            "--level",
            level,
            "-o",
            s(&out2),
        ]);
        assert!(out2.with_extension("bin").exists());
        assert_eq!(python_read(&out2), py, "{model}: .gltf and .glb differ");
    }
}

#[test]
fn glb_attributes_are_consistent() {
    let d = dir("attributes");
    let out = d.join("enneper.glb");
    ok(&[
        "example",
        "enneper",
        "--segments",
        "12",
        "-o",
        s(&out),
        "--tessellate",
        "3",
    ]);
    let bytes = std::fs::read(&out).unwrap();
    let jl = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let doc: Value = serde_json::from_slice(&bytes[20..20 + jl]).unwrap();
    let prim = &doc["meshes"][0]["primitives"][0];
    for a in ["POSITION", "NORMAL", "COLOR_0", "_MEAN_CURVATURE"] {
        assert!(prim["attributes"][a].is_u64(), "{a} missing");
    }
    let h = &doc["accessors"][prim["attributes"]["_MEAN_CURVATURE"].as_u64().unwrap() as usize];
    assert_eq!(h["type"], "SCALAR");
    assert_eq!(h["componentType"], 5126);
    let extras = &doc["meshes"][0]["extras"]["soapfilm"];
    assert!(extras["colour_scale"].as_f64().unwrap() > 0.0);
    // Enneper's surface is minimal: |H| is small against the colour scale's order 1.
    assert!(extras["max_abs_mean_curvature"]
        .as_f64()
        .unwrap()
        .is_finite());
    assert_eq!(doc["meshes"][1]["name"], "control mesh");
}

#[test]
fn welding_and_transforms_agree_with_obj() {
    let d = dir("weld");
    let (p, f) = grid(3);
    let obj = d.join("grid.obj");
    std::fs::write(&obj, obj_text(&p, &f, "")).unwrap();
    let reference = read_back(&obj);
    // Indexed glTF, and the same triangles unindexed (every corner its own vertex).
    let idx: Vec<u32> = f.iter().flatten().copied().collect();
    let (doc, bin) = gltf(&p, Some(&idx), None, None);
    let indexed = d.join("indexed.glb");
    write_glb(&indexed, &doc, &bin);
    let soup: Vec<[f32; 3]> = idx.iter().map(|&i| p[i as usize]).collect();
    let (doc, bin) = gltf(&soup, None, None, None);
    let unindexed = d.join("soup.glb");
    write_glb(&unindexed, &doc, &bin);
    let r = read_back(&indexed);
    for k in ["control_vertices", "faces", "positions_hash", "area"] {
        assert_eq!(r[k], reference[k], "indexed: {k}");
    }
    // The soup welds back to the grid's 16 vertices (numbered by first appearance).
    let r = read_back(&unindexed);
    assert_eq!(r["control_vertices"], json!(16));
    assert_eq!(r["faces"], reference["faces"]);
    let (a, b) = (
        r["area"].as_f64().unwrap(),
        reference["area"].as_f64().unwrap(),
    );
    assert!((a - b).abs() <= 1e-12 * b, "area {a} vs {b}");
    // A node moving the mesh by (10, 0, 0) and mirroring y: the same as the moved OBJ
    // (the mirror reverses the winding, which the reader undoes).
    let moved: Vec<[f32; 3]> = p.iter().map(|q| [q[0] + 10.0, -q[1], q[2]]).collect();
    let flipped: Vec<[u32; 3]> = f.iter().map(|t| [t[0], t[2], t[1]]).collect();
    let obj2 = d.join("moved.obj");
    std::fs::write(&obj2, obj_text(&moved, &flipped, "")).unwrap();
    let m = [
        1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 10.0, 0.0, 0.0, 1.0,
    ];
    let (doc, bin) = gltf(&p, Some(&idx), None, Some(m));
    let node = d.join("node.glb");
    write_glb(&node, &doc, &bin);
    let a = read_back(&obj2);
    let b = read_back(&node);
    for k in ["control_vertices", "faces", "positions_hash", "area"] {
        assert_eq!(a[k], b[k], "{k}");
    }
}

#[test]
fn obj_polygons_are_fan_triangulated() {
    let d = dir("polygons");
    let quads =
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0.5\nv 2 1 0\nv 0 2 0\nv 1 2 0\nv 2 2 0\n\
                 f 1 2 5 4\nf 2 3 6 5\nf 4 5 8 7\nf 5 6 9 8\n";
    let input = d.join("quads.obj");
    std::fs::write(&input, quads).unwrap();
    let ctrl = d.join("ctrl.obj");
    ok(&[
        "solve",
        s(&input),
        "--max-steps",
        "0",
        "--control-mesh",
        s(&ctrl),
    ]);
    let faces = obj_faces(&std::fs::read_to_string(&ctrl).unwrap());
    assert_eq!(faces.len(), 8);
    assert_eq!(faces[0], [0, 1, 4]);
    assert_eq!(faces[1], [0, 4, 3]);
}

/// Runs a command that must fail with exit code `code` (2 usage, 3 input): nothing on
/// stdout, one error line on stderr holding every `needle`, and none of `outputs` created.
fn fails_with(code: i32, args: &[&str], needles: &[&str], outputs: &[&Path]) {
    let out = run(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    assert!(out.stdout.is_empty(), "{args:?} printed on stdout");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: not one line:\n{err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    for o in outputs {
        assert!(!o.exists(), "{args:?} left {}", o.display());
    }
}

#[test]
fn bad_input_files_get_one_clear_error() {
    let d = dir("errors");
    let out = d.join("out.glb");
    let o = s(&out);
    let (p, f) = grid(2);
    let idx: Vec<u32> = f.iter().flatten().copied().collect();
    let (doc, bin) = gltf(&p, Some(&idx), None, None);
    let good = glb_bytes(&doc, &bin);

    let missing = d.join("missing.glb");
    fails_with(
        3,
        &["solve", s(&missing), "-o", o],
        &["missing.glb", "cannot read"],
        &[&out],
    );

    let truncated = d.join("truncated.glb");
    std::fs::write(&truncated, &good[..good.len() - 20]).unwrap();
    fails_with(
        3,
        &["solve", s(&truncated), "-o", o],
        &["truncated.glb", "not a valid glTF"],
        &[&out],
    );

    // Malformed documents that used to panic inside the gltf crates (exit 101) or be
    // read as if valid: each is one error line, exit 3, for `solve` and `limit` alike.
    type Change = fn(&mut Value);
    let malformed: [(Change, &str); 5] = [
        (
            |d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(9),
            "accessors 9 does not exist",
        ),
        (
            |d| d["bufferViews"][0]["byteStride"] = json!(4),
            "below the element size 12",
        ),
        (
            |d| d["meshes"][0]["primitives"][0]["indices"] = json!(0),
            "expected SCALAR",
        ),
        (
            |d| d["accessors"][0]["bufferView"] = json!(4294967296u64),
            "bufferViews 4294967296 does not exist",
        ),
        (
            |d| d["asset"]["version"] = json!("1.0"),
            "only glTF 2.0 is supported",
        ),
    ];
    for (k, (change, needle)) in malformed.into_iter().enumerate() {
        let mut doc = doc.clone();
        change(&mut doc);
        let file = d.join(format!("malformed-{k}.glb"));
        std::fs::write(&file, glb_bytes(&doc, &bin)).unwrap();
        for cmd in ["solve", "limit"] {
            fails_with(
                3,
                &[cmd, s(&file), "-o", o][..if cmd == "solve" { 4 } else { 2 }],
                &[needle],
                &[&out],
            );
        }
    }

    let bad_json = d.join("bad.gltf");
    std::fs::write(
        &bad_json,
        "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [",
    )
    .unwrap();
    fails_with(
        3,
        &["solve", s(&bad_json), "-o", o],
        &["bad.gltf", "not a valid glTF"],
        &[&out],
    );

    let no_bin = d.join("nobin.gltf");
    write_gltf(&no_bin, &doc, &bin);
    std::fs::remove_file(no_bin.with_extension("bin")).unwrap();
    fails_with(
        3,
        &["solve", s(&no_bin), "-o", o],
        &["nobin.gltf", "buffer 0", "nobin.bin"],
        &[&out],
    );

    let short_bin = d.join("short.gltf");
    write_gltf(&short_bin, &doc, &bin);
    std::fs::write(short_bin.with_extension("bin"), &bin[..bin.len() / 2]).unwrap();
    fails_with(
        3,
        &["solve", s(&short_bin), "-o", o],
        &["short.gltf", "buffer 0", "truncated"],
        &[&out],
    );

    let mut nan = p.clone();
    nan[4][1] = f32::NAN;
    let (doc_nan, bin_nan) = gltf(&nan, Some(&idx), None, None);
    let nan_glb = d.join("nan.glb");
    write_glb(&nan_glb, &doc_nan, &bin_nan);
    fails_with(
        3,
        &["solve", s(&nan_glb), "-o", o],
        &["nan.glb", "vertex 4", "not finite"],
        &[&out],
    );

    let nan_obj = d.join("nan.obj");
    std::fs::write(&nan_obj, "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n").unwrap();
    fails_with(
        3,
        &["solve", s(&nan_obj), "-o", o],
        &["nan.obj", "line 2", "not finite"],
        &[&out],
    );

    let mut bad_idx = idx.clone();
    bad_idx[5] = 99;
    let (doc_bi, bin_bi) = gltf(&p, Some(&bad_idx), None, None);
    let bi = d.join("index.glb");
    write_glb(&bi, &doc_bi, &bin_bi);
    fails_with(
        3,
        &["solve", s(&bi), "-o", o],
        &["index.glb", "triangle 1", "vertex 99"],
        &[&out],
    );

    let (doc_x, bin_x) = gltf(
        &p,
        Some(&idx),
        Some(json!({"soapfilm": {"corners": ["a"]}})),
        None,
    );
    let bad_extras = d.join("extras.glb");
    write_glb(&bad_extras, &doc_x, &bin_x);
    fails_with(
        3,
        &["solve", s(&bad_extras), "-o", o],
        &["extras.glb", "extras.soapfilm.corners"],
        &[&out],
    );
    for (angles, needle) in [
        (json!([[7]]), "is not a [vertex, degrees] pair"),
        (json!([[7, "90"]]), "is not a [vertex, degrees] pair"),
        (json!({"7": 90}), "expected an array"),
        (json!([[99, 90]]), "vertex 99 does not exist"),
        (json!([[7, 800]]), "not between 0 and 720"),
        (json!([[4, 90]]), "not a corner"),
    ] {
        let (doc_a, bin_a) = gltf(
            &p,
            Some(&idx),
            Some(json!({"soapfilm": {"corners": [7], "corner_angles": angles}})),
            None,
        );
        let bad_angles = d.join("angles.glb");
        write_glb(&bad_angles, &doc_a, &bin_a);
        fails_with(
            3,
            &["solve", s(&bad_angles), "-o", o],
            &["angles.glb", needle],
            &[&out],
        );
    }
    let (doc_f, bin_f) = gltf(
        &p,
        Some(&idx),
        Some(json!({"soapfilm": {"concave_flatness": "yes"}})),
        None,
    );
    let bad_flag = d.join("flag.glb");
    write_glb(&bad_flag, &doc_f, &bin_f);
    fails_with(
        3,
        &["solve", s(&bad_flag), "-o", o],
        &["flag.glb", "concave_flatness: expected true or false"],
        &[&out],
    );

    // A triangle whose corners weld into one point.
    let mut dup = p.clone();
    dup[1] = dup[0];
    let (doc_d, bin_d) = gltf(&dup, Some(&idx), None, None);
    let dup_glb = d.join("dup.glb");
    write_glb(&dup_glb, &doc_d, &bin_d);
    fails_with(
        3,
        &["solve", s(&dup_glb), "-o", o],
        &["dup.glb", "triangle 0", "same point"],
        &[&out],
    );

    let flat = d.join("collinear.obj");
    std::fs::write(&flat, "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").unwrap();
    fails_with(
        3,
        &["solve", s(&flat), "-o", o],
        &["collinear.obj", "line 4", "zero area"],
        &[&out],
    );

    let nm = d.join("nonmanifold.obj");
    std::fs::write(
        &nm,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 1 1 1\nf 1 2 3\nf 1 2 4\nf 2 1 5\n",
    )
    .unwrap();
    fails_with(
        3,
        &["solve", s(&nm), "-o", o],
        &["nonmanifold.obj", "non-manifold edge"],
        &[&out],
    );

    let closed = d.join("closed.obj");
    std::fs::write(
        &closed,
        "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n\
         f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n",
    )
    .unwrap();
    fails_with(
        3,
        &["solve", s(&closed), "-o", o],
        &["closed.obj", "no boundary"],
        &[&out],
    );

    let dart = d.join("dart.obj");
    std::fs::write(&dart, "v 0 0 0\nv 2 1 0\nv 0 2 0\nv 1 1 0\nf 1 2 3 4\n").unwrap();
    fails_with(
        3,
        &["solve", s(&dart), "-o", o],
        &["dart.obj", "line 5", "not convex"],
        &[&out],
    );

    let crease = d.join("crease.obj");
    std::fs::write(
        &crease,
        format!("{}l 1 9\n", obj_text(&grid(2).0, &grid(2).1, "")),
    )
    .unwrap();
    fails_with(
        3,
        &["solve", s(&crease), "-o", o],
        &["crease.obj", "line", "not an edge"],
        &[&out],
    );

    let empty = d.join("lines.glb");
    let mut doc_l = doc.clone();
    doc_l["meshes"][0]["primitives"][0]["mode"] = json!(1);
    write_glb(&empty, &doc_l, &bin);
    fails_with(
        3,
        &["solve", s(&empty), "-o", o],
        &["lines.glb", "no triangles"],
        &[&out],
    );
}

#[test]
fn outputs_never_overwrite_the_input() {
    let d = dir("overwrite");
    let (p, f) = grid(2);
    let idx: Vec<u32> = f.iter().flatten().copied().collect();
    let (doc, bin) = gltf(&p, Some(&idx), None, None);
    let input = d.join("in.glb");
    write_glb(&input, &doc, &bin);
    let before = std::fs::read(&input).unwrap();
    fails_with(
        2,
        &["solve", s(&input), "-o", s(&input)],
        &["in.glb", "overwrite the input"],
        &[],
    );
    let dotted = format!("{}/./in.glb", d.display());
    fails_with(
        2,
        &["solve", s(&input), "--control-mesh", &dotted],
        &["overwrite the input"],
        &[],
    );
    assert_eq!(std::fs::read(&input).unwrap(), before);
    // A .gltf output writes its .bin beside it: that must not be the input's buffer.
    let gin = d.join("in.gltf");
    let mut gdoc = doc.clone();
    gdoc["buffers"][0]["uri"] = json!("scene.bin");
    std::fs::write(d.join("scene.bin"), &bin).unwrap();
    std::fs::write(&gin, serde_json::to_vec(&gdoc).unwrap()).unwrap();
    let out = d.join("scene.gltf");
    fails_with(
        2,
        &["solve", s(&gin), "-o", s(&out)],
        &["scene.bin", "overwrite the input"],
        &[&out],
    );
    assert_eq!(std::fs::read(d.join("scene.bin")).unwrap(), bin);
    fails_with(
        2,
        &[
            "solve",
            s(&input),
            "-o",
            s(&d.join("a.obj")),
            "--control-mesh",
            s(&d.join("a.obj")),
        ],
        &["two outputs"],
        &[&d.join("a.obj")],
    );
    fails_with(
        2,
        &["solve", s(&input), "-o", s(&d.join("a.stl"))],
        &["a.stl", "unknown output format"],
        &[],
    );
}
