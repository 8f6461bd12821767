//! The `soapfilm` command's exit codes and the error classes behind them: every failure
//! is one line on stderr and a code that says whose problem it is (usage, input, solver).

use std::fmt;

/// Exit code: the command line itself is wrong (clap's own code for usage errors).
pub const USAGE: u8 = 2;
/// Exit code: an input file or an input value is wrong (missing, malformed, not a valid
/// mesh or boundary, too large).
pub const INPUT: u8 = 3;
/// Exit code: the flow failed on a valid input (a film that breaks, a surface that
/// pinched or collapsed, conjugate gradients not converging), or its result failed the
/// checks made before anything is written (a fold, a degenerate face, |H| blowing up).
pub const SOLVER: u8 = 4;
/// Exit code: anything else (an output file that cannot be written, an internal error).
pub const OTHER: u8 = 1;
/// Exit code: interrupted by SIGINT, SIGTERM or SIGHUP (128 + SIGINT's number, as
/// shells report an interrupted command); what was being written is removed.
pub const INTERRUPTED: i32 = 130;

/// On SIGINT, SIGTERM and SIGHUP: remove what is being written (a temporary, or the
/// files of an incomplete `.gltf` + `.bin` pair), say so in one line, exit with
/// [`INTERRUPTED`]. Files completed before the signal stay: each is whole.
pub fn on_interrupt_clean_up() {
    // If the handler cannot be installed the default action stays: the process dies
    // and may leave a temporary `.NAME.PID.tmp` beside an output.
    let _ = ctrlc::set_handler(|| {
        let writing = soapfilm_io::atomic::abandon_pending();
        eprintln!(
            "soapfilm: error: interrupted: the run was cut short{}",
            if writing {
                "; the file being written was removed"
            } else {
                ""
            }
        );
        std::process::exit(INTERRUPTED);
    });
}

/// Whose problem an error is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// The command line (an option value, an output path, a model name).
    Usage,
    /// The input (file, mesh, boundary, option value).
    Input,
    /// The solver, on a valid input.
    Solver,
}

/// An error with its class; displays as the error it wraps.
#[derive(Debug)]
pub struct Classified {
    class: Class,
    error: anyhow::Error,
}

impl fmt::Display for Classified {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // `{:#}` keeps the wrapped error's context chain on one line.
        write!(f, "{:#}", self.error)
    }
}

impl std::error::Error for Classified {}

/// Marks `error` as a usage error.
pub fn usage(error: anyhow::Error) -> anyhow::Error {
    classify(Class::Usage, error)
}

/// Marks `error` as an input error.
pub fn input(error: anyhow::Error) -> anyhow::Error {
    classify(Class::Input, error)
}

/// Marks `error` as a solver failure.
pub fn solver(error: anyhow::Error) -> anyhow::Error {
    classify(Class::Solver, error)
}

fn classify(class: Class, error: anyhow::Error) -> anyhow::Error {
    // The first classification wins: an input error found while solving stays one.
    if class_of(&error).is_some() {
        return error;
    }
    anyhow::Error::new(Classified { class, error })
}

/// The class of `error`, if one was given anywhere in its chain.
pub fn class_of(error: &anyhow::Error) -> Option<Class> {
    error
        .chain()
        .find_map(|e| e.downcast_ref::<Classified>())
        .map(|c| c.class)
}

/// The exit code for `error`.
pub fn code(error: &anyhow::Error) -> u8 {
    match class_of(error) {
        Some(Class::Usage) => USAGE,
        Some(Class::Input) => INPUT,
        Some(Class::Solver) => SOLVER,
        None => OTHER,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::{anyhow, Context};

    #[test]
    fn classes_survive_context_and_keep_the_message() {
        let e = input(anyhow!("mesh.obj: line 3: NaN coordinate"));
        let e = Err::<(), _>(e).context("reading").unwrap_err();
        assert_eq!(code(&e), INPUT);
        assert_eq!(
            format!("{e:#}"),
            "reading: mesh.obj: line 3: NaN coordinate"
        );
        assert_eq!(code(&solver(anyhow!("step 3: area grew"))), SOLVER);
        assert_eq!(code(&anyhow!("disk full")), OTHER);
        assert_eq!(code(&usage(anyhow!("--tol must be >= 0"))), USAGE);
        // The first class given wins.
        assert_eq!(code(&solver(input(anyhow!("bad")))), INPUT);
    }
}
