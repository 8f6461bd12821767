//! What `solve`, `example` and `compare` do around a run: the summary (JSON on stdout or
//! text on stderr), the `--preview` picture, the `--plot` of the convergence, and the
//! comparison of the same job run in `f32` and in `f64` (`--compare`, `soapfilm compare`).
//!
//! The comparison runs the job in both precisions from the same `f64` input (the input
//! rounded to `f32` for the `f32` run) and reports the largest difference of the final
//! control points and of the limit surfaces at the seven degree-5 quadrature points of
//! every control face (both meshes have the same topology, so the samples correspond),
//! absolute and relative to the boundary's size (the `f64` run's), with each run's steps
//! and convergence: what decides whether a device's `f32` result can be trusted.

use crate::solve::{self, Job, Outcome, Precision};
use anyhow::{anyhow, bail, Result};
use serde_json::{json, Value};
use soapfilm_core::mesh::ControlMesh;
use soapfilm_core::quadrature::RULE7;
use soapfilm_core::{evaluate, Scalar};
use std::fmt::Display;
use std::path::{Path, PathBuf};

/// The options around a run.
pub struct Extras {
    /// Input files (outputs must not overwrite them).
    pub inputs: Vec<PathBuf>,
    /// Write a preview picture here (PNG).
    pub preview: Option<PathBuf>,
    /// Size of the preview, pixels.
    pub preview_size: (u32, u32),
    /// Write the convergence plot here (SVG or PNG).
    pub plot: Option<PathBuf>,
    /// Run the job in the other precision too and compare.
    pub compare: bool,
    /// Report only the comparison (the `compare` command): no per-step records and no
    /// run summary.
    pub compare_only: bool,
    /// No human text.
    pub quiet: bool,
}

/// Differences between two solved meshes of the same topology.
#[derive(Clone, Copy, Debug, Default)]
struct Differences {
    /// Control points compared.
    control_count: usize,
    /// Largest control-point difference, and the vertex.
    control: (f64, usize),
    /// Limit-surface sample points compared.
    samples: usize,
    /// Largest difference of the limit points at the same parameters.
    same_parameter: f64,
    /// Largest distance of a sample of `a`'s limit surface to `b`'s.
    distance: f64,
}

fn len3(d: [f64; 3]) -> f64 {
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}
fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The distance from `p` to `b`'s limit surface near face `f`: Gauss-Newton on `f` from
/// `(u, v)`, and, when the nearest point seems to lie beyond `f`'s edges (the runs slid
/// tangentially by different amounts), on every face around `f`'s corners too. The
/// smallest distance to an evaluated point is returned: an upper bound of the true one,
/// equal to it when the nearest point lies on one of those faces.
fn distance_near<B: Scalar>(
    b: &ControlMesh<'_, B>,
    f: usize,
    uv: (f64, f64),
    p: [f64; 3],
) -> Result<f64> {
    let (mut d, on_edge) = distance_to(b, f, uv, p)?;
    if on_edge {
        for c in b.face(f) {
            let mut faces = vec![];
            b.for_each_outgoing(c, |_, h| faces.push(h as usize / 3));
            for g in faces.into_iter().filter(|&g| g != f) {
                d = d.min(distance_to(b, g, (1.0 / 3.0, 1.0 / 3.0), p)?.0);
            }
        }
    }
    Ok(d)
}

/// Gauss-Newton for the nearest point to `p` on face `f` of `b`, from `(u, v)`, kept
/// inside the face: the smallest distance met, and whether the search ended at the
/// face's edge.
fn distance_to<B: Scalar>(
    b: &ControlMesh<'_, B>,
    f: usize,
    (mut u, mut v): (f64, f64),
    p: [f64; 3],
) -> Result<(f64, bool)> {
    let f64p = |q: [B; 3]| q.map(|c| c.to_f64());
    let mut d = f64::INFINITY;
    for _ in 0..4 {
        let lp =
            evaluate(b, f, B::from_f64(u), B::from_f64(v)).map_err(|e| anyhow!("face {f}: {e}"))?;
        let (q, su, sv) = (f64p(lp.position), f64p(lp.du), f64p(lp.dv));
        let r = sub3(p, q);
        // Every point of the surface bounds the distance from above: keep the best.
        d = d.min(len3(r));
        // Normal equations of r ~ su du + sv dv.
        let (g11, g12, g22) = (dot3(su, su), dot3(su, sv), dot3(sv, sv));
        let det = g11 * g22 - g12 * g12;
        if det <= 0.0 || !det.is_finite() {
            break;
        }
        let (r1, r2) = (dot3(r, su), dot3(r, sv));
        let du = (g22 * r1 - g12 * r2) / det;
        let dv = (g11 * r2 - g12 * r1) / det;
        // Kept inside the face, with a margin that survives rounding to `B`.
        const INSIDE: f64 = 1.0 - 1e-6;
        let (nu, nv) = ((u + du).max(0.0), (v + dv).max(0.0));
        let s = nu + nv;
        let (nu, nv) = if s > INSIDE {
            (nu * INSIDE / s, nv * INSIDE / s)
        } else {
            (nu, nv)
        };
        if (nu - u).abs() < 1e-15 && (nv - v).abs() < 1e-15 {
            break;
        }
        (u, v) = (nu, nv);
    }
    let edge = 1e-3;
    Ok((d, u < edge || v < edge || u + v > 1.0 - edge))
}

/// Compares two solved meshes of the same topology: control points, and the limit
/// surfaces at the seven degree-5 quadrature points of every control face (at the same
/// parameters, and as the distance from `a`'s points to `b`'s surface).
fn differences<A: Scalar, B: Scalar>(
    a: &ControlMesh<'_, A>,
    b: &ControlMesh<'_, B>,
) -> Result<Differences> {
    if a.vertex_count() != b.vertex_count() || a.face_count() != b.face_count() {
        bail!("compare: the two runs have different meshes");
    }
    let mut d = Differences {
        control_count: a.vertex_count(),
        samples: RULE7.len() * a.face_count(),
        ..Default::default()
    };
    // NaN counts as the largest difference.
    let worse = |x: f64, than: f64| x.is_nan() || x > than;
    let fix = |x: f64| if x.is_nan() { f64::INFINITY } else { x };
    for (i, (p, q)) in a.positions().iter().zip(b.positions()).enumerate() {
        let e = len3(sub3(p.map(|c| c.to_f64()), q.map(|c| c.to_f64())));
        if worse(e, d.control.0) {
            d.control = (fix(e), i);
        }
    }
    for f in 0..a.face_count() {
        for (w, _) in RULE7 {
            let (u, v) = (w[1], w[2]);
            let pa = evaluate(a, f, A::from_f64(u), A::from_f64(v))
                .map_err(|e| anyhow!("face {f}: {e}"))?
                .position
                .map(|c| c.to_f64());
            let pb = evaluate(b, f, B::from_f64(u), B::from_f64(v))
                .map_err(|e| anyhow!("face {f}: {e}"))?
                .position
                .map(|c| c.to_f64());
            let e = len3(sub3(pa, pb));
            if worse(e, d.same_parameter) {
                d.same_parameter = fix(e);
            }
            let g = distance_near(b, f, (u, v), pa)?;
            if worse(g, d.distance) {
                d.distance = fix(g);
            }
        }
    }
    Ok(d)
}

/// Runs `job` in `T`; writes the preview; with `compare`, runs the job in the other
/// precision inside (both meshes alive) and compares them.
fn run_in<T: Scalar + Display>(
    job: &Job,
    precision: Precision,
    preview: Option<(&Path, (u32, u32))>,
    compare: Option<&Job>,
) -> Result<Outcome<Option<(Value, Differences)>>> {
    solve::run_with::<T, _>(job, name(precision), |mesh| {
        // The comparison first: if the other run fails, no picture is written.
        let Some(other_job) = compare else {
            if let Some((path, size)) = preview {
                crate::preview::write_preview(mesh, path, size)?;
            }
            return Ok(None);
        };
        let other = opposite(precision);
        let run = |o: Precision| match o {
            Precision::F64 => solve::run_with::<f64, _>(other_job, "f64", |m| differences(m, mesh)),
            Precision::F32 => solve::run_with::<f32, _>(other_job, "f32", |m| differences(m, mesh)),
        };
        // The context keeps the failure's class (and so the exit code).
        let second = run(other)
            .map_err(|e| e.context(format!("compare: the {} run failed", name(other))))?;
        if let Some((path, size)) = preview {
            crate::preview::write_preview(mesh, path, size)?;
        }
        Ok(Some((second.summary, second.extra)))
    })
}

fn run_precision(
    job: &Job,
    precision: Precision,
    preview: Option<(&Path, (u32, u32))>,
    compare: Option<&Job>,
) -> Result<Outcome<Option<(Value, Differences)>>> {
    match precision {
        Precision::F64 => run_in::<f64>(job, precision, preview, compare),
        Precision::F32 => run_in::<f32>(job, precision, preview, compare),
    }
}

fn opposite(p: Precision) -> Precision {
    match p {
        Precision::F64 => Precision::F32,
        Precision::F32 => Precision::F64,
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Checks the picture outputs before anything runs.
fn check_outputs(ex: &Extras) -> Result<()> {
    let outs: Vec<&Path> = ex
        .preview
        .iter()
        .chain(ex.plot.iter())
        .map(|p| p.as_path())
        .collect();
    if let Some(p) = &ex.preview {
        crate::preview::check_path(p)?;
    }
    if let Some(p) = &ex.plot {
        crate::plot::check_path(p)?;
    }
    for o in &outs {
        if let Some(i) = ex.inputs.iter().find(|i| same_file(i, o)) {
            bail!(
                "{}: output would overwrite the input file {}",
                o.display(),
                i.display()
            );
        }
    }
    if outs.len() == 2 && same_file(outs[0], outs[1]) {
        bail!(
            "{}: --preview and --plot name the same file",
            outs[0].display()
        );
    }
    Ok(())
}

fn run_stats(s: &Value) -> Value {
    json!({
        "steps": s["steps"],
        "converged": s["converged"],
        "last_normal_change": s["last_normal_change"],
        "area": s["area"],
        "max_abs_h_interior": s["max_abs_h_interior"],
        "positions_hash": s["positions_hash"],
    })
}

/// The comparison record of an `f32` and an `f64` run of the same job (`d` from the
/// `f32` mesh to the `f64` one).
fn comparison(job: &Job, s32: &Value, s64: &Value, d: &Differences) -> Value {
    let size = s64["boundary_size"].as_f64().unwrap_or(f64::NAN);
    let rel = |x: f64| if size > 0.0 { x / size } else { f64::NAN };
    json!({
        "comparison": "f32 vs f64",
        "model": job.model,
        "level": job.level,
        "boundary_size": size,
        "control_points": {
            "count": d.control_count,
            "max_difference": d.control.0,
            "relative_difference": rel(d.control.0),
            "worst_vertex": d.control.1,
        },
        "limit_surface": {
            "samples": d.samples,
            "max_difference": d.same_parameter,
            "relative_difference": rel(d.same_parameter),
            "max_distance": d.distance,
            "relative_distance": rel(d.distance),
        },
        "f32": run_stats(s32),
        "f64": run_stats(s64),
        "f32_converged": s32["converged"].as_bool().unwrap_or(false),
    })
}

/// The comparison in words (stderr).
fn comparison_text(c: &Value) -> String {
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let conv = |r: &Value| {
        if r["converged"].as_bool() == Some(true) {
            "converged".to_string()
        } else {
            format!(
                "NOT converged, last normal change {:.2e}",
                f(&r["last_normal_change"])
            )
        }
    };
    let mut s = format!(
        "f32 against f64: {} at level {}, {} control points, boundary size {:.4}\n",
        c["model"].as_str().unwrap_or("?"),
        c["level"],
        c["control_points"]["count"],
        f(&c["boundary_size"])
    );
    s += &format!(
        "  control points: largest difference {:.3e} ({:.3e} of the boundary's size), at vertex {}\n",
        f(&c["control_points"]["max_difference"]),
        f(&c["control_points"]["relative_difference"]),
        c["control_points"]["worst_vertex"]
    );
    s += &format!(
        "  limit surface:  largest difference {:.3e} ({:.3e} of the boundary's size) at the same parameters, over {} points\n",
        f(&c["limit_surface"]["max_difference"]),
        f(&c["limit_surface"]["relative_difference"]),
        c["limit_surface"]["samples"]
    );
    s += &format!(
        "                  largest distance between the surfaces {:.3e} ({:.3e} of the boundary's size)\n",
        f(&c["limit_surface"]["max_distance"]),
        f(&c["limit_surface"]["relative_distance"])
    );
    s += &format!(
        "  f32: {} steps, {}; area {:.10}, max |H| (interior) {:.4e}\n",
        c["f32"]["steps"],
        conv(&c["f32"]),
        f(&c["f32"]["area"]),
        f(&c["f32"]["max_abs_h_interior"])
    );
    s += &format!(
        "  f64: {} steps, {}; area {:.10}, max |H| (interior) {:.4e}",
        c["f64"]["steps"],
        conv(&c["f64"]),
        f(&c["f64"]["area"]),
        f(&c["f64"]["max_abs_h_interior"])
    );
    if c["f32_converged"].as_bool() != Some(true) {
        s += "\n  warning: the f32 run did not converge: do not trust the f32 result";
    }
    s
}

/// Runs `job` in `precision` with the extras: summary, preview, plot, comparison.
pub fn run_job(mut job: Job, precision: Precision, ex: &Extras) -> Result<()> {
    check_outputs(ex).map_err(crate::exit::usage)?;
    let json_out = job.json;
    if ex.compare_only {
        // Only the comparison is reported: no per-step records or text.
        job.json = false;
        job.quiet = true;
    }
    job.quiet |= ex.quiet;
    let preview = ex.preview.as_deref().map(|p| (p, ex.preview_size));
    // The other precision's job: the same, without files and per-step output.
    let other_job = ex.compare.then(|| job.quiet_copy());
    let main = run_precision(&job, precision, preview, other_job.as_ref())?;
    if !ex.compare_only && json_out {
        crate::jsonl::line(&main.summary);
    }
    if let Some(path) = &ex.plot {
        let s = &main.summary;
        let size = s["boundary_size"].as_f64().unwrap_or(0.0);
        let title = format!(
            "{}: level {}, {}, {} steps{}",
            job.model,
            job.level,
            s["precision"].as_str().unwrap_or(""),
            s["steps"],
            if s["converged"].as_bool() == Some(true) {
                ""
            } else {
                " (not converged)"
            }
        );
        crate::plot::convergence(path, &title, &main.steps, job.flow.tol * size)?;
    }
    if !ex.quiet {
        // The comparison's own text says whether each run converged.
        if !ex.compare_only {
            if !json_out {
                eprintln!("{}", summary_text(&job, &main.summary, ex));
            }
            for w in main.summary["warnings"].as_array().into_iter().flatten() {
                eprintln!(
                    "soapfilm: warning: {}: {}",
                    job.model,
                    w.as_str().unwrap_or("")
                );
            }
        }
        for n in &job.notes {
            eprintln!("{n}");
        }
    }
    if let Some((other_summary, d)) = &main.extra {
        let c = match precision {
            Precision::F64 => comparison(&job, other_summary, &main.summary, d),
            Precision::F32 => comparison(&job, &main.summary, other_summary, d),
        };
        if json_out {
            crate::jsonl::line(&c);
        } else if !ex.quiet {
            eprintln!("{}", comparison_text(&c));
        }
    }
    Ok(())
}

/// The summary for a person: area, steps, whether it converged and by what criterion,
/// max |H| over the whole surface and the interior and where, the checks, which way the
/// normals point and the files written (`--json` gives every figure).
fn summary_text(job: &Job, s: &Value, ex: &Extras) -> String {
    let at = |v: &Value| match v
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect::<Vec<_>>())
    {
        Some(p) if p.len() == 3 => format!(" at ({:.4}, {:.4}, {:.4})", p[0], p[1], p[2]),
        _ => String::new(),
    };
    let num = |v: &Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.4e}"));
    let c = &s["criterion"];
    let converged = if s["converged"].as_bool() == Some(true) {
        "converged".to_string()
    } else if c["met"].as_bool() == Some(true) {
        "NOT converged (criterion met only after the normal-only fallback)".to_string()
    } else {
        "NOT converged (stopped at --max-steps)".to_string()
    };
    let k = &s["checks"];
    let mut text = format!(
        "soapfilm: {}: area {:.10}, {} steps, {converged}: {} {} (at most {})\n",
        job.model,
        s["area"].as_f64().unwrap_or(f64::NAN),
        s["steps"],
        c["name"].as_str().unwrap_or(""),
        num(&c["value"]),
        num(&c["threshold"]),
    );
    text += &format!(
        "  max |H| {}{}; interior {}{}\n",
        num(&s["max_abs_h"]),
        at(&s["max_abs_h_at"]),
        num(&s["max_abs_h_interior"]),
        at(&s["max_abs_h_interior_at"]),
    );
    let angle = k["min_neighbour_normal_cos"]
        .as_f64()
        .map_or(f64::NAN, |c| c.clamp(-1.0, 1.0).acos().to_degrees());
    text += &format!(
        "  checks passed: no folds (neighbouring normals at most {angle:.0} degrees apart), no degenerate samples, |H| x size {:.1} away from corners (limit {:.0})\n",
        k["max_abs_h_off_corners_times_size"].as_f64().unwrap_or(f64::NAN),
        k["blow_up_limit"].as_f64().unwrap_or(f64::NAN),
    );
    text += &format!(
        "  normals point {} (--flip reverses them)",
        s["normals"].as_str().unwrap_or("?")
    );
    let files: Vec<String> = [
        (job.output.as_deref(), "surface"),
        (job.control_mesh.as_deref(), "control mesh"),
        (ex.preview.as_deref(), "preview"),
        (ex.plot.as_deref(), "convergence plot"),
    ]
    .iter()
    .filter_map(|(p, what)| p.map(|p| format!("{} ({what})", p.display())))
    .collect();
    text += &if files.is_empty() {
        "\n  no files written (-o FILE writes the surface)".to_string()
    } else {
        format!("\n  wrote {}", files.join(", "))
    };
    text
}

fn name(p: Precision) -> &'static str {
    match p {
        Precision::F64 => "f64",
        Precision::F32 => "f32",
    }
}

/// Writes `soapfilm table --plot`: max |H| (interior) per level for each model of `rows`
/// (the table's rows), beside the paper's Table 4.1 values.
pub fn table_plot(path: &Path, rows: &[Value]) -> Result<()> {
    let mut series: Vec<crate::plot::TableSeries> = vec![];
    for r in rows {
        let model = r["model"].as_str().unwrap_or("?").to_string();
        let level = r["level"].as_u64().unwrap_or(0) as u32;
        let h = r["max_abs_h_interior"].as_f64().unwrap_or(f64::NAN);
        match series.iter_mut().find(|s| s.model == model) {
            Some(s) => s.ours.push((level, h)),
            None => {
                let paper = soapfilm_models::paper::model(&model, 16)?.paper.to_vec();
                series.push(crate::plot::TableSeries {
                    model,
                    ours: vec![(level, h)],
                    paper,
                });
            }
        }
    }
    crate::plot::table(path, &series)
}
