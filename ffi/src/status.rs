//! The status codes of the C interface and their names, and how the core's errors map to
//! them: one code per kind of problem a caller can act on.
#![forbid(unsafe_code)]

use core::ffi::CStr;

use soapfilm_core::eval::EvalError;
use soapfilm_core::grid::GridError;
use soapfilm_core::height::HeightError;
use soapfilm_core::panel::PanelError;

/// What a call did. Zero and positive codes are successes, negative ones errors;
/// `soapfilm_status_name` names each, `soapfilm_status_message` explains it in one line.
#[allow(non_camel_case_types)]
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum soapfilm_status {
    /// The call did what it was asked.
    SOAPFILM_OK = 0,
    /// `step` did its share of work; the solve goes on in the next call.
    SOAPFILM_RUNNING = 1,
    /// The surface is solved and measured; its results can be read.
    SOAPFILM_CONVERGED = 2,
    /// A pointer argument is NULL.
    SOAPFILM_ERROR_NULL_POINTER = -1,
    /// The work buffer (or an output array) is smaller than the job needs.
    SOAPFILM_ERROR_BUFFER_TOO_SMALL = -2,
    /// A pointer is not aligned for its type, or the buffer not to the size query's
    /// alignment.
    SOAPFILM_ERROR_MISALIGNED = -3,
    /// A coordinate (or a parameter) is NaN or infinite.
    SOAPFILM_ERROR_NOT_FINITE = -4,
    /// The loop has fewer than 8 points, or a side fewer than 2 segments.
    SOAPFILM_ERROR_LOOP_TOO_SHORT = -5,
    /// A corner index is not below the loop's point count.
    SOAPFILM_ERROR_CORNER_OUT_OF_RANGE = -6,
    /// The corners are not four distinct points in the loop's order.
    SOAPFILM_ERROR_CORNERS_OUT_OF_ORDER = -7,
    /// Opposite sides have different numbers of segments.
    SOAPFILM_ERROR_SIDES_UNEQUAL = -8,
    /// A grid that is not square has a side of fewer than 4 segments (its corners'
    /// stencils are not in the library).
    SOAPFILM_ERROR_UNSUPPORTED_GRID = -9,
    /// The loop or the level makes a grid larger than the library indexes.
    SOAPFILM_ERROR_TOO_LARGE = -10,
    /// An option is out of range (tolerances must be positive and finite, the
    /// conjugate-gradient tolerance below 1, step and iteration limits at least 1).
    SOAPFILM_ERROR_BAD_OPTION = -11,
    /// The context was never initialized (or is of the other scalar type).
    SOAPFILM_ERROR_NOT_INITIALIZED = -12,
    /// The context's buffer was moved or copied after `init`.
    SOAPFILM_ERROR_MOVED = -13,
    /// A result was asked for before `step` returned `SOAPFILM_CONVERGED`.
    SOAPFILM_ERROR_NOT_SOLVED = -14,
    /// A face index or face parameter is out of range.
    SOAPFILM_ERROR_OUT_OF_RANGE = -15,
    /// No point of the surface lies over the given `(x, y)`.
    SOAPFILM_ERROR_NO_POINT = -16,
    /// The surface is not a graph over the `xy` plane: the loop does not project
    /// one-to-one onto a convex outline.
    SOAPFILM_ERROR_NOT_A_GRAPH = -17,
    /// The surface degenerated (no tangent plane somewhere).
    SOAPFILM_ERROR_DEGENERATE = -18,
    /// The solve did not converge within the options' steps.
    SOAPFILM_ERROR_NOT_CONVERGED = -19,
    /// The solve broke down numerically (a value became NaN or infinite, no descent).
    SOAPFILM_ERROR_SOLVE_FAILED = -20,
    /// An internal check failed (a bug: please report it with the job).
    SOAPFILM_ERROR_INTERNAL = -21,
}

use soapfilm_status::*;

/// Every code, in order of value from the largest.
pub(crate) const ALL: [soapfilm_status; 24] = [
    SOAPFILM_CONVERGED,
    SOAPFILM_RUNNING,
    SOAPFILM_OK,
    SOAPFILM_ERROR_NULL_POINTER,
    SOAPFILM_ERROR_BUFFER_TOO_SMALL,
    SOAPFILM_ERROR_MISALIGNED,
    SOAPFILM_ERROR_NOT_FINITE,
    SOAPFILM_ERROR_LOOP_TOO_SHORT,
    SOAPFILM_ERROR_CORNER_OUT_OF_RANGE,
    SOAPFILM_ERROR_CORNERS_OUT_OF_ORDER,
    SOAPFILM_ERROR_SIDES_UNEQUAL,
    SOAPFILM_ERROR_UNSUPPORTED_GRID,
    SOAPFILM_ERROR_TOO_LARGE,
    SOAPFILM_ERROR_BAD_OPTION,
    SOAPFILM_ERROR_NOT_INITIALIZED,
    SOAPFILM_ERROR_MOVED,
    SOAPFILM_ERROR_NOT_SOLVED,
    SOAPFILM_ERROR_OUT_OF_RANGE,
    SOAPFILM_ERROR_NO_POINT,
    SOAPFILM_ERROR_NOT_A_GRAPH,
    SOAPFILM_ERROR_DEGENERATE,
    SOAPFILM_ERROR_NOT_CONVERGED,
    SOAPFILM_ERROR_SOLVE_FAILED,
    SOAPFILM_ERROR_INTERNAL,
];

impl soapfilm_status {
    /// The code with value `code`, if there is one.
    pub fn from_code(code: i32) -> Option<Self> {
        ALL.iter().copied().find(|&s| s as i32 == code)
    }

    /// The code's name as the header spells it.
    pub fn name(self) -> &'static CStr {
        match self {
            SOAPFILM_OK => c"SOAPFILM_OK",
            SOAPFILM_RUNNING => c"SOAPFILM_RUNNING",
            SOAPFILM_CONVERGED => c"SOAPFILM_CONVERGED",
            SOAPFILM_ERROR_NULL_POINTER => c"SOAPFILM_ERROR_NULL_POINTER",
            SOAPFILM_ERROR_BUFFER_TOO_SMALL => c"SOAPFILM_ERROR_BUFFER_TOO_SMALL",
            SOAPFILM_ERROR_MISALIGNED => c"SOAPFILM_ERROR_MISALIGNED",
            SOAPFILM_ERROR_NOT_FINITE => c"SOAPFILM_ERROR_NOT_FINITE",
            SOAPFILM_ERROR_LOOP_TOO_SHORT => c"SOAPFILM_ERROR_LOOP_TOO_SHORT",
            SOAPFILM_ERROR_CORNER_OUT_OF_RANGE => c"SOAPFILM_ERROR_CORNER_OUT_OF_RANGE",
            SOAPFILM_ERROR_CORNERS_OUT_OF_ORDER => c"SOAPFILM_ERROR_CORNERS_OUT_OF_ORDER",
            SOAPFILM_ERROR_SIDES_UNEQUAL => c"SOAPFILM_ERROR_SIDES_UNEQUAL",
            SOAPFILM_ERROR_UNSUPPORTED_GRID => c"SOAPFILM_ERROR_UNSUPPORTED_GRID",
            SOAPFILM_ERROR_TOO_LARGE => c"SOAPFILM_ERROR_TOO_LARGE",
            SOAPFILM_ERROR_BAD_OPTION => c"SOAPFILM_ERROR_BAD_OPTION",
            SOAPFILM_ERROR_NOT_INITIALIZED => c"SOAPFILM_ERROR_NOT_INITIALIZED",
            SOAPFILM_ERROR_MOVED => c"SOAPFILM_ERROR_MOVED",
            SOAPFILM_ERROR_NOT_SOLVED => c"SOAPFILM_ERROR_NOT_SOLVED",
            SOAPFILM_ERROR_OUT_OF_RANGE => c"SOAPFILM_ERROR_OUT_OF_RANGE",
            SOAPFILM_ERROR_NO_POINT => c"SOAPFILM_ERROR_NO_POINT",
            SOAPFILM_ERROR_NOT_A_GRAPH => c"SOAPFILM_ERROR_NOT_A_GRAPH",
            SOAPFILM_ERROR_DEGENERATE => c"SOAPFILM_ERROR_DEGENERATE",
            SOAPFILM_ERROR_NOT_CONVERGED => c"SOAPFILM_ERROR_NOT_CONVERGED",
            SOAPFILM_ERROR_SOLVE_FAILED => c"SOAPFILM_ERROR_SOLVE_FAILED",
            SOAPFILM_ERROR_INTERNAL => c"SOAPFILM_ERROR_INTERNAL",
        }
    }

    /// One line on what the code means.
    pub fn message(self) -> &'static CStr {
        match self {
            SOAPFILM_OK => c"the call did what it was asked",
            SOAPFILM_RUNNING => c"solving: call step again",
            SOAPFILM_CONVERGED => c"solved and measured",
            SOAPFILM_ERROR_NULL_POINTER => c"a pointer argument is NULL",
            SOAPFILM_ERROR_BUFFER_TOO_SMALL => {
                c"the buffer is smaller than the job needs (ask the size query)"
            }
            SOAPFILM_ERROR_MISALIGNED => c"a pointer is not aligned for its type",
            SOAPFILM_ERROR_NOT_FINITE => c"a coordinate or parameter is NaN or infinite",
            SOAPFILM_ERROR_LOOP_TOO_SHORT => {
                c"the loop needs at least 8 points and 2 segments per side"
            }
            SOAPFILM_ERROR_CORNER_OUT_OF_RANGE => c"a corner index is not a point of the loop",
            SOAPFILM_ERROR_CORNERS_OUT_OF_ORDER => {
                c"the corners are not four distinct points in loop order"
            }
            SOAPFILM_ERROR_SIDES_UNEQUAL => c"opposite sides have different numbers of segments",
            SOAPFILM_ERROR_UNSUPPORTED_GRID => {
                c"a grid that is not square needs at least 4 segments per side"
            }
            SOAPFILM_ERROR_TOO_LARGE => c"the loop or level makes the grid too large",
            SOAPFILM_ERROR_BAD_OPTION => c"an option is out of range",
            SOAPFILM_ERROR_NOT_INITIALIZED => c"the context is not initialized (call init)",
            SOAPFILM_ERROR_MOVED => c"the context's buffer moved after init",
            SOAPFILM_ERROR_NOT_SOLVED => c"the surface is not solved yet (step until CONVERGED)",
            SOAPFILM_ERROR_OUT_OF_RANGE => c"a face index or face parameter is out of range",
            SOAPFILM_ERROR_NO_POINT => c"no point of the surface lies over (x, y)",
            SOAPFILM_ERROR_NOT_A_GRAPH => {
                c"the surface is not a graph over xy (the loop must project onto a convex outline)"
            }
            SOAPFILM_ERROR_DEGENERATE => c"the surface degenerated (no tangent plane)",
            SOAPFILM_ERROR_NOT_CONVERGED => c"the solve did not converge within max_steps",
            SOAPFILM_ERROR_SOLVE_FAILED => c"the solve broke down numerically",
            SOAPFILM_ERROR_INTERNAL => c"internal error (please report the job)",
        }
    }
}

/// The code of a failed panel job or query.
pub fn of_panel(e: PanelError) -> soapfilm_status {
    match e {
        PanelError::Grid(GridError::NonFinite { .. }) => SOAPFILM_ERROR_NOT_FINITE,
        PanelError::Grid(GridError::TooSmall) => SOAPFILM_ERROR_LOOP_TOO_SHORT,
        PanelError::Grid(GridError::TooLarge) => SOAPFILM_ERROR_TOO_LARGE,
        PanelError::Height(h) => match h {
            HeightError::NotAGraph { .. } => SOAPFILM_ERROR_NOT_A_GRAPH,
            HeightError::Collapsed { .. } => SOAPFILM_ERROR_DEGENERATE,
            HeightError::Solver(_) | HeightError::NonFinite | HeightError::NoDescent { .. } => {
                SOAPFILM_ERROR_SOLVE_FAILED
            }
            HeightError::Eval(e) => of_eval(e),
            _ => SOAPFILM_ERROR_INTERNAL,
        },
        PanelError::NotConverged { .. } => SOAPFILM_ERROR_NOT_CONVERGED,
        PanelError::Eval(e) => of_eval(e),
        PanelError::NoPoint => SOAPFILM_ERROR_NO_POINT,
        PanelError::Grid(_) | PanelError::Mesh(_) | PanelError::Capacity { .. } => {
            SOAPFILM_ERROR_INTERNAL
        }
    }
}

/// The code of a failed evaluation.
pub fn of_eval(e: EvalError) -> soapfilm_status {
    match e {
        EvalError::FaceOutOfRange { .. }
        | EvalError::PointOutsideFace
        | EvalError::VertexOutOfRange { .. } => SOAPFILM_ERROR_OUT_OF_RANGE,
        _ => SOAPFILM_ERROR_DEGENERATE,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_has_its_own_value_name_and_message() {
        for (i, a) in ALL.iter().enumerate() {
            assert_eq!(soapfilm_status::from_code(*a as i32), Some(*a));
            for b in &ALL[i + 1..] {
                assert!((*a as i32) > (*b as i32));
                assert_ne!(a.name(), b.name());
                assert_ne!(a.message(), b.message());
            }
            let name = a.name().to_str().unwrap();
            assert!(name.starts_with("SOAPFILM_"));
            assert_eq!(name.contains("ERROR"), (*a as i32) < 0, "{name}");
        }
        assert_eq!(soapfilm_status::from_code(3), None);
        assert_eq!(soapfilm_status::from_code(-22), None);
    }
}
