//! On-target tests: run on the Cortex-M4F under QEMU (`cargo test` in this package, the
//! runner boots them) and print cargo's `test result: ok. N passed; M failed` lines.
//!
//! A plain list of test functions (`harness = false`): each returns `Err(message)` on
//! failure; the run exits 0 only if all passed (a panic exits 101 from the handler).
#![no_std]
#![no_main]

// Not every board function is used by the tests.
#[allow(dead_code)]
#[path = "../src/device.rs"]
mod device;

use core::fmt::Write;

use cortex_m_rt::entry;
use defmt_semihosting as _;
use soapfilm_core::flow::FlowError;
use soapfilm_core::tables::{point_stencil, FacePoint, StencilWorkspace};
use soapfilm_core::{evaluate, region::REGION_VERTICES};
use soapfilm_firmware_example::job::{Problem, MAX_JOB_BYTES};
use soapfilm_firmware_example::panel::{build_mesh, PanelStorage, Quiet};
use soapfilm_firmware_example::{panel_storage, run_job, JobError, RoofJob};

include!("expected.rs");

defmt::timestamp!("{=u64}", device::instructions());

/// A failed test's message (kept short: it travels in every test's `Result`).
type Message = heapless::String<96>;
type Outcome = Result<(), Message>;

/// `value` as a [`Message`] (truncated to its capacity).
fn msg(value: impl core::fmt::Display) -> Message {
    let mut m = Message::new();
    let _ = write!(m, "{value}");
    m
}

/// Storage for the tests' jobs (grid 6), and a smaller one for capacity errors.
struct Fixture {
    big: &'static mut panel_storage!(6),
    small: &'static mut panel_storage!(4),
    workspace: &'static mut StencilWorkspace<f32>,
}

macro_rules! ensure {
    ($cond:expr, $($fmt:tt)*) => {
        let ok: bool = $cond;
        if !ok {
            let mut m = Message::new();
            let _ = write!(m, $($fmt)*);
            return Err(m);
        }
    };
}

/// SysTick under `-icount shift=0` counts instructions: a loop of exactly
/// `2 * LOOPS` instructions measures as that, to the clock's resolution.
fn systick_counts_instructions(_: &mut Fixture) -> Outcome {
    const LOOPS: u32 = 1_000_000;
    let before = device::instructions();
    // SAFETY: a counted loop on one scratch register; no memory is touched.
    unsafe {
        core::arch::asm!(
            "1:",
            "subs {n}, {n}, #1",
            "bne 1b",
            n = inout(reg) LOOPS => _,
            options(nomem, nostack),
        );
    }
    let spent = device::instructions() - before;
    let expected = 2 * u64::from(LOOPS);
    ensure!(
        spent.abs_diff(expected) <= 200,
        "{spent} instructions measured for {expected}"
    );
    Ok(())
}

/// The limit stencils on device: the weights of a point sum to 1 and those of its
/// derivatives to 0, on a regular face and on faces at the panel's corner and edge.
fn evaluation_is_a_partition_of_unity(f: &mut Fixture) -> Outcome {
    let job = RoofJob::builtin(6);
    let mut buf = f.big.buffers(f.workspace);
    let mesh = build_mesh(&job, &mut buf).map_err(msg)?;
    let mut vs = [0u32; REGION_VERTICES];
    let mut ws = [[0.0f32; 6]; REGION_VERTICES];
    let mut scratch = StencilWorkspace::<f32>::new();
    // Face 0 touches corner 0, face 2 the edge y = 0, face 2 * (2 * 6 + 2) is regular.
    for face in [0u32, 2, 28] {
        for (u, v) in [(0.2f32, 0.3f32), (0.0, 0.0), (0.6, 0.1)] {
            let p = FacePoint { face, u, v };
            let (n, _) = point_stencil(&mesh, p, &mut vs, &mut ws, &mut scratch).map_err(msg)?;
            for k in 0..6 {
                let sum: f32 = ws[..n].iter().map(|w| w[k]).sum();
                let want = if k == 0 { 1.0 } else { 0.0 };
                ensure!(
                    (sum - want).abs() < 1e-4,
                    "face {face} ({u}, {v}): weights {k} sum to {sum}"
                );
            }
        }
    }
    Ok(())
}

/// The boundary is the cubic B-spline of the edge's control polygon: on y = 0 the limit
/// has y = 0 exactly and, at an edge vertex, height `(z[i-1] + 4 z[i] + z[i+1]) / 6`.
fn boundary_is_the_edge_b_spline(f: &mut Fixture) -> Outcome {
    let job = RoofJob::builtin(6);
    let mut buf = f.big.buffers(f.workspace);
    let mesh = build_mesh(&job, &mut buf).map_err(msg)?;
    let pos = mesh.positions();
    for i in 2..=4usize {
        // Face 2 i of the bottom row starts at edge vertex i.
        let p = evaluate(&mesh, 2 * i, 0.0, 0.0).map_err(msg)?;
        let want = (pos[i - 1][2] + 4.0 * pos[i][2] + pos[i + 1][2]) / 6.0;
        ensure!(p.position[1] == 0.0, "vertex {i}: y = {}", p.position[1]);
        ensure!(
            (p.position[2] - want).abs() < 1e-6,
            "vertex {i}: z = {} want {want}",
            p.position[2]
        );
        // Between vertices the limit stays on the plane y = 0.
        let q = evaluate(&mesh, 2 * i, 0.37, 0.0).map_err(msg)?;
        ensure!(
            q.position[1].abs() < 1e-7,
            "edge of face {}: y = {}",
            2 * i,
            q.position[1]
        );
    }
    Ok(())
}

/// The job compiled into the firmware gives the bits the host gives.
fn builtin_job_gives_the_host_bits(f: &mut Fixture) -> Outcome {
    let job = RoofJob::builtin(6);
    let s = run_job(&job, &mut f.big.buffers(f.workspace), &mut Quiet).map_err(msg)?;
    ensure!(s.hash == BUILTIN_6_HASH, "hash {:016x}", s.hash);
    ensure!(
        s.pins_hash == BUILTIN_6_PINS_HASH,
        "pins hash {:016x}",
        s.pins_hash
    );
    ensure!(s.steps == BUILTIN_6_STEPS, "{} steps", s.steps);
    Ok(())
}

/// Too little storage is an error value naming the buffer, not a panic.
fn capacity_errors_are_returned(f: &mut Fixture) -> Outcome {
    let job = RoofJob::builtin(6);
    let err = run_job(&job, &mut f.small.buffers(f.workspace), &mut Quiet);
    ensure!(
        err == Err(JobError::Capacity {
            buffer: "positions",
            needed: 49,
            provided: 25
        }),
        "{err:?}"
    );
    // The grid-4 job fits, but not with a flow arena cut short.
    let job = RoofJob::builtin(4);
    let mut buf = f.small.buffers(f.workspace);
    let short = buf.flow_scalars.len() - 1;
    buf.flow_scalars = &mut core::mem::take(&mut buf.flow_scalars)[..short];
    let err = run_job(&job, &mut buf, &mut Quiet);
    ensure!(
        matches!(
            err,
            Err(JobError::Flow(FlowError::Capacity {
                buffer: "scalars",
                ..
            }))
        ),
        "{err:?}"
    );
    Ok(())
}

/// Bad jobs are rejected with their line; a good one parses.
fn bad_jobs_are_rejected(_: &mut Fixture) -> Outcome {
    let ok = RoofJob::parse("grid 4\ncorners 0 0.1 0 0.1\nsag 0.02\nend\n", 6);
    ensure!(ok.map(|j| j.grid) == Ok(4), "{ok:?}");
    let e = RoofJob::parse("grid 12\ncorners 0 0 0 0\nsag 0\nend\n", 6);
    ensure!(
        matches!(e, Err(e) if e.line == 1 && e.problem == Problem::GridTooLarge { grid: 12, max: 6 }),
        "{e:?}"
    );
    let e = RoofJob::parse("grid 4\ncorners 0 0 0 0\nsag 0\n", 6);
    ensure!(matches!(e, Err(e) if e.problem == Problem::NoEnd), "{e:?}");
    let mut long = [b' '; MAX_JOB_BYTES + 1];
    long[..4].copy_from_slice(b"grid");
    let text = core::str::from_utf8(&long).map_err(msg)?;
    let e = RoofJob::parse(text, 6);
    ensure!(
        matches!(e, Err(e) if e.problem == Problem::TooLong),
        "{e:?}"
    );
    Ok(())
}

/// Stack painting sees the stack: the peak since reset is below the top and above the
/// current depth.
fn stack_painting_measures_the_stack(_: &mut Fixture) -> Outcome {
    let depth = device::stack_depth();
    let window = device::StackWindow::paint(64 * 1024);
    let before = window.peak();
    let sum = four_kib_deeper();
    let after = window.peak();
    ensure!(sum == 1023 * 1024 / 2, "sum {sum}");
    ensure!(before >= depth, "peak {before} above the depth {depth}");
    ensure!(
        after >= depth + 4096,
        "peak {after} with 4 KiB on the stack at {depth}"
    );
    ensure!(
        device::stack_high_water() >= after,
        "high-water below the window's peak"
    );
    Ok(())
}

/// Uses 4 KiB of stack below its caller's frame.
#[inline(never)]
fn four_kib_deeper() -> u32 {
    let mut deep = [0u32; 1024];
    for (i, w) in deep.iter_mut().enumerate() {
        *w = i as u32;
    }
    core::hint::black_box(&deep).iter().sum()
}

/// A test: its name and function.
type Test = (&'static str, fn(&mut Fixture) -> Outcome);

const TESTS: &[Test] = &[
    ("systick_counts_instructions", systick_counts_instructions),
    (
        "evaluation_is_a_partition_of_unity",
        evaluation_is_a_partition_of_unity,
    ),
    (
        "boundary_is_the_edge_b_spline",
        boundary_is_the_edge_b_spline,
    ),
    (
        "builtin_job_gives_the_host_bits",
        builtin_job_gives_the_host_bits,
    ),
    ("capacity_errors_are_returned", capacity_errors_are_returned),
    ("bad_jobs_are_rejected", bad_jobs_are_rejected),
    (
        "stack_painting_measures_the_stack",
        stack_painting_measures_the_stack,
    ),
];

#[entry]
fn main() -> ! {
    static mut BIG: panel_storage!(6) = PanelStorage::new();
    static mut SMALL: panel_storage!(4) = PanelStorage::new();
    let workspace = cortex_m::singleton!(: StencilWorkspace<f32> = StencilWorkspace::new())
        .expect("the workspace is taken once");
    let peripherals = cortex_m::Peripherals::take().expect("the peripherals are taken once");
    device::start_clock(peripherals.SYST);
    let mut fixture = Fixture {
        big: BIG,
        small: SMALL,
        workspace,
    };
    defmt::println!("");
    defmt::println!("running {=usize} tests", TESTS.len());
    let start = device::instructions();
    let mut failed = 0usize;
    let mut failures: [Option<(&str, Message)>; 16] = Default::default();
    for (name, test) in TESTS {
        match test(&mut fixture) {
            Ok(()) => defmt::println!("test {=str} ... ok", name),
            Err(message) => {
                defmt::println!("test {=str} ... FAILED", name);
                if failed < failures.len() {
                    failures[failed] = Some((name, message));
                }
                failed += 1;
            }
        }
    }
    if failed > 0 {
        defmt::println!("");
        defmt::println!("failures:");
        for (name, message) in failures.iter().flatten() {
            defmt::println!("    {=str}: {=str}", name, message.as_str());
        }
    }
    // Virtual time: one instruction per nanosecond.
    let ms = (device::instructions() - start) / 1_000_000;
    defmt::println!("");
    defmt::println!(
        "test result: {=str}. {=usize} passed; {=usize} failed; 0 ignored; 0 measured; 0 filtered out; finished in {=u64}.{=u64:03}s",
        if failed == 0 { "ok" } else { "FAILED" },
        TESTS.len() - failed,
        failed,
        ms / 1000,
        ms % 1000
    );
    device::exit(if failed == 0 { 0 } else { 1 })
}
