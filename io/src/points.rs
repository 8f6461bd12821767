//! The `eval` points file: one `face u v` line per point (0-based triangles, `#`
//! comments), every line checked against the mesh before anything is evaluated.

use anyhow::{bail, Result};
use soapfilm_core::Scalar;
use std::str::FromStr;

/// A parameter point of a face: `(u, v)` with `u, v >= 0`, `u + v <= 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FacePoint<T> {
    /// The face (0-based triangle).
    pub face: usize,
    /// First barycentric parameter.
    pub u: T,
    /// Second barycentric parameter.
    pub v: T,
}

/// The points of a points file `name` (for messages) for a mesh of `faces` triangles;
/// the first bad line is the error (`NAME:LINE: problem`).
pub fn parse_points<T: Scalar + FromStr>(
    text: &str,
    name: &str,
    faces: usize,
) -> Result<Vec<FacePoint<T>>> {
    let mut pts = vec![];
    for (i, raw) in text.lines().enumerate() {
        let at = format!("{name}:{}", i + 1);
        let l = raw.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        let toks: Vec<&str> = l.split_whitespace().collect();
        let [f, u, v] = toks[..] else {
            bail!("{at}: expected `face u v`");
        };
        let Ok(face) = f.parse::<usize>() else {
            bail!("{at}: bad face number `{f}`");
        };
        let (Ok(pu), Ok(pv)) = (u.parse::<T>(), v.parse::<T>()) else {
            bail!("{at}: bad u or v in `{u} {v}`");
        };
        if face >= faces {
            bail!("{at}: face {face} does not exist (the mesh has {faces} faces)");
        }
        if !(pu >= T::ZERO && pv >= T::ZERO && pu + pv <= T::ONE) {
            bail!("{at}: point ({u}, {v}) is outside the face (need u >= 0, v >= 0, u + v <= 1)");
        }
        pts.push(FacePoint { face, u: pu, v: pv });
    }
    Ok(pts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_points_or_one_error_naming_the_line() {
        let p = parse_points::<f64>("# c\n0 0.25 0.5\n\n1 0 1 # edge\n", "p", 2).unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(
            p[1],
            FacePoint {
                face: 1,
                u: 0.0,
                v: 1.0
            }
        );
        let err = |t: &str| format!("{:#}", parse_points::<f32>(t, "p", 2).unwrap_err());
        assert_eq!(err("0 0.1\n"), "p:1: expected `face u v`");
        assert_eq!(err("\n-1 0 0\n"), "p:2: bad face number `-1`");
        assert_eq!(err("0 x 0\n"), "p:1: bad u or v in `x 0`");
        assert_eq!(
            err("2 0 0\n"),
            "p:1: face 2 does not exist (the mesh has 2 faces)"
        );
        assert!(err("0 0.6 0.6\n").contains("is outside the face"));
        assert!(err("0 NaN 0\n").contains("is outside the face"));
    }
}
