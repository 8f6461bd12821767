//! Helpers shared by the fuzz targets: control meshes decoded from fuzz bytes, built from
//! templates (grids with any diagonals, fans, bipyramids, arbitrary faces) with small
//! edits, so that most inputs reach the core's deeper stages while broken ones still come
//! along.

use arbitrary::{Arbitrary, Result, Unstructured};
use soapfilm_core::mesh::{ControlMesh, MeshError, MeshIndex, MeshLayout, TagOptions};
use soapfilm_core::{Beta, Scalar, Vec3};

/// Most vertices of a decoded mesh (a run must not be slow by construction).
pub const MAX_VERTICES: usize = 600;
/// Most faces of a decoded mesh.
pub const MAX_FACES: usize = 1200;

/// A coordinate: mostly a small value on a 1/64 lattice, sometimes any `f64` (NaN,
/// infinities, huge and subnormal values).
#[derive(Clone, Copy, Debug)]
pub struct Coord(pub f64);

impl<'a> Arbitrary<'a> for Coord {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        Ok(Coord(match u.int_in_range(0u8..=15)? {
            0 => f64::arbitrary(u)?,
            1 => f64::from(i32::arbitrary(u)?) * 1e-3,
            _ => f64::from(i8::arbitrary(u)?) / 64.0,
        }))
    }
}

/// A parameter of a face point: mostly in `[0, 1]`, near 0 or 1 to the last bits, or
/// any `f64`.
#[derive(Clone, Copy, Debug)]
pub struct Param(pub f64);

impl<'a> Arbitrary<'a> for Param {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        Ok(Param(match u.int_in_range(0u8..=7)? {
            0 => f64::arbitrary(u)?,
            1 => 0.0,
            2 => (-f64::from(u.int_in_range(0u16..=1100)?)).exp2(),
            3 => 1.0 - (-f64::from(u.int_in_range(0u16..=60)?)).exp2(),
            _ => f64::from(u16::arbitrary(u)?) / 65535.0,
        }))
    }
}

/// The faces a mesh starts from.
#[derive(Clone, Copy, Debug, Arbitrary)]
pub enum Template {
    /// An `m x n` grid of squares, each split along the diagonal its bit picks.
    Grid { m: u8, n: u8, diagonals: u64 },
    /// `k` triangles around a centre, closed (an interior vertex) or open (a boundary one).
    Fan { k: u8, closed: bool },
    /// Two apices over a `k`-gon: a closed surface.
    Bipyramid { k: u8 },
    /// Faces straight from the bytes.
    Raw { vertices: u16 },
}

/// A change to the template's faces.
#[derive(Clone, Copy, Debug, Arbitrary)]
pub enum Edit {
    /// Face `f`'s corner `k` becomes vertex `v` (taken modulo a bit more than the vertex
    /// count, so sometimes out of range).
    Corner { f: u16, k: u8, v: u16 },
    /// Face `f` turns the other way.
    Flip { f: u16 },
    /// Face `f` goes.
    Remove { f: u16 },
    /// Face `f` comes twice.
    Duplicate { f: u16 },
}

/// A mesh to build: template, edits, moved vertices.
#[derive(Debug, Arbitrary)]
pub struct MeshSpec {
    pub template: Template,
    pub edits: Vec<Edit>,
    /// Offsets added to the template's positions, vertex by vertex (cycled).
    pub moves: Vec<[Coord; 3]>,
    /// Faces of a `Raw` template.
    pub raw_faces: Vec<[u16; 3]>,
}

/// Tags to add, by vertex numbers (taken modulo a bit more than the vertex count).
#[derive(Debug, Arbitrary)]
pub struct TagSpec {
    pub creases: Vec<[u16; 2]>,
    pub corners: Vec<u16>,
    /// Vertex and angle: mostly 1..=720 degrees, sometimes any value.
    pub corner_angles: Vec<(u16, u16, Option<f64>)>,
    pub warren: bool,
    pub concave_flatness: bool,
}

/// Plain mesh data.
#[derive(Clone, Debug, Default)]
pub struct Data {
    pub positions: Vec<[f64; 3]>,
    pub faces: Vec<[u32; 3]>,
}

impl MeshSpec {
    /// The mesh's positions and faces (bounded by [`MAX_VERTICES`], [`MAX_FACES`]).
    pub fn data(&self) -> Data {
        let mut d = Data::default();
        match self.template {
            Template::Grid { m, n, diagonals } => {
                let (m, n) = (usize::from(m % 12) + 1, usize::from(n % 12) + 1);
                for j in 0..=n {
                    for i in 0..=m {
                        d.positions.push([i as f64, j as f64, 0.0]);
                    }
                }
                let at = |i: usize, j: usize| (j * (m + 1) + i) as u32;
                for j in 0..n {
                    for i in 0..m {
                        let (a, b, c, e) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                        if diagonals >> ((j * m + i) % 64) & 1 == 0 {
                            d.faces.push([a, b, c]);
                            d.faces.push([a, c, e]);
                        } else {
                            d.faces.push([a, b, e]);
                            d.faces.push([b, c, e]);
                        }
                    }
                }
            }
            Template::Fan { k, closed } => {
                let k = usize::from(k % 24) + 2;
                d.positions.push([0.0, 0.0, 0.0]);
                for i in 0..k {
                    let a = std::f64::consts::TAU * i as f64 / k as f64;
                    d.positions.push([a.cos(), a.sin(), 0.0]);
                }
                let last = if closed { k } else { k - 1 };
                for i in 0..last {
                    d.faces.push([0, 1 + i as u32, 1 + ((i + 1) % k) as u32]);
                }
            }
            Template::Bipyramid { k } => {
                let k = usize::from(k % 24) + 3;
                d.positions.push([0.0, 0.0, 1.0]);
                d.positions.push([0.0, 0.0, -1.0]);
                for i in 0..k {
                    let a = std::f64::consts::TAU * i as f64 / k as f64;
                    d.positions.push([a.cos(), a.sin(), 0.0]);
                }
                for i in 0..k {
                    let (p, q) = (2 + i as u32, 2 + ((i + 1) % k) as u32);
                    d.faces.push([0, p, q]);
                    d.faces.push([1, q, p]);
                }
            }
            Template::Raw { vertices } => {
                let nv = usize::from(vertices) % MAX_VERTICES + 1;
                for i in 0..nv {
                    d.positions
                        .push([i as f64, (i * i % 7) as f64, (i % 3) as f64]);
                }
                d.faces = self
                    .raw_faces
                    .iter()
                    .take(MAX_FACES)
                    .map(|f| f.map(|v| u32::from(v) % (nv as u32 + 2)))
                    .collect();
            }
        }
        let nv = d.positions.len() as u32;
        for e in self.edits.iter().take(16) {
            let nf = d.faces.len();
            if nf == 0 {
                break;
            }
            match *e {
                Edit::Corner { f, k, v } => {
                    d.faces[usize::from(f) % nf][usize::from(k % 3)] = u32::from(v) % (nv + 2)
                }
                Edit::Flip { f } => d.faces[usize::from(f) % nf].swap(1, 2),
                Edit::Remove { f } => {
                    d.faces.remove(usize::from(f) % nf);
                }
                Edit::Duplicate { f } => d.faces.push(d.faces[usize::from(f) % nf]),
            }
        }
        if !self.moves.is_empty() {
            for (i, p) in d.positions.iter_mut().enumerate() {
                let m = self.moves[i % self.moves.len()];
                for c in 0..3 {
                    p[c] += m[c].0;
                }
            }
        }
        d.positions.truncate(MAX_VERTICES);
        d.faces.truncate(MAX_FACES);
        d
    }
}

/// Tags as owned lists, for [`TagSpec::options`].
pub struct Tags {
    pub creases: Vec<[u32; 2]>,
    pub corners: Vec<u32>,
    pub corner_angles: Vec<(u32, f64)>,
}

impl TagSpec {
    /// The core's options over `t`.
    pub fn options<'t>(&self, t: &'t Tags) -> TagOptions<'t> {
        TagOptions {
            creases: &t.creases,
            corners: &t.corners,
            corner_angles: &t.corner_angles,
            beta: self.beta(),
            concave_flatness: self.concave_flatness,
        }
    }

    /// The tags for a mesh of `nv` vertices, vertex numbers taken modulo `nv + 1` (so
    /// one past the end comes up).
    pub fn for_mesh(&self, nv: usize) -> Tags {
        let m = nv as u32 + 1;
        let creases = self
            .creases
            .iter()
            .take(64)
            .map(|c| c.map(|v| u32::from(v) % m))
            .collect();
        let corners = self
            .corners
            .iter()
            .take(64)
            .map(|&v| u32::from(v) % m)
            .collect();
        let corner_angles = self
            .corner_angles
            .iter()
            .take(64)
            .map(|&(v, d, raw)| {
                let a = raw.unwrap_or((f64::from(d % 720) + 1.0).to_radians());
                (u32::from(v) % m, a)
            })
            .collect();
        Tags {
            creases,
            corners,
            corner_angles,
        }
    }

    /// The interior weight asked for.
    pub fn beta(&self) -> Beta {
        if self.warren {
            Beta::Warren
        } else {
            Beta::Loop
        }
    }
}

/// Owned storage of a control mesh in scalar `T` and index `I`.
pub struct Store<T: Scalar, I: MeshIndex> {
    pub positions: Vec<Vec3<T>>,
    pub faces: Vec<[I; 3]>,
    pub words: Vec<I>,
    pub bytes: Vec<u8>,
    pub scalars: Vec<T>,
}

impl<T: Scalar, I: MeshIndex> Store<T, I> {
    /// Storage for `d` as [`MeshLayout`] sizes it, less `short` elements of buffer
    /// `short_which` (0 words, 1 bytes, 2 scalars).
    pub fn new(d: &Data, short_which: u8, short: usize) -> Self {
        let l = MeshLayout::new(d.positions.len(), d.faces.len());
        // (Indices are below MAX_VERTICES + 2, which every index type holds.)
        let faces = d.faces.iter().map(|f| f.map(I::store)).collect();
        let cut = |n: usize, which: u8| {
            if short_which == which {
                n.saturating_sub(short)
            } else {
                n
            }
        };
        Store {
            positions: d.positions.iter().map(|p| p.map(T::from_f64)).collect(),
            faces,
            words: vec![I::default(); cut(l.words(), 0)],
            bytes: vec![0; cut(l.bytes(), 1)],
            scalars: vec![T::ZERO; cut(l.scalars(), 2)],
        }
    }

    /// The mesh over this storage.
    pub fn mesh(
        &mut self,
        tags: &TagOptions<'_>,
    ) -> core::result::Result<ControlMesh<'_, T, I>, MeshError> {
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

/// What every reader's `Ok` promises: finite positions, every index in range, faces or
/// loops but not both.
pub fn check_input(input: &soapfilm_io::input::Input) {
    let f = &input.file;
    let nv = f.positions.len();
    assert!(f.positions.iter().flatten().all(|c| c.is_finite()));
    assert!(f.faces.iter().flatten().all(|&v| (v as usize) < nv));
    assert!(f.loops.iter().flatten().all(|&v| (v as usize) < nv));
    assert!(f.corners.iter().all(|&v| (v as usize) < nv));
    assert!(f
        .corner_angles
        .iter()
        .all(|&(v, a)| (v as usize) < nv && a > 0.0));
    assert!(input.creases.iter().flatten().all(|&v| (v as usize) < nv));
    assert!(f.faces.is_empty() || f.loops.is_empty());
}
