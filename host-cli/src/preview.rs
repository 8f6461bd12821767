//! `--preview FILE.png`: the tessellated limit surface rendered with tiny-skia — Lambert
//! shading times a mean-curvature colour, the boundary drawn as lines, a fixed camera.
//!
//! The camera is orthographic, looking down at the centre of the surface's bounding box
//! from azimuth -60 degrees and elevation 35 degrees (z up), and frames the projected box
//! with a margin. Triangles are sorted by depth and painted back to front (painter's
//! algorithm), each filled and outlined in its own colour, anti-aliased. Lighting is
//! two-sided (a surface is seen from either side): `0.3 + 0.7 |n . l|` with the light
//! above and to the left of the viewer. The colour is [`soapfilm_io::surface`]'s diverging map
//! (blue negative, white zero, red positive) on a fixed physical scale: it saturates at
//! `|H| = 1 / D`, with `D` the diagonal of the bounding box, so a minimal surface looks
//! white and a deviation shows in proportion to its size, whatever the model's units.

use anyhow::{anyhow, bail, Result};
use soapfilm_core::mesh::ControlMesh;
use soapfilm_core::Scalar;
use soapfilm_io::atomic::write_atomically;
use soapfilm_io::surface::{curvature_colour_srgb, tessellate, Tessellation};
use std::path::Path;
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// About how many triangles a preview tessellates the surface into (at most 8 and at
/// least 2 samples per control edge).
const TARGET_TRIANGLES: usize = 60_000;

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

/// The fixed camera: unit vectors to the right, up (on screen) and toward the viewer.
fn camera() -> ([f64; 3], [f64; 3], [f64; 3]) {
    let (az, el) = ((-60.0f64).to_radians(), 35.0f64.to_radians());
    let toward = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
    let right = unit(cross([0.0, 0.0, 1.0], toward));
    let up = cross(toward, right);
    (right, up, toward)
}

/// Parses `WxH` (e.g. `480x360`).
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| anyhow!("--preview-size `{s}`: expected WIDTHxHEIGHT, e.g. 640x480"))?;
    let parse = |t: &str| -> Result<u32> {
        let v: u32 = t
            .trim()
            .parse()
            .map_err(|_| anyhow!("--preview-size `{s}`: `{t}` is not a whole number"))?;
        if !(16..=8192).contains(&v) {
            bail!("--preview-size `{s}`: sides must be 16 to 8192 pixels");
        }
        Ok(v)
    };
    Ok((parse(w)?, parse(h)?))
}

/// Renders `t` into a `width` x `height` picture.
pub fn render(t: &Tessellation, width: u32, height: u32) -> Result<Pixmap> {
    let mut pixmap =
        Pixmap::new(width, height).ok_or_else(|| anyhow!("preview: bad size {width}x{height}"))?;
    pixmap.fill(Color::from_rgba8(250, 250, 250, 255));
    if t.positions.is_empty() || t.triangles.is_empty() {
        bail!("preview: the surface has no triangles");
    }
    let (right, up, toward) = camera();
    let light = unit([
        toward[0] + 0.5 * up[0] - 0.4 * right[0],
        toward[1] + 0.5 * up[1] - 0.4 * right[1],
        toward[2] + 0.5 * up[2] - 0.4 * right[2],
    ]);
    let centre = [0, 1, 2].map(|k| 0.5 * (t.min[k] + t.max[k]));
    let diagonal = dot(sub(t.max, t.min), sub(t.max, t.min)).sqrt();
    let scale_h = if diagonal > 0.0 { 1.0 / diagonal } else { 1.0 };
    // Screen coordinates (before fitting) and depth toward the viewer.
    let proj: Vec<(f64, f64, f64)> = t
        .positions
        .iter()
        .map(|&p| {
            let d = sub(p, centre);
            (dot(d, right), dot(d, up), dot(d, toward))
        })
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y, _) in &proj {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let margin = 0.06 * f64::from(width.min(height));
    let span = ((x1 - x0) / (f64::from(width) - 2.0 * margin))
        .max((y1 - y0) / (f64::from(height) - 2.0 * margin));
    let s = if span > 0.0 { 1.0 / span } else { 1.0 };
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let screen = |i: u32| -> (f32, f32) {
        let (x, y, _) = proj[i as usize];
        (
            (f64::from(width) / 2.0 + s * (x - cx)) as f32,
            (f64::from(height) / 2.0 - s * (y - cy)) as f32,
        )
    };
    // Back to front: smallest depth toward the viewer first.
    let mut order: Vec<(f64, usize)> = t
        .triangles
        .iter()
        .enumerate()
        .map(|(k, tri)| (tri.iter().map(|&i| proj[i as usize].2).sum::<f64>(), k))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let outline = Stroke {
        width: 0.8,
        ..Stroke::default()
    };
    let mut paint = Paint {
        anti_alias: true,
        ..Paint::default()
    };
    for &(_, k) in &order {
        let tri = t.triangles[k];
        let mut n = [0.0; 3];
        let mut h = 0.0;
        for &i in &tri {
            let m = t.normals[i as usize];
            n = [n[0] + m[0], n[1] + m[1], n[2] + m[2]];
            h += t.mean_curvature[i as usize] / 3.0;
        }
        let len = dot(n, n).sqrt();
        let lambert = if len > 0.0 {
            (dot(n, light) / len).abs()
        } else {
            0.0
        };
        let shade = 0.3 + 0.7 * lambert;
        let [r, g, b] = curvature_colour_srgb(h, scale_h).map(|c| (f64::from(c) * shade) as u8);
        paint.set_color_rgba8(r, g, b, 255);
        let mut pb = PathBuilder::new();
        let (a, bb, c) = (screen(tri[0]), screen(tri[1]), screen(tri[2]));
        pb.move_to(a.0, a.1);
        pb.line_to(bb.0, bb.1);
        pb.line_to(c.0, c.1);
        pb.close();
        if let Some(path) = pb.finish() {
            pixmap.fill_path(
                &path,
                &paint,
                FillRule::Winding,
                Transform::identity(),
                None,
            );
            // The outline closes the anti-aliasing seams between neighbours.
            pixmap.stroke_path(&path, &paint, &outline, Transform::identity(), None);
        }
    }
    let boundary = Stroke {
        width: 2.0,
        ..Stroke::default()
    };
    paint.set_color_rgba8(25, 25, 35, 255);
    for l in &t.boundary {
        let mut pb = PathBuilder::new();
        for (j, &i) in l.iter().enumerate() {
            let (x, y) = screen(i);
            if j == 0 {
                pb.move_to(x, y);
            } else {
                pb.line_to(x, y);
            }
        }
        pb.close();
        if let Some(path) = pb.finish() {
            pixmap.stroke_path(&path, &paint, &boundary, Transform::identity(), None);
        }
    }
    Ok(pixmap)
}

/// PNG bytes of an RGB8 image.
pub fn png_from_rgb(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>> {
    let mut pixmap =
        Pixmap::new(width, height).ok_or_else(|| anyhow!("bad size {width}x{height}"))?;
    for (px, c) in pixmap
        .data_mut()
        .chunks_exact_mut(4)
        .zip(rgb.chunks_exact(3))
    {
        px.copy_from_slice(&[c[0], c[1], c[2], 255]);
    }
    pixmap.encode_png().map_err(|e| anyhow!("PNG: {e}"))
}

/// Samples per control edge for a preview of a mesh of `faces` control faces.
fn samples_for(faces: usize) -> usize {
    let per_face = TARGET_TRIANGLES as f64 / faces.max(1) as f64;
    (per_face.sqrt().round() as usize).clamp(2, 8)
}

/// Checks that `path` is a `.png` name (before a long run, not after it).
pub fn check_path(path: &Path) -> Result<()> {
    match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("png") => Ok(()),
        _ => bail!(
            "{}: a preview is written as PNG; give a `.png` file name",
            path.display()
        ),
    }
}

/// Renders the limit surface of `mesh` and writes it as PNG (atomically).
pub fn write_preview<T: Scalar>(
    mesh: &ControlMesh<'_, T>,
    path: &Path,
    (width, height): (u32, u32),
) -> Result<()> {
    check_path(path)?;
    let t = tessellate(mesh, samples_for(mesh.face_count()))?;
    let pixmap = render(&t, width, height)?;
    let png = pixmap.encode_png().map_err(|e| anyhow!("PNG: {e}"))?;
    write_atomically(path, &png)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_is_orthonormal_and_z_is_up() {
        let (r, u, t) = camera();
        for (a, b) in [(r, u), (u, t), (t, r)] {
            assert!(dot(a, b).abs() < 1e-12);
        }
        for a in [r, u, t] {
            assert!((dot(a, a) - 1.0).abs() < 1e-12);
        }
        assert!(u[2] > 0.0 && r[2].abs() < 1e-12);
    }

    #[test]
    fn sizes_parse_and_bad_ones_are_errors() {
        assert_eq!(parse_size("480x360").unwrap(), (480, 360));
        for bad in ["480", "ax3", "0x10", "480x99999", ""] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn preview_density_is_bounded() {
        assert_eq!(samples_for(1), 8);
        assert_eq!(samples_for(100_000), 2);
    }
}
