//! The minimal-surface flow: mass and stiffness matrices on the current limit surface,
//! the semi-implicit mean-curvature step solved by conjugate gradients, surface measures.
//!
//! Unknowns are the untagged control points; crease and corner vertices (the boundary)
//! stay fixed. A step solves `(M + tau L) x_new = M x - tau L_b x_b` with `M` and `L`
//! integrated over the current limit surface (Pan & Xu 2011, eq. 3.6); `tau = infinity`
//! is the fixed-point iteration `L x_new = -L_b x_b`. Both are solved for the displacement
//! `x_new - x`, with right-hand side `-tau L x` (or `-L x`) summed over edge differences
//! `L_ij (x_j - x_i)`: the rows of `L` sum to zero, and near the steady state the
//! differences keep f32's relative precision where position-sized sums would cancel.
//!
//! Storage: all of it lives in two caller arenas (`u32` words and scalars) whose sizes
//! [`FlowLayout::new`] computes from the mesh. Regular faces share one table of basis
//! weights at the seven quadrature points (the paper's "categories": same configuration,
//! same basis values) and store only their 12 control vertices. The other faces (near
//! extraordinary vertices and the boundary) have stencils on sub-triangles graded toward
//! irregular corners; faces whose stencils are bit for bit the same up to the numbering
//! of their control vertices (the same local configuration: a straight run of boundary
//! faces, the faces around isolated extraordinary vertices of one valence) share one
//! copy, a *class*, and keep only the map from the class's local vertices to theirs.

use crate::boxspline;
use crate::eval::{evaluate, vertex_limit_stencil, EvalError};
use crate::mesh::{prev, ControlMesh, NONE};
use crate::quadrature::{for_each_point, QuadratureOptions, RULE7};
use crate::region::{Region, REGION_VERTICES};
use crate::scalar::{add, cross, dot, norm, scale, sub, Scalar, Vec3};
use crate::tables::{point_stencil, FacePoint, StencilWorkspace, STENCIL_CLASSES};

/// How far from the fixed control points (relative to the boundary's size) a quadrature
/// point must be to count for [`Measures::max_abs_h_interior`].
pub const INTERIOR_DISTANCE: f64 = 0.05;

/// `|H|` times the boundary's size above which [`Flow::measures`] reports the surface as
/// pinched ([`FlowError::Pinched`]); smooth minimal surfaces, corners included, stay
/// orders of magnitude below it.
pub const PINCH_CURVATURE: f64 = 1e6;

/// `|H|` times the boundary's size, at the points that count for
/// [`Measures::max_abs_h_interior`], above which [`Flow::measures`] reports the surface as
/// pinched: a neck thinner than about 1/200 of the boundary's size. Away from the fixed
/// control points (no corners there) minimal surfaces stay near zero; the nine models
/// stay below 2 at every level, a film that breaks into two disks joined by a thread
/// reaches thousands.
pub const PINCH_CURVATURE_INTERIOR: f64 = 100.0;

/// How many times farther than the plain steady-state step an Anderson-accelerated step
/// may move a coordinate (largest over coordinates of both); beyond it the plain step is
/// taken and the history restarted.
pub const ANDERSON_STEP_LIMIT: f64 = 1000.0;

/// Most columns of one matrix row (control points whose basis overlaps one unknown's).
pub const ROW_CAPACITY: usize = 512;

/// How the flow runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlowOptions {
    /// Time step; `None` is the steady-state iteration (`tau = infinity`).
    pub tau: Option<f64>,
    /// Stop when the largest control-point change along the normals is below `tol` times
    /// the boundary's size (the diagonal of its bounding box) for `settle` steps in a row.
    pub tol: f64,
    /// Steps in a row that must meet `tol` (at least 1). With Anderson acceleration one
    /// small step proves little: the accelerated iterates can take a tiny step and then
    /// move on along the slow tangential directions, which still improve the shape
    /// (measured: catenoid level 1, distance to the exact surface 2.4e-4 after one
    /// quiet step, 1.0e-4 after two; three change nothing more).
    pub settle: u32,
    /// Give up after this many steps (reported as not converged, not as an error).
    pub max_steps: u32,
    /// Conjugate gradients stop at a residual of `cg_tol` times the step's right-hand side
    /// in positions (`M x_old - tau L_b x_b`), or of 1000 ulps times the displacement's
    /// right-hand side, whichever is larger (each step solves for the displacement).
    pub cg_tol: f64,
    /// Conjugate-gradient iterations allowed per solve.
    pub cg_max_iter: u32,
    /// Weight of the tangential regularization (0 disables it).
    pub regularize: f64,
    /// Move control points only along their normals (the limit surface's normals at the
    /// control vertices, from the limit masks, before the step): the tangential part of each update, which only reparametrizes
    /// the surface and converges slowly, is dropped.
    pub normal_only: bool,
    /// Anderson acceleration of the steady-state iteration with this many previous steps
    /// (0: off). Speeds up the slow tangential part of the full update.
    pub anderson: u8,
    /// Quadrature near irregular vertices.
    pub quadrature: QuadratureOptions,
}

impl Default for FlowOptions {
    fn default() -> Self {
        FlowOptions {
            tau: None,
            tol: 1e-7,
            settle: 2,
            max_steps: 200,
            cg_tol: 1e-12,
            cg_max_iter: 5000,
            regularize: 0.0,
            normal_only: false,
            anderson: 0,
            quadrature: QuadratureOptions::default(),
        }
    }
}

/// Why the flow stopped with an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlowError {
    /// No vertex is fixed: a closed mesh has no boundary to span.
    NoBoundary,
    /// No vertex is free: nothing to solve for.
    NoInterior,
    /// A caller arena is too small.
    Capacity {
        /// Which arena: "words" or "scalars".
        buffer: &'static str,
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
    /// A coordinate became NaN or infinite.
    NonFinite {
        /// Step number (1-based).
        step: u32,
    },
    /// The limit surface degenerated (zero or negative metric determinant).
    Collapsed {
        /// Step number (0 for the initial surface).
        step: u32,
        /// Face where it was found.
        face: u32,
    },
    /// The area grew: the flow is unstable at this time step.
    AreaGrowing {
        /// Step number.
        step: u32,
    },
    /// Two different stencil classes have the same 64-bit hash (never seen; the flow
    /// reports it rather than share a wrong table).
    ClassCollision {
        /// The face whose stencils differ from its class's.
        face: u32,
    },
    /// The surface pinched: somewhere `|H|` times the boundary's size exceeds
    /// [`PINCH_CURVATURE`], or [`PINCH_CURVATURE_INTERIOR`] away from the fixed control
    /// points. The boundary spans no minimal surface of the mesh's topology
    /// (two rings too far apart: the film breaks), or the mesh is far too coarse.
    Pinched {
        /// Face where `|H|` is largest.
        face: u32,
    },
    /// Conjugate gradients did not reach the tolerance.
    SolverFailed {
        /// Step number.
        step: u32,
        /// Relative residual reached (times 1e9, rounded).
        residual_e9: u64,
    },
}

impl From<EvalError> for FlowError {
    fn from(e: EvalError) -> Self {
        FlowError::Eval(e)
    }
}

impl core::fmt::Display for FlowError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            FlowError::NoBoundary => write!(f, "the mesh has no boundary (no fixed vertex): nothing to span"),
            FlowError::NoInterior => write!(f, "the mesh has no interior vertex: nothing to solve for"),
            FlowError::Capacity { buffer, needed, provided } => write!(
                f,
                "capacity exceeded: the {buffer} arena holds {provided} elements, {needed} are needed"
            ),
            FlowError::RowTooLong { vertex } => write!(
                f,
                "vertex {vertex}: more than {ROW_CAPACITY} control points overlap its basis function"
            ),
            FlowError::Eval(e) => write!(f, "{e}"),
            FlowError::Pinched { face } => write!(
                f,
                "the surface pinched at face {face} (|H| above {PINCH_CURVATURE:.0e} over the boundary's size, or above {PINCH_CURVATURE_INTERIOR} away from the fixed control points): the boundary spans no minimal surface of this topology, or the mesh is far too coarse"
            ),
            FlowError::ClassCollision { face } => write!(
                f,
                "face {face}: its stencils differ from a class with the same hash"
            ),
            FlowError::NonFinite { step } => write!(f, "diverged at step {step}: a coordinate is not finite"),
            FlowError::Collapsed { step, face } => write!(
                f,
                "diverged at step {step}: the limit surface collapsed on face {face}"
            ),
            FlowError::AreaGrowing { step } => write!(
                f,
                "diverged at step {step}: the area grew (choose a smaller --tau)"
            ),
            FlowError::SolverFailed { step, residual_e9 } => write!(
                f,
                "conjugate gradients did not converge at step {step} (relative residual {:.1e})",
                residual_e9 as f64 * 1e-9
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
    ) -> Result<Self, FlowError> {
        let nv = mesh.vertex_count();
        let unknowns = (0..nv as u32).filter(|&v| is_free(mesh, v)).count();
        if unknowns == 0 {
            return Err(FlowError::NoInterior);
        }
        if unknowns == nv {
            return Err(FlowError::NoBoundary);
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
        let n = unknowns;
        l.words = nv // unknown index per vertex
            + 12 * l.regular_faces + l.regular_faces // stencils and face numbers
            + 2 * l.irregular_faces + l.irregular_faces + 1 + l.map_entries // faces, classes, maps
            + l.classes + 1 + l.class_points + 1 + l.class_entries // class CSR
            + n + 1 + l.nonzeros // matrix pattern
            + n + 1 + l.normal_entries; // limit-normal stencils
        l.scalars = 7 * 12 * 6 + 7 // shared regular block and weights
            + l.class_points + 3 * l.class_entries
            + l.nonzeros // L
            + if opts.tau.is_some() { l.nonzeros } else { 0 } // M (time steps only)
            + 3 * nv // previous positions
            + 3 * n // right-hand sides
            + 2 * l.normal_entries // tangent-mask weights
            + 5 * n // CG vectors and diagonal
            + (2 * opts.anderson as usize + 2) * 3 * n // Anderson history
            + 4 * opts.anderson as usize * opts.anderson as usize; // its small system
        Ok(l)
    }

    /// Bytes of both arenas for scalar type `T`.
    pub const fn bytes<T>(&self) -> usize {
        4 * self.words + core::mem::size_of::<T>() * self.scalars
    }
}

/// Calls `visit(weight, vertices, weights)` for every quadrature point of face `f` (not
/// one regular patch), in order, with its stencil.
fn face_stencils<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    f: usize,
    opts: &FlowOptions,
    ws: &mut StencilWorkspace<T>,
    mut visit: impl FnMut(T, &[u32], &[[T; 6]]),
) -> Result<(), FlowError> {
    let mut vbuf = [0u32; REGION_VERTICES];
    let mut wbuf = [[T::ZERO; 6]; REGION_VERTICES];
    let mut err = None;
    for_each_point(mesh, f, opts.quadrature, |u, v, wq| {
        if err.is_some() {
            return;
        }
        let point = FacePoint {
            face: f as u32,
            u,
            v,
        };
        match point_stencil(mesh, point, &mut vbuf, &mut wbuf, ws) {
            Ok((n, _)) => visit(wq, &vbuf[..n], &wbuf[..n]),
            Err(e) => err = Some(e),
        }
    });
    match err {
        Some(e) => Err(e.into()),
        None => Ok(()),
    }
}

/// What identifies a face's stencil class: a hash of its points' weights and stencils in
/// face-local vertex numbers (vertices numbered in order of first use), and its sizes.
struct FaceSignature {
    hash: u64,
    points: usize,
    entries: usize,
    map_len: usize,
}

/// 64-bit FNV-1a, one `u64` at a time.
fn mix(h: u64, x: u64) -> u64 {
    let mut h = h;
    for k in 0..8 {
        h ^= (x >> (8 * k)) & 0xff;
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    h
}

/// The local number of mesh vertex `g` in `map[..*len]`, appending it if new.
fn local_of(map: &mut [u32; REGION_VERTICES], len: &mut usize, g: u32) -> Option<u32> {
    if let Some(i) = map[..*len].iter().position(|&x| x == g) {
        return Some(i as u32);
    }
    if *len == map.len() {
        return None;
    }
    map[*len] = g;
    *len += 1;
    Some(*len as u32 - 1)
}

/// The signature of non-regular face `f`; `map` receives its local-to-mesh vertex map.
fn face_signature<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    f: usize,
    opts: &FlowOptions,
    ws: &mut StencilWorkspace<T>,
    map: &mut [u32; REGION_VERTICES],
) -> Result<FaceSignature, FlowError> {
    let mut sig = FaceSignature {
        hash: 0xcbf2_9ce4_8422_2325,
        points: 0,
        entries: 0,
        map_len: 0,
    };
    let mut overflow = false;
    face_stencils(mesh, f, opts, ws, |wq, vs, wx| {
        sig.points += 1;
        sig.entries += vs.len();
        let mut h = mix(sig.hash, wq.to_f64().to_bits());
        h = mix(h, vs.len() as u64);
        for (&g, w) in vs.iter().zip(wx) {
            match local_of(map, &mut sig.map_len, g) {
                Some(i) => h = mix(h, u64::from(i)),
                None => overflow = true,
            }
            for x in &w[..3] {
                h = mix(h, x.to_f64().to_bits());
            }
        }
        sig.hash = h;
    })?;
    if overflow {
        return Err(FlowError::Eval(EvalError::RegionOverflow));
    }
    Ok(sig)
}

/// The shared class among the first `shared` with hash `h`.
fn find_class<T: Scalar>(ws: &StencilWorkspace<T>, shared: usize, h: u64) -> Option<usize> {
    ws.class_hashes[..shared].iter().position(|&x| x == h)
}

/// Whether control vertex `v` is an unknown of the flow (untagged).
pub fn is_free<T: Scalar>(mesh: &ControlMesh<'_, T>, v: u32) -> bool {
    !mesh.tag(v).is_tagged() && !mesh.is_boundary_vertex(v)
}

/// The closed one-ring of `v`.
fn closed_ring<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    v: u32,
    out: &mut [u32; 2 * crate::MAX_VALENCE + 2],
) -> usize {
    let mut n = 0;
    out[n] = v;
    n += 1;
    let mut last = NONE;
    mesh.for_each_outgoing(v, |m, h| {
        if n < out.len() {
            out[n] = m.target(h);
            n += 1;
        }
        last = h;
    });
    let p = prev(last);
    if mesh.twin(p) == NONE && n < out.len() {
        out[n] = mesh.origin(p);
        n += 1;
    }
    n
}

fn insert_unique(buf: &mut [u32], n: &mut usize, x: u32) -> bool {
    if buf[..*n].contains(&x) {
        return true;
    }
    if *n >= buf.len() {
        return false;
    }
    buf[*n] = x;
    *n += 1;
    true
}

/// The control vertices whose basis functions overlap that of `v`, sorted: the union of
/// the stencils of all faces touching `v`'s closed one-ring.
fn row_columns<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    v: u32,
    cols: &mut [u32; ROW_CAPACITY],
) -> Result<usize, FlowError> {
    let mut ring = [0u32; 2 * crate::MAX_VALENCE + 2];
    let nr = closed_ring(mesh, v, &mut ring);
    let mut faces = [0u32; ROW_CAPACITY];
    let mut nf = 0;
    for &a in &ring[..nr] {
        let mut ok = true;
        mesh.for_each_outgoing(a, |_, h| {
            ok &= insert_unique(&mut faces, &mut nf, h / 3);
        });
        if !ok {
            return Err(FlowError::RowTooLong { vertex: v });
        }
    }
    let mut nc = 0;
    for &f in &faces[..nf] {
        let f = f as usize;
        if mesh.is_regular_face(f) {
            for c in mesh.regular_stencil(f) {
                if !insert_unique(cols, &mut nc, c) {
                    return Err(FlowError::RowTooLong { vertex: v });
                }
            }
        } else {
            let r = Region::from_mesh(mesh, f)
                .map_err(|_| FlowError::Eval(EvalError::RegionOverflow))?;
            for i in 0..r.vertex_count() {
                if !insert_unique(cols, &mut nc, r.origin(i)) {
                    return Err(FlowError::RowTooLong { vertex: v });
                }
            }
        }
    }
    cols[..nc].sort_unstable();
    Ok(nc)
}

fn take<'b, X>(buf: &mut &'b mut [X], n: usize) -> &'b mut [X] {
    let b = core::mem::take(buf);
    let (head, tail) = b.split_at_mut(n);
    *buf = tail;
    head
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport<T> {
    /// Step number (1-based).
    pub step: u32,
    /// Largest control-point change.
    pub max_change: T,
    /// Largest change along the limit normal at the control vertex.
    pub max_normal_change: T,
    /// Area of the limit surface before the step.
    pub area: T,
    /// Conjugate-gradient iterations (all three coordinates).
    pub cg_iterations: u32,
}

/// Area and mean curvature of the limit surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measures<T> {
    /// Area (quadrature over the limit surface).
    pub area: T,
    /// Largest `|H|` over all quadrature points.
    pub max_abs_h: T,
    /// Largest `|H|` over the quadrature points at least [`INTERIOR_DISTANCE`] times the
    /// boundary's size away from every fixed control point.
    ///
    /// At the boundary itself the extended Loop rules make the limit's second derivative
    /// across a crease vanish (the phantom control points are a linear extrapolation), so
    /// the normal curvature across the boundary is zero there and `|H|` equals half the
    /// normal curvature of the boundary curve, whatever the level. `max_abs_h` includes
    /// that boundary layer; this measure does not, and it falls with the level.
    pub max_abs_h_interior: T,
}

/// The flow over a mesh and two caller arenas.
pub struct Flow<'m, 'a, 'b, T: Scalar> {
    mesh: &'m mut ControlMesh<'a, T>,
    layout: FlowLayout,
    opts: FlowOptions,
    unknown_of: &'b mut [u32],
    reg_faces: &'b mut [u32],
    reg_stencils: &'b mut [u32],
    reg_block: &'b mut [T],
    reg_weights: &'b mut [T],
    irr_faces: &'b mut [u32],
    irr_face_class: &'b mut [u32],
    irr_map_offsets: &'b mut [u32],
    irr_map: &'b mut [u32],
    class_points: &'b mut [u32],
    point_entries: &'b mut [u32],
    entry_local: &'b mut [u32],
    point_weights: &'b mut [T],
    entry_weights: &'b mut [T],
    row_offsets: &'b mut [u32],
    cols: &'b mut [u32],
    mass: &'b mut [T],
    stiff: &'b mut [T],
    old: &'b mut [T],
    rhs: &'b mut [T],
    cg: &'b mut [T],
    nrm_offsets: &'b mut [u32],
    nrm_vertices: &'b mut [u32],
    nrm_weights: &'b mut [T],
    anderson: &'b mut [T],
    anderson_count: u32,
    anderson_rejected: u32,
    last_area: Option<T>,
    /// Per coordinate, the norm of the step's right-hand side in positions
    /// (`M x_old - tau L_b x_b`, or `-L_b x_b`): the scale of the solver's absolute tolerance.
    rhs_scale: [T; 3],
    boundary_size: T,
    steps: u32,
    /// Consecutive steps whose normal change was below the tolerance.
    settled: u32,
}

impl<'m, 'a, 'b, T: Scalar> Flow<'m, 'a, 'b, T> {
    /// Builds the quadrature tables and the matrix pattern in the caller's arenas.
    pub fn new(
        mesh: &'m mut ControlMesh<'a, T>,
        opts: FlowOptions,
        words: &'b mut [u32],
        scalars: &'b mut [T],
        ws: &mut StencilWorkspace<T>,
    ) -> Result<Self, FlowError> {
        let layout = FlowLayout::new(mesh, &opts, ws)?;
        if words.len() < layout.words {
            return Err(FlowError::Capacity {
                buffer: "words",
                needed: layout.words,
                provided: words.len(),
            });
        }
        if scalars.len() < layout.scalars {
            return Err(FlowError::Capacity {
                buffer: "scalars",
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
        // Shared regular block: basis weights at the seven points.
        for (q, (b, wq)) in RULE7.iter().enumerate() {
            let bs = boxspline::basis(T::from_f64(b[1]), T::from_f64(b[2]));
            for i in 0..12 {
                for c in 0..6 {
                    reg_block[(q * 12 + i) * 6 + c] = bs[i][c];
                }
            }
            reg_weights[q] = T::from_f64(0.5 * wq);
        }
        let mut r = 0;
        for f in 0..mesh.face_count() {
            if mesh.is_regular_face(f) {
                reg_stencils[12 * r..12 * r + 12].copy_from_slice(&mesh.regular_stencil(f));
                reg_faces[r] = f as u32;
                r += 1;
            }
        }
        // Other faces: one class per distinct stencil set, one vertex map per face. The
        // first `STENCIL_CLASSES` classes are looked up by hash, in the same order as
        // `FlowLayout::new` counted them; a face whose hash matches is checked entry by
        // entry against its class.
        let (mut r, mut map_at, mut classes, mut shared) = (0usize, 0usize, 0usize, 0usize);
        let (mut pt_at, mut e_at) = (0usize, 0usize);
        let mut map = [0u32; REGION_VERTICES];
        irr_map_offsets[0] = 0;
        class_points[0] = 0;
        point_entries[0] = 0;
        for f in 0..mesh.face_count() {
            if mesh.is_regular_face(f) {
                continue;
            }
            let sig = face_signature(mesh, f, &opts, ws, &mut map)?;
            irr_faces[r] = f as u32;
            irr_map[map_at..map_at + sig.map_len].copy_from_slice(&map[..sig.map_len]);
            map_at += sig.map_len;
            irr_map_offsets[r + 1] = map_at as u32;
            let local = |g: u32| map[..sig.map_len].iter().position(|&x| x == g);
            if let Some(c) = find_class(ws, shared, sig.hash) {
                // Same hash: the stencils must be the class's, bit for bit.
                let (pa, pb) = (class_points[c] as usize, class_points[c + 1] as usize);
                let mut p = pa;
                let mut same = pb - pa == sig.points;
                face_stencils(mesh, f, &opts, ws, |wq, vs, wx| {
                    if !same || p >= pb {
                        same = false;
                        return;
                    }
                    let (ea, eb) = (point_entries[p] as usize, point_entries[p + 1] as usize);
                    same = point_weights[p] == wq && eb - ea == vs.len();
                    for (i, (&g, w)) in vs.iter().zip(wx).enumerate() {
                        if !same {
                            break;
                        }
                        same = local(g) == Some(entry_local[ea + i] as usize)
                            && entry_weights[3 * (ea + i)..3 * (ea + i) + 3] == w[..3];
                    }
                    p += 1;
                })?;
                if !same {
                    return Err(FlowError::ClassCollision { face: f as u32 });
                }
                irr_face_class[r] = c as u32;
            } else {
                if classes >= l.classes {
                    return Err(FlowError::Capacity {
                        buffer: "stencil classes",
                        needed: classes + 1,
                        provided: l.classes,
                    });
                }
                face_stencils(mesh, f, &opts, ws, |wq, vs, wx| {
                    point_weights[pt_at] = wq;
                    for (&g, w) in vs.iter().zip(wx) {
                        entry_local[e_at] = local(g).unwrap_or(0) as u32;
                        entry_weights[3 * e_at..3 * e_at + 3].copy_from_slice(&w[..3]);
                        e_at += 1;
                    }
                    pt_at += 1;
                    point_entries[pt_at] = e_at as u32;
                })?;
                class_points[classes + 1] = pt_at as u32;
                if shared < STENCIL_CLASSES {
                    ws.class_hashes[shared] = sig.hash;
                    shared += 1;
                }
                irr_face_class[r] = classes as u32;
                classes += 1;
            }
            r += 1;
        }
        // Matrix pattern.
        let mut at = 0usize;
        row_offsets[0] = 0;
        let mut buf = [0u32; ROW_CAPACITY];
        let mut row = 0;
        for v in 0..l.vertices as u32 {
            if unknown_of[v as usize] == NONE {
                continue;
            }
            let nc = row_columns(mesh, v, &mut buf)?;
            cols[at..at + nc].copy_from_slice(&buf[..nc]);
            at += nc;
            row += 1;
            row_offsets[row] = at as u32;
        }
        // Limit-normal stencils (tangent masks) of the unknowns.
        let mut at = 0usize;
        nrm_offsets[0] = 0;
        let mut row = 0;
        let mut nvs = [0u32; REGION_VERTICES];
        let mut nws = [[T::ZERO; 3]; REGION_VERTICES];
        for v in 0..l.vertices as u32 {
            if unknown_of[v as usize] == NONE {
                continue;
            }
            let k = vertex_limit_stencil(mesh, v, &mut nvs, &mut nws)?;
            nrm_vertices[at..at + k].copy_from_slice(&nvs[..k]);
            for i in 0..k {
                nrm_weights[2 * (at + i)] = nws[i][1];
                nrm_weights[2 * (at + i) + 1] = nws[i][2];
            }
            at += k;
            row += 1;
            nrm_offsets[row] = at as u32;
        }
        // Boundary size: the diagonal of the fixed vertices' bounding box.
        let pos = mesh.positions();
        let mut lo = [T::ZERO; 3];
        let mut hi = [T::ZERO; 3];
        let mut first = true;
        for v in 0..l.vertices {
            if unknown_of[v] != NONE {
                continue;
            }
            for d in 0..3 {
                let x = pos[v][d];
                if first || x < lo[d] {
                    lo[d] = x;
                }
                if first || x > hi[d] {
                    hi[d] = x;
                }
            }
            first = false;
        }
        let boundary_size = norm(sub(hi, lo));
        Ok(Flow {
            mesh,
            layout,
            opts,
            unknown_of,
            reg_faces,
            reg_stencils,
            reg_block,
            reg_weights,
            irr_faces,
            irr_face_class,
            irr_map_offsets,
            irr_map,
            class_points,
            point_entries,
            entry_local,
            point_weights,
            entry_weights,
            row_offsets,
            cols,
            mass,
            stiff,
            old,
            rhs,
            cg,
            nrm_offsets,
            nrm_vertices,
            nrm_weights,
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

    /// The arena sizes and counts.
    pub fn layout(&self) -> &FlowLayout {
        &self.layout
    }
    /// The mesh (positions move with the flow).
    pub fn mesh(&self) -> &ControlMesh<'a, T> {
        self.mesh
    }
    /// The diagonal of the fixed vertices' bounding box.
    pub fn boundary_size(&self) -> T {
        self.boundary_size
    }
    /// Steps taken.
    pub fn steps(&self) -> u32 {
        self.steps
    }
    /// Anderson-accelerated steps replaced by the plain step so far (see
    /// [`ANDERSON_STEP_LIMIT`]).
    pub fn anderson_rejected(&self) -> u32 {
        self.anderson_rejected
    }

    /// Switches normal-only updates on or off for the following steps (for example to
    /// finish a run whose tangential part keeps sliding).
    pub fn set_normal_only(&mut self, on: bool) {
        self.opts.normal_only = on;
    }

    /// Area and `max |H|` of the current limit surface, by direct evaluation at every
    /// quadrature point (the tables hold no second derivatives).
    pub fn measures(&self) -> Result<Measures<T>, FlowError> {
        let pos = self.mesh.positions();
        let mut area = T::ZERO;
        let mut hmax = T::ZERO;
        let mut hmax_in = T::ZERO;
        let mut bad = None;
        let unknown_of = &*self.unknown_of;
        let min_d = T::from_f64(INTERIOR_DISTANCE) * self.boundary_size;
        let min_d2 = min_d * min_d;
        let mut eval_err = None;
        let mut hmax_face = 0u32;
        let mut hmax_in_face = 0u32;
        for face in 0..self.mesh.face_count() {
            for_each_point(self.mesh, face, self.opts.quadrature, |u, v, wq| {
                if bad.is_some() || eval_err.is_some() {
                    return;
                }
                let lp = match evaluate(self.mesh, face, u, v) {
                    Ok(lp) => lp,
                    Err(e) => {
                        eval_err = Some(e);
                        return;
                    }
                };
                let face = face as u32;
                let d = [lp.position, lp.du, lp.dv, lp.duu, lp.duv, lp.dvv];
                let (g11, g12, g22) = (dot(d[1], d[1]), dot(d[1], d[2]), dot(d[2], d[2]));
                let det = g11 * g22 - g12 * g12;
                if det.partial_cmp(&T::ZERO) != Some(core::cmp::Ordering::Greater) {
                    bad = Some(face);
                    return;
                }
                let sq = det.sqrt();
                area += wq * sq;
                let n = scale(T::ONE / sq, cross(d[1], d[2]));
                let (b11, b12, b22) = (dot(d[3], n), dot(d[4], n), dot(d[5], n));
                let h = (b11 * g22 - T::from_f64(2.0) * b12 * g12 + b22 * g11)
                    / (T::from_f64(2.0) * det);
                if h.abs() > hmax {
                    hmax = h.abs();
                    hmax_face = face;
                }
                if h.abs() > hmax_in {
                    let far = (0..pos.len()).all(|v| {
                        unknown_of[v] != NONE || {
                            let e = sub(pos[v], d[0]);
                            dot(e, e) >= min_d2
                        }
                    });
                    if far {
                        hmax_in = h.abs();
                        hmax_in_face = face;
                    }
                }
            });
        }
        if let Some(e) = eval_err {
            return Err(e.into());
        }
        if let Some(f) = bad {
            return Err(FlowError::Collapsed {
                step: self.steps,
                face: f,
            });
        }
        // NaN counts as pinched.
        let bound = T::from_f64(PINCH_CURVATURE);
        if (hmax * self.boundary_size).partial_cmp(&bound) != Some(core::cmp::Ordering::Less) {
            return Err(FlowError::Pinched { face: hmax_face });
        }
        if hmax_in * self.boundary_size >= T::from_f64(PINCH_CURVATURE_INTERIOR) {
            return Err(FlowError::Pinched { face: hmax_in_face });
        }
        Ok(Measures {
            area,
            max_abs_h: hmax,
            max_abs_h_interior: hmax_in,
        })
    }

    /// Assembles `M` and `L` on the current surface; returns its area.
    ///
    /// Each face's points are accumulated into small dense element matrices over the
    /// face's control vertices, which are then added into the sparse rows once per face.
    fn assemble(&mut self) -> Result<T, FlowError> {
        for x in self.mass.iter_mut() {
            *x = T::ZERO;
        }
        for x in self.stiff.iter_mut() {
            *x = T::ZERO;
        }
        let mut area = T::ZERO;
        let mut el = Element::<T>::new();
        // Regular faces: 12 vertices, 7 points from the shared block.
        for r in 0..self.reg_faces.len() {
            el.clear();
            let st = &self.reg_stencils[12 * r..12 * r + 12];
            for &v in st {
                el.local(v);
            }
            for q in 0..7 {
                let block = &self.reg_block[q * 72..q * 72 + 72];
                let mut idx = [0u8; 12];
                let mut w = [[T::ZERO; 3]; 12];
                for i in 0..12 {
                    idx[i] = i as u8;
                    w[i] = [block[6 * i], block[6 * i + 1], block[6 * i + 2]];
                }
                let pos = self.mesh.positions();
                match el.add_point(pos, st, &idx, &w, self.reg_weights[q]) {
                    Some(a) => area += a,
                    None => {
                        return Err(FlowError::Collapsed {
                            step: self.steps,
                            face: self.reg_faces[r],
                        })
                    }
                }
            }
            self.scatter(&el);
        }
        // Other faces: their class's points, through their vertex maps.
        for r in 0..self.irr_faces.len() {
            el.clear();
            let face = self.irr_faces[r];
            let c = self.irr_face_class[r] as usize;
            let (ma, mb) = (
                self.irr_map_offsets[r] as usize,
                self.irr_map_offsets[r + 1] as usize,
            );
            for pt in self.class_points[c] as usize..self.class_points[c + 1] as usize {
                let (a, b) = (
                    self.point_entries[pt] as usize,
                    self.point_entries[pt + 1] as usize,
                );
                let n = (b - a).min(REGION_VERTICES);
                let mut idx = [0u8; REGION_VERTICES];
                let mut w = [[T::ZERO; 3]; REGION_VERTICES];
                for i in 0..n {
                    idx[i] = el.local(self.irr_map[ma..mb][self.entry_local[a + i] as usize]);
                    let e = &self.entry_weights[3 * (a + i)..3 * (a + i) + 3];
                    w[i] = [e[0], e[1], e[2]];
                }
                let pos = self.mesh.positions();
                match el.add_point(
                    pos,
                    &el.verts_copy(),
                    &idx[..n],
                    &w[..n],
                    self.point_weights[pt],
                ) {
                    Some(x) => area += x,
                    None => {
                        return Err(FlowError::Collapsed {
                            step: self.steps,
                            face,
                        })
                    }
                }
            }
            self.scatter(&el);
        }
        Ok(area)
    }

    /// Adds an element's matrices into the sparse rows of its free vertices.
    fn scatter(&mut self, el: &Element<T>) {
        for i in 0..el.n {
            let row = self.unknown_of[el.verts[i] as usize];
            if row == NONE {
                continue;
            }
            let row = row as usize;
            let (a, b) = (
                self.row_offsets[row] as usize,
                self.row_offsets[row + 1] as usize,
            );
            let cols = &self.cols[a..b];
            for j in 0..el.n {
                if let Ok(k) = cols.binary_search(&el.verts[j]) {
                    if let Some(m) = self.mass.get_mut(a + k) {
                        *m += el.m[i][j];
                    }
                    self.stiff[a + k] += el.l[i][j];
                }
            }
        }
    }

    /// One step of the flow.
    pub fn step(&mut self) -> Result<StepReport<T>, FlowError> {
        let area = self.assemble()?;
        self.steps += 1;
        let step = self.steps;
        // Plain time steps of the flow never increase the area; growth beyond rounding
        // means the step is unstable (steady-state and accelerated iterations are judged
        // by their convergence instead).
        if self.opts.tau.is_some() && self.opts.anderson == 0 && !self.opts.normal_only {
            if let Some(prev) = self.last_area {
                let slack = T::ONE + T::from_f64(100.0) * T::EPSILON.sqrt();
                if area > prev * slack {
                    return Err(FlowError::AreaGrowing { step });
                }
            }
        }
        self.last_area = Some(area);
        let nv = self.layout.vertices;
        {
            let pos = self.mesh.positions();
            for v in 0..nv {
                self.old[3 * v..3 * v + 3].copy_from_slice(&pos[v]);
            }
        }
        let tau = self.opts.tau.map(T::from_f64);
        // The step solves for the displacement `delta = x_new - x_old` of the unknowns:
        // `(M + tau L) delta = -tau (L x_old)`, or `L delta = -(L x_old)` at steady state,
        // with `(L x)_i` over all columns, fixed ones included. The rows of `L` sum to zero
        // (constants have no gradient), so `(L x)_i = sum_j L_ij (x_j - x_i)`: a sum of
        // edge-sized differences, not the difference of two position-sized sums. Near the
        // steady state it keeps f32's relative precision, where solving for positions
        // stops at about f32's epsilon times the positions times the matrix's condition.
        let mut scale_sq = [T::ZERO; 3];
        let mut row = 0;
        for v in 0..nv {
            if self.unknown_of[v] == NONE {
                continue;
            }
            let (a, b) = (
                self.row_offsets[row] as usize,
                self.row_offsets[row + 1] as usize,
            );
            for d in 0..3 {
                let xv = self.old[3 * v + d];
                let (mut lx, mut pos_rhs) = (T::ZERO, T::ZERO);
                for s in a..b {
                    let c = self.cols[s] as usize;
                    let x = self.old[3 * c + d];
                    if c != v {
                        lx += self.stiff[s] * (x - xv);
                    }
                    let fixed = self.unknown_of[c] == NONE;
                    pos_rhs += match (tau, fixed) {
                        (Some(t), true) => -(t * self.stiff[s] * x),
                        (Some(_), false) => self.mass[s] * x,
                        (None, true) => -(self.stiff[s] * x),
                        (None, false) => T::ZERO,
                    };
                }
                self.rhs[3 * row + d] = match tau {
                    Some(t) => -(t * lx),
                    None => -lx,
                };
                scale_sq[d] += pos_rhs * pos_rhs;
            }
            row += 1;
        }
        self.rhs_scale = scale_sq.map(|x| x.sqrt());
        // Solve per coordinate from zero displacement; then `rhs` holds `x_old + delta`.
        let mut iterations = 0;
        for d in 0..3 {
            let it = self.solve(d, tau, step)?;
            iterations += it;
        }
        let mut row = 0;
        for v in 0..nv {
            if self.unknown_of[v] == NONE {
                continue;
            }
            for d in 0..3 {
                self.rhs[3 * row + d] += self.old[3 * v + d];
            }
            row += 1;
        }
        if self.opts.anderson > 0 && !self.opts.normal_only {
            self.accelerate();
        }
        // New positions, changes, regularization.
        let mut max_change = T::ZERO;
        let mut max_normal = T::ZERO;
        let reg = T::from_f64(self.opts.regularize);
        let mut row = 0;
        for v in 0..nv {
            if self.unknown_of[v] == NONE {
                continue;
            }
            let p_new = [
                self.rhs[3 * row],
                self.rhs[3 * row + 1],
                self.rhs[3 * row + 2],
            ];
            row += 1;
            for c in p_new {
                if !c.is_finite() {
                    return Err(FlowError::NonFinite { step });
                }
            }
            let p_new = if self.opts.normal_only {
                let x = [self.old[3 * v], self.old[3 * v + 1], self.old[3 * v + 2]];
                let n = self.limit_normal(row - 1);
                add(x, scale(dot(sub(p_new, x), n), n))
            } else {
                p_new
            };
            self.mesh.positions_mut()[v] = p_new;
        }
        // Tangential regularization: move toward the one-ring mean within the tangent plane.
        if reg > T::ZERO {
            for v in 0..nv as u32 {
                if self.unknown_of[v as usize] == NONE {
                    continue;
                }
                let (mean, normal) = ring_mean_and_normal(self.mesh, v);
                let x = self.mesh.positions()[v as usize];
                let u0 = sub(mean, x);
                let t = sub(u0, scale(dot(u0, normal), normal));
                self.mesh.positions_mut()[v as usize] = add(x, scale(reg, t));
            }
        }
        for v in 0..nv as u32 {
            if self.unknown_of[v as usize] == NONE {
                continue;
            }
            let old = [
                self.old[3 * v as usize],
                self.old[3 * v as usize + 1],
                self.old[3 * v as usize + 2],
            ];
            let dx = sub(self.mesh.positions()[v as usize], old);
            let ch = norm(dx);
            if ch > max_change {
                max_change = ch;
            }
            let normal = self.limit_normal(self.unknown_of[v as usize] as usize);
            let nc = dot(dx, normal).abs();
            if nc > max_normal {
                max_normal = nc;
            }
        }
        if max_normal <= T::from_f64(self.opts.tol) * self.boundary_size {
            self.settled += 1;
        } else {
            self.settled = 0;
        }
        Ok(StepReport {
            step,
            max_change,
            max_normal_change: max_normal,
            area,
            cg_iterations: iterations,
        })
    }

    /// The limit normal of unknown `row` on the surface before the step (`old`).
    fn limit_normal(&self, row: usize) -> Vec3<T> {
        let (a, b) = (
            self.nrm_offsets[row] as usize,
            self.nrm_offsets[row + 1] as usize,
        );
        let mut ta = [T::ZERO; 3];
        let mut tb = [T::ZERO; 3];
        for e in a..b {
            let v = self.nrm_vertices[e] as usize;
            let x = [self.old[3 * v], self.old[3 * v + 1], self.old[3 * v + 2]];
            ta = add(ta, scale(self.nrm_weights[2 * e], x));
            tb = add(tb, scale(self.nrm_weights[2 * e + 1], x));
        }
        let n = cross(ta, tb);
        let len = norm(n);
        if len > T::ZERO {
            scale(T::ONE / len, n)
        } else {
            n
        }
    }

    /// Anderson mixing: replaces `G(x)` (in `rhs`) by the combination of the last steps
    /// that minimizes the residual `G(x) - x` in the least-squares sense.
    fn accelerate(&mut self) {
        let m = self.opts.anderson as usize;
        let n3 = 3 * self.layout.unknowns;
        let (hist, rest) = self.anderson.split_at_mut(2 * m * n3);
        let (dx, df) = hist.split_at_mut(m * n3);
        let (prev, small) = rest.split_at_mut(2 * n3);
        let (px, pf) = prev.split_at_mut(n3);
        // Current x (row order) and f = G(x) - x.
        let mut xs_rows = 0;
        let k_hist = self.anderson_count as usize;
        // Fill the newest history column from (x, f) - (px, pf).
        let col = if k_hist > 0 { (k_hist - 1) % m } else { 0 };
        for v in 0..self.layout.vertices {
            if self.unknown_of[v] == NONE {
                continue;
            }
            for d in 0..3 {
                let i = 3 * xs_rows + d;
                let xv = self.old[3 * v + d];
                let fv = self.rhs[i] - xv;
                if k_hist > 0 {
                    dx[col * n3 + i] = xv - px[i];
                    df[col * n3 + i] = fv - pf[i];
                }
                px[i] = xv;
                pf[i] = fv;
            }
            xs_rows += 1;
        }
        self.anderson_count += 1;
        let mk = k_hist.min(m);
        if mk == 0 {
            return;
        }
        // Normal equations (dF^T dF + eps I) gamma = dF^T f, solved by Gaussian elimination.
        let (a, rest) = small.split_at_mut(m * m);
        let (bvec, _) = rest.split_at_mut(m);
        let mut scale_ = T::ZERO;
        for i in 0..mk {
            for j in 0..mk {
                let mut sum = T::ZERO;
                for r in 0..n3 {
                    sum += df[i * n3 + r] * df[j * n3 + r];
                }
                a[i * m + j] = sum;
            }
            if a[i * m + i] > scale_ {
                scale_ = a[i * m + i];
            }
            let mut sum = T::ZERO;
            for r in 0..n3 {
                sum += df[i * n3 + r] * pf[r];
            }
            bvec[i] = sum;
        }
        if scale_ <= T::ZERO {
            return;
        }
        for i in 0..mk {
            a[i * m + i] += T::from_f64(1e-10) * scale_;
        }
        for c in 0..mk {
            let piv = a[c * m + c];
            if piv.abs() <= T::ZERO {
                return;
            }
            for r in c + 1..mk {
                let f = a[r * m + c] / piv;
                for j in c..mk {
                    let t = a[c * m + j];
                    a[r * m + j] -= f * t;
                }
                let t = bvec[c];
                bvec[r] -= f * t;
            }
        }
        for c in (0..mk).rev() {
            let mut sum = bvec[c];
            for j in c + 1..mk {
                sum -= a[c * m + j] * bvec[j];
            }
            bvec[c] = sum / a[c * m + c];
        }
        // x_new = x + f - (dX + dF) gamma, unless it moves a coordinate much farther
        // than the plain step moves any: then the history has led the extrapolation off
        // (e.g. into a fold of a coarse mesh), and the plain step is kept and the
        // history restarted.
        let corr = |r: usize| {
            let mut c = T::ZERO;
            for i in 0..mk {
                c += (dx[i * n3 + r] + df[i * n3 + r]) * bvec[i];
            }
            c
        };
        let (mut plain, mut mixed) = (T::ZERO, T::ZERO);
        for r in 0..n3 {
            let (a, b) = (pf[r].abs(), (pf[r] - corr(r)).abs());
            if a > plain {
                plain = a;
            }
            if b > mixed {
                mixed = b;
            }
        }
        if mixed > T::from_f64(ANDERSON_STEP_LIMIT) * plain {
            self.anderson_count = 0;
            self.anderson_rejected += 1;
            return;
        }
        for r in 0..n3 {
            self.rhs[r] = px[r] + pf[r] - corr(r);
        }
    }

    /// Whether a step's change along the normals is below the tolerance (relative to the
    /// boundary's size), and so were the changes of the [`FlowOptions::settle`] steps up
    /// to the last one. Tangential motion of control points only reparametrizes the
    /// surface, so the shape is judged by the normal component; [`StepReport`] gives both.
    pub fn converged(&self, report: &StepReport<T>) -> bool {
        report.max_normal_change <= T::from_f64(self.opts.tol) * self.boundary_size
            && self.settled >= self.opts.settle.max(1)
    }

    /// `y = A x` for the system matrix (`M + tau L` or `L`) on unknown columns.
    fn apply(&self, tau: Option<T>, x: &[T], y: &mut [T]) {
        let n = self.layout.unknowns;
        for r in 0..n {
            let (a, b) = (
                self.row_offsets[r] as usize,
                self.row_offsets[r + 1] as usize,
            );
            let mut acc = T::ZERO;
            for s in a..b {
                let c = self.unknown_of[self.cols[s] as usize];
                if c == NONE {
                    continue;
                }
                let m = match tau {
                    Some(t) => self.mass[s] + t * self.stiff[s],
                    None => self.stiff[s],
                };
                acc += m * x[c as usize];
            }
            y[r] = acc;
        }
    }

    /// Jacobi-preconditioned conjugate gradients for coordinate `d`; the solution replaces
    /// the right-hand side in `rhs`. Returns the iterations used.
    fn solve(&mut self, d: usize, tau: Option<T>, step: u32) -> Result<u32, FlowError> {
        let cg = core::mem::take(&mut self.cg);
        let result = self.solve_with(cg, d, tau, step);
        let n = self.layout.unknowns;
        if result.is_ok() {
            for r in 0..n {
                self.rhs[3 * r + d] = cg[r];
            }
        }
        self.cg = cg;
        result
    }

    fn solve_with(
        &self,
        cg: &mut [T],
        d: usize,
        tau: Option<T>,
        step: u32,
    ) -> Result<u32, FlowError> {
        let n = self.layout.unknowns;
        // cg = [x | r | z | p | diag]; z also holds A p.
        let (xs, rest) = cg.split_at_mut(n);
        let (rs, rest) = rest.split_at_mut(n);
        let (zs, rest) = rest.split_at_mut(n);
        let (ps, diag) = rest.split_at_mut(n);
        // Initial guess: no displacement.
        for x in xs.iter_mut() {
            *x = T::ZERO;
        }
        for r in 0..n {
            let (a, b) = (
                self.row_offsets[r] as usize,
                self.row_offsets[r + 1] as usize,
            );
            let mut val = T::ONE;
            for s in a..b {
                if self.unknown_of[self.cols[s] as usize] == r as u32 {
                    val = match tau {
                        Some(t) => self.mass[s] + t * self.stiff[s],
                        None => self.stiff[s],
                    };
                }
            }
            diag[r] = if val > T::ZERO { T::ONE / val } else { T::ONE };
        }
        let mut bnorm = T::ZERO;
        for r in 0..n {
            let b = self.rhs[3 * r + d];
            bnorm += b * b;
            rs[r] = b;
        }
        let bnorm = bnorm.sqrt();
        // Stop at `cg_tol` times the right-hand side in positions (as when solving for
        // positions), or at 1000 ulps of the displacement's own right-hand side, whichever
        // is larger. The second only binds in f32 (1.2e-4): an inexact displacement slows
        // the outer iteration a little but does not move its fixed point, which the
        // differences above decide (1000 rather than 10 ulps: 1.5x fewer iterations, the
        // same surfaces).
        let rel = T::from_f64(self.opts.cg_tol.max(1000.0 * T::EPSILON.to_f64()));
        let (own, positions) = (
            rel * bnorm,
            T::from_f64(self.opts.cg_tol) * self.rhs_scale[d],
        );
        let tol = if own > positions { own } else { positions };
        let tol = if tol > T::ZERO { tol } else { rel };
        let mut rz = T::ZERO;
        for r in 0..n {
            zs[r] = diag[r] * rs[r];
            ps[r] = zs[r];
            rz += rs[r] * zs[r];
        }
        let mut it = 0;
        let mut rnorm = dot_n(rs, rs).sqrt();
        while rnorm > tol && it < self.opts.cg_max_iter {
            self.apply(tau, ps, zs);
            let pq = dot_n(ps, zs);
            if pq.partial_cmp(&T::ZERO) != Some(core::cmp::Ordering::Greater) {
                break;
            }
            let alpha = rz / pq;
            for r in 0..n {
                xs[r] += alpha * ps[r];
                rs[r] -= alpha * zs[r];
            }
            let mut rz_new = T::ZERO;
            for r in 0..n {
                zs[r] = diag[r] * rs[r];
                rz_new += rs[r] * zs[r];
            }
            let beta = rz_new / rz;
            rz = rz_new;
            for r in 0..n {
                ps[r] = zs[r] + beta * ps[r];
            }
            rnorm = dot_n(rs, rs).sqrt();
            it += 1;
        }
        if !rnorm.is_finite() || rnorm > tol * T::from_f64(1e3) {
            let rel = if bnorm > T::ZERO {
                (rnorm / bnorm).to_f64()
            } else {
                rnorm.to_f64()
            };
            let rel = if rel.is_finite() {
                (rel * 1e9) as u64
            } else {
                u64::MAX
            };
            return Err(FlowError::SolverFailed {
                step,
                residual_e9: rel,
            });
        }
        Ok(it)
    }
}

/// Dense element matrices over one face's control vertices.
struct Element<T: Scalar> {
    n: usize,
    verts: [u32; REGION_VERTICES],
    m: [[T; REGION_VERTICES]; REGION_VERTICES],
    l: [[T; REGION_VERTICES]; REGION_VERTICES],
}

impl<T: Scalar> Element<T> {
    fn new() -> Self {
        Element {
            n: 0,
            verts: [0; REGION_VERTICES],
            m: [[T::ZERO; REGION_VERTICES]; REGION_VERTICES],
            l: [[T::ZERO; REGION_VERTICES]; REGION_VERTICES],
        }
    }
    fn clear(&mut self) {
        for i in 0..self.n {
            for j in 0..self.n {
                self.m[i][j] = T::ZERO;
                self.l[i][j] = T::ZERO;
            }
        }
        self.n = 0;
    }
    /// The local number of control vertex `v`, added if new.
    fn local(&mut self, v: u32) -> u8 {
        if let Some(i) = self.verts[..self.n].iter().position(|&x| x == v) {
            return i as u8;
        }
        let i = self.n.min(REGION_VERTICES - 1);
        self.verts[i] = v;
        self.n = (i + 1).max(self.n);
        i as u8
    }
    fn verts_copy(&self) -> [u32; REGION_VERTICES] {
        self.verts
    }
    /// Adds one quadrature point with entries `idx` (local numbers) and weights `w`
    /// (value, d/du, d/dv); `verts` maps local numbers to control vertices. Returns the
    /// point's area weight, or `None` where the surface is degenerate.
    fn add_point(
        &mut self,
        pos: &[Vec3<T>],
        verts: &[u32],
        idx: &[u8],
        w: &[[T; 3]],
        wq: T,
    ) -> Option<T> {
        let mut xu = [T::ZERO; 3];
        let mut xv = [T::ZERO; 3];
        for (k, &i) in idx.iter().enumerate() {
            let x = pos[verts[i as usize] as usize];
            xu = add(xu, scale(w[k][1], x));
            xv = add(xv, scale(w[k][2], x));
        }
        let (g11, g12, g22) = (dot(xu, xu), dot(xu, xv), dot(xv, xv));
        let det = g11 * g22 - g12 * g12;
        if det.partial_cmp(&T::ZERO) != Some(core::cmp::Ordering::Greater) || !det.is_finite() {
            return None;
        }
        let sq = det.sqrt();
        let ws = wq * sq;
        let inv = T::ONE / det;
        for (a, &i) in idx.iter().enumerate() {
            let (pu, pv) = (w[a][1], w[a][2]);
            let ga = [(g22 * pu - g12 * pv) * inv, (g11 * pv - g12 * pu) * inv];
            let (wi, gi0, gi1) = (ws * w[a][0], ws * ga[0], ws * ga[1]);
            let i = i as usize;
            for (b, &j) in idx.iter().enumerate() {
                let j = j as usize;
                self.m[i][j] += wi * w[b][0];
                self.l[i][j] += gi0 * w[b][1] + gi1 * w[b][2];
            }
        }
        Some(ws)
    }
}

fn dot_n<T: Scalar>(a: &[T], b: &[T]) -> T {
    let mut s = T::ZERO;
    for i in 0..a.len() {
        s += a[i] * b[i];
    }
    s
}

/// The mean of `v`'s one-ring and the control mesh's area-weighted normal at `v`.
fn ring_mean_and_normal<T: Scalar>(mesh: &ControlMesh<'_, T>, v: u32) -> (Vec3<T>, Vec3<T>) {
    let pos = mesh.positions();
    let x = pos[v as usize];
    let mut sum = [T::ZERO; 3];
    let mut n = [T::ZERO; 3];
    let mut count = 0usize;
    mesh.for_each_outgoing(v, |m, h| {
        let a = pos[m.target(h) as usize];
        let b = pos[m.origin(prev(h)) as usize];
        sum = add(sum, a);
        count += 1;
        n = add(n, cross(sub(a, x), sub(b, x)));
    });
    let mean = scale(T::ONE / T::from_usize(count.max(1)), sum);
    let len = norm(n);
    let normal = if len > T::ZERO {
        scale(T::ONE / len, n)
    } else {
        n
    };
    (mean, normal)
}
