//! `spacetime spectrum`: the lowest eigenpairs of `W phi = lambda M phi`, as JSON, NumPy
//! arrays and pictures, and the heat kernel signature.

use crate::commands::render::{spaced, stage_png};
use crate::input::{add_inputs, create_output_dir, number, whole, MetricArgs, SequenceArgs, WeightArgs};
use anyhow::{bail, Context, Result};
use npyz::WriterBuilder;
use serde_json::json;
use spacetime_geometry::Compact;
use spacetime_io::{Inputs, Outputs};
use spacetime_spectrum::{heat_kernel_signature, spectrum_by, EigenProgress, EigenSolver};
use spacetime_viz::{line_plot, scalar_strip, Series, YScale};
use std::ops::ControlFlow;
use std::path::PathBuf;

/// Arguments of `spacetime spectrum`.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  spacetime spectrum ../shared/data/sequences/pcow-60 --alpha-relative 1 --count 20 --hks 0.1,1,10 --out spectrum/\n\nWrites eigenvalues.json (ascending), eigenvectors.npy (float64, (K*V, count), frame-major\nrows, M-orthonormal), spectrum.png, eigenfunctions.png and, with --hks, hks.npy\n((K*V, times)) and hks.png (docs/spectrum.md). Where one sparse factor of the whole\nsequence would not fit in memory, LOBPCG computes the pairs instead (a note says so)."
)]
pub struct Args {
    #[command(flatten)]
    input: SequenceArgs,
    #[command(flatten)]
    metric: MetricArgs,
    /// How many of the lowest eigenpairs (1 to 2000).
    #[arg(long, value_parser = whole::<u32>(1..=2000))]
    count: u32,
    #[command(flatten)]
    weights: WeightArgs,
    /// Heat kernel signature times, comma separated (positive, each once, at most 64).
    #[arg(long, value_delimiter = ',', value_parser = number, allow_hyphen_values = true)]
    hks: Vec<f64>,
    /// Eigensolver: one sparse factor where it fits in memory, else LOBPCG (auto).
    #[arg(long, value_enum, default_value = "auto")]
    eigensolver: Eigensolver,
    /// Output directory (created if needed).
    #[arg(long)]
    out: PathBuf,
}

/// `--eigensolver` (docs/spectrum.md).
#[derive(Clone, Copy, clap::ValueEnum)]
enum Eigensolver {
    /// Shift-invert Lanczos on one sparse factor where the factor fits in the memory available, else LOBPCG.
    Auto,
    /// Shift-invert Lanczos on one sparse factor (the faster where it fits; refused where it does not).
    ShiftInvert,
    /// LOBPCG preconditioned by the frames' block Gauss-Seidel sweep: memory linear in frames x vertices.
    Lobpcg,
}

impl From<Eigensolver> for EigenSolver {
    fn from(e: Eigensolver) -> Self {
        match e {
            Eigensolver::Auto => EigenSolver::Auto,
            Eigensolver::ShiftInvert => EigenSolver::ShiftInvert,
            Eigensolver::Lobpcg => EigenSolver::Lobpcg,
        }
    }
}

/// The `.npy` bytes of a `rows x cols` float64 array given by `at(row, col)`, C order.
fn npy(rows: usize, cols: usize, at: impl Fn(usize, usize) -> f64) -> Result<Vec<u8>> {
    let mut bytes = Vec::new();
    let mut w =
        npyz::WriteOptions::new().default_dtype().shape(&[rows as u64, cols as u64]).writer(&mut bytes).begin_nd()?;
    w.extend((0..rows).flat_map(|r| (0..cols).map(move |c| (r, c))).map(|(r, c)| at(r, c)))?;
    w.finish()?;
    Ok(bytes)
}

/// Most heat kernel signature times: `hks.png` shows a row of pictures for each.
const MAX_HKS_TIMES: usize = 64;

/// Runs `spacetime spectrum`.
pub fn run(args: Args) -> Result<()> {
    if args.hks.len() > MAX_HKS_TIMES {
        // hks.png has a row of pictures per time.
        bail!("--hks: at most {MAX_HKS_TIMES} times, got {}", args.hks.len());
    }
    let loaded = args.input.load()?;
    let mut inputs = Inputs::default();
    add_inputs(&mut inputs, &args.input, &loaded, "sequence");
    let out = &args.out;
    let files = ["eigenvalues.json", "eigenvectors.npy", "spectrum.png", "eigenfunctions.png", "hks.npy", "hks.png"];
    let targets: Vec<PathBuf> = files.iter().map(|f| out.join(f)).collect();
    let check = || -> Result<()> {
        if let Some(what) = inputs.describe(out) {
            bail!("{}: is {what}; write the spectrum elsewhere", out.display());
        }
        spacetime_io::check_directory_output(out, "the spectrum")?;
        for t in &targets {
            inputs.check_output(t)?;
        }
        Ok(())
    };
    check()?;
    let seq = &loaded.sequence;
    let metric = args.metric.metric(seq, &args.input.seq)?;
    let weighting = args.weights.weighting()?;
    let started = std::time::Instant::now();
    let spinner = super::Spinner::new(&format!("the lowest {} eigenpairs", args.count));
    let mut show = |p: &EigenProgress| {
        spinner.set_message(p.to_string());
        ControlFlow::Continue(())
    };
    let s = spectrum_by(seq, metric, weighting, args.count as usize, args.eigensolver.into(), &mut show);
    drop(spinner);
    let s = s.with_context(|| args.input.seq.display().to_string())?;
    if let Some(refused) = &s.stats.factor_refused {
        let line = format!("note: computed by LOBPCG, since one factor was refused: {refused}");
        eprintln!("{}", spacetime_io::plain_line(&line));
    }
    let seconds = started.elapsed().as_secs_f64();
    let hks = if args.hks.is_empty() { None } else { Some(heat_kernel_signature(&s, &args.hks)?) };
    check()?;
    // Every file staged before any is in place: all or none (a new eigenvalues.json
    // never beside an earlier run's eigenvectors).
    let mut outputs = Outputs::new();
    create_output_dir(&mut outputs, out, "the spectrum")?;
    let (k, v) = s.dims;
    let n = k * v;
    let shown: Vec<usize> = (0..s.values.len()).filter(|&i| Some(i) != s.constant).take(4).collect();
    // eigenfunctions.png needs a pair beside the constant; hks.* need --hks.
    let written: Vec<&str> = files
        .iter()
        .copied()
        .filter(|f| !(f.starts_with("hks") && hks.is_none() || *f == "eigenfunctions.png" && shown.is_empty()))
        .collect();
    let report = json!({
        "eigenvalues": s.values, "residuals": s.residuals, "constant": s.constant, "alpha": s.alpha,
        "frames": k, "vertices": v, "weights": weighting.name(), "solver": s.stats, "seconds": seconds,
        "eigenvectors": {"file": "eigenvectors.npy", "shape": [n, s.values.len()], "rows": "frame-major, k*V + i",
            "normalised": "M-orthonormal"},
        "files": written,
    });
    outputs.add(&out.join("eigenvalues.json"), serde_json::to_string_pretty(&report)?.as_bytes())?;
    outputs.add(&out.join("eigenvectors.npy"), &npy(n, s.values.len(), |r, c| s.vectors[(r, c)])?)?;
    let points: Vec<(f64, f64)> = s.values.iter().enumerate().map(|(i, l)| (i as f64, *l)).collect();
    let plot = line_plot(
        "lowest eigenvalues",
        "index",
        "lambda",
        &[Series { label: "lambda_i".into(), points }],
        YScale::Linear,
        (640, 400),
    )?;
    stage_png(&mut outputs, &out.join("spectrum.png"), &plot)?;
    let rows: Vec<(String, Vec<f64>)> = shown
        .iter()
        .map(|&i| (format!("phi_{i} ({})", short(s.values[i])), (0..n).map(|a| s.vectors[(a, i)]).collect()))
        .collect();
    let frames = spaced(k, 6);
    if written.contains(&"eigenfunctions.png") {
        stage_png(&mut outputs, &out.join("eigenfunctions.png"), &scalar_strip(seq, &rows, &frames, 150))?;
    }
    if let Some(h) = &hks {
        outputs.add(&out.join("hks.npy"), &npy(n, h.len(), |r, c| h[c][r])?)?;
        // The signature is positive: shown about its mean, per time.
        let rows: Vec<(String, Vec<f64>)> = h
            .iter()
            .zip(&args.hks)
            .map(|(values, t)| {
                let mean = values.iter().sum::<f64>() / values.len() as f64;
                (format!("HKS t={}", Compact(*t)), values.iter().map(|x| x - mean).collect())
            })
            .collect();
        stage_png(&mut outputs, &out.join("hks.png"), &scalar_strip(seq, &rows, &frames, 150))?;
    }
    outputs.commit()?;
    for stale in files.iter().filter(|f| !written.contains(f)).map(|f| out.join(f)).filter(|p| p.exists()) {
        let line = format!("note: {} is from an earlier run; this one did not write it", stale.display());
        eprintln!("{}", spacetime_io::plain_line(&line));
    }
    println!(
        "{} eigenpairs in {seconds:.2} s (lambda {} .. {}, largest residual {}); wrote {}",
        s.values.len(),
        Compact(s.values[0]),
        Compact(*s.values.last().unwrap_or(&0.0)),
        Compact(s.residuals.iter().copied().fold(0.0, f64::max)),
        out.display()
    );
    Ok(())
}

fn short(x: f64) -> String {
    format!("{x:.4e}")
}
