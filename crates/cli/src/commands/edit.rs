//! `spacetime edit`: spacetime ARAP editing from a JSON edit file (docs/conventions.md, "Editing").

use crate::input::{add_inputs, FrameOutputArgs, SequenceArgs};
use anyhow::{Context, Result};
use spacetime_arap::{run_edit, EditFile, ResolvedEdit, StopReason};
use spacetime_geometry::Sequence;
use spacetime_io::{read_text, Inputs};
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
    #[command(flatten)]
    output: FrameOutputArgs,
}

/// Runs `spacetime edit`.
pub fn run(args: Args) -> Result<()> {
    let t_load = Instant::now();
    let text = read_text(&args.edit)?;
    let file = EditFile::from_json(&text).with_context(|| format!("{}", args.edit.display()))?;
    let loaded = args.input.load()?;
    let mut inputs = Inputs::default();
    add_inputs(&mut inputs, &args.input, &loaded, "sequence");
    inputs.add(&args.edit, "the edit file");
    let names = loaded.output_names()?;
    let seq = &loaded.sequence;
    args.output.check(&inputs, &names, seq)?;
    let edit = ResolvedEdit::resolve(file, seq.n_frames(), |k| seq.frame(k).to_vec())
        .with_context(|| format!("{}", args.edit.display()))?;
    let load = t_load.elapsed().as_secs_f64();
    let bar = super::Spinner::counting("editing", "iteration {pos} (limit {len})", edit.file.max_iterations as u64);
    let started = Instant::now();
    let mut progress = |i: usize, _max: usize| {
        if started.elapsed() > Duration::from_millis(500) {
            bar.set_position(i as u64);
        }
        std::ops::ControlFlow::Continue(())
    };
    let outcome = run_edit(seq, &edit, &mut progress);
    drop(bar);
    // A field found wrong only once the operator is built (lambda against its stiffness,
    // the solver against the weights) is named with the file, as the checks before are.
    let mut outcome = match outcome {
        Err(e) if e.is_about_the_edit_file() => {
            return Err(anyhow::Error::new(e).context(args.edit.display().to_string()))
        }
        // Anything else is about the sequence (a face degenerate in some frame), as the
        // other commands name it.
        o => o.with_context(|| args.input.seq.display().to_string())?,
    };
    let t_write = Instant::now();
    let out_seq = Sequence::new(seq.surface().clone(), outcome.frames.clone())
        .context("the edit produced positions that cannot be written")?
        .with_times(seq.times().to_vec())?;
    args.output.check(&inputs, &names, seq)?;
    outcome.report.timings.load = load;
    let report = &mut outcome.report;
    args.output.write(&names, (seq, &args.input.seq), &out_seq, || {
        // Staged last, with the time the frames and the viewer took.
        report.timings.write = t_write.elapsed().as_secs_f64();
        Ok(serde_json::to_string_pretty(&*report)?)
    })?;
    let r = &outcome.report;
    let fallbacks = match r.direct_fallbacks {
        0 => String::new(),
        n => format!(", {n} global solve(s) beyond PCG's reach done by sparse Cholesky"),
    };
    println!(
        "{} after {} (alpha {}, {} weights, {} constraints, {}{fallbacks}); energy {:.6e}; wrote {} to {}{}",
        match r.stop_reason {
            StopReason::Converged => "converged",
            StopReason::MaxIterations => "did NOT converge (iteration limit)",
            StopReason::Stalled => "did NOT converge (stalled at the linear solver's floor)",
        },
        super::counted(r.iterations, "iteration"),
        spacetime_geometry::Compact(r.alpha),
        r.weights.name(),
        r.constraints.name(),
        r.solver,
        r.energy.last().copied().unwrap_or(f64::NAN),
        super::counted(seq.n_frames(), "frame"),
        args.output.out.display(),
        if args.output.view { " and the viewer, view.html" } else { "" }
    );
    Ok(())
}
