//! The plain C structs of the interface: a job and its options going in; the progress,
//! the summary and limit points coming out.
#![forbid(unsafe_code)]
#![allow(non_camel_case_types)]

/// How a solve runs. `soapfilm_options_default` gives values that suit roof panels and
/// moulds, in f32 and in f64.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct soapfilm_options {
    /// Stop after a Newton step that moves no control height by more than this times the
    /// boundary's size (the diagonal of its bounding box); Newton's error after it is
    /// about its square. Finite, positive. Default `1e-5`.
    pub tolerance: f64,
    /// Steps allowed before `SOAPFILM_ERROR_NOT_CONVERGED`; at least 1. Default 60.
    pub max_steps: u32,
    /// Conjugate gradients stop at this residual relative to the gradient; in `(0, 1)`.
    /// Default `1e-4`.
    pub cg_tolerance: f64,
    /// Conjugate-gradient iterations allowed per step; at least 1. Default 1000.
    pub cg_max_iterations: u32,
}

/// A panel job in f32: a closed loop of boundary control points with four corners, and
/// how finely to solve it.
///
/// The loop is the control polygon of the panel's boundary curve: each side, corner to
/// corner, is a cubic B-spline through its end corners. Opposite sides need the same
/// number of segments, `m` and `n`: the control mesh is then the `m x n` grid, refined
/// `level` times (each level doubles `m` and `n`; the boundary curve stays the same). The
/// solved surface is the minimal surface spanning the curve as a graph over the `xy`
/// plane, so the loop must project one-to-one onto a convex outline.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct soapfilm_job_f32 {
    /// `3 * point_count` coordinates, `x y z` for each point in loop order (either
    /// orientation). Read during the size query and `init` only.
    pub points: *const f32,
    /// Points in the loop: at least 8.
    pub point_count: u32,
    /// Indices of the four corners in loop order (the loop may start anywhere): corner
    /// 0 becomes grid vertex `(0, 0)`, the side from corner 0 to corner 1 the grid's
    /// first side (`m` segments), from corner 1 to corner 2 its second (`n`).
    pub corners: [u32; 4],
    /// Refinements of the grid, 0 to 6.
    pub level: u32,
    /// How the solve runs.
    pub options: soapfilm_options,
}

/// A panel job in f64 (as `soapfilm_job_f32`, the points in `double`).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct soapfilm_job_f64 {
    /// `3 * point_count` coordinates, `x y z` for each point in loop order.
    pub points: *const f64,
    /// Points in the loop: at least 8.
    pub point_count: u32,
    /// Indices of the four corners in loop order.
    pub corners: [u32; 4],
    /// Refinements of the grid, 0 to 6.
    pub level: u32,
    /// How the solve runs.
    pub options: soapfilm_options,
}

/// The phases of a solve, in order (`soapfilm_progress.phase`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum soapfilm_phase {
    /// Validating, linking and tagging the control mesh.
    SOAPFILM_PHASE_MESH = 0,
    /// Building the sparsity pattern of the Newton system.
    SOAPFILM_PHASE_PATTERN = 1,
    /// Newton steps.
    SOAPFILM_PHASE_SOLVE = 2,
    /// Area and curvature of the solved surface.
    SOAPFILM_PHASE_MEASURES = 3,
    /// Solved and measured: results can be read.
    SOAPFILM_PHASE_DONE = 4,
    /// Stopped by an error; `step` returns it again.
    SOAPFILM_PHASE_FAILED = 5,
}

/// Where a solve stands.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct soapfilm_progress {
    /// One of `soapfilm_phase`.
    pub phase: u32,
    /// Newton steps taken so far.
    pub steps: u32,
    /// Calls of `step` so far.
    pub calls: u64,
}

/// A solved panel (values of either scalar type, as `double`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct soapfilm_summary {
    /// Segments along the grid's first side (after refinement).
    pub grid_m: u32,
    /// Segments along the grid's second side.
    pub grid_n: u32,
    /// Control points: `(grid_m + 1) * (grid_n + 1)`.
    pub control_points: u32,
    /// Triangles of the control mesh: `2 * grid_m * grid_n`.
    pub faces: u32,
    /// Newton steps taken.
    pub steps: u32,
    /// Area of the limit surface.
    pub area: f64,
    /// Largest `|H|` (mean curvature) at seven points of every face.
    pub max_abs_h: f64,
    /// The same at points at least 5% of the boundary's size away from every fixed
    /// (boundary) control point.
    pub max_abs_h_interior: f64,
    /// FNV-1a hash of the bits of the control points (each coordinate as a
    /// little-endian `double`, in control-point order): equal on every platform for the
    /// same job.
    pub positions_hash: u64,
    /// Calls of `step` the solve took.
    pub calls: u64,
}

/// A point of the f32 limit surface.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct soapfilm_limit_f32 {
    /// Position.
    pub position: [f32; 3],
    /// Unit normal (the face's orientation).
    pub normal: [f32; 3],
    /// Mean curvature, `(k1 + k2) / 2`; NaN where `singular`.
    pub mean_curvature: f32,
    /// 1 at a panel corner, where the parametrization is singular (the normal is
    /// exact, the curvature not defined), else 0.
    pub singular: u32,
}

/// A point of the f64 limit surface.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct soapfilm_limit_f64 {
    /// Position.
    pub position: [f64; 3],
    /// Unit normal (the face's orientation).
    pub normal: [f64; 3],
    /// Mean curvature, `(k1 + k2) / 2`; NaN where `singular`.
    pub mean_curvature: f64,
    /// 1 at a panel corner, where the parametrization is singular, else 0.
    pub singular: u32,
}
