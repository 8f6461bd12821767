//! The quartic box spline: the twelve basis functions of a regular Loop patch and their
//! first and second derivatives (`docs/design.md`, Box-spline patches; Stam 1998).

use crate::scalar::Scalar;

/// `C` of `B = C m / 12`, rows B0..B11, columns the monomials
/// `1, s, t, s^2, st, t^2, s^3, s^2 t, s t^2, t^3, s^4, s^3 t, s^2 t^2, s t^3, t^4`.
const C: [[i8; 15]; 12] = [
    [1, -2, -4, 0, 6, 6, 2, 0, -6, -4, -1, -2, 0, 2, 1],
    [1, 2, -2, 0, -6, 0, -4, 0, 6, 2, 2, 4, 0, -2, -1],
    [0, 0, 0, 0, 0, 0, 2, 0, 0, 0, -1, -2, 0, 0, 0],
    [1, -4, -2, 6, 6, 0, -4, -6, 0, 2, 1, 2, 0, -2, -1],
    [6, 0, 0, -12, -12, -12, 8, 12, 12, 8, -1, -2, 0, -2, -1],
    [1, 4, 2, 6, 6, 0, -4, -6, -12, -4, -1, -2, 0, 4, 2],
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 2, 0, 0, 0],
    [1, -2, 2, 0, -6, 0, 2, 6, 0, -4, -1, -2, 0, 4, 2],
    [1, 2, 4, 0, 6, 6, -4, -12, -6, -4, 2, 4, 0, -2, -1],
    [0, 0, 0, 0, 0, 0, 2, 6, 6, 2, -1, -2, 0, -2, -1],
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, -2, -1],
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 1],
];

/// Value and derivatives of the twelve basis functions at `(s, t)`:
/// `out[i] = [B, B_s, B_t, B_ss, B_st, B_tt]` of basis function `i`.
pub fn basis<T: Scalar>(s: T, t: T) -> [[T; 6]; 12] {
    let z = T::ZERO;
    let one = T::ONE;
    let n = |x: f64| T::from_f64(x);
    let (s2, t2, st) = (s * s, t * t, s * t);
    let (s3, t3) = (s2 * s, t2 * t);
    let m = [
        one,
        s,
        t,
        s2,
        st,
        t2,
        s3,
        s2 * t,
        s * t2,
        t3,
        s2 * s2,
        s3 * t,
        s2 * t2,
        s * t3,
        t2 * t2,
    ];
    let ms = [
        z,
        one,
        z,
        n(2.0) * s,
        t,
        z,
        n(3.0) * s2,
        n(2.0) * st,
        t2,
        z,
        n(4.0) * s3,
        n(3.0) * s2 * t,
        n(2.0) * s * t2,
        t3,
        z,
    ];
    let mt = [
        z,
        z,
        one,
        z,
        s,
        n(2.0) * t,
        z,
        s2,
        n(2.0) * st,
        n(3.0) * t2,
        z,
        s3,
        n(2.0) * s2 * t,
        n(3.0) * s * t2,
        n(4.0) * t3,
    ];
    let mss = [
        z,
        z,
        z,
        n(2.0),
        z,
        z,
        n(6.0) * s,
        n(2.0) * t,
        z,
        z,
        n(12.0) * s2,
        n(6.0) * st,
        n(2.0) * t2,
        z,
        z,
    ];
    let mst = [
        z,
        z,
        z,
        z,
        one,
        z,
        z,
        n(2.0) * s,
        n(2.0) * t,
        z,
        z,
        n(3.0) * s2,
        n(4.0) * st,
        n(3.0) * t2,
        z,
    ];
    let mtt = [
        z,
        z,
        z,
        z,
        z,
        n(2.0),
        z,
        z,
        n(2.0) * s,
        n(6.0) * t,
        z,
        z,
        n(2.0) * s2,
        n(6.0) * st,
        n(12.0) * t2,
    ];
    let twelfth = T::ONE / n(12.0);
    let mut out = [[z; 6]; 12];
    for (i, row) in C.iter().enumerate() {
        let mut acc = [z; 6];
        for j in 0..15 {
            if row[j] == 0 {
                continue;
            }
            let c = n(row[j] as f64);
            acc[0] += c * m[j];
            acc[1] += c * ms[j];
            acc[2] += c * mt[j];
            acc[3] += c * mss[j];
            acc[4] += c * mst[j];
            acc[5] += c * mtt[j];
        }
        for k in 0..6 {
            out[i][k] = acc[k] * twelfth;
        }
    }
    out
}
