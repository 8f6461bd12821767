//! Skeleton of the on-device program: a roof panel's control mesh in static storage,
//! tagged and evaluated by `soapfilm-core` in `f32` with no heap.
//!
//! The full firmware (cortex-m-rt entry, QEMU `mps2-an386`, defmt logging, the flow)
//! comes with the embedded issue; this crate proves today that the engine links for
//! `thumbv7em-none-eabihf` with all storage static and sized by `MeshLayout`.
#![no_std]
#![forbid(unsafe_code)]

use soapfilm_core::flow::{Flow, FlowError, FlowLayout, FlowOptions};
use soapfilm_core::mesh::{ControlMesh, MeshLayout, TagOptions};
use soapfilm_core::tables::StencilWorkspace;
use soapfilm_core::{evaluate, EvalError, MeshError};

/// Grid resolution of the demo panel (squares per side).
pub const N: usize = 6;
/// Control vertices of the panel.
pub const VERTICES: usize = (N + 1) * (N + 1);
/// Triangles of the panel.
pub const FACES: usize = 2 * N * N;
const LAYOUT: MeshLayout = MeshLayout::new(VERTICES, FACES);

/// Static storage for one panel: positions, faces and the mesh's topology buffers.
pub struct PanelStorage {
    positions: [[f32; 3]; VERTICES],
    faces: [[u32; 3]; FACES],
    words: [u32; LAYOUT.words()],
    bytes: [u8; LAYOUT.bytes()],
    scalars: [f32; LAYOUT.scalars()],
}

/// Why the demo job failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobError {
    /// The control mesh was rejected.
    Mesh(MeshError),
    /// A limit point could not be evaluated.
    Eval(EvalError),
    /// The flow failed (capacity, divergence).
    Flow(FlowError),
}

/// What a solved panel reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PanelSummary {
    /// Control vertices.
    pub control_vertices: usize,
    /// Steps taken.
    pub steps: u32,
    /// Whether the run met its tolerance.
    pub converged: bool,
    /// Area of the limit surface.
    pub area: f32,
    /// Largest |H| over the quadrature points.
    pub max_abs_h: f32,
    /// Height of the limit surface at the panel's centre.
    pub centre_height: f32,
    /// Hash of the bits of the final control points ([`ControlMesh::positions_hash`]).
    pub hash: u64,
    /// Words and scalars of the flow arenas used.
    pub arena: (usize, usize),
}

impl PanelStorage {
    /// Zeroed storage (place it in a `static` or on the stack of `main`).
    pub const fn new() -> Self {
        PanelStorage {
            positions: [[0.0; 3]; VERTICES],
            faces: [[0; 3]; FACES],
            words: [0; LAYOUT.words()],
            bytes: [0; LAYOUT.bytes()],
            scalars: [0.0; LAYOUT.scalars()],
        }
    }
}

impl Default for PanelStorage {
    fn default() -> Self {
        Self::new()
    }
}

fn fill_panel(s: &mut PanelStorage, sag: f32) {
    for j in 0..=N {
        for i in 0..=N {
            let (x, y) = (i as f32 / N as f32, j as f32 / N as f32);
            let z = sag * (x * (1.0 - x) + y * (1.0 - y));
            s.positions[j * (N + 1) + i] = [x, y, z];
        }
    }
    let id = |i: usize, j: usize| (j * (N + 1) + i) as u32;
    for j in 0..N {
        for i in 0..N {
            s.faces[2 * (j * N + i)] = [id(i, j), id(i + 1, j), id(i + 1, j + 1)];
            s.faces[2 * (j * N + i) + 1] = [id(i, j), id(i + 1, j + 1), id(i, j + 1)];
        }
    }
}

const CORNERS: [u32; 4] = [
    0,
    N as u32,
    ((N + 1) * (N + 1) - 1) as u32,
    (N * (N + 1)) as u32,
];

impl PanelStorage {
    /// The panel's tagged control mesh (corners fixed) over this storage.
    fn mesh(&mut self) -> Result<ControlMesh<'_, f32>, JobError> {
        let tags = TagOptions {
            corners: &CORNERS,
            ..TagOptions::default()
        };
        ControlMesh::new(
            &mut self.positions,
            &self.faces,
            &mut self.words,
            &mut self.bytes,
            &mut self.scalars,
            &tags,
        )
        .map_err(JobError::Mesh)
    }
}

/// The height of the limit surface at the panel's centre vertex.
fn centre_of(mesh: &ControlMesh<'_, f32>) -> Result<f32, JobError> {
    let centre_face = 2 * ((N / 2) * N + N / 2);
    let p = evaluate(mesh, centre_face, 0.0, 0.0).map_err(JobError::Eval)?;
    Ok(p.position[2])
}

/// Builds a square panel whose edges sag by `sag` and returns the height of the limit
/// surface at the panel's centre (before any flow).
pub fn centre_height(s: &mut PanelStorage, sag: f32) -> Result<f32, JobError> {
    fill_panel(s, sag);
    let mesh = s.mesh()?;
    centre_of(&mesh)
}

/// The fabrication job: the panel's boundary is fixed (edges sagging by `sag`, corners
/// kinked), the interior is solved as a minimal surface in f32 with the flow's arenas in
/// `words` and `scalars`; `on_step` sees each step.
pub fn solve_panel(
    s: &mut PanelStorage,
    sag: f32,
    words: &mut [u32],
    scalars: &mut [f32],
    ws: &mut StencilWorkspace<f32>,
    mut on_step: impl FnMut(u32, f32, f32),
) -> Result<PanelSummary, JobError> {
    fill_panel(s, sag);
    // Lift the interior off the boundary's surface: the flow must bring it back.
    for j in 1..N {
        for i in 1..N {
            s.positions[j * (N + 1) + i][2] += 0.2;
        }
    }
    let mut mesh = s.mesh()?;
    let opts = FlowOptions {
        tol: 1e-5,
        max_steps: 60,
        cg_tol: 1e-6,
        anderson: 3,
        ..FlowOptions::default()
    };
    let layout = FlowLayout::new(&mesh, &opts, ws).map_err(JobError::Flow)?;
    let mut flow = Flow::new(&mut mesh, opts, words, scalars, ws).map_err(JobError::Flow)?;
    let mut converged = false;
    for _ in 0..opts.max_steps {
        let r = flow.step().map_err(JobError::Flow)?;
        on_step(r.step, r.max_normal_change, r.area);
        if flow.converged(&r) {
            converged = true;
            break;
        }
        // As the host CLI does: finish along the normals if the full update keeps sliding.
        if r.step == opts.max_steps / 2 {
            flow.set_normal_only(true);
        }
    }
    let m = flow.measures().map_err(JobError::Flow)?;
    let steps = flow.steps();
    let centre_height = centre_of(&mesh)?;
    let hash = mesh.positions_hash();
    Ok(PanelSummary {
        control_vertices: mesh.vertex_count(),
        steps,
        converged,
        area: m.area,
        max_abs_h: m.max_abs_h,
        centre_height,
        hash,
        arena: (layout.words, layout.scalars),
    })
}
