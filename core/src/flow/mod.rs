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
//!
//! ## Parts, in the order data flows through them
//!
//! | part | owns |
//! |---|---|
//! | `layout` | [`FlowLayout`]: the arenas' sizes; [`Flow::new`] carving and filling them |
//! | `sharing` | the stencils of a face, the regular block, the classes of the other faces |
//! | `pattern` | the matrix rows' columns (CSR): control points whose bases overlap |
//! | `assembly` | `M` and `L` on the limit surface, face by face through dense elements |
//! | `solve` | [`Flow::step`]: right-hand side, conjugate gradients, Anderson, convergence |
//! | `measures` | [`Flow::measures`]: area, mean curvature, distance from the fixed points |

mod assembly;
#[cfg(test)]
mod fixtures;
mod layout;
mod measures;
mod pattern;
mod sharing;
mod solve;

pub use layout::{is_free, FlowLayout, LayoutError};
pub use measures::{
    MeasureError, Measures, INTERIOR_DISTANCE, PINCH_CURVATURE, PINCH_CURVATURE_INTERIOR,
};
pub use pattern::ROW_CAPACITY;
pub use solve::{StepError, StepReport, ANDERSON_STEP_LIMIT};

use crate::mesh::ControlMesh;
use crate::quadrature::QuadratureOptions;
use crate::scalar::Scalar;
use pattern::Pattern;
use sharing::{Classes, Regular};
use solve::Normals;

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

/// The defaults, the command line's too (`soapfilm` takes every flow default from here):
/// the steady-state iteration with Anderson acceleration over 3 steps, stopping at a
/// normal change of 1e-6 of the boundary's size for 2 steps in a row.
impl Default for FlowOptions {
    fn default() -> Self {
        FlowOptions {
            tau: None,
            tol: 1e-6,
            settle: 2,
            max_steps: 200,
            cg_tol: 1e-12,
            cg_max_iter: 5000,
            regularize: 0.0,
            normal_only: false,
            anderson: 3,
            quadrature: QuadratureOptions::default(),
        }
    }
}

/// The flow over a mesh and two caller arenas.
pub struct Flow<'m, 'a, 'b, T: Scalar> {
    mesh: &'m mut ControlMesh<'a, T>,
    layout: FlowLayout,
    opts: FlowOptions,
    /// Per control vertex, its unknown's number (its matrix row), or `NONE` if fixed.
    unknown_of: &'b mut [u32],
    regular: Regular<'b, T>,
    classes: Classes<'b, T>,
    pattern: Pattern<'b>,
    mass: &'b mut [T],
    stiff: &'b mut [T],
    old: &'b mut [T],
    rhs: &'b mut [T],
    cg: &'b mut [T],
    normals: Normals<'b, T>,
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
}
