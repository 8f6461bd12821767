//! Test meshes and helpers shared by the integration tests: closed polyhedra with
//! valences 3..=9, open grids and fans with creases and corners, and owned mesh storage.

pub mod roof;

use soapfilm_core::mesh::{ControlMesh, MeshError, MeshLayout, TagOptions};
use soapfilm_core::refine::{refine, refined_size, Refinement};
use soapfilm_core::Scalar;

/// A triangle mesh as plain data.
#[derive(Clone, Debug)]
pub struct MeshData {
    /// Positions.
    pub positions: Vec<[f64; 3]>,
    /// Triangles, counter-clockwise.
    pub faces: Vec<[u32; 3]>,
}

impl MeshData {
    /// The positions (in f64) and faces of `mesh`, e.g. to store a refined mesh anew.
    pub fn of<T: Scalar>(mesh: &ControlMesh<'_, T>) -> Self {
        MeshData {
            positions: mesh
                .positions()
                .iter()
                .map(|x| x.map(|c| c.to_f64()))
                .collect(),
            faces: (0..mesh.face_count()).map(|f| mesh.face(f)).collect(),
        }
    }
}

/// Owned buffers for a [`ControlMesh`].
pub struct Store<T: Scalar> {
    /// Positions (the mesh borrows them).
    pub positions: Vec<[T; 3]>,
    /// Faces.
    pub faces: Vec<[u32; 3]>,
    words: Vec<u32>,
    bytes: Vec<u8>,
    scalars: Vec<T>,
}

impl<T: Scalar> Store<T> {
    /// Storage for `data`, converted to `T`.
    pub fn new(data: &MeshData) -> Self {
        let l = MeshLayout::new(data.positions.len(), data.faces.len());
        Store {
            positions: data.positions.iter().map(|p| p.map(T::from_f64)).collect(),
            faces: data.faces.clone(),
            words: vec![0; l.words()],
            bytes: vec![0; l.bytes()],
            scalars: vec![T::ZERO; l.scalars()],
        }
    }
    /// The tagged mesh over this storage.
    pub fn mesh(&mut self, tags: &TagOptions<'_>) -> Result<ControlMesh<'_, T>, MeshError> {
        ControlMesh::new(
            &mut self.positions,
            &self.faces,
            &mut self.words,
            &mut self.bytes,
            &mut self.scalars,
            tags,
        )
    }
}

fn orient_outward(positions: &[[f64; 3]], faces: &mut [[u32; 3]]) {
    let c = positions
        .iter()
        .fold([0.0; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]);
    let n = positions.len() as f64;
    let c = [c[0] / n, c[1] / n, c[2] / n];
    for f in faces.iter_mut() {
        let [a, b, d] = f.map(|i| positions[i as usize]);
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
        let nn = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        let m = [a[0] - c[0], a[1] - c[1], a[2] - c[2]];
        if nn[0] * m[0] + nn[1] * m[1] + nn[2] * m[2] < 0.0 {
            f.swap(1, 2);
        }
    }
}

/// A small deterministic pseudo-random generator (xorshift).
pub struct Rng(u64);
impl Rng {
    /// Seeded generator.
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E3779B97F4A7C15) | 1)
    }
    /// Uniform in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Moves every vertex by up to `amount` in each coordinate.
pub fn perturb(mut m: MeshData, amount: f64, seed: u64) -> MeshData {
    let mut r = Rng::new(seed);
    for p in &mut m.positions {
        for x in p.iter_mut() {
            *x += amount * (2.0 * r.next_f64() - 1.0);
        }
    }
    m
}

/// Tetrahedron: valence 3 everywhere.
pub fn tetrahedron() -> MeshData {
    let positions = vec![
        [1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
    ];
    let mut faces = vec![[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]];
    orient_outward(&positions, &mut faces);
    MeshData { positions, faces }
}

/// Octahedron: valence 4.
pub fn octahedron() -> MeshData {
    bipyramid(4)
}

/// Bipyramid over an `n`-gon: two apices of valence `n`, equator valence 4.
pub fn bipyramid(n: usize) -> MeshData {
    let mut positions = vec![[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
    for i in 0..n {
        let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        positions.push([a.cos(), a.sin(), 0.0]);
    }
    let mut faces = vec![];
    for i in 0..n as u32 {
        let j = (i + 1) % n as u32;
        faces.push([0, 2 + i, 2 + j]);
        faces.push([1, 2 + j, 2 + i]);
    }
    orient_outward(&positions, &mut faces);
    MeshData { positions, faces }
}

/// Icosahedron: valence 5.
pub fn icosahedron() -> MeshData {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let positions = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut faces = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    orient_outward(&positions, &mut faces);
    MeshData { positions, faces }
}

/// A torus of `m x n` quads split into triangles: every vertex has valence 6.
pub fn torus(m: usize, n: usize) -> MeshData {
    let mut positions = vec![];
    for i in 0..m {
        for j in 0..n {
            let a = 2.0 * std::f64::consts::PI * i as f64 / m as f64;
            let b = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
            let r = 2.0 + 0.7 * b.cos();
            positions.push([r * a.cos(), r * a.sin(), 0.7 * b.sin()]);
        }
    }
    let id = |i: usize, j: usize| ((i % m) * n + (j % n)) as u32;
    let mut faces = vec![];
    for i in 0..m {
        for j in 0..n {
            faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    MeshData { positions, faces }
}

/// A planar grid of `m x n` squares over `[0, m] x [0, n]`, each split along the same
/// diagonal, lifted by `z = height(x, y)`. Boundary vertices have 3 faces (regular
/// creases), two corners 1 face, two corners 2 faces.
pub fn grid(m: usize, n: usize, height: impl Fn(f64, f64) -> f64) -> MeshData {
    let mut positions = vec![];
    for j in 0..=n {
        for i in 0..=m {
            let (x, y) = (i as f64, j as f64);
            positions.push([x, y, height(x, y)]);
        }
    }
    let id = |i: usize, j: usize| (j * (m + 1) + i) as u32;
    let mut faces = vec![];
    for j in 0..n {
        for i in 0..m {
            faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    MeshData { positions, faces }
}

/// An L-shaped grid: the `2m x 2m` squares over `[0, 2m]^2` without the quarter
/// `[m, 2m]^2`, split like [`grid`] and lifted by `z = height(x, y)`. Returns the mesh and
/// its re-entrant vertex `(m, m)`: four faces spanning 270 degrees, which becomes a
/// concave corner when tagged as one.
pub fn l_shape(m: usize, height: impl Fn(f64, f64) -> f64) -> (MeshData, u32) {
    let n = 2 * m;
    let inside = |i: usize, j: usize| !(i > m && j > m);
    let mut id = vec![u32::MAX; (n + 1) * (n + 1)];
    let mut positions = vec![];
    for j in 0..=n {
        for i in 0..=n {
            if inside(i, j) {
                id[j * (n + 1) + i] = positions.len() as u32;
                let (x, y) = (i as f64, j as f64);
                positions.push([x, y, height(x, y)]);
            }
        }
    }
    let v = |i: usize, j: usize| id[j * (n + 1) + i];
    let mut faces = vec![];
    for j in 0..n {
        for i in 0..n {
            if i >= m && j >= m {
                continue;
            }
            faces.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
            faces.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
        }
    }
    (MeshData { positions, faces }, v(m, m))
}

/// An open fan: a centre of valence `n` and a boundary ring of `n` vertices, each on two
/// faces, lifted a little off the plane.
pub fn open_fan(n: usize, k_faces: usize) -> MeshData {
    // `k_faces <= n` faces of an n-gon fan: a sector, so the boundary is open.
    let mut positions = vec![[0.0, 0.0, 0.3]];
    let span = if k_faces == n { n } else { k_faces + 1 };
    for i in 0..span {
        let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        positions.push([a.cos(), a.sin(), 0.1 * (3.0 * a).sin()]);
    }
    let mut faces = vec![];
    for i in 0..k_faces as u32 {
        let j = if k_faces == n {
            (i + 1) % n as u32
        } else {
            i + 1
        };
        faces.push([0, 1 + i, 1 + j]);
    }
    MeshData { positions, faces }
}

/// For every face of a mesh refined `levels` times (child `4 f + k` as
/// [`soapfilm_core::refine::refine`] numbers them), the level-0 face and the `(u, v)` of
/// its three corners there.
pub fn dyadic_corners(faces0: usize, levels: u32) -> Vec<(u32, [[f64; 2]; 3])> {
    let mut cur: Vec<(u32, [[f64; 2]; 3])> = (0..faces0 as u32)
        .map(|f| (f, [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
        .collect();
    for _ in 0..levels {
        let mut next = Vec::with_capacity(cur.len() * 4);
        for (f0, [a, b, c]) in &cur {
            let mid = |p: [f64; 2], q: [f64; 2]| [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0];
            let (ab, bc, ca) = (mid(*a, *b), mid(*b, *c), mid(*c, *a));
            next.push((*f0, [*a, ab, ca]));
            next.push((*f0, [*b, bc, ab]));
            next.push((*f0, [*c, ca, bc]));
            next.push((*f0, [bc, ca, ab]));
        }
        cur = next;
    }
    cur
}

/// Refines `levels` times with `kind` and calls `f` on the result.
pub fn with_refined<T: Scalar, R>(
    base: &ControlMesh<'_, T>,
    kind: Refinement,
    levels: u32,
    f: impl FnOnce(&ControlMesh<'_, T>) -> R,
) -> R {
    if levels == 0 {
        return f(base);
    }
    let l = refined_size(base);
    let mut positions = vec![[T::ZERO; 3]; l.vertices];
    let mut faces = vec![[0; 3]; l.faces];
    let mut words = vec![0; l.words()];
    let mut bytes = vec![0; l.bytes()];
    let mut scalars = vec![T::ZERO; l.scalars()];
    let child = refine(
        base,
        kind,
        &mut positions,
        &mut faces,
        &mut words,
        &mut bytes,
        &mut scalars,
    )
    .expect("refinement");
    with_refined(&child, kind, levels - 1, f)
}
