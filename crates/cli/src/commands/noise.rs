//! `spacetime noise`: reproducible Gaussian noise on every vertex of every frame.

use crate::input::{add_inputs, number, whole, SequenceArgs};
use anyhow::{Context, Result};
use spacetime_io::{write_frames_by_name, FrameWriteOptions, Inputs};
use std::path::PathBuf;

/// Arguments of `spacetime noise`.
#[derive(clap::Args)]
#[command(after_help = "Example:\n  spacetime noise clean/ --sigma 0.003 --seed 1 --out noisy/")]
pub struct Args {
    #[command(flatten)]
    input: SequenceArgs,
    /// Standard deviation of each coordinate's noise, relative to the bounding-box
    /// diagonal over all frames.
    #[arg(long, value_parser = number)]
    sigma: f64,
    /// Seed of the (ChaCha8) random stream: the same noise on every machine.
    #[arg(long, default_value_t = 1, value_parser = whole::<u64>(0..=u64::MAX))]
    seed: u64,
    /// Output directory: each noisy frame under its input file's name and in its format.
    #[arg(long)]
    out: PathBuf,
    /// Write into --out even where it already holds other frame files.
    #[arg(long)]
    force: bool,
}

/// Runs `spacetime noise`.
pub fn run(args: Args) -> Result<()> {
    let loaded = args.input.load()?;
    let mut inputs = Inputs::default();
    add_inputs(&mut inputs, &args.input, &loaded, "sequence");
    let names = loaded.output_names()?;
    inputs.check_output_dir(&args.out, &names, args.force)?;
    let noisy = spacetime_smooth::add_noise(&loaded.sequence, args.sigma, args.seed)
        .with_context(|| args.input.seq.display().to_string())?;
    inputs.check_output_dir(&args.out, &names, args.force)?;
    write_frames_by_name(&args.out, &names, &noisy, &FrameWriteOptions { force: args.force })?;
    crate::input::note_other_frames(&args.out, &names, args.force);
    println!(
        "added noise of sigma {} x the diagonal (seed {}) to {}; wrote {}",
        spacetime_geometry::Compact(args.sigma),
        args.seed,
        super::counted(noisy.n_frames(), "frame"),
        args.out.display()
    );
    Ok(())
}
