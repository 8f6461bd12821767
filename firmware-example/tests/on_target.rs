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
use soapfilm_core::classes::{ClassBuilder, ClassStorage, StencilClasses, WEIGHTS};
use soapfilm_core::panel::{
    add_panel_classes, Panel, PanelLayout, PanelStorage, SQUARE_CLASS_GRIDS,
};
use soapfilm_core::quadrature::QuadratureOptions;
use soapfilm_core::tables::{point_stencil, FacePoint, StencilWorkspace};
use soapfilm_core::{evaluate, region::REGION_VERTICES, Buffer};
use soapfilm_firmware_example::job::{Problem, MAX_JOB_BYTES};
use soapfilm_firmware_example::panel::{Quiet, HEIGHT_OPTIONS, PANEL_CLASSES};
use soapfilm_firmware_example::{layout, run_job, JobError, RoofJob, PINS};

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

const BIG: PanelLayout = layout(6);
const SMALL: PanelLayout = layout(4);

/// A panel's four arenas.
struct Arenas {
    u16s: &'static mut [u16],
    u8s: &'static mut [u8],
    u32s: &'static mut [u32],
    scalars: &'static mut [f32],
}

impl Arenas {
    fn storage(&mut self) -> PanelStorage<'_, f32> {
        PanelStorage {
            u16s: self.u16s,
            u8s: self.u8s,
            u32s: self.u32s,
            scalars: self.scalars,
        }
    }
}

/// Storage for the tests' jobs (grid 6), a smaller one for capacity errors, and the
/// scratch of a class table built on the device.
struct Fixture {
    big: Arenas,
    small: Arenas,
    pins: &'static mut [f32],
    workspace: &'static mut StencilWorkspace<f32>,
    classes: Option<ClassStorage<'static, f32>>,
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

/// The panel of `job` over the fixture's big storage, not yet solved.
fn panel_of<'a>(job: &RoofJob, arenas: &'a mut Arenas) -> Result<Panel<'a, f32>, Message> {
    Panel::new(
        job.control_grid(),
        |k| job.boundary_point(k),
        &PANEL_CLASSES,
        HEIGHT_OPTIONS,
        arenas.storage(),
    )
    .map_err(msg)
}

/// The limit stencils on device: the weights of a point sum to 1 and those of its
/// derivatives to 0, on a face at the panel's corner, one along its edge (a lattice with
/// phantoms) and a regular one.
fn evaluation_is_a_partition_of_unity(f: &mut Fixture) -> Outcome {
    let job = RoofJob::builtin(6);
    let panel = panel_of(&job, &mut f.big)?;
    let mesh = panel.mesh();
    let mut vs = [0u32; REGION_VERTICES];
    let mut ws = [[0.0f32; 6]; REGION_VERTICES];
    // Face 0 touches corner 0, face 4 the edge y = 0, face 2 * (2 * 6 + 2) is regular.
    for face in [0u32, 4, 28] {
        for (u, v) in [(0.2f32, 0.3f32), (0.0, 0.0), (0.6, 0.1)] {
            let p = FacePoint { face, u, v };
            let (n, _) = point_stencil(mesh, p, &mut vs, &mut ws, f.workspace).map_err(msg)?;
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
    let panel = panel_of(&job, &mut f.big)?;
    let mesh = panel.mesh();
    let pos = mesh.positions();
    for i in 2..=4usize {
        // Face 2 i of the bottom row starts at edge vertex i.
        let p = evaluate(mesh, 2 * i, 0.0, 0.0).map_err(msg)?;
        let want = (pos[i - 1][2] + 4.0 * pos[i][2] + pos[i + 1][2]) / 6.0;
        ensure!(p.position[1] == 0.0, "vertex {i}: y = {}", p.position[1]);
        ensure!(
            (p.position[2] - want).abs() < 1e-6,
            "vertex {i}: z = {} want {want}",
            p.position[2]
        );
        // Between vertices the limit stays on the plane y = 0.
        let q = evaluate(mesh, 2 * i, 0.37, 0.0).map_err(msg)?;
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
    let s = run_job(&job, f.big.storage(), f.pins, &mut Quiet).map_err(msg)?;
    ensure!(s.hash == BUILTIN_6_HASH, "hash {:016x}", s.hash);
    ensure!(
        s.pins_hash == BUILTIN_6_PINS_HASH,
        "pins hash {:016x}",
        s.pins_hash
    );
    ensure!(s.steps == BUILTIN_6_STEPS, "{} steps", s.steps);
    Ok(())
}

/// The class table in flash, generated on the host, is bit for bit the one the device
/// computes from the same panels.
fn flash_classes_are_what_the_device_computes(f: &mut Fixture) -> Outcome {
    let storage = f
        .classes
        .take()
        .ok_or(msg("the class storage is taken once"))?;
    let mut builder = ClassBuilder::new(storage, QuadratureOptions::default());
    for g in SQUARE_CLASS_GRIDS {
        add_panel_classes(&mut builder, f.workspace, g).map_err(msg)?;
    }
    let built: StencilClasses<'_, f32> = builder.finish();
    let flash = &PANEL_CLASSES;
    ensure!(
        built.len() == flash.len()
            && built.points() == flash.points()
            && built.entries() == flash.entries(),
        "{} classes {} points {} entries, flash {} {} {}",
        built.len(),
        built.points(),
        built.entries(),
        flash.len(),
        flash.points(),
        flash.entries()
    );
    for c in 0..built.len() {
        let (a, b) = (
            built.class_points(c).map_err(msg)?,
            flash.class_points(c).map_err(msg)?,
        );
        ensure!(
            a.len() == b.len(),
            "class {c}: {} points, {} in flash",
            a.len(),
            b.len()
        );
        for p in 0..a.len() {
            let ((wa, la, xa), (wb, lb, xb)) = (a.point(p).map_err(msg)?, b.point(p).map_err(msg)?);
            let same = wa.to_bits() == wb.to_bits()
                && la == lb
                && xa.iter().zip(xb).all(|(x, y)| {
                    x[0].to_bits() == y[0].to_bits() && x[1].to_bits() == y[1].to_bits()
                });
            ensure!(same, "class {c} point {p} differs from flash");
        }
    }
    Ok(())
}

/// Too little storage is an error value naming the arena, not a panic.
fn capacity_errors_are_returned(f: &mut Fixture) -> Outcome {
    let job = RoofJob::builtin(6);
    let err = run_job(&job, f.small.storage(), f.pins, &mut Quiet);
    ensure!(
        err == Err(JobError::Capacity {
            buffer: Buffer::U16s,
            needed: BIG.u16s(),
            provided: SMALL.u16s()
        }),
        "{err:?}"
    );
    // The grid-4 job fits, but not with its scalars cut short.
    let job = RoofJob::builtin(4);
    let short = f.small.scalars.len() - 1;
    let storage = PanelStorage {
        u16s: f.small.u16s,
        u8s: f.small.u8s,
        u32s: f.small.u32s,
        scalars: &mut f.small.scalars[..short],
    };
    let err = run_job(&job, storage, f.pins, &mut Quiet);
    ensure!(
        matches!(
            err,
            Err(JobError::Capacity {
                buffer: Buffer::Scalars,
                ..
            })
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
    (
        "flash_classes_are_what_the_device_computes",
        flash_classes_are_what_the_device_computes,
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
    static mut BIG_U16S: [u16; BIG.u16s()] = [0; BIG.u16s()];
    static mut BIG_U8S: [u8; BIG.u8s()] = [0; BIG.u8s()];
    static mut BIG_U32S: [u32; BIG.u32s()] = [0; BIG.u32s()];
    static mut BIG_SCALARS: [f32; BIG.scalars()] = [0.0; BIG.scalars()];
    static mut SMALL_U16S: [u16; SMALL.u16s()] = [0; SMALL.u16s()];
    static mut SMALL_U8S: [u8; SMALL.u8s()] = [0; SMALL.u8s()];
    static mut SMALL_U32S: [u32; SMALL.u32s()] = [0; SMALL.u32s()];
    static mut SMALL_SCALARS: [f32; SMALL.scalars()] = [0.0; SMALL.scalars()];
    static mut PIN_HEIGHTS: [f32; PINS] = [0.0; PINS];
    // A class table built on the device (what the host generates into flash).
    static mut HASHES: [u64; 64] = [0; 64];
    static mut KEY_OFFSETS: [u32; 65] = [0; 65];
    static mut KEYS: [u8; 8192] = [0; 8192];
    static mut POINT_OFFSETS: [u32; 65] = [0; 65];
    static mut POINT_WEIGHTS: [f32; 2048] = [0.0; 2048];
    static mut ENTRY_OFFSETS: [u32; 2049] = [0; 2049];
    static mut ENTRY_LOCAL: [u8; 16384] = [0; 16384];
    static mut ENTRY_WEIGHTS: [[f32; WEIGHTS]; 16384] = [[0.0; WEIGHTS]; 16384];
    let workspace = cortex_m::singleton!(: StencilWorkspace<f32> = StencilWorkspace::new())
        .expect("the workspace is taken once");
    let peripherals = cortex_m::Peripherals::take().expect("the peripherals are taken once");
    device::start_clock(peripherals.SYST);
    let mut fixture = Fixture {
        big: Arenas {
            u16s: BIG_U16S,
            u8s: BIG_U8S,
            u32s: BIG_U32S,
            scalars: BIG_SCALARS,
        },
        small: Arenas {
            u16s: SMALL_U16S,
            u8s: SMALL_U8S,
            u32s: SMALL_U32S,
            scalars: SMALL_SCALARS,
        },
        pins: PIN_HEIGHTS,
        workspace,
        classes: Some(ClassStorage {
            hashes: HASHES,
            key_offsets: KEY_OFFSETS,
            keys: KEYS,
            point_offsets: POINT_OFFSETS,
            point_weights: POINT_WEIGHTS,
            entry_offsets: ENTRY_OFFSETS,
            entry_local: ENTRY_LOCAL,
            entry_weights: ENTRY_WEIGHTS,
        }),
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
