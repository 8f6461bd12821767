//! The tagged control mesh (topology and tags): triangles, half-edge adjacency, crease
//! edges, vertex tags and per-sector gammas, all in storage the caller provides.

use crate::buffer::Buffer;
use crate::rules::{
    gamma_of_theta, interior_edge_weights, is_concave_sector, sector_theta, theta_of_gamma, Beta,
    VertexTag, MAX_VALENCE, REGULAR_GAMMA,
};
use crate::scalar::{add, cross, dot, norm, sub, Scalar, Vec3};
use crate::work::Budget;

/// Marks "no half-edge" (a mesh-boundary edge has no twin).
pub const NONE: u32 = u32::MAX;

/// Most face corners at one vertex that validation walks: a vertex in more faces is
/// rejected at once ([`MeshError::UnsupportedValence`] with the count), whatever its fans.
const FAN_LIMIT: usize = 4 * MAX_VALENCE;

const FACE_IRREGULAR: u8 = 0;
const FACE_REGULAR: u8 = 1;
/// A face with a regular crease edge along lattice `4-5`, lattice 4 at its corner `r`:
/// `FACE_CREASE_EDGE + r`.
const FACE_CREASE_EDGE: u8 = 2;
/// A face with a regular crease vertex at lattice 4, its corner `r`:
/// `FACE_CREASE_VERTEX + r`.
const FACE_CREASE_VERTEX: u8 = 5;

/// The box-spline lattice turned once about face `(4, 5, 8)`: slot `i` goes to
/// `LATTICE_ROTATION[i]` when lattice 4, 5, 8 move to 5, 8, 4 (`(s, t) -> (1 - s - t, s)`).
const LATTICE_ROTATION: [usize; 12] = [6, 9, 11, 2, 5, 8, 10, 1, 4, 7, 0, 3];

/// A point of a face's box-spline lattice ([`ControlMesh::lattice_stencil`]): a control
/// vertex `a`, or the phantom `a + b - m` reflected across a crease.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LatticePoint {
    /// The control vertex, or the phantom's first term.
    pub a: u32,
    /// The phantom's second term ([`NONE`] for a control vertex).
    pub b: u32,
    /// The phantom's subtracted term ([`NONE`] for a control vertex).
    pub m: u32,
}

impl LatticePoint {
    /// Control vertex `a` itself.
    pub const fn real(a: u32) -> Self {
        LatticePoint {
            a,
            b: NONE,
            m: NONE,
        }
    }
    /// The phantom `a + b - m`.
    pub const fn phantom(a: u32, b: u32, m: u32) -> Self {
        LatticePoint { a, b, m }
    }
    /// Whether the point is a phantom.
    pub const fn is_phantom(&self) -> bool {
        self.m != NONE
    }
    /// Its position, relative to `origin` (phantoms as `(a - o) + (b - o) - (m - o)`), or
    /// `Err(v)` naming a vertex `v` that has no position.
    pub fn checked_relative_to<T: Scalar>(
        &self,
        positions: &[Vec3<T>],
        origin: Vec3<T>,
    ) -> Result<Vec3<T>, u32> {
        let d = |v: u32| positions.get(v as usize).map(|&p| sub(p, origin)).ok_or(v);
        if self.is_phantom() {
            Ok(sub(add(d(self.a)?, d(self.b)?), d(self.m)?))
        } else {
            d(self.a)
        }
    }
    /// Calls `f(vertex, coefficient)` for the control vertices it is made of.
    pub fn for_each_term(&self, mut f: impl FnMut(u32, i8)) {
        f(self.a, 1);
        if self.is_phantom() {
            f(self.b, 1);
            f(self.m, -1);
        }
    }
}

/// Why a control mesh was rejected. Small and `Copy`: it names the element at fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshError {
    /// The mesh has no faces.
    Empty,
    /// More vertices or faces than `u32` indices can address.
    TooLarge,
    /// A caller-provided buffer is shorter than [`MeshLayout`] says.
    Capacity {
        /// Which buffer: [`Buffer::Words`], [`Buffer::Bytes`], [`Buffer::Scalars`]
        /// (and for [`crate::refine::refine`], [`Buffer::Positions`], [`Buffer::Faces`]).
        buffer: Buffer,
        /// Elements needed.
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
    /// A face refers to a vertex that does not exist.
    IndexOutOfRange {
        /// Face number (0-based).
        face: u32,
        /// The offending index.
        index: u32,
    },
    /// A face uses the same vertex twice.
    RepeatedIndex {
        /// Face number.
        face: u32,
    },
    /// A coordinate is NaN or infinite.
    NonFinite {
        /// Vertex number.
        vertex: u32,
    },
    /// More than two faces share an edge.
    NonManifoldEdge {
        /// One end.
        a: u32,
        /// The other end.
        b: u32,
    },
    /// Two faces share an edge with the same direction: their orientations disagree.
    InconsistentOrientation {
        /// One end.
        a: u32,
        /// The other end.
        b: u32,
    },
    /// The faces around a vertex form more than one fan (a "bow tie").
    NonManifoldVertex {
        /// Vertex number.
        vertex: u32,
    },
    /// A vertex belongs to no face.
    UnusedVertex {
        /// Vertex number.
        vertex: u32,
    },
    /// A vertex has more edges than [`MAX_VALENCE`], or an interior vertex fewer than 3.
    UnsupportedValence {
        /// Vertex number.
        vertex: u32,
        /// Its number of edges.
        valence: u32,
    },
    /// A crease asked for by the caller is not an edge of the mesh.
    NotAnEdge {
        /// One end.
        a: u32,
        /// The other end.
        b: u32,
    },
    /// A corner asked for by the caller is not a vertex of the mesh.
    NotAVertex {
        /// The index given.
        vertex: u32,
    },
    /// A corner angle given by the caller is not in `(0, 4 pi)`.
    BadCornerAngle {
        /// Vertex number.
        vertex: u32,
    },
    /// A corner angle was given for a vertex that is not a corner (the angle only
    /// shapes corner sectors).
    AngleNotAtCorner {
        /// Vertex number.
        vertex: u32,
    },
    /// A [`MeshBuild`] was finished before its last stage.
    Unfinished,
}

impl core::fmt::Display for MeshError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            MeshError::Empty => write!(f, "the mesh has no faces"),
            MeshError::TooLarge => write!(f, "the mesh is too large for 32-bit indices"),
            MeshError::Capacity {
                buffer,
                needed,
                provided,
            } => write!(
                f,
                "capacity exceeded: the {buffer} buffer holds {provided} elements, {needed} are needed"
            ),
            MeshError::IndexOutOfRange { face, index } => {
                write!(f, "face {face} refers to vertex {index}, which does not exist")
            }
            MeshError::RepeatedIndex { face } => write!(f, "face {face} repeats a vertex"),
            MeshError::NonFinite { vertex } => {
                write!(f, "vertex {vertex} has a NaN or infinite coordinate")
            }
            MeshError::NonManifoldEdge { a, b } => {
                write!(f, "non-manifold edge {a}-{b}: more than two faces share it")
            }
            MeshError::InconsistentOrientation { a, b } => write!(
                f,
                "inconsistent orientation: the two faces at edge {a}-{b} run the same way"
            ),
            MeshError::NonManifoldVertex { vertex } => write!(
                f,
                "non-manifold vertex {vertex}: its faces form more than one fan"
            ),
            MeshError::UnusedVertex { vertex } => {
                write!(f, "vertex {vertex} belongs to no face")
            }
            MeshError::UnsupportedValence { vertex, valence } => write!(
                f,
                "vertex {vertex} has {valence} edges; supported: 3..={MAX_VALENCE} (interior), 2..={MAX_VALENCE} (boundary)"
            ),
            MeshError::NotAnEdge { a, b } => write!(f, "crease {a}-{b} is not an edge of the mesh"),
            MeshError::NotAVertex { vertex } => write!(f, "corner {vertex} is not a vertex of the mesh"),
            MeshError::BadCornerAngle { vertex } => {
                write!(f, "corner angle at vertex {vertex} is not in (0, 4 pi)")
            }
            MeshError::AngleNotAtCorner { vertex } => write!(
                f,
                "a corner angle is given for vertex {vertex}, which is not a corner (tag it as one)"
            ),
            MeshError::Unfinished => write!(f, "the mesh is not built yet"),
        }
    }
}

/// The integer type a mesh stores its vertex and half-edge indices in: `u32` for any
/// mesh a host holds, `u16` for meshes of fewer than 65,535 half-edges (a device's),
/// which halves the topology's bytes. Accessors always speak `u32`.
pub trait MeshIndex: Copy + Eq + Ord + Default + core::fmt::Debug + 'static {
    /// The stored value of [`NONE`] (this type's largest); every index is below it.
    const NONE: Self;
    /// Bytes per stored index.
    const BYTES: usize;
    /// `x` as stored (`x` is [`NONE`] or below [`Self::NONE`]).
    fn store(x: u32) -> Self;
    /// The stored value as `u32` ([`Self::NONE`] becomes [`NONE`]).
    fn load(self) -> u32;
}

impl MeshIndex for u32 {
    const NONE: Self = u32::MAX;
    const BYTES: usize = 4;
    #[inline]
    fn store(x: u32) -> Self {
        x
    }
    #[inline]
    fn load(self) -> u32 {
        self
    }
}

impl MeshIndex for u16 {
    const NONE: Self = u16::MAX;
    const BYTES: usize = 2;
    #[inline]
    fn store(x: u32) -> Self {
        // NONE (u32::MAX) truncates to u16::MAX; every other value is below it.
        x as u16
    }
    #[inline]
    fn load(self) -> u32 {
        if self == u16::MAX {
            NONE
        } else {
            u32::from(self)
        }
    }
}

/// How much storage a mesh of `vertices` vertices and `faces` triangles needs.
///
/// The three buffers handed to [`ControlMesh::new`] must hold at least [`Self::words`]
/// indices (of the mesh's [`MeshIndex`] type), [`Self::bytes`] bytes and
/// [`Self::scalars`] scalars. In bytes that is `I (3 F + V) + (V + F + ceil(3 F / 8)) +
/// T 3 F` for index size `I` and scalar size `T`, besides the caller's own positions
/// (`3 V` scalars) and faces (`3 F` indices, borrowed, not copied): with `V` about
/// `F / 2`, 40 bytes per face in `f64` with `u32` indices, 21 in `f32` with `u16`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshLayout {
    /// Number of vertices.
    pub vertices: usize,
    /// Number of triangles.
    pub faces: usize,
}

impl MeshLayout {
    /// The layout of a mesh with `vertices` vertices and `faces` triangles.
    pub const fn new(vertices: usize, faces: usize) -> Self {
        MeshLayout { vertices, faces }
    }
    /// Index words: a twin per half-edge (3F), one half-edge per vertex (V).
    pub const fn words(&self) -> usize {
        3 * self.faces + self.vertices
    }
    /// Bytes: a tag per vertex (V), a class per face (F), a crease bit per half-edge
    /// (`ceil(3F / 8)`).
    pub const fn bytes(&self) -> usize {
        self.vertices + self.faces + (3 * self.faces).div_ceil(8)
    }
    /// Scalars: one gamma per face corner (3F).
    pub const fn scalars(&self) -> usize {
        3 * self.faces
    }
    /// Total bytes of the three buffers for scalar type `T` and index type `I`.
    pub const fn total_bytes<T, I: MeshIndex>(&self) -> usize {
        I::BYTES * self.words() + self.bytes() + core::mem::size_of::<T>() * self.scalars()
    }
    /// Whether index type `I` can number this mesh's vertices and half-edges.
    pub const fn fits<I: MeshIndex>(&self) -> bool {
        let limit = if I::BYTES == 2 {
            u16::MAX as usize
        } else {
            (u32::MAX / 4) as usize
        };
        self.vertices < limit && 3 * self.faces < limit
    }
}

/// Tags the caller adds on top of the automatic ones.
///
/// Automatic tags: every mesh-boundary edge is a crease; a boundary vertex with one
/// face, and any vertex with three or more crease edges, is a corner.
#[derive(Clone, Copy, Debug, Default)]
pub struct TagOptions<'t> {
    /// Extra crease edges, as vertex pairs (either order).
    pub creases: &'t [[u32; 2]],
    /// Extra corner vertices.
    pub corners: &'t [u32],
    /// Corner sector angles (radians, in `(0, 4 pi)`) replacing the angle measured on
    /// the control mesh, per vertex. The angle applies to every sector of that corner. A
    /// boundary corner's sector spans less than `2 pi`; a corner inside the mesh with no
    /// crease through it has one sector of about `2 pi` (more on a saddle), which is why
    /// the range goes past it.
    pub corner_angles: &'t [(u32, f64)],
    /// The interior weight.
    pub beta: Beta,
    /// Biermann's flatness modification at concave corners (corner sectors wider than
    /// [`crate::rules::CONCAVE_MIN_ANGLE`]): gives their limit a tangent plane, at the
    /// price of signed basis functions there. Off by default; see `docs/design.md`
    /// (Concave corners) for what it does, `docs/results.md` for its effect on the flow.
    pub concave_flatness: bool,
}

/// A validated, tagged triangle control mesh over caller-provided storage.
///
/// Positions stay the caller's to change between evaluations (the flow moves them);
/// topology and tags are fixed once built.
pub struct ControlMesh<'a, T: Scalar, I: MeshIndex = u32> {
    positions: &'a mut [Vec3<T>],
    /// The caller's faces, flattened: half-edge `h` starts at `faces[h]`.
    faces: &'a [I],
    /// The same faces as triangles: half-edge `h` is corner `h % 3` of `triangles[h / 3]`.
    triangles: &'a [[I; 3]],
    twins: &'a mut [I],
    vertex_edge: &'a mut [I],
    tags: &'a mut [u8],
    flags: &'a mut [u8],
    face_class: &'a mut [u8],
    gammas: &'a mut [T],
    beta: Beta,
    concave_flatness: bool,
}

fn tag_to_u8(t: VertexTag) -> u8 {
    match t {
        VertexTag::Smooth => 0,
        VertexTag::Dart => 1,
        VertexTag::Crease => 2,
        VertexTag::Corner => 3,
    }
}
fn tag_from_u8(b: u8) -> VertexTag {
    match b {
        1 => VertexTag::Dart,
        2 => VertexTag::Crease,
        3 => VertexTag::Corner,
        _ => VertexTag::Smooth,
    }
}

/// `s[i]` as `u32`; [`NONE`] past the end (where [`NONE`] itself is: every mesh has fewer
/// elements, [`MeshLayout::fits`]).
#[inline]
fn load_at<I: MeshIndex>(s: &[I], i: u32) -> u32 {
    s.get(i as usize).map_or(NONE, |x| x.load())
}

fn take<'b, X>(
    buf: &mut &'b mut [X],
    n: usize,
    name: Buffer,
    total: usize,
) -> Result<&'b mut [X], MeshError> {
    let b = core::mem::take(buf);
    if b.len() < n {
        return Err(MeshError::Capacity {
            buffer: name,
            needed: total,
            provided: total - (n - b.len()).min(total),
        });
    }
    let (head, tail) = b.split_at_mut(n);
    *buf = tail;
    Ok(head)
}

impl<'a, T: Scalar, I: MeshIndex> ControlMesh<'a, T, I> {
    /// Validates `faces` (triangles of indices into `positions`, counter-clockwise seen
    /// from the side the normals point to), tags the mesh and builds its adjacency.
    ///
    /// `words`, `bytes` and `scalars` must be at least as long as [`MeshLayout`] says
    /// for this mesh; `faces` is borrowed for the mesh's life, not copied. Nothing is
    /// allocated; errors name the element at fault. [`MeshBuild`] does the same work in
    /// steps of bounded size.
    pub fn new(
        positions: &'a mut [Vec3<T>],
        faces: &'a [[I; 3]],
        words: &'a mut [I],
        bytes: &'a mut [u8],
        scalars: &'a mut [T],
        tags: &TagOptions<'_>,
    ) -> Result<Self, MeshError> {
        let mut build = MeshBuild::start(positions, faces, words, bytes, scalars, tags)?;
        build.advance(&mut Budget::unlimited(), tags)?;
        build.finish()
    }

    /// Validation and adjacency, without tags (for a refined mesh, whose tags follow its
    /// parent's).
    pub(crate) fn build_topology(
        positions: &'a mut [Vec3<T>],
        faces: &'a [[I; 3]],
        words: &'a mut [I],
        bytes: &'a mut [u8],
        scalars: &'a mut [T],
        beta: Beta,
    ) -> Result<Self, MeshError> {
        let tags = TagOptions {
            beta,
            ..TagOptions::default()
        };
        let mut build = MeshBuild::start(positions, faces, words, bytes, scalars, &tags)?;
        build.untagged = true;
        build.advance(&mut Budget::unlimited(), &tags)?;
        build.finish()
    }

    /// Sets the tags of a refined mesh: `crease(h)` for each half-edge, `tag(v)` for each
    /// vertex, `gamma(h)` for each face corner.
    pub(crate) fn set_tags(
        &mut self,
        crease: impl Fn(u32) -> bool,
        tag: impl Fn(u32) -> VertexTag,
        gamma: impl Fn(u32) -> T,
    ) {
        for x in self.flags.iter_mut() {
            *x = 0;
        }
        for h in 0..3 * self.face_count() as u32 {
            if crease(h) {
                self.set_crease(h);
            }
        }
        for (h, g) in self.gammas.iter_mut().enumerate() {
            *g = gamma(h as u32);
        }
        for (v, t) in self.tags.iter_mut().enumerate() {
            *t = tag_to_u8(tag(v as u32));
        }
    }

    /// Classifies every face as it stands: one regular box-spline patch (three smooth
    /// corners of valence 6 whose every edge follows Loop's rule; a tagged neighbour must
    /// have the regular gamma 3/8), one box-spline patch over a lattice reflected across
    /// a regular crease ([`Self::lattice_stencil`]), or neither. Call after the tags are
    /// final.
    pub(crate) fn classify_faces(&mut self) {
        for f in 0..self.face_count() {
            if !self.classify_regular(f) {
                self.classify_crease(f);
            }
        }
    }

    /// Marks face `f` regular if its three corners are; returns whether it is.
    fn classify_regular(&mut self, f: usize) -> bool {
        let regular = self
            .face(f)
            .iter()
            .all(|&v| self.is_regular_smooth_vertex(v));
        let class = if regular {
            FACE_REGULAR
        } else {
            FACE_IRREGULAR
        };
        set(self.face_class, f, class);
        regular
    }

    /// Marks face `f` (not regular) as a crease lattice if it is one.
    fn classify_crease(&mut self, f: usize) {
        if let Some((edge, r)) = self.crease_pattern(f) {
            let base = if edge {
                FACE_CREASE_EDGE
            } else {
                FACE_CREASE_VERTEX
            };
            set(self.face_class, f, base + r as u8);
        }
    }

    fn is_regular_smooth_vertex(&self, v: u32) -> bool {
        if self.tag(v) != VertexTag::Smooth || self.is_boundary_vertex(v) {
            return false;
        }
        let mut ok = true;
        let n = self.for_each_outgoing(v, |m, h| {
            let p = m.target(h);
            // The gamma of p's sector holding this edge is at p's corner of face h / 3.
            if m.tag(p).is_tagged() && m.corner_gamma(next(h)) != T::from_f64(REGULAR_GAMMA) {
                ok = false;
            }
            // A concave corner's spokes get the flatness modification at every level.
            if ok && m.tag(p) == VertexTag::Corner && m.is_concave_corner(p) {
                ok = false;
            }
        });
        ok && n == 6
    }

    /// Whether face `f` is one regular box-spline patch of 12 control vertices (no
    /// refinement needed, no crease in its stencil).
    pub fn is_regular_face(&self, f: usize) -> bool {
        self.face_class.get(f) == Some(&FACE_REGULAR)
    }

    /// Whether face `f` is one box-spline patch: regular, or next to a regular crease
    /// with phantom points ([`Self::lattice_stencil`] gives its 12 lattice points).
    pub fn is_lattice_face(&self, f: usize) -> bool {
        self.face_class.get(f).is_some_and(|&c| c != FACE_IRREGULAR)
    }

    /// The 12 lattice points of face `f` in box-spline order, the face being the lattice
    /// triangle `(4, 5, 8)` with its corners `0, 1, 2` there, if the face is one
    /// box-spline patch: for a regular face its 12 control vertices; for a face with a
    /// regular crease edge, or a regular crease vertex, the points beyond the crease are
    /// phantoms `a + b - m` (the crease's cubic B-spline rule is Loop's rule on the
    /// lattice reflected across it, so the patch is exact without refinement). `None`
    /// for any other face, and if `f` is not a face.
    pub fn lattice_stencil(&self, f: usize) -> Option<[LatticePoint; 12]> {
        match *self.face_class.get(f)? {
            FACE_IRREGULAR => None,
            FACE_REGULAR => Some(self.regular_stencil(f).map(LatticePoint::real)),
            c if c < FACE_CREASE_VERTEX => {
                Some(self.crease_lattice_at(f, true, (c - FACE_CREASE_EDGE) as usize))
            }
            c => Some(self.crease_lattice_at(f, false, (c - FACE_CREASE_VERTEX) as usize)),
        }
    }

    /// The vertex `z` of the face `(x, y, z)` holding the directed edge `x -> y`.
    fn opp(&self, x: u32, y: u32) -> Option<u32> {
        let mut z = None;
        self.for_each_outgoing(x, |m, h| {
            if m.target(h) == y {
                z = Some(m.origin(prev(h)));
            }
        });
        z
    }

    /// The half-edge `x -> y`, if a face holds it.
    fn directed(&self, x: u32, y: u32) -> Option<u32> {
        let mut found = None;
        self.for_each_outgoing(x, |m, h| {
            if m.target(h) == y {
                found = Some(h);
            }
        });
        found
    }

    /// Whether edge `{x, y}` exists and is a crease.
    fn is_crease_edge(&self, x: u32, y: u32) -> bool {
        self.find_half_edge(x, y).is_some_and(|h| self.is_crease(h))
    }

    /// Gamma of the sector of `x` holding edge `{x, y}` (regular if the edge is absent).
    fn gamma_at(&self, x: u32, y: u32) -> T {
        if let Some(h) = self.directed(x, y) {
            return self.corner_gamma(h);
        }
        if let Some(h) = self.directed(y, x) {
            return self.corner_gamma(next(h));
        }
        T::from_f64(REGULAR_GAMMA)
    }

    /// Whether edge `{x, y}` refines by Loop's `3/8, 3/8, 1/8, 1/8`: interior, not a
    /// crease, no concave corner's flattened spoke, tagged ends of regular gamma.
    fn edge_is_standard(&self, x: u32, y: u32) -> bool {
        let (Some(hx), Some(hy)) = (self.directed(x, y), self.directed(y, x)) else {
            return false;
        };
        if self.is_crease(hx)
            || self.concave_sector(hx).is_some()
            || self.concave_sector(hy).is_some()
        {
            return false;
        }
        let (wa, wb) = interior_edge_weights(
            self.tag(x).is_tagged(),
            self.gamma_at(x, y),
            self.tag(y).is_tagged(),
            self.gamma_at(y, x),
        );
        let s = T::from_f64(0.375);
        wa == s && wb == s
    }

    /// Whether face corner `h` is a crease vertex whose sector holding the face is
    /// regular: three faces, gamma 3/8, Loop's rule on its two interior spokes.
    fn is_crease_regular(&self, h: u32) -> bool {
        let x = self.origin(h);
        if self.tag(x) != VertexTag::Crease || self.corner_gamma(h) != T::from_f64(REGULAR_GAMMA) {
            return false;
        }
        // The sector's first face: clockwise from face h / 3 to a crease spoke.
        let mut s = h;
        let mut guard = 0;
        while !self.is_crease(s) {
            let t = self.twin(s);
            if t == NONE || guard > MAX_VALENCE {
                return false;
            }
            s = next(t);
            guard += 1;
        }
        // Three faces counter-clockwise, the last one ending at a crease spoke.
        let mut g = s;
        let mut spokes = [NONE; 2];
        for k in 0..3 {
            if k > 0 {
                let t = self.twin(prev(g));
                if self.is_crease(prev(g)) || t == NONE {
                    return false;
                }
                g = t;
                spokes[k - 1] = self.target(g);
            }
        }
        self.is_crease(prev(g))
            && self.edge_is_standard(x, spokes[0])
            && self.edge_is_standard(x, spokes[1])
    }

    /// Whether face `f` is one box-spline patch next to a regular crease, and which:
    /// `(true, r)` for a crease edge along lattice `4-5`, `(false, r)` for a crease
    /// vertex at lattice 4, lattice 4 being the face's corner `r`. The same patterns and
    /// conditions as the evaluator's neighbourhood ([`Region::is_box_spline_patch`]).
    ///
    /// [`Region::is_box_spline_patch`]: crate::region::Region::is_box_spline_patch
    fn crease_pattern(&self, f: usize) -> Option<(bool, usize)> {
        let c = self.face(f);
        let hs = [0, 1, 2].map(|k| (3 * f + k) as u32);
        let smooth = c.map(|v| self.is_regular_smooth_vertex(v));
        let mut crease = [false; 3];
        for ((c, &s), &h) in crease.iter_mut().zip(&smooth).zip(&hs) {
            *c = !s && self.is_crease_regular(h);
        }
        if !(0..3).all(|k| smooth[k] || crease[k]) || smooth.iter().all(|&s| s) {
            return None;
        }
        for r in 0..3 {
            let (s4, s5, s8) = (r, (r + 1) % 3, (r + 2) % 3);
            let (v4, v5, v8) = (c[s4], c[s5], c[s8]);
            let edge = if smooth[s8]
                && self.is_crease(hs[s4])
                && crease[s4]
                && crease[s5]
                && self.edge_is_standard(v4, v8)
                && self.edge_is_standard(v5, v8)
            {
                // One crease edge along 4-5: it must go on past both ends.
                let v7 = self.opp(v4, v8)?;
                let v3 = self.opp(v4, v7)?;
                let v9 = self.opp(v8, v5)?;
                let v6 = self.opp(v9, v5)?;
                self.opp(v7, v8)?;
                self.opp(v8, v9)?;
                if !self.is_crease_edge(v4, v3) || !self.is_crease_edge(v5, v6) {
                    continue;
                }
                true
            } else if smooth[s5]
                && smooth[s8]
                && crease[s4]
                && !hs.iter().any(|&h| self.is_crease(h))
            {
                // One crease vertex at 4, the crease running 1-4-7.
                let v7 = self.opp(v4, v8)?;
                let v1 = self.opp(v5, v4)?;
                if !self.is_crease_edge(v4, v7) || !self.is_crease_edge(v4, v1) {
                    continue;
                }
                let v9 = self.opp(v8, v5)?;
                self.opp(v5, v1)?;
                self.opp(v9, v5)?;
                self.opp(v7, v8)?;
                self.opp(v8, v9)?;
                false
            } else {
                continue;
            };
            // A concave corner's spokes follow the flatness rule, not the box spline's.
            let st = self.crease_lattice_at(f, edge, r);
            if st.iter().any(|p| {
                [p.a, p.b, p.m]
                    .iter()
                    .any(|&v| v != NONE && self.is_concave_corner(v))
            }) {
                return None;
            }
            return Some((edge, r));
        }
        None
    }

    /// The lattice of a face classified as [`Self::crease_pattern`] found it, by walking
    /// half-edges (every twin on the way exists: the classification checked it), in the
    /// face's own orientation.
    fn crease_lattice_at(&self, f: usize, edge: bool, r: usize) -> [LatticePoint; 12] {
        // A face corner, below 3 already (from the face class or the classification's
        // loop): the `%` only spares the checks.
        let r = r % 3;
        let real = LatticePoint::real;
        let ph = LatticePoint::phantom;
        let h = |k: usize| (3 * f + k % 3) as u32;
        let (e45, e58, e84) = (h(r), h(r + 1), h(r + 2));
        let c = self.face(f);
        let (v4, v5, v8) = (c[r], c[(r + 1) % 3], c[(r + 2) % 3]);
        let o = |h: u32| self.origin(h);
        let tw = |h: u32| self.twin(h);
        // The faces across 8-4 and 5-8: (4, 8, 7) and (8, 5, 9).
        let t = tw(e84);
        let t2 = tw(e58);
        let v7 = o(prev(t));
        let v9 = o(prev(t2));
        let v10 = o(prev(tw(next(t))));
        let v11 = o(prev(tw(prev(t2))));
        let v6 = o(prev(tw(next(t2))));
        let st = if edge {
            let v3 = o(prev(tw(prev(t))));
            [
                ph(v3, v4, v7),
                ph(v4, v5, v8),
                ph(v5, v6, v9),
                real(v3),
                real(v4),
                real(v5),
                real(v6),
                real(v7),
                real(v8),
                real(v9),
                real(v10),
                real(v11),
            ]
        } else {
            // The face across 4-5: (5, 4, 1).
            let t1 = tw(e45);
            let v1 = o(prev(t1));
            let v2 = o(prev(tw(prev(t1))));
            [
                ph(v1, v4, v5),
                real(v1),
                real(v2),
                ph(v4, v7, v8),
                real(v4),
                real(v5),
                real(v6),
                real(v7),
                real(v8),
                real(v9),
                real(v10),
                real(v11),
            ]
        };
        // Rotated so that lattice 4, 5, 8 are the face's corners 0, 1, 2: rotation `R`
        // (4 -> 5 -> 8 -> 4) taken `r` times.
        let mut out = st;
        for _ in 0..r {
            let before = out;
            for (&p, &j) in before.iter().zip(&LATTICE_ROTATION) {
                set(&mut out, j, p);
            }
        }
        out
    }

    /// The 12 control vertices of regular face `f` in box-spline order
    /// (`docs/design.md`, Box-spline patches: the face is the lattice triangle `(4, 5, 8)`).
    pub fn regular_stencil(&self, f: usize) -> [u32; 12] {
        let h0 = 3 * f as u32;
        let h1 = next(h0);
        let h2 = prev(h0);
        let o = |h: u32| self.origin(h);
        let tw = |h: u32| self.twin(h);
        let (t0, t1, t2) = (tw(h0), tw(h1), tw(h2));
        [
            o(prev(tw(next(t0)))),
            o(prev(t0)),
            o(prev(tw(prev(t0)))),
            o(prev(tw(prev(t2)))),
            o(h0),
            o(h1),
            o(prev(tw(next(t1)))),
            o(prev(t2)),
            o(h2),
            o(prev(t1)),
            o(prev(tw(next(t2)))),
            o(prev(tw(prev(t1)))),
        ]
    }

    pub(crate) fn set_vertex_tag(&mut self, v: u32, tag: VertexTag) {
        set(self.tags, v as usize, tag_to_u8(tag));
    }

    /// The same mesh over the same storage, borrowed for a shorter life (to hand to a
    /// solver that owns its mesh while this one stays the caller's).
    pub fn reborrow(&mut self) -> ControlMesh<'_, T, I> {
        ControlMesh {
            positions: &mut *self.positions,
            faces: self.faces,
            triangles: self.triangles,
            twins: &mut *self.twins,
            vertex_edge: &mut *self.vertex_edge,
            tags: &mut *self.tags,
            flags: &mut *self.flags,
            face_class: &mut *self.face_class,
            gammas: &mut *self.gammas,
            beta: self.beta,
            concave_flatness: self.concave_flatness,
        }
    }

    /// Number of control vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }
    /// Number of triangles.
    pub fn face_count(&self) -> usize {
        self.triangles.len()
    }
    /// The interior weight this mesh was built with.
    pub fn beta(&self) -> Beta {
        self.beta
    }
    /// Whether concave corners get the flatness modification.
    pub fn concave_flatness(&self) -> bool {
        self.concave_flatness
    }
    pub(crate) fn set_concave_flatness(&mut self, on: bool) {
        self.concave_flatness = on;
    }
    /// Control point positions.
    pub fn positions(&self) -> &[Vec3<T>] {
        self.positions
    }
    /// Control point positions, to move (topology and tags stay).
    pub fn positions_mut(&mut self) -> &mut [Vec3<T>] {
        self.positions
    }
    /// FNV-1a hash of the bits of all control points (as `f64`, little-endian): the same
    /// input gives the same hash on every platform, which is how runs are compared.
    pub fn positions_hash(&self) -> u64 {
        let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
        for p in self.positions.iter() {
            for c in p {
                for b in c.to_f64().to_bits().to_le_bytes() {
                    hash ^= u64::from(b);
                    hash = hash.wrapping_mul(0x0100_0000_01b3);
                }
            }
        }
        hash
    }

    /// The three vertices of face `f` ([`NONE`] each if `f` is not a face).
    pub fn face(&self, f: usize) -> [u32; 3] {
        self.triangles
            .get(f)
            .map_or([NONE; 3], |t| t.map(MeshIndex::load))
    }
    /// The tag of vertex `v` ([`VertexTag::Smooth`], untagged, if `v` is not a vertex).
    pub fn tag(&self, v: u32) -> VertexTag {
        tag_from_u8(self.tags.get(v as usize).copied().unwrap_or(0))
    }
    /// Whether half-edge `h` (corner `h % 3` of face `h / 3`, running to the next corner)
    /// lies on a crease (false if `h` is not a half-edge).
    pub fn is_crease(&self, h: u32) -> bool {
        self.flags
            .get(h as usize / 8)
            .is_some_and(|b| b & (1 << (h % 8)) != 0)
    }
    /// Marks half-edge `h` a crease (`h` a half-edge of this mesh: the only callers pass
    /// one, and a number past the flags changes nothing).
    fn set_crease(&mut self, h: u32) {
        if let Some(b) = self.flags.get_mut(h as usize / 8) {
            *b |= 1 << (h % 8);
        }
    }

    /// The gamma of the sector holding face corner `h` (meaningful at tagged vertices;
    /// the regular 3/8 of an untagged corner if `h` is not a face corner).
    pub fn corner_gamma(&self, h: u32) -> T {
        self.gammas
            .get(h as usize)
            .copied()
            .unwrap_or(T::from_f64(REGULAR_GAMMA))
    }
    /// The twin of half-edge `h`, or [`NONE`] on the mesh boundary (and if `h` is not a
    /// half-edge: every accessor answers [`NONE`] for "no such element", [`NONE`] itself
    /// included, so a walk that steps off the mesh ends there).
    pub fn twin(&self, h: u32) -> u32 {
        load_at(self.twins, h)
    }
    /// The vertex half-edge `h` starts from ([`NONE`] if `h` is not a half-edge).
    pub fn origin(&self, h: u32) -> u32 {
        load_at(self.faces, h)
    }
    /// The vertex half-edge `h` points to ([`NONE`] if `h` is not a half-edge).
    pub fn target(&self, h: u32) -> u32 {
        // Through the face's triangle: `next(h)` of a number past the half-edges could
        // wrap onto one.
        let t = self.triangles.get((h / 3) as usize);
        t.map_or(NONE, |[a, b, c]| match h % 3 {
            0 => b.load(),
            1 => c.load(),
            _ => a.load(),
        })
    }
    /// The first outgoing half-edge of `v` (for a boundary vertex, its boundary edge;
    /// [`NONE`] if `v` is not a vertex).
    pub fn vertex_edge(&self, v: u32) -> u32 {
        load_at(self.vertex_edge, v)
    }
    /// Whether `v` lies on the mesh boundary (false if `v` is not a vertex).
    pub fn is_boundary_vertex(&self, v: u32) -> bool {
        let h = self.vertex_edge(v);
        self.twins.get(h as usize) == Some(&I::NONE)
    }

    /// Calls `f` for each outgoing half-edge of `v`, counter-clockwise, starting at
    /// [`Self::vertex_edge`]; returns the number visited (none if `v` is not a vertex).
    pub fn for_each_outgoing(&self, v: u32, mut f: impl FnMut(&Self, u32)) -> usize {
        // A vertex's start, and every twin, is a half-edge or NONE (validated when built).
        let start = self.vertex_edge(v);
        if start == NONE {
            return 0;
        }
        let mut h = start;
        let mut count = 0;
        loop {
            f(self, h);
            count += 1;
            let t = self.twin(prev(h));
            if t == NONE || t == start || count > 4 * MAX_VALENCE {
                break;
            }
            h = t;
        }
        count
    }

    fn fan_size(&self, v: u32) -> (usize, bool) {
        let n = self.for_each_outgoing(v, |_, _| {});
        (n, self.is_boundary_vertex(v))
    }

    /// The half-edge running from `a` to `b`, or its reverse if only that exists.
    pub fn find_half_edge(&self, a: u32, b: u32) -> Option<u32> {
        if a as usize >= self.vertex_count() || b as usize >= self.vertex_count() {
            return None;
        }
        let mut found = None;
        self.for_each_outgoing(a, |m, h| {
            if m.target(h) == b {
                found = Some(h);
            }
            let p = prev(h);
            if m.origin(p) == b && found.is_none() {
                found = Some(p);
            }
        });
        found
    }

    /// The sector angle `alpha = k theta` that corner `v`'s rules were built with (from
    /// its sectors' gammas: the angle measured on the control mesh when it was tagged, or
    /// the one given in [`TagOptions::corner_angles`]; refinement keeps it), if every
    /// sector of `v` has the same one; `None` for a vertex that is not a corner, or a
    /// corner whose sectors differ (one with interior creases through it).
    ///
    /// Written next to a control mesh, it lets the mesh be tagged again with the rules it
    /// was solved with: the angle measured on moved control points would be another.
    pub fn corner_sector_angle(&self, v: u32) -> Option<f64> {
        if v as usize >= self.vertex_count() || self.tag(v) != VertexTag::Corner {
            return None;
        }
        let (ring, n) = self.sector_ring(v);
        let mut rest = ring.get(..n).unwrap_or(&[]);
        let mut angle: Option<f64> = None;
        while let Some((first, sector, tail)) = self.split_sector(rest) {
            let alpha = sector.len() as f64 * theta_of_gamma(self.corner_gamma(first).to_f64());
            match angle {
                None => angle = Some(alpha),
                Some(a) if (a - alpha).abs() <= 1e-9 * a => {}
                Some(_) => return None,
            }
            rest = tail;
        }
        angle
    }

    /// The outgoing half-edges of `v` (the first `n` of the array), counter-clockwise
    /// from a crease half-edge (from [`Self::vertex_edge`] if none): the sectors are
    /// contiguous runs, each from a crease half-edge to the next ([`Self::split_sector`]).
    fn sector_ring(&self, v: u32) -> ([u32; 4 * MAX_VALENCE], usize) {
        let mut ring = [NONE; 4 * MAX_VALENCE];
        let mut n = 0;
        self.for_each_outgoing(v, |_, h| {
            if let Some(slot) = ring.get_mut(n) {
                *slot = h;
                n += 1;
            }
        });
        // `n` stops at the ring's length: the `min` only spares the check.
        let live = &mut ring[..n.min(4 * MAX_VALENCE)];
        if let Some(start) = live.iter().position(|&h| self.is_crease(h)) {
            if let Some(run) = live.get_mut(start..) {
                // Rotating left by `start`: the run from `start` first.
                run.reverse();
            }
            if let Some(before) = live.get_mut(..start) {
                before.reverse();
            }
            live.reverse();
        }
        (ring, n)
    }

    /// The first sector of `ring` (from [`Self::sector_ring`]), up to the next crease
    /// half-edge after its first: its first half-edge, the sector, and the rest of the
    /// ring; `None` for an empty ring.
    fn split_sector<'r>(&self, ring: &'r [u32]) -> Option<(u32, &'r [u32], &'r [u32])> {
        let (&first, rest) = ring.split_first()?;
        let k = rest.iter().take_while(|&&h| !self.is_crease(h)).count();
        let (sector, tail) = ring.split_at_checked(1 + k)?;
        Some((first, sector, tail))
    }

    fn assign_sector_gammas(
        &mut self,
        v: u32,
        tag: VertexTag,
        override_angle: Option<f64>,
    ) -> Result<(), MeshError> {
        let (ring, n) = self.sector_ring(v);
        let mut rest = ring.get(..n).unwrap_or(&[]);
        while let Some((_, sector, tail)) = self.split_sector(rest) {
            let k = sector.len();
            // A crease sector of three faces is the regular case: exactly Loop's 3/8. A
            // crease sector's angle parameter is pi / k; only a corner without a given
            // angle needs the one measured on the control mesh.
            let gamma = if tag == VertexTag::Crease && k == 3 {
                T::from_f64(REGULAR_GAMMA)
            } else {
                let alpha = match (tag, override_angle) {
                    (VertexTag::Corner, Some(a)) => a,
                    (VertexTag::Corner, None) => {
                        let mut alpha = 0.0f64;
                        for &h in sector {
                            alpha += self.corner_angle(h)?;
                        }
                        alpha
                    }
                    _ => 0.0,
                };
                T::from_f64(gamma_of_theta(sector_theta(tag, k, alpha)))
            };
            for &h in sector {
                set(self.gammas, h as usize, gamma);
            }
            rest = tail;
        }
        Ok(())
    }

    /// The sector of `origin(h)` holding the non-crease half-edge `h`, if that vertex is a
    /// corner and the sector is concave ([`is_concave_sector`]): the sector's spokes
    /// `p_0 .. p_k` counter-clockwise (its two crease spokes at the ends), `k`, and the
    /// index `i` of `target(h)` among them.
    pub(crate) fn concave_sector(&self, h: u32) -> Option<ConcaveSector> {
        let v = self.origin(h);
        if !self.concave_flatness || self.tag(v) != VertexTag::Corner || self.is_crease(h) {
            return None;
        }
        const CAP: usize = MAX_VALENCE + 2;
        let mut spokes = [NONE; CAP];
        let mut crease = [false; CAP];
        let mut j = usize::MAX;
        let mut n = 0;
        let mut last = NONE;
        self.for_each_outgoing(v, |m, g| {
            if n < CAP {
                if g == h {
                    j = n;
                }
                spokes[n] = m.target(g);
                crease[n] = m.is_crease(g);
                n += 1;
            }
            last = g;
        });
        let open = self.is_boundary_vertex(v);
        if open && n < CAP {
            spokes[n] = self.origin(prev(last));
            crease[n] = true;
            n += 1;
        }
        // `n <= CAP` (filled only below it): the `min` only spares the checks.
        let n = n.min(CAP);
        let (spokes, crease) = (&spokes[..n], &crease[..n]);
        // `j < n` (unset, usize::MAX, fails it) makes the splits below in range.
        if j >= n || n < 3 {
            return None;
        }
        let is = |c: &bool| *c;
        let (s, k) = if open {
            // Back to the last crease at or before `j` (or the first spoke), on to the
            // first crease at or after it (or the last spoke).
            let s = crease[..=j].iter().rposition(is).unwrap_or(0);
            let t = crease[j..n - 1]
                .iter()
                .position(is)
                .map_or(n - 1, |p| j + p);
            (s, t - s)
        } else {
            // A closed fan: both ways modulo n to the bounding creases.
            let s = match crease[..=j].iter().rposition(is) {
                Some(s) => s,
                None => j + 1 + crease[j + 1..].iter().rposition(is)?,
            };
            // The next crease after `s`, `s` itself after a whole turn (`s < n`: the
            // split cannot fail).
            let (upto, after) = crease.split_at_checked(s + 1)?;
            let k = match after.iter().position(is) {
                Some(p) => p + 1,
                None => n - s + upto.iter().position(is).unwrap_or(s),
            };
            (s, k)
        };
        if !is_concave_sector(k, self.corner_gamma(h).to_f64()) {
            return None;
        }
        let mut p = [NONE; CAP];
        for (m, q) in p.iter_mut().enumerate().take(k + 1) {
            *q = spokes[(s + m) % n];
        }
        let i = (j + n - s) % n;
        Some(ConcaveSector { spokes: p, k, i })
    }

    /// Whether vertex `v` is a corner with a concave sector that gets the flatness
    /// modification (always false without [`TagOptions::concave_flatness`]).
    pub(crate) fn is_concave_corner(&self, v: u32) -> bool {
        if !self.concave_flatness || self.tag(v) != VertexTag::Corner {
            return false;
        }
        let mut found = false;
        self.for_each_outgoing(v, |m, h| {
            if !found && m.concave_sector(h).is_some() {
                found = true;
            }
        });
        found
    }

    /// The angle of face corner `h` on the control mesh (radians); an error names the
    /// face if one of its vertices has no position (stage Faces rejects that first).
    fn corner_angle(&self, h: u32) -> Result<f64, MeshError> {
        let p = |v: u32| {
            let q = self
                .positions
                .get(v as usize)
                .ok_or(MeshError::IndexOutOfRange {
                    face: h / 3,
                    index: v,
                })?;
            Ok([q[0].to_f64(), q[1].to_f64(), q[2].to_f64()])
        };
        let o = p(self.origin(h))?;
        let e1 = sub(p(self.target(h))?, o);
        let e2 = sub(p(self.origin(prev(h)))?, o);
        Ok(libm::atan2(norm(cross(e1, e2)), dot(e1, e2)))
    }
}

/// A control mesh being built: validation, adjacency, tags and face classes, in steps of
/// bounded work ([`Self::advance`]); [`ControlMesh::new`] runs them all in one call.
///
/// The stages, each a loop over vertices, faces or half-edges that can stop after any
/// item: coordinates checked; faces checked; face corners counted per vertex; outgoing
/// lists threaded; twins matched (per vertex); start half-edges; fans checked; crease
/// flags; vertex tags; sector gammas (per vertex); face classes (per face). The same
/// [`TagOptions`] must be given to every call.
pub struct MeshBuild<'a, T: Scalar, I: MeshIndex> {
    mesh: ControlMesh<'a, T, I>,
    stage: BuildStage,
    cursor: usize,
    /// Topology only (a refined mesh takes its tags from its parent).
    untagged: bool,
}

/// Where a [`MeshBuild`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum BuildStage {
    Positions,
    Faces,
    CountReset,
    Count,
    CountCheck,
    HeadsReset,
    Lists,
    Match,
    StartReset,
    Start,
    Fans,
    TagsReset,
    FlagsReset,
    BoundaryCreases,
    CallerCreases,
    Corners,
    Angles,
    VertexTags,
    GammasReset,
    AnglesAtCorners,
    SectorGammas,
    ClassifyRegular,
    ClassifyCrease,
    Done,
}

/// Estimated Cortex-M4F instructions per item of each stage: the largest item of each
/// kind measured on QEMU's mps2-an386, rounded up (docs/experiments/time-slicing.md).
mod cost {
    /// A cheap pass over one element (a reset, a check, a count).
    pub const CHEAP: u32 = 32;
    /// Matching one vertex's outgoing half-edges with their twins.
    pub const MATCH: u32 = 3000;
    /// Walking one vertex's fan.
    pub const FAN: u32 = 1500;
    /// Finding one of the caller's creases.
    pub const CREASE: u32 = 1500;
    /// One vertex's tag.
    pub const TAG: u32 = 1000;
    /// One tagged vertex's sector gammas (soft-float `f64` trigonometry on the device).
    pub const GAMMAS: u32 = 40_000;
    /// Whether one face is regular (its corners' fans).
    pub const REGULAR: u32 = 1500;
    /// Whether a face that is not regular is a crease lattice.
    pub const CREASE_LATTICE: u32 = 15_000;
}

impl<'a, T: Scalar, I: MeshIndex> MeshBuild<'a, T, I> {
    /// Checks the buffers' sizes and lays the mesh out in them; no other work.
    pub fn start(
        positions: &'a mut [Vec3<T>],
        faces: &'a [[I; 3]],
        words: &'a mut [I],
        bytes: &'a mut [u8],
        scalars: &'a mut [T],
        tags: &TagOptions<'_>,
    ) -> Result<Self, MeshError> {
        let nv = positions.len();
        let nf = faces.len();
        if nf == 0 {
            return Err(MeshError::Empty);
        }
        let layout = MeshLayout::new(nv, nf);
        if !layout.fits::<I>() {
            return Err(MeshError::TooLarge);
        }
        if words.len() < layout.words() {
            return Err(MeshError::Capacity {
                buffer: Buffer::Words,
                needed: layout.words(),
                provided: words.len(),
            });
        }
        if bytes.len() < layout.bytes() {
            return Err(MeshError::Capacity {
                buffer: Buffer::Bytes,
                needed: layout.bytes(),
                provided: bytes.len(),
            });
        }
        if scalars.len() < layout.scalars() {
            return Err(MeshError::Capacity {
                buffer: Buffer::Scalars,
                needed: layout.scalars(),
                provided: scalars.len(),
            });
        }
        let wl = layout.words();
        let mut w: &mut [I] = words;
        let twins = take(&mut w, 3 * nf, Buffer::Words, wl)?;
        let vertex_edge = take(&mut w, nv, Buffer::Words, wl)?;
        let bl = layout.bytes();
        let mut b: &mut [u8] = bytes;
        let vtags = take(&mut b, nv, Buffer::Bytes, bl)?;
        let flags = take(&mut b, (3 * nf).div_ceil(8), Buffer::Bytes, bl)?;
        let face_class = take(&mut b, nf, Buffer::Bytes, bl)?;
        let mut s: &mut [T] = scalars;
        let gammas = take(&mut s, 3 * nf, Buffer::Scalars, 3 * nf)?;
        Ok(MeshBuild {
            mesh: ControlMesh {
                positions,
                faces: faces.as_flattened(),
                triangles: faces,
                twins,
                vertex_edge,
                tags: vtags,
                face_class,
                flags,
                gammas,
                beta: tags.beta,
                concave_flatness: tags.concave_flatness,
            },
            stage: BuildStage::Positions,
            cursor: 0,
            untagged: false,
        })
    }

    /// Whether the mesh is complete ([`Self::finish`] gives it).
    pub fn is_done(&self) -> bool {
        self.stage == BuildStage::Done
    }

    /// The built mesh, or [`MeshError::Unfinished`] before [`Self::is_done`].
    pub fn finish(self) -> Result<ControlMesh<'a, T, I>, MeshError> {
        if self.stage != BuildStage::Done {
            return Err(MeshError::Unfinished);
        }
        Ok(self.mesh)
    }

    /// Goes on with the build within `budget`; returns whether it is done.
    pub fn advance(
        &mut self,
        budget: &mut Budget,
        tags: &TagOptions<'_>,
    ) -> Result<bool, MeshError> {
        use BuildStage::*;
        let nv = self.mesh.vertex_count();
        let nh = self.mesh.faces.len();
        while self.stage != Done {
            // How many items the stage has, and what each costs.
            let (items, each) = match self.stage {
                Positions | CountReset | CountCheck | HeadsReset | StartReset | TagsReset => {
                    (nv, cost::CHEAP)
                }
                Faces => (nh / 3, cost::CHEAP),
                Count | Lists | Start | BoundaryCreases => (nh, cost::CHEAP),
                Match => (nv, cost::MATCH),
                Fans => (nv, cost::FAN),
                FlagsReset => (self.mesh.flags.len(), cost::CHEAP),
                CallerCreases => (tags.creases.len(), cost::CREASE),
                Corners => (tags.corners.len(), cost::CHEAP),
                Angles | AnglesAtCorners => (tags.corner_angles.len(), cost::CHEAP),
                VertexTags => (nv, cost::TAG + cost::CHEAP * tags.corners.len() as u32),
                GammasReset => (nh, cost::CHEAP),
                SectorGammas => (nv, cost::GAMMAS),
                ClassifyRegular => (nh / 3, cost::REGULAR),
                ClassifyCrease => (nh / 3, cost::CREASE_LATTICE),
                Done => (0, 0),
            };
            while self.cursor < items {
                // Items that do nothing cost next to nothing.
                let idle = match self.stage {
                    SectorGammas => !self.mesh.tag(self.cursor as u32).is_tagged(),
                    ClassifyCrease => self.mesh.is_lattice_face(self.cursor),
                    _ => false,
                };
                if !budget.take(if idle { cost::CHEAP } else { each }) {
                    return Ok(false);
                }
                self.item(self.cursor, tags)?;
                self.cursor += 1;
            }
            self.cursor = 0;
            self.stage = match self.stage {
                Positions => Faces,
                Faces => CountReset,
                CountReset => Count,
                Count => CountCheck,
                CountCheck => HeadsReset,
                HeadsReset => Lists,
                Lists => Match,
                Match => StartReset,
                StartReset => Start,
                Start => Fans,
                Fans => TagsReset,
                TagsReset if self.untagged => Done,
                TagsReset => FlagsReset,
                FlagsReset => BoundaryCreases,
                BoundaryCreases => CallerCreases,
                CallerCreases => Corners,
                Corners => Angles,
                Angles => VertexTags,
                VertexTags => GammasReset,
                GammasReset => AnglesAtCorners,
                AnglesAtCorners => SectorGammas,
                SectorGammas => ClassifyRegular,
                ClassifyRegular => ClassifyCrease,
                ClassifyCrease | Done => Done,
            };
        }
        Ok(true)
    }

    /// Item `i` of the current stage (`i` below the stage's item count,
    /// [`Self::advance`]).
    fn item(&mut self, i: usize, tags: &TagOptions<'_>) -> Result<(), MeshError> {
        use BuildStage::*;
        let mesh = &mut self.mesh;
        let nv = mesh.vertex_count();
        let faces = mesh.faces;
        // Half-edge `h`'s ends, NONE past the half-edges. Every face index is checked
        // below `nv` (stage Faces) before it indexes anything; the lookups that follow
        // still name the face if one is not.
        let origin = |h: usize| faces.get(h).map_or(NONE, |x| x.load());
        let target = |h: usize| origin(next(h as u32) as usize);
        let out_of_range = |h: usize| MeshError::IndexOutOfRange {
            face: (h / 3) as u32,
            index: origin(h),
        };
        match self.stage {
            Positions => {
                if let Some(p) = mesh.positions.get(i) {
                    if !(p[0].is_finite() && p[1].is_finite() && p[2].is_finite()) {
                        return Err(MeshError::NonFinite { vertex: i as u32 });
                    }
                }
            }
            Faces => {
                if let Some(&tri) = mesh.triangles.get(i) {
                    for x in tri {
                        if x.load() as usize >= nv {
                            return Err(MeshError::IndexOutOfRange {
                                face: i as u32,
                                index: x.load(),
                            });
                        }
                    }
                    if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                        return Err(MeshError::RepeatedIndex { face: i as u32 });
                    }
                }
            }
            // Face corners per vertex (counted in the vertex array): a vertex in more
            // faces than a fan can be walked around is rejected before its list is
            // searched.
            CountReset => set(mesh.vertex_edge, i, I::store(0)),
            Count => {
                let c = mesh
                    .vertex_edge
                    .get_mut(origin(i) as usize)
                    .ok_or_else(|| out_of_range(i))?;
                *c = I::store(c.load() + 1);
            }
            CountCheck => {
                if let Some(c) = mesh.vertex_edge.get(i) {
                    if c.load() as usize > FAN_LIMIT {
                        return Err(MeshError::UnsupportedValence {
                            vertex: i as u32,
                            valence: c.load(),
                        });
                    }
                }
            }
            // Outgoing lists: head in `vertex_edge`, links in `twins`, in half-edge order
            // (threaded from the last half-edge back).
            HeadsReset => set(mesh.vertex_edge, i, I::NONE),
            Lists => {
                let h = faces.len().wrapping_sub(1 + i);
                let head = mesh
                    .vertex_edge
                    .get_mut(origin(h) as usize)
                    .ok_or_else(|| out_of_range(h))?;
                set(mesh.twins, h, *head);
                *head = I::store(h as u32);
            }
            Match => {
                let a = i;
                let twins = &mut *mesh.twins;
                let vertex_edge = &mut *mesh.vertex_edge;
                let mut h = load_at(vertex_edge, a as u32);
                set(vertex_edge, a, I::NONE);
                // A list's links are half-edges, its end NONE: past every slice's end, so
                // `get` is both the end test and the bounds check.
                while let Some(&link) = twins.get(h as usize) {
                    let hu = h as usize;
                    let next_h = link.load();
                    let bb = target(hu);
                    // Other unmatched half-edges `a -> b` of this vertex.
                    let mut same = 0;
                    let mut g = next_h;
                    while let Some(&after) = twins.get(g as usize) {
                        if target(g as usize) == bb {
                            same += 1;
                        }
                        g = after.load();
                    }
                    // Unmatched half-edges `b -> a`: the first becomes the twin, unlinked.
                    // `b`'s list was consumed if `b` came first; its entries left
                    // unmatched then are boundary edges and already final, so only a
                    // later `b` is searched.
                    let mut found = NONE;
                    let mut reverse = 0;
                    let mut prev_g = NONE;
                    let mut g = if (bb as usize) < a {
                        NONE
                    } else {
                        load_at(vertex_edge, bb)
                    };
                    while let Some(&after) = twins.get(g as usize) {
                        let after = after.load();
                        if target(g as usize) == a as u32 {
                            reverse += 1;
                            if found == NONE {
                                found = g;
                                if prev_g == NONE {
                                    set(vertex_edge, bb as usize, I::store(after));
                                } else {
                                    set(twins, prev_g as usize, I::store(after));
                                }
                                g = after;
                                continue;
                            }
                        }
                        prev_g = g;
                        g = after;
                    }
                    let (lo, hi) = (a.min(bb as usize) as u32, a.max(bb as usize) as u32);
                    match (same, reverse) {
                        (0, 0) | (0, 1) => {}
                        (1, 0) => return Err(MeshError::InconsistentOrientation { a: lo, b: hi }),
                        _ => return Err(MeshError::NonManifoldEdge { a: lo, b: hi }),
                    }
                    set(twins, hu, I::store(found));
                    // Nothing to link when no twin was found (NONE).
                    set(twins, found as usize, I::store(h));
                    h = next_h;
                }
            }
            // A start half-edge per vertex: a boundary vertex starts at its outgoing
            // boundary half-edge. Face corners per vertex again (in the tag bytes, at most
            // FAN_LIMIT).
            StartReset => set(mesh.tags, i, 0),
            Start => {
                let v = origin(i) as usize;
                let (Some(count), Some(start)) =
                    (mesh.tags.get_mut(v), mesh.vertex_edge.get_mut(v))
                else {
                    return Err(out_of_range(i));
                };
                *count += 1;
                if *start == I::NONE || load_at(mesh.twins, i as u32) == NONE {
                    *start = I::store(i as u32);
                }
            }
            Fans => {
                let v = i;
                if load_at(mesh.vertex_edge, v as u32) == NONE {
                    return Err(MeshError::UnusedVertex { vertex: v as u32 });
                }
                let (faces_in_fan, boundary) = mesh.fan_size(v as u32);
                if mesh.tags.get(v).map(|&c| usize::from(c)) != Some(faces_in_fan) {
                    return Err(MeshError::NonManifoldVertex { vertex: v as u32 });
                }
                let valence = faces_in_fan + usize::from(boundary);
                if valence > MAX_VALENCE || (!boundary && valence < 3) {
                    return Err(MeshError::UnsupportedValence {
                        vertex: v as u32,
                        valence: valence as u32,
                    });
                }
            }
            TagsReset => set(mesh.tags, i, 0),
            // Crease flags: boundary edges, then the caller's.
            FlagsReset => set(mesh.flags, i, 0),
            BoundaryCreases => {
                if mesh.twin(i as u32) == NONE {
                    mesh.set_crease(i as u32);
                }
            }
            CallerCreases => {
                if let Some(&[a, bb]) = tags.creases.get(i) {
                    let h = mesh
                        .find_half_edge(a, bb)
                        .ok_or(MeshError::NotAnEdge { a, b: bb })?;
                    mesh.set_crease(h);
                    let t = mesh.twin(h);
                    if t != NONE {
                        mesh.set_crease(t);
                    }
                }
            }
            Corners => {
                if let Some(&c) = tags.corners.get(i) {
                    if c as usize >= nv {
                        return Err(MeshError::NotAVertex { vertex: c });
                    }
                }
            }
            Angles => {
                if let Some(&(c, ang)) = tags.corner_angles.get(i) {
                    if c as usize >= nv {
                        return Err(MeshError::NotAVertex { vertex: c });
                    }
                    if !(ang > 0.0 && ang < 4.0 * core::f64::consts::PI) {
                        return Err(MeshError::BadCornerAngle { vertex: c });
                    }
                }
            }
            VertexTags => {
                let v = i;
                let (nfaces, boundary) = mesh.fan_size(v as u32);
                let mut creases = 0usize;
                mesh.for_each_outgoing(v as u32, |m, h| {
                    if m.is_crease(h) {
                        creases += 1;
                    }
                    // The incoming boundary edge of the last face is a crease too.
                    let p = prev(h);
                    if m.twin(p) == NONE {
                        creases += 1;
                    }
                });
                let tag = if tags.corners.contains(&(v as u32))
                    || (boundary && nfaces == 1)
                    || creases >= 3
                {
                    VertexTag::Corner
                } else if creases == 2 {
                    VertexTag::Crease
                } else if creases == 1 {
                    VertexTag::Dart
                } else {
                    VertexTag::Smooth
                };
                set(mesh.tags, v, tag_to_u8(tag));
            }
            // Sector gammas per face corner.
            GammasReset => set(mesh.gammas, i, T::from_f64(REGULAR_GAMMA)),
            AnglesAtCorners => {
                if let Some(&(c, _)) = tags.corner_angles.get(i) {
                    if mesh.tag(c) != VertexTag::Corner {
                        return Err(MeshError::AngleNotAtCorner { vertex: c });
                    }
                }
            }
            SectorGammas => {
                let v = i as u32;
                let tag = mesh.tag(v);
                if tag.is_tagged() {
                    let override_angle = tags
                        .corner_angles
                        .iter()
                        .find(|(c, _)| *c == v)
                        .map(|(_, a)| *a);
                    mesh.assign_sector_gammas(v, tag, override_angle)?;
                }
            }
            ClassifyRegular => {
                mesh.classify_regular(i);
            }
            ClassifyCrease => {
                if !mesh.is_lattice_face(i) {
                    mesh.classify_crease(i);
                }
            }
            Done => {}
        }
        Ok(())
    }
}

/// Sets `s[i]` (an `i` past the end, as [`NONE`] is, sets nothing).
#[inline]
fn set<X>(s: &mut [X], i: usize, x: X) {
    if let Some(y) = s.get_mut(i) {
        *y = x;
    }
}

/// A concave corner sector seen from one of its interior spokes (see
/// [`ControlMesh::concave_sector`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ConcaveSector {
    /// `p_0 .. p_k`; entries past `k` are [`NONE`].
    pub spokes: [u32; MAX_VALENCE + 2],
    /// Faces in the sector.
    pub k: usize,
    /// Index of the spoke asked about.
    pub i: usize,
}

/// The next half-edge in the same face.
#[inline]
pub fn next(h: u32) -> u32 {
    if h % 3 == 2 {
        h - 2
    } else {
        h + 1
    }
}
/// The previous half-edge in the same face.
#[inline]
pub fn prev(h: u32) -> u32 {
    if h.is_multiple_of(3) {
        h + 2
    } else {
        h - 1
    }
}
