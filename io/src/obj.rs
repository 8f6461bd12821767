//! The strict Wavefront OBJ pass: boundary-loop files (`l` loops) and the models' own
//! files, in file order with line-numbered errors; and the tag lines every OBJ reader shares
//! (`# corners:`, `# corner-angles:`, `# concave-flatness:`, `# points:`). Face files
//! from users go through [`crate::input`] (checks, welding).

use anyhow::{bail, Context, Result};

/// A mesh as read from a file.
pub struct ObjMesh {
    /// Vertex positions, in file order.
    pub positions: Vec<[f64; 3]>,
    /// Triangles, 0-based, in file order.
    pub faces: Vec<[u32; 3]>,
}

/// What an OBJ file holds: a control mesh (`f` records) or boundary loops (`l`).
pub struct ObjFile {
    /// Vertex positions, in file order.
    pub positions: Vec<[f64; 3]>,
    /// Triangles, 0-based.
    pub faces: Vec<[u32; 3]>,
    /// Closed polylines (`l a b ... a`, the repeated end dropped), 0-based.
    pub loops: Vec<Vec<u32>>,
    /// Vertices named by `# corners: i j ...` lines (1-based in the file, 0-based here).
    pub corners: Vec<u32>,
    /// Corner sector angles from `# corner-angles: i:deg ...` lines: vertex (0-based here)
    /// and angle in radians.
    pub corner_angles: Vec<(u32, f64)>,
    /// `# concave-flatness: on`: the file asks for Biermann's flatness modification at
    /// concave corners, as `--concave-flatness` does (a solved control mesh records it).
    pub concave_flatness: bool,
    /// `# points: control` or `# points: on-curve`: what the points of the `l` loops are
    /// (`None`: the file does not say).
    pub points: Option<Points>,
    /// Corners among `corners` that `on_curve::fit_file` found as kinks of the points'
    /// polyline, with the turn (degrees); empty as read.
    pub kinked: Vec<(u32, f64)>,
    /// Notes on what was read (a repeated last point dropped), for the user.
    pub notes: Vec<String>,
}

/// What the points of a file's `l` loops are, as its `# points:` line says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Points {
    /// `control`: the cubic B-spline control points of the boundary.
    Control,
    /// `on-curve`: points on the wanted boundary curve.
    OnCurve,
}

/// The value of a `# points:` line: `control` or `on-curve`.
pub(crate) fn parse_points(value: &str, line: usize) -> Result<Points> {
    match value.trim() {
        "control" => Ok(Points::Control),
        "on-curve" => Ok(Points::OnCurve),
        other => bail!("line {line}: points `{other}` is not `control` or `on-curve`"),
    }
}

/// Corner angles are accepted in `(0, MAX_CORNER_DEGREES)` degrees, in every format and
/// on the command line: a boundary corner spans less than 360, a corner inside the mesh
/// about 360 (the core takes `(0, 4 pi)`).
pub const MAX_CORNER_DEGREES: f64 = 720.0;

/// Whether `d` degrees is an angle a corner can be given.
pub fn is_corner_degrees(d: f64) -> bool {
    d > 0.0 && d < MAX_CORNER_DEGREES
}

/// The value of a `# concave-flatness:` line: `on` or `off`.
pub(crate) fn parse_switch(value: &str, line: usize) -> Result<bool> {
    match value.trim() {
        "on" => Ok(true),
        "off" => Ok(false),
        other => bail!("line {line}: concave-flatness `{other}` is not `on` or `off`"),
    }
}

/// Parses the entries of a `# corner-angles:` line: `vertex:degrees` pairs, the vertex
/// 1-based (as in `f` and `l`), the angle in `(0, MAX_CORNER_DEGREES)` (a corner inside
/// the mesh turns about 360 degrees).
pub(crate) fn parse_corner_angle_list(
    list: &str,
    nv: usize,
    line: usize,
) -> Result<Vec<(usize, f64)>> {
    let mut out = vec![];
    for tok in list.split_whitespace() {
        let (v, deg) = tok.split_once(':').with_context(|| {
            format!("line {line}: corner angle `{tok}` is not `vertex:degrees`")
        })?;
        let i = parse_index(v, nv, line)? as usize;
        let d: f64 = deg
            .parse()
            .with_context(|| format!("line {line}: corner angle `{deg}` is not a number"))?;
        if !is_corner_degrees(d) {
            bail!(
                "line {line}: corner angle {deg} is not between 0 and {MAX_CORNER_DEGREES} degrees"
            );
        }
        out.push((i, d.to_radians()));
    }
    Ok(out)
}

/// Degrees `d` with `d.to_radians() == radians` when one lies within a few ulps of
/// `radians.to_degrees()` (how [`parse_corner_angle_list`] converts), else that value:
/// written angles read back as the same radians.
pub(crate) fn degrees_reading_back_as(radians: f64) -> f64 {
    let d = radians.to_degrees();
    for k in 0..=8i64 {
        for c in [k, -k] {
            let t = f64::from_bits((d.to_bits() as i64 + c) as u64);
            if t.to_radians() == radians {
                return t;
            }
        }
    }
    d
}

fn parse_index(tok: &str, nv: usize, line: usize) -> Result<u32> {
    let first = tok.split('/').next().unwrap_or("");
    let i: i64 = first
        .parse()
        .with_context(|| format!("line {line}: bad vertex index `{tok}`"))?;
    let idx = if i > 0 {
        i - 1
    } else if i < 0 {
        nv as i64 + i
    } else {
        bail!("line {line}: vertex index 0 (OBJ indices start at 1)");
    };
    if idx < 0 || idx as usize >= nv {
        bail!("line {line}: vertex index {i} out of range (the file has {nv} vertices so far)");
    }
    Ok(idx as u32)
}

/// A boundary loop is a simple closed polygon: no vertex (nor two vertices at the same
/// position) comes back later in the loop. (A loop that goes round the same few points
/// again and again would be spanned by a disk of thousands of folded faces.) A point
/// repeating the one just before it, or the last repeating the first, is left to the
/// builders and the fitter, whose errors say which edge has no length.
fn check_simple_loop(idx: &[u32], positions: &[[f64; 3]], line: usize) -> Result<()> {
    let n = idx.len();
    let mut seen = std::collections::HashMap::with_capacity(n);
    for (k, &v) in idx.iter().enumerate() {
        // Equal coordinates have equal keys (-0.0 and 0.0 are one).
        let key = positions[v as usize].map(|c| if c == 0.0 { 0u64 } else { c.to_bits() });
        // The latest place of this point, and its vertex there.
        let Some(&(j, first)) = seen.get(&key) else {
            seen.insert(key, (k, v));
            continue;
        };
        seen.insert(key, (k, v));
        if k > j + 1 && !(j == 0 && k == n - 1) {
            if first == v {
                bail!(
                    "line {line}: the boundary loop visits vertex {} twice",
                    v + 1
                );
            }
            bail!(
                "line {line}: the boundary loop visits vertices {} and {}, which are the same point",
                first + 1,
                v + 1
            );
        }
    }
    Ok(())
}

/// Parses OBJ text. Faces must be triangles; `l` records are closed boundary loops of
/// B-spline control points (the last index may repeat the first; no other point may
/// repeat); a comment line
/// `# corners: 3 7` marks vertices (1-based, as in `f` and `l`) as corners, and
/// `# corner-angles: 3:90 7:120` gives corners their sector angles in degrees, and
/// `# points: on-curve` (or `control`) says what the loops' points are. `vt`, `vn`,
/// `o`, `g`, `s`, `usemtl`, `mtllib` and other comments are ignored.
pub fn parse_any(text: &str) -> Result<ObjFile> {
    let mut positions = vec![];
    let mut faces = vec![];
    let mut loops = vec![];
    let mut corners = vec![];
    let mut corner_angles = vec![];
    let mut concave_flatness = false;
    let mut points = None;
    let mut notes = vec![];
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        if let Some(rest) = raw.trim().strip_prefix('#') {
            if let Some(value) = rest.trim().strip_prefix("concave-flatness:") {
                concave_flatness = parse_switch(value, line)?;
            }
            if let Some(value) = rest.trim().strip_prefix("points:") {
                points = Some(parse_points(value, line)?);
            }
            if let Some(list) = rest.trim().strip_prefix("corners:") {
                for tok in list.split_whitespace() {
                    corners.push(parse_index(tok, positions.len(), line)?);
                }
            }
            if let Some(list) = rest.trim().strip_prefix("corner-angles:") {
                for (v, a) in parse_corner_angle_list(list, positions.len(), line)? {
                    corner_angles.push((v as u32, a));
                }
            }
            continue;
        }
        let l = raw.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        let mut it = l.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut p = [0.0f64; 3];
                for (k, slot) in p.iter_mut().enumerate() {
                    let tok = it
                        .next()
                        .with_context(|| format!("line {line}: vertex needs 3 coordinates"))?;
                    *slot = tok.parse().with_context(|| {
                        format!("line {line}: coordinate {} `{tok}` is not a number", k + 1)
                    })?;
                    if !slot.is_finite() {
                        bail!("line {line}: coordinate {} is not finite", k + 1);
                    }
                }
                positions.push(p);
            }
            Some("f") => {
                let toks: Vec<&str> = it.collect();
                if toks.len() != 3 {
                    bail!(
                        "line {line}: face with {} vertices; only triangles are supported",
                        toks.len()
                    );
                }
                let mut f = [0u32; 3];
                for k in 0..3 {
                    f[k] = parse_index(toks[k], positions.len(), line)?;
                }
                faces.push(f);
            }
            Some("l") => {
                let mut idx = vec![];
                for tok in it {
                    idx.push(parse_index(tok, positions.len(), line)?);
                }
                if idx.len() > 1 && idx.first() == idx.last() {
                    idx.pop();
                }
                // A last point at the first one's position closes the loop again: it
                // would be an edge of no length.
                if idx.len() > 3
                    && positions[idx[0] as usize] == positions[idx[idx.len() - 1] as usize]
                {
                    idx.pop();
                    notes.push(format!(
                        "loop {}: the last point repeats the first; dropped",
                        loops.len() + 1
                    ));
                }
                if idx.len() < 3 {
                    bail!("line {line}: a boundary loop needs at least 3 points");
                }
                check_simple_loop(&idx, &positions, line)?;
                loops.push(idx);
            }
            Some("vt" | "vn" | "vp" | "o" | "g" | "s" | "usemtl" | "mtllib") => {}
            Some(other) => bail!("line {line}: unknown OBJ record `{other}`"),
            None => {}
        }
    }
    Ok(ObjFile {
        positions,
        faces,
        loops,
        corners,
        corner_angles,
        concave_flatness,
        points,
        kinked: vec![],
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_boundary_loop_that_comes_back_to_a_point_is_refused() {
        let square = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";
        assert_eq!(
            parse_any(&format!("{square}l 1 2 3 4 1\n")).unwrap().loops[0].len(),
            4
        );
        let err = |t: &str| format!("{:#}", parse_any(t).err().expect("an error"));
        assert_eq!(
            err(&format!("{square}l 1 2 3 1 4\n")),
            "line 5: the boundary loop visits vertex 1 twice"
        );
        assert_eq!(
            err(&format!("{square}v 1 0 -0\nl 1 2 3 4 5\n")),
            "line 6: the boundary loop visits vertices 2 and 5, which are the same point"
        );
        // A point on the one before it is the builders' and the fitter's to name.
        assert!(parse_any(&format!("{square}l 1 2 2 2 3 4\n")).is_ok());
        // The first point repeated at the end as another vertex: dropped with a note.
        let f = parse_any(&format!("{square}v 0 0 0\nl 1 2 3 4 5\n")).unwrap();
        assert_eq!(f.loops, [vec![0, 1, 2, 3]]);
        assert_eq!(
            f.notes,
            ["loop 1: the last point repeats the first; dropped"]
        );
        // 4 KB of a loop round three points 666 times: its disk took over five minutes to
        // build (the sector disk's harmonic interior costs n^3 for n points).
        let text = format!("v 0 0 0\nv 1 0 0\nv 0 1 0\nl {}\n", "1 2 3 ".repeat(666));
        assert!(text.len() < 4100);
        assert_eq!(
            err(&text),
            "line 4: the boundary loop visits vertex 1 twice"
        );
    }

    #[test]
    fn a_points_line_says_what_the_points_are() {
        let square = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nl 1 2 3 4\n";
        assert_eq!(parse_any(square).unwrap().points, None);
        for (line, want) in [("control", Points::Control), ("on-curve", Points::OnCurve)] {
            let f = parse_any(&format!("# points: {line}\n{square}")).unwrap();
            assert_eq!(f.points, Some(want));
        }
        let e = parse_any(&format!("{square}#points: knots\n"))
            .err()
            .unwrap();
        assert_eq!(
            format!("{e:#}"),
            "line 6: points `knots` is not `control` or `on-curve`"
        );
    }
}
