//! `spacetime smooth`: implicit 3D+t smoothing, `(M + h W) X' = M X` per step.

use crate::input::{add_inputs, id, number, whole, FrameOutputArgs, MetricArgs, SequenceArgs, WeightArgs};
use anyhow::{bail, Context, Result};
use spacetime_io::Inputs;
use spacetime_smooth::{smooth, Alpha, SmoothOptions, SolverChoice};

/// Arguments of `spacetime smooth`.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  spacetime smooth noisy/ --alpha-relative 1 --strength 0.5 --steps 2 --out smoothed/ --report r.json\n\nEach step solves (M + h W) X' = M X on the whole sequence, W and M the 3D+t stiffness and\nmass of the current positions, h = strength * mean_edge_length^2 (docs/smoothing.md)."
)]
pub struct Args {
    #[command(flatten)]
    input: SequenceArgs,
    #[command(flatten)]
    metric: MetricArgs,
    /// Strength s: h = s * mean_edge_length^2.
    #[arg(long, value_parser = number)]
    strength: f64,
    /// Implicit steps, the operator re-evaluated on each step's result (1 to 1000).
    #[arg(long, default_value_t = 1, value_parser = whole::<usize>(0..=u64::MAX))]
    steps: usize,
    /// Frames held at their input positions (comma separated, 0-based).
    #[arg(long, value_delimiter = ',', value_parser = id)]
    fixed_frames: Vec<usize>,
    /// Vertices held at their input positions in every frame (comma separated, 0-based).
    #[arg(long, value_delimiter = ',', value_parser = id)]
    fixed_vertices: Vec<usize>,
    /// Rescale each frame about its centroid to its input volume (closed meshes).
    #[arg(long)]
    preserve_volume: bool,
    #[command(flatten)]
    weights: WeightArgs,
    /// Linear solver.
    #[arg(long, value_enum, default_value = "auto")]
    solver: SolverChoice,
    #[command(flatten)]
    output: FrameOutputArgs,
}

/// Runs `spacetime smooth`.
pub fn run(args: Args) -> Result<()> {
    let loaded = args.input.load()?;
    let mut inputs = Inputs::default();
    add_inputs(&mut inputs, &args.input, &loaded, "sequence");
    let names = loaded.output_names()?;
    args.output.check(&inputs, &names, &loaded.sequence)?;
    let alpha = match (args.metric.alpha, args.metric.alpha_relative) {
        (Some(a), _) => Alpha::Absolute(a),
        (None, Some(a)) => Alpha::Relative(a),
        (None, None) => bail!("give --alpha or --alpha-relative"),
    };
    let options = SmoothOptions {
        alpha,
        strength: args.strength,
        steps: args.steps,
        fixed_frames: args.fixed_frames.clone(),
        fixed_vertices: args.fixed_vertices.clone(),
        preserve_volume: args.preserve_volume,
        weighting: args.weights.weighting()?,
        solver: args.solver,
    };
    let spinner = super::Spinner::new(&format!("smoothing: {}", super::counted(options.steps, "implicit step")));
    let smoothed = smooth(&loaded.sequence, &options);
    drop(spinner);
    let (out, report) = smoothed.with_context(|| args.input.seq.display().to_string())?;
    args.output.check(&inputs, &names, &loaded.sequence)?;
    args.output
        .write(&names, (&loaded.sequence, &args.input.seq), &out, || Ok(serde_json::to_string_pretty(&report)?))?;
    let fallbacks = match report.direct_fallbacks {
        0 => String::new(),
        n => format!(", {n} system(s) beyond PCG's reach solved by sparse Cholesky"),
    };
    println!(
        "smoothed {} in {} (alpha {}, h {}, {} weights, {}{fallbacks}) in {:.2} s; wrote {}{}",
        super::counted(out.n_frames(), "frame"),
        super::counted(report.steps, "step"),
        spacetime_geometry::Compact(report.alpha),
        spacetime_geometry::Compact(report.h),
        report.weights,
        report.solver,
        report.timings.total,
        args.output.out.display(),
        if args.output.view { " and the viewer, view.html" } else { "" }
    );
    Ok(())
}
