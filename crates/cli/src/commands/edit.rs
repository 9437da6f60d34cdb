//! `spacetime edit`: spacetime ARAP editing from a JSON edit file (editing-spec.md).

use crate::input::SequenceArgs;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use spacetime_arap::{run_edit, EditFile, ResolvedEdit};
use spacetime_geometry::Sequence;
use spacetime_io::{write_atomic, write_frames, Format, FrameFormat, PlyEncoding};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Arguments of `spacetime edit`.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  spacetime edit bar/ --edit edit.json --out edited/ --report report.json\n\nThe edit file's schema: docs/editing.md."
)]
pub struct Args {
    #[command(flatten)]
    input: SequenceArgs,
    /// The edit file (JSON).
    #[arg(long)]
    edit: PathBuf,
    /// Output directory: the edited frames, with the input's file names and format.
    #[arg(long)]
    out: PathBuf,
    /// Write the report (JSON) here.
    #[arg(long)]
    report: Option<PathBuf>,
}

/// Runs `spacetime edit`.
pub fn run(args: Args) -> Result<()> {
    let t_load = Instant::now();
    let text = std::fs::read_to_string(&args.edit).with_context(|| format!("cannot read {}", args.edit.display()))?;
    let file = EditFile::from_json(&text).with_context(|| format!("{}", args.edit.display()))?;
    let loaded = args.input.load()?;
    let seq = &loaded.sequence;
    let format = match loaded.format {
        Format::Obj => FrameFormat::Obj,
        Format::Ply => FrameFormat::Ply(PlyEncoding::BinaryLittleEndian),
        Format::Off => FrameFormat::Off,
    };
    let edit = ResolvedEdit::resolve(file, seq.n_frames(), |k| seq.frame(k).to_vec())
        .with_context(|| format!("{}", args.edit.display()))?;
    let load = t_load.elapsed().as_secs_f64();
    let bar = ProgressBar::new(edit.file.max_iterations as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} editing [{elapsed}] iteration {pos} (limit {len})")
            .expect("valid template"),
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    let started = Instant::now();
    let mut progress = |i: usize, _max: usize| {
        if started.elapsed() > Duration::from_millis(500) {
            bar.set_position(i as u64);
        }
    };
    let outcome = run_edit(seq, &edit, &mut progress);
    bar.finish_and_clear();
    let mut outcome = outcome?;
    let t_write = Instant::now();
    let out_seq = Sequence::new(seq.surface().clone(), outcome.frames.clone())?.with_times(seq.times().to_vec())?;
    write_frames(&args.out, &loaded.file_names(), &out_seq, format)?;
    outcome.report.timings.load = load;
    outcome.report.timings.write = t_write.elapsed().as_secs_f64();
    let r = &outcome.report;
    if let Some(path) = &args.report {
        write_atomic(path, serde_json::to_string_pretty(r)?.as_bytes())?;
    }
    println!(
        "{} after {} iterations (alpha {}, {} weights, {} constraints, {}); energy {:.6e}; wrote {} frames to {}",
        if r.converged { "converged" } else { "did NOT converge" },
        r.iterations,
        r.alpha,
        serde_json::to_value(r.weights)?.as_str().unwrap_or("?"),
        serde_json::to_value(r.constraints)?.as_str().unwrap_or("?"),
        r.solver,
        r.energy.last().copied().unwrap_or(f64::NAN),
        seq.n_frames(),
        args.out.display()
    );
    Ok(())
}
