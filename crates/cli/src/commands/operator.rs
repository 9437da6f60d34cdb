//! `spacetime operator`: build a 3D+t operator and write it as Matrix Market or as
//! scipy's `.npz`.

use crate::input::{add_inputs, MetricArgs, SequenceArgs, WeightArgs};
use anyhow::{bail, Context, Result};
use spacetime_dec::{SpacetimeOperator, Weighting};
use spacetime_io::{write_matrix_market, write_npz, Inputs, MATRIX_FORMATS};
use sprs::CsMat;
use std::path::PathBuf;

/// Arguments of `spacetime operator`.
#[derive(clap::Args)]
#[command(
    after_help = "Example:\n  spacetime operator ../shared/data/sequences/horse-gallop --alpha 1 --matrix stiffness --out W.mtx\n  spacetime operator ../shared/data/sequences/horse-gallop --alpha-relative 1 --out W.npz\n\nRows and columns are frame-major: vertex i of frame k is row k*V + i (0-based)."
)]
pub struct Args {
    #[command(flatten)]
    input: SequenceArgs,
    #[command(flatten)]
    metric: MetricArgs,
    /// Which matrix to write.
    #[arg(long, value_enum, default_value = "stiffness")]
    matrix: MatrixKind,
    #[command(flatten)]
    weights: WeightArgs,
    /// Output file, its format by the extension: `.mtx` Matrix Market text, `.npz`
    /// scipy's `save_npz` layout (`scipy.sparse.load_npz` reads it). Written
    /// atomically; never an input, never a directory, FIFO or device; every value
    /// checked finite first.
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::ValueEnum, Clone, Copy, PartialEq)]
enum MatrixKind {
    /// W = d0^T *1 d0 (positive semidefinite, zero row sums).
    Stiffness,
    /// M = *0 (diagonal).
    Mass,
    /// Delta = M^-1/2 W M^-1/2 (paper Eq. 6).
    Laplacian,
    /// Paper Eq. (7), (11): Delta's off-diagonals, diagonal making rows sum to zero.
    LaplacianZeroRowSum,
}

/// Runs `spacetime operator`.
pub fn run(args: Args) -> Result<()> {
    let loaded = args.input.load()?;
    let mut inputs = Inputs::default();
    add_inputs(&mut inputs, &args.input, &loaded, "sequence");
    let format = inputs.check_output_file(&args.out, &MATRIX_FORMATS, "a matrix")?;
    let seq = &loaded.sequence;
    let metric = args.metric.metric(seq, &args.input.seq)?;
    let weighting = args.weights.weighting()?;
    if !matches!(weighting, Weighting::Dec) && args.matrix != MatrixKind::Stiffness {
        bail!("--weights other than dec define a stiffness only; use --matrix stiffness");
    }
    let op = SpacetimeOperator::with_weighting(seq, metric, weighting)
        .with_context(|| args.input.seq.display().to_string())?;
    inputs.check_output(&args.out)?;
    // The stiffness is written from the operator itself (no copy of the matrix).
    let m: std::borrow::Cow<'_, CsMat<f64>> = match args.matrix {
        MatrixKind::Stiffness => std::borrow::Cow::Borrowed(op.stiffness()),
        MatrixKind::Mass => {
            let d = op.mass().to_vec();
            std::borrow::Cow::Owned(CsMat::new((d.len(), d.len()), (0..=d.len()).collect(), (0..d.len()).collect(), d))
        }
        MatrixKind::Laplacian => std::borrow::Cow::Owned(op.laplacian()?),
        MatrixKind::LaplacianZeroRowSum => std::borrow::Cow::Owned(op.laplacian_zero_row_sum()?),
    };
    if format == "npz" {
        write_npz(&args.out, &m)?;
    } else {
        write_matrix_market(&args.out, &m)?;
    }
    println!(
        "alpha = {} (absolute); wrote {}x{} matrix, nnz {} (K = {}, V = {}) to {}",
        spacetime_geometry::Compact(metric.alpha()),
        m.rows(),
        m.cols(),
        m.nnz(),
        seq.n_frames(),
        seq.n_vertices(),
        args.out.display()
    );
    Ok(())
}
