//! Minimal graphs: the area of the limit surface minimized over the heights `z` of the
//! free control points by Newton's method, `x` and `y` of every control point fixed.
//!
//! For a boundary that projects one-to-one onto the outline of a convex region of the
//! `xy` plane (a roof panel over a rectangle), the minimal surface is a graph over that
//! region (Radó), so nothing is lost by moving heights only, and the problem becomes
//! convex: a surface's area is `integral |x_u x x_v| du dv`, and with `x, y` fixed each
//! component of `x_u x x_v` is affine in the heights, so the area is a norm of an affine
//! map of them. Its gradient and Hessian over the control heights `z_i` are
//!
//! `g_i = integral grad phi_i . grad z dA` and `H_ij = integral n_z^2 grad phi_i . grad phi_j dA`
//!
//! (surface gradients `grad`, limit basis functions `phi_i`, unit normal `n`): `H` is the
//! stiffness matrix of the Laplace-Beltrami operator weighted by `n_z^2 = 1 - |grad z|^2`,
//! positive definite. Each step assembles both on the current limit surface, solves
//! `H dz = -g` by conjugate gradients and moves the heights; a step that does not lower
//! the area enough (Armijo) is halved. From the boundary's Coons patch a panel converges
//! quadratically in three or four steps. The gradient is summed from tangents of the
//! face relative to its first control point, so near the solution it keeps the relative
//! precision of the height differences (f32 reaches the f64 surface to f32 precision).
//!
//! Storage is the caller's, in three arenas sized by [`HeightLayout`]: `new` counts a
//! mesh, `of_grid` gives the same counts for a [`Grid`] panel as a `const fn`, so firmware
//! declares its buffers from the grid alone. Quadrature: the seven-point rule on every
//! box-spline face ([`ControlMesh::lattice_stencil`]), the classes of
//! [`crate::classes`] on the others (from caller storage or flash).

use crate::boxspline;
use crate::buffer::Buffer;
use crate::classes::{ClassError, StencilClasses};
use crate::eval::{evaluate, EvalError, LimitPoint};
use crate::grid::Grid;
use crate::mesh::{ControlMesh, LatticePoint, MeshIndex, NONE};
use crate::quadrature::{QuadratureOptions, RULE7};
use crate::region::{Region, REGION_VERTICES};
use crate::scalar::{bounding_diagonal, cross, dot, norm, sub, Scalar, Vec3};
use crate::sparse::{Cg, CgError, CgWork, SymmetricMatrix};
use crate::work::Budget;

/// How far from the fixed control points (relative to the boundary's size) a point must
/// be to count for [`HeightMeasures::max_abs_h_interior`] (as the flow's measure).
pub const INTERIOR_DISTANCE: f64 = crate::flow::INTERIOR_DISTANCE;

/// Most columns of one row of the Hessian (control points within three edges).
pub const ROW_CAPACITY: usize = 256;

/// Most distinct control vertices of one face's stencils assembled as a dense element;
/// a face with more (a neighbourhood of very high valences) is assembled point by point.
pub const ELEMENT_VERTICES: usize = 16;

/// Armijo's sufficient-decrease constant.
const ARMIJO: f64 = 1e-4;

/// Step halvings allowed in a row before the solve gives up.
const MAX_HALVINGS: u32 = 30;

/// How the solve runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeightOptions {
    /// Stop after a step whose largest height change is at most `tol` times the
    /// boundary's size (the diagonal of its bounding box): near the solution Newton's
    /// error after a step is about the square of that step.
    pub tol: f64,
    /// Give up after this many steps.
    pub max_steps: u32,
    /// Conjugate gradients stop at this residual relative to the gradient (an inexact
    /// Newton step: the error it leaves is `cg_tol` times the step).
    pub cg_tol: f64,
    /// Conjugate-gradient iterations allowed per step (the last iterate is used if the
    /// tolerance is not reached: it still lowers the quadratic model).
    pub cg_max_iter: u32,
    /// Quadrature on faces at irregular vertices (must match the class table's).
    pub quadrature: QuadratureOptions,
}

impl Default for HeightOptions {
    fn default() -> Self {
        HeightOptions {
            tol: 1e-5,
            max_steps: 30,
            cg_tol: 1e-4,
            cg_max_iter: 1000,
            quadrature: QuadratureOptions::default(),
        }
    }
}

/// Why a height solve failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeightError {
    /// No control vertex is fixed.
    NoBoundary,
    /// No control vertex is free.
    NoInterior,
    /// A caller arena is too small.
    Capacity {
        /// Which arena: [`Buffer::Indices`], [`Buffer::Offsets`] or [`Buffer::Scalars`].
        buffer: Buffer,
        /// Elements needed.
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
    /// A row of the Hessian would exceed [`ROW_CAPACITY`] columns.
    RowTooLong {
        /// The control vertex of the row.
        vertex: u32,
    },
    /// The class table lacks a face's neighbourhood, or a stencil failed.
    Classes(ClassError),
    /// The class table was made for another quadrature grading.
    GradingMismatch,
    /// A limit point could not be evaluated.
    Eval(EvalError),
    /// The limit surface degenerated on a face (no tangent plane).
    Collapsed {
        /// The face.
        face: u32,
    },
    /// The surface is not a graph over `xy` on a face (a vertical tangent plane):
    /// the boundary does not project one-to-one onto a convex outline.
    NotAGraph {
        /// The face.
        face: u32,
    },
    /// Conjugate gradients broke down (the Hessian lost definiteness or a value blew up).
    Solver(CgError),
    /// A height became NaN or infinite.
    NonFinite,
    /// Halving the step did not lower the area.
    NoDescent {
        /// The step.
        step: u32,
    },
    /// [`HeightSetup::finish`] before the setup was done.
    Unfinished,
    /// An index the solve made itself (an unknown's number, a row's offsets) is out of
    /// range: a bug, reported instead of a panic.
    Internal,
}

impl From<EvalError> for HeightError {
    fn from(e: EvalError) -> Self {
        HeightError::Eval(e)
    }
}

impl From<ClassError> for HeightError {
    fn from(e: ClassError) -> Self {
        HeightError::Classes(e)
    }
}

impl core::fmt::Display for HeightError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            HeightError::NoBoundary => write!(f, "the mesh has no fixed vertex: nothing to span"),
            HeightError::NoInterior => write!(f, "the mesh has no free vertex: nothing to solve for"),
            HeightError::Capacity {
                buffer,
                needed,
                provided,
            } => write!(
                f,
                "capacity exceeded: the {buffer} arena holds {provided} elements, {needed} are needed"
            ),
            HeightError::RowTooLong { vertex } => write!(
                f,
                "vertex {vertex}: more than {ROW_CAPACITY} control points overlap its basis function"
            ),
            HeightError::Classes(e) => write!(f, "{e}"),
            HeightError::GradingMismatch => {
                write!(f, "the stencil classes were made for another quadrature grading")
            }
            HeightError::Eval(e) => write!(f, "{e}"),
            HeightError::Collapsed { face } => {
                write!(f, "the limit surface collapsed on face {face}")
            }
            HeightError::NotAGraph { face } => write!(
                f,
                "the surface is not a graph over the xy plane at face {face} (the boundary must project one-to-one onto a convex outline)"
            ),
            HeightError::Solver(e) => match e {
                CgError::NotPositiveDefinite { iteration } => write!(
                    f,
                    "conjugate gradients broke down at iteration {iteration}: the Hessian is not positive definite"
                ),
                CgError::NonFinite => write!(f, "conjugate gradients produced a NaN or infinite value"),
                CgError::Pattern => write!(f, "the Hessian's pattern does not fit its order"),
            },
            HeightError::NonFinite => write!(f, "a height became NaN or infinite"),
            HeightError::NoDescent { step } => {
                write!(f, "step {step}: halving the step does not lower the area")
            }
            HeightError::Unfinished => write!(f, "the solve's setup is not finished"),
            HeightError::Internal => write!(f, "internal error: an index of the solve is out of range"),
        }
    }
}

/// The counts a height solve's storage follows from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HeightLayout {
    /// Control vertices.
    pub vertices: usize,
    /// Free control vertices: the unknowns.
    pub unknowns: usize,
    /// Strictly upper entries of the Hessian over the unknowns (pairs of free control
    /// vertices within three edges of each other).
    pub nonzeros: usize,
}

/// Offsets of the upper half of the three-edge neighbourhood on a [`Grid`]: `(di, dj)`
/// with `dj > 0`, or `dj = 0 < di`, at most three edges away (edges `(1, 0)`, `(0, 1)`
/// and `(1, 1)`: `max(|di|, |dj|)` edges when `di` and `dj` have the same sign,
/// `|di| + |dj|` otherwise).
const GRID_OFFSETS: [(i32, i32); 18] = [
    (1, 0),
    (2, 0),
    (3, 0),
    (-2, 1),
    (-1, 1),
    (0, 1),
    (1, 1),
    (2, 1),
    (3, 1),
    (-1, 2),
    (0, 2),
    (1, 2),
    (2, 2),
    (3, 2),
    (0, 3),
    (1, 3),
    (2, 3),
    (3, 3),
];

/// Scalars per unknown besides the matrix: gradient, step, residual, direction, `A p`.
const VECTORS: usize = 5;

/// Scalars of the shared regular block: `d/du, d/dv` of the 12 basis functions at the
/// seven points, and the seven weights.
const BLOCK: usize = 7 * 12 * 2 + 7;

impl HeightLayout {
    /// Counts the free vertices and the Hessian's pattern of `mesh` (free: neither on
    /// the boundary nor tagged crease or corner).
    pub fn new<T: Scalar, I: MeshIndex>(mesh: &ControlMesh<'_, T, I>) -> Result<Self, HeightError> {
        let nv = mesh.vertex_count();
        let unknowns = (0..nv as u32).filter(|&v| is_free(mesh, v)).count();
        if unknowns == 0 {
            return Err(HeightError::NoInterior);
        }
        if unknowns == nv {
            return Err(HeightError::NoBoundary);
        }
        let mut nonzeros = 0;
        let mut cols = [0u32; ROW_CAPACITY];
        for v in 0..nv as u32 {
            if is_free(mesh, v) {
                nonzeros += upper_columns(mesh, v, &mut cols, |w| Ok(is_free(mesh, w) && w > v))?;
            }
        }
        Ok(HeightLayout {
            vertices: nv,
            unknowns,
            nonzeros,
        })
    }

    /// The counts of a [`Grid`] panel with its boundary fixed, as [`Self::new`] finds
    /// them, in closed form (every interior vertex free; pairs within three edges).
    pub const fn of_grid(g: Grid) -> Self {
        let (m, n) = (g.m as i32, g.n as i32);
        let mut nonzeros = 0;
        let mut k = 0;
        while k < GRID_OFFSETS.len() {
            let (di, dj) = GRID_OFFSETS[k];
            let (a, b) = (m - 1 - di.abs(), n - 1 - dj.abs());
            if a > 0 && b > 0 {
                nonzeros += (a * b) as usize;
            }
            k += 1;
        }
        HeightLayout {
            vertices: g.vertices(),
            unknowns: g.interior_vertices(),
            nonzeros,
        }
    }

    /// Index words (the mesh's index type): an unknown number per vertex, a column per
    /// strictly upper entry.
    pub const fn indices(&self) -> usize {
        self.vertices + self.nonzeros
    }
    /// `u32` row offsets of the Hessian.
    pub const fn offsets(&self) -> usize {
        self.unknowns + 1
    }
    /// Scalars: the Hessian (diagonal and upper entries), five vectors over the unknowns,
    /// and the regular faces' shared basis block.
    pub const fn scalars(&self) -> usize {
        self.unknowns + self.nonzeros + VECTORS * self.unknowns + BLOCK
    }
    /// Bytes of the three arenas for scalar type `T` and index type `I`.
    pub const fn bytes<T, I: MeshIndex>(&self) -> usize {
        I::BYTES * self.indices() + 4 * self.offsets() + core::mem::size_of::<T>() * self.scalars()
    }
}

/// The three caller arenas of a height solve ([`HeightLayout`] sizes them).
pub struct HeightStorage<'b, T, I> {
    /// [`HeightLayout::indices`] index words.
    pub indices: &'b mut [I],
    /// [`HeightLayout::offsets`] row offsets.
    pub offsets: &'b mut [u32],
    /// [`HeightLayout::scalars`] scalars.
    pub scalars: &'b mut [T],
}

/// Whether control vertex `v` moves: not on the boundary, not tagged crease or corner.
pub fn is_free<T: Scalar, I: MeshIndex>(mesh: &ControlMesh<'_, T, I>, v: u32) -> bool {
    !mesh.tag(v).is_tagged() && !mesh.is_boundary_vertex(v)
}

/// Adds `x` to the sorted set `buf[..*n]`; false when full.
fn insert_sorted(buf: &mut [u32], n: &mut usize, x: u32) -> bool {
    let Some(set) = buf.get(..*n) else {
        return false;
    };
    match set.binary_search(&x) {
        Ok(_) => true,
        Err(at) => {
            // `at <= *n`: no room when `*n == buf.len()`. Shifts `buf[at..*n]` up by one.
            let Some(moved) = buf.get_mut(at..=*n) else {
                return false;
            };
            if let Some(last) = moved.len().checked_sub(1) {
                moved.copy_within(..last, 1);
            }
            if let Some(first) = moved.first_mut() {
                *first = x;
            }
            *n += 1;
            true
        }
    }
}

/// The vertices within `rings` edges of `v` that `keep` accepts, sorted into `out`:
/// for `rings = 3`, the control points whose basis functions overlap `v`'s (two basis
/// functions overlap where some face's stencil, its corners' one-rings, holds both).
/// A mesh with Biermann's flatness modification adds the whole fans of concave corners
/// to regions; its rows take every vertex of the regions of the faces around `v`.
fn upper_columns<T: Scalar, I: MeshIndex>(
    mesh: &ControlMesh<'_, T, I>,
    v: u32,
    out: &mut [u32; ROW_CAPACITY],
    keep: impl Fn(u32) -> Result<bool, HeightError>,
) -> Result<usize, HeightError> {
    // The 3-ring, grown one ring at a time in a sorted set (`all`), then filtered.
    let mut all = [0u32; ROW_CAPACITY];
    let mut n_all = 0;
    let full = HeightError::RowTooLong { vertex: v };
    if !insert_sorted(&mut all, &mut n_all, v) {
        return Err(full);
    }
    for _ in 0..3 {
        // `insert_sorted` keeps `n_all <= ROW_CAPACITY`: the `min` only spares the check.
        let before = n_all.min(ROW_CAPACITY);
        let mut frontier = [0u32; ROW_CAPACITY];
        frontier[..before].copy_from_slice(&all[..before]);
        for &x in &frontier[..before] {
            let mut ok = true;
            let mut last = NONE;
            mesh.for_each_outgoing(x, |m, h| {
                ok &= insert_sorted(&mut all, &mut n_all, m.target(h));
                last = h;
            });
            // A boundary vertex's last neighbour is the origin of its last face's
            // incoming edge.
            if mesh.is_boundary_vertex(x) {
                ok &= insert_sorted(&mut all, &mut n_all, mesh.origin(crate::mesh::prev(last)));
            }
            if !ok {
                return Err(full);
            }
        }
    }
    if mesh.concave_flatness() {
        let mut ring = [0u32; ROW_CAPACITY];
        let mut n_ring = 0;
        mesh.for_each_outgoing(v, |m, h| {
            insert_sorted(&mut ring, &mut n_ring, m.target(h));
        });
        insert_sorted(&mut ring, &mut n_ring, v);
        for &x in &ring[..n_ring.min(ROW_CAPACITY)] {
            let mut err = None;
            mesh.for_each_outgoing(x, |m, h| {
                let f = (h / 3) as usize;
                if m.is_lattice_face(f) || err.is_some() {
                    return;
                }
                match Region::from_mesh(m, f) {
                    Ok(r) => {
                        for &o in r.origins() {
                            if !insert_sorted(&mut all, &mut n_all, o) {
                                err = Some(full);
                            }
                        }
                    }
                    Err(_) => err = Some(HeightError::Eval(EvalError::RegionOverflow)),
                }
            });
            if let Some(e) = err {
                return Err(e);
            }
        }
    }
    let mut n = 0;
    for &w in &all[..n_all.min(ROW_CAPACITY)] {
        if keep(w)? {
            // `n` counts kept vertices of `all`: never beyond its ROW_CAPACITY.
            *out.get_mut(n).ok_or(full)? = w;
            n += 1;
        }
    }
    Ok(n)
}

/// The first `n` elements of `buf`, cut off ([`HeightError::Internal`] if it is shorter:
/// the layout's checks came first).
fn take<'b, X>(buf: &mut &'b mut [X], n: usize) -> Result<&'b mut [X], HeightError> {
    let b = core::mem::take(buf);
    let (head, tail) = b.split_at_mut_checked(n).ok_or(HeightError::Internal)?;
    *buf = tail;
    Ok(head)
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeightStep<T> {
    /// Step number (1-based, halvings included).
    pub step: u32,
    /// Area of the limit surface before the step.
    pub area: T,
    /// Largest height change of the step.
    pub max_change: T,
    /// Conjugate-gradient iterations.
    pub cg_iterations: u32,
    /// The step was the previous one halved (the area had not fallen enough); no solve.
    pub halved: bool,
}

/// Area and mean curvature of the limit surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeightMeasures<T> {
    /// Area (the quadrature of the assembly).
    pub area: T,
    /// Largest `|H|` at the seven degree-5 points of every face (the paper's
    /// quadrature knots).
    pub max_abs_h: T,
    /// Largest `|H|` at those points at least [`INTERIOR_DISTANCE`] times the
    /// boundary's size away from every fixed control point.
    pub max_abs_h_interior: T,
}

/// Measures being taken over many calls ([`HeightFlow::measure`]): the face and knot
/// reached, the sums so far.
#[derive(Clone, Copy, Debug)]
pub struct HeightMeasuring<T> {
    face: usize,
    /// 0: the face's area next; `k` in `1..=7`: knot `k - 1`'s curvature next.
    knot: usize,
    sum: HeightMeasures<T>,
    /// The face's lattice, found with its area.
    stencil: Option<[LatticePoint; 12]>,
    /// The knots' basis functions are in the flow's Hessian storage.
    knots_stored: bool,
}

impl<T: Scalar> HeightMeasuring<T> {
    /// From the first face.
    pub fn new() -> Self {
        HeightMeasuring {
            face: 0,
            knot: 0,
            sum: HeightMeasures {
                area: T::ZERO,
                max_abs_h: T::ZERO,
                max_abs_h_interior: T::ZERO,
            },
            stencil: None,
            knots_stored: false,
        }
    }
}

impl<T: Scalar> Default for HeightMeasuring<T> {
    fn default() -> Self {
        Self::new()
    }
}

/// A minimal-graph solve over a mesh (owned for the solve: [`Self::into_mesh`] gives it
/// back), its stencil classes and three caller arenas.
pub struct HeightFlow<'a, 'c, 'b, T: Scalar, I: MeshIndex> {
    mesh: ControlMesh<'a, T, I>,
    classes: &'c StencilClasses<'c, T>,
    opts: HeightOptions,
    layout: HeightLayout,
    unknown_of: &'b [I],
    offsets: &'b [u32],
    cols: &'b [I],
    diag: &'b mut [T],
    upper: &'b mut [T],
    grad: &'b mut [T],
    delta: &'b mut [T],
    r: &'b mut [T],
    p: &'b mut [T],
    q: &'b mut [T],
    block: &'b mut [T; BLOCK],
    boundary_size: T,
    steps: u32,
    /// The last step's length (1, or halved), the area before it and `g . dz`.
    last: Option<(T, T, T)>,
    halvings: u32,
    converged: bool,
    /// `+1` or `-1`: the `xy` projection's orientation (0 before the first assembly).
    orientation: T,
    /// The matrix assembled: `n_z^2` weights the stiffness by `mu + (1 - mu) n_z^2`, so 0
    /// is Newton's Hessian and 1 the Laplace-Beltrami stiffness (a descent direction too).
    mu: T,
    /// Where the current step is.
    phase: StepPhase<T>,
}

/// A face's element: its distinct control vertices, their positions relative to the
/// first, and the dense Hessian (packed upper triangle) and gradient over them.
struct Element<T: Scalar> {
    n: usize,
    verts: [u32; ELEMENT_VERTICES],
    x: [Vec3<T>; ELEMENT_VERTICES],
    h: [T; ELEMENT_VERTICES * (ELEMENT_VERTICES + 1) / 2],
    g: [T; ELEMENT_VERTICES],
}

/// Index of `(a, b)`, `a <= b`, in a packed upper triangle of order [`ELEMENT_VERTICES`].
fn packed(a: usize, b: usize) -> usize {
    b * (b + 1) / 2 + a
}

/// The position of control vertex `v` ([`EvalError::VertexOutOfRange`] past the mesh).
fn position<T: Scalar>(pos: &[Vec3<T>], v: u32) -> Result<Vec3<T>, HeightError> {
    pos.get(v as usize)
        .copied()
        .ok_or(HeightError::Eval(EvalError::VertexOutOfRange { vertex: v }))
}

/// A lattice point's position relative to `origin` (a vertex with no position is
/// [`EvalError::VertexOutOfRange`]).
fn relative<T: Scalar>(
    pos: &[Vec3<T>],
    p: &LatticePoint,
    origin: Vec3<T>,
) -> Result<Vec3<T>, HeightError> {
    p.checked_relative_to(pos, origin)
        .map_err(|vertex| HeightError::Eval(EvalError::VertexOutOfRange { vertex }))
}

/// `s[i]` for an index the solve made itself ([`HeightError::Internal`] if out of range).
fn at<X: Copy>(s: &[X], i: usize) -> Result<X, HeightError> {
    s.get(i).copied().ok_or(HeightError::Internal)
}

/// `&mut s[i]` for an index the solve made itself ([`HeightError::Internal`] if out of
/// range).
fn at_mut<X>(s: &mut [X], i: usize) -> Result<&mut X, HeightError> {
    s.get_mut(i).ok_or(HeightError::Internal)
}

impl<T: Scalar> Element<T> {
    fn new() -> Self {
        Element {
            n: 0,
            verts: [0; ELEMENT_VERTICES],
            x: [[T::ZERO; 3]; ELEMENT_VERTICES],
            h: [T::ZERO; ELEMENT_VERTICES * (ELEMENT_VERTICES + 1) / 2],
            g: [T::ZERO; ELEMENT_VERTICES],
        }
    }
    /// Vertices so far: `n <= ELEMENT_VERTICES` (`local` checks), the `min` only spares
    /// the checks.
    fn count(&self) -> usize {
        self.n.min(ELEMENT_VERTICES)
    }
    fn clear(&mut self) {
        let n = self.count();
        for x in self.h[..packed(0, n)].iter_mut() {
            *x = T::ZERO;
        }
        for x in self.g[..n].iter_mut() {
            *x = T::ZERO;
        }
        self.n = 0;
    }
    /// The local number of control vertex `v` (at `pos`), added if new (`None` when
    /// full).
    fn local(&mut self, v: u32, pos: &[Vec3<T>]) -> Result<Option<usize>, HeightError> {
        let n = self.count();
        if let Some(i) = self.verts[..n].iter().position(|&x| x == v) {
            return Ok(Some(i));
        }
        if n == ELEMENT_VERTICES {
            return Ok(None);
        }
        let x = position(pos, v)?;
        self.verts[n] = v;
        self.x[n] = if n == 0 {
            [T::ZERO; 3]
        } else {
            sub(x, position(pos, self.verts[0])?)
        };
        self.n = n + 1;
        Ok(Some(n))
    }
}

/// The geometry at one quadrature point from its derivative weights over local
/// positions `x`: `(x_u, x_v)` relative to the face (`None` where an entry's local
/// vertex is not in `x`). A class point has as many weights as entries.
fn tangents<T: Scalar>(x: &[Vec3<T>], local: &[u8], w: &[[T; 2]]) -> Option<(Vec3<T>, Vec3<T>)> {
    let mut xu = [T::ZERO; 3];
    let mut xv = [T::ZERO; 3];
    for (&l, we) in local.iter().zip(w) {
        let p = x.get(l as usize)?;
        for d in 0..3 {
            xu[d] += we[0] * p[d];
            xv[d] += we[1] * p[d];
        }
    }
    Some((xu, xv))
}

/// What a quadrature point contributes: the area weight `wq sqrt(det g)`, and per entry
/// `ws g^-1 (phi_u, phi_v)`, with `n_z^2`; `None` where the metric degenerates.
struct PointGeometry<T> {
    area: T,
    /// `(x_u x x_v)_z`: the sign of the `xy` projection's orientation.
    cz: T,
    nz2: T,
    zu: T,
    zv: T,
    /// `g^-1` scaled by the area weight: `(a, b, c)` for `[[a, b], [b, c]]`.
    inv: (T, T, T),
}

fn point_geometry<T: Scalar>(xu: Vec3<T>, xv: Vec3<T>, wq: T) -> Option<PointGeometry<T>> {
    let (g11, g12, g22) = (dot(xu, xu), dot(xu, xv), dot(xv, xv));
    // det g = |x_u x x_v|^2 (Lagrange's identity), from the cross product: the difference
    // g11 g22 - g12^2 cancels on steep surfaces (in f32 it reaches zero at slopes of a
    // few hundred).
    let c = cross(xu, xv);
    let sq = norm(c);
    let det = sq * sq;
    if det.partial_cmp(&T::ZERO) != Some(core::cmp::Ordering::Greater) || !det.is_finite() {
        return None;
    }
    let ws = wq * sq;
    let cz = c[2];
    let nz = cz / sq;
    let s = ws / det;
    Some(PointGeometry {
        area: ws,
        cz,
        nz2: nz * nz,
        zu: xu[2],
        zv: xv[2],
        inv: (s * g22, -(s * g12), s * g11),
    })
}

/// Estimated Cortex-M4F instructions of the solve's items of work (see [`Budget`]): the
/// largest item of each kind measured on QEMU's mps2-an386, rounded up
/// (docs/experiments/time-slicing.md).
pub mod cost {
    /// A cheap pass over one element (a check, a count, an update).
    pub const CHEAP: u32 = 24;
    /// Zeroing one element.
    pub const ZERO: u32 = 4;
    /// One row of the Hessian's pattern (a 3-ring of the mesh, sorted).
    pub const ROW: u32 = 40_000;
    /// Assembling a box-spline face (seven points, folded once).
    pub const LATTICE_FACE: u32 = 25_000;
    /// Assembling one other face (its class stencils, graded points).
    pub const CLASS_FACE: u32 = 120_000;
    /// Per nonzero of the Hessian's upper triangle, one conjugate-gradient iteration.
    pub const CG_NONZERO: u32 = 28;
    /// Per unknown, one conjugate-gradient iteration (diagonal, four vector passes).
    pub const CG_UNKNOWN: u32 = 100;
    /// Measuring the area of a box-spline face.
    pub const LATTICE_AREA: u32 = 8_000;
    /// Measuring the area of one other face.
    pub const CLASS_AREA: u32 = 30_000;
    /// One curvature knot of a box-spline face (the interior test, [`FAR`] per vertex, on
    /// top).
    pub const LATTICE_KNOT: u32 = 5_000;
    /// One curvature knot of another face (evaluated exactly: refined to a box-spline
    /// sub-patch).
    pub const CLASS_KNOT: u32 = 200_000;
    /// Per control vertex, the interior test of a knot.
    pub const FAR: u32 = 10;
}

/// A solve being set up: the Hessian's pattern is built one row per item of work, so a
/// call of [`Self::advance`] stays within its [`Budget`]; [`HeightFlow::new`] runs it to
/// its end.
pub struct HeightSetup<'a, 'c, 'b, T: Scalar, I: MeshIndex> {
    mesh: ControlMesh<'a, T, I>,
    classes: &'c StencilClasses<'c, T>,
    opts: HeightOptions,
    unknown_of: &'b mut [I],
    cols_all: &'b mut [I],
    offsets: &'b mut [u32],
    scalars: &'b mut [T],
    unknowns: usize,
    /// The next vertex whose row is built, the rows built, the columns found.
    vertex: usize,
    row: usize,
    at: usize,
}

impl<'a, 'c, 'b, T: Scalar, I: MeshIndex> HeightSetup<'a, 'c, 'b, T, I> {
    /// Checks the options and the storage's index arenas, numbers the free control
    /// vertices; the pattern follows in [`Self::advance`]. `classes` must hold the
    /// neighbourhoods of the mesh's faces that are not one box-spline patch (checked as
    /// each is assembled), made with `opts.quadrature`.
    pub fn start(
        mesh: ControlMesh<'a, T, I>,
        classes: &'c StencilClasses<'c, T>,
        opts: HeightOptions,
        storage: HeightStorage<'b, T, I>,
    ) -> Result<Self, HeightError> {
        if classes.grading() != opts.quadrature.grading {
            return Err(HeightError::GradingMismatch);
        }
        let nv = mesh.vertex_count();
        let n = (0..nv as u32).filter(|&v| is_free(&mesh, v)).count();
        if n == 0 {
            return Err(HeightError::NoInterior);
        }
        if n == nv {
            return Err(HeightError::NoBoundary);
        }
        let HeightStorage {
            indices,
            offsets,
            scalars,
        } = storage;
        need(Buffer::Offsets, n + 1, offsets.len())?;
        need(Buffer::Indices, nv, indices.len())?;
        let Some((unknown_of, cols_all)) = indices.split_at_mut_checked(nv) else {
            return Err(HeightError::Internal);
        };
        let Some((offsets, _)) = offsets.split_at_mut_checked(n + 1) else {
            return Err(HeightError::Internal);
        };
        let mut k = 0u32;
        for (v, u) in (0..nv as u32).zip(unknown_of.iter_mut()) {
            *u = if is_free(&mesh, v) {
                k += 1;
                I::store(k - 1)
            } else {
                I::NONE
            };
        }
        if let Some(first) = offsets.first_mut() {
            *first = 0;
        }
        Ok(HeightSetup {
            mesh,
            classes,
            opts,
            unknown_of,
            cols_all,
            offsets,
            scalars,
            unknowns: n,
            vertex: 0,
            row: 0,
            at: 0,
        })
    }

    /// Builds rows of the Hessian's pattern while `budget` lasts; true once all are built.
    /// A row's columns are written if they fit, counted regardless, so a capacity error
    /// ([`Self::finish`]) names the whole need.
    pub fn advance(&mut self, budget: &mut Budget) -> Result<bool, HeightError> {
        let nv = self.mesh.vertex_count();
        let mut buf = [0u32; ROW_CAPACITY];
        while self.vertex < nv {
            let v = self.vertex as u32;
            let unknown_of = &*self.unknown_of;
            let unknown = |w: u32| match unknown_of.get(w as usize) {
                Some(u) => Ok(u.load()),
                None => Err(HeightError::Eval(EvalError::VertexOutOfRange { vertex: w })),
            };
            let r = unknown(v)?;
            if r == NONE {
                if !budget.take(cost::CHEAP) {
                    return Ok(false);
                }
                self.vertex += 1;
                continue;
            }
            if !budget.take(cost::ROW) {
                return Ok(false);
            }
            let c = upper_columns(&self.mesh, v, &mut buf, |w| {
                let u = unknown(w)?;
                Ok(u != NONE && u > r)
            })?;
            // `c <= ROW_CAPACITY` (the columns written): the `min` only spares the check.
            for &w in &buf[..c.min(ROW_CAPACITY)] {
                let u = unknown(w)?;
                if let Some(col) = self.cols_all.get_mut(self.at) {
                    *col = I::store(u);
                }
                self.at += 1;
            }
            self.row += 1;
            *at_mut(self.offsets, self.row)? = self.at.min(u32::MAX as usize) as u32;
            self.vertex += 1;
        }
        Ok(true)
    }

    /// Whether the pattern is built ([`Self::finish`] gives the solve).
    pub fn is_done(&self) -> bool {
        self.vertex == self.mesh.vertex_count()
    }

    /// Lays out the solve's vectors and the shared box-spline block (one pass over the
    /// vertices); [`HeightError::Unfinished`] before [`Self::is_done`].
    pub fn finish(self) -> Result<HeightFlow<'a, 'c, 'b, T, I>, HeightError> {
        if !self.is_done() {
            return Err(HeightError::Unfinished);
        }
        let HeightSetup {
            mesh,
            classes,
            opts,
            unknown_of,
            cols_all,
            offsets,
            scalars,
            unknowns: n,
            at,
            ..
        } = self;
        let nv = mesh.vertex_count();
        need(Buffer::Indices, nv + at, nv + cols_all.len())?;
        let layout = HeightLayout {
            vertices: nv,
            unknowns: n,
            nonzeros: at,
        };
        need(Buffer::Scalars, layout.scalars(), scalars.len())?;
        let (cols, _) = cols_all
            .split_at_mut_checked(at)
            .ok_or(HeightError::Internal)?;
        // The columns were found in vertex order; unknowns are numbered in vertex order
        // too, so each row is already increasing.
        let mut s: &mut [T] = scalars;
        let diag = take(&mut s, n)?;
        let upper = take(&mut s, at)?;
        let grad = take(&mut s, n)?;
        let delta = take(&mut s, n)?;
        let r = take(&mut s, n)?;
        let p = take(&mut s, n)?;
        let q = take(&mut s, n)?;
        let Some((block, _)) = s.split_first_chunk_mut::<BLOCK>() else {
            return Err(HeightError::Internal);
        };
        for (pt, (b, wq)) in RULE7.iter().enumerate() {
            let bs = boxspline::basis(T::from_f64(b[1]), T::from_f64(b[2]));
            for i in 0..12 {
                block[(pt * 12 + i) * 2] = bs[i][1];
                block[(pt * 12 + i) * 2 + 1] = bs[i][2];
            }
            block[7 * 24 + pt] = T::from_f64(0.5 * wq);
        }
        // Boundary size: the diagonal of the fixed vertices' bounding box.
        let pos = mesh.positions();
        let boundary_size = bounding_diagonal(
            unknown_of
                .iter()
                .zip(pos)
                .filter(|&(&u, _)| u == I::NONE)
                .map(|(_, &p)| p),
        );
        let unknown_of: &'b [I] = unknown_of;
        let offsets: &'b [u32] = offsets;
        let cols: &'b [I] = cols;
        Ok(HeightFlow {
            mesh,
            classes,
            opts,
            layout,
            unknown_of,
            offsets,
            cols,
            diag,
            upper,
            grad,
            delta,
            r,
            p,
            q,
            block,
            boundary_size,
            steps: 0,
            last: None,
            halvings: 0,
            converged: false,
            orientation: T::ZERO,
            mu: T::ZERO,
            phase: StepPhase::Start,
        })
    }
}

/// A capacity check: `needed` elements of `buffer`, `provided` there.
fn need(buffer: Buffer, needed: usize, provided: usize) -> Result<(), HeightError> {
    if needed > provided {
        Err(HeightError::Capacity {
            buffer,
            needed,
            provided,
        })
    } else {
        Ok(())
    }
}

/// Where a step is between calls of [`HeightFlow::advance`].
#[derive(Clone, Copy, Debug)]
enum StepPhase<T> {
    /// The next call clears the Hessian and the gradient.
    Start,
    /// Faces before `face` are assembled, their area summed.
    Assemble { face: usize, area: T },
    /// Conjugate gradients on the assembled system (the area before the step).
    Solve { area: T, cg: Cg<T> },
}

impl<'a, 'c, 'b, T: Scalar, I: MeshIndex> HeightFlow<'a, 'c, 'b, T, I> {
    /// Lays out the solve in `storage` and builds the Hessian's pattern: a
    /// [`HeightSetup`] to its end.
    pub fn new(
        mesh: ControlMesh<'a, T, I>,
        classes: &'c StencilClasses<'c, T>,
        opts: HeightOptions,
        storage: HeightStorage<'b, T, I>,
    ) -> Result<Self, HeightError> {
        let mut setup = HeightSetup::start(mesh, classes, opts, storage)?;
        setup.advance(&mut Budget::unlimited())?;
        setup.finish()
    }

    /// The counts the storage was laid out for.
    pub fn layout(&self) -> &HeightLayout {
        &self.layout
    }
    /// The mesh (heights move with the solve).
    pub fn mesh(&self) -> &ControlMesh<'a, T, I> {
        &self.mesh
    }
    /// The mesh back, as the solve left it.
    pub fn into_mesh(self) -> ControlMesh<'a, T, I> {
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
    /// Whether the last step met the tolerance.
    pub fn converged(&self) -> bool {
        self.converged
    }

    /// One step: assemble the area's gradient and Hessian on the current surface, then
    /// either halve the previous step (if the area did not fall enough) or take the
    /// Newton step. [`Self::advance`] to the step's end in one call.
    pub fn step(&mut self) -> Result<HeightStep<T>, HeightError> {
        loop {
            if let Some(step) = self.advance(&mut Budget::unlimited())? {
                return Ok(step);
            }
        }
    }

    /// Works on the current step while `budget` lasts: the faces' assembly one face per
    /// item, the decision (halve or solve), conjugate gradients one iteration per item,
    /// the update. Returns the step once it has ended (then the next call starts the
    /// next), `None` when the budget ran out first; the next call resumes where this one
    /// stopped, and a step spread over many calls ends on the bits of [`Self::step`].
    pub fn advance(&mut self, budget: &mut Budget) -> Result<Option<HeightStep<T>>, HeightError> {
        loop {
            match self.phase {
                StepPhase::Start => {
                    let n = self.layout.unknowns + self.layout.nonzeros;
                    if !budget.take(cost::ZERO.saturating_mul(n as u32)) {
                        return Ok(None);
                    }
                    for x in self.diag.iter_mut() {
                        *x = T::ZERO;
                    }
                    for x in self.upper.iter_mut() {
                        *x = T::ZERO;
                    }
                    for x in self.grad.iter_mut() {
                        *x = T::ZERO;
                    }
                    self.phase = StepPhase::Assemble {
                        face: 0,
                        area: T::ZERO,
                    };
                }
                StepPhase::Assemble { face, area } => {
                    let nf = self.mesh.face_count();
                    let (mut f, mut area) = (face, area);
                    let mut el = Element::<T>::new();
                    while f < nf {
                        let each = if self.mesh.is_lattice_face(f) {
                            cost::LATTICE_FACE
                        } else {
                            cost::CLASS_FACE
                        };
                        if !budget.take(each) {
                            self.phase = StepPhase::Assemble { face: f, area };
                            return Ok(None);
                        }
                        area += self.assemble_face(f, &mut el)?;
                        f += 1;
                    }
                    let vertices = self.layout.vertices + self.layout.unknowns;
                    if !budget.take(cost::CHEAP.saturating_mul(vertices as u32)) {
                        self.phase = StepPhase::Assemble { face: f, area };
                        return Ok(None);
                    }
                    self.phase = StepPhase::Start;
                    if let Some(halved) = self.decide(area)? {
                        return Ok(Some(halved));
                    }
                }
                StepPhase::Solve { area, mut cg } => {
                    let n = self.layout.unknowns as u32;
                    let nz = self.layout.nonzeros as u32;
                    let each = cost::CG_NONZERO
                        .saturating_mul(nz)
                        .saturating_add(cost::CG_UNKNOWN.saturating_mul(n));
                    while !cg.finished() {
                        if !budget.take(each) {
                            self.phase = StepPhase::Solve { area, cg };
                            return Ok(None);
                        }
                        let (matrix, _, delta, work) = self.system();
                        cg.iterate(&matrix, delta, work)
                            .map_err(HeightError::Solver)?;
                    }
                    let update = self.layout.vertices + 2 * self.layout.unknowns;
                    if !budget.take(cost::CHEAP.saturating_mul(update as u32)) {
                        self.phase = StepPhase::Solve { area, cg };
                        return Ok(None);
                    }
                    self.phase = StepPhase::Start;
                    return self.update(area, cg.report().iterations).map(Some);
                }
            }
        }
    }

    /// After the assembly (`area` before the step): either the previous step halved
    /// (returned), or the right-hand side and conjugate gradients set up for the Newton
    /// step (`None`; the phase is then [`StepPhase::Solve`]).
    fn decide(&mut self, area: T) -> Result<Option<HeightStep<T>>, HeightError> {
        self.steps += 1;
        let step = self.steps;
        if let Some((t, area_before, slope)) = self.last {
            // Armijo: the area must fall by a fraction of the predicted decrease, unless
            // that decrease is below the rounding of the area itself.
            let predicted = T::from_f64(ARMIJO) * t * slope;
            let noise = T::from_f64(64.0) * T::EPSILON * area_before;
            if area > area_before + predicted + noise && -slope * t > noise {
                self.halvings += 1;
                if self.halvings > MAX_HALVINGS {
                    return Err(HeightError::NoDescent { step });
                }
                // A step with some of Newton's Hessian in it that did not lower the area is
                // taken back whole, and the next direction is the Laplace-Beltrami one from
                // where it started (on a steep surface the Hessian's n_z^2 makes Newton's
                // steps far too long); a Laplace-Beltrami step is halved.
                let retreat = self.mu < T::ONE;
                let back = if retreat { t } else { t * T::from_f64(0.5) };
                let mut max_change = T::ZERO;
                let pos = self.mesh.positions_mut();
                for (p, u) in pos.iter_mut().zip(self.unknown_of) {
                    let r = u.load();
                    if r == NONE {
                        continue;
                    }
                    let d = back * at(self.delta, r as usize)?;
                    p[2] -= d;
                    if d.abs() > max_change {
                        max_change = d.abs();
                    }
                }
                if retreat {
                    self.mu = T::ONE;
                    self.last = None;
                } else {
                    self.last = Some((t - back, area_before, slope));
                }
                self.converged = false;
                return Ok(Some(HeightStep {
                    step,
                    area,
                    max_change,
                    cg_iterations: 0,
                    halved: true,
                }));
            }
        }
        self.halvings = 0;
        // The right-hand side `b = -g`, in `grad`'s place (the slope below reads it).
        for g in self.grad.iter_mut() {
            *g = -*g;
        }
        let (tol, max_iter) = (T::from_f64(self.opts.cg_tol), self.opts.cg_max_iter);
        let (matrix, b, delta, work) = self.system();
        let cg = Cg::start(&matrix, b, delta, work, tol, max_iter).map_err(HeightError::Solver)?;
        self.phase = StepPhase::Solve { area, cg };
        Ok(None)
    }

    /// The Newton system: the Hessian, the right-hand side (in `grad`), the step (in
    /// `delta`) and conjugate gradients' vectors.
    fn system(&mut self) -> (SymmetricMatrix<'_, T, I>, &[T], &mut [T], CgWork<'_, T>) {
        let matrix = SymmetricMatrix::new(self.offsets, self.cols, self.diag, self.upper);
        let work = CgWork {
            r: self.r,
            p: self.p,
            q: self.q,
        };
        (matrix, self.grad, self.delta, work)
    }

    /// The Newton step solved: moves the heights, decides convergence, moves the blend.
    fn update(&mut self, area: T, cg_iterations: u32) -> Result<HeightStep<T>, HeightError> {
        let step = self.steps;
        // g . dz = -(b . dz).
        let mut slope = T::ZERO;
        for (&g, &d) in self.grad.iter().zip(&*self.delta) {
            slope -= g * d;
        }
        let mut max_change = T::ZERO;
        let pos = self.mesh.positions_mut();
        for (p, u) in pos.iter_mut().zip(self.unknown_of) {
            let r = u.load();
            if r == NONE {
                continue;
            }
            let z = p[2];
            let d = at(self.delta, r as usize)?;
            let z_new = z + d;
            if !z_new.is_finite() {
                return Err(HeightError::NonFinite);
            }
            p[2] = z_new;
            if d.abs() > max_change {
                max_change = d.abs();
            }
        }
        self.last = Some((T::ONE, area, slope));
        // Converged after a short pure Newton step: Newton's error after it is about the
        // square of its length (a blended step converges only linearly).
        self.converged =
            self.mu == T::ZERO && max_change <= T::from_f64(self.opts.tol) * self.boundary_size;
        // After an accepted step the blend moves a quarter of the way toward Newton's
        // Hessian (a Levenberg-Marquardt-like schedule; a rejected step sets it back to
        // the Laplace-Beltrami end), and is Newton's below 1/64.
        if self.mu > T::ZERO {
            self.mu *= T::from_f64(0.25);
            if self.mu < T::from_f64(1.0 / 64.0) {
                self.mu = T::ZERO;
            }
        }
        Ok(HeightStep {
            step,
            area,
            max_change,
            cg_iterations,
            halved: false,
        })
    }

    /// Assembles the Hessian (into `diag`, `upper`) and the gradient (into `grad`) on the
    /// current surface in one call; returns its area (the tests' view of the assembly).
    #[cfg(test)]
    fn assemble(&mut self) -> Result<T, HeightError> {
        self.phase = StepPhase::Start;
        loop {
            match self.phase {
                StepPhase::Assemble { face, area } if face == self.mesh.face_count() => {
                    self.phase = StepPhase::Start;
                    return Ok(area);
                }
                _ => {}
            }
            // One item at a time: the phase shows when the last face is assembled.
            if let StepPhase::Assemble { face, area } = self.phase {
                let mut el = Element::<T>::new();
                let area = area + self.assemble_face(face, &mut el)?;
                self.phase = StepPhase::Assemble {
                    face: face + 1,
                    area,
                };
            } else {
                self.advance(&mut Budget::units(0))?;
            }
        }
    }

    /// Assembles face `f` (as one element, or point by point when its stencils hold more
    /// than [`ELEMENT_VERTICES`] control vertices); returns its area.
    fn assemble_face(&mut self, f: usize, el: &mut Element<T>) -> Result<T, HeightError> {
        el.clear();
        let pos = self.mesh.positions();
        let mut area = T::ZERO;
        if let Some(st) = self.mesh.lattice_stencil(f) {
            // The 12 lattice points relative to the face's first corner, the element
            // over them from the shared block, folded onto control vertices once.
            let origin = position(pos, st[4].a)?;
            let mut x = [[T::ZERO; 3]; 12];
            for (x, p) in x.iter_mut().zip(&st) {
                *x = relative(pos, p, origin)?;
            }
            let mut k = [T::ZERO; LATTICE_PACKED];
            let mut g = [T::ZERO; 12];
            let mut points = [None; 7];
            let (grads, weights) = self.block.split_at(7 * 24);
            let (grads, _) = grads.as_chunks::<24>();
            for ((point, w), &wq) in points.iter_mut().zip(grads).zip(weights) {
                *point = add_lattice_point(&mut k, &mut g, &x, w, wq, self.mu);
            }
            for point in points {
                area += self.checked(f, point)?;
            }
            if st.iter().all(|p| !p.is_phantom()) {
                let verts = st.map(|p| p.a);
                self.scatter(&verts, &k, &g)?;
            } else {
                fold_lattice(el, &st, &k, &g, self.mesh.positions())?;
                let n = el.count();
                let verts = el.verts;
                self.scatter(&verts[..n], &el.h, &el.g)?;
            }
            return Ok(area);
        }
        let region = match Region::from_mesh(&self.mesh, f) {
            Ok(r) => r,
            Err(e) => return Err(EvalError::from(e).into()),
        };
        let c = self
            .classes
            .find(&region)
            .ok_or(ClassError::Missing { face: f as u32 })?;
        let pts = self.classes.class_points(c)?;
        let corrupt = ClassError::Corrupt { class: c as u32 };
        let origins = region.origins();
        if origins.len() <= ELEMENT_VERTICES {
            // Region vertex i is local vertex i.
            for &o in origins {
                el.local(o, pos)?;
            }
            for point in pts.iter() {
                let (wq, local, w) = point?;
                let point = add_point(el, local, w, wq, self.mu).ok_or(corrupt)?;
                area += self.checked(f, point)?;
            }
            let (n, verts) = (el.count(), el.verts);
            self.scatter(&verts[..n], &el.h, &el.g)?;
            return Ok(area);
        }
        // A large neighbourhood: each point as its own element of its entries.
        for point in pts.iter() {
            let (wq, local, w) = point?;
            el.clear();
            let mut map = [0u8; REGION_VERTICES];
            let map = map.get_mut(..local.len()).ok_or(corrupt)?;
            let pos = self.mesh.positions();
            for (m, &l) in map.iter_mut().zip(local) {
                let o = *origins.get(l as usize).ok_or(corrupt)?;
                match el.local(o, pos)? {
                    Some(i) => *m = i as u8,
                    None => return Err(HeightError::Eval(EvalError::RegionOverflow)),
                }
            }
            let point = add_point(el, map, w, wq, self.mu).ok_or(corrupt)?;
            area += self.checked(f, point)?;
            let (n, verts) = (el.count(), el.verts);
            self.scatter(&verts[..n], &el.h, &el.g)?;
        }
        Ok(area)
    }

    /// A point's area, after checking that the surface is a graph there: the `xy`
    /// projection keeps the orientation of the first point assembled (`x`, `y` never
    /// move, so it is fixed for the whole solve).
    fn checked(&mut self, f: usize, point: Option<(T, T)>) -> Result<T, HeightError> {
        let (area, cz) = point.ok_or(HeightError::Collapsed { face: f as u32 })?;
        if self.orientation == T::ZERO {
            self.orientation = if cz > T::ZERO { T::ONE } else { -T::ONE };
        }
        if (cz * self.orientation).partial_cmp(&T::ZERO) != Some(core::cmp::Ordering::Greater) {
            return Err(HeightError::NotAGraph { face: f as u32 });
        }
        Ok(area)
    }

    /// Adds an element (its vertices, packed upper Hessian and gradient over them) into
    /// the Hessian and the gradient at its free vertices: its unknowns sorted, each row
    /// merged once along the pattern's (sorted) columns.
    fn scatter(&mut self, verts: &[u32], h: &[T], g: &[T]) -> Result<(), HeightError> {
        let mut order = [(0u32, 0u8); ELEMENT_VERTICES];
        let mut cnt = 0;
        for (a, &v) in verts.iter().enumerate() {
            let r = at(self.unknown_of, v as usize)?.load();
            if r == NONE {
                continue;
            }
            // Insertion by row: at most ELEMENT_VERTICES of them.
            if cnt >= ELEMENT_VERTICES {
                return Err(HeightError::Internal);
            }
            let mut at = cnt;
            for i in (0..cnt).rev() {
                if order[i].0 <= r {
                    break;
                }
                order[i + 1] = order[i];
                at = i;
            }
            order[at] = (r, a as u8);
            cnt += 1;
        }
        let mut rest = order.get(..cnt).ok_or(HeightError::Internal)?;
        while let Some((&(ra, a), later)) = rest.split_first() {
            rest = later;
            let (ra, a) = (ra as usize, a as usize);
            *at_mut(self.grad, ra)? += at(g, a)?;
            *at_mut(self.diag, ra)? += at(h, packed(a, a))?;
            // Row `ra`'s columns and values.
            let (start, end) = (
                at(self.offsets, ra)? as usize,
                at(self.offsets, ra + 1)? as usize,
            );
            let cols = self.cols.get(start..end).ok_or(HeightError::Internal)?;
            let vals = self
                .upper
                .get_mut(start..end)
                .ok_or(HeightError::Internal)?;
            // The entries of the row, walked once along the later (greater) rows.
            let mut entries = cols.iter().zip(vals.iter_mut());
            let mut entry = entries.next();
            for &(rb, b) in later {
                let rb = I::store(rb);
                while let Some((&c, _)) = entry {
                    if c >= rb {
                        break;
                    }
                    entry = entries.next();
                }
                // Every pair of one face's vertices is in the pattern (within three edges).
                if let Some((&c, ref mut v)) = entry {
                    if c == rb {
                        let b = b as usize;
                        **v += at(h, if a <= b { packed(a, b) } else { packed(b, a) })?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Area and `max |H|` of the current limit surface: the area by the assembly's
    /// quadrature, curvature at the seven degree-5 points of every face. A
    /// [`HeightMeasuring`] to its end in one call.
    pub fn measures(&self) -> Result<HeightMeasures<T>, HeightError> {
        let mut m = HeightMeasuring::new();
        let knots = knot_basis::<T>();
        loop {
            if let Some(r) = self.measure_with(&mut m, &mut Budget::unlimited(), &knots)? {
                return Ok(r);
            }
        }
    }

    /// Works on the measures of `m` while `budget` lasts, one face's area or one knot's
    /// curvature per item; the measures once all faces are done, `None` before. The
    /// basis functions at the seven knots are kept in the Hessian's storage, which the
    /// solve no longer needs (where it is large enough; else each call computes them),
    /// so a call costs little beyond its items (a later step assembles it anew).
    pub fn measure(
        &mut self,
        m: &mut HeightMeasuring<T>,
        budget: &mut Budget,
    ) -> Result<Option<HeightMeasures<T>>, HeightError> {
        const LEN: usize = 7 * 12 * 6;
        if self.upper.len() < LEN {
            let knots = knot_basis::<T>();
            return self.measure_with(m, budget, &knots);
        }
        if !m.knots_stored {
            let knots = knot_basis::<T>();
            for (to, from) in self.upper.iter_mut().zip(knots.iter().flatten().flatten()) {
                *to = *from;
            }
            m.knots_stored = true;
        }
        let (rows, _) = self.upper[..LEN].as_chunks::<6>();
        let (knots, _) = rows.as_chunks::<12>();
        match <&[[[T; 6]; 12]; 7]>::try_from(knots) {
            Ok(knots) => self.measure_with(m, budget, knots),
            // Not reached: `LEN` is seven knots' worth.
            Err(_) => self.measure_with(m, budget, &knot_basis::<T>()),
        }
    }

    /// [`Self::measure`] with the basis functions at the knots given.
    fn measure_with(
        &self,
        m: &mut HeightMeasuring<T>,
        budget: &mut Budget,
        knots: &[[[T; 6]; 12]; 7],
    ) -> Result<Option<HeightMeasures<T>>, HeightError> {
        let mesh = &self.mesh;
        let pos = mesh.positions();
        let min_d = T::from_f64(INTERIOR_DISTANCE) * self.boundary_size;
        let min_d2 = min_d * min_d;
        let mut el = Element::<T>::new();
        let nv = pos.len() as u32;
        while m.face < mesh.face_count() {
            let f = m.face;
            let lattice = mesh.is_lattice_face(f);
            let each = match (m.knot, lattice) {
                (0, true) => cost::LATTICE_AREA,
                (0, false) => cost::CLASS_AREA,
                (_, true) => cost::LATTICE_KNOT.saturating_add(cost::FAR.saturating_mul(nv)),
                (_, false) => cost::CLASS_KNOT.saturating_add(cost::FAR.saturating_mul(nv)),
            };
            if !budget.take(each) {
                return Ok(None);
            }
            if m.knot == 0 {
                m.sum.area += self.face_area(f, &mut el)?;
                m.stencil = mesh.lattice_stencil(f);
                m.knot = 1;
                continue;
            }
            // `knot` is in `1..=7` here: the `min` only spares the checks.
            let pt = (m.knot - 1).min(RULE7.len() - 1);
            let (b, _) = RULE7[pt];
            let lp = match &m.stencil {
                Some(st) => lattice_point(pos, st, &knots[pt])?,
                None => evaluate(mesh, f, T::from_f64(b[1]), T::from_f64(b[2]))?,
            };
            let h = lp
                .mean_curvature()
                .ok_or(HeightError::Collapsed { face: f as u32 })?
                .abs();
            if h > m.sum.max_abs_h {
                m.sum.max_abs_h = h;
            }
            if h > m.sum.max_abs_h_interior {
                let far = self.unknown_of.iter().zip(pos).all(|(&u, &p)| {
                    u != I::NONE || {
                        let e = sub(p, lp.position);
                        dot(e, e) >= min_d2
                    }
                });
                if far {
                    m.sum.max_abs_h_interior = h;
                }
            }
            if m.knot == RULE7.len() {
                m.knot = 0;
                m.face += 1;
            } else {
                m.knot += 1;
            }
        }
        Ok(Some(m.sum))
    }

    /// The area of face `f` by the assembly's quadrature.
    fn face_area(&self, f: usize, el: &mut Element<T>) -> Result<T, HeightError> {
        el.clear();
        let pos = self.mesh.positions();
        let mut area = T::ZERO;
        if let Some(st) = self.mesh.lattice_stencil(f) {
            let origin = position(pos, st[4].a)?;
            let mut x = [[T::ZERO; 3]; 12];
            for (x, p) in x.iter_mut().zip(&st) {
                *x = relative(pos, p, origin)?;
            }
            for pt in 0..7 {
                let mut xu = [T::ZERO; 3];
                let mut xv = [T::ZERO; 3];
                for i in 0..12 {
                    let b = &self.block[(pt * 12 + i) * 2..(pt * 12 + i) * 2 + 2];
                    for d in 0..3 {
                        xu[d] += b[0] * x[i][d];
                        xv[d] += b[1] * x[i][d];
                    }
                }
                let g = point_geometry(xu, xv, self.block[7 * 24 + pt])
                    .ok_or(HeightError::Collapsed { face: f as u32 })?;
                area += g.area;
            }
            return Ok(area);
        }
        let region = match Region::from_mesh(&self.mesh, f) {
            Ok(r) => r,
            Err(e) => return Err(EvalError::from(e).into()),
        };
        let c = self
            .classes
            .find(&region)
            .ok_or(ClassError::Missing { face: f as u32 })?;
        let pts = self.classes.class_points(c)?;
        let mut x = [[T::ZERO; 3]; REGION_VERTICES];
        let origins = region.origins();
        let origin = position(pos, region.origin(0))?;
        for (xi, &o) in x.iter_mut().zip(origins) {
            *xi = sub(position(pos, o)?, origin);
        }
        for point in pts.iter() {
            let (wq, local, w) = point?;
            let (xu, xv) = tangents(&x, local, w).ok_or(ClassError::Corrupt { class: c as u32 })?;
            let g = point_geometry(xu, xv, wq).ok_or(HeightError::Collapsed { face: f as u32 })?;
            area += g.area;
        }
        Ok(area)
    }
}

/// The twelve box-spline basis functions with their derivatives at the seven knots of
/// the degree-5 rule.
fn knot_basis<T: Scalar>() -> [[[T; 6]; 12]; 7] {
    let mut knots = [[[T::ZERO; 6]; 12]; 7];
    for (pt, (b, _)) in RULE7.iter().enumerate() {
        knots[pt] = boxspline::basis(T::from_f64(b[1]), T::from_f64(b[2]));
    }
    knots
}

/// The Hessian's weight at a point: `mu + (1 - mu) n_z^2` (see [`HeightFlow`]'s `mu`).
#[inline]
fn hessian_weight<T: Scalar>(nz2: T, mu: T) -> T {
    if mu == T::ZERO {
        nz2
    } else {
        mu + (T::ONE - mu) * nz2
    }
}

/// Entries of a packed upper triangle of order 12 (a lattice face's element).
const LATTICE_PACKED: usize = 12 * 13 / 2;

/// Adds one quadrature point of a lattice face to its element over the 12 lattice
/// points (`k` packed upper, `g`): positions `x` relative to the face, weights `w`
/// (`phi_u, phi_v` per lattice point, interleaved). Returns the area and `(x_u x x_v)_z`.
fn add_lattice_point<T: Scalar>(
    k: &mut [T; LATTICE_PACKED],
    g: &mut [T; 12],
    x: &[Vec3<T>; 12],
    w: &[T; 24],
    wq: T,
    mu: T,
) -> Option<(T, T)> {
    let mut xu = [T::ZERO; 3];
    let mut xv = [T::ZERO; 3];
    for i in 0..12 {
        let (pu, pv) = (w[2 * i], w[2 * i + 1]);
        for d in 0..3 {
            xu[d] += pu * x[i][d];
            xv[d] += pv * x[i][d];
        }
    }
    let geo = point_geometry(xu, xv, wq)?;
    let (a, b, c) = geo.inv;
    let weight = hessian_weight(geo.nz2, mu);
    let mut h = [[T::ZERO; 2]; 12];
    for i in 0..12 {
        let (pu, pv) = (w[2 * i], w[2 * i + 1]);
        let ga = [a * pu + b * pv, b * pu + c * pv];
        g[i] += ga[0] * geo.zu + ga[1] * geo.zv;
        h[i] = [weight * ga[0], weight * ga[1]];
    }
    // Row `j` of the packed triangle, its `j + 1` entries, follows row `j - 1`.
    let mut entries = k.iter_mut();
    for j in 0..12 {
        let (pu, pv) = (w[2 * j], w[2 * j + 1]);
        for (hi, kij) in h[..=j].iter().zip(entries.by_ref()) {
            *kij += hi[0] * pu + hi[1] * pv;
        }
    }
    Some((geo.area, geo.cz))
}

/// Folds a lattice face's element over its 12 lattice points onto the control vertices
/// its phantoms are made of (`H = P^T K P`, `g = P^T g` for the lattice's terms `P`),
/// into `el`.
fn fold_lattice<T: Scalar>(
    el: &mut Element<T>,
    st: &[LatticePoint; 12],
    k: &[T; LATTICE_PACKED],
    g: &[T; 12],
    pos: &[Vec3<T>],
) -> Result<(), HeightError> {
    el.clear();
    let mut terms = [[(0u8, 0i8); 3]; 12];
    let mut count = [0usize; 12];
    for i in 0..12 {
        let mut err = None;
        let (ts, n) = (&mut terms[i], &mut count[i]);
        st[i].for_each_term(|v, c| match el.local(v, pos) {
            Ok(Some(l)) => match ts.get_mut(*n) {
                Some(t) => {
                    *t = (l as u8, c);
                    *n += 1;
                }
                None => err = Some(HeightError::Internal),
            },
            Ok(None) => err = Some(HeightError::Eval(EvalError::RegionOverflow)),
            Err(e) => err = Some(e),
        });
        if let Some(e) = err {
            return Err(e);
        }
    }
    // A lattice point has at most three terms (the `get_mut` above): the `min`s only
    // spare the checks.
    let terms_of = |i: usize| &terms[i][..count[i].min(3)];
    for i in 0..12 {
        for &(a, ca) in terms_of(i) {
            let ga = at_mut(&mut el.g, a as usize)?;
            if ca > 0 {
                *ga += g[i];
            } else {
                *ga -= g[i];
            }
        }
        for j in 0..12 {
            let kij = at(k, if i <= j { packed(i, j) } else { packed(j, i) })?;
            for &(a, ca) in terms_of(i) {
                for &(b, cb) in terms_of(j) {
                    if a <= b {
                        let hab = at_mut(&mut el.h, packed(a as usize, b as usize))?;
                        if ca == cb {
                            *hab += kij;
                        } else {
                            *hab -= kij;
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// Adds one quadrature point to the element: entries `local` (element-local vertices)
/// with weights `w` (`phi_u, phi_v`, one per entry). Returns the point's area and
/// `(x_u x x_v)_z`, `Some(None)` where the metric degenerates, `None` where an entry's
/// vertex is not in the element (a corrupt class table).
fn add_point<T: Scalar>(
    el: &mut Element<T>,
    local: &[u8],
    w: &[[T; 2]],
    wq: T,
    mu: T,
) -> Option<Option<(T, T)>> {
    if local.len() > ELEMENT_VERTICES {
        return None;
    }
    // A class point has a weight per entry.
    let w = w.get(..local.len())?;
    let (xu, xv) = tangents(&el.x, local, w)?;
    let Some(g) = point_geometry(xu, xv, wq) else {
        return Some(None);
    };
    let weight = hessian_weight(g.nz2, mu);
    let (a, b, c) = g.inv;
    // At most ELEMENT_VERTICES entries (checked above): `ga` holds one per entry.
    let mut ga = [[T::ZERO; 2]; ELEMENT_VERTICES];
    for ((&l, we), gae) in local.iter().zip(w).zip(ga.iter_mut()) {
        let (pu, pv) = (we[0], we[1]);
        *gae = [a * pu + b * pv, b * pu + c * pv];
        *el.g.get_mut(l as usize)? += gae[0] * g.zu + gae[1] * g.zv;
    }
    // The entries from the outer loop's on, its own included.
    let mut from_e = local.iter().zip(w);
    for (&le, gae) in local.iter().zip(&ga) {
        let h = [weight * gae[0], weight * gae[1]];
        for (&lk, wk) in from_e.clone() {
            let x = h[0] * wk[0] + h[1] * wk[1];
            let (lo, hi) = if le <= lk { (le, lk) } else { (lk, le) };
            *el.h.get_mut(packed(lo as usize, hi as usize))? += x;
        }
        from_e.next();
    }
    Some(Some((g.area, g.cz)))
}

/// The limit point of a box-spline face from its lattice stencil and the basis at the
/// point (`b`, as [`boxspline::basis`] gives it), as [`evaluate`] sums it.
fn lattice_point<T: Scalar>(
    pos: &[Vec3<T>],
    st: &[LatticePoint; 12],
    b: &[[T; 6]; 12],
) -> Result<LimitPoint<T>, HeightError> {
    let first = st.iter().find(|p| !p.is_phantom()).map_or(st[4].a, |p| p.a);
    let origin = position(pos, first)?;
    let mut acc = [[T::ZERO; 3]; 6];
    for (i, p) in st.iter().enumerate() {
        let x = relative(pos, p, origin)?;
        for k in 0..6 {
            for d in 0..3 {
                acc[k][d] += b[i][k] * x[d];
            }
        }
    }
    for d in 0..3 {
        acc[0][d] += origin[d];
    }
    Ok(LimitPoint::from_rows(acc, false))
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::classes::{ClassBuilder, ClassCounts, ClassStorage, WEIGHTS};
    use crate::grid::grid;
    use crate::mesh::TagOptions;
    use crate::tables::StencilWorkspace;
    use crate::vertex_limit;
    use std::boxed::Box;
    use std::vec;
    use std::vec::Vec;

    const RIGHT: f64 = core::f64::consts::FRAC_PI_2;

    /// Owned class storage, sized by the bound of one mesh.
    struct Classes<T> {
        hashes: Vec<u64>,
        key_offsets: Vec<u32>,
        keys: Vec<u8>,
        point_offsets: Vec<u32>,
        point_weights: Vec<T>,
        entry_offsets: Vec<u32>,
        entry_local: Vec<u8>,
        entry_weights: Vec<[T; WEIGHTS]>,
    }

    impl<T: Scalar> Classes<T> {
        fn of(mesh: &ControlMesh<'_, T, u16>, q: QuadratureOptions) -> Self {
            let c = ClassCounts::bound(mesh, q).unwrap();
            let mut s = Classes {
                hashes: vec![0; c.classes],
                key_offsets: vec![0; c.classes + 1],
                keys: vec![0; c.key_bytes],
                point_offsets: vec![0; c.classes + 1],
                point_weights: vec![T::ZERO; c.points],
                entry_offsets: vec![0; c.points + 1],
                entry_local: vec![0; c.entries],
                entry_weights: vec![[T::ZERO; WEIGHTS]; c.entries],
            };
            let mut ws = Box::new(StencilWorkspace::<T>::new());
            let mut b = ClassBuilder::new(s.storage(), q);
            b.add_mesh(mesh, &mut ws).unwrap();
            let n = b.counts();
            s.hashes.truncate(n.classes);
            s.key_offsets.truncate(n.classes + 1);
            s.keys.truncate(n.key_bytes);
            s.point_offsets.truncate(n.classes + 1);
            s.point_weights.truncate(n.points);
            s.entry_offsets.truncate(n.points + 1);
            s.entry_local.truncate(n.entries);
            s.entry_weights.truncate(n.entries);
            s
        }
        fn storage(&mut self) -> ClassStorage<'_, T> {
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
        fn table(&self, grading: u8) -> StencilClasses<'_, T> {
            StencilClasses::from_parts(
                &self.hashes,
                &self.key_offsets,
                &self.keys,
                grading,
                &self.point_offsets,
                &self.point_weights,
                &self.entry_offsets,
                &self.entry_local,
                &self.entry_weights,
            )
        }
    }

    /// An `m x n` panel over `[0, w] x [0, d]` with boundary heights `z(x, y)` at the
    /// boundary control points (interior: the Coons patch, then `bump` added), right
    /// angles at the corners; calls `f` with the mesh and its classes.
    fn panel<T: Scalar, R>(
        m: usize,
        n: usize,
        z: impl Fn(f64, f64) -> f64,
        bump: impl Fn(f64, f64) -> f64,
        f: impl FnOnce(&mut ControlMesh<'_, T, u16>, &StencilClasses<'_, T>) -> R,
    ) -> R {
        panel_with(
            m,
            n,
            [0.0, 1.0],
            z,
            bump,
            None,
            QuadratureOptions::default(),
            f,
        )
    }

    /// [`panel`] over `[lo, hi]^2`, with the corners' sector angles measured on the
    /// boundary polygon (the angle between the boundary's tangents there) if `measured`,
    /// and a grading.
    #[allow(clippy::too_many_arguments)]
    fn panel_with<T: Scalar, R>(
        m: usize,
        n: usize,
        [lo, hi]: [f64; 2],
        z: impl Fn(f64, f64) -> f64,
        bump: impl Fn(f64, f64) -> f64,
        measured: Option<()>,
        q: QuadratureOptions,
        f: impl FnOnce(&mut ControlMesh<'_, T, u16>, &StencilClasses<'_, T>) -> R,
    ) -> R {
        let g = Grid::new(m, n);
        let boundary: Vec<[T; 3]> = (0..g.boundary_points())
            .map(|k| {
                let (i, j) = g.boundary_coordinates(k);
                let (x, y) = (i as f64 / m as f64, j as f64 / n as f64);
                let (x, y) = (lo + (hi - lo) * x, lo + (hi - lo) * y);
                [x, y, z(x, y)].map(T::from_f64)
            })
            .collect();
        let mut p = vec![[T::ZERO; 3]; g.vertices()];
        let mut faces = vec![[0u16; 3]; g.faces()];
        grid(g, &boundary, &mut p, &mut faces).unwrap();
        for j in 1..n {
            for i in 1..m {
                let (x, y) = (i as f64 / m as f64, j as f64 / n as f64);
                let (x, y) = (lo + (hi - lo) * x, lo + (hi - lo) * y);
                p[g.vertex(i, j) as usize][2] += T::from_f64(bump(x, y));
            }
        }
        let l = g.mesh_layout();
        let (mut w, mut b, mut s) = (
            vec![0u16; l.words()],
            vec![0; l.bytes()],
            vec![T::ZERO; l.scalars()],
        );
        let corners = g.corners();
        let angle = |k: usize| {
            if measured.is_none() {
                return RIGHT;
            }
            let c = boundary[k].map(|x| x.to_f64());
            let nb = boundary.len();
            let (a, b) = (boundary[(k + 1) % nb], boundary[(k + nb - 1) % nb]);
            let (a, b) = (a.map(|x| x.to_f64()), b.map(|x| x.to_f64()));
            let (e1, e2) = (crate::scalar::sub(a, c), crate::scalar::sub(b, c));
            libm::acos(dot(e1, e2) / (norm(e1) * norm(e2)))
        };
        let at = [0, m, m + n, 2 * m + n];
        let angles = [0, 1, 2, 3].map(|i| (corners[i], angle(at[i])));
        let tags = TagOptions {
            corners: &corners,
            corner_angles: &angles,
            ..Default::default()
        };
        let mut mesh = ControlMesh::new(&mut p, &faces, &mut w, &mut b, &mut s, &tags).unwrap();
        let classes = Classes::of(&mesh, q);
        let table = classes.table(q.grading);
        f(&mut mesh, &table)
    }

    /// Owned arenas for a layout.
    fn arenas<T: Scalar>(l: HeightLayout) -> (Vec<u16>, Vec<u32>, Vec<T>) {
        (
            vec![0; l.indices()],
            vec![0; l.offsets()],
            vec![T::ZERO; l.scalars()],
        )
    }

    /// Solves; returns the steps' largest changes.
    fn solve<T: Scalar>(
        mesh: &mut ControlMesh<'_, T, u16>,
        classes: &StencilClasses<'_, T>,
        opts: HeightOptions,
    ) -> Result<Vec<HeightStep<T>>, HeightError> {
        let l = HeightLayout::new(mesh)?;
        let (mut a, mut b, mut c) = arenas::<T>(l);
        let storage = HeightStorage {
            indices: &mut a,
            offsets: &mut b,
            scalars: &mut c,
        };
        let mut flow = HeightFlow::new(mesh.reborrow(), classes, opts, storage)?;
        let mut steps = vec![];
        for _ in 0..opts.max_steps {
            let r = flow.step()?;
            steps.push(r);
            if flow.converged() {
                return Ok(steps);
            }
        }
        Err(HeightError::NoDescent { step: flow.steps() })
    }

    fn roof(x: f64, y: f64) -> f64 {
        // The firmware's roof: corners 0, 0.25, 0, 0.25 bilinear, edges sagging 0.05.
        let bil = 0.25 * (x + y - 2.0 * x * y);
        let on_x = y == 0.0 || y == 1.0;
        let on_y = x == 0.0 || x == 1.0;
        let sx = if on_x && !on_y {
            0.2 * x * (1.0 - x)
        } else {
            0.0
        };
        let sy = if on_y && !on_x {
            0.2 * y * (1.0 - y)
        } else {
            0.0
        };
        bil - sx - sy
    }

    #[test]
    fn the_grid_layout_is_what_the_mesh_counts() {
        for m in 2..=9 {
            for n in 2..=9 {
                let counted = panel::<f64, _>(
                    m,
                    n,
                    roof,
                    |_, _| 0.0,
                    |mesh, _| HeightLayout::new(mesh).unwrap(),
                );
                assert_eq!(counted, HeightLayout::of_grid(Grid::new(m, n)), "{m} x {n}");
            }
        }
        let l = HeightLayout::of_grid(Grid::new(16, 16));
        assert_eq!((l.vertices, l.unknowns), (289, 225));
    }

    #[test]
    fn a_plane_is_recovered_to_the_corner_quadrature() {
        // The patch test: the minimal graph over a planar boundary is the plane, but for
        // the quadrature's error on the sub-triangles at the corners (6.4e-6 at every
        // grading with `for_each_point`, which integrates the faces around a corner's
        // interior spoke whole; 4e-7 split).
        let plane = |x: f64, y: f64| 0.3 * x - 0.2 * y + 0.1;
        let mut errors = vec![];
        for grading in [2, 4] {
            let q = QuadratureOptions { grading };
            let bump = |x: f64, y: f64| 0.2 * (x * y).sin();
            let err =
                panel_with::<f64, _>(6, 5, [0.0, 1.0], plane, bump, None, q, |mesh, classes| {
                    let opts = HeightOptions {
                        quadrature: q,
                        tol: 1e-10,
                        ..Default::default()
                    };
                    let steps = solve(mesh, classes, opts).unwrap();
                    assert!(steps.len() <= 6, "{} steps", steps.len());
                    mesh.positions()
                        .iter()
                        .map(|p| (p[2] - plane(p[0], p[1])).abs())
                        .fold(0.0, f64::max)
                });
            errors.push(err);
        }
        assert!(errors.iter().all(|&e| e < 5e-7), "{errors:?}");
    }

    #[test]
    fn gradient_and_hessian_are_the_area_s_derivatives() {
        panel::<f64, _>(
            5,
            5,
            roof,
            |x, y| 0.1 * (3.0 * x).sin() * y,
            |mesh, classes| {
                let l = HeightLayout::new(mesh).unwrap();
                let (mut a, mut b, mut c) = arenas::<f64>(l);
                let storage = HeightStorage {
                    indices: &mut a,
                    offsets: &mut b,
                    scalars: &mut c,
                };
                let mut flow =
                    HeightFlow::new(mesh.reborrow(), classes, HeightOptions::default(), storage)
                        .unwrap();
                let free: Vec<usize> = (0..l.vertices)
                    .filter(|&v| flow.unknown_of[v] != u16::MAX)
                    .collect();
                let area = |flow: &mut HeightFlow<'_, '_, '_, f64, u16>| flow.assemble().unwrap();
                area(&mut flow);
                let g0: Vec<f64> = flow.grad.to_vec();
                let h = 1e-5;
                for (i, &v) in free.iter().enumerate().step_by(3) {
                    flow.mesh.positions_mut()[v][2] += h;
                    let ap = area(&mut flow);
                    let gp: Vec<f64> = flow.grad.to_vec();
                    flow.mesh.positions_mut()[v][2] -= 2.0 * h;
                    let am = area(&mut flow);
                    let gm: Vec<f64> = flow.grad.to_vec();
                    flow.mesh.positions_mut()[v][2] += h;
                    let fd = (ap - am) / (2.0 * h);
                    assert!((fd - g0[i]).abs() < 1e-8, "g[{i}]: {fd} vs {}", g0[i]);
                    area(&mut flow);
                    let matrix =
                        SymmetricMatrix::new(flow.offsets, flow.cols, flow.diag, flow.upper);
                    for j in 0..free.len() {
                        let fd = (gp[j] - gm[j]) / (2.0 * h);
                        let hij = matrix.value(i, j);
                        assert!((fd - hij).abs() < 1e-7, "H[{i}][{j}]: {fd} vs {hij}");
                    }
                }
            },
        );
    }

    #[test]
    fn the_roof_converges_quadratically_and_f32_reaches_f64() {
        let z64 = panel::<f64, _>(
            16,
            16,
            roof,
            |_, _| 0.0,
            |mesh, classes| {
                let steps = solve(mesh, classes, HeightOptions::default()).unwrap();
                let c: Vec<f64> = steps.iter().map(|s| s.max_change).collect();
                assert!(c.len() <= 4, "{c:?}");
                // Quadratic: each change about the square of the one before (over the size).
                for k in 1..c.len() - 1 {
                    assert!(c[k] < 4.0 * c[k - 1] * c[k - 1] + 1e-12, "{c:?}");
                }
                assert!(steps.iter().all(|s| !s.halved));
                mesh.positions().iter().map(|p| p[2]).collect::<Vec<f64>>()
            },
        );
        let z32 = panel::<f32, _>(
            16,
            16,
            roof,
            |_, _| 0.0,
            |mesh, classes| {
                solve(mesh, classes, HeightOptions::default()).unwrap();
                mesh.positions()
                    .iter()
                    .map(|p| p[2] as f64)
                    .collect::<Vec<f64>>()
            },
        );
        let d = z64
            .iter()
            .zip(&z32)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(d < 2e-6, "f32 {d:e} from f64");
    }

    #[test]
    fn scherk_s_surface_is_approached_as_the_grid_refines() {
        // z = ln(cos y / cos x) over [-a, a]^2, a = 1: boundary control points fitted so
        // the limit interpolates the exact boundary at the control vertices.
        let a = 1.0;
        let scherk = move |x: f64, y: f64| (libm::cos(y) / libm::cos(x)).ln();
        let mut errors = vec![];
        for m in [4, 8, 16, 32] {
            let g = Grid::new(m, m);
            let pts: Vec<[f64; 3]> = (0..g.boundary_points())
                .map(|k| {
                    let (i, j) = g.boundary_coordinates(k);
                    let (x, y) = (
                        a * (2.0 * i as f64 / m as f64 - 1.0),
                        a * (2.0 * j as f64 / m as f64 - 1.0),
                    );
                    [x, y, scherk(x, y)]
                })
                .collect();
            let corners: Vec<u32> = (0..4).map(|c| (c * m) as u32).collect();
            let mut ctrl = vec![[0.0; 3]; pts.len()];
            let mut work = vec![0.0; crate::fit::work_len(pts.len())];
            crate::fit::fit_loop(&pts, &corners, &mut ctrl, &mut work).unwrap();
            let at = |x: f64, y: f64| {
                // The fitted control point nearest (x, y) on the boundary.
                let k = (0..pts.len())
                    .min_by(|&p, &q| {
                        let d = |i: usize| (pts[i][0] - x).abs() + (pts[i][1] - y).abs();
                        d(p).partial_cmp(&d(q)).unwrap()
                    })
                    .unwrap();
                ctrl[k][2]
            };
            let err = panel_with::<f64, _>(
                m,
                m,
                [-a, a],
                at,
                |_, _| 0.0,
                Some(()),
                QuadratureOptions::default(),
                |mesh, classes| {
                    solve(
                        mesh,
                        classes,
                        HeightOptions {
                            tol: 1e-10,
                            ..Default::default()
                        },
                    )
                    .unwrap();
                    // Worst over all interior control vertices' limit points, and over
                    // those in the middle quarter of the square.
                    let (mut worst, mut inner): (f64, f64) = (0.0, 0.0);
                    for v in 0..mesh.vertex_count() as u32 {
                        if mesh.is_boundary_vertex(v) {
                            continue;
                        }
                        let (p, _) = vertex_limit(mesh, v).unwrap();
                        let e = (p[2] - scherk(p[0], p[1])).abs();
                        worst = worst.max(e);
                        if p[0].abs() < 0.5 && p[1].abs() < 0.5 {
                            inner = inner.max(e);
                        }
                    }
                    (worst, inner)
                },
            );
            errors.push(err);
        }
        // Measured: worst 3.6e-3, 1.4e-3, 4.2e-4, 1.7e-4 (next to the corners, where the
        // corner rules' limit has no quadratic precision); middle 1.2e-3, 9.2e-5, 8.3e-6
        // from m = 8 on (about h^3.6).
        for k in 1..errors.len() {
            assert!(errors[k].0 < errors[k - 1].0 / 2.0, "{errors:?}");
        }
        for k in 2..errors.len() {
            assert!(errors[k].1 < errors[k - 1].1 / 8.0, "{errors:?}");
        }
        assert!(errors[3].0 < 2e-4, "{errors:?}");
    }

    #[test]
    fn a_far_start_halves_steps_and_still_converges() {
        // The interior lifted 0.2 off the roof's Coons patch, as the old flow's start:
        // steep walls at the boundary make n_z small there, so the full Newton step
        // overshoots (to heights of 1.2, then 32, without the Armijo test).
        panel::<f64, _>(
            16,
            16,
            roof,
            |_, _| 0.2,
            |mesh, classes| {
                let steps = solve(mesh, classes, HeightOptions::default()).unwrap();
                assert!(steps.iter().any(|s| s.halved), "{steps:?}");
                assert!(steps.len() < 30, "{}", steps.len());
                // The same surface as from the Coons patch.
                let z: Vec<f64> = mesh.positions().iter().map(|p| p[2]).collect();
                let z0 = panel::<f64, _>(
                    16,
                    16,
                    roof,
                    |_, _| 0.0,
                    |mesh, classes| {
                        solve(mesh, classes, HeightOptions::default()).unwrap();
                        mesh.positions().iter().map(|p| p[2]).collect::<Vec<f64>>()
                    },
                );
                let d = z
                    .iter()
                    .zip(&z0)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(d < 1e-9, "{d:e}");
            },
        );
    }

    #[test]
    fn a_steep_saddle_takes_laplace_beltrami_steps_then_newton_s() {
        // Corners at heights 0 and 10 on a unit panel: Newton's first step overshoots by
        // far (n_z^2 is small on the steep walls), is taken back, and the solve goes on
        // with Laplace-Beltrami steps blended back toward Newton's.
        // (Halving the Newton step instead took 29 steps here.)
        let steep = |x: f64, y: f64| {
            let sag = |s: f64| 12.0 * s * (1.0 - s);
            let edge = if y == 0.0 || y == 1.0 { sag(x) } else { sag(y) };
            10.0 * (x + y - 2.0 * x * y) - edge
        };
        let z64 = panel::<f64, _>(
            16,
            16,
            steep,
            |_, _| 0.0,
            |mesh, classes| {
                let steps = solve(mesh, classes, HeightOptions::default()).unwrap();
                assert!(steps.iter().any(|s| s.halved), "{steps:?}");
                assert!(steps.len() <= 16, "{} steps", steps.len());
                mesh.positions().iter().map(|p| p[2]).collect::<Vec<f64>>()
            },
        );
        let z32 = panel::<f32, _>(
            16,
            16,
            steep,
            |_, _| 0.0,
            |mesh, classes| {
                solve(mesh, classes, HeightOptions::default()).unwrap();
                mesh.positions()
                    .iter()
                    .map(|p| p[2] as f64)
                    .collect::<Vec<f64>>()
            },
        );
        let d = z64
            .iter()
            .zip(&z32)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-4, "f32 {d:e} from f64 (heights up to 10)");
    }

    #[test]
    fn errors_are_values() {
        panel::<f64, _>(
            4,
            4,
            roof,
            |_, _| 0.0,
            |mesh, classes| {
                let l = HeightLayout::new(mesh).unwrap();
                let (mut a, mut b, mut c) = arenas::<f64>(l);
                let storage = HeightStorage {
                    indices: &mut a,
                    offsets: &mut b,
                    scalars: &mut c[1..],
                };
                assert!(matches!(
                    HeightFlow::new(mesh.reborrow(), classes, HeightOptions::default(), storage),
                    Err(HeightError::Capacity {
                        buffer: Buffer::Scalars,
                        ..
                    })
                ));
                let storage = HeightStorage {
                    indices: &mut a[..l.indices() - 1],
                    offsets: &mut b,
                    scalars: &mut c,
                };
                assert!(matches!(
                    HeightFlow::new(mesh.reborrow(), classes, HeightOptions::default(), storage),
                    Err(HeightError::Capacity {
                        buffer: Buffer::Indices,
                        ..
                    })
                ));
                let storage = HeightStorage {
                    indices: &mut a,
                    offsets: &mut b,
                    scalars: &mut c,
                };
                let opts = HeightOptions {
                    quadrature: QuadratureOptions { grading: 1 },
                    ..Default::default()
                };
                assert!(matches!(
                    HeightFlow::new(mesh.reborrow(), classes, opts, storage),
                    Err(HeightError::GradingMismatch)
                ));
                // A table without this panel's corners.
                let empty =
                    StencilClasses::<f64>::from_parts(&[], &[0], &[], 2, &[0], &[], &[0], &[], &[]);
                let storage = HeightStorage {
                    indices: &mut a,
                    offsets: &mut b,
                    scalars: &mut c,
                };
                let mut flow =
                    HeightFlow::new(mesh.reborrow(), &empty, HeightOptions::default(), storage)
                        .unwrap();
                assert!(matches!(
                    flow.step(),
                    Err(HeightError::Classes(ClassError::Missing { .. }))
                ));
                // A table whose entries name vertices outside their regions, and one
                // whose offsets run past its entries: errors, not panics.
                let q = QuadratureOptions::default();
                let mut bad = Classes::of(mesh, q);
                for l in bad.entry_local.iter_mut() {
                    *l = 200;
                }
                let mut short = Classes::of(mesh, q);
                short.entry_local.truncate(1);
                short.entry_weights.truncate(1);
                for table in [bad.table(q.grading), short.table(q.grading)] {
                    let storage = HeightStorage {
                        indices: &mut a,
                        offsets: &mut b,
                        scalars: &mut c,
                    };
                    let mut flow =
                        HeightFlow::new(mesh.reborrow(), &table, HeightOptions::default(), storage)
                            .unwrap();
                    assert!(matches!(
                        flow.step(),
                        Err(HeightError::Classes(ClassError::Corrupt { .. }))
                    ));
                    assert!(matches!(
                        flow.measures(),
                        Err(HeightError::Classes(ClassError::Corrupt { .. }))
                    ));
                }
            },
        );
    }
}
