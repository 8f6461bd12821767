//! Runs exactly the firmware's job (a roof panel in f32) on the host and prints the same
//! pin rows and summary line, so CI can compare the bits with the run on the emulated
//! Cortex-M4F. Without an argument it runs the job compiled into the firmware (grid 6);
//! with a job file (the firmware's UART format) it runs that job.
//!
//! `cargo run --release -p soapfilm-tests --example firmware_job [-- JOB_FILE]`

use soapfilm_core::tables::StencilWorkspace;
use soapfilm_firmware_example::job::MAX_PINS;
use soapfilm_firmware_example::panel::{
    flow_layout, panel_faces, panel_mesh_layout, panel_vertices, pin_rows, Quiet,
};
use soapfilm_firmware_example::{run_job, JobError, PanelBuffers, RoofJob};

/// The firmware's default storage (`SOAPFILM_GRID`), for the job compiled in.
const FIRMWARE_GRID: usize = 6;
/// Largest grid a job file may ask for on the host.
const HOST_MAX_GRID: usize = 64;

fn main() {
    let job = match std::env::args().nth(1) {
        None => RoofJob::builtin(FIRMWARE_GRID),
        Some(path) => {
            let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
                eprintln!("error: {path}: {e}");
                std::process::exit(2)
            });
            RoofJob::parse(&text, HOST_MAX_GRID).unwrap_or_else(|e| {
                eprintln!("error: {path}: {e}");
                std::process::exit(2)
            })
        }
    };
    let g = job.grid;
    let layout = panel_mesh_layout(g);
    let mut positions = vec![[0.0f32; 3]; panel_vertices(g)];
    let mut faces = vec![[0u32; 3]; panel_faces(g)];
    let mut mesh_words = vec![0u32; layout.words()];
    let mut mesh_bytes = vec![0u8; layout.bytes()];
    let mut mesh_scalars = vec![0.0f32; layout.scalars()];
    let mut workspace = Box::new(StencilWorkspace::<f32>::new());
    let mut pins = vec![0.0f32; MAX_PINS * MAX_PINS];
    // The flow arenas as the core counts them for this grid (the firmware's storage is
    // sized by the same count at build time).
    let arenas = flow_layout(
        &job,
        &mut PanelBuffers {
            positions: &mut positions,
            faces: &mut faces,
            mesh_words: &mut mesh_words,
            mesh_bytes: &mut mesh_bytes,
            mesh_scalars: &mut mesh_scalars,
            flow_words: &mut [],
            flow_scalars: &mut [],
            workspace: &mut workspace,
            pins: &mut pins,
        },
    )
    .unwrap_or_else(|e: JobError| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    let mut words = vec![0u32; arenas.words];
    let mut scalars = vec![0.0f32; arenas.scalars];
    let mut buffers = PanelBuffers {
        positions: &mut positions,
        faces: &mut faces,
        mesh_words: &mut mesh_words,
        mesh_bytes: &mut mesh_bytes,
        mesh_scalars: &mut mesh_scalars,
        flow_words: &mut words,
        flow_scalars: &mut scalars,
        workspace: &mut workspace,
        pins: &mut pins,
    };
    match run_job(&job, &mut buffers, &mut Quiet) {
        Ok(summary) => {
            for row in pin_rows(&job, &buffers.pins[..job.pins * job.pins]) {
                println!("{row}");
            }
            println!("{summary}");
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
