//! The panel's control grid: vertex and face numbering, corners, the initial control
//! points of a job, the flow's options, and the flow arenas a grid needs.
//!
//! Shared with `build.rs`, which runs [`flow_arenas`] on the host for every grid the
//! firmware may hold and writes the exact sizes its static storage is declared with.

use soapfilm_core::flow::{FlowError, FlowLayout, FlowOptions};
use soapfilm_core::mesh::{ControlMesh, MeshError, MeshLayout, TagOptions};
use soapfilm_core::quadrature::QuadratureOptions;
use soapfilm_core::tables::StencilWorkspace;

use crate::job::RoofJob;

/// Control vertices of a `grid x grid` panel.
pub const fn panel_vertices(grid: usize) -> usize {
    (grid + 1) * (grid + 1)
}
/// Triangles of a `grid x grid` panel.
pub const fn panel_faces(grid: usize) -> usize {
    2 * grid * grid
}
/// The mesh buffers' layout of a `grid x grid` panel.
pub const fn panel_mesh_layout(grid: usize) -> MeshLayout {
    MeshLayout::new(panel_vertices(grid), panel_faces(grid))
}

/// The flow options of every job (the host CLI's steady-state iteration with Anderson
/// acceleration, stopping at a normal change of `1e-5` of the boundary's size).
pub const FLOW_OPTIONS: FlowOptions = FlowOptions {
    tau: None,
    tol: 1e-5,
    settle: 2,
    max_steps: 60,
    cg_tol: 1e-6,
    cg_max_iter: 5000,
    regularize: 0.0,
    normal_only: false,
    anderson: 3,
    quadrature: QuadratureOptions { grading: 2 },
};

/// How far the interior starts above the boundary's Coons patch (the flow brings it back).
pub const INITIAL_LIFT: f32 = 0.2;

/// The panel's four corners (vertex numbers) for a `grid x grid` control grid.
pub fn corner_vertices(grid: usize) -> [u32; 4] {
    let n = grid as u32;
    [0, n, (n + 1) * (n + 1) - 1, n * (n + 1)]
}

/// The height of the boundary's Coons patch at `(x, y)` in `[0, 1]^2`: the corners
/// interpolated bilinearly, each edge sagging as a parabola; the interior lifted off it.
fn initial_height(job: &RoofJob, x: f32, y: f32) -> f32 {
    let [h0, h1, h2, h3] = job.corners;
    let bilinear = (1.0 - y) * ((1.0 - x) * h0 + x * h1) + y * ((1.0 - x) * h3 + x * h2);
    let sag_x = 4.0 * job.sag * x * (1.0 - x);
    let sag_y = 4.0 * job.sag * y * (1.0 - y);
    let on_x_edge = y == 0.0 || y == 1.0;
    let on_y_edge = x == 0.0 || x == 1.0;
    match (on_x_edge, on_y_edge) {
        (true, true) => bilinear,
        (true, false) => bilinear - sag_x,
        (false, true) => bilinear - sag_y,
        (false, false) => bilinear - sag_x - sag_y + INITIAL_LIFT,
    }
}

/// Fills the job's control grid (`positions` and `faces` exactly as long as the grid
/// needs): boundary on the panel's edges, interior lifted off the boundary's Coons patch;
/// two faces per square, split along the diagonal `(i,j)-(i+1,j+1)`, the lower first.
pub fn fill_panel(job: &RoofJob, positions: &mut [[f32; 3]], faces: &mut [[u32; 3]]) {
    let n = job.grid;
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
            positions[j * (n + 1) + i] =
                [x * job.size[0], y * job.size[1], initial_height(job, x, y)];
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            faces[2 * (j * n + i)] = [id(i, j), id(i + 1, j), id(i + 1, j + 1)];
            faces[2 * (j * n + i) + 1] = [id(i, j), id(i + 1, j + 1), id(i, j + 1)];
        }
    }
}

/// Why the arenas of a grid could not be counted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArenaError {
    /// The mesh was rejected.
    Mesh(MeshError),
    /// The flow's layout failed.
    Flow(FlowError),
}

/// The control mesh of `job` over the given buffers (exactly as long as its grid needs,
/// or longer for the mesh's own three), tagged: corners fixed, edges creased.
pub fn panel_mesh<'m>(
    job: &RoofJob,
    positions: &'m mut [[f32; 3]],
    faces: &'m mut [[u32; 3]],
    words: &'m mut [u32],
    bytes: &'m mut [u8],
    scalars: &'m mut [f32],
) -> Result<ControlMesh<'m, f32>, MeshError> {
    fill_panel(job, positions, faces);
    let faces: &'m [[u32; 3]] = faces;
    let corners = corner_vertices(job.grid);
    // A rectangular panel's corners are right angles: measured on the lifted initial
    // control mesh they would drift with the grid (89 to 141 degrees from grid 2 to 16).
    let angles = corners.map(|c| (c, core::f64::consts::FRAC_PI_2));
    let tags = TagOptions {
        corners: &corners,
        corner_angles: &angles,
        ..TagOptions::default()
    };
    ControlMesh::new(positions, faces, words, bytes, scalars, &tags)
}

/// The flow layout of `job` (its arenas depend only on the grid: topology, tags and
/// quadrature fix every count) in the given mesh buffers.
pub fn flow_arenas(
    job: &RoofJob,
    positions: &mut [[f32; 3]],
    faces: &mut [[u32; 3]],
    words: &mut [u32],
    bytes: &mut [u8],
    scalars: &mut [f32],
    workspace: &mut StencilWorkspace<f32>,
) -> Result<FlowLayout, ArenaError> {
    let mesh =
        panel_mesh(job, positions, faces, words, bytes, scalars).map_err(ArenaError::Mesh)?;
    FlowLayout::new(&mesh, &FLOW_OPTIONS, workspace).map_err(ArenaError::Flow)
}
