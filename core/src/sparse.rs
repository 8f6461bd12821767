//! Symmetric sparse matrices in caller storage (the diagonal, and the strictly upper
//! triangle in compressed rows with `u16` or `u32` columns), and Jacobi-preconditioned
//! conjugate gradients over them, in a fixed summation order.

use crate::mesh::MeshIndex;
use crate::scalar::Scalar;

/// A symmetric `n x n` matrix: `diag[r]`, and row `r`'s strictly upper entries at columns
/// `cols[offsets[r]..offsets[r + 1]]` (increasing) with values `upper[..]` there.
pub struct SymmetricMatrix<'a, T, I> {
    offsets: &'a [u32],
    cols: &'a [I],
    diag: &'a mut [T],
    upper: &'a mut [T],
}

impl<'a, T: Scalar, I: MeshIndex> SymmetricMatrix<'a, T, I> {
    /// A matrix over a pattern (`offsets` of `n + 1` elements) and value storage (`diag`
    /// of `n`, `upper` as long as the pattern); values are not cleared.
    pub fn new(offsets: &'a [u32], cols: &'a [I], diag: &'a mut [T], upper: &'a mut [T]) -> Self {
        SymmetricMatrix {
            offsets,
            cols,
            diag,
            upper,
        }
    }

    /// Order `n`.
    pub fn order(&self) -> usize {
        self.diag.len()
    }

    /// Sets every value to zero.
    pub fn clear(&mut self) {
        for x in self.diag.iter_mut() {
            *x = T::ZERO;
        }
        for x in self.upper.iter_mut() {
            *x = T::ZERO;
        }
    }

    /// Where entry `(r, c)`, `r < c`, is stored in `upper`, if in the pattern.
    pub fn position(&self, r: usize, c: usize) -> Option<usize> {
        let (a, b) = (self.offsets[r] as usize, self.offsets[r + 1] as usize);
        let row = &self.cols[a..b];
        let c = I::store(c as u32);
        row.binary_search(&c).ok().map(|k| a + k)
    }

    /// Adds `x` to entries `(r, c)` and `(c, r)`; false if the pattern lacks them.
    pub fn add(&mut self, r: usize, c: usize, x: T) -> bool {
        if r == c {
            self.diag[r] += x;
            return true;
        }
        let (lo, hi) = if r < c { (r, c) } else { (c, r) };
        match self.position(lo, hi) {
            Some(k) => {
                self.upper[k] += x;
                true
            }
            None => false,
        }
    }

    /// Entry `(r, c)` (zero outside the pattern).
    pub fn value(&self, r: usize, c: usize) -> T {
        if r == c {
            return self.diag[r];
        }
        let (lo, hi) = if r < c { (r, c) } else { (c, r) };
        self.position(lo, hi).map_or(T::ZERO, |k| self.upper[k])
    }

    /// The diagonal.
    pub fn diagonal(&self) -> &[T] {
        self.diag
    }

    /// `y = A x`; [`CgError::Pattern`] where the pattern's offsets or columns, or a
    /// vector, do not fit the matrix's order.
    pub fn apply(&self, x: &[T], y: &mut [T]) -> Result<(), CgError> {
        let n = self.order();
        let x = x.get(..n).ok_or(CgError::Pattern)?;
        let y = y.get_mut(..n).ok_or(CgError::Pattern)?;
        for ((yr, &d), &xr) in y.iter_mut().zip(&*self.diag).zip(x) {
            *yr = d * xr;
        }
        // Row `r`'s entries are `offsets[r]..offsets[r + 1]`.
        let rows = self.offsets.iter().zip(self.offsets.iter().skip(1));
        for (r, ((&a, &b), &xr)) in rows.zip(x).enumerate() {
            let (a, b) = (a as usize, b as usize);
            let cols = self.cols.get(a..b).ok_or(CgError::Pattern)?;
            let vals = self.upper.get(a..b).ok_or(CgError::Pattern)?;
            let mut acc = T::ZERO;
            for (c, &v) in cols.iter().zip(vals) {
                let c = c.load() as usize;
                acc += v * *x.get(c).ok_or(CgError::Pattern)?;
                *y.get_mut(c).ok_or(CgError::Pattern)? += v * xr;
            }
            // `r < n`: the rows are zipped with `x`.
            if let Some(yr) = y.get_mut(r) {
                *yr += acc;
            }
        }
        Ok(())
    }
}

/// How a conjugate-gradient solve ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CgReport<T> {
    /// Iterations taken.
    pub iterations: u32,
    /// Final residual norm over the right-hand side's norm.
    pub relative_residual: T,
    /// Whether the tolerance was reached (otherwise the iteration cap ended it).
    pub converged: bool,
}

/// Why conjugate gradients could not continue.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CgError {
    /// A search direction had `p^T A p <= 0`: the matrix is not positive definite there.
    NotPositiveDefinite {
        /// The iteration at which it happened.
        iteration: u32,
    },
    /// A value became NaN or infinite.
    NonFinite,
    /// The matrix's pattern (offsets, columns) or a vector does not fit its order.
    Pattern,
}

/// The vectors conjugate gradients work in: each of the matrix's order.
pub struct CgWork<'w, T> {
    /// The residual.
    pub r: &'w mut [T],
    /// The search direction.
    pub p: &'w mut [T],
    /// `A p`.
    pub q: &'w mut [T],
}

/// The Jacobi preconditioner's `z = r / d` for one entry (`r` itself where the diagonal
/// is not positive): divided each time rather than stored inverted.
#[inline]
fn precondition<T: Scalar>(r: T, d: T) -> T {
    if d > T::ZERO {
        r / d
    } else {
        r
    }
}

/// A conjugate-gradient solve between iterations: what [`Cg::start`] set up and each
/// [`Cg::iterate`] carries to the next (the vectors live in the caller's [`CgWork`] and
/// `x`), so a solve can be spread over many calls and still end on the same bits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cg<T> {
    bnorm: T,
    goal: T,
    rz: T,
    rnorm: T,
    iterations: u32,
    max_iter: u32,
}

impl<T: Scalar> Cg<T> {
    /// Starts solving `A x = b` from `x = 0` by Jacobi-preconditioned conjugate gradients,
    /// to a residual of at most `tol` times `|b|` or `max_iter` iterations.
    pub fn start<I: MeshIndex>(
        a: &SymmetricMatrix<'_, T, I>,
        b: &[T],
        x: &mut [T],
        work: CgWork<'_, T>,
        tol: T,
        max_iter: u32,
    ) -> Result<Self, CgError> {
        let n = a.order();
        let CgWork { r, p, .. } = work;
        let diag = a.diagonal();
        let fit = |v: Option<_>| v.ok_or(CgError::Pattern);
        let (x, r, p) = (
            fit(x.get_mut(..n))?,
            fit(r.get_mut(..n))?,
            fit(p.get_mut(..n))?,
        );
        let b = b.get(..n).ok_or(CgError::Pattern)?;
        for ((xi, ri), &bi) in x.iter_mut().zip(r.iter_mut()).zip(b) {
            *xi = T::ZERO;
            *ri = bi;
        }
        let bnorm = dot(b, b).sqrt();
        if !bnorm.is_finite() {
            return Err(CgError::NonFinite);
        }
        let mut rz = T::ZERO;
        if bnorm != T::ZERO {
            for ((pi, &ri), &di) in p.iter_mut().zip(&*r).zip(diag) {
                *pi = precondition(ri, di);
                rz += ri * *pi;
            }
        }
        Ok(Cg {
            bnorm,
            goal: tol * bnorm,
            rz,
            rnorm: bnorm,
            iterations: 0,
            max_iter,
        })
    }

    /// Whether the solve has ended: the residual is small enough (or `b = 0`), or the
    /// iterations are used up.
    pub fn finished(&self) -> bool {
        self.bnorm == T::ZERO || !(self.rnorm > self.goal && self.iterations < self.max_iter)
    }

    /// One iteration (nothing once [`Self::finished`]).
    pub fn iterate<I: MeshIndex>(
        &mut self,
        a: &SymmetricMatrix<'_, T, I>,
        x: &mut [T],
        work: CgWork<'_, T>,
    ) -> Result<(), CgError> {
        if self.finished() {
            return Ok(());
        }
        let n = a.order();
        let CgWork { r, p, q } = work;
        let diag = a.diagonal();
        let fit = |v: Option<_>| v.ok_or(CgError::Pattern);
        let (xs, rs, ps, qs) = (
            fit(x.get_mut(..n))?,
            fit(r.get_mut(..n))?,
            fit(p.get_mut(..n))?,
            fit(q.get_mut(..n))?,
        );
        a.apply(ps, qs)?;
        let qs = &*qs;
        let pq = dot(ps, qs);
        if pq.partial_cmp(&T::ZERO) != Some(core::cmp::Ordering::Greater) {
            if !pq.is_finite() {
                return Err(CgError::NonFinite);
            }
            return Err(CgError::NotPositiveDefinite {
                iteration: self.iterations,
            });
        }
        let alpha = self.rz / pq;
        for (((xi, ri), &pi), &qi) in xs.iter_mut().zip(rs.iter_mut()).zip(&*ps).zip(qs) {
            *xi += alpha * pi;
            *ri -= alpha * qi;
        }
        let mut rz_new = T::ZERO;
        for (&ri, &di) in rs.iter().zip(diag) {
            rz_new += ri * precondition(ri, di);
        }
        let beta = rz_new / self.rz;
        self.rz = rz_new;
        for ((pi, &ri), &di) in ps.iter_mut().zip(&*rs).zip(diag) {
            *pi = precondition(ri, di) + beta * *pi;
        }
        self.rnorm = dot(rs, rs).sqrt();
        self.iterations += 1;
        if !self.rnorm.is_finite() {
            return Err(CgError::NonFinite);
        }
        Ok(())
    }

    /// How the solve stands (ended, once [`Self::finished`]).
    pub fn report(&self) -> CgReport<T> {
        if self.bnorm == T::ZERO {
            return CgReport {
                iterations: 0,
                relative_residual: T::ZERO,
                converged: true,
            };
        }
        CgReport {
            iterations: self.iterations,
            relative_residual: self.rnorm / self.bnorm,
            converged: self.rnorm <= self.goal,
        }
    }
}

/// Solves `A x = b` from `x = 0` by Jacobi-preconditioned conjugate gradients until the
/// residual is at most `tol` times `|b|` or `max_iter` iterations are done (then `x` is
/// the last iterate, which for positive definite `A` still lowers `x^T A x / 2 - b^T x`):
/// [`Cg`] to its end in one call.
pub fn conjugate_gradients<T: Scalar, I: MeshIndex>(
    a: &SymmetricMatrix<'_, T, I>,
    b: &[T],
    x: &mut [T],
    work: CgWork<'_, T>,
    tol: T,
    max_iter: u32,
) -> Result<CgReport<T>, CgError> {
    let CgWork { r, p, q } = work;
    let mut cg = Cg::start(a, b, x, CgWork { r, p, q }, tol, max_iter)?;
    while !cg.finished() {
        cg.iterate(a, x, CgWork { r, p, q })?;
    }
    Ok(cg.report())
}

/// `a . b` in index order, over slices of one length (the solver's vectors, each cut to
/// the matrix's order).
pub fn dot<T: Scalar>(a: &[T], b: &[T]) -> T {
    let mut s = T::ZERO;
    for (&ai, &bi) in a.iter().zip(b) {
        s += ai * bi;
    }
    s
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec;
    use std::vec::Vec;

    /// The 1D Laplacian with a shift, tridiagonal, stored symmetric.
    #[test]
    fn cg_solves_a_tridiagonal_system_and_apply_is_symmetric() {
        let n = 50;
        let offsets: Vec<u32> = (0..=n).map(|r| r.min(n - 1) as u32).collect();
        let cols: Vec<u16> = (1..n).map(|c| c as u16).collect();
        let mut diag = vec![0.0f64; n];
        let mut upper = vec![0.0f64; n - 1];
        let mut a = SymmetricMatrix::new(&offsets, &cols, &mut diag, &mut upper);
        for r in 0..n {
            assert!(a.add(r, r, 2.1));
            if r + 1 < n {
                assert!(a.add(r + 1, r, -1.0));
            }
        }
        assert!(!a.add(0, 2, 1.0), "not in the pattern");
        let want: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
        let mut b = vec![0.0; n];
        a.apply(&want, &mut b).unwrap();
        // Against the dense product.
        for i in 0..n {
            let mut s = 2.1 * want[i];
            if i > 0 {
                s -= want[i - 1];
            }
            if i + 1 < n {
                s -= want[i + 1];
            }
            assert!((s - b[i]).abs() < 1e-14);
        }
        let (mut x, mut r, mut p, mut q) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let work = CgWork {
            r: &mut r,
            p: &mut p,
            q: &mut q,
        };
        let rep = conjugate_gradients(&a, &b, &mut x, work, 1e-12, 200).unwrap();
        assert!(rep.converged && rep.iterations <= 50, "{rep:?}");
        for i in 0..n {
            assert!((x[i] - want[i]).abs() < 1e-10);
        }
        // An indefinite matrix is reported, not solved.
        a.clear();
        for r in 0..n {
            a.add(r, r, if r == 3 { -1.0 } else { 1.0 });
        }
        let work = CgWork {
            r: &mut r,
            p: &mut p,
            q: &mut q,
        };
        let mut e = vec![0.0; n];
        e[3] = 1.0;
        assert_eq!(
            conjugate_gradients(&a, &e, &mut x, work, 1e-12, 200),
            Err(CgError::NotPositiveDefinite { iteration: 0 })
        );
    }

    /// A pattern whose column or offsets leave the order is an error, not a panic.
    #[test]
    fn a_pattern_outside_the_order_is_reported() {
        let mut diag = [1.0f64; 2];
        let mut upper = [1.0f64; 1];
        let x = [1.0f64; 2];
        let mut y = [0.0f64; 2];
        let a = SymmetricMatrix::new(&[0, 1, 1], &[2u16], &mut diag, &mut upper);
        assert_eq!(a.apply(&x, &mut y), Err(CgError::Pattern));
        let a = SymmetricMatrix::new(&[0, 2, 2], &[1u16], &mut diag, &mut upper);
        assert_eq!(a.apply(&x, &mut y), Err(CgError::Pattern));
        let a = SymmetricMatrix::new(&[0, 1, 1], &[1u16], &mut diag, &mut upper);
        assert_eq!(a.apply(&x[..1], &mut y), Err(CgError::Pattern));
        assert_eq!(a.apply(&x, &mut y), Ok(()));
        assert_eq!(y, [2.0, 2.0]);
    }
}
