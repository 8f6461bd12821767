//! The roof-panel job on the core's panel pipeline, in `f32` from caller storage: the
//! job's boundary loop, the minimal graph spanning it, the pin-bed heights sampled from
//! the limit surface, and the summary both the device and the host print.
//!
//! Storage is four arrays sized by [`layout`] of the largest grid (a `const fn`, so the
//! firmware declares them as `static`s) plus the pins; a job on any grid up to that size
//! runs in them. The stencils at the panel's corners are [`PANEL_CLASSES`], generated on
//! the host by `build.rs` and kept in flash. A job too large for the storage is
//! [`JobError::Capacity`] (or [`JobError::Pins`]), never a panic.

use core::fmt;

use soapfilm_core::height::{HeightOptions, HeightStep};
use soapfilm_core::panel::{Panel, PanelError, PanelLayout, PanelStorage};
use soapfilm_core::quadrature::QuadratureOptions;
use soapfilm_core::Buffer;

use crate::job::{RoofJob, MAX_PINS};

include!(concat!(env!("OUT_DIR"), "/classes.rs"));

/// The solve's options for every job: stop after a step that moves no height by more
/// than `1e-5` of the boundary's size (Newton's error after it is about the square of
/// that), conjugate gradients to `1e-4` of the gradient.
pub const HEIGHT_OPTIONS: HeightOptions = HeightOptions {
    tol: 1e-5,
    max_steps: 60,
    cg_tol: 1e-4,
    cg_max_iter: 1000,
    quadrature: QuadratureOptions { grading: 2 },
};

/// Pins per job, at most: `MAX_PINS^2` heights.
pub const PINS: usize = MAX_PINS * MAX_PINS;

/// The storage of jobs on grids up to `grid x grid`.
pub const fn layout(grid: usize) -> PanelLayout {
    PanelLayout::new(soapfilm_core::grid::Grid::new(grid, grid))
}

/// Why a job failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobError {
    /// The storage is for a smaller grid.
    Capacity {
        /// Which arena of the panel's.
        buffer: Buffer,
        /// Elements needed.
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
    /// The pin buffer holds fewer than the job's `pins^2` heights.
    Pins {
        /// Heights needed.
        needed: usize,
        /// Heights provided.
        provided: usize,
    },
    /// The panel failed (its solve, sampling, or the mesh).
    Panel(PanelError),
    /// No point of the limit surface lies over a pin.
    PinNotFound {
        /// Pin row (y).
        row: u32,
        /// Pin column (x).
        column: u32,
    },
}

impl From<PanelError> for JobError {
    fn from(e: PanelError) -> Self {
        match e {
            PanelError::Capacity {
                buffer,
                needed,
                provided,
            } => JobError::Capacity {
                buffer,
                needed,
                provided,
            },
            e => JobError::Panel(e),
        }
    }
}

impl fmt::Display for JobError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            JobError::Capacity {
                buffer,
                needed,
                provided,
            } => write!(
                f,
                "capacity exceeded: the {buffer} buffer holds {provided} elements, {needed} are needed"
            ),
            JobError::Pins { needed, provided } => write!(
                f,
                "capacity exceeded: the pins buffer holds {provided} elements, {needed} are needed"
            ),
            JobError::Panel(e) => write!(f, "{e}"),
            JobError::PinNotFound { row, column } => write!(
                f,
                "pin row {row} column {column}: no point of the limit surface found over it"
            ),
        }
    }
}

/// A phase of a job, reported to [`Progress::done`] when it ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// The grid, its tagged control mesh and the Hessian's pattern are laid out.
    Setup,
    /// One step of the solve.
    Step(HeightStep<f32>),
    /// Area and curvature of the final surface.
    Measures,
    /// The pin heights are sampled.
    Pins,
}

/// Sees the phases of a job as they end (the firmware reads its clock there).
pub trait Progress {
    /// Called when `phase` has ended.
    fn done(&mut self, phase: &Phase);
}

/// Ignores the phases.
pub struct Quiet;

impl Progress for Quiet {
    fn done(&mut self, _: &Phase) {}
}

/// What a solved panel reports: everything in it is the same bits on every platform.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PanelSummary {
    /// The job.
    pub job: RoofJob,
    /// Control vertices.
    pub control_vertices: usize,
    /// Steps taken.
    pub steps: u32,
    /// Largest |H| at the seven points of every face.
    pub max_abs_h: f32,
    /// Area of the limit surface.
    pub area: f32,
    /// Hash of the bits of the final control points ([`ControlMesh::positions_hash`]).
    ///
    /// [`ControlMesh::positions_hash`]: soapfilm_core::ControlMesh::positions_hash
    pub hash: u64,
    /// Hash of the bits of the pin heights ([`pins_hash`]).
    pub pins_hash: u64,
    /// Bytes of the job's arenas ([`PanelLayout::bytes`]) for its own grid.
    pub arena_bytes: usize,
}

impl fmt::Display for PanelSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "summary: grid {} control_vertices {} steps {} max_abs_h {} area {} hash {:016x} pins {}x{} pins_hash {:016x} arena_bytes {}",
            self.job.grid,
            self.control_vertices,
            self.steps,
            self.max_abs_h,
            self.area,
            self.hash,
            self.job.pins,
            self.job.pins,
            self.pins_hash,
            self.arena_bytes,
        )
    }
}

/// One row of the pin bed as printed: `pins row R y Y: z0 z1 ...`.
pub struct PinRow<'a> {
    /// Row number (along y).
    pub row: usize,
    /// The row's y coordinate.
    pub y: f32,
    /// Heights along x.
    pub heights: &'a [f32],
}

impl fmt::Display for PinRow<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "pins row {} y {}:", self.row, self.y)?;
        for z in self.heights {
            write!(f, " {z}")?;
        }
        Ok(())
    }
}

/// The rows of a job's pin bed, `heights` being the `pins^2` heights row by row.
pub fn pin_rows<'a>(job: &RoofJob, heights: &'a [f32]) -> impl Iterator<Item = PinRow<'a>> {
    let p = job.pins;
    let depth = job.size[1];
    heights
        .chunks(p)
        .take(p)
        .enumerate()
        .map(move |(row, heights)| PinRow {
            row,
            y: pin_coordinate(row, p, depth),
            heights,
        })
}

/// The coordinate of pin `k` of `pins` along a side of length `len`: the centre of its
/// cell.
pub fn pin_coordinate(k: usize, pins: usize, len: f32) -> f32 {
    (k as f32 + 0.5) / pins as f32 * len
}

/// FNV-1a hash of the bits of `heights` (little-endian `f32`).
pub fn pins_hash(heights: &[f32]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for z in heights {
        for b in z.to_bits().to_le_bytes() {
            hash ^= u64::from(b);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    }
    hash
}

/// Samples the pin bed of `job` from the solved panel into `heights` (row by row).
pub fn sample_pins(
    panel: &Panel<'_, f32>,
    job: &RoofJob,
    heights: &mut [f32],
) -> Result<(), JobError> {
    let p = job.pins;
    for row in 0..p {
        let y = pin_coordinate(row, p, job.size[1]);
        for column in 0..p {
            let x = pin_coordinate(column, p, job.size[0]);
            heights[row * p + column] = match panel.height_at(x, y) {
                Ok(z) => z,
                Err(PanelError::NoPoint) => {
                    return Err(JobError::PinNotFound {
                        row: row as u32,
                        column: column as u32,
                    })
                }
                Err(e) => return Err(e.into()),
            };
        }
    }
    Ok(())
}

/// Runs `job` in `storage`: builds the panel, solves it in `f32`, measures the surface
/// and samples the pin bed into `pins` (`pins^2` heights, row by row); `progress` sees
/// each phase end.
pub fn run_job(
    job: &RoofJob,
    storage: PanelStorage<'_, f32>,
    pins: &mut [f32],
    progress: &mut impl Progress,
) -> Result<PanelSummary, JobError> {
    let p = job.pins;
    if pins.len() < p * p {
        return Err(JobError::Pins {
            needed: p * p,
            provided: pins.len(),
        });
    }
    let grid = job.control_grid();
    let mut panel = Panel::new(
        grid,
        |k| job.boundary_point(k),
        &PANEL_CLASSES,
        HEIGHT_OPTIONS,
        storage,
    )?;
    progress.done(&Phase::Setup);
    let steps = panel.solve(HEIGHT_OPTIONS.max_steps, |r| {
        progress.done(&Phase::Step(*r))
    })?;
    let m = panel.measures()?;
    progress.done(&Phase::Measures);
    let heights = &mut pins[..p * p];
    sample_pins(&panel, job, heights)?;
    progress.done(&Phase::Pins);
    Ok(PanelSummary {
        job: *job,
        control_vertices: panel.mesh().vertex_count(),
        steps,
        max_abs_h: m.max_abs_h,
        area: m.area,
        hash: panel.mesh().positions_hash(),
        pins_hash: pins_hash(heights),
        arena_bytes: PanelLayout::new(grid).bytes::<f32>(),
    })
}
