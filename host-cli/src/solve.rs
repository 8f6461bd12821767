//! The `solve` and `example` commands: refine the control mesh to the asked level, run the
//! core's flow, report in human text (stderr) or JSON Lines (stdout), write the surface.

use crate::exit;
use crate::obj::ObjMesh;
use anyhow::{anyhow, Context, Result};
use serde_json::json;
use soapfilm_core::flow::{Flow, FlowLayout, FlowOptions};
use soapfilm_core::mesh::{ControlMesh, MeshLayout, TagOptions};
use soapfilm_core::refine::{refine, refined_size, Refinement};
use soapfilm_core::tables::StencilWorkspace;
use soapfilm_core::{evaluate, Scalar};
use std::fmt::Display;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// An analytic reference surface.
pub struct Exact {
    /// Distance from a point to the exact minimal surface.
    pub distance: Box<dyn Fn([f64; 3]) -> f64>,
    /// Distance of a point of the limit boundary to the exact boundary curve.
    pub boundary_distance: Box<dyn Fn([f64; 3]) -> f64>,
    /// Exact area.
    pub area: f64,
}

/// What to solve and how.
pub struct Job {
    /// Model name for reports.
    pub model: String,
    /// The initial control mesh (its boundary is fixed).
    pub mesh: ObjMesh,
    /// Extra creases.
    pub creases: Vec<[u32; 2]>,
    /// Extra corners.
    pub corners: Vec<u32>,
    /// Corner sector angles (radians) replacing the measured ones, per vertex.
    pub corner_angles: Vec<(u32, f64)>,
    /// Biermann's flatness modification at concave corners.
    pub concave_flatness: bool,
    /// Loop refinements before the flow (same limit surface, more unknowns).
    pub level: u32,
    /// Run the flow at every coarser level first and refine its solution, instead of
    /// refining the initial mesh `level` times (the paper's `k`).
    pub coarse_to_fine: bool,
    /// Flow options.
    pub flow: FlowOptions,
    /// Samples per control-face edge in the output.
    pub tessellate: usize,
    /// Output surface: OBJ, or glTF (`.glb`, `.gltf`), by extension.
    pub output: Option<PathBuf>,
    /// Output solved control mesh with its tags: OBJ or glTF, by extension.
    pub control_mesh: Option<PathBuf>,
    /// JSON Lines on stdout.
    pub json: bool,
    /// No human text per step (no lines, no progress bar; JSON records still go to
    /// stdout with `json`). The summary is still returned.
    pub quiet: bool,
    /// Analytic reference, for the paper's analytic models.
    pub exact: Option<Exact>,
}

/// Refines `mesh` `level` times (extended Loop, tags kept) and hands the result to `f`;
/// `coarse` runs on each coarser mesh before it is refined.
fn with_level<T: Scalar, R>(
    mesh: &mut ControlMesh<'_, T>,
    level: u32,
    coarse: &mut dyn FnMut(&mut ControlMesh<'_, T>) -> Result<()>,
    f: impl FnOnce(&mut ControlMesh<'_, T>) -> Result<R>,
) -> Result<R> {
    if level == 0 {
        return f(mesh);
    }
    coarse(mesh)?;
    let size = refined_size(mesh);
    let mut p = vec![[T::ZERO; 3]; size.vertices];
    let mut fc = vec![[0u32; 3]; size.faces];
    let mut w = vec![0u32; size.words()];
    let mut b = vec![0u8; size.bytes()];
    let mut s = vec![T::ZERO; size.scalars()];
    let mut child = refine(
        mesh,
        Refinement::Loop,
        &mut p,
        &mut fc,
        &mut w,
        &mut b,
        &mut s,
    )
    .map_err(|e| anyhow!("refinement: {e}"))?;
    with_level(&mut child, level - 1, coarse, f)
}

/// How a run of steps ended.
struct Settled<T> {
    converged: bool,
    /// The step after which the run went on along the normals only.
    switched: Option<u32>,
    last_change: T,
}

/// Steps `flow` until it converges or `job.flow.max_steps` are done, calling `each` on
/// every step's report. Tangential sliding can keep a full update from settling: after
/// half the steps, the run finishes along the normals only.
fn run_steps<T: Scalar>(
    flow: &mut Flow<'_, '_, '_, T>,
    job: &Job,
    mut each: impl FnMut(&soapfilm_core::flow::StepReport<T>),
) -> Result<Settled<T>> {
    let mut settled = Settled {
        converged: false,
        switched: None,
        last_change: T::ZERO,
    };
    for _ in 0..job.flow.max_steps {
        let r = flow
            .step()
            .map_err(|e| exit::solver(anyhow!("{}: {e}", job.model)))?;
        settled.last_change = r.max_normal_change;
        each(&r);
        if flow.converged(&r) {
            settled.converged = true;
            break;
        }
        if r.step == job.flow.max_steps / 2 && !job.flow.normal_only {
            flow.set_normal_only(true);
            settled.switched = Some(r.step);
        }
    }
    Ok(settled)
}

/// The flow's storage for `mesh`, sized by the core.
fn flow_storage<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    job: &Job,
    ws: &mut StencilWorkspace<T>,
) -> Result<(FlowLayout, Vec<u32>, Vec<T>, usize)> {
    // What the mesh cannot give (no boundary, no interior, a row or neighbourhood beyond
    // the supported size) is the input's problem.
    let layout = FlowLayout::new(mesh, &job.flow, ws)
        .map_err(|e| exit::input(anyhow!("{}: {e}", job.model)))?;
    let core_bytes = layout.bytes::<T>()
        + MeshLayout::new(mesh.vertex_count(), mesh.face_count()).total_bytes::<T, u32>();
    Ok((
        layout,
        vec![0u32; layout.words],
        vec![T::ZERO; layout.scalars],
        core_bytes,
    ))
}

/// Runs the flow on a coarser level of a coarse-to-fine job, quietly; returns its steps.
fn settle_coarse<T: Scalar>(mesh: &mut ControlMesh<'_, T>, job: &Job) -> Result<u32> {
    let mut ws = Box::new(StencilWorkspace::<T>::new());
    let (layout, mut words, mut scalars, _) = flow_storage(mesh, job, &mut ws)?;
    let mut flow = Flow::new(mesh, layout, job.flow, &mut words, &mut scalars, &mut ws)
        .map_err(|e| exit::input(anyhow!("{}: {e}", job.model)))?;
    run_steps(&mut flow, job, |_| {})?;
    Ok(flow.steps())
}

/// Runs a job in precision `T`; returns the summary object (also printed).
pub fn run<T: Scalar + Display>(job: &Job, precision: &str) -> Result<serde_json::Value> {
    Ok(run_with::<T, ()>(job, precision, |_| Ok(()))?.summary)
}

/// What [`run_with`] returns.
pub struct Outcome<R> {
    /// The summary object.
    pub summary: serde_json::Value,
    /// Every step of the flow.
    pub steps: Vec<crate::progress::StepRow>,
    /// What the caller's `finish` made of the solved mesh.
    pub extra: R,
}

/// [`run`], then `finish` on the solved control mesh (for pictures and comparisons).
pub fn run_with<T: Scalar + Display, R>(
    job: &Job,
    precision: &str,
    finish: impl FnOnce(&ControlMesh<'_, T>) -> Result<R>,
) -> Result<Outcome<R>> {
    let start = Instant::now();
    let tags = TagOptions {
        creases: &job.creases,
        corners: &job.corners,
        corner_angles: &job.corner_angles,
        concave_flatness: job.concave_flatness,
        ..Default::default()
    };
    let l = MeshLayout::new(job.mesh.positions.len(), job.mesh.faces.len());
    let mut p: Vec<[T; 3]> = job
        .mesh
        .positions
        .iter()
        .map(|x| x.map(T::from_f64))
        .collect();
    let mut w = vec![0u32; l.words()];
    let mut b = vec![0u8; l.bytes()];
    let mut s = vec![T::ZERO; l.scalars()];
    let mut base = ControlMesh::new(&mut p, &job.mesh.faces, &mut w, &mut b, &mut s, &tags)
        .map_err(|e| exit::input(anyhow!("{}: {e}", job.model)))?;
    let coarse_steps = std::cell::RefCell::new(vec![]);
    let mut coarse = |mesh: &mut ControlMesh<'_, T>| -> Result<()> {
        if job.coarse_to_fine {
            let steps = settle_coarse(mesh, job)?;
            coarse_steps.borrow_mut().push(steps);
        }
        Ok(())
    };
    with_level(&mut base, job.level, &mut coarse, |mesh| {
        let mut ws = Box::new(StencilWorkspace::<T>::new());
        let (layout, mut words, mut scalars, core_bytes) = flow_storage(mesh, job, &mut ws)?;
        let mut flow = Flow::new(mesh, layout, job.flow, &mut words, &mut scalars, &mut ws)
            .map_err(|e| exit::input(anyhow!("{}: {e}", job.model)))?;
        let setup_seconds = start.elapsed().as_secs_f64();
        let mut progress = crate::progress::Progress::new(job.flow.max_steps, job.json, job.quiet);
        let Settled {
            converged,
            switched,
            last_change,
        } = run_steps(&mut flow, job, |r| progress.step(r))?;
        progress.finish();
        let solve_seconds = start.elapsed().as_secs_f64();
        let m = flow
            .measures()
            .map_err(|e| exit::solver(anyhow!("{}: {e}", job.model)))?;
        let size_t = flow.boundary_size();
        let steps = flow.steps();
        let anderson_rejected = flow.anderson_rejected();
        let size = flow.boundary_size().to_f64();
        let h_face = face_point_curvature(mesh, size_t).map_err(exit::solver)?;
        // The same input gives the same hash on every platform (checked in CI between
        // x86-64, 32-bit ARM and the Cortex-M4F).
        let hash = mesh.positions_hash();
        let seconds = start.elapsed().as_secs_f64();
        let step_seconds = (seconds - setup_seconds) / f64::from(steps.max(1));
        let mut summary = json!({
            "model": job.model,
            "level": job.level,
            "precision": precision,
            "control_vertices": mesh.vertex_count(),
            "faces": mesh.face_count(),
            "steps": steps,
            "coarse_to_fine": job.coarse_to_fine,
            "concave_flatness": job.concave_flatness,
            "coarse_steps": *coarse_steps.borrow(),
            "converged": converged,
            "last_normal_change": last_change.to_f64(),
            "normal_only_from_step": switched,
            "anderson_rejected": anderson_rejected,
            "boundary_size": size,
            "max_abs_h": h_face.all.0,
            "max_abs_h_interior": h_face.interior.0,
            "max_abs_h_at": h_face.all.1,
            "max_abs_h_interior_at": h_face.interior.1,
            "max_abs_h_by_distance": PROFILE_DISTANCES
                .iter()
                .zip(h_face.by_distance)
                .map(|(c, h)| json!([c, h]))
                .collect::<Vec<_>>(),
            "max_abs_h_quadrature": m.max_abs_h.to_f64(),
            "area": m.area.to_f64(),
            "core_bytes": core_bytes,
            "positions_hash": format!("{hash:016x}"),
            "seconds": seconds,
            "setup_seconds": setup_seconds,
            "solve_seconds": solve_seconds,
            "seconds_per_step": step_seconds,
        });
        if let Some(ex) = &job.exact {
            let (d, bd) = distances(mesh, ex)?;
            summary["max_distance"] = json!(d);
            summary["boundary_distance"] = json!(bd);
            summary["area_exact"] = json!(ex.area);
        }
        // What can still fail on the solution (a comparison run, a picture) comes before
        // the output files, so a failed run leaves none.
        let extra = finish(mesh)?;
        if let Some(out) = &job.output {
            crate::output::write_surface_file(mesh, job.tessellate, out)?;
        }
        if let Some(out) = &job.control_mesh {
            crate::output::write_control_file(mesh, out)?;
        }
        Ok(Outcome {
            summary,
            steps: std::mem::take(&mut progress.rows),
            extra,
        })
    })
}

/// Distances from the fixed control points, as fractions of the boundary's size, at which
/// the summary's `max_abs_h_by_distance` is taken (the first is `INTERIOR_DISTANCE`).
pub const PROFILE_DISTANCES: [f64; 5] = [
    soapfilm_core::flow::INTERIOR_DISTANCE,
    0.07,
    0.10,
    0.15,
    0.20,
];

/// `max |H|` at the seven degree-5 points of every control face.
struct FaceCurvature {
    /// Over all points, and where.
    all: (f64, [f64; 3]),
    /// Over points at least `INTERIOR_DISTANCE` times the boundary's size from every fixed
    /// control point, and where.
    interior: (f64, [f64; 3]),
    /// Over points at least `PROFILE_DISTANCES[i]` times the boundary's size from every
    /// fixed control point.
    by_distance: [f64; 5],
}

/// `max |H|` at the seven degree-5 points of every control face (the paper's "Gaussian
/// quadrature knots" of each triangle), over all faces and over points at least
/// `INTERIOR_DISTANCE` (and each of [`PROFILE_DISTANCES`]) times the boundary's size from
/// every fixed control point.
fn face_point_curvature<T: Scalar>(mesh: &ControlMesh<'_, T>, size: T) -> Result<FaceCurvature> {
    let fixed: Vec<[f64; 3]> = (0..mesh.vertex_count() as u32)
        .filter(|&v| !soapfilm_core::flow::is_free(mesh, v))
        .map(|v| mesh.positions()[v as usize].map(|c| c.to_f64()))
        .collect();
    let size = size.to_f64();
    let min_d = soapfilm_core::flow::INTERIOR_DISTANCE * size;
    let mut out = FaceCurvature {
        all: (0.0, [0.0; 3]),
        interior: (0.0, [0.0; 3]),
        by_distance: [0.0; 5],
    };
    for f in 0..mesh.face_count() {
        for (b, _) in soapfilm_core::quadrature::RULE7 {
            let lp = evaluate(mesh, f, T::from_f64(b[1]), T::from_f64(b[2]))
                .map_err(|e| anyhow!("{e}"))?;
            let d = |a: [T; 3], c: [T; 3]| {
                a[0].to_f64() * c[0].to_f64()
                    + a[1].to_f64() * c[1].to_f64()
                    + a[2].to_f64() * c[2].to_f64()
            };
            let (g11, g12, g22) = (d(lp.du, lp.du), d(lp.du, lp.dv), d(lp.dv, lp.dv));
            let det = g11 * g22 - g12 * g12;
            if det <= 0.0 || !det.is_finite() {
                return Err(anyhow!("face {f}: the limit surface is degenerate"));
            }
            let n = lp.normal();
            let h = ((d(lp.duu, n) * g22 - 2.0 * d(lp.duv, n) * g12 + d(lp.dvv, n) * g11)
                / (2.0 * det))
                .abs();
            let p = lp.position.map(|c| c.to_f64());
            if h > out.all.0 {
                out.all = (h, p);
            }
            let nearest = fixed
                .iter()
                .map(|q| {
                    let e = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
                    (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            if nearest >= min_d && h > out.interior.0 {
                out.interior = (h, p);
            }
            for (m, c) in out.by_distance.iter_mut().zip(PROFILE_DISTANCES) {
                if nearest >= c * size {
                    *m = m.max(h);
                }
            }
        }
    }
    Ok(out)
}

/// Largest distance of the limit surface (7 points per face) to the exact surface, and
/// of the limit boundary (points along boundary edges) to the exact boundary.
fn distances<T: Scalar>(mesh: &ControlMesh<'_, T>, ex: &Exact) -> Result<(f64, f64)> {
    let mut d: f64 = 0.0;
    let mut bd: f64 = 0.0;
    let f64p = |p: [T; 3]| p.map(|c| c.to_f64());
    for f in 0..mesh.face_count() {
        for (u, v) in [
            (1.0 / 3.0, 1.0 / 3.0),
            (0.1, 0.1),
            (0.8, 0.1),
            (0.1, 0.8),
            (0.45, 0.1),
            (0.1, 0.45),
            (0.45, 0.45),
        ] {
            let lp =
                evaluate(mesh, f, T::from_f64(u), T::from_f64(v)).map_err(|e| anyhow!("{e}"))?;
            d = d.max((ex.distance)(f64p(lp.position)));
        }
        for k in 0..3u32 {
            let h = 3 * f as u32 + k;
            if mesh.twin(h) != soapfilm_core::mesh::NONE {
                continue;
            }
            for t in [0.0, 0.25, 0.5, 0.75] {
                let (u, v) = match k {
                    0 => (t, 0.0),
                    1 => (1.0 - t, t),
                    _ => (0.0, 1.0 - t),
                };
                let lp = evaluate(mesh, f, T::from_f64(u), T::from_f64(v))
                    .map_err(|e| anyhow!("{e}"))?;
                let p = f64p(lp.position);
                bd = bd.max((ex.boundary_distance)(p));
                d = d.max((ex.distance)(p));
            }
        }
    }
    Ok((d, bd))
}

/// Writes the limit surface as OBJ: the welded tessellation (`n` samples per control
/// edge, see [`crate::surface::tessellate`]) as `v`, `vn` and `f a//a` records; written
/// to a temporary file and renamed, so a failure leaves nothing.
pub fn write_obj<T: Scalar>(mesh: &ControlMesh<'_, T>, n: usize, path: &Path) -> Result<()> {
    let t = crate::surface::tessellate(mesh, n)?;
    write_atomically(path, crate::surface::obj_text(&t).as_bytes())
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file name", path.display()))?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> Result<()> {
        let mut f = std::fs::File::create(&tmp)
            .with_context(|| format!("{}: cannot create", tmp.display()))?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot write", path.display()))?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
