//! Exact refinement of closed boundary control polygons: more points, the same limit
//! curve (holes of any spacing, one lattice).
//!
//! A boundary loop's limit is the uniform cubic B-spline of its control polygon, with the
//! corners interpolated (Biermann's rules; `soapfilm_core::refine` applies them to a
//! crease): a corner stays put, a smooth point `p_i` becomes `(p_{i-1} + 6 p_i + p_{i+1}) /
//! 8` (`3/4 p_i + 1/8` of each neighbour), and each edge gains its midpoint. These are the
//! rules the mesh refinement applies to the boundary itself, so the refined polygon has
//! the same limit: its point `2 i` is point `i`'s vertex point, `2 i + 1` the midpoint of
//! edge `i`, and a corner at `k` is a corner at `2 k` (at `2^r k` after `r` rounds).
//! [`refine_loop_by`] splits every knot interval into any number `k` of pieces (knot
//! refinement through the blossom of each span's cubic), so a loop's spacing can be
//! brought within a factor `(k + 1/2) / k` of any other's, not only of a power of two.

/// One round of the boundary crease rules on the closed polygon `points` whose points
/// `corner[i]` are corners: `2 n` points, vertex point `i` at `2 i`, edge point `i` (from
/// point `i` to `i + 1`) at `2 i + 1`.
pub fn refine_loop(points: &[[f64; 3]], corner: &[bool]) -> Vec<[f64; 3]> {
    let n = points.len();
    let mut out = Vec::with_capacity(2 * n);
    for i in 0..n {
        let c = points[i];
        let (a, b) = (points[(i + n - 1) % n], points[(i + 1) % n]);
        let v = if corner.get(i).copied().unwrap_or(false) {
            c
        } else {
            // The order of `soapfilm_core::refine`'s crease vertex rule.
            let mut acc = c.map(|x| 0.75 * x);
            for q in [a, b] {
                for d in 0..3 {
                    acc[d] += 0.125 * q[d];
                }
            }
            acc
        };
        out.push(v);
        out.push([
            0.5 * (c[0] + b[0]),
            0.5 * (c[1] + b[1]),
            0.5 * (c[2] + b[2]),
        ]);
    }
    out
}

/// `rounds` rounds of [`refine_loop`]: `2^rounds n` points, corner `k` at `2^rounds k`.
pub fn refine_loop_times(points: &[[f64; 3]], corner: &[bool], rounds: u32) -> Vec<[f64; 3]> {
    let mut p = points.to_vec();
    let mut c = corner.to_vec();
    c.resize(points.len(), false);
    for _ in 0..rounds {
        p = refine_loop(&p, &c);
        c = c.iter().flat_map(|&x| [x, false]).collect();
    }
    p
}

/// The loop refined `k`-fold (any `k >= 1`): the knots of its uniform cubic B-spline
/// split into `k` equal pieces, so `k n` points with the same limit curve, point `i` at
/// `k i` and a corner at `k` times its place. Each new point is the blossom of one span's
/// cubic at three consecutive new knots (a corner's neighbour reflected through it, as
/// [`limit_point`] does): for `k = 2` the points of [`refine_loop`], to rounding.
pub fn refine_loop_by(points: &[[f64; 3]], corner: &[bool], k: usize) -> Vec<[f64; 3]> {
    let n = points.len();
    if k <= 1 || n == 0 {
        return points.to_vec();
    }
    let is_corner = |i: usize| corner.get(i % n).copied().unwrap_or(false);
    let reflect =
        |c: [f64; 3], q: [f64; 3]| [2.0 * c[0] - q[0], 2.0 * c[1] - q[1], 2.0 * c[2] - q[2]];
    let mix = |a: [f64; 3], wa: f64, b: [f64; 3], wb: f64| {
        [
            wa * a[0] + wb * b[0],
            wa * a[1] + wb * b[1],
            wa * a[2] + wb * b[2],
        ]
    };
    let mut out = Vec::with_capacity(k * n);
    for i in 0..n {
        // Span i (from point i to i + 1): its four control points, the blossoms
        // f(-2,-1,0), f(-1,0,1), f(0,1,2), f(1,2,3) of its cubic on [0, 1].
        let (b, c) = (points[i], points[(i + 1) % n]);
        let a = if is_corner(i) {
            reflect(b, c)
        } else {
            points[(i + n - 1) % n]
        };
        let d = if is_corner(i + 1) {
            reflect(c, b)
        } else {
            points[(i + 2) % n]
        };
        let cp = [a, b, c, d];
        for j in 0..k {
            let kf = k as f64;
            let (x, y, z) = ((j as f64 - 1.0) / kf, j as f64 / kf, (j as f64 + 1.0) / kf);
            // de Boor on the blossom: f(x, m, m + 1) for m = -1, 0, 1, then f(x, y, m + 1)
            // for m = -1, 0, then f(x, y, z).
            let r: Vec<[f64; 3]> = (0..3)
                .map(|q| {
                    let m = q as f64 - 1.0;
                    mix(cp[q], (m + 2.0 - x) / 3.0, cp[q + 1], (x - m + 1.0) / 3.0)
                })
                .collect();
            let s: Vec<[f64; 3]> = (0..2)
                .map(|q| {
                    let m = q as f64 - 1.0;
                    mix(r[q], (m + 2.0 - y) / 2.0, r[q + 1], (y - m) / 2.0)
                })
                .collect();
            out.push(mix(s[0], 1.0 - z, s[1], z));
        }
    }
    out
}

/// The limit curve of the closed control polygon `p` with corners `corner` at parameter
/// `u` in `[0, n)`: point `i` at `u = i` (its limit), the segment of edge `i` on `[i, i +
/// 1)`. Uniform cubic B-spline pieces, a corner's neighbour reflected through it
/// (`2 c - q`, the phantom point that makes the piece end at the corner).
pub fn limit_point(p: &[[f64; 3]], corner: &[bool], u: f64) -> [f64; 3] {
    let n = p.len();
    let i = (u.floor() as usize) % n;
    let t = u - u.floor();
    let at = |k: usize| p[k % n];
    let is_corner = |k: usize| corner.get(k % n).copied().unwrap_or(false);
    let reflect =
        |c: [f64; 3], q: [f64; 3]| [2.0 * c[0] - q[0], 2.0 * c[1] - q[1], 2.0 * c[2] - q[2]];
    let (p1, p2) = (at(i), at(i + 1));
    let p0 = if is_corner(i) {
        reflect(p1, p2)
    } else {
        at(i + n - 1)
    };
    let p3 = if is_corner(i + 1) {
        reflect(p2, p1)
    } else {
        at(i + 2)
    };
    let s = 1.0 - t;
    let w = [
        s * s * s / 6.0,
        (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0,
        (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0,
        t * t * t / 6.0,
    ];
    let mut x = [0.0; 3];
    for (q, wk) in [p0, p1, p2, p3].iter().zip(w) {
        for d in 0..3 {
            x[d] += wk * q[d];
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }

    /// The largest distance between the limits of the polygon and of its `rounds`-times
    /// refinement, at 4000 parameters (and every control point's parameter).
    fn misfit(p: &[[f64; 3]], corner: &[bool], rounds: u32) -> f64 {
        let q = refine_loop_times(p, corner, rounds);
        assert_eq!(q.len(), p.len() << rounds);
        let mut qc = vec![false; q.len()];
        for (k, &c) in corner.iter().enumerate() {
            qc[k << rounds] = c;
        }
        let n = p.len() as f64;
        let scale = f64::from(1u32 << rounds);
        (0..4000)
            .map(|j| n * j as f64 / 4000.0)
            .chain((0..p.len()).map(|i| i as f64))
            .map(|u| dist(limit_point(p, corner, u), limit_point(&q, &qc, scale * u)))
            .fold(0.0, f64::max)
    }

    /// A skew loop: 11 points off a plane, unevenly spaced.
    fn skew() -> Vec<[f64; 3]> {
        (0..11)
            .map(|i| {
                let t = std::f64::consts::TAU * (i as f64 + 0.3 * (i as f64).sin()) / 11.0;
                [
                    1.3 * t.cos(),
                    t.sin(),
                    0.4 * (3.0 * t).sin() + 0.05 * i as f64,
                ]
            })
            .collect()
    }

    #[test]
    fn refinement_keeps_the_limit_curve() {
        let p = skew();
        let smooth = vec![false; p.len()];
        let mut corners = smooth.clone();
        // Two corners, one of them next to another (a span of one edge).
        corners[0] = true;
        corners[4] = true;
        corners[5] = true;
        for c in [&smooth, &corners] {
            for rounds in 1..=3 {
                let e = misfit(&p, c, rounds);
                assert!(e < 1e-12, "rounds {rounds}: {e}");
            }
        }
        // The corners are interpolated and stay where they are.
        let q = refine_loop_times(&p, &corners, 2);
        for k in [0, 4, 5] {
            assert_eq!(q[4 * k], p[k]);
            assert!(dist(limit_point(&p, &corners, k as f64), p[k]) < 1e-15);
        }
    }

    /// Any factor keeps the limit curve, corners or not; 2 is the crease rules' round.
    #[test]
    fn refinement_by_any_factor_keeps_the_limit_curve() {
        let p = skew();
        let mut corners = vec![false; p.len()];
        corners[0] = true;
        corners[4] = true;
        corners[5] = true;
        for c in [vec![false; p.len()], corners] {
            for k in [1usize, 2, 3, 5, 10] {
                let q = refine_loop_by(&p, &c, k);
                assert_eq!(q.len(), k * p.len());
                let mut qc = vec![false; q.len()];
                for (i, &x) in c.iter().enumerate() {
                    qc[k * i] = x;
                    if x {
                        assert!(dist(q[k * i], p[i]) < 1e-15, "corner {i} moved");
                    }
                }
                let e = (0..4000)
                    .map(|j| 11.0 * j as f64 / 4000.0)
                    .map(|u| dist(limit_point(&p, &c, u), limit_point(&q, &qc, k as f64 * u)))
                    .fold(0.0, f64::max);
                assert!(e < 1e-12, "k {k}: {e}");
            }
            let (a, b) = (refine_loop_by(&p, &c, 2), refine_loop(&p, &c));
            for (x, y) in a.iter().zip(&b) {
                assert!(dist(*x, *y) < 1e-15);
            }
        }
    }

    /// The rules matter: ignoring the corners moves the limit, and so does plain midpoint
    /// doubling (which keeps the polygon, not the curve).
    #[test]
    fn other_doublings_move_the_curve() {
        let p = skew();
        let mut corners = vec![false; p.len()];
        corners[0] = true;
        let mut qc = vec![false; 2 * p.len()];
        qc[0] = true;
        let midpoints: Vec<[f64; 3]> = (0..p.len())
            .flat_map(|i| {
                let (a, b) = (p[i], p[(i + 1) % p.len()]);
                [
                    a,
                    [
                        0.5 * (a[0] + b[0]),
                        0.5 * (a[1] + b[1]),
                        0.5 * (a[2] + b[2]),
                    ],
                ]
            })
            .collect();
        for q in [refine_loop(&p, &vec![false; p.len()]), midpoints] {
            let e = (0..1000)
                .map(|j| 11.0 * j as f64 / 1000.0)
                .map(|u| dist(limit_point(&p, &corners, u), limit_point(&q, &qc, 2.0 * u)))
                .fold(0.0, f64::max);
            assert!(e > 1e-3, "{e}");
        }
    }
}
