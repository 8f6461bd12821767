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
use soapfilm_core::panel::{PanelLayout, PanelStorage};
use soapfilm_firmware_example::job::MAX_JOB_BYTES;
use soapfilm_firmware_example::panel::{pin_rows, Phase, Progress};
use soapfilm_firmware_example::{layout, run_job, PanelSummary, RoofJob, PINS};

use defmt_semihosting as _;

include!(concat!(env!("OUT_DIR"), "/grid.rs"));

defmt::timestamp!("{=u64}", device::instructions());

/// Stack below the caller's frame painted again before each phase (enough for any job).
const PHASE_STACK_WINDOW: usize = 192 * 1024;

/// The storage of jobs up to the largest grid: four arrays sized by a `const fn`.
const LAYOUT: PanelLayout = layout(GRID);

/// Reports each phase with the instructions it took and its stack peak.
struct Budget {
    last: u64,
    window: device::StackWindow,
    /// Instructions: setup, steps, measures, pins.
    spent: [u64; 4],
    job: u64,
    /// Stack peaks: setup, steps, measures, pins.
    stacks: [usize; 4],
    peak: usize,
}

impl Progress for Budget {
    fn done(&mut self, phase: &Phase) {
        let spent = device::instructions() - self.last;
        let stack = self.window.peak();
        self.job += spent;
        self.peak = self.peak.max(stack);
        let slot = match phase {
            Phase::Setup => 0,
            Phase::Step(_) => 1,
            Phase::Measures => 2,
            Phase::Pins => 3,
        };
        self.spent[slot] += spent;
        self.stacks[slot] = self.stacks[slot].max(stack);
        match phase {
            Phase::Setup => defmt::println!(
                "setup: {=u64} instructions, stack {=usize} bytes",
                spent,
                stack
            ),
            Phase::Step(r) => defmt::println!(
                "step {=u32}: height change {=f32} area {=f32} cg {=u32} halved {=bool}: {=u64} instructions, stack {=usize} bytes",
                r.step,
                r.max_change,
                r.area,
                r.cg_iterations,
                r.halved,
                spent,
                stack
            ),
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

#[entry]
fn main() -> ! {
    // cortex-m-rt turns these into `&'static mut` (zero-initialized in .bss, no copy).
    static mut U16S: [u16; LAYOUT.u16s()] = [0; LAYOUT.u16s()];
    static mut U8S: [u8; LAYOUT.u8s()] = [0; LAYOUT.u8s()];
    static mut U32S: [u32; LAYOUT.u32s()] = [0; LAYOUT.u32s()];
    static mut SCALARS: [f32; LAYOUT.scalars()] = [0.0; LAYOUT.scalars()];
    static mut PIN_HEIGHTS: [f32; PINS] = [0.0; PINS];
    static mut JOB_TEXT: [u8; MAX_JOB_BYTES] = [0; MAX_JOB_BYTES];
    let peripherals = cortex_m::Peripherals::take().expect("the peripherals are taken once");
    device::start_clock(peripherals.SYST);

    let job = if device::has_arg("uart") {
        receive(JOB_TEXT)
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
        spent: [0; 4],
        job: 0,
        stacks: [0; 4],
        peak: boot_stack,
    };
    let storage = PanelStorage {
        u16s: U16S,
        u8s: U8S,
        u32s: U32S,
        scalars: SCALARS,
    };
    let result = run_job(&job, storage, &mut PIN_HEIGHTS[..], &mut budget);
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
            report(
                &job,
                &summary,
                &PIN_HEIGHTS[..job.pins * job.pins],
                &budget,
                total,
            );
            device::exit(0)
        }
        Err(e) => fail(e),
    }
}

/// Ends a run whose job failed. Not inlined, as [`receive`].
#[inline(never)]
fn fail(e: soapfilm_firmware_example::JobError) -> ! {
    defmt::println!("error: {=str}", device::line(e).as_str());
    device::exit(1)
}

/// The job over UART0, parsed (a bad one ends the run). Not inlined: its buffers are
/// gone from the stack when the job runs.
#[inline(never)]
fn receive(text: &mut [u8]) -> RoofJob {
    let text = match device::receive_job(text) {
        Ok(t) => t,
        Err(e) => reject(device::line(e)),
    };
    match RoofJob::parse(text, GRID) {
        Ok(j) => j,
        Err(e) => reject(device::line(e)),
    }
}

/// Prints the pin bed, the summary and the budgets. Not inlined, as [`receive`].
#[inline(never)]
fn report(job: &RoofJob, summary: &PanelSummary, heights: &[f32], budget: &Budget, total: u64) {
    for row in pin_rows(job, heights) {
        defmt::println!("{=str}", device::line(row).as_str());
    }
    defmt::println!("{=str}", device::line(summary).as_str());
    let (ram, stack) = (device::static_ram(), budget.peak);
    let [setup, steps, measures, pins] = budget.spent;
    defmt::println!(
        "budget: grid {=usize} control_vertices {=usize} ram_static {=usize} stack_peak {=usize} ram_total {=usize} flash {=usize} instructions_setup {=u64} instructions_steps {=u64} instructions_measures {=u64} instructions_pins {=u64} instructions_job {=u64} arenas {=usize}",
        job.grid,
        summary.control_vertices,
        ram,
        stack,
        ram + stack,
        device::flash_used(),
        setup,
        steps,
        measures,
        pins,
        total,
        LAYOUT.bytes::<f32>()
    );
    let [setup, step, measures, pins] = budget.stacks;
    defmt::println!(
        "stack peaks: setup {=usize} step {=usize} measures {=usize} pins {=usize}",
        setup,
        step,
        measures,
        pins
    );
    // Where the arenas' bytes go, from the same const layout the statics are sized by.
    let (l, m, h) = (LAYOUT, LAYOUT.mesh, LAYOUT.height);
    let mesh =
        12 * l.grid.vertices() + 6 * l.grid.faces() + 2 * m.words() + m.bytes() + 4 * m.scalars();
    let gammas = 4 * m.scalars();
    let hessian = 2 * (h.vertices + h.nonzeros) + 4 * h.offsets() + 4 * (h.unknowns + h.nonzeros);
    let vectors = LAYOUT.bytes::<f32>() - mesh - hessian;
    defmt::println!(
        "arenas: mesh {=usize} (gammas {=usize}) hessian {=usize} vectors {=usize} unknowns {=usize} nonzeros {=usize}",
        mesh,
        gammas,
        hessian,
        vectors,
        h.unknowns,
        h.nonzeros
    );
}

/// Ends a run whose job was rejected.
#[inline(never)]
fn reject(message: device::Line) -> ! {
    defmt::println!("error: {=str}", message.as_str());
    device::exit(2)
}
