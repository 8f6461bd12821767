//! Quadrature stencils of the faces that are not one box-spline patch, shared between
//! faces whose neighbourhoods are the same: one *class* per distinct neighbourhood.
//!
//! A face's stencils (the basis weights of its quadrature points over its neighbourhood's
//! vertices, [`crate::tables::point_stencil`]) depend only on its [`Region`]: the faces
//! around its corners in their local numbering, crease bits, vertex tags, sector gammas,
//! the interior weight and the quadrature's grading. That description is the class's
//! *key*, stored with it and compared byte for byte, so a lookup is exact and costs no
//! stencil computation. Entries are in the region's local numbering; a face maps them to
//! control vertices through its own region ([`Region::origin`]).
//!
//! A [`ClassBuilder`] fills caller storage (on the host, or on a device at start-up); a
//! [`StencilClasses`] is the finished, read-only table, which can also live in flash as
//! `static` data ([`StencilClasses::from_parts`], written by
//! [`StencilClasses::write_rust`]): with the job class fixed (a grid panel with right
//! angles at its corners, say), the classes depend on topology alone.

use crate::buffer::Buffer;
use crate::eval::EvalError;
use crate::mesh::{ControlMesh, MeshIndex};
use crate::quadrature::{for_each_patch_point, QuadratureOptions};
use crate::region::{Region, REGION_FACES, REGION_VERTICES};
use crate::rules::{Beta, VertexTag, REGULAR_GAMMA};
use crate::scalar::Scalar;
use crate::tables::{point_stencil, FacePoint, StencilWorkspace};

/// Weights per stencil entry: the first derivatives `w_u, w_v` (what assembling the
/// area's gradient and Hessian takes; values and second derivatives are evaluated where
/// needed).
pub const WEIGHTS: usize = 2;

/// Longest key: a region's header, faces and vertices (see [`describe`]).
pub const MAX_KEY_BYTES: usize = 6 + REGION_FACES * (4 + 3 * 9) + REGION_VERTICES;

/// Why a class table could not be built or used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClassError {
    /// A stencil could not be evaluated (a neighbourhood beyond the fixed capacity).
    Eval(EvalError),
    /// A caller buffer of the builder is too short.
    Capacity {
        /// Which buffer: [`Buffer::Classes`], [`Buffer::ClassOffsets`],
        /// [`Buffer::KeyBytes`], [`Buffer::Points`] or [`Buffer::Entries`] (and
        /// [`Buffer::GridSide`] from [`crate::panel::add_panel_classes`]).
        buffer: Buffer,
        /// Elements needed.
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
    /// A face's neighbourhood is not in the table (a table made for another job class).
    Missing {
        /// The face.
        face: u32,
    },
    /// A class's offsets or entries do not fit the table's parts (a table assembled
    /// from inconsistent parts with [`StencilClasses::from_parts`]).
    Corrupt {
        /// The class.
        class: u32,
    },
}

impl From<EvalError> for ClassError {
    fn from(e: EvalError) -> Self {
        ClassError::Eval(e)
    }
}

impl core::fmt::Display for ClassError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            ClassError::Eval(e) => write!(f, "{e}"),
            ClassError::Capacity {
                buffer,
                needed,
                provided,
            } => write!(
                f,
                "capacity exceeded: the class table's {buffer} buffer holds {provided} elements, {needed} are needed"
            ),
            ClassError::Missing { face } => write!(
                f,
                "face {face}: its neighbourhood has no stencil class in the table (made for another job class)"
            ),
            ClassError::Corrupt { class } => write!(
                f,
                "class {class}: its offsets or entries do not fit the class table's parts"
            ),
        }
    }
}

/// Sends the key of `region` (the face's whole description as its stencils see it) to
/// `sink`, one byte at a time: beta, grading, vertex and face counts; per face its three
/// local vertices and crease bits, and per corner its gamma (one byte `0` for the regular
/// 3/8, else `1` and the gamma's `f64` bits); per vertex its tag and concave flag.
pub fn describe<T: Scalar>(region: &Region<T>, grading: u8, mut sink: impl FnMut(u8)) {
    sink(match region.beta {
        Beta::Loop => 0,
        Beta::Warren => 1,
    });
    sink(grading);
    sink(region.nv as u8);
    sink(region.nf as u8);
    sink(0xa5);
    sink(0x5a);
    let regular = T::from_f64(REGULAR_GAMMA);
    // `nf <= REGION_FACES` and `nv <= REGION_VERTICES` hold for every region (each push
    // checks them), so the `min`s change nothing but let the loops go without checks.
    let nf = region.nf.min(REGION_FACES);
    let faces = region.faces[..nf].iter().zip(&region.crease[..nf]);
    for ((face, &crease), gamma) in faces.zip(&region.gamma[..nf]) {
        for &l in face {
            sink(l);
        }
        sink(crease);
        for &g in gamma {
            if g == regular {
                sink(0);
            } else {
                sink(1);
                for b in g.to_f64().to_bits().to_le_bytes() {
                    sink(b);
                }
            }
        }
    }
    let nv = region.nv.min(REGION_VERTICES);
    for (tag, &concave) in region.tag[..nv].iter().zip(&region.concave[..nv]) {
        let tag = match tag {
            VertexTag::Smooth => 0,
            VertexTag::Dart => 1,
            VertexTag::Crease => 2,
            VertexTag::Corner => 3,
        };
        sink(tag | (u8::from(concave) << 4));
    }
}

/// 64-bit FNV-1a of `region`'s key and its length.
pub fn key_hash<T: Scalar>(region: &Region<T>, grading: u8) -> (u64, usize) {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut len = 0;
    describe(region, grading, |b| {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
        len += 1;
    });
    (h, len)
}

/// A finished class table, read-only: in caller storage or `static`.
#[derive(Clone, Copy, Debug)]
pub struct StencilClasses<'a, T> {
    hashes: &'a [u64],
    key_offsets: &'a [u32],
    keys: &'a [u8],
    grading: u8,
    point_offsets: &'a [u32],
    point_weights: &'a [T],
    entry_offsets: &'a [u32],
    entry_local: &'a [u8],
    entry_weights: &'a [[T; WEIGHTS]],
}

/// One class's quadrature points: weight, and entries (region-local vertex, `w_u, w_v`).
#[derive(Clone, Copy, Debug)]
pub struct ClassPoints<'t, T> {
    class: u32,
    offsets: &'t [u32],
    weights: &'t [T],
    local: &'t [u8],
    basis: &'t [[T; WEIGHTS]],
    first: usize,
}

/// One quadrature point of a class: its weight, the region-local vertices of its
/// entries and their weights `w_u, w_v` (as many as vertices).
pub type ClassPoint<'t, T> = (T, &'t [u8], &'t [[T; WEIGHTS]]);

impl<'t, T: Copy> ClassPoints<'t, T> {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.weights.len()
    }
    /// Whether the class has no points.
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }
    /// Point `p`: its quadrature weight (summing to 1/2 over the face), the region-local
    /// vertices of its entries and their weights ([`ClassError::Corrupt`] where the
    /// table's offsets do not fit its entries; `p` below [`Self::len`]).
    pub fn point(&self, p: usize) -> Result<ClassPoint<'t, T>, ClassError> {
        let corrupt = ClassError::Corrupt { class: self.class };
        match (
            self.offsets.get(p),
            self.offsets.get(p + 1),
            self.weights.get(p),
        ) {
            (Some(&a), Some(&b), Some(&w)) => self.entries(w, a, b).ok_or(corrupt),
            _ => Err(corrupt),
        }
    }
    /// The points in order, as [`Self::point`] gives them.
    pub fn iter(&self) -> impl Iterator<Item = Result<ClassPoint<'t, T>, ClassError>> + '_ {
        let corrupt = ClassError::Corrupt { class: self.class };
        // Point `p`'s entries are `offsets[p]..offsets[p + 1]`.
        let spans = self.offsets.iter().zip(self.offsets.iter().skip(1));
        spans
            .zip(self.weights)
            .map(move |((&a, &b), &w)| self.entries(w, a, b).ok_or(corrupt))
    }
    /// The entries between table offsets `a` and `b`.
    fn entries(&self, w: T, a: u32, b: u32) -> Option<ClassPoint<'t, T>> {
        // The offsets count from the table's first entry, `local` from the class's.
        let (a, b) = (
            (a as usize).wrapping_sub(self.first),
            (b as usize).wrapping_sub(self.first),
        );
        Some((w, self.local.get(a..b)?, self.basis.get(a..b)?))
    }
}

impl<'a, T: Scalar> StencilClasses<'a, T> {
    /// A table from its parts (what [`Self::write_rust`] emits; `const`, for `static`
    /// tables). `key_offsets` and `point_offsets` hold one element more than there are
    /// classes, `entry_offsets` one more than there are points.
    #[allow(clippy::too_many_arguments)]
    pub const fn from_parts(
        hashes: &'a [u64],
        key_offsets: &'a [u32],
        keys: &'a [u8],
        grading: u8,
        point_offsets: &'a [u32],
        point_weights: &'a [T],
        entry_offsets: &'a [u32],
        entry_local: &'a [u8],
        entry_weights: &'a [[T; WEIGHTS]],
    ) -> Self {
        StencilClasses {
            hashes,
            key_offsets,
            keys,
            grading,
            point_offsets,
            point_weights,
            entry_offsets,
            entry_local,
            entry_weights,
        }
    }

    /// Number of classes.
    pub fn len(&self) -> usize {
        self.hashes.len()
    }
    /// Whether the table has no class.
    pub fn is_empty(&self) -> bool {
        self.hashes.is_empty()
    }
    /// The quadrature grading the stencils were made with.
    pub fn grading(&self) -> u8 {
        self.grading
    }
    /// Quadrature points over all classes.
    pub fn points(&self) -> usize {
        self.point_weights.len()
    }
    /// Stencil entries over all classes.
    pub fn entries(&self) -> usize {
        self.entry_local.len()
    }
    /// Bytes of the table's parts for scalar type `T` (what it takes in flash or RAM).
    pub fn bytes(&self) -> usize {
        8 * self.hashes.len()
            + 4 * (self.key_offsets.len() + self.point_offsets.len() + self.entry_offsets.len())
            + self.keys.len()
            + core::mem::size_of::<T>() * (self.point_weights.len() + WEIGHTS * self.entries())
            + self.entry_local.len()
    }

    /// The class of `region` (the neighbourhood of a face that is not one box-spline
    /// patch), compared key byte for key byte.
    pub fn find(&self, region: &Region<T>) -> Option<usize> {
        let (h, len) = key_hash(region, self.grading);
        // Class `c`'s key is `keys[key_offsets[c]..key_offsets[c + 1]]`; a table whose
        // offsets do not fit its keys has no class there (rather than a panic).
        let spans = self.key_offsets.iter().zip(self.key_offsets.iter().skip(1));
        self.hashes.iter().zip(spans).position(|(&hash, (&a, &b))| {
            let (a, b) = (a as usize, b as usize);
            hash == h && b.wrapping_sub(a) == len && {
                let Some(key) = self.keys.get(a..b) else {
                    return false;
                };
                // `key` holds exactly the `len` bytes `describe` gives.
                let mut want = key.iter();
                let mut same = true;
                describe(region, self.grading, |x| {
                    same &= want.next() == Some(&x);
                });
                same
            }
        })
    }

    /// The quadrature points of class `c` ([`ClassError::Corrupt`] where the table's
    /// offsets do not fit its parts).
    pub fn class_points(&self, c: usize) -> Result<ClassPoints<'a, T>, ClassError> {
        let corrupt = ClassError::Corrupt { class: c as u32 };
        let span = |offsets: &[u32], i: usize| match (offsets.get(i), offsets.get(i + 1)) {
            (Some(&a), Some(&b)) => Ok((a as usize, b as usize)),
            _ => Err(corrupt),
        };
        let (pa, pb) = span(self.point_offsets, c)?;
        let (ea, eb) = match (self.entry_offsets.get(pa), self.entry_offsets.get(pb)) {
            (Some(&a), Some(&b)) => (a as usize, b as usize),
            _ => return Err(corrupt),
        };
        let parts = (
            self.entry_offsets.get(pa..=pb),
            self.point_weights.get(pa..pb),
            self.entry_local.get(ea..eb),
            self.entry_weights.get(ea..eb),
        );
        let (Some(offsets), Some(weights), Some(local), Some(basis)) = parts else {
            return Err(corrupt);
        };
        Ok(ClassPoints {
            class: c as u32,
            offsets,
            weights,
            local,
            basis,
            first: ea,
        })
    }

    /// Writes the table as Rust `static` items (`{name}_HASHES` and so on, and the table
    /// itself as `pub static {name}: StencilClasses<'static, {scalar}>`), the scalars as
    /// their exact shortest decimal forms. `path` is how the generated code names this
    /// crate (`soapfilm_core`).
    pub fn write_rust(
        &self,
        out: &mut impl core::fmt::Write,
        name: &str,
        scalar: &str,
        path: &str,
    ) -> core::fmt::Result {
        let list = |out: &mut dyn core::fmt::Write,
                    item: &str,
                    ty: &dyn core::fmt::Display,
                    n: usize,
                    each: &mut dyn FnMut(&mut dyn core::fmt::Write, usize) -> core::fmt::Result|
         -> core::fmt::Result {
            write!(out, "static {name}_{item}: [{ty}; {n}] = [")?;
            for i in 0..n {
                if i % 8 == 0 {
                    write!(out, "\n   ")?;
                }
                write!(out, " ")?;
                each(out, i)?;
                write!(out, ",")?;
            }
            writeln!(out, "\n];")
        };
        let n = self.hashes.len();
        list(out, "HASHES", &"u64", n, &mut |o, i| {
            write!(o, "0x{:016x}", self.hashes[i])
        })?;
        list(out, "KEY_OFFSETS", &"u32", n + 1, &mut |o, i| {
            write!(o, "{}", self.key_offsets[i])
        })?;
        list(out, "KEYS", &"u8", self.keys.len(), &mut |o, i| {
            write!(o, "{}", self.keys[i])
        })?;
        list(out, "POINT_OFFSETS", &"u32", n + 1, &mut |o, i| {
            write!(o, "{}", self.point_offsets[i])
        })?;
        let p = self.point_weights.len();
        list(out, "POINT_WEIGHTS", &scalar, p, &mut |o, i| {
            write!(o, "{:?}", self.point_weights[i])
        })?;
        list(out, "ENTRY_OFFSETS", &"u32", p + 1, &mut |o, i| {
            write!(o, "{}", self.entry_offsets[i])
        })?;
        let e = self.entry_local.len();
        list(out, "ENTRY_LOCAL", &"u8", e, &mut |o, i| {
            write!(o, "{}", self.entry_local[i])
        })?;
        list(out, "ENTRY_WEIGHTS", &ArrayType(scalar), e, &mut |o, i| {
            write!(o, "[")?;
            for (k, w) in self.entry_weights[i].iter().enumerate() {
                if k > 0 {
                    write!(o, ", ")?;
                }
                write!(o, "{w:?}")?;
            }
            write!(o, "]")
        })?;
        writeln!(
            out,
            "/// Stencil classes generated by `StencilClasses::write_rust`.\n\
             pub static {name}: {path}::classes::StencilClasses<'static, {scalar}> =\n    \
             {path}::classes::StencilClasses::from_parts(\n        \
             &{name}_HASHES, &{name}_KEY_OFFSETS, &{name}_KEYS, {},\n        \
             &{name}_POINT_OFFSETS, &{name}_POINT_WEIGHTS, &{name}_ENTRY_OFFSETS,\n        \
             &{name}_ENTRY_LOCAL, &{name}_ENTRY_WEIGHTS,\n    );",
            self.grading
        )
    }
}

/// `[scalar; WEIGHTS]` as a type name.
struct ArrayType<'s>(&'s str);

impl core::fmt::Display for ArrayType<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "[{}; {WEIGHTS}]", self.0)
    }
}

/// Sizes of a class table: what a builder's storage must hold.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ClassCounts {
    /// Classes.
    pub classes: usize,
    /// Key bytes.
    pub key_bytes: usize,
    /// Quadrature points.
    pub points: usize,
    /// Stencil entries.
    pub entries: usize,
}

impl ClassCounts {
    /// Enough for the classes of `mesh`'s faces that are not one box-spline patch, as if
    /// none were shared (each face counted with its own key, points, and entries up to
    /// its region's size): an upper bound without computing a stencil.
    pub fn bound<T: Scalar, I: MeshIndex>(
        mesh: &ControlMesh<'_, T, I>,
        quadrature: QuadratureOptions,
    ) -> Result<Self, ClassError> {
        let mut c = ClassCounts::default();
        for f in 0..mesh.face_count() {
            if mesh.is_lattice_face(f) {
                continue;
            }
            let region = Region::from_mesh(mesh, f).map_err(EvalError::from)?;
            let (_, len) = key_hash(&region, quadrature.grading);
            let mut points = 0;
            for_each_patch_point(mesh, f, quadrature, |_, _, _| points += 1);
            c.classes += 1;
            c.key_bytes += len;
            c.points += points;
            c.entries += points * region.vertex_count();
        }
        Ok(c)
    }
}

/// The mutable buffers a [`ClassBuilder`] fills (each at least as long as a
/// [`ClassCounts`] says: `classes` hashes, `classes + 1` key and point offsets, and so on).
pub struct ClassStorage<'a, T> {
    /// A hash per class.
    pub hashes: &'a mut [u64],
    /// `classes + 1` offsets into `keys`.
    pub key_offsets: &'a mut [u32],
    /// Key bytes.
    pub keys: &'a mut [u8],
    /// `classes + 1` offsets into the points.
    pub point_offsets: &'a mut [u32],
    /// A quadrature weight per point.
    pub point_weights: &'a mut [T],
    /// `points + 1` offsets into the entries.
    pub entry_offsets: &'a mut [u32],
    /// A region-local vertex per entry.
    pub entry_local: &'a mut [u8],
    /// The weights of each entry ([`WEIGHTS`]).
    pub entry_weights: &'a mut [[T; WEIGHTS]],
}

/// Builds a class table in caller storage, one mesh at a time (a class already present
/// is not built again).
pub struct ClassBuilder<'a, T> {
    s: ClassStorage<'a, T>,
    grading: u8,
    n: ClassCounts,
}

impl<'a, T: Scalar> ClassBuilder<'a, T> {
    /// An empty table over `storage` for quadrature `quadrature`.
    pub fn new(storage: ClassStorage<'a, T>, quadrature: QuadratureOptions) -> Self {
        let s = storage;
        if let Some(x) = s.key_offsets.first_mut() {
            *x = 0;
        }
        if let Some(x) = s.point_offsets.first_mut() {
            *x = 0;
        }
        if let Some(x) = s.entry_offsets.first_mut() {
            *x = 0;
        }
        ClassBuilder {
            s,
            grading: quadrature.grading,
            n: ClassCounts::default(),
        }
    }

    /// What the table holds so far.
    pub fn counts(&self) -> ClassCounts {
        self.n
    }

    /// The table as it stands.
    pub fn table(&self) -> StencilClasses<'_, T> {
        let n = self.n;
        StencilClasses {
            hashes: &self.s.hashes[..n.classes],
            key_offsets: &self.s.key_offsets[..n.classes + 1],
            keys: &self.s.keys[..n.key_bytes],
            grading: self.grading,
            point_offsets: &self.s.point_offsets[..n.classes + 1],
            point_weights: &self.s.point_weights[..n.points],
            entry_offsets: &self.s.entry_offsets[..n.points + 1],
            entry_local: &self.s.entry_local[..n.entries],
            entry_weights: &self.s.entry_weights[..n.entries],
        }
    }

    /// The finished table, borrowing the storage for its life.
    pub fn finish(self) -> StencilClasses<'a, T> {
        let n = self.n;
        let s = self.s;
        StencilClasses {
            hashes: &s.hashes[..n.classes],
            key_offsets: &s.key_offsets[..n.classes + 1],
            keys: &s.keys[..n.key_bytes],
            grading: self.grading,
            point_offsets: &s.point_offsets[..n.classes + 1],
            point_weights: &s.point_weights[..n.points],
            entry_offsets: &s.entry_offsets[..n.points + 1],
            entry_local: &s.entry_local[..n.entries],
            entry_weights: &s.entry_weights[..n.entries],
        }
    }

    /// Adds the classes of `mesh`'s faces that are not one box-spline patch and not in
    /// the table yet (`ws`: scratch for the stencils). On a capacity error the table is
    /// left as it was before the class that did not fit.
    pub fn add_mesh<I: MeshIndex>(
        &mut self,
        mesh: &ControlMesh<'_, T, I>,
        ws: &mut StencilWorkspace<T>,
    ) -> Result<(), ClassError> {
        let quadrature = QuadratureOptions {
            grading: self.grading,
        };
        for f in 0..mesh.face_count() {
            if mesh.is_lattice_face(f) {
                continue;
            }
            let region = Region::from_mesh(mesh, f).map_err(EvalError::from)?;
            if self.table().find(&region).is_some() {
                continue;
            }
            self.add_class(mesh, f, &region, quadrature, ws)?;
        }
        Ok(())
    }

    fn add_class<I: MeshIndex>(
        &mut self,
        mesh: &ControlMesh<'_, T, I>,
        f: usize,
        region: &Region<T>,
        quadrature: QuadratureOptions,
        ws: &mut StencilWorkspace<T>,
    ) -> Result<(), ClassError> {
        let n = self.n;
        let need = |buffer: Buffer, needed: usize, provided: usize| {
            if needed > provided {
                Err(ClassError::Capacity {
                    buffer,
                    needed,
                    provided,
                })
            } else {
                Ok(())
            }
        };
        let (hash, len) = key_hash(region, self.grading);
        need(Buffer::Classes, n.classes + 1, self.s.hashes.len())?;
        need(
            Buffer::ClassOffsets,
            n.classes + 2,
            self.s.key_offsets.len(),
        )?;
        need(
            Buffer::ClassOffsets,
            n.classes + 2,
            self.s.point_offsets.len(),
        )?;
        need(Buffer::KeyBytes, n.key_bytes + len, self.s.keys.len())?;
        // Points and entries first, into the free tail; committed only when all fit.
        let mut points = n.points;
        let mut entries = n.entries;
        let mut err = None;
        let mut vs = [0u32; REGION_VERTICES];
        let mut wt = [[T::ZERO; 6]; REGION_VERTICES];
        let s = &mut self.s;
        for_each_patch_point(mesh, f, quadrature, |u, v, wq| {
            if err.is_some() {
                return;
            }
            let p = FacePoint {
                face: f as u32,
                u,
                v,
            };
            let k = match point_stencil(mesh, p, &mut vs, &mut wt, ws) {
                Ok((k, _)) => k,
                Err(e) => {
                    err = Some(ClassError::Eval(e));
                    return;
                }
            };
            if points + 1 > s.point_weights.len() || points + 2 > s.entry_offsets.len() {
                err = Some(ClassError::Capacity {
                    buffer: Buffer::Points,
                    needed: points + 2,
                    provided: s.point_weights.len().min(s.entry_offsets.len() - 1),
                });
                return;
            }
            if entries + k > s.entry_local.len() || entries + k > s.entry_weights.len() {
                err = Some(ClassError::Capacity {
                    buffer: Buffer::Entries,
                    needed: entries + k,
                    provided: s.entry_local.len().min(s.entry_weights.len()),
                });
                return;
            }
            s.point_weights[points] = wq;
            for e in 0..k {
                let local = (0..region.vertex_count()).position(|j| region.origin(j) == vs[e]);
                s.entry_local[entries + e] = local.unwrap_or(0) as u8;
                s.entry_weights[entries + e] = [wt[e][1], wt[e][2]];
            }
            entries += k;
            points += 1;
            s.entry_offsets[points] = entries as u32;
        });
        if let Some(e) = err {
            return Err(e);
        }
        let at = n.key_bytes;
        let mut i = 0;
        describe(region, self.grading, |b| {
            s.keys[at + i] = b;
            i += 1;
        });
        s.hashes[n.classes] = hash;
        s.key_offsets[n.classes + 1] = (n.key_bytes + len) as u32;
        s.point_offsets[n.classes + 1] = points as u32;
        self.n = ClassCounts {
            classes: n.classes + 1,
            key_bytes: n.key_bytes + len,
            points,
            entries,
        };
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::grid::{grid, Grid};
    use crate::mesh::{MeshLayout, TagOptions};
    use std::boxed::Box;
    use std::string::String;
    use std::vec;
    use std::vec::Vec;

    /// Owned storage for a builder.
    struct Owned {
        hashes: Vec<u64>,
        key_offsets: Vec<u32>,
        keys: Vec<u8>,
        point_offsets: Vec<u32>,
        point_weights: Vec<f64>,
        entry_offsets: Vec<u32>,
        entry_local: Vec<u8>,
        entry_weights: Vec<[f64; WEIGHTS]>,
    }

    impl Owned {
        fn new(c: ClassCounts) -> Self {
            Owned {
                hashes: vec![0; c.classes],
                key_offsets: vec![0; c.classes + 1],
                keys: vec![0; c.key_bytes],
                point_offsets: vec![0; c.classes + 1],
                point_weights: vec![0.0; c.points],
                entry_offsets: vec![0; c.points + 1],
                entry_local: vec![0; c.entries],
                entry_weights: vec![[0.0; WEIGHTS]; c.entries],
            }
        }
        fn storage(&mut self) -> ClassStorage<'_, f64> {
            ClassStorage {
                hashes: &mut self.hashes,
                key_offsets: &mut self.key_offsets,
                keys: &mut self.keys,
                point_offsets: &mut self.point_offsets,
                point_weights: &mut self.point_weights,
                entry_offsets: &mut self.entry_offsets,
                entry_local: &mut self.entry_local,
                entry_weights: &mut self.entry_weights,
            }
        }
    }

    /// A `g x g` panel with corners at `angle`, its boundary lifted.
    fn panel(g: usize, angle: f64, f: impl FnOnce(&ControlMesh<'_, f64, u16>)) {
        let grid_ = Grid::new(g, g);
        let b: Vec<[f64; 3]> = (0..grid_.boundary_points())
            .map(|k| {
                let (i, j) = grid_.boundary_coordinates(k);
                let (x, y) = (i as f64 / g as f64, j as f64 / g as f64);
                [x, y, 0.25 * (x + y - 2.0 * x * y)]
            })
            .collect();
        let mut p = vec![[0.0; 3]; grid_.vertices()];
        let mut faces = vec![[0u16; 3]; grid_.faces()];
        grid(grid_, &b, &mut p, &mut faces).unwrap();
        let l: MeshLayout = grid_.mesh_layout();
        let (mut w, mut by, mut s) = (
            vec![0u16; l.words()],
            vec![0; l.bytes()],
            vec![0.0; l.scalars()],
        );
        let corners = grid_.corners();
        let angles = corners.map(|c| (c, angle));
        let tags = TagOptions {
            corners: &corners,
            corner_angles: &angles,
            ..Default::default()
        };
        let mesh = ControlMesh::new(&mut p, &faces, &mut w, &mut by, &mut s, &tags).unwrap();
        f(&mesh);
    }

    const RIGHT: f64 = core::f64::consts::FRAC_PI_2;

    #[test]
    fn classes_reproduce_every_stencil_and_depend_on_topology_only() {
        let q = QuadratureOptions { grading: 2 };
        let mut ws = Box::new(StencilWorkspace::<f64>::new());
        // Build from grid 6; bound by it.
        let mut bound = ClassCounts::default();
        panel(6, RIGHT, |m| bound = ClassCounts::bound(m, q).unwrap());
        assert_eq!(bound.classes, 16);
        let mut owned = Owned::new(bound);
        let mut builder = ClassBuilder::new(owned.storage(), q);
        panel(6, RIGHT, |m| builder.add_mesh(m, &mut ws).unwrap());
        let counts = builder.counts();
        // The two corners of each kind differ by their faces' orientation: no sharing.
        assert_eq!(counts.classes, 16, "{counts:?}");
        let table = builder.finish();
        // Grids 4..=12 need no class beyond grid 6's, and every stencil is the class's.
        for g in [4, 5, 6, 9, 12] {
            panel(g, RIGHT, |mesh| {
                let pos = mesh.positions();
                for f in 0..mesh.face_count() {
                    if mesh.is_lattice_face(f) {
                        continue;
                    }
                    let region = Region::from_mesh(mesh, f).unwrap();
                    let c = table
                        .find(&region)
                        .unwrap_or_else(|| panic!("grid {g} face {f}"));
                    let pts = table.class_points(c).unwrap();
                    let mut k = 0;
                    let mut vs = [0u32; REGION_VERTICES];
                    let mut wt = [[0.0; 6]; REGION_VERTICES];
                    for_each_patch_point(mesh, f, q, |u, v, wq| {
                        let (w, local, basis) = pts.point(k).unwrap();
                        assert_eq!(w, wq);
                        let p = FacePoint {
                            face: f as u32,
                            u,
                            v,
                        };
                        let (n, _) = point_stencil(mesh, p, &mut vs, &mut wt, &mut ws).unwrap();
                        assert_eq!(n, local.len());
                        for e in 0..n {
                            assert_eq!(region.origin(local[e] as usize), vs[e]);
                            assert_eq!(basis[e], [wt[e][1], wt[e][2]]);
                        }
                        // And the tangents are the surface's: d/du, d/dv from the class.
                        let (mut xu, mut xv) = ([0.0; 3], [0.0; 3]);
                        for e in 0..n {
                            let x = pos[region.origin(local[e] as usize) as usize];
                            for d in 0..3 {
                                xu[d] += basis[e][0] * x[d];
                                xv[d] += basis[e][1] * x[d];
                            }
                        }
                        let lp = crate::eval::evaluate_refined(mesh, f, u, v).unwrap();
                        for d in 0..3 {
                            assert!((xu[d] - lp.du[d]).abs() < 1e-12);
                            assert!((xv[d] - lp.dv[d]).abs() < 1e-12);
                        }
                        k += 1;
                    });
                    assert_eq!(k, pts.len());
                }
            });
        }
        // Another corner angle is another neighbourhood: not in the table.
        panel(6, 1.4, |mesh| {
            let f = (0..mesh.face_count())
                .find(|&f| !mesh.is_lattice_face(f))
                .unwrap();
            assert!(table.find(&Region::from_mesh(mesh, f).unwrap()).is_none());
        });
        // The Rust source names every part and the table.
        let mut src = String::new();
        table
            .write_rust(&mut src, "PANEL", "f64", "soapfilm_core")
            .unwrap();
        for part in [
            "PANEL_HASHES",
            "PANEL_KEYS",
            "PANEL_ENTRY_WEIGHTS: [[f64; 2]; ",
        ] {
            assert!(src.contains(part), "{part}");
        }
        assert!(
            src.contains("pub static PANEL: soapfilm_core::classes::StencilClasses<'static, f64>")
        );
    }

    #[test]
    fn a_full_builder_reports_capacity_and_keeps_its_table() {
        let q = QuadratureOptions { grading: 2 };
        let mut ws = Box::new(StencilWorkspace::<f64>::new());
        let mut bound = ClassCounts::default();
        panel(6, RIGHT, |m| bound = ClassCounts::bound(m, q).unwrap());
        let mut owned = Owned::new(ClassCounts {
            entries: 100,
            ..bound
        });
        let mut builder = ClassBuilder::new(owned.storage(), q);
        let mut err = None;
        panel(6, RIGHT, |m| err = builder.add_mesh(m, &mut ws).err());
        assert!(
            matches!(
                err,
                Some(ClassError::Capacity {
                    buffer: Buffer::Entries,
                    ..
                })
            ),
            "{err:?}"
        );
        let counts = builder.counts();
        assert!(counts.entries <= 100 && counts.classes < 16, "{counts:?}");
    }
}
