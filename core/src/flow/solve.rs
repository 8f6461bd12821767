//! One step of the flow: the semi-implicit system's right-hand side, conjugate gradients
//! per coordinate, Anderson acceleration, normal-only updates and the convergence test.

use super::{Flow, LayoutError};
use crate::eval::vertex_limit_stencil;
use crate::mesh::{prev, ControlMesh, NONE};
use crate::region::REGION_VERTICES;
use crate::scalar::{add, cross, dot, norm, scale, sub, Scalar, Vec3};

/// How many times farther than the plain steady-state step an Anderson-accelerated step
/// may move a coordinate (largest over coordinates of both); beyond it the plain step is
/// taken and the history restarted.
pub const ANDERSON_STEP_LIMIT: f64 = 1000.0;

/// Why a step failed: the flow diverged, or the solver did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepError {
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
    /// Conjugate gradients did not reach the tolerance.
    SolverFailed {
        /// Step number.
        step: u32,
        /// Relative residual reached (times 1e9, rounded).
        residual_e9: u64,
    },
}

impl core::fmt::Display for StepError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            StepError::NonFinite { step } => {
                write!(f, "diverged at step {step}: a coordinate is not finite")
            }
            StepError::Collapsed { step, face } => write_collapsed(f, step, face),
            StepError::AreaGrowing { step } => write!(
                f,
                "diverged at step {step}: the area grew (choose a smaller --tau)"
            ),
            StepError::SolverFailed { step, residual_e9 } => write!(
                f,
                "conjugate gradients did not converge at step {step} (relative residual {:.1e})",
                residual_e9 as f64 * 1e-9
            ),
        }
    }
}

/// The message of a collapsed surface, for [`StepError`] and the measures' error alike.
pub(super) fn write_collapsed(
    f: &mut core::fmt::Formatter<'_>,
    step: u32,
    face: u32,
) -> core::fmt::Result {
    write!(
        f,
        "diverged at step {step}: the limit surface collapsed on face {face}"
    )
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

/// The limit-normal stencils (tangent masks) of the unknowns: per unknown, the weights
/// of the two limit tangents over its neighbourhood's control vertices.
pub(super) struct Normals<'b, T> {
    /// Where each unknown's stencil starts (one more than unknowns).
    pub offsets: &'b mut [u32],
    /// The stencils' control vertices.
    pub vertices: &'b mut [u32],
    /// Two tangent weights per entry.
    pub weights: &'b mut [T],
}

impl<T: Scalar> Normals<'_, T> {
    /// Fills the stencils of the vertices that have an unknown number in `unknown_of`
    /// (`offsets` holds one more than there are, `weights` two per entry); entries that
    /// do not fill `vertices` exactly are [`LayoutError::Mismatch`].
    pub fn fill(
        &mut self,
        mesh: &ControlMesh<'_, T>,
        unknown_of: &[u32],
    ) -> Result<(), LayoutError> {
        let mut at = 0usize;
        self.offsets[0] = 0;
        let mut row = 0;
        let mut nvs = [0u32; REGION_VERTICES];
        let mut nws = [[T::ZERO; 3]; REGION_VERTICES];
        for v in 0..unknown_of.len() as u32 {
            if unknown_of[v as usize] == NONE {
                continue;
            }
            let k = vertex_limit_stencil(mesh, v, &mut nvs, &mut nws)?;
            let (Some(vs), Some(ws)) = (
                self.vertices.get_mut(at..at + k),
                self.weights.get_mut(2 * at..2 * (at + k)),
            ) else {
                return Err(LayoutError::Mismatch);
            };
            vs.copy_from_slice(&nvs[..k]);
            for i in 0..k {
                ws[2 * i] = nws[i][1];
                ws[2 * i + 1] = nws[i][2];
            }
            at += k;
            row += 1;
            self.offsets[row] = at as u32;
        }
        if at != self.vertices.len() {
            return Err(LayoutError::Mismatch);
        }
        Ok(())
    }

    /// The unit limit normal of unknown `row` on the surface with positions `x` (three
    /// scalars per control vertex); zero where the tangents are parallel.
    pub fn normal(&self, row: usize, x: &[T]) -> Vec3<T> {
        let (a, b) = (self.offsets[row] as usize, self.offsets[row + 1] as usize);
        let mut ta = [T::ZERO; 3];
        let mut tb = [T::ZERO; 3];
        for e in a..b {
            let v = self.vertices[e] as usize;
            let p = [x[3 * v], x[3 * v + 1], x[3 * v + 2]];
            ta = add(ta, scale(self.weights[2 * e], p));
            tb = add(tb, scale(self.weights[2 * e + 1], p));
        }
        let n = cross(ta, tb);
        let len = norm(n);
        if len > T::ZERO {
            scale(T::ONE / len, n)
        } else {
            n
        }
    }
}

impl<T: Scalar> Flow<'_, '_, '_, T> {
    /// One step of the flow.
    pub fn step(&mut self) -> Result<StepReport<T>, StepError> {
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
                    return Err(StepError::AreaGrowing { step });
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
            let (a, b) = self.pattern.row(row);
            for d in 0..3 {
                let xv = self.old[3 * v + d];
                let (mut lx, mut pos_rhs) = (T::ZERO, T::ZERO);
                for s in a..b {
                    let c = self.pattern.cols[s] as usize;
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
                    return Err(StepError::NonFinite { step });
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
        self.normals.normal(row, self.old)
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
    /// boundary's size), and so were the changes of the
    /// [`FlowOptions::settle`](super::FlowOptions::settle) steps up to the last one.
    /// Tangential motion of control points only reparametrizes the surface, so the shape
    /// is judged by the normal component; [`StepReport`] gives both.
    pub fn converged(&self, report: &StepReport<T>) -> bool {
        report.max_normal_change <= T::from_f64(self.opts.tol) * self.boundary_size
            && self.settled >= self.opts.settle.max(1)
    }

    /// `y = A x` for the system matrix (`M + tau L` or `L`) on unknown columns.
    fn apply(&self, tau: Option<T>, x: &[T], y: &mut [T]) {
        let n = self.layout.unknowns;
        for r in 0..n {
            let (a, b) = self.pattern.row(r);
            let mut acc = T::ZERO;
            for s in a..b {
                let c = self.unknown_of[self.pattern.cols[s] as usize];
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
    fn solve(&mut self, d: usize, tau: Option<T>, step: u32) -> Result<u32, StepError> {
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
    ) -> Result<u32, StepError> {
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
            let (a, b) = self.pattern.row(r);
            let mut val = T::ONE;
            for s in a..b {
                if self.unknown_of[self.pattern.cols[s] as usize] == r as u32 {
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
            return Err(StepError::SolverFailed {
                step,
                residual_e9: rel,
            });
        }
        Ok(it)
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

#[cfg(test)]
mod tests {
    extern crate std;
    use super::super::fixtures::{Arenas, Owned};
    use super::super::FlowOptions;
    use super::*;
    use std::vec::Vec;

    fn bump(x: f64, y: f64) -> f64 {
        0.3 * libm::sin(0.9 * x) * libm::sin(1.1 * y + 0.4)
    }

    /// The residual of one step's system, largest over rows and coordinates, relative
    /// to the row's largest coefficient times the boundary's size:
    /// `(M + tau L) x_new = M x_old - tau L_b x_b` (Pan & Xu, eq. 3.6) or
    /// `L x_new = -L_b x_b`, with `M`, `L` assembled on the surface before the step
    /// (what the flow still holds) and `old` the positions before it.
    fn residual(flow: &Flow<'_, '_, '_, f64>, old: &[[f64; 3]], tau: Option<f64>) -> f64 {
        let new = flow.mesh.positions();
        let mut worst = 0.0f64;
        for r in 0..flow.layout.unknowns {
            let (a, b) = flow.pattern.row(r);
            let mut size = 0.0f64;
            for s in a..b {
                let m = flow.mass.get(s).copied().unwrap_or(0.0);
                size = size.max(m.abs() + tau.unwrap_or(1.0) * flow.stiff[s].abs());
            }
            for d in 0..3 {
                let mut res = 0.0;
                for s in a..b {
                    let c = flow.pattern.cols[s] as usize;
                    let free = flow.unknown_of[c] != NONE;
                    let l = flow.stiff[s];
                    res += match (tau, free) {
                        (Some(t), true) => {
                            (flow.mass[s] + t * l) * new[c][d] - flow.mass[s] * old[c][d]
                        }
                        (Some(t), false) => t * l * old[c][d],
                        (None, _) => l * new[c][d],
                    };
                }
                worst = worst.max(res.abs() / (size * flow.boundary_size));
            }
        }
        worst
    }

    #[test]
    fn a_step_solves_the_semi_implicit_system_on_the_surface_before_it() {
        for tau in [None, Some(0.05), Some(1.0)] {
            let mut owned = Owned::triangle(6);
            let mut mesh = owned.mesh();
            for v in 0..mesh.vertex_count() {
                if super::super::is_free(&mesh, v as u32) {
                    let p = &mut mesh.positions_mut()[v];
                    p[2] = bump(p[0], p[1]);
                }
            }
            let mut arenas = Arenas::new(
                &mesh,
                FlowOptions {
                    tau,
                    ..Default::default()
                },
            );
            let mut flow = arenas.flow(&mut mesh);
            let old: Vec<[f64; 3]> = flow.mesh.positions().to_vec();
            let report = flow.step().unwrap();
            let res = residual(&flow, &old, tau);
            assert!(res < 1e-12, "tau {tau:?}: residual {res:e}");
            assert_eq!(report.step, 1);
            assert!(report.cg_iterations > 0);
            // The boundary is flat (z = 0) and fixed: the steady state flattens the
            // interior in one step; a time step only shrinks it.
            let zmax = |p: &[[f64; 3]]| p.iter().map(|x| x[2].abs()).fold(0.0, f64::max);
            let (z0, z1) = (zmax(&old), zmax(flow.mesh.positions()));
            match tau {
                None => assert!(z1 < 1e-12 * z0, "{z1:e}"),
                Some(_) => assert!(z1 < z0 && z1 > 1e-3 * z0, "{z0} -> {z1}"),
            }
            let moved = old
                .iter()
                .zip(flow.mesh.positions())
                .map(|(a, b)| norm(sub(*a, *b)))
                .fold(0.0, f64::max);
            assert_eq!(report.max_change, moved);
            assert!(report.max_normal_change <= report.max_change);
        }
    }

    /// The lattice of a flat triangle is the steady state: a step moves nothing, and the
    /// flow converges once `settle` steps in a row are quiet.
    #[test]
    fn a_flat_lattice_is_a_fixed_point_and_converges_after_settle_steps() {
        let mut owned = Owned::triangle(6);
        let mut mesh = owned.mesh();
        let opts = FlowOptions {
            settle: 3,
            ..Default::default()
        };
        let mut arenas = Arenas::new(&mesh, opts);
        let mut flow = arenas.flow(&mut mesh);
        for k in 1..=3 {
            let r = flow.step().unwrap();
            assert!(r.max_change < 1e-13, "step {k}: {}", r.max_change);
            assert_eq!(flow.converged(&r), k == 3, "step {k}");
        }
    }

    /// Anderson mixing with one previous step is the secant method: on a map that
    /// contracts every coordinate by the same factor toward `x*`, one mixing step lands
    /// on `x*`. A factor near 1 makes the extrapolation far longer than the plain step
    /// (beyond `ANDERSON_STEP_LIMIT`): the plain step is kept and the history restarted.
    #[test]
    fn anderson_mixing_lands_on_the_fixed_point_of_a_uniform_contraction() {
        for (a, rejected) in [(0.5, false), (0.9999, true)] {
            let mut owned = Owned::fan(5);
            let mut mesh = owned.mesh();
            let opts = FlowOptions {
                anderson: 1,
                ..Default::default()
            };
            let mut arenas = Arenas::new(&mesh, opts);
            let mut flow = arenas.flow(&mut mesh);
            let n3 = 3 * flow.layout.unknowns;
            let target: Vec<f64> = (0..n3).map(|i| libm::sin(i as f64)).collect();
            let g = |x: &[f64]| -> Vec<f64> {
                x.iter()
                    .zip(&target)
                    .map(|(x, t)| t + a * (x - t))
                    .collect()
            };
            // x0, then x1 = G(x0) (no history yet), then the mixed step from x1.
            let mut x: Vec<f64> = (0..n3).map(|i| libm::cos(i as f64)).collect();
            for call in 0..2 {
                let mut row = 0;
                for v in 0..flow.layout.vertices {
                    if flow.unknown_of[v] != NONE {
                        flow.old[3 * v..3 * v + 3].copy_from_slice(&x[3 * row..3 * row + 3]);
                        row += 1;
                    }
                }
                let gx = g(&x);
                flow.rhs.copy_from_slice(&gx);
                flow.accelerate();
                let out = flow.rhs.to_vec();
                if call == 0 || rejected {
                    assert_eq!(out, gx, "call {call}: the plain step");
                } else {
                    let err = out
                        .iter()
                        .zip(&target)
                        .map(|(o, t)| (o - t).abs())
                        .fold(0.0, f64::max);
                    assert!(err < 1e-8, "a = {a}: {err:e} from the fixed point");
                }
                x = out;
            }
            assert_eq!(flow.anderson_rejected(), u32::from(rejected));
            assert_eq!(flow.anderson_count, if rejected { 0 } else { 2 });
        }
    }
}
