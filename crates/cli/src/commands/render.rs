//! `spacetime render` and `spacetime export-gltf`.

use crate::input::{add_inputs, load_with_compare, whole, SequenceArgs};
use anyhow::{bail, Context, Result};
use spacetime_geometry::Sequence;
use spacetime_io::{write_atomic, Inputs};
use spacetime_viz::{check_comparable, image};
pub use spacetime_viz::{comparison_strip as strip, spaced};
use std::path::PathBuf;

/// Most frames one filmstrip shows.
const MAX_COLUMNS: u16 = 64;
/// Largest cell, in pixels.
const MAX_CELL: u32 = 4096;
/// Largest filmstrip, in pixels (about 200 MB of RGB).
const MAX_PIXELS: u64 = 64 << 20;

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
    /// Output .png (written atomically).
    #[arg(long)]
    out: PathBuf,
    /// Frames shown (evenly spaced, first and last included), 1 to 64.
    #[arg(long, default_value_t = 8, value_parser = whole::<u16>(1..=MAX_COLUMNS as u64))]
    columns: u16,
    /// Pixels per cell, 16 to 4096.
    #[arg(long, default_value_t = 200, value_parser = whole::<u32>(16..=MAX_CELL as u64))]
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

/// Writes `img` as a PNG, atomically.
pub fn write_png(path: &std::path::Path, img: &image::RgbImage) -> Result<()> {
    write_atomic(path, &spacetime_viz::png_bytes(img)?)?;
    Ok(())
}

/// Stages `img` as the PNG file `path` among `outputs`, written with them.
pub fn stage_png(outputs: &mut spacetime_io::Outputs, path: &std::path::Path, img: &image::RgbImage) -> Result<()> {
    outputs.add(path, &spacetime_viz::png_bytes(img)?)?;
    Ok(())
}

/// A sequence one camera can frame: a bounding box of positive, finite size.
fn check_drawable(seq: &Sequence, path: &std::path::Path) -> Result<()> {
    let (lo, hi) = seq.bounding_box();
    let d = (hi - lo).norm();
    if !(d.is_finite() && d > 0.0) {
        bail!("{}: every vertex of every frame is at one point; there is nothing to draw", path.display());
    }
    Ok(())
}

/// Runs `spacetime render`.
pub fn run(args: Args) -> Result<()> {
    let mut inputs = Inputs::default();
    let (first, compared) = load_with_compare(&args.input, args.compare.as_deref(), &mut inputs)?;
    inputs.check_output_file(&args.out, &spacetime_viz::PNG_FORMAT, "a filmstrip")?;
    let rows_count = 1 + compared.is_some() as u64;
    let columns = (args.columns as usize).min(first.n_frames());
    let pixels = columns as u64 * args.size as u64 * rows_count * args.size as u64;
    if pixels > MAX_PIXELS {
        bail!(
            "--columns {columns} x --size {} x {rows_count} row(s) is {pixels} pixels, over the limit of {MAX_PIXELS}; \
             lower --size or --columns",
            args.size
        );
    }
    check_drawable(&first, &args.input.seq)?;
    let mut rows = vec![("input".to_string(), first.clone())];
    if let (Some(other), Some(s)) = (&args.compare, compared) {
        check_comparable(&first, &s).map_err(|e| anyhow::anyhow!("{}: {e}", other.display()))?;
        rows.push(("compare".to_string(), s));
    }
    let refs: Vec<(String, &Sequence)> = rows.iter().map(|(l, s)| (l.clone(), s)).collect();
    let img = strip(&refs, &spaced(first.n_frames(), columns), args.size);
    write_png(&args.out, &img)?;
    let every = match columns {
        _ if columns == args.columns as usize => String::new(),
        1 => ", its only frame".to_string(),
        _ => format!(", all {columns} frames"),
    };
    println!("wrote {} x {} filmstrip to {}{every}", img.width(), img.height(), args.out.display());
    Ok(())
}

/// Runs `spacetime export-gltf`.
pub fn run_gltf(args: GltfArgs) -> Result<()> {
    let loaded = args.input.load()?;
    let mut inputs = Inputs::default();
    add_inputs(&mut inputs, &args.input, &loaded, "sequence");
    inputs.check_output_file(&args.out, &spacetime_viz::GLB_FORMAT, "a glTF export")?;
    let seq = loaded.sequence;
    let bytes = spacetime_viz::glb_bytes(&seq).with_context(|| format!("{}", args.input.seq.display()))?;
    write_atomic(&args.out, &bytes)?;
    println!(
        "wrote {} ({} vertices, {}, animation over t = {} .. {})",
        args.out.display(),
        seq.n_vertices(),
        super::counted(seq.n_frames(), "morph target"),
        spacetime_geometry::Compact(seq.times()[0]),
        spacetime_geometry::Compact(seq.times()[seq.n_frames() - 1])
    );
    Ok(())
}
