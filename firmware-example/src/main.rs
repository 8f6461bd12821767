//! The firmware: boots on a Cortex-M4F (QEMU mps2-an386), takes a roof-panel job (compiled
//! in, or over UART0 when started with the argument `uart`), solves it in f32 from static
//! storage, prints the pin bed and a summary over defmt and exits with its status.
//!
//! The largest grid is fixed at build time by `SOAPFILM_GRID` (default 6); a UART job may
//! ask for any grid up to it. Exit status: 0 done, 1 job failed, 2 job rejected, 101 panic.
#![no_std]
#![no_main]

mod device;

use cortex_m_rt::entry;
use soapfilm_core::tables::StencilWorkspace;
use soapfilm_firmware_example::job::MAX_JOB_BYTES;
use soapfilm_firmware_example::panel::{pin_rows, PanelStorage, Phase, Progress};
use soapfilm_firmware_example::{panel_storage, run_job, RoofJob};

use defmt_semihosting as _;

include!(concat!(env!("OUT_DIR"), "/grid.rs"));

defmt::timestamp!("{=u64}", device::instructions());

/// Stack below the caller's frame painted again before each phase (enough for any job).
const PHASE_STACK_WINDOW: usize = 192 * 1024;

/// Reports each phase with the instructions it took and its stack peak.
struct Budget {
    last: u64,
    window: device::StackWindow,
    tables: u64,
    steps: u64,
    job: u64,
    /// Stack peaks: mesh, tables, steps, measures, pins.
    stacks: [usize; 5],
    peak: usize,
}

impl Progress for Budget {
    fn done(&mut self, phase: &Phase) {
        let spent = device::instructions() - self.last;
        let stack = self.window.peak();
        self.job += spent;
        self.peak = self.peak.max(stack);
        let slot = match phase {
            Phase::Mesh => 0,
            Phase::Tables => 1,
            Phase::Step(_) => 2,
            Phase::Measures => 3,
            Phase::Pins => 4,
        };
        self.stacks[slot] = self.stacks[slot].max(stack);
        match phase {
            Phase::Mesh => defmt::println!(
                "mesh built: {=u64} instructions, stack {=usize} bytes",
                spent,
                stack
            ),
            Phase::Tables => {
                self.tables = spent;
                defmt::println!(
                    "tables built: {=u64} instructions, stack {=usize} bytes",
                    spent,
                    stack
                )
            }
            Phase::Step(r) => {
                self.steps += spent;
                defmt::println!(
                    "step {=u32}: normal change {=f32} area {=f32} cg {=u32}: {=u64} instructions, stack {=usize} bytes",
                    r.step,
                    r.max_normal_change,
                    r.area,
                    r.cg_iterations,
                    spent,
                    stack
                )
            }
            Phase::Measures => defmt::println!(
                "measures: {=u64} instructions, stack {=usize} bytes",
                spent,
                stack
            ),
            Phase::Pins => defmt::println!(
                "pins sampled: {=u64} instructions, stack {=usize} bytes",
                spent,
                stack
            ),
        }
        // Painting and logging are not the job's: the next phase's count starts here.
        self.window = device::StackWindow::paint(PHASE_STACK_WINDOW);
        self.last = device::instructions();
    }
}

type Storage = panel_storage!(GRID);

#[entry]
fn main() -> ! {
    // cortex-m-rt turns these into `&'static mut` (zero-initialized in .bss, no copy).
    static mut STORAGE: Storage = PanelStorage::new();
    static mut JOB_TEXT: [u8; MAX_JOB_BYTES] = [0; MAX_JOB_BYTES];
    let workspace = cortex_m::singleton!(: StencilWorkspace<f32> = StencilWorkspace::new())
        .expect("the workspace is taken once");
    let peripherals = cortex_m::Peripherals::take().expect("the peripherals are taken once");
    device::start_clock(peripherals.SYST);

    let job = if device::has_arg("uart") {
        let text = match device::receive_job(JOB_TEXT) {
            Ok(t) => t,
            Err(e) => reject(device::line(e)),
        };
        match RoofJob::parse(text, GRID) {
            Ok(j) => j,
            Err(e) => reject(device::line(e)),
        }
    } else {
        RoofJob::builtin(GRID)
    };
    defmt::println!(
        "soapfilm firmware: roof panel grid {=usize} ({=usize} control vertices), storage for grid {=usize}",
        job.grid,
        job.control_vertices(),
        GRID
    );
    // The deepest the stack went before the job (from the paint at reset), and the depth
    // at which the job starts.
    let boot_stack = device::stack_high_water();
    defmt::println!(
        "stack before the job: peak {=usize} bytes, depth at the job {=usize} bytes",
        boot_stack,
        device::stack_depth()
    );
    let window = device::StackWindow::paint(PHASE_STACK_WINDOW);
    let mut budget = Budget {
        last: device::instructions(),
        window,
        tables: 0,
        steps: 0,
        job: 0,
        stacks: [0; 5],
        peak: boot_stack,
    };
    let mut buffers = STORAGE.buffers(workspace);
    let result = run_job(&job, &mut buffers, &mut budget);
    // The whole job's instructions: its phases, less the painting and logging between.
    let total = budget.job;
    // With RAM cut to a budget (SOAPFILM_RAM_KIB), a stack that reached its bottom has
    // run into the static storage: the result cannot be trusted.
    if budget.peak >= device::stack_size() {
        defmt::println!(
            "error: stack overflow: the job's stack reached the bottom of the {=usize} bytes left after {=usize} bytes of static RAM",
            device::stack_size(),
            device::static_ram()
        );
        device::exit(1)
    }
    match result {
        Ok(summary) => {
            let heights = &buffers.pins[..job.pins * job.pins];
            for row in pin_rows(&job, heights) {
                defmt::println!("{=str}", device::line(row).as_str());
            }
            defmt::println!("{=str}", device::line(summary).as_str());
            let (ram, stack) = (device::static_ram(), budget.peak);
            defmt::println!(
                "budget: grid {=usize} control_vertices {=usize} ram_static {=usize} stack_peak {=usize} ram_total {=usize} flash {=usize} instructions_tables {=u64} instructions_steps {=u64} instructions_job {=u64}",
                job.grid,
                summary.control_vertices,
                ram,
                stack,
                ram + stack,
                device::flash_used(),
                budget.tables,
                budget.steps,
                total
            );
            let [mesh, tables, step, measures, pins] = budget.stacks;
            defmt::println!(
                "stack peaks: mesh {=usize} tables {=usize} step {=usize} measures {=usize} pins {=usize}",
                mesh,
                tables,
                step,
                measures,
                pins
            );
            // Debug, so the line follows the core's counts whatever they are.
            defmt::println!("layout: {}", defmt::Debug2Format(&summary.layout));
            device::exit(0)
        }
        Err(e) => {
            defmt::println!("error: {=str}", device::line(e).as_str());
            device::exit(1)
        }
    }
}

/// Ends a run whose job was rejected.
fn reject(message: device::Line) -> ! {
    defmt::println!("error: {=str}", message.as_str());
    device::exit(2)
}
