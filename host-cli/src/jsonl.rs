//! JSON Lines on stdout: every machine-readable line goes through [`line()`], which stops
//! writing, quietly, once the reader has gone away (`soapfilm ... --json | head`).
//! The job itself runs on and writes its files; only the rest of stdout is dropped.

use std::fmt::Display;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static CLOSED: AtomicBool = AtomicBool::new(false);

/// Writes `value` and a newline to stdout, unless stdout has been closed.
pub fn line(value: impl Display) {
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    if writeln!(out, "{value}").and_then(|()| out.flush()).is_err() {
        CLOSED.store(true, Ordering::Relaxed);
    }
}
