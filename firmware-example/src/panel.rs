//! The roof panel's control mesh over caller buffers, its solve by the core's flow in
//! `f32`, and the pin-bed heights sampled from the limit surface.
//!
//! Every buffer comes from the caller ([`PanelBuffers`]); [`PanelStorage`] holds them as
//! one value sized at compile time for a largest grid (put it in a `static`), and a job
//! on any grid up to that size runs in it. A job too large for the buffers is a
//! [`JobError::Capacity`] (or the core's own capacity error), never a panic.

use core::fmt;

use soapfilm_core::flow::{Flow, FlowError, FlowLayout, StepReport};
use soapfilm_core::mesh::ControlMesh;
use soapfilm_core::tables::StencilWorkspace;
use soapfilm_core::{evaluate, EvalError, MeshError};

pub use crate::grid::{
    corner_vertices, panel_faces, panel_mesh_layout, panel_vertices, FLOW_OPTIONS, INITIAL_LIFT,
};
use crate::grid::{flow_arenas, panel_mesh, ArenaError};
use crate::job::{RoofJob, MAX_PINS};

include!(concat!(env!("OUT_DIR"), "/arenas.rs"));

/// `u32` words of the flow arena of a `grid x grid` panel (exact: counted by the core at
/// build time; `grid` at most [`ARENA_TABLE_GRID`], the firmware's `SOAPFILM_GRID`).
pub const fn flow_words(grid: usize) -> usize {
    FLOW_ARENAS[grid].0
}

/// Scalars of the flow arena of a `grid x grid` panel (as [`flow_words`]).
pub const fn flow_scalars(grid: usize) -> usize {
    FLOW_ARENAS[grid].1
}

/// The caller's buffers for one panel job.
pub struct PanelBuffers<'a> {
    /// Control points, at least `(grid + 1)^2`.
    pub positions: &'a mut [[f32; 3]],
    /// Triangles, at least `2 grid^2`.
    pub faces: &'a mut [[u32; 3]],
    /// The mesh's `u32` words ([`MeshLayout::words`](soapfilm_core::MeshLayout::words)).
    pub mesh_words: &'a mut [u32],
    /// The mesh's bytes ([`MeshLayout::bytes`](soapfilm_core::MeshLayout::bytes)).
    pub mesh_bytes: &'a mut [u8],
    /// The mesh's scalars ([`MeshLayout::scalars`](soapfilm_core::MeshLayout::scalars)).
    pub mesh_scalars: &'a mut [f32],
    /// The flow's `u32` arena ([`flow_words`]).
    pub flow_words: &'a mut [u32],
    /// The flow's scalar arena ([`flow_scalars`]).
    pub flow_scalars: &'a mut [f32],
    /// Scratch for irregular stencils.
    pub workspace: &'a mut StencilWorkspace<f32>,
    /// Pin heights, at least `pins^2`.
    pub pins: &'a mut [f32],
}

/// All buffers of a panel job as one value, sized for grids up to `G` by the const
/// parameters (use [`panel_storage!`](crate::panel_storage) to spell the type).
pub struct PanelStorage<
    const V: usize,
    const F: usize,
    const MW: usize,
    const MB: usize,
    const MS: usize,
    const FW: usize,
    const FS: usize,
> {
    positions: [[f32; 3]; V],
    faces: [[u32; 3]; F],
    mesh_words: [u32; MW],
    mesh_bytes: [u8; MB],
    mesh_scalars: [f32; MS],
    flow_words: [u32; FW],
    flow_scalars: [f32; FS],
    pins: [f32; MAX_PINS * MAX_PINS],
}

/// The type of [`PanelStorage`] for grids up to `$grid`.
#[macro_export]
macro_rules! panel_storage {
    ($grid:expr) => {
        $crate::panel::PanelStorage<
            { $crate::panel::panel_vertices($grid) },
            { $crate::panel::panel_faces($grid) },
            { $crate::panel::panel_mesh_layout($grid).words() },
            { $crate::panel::panel_mesh_layout($grid).bytes() },
            { $crate::panel::panel_mesh_layout($grid).scalars() },
            { $crate::panel::flow_words($grid) },
            { $crate::panel::flow_scalars($grid) },
        >
    };
}

impl<
        const V: usize,
        const F: usize,
        const MW: usize,
        const MB: usize,
        const MS: usize,
        const FW: usize,
        const FS: usize,
    > Default for PanelStorage<V, F, MW, MB, MS, FW, FS>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<
        const V: usize,
        const F: usize,
        const MW: usize,
        const MB: usize,
        const MS: usize,
        const FW: usize,
        const FS: usize,
    > PanelStorage<V, F, MW, MB, MS, FW, FS>
{
    /// Zeroed storage (for a `static`).
    pub const fn new() -> Self {
        PanelStorage {
            positions: [[0.0; 3]; V],
            faces: [[0; 3]; F],
            mesh_words: [0; MW],
            mesh_bytes: [0; MB],
            mesh_scalars: [0.0; MS],
            flow_words: [0; FW],
            flow_scalars: [0.0; FS],
            pins: [0.0; MAX_PINS * MAX_PINS],
        }
    }

    /// The buffers, borrowed for one job, with the stencil workspace kept apart (the
    /// core builds it at run time only).
    pub fn buffers<'a>(&'a mut self, workspace: &'a mut StencilWorkspace<f32>) -> PanelBuffers<'a> {
        PanelBuffers {
            positions: &mut self.positions,
            faces: &mut self.faces,
            mesh_words: &mut self.mesh_words,
            mesh_bytes: &mut self.mesh_bytes,
            mesh_scalars: &mut self.mesh_scalars,
            flow_words: &mut self.flow_words,
            flow_scalars: &mut self.flow_scalars,
            workspace,
            pins: &mut self.pins,
        }
    }
}

/// Why a job failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobError {
    /// A caller buffer is too small for the job.
    Capacity {
        /// Which buffer: "positions", "faces", "pins".
        buffer: &'static str,
        /// Elements needed.
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
    /// The control mesh was rejected (or its buffers are too small).
    Mesh(MeshError),
    /// A limit point could not be evaluated.
    Eval(EvalError),
    /// The flow failed (capacity of its arenas, divergence).
    Flow(FlowError),
    /// The flow did not converge within its steps.
    NotConverged {
        /// Steps taken.
        steps: u32,
    },
    /// No point of the limit surface lies over a pin (Newton did not converge).
    PinNotFound {
        /// Pin row (y).
        row: u32,
        /// Pin column (x).
        column: u32,
    },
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
            JobError::Mesh(e) => write!(f, "control mesh: {e}"),
            JobError::Eval(e) => write!(f, "evaluation: {e}"),
            JobError::Flow(e) => write!(f, "flow: {e}"),
            JobError::NotConverged { steps } => {
                write!(f, "flow: not converged after {steps} steps")
            }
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
    /// The control mesh is built and tagged.
    Mesh,
    /// The flow's tables are built: quadrature stencils, matrix pattern, normal masks.
    Tables,
    /// One step of the flow.
    Step(StepReport<f32>),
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
    /// Area of the limit surface.
    pub area: f32,
    /// Largest |H| over the quadrature points.
    pub max_abs_h: f32,
    /// Hash of the bits of the final control points ([`ControlMesh::positions_hash`]).
    pub hash: u64,
    /// Hash of the bits of the pin heights ([`pins_hash`]).
    pub pins_hash: u64,
    /// The flow's arena sizes and counts.
    pub layout: FlowLayout,
}

impl fmt::Display for PanelSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "summary: grid {} control_vertices {} steps {} max_abs_h {} area {} hash {:016x} pins {}x{} pins_hash {:016x} arena_words {} arena_scalars {}",
            self.job.grid,
            self.control_vertices,
            self.steps,
            self.max_abs_h,
            self.area,
            self.hash,
            self.job.pins,
            self.job.pins,
            self.pins_hash,
            self.layout.words,
            self.layout.scalars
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

fn need(buffer: &'static str, needed: usize, provided: usize) -> Result<(), JobError> {
    if provided < needed {
        return Err(JobError::Capacity {
            buffer,
            needed,
            provided,
        });
    }
    Ok(())
}

/// Builds the job's tagged control mesh (corners fixed, edges creased) in the mesh
/// buffers of `buf`.
pub fn build_mesh<'m>(
    job: &RoofJob,
    buf: &'m mut PanelBuffers<'_>,
) -> Result<ControlMesh<'m, f32>, JobError> {
    let PanelBuffers {
        positions,
        faces,
        mesh_words,
        mesh_bytes,
        mesh_scalars,
        ..
    } = buf;
    mesh_over(job, positions, faces, mesh_words, mesh_bytes, mesh_scalars)
}

fn mesh_over<'m>(
    job: &RoofJob,
    positions: &'m mut [[f32; 3]],
    faces: &'m mut [[u32; 3]],
    words: &'m mut [u32],
    bytes: &'m mut [u8],
    scalars: &'m mut [f32],
) -> Result<ControlMesh<'m, f32>, JobError> {
    let (nv, nf) = (panel_vertices(job.grid), panel_faces(job.grid));
    need("positions", nv, positions.len())?;
    need("faces", nf, faces.len())?;
    panel_mesh(
        job,
        &mut positions[..nv],
        &mut faces[..nf],
        words,
        bytes,
        scalars,
    )
    .map_err(JobError::Mesh)
}

/// The face and `(u, v)` at grid parameter `(s, t)` in `[0, grid]^2` (the control
/// grid's own coordinates), and whether it is the lower triangle of its square.
fn locate(grid: usize, s: f32, t: f32) -> (usize, f32, f32, bool) {
    let cell = |x: f32| (x as usize).min(grid - 1);
    let (i, j) = (cell(s), cell(t));
    let (fs, ft) = (s - i as f32, t - j as f32);
    let square = j * grid + i;
    if fs >= ft {
        let u = fs - ft;
        (2 * square, u, ft.min(1.0 - u), true)
    } else {
        let u = fs;
        (2 * square + 1, u, (ft - fs).min(1.0 - u), false)
    }
}

/// Newton iterations allowed per pin.
const PIN_ITERATIONS: u32 = 16;

/// The height of the limit surface over `(x, y)`: Newton on the grid parameter, the
/// limit's `x, y` inverted within each face, walking across faces as `(s, t)` moves.
pub fn height_over(
    mesh: &ControlMesh<'_, f32>,
    job: &RoofJob,
    x: f32,
    y: f32,
) -> Result<Option<f32>, EvalError> {
    let n = job.grid as f32;
    let [w, d] = job.size;
    let (mut s, mut t) = (x / w * n, y / d * n);
    let tol = 1e-6 * w.max(d);
    for _ in 0..PIN_ITERATIONS {
        let (face, u, v, lower) = locate(job.grid, s, t);
        let p = evaluate(mesh, face, u, v)?;
        let (ps, pt) = if lower {
            ([p.du[0], p.du[1]], [p.dv[0] - p.du[0], p.dv[1] - p.du[1]])
        } else {
            ([p.du[0] - p.dv[0], p.du[1] - p.dv[1]], [p.dv[0], p.dv[1]])
        };
        let (rx, ry) = (x - p.position[0], y - p.position[1]);
        if rx.abs() <= tol && ry.abs() <= tol {
            return Ok(Some(p.position[2]));
        }
        let det = ps[0] * pt[1] - pt[0] * ps[1];
        if det == 0.0 || !det.is_finite() {
            return Ok(None);
        }
        let ds = (rx * pt[1] - pt[0] * ry) / det;
        let dt = (ps[0] * ry - rx * ps[1]) / det;
        s = (s + ds).clamp(0.0, n);
        t = (t + dt).clamp(0.0, n);
    }
    Ok(None)
}

/// Samples the pin bed of `job` from the limit surface into `heights` (row by row).
pub fn sample_pins(
    mesh: &ControlMesh<'_, f32>,
    job: &RoofJob,
    heights: &mut [f32],
) -> Result<(), JobError> {
    let p = job.pins;
    need("pins", p * p, heights.len())?;
    for row in 0..p {
        let y = pin_coordinate(row, p, job.size[1]);
        for column in 0..p {
            let x = pin_coordinate(column, p, job.size[0]);
            heights[row * p + column] = height_over(mesh, job, x, y)
                .map_err(JobError::Eval)?
                .ok_or(JobError::PinNotFound {
                    row: row as u32,
                    column: column as u32,
                })?;
        }
    }
    Ok(())
}

/// Runs `job` in `buf`: builds the mesh, runs the flow in `f32`, measures the surface and
/// samples the pin bed into `buf.pins` (`pins^2` heights, row by row); `progress` sees
/// each phase end. A run that does not converge is [`JobError::NotConverged`].
pub fn run_job(
    job: &RoofJob,
    buf: &mut PanelBuffers<'_>,
    progress: &mut impl Progress,
) -> Result<PanelSummary, JobError> {
    let PanelBuffers {
        positions,
        faces,
        mesh_words,
        mesh_bytes,
        mesh_scalars,
        flow_words,
        flow_scalars,
        workspace,
        pins,
    } = buf;
    let p = job.pins;
    need("pins", p * p, pins.len())?;
    let mut mesh = mesh_over(job, positions, faces, mesh_words, mesh_bytes, mesh_scalars)?;
    progress.done(&Phase::Mesh);
    let opts = FLOW_OPTIONS;
    let mut flow =
        Flow::new(&mut mesh, opts, flow_words, flow_scalars, workspace).map_err(JobError::Flow)?;
    let layout = *flow.layout();
    progress.done(&Phase::Tables);
    let mut converged = false;
    for _ in 0..opts.max_steps {
        let r = flow.step().map_err(JobError::Flow)?;
        progress.done(&Phase::Step(r));
        if flow.converged(&r) {
            converged = true;
            break;
        }
        // As the host CLI does: finish along the normals if the full update keeps sliding.
        if r.step == opts.max_steps / 2 {
            flow.set_normal_only(true);
        }
    }
    let steps = flow.steps();
    if !converged {
        return Err(JobError::NotConverged { steps });
    }
    let m = flow.measures().map_err(JobError::Flow)?;
    progress.done(&Phase::Measures);
    let heights = &mut pins[..p * p];
    sample_pins(&mesh, job, heights)?;
    progress.done(&Phase::Pins);
    Ok(PanelSummary {
        job: *job,
        control_vertices: mesh.vertex_count(),
        steps,
        area: m.area,
        max_abs_h: m.max_abs_h,
        hash: mesh.positions_hash(),
        pins_hash: pins_hash(heights),
        layout,
    })
}

/// The flow's arena sizes for `job` (builds the mesh in `buf` and counts).
pub fn flow_layout(job: &RoofJob, buf: &mut PanelBuffers<'_>) -> Result<FlowLayout, JobError> {
    let PanelBuffers {
        positions,
        faces,
        mesh_words,
        mesh_bytes,
        mesh_scalars,
        workspace,
        ..
    } = buf;
    let (nv, nf) = (panel_vertices(job.grid), panel_faces(job.grid));
    need("positions", nv, positions.len())?;
    need("faces", nf, faces.len())?;
    flow_arenas(
        job,
        &mut positions[..nv],
        &mut faces[..nf],
        mesh_words,
        mesh_bytes,
        mesh_scalars,
        workspace,
    )
    .map_err(|e| match e {
        ArenaError::Mesh(e) => JobError::Mesh(e),
        ArenaError::Flow(e) => JobError::Flow(e),
    })
}
