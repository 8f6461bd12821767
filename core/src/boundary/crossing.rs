//! Boundary loops no disk or annulus of this module spans without crossing itself: a loop
//! whose projection along its own normal crosses itself, and two loops that are linked.
//!
//! Both tests look at the control polygons (the B-spline boundary lies near them), in f64
//! whatever the scalar type, without allocating, in time the product of the counts. A loop
//! is seen along its vector area's direction, the normal of the plane it winds around
//! most: a knotted loop crosses itself there (as in every projection), and so does a loop
//! folded over itself. Two loops are linked when their linking number, counted from the
//! signed crossings of one generic projection, is not zero: linked loops cross in every
//! projection, and an annulus joining them point to point passes through itself.

use super::lattice::Plane;
use crate::scalar::{cross, dot, Scalar, Vec3};

fn to64<T: Scalar>(p: Vec3<T>) -> Vec3<f64> {
    p.map(|c| c.to_f64())
}

/// The vector area of a closed polygon: twice its area times its plane's normal.
pub fn vector_area<T: Scalar>(p: &[Vec3<T>]) -> Vec3<f64> {
    let mut a = [0.0; 3];
    for (x, y) in edges(p) {
        let c = cross(x, y);
        for (s, c) in a.iter_mut().zip(c) {
            *s += c;
        }
    }
    a
}

/// The closed polygon's edges `(p[i], p[i + 1])`, the last back to `p[0]`, in f64.
fn edges<T: Scalar>(p: &[Vec3<T>]) -> impl Iterator<Item = (Vec3<f64>, Vec3<f64>)> + '_ {
    edges_from(p, 0)
}

/// The closed polygon's edges from edge `start` on.
fn edges_from<T: Scalar>(
    p: &[Vec3<T>],
    start: usize,
) -> impl Iterator<Item = (Vec3<f64>, Vec3<f64>)> + '_ {
    let from = p.get(start..).unwrap_or(&[]);
    let next = p.get(start + 1..).unwrap_or(&[]).iter().chain(p.first());
    from.iter().zip(next).map(|(&a, &b)| (to64(a), to64(b)))
}

/// Coordinates in the plane normal to `n` (a unit vector), and the height along it.
struct Frame {
    plane: Plane,
    n: Vec3<f64>,
}

impl Frame {
    fn new(n: Vec3<f64>) -> Frame {
        // The axis least aligned with n gives the plane's first axis.
        let axis = if n[0].abs() <= n[1].abs() && n[0].abs() <= n[2].abs() {
            [1.0, 0.0, 0.0]
        } else if n[1].abs() <= n[2].abs() {
            [0.0, 1.0, 0.0]
        } else {
            [0.0, 0.0, 1.0]
        };
        Frame {
            plane: Plane::along(n, axis),
            n,
        }
    }

    fn plane(&self, p: Vec3<f64>) -> [f64; 2] {
        [dot(p, self.plane.u), dot(p, self.plane.v)]
    }

    fn height(&self, p: Vec3<f64>) -> f64 {
        dot(p, self.n)
    }
}

/// Where segments `a0 a1` and `b0 b1` of the plane cross properly (each one's ends
/// strictly on either side of the other's line): the parameters along each.
fn crossing(a: ([f64; 2], [f64; 2]), b: ([f64; 2], [f64; 2])) -> Option<(f64, f64)> {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (d1, d2) = (orient(b.0, b.1, a.0), orient(b.0, b.1, a.1));
    let (d3, d4) = (orient(a.0, a.1, b.0), orient(a.0, a.1, b.1));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        Some((d1 / (d1 - d2), d3 / (d3 - d4)))
    } else {
        None
    }
}

/// The unit normal of a vector, or `None` for zero or non-finite ones.
fn unit(a: Vec3<f64>) -> Option<Vec3<f64>> {
    let l = dot(a, a).sqrt();
    (l > 0.0 && l.is_finite()).then(|| a.map(|c| c / l))
}

/// The first two edges (by their first points, `i < j`; edge `i` runs from point `i` to
/// the next) of the closed polygon `p` that cross seen along its vector area, or `None`
/// (also for fewer than 4 points, or a polygon that encloses no area in any plane: the
/// builders refuse those).
pub fn self_crossing<T: Scalar>(p: &[Vec3<T>]) -> Option<(usize, usize)> {
    let n = p.len();
    if n < 4 {
        return None;
    }
    let frame = Frame::new(unit(vector_area(p))?);
    let seen = |(a, b): (Vec3<f64>, Vec3<f64>)| (frame.plane(a), frame.plane(b));
    for (i, e) in edges(p).map(seen).enumerate() {
        // Edges next to edge i share a point with it; the last is next to the first.
        let stop = if i == 0 { n - 1 } else { n };
        let later = edges_from(p, i + 2).map(seen).zip(i + 2..stop);
        for (f, j) in later {
            if crossing(e, f).is_some() {
                return Some((i, j));
            }
        }
    }
    None
}

/// The linking number of two closed polygons: half the sum of the signs of their
/// crossings seen along a generic direction (the first loop's vector area turned off
/// every axis by small irrational angles); 0 for loops that are not linked.
pub fn linking_number<T: Scalar>(a: &[Vec3<T>], b: &[Vec3<T>]) -> i64 {
    let base = unit(vector_area(a)).unwrap_or([0.0, 0.0, 1.0]);
    let tilt = [0.031_415_926_5, 0.027_182_818_2, 0.014_142_135_6];
    let Some(d) = unit([base[0] + tilt[0], base[1] + tilt[1], base[2] + tilt[2]]) else {
        return 0;
    };
    let frame = Frame::new(d);
    let mut twice = 0i64;
    for (a0, a1) in edges(a) {
        let sa = (frame.plane(a0), frame.plane(a1));
        for (b0, b1) in edges(b) {
            let sb = (frame.plane(b0), frame.plane(b1));
            let Some((s, t)) = crossing(sa, sb) else {
                continue;
            };
            let at = |p: Vec3<f64>, q: Vec3<f64>, t: f64| {
                frame.height(p) + t * (frame.height(q) - frame.height(p))
            };
            let over = at(a0, a1, s) > at(b0, b1, t);
            let (da, db) = (
                [sa.1[0] - sa.0[0], sa.1[1] - sa.0[1]],
                [sb.1[0] - sb.0[0], sb.1[1] - sb.0[1]],
            );
            let turn = da[0] * db[1] - da[1] * db[0];
            // A right-handed crossing counts +1 whichever strand is over.
            twice += if (turn > 0.0) == over { 1 } else { -1 };
        }
    }
    twice / 2
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::TAU;

    /// 48 points on the circle `centre + cos t e1 + sin t e2`.
    fn circle(centre: Vec3<f64>, e1: Vec3<f64>, e2: Vec3<f64>) -> [Vec3<f64>; 48] {
        let mut p = [[0.0; 3]; 48];
        for (i, q) in p.iter_mut().enumerate() {
            let t = TAU * i as f64 / 48.0;
            let (c, s) = (libm::cos(t), libm::sin(t));
            *q = [0, 1, 2].map(|k| centre[k] + c * e1[k] + s * e2[k]);
        }
        p
    }

    /// The trefoil `(sin t + 2 sin 2t, cos t - 2 cos 2t, -sin 3t)` at 90 points.
    fn trefoil() -> [Vec3<f64>; 90] {
        let mut p = [[0.0; 3]; 90];
        for (i, q) in p.iter_mut().enumerate() {
            let t = TAU * i as f64 / 90.0;
            *q = [
                libm::sin(t) + 2.0 * libm::sin(2.0 * t),
                libm::cos(t) - 2.0 * libm::cos(2.0 * t),
                -libm::sin(3.0 * t),
            ];
        }
        p
    }

    const X: Vec3<f64> = [1.0, 0.0, 0.0];
    const Y: Vec3<f64> = [0.0, 1.0, 0.0];
    const Z: Vec3<f64> = [0.0, 0.0, 1.0];

    #[test]
    fn simple_loops_do_not_cross_and_knots_do() {
        assert_eq!(self_crossing(&circle([0.0; 3], X, Y)), None);
        // A saddle-shaped loop, a tilted one, and one in f32.
        let mut saddle = circle([0.0; 3], X, Y);
        for p in &mut saddle {
            p[2] = 0.5 * (p[0] * p[0] - p[1] * p[1]);
        }
        assert_eq!(self_crossing(&saddle), None);
        assert_eq!(self_crossing(&circle([0.0; 3], X, [0.0, 0.6, 0.8])), None);
        let small = circle([0.0; 3], X, Y).map(|p| p.map(|c| c as f32));
        assert_eq!(self_crossing(&small), None);
        let (i, j) = self_crossing(&trefoil()).unwrap();
        assert!(i + 2 <= j && j < 90, "{i} {j}");
        // A loop running round twice crosses itself.
        let mut twice = [[0.0; 3]; 41];
        for (i, q) in twice.iter_mut().enumerate() {
            let t = 2.0 * TAU * i as f64 / 41.0;
            let r = 1.0 + 0.1 * libm::cos(t / 2.0);
            *q = [r * libm::cos(t), r * libm::sin(t), 0.0];
        }
        assert!(self_crossing(&twice).is_some());
        // A figure eight lifted out of its plane is simple seen along its vector area
        // (the x axis: seen from above its two lobes' areas cancel); so are 3 points.
        let mut eight = [[0.0; 3]; 48];
        for (i, q) in eight.iter_mut().enumerate() {
            let t = TAU * i as f64 / 48.0;
            *q = [libm::sin(2.0 * t), libm::sin(t), 0.1 * libm::cos(t)];
        }
        assert_eq!(self_crossing(&eight), None);
        assert_eq!(self_crossing(&eight[..3]), None);
    }

    #[test]
    fn linked_rings_have_linking_number_one() {
        let a = circle([0.0; 3], X, Y);
        // Through a's disk: linked, and the other way round the opposite sign.
        let b = circle(X, X, Z);
        let mut b_reversed = b;
        b_reversed.reverse();
        assert_eq!(linking_number(&a, &b).abs(), 1);
        assert_eq!(linking_number(&a, &b), -linking_number(&a, &b_reversed));
        assert_eq!(linking_number(&a, &b), linking_number(&b, &a));
        // Coaxial rings (a catenoid's), one inside the other, side by side: not linked.
        assert_eq!(linking_number(&a, &circle([0.0, 0.0, 0.7], X, Y)), 0);
        let inner = circle([0.0; 3], [0.5, 0.0, 0.0], [0.0, 0.5, 0.0]);
        assert_eq!(linking_number(&a, &inner), 0);
        assert_eq!(linking_number(&a, &circle([3.0, 0.0, 0.0], X, Z)), 0);
    }
}
