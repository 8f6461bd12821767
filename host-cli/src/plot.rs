//! Plots (plotters): the convergence of one flow run (`--plot`) and max |H| against level
//! for the paper's models beside the paper's values (`soapfilm table --plot`).
//!
//! The format follows the file name: `.svg` (text as SVG `<text>`, the viewer's sans-serif
//! font) or `.png` (text rasterized from the embedded DejaVu Sans). Files are written
//! atomically.

use crate::progress::StepRow;
use anyhow::{anyhow, bail, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use soapfilm_io::atomic::write_atomically;
use std::path::Path;
use std::sync::Once;

/// Size of every plot, pixels (SVG user units).
pub const PLOT_SIZE: (u32, u32) = (800, 600);

/// The plot formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Svg,
    Png,
}

fn format_of(path: &Path) -> Result<Format> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .as_deref()
    {
        Some("svg") => Ok(Format::Svg),
        Some("png") => Ok(Format::Png),
        _ => bail!(
            "{}: a plot is written as `.svg` or `.png`; give one of those extensions",
            path.display()
        ),
    }
}

/// Registers the embedded font for plotters' text layout (once per process).
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // DejaVu Sans is a valid TrueType font; registration cannot fail on it.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Writes a plot drawn by `svg` or `png` (the same drawing for both backends).
fn write_plot<FS, FP>(path: &Path, svg: FS, png: FP) -> Result<()>
where
    FS: FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
    FP: FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
{
    register_font();
    let (w, h) = PLOT_SIZE;
    let bytes = match format_of(path)? {
        Format::Svg => {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, (w, h)).into_drawing_area();
                svg(&root)?;
                root.present().map_err(|e| anyhow!("plot: {e}"))?;
            }
            text.into_bytes()
        }
        Format::Png => {
            let mut rgb = vec![0u8; (w * h * 3) as usize];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
                png(&root)?;
                root.present().map_err(|e| anyhow!("plot: {e}"))?;
            }
            crate::preview::png_from_rgb(&rgb, w, h)?
        }
    };
    write_atomically(path, &bytes)
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("plot: {e}")
}

/// A range for a log axis covering the positive values of `v`, widened to whole decades.
fn log_range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for x in v.filter(|x| *x > 0.0 && x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if hi == 0.0 {
        return (1e-3, 1.0);
    }
    let lo = 10f64.powf(lo.log10().floor());
    let hi = 10f64.powf(hi.log10().ceil());
    if lo >= hi {
        (lo / 10.0, hi * 10.0)
    } else {
        (lo, hi)
    }
}

/// The convergence of a run: max change and max normal change per step (log axis) with
/// the stop tolerance dashed, and the area per step.
fn draw_convergence<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    steps: &[StepRow],
    tolerance: f64,
) -> Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
    let (top, bottom) = root.split_vertically((62).percent());
    let last = steps.last().map(|r| r.step).unwrap_or(1).max(2);
    let (lo, hi) = log_range(
        steps
            .iter()
            .flat_map(|r| [r.max_change, r.max_normal_change])
            .chain([tolerance]),
    );
    let mut chart = ChartBuilder::on(&top)
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .build_cartesian_2d(1u32..last, (lo..hi).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .y_desc("change per step")
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .draw()
        .map_err(err)?;
    let positive = |v: f64| v.max(lo);
    chart
        .draw_series(LineSeries::new(
            steps.iter().map(|r| (r.step, positive(r.max_change))),
            BLUE.stroke_width(2),
        ))
        .map_err(err)?
        .label("max change")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            steps
                .iter()
                .map(|r| (r.step, positive(r.max_normal_change))),
            RED.stroke_width(2),
        ))
        .map_err(err)?
        .label("max normal change")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    if tolerance > 0.0 {
        chart
            .draw_series(DashedLineSeries::new(
                [(1u32, tolerance), (last, tolerance)],
                8,
                6,
                BLACK.stroke_width(1),
            ))
            .map_err(err)?
            .label("stop tolerance")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err)?;

    let (mut amin, mut amax) = steps
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, r| {
            (a.0.min(r.area), a.1.max(r.area))
        });
    if !amin.is_finite() {
        (amin, amax) = (0.0, 1.0);
    }
    let pad = ((amax - amin) * 0.08).max(amax.abs() * 1e-9).max(1e-12);
    let mut chart = ChartBuilder::on(&bottom)
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(1u32..last, (amin - pad)..(amax + pad))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("step")
        .y_desc("area")
        .y_label_formatter(&|y| format!("{y:.4}"))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            steps.iter().map(|r| (r.step, r.area)),
            GREEN.stroke_width(2),
        ))
        .map_err(err)?;
    Ok(())
}

/// Writes the convergence plot of a run (`.svg` or `.png`): `tolerance` is the stop
/// tolerance in length units (drawn dashed; 0: none).
pub fn convergence(path: &Path, title: &str, steps: &[StepRow], tolerance: f64) -> Result<()> {
    write_plot(
        path,
        |r| draw_convergence(r, title, steps, tolerance),
        |r| draw_convergence(r, title, steps, tolerance),
    )
}

/// One model's series for the table plot: ours per level and the paper's per level.
pub struct TableSeries {
    /// Model name.
    pub model: String,
    /// `(level, max |H| in the interior)` of our runs.
    pub ours: Vec<(u32, f64)>,
    /// The paper's Table 4.1 values, levels `0..`.
    pub paper: Vec<f64>,
}

fn draw_table<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    series: &[TableSeries],
) -> Result<()> {
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled(
            "max |H| against subdivision level (solid: soapfilm, dashed: Pan & Xu 2011)",
            ("sans-serif", 18),
        )
        .map_err(err)?;
    let (plot_area, legend_area) = root.split_horizontally((76).percent());
    let levels = series
        .iter()
        .flat_map(|s| s.ours.iter().map(|o| o.0).chain(0..s.paper.len() as u32))
        .max()
        .unwrap_or(1)
        .max(1);
    let (lo, hi) = log_range(
        series
            .iter()
            .flat_map(|s| s.ours.iter().map(|o| o.1).chain(s.paper.iter().copied())),
    );
    let mut chart = ChartBuilder::on(&plot_area)
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0u32..levels, (lo..hi).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("level k (subdivisions of the initial control mesh)")
        .y_desc("max |H| (interior)")
        .x_labels(levels as usize + 1)
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .draw()
        .map_err(err)?;
    let colour = |i: usize| {
        let c = colorous::CATEGORY10[i % 10];
        RGBColor(c.r, c.g, c.b)
    };
    for (i, s) in series.iter().enumerate() {
        let c = colour(i);
        chart
            .draw_series(DashedLineSeries::new(
                s.paper.iter().enumerate().map(|(k, &h)| (k as u32, h)),
                7,
                5,
                c.stroke_width(1),
            ))
            .map_err(err)?;
        let ours: Vec<(u32, f64)> = s.ours.iter().copied().filter(|o| o.1 > 0.0).collect();
        chart
            .draw_series(LineSeries::new(ours.iter().copied(), c.stroke_width(2)))
            .map_err(err)?;
        chart
            .draw_series(ours.iter().map(|&p| Circle::new(p, 3, c.filled())))
            .map_err(err)?;
    }
    // The legend, beside the plot: one line per model.
    let legend_area = legend_area.margin(40, 10, 0, 10);
    for (i, s) in series.iter().enumerate() {
        let y = 20 + 24 * i as i32;
        let c = colour(i);
        legend_area
            .draw(&PathElement::new(vec![(0, y), (24, y)], c.stroke_width(3)))
            .map_err(err)?;
        legend_area
            .draw(&Text::new(
                s.model.clone(),
                (30, y - 8),
                ("sans-serif", 14).into_font(),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// Writes the table plot (`.svg` or `.png`).
pub fn table(path: &Path, series: &[TableSeries]) -> Result<()> {
    write_plot(path, |r| draw_table(r, series), |r| draw_table(r, series))
}

/// Checks that `path` names a plot format (before a long run, not after it).
pub fn check_path(path: &Path) -> Result<()> {
    format_of(path).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ranges_cover_whole_decades() {
        assert_eq!(log_range([3e-4, 0.2].into_iter()), (1e-4, 1.0));
        assert_eq!(log_range([0.0].into_iter()), (1e-3, 1.0));
        let (lo, hi) = log_range([1e-3].into_iter());
        assert!(lo < 1e-3 && hi > 1e-3);
    }

    #[test]
    fn formats_follow_extensions() {
        assert_eq!(format_of(Path::new("a.SVG")).unwrap(), Format::Svg);
        assert_eq!(format_of(Path::new("a.png")).unwrap(), Format::Png);
        assert!(format_of(Path::new("a.pdf")).is_err());
        assert!(format_of(Path::new("a")).is_err());
    }
}
