//! Filmstrips: labelled rows (input, edits) by columns (frames), and a colour legend.

use crate::colormap::viridis;
use crate::text::{draw_text, text_width};
use image::{Rgb, RgbImage};

const SCALE: u32 = 2;
const PAD: u32 = 8;

/// Tiles `rows` (a label and one image per column, all images one size) under
/// `column_labels`, labels in black on white.
pub fn filmstrip(rows: &[(String, Vec<RgbImage>)], column_labels: &[String]) -> RgbImage {
    let (cw, ch) = rows.first().and_then(|r| r.1.first()).map_or((1, 1), |i| (i.width(), i.height()));
    let columns = rows.iter().map(|r| r.1.len()).max().unwrap_or(0) as u32;
    let label_w = rows.iter().map(|r| text_width(&r.0, SCALE)).max().unwrap_or(0) + 2 * PAD;
    let header = 8 * SCALE + 2 * PAD;
    let mut img = RgbImage::from_pixel(label_w + columns * cw, header + rows.len() as u32 * ch, Rgb([255, 255, 255]));
    for (c, label) in column_labels.iter().enumerate() {
        let x = label_w + c as u32 * cw + cw.saturating_sub(text_width(label, SCALE)) / 2;
        draw_text(&mut img, x, PAD, label, SCALE, [0, 0, 0]);
    }
    for (r, (label, images)) in rows.iter().enumerate() {
        let y = header + r as u32 * ch;
        draw_text(&mut img, PAD, y + ch / 2 - 4 * SCALE, label, SCALE, [0, 0, 0]);
        for (c, cell) in images.iter().enumerate() {
            image::imageops::replace(&mut img, cell, (label_w + c as u32 * cw) as i64, y as i64);
        }
    }
    img
}

/// A vertical viridis bar of `height` pixels labelled with `min` at the bottom and `max`
/// at the top, and `title` above.
pub fn legend(height: u32, min: f64, max: f64, title: &str) -> RgbImage {
    let labels = [format!("{max:.3}"), format!("{min:.3}")];
    let text_w = labels.iter().map(|l| text_width(l, SCALE)).max().unwrap_or(0).max(text_width(title, SCALE));
    let bar_w = 20;
    let mut img = RgbImage::from_pixel(bar_w + text_w + 3 * PAD, height, Rgb([255, 255, 255]));
    let top = 8 * SCALE + 2 * PAD;
    let bottom = height.saturating_sub(PAD);
    draw_text(&mut img, PAD, PAD, title, SCALE, [0, 0, 0]);
    for y in top..bottom {
        let t = 1.0 - (y - top) as f64 / (bottom - top).max(1) as f64;
        for x in PAD..PAD + bar_w {
            img.put_pixel(x, y, Rgb(viridis(t)));
        }
    }
    draw_text(&mut img, 2 * PAD + bar_w, top, &labels[0], SCALE, [0, 0, 0]);
    draw_text(&mut img, 2 * PAD + bar_w, bottom.saturating_sub(8 * SCALE), &labels[1], SCALE, [0, 0, 0]);
    img
}

/// Places `right` to the right of `left`, top-aligned, on white.
pub fn beside(left: &RgbImage, right: &RgbImage) -> RgbImage {
    let mut img =
        RgbImage::from_pixel(left.width() + right.width(), left.height().max(right.height()), Rgb([255, 255, 255]));
    image::imageops::replace(&mut img, left, 0, 0);
    image::imageops::replace(&mut img, right, left.width() as i64, 0);
    img
}
