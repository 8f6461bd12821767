//! Boundary loops no disk or annulus of ours spans without crossing itself: a loop whose
//! projection along its own normal crosses itself, and two loops that are linked.
//!
//! Both tests look at the control polygons (the B-spline boundary lies near them). A loop
//! is seen along its vector area's direction, the normal of the plane it winds around most:
//! a knotted loop crosses itself there (as in every projection), and so does a loop folded
//! over itself. Two loops are linked when their linking number, counted from the signed
//! crossings of one generic projection, is not zero: linked loops cross in every
//! projection, and an annulus joining them point to point passes through itself.

use soapfilm_core::scalar::{cross, dot};

/// The vector area of a closed polygon, twice its area times its plane's normal.
pub(crate) fn vector_area(p: &[[f64; 3]]) -> [f64; 3] {
    let mut a = [0.0; 3];
    for i in 0..p.len() {
        let (x, y) = (p[i], p[(i + 1) % p.len()]);
        a[0] += x[1] * y[2] - x[2] * y[1];
        a[1] += x[2] * y[0] - x[0] * y[2];
        a[2] += x[0] * y[1] - x[1] * y[0];
    }
    a
}

fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let l = dot(a, a).sqrt();
    (l > 0.0 && l.is_finite()).then(|| a.map(|c| c / l))
}

/// Coordinates in the plane normal to `n` (a unit vector), and the height along it.
struct Frame {
    u: [f64; 3],
    v: [f64; 3],
    n: [f64; 3],
}

impl Frame {
    fn new(n: [f64; 3]) -> Frame {
        // The axis least aligned with n completes it to a basis.
        let axis = if n[0].abs() <= n[1].abs() && n[0].abs() <= n[2].abs() {
            [1.0, 0.0, 0.0]
        } else if n[1].abs() <= n[2].abs() {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        let u = unit(cross(n, axis)).unwrap_or([1.0, 0.0, 0.0]);
        let v = cross(n, u);
        Frame { u, v, n }
    }

    fn plane(&self, p: [f64; 3]) -> [f64; 2] {
        [dot(p, self.u), dot(p, self.v)]
    }

    fn height(&self, p: [f64; 3]) -> f64 {
        dot(p, self.n)
    }
}

/// Where segments `a0 a1` and `b0 b1` of the plane cross properly (each one's ends
/// strictly on either side of the other's line): the parameters along each.
fn crossing(a0: [f64; 2], a1: [f64; 2], b0: [f64; 2], b1: [f64; 2]) -> Option<(f64, f64)> {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (d1, d2) = (orient(b0, b1, a0), orient(b0, b1, a1));
    let (d3, d4) = (orient(a0, a1, b0), orient(a0, a1, b1));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        Some((d1 / (d1 - d2), d3 / (d3 - d4)))
    } else {
        None
    }
}

/// Loops of more points than this are not checked (the tests cost the product of the
/// counts; a disk on such a loop has some 33 million vertices, past any vertex limit a
/// run would set).
pub const MAX_CHECKED_POINTS: usize = 20_000;

/// The first two edges (by their first points, `i < j`) of the closed polygon `p` that
/// cross seen along its vector area, or `None` (also when the polygon encloses no area
/// in any plane: the caller's builders refuse that).
pub fn self_crossing(p: &[[f64; 3]]) -> Option<(usize, usize)> {
    let n = p.len();
    if !(4..=MAX_CHECKED_POINTS).contains(&n) {
        return None;
    }
    let frame = Frame::new(unit(vector_area(p))?);
    let q: Vec<[f64; 2]> = p.iter().map(|&x| frame.plane(x)).collect();
    for i in 0..n {
        // Edges next to edge i share a point with it; the last edge is next to the first.
        let last = if i == 0 { n - 1 } else { n };
        for j in i + 2..last {
            if crossing(q[i], q[(i + 1) % n], q[j], q[(j + 1) % n]).is_some() {
                return Some((i, j));
            }
        }
    }
    None
}

/// The linking number of two closed polygons: half the sum of the signs of their
/// crossings seen along a generic direction (the first loop's vector area turned off
/// every axis by irrational angles), 0 for loops that are not linked.
pub fn linking_number(a: &[[f64; 3]], b: &[[f64; 3]]) -> i64 {
    let (n, m) = (a.len(), b.len());
    if n < 2 || m < 2 || n > MAX_CHECKED_POINTS || m > MAX_CHECKED_POINTS {
        return 0;
    }
    let base = unit(vector_area(a)).unwrap_or([0.0, 0.0, 1.0]);
    let tilt = [0.031_415_926_5, 0.027_182_818_2, 0.014_142_135_6];
    let Some(d) = unit([base[0] + tilt[0], base[1] + tilt[1], base[2] + tilt[2]]) else {
        return 0;
    };
    let frame = Frame::new(d);
    let (pa, pb): (Vec<[f64; 2]>, Vec<[f64; 2]>) = (
        a.iter().map(|&x| frame.plane(x)).collect(),
        b.iter().map(|&x| frame.plane(x)).collect(),
    );
    let mut twice = 0i64;
    for i in 0..n {
        let (a0, a1) = (pa[i], pa[(i + 1) % n]);
        for j in 0..m {
            let (b0, b1) = (pb[j], pb[(j + 1) % m]);
            let Some((s, t)) = crossing(a0, a1, b0, b1) else {
                continue;
            };
            let lerp = |p: [f64; 3], q: [f64; 3], t: f64| {
                frame.height(p) + t * (frame.height(q) - frame.height(p))
            };
            let over = lerp(a[i], a[(i + 1) % n], s) > lerp(b[j], b[(j + 1) % m], t);
            let turn = (a1[0] - a0[0]) * (b1[1] - b0[1]) - (a1[1] - a0[1]) * (b1[0] - b0[0]);
            // A right-handed crossing counts +1 whichever strand is over.
            let sign = if (turn > 0.0) == over { 1 } else { -1 };
            twice += sign;
        }
    }
    twice / 2
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    fn circle(n: usize, centre: [f64; 3], e1: [f64; 3], e2: [f64; 3]) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let t = TAU * i as f64 / n as f64;
                let (c, s) = (t.cos(), t.sin());
                [0, 1, 2].map(|k| centre[k] + c * e1[k] + s * e2[k])
            })
            .collect()
    }

    /// The trefoil `(sin t + 2 sin 2t, cos t - 2 cos 2t, -sin 3t)`.
    fn trefoil(n: usize) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let t = TAU * i as f64 / n as f64;
                [
                    t.sin() + 2.0 * (2.0 * t).sin(),
                    t.cos() - 2.0 * (2.0 * t).cos(),
                    -(3.0 * t).sin(),
                ]
            })
            .collect()
    }

    #[test]
    fn simple_loops_do_not_cross_and_knots_do() {
        let x = [1.0, 0.0, 0.0];
        let y = [0.0, 1.0, 0.0];
        assert_eq!(self_crossing(&circle(40, [0.0; 3], x, y)), None);
        // A saddle-shaped loop and a tilted one.
        let saddle: Vec<[f64; 3]> = circle(40, [0.0; 3], x, y)
            .into_iter()
            .map(|p| [p[0], p[1], 0.5 * (p[0] * p[0] - p[1] * p[1])])
            .collect();
        assert_eq!(self_crossing(&saddle), None);
        assert_eq!(
            self_crossing(&circle(40, [0.0; 3], x, [0.0, 0.6, 0.8])),
            None
        );
        assert!(self_crossing(&trefoil(90)).is_some());
        // A loop running round twice crosses itself.
        let twice: Vec<[f64; 3]> = (0..41)
            .map(|i| {
                let t = 2.0 * TAU * i as f64 / 41.0;
                let r = 1.0 + 0.1 * (t / 2.0).cos();
                [r * t.cos(), r * t.sin(), 0.0]
            })
            .collect();
        assert!(self_crossing(&twice).is_some());
    }

    #[test]
    fn linked_rings_have_linking_number_one() {
        let x = [1.0, 0.0, 0.0];
        let y = [0.0, 1.0, 0.0];
        let z = [0.0, 0.0, 1.0];
        let a = circle(48, [0.0; 3], x, y);
        // Through a's disk: linked, and the other way round the opposite sign.
        let b = circle(48, [1.0, 0.0, 0.0], x, z);
        let b_reversed: Vec<[f64; 3]> = b.iter().rev().copied().collect();
        assert_eq!(linking_number(&a, &b).abs(), 1);
        assert_eq!(linking_number(&a, &b), -linking_number(&a, &b_reversed));
        assert_eq!(linking_number(&a, &b), linking_number(&b, &a));
        // Coaxial rings (a catenoid's), side by side, one inside the other: not linked.
        assert_eq!(linking_number(&a, &circle(32, [0.0, 0.0, 0.7], x, y)), 0);
        assert_eq!(linking_number(&a, &circle(32, [3.0, 0.0, 0.0], x, z)), 0);
        assert_eq!(
            linking_number(
                &a,
                &circle(32, [0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.5, 0.0])
            ),
            0
        );
        // b moved off a's disk: unlinked.
        assert_eq!(linking_number(&a, &circle(48, [2.5, 0.0, 0.0], x, z)), 0);
    }
}
