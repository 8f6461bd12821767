//! The firmware: boots on a Cortex-M4F (QEMU mps2-an386), solves a roof panel with the
//! core in f32 from static storage, prints the result over semihosting and exits with it.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use soapfilm_core::tables::StencilWorkspace;
use soapfilm_firmware_example::{solve_panel, PanelStorage};

/// Flow arenas, sized for the panel with room to spare (checked by the core at run time).
const WORDS: usize = 8 * 1024;
const SCALARS: usize = 36 * 1024;

#[entry]
fn main() -> ! {
    let storage = cortex_m::singleton!(: PanelStorage = PanelStorage::new()).unwrap();
    let words = cortex_m::singleton!(: [u32; WORDS] = [0; WORDS]).unwrap();
    let scalars = cortex_m::singleton!(: [f32; SCALARS] = [0.0; SCALARS]).unwrap();
    let ws = cortex_m::singleton!(: StencilWorkspace<f32> = StencilWorkspace::new()).unwrap();
    hprintln!(
        "soapfilm firmware: solving a {0}x{0} roof panel in f32",
        soapfilm_firmware_example::N
    );
    let result = solve_panel(storage, 0.3, words, scalars, ws, |step, change, area| {
        hprintln!("step {} normal change {:e} area {}", step, change, area);
    });
    match result {
        Ok(s) => {
            hprintln!(
                "summary: control_vertices {} steps {} converged {} max_abs_h {} area {} centre_height {} hash {:016x} arena_words {} arena_scalars {}",
                s.control_vertices, s.steps, s.converged, s.max_abs_h, s.area, s.centre_height, s.hash, s.arena.0, s.arena.1
            );
            debug::exit(if s.converged {
                debug::EXIT_SUCCESS
            } else {
                debug::EXIT_FAILURE
            });
        }
        Err(e) => {
            hprintln!("error: {:?}", e);
            debug::exit(debug::EXIT_FAILURE);
        }
    }
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
