//! The C interface called from Rust, as C calls it: a job through the raw pointers, in
//! slices and in one call, against the core's `Panel` run directly; and the checks on
//! the context pointer (the C program `ffi/c/host.c` tests every code, in `ffi/check.sh`).
use soapfilm_core::panel::{Panel, PanelLayout, PanelStorage};
use soapfilm_ffi::status::soapfilm_status::{self, *};
use soapfilm_ffi::types::{soapfilm_job_f64, soapfilm_summary};
use soapfilm_ffi::*;

/// A wavy 6 x 5 panel's loop, started two points after its first corner.
fn job_points() -> (Vec<f64>, [u32; 4]) {
    let (m, n) = (6usize, 5usize);
    let total = 2 * (m + n);
    let mut xyz = vec![0.0; 3 * total];
    for k in 0..total {
        let g = soapfilm_core::grid::Grid::new(m, n);
        let (i, j) = g.boundary_coordinates(k);
        let (x, y) = (i as f64 / m as f64, j as f64 / n as f64);
        let at = (k + 2) % total;
        xyz[3 * at] = 1.3 * x;
        xyz[3 * at + 1] = y;
        xyz[3 * at + 2] = 0.2 * (3.0 * x).sin() * (1.0 + y) - 0.1 * y * y;
    }
    (
        xyz,
        [2, 2 + m as u32, 2 + (m + n) as u32, 2 + (2 * m + n) as u32],
    )
}

/// Solves the job through the interface with `work` units per call; the summary and
/// the step calls.
fn solve(work: u32) -> (soapfilm_summary, u64) {
    let (xyz, corners) = job_points();
    let job = soapfilm_job_f64 {
        points: xyz.as_ptr(),
        point_count: (xyz.len() / 3) as u32,
        corners,
        level: 0,
        options: soapfilm_options_default(),
    };
    let (mut bytes, mut align) = (0usize, 0usize);
    // SAFETY: the job's points and the outputs are live for the call.
    let s = unsafe { soapfilm_f64_size(&job, &mut bytes, &mut align) };
    assert_eq!(s, SOAPFILM_OK);
    assert!(align <= 8);
    let mut buffer = vec![0u64; bytes.div_ceil(8)];
    let mut ctx = std::ptr::null_mut();
    // SAFETY: the buffer holds `bytes` bytes, 8-aligned, and outlives the context.
    let s = unsafe { soapfilm_f64_init(&job, buffer.as_mut_ptr().cast(), bytes, &mut ctx) };
    assert_eq!(s, SOAPFILM_OK);
    let mut calls = 0;
    loop {
        calls += 1;
        // SAFETY: `ctx` is what init gave; the buffer stays put.
        match unsafe { soapfilm_f64_step(ctx, work) } {
            SOAPFILM_RUNNING => continue,
            SOAPFILM_CONVERGED => break,
            e => panic!("step: {e:?}"),
        }
    }
    let mut sum = std::mem::MaybeUninit::<soapfilm_summary>::uninit();
    // SAFETY: as above; `sum` is writable.
    let s = unsafe { soapfilm_f64_summary(ctx, sum.as_mut_ptr()) };
    assert_eq!(s, SOAPFILM_OK);
    // SAFETY: the call returned OK, so it wrote the summary.
    (unsafe { sum.assume_init() }, calls)
}

#[test]
fn the_interface_solves_as_the_core_does_in_any_slices() {
    let (one, calls) = solve(u32::MAX);
    assert_eq!(calls, 1);
    for work in [0, 7, 120] {
        let (s, c) = solve(work);
        assert_eq!(s.positions_hash, one.positions_hash, "{work} units");
        assert_eq!((s.area.to_bits(), s.steps), (one.area.to_bits(), one.steps));
        assert!(c > 1 && s.calls == c, "{work} units: {c} calls");
    }
    // The core's Panel on the same loop (rotated to corner 0 by hand) ends on the same bits.
    let (xyz, _) = job_points();
    let g = soapfilm_core::grid::Grid::new(6, 5);
    let total = g.boundary_points();
    let point = |k: usize| {
        let at = 3 * ((k + 2) % total);
        [xyz[at], xyz[at + 1], xyz[at + 2]]
    };
    let classes = soapfilm_ffi::job::f64_table();
    let l = PanelLayout::new(g);
    let (mut a, mut b, mut c, mut d) = (
        vec![0u16; l.u16s()],
        vec![0u8; l.u8s()],
        vec![0u32; l.u32s()],
        vec![0.0f64; l.scalars()],
    );
    let storage = PanelStorage {
        u16s: &mut a,
        u8s: &mut b,
        u32s: &mut c,
        scalars: &mut d,
    };
    let opts =
        soapfilm_ffi::job::check::<f64>(&xyz, [2, 8, 13, 19], 0, &soapfilm_options_default())
            .unwrap()
            .options;
    let mut panel = Panel::new(g, point, classes, opts, storage).unwrap();
    let steps = panel.solve(opts.max_steps, |_| {}).unwrap();
    assert_eq!(steps, one.steps);
    assert_eq!(panel.mesh().positions_hash(), one.positions_hash);
    assert_eq!(panel.measures().unwrap().area.to_bits(), one.area.to_bits());
}

#[test]
fn a_context_pointer_is_checked_before_use() {
    let mut zeroed = vec![0u64; 64];
    let ctx = zeroed.as_mut_ptr().cast::<soapfilm_f64>();
    let step = |c| {
        // SAFETY: every pointer given points into `zeroed` (512 readable bytes), or is NULL.
        unsafe { soapfilm_f64_step(c, 1) }
    };
    assert_eq!(step(ctx), SOAPFILM_ERROR_NOT_INITIALIZED);
    assert_eq!(step(std::ptr::null_mut()), SOAPFILM_ERROR_NULL_POINTER);
    let odd = zeroed
        .as_mut_ptr()
        .cast::<u8>()
        .wrapping_add(4)
        .cast::<soapfilm_f64>();
    assert_eq!(step(odd), SOAPFILM_ERROR_MISALIGNED);
    // Every code has a name, and the names are what the header spells.
    for code in -21..=2 {
        let name = soapfilm_status_name(code);
        // SAFETY: the interface returns static NUL-terminated strings.
        let name = unsafe { std::ffi::CStr::from_ptr(name) }.to_str().unwrap();
        let status = soapfilm_status::from_code(code).unwrap();
        assert_eq!(name, status.name().to_str().unwrap());
        let header = include_str!("../../include/soapfilm.h");
        assert!(header.contains(&format!("{name} = {code},")), "{name}");
    }
}
