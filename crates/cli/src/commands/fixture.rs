//! `spacetime fixture`: write a generated example sequence.

use crate::input::whole;
use anyhow::{bail, Result};
use spacetime_geometry::fixtures;
use spacetime_io::{write_frames, FrameFormat, FrameWriteOptions, PlyEncoding};
use std::path::PathBuf;

/// Arguments of `spacetime fixture`.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  spacetime fixture bending-bar --frames 11 --out bend/\n  spacetime fixture wobbling-sphere --subdivisions 6 --frames 48 --format ply --out big/\n\nNames: bar, bending-bar, twisting-cylinder, wobbling-sphere"
)]
pub struct Args {
    /// bar | bending-bar | twisting-cylinder | wobbling-sphere
    name: String,
    /// Number of frames K (1 to 10000).
    #[arg(long, default_value_t = 5, value_parser = whole::<u32>(1..=MAX_FRAMES as u64))]
    frames: u32,
    /// Output directory (created if needed); frames are written as 0000.obj, 0001.obj, ...
    #[arg(long)]
    out: PathBuf,
    /// File format.
    #[arg(long, value_enum, default_value = "obj")]
    format: OutFormat,
    /// Write into --out even where it already holds other frame files.
    #[arg(long)]
    force: bool,
    /// wobbling-sphere only: icosphere subdivisions, 10 4^s + 2 vertices (default 2:
    /// 162; 6: 40,962, with 48 frames about 2 million vertex-frames).
    #[arg(long, value_parser = whole::<u32>(0..=7))]
    subdivisions: Option<u32>,
}

/// Most frames a fixture is generated with.
const MAX_FRAMES: usize = 10_000;

/// Most vertex-frames (vertices times frames) a fixture is generated with: 1.2 GB of
/// positions, 25 times the 2 M vertex-frame benchmark. Beyond it a fine sphere over many
/// frames (`--subdivisions 7 --frames 10000`, 1.6 G vertex-frames) would exhaust the
/// memory, and end in an allocation failure rather than an error.
const MAX_VERTEX_FRAMES: usize = 50_000_000;

#[derive(clap::ValueEnum, Clone, Copy)]
enum OutFormat {
    Obj,
    Ply,
}

/// Runs `spacetime fixture`.
pub fn run(args: Args) -> Result<()> {
    let frames = args.frames as usize;
    if !fixtures::NAMES.contains(&args.name.as_str()) {
        bail!("unknown fixture '{}'; known: {}", args.name, fixtures::NAMES.join(", "));
    }
    let seq = match (args.subdivisions, args.name.as_str()) {
        (Some(s), "wobbling-sphere") => {
            let vertices = 10 * 4usize.pow(s) + 2;
            if vertices * frames > MAX_VERTEX_FRAMES {
                bail!(
                    "wobbling-sphere with --subdivisions {s} has {vertices} vertices, so {frames} frames would be {} \
                     vertex-frames ({:.1} GB of positions); at most {MAX_VERTEX_FRAMES} are generated: at most {} frames \
                     at this subdivision",
                    vertices * frames,
                    (vertices * frames * 24) as f64 / 1e9,
                    MAX_VERTEX_FRAMES / vertices
                );
            }
            fixtures::wobbling_icosphere(s as usize, frames)
        }
        (Some(_), name) => bail!("--subdivisions is for wobbling-sphere, not '{name}'"),
        (None, name) => match fixtures::by_name(name, frames) {
            Some(seq) => seq,
            None => bail!("unknown fixture '{}'; known: {}", args.name, fixtures::NAMES.join(", ")),
        },
    };
    let format = match args.format {
        OutFormat::Obj => FrameFormat::Obj,
        OutFormat::Ply => FrameFormat::Ply(PlyEncoding::BinaryLittleEndian),
    };
    let ext = format.read_as().extension();
    let names: Vec<String> = (0..frames).map(|k| format!("{k:04}.{ext}")).collect();
    write_frames(&args.out, &names, &seq, format, &FrameWriteOptions { force: args.force })?;
    crate::input::note_other_frames(&args.out, &names, args.force);
    println!(
        "wrote {} of '{}' ({} vertices) to {}",
        super::counted(seq.n_frames(), "frame"),
        args.name,
        seq.n_vertices(),
        args.out.display()
    );
    Ok(())
}
