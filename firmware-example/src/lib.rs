//! The on-device program as a library: a roof-panel fabrication job (parsed from a tiny
//! text format or compiled in), solved by `soapfilm-core`'s panel pipeline in `f32` from
//! caller storage.
//!
//! The firmware binary (`src/main.rs`, feature `device`) runs it on a Cortex-M4F under
//! QEMU; the host runs exactly the same code (`tests/examples/firmware_job.rs` in the host
//! workspace) and prints the same summary and pin lines, which CI compares bit for bit.
#![no_std]
#![forbid(unsafe_code)]

pub mod job;
pub mod panel;

pub use job::{JobParseError, RoofJob};
pub use panel::{layout, run_job, JobError, PanelSummary, Phase, Progress, PINS};
