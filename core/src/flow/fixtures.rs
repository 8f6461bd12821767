//! Test meshes for the flow's unit tests: a triangulated square grid and a fan around a
//! vertex of valence 5, in owned storage, and a flow over them.

extern crate std;
use super::{Flow, FlowLayout, FlowOptions};
use crate::mesh::{ControlMesh, MeshLayout, TagOptions};
use crate::tables::StencilWorkspace;
use std::boxed::Box;
use std::vec;
use std::vec::Vec;

/// A control mesh's positions, faces, corners and storage.
pub struct Owned {
    pub positions: Vec<[f64; 3]>,
    pub faces: Vec<[u32; 3]>,
    pub corners: Vec<u32>,
    words: Vec<u32>,
    bytes: Vec<u8>,
    scalars: Vec<f64>,
}

impl Owned {
    fn new(positions: Vec<[f64; 3]>, faces: Vec<[u32; 3]>, corners: Vec<u32>) -> Self {
        let l = MeshLayout::new(positions.len(), faces.len());
        Owned {
            positions,
            faces,
            corners,
            words: vec![0; l.words()],
            bytes: vec![0; l.bytes()],
            scalars: vec![0.0; l.scalars()],
        }
    }

    /// The `n x n` grid of unit squares in the plane `z = 0`, each split along the same
    /// diagonal, its four corners tagged; vertex `(i, j)` is `j (n + 1) + i` at `(i, j, 0)`.
    pub fn grid(n: usize) -> Self {
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let mut p = vec![];
        for j in 0..=n {
            for i in 0..=n {
                p.push([i as f64, j as f64, 0.0]);
            }
        }
        let mut f = vec![];
        for j in 0..n {
            for i in 0..n {
                f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let corners = vec![id(0, 0), id(n, 0), id(0, n), id(n, n)];
        Owned::new(p, f, corners)
    }

    /// The equilateral triangle of side `n` cut into the `n^2` triangles of the regular
    /// lattice, its three corners tagged: every interior vertex of valence 6, every other
    /// boundary vertex on 3 faces, every corner on one.
    pub fn triangle(n: usize) -> Self {
        let mut id = vec![vec![0u32; n + 1]; n + 1];
        let mut p = vec![];
        for j in 0..=n {
            for i in 0..=n - j {
                id[i][j] = p.len() as u32;
                let (x, y) = (i as f64 + 0.5 * j as f64, 0.5 * libm::sqrt(3.0) * j as f64);
                p.push([x, y, 0.0]);
            }
        }
        let mut f = vec![];
        for j in 0..n {
            for i in 0..n - j {
                f.push([id[i][j], id[i + 1][j], id[i][j + 1]]);
                if i + j + 1 < n {
                    f.push([id[i + 1][j], id[i + 1][j + 1], id[i][j + 1]]);
                }
            }
        }
        let corners = vec![id[0][0], id[n][0], id[0][n]];
        Owned::new(p, f, corners)
    }

    /// A disk around vertex 0 of valence `k`: a ring of `k` vertices at radius 1 (each of
    /// valence 6) and a boundary ring of `2 k` at radius 2.
    pub fn fan(k: usize) -> Self {
        let ring = |i: usize| 1 + (i % k) as u32;
        let outer = |j: usize| 1 + k as u32 + (j % (2 * k)) as u32;
        let at = |r: f64, a: f64| [r * libm::cos(a), r * libm::sin(a), 0.0];
        let tau = 2.0 * core::f64::consts::PI;
        let mut p = vec![[0.0; 3]];
        for i in 0..k {
            p.push(at(1.0, tau * i as f64 / k as f64));
        }
        for j in 0..2 * k {
            p.push(at(2.0, tau * j as f64 / (2 * k) as f64));
        }
        let mut f = vec![];
        for i in 0..k {
            f.push([0, ring(i), ring(i + 1)]);
            f.push([ring(i), outer(2 * i), outer(2 * i + 1)]);
            f.push([ring(i), outer(2 * i + 1), ring(i + 1)]);
            f.push([ring(i + 1), outer(2 * i + 1), outer(2 * i + 2)]);
        }
        Owned::new(p, f, vec![])
    }

    /// Lifts the positions by `z(x, y)`.
    pub fn lift(mut self, z: impl Fn(f64, f64) -> f64) -> Self {
        for p in self.positions.iter_mut() {
            p[2] += z(p[0], p[1]);
        }
        self
    }

    /// The tagged control mesh (boundary creases, the corners).
    pub fn mesh(&mut self) -> ControlMesh<'_, f64> {
        let tags = TagOptions {
            corners: &self.corners,
            ..Default::default()
        };
        ControlMesh::new(
            &mut self.positions,
            &self.faces,
            &mut self.words,
            &mut self.bytes,
            &mut self.scalars,
            &tags,
        )
        .unwrap()
    }
}

/// A flow's layout, arenas and workspace, sized for one mesh and options.
pub struct Arenas {
    pub layout: FlowLayout,
    pub opts: FlowOptions,
    pub words: Vec<u32>,
    pub scalars: Vec<f64>,
    pub ws: Box<StencilWorkspace<f64>>,
}

impl Arenas {
    pub fn new(mesh: &ControlMesh<'_, f64>, opts: FlowOptions) -> Self {
        let mut ws = Box::new(StencilWorkspace::new());
        let layout = FlowLayout::new(mesh, &opts, &mut ws).unwrap();
        Arenas {
            layout,
            opts,
            words: vec![0; layout.words],
            scalars: vec![0.0; layout.scalars],
            ws,
        }
    }

    /// The flow over `mesh` in these arenas.
    pub fn flow<'m, 'a>(&mut self, mesh: &'m mut ControlMesh<'a, f64>) -> Flow<'m, 'a, '_, f64> {
        Flow::new(
            mesh,
            self.layout,
            self.opts,
            &mut self.words,
            &mut self.scalars,
            &mut self.ws,
        )
        .unwrap()
    }
}
