//! Per-step reporting of a flow run: JSON Lines records on stdout (`--json`), a progress
//! bar on a terminal (indicatif) or one text line per step on stderr otherwise; the rows.
//!
//! The bar is drawn only on a terminal, and only once a run has lasted
//! [`BAR_AFTER`]: short runs print nothing per step there. When stderr is not a terminal
//! (logs, CI, pipes) each step is one line. `--quiet` drops all human text; JSON records
//! still go to stdout.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;
use soapfilm_core::flow::StepReport;
use soapfilm_core::Scalar;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// How long a run goes before its progress bar appears.
pub const BAR_AFTER: Duration = Duration::from_millis(500);

/// One step of the flow, in `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRow {
    /// Step number (1-based).
    pub step: u32,
    /// Largest control-point change.
    pub max_change: f64,
    /// Largest change along the limit normals.
    pub max_normal_change: f64,
    /// Area of the limit surface before the step.
    pub area: f64,
    /// Conjugate-gradient iterations.
    pub cg_iterations: u32,
}

/// The reporter of one run; keeps every step's row.
pub struct Progress {
    json: bool,
    /// Text lines on stderr (not a terminal, not quiet).
    lines: bool,
    /// The bar (a terminal, not quiet), hidden until [`BAR_AFTER`].
    bar: Option<ProgressBar>,
    start: Instant,
    /// The steps so far.
    pub rows: Vec<StepRow>,
}

impl Progress {
    /// A reporter for a run of at most `max_steps` steps.
    pub fn new(max_steps: u32, json: bool, quiet: bool) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = (!quiet && terminal).then(|| {
            let b = ProgressBar::with_draw_target(
                Some(u64::from(max_steps)),
                ProgressDrawTarget::hidden(),
            );
            let style = ProgressStyle::with_template(
                "{spinner} step {pos:>4}/{len} [{bar:30}] {msg} ({elapsed})",
            )
            .expect("valid template")
            .progress_chars("=> ");
            b.set_style(style);
            b
        });
        Progress {
            json,
            lines: !quiet && !terminal,
            bar,
            start: Instant::now(),
            rows: vec![],
        }
    }

    /// Reports one step.
    pub fn step<T: Scalar>(&mut self, r: &StepReport<T>) {
        let row = StepRow {
            step: r.step,
            max_change: r.max_change.to_f64(),
            max_normal_change: r.max_normal_change.to_f64(),
            area: r.area.to_f64(),
            cg_iterations: r.cg_iterations,
        };
        self.rows.push(row);
        if self.json {
            crate::jsonl::line(json!({"step": row.step, "max_change": row.max_change,
                   "max_normal_change": row.max_normal_change,
                   "area": row.area, "cg_iterations": row.cg_iterations}));
        }
        if self.lines {
            eprintln!(
                "step {:>4}  change {:.3e}  normal {:.3e}  area {:.10}  cg {}",
                row.step, row.max_change, row.max_normal_change, row.area, row.cg_iterations
            );
        }
        if let Some(b) = &self.bar {
            if b.is_hidden() && self.start.elapsed() >= BAR_AFTER {
                b.set_draw_target(ProgressDrawTarget::stderr());
            }
            b.set_message(format!(
                "normal change {:.2e}  area {:.6}",
                row.max_normal_change, row.area
            ));
            b.set_position(u64::from(row.step));
        }
    }

    /// Removes the bar (the run is over).
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        // Also on an error: never leave a half-drawn bar above the error line.
        self.finish();
    }
}
