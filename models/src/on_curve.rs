//! Boundaries from points on the wanted curve: each `l` loop's points become the B-spline
//! control points whose limit passes through them (`soapfilm_core::fit`), span by span.
//!
//! Corners split a loop into open spans fitted separately (the limit of a span between
//! two corners starts and ends at them); a loop without corners is fitted as one closed
//! B-spline. Corners come from `# corners:` lines and from kinks of the polyline through
//! the points (`--kink`).

use anyhow::{anyhow, Result};
use soapfilm_core::fit::{self, FitError};
use soapfilm_io::obj::ObjFile;

/// Control points of a closed loop whose limit passes through `curve`.
pub fn fit_closed(curve: &[[f64; 3]]) -> Result<Vec<[f64; 3]>, FitError> {
    let mut p = vec![[0.0; 3]; curve.len()];
    fit::fit_closed(curve, &mut p)?;
    Ok(p)
}

/// Control points of an open span between two corners whose limit passes through
/// `curve` (the ends are the corners).
pub fn fit_open(curve: &[[f64; 3]]) -> Result<Vec<[f64; 3]>, FitError> {
    let mut p = vec![[0.0; 3]; curve.len()];
    let mut w = vec![0.0; fit::work_len(curve.len())];
    fit::fit_open(curve, &mut p, &mut w)?;
    Ok(p)
}

/// Control points of a closed loop through `curve` with corners at the (sorted, distinct)
/// loop positions `corners`.
pub fn fit_loop(curve: &[[f64; 3]], corners: &[u32]) -> Result<Vec<[f64; 3]>, FitError> {
    let mut p = vec![[0.0; 3]; curve.len()];
    let mut w = vec![0.0; fit::work_len(curve.len())];
    fit::fit_loop(curve, corners, &mut p, &mut w)?;
    Ok(p)
}

/// Describes a fitting error of loop `li` (0-based) of a file, naming points by their
/// 1-based OBJ vertex numbers.
fn describe(e: FitError, name: &str, li: usize, l: &[u32]) -> anyhow::Error {
    let vertex = |k: u32| l.get(k as usize).map(|&v| v + 1).unwrap_or(0);
    let what = match e {
        FitError::NonFinite { point } => {
            format!("vertex {}: a coordinate is NaN or infinite", vertex(point))
        }
        FitError::Repeated { point } => format!(
            "vertex {} lies on the point before it in the loop (repeated point)",
            vertex(point)
        ),
        FitError::Corner { corner } => format!("vertex {}: bad corner", vertex(corner)),
        other => other.to_string(),
    };
    anyhow!("{name}: boundary loop {}: {what}", li + 1)
}

/// A copy of `file` whose loops hold fitted control points instead of points on the
/// curve: every loop gets its own new vertices (so a vertex shared between loops is no
/// problem), `# corners:` vertices and kinks of the point polyline sharper than
/// `kink_deg` degrees (0: none) become corners of the result. Errors name the file, the
/// loop and the vertex.
pub fn fit_file(file: &ObjFile, kink_deg: f64, name: &str) -> Result<ObjFile> {
    if !file.faces.is_empty() {
        return Err(anyhow!(
            "{name}: `--points on-curve` applies to boundary loops (`l` records), and this file holds faces"
        ));
    }
    let mut out = ObjFile {
        positions: vec![],
        faces: vec![],
        loops: vec![],
        corners: vec![],
        corner_angles: vec![],
        concave_flatness: file.concave_flatness,
        points: Some(soapfilm_io::obj::Points::Control),
        kinked: vec![],
        notes: vec![],
    };
    for (li, l) in file.loops.iter().enumerate() {
        let curve: Vec<[f64; 3]> = l.iter().map(|&i| file.positions[i as usize]).collect();
        let mut corners: Vec<u32> = l
            .iter()
            .enumerate()
            .filter(|(_, v)| file.corners.contains(v))
            .map(|(k, _)| k as u32)
            .collect();
        let base = out.positions.len() as u32;
        if curve.windows(2).all(|w| w[0] != w[1]) {
            for (k, turn) in crate::initial::kink_turns(&curve, kink_deg) {
                if !corners.contains(&(k as u32)) {
                    out.kinked.push((base + k as u32, turn));
                }
                corners.push(k as u32);
            }
        }
        corners.sort_unstable();
        corners.dedup();
        let control = fit_loop(&curve, &corners).map_err(|e| describe(e, name, li, l))?;
        out.positions.extend(control);
        out.loops
            .push((0..l.len() as u32).map(|k| base + k).collect());
        out.corners.extend(corners.iter().map(|&k| base + k));
        for &(v, a) in &file.corner_angles {
            if let Some(k) = l.iter().position(|&x| x == v) {
                out.corner_angles.push((base + k as u32, a));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limit(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|k| (a[k] + 4.0 * b[k] + c[k]) / 6.0)
    }

    #[test]
    fn fitted_file_interpolates_its_points_and_keeps_corners() {
        let text = "v 0 0 0\nv 1 0 0\nv 2 0.2 0\nv 2 1 0\nv 1 1.1 0\nv 0 1 0\nv -0.1 0.5 0\n\
                    # corners: 1\nl 1 2 3 4 5 6 7 1\n";
        let file = soapfilm_io::obj::parse_any(text).unwrap();
        let out = fit_file(&file, 40.0, "t.obj").unwrap();
        assert_eq!(out.loops, vec![(0..7).collect::<Vec<u32>>()]);
        // Vertex 1 by directive (and a kink); the polyline turns by more than 40 degrees
        // at vertices 3, 4 and 6 too, by 11 to 23 degrees elsewhere.
        assert_eq!(out.corners, vec![0, 2, 3, 5]);
        let p = &out.positions;
        for k in 0..7 {
            let want = file.positions[k];
            let got = if out.corners.contains(&(k as u32)) {
                p[k]
            } else {
                limit(p[(k + 6) % 7], p[k], p[(k + 1) % 7])
            };
            for d in 0..3 {
                assert!((got[d] - want[d]).abs() < 1e-14, "point {k}");
            }
        }
    }

    #[test]
    fn errors_name_file_loop_and_vertex() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3 4\n";
        let file = soapfilm_io::obj::parse_any(text).unwrap();
        let e = match fit_file(&file, 0.0, "t.obj") {
            Err(e) => e.to_string(),
            Ok(_) => panic!("a repeated point must be an error"),
        };
        assert!(
            e.contains("t.obj") && e.contains("loop 1") && e.contains("vertex 3"),
            "{e}"
        );
        let faces = soapfilm_io::obj::parse_any("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert!(fit_file(&faces, 0.0, "m.obj").is_err());
    }
}
