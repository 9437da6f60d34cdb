//! `spacetime render` and `spacetime export-gltf`.

use crate::input::SequenceArgs;
use anyhow::{bail, Context, Result};
use spacetime_geometry::Sequence;
use spacetime_io::write_atomic;
use spacetime_viz::image;
use spacetime_viz::{beside, bounds, colours, filmstrip, legend, render, Camera, RenderOptions};
use std::path::PathBuf;

/// Arguments of `spacetime render`.
#[derive(clap::Args)]
#[command(after_help = "Example:\n  spacetime render bar/ --compare edited/ --out film.png")]
pub struct Args {
    #[command(flatten)]
    input: SequenceArgs,
    /// A second sequence with the same triangles, shown below, coloured by its
    /// displacement from the first.
    #[arg(long)]
    compare: Option<PathBuf>,
    /// Output PNG (written atomically).
    #[arg(long)]
    out: PathBuf,
    /// Frames shown (evenly spaced, first and last included).
    #[arg(long, default_value_t = 8)]
    columns: usize,
    /// Pixels per cell.
    #[arg(long, default_value_t = 200)]
    size: u32,
}

/// Arguments of `spacetime export-gltf`.
#[derive(clap::Args)]
#[command(after_help = "Example:\n  spacetime export-gltf ../shared/data/sequences/pcow-60 --out cow.glb")]
pub struct GltfArgs {
    #[command(flatten)]
    input: SequenceArgs,
    /// Output .glb (written atomically).
    #[arg(long)]
    out: PathBuf,
}

/// Renders rows of sequences (same triangles) over the given frames with one camera;
/// rows after the first are coloured by their displacement from the first, with a legend.
pub fn strip(rows: &[(String, &Sequence)], frames: &[usize], size: u32) -> image::RgbImage {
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
    let cells: Vec<(String, Vec<image::RgbImage>)> = rows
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

fn png(img: &image::RgbImage) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    Ok(bytes)
}

/// Writes `img` as a PNG, atomically.
pub fn write_png(path: &std::path::Path, img: &image::RgbImage) -> Result<()> {
    write_atomic(path, &png(img)?)?;
    Ok(())
}

/// Runs `spacetime render`.
pub fn run(args: Args) -> Result<()> {
    let first = args.input.load()?.sequence;
    let mut rows = vec![("input".to_string(), first.clone())];
    if let Some(other) = &args.compare {
        let s = SequenceArgs::from_path(other.clone()).load()?.sequence;
        if s.surface().faces() != first.surface().faces() || s.n_frames() != first.n_frames() {
            bail!("{}: --compare needs the same triangles and frame count as the input", other.display());
        }
        rows.push(("compare".to_string(), s));
    }
    let refs: Vec<(String, &Sequence)> = rows.iter().map(|(l, s)| (l.clone(), s)).collect();
    let img = strip(&refs, &spaced(first.n_frames(), args.columns), args.size);
    write_png(&args.out, &img).with_context(|| format!("cannot write {}", args.out.display()))?;
    println!("wrote {} x {} filmstrip to {}", img.width(), img.height(), args.out.display());
    Ok(())
}

/// Runs `spacetime export-gltf`.
pub fn run_gltf(args: GltfArgs) -> Result<()> {
    let seq = args.input.load()?.sequence;
    write_atomic(&args.out, &spacetime_viz::glb_bytes(&seq))?;
    println!(
        "wrote {} ({} vertices, {} morph targets, animation over t = {} .. {})",
        args.out.display(),
        seq.n_vertices(),
        seq.n_frames(),
        seq.times()[0],
        seq.times()[seq.n_frames() - 1]
    );
    Ok(())
}
