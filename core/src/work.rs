//! Work budgets for resumable computations: a call does at most about so much work, then
//! returns, and the next call resumes where it stopped (a PLC scan, a low-priority task).
//!
//! Work is counted in estimated instructions of a Cortex-M4F: every item of work (a face
//! assembled, a conjugate-gradient iteration, a vertex tagged) charges what it costs
//! before it runs. A call always does at least one item, so it makes progress whatever
//! the budget; it ends before the first item that would overrun what is left. The
//! estimates are per kind of item (see the constants of the modules that use them); the
//! firmware measures what a call really takes.

/// Estimated instructions per work unit: a budget of `n` units is about `1000 n`
/// instructions on a Cortex-M4F.
pub const UNIT: u64 = 1000;

/// What is left of one call's work.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    left: u64,
    progressed: bool,
    unlimited: bool,
}

impl Budget {
    /// About `units` thousand instructions.
    pub const fn units(units: u32) -> Self {
        Budget {
            left: units as u64 * UNIT,
            progressed: false,
            unlimited: false,
        }
    }

    /// No limit: the computation runs to its end in one call.
    pub const fn unlimited() -> Self {
        Budget {
            left: u64::MAX,
            progressed: false,
            unlimited: true,
        }
    }

    /// Charges an item of `cost` estimated instructions if it fits (or nothing was done
    /// yet in this call); false: stop here and resume in the next call.
    #[inline]
    pub fn take(&mut self, cost: u32) -> bool {
        if self.unlimited {
            return true;
        }
        let cost = u64::from(cost);
        if cost <= self.left || !self.progressed {
            self.left = self.left.saturating_sub(cost);
            self.progressed = true;
            true
        } else {
            false
        }
    }

    /// Whether the budget is not limited (one call to the end).
    pub fn is_unlimited(&self) -> bool {
        self.unlimited
    }
}
