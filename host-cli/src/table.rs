//! `soapfilm table`: the paper's Table 4.1 — for each of the nine models and each level,
//! our `max |H|` beside the paper's printed value, with steps and time.

use crate::initial;
use crate::models;
use crate::solve::{self, Job};
use anyhow::Result;
use serde_json::json;
use soapfilm_core::flow::FlowOptions;

/// Runs the table for `names` (all nine when empty) and levels `0..=max_level`; returns
/// the rows (as printed with `--json`).
pub fn run(
    names: &[String],
    max_level: u32,
    segments: usize,
    flow: FlowOptions,
    coarse_to_fine: bool,
    json_out: bool,
) -> Result<Vec<serde_json::Value>> {
    let list: Vec<String> = if names.is_empty() {
        models::NAMES.iter().map(|s| s.to_string()).collect()
    } else {
        names.to_vec()
    };
    eprintln!(
        "{:<18} {:>2} {:>8} {:>6} {:>11} {:>11} {:>11} {:>10} {:>8} {:>9} {:>8} {:>9}",
        "model",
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
        for level in 0..=max_level {
            let m = models::model(name, segments).map_err(crate::exit::usage)?;
            let init = initial::build(&m.file, 40.0, name)?;
            let job = Job {
                model: name.clone(),
                mesh: init.mesh,
                creases: vec![],
                corners: init.corners,
                corner_angles: init.corner_angles,
                concave_flatness: init.concave_flatness,
                level,
                coarse_to_fine,
                flow,
                tessellate: 0,
                output: None,
                control_mesh: None,
                json: false,
                quiet: true,
                exact: m.exact,
            };
            let s = solve::run::<f64>(&job, "f64")?;
            let paper = m.paper.get(level as usize).copied();
            let row = json!({
                "model": name,
                "level": level,
                "control_vertices": s["control_vertices"],
                "steps": s["steps"],
                "converged": s["converged"],
                "max_abs_h": s["max_abs_h"],
                "max_abs_h_interior": s["max_abs_h_interior"],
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
                "{:<18} {:>2} {:>8} {:>6} {:>11.3e} {:>11.3e} {:>11.3e} {:>10} {:>8.2} {:>9.2} {:>8.1} {:>9.2}",
                name,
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
