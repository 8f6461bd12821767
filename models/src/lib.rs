//! # soapfilm-models
//!
//! From boundaries to the control meshes the flow starts from, on the host: the first
//! steps of the data flow (boundary -> control mesh), shared by the `soapfilm` binary, the
//! integration tests and the benchmarks.
//!
//! | module | owns |
//! |---|---|
//! | [`on_curve`] | boundaries given as points on the curve: the B-spline control points whose limit passes through them |
//! | [`initial`] | initial control meshes: a user's mesh as given, or a disk or annulus spanning boundary loops, corners at kinks |
//! | [`resample`] | exact refinement of boundary control polygons: `k` times the points, the same limit curve |
//! | `region` | folds of a region's initial mesh (the solver's grid of limit points), and the smoothing that opens them |
//! | [`paper`] | the paper's nine models (Pan & Xu 2011, Table 4.1), the analytic ones with their exact surfaces |

pub mod initial;
pub mod on_curve;
pub mod paper;
mod region;
pub mod resample;

pub use paper::{model, Exact, Model};
