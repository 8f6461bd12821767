//! Runs exactly the firmware's job (the roof panel, f32) on the host and prints the same
//! summary line, so CI can compare the bits with the run on the emulated Cortex-M4F.

use soapfilm_core::tables::StencilWorkspace;
use soapfilm_firmware_example::{solve_panel, PanelStorage};

fn main() {
    let mut storage = Box::new(PanelStorage::new());
    let mut words = vec![0u32; 8 * 1024];
    let mut scalars = vec![0.0f32; 36 * 1024];
    let mut ws = Box::new(StencilWorkspace::<f32>::new());
    match solve_panel(&mut storage, 0.3, &mut words, &mut scalars, &mut ws, |_, _, _| {}) {
        Ok(s) => println!(
            "summary: control_vertices {} steps {} converged {} max_abs_h {} area {} centre_height {} hash {:016x} arena_words {} arena_scalars {}",
            s.control_vertices, s.steps, s.converged, s.max_abs_h, s.area, s.centre_height, s.hash, s.arena.0, s.arena.1
        ),
        Err(e) => {
            eprintln!("error: {e:?}");
            std::process::exit(1);
        }
    }
}
