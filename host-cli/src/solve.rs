//! The `solve` and `example` commands: refine the control mesh to the asked level, run the
//! core's flow, report in human text (stderr) or JSON Lines (stdout), write the surface.

use crate::checks;
use crate::exit;
use anyhow::{anyhow, Result};
use serde_json::json;
use soapfilm_core::flow::{Flow, FlowLayout, FlowOptions};
use soapfilm_core::mesh::{ControlMesh, MeshLayout, TagOptions};
use soapfilm_core::refine::{refine, refined_size, Refinement};
use soapfilm_core::tables::StencilWorkspace;
use soapfilm_core::{evaluate, Scalar};
use soapfilm_io::obj::ObjMesh;
use soapfilm_models::initial::{FoundCorner, Initial};
use soapfilm_models::Exact;
use std::fmt::Display;
use std::path::PathBuf;
use std::time::Instant;

/// The scalar type a job runs in.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Precision {
    /// Single precision, as on the devices.
    F32,
    /// Double precision: the host's reference.
    F64,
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
    /// The corners and how each was found (the summary's `corners`).
    pub found_corners: Vec<FoundCorner>,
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
    /// The most control vertices the refined mesh may have (checked before anything is
    /// built).
    pub max_vertices: usize,
    /// Notes on the input, printed after the run succeeded unless quiet.
    pub notes: Vec<String>,
    /// How the initial mesh was made (the summary's `initial_mesh`).
    pub initial_mesh: String,
}

impl Job {
    /// A job spanning `init`: level 0, the flow's default options, no files, no per-step
    /// text. Every job starts here; the command line's `args` set the rest.
    pub fn new(model: String, init: Initial, exact: Option<Exact>) -> Job {
        Job {
            model,
            mesh: init.mesh,
            creases: vec![],
            corners: init.corners,
            found_corners: init.found,
            corner_angles: init.corner_angles,
            concave_flatness: init.concave_flatness,
            level: 0,
            coarse_to_fine: false,
            flow: FlowOptions::default(),
            tessellate: 0,
            output: None,
            control_mesh: None,
            json: false,
            quiet: true,
            exact,
            max_vertices: soapfilm_models::initial::DEFAULT_MAX_VERTICES,
            notes: vec![],
            initial_mesh: init.made,
        }
    }

    /// The same surface and settings, without files, per-step output or the exact
    /// reference: the job run again in the other precision by `--compare`.
    pub fn quiet_copy(&self) -> Job {
        Job {
            model: self.model.clone(),
            mesh: ObjMesh {
                positions: self.mesh.positions.clone(),
                faces: self.mesh.faces.clone(),
            },
            creases: self.creases.clone(),
            corners: self.corners.clone(),
            found_corners: self.found_corners.clone(),
            corner_angles: self.corner_angles.clone(),
            concave_flatness: self.concave_flatness,
            level: self.level,
            coarse_to_fine: self.coarse_to_fine,
            flow: self.flow,
            tessellate: self.tessellate,
            output: None,
            control_mesh: None,
            json: false,
            quiet: true,
            exact: None,
            max_vertices: self.max_vertices,
            notes: vec![],
            initial_mesh: self.initial_mesh.clone(),
        }
    }
}

/// The control vertices of `mesh` after `level` Loop refinements: each adds a vertex per
/// edge, and an edge splits in two while a face adds three (exact, without building it).
fn refined_vertices(mesh: &ObjMesh, level: u32) -> u128 {
    let mut edges = std::collections::HashSet::new();
    for f in &mesh.faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            edges.insert((a.min(b), a.max(b)));
        }
    }
    let (mut v, mut e, mut f) = (
        mesh.positions.len() as u128,
        edges.len() as u128,
        mesh.faces.len() as u128,
    );
    for _ in 0..level.min(40) {
        (v, e, f) = (v + e, 2 * e + 3 * f, 4 * f);
    }
    v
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
    /// The criterion was met by the full update: no fallback was needed.
    converged: bool,
    /// The criterion was met at all (perhaps only after the fallback).
    criterion_met: bool,
    /// The step after which the run went on along the normals only.
    switched: Option<u32>,
    last_change: T,
    /// The area after the last step.
    last_area: Option<f64>,
}

/// What a run had done so far, for naming the cause when it fails.
fn failed_run<T: Scalar>(
    flow: &Flow<'_, '_, '_, T>,
    job: &Job,
    area: Option<f64>,
    face: Option<u32>,
) -> checks::FailedRun {
    let steps = flow.steps();
    let sliding_steps = if job.flow.normal_only {
        0
    } else {
        steps.min(job.flow.max_steps / 2)
    };
    // The face's control points' centroid: the surface itself may no longer evaluate.
    let at = face.map(|f| {
        let m = flow.mesh();
        let c = m.face(f as usize);
        let mut p = [0.0; 3];
        for v in c {
            let q = m.positions()[v as usize];
            for d in 0..3 {
                p[d] += q[d].to_f64() / 3.0;
            }
        }
        p
    });
    checks::FailedRun {
        area,
        sliding_steps,
        at,
    }
}

/// The solver error `e` with its cause named (a film that breaks, a parametrization that
/// slid until it degenerated; the core's message when that is the cause).
fn solver_failure(
    job: &Job,
    e: impl Display,
    run: &checks::FailedRun,
    boundary: &checks::Boundary,
) -> anyhow::Error {
    let what = e.to_string();
    exit::solver(anyhow!(
        "{}: {}",
        job.model,
        checks::failure_cause(&what, run, boundary)
    ))
}

/// Steps `flow` until it converges or `job.flow.max_steps` are done, calling `each` on
/// every step's report. Tangential sliding can keep a full update from settling: after
/// half the steps, the run finishes along the normals only (a fallback: the run then
/// does not count as converged).
fn run_steps<T: Scalar>(
    flow: &mut Flow<'_, '_, '_, T>,
    job: &Job,
    boundary: &checks::Boundary,
    mut each: impl FnMut(&soapfilm_core::flow::StepReport<T>),
) -> Result<Settled<T>> {
    let mut settled = Settled {
        converged: false,
        criterion_met: false,
        switched: None,
        last_change: T::ZERO,
        last_area: None,
    };
    for _ in 0..job.flow.max_steps {
        let r = match flow.step() {
            Ok(r) => r,
            Err(e) => {
                let face = match e {
                    soapfilm_core::flow::StepError::Collapsed { face, .. } => Some(face),
                    _ => None,
                };
                let run = failed_run(flow, job, settled.last_area, face);
                return Err(solver_failure(job, e, &run, boundary));
            }
        };
        settled.last_area = Some(r.area.to_f64());
        settled.last_change = r.max_normal_change;
        each(&r);
        if flow.converged(&r) {
            settled.criterion_met = true;
            settled.converged = settled.switched.is_none();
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
    let boundary = checks::Boundary::of(flow.mesh());
    run_steps(&mut flow, job, &boundary, |_| {})?;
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
    let vertices = refined_vertices(&job.mesh, job.level);
    if vertices > job.max_vertices as u128 {
        return Err(exit::input(anyhow!(
            "{}: at level {} the control mesh would have {vertices} vertices, more than the limit of {} (--max-vertices raises it)",
            job.model,
            job.level,
            job.max_vertices
        )));
    }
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
    let extraordinary = extraordinary_vertices(&base);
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
        let boundary = checks::Boundary::of(flow.mesh());
        // The initial mesh's normals: folds found after the flow that were there before
        // it are the input's.
        let initial =
            checks::sample(flow.mesh(), flow.boundary_size(), false).map_err(exit::solver)?;
        let mut progress = crate::progress::Progress::new(job.flow.max_steps, job.json, job.quiet);
        let Settled {
            converged,
            criterion_met,
            switched,
            last_change,
            last_area,
        } = run_steps(&mut flow, job, &boundary, |r| progress.step(r))?;
        progress.finish();
        let solve_seconds = start.elapsed().as_secs_f64();
        let m = flow.measures().map_err(|e| {
            let face = match e {
                soapfilm_core::flow::MeasureError::Pinched { face }
                | soapfilm_core::flow::MeasureError::Collapsed { face, .. } => Some(face),
                _ => None,
            };
            solver_failure(job, e, &failed_run(&flow, job, last_area, face), &boundary)
        })?;
        let size_t = flow.boundary_size();
        let steps = flow.steps();
        let anderson_rejected = flow.anderson_rejected();
        let size = flow.boundary_size().to_f64();
        let tol = job.flow.tol;
        let h_face = checks::sample(mesh, size_t, true).map_err(exit::solver)?;
        if let Some(problem) = h_face.failure(&boundary, Some(&initial)) {
            return Err(exit::solver(anyhow!("{}: {problem}", job.model)));
        }
        let mut warnings = vec![];
        if !criterion_met {
            warnings.push(format!(
                "the run stopped at --max-steps {} before the criterion was met (max normal change {:.3e}, wanted at most {:.3e}): the surface is not converged",
                job.flow.max_steps,
                last_change.to_f64(),
                tol * size
            ));
        } else if let Some(s) = switched {
            warnings.push(format!(
                "the full update did not settle in {s} steps; the criterion was met only after switching to normal-only motion (a fallback): not counted as converged"
            ));
        }
        // The same input gives the same hash on every platform (checked in CI between
        // x86-64, 32-bit ARM and the Cortex-M4F).
        let hash = mesh.positions_hash();
        let seconds = start.elapsed().as_secs_f64();
        // The flow's steps alone: the checks and measures after it are `seconds`' rest.
        let step_seconds = (solve_seconds - setup_seconds) / f64::from(steps.max(1));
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
            "criterion": {
                "name": "max normal change <= tol x boundary size",
                "value": last_change.to_f64(),
                "threshold": tol * size,
                "met": criterion_met,
                "fallback": switched.map(|_| "normal-only"),
            },
            "warnings": warnings,
            "checks": h_face.json(&boundary),
            "normals": h_face.normals_point(),
            "max_abs_h": h_face.all.value,
            "max_abs_h_interior": h_face.interior.json(),
            "max_abs_h_at": h_face.all.at,
            "max_abs_h_interior_at": h_face.interior.at_json(),
            "initial_mesh": job.initial_mesh,
            "corners": crate::args::corners_json(&job.found_corners, &job.mesh),
            "extraordinary_vertices": {
                "interior": extraordinary.iter().filter(|e| !e.boundary).count(),
                "boundary": extraordinary.iter().filter(|e| e.boundary).count(),
            },
            "max_abs_h_interior_nearest_extraordinary":
                match h_face.interior.samples {
                    0 => serde_json::Value::Null,
                    _ => nearest_extraordinary(mesh, &extraordinary, h_face.interior.at),
                },
            "max_abs_h_by_distance": checks::PROFILE_DISTANCES
                .iter()
                .zip(h_face.by_distance)
                .map(|(c, h)| json!([c, h.json()]))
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
            soapfilm_io::output::write_surface_file(mesh, job.tessellate, out)?;
        }
        if let Some(out) = &job.control_mesh {
            soapfilm_io::output::write_control_file(mesh, out)?;
        }
        Ok(Outcome {
            summary,
            steps: std::mem::take(&mut progress.rows),
            extra,
        })
    })
}

/// A vertex of the initial mesh that is not regular: an interior one of valence other
/// than 6, or a boundary one (not a corner) on other than 3 faces.
struct Extraordinary {
    vertex: u32,
    valence: usize,
    boundary: bool,
}

fn extraordinary_vertices<T: Scalar>(mesh: &ControlMesh<'_, T>) -> Vec<Extraordinary> {
    (0..mesh.vertex_count() as u32)
        .filter_map(|v| {
            // Outgoing half-edges: one per face around the vertex.
            let faces = mesh.for_each_outgoing(v, |_, _| {});
            let boundary = mesh.is_boundary_vertex(v);
            // A boundary vertex on `f` faces has `f + 1` edges.
            let (regular, valence) = if boundary {
                let corner = mesh.tag(v) == soapfilm_core::VertexTag::Corner;
                (faces == 3 || corner, faces + 1)
            } else {
                (faces == 6, faces)
            };
            (!regular).then_some(Extraordinary {
                vertex: v,
                valence,
                boundary,
            })
        })
        .collect()
}

/// The extraordinary vertex of the initial mesh (where it is now: refinement keeps vertex
/// numbers) nearest `at`, the interior max |H|; `next_to` when it is within two edges
/// (the mean edge of the mesh solved) of it.
fn nearest_extraordinary<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    extraordinary: &[Extraordinary],
    at: [f64; 3],
) -> serde_json::Value {
    let pos = |v: u32| mesh.positions()[v as usize].map(|c| c.to_f64());
    let dist = |p: [f64; 3]| {
        ((p[0] - at[0]).powi(2) + (p[1] - at[1]).powi(2) + (p[2] - at[2]).powi(2)).sqrt()
    };
    let Some((e, d)) = extraordinary
        .iter()
        .map(|e| (e, dist(pos(e.vertex))))
        .min_by(|a, b| a.1.total_cmp(&b.1))
    else {
        return serde_json::Value::Null;
    };
    let (mut sum, mut edges) = (0.0, 0usize);
    for f in 0..mesh.face_count() {
        let t = mesh.face(f);
        for k in 0..3 {
            let (a, b) = (pos(t[k]), pos(t[(k + 1) % 3]));
            sum += ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            edges += 1;
        }
    }
    let mean_edge = sum / edges.max(1) as f64;
    json!({
        "vertex": e.vertex,
        "valence": e.valence,
        "boundary": e.boundary,
        "distance": d,
        "next_to": d <= 2.0 * mean_edge,
    })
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
