//! `soapfilm table`: the paper's Table 4.1 — for each of the nine models and each level,
//! our `max |H|` beside the paper's printed value, with steps and time.

use crate::solve::{self, Job};
use anyhow::{anyhow, Result};
use serde_json::json;
use soapfilm_core::flow::FlowOptions;
use soapfilm_models::initial;
use soapfilm_models::paper;

/// The table's default boundary control spacing: the catenoid's rings (radius 1) at 64
/// control points.
pub const DEFAULT_SPACING: f64 = 2.0 * std::f64::consts::PI / 64.0;

/// How the analytic models' boundaries are resolved (the data-file models have their own
/// control points).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Resolution {
    /// The same boundary control spacing for every analytic model: each gets
    /// [`paper::segments_for_spacing`] points per loop.
    Spacing(f64),
    /// The same number of boundary control points per loop for every analytic model.
    Segments(usize),
}

impl Resolution {
    /// `--segments` for model `name` (`None` for the data-file models).
    pub fn segments(self, name: &str) -> Result<Option<usize>> {
        if paper::boundary_loop_length(name).is_none() {
            return Ok(None);
        }
        match self {
            Resolution::Segments(n) => Ok(Some(n)),
            Resolution::Spacing(h) => {
                paper::segments_for_spacing(name, h)
                    .map(Some)
                    .ok_or_else(|| {
                        anyhow!(
                        "{name}: boundary spacing {h:e} gives no usable number of control points"
                    )
                    })
            }
        }
    }
}

/// Runs the table for `names` (all nine when empty) and levels `0..=max_level`; returns
/// the rows (as printed with `--json`).
pub fn run(
    names: &[String],
    max_level: u32,
    resolution: Resolution,
    flow: FlowOptions,
    coarse_to_fine: bool,
    json_out: bool,
) -> Result<Vec<serde_json::Value>> {
    let list: Vec<String> = if names.is_empty() {
        paper::NAMES.iter().map(|s| s.to_string()).collect()
    } else {
        names.to_vec()
    };
    eprintln!(
        "{:<18} {:>4} {:>2} {:>8} {:>6} {:>11} {:>11} {:>11} {:>10} {:>8} {:>9} {:>8} {:>9}",
        "model",
        "bnd",
        "k",
        "vertices",
        "steps",
        "max|H|",
        "interior",
        "paper",
        "distance",
        "seconds",
        "setup s",
        "ms/step",
        "core MiB"
    );
    let mut rows = vec![];
    for name in &list {
        let segments = resolution.segments(name).map_err(crate::exit::usage)?;
        for level in 0..=max_level {
            let m = paper::model(name, segments.unwrap_or(0)).map_err(crate::exit::usage)?;
            let init = initial::build(&m.file, m.kink_degrees(), name)?;
            let mut job = Job::new(name.clone(), init, m.exact);
            job.level = level;
            job.coarse_to_fine = coarse_to_fine;
            job.flow = flow;
            let s = solve::run::<f64>(&job, "f64")?;
            let paper = m.paper.get(level as usize).copied();
            let row = json!({
                "model": name,
                "segments": segments,
                "level": level,
                "control_vertices": s["control_vertices"],
                "steps": s["steps"],
                "converged": s["converged"],
                "max_abs_h": s["max_abs_h"],
                "max_abs_h_interior": s["max_abs_h_interior"],
                "max_abs_h_by_distance": s["max_abs_h_by_distance"],
                "paper_max_abs_h": paper,
                "max_distance": s.get("max_distance"),
                "area": s["area"],
                "seconds": s["seconds"],
                "seconds_per_step": s["seconds_per_step"],
                "setup_seconds": s["setup_seconds"],
                "core_bytes": s["core_bytes"],
            });
            if json_out {
                crate::jsonl::line(&row);
            }
            rows.push(row);
            let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
            eprintln!(
                "{:<18} {:>4} {:>2} {:>8} {:>6} {:>11.3e} {:>11.3e} {:>11.3e} {:>10} {:>8.2} {:>9.2} {:>8.1} {:>9.2}",
                name,
                segments.map_or_else(|| "-".into(), |n| n.to_string()),
                level,
                s["control_vertices"].to_string(),
                s["steps"].to_string(),
                f("max_abs_h"),
                f("max_abs_h_interior"),
                paper.unwrap_or(f64::NAN),
                s.get("max_distance")
                    .and_then(|d| d.as_f64())
                    .map(|d| format!("{d:.2e}"))
                    .unwrap_or_else(|| "-".into()),
                f("seconds"),
                f("setup_seconds"),
                1e3 * f("seconds_per_step"),
                f("core_bytes") / (1024.0 * 1024.0)
            );
        }
    }
    Ok(rows)
}
