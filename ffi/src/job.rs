//! The safe half of the C interface: a job's checks, the layout of its one work buffer,
//! and the context at the buffer's start that runs the panel job in slices.
//!
//! `lib.rs` turns C pointers into the slices and references used here; nothing in this
//! module is `unsafe`.
#![forbid(unsafe_code)]

use core::mem::{align_of, size_of};

use soapfilm_core::classes::StencilClasses;
use soapfilm_core::eval::evaluate;
use soapfilm_core::grid::{refine_loop, Grid, MIN_SQUARES};
use soapfilm_core::height::HeightOptions;
use soapfilm_core::panel::{JobPhase, JobStatus, PanelJob, PanelLayout, PanelStorage};
use soapfilm_core::quadrature::QuadratureOptions;
use soapfilm_core::work::Budget;
use soapfilm_core::{Scalar, Vec3};

use crate::status::{of_eval, of_panel, soapfilm_status, soapfilm_status::*};
use crate::types::{soapfilm_options, soapfilm_phase, soapfilm_progress, soapfilm_summary};

mod f32_classes {
    include!(concat!(env!("OUT_DIR"), "/classes_f32.rs"));
}
mod f64_classes {
    include!(concat!(env!("OUT_DIR"), "/classes_f64.rs"));
}

/// The scalar types of the interface: each with its stencil classes (in flash) and the
/// magic word that marks its contexts.
pub trait Real: Scalar {
    /// Marks an initialized context of this type.
    const MAGIC: u64;
    /// The panel corners' stencil classes.
    fn classes() -> &'static StencilClasses<'static, Self>;
}

impl Real for f32 {
    const MAGIC: u64 = u64::from_le_bytes(*b"soapf32\x01");
    fn classes() -> &'static StencilClasses<'static, f32> {
        &f32_classes::CLASSES_F32
    }
}

impl Real for f64 {
    const MAGIC: u64 = u64::from_le_bytes(*b"soapf64\x01");
    fn classes() -> &'static StencilClasses<'static, f64> {
        &f64_classes::CLASSES_F64
    }
}

/// The f64 panel classes (for tests that run the core directly).
pub fn f64_table() -> &'static StencilClasses<'static, f64> {
    f64::classes()
}

/// Most refinements of a job's grid (`soapfilm_job_f32.level`).
pub const SOAPFILM_MAX_LEVEL: u32 = 6;
/// Most points of a job's loop.
pub const SOAPFILM_MAX_POINTS: u32 = 65536;
/// Fewest points of a loop: four sides of two segments.
pub const SOAPFILM_MIN_POINTS: u32 = 8;
const _: () = assert!(SOAPFILM_MIN_POINTS as usize == 4 * MIN_SQUARES);

/// The defaults of `soapfilm_options`: the Rust firmware's.
pub(crate) const DEFAULT_OPTIONS: soapfilm_options = soapfilm_options {
    tolerance: 1e-5,
    max_steps: 60,
    cg_tolerance: 1e-4,
    cg_max_iterations: 1000,
};

/// A job that passed every check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checked {
    /// Points of the caller's loop.
    pub points: usize,
    /// The loop index of corner 0 (where the grid's loop starts).
    pub start: usize,
    /// The grid of the caller's loop.
    pub grid: Grid,
    /// Refinements.
    pub level: u32,
    /// The grid solved on.
    pub fine: Grid,
    /// The solve's options.
    pub options: HeightOptions,
}

/// Checks a job: `coords` holds `3 * points` coordinates (the caller's loop).
pub fn check<T: Real>(
    coords: &[T],
    corners: [u32; 4],
    level: u32,
    options: &soapfilm_options,
) -> Result<Checked, soapfilm_status> {
    let n = coords.len() / 3;
    if n < SOAPFILM_MIN_POINTS as usize {
        return Err(SOAPFILM_ERROR_LOOP_TOO_SHORT);
    }
    if corners.iter().any(|&c| c as usize >= n) {
        return Err(SOAPFILM_ERROR_CORNER_OUT_OF_RANGE);
    }
    let side = |k: usize| (corners[(k + 1) % 4] as usize + n - corners[k] as usize) % n;
    let sides = [side(0), side(1), side(2), side(3)];
    if sides.contains(&0) || sides.iter().sum::<usize>() != n {
        return Err(SOAPFILM_ERROR_CORNERS_OUT_OF_ORDER);
    }
    if sides.iter().any(|&s| s < MIN_SQUARES) {
        return Err(SOAPFILM_ERROR_LOOP_TOO_SHORT);
    }
    if sides[0] != sides[2] || sides[1] != sides[3] {
        return Err(SOAPFILM_ERROR_SIDES_UNEQUAL);
    }
    let (m, k) = (sides[0], sides[1]);
    // The flash table holds the square grids' corners and those of every grid with 4 or
    // more segments per side.
    if m != k && (m < 4 || k < 4) {
        return Err(SOAPFILM_ERROR_UNSUPPORTED_GRID);
    }
    if level > SOAPFILM_MAX_LEVEL {
        return Err(SOAPFILM_ERROR_TOO_LARGE);
    }
    let fine = Grid::new(m << level, k << level);
    if !fine.mesh_layout().fits::<u16>() {
        return Err(SOAPFILM_ERROR_TOO_LARGE);
    }
    if coords.iter().any(|x| !x.is_finite()) {
        return Err(SOAPFILM_ERROR_NOT_FINITE);
    }
    let o = options;
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if !positive(o.tolerance)
        || !positive(o.cg_tolerance)
        || o.cg_tolerance >= 1.0
        || o.max_steps == 0
        || o.cg_max_iterations == 0
    {
        return Err(SOAPFILM_ERROR_BAD_OPTION);
    }
    Ok(Checked {
        points: n,
        start: corners[0] as usize,
        grid: Grid::new(m, k),
        level,
        fine,
        options: HeightOptions {
            tol: o.tolerance,
            max_steps: o.max_steps,
            cg_tol: o.cg_tolerance,
            cg_max_iter: o.cg_max_iterations,
            quadrature: QuadratureOptions::default(),
        },
    })
}

/// Where everything lies in a job's work buffer: the context first, then the loop's
/// scratch (two halves for refining it), then the panel's four arenas.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BufferLayout {
    /// Bytes in all.
    pub bytes: usize,
    /// Alignment of the buffer's start.
    pub align: usize,
    /// Byte offset and scalar count of the loop scratch.
    pub scratch: (usize, usize),
    /// Byte offsets of the `u16`, `u8`, `u32` and scalar arenas.
    pub arenas: [usize; 4],
    /// The arenas' element counts.
    pub panel: PanelLayout,
}

/// The layout of `job`'s buffer for scalar type `T`.
pub fn layout<T: Real>(job: &Checked) -> BufferLayout {
    let panel = PanelLayout::new(job.fine);
    let up = |at: usize, align: usize| at.div_ceil(align) * align;
    let scratch_len = 2 * 3 * job.fine.boundary_points();
    let scratch = up(size_of::<Context<T>>(), align_of::<T>());
    let u16s = up(scratch + scratch_len * size_of::<T>(), 2);
    let u8s = u16s + 2 * panel.u16s();
    let u32s = up(u8s + panel.u8s(), 4);
    let scalars = up(u32s + 4 * panel.u32s(), align_of::<T>());
    let end = scalars + size_of::<T>() * panel.scalars();
    let align = align_of::<Context<T>>().max(align_of::<T>());
    BufferLayout {
        bytes: up(end, align),
        align,
        scratch: (scratch, scratch_len),
        arenas: [u16s, u8s, u32s, scalars],
        panel,
    }
}

/// The state of a job, at the start of its work buffer; `#[repr(C)]` so the magic word
/// and the address come first, where a call checks them before anything else.
#[repr(C)]
pub struct Context<T: Real> {
    /// [`Real::MAGIC`] once initialized.
    pub magic: u64,
    /// The context's address at `init` (a moved buffer no longer matches).
    pub address: usize,
    job: PanelJob<'static, T>,
    calls: u64,
}

impl<T: Real> Context<T> {
    /// Lays the job out: the caller's loop rotated to start at corner 0 and refined
    /// `job.level` times in `scratch`, then the panel job started in `storage` (its grid
    /// from the loop; the rest is [`Self::step`]'s). `address` is where the context will
    /// live.
    pub fn new(
        job: &Checked,
        coords: &[T],
        scratch: &mut [T],
        storage: PanelStorage<'static, T>,
        address: usize,
    ) -> Result<Self, soapfilm_status> {
        let total = job.fine.boundary_points();
        let (a, b) = scratch.split_at_mut(3 * total);
        let (a, _) = a.as_chunks_mut::<3>();
        let (b, _) = b.as_chunks_mut::<3>();
        let n = job.points;
        for (k, p) in a[..n].iter_mut().enumerate() {
            let at = 3 * ((job.start + k) % n);
            *p = [coords[at], coords[at + 1], coords[at + 2]];
        }
        // Refine back and forth between the halves; `in_a`: the current loop is in `a`.
        let (mut g, mut in_a) = (job.grid, true);
        for _ in 0..job.level {
            let len = g.boundary_points();
            let r = if in_a {
                refine_loop(g, &a[..len], b)
            } else {
                refine_loop(g, &b[..len], a)
            };
            g = r.map_err(|_| SOAPFILM_ERROR_INTERNAL)?;
            in_a = !in_a;
        }
        let fine: &[Vec3<T>] = if in_a { a } else { b };
        let panel = PanelJob::start(g, |k| fine[k], T::classes(), job.options, storage)
            .map_err(of_panel)?;
        Ok(Context {
            magic: T::MAGIC,
            address,
            job: panel,
            calls: 0,
        })
    }

    /// One bounded call: about `units` thousand Cortex-M4F instructions of work (at least
    /// one item). A finished job returns `SOAPFILM_CONVERGED` again and a failed one its
    /// error, without work (and without counting the call).
    pub fn step(&mut self, units: u32) -> soapfilm_status {
        if let Some(e) = self.job.error() {
            return of_panel(e);
        }
        if self.job.phase() == JobPhase::Done {
            return SOAPFILM_CONVERGED;
        }
        self.calls += 1;
        match self.job.advance(&mut Budget::units(units)) {
            Ok(JobStatus::Done) => SOAPFILM_CONVERGED,
            Ok(JobStatus::Running) => SOAPFILM_RUNNING,
            Err(e) => of_panel(e),
        }
    }

    /// Where the solve stands.
    pub fn progress(&self) -> soapfilm_progress {
        use soapfilm_phase::*;
        let phase = match self.job.phase() {
            JobPhase::Mesh => SOAPFILM_PHASE_MESH,
            JobPhase::Pattern => SOAPFILM_PHASE_PATTERN,
            JobPhase::Solve => SOAPFILM_PHASE_SOLVE,
            JobPhase::Measures => SOAPFILM_PHASE_MEASURES,
            JobPhase::Done => SOAPFILM_PHASE_DONE,
            JobPhase::Failed => SOAPFILM_PHASE_FAILED,
        };
        soapfilm_progress {
            phase: phase as u32,
            steps: self.job.panel().map_or(0, |p| p.flow().steps()),
            calls: self.calls,
        }
    }

    /// The solved panel's summary.
    pub fn summary(&self) -> Result<soapfilm_summary, soapfilm_status> {
        let (panel, m) = self.solved()?;
        let g = panel.grid();
        let mesh = panel.mesh();
        Ok(soapfilm_summary {
            grid_m: g.m as u32,
            grid_n: g.n as u32,
            control_points: mesh.vertex_count() as u32,
            faces: mesh.face_count() as u32,
            steps: panel.flow().steps(),
            area: m.area.to_f64(),
            max_abs_h: m.max_abs_h.to_f64(),
            max_abs_h_interior: m.max_abs_h_interior.to_f64(),
            positions_hash: mesh.positions_hash(),
            calls: self.calls,
        })
    }

    /// The solved control points into `out` (`x y z` each); how many there are, or
    /// `(SOAPFILM_ERROR_BUFFER_TOO_SMALL, count)` when `out` holds fewer.
    pub fn control_points(&self, out: &mut [T]) -> Result<usize, (soapfilm_status, usize)> {
        let (panel, _) = self.solved().map_err(|e| (e, 0))?;
        let pos = panel.mesh().positions();
        if out.len() < 3 * pos.len() {
            return Err((SOAPFILM_ERROR_BUFFER_TOO_SMALL, pos.len()));
        }
        for (o, p) in out.chunks_exact_mut(3).zip(pos) {
            o.copy_from_slice(p);
        }
        Ok(pos.len())
    }

    /// The limit surface at `(u, v)` of `face`: position, unit normal, mean curvature
    /// (`None` where the point is singular).
    #[allow(clippy::type_complexity)]
    pub fn limit(
        &self,
        face: u32,
        u: T,
        v: T,
    ) -> Result<(Vec3<T>, Vec3<T>, Option<T>), soapfilm_status> {
        let (panel, _) = self.solved()?;
        if !(u.is_finite() && v.is_finite()) {
            return Err(SOAPFILM_ERROR_NOT_FINITE);
        }
        let p = evaluate(panel.mesh(), face as usize, u, v).map_err(of_eval)?;
        let h = if p.singular { None } else { p.mean_curvature() };
        Ok((p.position, p.normal(), h))
    }

    /// The surface's height over `(x, y)`.
    pub fn height(&self, x: T, y: T) -> Result<T, soapfilm_status> {
        let (panel, _) = self.solved()?;
        if !(x.is_finite() && y.is_finite()) {
            return Err(SOAPFILM_ERROR_NOT_FINITE);
        }
        panel.height_at(x, y).map_err(of_panel)
    }

    #[allow(clippy::type_complexity)]
    fn solved(
        &self,
    ) -> Result<
        (
            &soapfilm_core::panel::Panel<'static, T>,
            soapfilm_core::height::HeightMeasures<T>,
        ),
        soapfilm_status,
    > {
        match (self.job.panel(), self.job.measures()) {
            (Some(p), Some(m)) => Ok((p, m)),
            _ => Err(SOAPFILM_ERROR_NOT_SOLVED),
        }
    }
}
