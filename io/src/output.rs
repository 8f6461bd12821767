//! Output files chosen by extension (`.obj`, `.glb`, `.gltf`): the limit surface and the
//! solved control mesh with its tags, and the check that no output overwrites an input.

use crate::atomic::write_atomically;
use crate::extension;
use crate::gltf_out::{self, ControlOut};
use crate::surface::tessellate;
use anyhow::{bail, Result};
use soapfilm_core::mesh::ControlMesh;
use soapfilm_core::Scalar;
use std::path::{Path, PathBuf};

fn unsupported(path: &Path) -> anyhow::Error {
    anyhow::anyhow!(
        "{}: unknown output format; use .obj, .glb or .gltf",
        path.display()
    )
}

/// Writes the limit surface of `mesh` (`n` samples per control edge) to `path`: OBJ for
/// `.obj`, glTF for `.glb` and `.gltf`.
pub fn write_surface_file<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    n: usize,
    path: &Path,
) -> Result<()> {
    match extension(path).as_deref() {
        Some("obj") => write_obj(mesh, n, path),
        Some("glb" | "gltf") => gltf_out::write_surface(&tessellate(mesh, n)?, path),
        _ => Err(unsupported(path)),
    }
}

/// Writes the limit surface as OBJ: the welded tessellation (`n` samples per control
/// edge, see [`tessellate`]) as `v`, `vn` and `f a//a` records; written
/// to a temporary file and renamed, so a failure leaves nothing.
pub fn write_obj<T: Scalar>(mesh: &ControlMesh<'_, T>, n: usize, path: &Path) -> Result<()> {
    let t = tessellate(mesh, n)?;
    write_atomically(path, crate::surface::obj_text(&t).as_bytes())
}

/// Writes the control mesh of `mesh` with its tags (corners with their sector angles,
/// inner creases, the flatness modification) to `path`: OBJ (`# corners:`,
/// `# corner-angles:` and `# concave-flatness:` lines, `l` crease chains) or glTF (mesh
/// `extras`). Read back, it is tagged with the rules it was solved
/// with (the angles measured on the moved control points would be others), except at a
/// corner whose sectors have different angles, which the formats cannot carry (a note
/// on stderr names them).
pub fn write_control_file<T: Scalar>(mesh: &ControlMesh<'_, T>, path: &Path) -> Result<()> {
    // One sample per edge: only the control data and tags are needed.
    let t = tessellate(mesh, 1)?;
    let c = ControlOut::of(&t);
    let unwritten: Vec<String> = c.unwritten_angles().iter().map(|v| v.to_string()).collect();
    if !unwritten.is_empty() {
        eprintln!(
            "{}: the sector angles of corners {} (0-based) cannot be written (their sectors have different angles): read back, they are measured on the solved control points",
            path.display(),
            unwritten.join(", ")
        );
    }
    match extension(path).as_deref() {
        Some("obj") => write_atomically(path, control_obj_text(&c).as_bytes()),
        Some("glb" | "gltf") => gltf_out::write_control(&c, path),
        _ => Err(unsupported(path)),
    }
}

/// Fails unless every path ends in `.obj`, `.glb` or `.gltf` (any case).
pub fn check_formats(paths: &[&Path]) -> Result<()> {
    for p in paths {
        if !matches!(extension(p).as_deref(), Some("obj" | "glb" | "gltf")) {
            return Err(unsupported(p));
        }
    }
    Ok(())
}

/// The files an output at `path` writes (a `.gltf` also writes its `.bin`).
pub fn files_written(path: &Path) -> Vec<PathBuf> {
    let mut v = vec![path.to_path_buf()];
    if extension(path).as_deref() == Some("gltf") {
        v.push(gltf_out::side_file(path));
    }
    v
}

/// The absolute form of `p` with symbolic links resolved as far as the path exists.
fn resolved(p: &Path) -> PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    match (p.parent(), p.file_name()) {
        (Some(dir), Some(name)) => {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            dir.canonicalize()
                .map(|d| d.join(name))
                .unwrap_or_else(|_| p.to_path_buf())
        }
        _ => p.to_path_buf(),
    }
}

/// Fails if any file that the `outputs` would write (any format; a `.gltf` also writes
/// its `.bin`) is one of the `inputs` or another output's, before anything is computed.
pub fn check_outputs(inputs: &[PathBuf], outputs: &[&Path]) -> Result<()> {
    let ins: Vec<PathBuf> = inputs.iter().map(|p| resolved(p)).collect();
    let mut seen: Vec<PathBuf> = vec![];
    for out in outputs {
        for f in files_written(out) {
            crate::atomic::check_target(&f)?;
            let r = resolved(&f);
            if let Some(i) = ins.iter().position(|x| *x == r) {
                bail!(
                    "{}: output would overwrite the input file {}",
                    f.display(),
                    inputs[i].display()
                );
            }
            if seen.contains(&r) {
                bail!("{}: two outputs would write the same file", f.display());
            }
            seen.push(r);
        }
    }
    Ok(())
}

/// Crease edges chained into polylines: maximal runs through vertices with exactly two
/// crease edges, then the remaining closed cycles.
pub fn crease_chains(creases: &[[u32; 2]]) -> Vec<Vec<u32>> {
    use std::collections::BTreeMap;
    let mut adj: BTreeMap<u32, Vec<(u32, usize)>> = BTreeMap::new();
    for (i, e) in creases.iter().enumerate() {
        adj.entry(e[0]).or_default().push((e[1], i));
        adj.entry(e[1]).or_default().push((e[0], i));
    }
    let mut used = vec![false; creases.len()];
    let mut chains = vec![];
    let walk = |start: u32, used: &mut Vec<bool>| -> Option<Vec<u32>> {
        let mut chain = vec![start];
        let mut v = start;
        loop {
            let next = adj[&v].iter().find(|&&(_, i)| !used[i]).copied();
            let Some((w, i)) = next else { break };
            used[i] = true;
            chain.push(w);
            v = w;
            if adj[&v].len() != 2 {
                break;
            }
        }
        (chain.len() > 1).then_some(chain)
    };
    let ends: Vec<u32> = adj
        .iter()
        .filter(|(_, n)| n.len() != 2)
        .map(|(&v, _)| v)
        .collect();
    for v in ends {
        while let Some(c) = walk(v, &mut used) {
            chains.push(c);
        }
    }
    let rest: Vec<u32> = adj.keys().copied().collect();
    for v in rest {
        while let Some(c) = walk(v, &mut used) {
            chains.push(c);
        }
    }
    chains
}

/// The control mesh as OBJ text: `v` (shortest round-trip decimals), then the
/// `# corners:`, `# concave-flatness: on` (when the mesh has it) and `# corner-angles:`
/// lines, `f` triangles and `l` crease chains (all 1-based).
pub fn control_obj_text(c: &ControlOut<'_>) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(
        s,
        "# soapfilm control mesh: {} vertices, {} faces; `l` records are crease chains",
        c.positions.len(),
        c.faces.len()
    );
    for p in c.positions {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    if !c.corners.is_empty() {
        s.push_str("# corners:");
        for v in c.corners {
            let _ = write!(s, " {}", v + 1);
        }
        s.push('\n');
    }
    if c.concave_flatness {
        s.push_str("# concave-flatness: on\n");
    }
    let angles = c.angle_entries();
    if !angles.is_empty() {
        s.push_str("# corner-angles:");
        for (v, d) in angles {
            let _ = write!(s, " {}:{d}", v + 1);
        }
        s.push('\n');
    }
    for f in c.faces {
        let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    for chain in crease_chains(c.creases) {
        s.push('l');
        for v in chain {
            let _ = write!(s, " {}", v + 1);
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chains_cover_every_crease_once() {
        let creases = [[0, 1], [1, 2], [2, 3], [5, 6], [6, 7], [7, 5], [1, 9]];
        let chains = crease_chains(&creases);
        let mut edges: Vec<[u32; 2]> = chains
            .iter()
            .flat_map(|c| c.windows(2).map(|w| [w[0].min(w[1]), w[0].max(w[1])]))
            .collect();
        edges.sort_unstable();
        let mut want: Vec<[u32; 2]> = creases
            .iter()
            .map(|e| [e[0].min(e[1]), e[0].max(e[1])])
            .collect();
        want.sort_unstable();
        assert_eq!(edges, want);
        assert_eq!(
            chains,
            vec![vec![0, 1], vec![1, 2, 3], vec![1, 9], vec![5, 6, 7, 5]]
        );
    }
}
