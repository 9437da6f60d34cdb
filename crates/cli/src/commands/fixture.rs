//! `spacetime fixture`: write a generated example sequence.

use anyhow::{bail, Result};
use spacetime_geometry::fixtures;
use spacetime_io::{write_frames, FrameFormat, PlyEncoding};
use std::path::PathBuf;

/// Arguments of `spacetime fixture`.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  spacetime fixture bending-bar --frames 11 --out bend/\n\nNames: bar, bending-bar, twisting-cylinder, wobbling-sphere"
)]
pub struct Args {
    /// bar | bending-bar | twisting-cylinder | wobbling-sphere
    name: String,
    /// Number of frames K.
    #[arg(long, default_value_t = 5)]
    frames: usize,
    /// Output directory (created if needed); frames are written as 0000.obj, 0001.obj, ...
    #[arg(long)]
    out: PathBuf,
    /// File format.
    #[arg(long, value_enum, default_value = "obj")]
    format: OutFormat,
}

#[derive(clap::ValueEnum, Clone, Copy)]
enum OutFormat {
    Obj,
    Ply,
}

/// Runs `spacetime fixture`.
pub fn run(args: Args) -> Result<()> {
    if args.frames == 0 {
        bail!("--frames must be at least 1");
    }
    let Some(seq) = fixtures::by_name(&args.name, args.frames) else {
        bail!("unknown fixture '{}'; known: {}", args.name, fixtures::NAMES.join(", "));
    };
    let (format, ext) = match args.format {
        OutFormat::Obj => (FrameFormat::Obj, "obj"),
        OutFormat::Ply => (FrameFormat::Ply(PlyEncoding::BinaryLittleEndian), "ply"),
    };
    let names: Vec<String> = (0..args.frames).map(|k| format!("{k:04}.{ext}")).collect();
    write_frames(&args.out, &names, &seq, format)?;
    println!(
        "wrote {} frames of '{}' ({} vertices) to {}",
        args.frames,
        args.name,
        seq.n_vertices(),
        args.out.display()
    );
    Ok(())
}
