//! The firmware's job parser, as the device calls it on the UART's bytes (UTF-8 text, at
//! most `MAX_JOB_BYTES`; the device refuses other bytes before parsing). The first byte:
//! the storage's largest grid. Contract: `Ok` with a job inside the limits (every
//! boundary point computable), or an error with its line.
#![no_main]

use libfuzzer_sys::fuzz_target;
use soapfilm_firmware_example::job::{MAX_HEIGHT, MAX_PINS, MIN_GRID};
use soapfilm_firmware_example::RoofJob;

fuzz_target!(|data: &[u8]| {
    let Some((&max_grid, rest)) = data.split_first() else {
        return;
    };
    let max_grid = usize::from(max_grid);
    let Ok(text) = core::str::from_utf8(rest) else {
        return;
    };
    let lines = text.lines().count() as u32;
    match RoofJob::parse(text, max_grid) {
        Ok(job) => {
            assert!((MIN_GRID..=max_grid).contains(&job.grid));
            assert!((1..=MAX_PINS).contains(&job.pins));
            assert!(job.size.iter().all(|&s| s > 0.0 && s.is_finite()));
            assert!(job.corners.iter().all(|&h| h.abs() <= MAX_HEIGHT));
            assert!(job.sag.abs() <= MAX_HEIGHT);
            for k in 0..job.control_grid().boundary_points() {
                let _ = job.boundary_point(k);
            }
        }
        Err(e) => assert!(e.line <= lines, "line {} of {lines}", e.line),
    }
});
