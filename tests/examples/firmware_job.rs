//! Runs exactly the firmware's job (a roof panel in f32) on the host and prints the same
//! pin rows and summary line, so CI can compare the bits with the run on the emulated
//! Cortex-M4F. Without a job file it runs the job compiled into the firmware (grid 6, or
//! `--grid N`); with a job file (the firmware's UART format) it runs that job.
//!
//! `--accuracy` prints instead how far the f32 result is from the same job and grid
//! solved in f64, and how far both are from a much finer f64 solve of the same boundary
//! (the job's control loop refined `--refine R` times, default 2: four times the squares
//! per side, the same limit boundary curve), relative to the boundary's size.
//!
//! `cargo run --release -p soapfilm-tests --example firmware_job [-- [--grid N] [--accuracy [--refine R]] [JOB_FILE]]`

use soapfilm_firmware_example::panel::pin_rows;
use soapfilm_firmware_example::RoofJob;
use soapfilm_tests::roof::{job_loop, max_gap, refine_loop, run_f32, solve_f64, OwnedClasses};

/// The firmware's default storage (`SOAPFILM_GRID`), for the job compiled in.
const FIRMWARE_GRID: usize = 6;
/// Largest grid a job file may ask for on the host.
const HOST_MAX_GRID: usize = 64;

fn fail(message: String, code: i32) -> ! {
    eprintln!("error: {message}");
    std::process::exit(code)
}

fn main() {
    let mut grid = FIRMWARE_GRID;
    let mut accuracy = false;
    let mut refine = 2u32;
    let mut file = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut number = |what: &str| -> usize {
            args.next()
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| fail(format!("{what} needs a whole number"), 2))
        };
        match a.as_str() {
            "--grid" => grid = number("--grid"),
            "--accuracy" => accuracy = true,
            "--refine" => refine = number("--refine") as u32,
            _ if file.is_none() && !a.starts_with("--") => file = Some(a),
            _ => fail(format!("unknown argument {a:?}"), 2),
        }
    }
    let job = match file {
        None => RoofJob::builtin(grid),
        Some(path) => {
            let text =
                std::fs::read_to_string(&path).unwrap_or_else(|e| fail(format!("{path}: {e}"), 2));
            RoofJob::parse(&text, HOST_MAX_GRID).unwrap_or_else(|e| fail(format!("{path}: {e}"), 2))
        }
    };
    let (summary, pins, positions) = run_f32(&job).unwrap_or_else(|e| fail(e.to_string(), 1));
    if !accuracy {
        for row in pin_rows(&job, &pins) {
            println!("{row}");
        }
        println!("{summary}");
        return;
    }
    let classes = OwnedClasses::<f64>::panels();
    let table = classes.table();
    let boundary = job_loop(&job);
    let same = solve_f64(&job, job.control_grid(), &boundary, &table)
        .unwrap_or_else(|e| fail(format!("f64 solve: {e}"), 1));
    let (mut g, mut fine_loop) = (job.control_grid(), boundary);
    for _ in 0..refine {
        (g, fine_loop) = refine_loop(g, &fine_loop);
    }
    let fine = solve_f64(&job, g, &fine_loop, &table)
        .unwrap_or_else(|e| fail(format!("fine f64 solve: {e}"), 1));
    let size = same.size;
    let f32_pins = pins.iter().map(|&z| f64::from(z));
    println!(
        "accuracy: grid {} control_vertices {} steps {} pins {}x{} size {size:.6} \
         f32_vs_f64_pins {:.3e} f32_vs_f64_control_points {:.3e} \
         f64_vs_fine_pins {:.3e} f32_vs_fine_pins {:.3e} fine_grid {} fine_steps {}",
        job.grid,
        summary.control_vertices,
        summary.steps,
        job.pins,
        job.pins,
        max_gap(f32_pins.clone(), same.pins.iter().copied()) / size,
        max_gap(
            positions.iter().map(|p| f64::from(p[2])),
            same.positions.iter().map(|p| p[2])
        ) / size,
        max_gap(same.pins.iter().copied(), fine.pins.iter().copied()) / size,
        max_gap(f32_pins, fine.pins.iter().copied()) / size,
        g.m,
        fine.steps,
    );
}
