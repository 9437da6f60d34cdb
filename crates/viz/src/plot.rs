//! Line plots (plotters on an RGB buffer; labels in font8x8 glyphs).

use crate::text::{draw_text, text_width};
use image::RgbImage;
use plotters::prelude::*;

/// One line of a plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub label: String,
    /// `(x, y)` points, in order.
    pub points: Vec<(f64, f64)>,
}

const LEFT: u32 = 90;
const RIGHT: u32 = 20;
const TOP: u32 = 40;
const BOTTOM: u32 = 44;

/// How a plot's y axis maps its values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum YScale {
    /// Linear, from 0 (or the lowest value, if negative).
    #[default]
    Linear,
    /// Logarithmic; non-positive values are left out.
    Log,
}

/// Why a plot could not be drawn (the plotting backend's reason).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot draw the plot '{title}' at {width} x {height} pixels: {reason}")]
pub struct PlotError {
    /// The plot's title.
    pub title: String,
    /// Its width.
    pub width: u32,
    /// Its height.
    pub height: u32,
    /// What the backend reported.
    pub reason: String,
}

/// Draws the frame and the lines of `series` on `area`, in the coordinates `x` by `y`.
fn draw_lines<'a, Y>(
    area: &DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>,
    x: std::ops::Range<f64>,
    y: Y,
    series: &[Vec<(f64, f64)>],
) -> Result<(), String>
where
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    Y::CoordDescType: plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area).build_cartesian_2d(x, y).map_err(|e| e.to_string())?;
    chart.configure_mesh().x_labels(0).y_labels(0).light_line_style(WHITE).draw().map_err(|e| e.to_string())?;
    for (i, points) in series.iter().enumerate() {
        let style = Palette99::pick(i).to_rgba().stroke_width(2);
        chart.draw_series(LineSeries::new(points.iter().copied(), style)).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// A line plot of `series` with a title, axis names, the axis ranges written at the
/// axis ends, and a legend, its y axis on `y_scale`; `size` is `(width, height)` in
/// pixels. Non-finite points are left out.
pub fn line_plot(
    title: &str,
    x_name: &str,
    y_name: &str,
    series: &[Series],
    y_scale: YScale,
    size: (u32, u32),
) -> Result<RgbImage, PlotError> {
    let (w, h) = size;
    let log_y = y_scale == YScale::Log;
    let error = |reason: String| PlotError { title: title.to_string(), width: w, height: h, reason };
    let pts = |s: &Series| -> Vec<(f64, f64)> {
        s.points.iter().copied().filter(|&(x, y)| x.is_finite() && y.is_finite() && (!log_y || y > 0.0)).collect()
    };
    let lines: Vec<Vec<(f64, f64)>> = series.iter().map(pts).collect();
    let all: Vec<(f64, f64)> = lines.iter().flatten().copied().collect();
    let (mut x0, mut x1) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (mut y0, mut y1) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    if all.is_empty() {
        // Nothing to draw: an empty frame over [0, 1] by [0, 1] (log: [0.5, 2]).
        (x0, x1, y0, y1) = (0.0, 1.0, 1.0, 1.0);
    }
    if !(x1 > x0) {
        (x0, x1) = (x0.min(0.0), x0.max(0.0) + 1.0);
    }
    if !(y1 > y0) {
        (y0, y1) = if log_y { (y0.min(1.0) * 0.5, y0.max(1.0) * 2.0) } else { (y0.min(0.0), y0.max(0.0) + 1.0) };
    }
    if !log_y {
        y0 = y0.min(0.0);
    }
    if w <= LEFT + RIGHT || h <= TOP + BOTTOM {
        return Err(error(format!("the plot needs more than {} x {} pixels", LEFT + RIGHT, TOP + BOTTOM)));
    }
    let mut buf = vec![255u8; (w as usize) * (h as usize) * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let area = root.margin(TOP, BOTTOM, LEFT, RIGHT);
        match y_scale {
            YScale::Log => draw_lines(&area, x0..x1, (y0..y1).log_scale(), &lines),
            YScale::Linear => draw_lines(&area, x0..x1, y0..y1, &lines),
        }
        .map_err(&error)?;
        root.present().map_err(|e| error(e.to_string()))?;
    }
    let mut img = RgbImage::from_raw(w, h, buf).ok_or_else(|| error("the pixel buffer has the wrong size".into()))?;
    let black = [0, 0, 0];
    draw_text(&mut img, (w.saturating_sub(text_width(title, 2))) / 2, 10, title, 2, black);
    draw_text(&mut img, (w.saturating_sub(text_width(x_name, 1))) / 2, h - 14, x_name, 1, black);
    draw_text(&mut img, 4, TOP - 12, y_name, 1, black);
    let num =
        |v: f64| if v.abs() >= 1e4 || (v != 0.0 && v.abs() < 1e-2) { format!("{v:.2e}") } else { format!("{v:.3}") };
    draw_text(&mut img, LEFT, h - BOTTOM + 6, &num(x0), 1, black);
    let xs = num(x1);
    draw_text(&mut img, w.saturating_sub(RIGHT + text_width(&xs, 1)), h - BOTTOM + 6, &xs, 1, black);
    let (ya, yb) = (num(y1), num(y0));
    draw_text(&mut img, LEFT.saturating_sub(text_width(&ya, 1) + 4), TOP, &ya, 1, black);
    draw_text(&mut img, LEFT.saturating_sub(text_width(&yb, 1) + 4), h - BOTTOM - 8, &yb, 1, black);
    for (i, s) in series.iter().enumerate() {
        let y = TOP + 6 + 12 * i as u32;
        let x = w.saturating_sub(RIGHT + text_width(&s.label, 1) + 24);
        let c = Palette99::pick(i).to_rgba();
        for dx in 0..14 {
            for dy in 3..5 {
                if x + dx < w && y + dy < h {
                    img.put_pixel(x + dx, y + dy, image::Rgb([c.0, c.1, c.2]));
                }
            }
        }
        draw_text(&mut img, x + 18, y, &s.label, 1, black);
    }
    Ok(img)
}
