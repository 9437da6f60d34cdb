//! The metric `Diag(alpha, 1, 1, 1)` on `(t, x, y, z)` and relative alpha.

use crate::{GeometryError, Sequence};

/// The ratio to the natural alpha beyond which [`Metric::is_out_of_scale`] holds.
pub const OUT_OF_SCALE: f64 = 1e8;

/// The 4D metric `<X1, X2> = alpha t1 t2 + x1 x2 + y1 y2 + z1 z2` (paper section 3.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metric {
    alpha: f64,
}

impl Metric {
    /// `alpha` must be positive and finite.
    pub fn new(alpha: f64) -> Result<Self, GeometryError> {
        if alpha.is_finite() && alpha > 0.0 {
            Ok(Self { alpha })
        } else {
            Err(GeometryError::InvalidAlpha(alpha))
        }
    }

    /// Relative alpha (docs/conventions.md, "Input and indexing"): `alpha = a (mean spatial edge length / mean
    /// time step)^2`, the mean taken over every spatial edge of every frame, so that at
    /// `a = 1` a still vertex's temporal edge is as long as an average spatial edge.
    pub fn relative(a: f64, seq: &Sequence) -> Result<Self, GeometryError> {
        if !(a.is_finite() && a > 0.0) {
            return Err(GeometryError::InvalidAlpha(a));
        }
        let k = seq.n_frames();
        if k < 2 {
            return Err(GeometryError::TooFewFrames { what: "relative alpha", got: k, needed: 2 });
        }
        let mean_dt = (seq.times()[k - 1] - seq.times()[0]) / (k - 1) as f64;
        let l = seq.mean_edge_length();
        let alpha = a * (l / mean_dt).powi(2);
        if !(alpha.is_normal() && alpha > 0.0) {
            return Err(GeometryError::RelativeAlphaOutOfRange { relative: a, alpha, edge: l, dt: mean_dt });
        }
        Self::new(alpha)
    }

    /// The absolute `alpha`.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Whether `alpha` lies more than [`OUT_OF_SCALE`] times above or below `natural`
    /// (the alpha of [`Metric::relative`] at 1): so far out one kind of coupling, spatial
    /// or temporal, is lost to the other's rounding, and a solver that fails there fails
    /// for that reason (docs/spectrum.md, "What double precision resolves").
    pub fn is_out_of_scale(alpha: f64, natural: f64) -> bool {
        !(1.0 / OUT_OF_SCALE..=OUT_OF_SCALE).contains(&(alpha / natural))
    }

    /// `sqrt(alpha dt^2 + |d|^2)`: the 4D length of a displacement `d` over time `dt`.
    pub fn length(&self, dt: f64, d_squared: f64) -> f64 {
        (self.alpha * dt * dt + d_squared).sqrt()
    }
}
