//! Skeleton of the on-device program: a roof panel's control mesh in static storage,
//! tagged and evaluated by `soapfilm-core` in `f32` with no heap.
//!
//! The full firmware (cortex-m-rt entry, QEMU `mps2-an386`, defmt logging, the flow)
//! comes with the embedded issue; this crate proves today that the engine links for
//! `thumbv7em-none-eabihf` with all storage static and sized by `MeshLayout`.
#![no_std]
#![forbid(unsafe_code)]

use soapfilm_core::mesh::{ControlMesh, MeshLayout, TagOptions};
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

/// Builds a square panel with sagging edges and returns the height of the limit surface
/// at the panel's centre: the first thing a pin-bed controller would ask.
pub fn centre_height(s: &mut PanelStorage, sag: f32) -> Result<f32, JobError> {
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
    let corners = [id(0, 0), id(N, 0), id(N, N), id(0, N)];
    let tags = TagOptions {
        corners: &corners,
        ..TagOptions::default()
    };
    let mesh = ControlMesh::new(
        &mut s.positions,
        &s.faces,
        &mut s.words,
        &mut s.bytes,
        &mut s.scalars,
        &tags,
    )
    .map_err(JobError::Mesh)?;
    let centre_face = 2 * ((N / 2) * N + N / 2);
    let p = evaluate(&mesh, centre_face, 0.0, 0.0).map_err(JobError::Eval)?;
    Ok(p.position[2])
}
