//! Boundary fitting: the control polygon whose cubic B-spline limit passes through given
//! points, for closed loops and for open spans between corners, in caller storage.
//!
//! ## What the scheme's limit boundary is
//!
//! Along a crease chain the extended Loop rules are the cubic B-spline's (crease vertex
//! `3/4 c + 1/8 (a + b)`, crease edge midpoint), so the limit of a chain of control
//! points `p_i` is the uniform cubic B-spline of the chain, and its point at control
//! vertex `i` is
//!
//! `(p_{i-1} + 4 p_i + p_{i+1}) / 6`.
//!
//! A **closed** chain (a loop without corners) is the periodic B-spline. An **open** chain
//! between two corners `p_0` and `p_m` is the B-spline with phantom points `2 p_0 - p_1`
//! and `2 p_m - p_{m-1}`: a corner stays where it is under refinement
//! (`3/4 p_0 + 1/8 ((2 p_0 - p_1) + p_1) = p_0`), so the limit starts at the corner and its
//! second derivative vanishes there (the *natural* end condition). Fitting therefore
//! solves, for the wanted points `c_i`,
//!
//! * closed (`n >= 3` points): `(p_{i-1} + 4 p_i + p_{i+1}) / 6 = c_i` for all `i`, indices
//!   modulo `n` ([`fit_closed`]);
//! * open (`m + 1 >= 2` points): `p_0 = c_0`, `p_m = c_m`, and the same equation for
//!   `0 < i < m` ([`fit_open`]);
//! * a loop with corners: one open span between each pair of consecutive corners
//!   ([`fit_loop`]).
//!
//! The limit then passes through every `c_i` at control vertex `i` (to rounding), and for
//! points sampled at uniform parameter steps `h` of a smooth curve it stays within
//! `O(h^4)` of the curve between them (the uniform cubic spline interpolant). At a corner
//! the natural end condition costs accuracy: where the curve's second derivative at the
//! corner does not vanish, the first and last interval of a span are only `O(h^2)` off
//! the curve (`|c''| h^2 / 8`-ish); place the points closer together near corners
//! (cosine spacing, for example) to shrink that.
//!
//! ## How the systems are solved
//!
//! Both are solved directly, not iteratively. The closed system's circulant matrix
//! factors as `(4 + S + S^-1) / 6 = -(1 - r S)(1 - r S^-1) / (6 r)` with `S` the cyclic
//! shift and `r = sqrt(3) - 2`, so two first-order recursions (one forward, one
//! backward), each started by its exact periodic sum, give the solution in place with no
//! extra storage. The open system is tridiagonal and diagonally dominant: the Thomas
//! algorithm, with one scalar per point of caller workspace.

use crate::buffer::Buffer;
use crate::scalar::{scale, sub, Scalar, Vec3};

/// Why points could not be fitted. Small and `Copy`; points are numbered as in the
/// caller's slice.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FitError {
    /// Too few points: a closed loop needs three, an open span two.
    TooFewPoints {
        /// Points needed.
        needed: u32,
        /// Points given.
        provided: u32,
    },
    /// A coordinate is NaN or infinite.
    NonFinite {
        /// The point.
        point: u32,
    },
    /// A point coincides with the one before it (for a closed loop, point 0 with the
    /// last point: a loop must not repeat its first point at the end).
    Repeated {
        /// The point.
        point: u32,
    },
    /// A corner index is out of range, or the corners are not strictly increasing.
    Corner {
        /// The offending corner index.
        corner: u32,
    },
    /// A caller buffer is too short.
    Capacity {
        /// Which buffer: [`Buffer::Control`] (checked first) or [`Buffer::Workspace`].
        buffer: Buffer,
        /// Elements needed.
        needed: usize,
        /// Elements provided.
        provided: usize,
    },
    /// The fitted control points overflow the scalar type (points of huge magnitude).
    Overflow {
        /// The first control point that is not finite.
        point: u32,
    },
}

impl core::fmt::Display for FitError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            FitError::TooFewPoints { needed, provided } => write!(
                f,
                "{provided} points given; fitting needs at least {needed}"
            ),
            FitError::NonFinite { point } => {
                write!(f, "point {point}: a coordinate is NaN or infinite")
            }
            FitError::Repeated { point } => write!(
                f,
                "point {point} coincides with the point before it (a loop must not repeat its first point at the end)"
            ),
            FitError::Corner { corner } => write!(
                f,
                "corner {corner}: out of range or not after the previous corner"
            ),
            FitError::Capacity {
                buffer,
                needed,
                provided,
            } => write!(
                f,
                "buffer too short: the {buffer} buffer needs {needed} elements, {provided} provided"
            ),
            FitError::Overflow { point } => write!(
                f,
                "control point {point}: the fitted control points overflow the number type"
            ),
        }
    }
}

/// Scalars of workspace [`fit_open`] and [`fit_loop`] need for `points` points.
pub const fn work_len(points: usize) -> usize {
    points
}

/// Checks `points` (indices `idx(0..count)` into `all`) for finite coordinates and for
/// consecutive repeats (`closed`: also the last against the first).
fn check_points<T: Scalar>(
    all: &[Vec3<T>],
    count: usize,
    idx: impl Fn(usize) -> usize,
    closed: bool,
) -> Result<(), FitError> {
    for k in 0..count {
        let i = idx(k);
        if !all[i].iter().all(|c| c.is_finite()) {
            return Err(FitError::NonFinite { point: i as u32 });
        }
    }
    for k in 0..count {
        let i = idx(k);
        let prev = if k > 0 {
            idx(k - 1)
        } else if closed {
            idx(count - 1)
        } else {
            continue;
        };
        if all[i] == all[prev] {
            return Err(FitError::Repeated { point: i as u32 });
        }
    }
    Ok(())
}

fn check_capacity(buffer: Buffer, needed: usize, provided: usize) -> Result<(), FitError> {
    if provided < needed {
        Err(FitError::Capacity {
            buffer,
            needed,
            provided,
        })
    } else {
        Ok(())
    }
}

fn check_result<T: Scalar>(control: &[Vec3<T>]) -> Result<(), FitError> {
    match control
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        Some(i) => Err(FitError::Overflow { point: i as u32 }),
        None => Ok(()),
    }
}

fn axpy<T: Scalar>(a: Vec3<T>, s: T, b: Vec3<T>) -> Vec3<T> {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

/// Control points of the closed cubic B-spline whose limit at control vertex `i` is
/// `points[i]`, written to `control[..points.len()]`.
///
/// `points` must not repeat the first point at the end. Errors:
/// [`FitError::TooFewPoints`] (fewer than 3), [`FitError::Capacity`] (`control` shorter
/// than `points`), [`FitError::NonFinite`], [`FitError::Repeated`],
/// [`FitError::Overflow`].
pub fn fit_closed<T: Scalar>(points: &[Vec3<T>], control: &mut [Vec3<T>]) -> Result<(), FitError> {
    let n = points.len();
    if n < 3 {
        return Err(FitError::TooFewPoints {
            needed: 3,
            provided: n as u32,
        });
    }
    check_capacity(Buffer::Control, n, control.len())?;
    check_points(points, n, |k| k, true)?;
    let control = &mut control[..n];
    let r = T::from_usize(3).sqrt() - T::from_usize(2);
    // r^n, and the periodic sums' common factor 1 / (1 - r^n).
    let mut rn = T::ONE;
    for _ in 0..n {
        rn *= r;
    }
    let periodic = T::ONE / (T::ONE - rn);
    // Forward: y_i = c_i + r y_{i-1}, y_0 = sum_k r^k c_{-k} / (1 - r^n).
    let mut acc = [T::ZERO; 3];
    let mut w = T::ONE;
    for k in 0..n {
        acc = axpy(acc, w, points[(n - k) % n]);
        w *= r;
    }
    control[0] = scale(periodic, acc);
    for i in 1..n {
        control[i] = axpy(points[i], r, control[i - 1]);
    }
    // Backward: z_i = y_i + r z_{i+1}, z_{n-1} = sum_k r^k y_{n-1+k} / (1 - r^n).
    let mut acc = [T::ZERO; 3];
    let mut w = T::ONE;
    for k in 0..n {
        acc = axpy(acc, w, control[(n - 1 + k) % n]);
        w *= r;
    }
    control[n - 1] = scale(periodic, acc);
    for i in (0..n - 1).rev() {
        control[i] = axpy(control[i], r, control[i + 1]);
    }
    // p = -6 r z.
    let s = -T::from_usize(6) * r;
    for p in control.iter_mut() {
        *p = scale(s, *p);
    }
    check_result(control)
}

/// The open-span solve over `count` points `points[idx(k)]`, writing `control[idx(k)]`;
/// `work` holds `count` scalars. Inputs already checked.
fn solve_open<T: Scalar>(
    points: &[Vec3<T>],
    control: &mut [Vec3<T>],
    work: &mut [T],
    count: usize,
    idx: impl Fn(usize) -> usize,
) {
    let m = count - 1;
    control[idx(0)] = points[idx(0)];
    control[idx(m)] = points[idx(m)];
    if m < 2 {
        return;
    }
    let (four, six) = (T::from_usize(4), T::from_usize(6));
    // Unknowns p_1 .. p_{m-1}: p_{k-1} + 4 p_k + p_{k+1} = 6 c_k, ends known.
    // Forward elimination: work[k] = c'_k, control[idx(k)] = d'_k.
    let mut prev_c = T::ZERO;
    let mut prev_d = points[idx(0)];
    for k in 1..m {
        let mut d = scale(six, points[idx(k)]);
        if k == 1 {
            d = sub(d, points[idx(0)]);
        }
        if k == m - 1 {
            d = sub(d, points[idx(m)]);
        }
        let den = if k == 1 { four } else { four - prev_c };
        let inv = T::ONE / den;
        let dk = if k == 1 {
            scale(inv, d)
        } else {
            scale(inv, sub(d, prev_d))
        };
        work[k] = inv;
        control[idx(k)] = dk;
        prev_c = inv;
        prev_d = dk;
    }
    // Back substitution.
    for k in (1..m - 1).rev() {
        let next = control[idx(k + 1)];
        control[idx(k)] = axpy(control[idx(k)], -work[k], next);
    }
}

/// Control points of an open span between two corners whose limit interpolates `points`:
/// `control[0] = points[0]`, `control[m] = points[m]` (the corners), and the limit at
/// control vertex `i` is `points[i]` in between. Writes `control[..points.len()]`; `work`
/// must hold [`work_len`]`(points.len())` scalars.
///
/// Errors: [`FitError::TooFewPoints`] (fewer than 2), [`FitError::Capacity`],
/// [`FitError::NonFinite`], [`FitError::Repeated`], [`FitError::Overflow`].
pub fn fit_open<T: Scalar>(
    points: &[Vec3<T>],
    control: &mut [Vec3<T>],
    work: &mut [T],
) -> Result<(), FitError> {
    let n = points.len();
    if n < 2 {
        return Err(FitError::TooFewPoints {
            needed: 2,
            provided: n as u32,
        });
    }
    check_capacity(Buffer::Control, n, control.len())?;
    check_capacity(Buffer::Workspace, work_len(n), work.len())?;
    check_points(points, n, |k| k, false)?;
    solve_open(points, control, work, n, |k| k);
    check_result(&control[..n])
}

/// Control points of a closed loop through `points` with corners at the loop positions
/// `corners` (strictly increasing, each below `points.len()`): with no corner the closed
/// B-spline of [`fit_closed`]; otherwise each span from one corner to the next (the last
/// one wrapping round past the end of the slice to the first corner) fitted as by
/// [`fit_open`]. Writes `control[..points.len()]`; `work` must hold
/// [`work_len`]`(points.len())` scalars.
///
/// Errors: those of [`fit_closed`], and [`FitError::Corner`] for a corner out of range
/// or out of order.
pub fn fit_loop<T: Scalar>(
    points: &[Vec3<T>],
    corners: &[u32],
    control: &mut [Vec3<T>],
    work: &mut [T],
) -> Result<(), FitError> {
    let n = points.len();
    if corners.is_empty() {
        return fit_closed(points, control);
    }
    if n < 3 {
        return Err(FitError::TooFewPoints {
            needed: 3,
            provided: n as u32,
        });
    }
    for (k, &c) in corners.iter().enumerate() {
        if c as usize >= n || (k > 0 && c <= corners[k - 1]) {
            return Err(FitError::Corner { corner: c });
        }
    }
    check_capacity(Buffer::Control, n, control.len())?;
    check_capacity(Buffer::Workspace, work_len(n), work.len())?;
    check_points(points, n, |k| k, true)?;
    for (k, &c) in corners.iter().enumerate() {
        let start = c as usize;
        let end = if k + 1 < corners.len() {
            corners[k + 1] as usize
        } else {
            corners[0] as usize + n
        };
        solve_open(points, control, work, end - start + 1, |i| (start + i) % n);
    }
    check_result(&control[..n])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limit(a: Vec3<f64>, b: Vec3<f64>, c: Vec3<f64>) -> Vec3<f64> {
        [0, 1, 2].map(|k| (a[k] + 4.0 * b[k] + c[k]) / 6.0)
    }

    fn curve(n: usize) -> [Vec3<f64>; 16] {
        let mut p = [[0.0; 3]; 16];
        for (i, q) in p.iter_mut().enumerate().take(n) {
            let x = i as f64 * 0.3;
            *q = [libm::sin(x), x * x, libm::cos(2.0 * x)];
        }
        p
    }

    #[test]
    fn closed_fit_solves_its_system() {
        for n in [3, 4, 5, 9, 16] {
            let c = curve(n);
            let mut p = [[0.0; 3]; 16];
            fit_closed(&c[..n], &mut p).unwrap();
            for i in 0..n {
                let l = limit(p[(i + n - 1) % n], p[i], p[(i + 1) % n]);
                for k in 0..3 {
                    assert!((l[k] - c[i][k]).abs() < 1e-14, "n {n} point {i}");
                }
            }
        }
    }

    #[test]
    fn open_fit_solves_its_system() {
        for n in [2, 3, 4, 9, 16] {
            let c = curve(n);
            let mut p = [[0.0; 3]; 16];
            let mut w = [0.0; 16];
            fit_open(&c[..n], &mut p, &mut w).unwrap();
            assert_eq!(p[0], c[0]);
            assert_eq!(p[n - 1], c[n - 1]);
            for i in 1..n - 1 {
                let l = limit(p[i - 1], p[i], p[i + 1]);
                for k in 0..3 {
                    assert!((l[k] - c[i][k]).abs() < 1e-14, "n {n} point {i}");
                }
            }
        }
    }

    #[test]
    fn loop_fit_with_corners_is_open_spans() {
        let n = 12;
        let c = curve(n);
        let mut p = [[0.0; 3]; 16];
        let mut w = [0.0; 16];
        fit_loop(&c[..n], &[2, 7], &mut p, &mut w).unwrap();
        let mut q = [[0.0; 3]; 16];
        fit_open(&c[2..8], &mut q, &mut w).unwrap();
        assert_eq!(&p[2..8], &q[..6]);
        // The wrapping span 7, 8, ..., 11, 0, 1, 2.
        let span: [Vec3<f64>; 8] = core::array::from_fn(|k| c[(7 + k) % n]);
        fit_open(&span, &mut q, &mut w).unwrap();
        for k in 0..8 {
            assert_eq!(p[(7 + k) % n], q[k]);
        }
        // A single corner: one span from the corner round to itself.
        fit_loop(&c[..n], &[5], &mut p, &mut w).unwrap();
        assert_eq!(p[5], c[5]);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let c = curve(5);
        let mut p = [[0.0f64; 3]; 16];
        let mut w = [0.0; 16];
        assert_eq!(
            fit_closed(&c[..2], &mut p),
            Err(FitError::TooFewPoints {
                needed: 3,
                provided: 2
            })
        );
        assert_eq!(
            fit_open(&c[..1], &mut p, &mut w),
            Err(FitError::TooFewPoints {
                needed: 2,
                provided: 1
            })
        );
        let mut bad = c;
        bad[3][1] = f64::NAN;
        assert_eq!(
            fit_closed(&bad[..5], &mut p),
            Err(FitError::NonFinite { point: 3 })
        );
        let mut rep = c;
        rep[2] = rep[1];
        assert_eq!(
            fit_open(&rep[..5], &mut p, &mut w),
            Err(FitError::Repeated { point: 2 })
        );
        let mut closing = c;
        closing[4] = closing[0];
        assert_eq!(
            fit_closed(&closing[..5], &mut p),
            Err(FitError::Repeated { point: 0 })
        );
        assert!(fit_open(&closing[..5], &mut p, &mut w).is_ok());
        assert_eq!(
            fit_closed(&c[..5], &mut p[..4]),
            Err(FitError::Capacity {
                buffer: Buffer::Control,
                needed: 5,
                provided: 4
            })
        );
        assert_eq!(
            fit_open(&c[..5], &mut p, &mut w[..4]),
            Err(FitError::Capacity {
                buffer: Buffer::Workspace,
                needed: 5,
                provided: 4
            })
        );
        assert_eq!(
            fit_loop(&c[..5], &[3, 1], &mut p, &mut w),
            Err(FitError::Corner { corner: 1 })
        );
        assert_eq!(
            fit_loop(&c[..5], &[5], &mut p, &mut w),
            Err(FitError::Corner { corner: 5 })
        );
        let huge = [[f64::MAX, 0.0, 0.0], [-f64::MAX, 1.0, 0.0], [0.0, 2.0, 1.0]];
        assert!(matches!(
            fit_closed(&huge, &mut p),
            Err(FitError::Overflow { .. })
        ));
    }
}
