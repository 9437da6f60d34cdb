//! Reproducible noise for benchmarks, and the error measure they report.

use crate::SmoothError;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use spacetime_geometry::{Compact, Sequence, Vector3};

/// `seq` with i.i.d. Gaussian noise of standard deviation `sigma * d` added to every
/// coordinate of every vertex of every frame, `d` the bounding-box diagonal over all
/// frames; the stream is ChaCha8 from `seed` (the same on every machine and version).
pub fn add_noise(seq: &Sequence, sigma: f64, seed: u64) -> Result<Sequence, SmoothError> {
    if !(sigma.is_finite() && sigma >= 0.0) {
        return Err(SmoothError::invalid("sigma", format!("must be finite and at least 0, got {}", Compact(sigma))));
    }
    let (lo, hi) = seq.bounding_box();
    let scale = sigma * (hi - lo).norm();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
    let noisy: Vec<Vector3<f64>> =
        seq.positions().iter().map(|p| p + Vector3::new(normal(), normal(), normal()) * scale).collect();
    let mut out = seq.clone();
    // The input's positions were valid: a position out of range is the noise's.
    out.set_positions(noisy).map_err(|e| {
        let message = format!(
            "{} x the diagonal {} is noise beyond the coordinates' range: {e}",
            Compact(sigma),
            Compact((hi - lo).norm())
        );
        SmoothError::invalid("sigma", message)
    })?;
    Ok(out)
}

/// The root-mean-square vertex distance between two sequences of the same size,
/// divided by `reference`'s bounding-box diagonal.
pub fn rms_error(a: &Sequence, reference: &Sequence) -> f64 {
    let (lo, hi) = reference.bounding_box();
    let n = a.positions().len().max(1) as f64;
    let sum: f64 = a.positions().iter().zip(reference.positions()).map(|(p, q)| (p - q).norm_squared()).sum();
    (sum / n).sqrt() / (hi - lo).norm()
}
