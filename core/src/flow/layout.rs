//! [`FlowLayout`]: the sizes of a flow's two arenas and the counts behind them, and
//! [`Flow::new`], which carves the arenas into the parts' tables and fills them.

use super::measures::boundary_size;
use super::pattern::{row_columns, Pattern, ROW_CAPACITY};
use super::sharing::{face_signature, find_class, Classes, Regular};
use super::solve::Normals;
use super::{Flow, FlowOptions};
use crate::buffer::Buffer;
use crate::eval::{vertex_limit_stencil, EvalError};
use crate::mesh::{ControlMesh, NONE};
use crate::region::REGION_VERTICES;
use crate::scalar::Scalar;
use crate::tables::{StencilWorkspace, STENCIL_CLASSES};

/// Why a flow could not be laid out or built ([`FlowLayout::new`], [`Flow::new`]): the
/// mesh has nothing to solve, a stencil or row is beyond the fixed capacities, or an
/// arena is too small.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LayoutError {
    /// No vertex is fixed: a closed mesh has no boundary to span.
    NoBoundary,
    /// No vertex is free: nothing to solve for.
    NoInterior,
    /// A caller arena is too small.
    Capacity {
        /// Which arena: [`Buffer::Words`] or [`Buffer::Scalars`].
        buffer: Buffer,
        /// Elements needed.
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
    /// A matrix row would exceed [`ROW_CAPACITY`] columns.
    RowTooLong {
        /// The control vertex of the row.
        vertex: u32,
    },
    /// A stencil could not be built.
    Eval(EvalError),
    /// Two different stencil classes have the same 64-bit hash (never seen; the flow
    /// reports it rather than share a wrong table).
    ClassCollision {
        /// The face whose stencils differ from its class's.
        face: u32,
    },
    /// The layout given to [`Flow::new`] is not the one [`FlowLayout::new`] computes for
    /// this mesh and these options (another mesh's, other quadrature or time-step
    /// options, or counts changed by hand).
    Mismatch,
}

impl From<EvalError> for LayoutError {
    fn from(e: EvalError) -> Self {
        LayoutError::Eval(e)
    }
}

impl core::fmt::Display for LayoutError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            LayoutError::NoBoundary => write!(f, "the mesh has no boundary (no fixed vertex): nothing to span"),
            LayoutError::NoInterior => write!(f, "the mesh has no interior vertex: nothing to solve for"),
            LayoutError::Capacity { buffer, needed, provided } => write!(
                f,
                "capacity exceeded: the {buffer} arena holds {provided} elements, {needed} are needed"
            ),
            LayoutError::RowTooLong { vertex } => write!(
                f,
                "vertex {vertex}: more than {ROW_CAPACITY} control points overlap its basis function"
            ),
            LayoutError::Eval(e) => write!(f, "{e}"),
            LayoutError::ClassCollision { face } => write!(
                f,
                "face {face}: its stencils differ from a class with the same hash"
            ),
            LayoutError::Mismatch => write!(
                f,
                "the flow layout is not this mesh's for these options (compute it with FlowLayout::new)"
            ),
        }
    }
}

/// Sizes of the two arenas a flow needs, and the counts behind them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct FlowLayout {
    /// Control vertices.
    pub vertices: usize,
    /// Free (interior) control vertices: the unknowns.
    pub unknowns: usize,
    /// Faces that are one regular patch.
    pub regular_faces: usize,
    /// Faces that are not one regular patch.
    pub irregular_faces: usize,
    /// Quadrature points on those faces (before sharing).
    pub irregular_points: usize,
    /// Stencil entries of those points (before sharing).
    pub irregular_entries: usize,
    /// Distinct stencil classes of those faces (stored once each).
    pub classes: usize,
    /// Quadrature points of the classes.
    pub class_points: usize,
    /// Stencil entries of the classes.
    pub class_entries: usize,
    /// Entries of the faces' maps from class-local to mesh vertices.
    pub map_entries: usize,
    /// Non-zeros of the matrix rows (unknown rows, all columns).
    pub nonzeros: usize,
    /// Entries of the limit-normal stencils of the unknowns.
    pub normal_entries: usize,
    /// `u32` words needed.
    pub words: usize,
    /// Scalars needed.
    pub scalars: usize,
}

impl FlowLayout {
    /// Counts everything for `mesh` (builds the stencils once to count their entries).
    pub fn new<T: Scalar>(
        mesh: &ControlMesh<'_, T>,
        opts: &FlowOptions,
        ws: &mut StencilWorkspace<T>,
    ) -> Result<Self, LayoutError> {
        let nv = mesh.vertex_count();
        let unknowns = (0..nv as u32).filter(|&v| is_free(mesh, v)).count();
        if unknowns == 0 {
            return Err(LayoutError::NoInterior);
        }
        if unknowns == nv {
            return Err(LayoutError::NoBoundary);
        }
        let mut l = FlowLayout {
            vertices: nv,
            unknowns,
            ..Default::default()
        };
        l.regular_faces = (0..mesh.face_count())
            .filter(|&f| mesh.is_regular_face(f))
            .count();
        let mut map = [0u32; REGION_VERTICES];
        let mut shared = 0usize;
        for f in 0..mesh.face_count() {
            if mesh.is_regular_face(f) {
                continue;
            }
            let sig = face_signature(mesh, f, opts, ws, &mut map)?;
            l.irregular_faces += 1;
            l.irregular_points += sig.points;
            l.irregular_entries += sig.entries;
            l.map_entries += sig.map_len;
            // Counting trusts the hash; `Flow::new` checks the stencils themselves.
            if find_class(ws, shared, sig.hash).is_none() {
                if shared < STENCIL_CLASSES {
                    ws.class_hashes[shared] = sig.hash;
                    shared += 1;
                }
                l.classes += 1;
                l.class_points += sig.points;
                l.class_entries += sig.entries;
            }
        }
        let mut cols = [0u32; ROW_CAPACITY];
        let mut nvs = [0u32; REGION_VERTICES];
        let mut nws = [[T::ZERO; 3]; REGION_VERTICES];
        for v in 0..nv as u32 {
            if is_free(mesh, v) {
                l.nonzeros += row_columns(mesh, v, &mut cols)?;
                l.normal_entries += vertex_limit_stencil(mesh, v, &mut nvs, &mut nws)?;
            }
        }
        // Real counts are bounded by the mesh's storage: their sizes fit.
        (l.words, l.scalars) = l.arena_sizes(opts).unwrap_or((usize::MAX, usize::MAX));
        Ok(l)
    }

    /// `(words, scalars)` for these counts and `opts`, or `None` if they do not fit a
    /// `usize` (counts no mesh has; summed in `u128`, which cannot overflow).
    fn arena_sizes(&self, opts: &FlowOptions) -> Option<(usize, usize)> {
        let [nv, n, reg, irr, map, classes, cp, ce, nz, ne] = [
            self.vertices,
            self.unknowns,
            self.regular_faces,
            self.irregular_faces,
            self.map_entries,
            self.classes,
            self.class_points,
            self.class_entries,
            self.nonzeros,
            self.normal_entries,
        ]
        .map(|x| x as u128);
        let m = u128::from(opts.anderson);
        let words = nv // unknown index per vertex
            + 12 * reg + reg // stencils and face numbers
            + 2 * irr + irr + 1 + map // faces, classes, maps
            + classes + 1 + cp + 1 + ce // class CSR
            + n + 1 + nz // matrix pattern
            + n + 1 + ne; // limit-normal stencils
        let scalars = 7 * 12 * 6 + 7 // shared regular block and weights
            + cp + 3 * ce
            + nz // L
            + if opts.tau.is_some() { nz } else { 0 } // M (time steps only)
            + 3 * nv // previous positions
            + 3 * n // right-hand sides
            + 2 * ne // tangent-mask weights
            + 5 * n // CG vectors and diagonal
            + (2 * m + 2) * 3 * n // Anderson history
            + 4 * m * m; // its small system
        Some((usize::try_from(words).ok()?, usize::try_from(scalars).ok()?))
    }

    /// Whether this layout can be the one [`FlowLayout::new`] computes for `mesh` and
    /// `opts`: its sizes follow from its counts, and the counts that need no stencils
    /// (vertices, unknowns, regular and other faces) are `mesh`'s. The rest
    /// [`Flow::new`] checks as it fills the arenas.
    fn fits<T: Scalar>(&self, mesh: &ControlMesh<'_, T>, opts: &FlowOptions) -> bool {
        let nv = mesh.vertex_count();
        let regular = (0..mesh.face_count())
            .filter(|&f| mesh.is_regular_face(f))
            .count();
        self.arena_sizes(opts) == Some((self.words, self.scalars))
            && self.vertices == nv
            && self.unknowns == (0..nv as u32).filter(|&v| is_free(mesh, v)).count()
            && self.regular_faces == regular
            && self.irregular_faces == mesh.face_count() - regular
    }

    /// Bytes of both arenas for scalar type `T`.
    pub const fn bytes<T>(&self) -> usize {
        4 * self.words + core::mem::size_of::<T>() * self.scalars
    }
}

/// Whether control vertex `v` is an unknown of the flow (untagged).
pub fn is_free<T: Scalar>(mesh: &ControlMesh<'_, T>, v: u32) -> bool {
    !mesh.tag(v).is_tagged() && !mesh.is_boundary_vertex(v)
}

fn take<'b, X>(buf: &mut &'b mut [X], n: usize) -> &'b mut [X] {
    let b = core::mem::take(buf);
    let (head, tail) = b.split_at_mut(n);
    *buf = tail;
    head
}

impl<'m, 'a, 'b, T: Scalar> Flow<'m, 'a, 'b, T> {
    /// Builds the quadrature tables and the matrix pattern in the caller's arenas, laid
    /// out as `layout` says: the layout [`FlowLayout::new`] computed for `mesh` and
    /// `opts`, which sized `words` and `scalars`.
    ///
    /// The stencils are built once, here; a layout that does not match what they need
    /// is [`LayoutError::Mismatch`], never a panic.
    pub fn new(
        mesh: &'m mut ControlMesh<'a, T>,
        layout: FlowLayout,
        opts: FlowOptions,
        words: &'b mut [u32],
        scalars: &'b mut [T],
        ws: &mut StencilWorkspace<T>,
    ) -> Result<Self, LayoutError> {
        if !layout.fits(mesh, &opts) {
            return Err(LayoutError::Mismatch);
        }
        if layout.unknowns == 0 {
            return Err(LayoutError::NoInterior);
        }
        if layout.unknowns == layout.vertices {
            return Err(LayoutError::NoBoundary);
        }
        if words.len() < layout.words {
            return Err(LayoutError::Capacity {
                buffer: Buffer::Words,
                needed: layout.words,
                provided: words.len(),
            });
        }
        if scalars.len() < layout.scalars {
            return Err(LayoutError::Capacity {
                buffer: Buffer::Scalars,
                needed: layout.scalars,
                provided: scalars.len(),
            });
        }
        let l = layout;
        let n = l.unknowns;
        let mut w: &mut [u32] = words;
        let unknown_of = take(&mut w, l.vertices);
        let reg_stencils = take(&mut w, 12 * l.regular_faces);
        let reg_faces = take(&mut w, l.regular_faces);
        let irr_faces = take(&mut w, l.irregular_faces);
        let irr_face_class = take(&mut w, l.irregular_faces);
        let irr_map_offsets = take(&mut w, l.irregular_faces + 1);
        let irr_map = take(&mut w, l.map_entries);
        let class_points = take(&mut w, l.classes + 1);
        let point_entries = take(&mut w, l.class_points + 1);
        let entry_local = take(&mut w, l.class_entries);
        let row_offsets = take(&mut w, n + 1);
        let cols = take(&mut w, l.nonzeros);
        let nrm_offsets = take(&mut w, n + 1);
        let nrm_vertices = take(&mut w, l.normal_entries);
        let mut s: &mut [T] = scalars;
        let reg_block = take(&mut s, 7 * 12 * 6);
        let reg_weights = take(&mut s, 7);
        let point_weights = take(&mut s, l.class_points);
        // Value and first derivatives: all the assembly needs (curvature is evaluated
        // directly, once, by `measures`).
        let entry_weights = take(&mut s, 3 * l.class_entries);
        // The steady-state iteration (`tau = infinity`) never uses the mass matrix.
        let mass = take(&mut s, if opts.tau.is_some() { l.nonzeros } else { 0 });
        let stiff = take(&mut s, l.nonzeros);
        let old = take(&mut s, 3 * l.vertices);
        let rhs = take(&mut s, 3 * n);
        let cg = take(&mut s, 5 * n);
        let nrm_weights = take(&mut s, 2 * l.normal_entries);
        let anderson = take(
            &mut s,
            (2 * opts.anderson as usize + 2) * 3 * n
                + 4 * opts.anderson as usize * opts.anderson as usize,
        );
        let mut k = 0u32;
        for v in 0..l.vertices as u32 {
            unknown_of[v as usize] = if is_free(mesh, v) {
                k += 1;
                k - 1
            } else {
                NONE
            };
        }
        let mut regular = Regular {
            faces: reg_faces,
            stencils: reg_stencils,
            block: reg_block,
            weights: reg_weights,
        };
        regular.fill(mesh);
        let mut classes = Classes {
            faces: irr_faces,
            face_class: irr_face_class,
            map_offsets: irr_map_offsets,
            map: irr_map,
            class_points,
            point_entries,
            entry_local,
            point_weights,
            entry_weights,
        };
        classes.fill(mesh, &opts, &l, ws)?;
        let mut pattern = Pattern {
            offsets: row_offsets,
            cols,
        };
        pattern.fill(mesh, unknown_of)?;
        let mut normals = Normals {
            offsets: nrm_offsets,
            vertices: nrm_vertices,
            weights: nrm_weights,
        };
        normals.fill(mesh, unknown_of)?;
        let boundary_size = boundary_size(mesh, unknown_of);
        Ok(Flow {
            mesh,
            layout,
            opts,
            unknown_of,
            regular,
            classes,
            pattern,
            mass,
            stiff,
            old,
            rhs,
            cg,
            normals,
            anderson,
            anderson_count: 0,
            anderson_rejected: 0,
            last_area: None,
            rhs_scale: [T::ZERO; 3],
            boundary_size,
            steps: 0,
            settled: 0,
        })
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::super::fixtures::{Arenas, Owned};
    use super::*;
    use crate::quadrature::QuadratureOptions;
    use std::vec;

    fn options() -> [FlowOptions; 3] {
        [
            FlowOptions::default(),
            FlowOptions {
                tau: Some(0.1),
                ..Default::default()
            },
            FlowOptions {
                anderson: 3,
                ..Default::default()
            },
        ]
    }

    #[test]
    fn the_counts_are_the_mesh_s_and_the_arenas_exactly_fit() {
        for mut owned in [Owned::grid(4), Owned::fan(5)] {
            let mut mesh = owned.mesh();
            let free = (0..mesh.vertex_count() as u32)
                .filter(|&v| !mesh.tag(v).is_tagged() && !mesh.is_boundary_vertex(v))
                .count();
            for opts in options() {
                let mut a = Arenas::new(&mesh, opts);
                let l = a.layout;
                assert_eq!(l.vertices, mesh.vertex_count());
                assert_eq!(l.unknowns, free);
                assert_eq!(l.regular_faces + l.irregular_faces, mesh.face_count());
                assert!(l.classes <= l.irregular_faces);
                assert!(l.class_points <= l.irregular_points);
                assert_eq!(l.bytes::<f64>(), 4 * l.words + 8 * l.scalars);
                // One element fewer in either arena is a capacity error naming it.
                let (words, scalars) = (l.words, l.scalars);
                for (nw, ns, buffer, needed, provided) in [
                    (words - 1, scalars, Buffer::Words, words, words - 1),
                    (words, scalars - 1, Buffer::Scalars, scalars, scalars - 1),
                ] {
                    let (mut w, mut s) = (vec![0u32; nw], vec![0.0; ns]);
                    let r = Flow::new(&mut mesh, l, opts, &mut w, &mut s, &mut a.ws);
                    let want = LayoutError::Capacity {
                        buffer,
                        needed,
                        provided,
                    };
                    assert_eq!(r.err(), Some(want));
                }
                // Exactly the sizes: every part's tables are carved and filled.
                let flow = a.flow(&mut mesh);
                assert_eq!(flow.unknown_of.len(), l.vertices);
                assert_eq!(flow.classes.map.len(), l.map_entries);
                assert_eq!(flow.normals.vertices.len(), l.normal_entries);
                assert_eq!(
                    flow.anderson.len(),
                    (2 * opts.anderson as usize + 2) * 3 * l.unknowns
                        + 4 * (opts.anderson as usize).pow(2)
                );
            }
        }
    }

    #[test]
    fn a_layout_that_is_not_the_mesh_s_is_a_mismatch_not_a_panic() {
        let mut owned = Owned::grid(4);
        let mut other = Owned::fan(5);
        let mut mesh = owned.mesh();
        let opts = FlowOptions::default();
        let mut a = Arenas::new(&mesh, opts);
        let l = a.layout;
        let other_layout = Arenas::new(&other.mesh(), opts).layout;
        // Counts changed, the sizes kept consistent with them (else the sizes differ).
        let resized = |mut x: FlowLayout, o: &FlowOptions| {
            (x.words, x.scalars) = x.arena_sizes(o).unwrap();
            x
        };
        let edits: [fn(&mut FlowLayout); 8] = [
            |x| x.nonzeros += 1,
            |x| x.nonzeros -= 1,
            |x| x.map_entries -= 1,
            |x| x.class_entries += 3,
            |x| x.class_points -= 1,
            |x| x.classes -= 1,
            |x| x.normal_entries += 1,
            |x| x.irregular_points += 1,
        ];
        let mut cases = vec![
            (other_layout, opts),
            (
                l,
                FlowOptions {
                    tau: Some(0.1),
                    ..opts
                },
            ),
            (
                l,
                FlowOptions {
                    anderson: 2,
                    ..opts
                },
            ),
            (
                l,
                FlowOptions {
                    quadrature: QuadratureOptions { grading: 1 },
                    ..opts
                },
            ),
            (
                FlowLayout {
                    words: l.words + 1,
                    ..l
                },
                opts,
            ),
            (
                FlowLayout {
                    unknowns: l.unknowns + 1,
                    ..l
                },
                opts,
            ),
            (
                FlowLayout {
                    nonzeros: usize::MAX,
                    ..l
                },
                opts,
            ),
            (
                resized(
                    FlowLayout {
                        unknowns: l.vertices,
                        ..l
                    },
                    &opts,
                ),
                opts,
            ),
        ];
        for e in edits {
            let mut x = l;
            e(&mut x);
            cases.push((resized(x, &opts), opts));
        }
        let big = 2 * l.words + other_layout.words;
        let (mut w, mut s) = (
            vec![0u32; big],
            vec![0.0; 2 * l.scalars + other_layout.scalars],
        );
        for (i, (x, o)) in cases.into_iter().enumerate() {
            let r = Flow::new(&mut mesh, x, o, &mut w, &mut s, &mut a.ws);
            assert_eq!(r.err(), Some(LayoutError::Mismatch), "case {i}");
        }
        // The right layout still builds in the same arenas.
        assert!(Flow::new(&mut mesh, l, opts, &mut w, &mut s, &mut a.ws).is_ok());
    }
}
