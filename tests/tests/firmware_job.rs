//! The firmware's job on the host: the same bits as on the Cortex-M4F (the constants the
//! on-target tests assert too), its accuracy against f64 and a finer f64 solve, rejected
//! jobs and capacity errors.

use soapfilm_core::grid::Grid;
use soapfilm_core::height::HeightLayout;
use soapfilm_core::panel::PanelStorage;
use soapfilm_core::Buffer;
use soapfilm_firmware_example::job::{Key, Problem};
use soapfilm_firmware_example::panel::Quiet;
use soapfilm_firmware_example::{layout, run_job, JobError, RoofJob, PINS};
use soapfilm_tests::roof::{job_loop, max_gap, refine_loop, run_f32, solve_f64, OwnedClasses};

include!("../../firmware-example/tests/expected.rs");

#[test]
fn builtin_job_gives_the_bits_the_firmware_asserts() {
    let (s, _, _) = run_f32(&RoofJob::builtin(6)).unwrap();
    assert_eq!(s.hash, BUILTIN_6_HASH, "hash {:016x}", s.hash);
    assert_eq!(
        s.pins_hash, BUILTIN_6_PINS_HASH,
        "pins {:016x}",
        s.pins_hash
    );
    assert_eq!(s.steps, BUILTIN_6_STEPS);
}

/// The jobs checked below: the builtin roof and one with other corners, size and sag.
fn jobs(grid: usize) -> [RoofJob; 2] {
    [
        RoofJob::builtin(grid),
        RoofJob {
            grid,
            size: [1.2, 0.8],
            corners: [0.0, 0.3, 0.1, 0.2],
            sag: -0.04,
            pins: 5,
        },
    ]
}

#[test]
fn f32_pins_are_within_1e_5_of_the_f64_solve() {
    // The embedded issue's bound: the device's pins within 1e-5 of the boundary's size
    // of the same job and grid solved in f64 (measured: 1.9e-8 at grid 16).
    let classes = OwnedClasses::<f64>::panels();
    for grid in [2, 4, 9, 16] {
        for job in jobs(grid) {
            let (s, pins, positions) = run_f32(&job).unwrap();
            let r = solve_f64(&job, job.control_grid(), &job_loop(&job), &classes.table()).unwrap();
            let pin_gap = max_gap(pins.iter().map(|&z| f64::from(z)), r.pins.iter().copied());
            let z_gap = max_gap(
                positions.iter().map(|p| f64::from(p[2])),
                r.positions.iter().map(|p| p[2]),
            );
            assert!(
                pin_gap < 1e-6 * r.size,
                "{job:?}: pins {:e}",
                pin_gap / r.size
            );
            assert!(
                z_gap < 1e-6 * r.size,
                "{job:?}: heights {:e}",
                z_gap / r.size
            );
            assert_eq!(s.steps, r.steps, "{job:?}");
        }
    }
}

#[test]
fn pins_approach_a_finer_solve_of_the_same_boundary() {
    // Refining the control loop keeps the limit boundary curve: the finer solve spans the
    // same boundary, so the gap is the grid's discretization error (measured 1.9e-3 at
    // grid 6, 1.1e-4 at grid 16 against grid 64).
    let classes = OwnedClasses::<f64>::panels();
    let table = classes.table();
    let job = |g| RoofJob::builtin(g);
    let (g32, loop32) = {
        let (g, l) = refine_loop(job(8).control_grid(), &job_loop(&job(8)));
        refine_loop(g, &l)
    };
    let fine = solve_f64(&job(8), g32, &loop32, &table).unwrap();
    let gap = |g: Grid, l: &[[f64; 3]]| {
        let r = solve_f64(&job(8), g, l, &table).unwrap();
        max_gap(r.pins.iter().copied(), fine.pins.iter().copied()) / r.size
    };
    let at8 = gap(job(8).control_grid(), &job_loop(&job(8)));
    let (g16, l16) = refine_loop(job(8).control_grid(), &job_loop(&job(8)));
    let at16 = gap(g16, &l16);
    assert!(
        at8 < 2e-3 && at16 < at8 / 4.0,
        "grid 8 {at8:e}, 16 {at16:e}"
    );
}

#[test]
fn pins_lie_between_the_panel_heights_and_are_symmetric() {
    // The builtin roof is symmetric under (x, y) -> (y, x) and under the half turn.
    let job = RoofJob::builtin(6);
    let (_, z, _) = run_f32(&job).unwrap();
    let p = job.pins;
    for r in 0..p {
        for c in 0..p {
            let (a, b) = (z[r * p + c], z[c * p + r]);
            assert!((a - b).abs() < 1e-5, "({r},{c}): {a} vs {b}");
            let h = z[(p - 1 - r) * p + (p - 1 - c)];
            assert!((a - h).abs() < 1e-5, "({r},{c}): {a} vs {h}");
            assert!((-0.05..=0.25).contains(&a), "({r},{c}): {a}");
        }
    }
}

#[test]
fn the_const_layout_is_what_the_job_needs_and_short_storage_is_an_error() {
    for grid in 2..=12 {
        for job in jobs(grid) {
            let l = layout(grid);
            assert_eq!(l.height, HeightLayout::of_grid(job.control_grid()));
            assert!(run_f32(&job).is_ok(), "{job:?}");
        }
    }
    let l = layout(4);
    let (mut a, mut b, mut c, mut d) = (
        vec![0u16; l.u16s()],
        vec![0u8; l.u8s()],
        vec![0u32; l.u32s()],
        vec![0.0f32; l.scalars()],
    );
    let mut pins = vec![0.0f32; PINS];
    let storage = PanelStorage {
        u16s: &mut a,
        u8s: &mut b,
        u32s: &mut c,
        scalars: &mut d,
    };
    let err = run_job(&RoofJob::builtin(6), storage, &mut pins, &mut Quiet).unwrap_err();
    assert_eq!(
        err,
        JobError::Capacity {
            buffer: Buffer::U16s,
            needed: layout(6).u16s(),
            provided: l.u16s()
        }
    );
    assert!(err.to_string().contains("capacity exceeded"), "{err}");
    let storage = PanelStorage {
        u16s: &mut a,
        u8s: &mut b,
        u32s: &mut c,
        scalars: &mut d,
    };
    let err = run_job(&RoofJob::builtin(4), storage, &mut pins[..3], &mut Quiet).unwrap_err();
    assert_eq!(
        err,
        JobError::Pins {
            needed: 64,
            provided: 3
        }
    );
}

#[test]
fn a_job_file_parses_and_bad_ones_name_their_line() {
    let job = RoofJob::parse(
        "# roof\ngrid 4\nsize 1.2 0.8\ncorners 0 0.3 0.1 0.2 # heights\nsag 0.04\npins 6\nend\n",
        6,
    )
    .unwrap();
    assert_eq!(
        job,
        RoofJob {
            grid: 4,
            size: [1.2, 0.8],
            corners: [0.0, 0.3, 0.1, 0.2],
            sag: 0.04,
            pins: 6
        }
    );
    let bad = [
        (
            "grid 4\ncorners 0 0 0\nsag 0\nend\n",
            2,
            Problem::WrongCount {
                key: Key::Corners,
                want: 4,
            },
        ),
        ("grid 4\ncorners 0 0 0 0\nsag 0\n", 3, Problem::NoEnd),
        (
            "grid 9\ncorners 0 0 0 0\nsag 0\nend\n",
            1,
            Problem::GridTooLarge { grid: 9, max: 6 },
        ),
        (
            "grid 2.5\ncorners 0 0 0 0\nsag 0\nend\n",
            1,
            Problem::BadGrid { max: 6 },
        ),
        (
            "grid 4\ncorners 0 0 0 0\nsag nan\nend\n",
            3,
            Problem::NotANumber { key: Key::Sag },
        ),
        ("grid 4\nroof 1\nend\n", 2, Problem::UnknownKey),
        (
            "grid 4\ngrid 4\nend\n",
            2,
            Problem::Repeated { key: Key::Grid },
        ),
        (
            "grid 4\ncorners 0 0 0 0\nend\n",
            0,
            Problem::Missing { key: Key::Sag },
        ),
        (
            "grid 4\ncorners 0 0 0 0\nsag 0\npins 17\nend\n",
            4,
            Problem::BadPins,
        ),
        (
            "grid 4\nsize 1 0\ncorners 0 0 0 0\nsag 0\nend\n",
            2,
            Problem::SizeNotPositive,
        ),
        (
            "grid 4\ncorners 0 0 0 0\nsag 0\nend\ngrid 5\n",
            5,
            Problem::AfterEnd,
        ),
    ];
    for (text, line, problem) in bad {
        let e = RoofJob::parse(text, 6).unwrap_err();
        assert_eq!((e.line, e.problem), (line, problem), "{text:?}: {e}");
        assert!(e.to_string().starts_with("job"), "{e}");
    }
}
