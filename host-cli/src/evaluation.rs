//! `soapfilm limit` and `soapfilm eval`: a control mesh read and tagged as `solve` reads
//! it, then its vertices' limit points and normals, or the limit at given `face u v` points.

use crate::args::{BetaArg, MeshArgs};
use crate::exit;
use anyhow::{Context, Result};
use soapfilm_core::mesh::{ControlMesh, MeshLayout, TagOptions};
use soapfilm_core::{evaluate, vertex_limit, Beta, Scalar};
use std::fmt::Display;
use std::io::{BufWriter, Write};
use std::path::PathBuf;

/// Owned storage for one control mesh.
struct Storage<T: Scalar> {
    positions: Vec<[T; 3]>,
    faces: Vec<[u32; 3]>,
    words: Vec<u32>,
    bytes: Vec<u8>,
    scalars: Vec<T>,
}

impl<T: Scalar> Storage<T> {
    fn new(m: &soapfilm_io::obj::ObjMesh) -> Self {
        let l = MeshLayout::new(m.positions.len(), m.faces.len());
        Storage {
            positions: m.positions.iter().map(|p| p.map(T::from_f64)).collect(),
            faces: m.faces.clone(),
            words: vec![0; l.words()],
            bytes: vec![0; l.bytes()],
            scalars: vec![T::ZERO; l.scalars()],
        }
    }
}

pub fn with_mesh<T: Scalar + Display>(
    args: &MeshArgs,
    f: impl FnOnce(&ControlMesh<'_, T>) -> Result<()>,
) -> Result<()> {
    // The reader `solve` uses: OBJ or glTF, welded, with the file's crease chains,
    // corners and corner angles (the command line adds creases and corners and replaces
    // angles vertex by vertex, as for `solve`).
    let name = args.mesh.display().to_string();
    let read = soapfilm_io::input::read_input(&args.mesh).map_err(exit::input)?;
    if read.file.faces.is_empty() {
        let loops = if read.file.loops.is_empty() {
            ""
        } else {
            ", only boundary loops"
        };
        return Err(exit::input(anyhow::anyhow!(
            "{name}: no faces{loops}: `limit` and `eval` need a control mesh"
        )));
    }
    let note = crate::args::welding_note(&name, read.dropped_vertices);
    let creases = [
        read.creases,
        crate::args::parse_creases(&args.crease).map_err(exit::usage)?,
    ]
    .concat();
    let angles = crate::args::merge_corner_angles(
        &read.file.corner_angles,
        crate::args::parse_corner_angles(&args.corner_angle).map_err(exit::usage)?,
    );
    let mut corners = read.file.corners.clone();
    corners.extend(&args.corner);
    let data = soapfilm_io::obj::ObjMesh {
        positions: read.file.positions,
        faces: read.file.faces,
    };
    let tags = TagOptions {
        creases: &creases,
        corners: &corners,
        corner_angles: &angles,
        concave_flatness: args.concave_flatness || read.file.concave_flatness,
        beta: match args.beta {
            BetaArg::Loop => Beta::Loop,
            BetaArg::Warren => Beta::Warren,
        },
    };
    let mut s = Storage::<T>::new(&data);
    let mesh = ControlMesh::new(
        &mut s.positions,
        &s.faces,
        &mut s.words,
        &mut s.bytes,
        &mut s.scalars,
        &tags,
    )
    .map_err(|e| exit::input(anyhow::anyhow!("{name}: {e}")))?;
    f(&mesh)?;
    if let Some(n) = note {
        eprintln!("{n}");
    }
    Ok(())
}

pub fn run_limit<T: Scalar + Display>(mesh: &ControlMesh<'_, T>) -> Result<()> {
    let mut lines = Vec::with_capacity(mesh.vertex_count());
    for v in 0..mesh.vertex_count() as u32 {
        let (p, n) = vertex_limit(mesh, v).map_err(|e| anyhow::anyhow!("vertex {v}: {e}"))?;
        lines.push(format!(
            "{v} {} {} {} {} {} {}",
            p[0], p[1], p[2], n[0], n[1], n[2]
        ));
    }
    print_lines(&lines)
}

/// Writes `lines` to stdout; a reader that hangs up early (`| head`) ends the output
/// quietly, as for the flow commands' JSON Lines.
fn print_lines(lines: &[String]) -> Result<()> {
    let mut w = BufWriter::new(std::io::stdout().lock());
    let written = lines
        .iter()
        .try_for_each(|l| writeln!(w, "{l}"))
        .and_then(|()| w.flush());
    match written {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

pub fn run_eval<T: Scalar + Display + std::str::FromStr>(
    mesh: &ControlMesh<'_, T>,
    points: &PathBuf,
    second: bool,
) -> Result<()> {
    let text = std::fs::read_to_string(points)
        .with_context(|| format!("{}: cannot read", points.display()))?;
    // Parse everything first: a bad line fails the run before anything is printed.
    let name = points.display().to_string();
    let pts = soapfilm_io::points::parse_points::<T>(&text, &name, mesh.face_count())?;
    let mut lines = Vec::with_capacity(pts.len());
    for (i, p) in pts.iter().enumerate() {
        let (face, u, v) = (p.face, p.u, p.v);
        let lp = evaluate(mesh, face, u, v)
            .map_err(|e| anyhow::anyhow!("{}: point {}: {e}", points.display(), i + 1))?;
        let mut s = format!("{face} {u} {v}");
        let mut vecs = vec![lp.position, lp.du, lp.dv];
        if second {
            vecs.extend([lp.duu, lp.duv, lp.dvv]);
        }
        for x in vecs {
            s.push_str(&format!(" {} {} {}", x[0], x[1], x[2]));
        }
        lines.push(s);
    }
    print_lines(&lines)
}
