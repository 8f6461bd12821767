//! The C interface called from Rust as a C caller would: the size query, `init` into a
//! buffer of fuzz-chosen length and alignment (always inside a real allocation), `step`
//! with fuzz-chosen work limits, the result accessors, in any order, with NULL and
//! misaligned pointers, a context of the other scalar type, a copied (moved) buffer and
//! re-initialization. Contract: every call returns a status (never a panic or a read
//! outside what it was given), and the statuses agree with what the caller did.
#![no_main]

use arbitrary::Arbitrary;
use core::ffi::c_void;
use libfuzzer_sys::fuzz_target;
use soapfilm_ffi::status::soapfilm_status::{self, *};
use soapfilm_ffi::types::*;
use soapfilm_ffi::*;
use soapfilm_fuzz::{Coord, Param};

/// Most `step` and accessor calls per input, and most work units per `step`.
const MAX_OPS: usize = 40;
const MAX_WORK: u32 = 4000;

#[derive(Debug, Arbitrary)]
struct Input {
    f32: bool,
    /// Segments along x and y (opposite sides equal unless `corners` says otherwise).
    m: u8,
    n: u8,
    level: u8,
    /// Where corner 0 lies in the loop.
    start: u8,
    /// Corners given outright instead of from the sides.
    corners: Option<[u32; 4]>,
    /// Fewer points than the loop has (never more than the allocation holds).
    fewer: u8,
    heights: Vec<Coord>,
    /// Coordinates replaced by raw values (NaN, huge).
    raw: Vec<(u16, f64)>,
    options: Option<(f64, u32, f64, u32)>,
    /// Byte offsets of the points array and the job struct (0: aligned).
    points_offset: u8,
    job_offset: u8,
    ops: Vec<Op>,
}

#[derive(Debug, Arbitrary)]
enum Op {
    Size {
        null_bytes: bool,
        null_align: bool,
    },
    Init {
        offset: u8,
        delta: i16,
        null_out: bool,
        same_buffer: bool,
    },
    Step {
        work: u16,
    },
    /// `step` without a work limit, when the grid is small enough for that to be quick.
    Finish,
    Progress {
        null: bool,
    },
    Summary {
        offset: u8,
    },
    ControlPoints {
        capacity: u16,
        offset: u8,
    },
    Limit {
        face: u32,
        u: Param,
        v: Param,
    },
    Height {
        x: Coord,
        y: Coord,
    },
    /// `step` of the other scalar type on this context.
    OtherType,
    /// `step` on a byte-for-byte copy of the buffer elsewhere.
    Moved,
    /// `step` on zeroed memory.
    Zeroed,
}

/// One scalar type's half of the interface.
trait Api: Copy + Default + 'static {
    type Job: Copy;
    type Ctx;
    type Limit;
    fn from_f64(x: f64) -> Self;
    fn job(
        points: *const Self,
        count: u32,
        corners: [u32; 4],
        level: u32,
        o: soapfilm_options,
    ) -> Self::Job;
    unsafe fn size(job: *const Self::Job, bytes: *mut usize, align: *mut usize) -> soapfilm_status;
    unsafe fn init(
        job: *const Self::Job,
        buf: *mut c_void,
        bytes: usize,
        ctx: *mut *mut Self::Ctx,
    ) -> soapfilm_status;
    unsafe fn step(ctx: *mut Self::Ctx, work: u32) -> soapfilm_status;
    /// `step` of the other scalar type.
    unsafe fn other_step(ctx: *mut Self::Ctx, work: u32) -> soapfilm_status;
    unsafe fn progress(ctx: *mut Self::Ctx, out: *mut soapfilm_progress) -> soapfilm_status;
    unsafe fn summary(ctx: *mut Self::Ctx, out: *mut soapfilm_summary) -> soapfilm_status;
    unsafe fn control_points(
        ctx: *mut Self::Ctx,
        xyz: *mut Self,
        cap: usize,
        count: *mut usize,
    ) -> soapfilm_status;
    unsafe fn limit(
        ctx: *mut Self::Ctx,
        face: u32,
        u: Self,
        v: Self,
        out: *mut Self::Limit,
    ) -> soapfilm_status;
    unsafe fn height(ctx: *mut Self::Ctx, x: Self, y: Self, z: *mut Self) -> soapfilm_status;
}

macro_rules! api {
    ($t:ty, $job:ident, $ctx:ty, $lim:ty, $size:ident, $init:ident, $step:ident, $other:ident,
     $progress:ident, $summary:ident, $cp:ident, $limit:ident, $height:ident) => {
        impl Api for $t {
            type Job = $job;
            type Ctx = $ctx;
            type Limit = $lim;
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            fn job(
                points: *const Self,
                point_count: u32,
                corners: [u32; 4],
                level: u32,
                options: soapfilm_options,
            ) -> $job {
                $job {
                    points,
                    point_count,
                    corners,
                    level,
                    options,
                }
            }
            unsafe fn size(j: *const $job, b: *mut usize, a: *mut usize) -> soapfilm_status {
                unsafe { $size(j, b, a) }
            }
            unsafe fn init(
                j: *const $job,
                buf: *mut c_void,
                bytes: usize,
                c: *mut *mut $ctx,
            ) -> soapfilm_status {
                unsafe { $init(j, buf, bytes, c) }
            }
            unsafe fn step(c: *mut $ctx, w: u32) -> soapfilm_status {
                unsafe { $step(c, w) }
            }
            unsafe fn other_step(c: *mut $ctx, w: u32) -> soapfilm_status {
                unsafe { $other(c.cast(), w) }
            }
            unsafe fn progress(c: *mut $ctx, o: *mut soapfilm_progress) -> soapfilm_status {
                unsafe { $progress(c, o) }
            }
            unsafe fn summary(c: *mut $ctx, o: *mut soapfilm_summary) -> soapfilm_status {
                unsafe { $summary(c, o) }
            }
            unsafe fn control_points(
                c: *mut $ctx,
                x: *mut $t,
                cap: usize,
                n: *mut usize,
            ) -> soapfilm_status {
                unsafe { $cp(c, x, cap, n) }
            }
            unsafe fn limit(c: *mut $ctx, f: u32, u: $t, v: $t, o: *mut $lim) -> soapfilm_status {
                unsafe { $limit(c, f, u, v, o) }
            }
            unsafe fn height(c: *mut $ctx, x: $t, y: $t, z: *mut $t) -> soapfilm_status {
                unsafe { $height(c, x, y, z) }
            }
        }
    };
}

api!(
    f32,
    soapfilm_job_f32,
    soapfilm_f32,
    soapfilm_limit_f32,
    soapfilm_f32_size,
    soapfilm_f32_init,
    soapfilm_f32_step,
    soapfilm_f64_step,
    soapfilm_f32_progress,
    soapfilm_f32_summary,
    soapfilm_f32_control_points,
    soapfilm_f32_limit,
    soapfilm_f32_height
);
api!(
    f64,
    soapfilm_job_f64,
    soapfilm_f64,
    soapfilm_limit_f64,
    soapfilm_f64_size,
    soapfilm_f64_init,
    soapfilm_f64_step,
    soapfilm_f32_step,
    soapfilm_f64_progress,
    soapfilm_f64_summary,
    soapfilm_f64_control_points,
    soapfilm_f64_limit,
    soapfilm_f64_height
);

/// 16-aligned zeroed bytes.
fn bytes(n: usize) -> Vec<u128> {
    vec![0u128; n.div_ceil(16) + 1]
}

fn is_error(s: soapfilm_status) -> bool {
    (s as i32) < 0
}

fn run<T: Api>(input: &Input) {
    let (m, n) = (usize::from(input.m % 16), usize::from(input.n % 16));
    let total = 2 * (m + n);
    // The loop: a rectangle's boundary with heights, started at `start`.
    let mut xyz = vec![0.0f64; 3 * total];
    let start = if total == 0 {
        0
    } else {
        usize::from(input.start) % total
    };
    for k in 0..total {
        let (i, j) = match k {
            k if k < m => (k, 0),
            k if k < m + n => (m, k - m),
            k if k < 2 * m + n => (2 * m + n - k, n),
            k => (0, total - k),
        };
        let at = (k + start) % total;
        xyz[3 * at] = i as f64 / m.max(1) as f64;
        xyz[3 * at + 1] = j as f64 / n.max(1) as f64;
        if !input.heights.is_empty() {
            xyz[3 * at + 2] = input.heights[k % input.heights.len()].0;
        }
    }
    for &(c, x) in input.raw.iter().take(8) {
        if !xyz.is_empty() {
            let len = xyz.len();
            xyz[usize::from(c) % len] = x;
        }
    }
    let corners = input
        .corners
        .unwrap_or_else(|| [0, m, m + n, 2 * m + n].map(|c| ((c + start) % total.max(1)) as u32));
    let count = total.saturating_sub(usize::from(input.fewer % 4)) as u32;
    // The points, at a byte offset inside their allocation.
    let po = usize::from(input.points_offset % 8);
    let mut points_mem = bytes(po + size_of::<T>() * xyz.len());
    let points = points_mem
        .as_mut_ptr()
        .cast::<u8>()
        .wrapping_add(po)
        .cast::<T>();
    for (k, &x) in xyz.iter().enumerate() {
        // SAFETY: inside `points_mem` (sized for `po` plus every value).
        unsafe { points.add(k).write_unaligned(T::from_f64(x)) };
    }
    let options = match input.options {
        None => soapfilm_options_default(),
        Some((tolerance, max_steps, cg_tolerance, cg_max_iterations)) => soapfilm_options {
            tolerance,
            max_steps,
            cg_tolerance,
            cg_max_iterations,
        },
    };
    let level = u32::from(input.level % 8);
    let job = T::job(points, count, corners, level, options);
    // The job struct, at a byte offset too.
    let jo = usize::from(input.job_offset % 8);
    let mut job_mem = bytes(jo + size_of::<T::Job>());
    let job_ptr = job_mem
        .as_mut_ptr()
        .cast::<u8>()
        .wrapping_add(jo)
        .cast::<T::Job>();
    // SAFETY: inside `job_mem`.
    unsafe { job_ptr.write_unaligned(job) };
    let misaligned_input = jo % align_of::<T::Job>() != 0;

    // The size query as a caller makes it first.
    let (mut need, mut align) = (0usize, 0usize);
    // SAFETY: the job and its points are live; the outputs are locals.
    let sized = unsafe { T::size(job_ptr, &mut need, &mut align) };
    if sized == SOAPFILM_OK {
        assert!(
            need > 0 && align.is_power_of_two() && align <= 16,
            "{need} {align}"
        );
        assert!(!misaligned_input);
    } else {
        assert!(is_error(sized));
    }
    // Every buffer handed to init stays allocated to the end (a failed init into a new
    // buffer leaves the old context in use).
    let mut buffers: Vec<Vec<u128>> = vec![];
    let mut ctx: *mut T::Ctx = core::ptr::null_mut();
    let mut ctx_len = 0usize;
    let mut converged = false;
    let mut inits = 0;
    for op in input.ops.iter().take(MAX_OPS) {
        match *op {
            Op::Size {
                null_bytes,
                null_align,
            } => {
                let (mut b, mut a) = (0usize, 0usize);
                let bp = if null_bytes {
                    core::ptr::null_mut()
                } else {
                    &mut b as *mut usize
                };
                let ap = if null_align {
                    core::ptr::null_mut()
                } else {
                    &mut a as *mut usize
                };
                // SAFETY: as above; NULL outputs are the interface's to refuse.
                let s = unsafe { T::size(job_ptr, bp, ap) };
                if misaligned_input {
                    assert_eq!(s, SOAPFILM_ERROR_MISALIGNED);
                } else if null_bytes || null_align {
                    assert_eq!(s, SOAPFILM_ERROR_NULL_POINTER);
                } else {
                    assert_eq!(s, sized);
                    if s == SOAPFILM_OK {
                        assert_eq!((b, a), (need, align));
                    }
                }
            }
            Op::Init {
                offset,
                delta,
                null_out,
                same_buffer,
            } => {
                inits += 1;
                if inits > 4 {
                    continue;
                }
                let base = if sized == SOAPFILM_OK { need } else { 4096 };
                let len = base.saturating_add_signed(isize::from(delta));
                let off = usize::from(offset % 32);
                let reuse = same_buffer && !ctx.is_null() && off == 0 && len <= ctx_len;
                let buf: *mut u8 = if reuse {
                    ctx.cast()
                } else {
                    buffers.push(bytes(off + len));
                    buffers
                        .last_mut()
                        .unwrap()
                        .as_mut_ptr()
                        .cast::<u8>()
                        .wrapping_add(off)
                };
                let mut out: *mut T::Ctx = core::ptr::null_mut();
                let outp = if null_out {
                    core::ptr::null_mut()
                } else {
                    &mut out as *mut _
                };
                // SAFETY: `buf` has `len` writable bytes inside a live allocation that no
                // context but (when reused) the current one uses.
                let s = unsafe { T::init(job_ptr, buf.cast(), len, outp) };
                if misaligned_input {
                    // The job struct is read first.
                    assert_eq!(s, SOAPFILM_ERROR_MISALIGNED);
                } else if null_out {
                    assert_eq!(s, SOAPFILM_ERROR_NULL_POINTER);
                } else if s == SOAPFILM_OK {
                    assert_eq!(sized, SOAPFILM_OK);
                    assert!(len >= need && (buf as usize).is_multiple_of(align));
                    assert_eq!(out.cast::<u8>(), buf);
                    ctx = out;
                    ctx_len = len;
                    converged = false;
                } else {
                    assert!(is_error(s));
                    if sized == SOAPFILM_OK && len >= need && (buf as usize).is_multiple_of(align) {
                        // Only the job's own checks in init can fail it, and the size
                        // query ran them.
                        assert!(
                            !matches!(
                                s,
                                SOAPFILM_ERROR_BUFFER_TOO_SMALL | SOAPFILM_ERROR_MISALIGNED
                            ),
                            "{s:?}"
                        );
                    }
                    if reuse {
                        // The buffer was zeroed or is being laid out: it is no context.
                        ctx = core::ptr::null_mut();
                    }
                }
            }
            Op::Step { work } => {
                // SAFETY: `ctx` is NULL or what init gave, its buffer live and unmoved.
                let s = unsafe { T::step(ctx, u32::from(work).min(MAX_WORK)) };
                if ctx.is_null() {
                    assert_eq!(s, SOAPFILM_ERROR_NULL_POINTER);
                }
                if converged {
                    assert_eq!(s, SOAPFILM_CONVERGED);
                }
                converged = s == SOAPFILM_CONVERGED;
            }
            Op::Finish => {
                if (m.max(n) << level) <= 16 {
                    // SAFETY: as for step.
                    let s = unsafe { T::step(ctx, u32::MAX) };
                    assert!(s != SOAPFILM_RUNNING, "an unlimited step returned RUNNING");
                    converged = s == SOAPFILM_CONVERGED;
                }
            }
            Op::Progress { null } => {
                let mut p = core::mem::MaybeUninit::<soapfilm_progress>::uninit();
                let out = if null {
                    core::ptr::null_mut()
                } else {
                    p.as_mut_ptr()
                };
                // SAFETY: as for step; `out` is NULL or writable.
                let s = unsafe { T::progress(ctx, out) };
                if ctx.is_null() || null {
                    assert_eq!(s, SOAPFILM_ERROR_NULL_POINTER);
                } else if s == SOAPFILM_OK {
                    // SAFETY: written on OK.
                    let p = unsafe { p.assume_init() };
                    assert!(p.phase <= 5);
                    if converged {
                        assert_eq!(p.phase, 4);
                    }
                }
            }
            Op::Summary { offset } => {
                let mut mem = bytes(16 + size_of::<soapfilm_summary>());
                let out = mem
                    .as_mut_ptr()
                    .cast::<u8>()
                    .wrapping_add(usize::from(offset % 16));
                // SAFETY: as for step; `out` has room for a summary.
                let s = unsafe { T::summary(ctx, out.cast()) };
                if offset % 16 % 8 != 0 && !ctx.is_null() && converged {
                    assert_eq!(s, SOAPFILM_ERROR_MISALIGNED);
                }
                if s == SOAPFILM_OK {
                    assert!(converged);
                }
            }
            Op::ControlPoints { capacity, offset } => {
                let cap = usize::from(capacity);
                let off = usize::from(offset % 8);
                let mut mem = bytes(off + 3 * cap * size_of::<T>());
                let xyz = mem.as_mut_ptr().cast::<u8>().wrapping_add(off).cast::<T>();
                let mut count = usize::MAX;
                // SAFETY: as for step; `xyz` has room for `3 * cap` values.
                let s = unsafe { T::control_points(ctx, xyz, cap, &mut count) };
                if s == SOAPFILM_OK {
                    assert!(converged && count <= cap);
                } else if s == SOAPFILM_ERROR_BUFFER_TOO_SMALL {
                    assert!(count > cap);
                }
            }
            Op::Limit { face, u, v } => {
                let mut out = core::mem::MaybeUninit::<T::Limit>::uninit();
                // SAFETY: as for step; `out` is writable.
                let s = unsafe {
                    T::limit(
                        ctx,
                        face % 4096,
                        T::from_f64(u.0),
                        T::from_f64(v.0),
                        out.as_mut_ptr(),
                    )
                };
                if s == SOAPFILM_OK {
                    assert!(converged);
                }
            }
            Op::Height { x, y } => {
                let mut z = T::default();
                // SAFETY: as for step; `z` is writable.
                let s = unsafe {
                    T::height(
                        ctx,
                        T::from_f64(x.0 / 64.0),
                        T::from_f64(y.0 / 64.0),
                        &mut z,
                    )
                };
                if s == SOAPFILM_OK {
                    assert!(converged);
                }
            }
            Op::OtherType => {
                if !ctx.is_null() {
                    // SAFETY: the context's buffer has at least 16 readable bytes.
                    let s = unsafe { T::other_step(ctx, 1) };
                    assert_eq!(s, SOAPFILM_ERROR_NOT_INITIALIZED);
                }
            }
            Op::Moved => {
                if !ctx.is_null() {
                    let mut copy = bytes(ctx_len);
                    // SAFETY: both ranges are `ctx_len` bytes of live allocations.
                    unsafe {
                        core::ptr::copy_nonoverlapping(
                            ctx.cast::<u8>(),
                            copy.as_mut_ptr().cast::<u8>(),
                            ctx_len,
                        )
                    };
                    // SAFETY: the copy holds the magic word but another address.
                    let s = unsafe { T::step(copy.as_mut_ptr().cast(), 1) };
                    assert_eq!(s, SOAPFILM_ERROR_MOVED);
                }
            }
            Op::Zeroed => {
                let mut z = bytes(256);
                // SAFETY: 256 readable zero bytes.
                let s = unsafe { T::step(z.as_mut_ptr().cast(), 1) };
                assert_eq!(s, SOAPFILM_ERROR_NOT_INITIALIZED);
            }
        }
    }
    drop(buffers);
    drop(points_mem);
    drop(job_mem);
}

fuzz_target!(|input: Input| {
    if input.f32 {
        run::<f32>(&input)
    } else {
        run::<f64>(&input)
    }
});
