//! A filmstrip comparing sequences with the same triangles: one camera for every
//! frame of every row, rows after the first coloured by their displacement from it.

use crate::{beside, bounds, colours, diverging, filmstrip, legend, render, Camera, RenderOptions};
use image::RgbImage;
use spacetime_geometry::Sequence;

/// Renders rows of sequences (same triangles) over the given frames with one camera;
/// rows after the first are coloured by their displacement from the first, with a legend.
pub fn comparison_strip(rows: &[(String, &Sequence)], frames: &[usize], size: u32) -> RgbImage {
    let seqs: Vec<&Sequence> = rows.iter().map(|r| r.1).collect();
    let (lo, hi) = bounds(&seqs);
    let camera = Camera::default_view(lo, hi);
    let options = RenderOptions { width: size, height: size, ..Default::default() };
    let base = rows[0].1;
    // displacement[r][j]: row r's displacement from the first row at frames[j] (none for
    // the first row itself).
    let displacement: Vec<Vec<Vec<f64>>> = rows
        .iter()
        .enumerate()
        .map(|(r, (_, s))| {
            let of = |k: usize| s.frame(k).iter().zip(base.frame(k)).map(|(a, b)| (a - b).norm()).collect();
            if r == 0 {
                Vec::new()
            } else {
                frames.iter().map(|&k| of(k)).collect()
            }
        })
        .collect();
    let max = displacement.iter().flatten().flatten().copied().fold(0.0, f64::max);
    let cells: Vec<(String, Vec<RgbImage>)> = rows
        .iter()
        .zip(&displacement)
        .map(|((label, s), d)| {
            let images = frames
                .iter()
                .enumerate()
                .map(|(j, &k)| {
                    let c = d.get(j).map(|d| colours(d, 0.0, max));
                    render(s.surface(), s.frame(k), c.as_deref(), &camera, &options)
                })
                .collect();
            (label.clone(), images)
        })
        .collect();
    let labels: Vec<String> = frames.iter().map(|k| format!("frame {k}")).collect();
    let film = filmstrip(&cells, &labels);
    if rows.len() > 1 {
        beside(&film, &legend(film.height(), 0.0, max, "|x - x0|"))
    } else {
        film
    }
}

/// `columns` evenly spaced frames of `k`, first and last included.
pub fn spaced(k: usize, columns: usize) -> Vec<usize> {
    let c = columns.clamp(1, k);
    if c == 1 {
        return vec![0];
    }
    let mut f: Vec<usize> = (0..c).map(|j| (j * (k - 1) + (c - 1) / 2) / (c - 1)).collect();
    f.dedup();
    f
}

/// Rows of one sequence coloured by signed per-vertex values (`K V` each, frame-major),
/// on the diverging map symmetric about zero (each row its own range `[-m, m]`), one
/// camera for every cell: eigenfunctions, for one.
pub fn scalar_strip(seq: &Sequence, rows: &[(String, Vec<f64>)], frames: &[usize], size: u32) -> RgbImage {
    let (lo, hi) = bounds(&[seq]);
    let camera = Camera::default_view(lo, hi);
    let options = RenderOptions { width: size, height: size, ..Default::default() };
    let v = seq.n_vertices();
    let cells: Vec<(String, Vec<RgbImage>)> = rows
        .iter()
        .map(|(label, values)| {
            let m = values.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let m = if m > 0.0 { m } else { 1.0 };
            let images = frames
                .iter()
                .map(|&k| {
                    let c: Vec<[u8; 3]> = values[k * v..(k + 1) * v].iter().map(|x| diverging(x / m)).collect();
                    render(seq.surface(), seq.frame(k), Some(&c), &camera, &options)
                })
                .collect();
            (label.clone(), images)
        })
        .collect();
    let labels: Vec<String> = frames.iter().map(|k| format!("frame {k}")).collect();
    filmstrip(&cells, &labels)
}
