//! Anderson acceleration of a fixed-point map `x -> G(x)` (Walker & Ni 2011; Peng et
//! al. 2018 for geometry optimisation).

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use std::collections::VecDeque;

/// Length of the pieces the long vector operations are split into (in parallel). The
/// pieces and the order their partial sums are added in are fixed, so results do not
/// depend on the number of threads.
const PIECE: usize = 1 << 14;

/// `a . b`, in parallel.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let partial: Vec<f64> =
        a.par_chunks(PIECE).zip(b.par_chunks(PIECE)).map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum()).collect();
    partial.iter().sum()
}

/// `out = a - b`, in parallel.
fn difference_into(out: &mut [f64], a: &[f64], b: &[f64]) {
    out.par_chunks_mut(PIECE).zip(a.par_chunks(PIECE).zip(b.par_chunks(PIECE))).for_each(|(o, (x, y))| {
        for ((o, x), y) in o.iter_mut().zip(x).zip(y) {
            *o = x - y;
        }
    });
}

/// `prev = now - prev`, in parallel (a difference in the buffer of the older value).
fn subtract_from(prev: &mut [f64], now: &[f64]) {
    prev.par_chunks_mut(PIECE).zip(now.par_chunks(PIECE)).for_each(|(p, n)| {
        for (p, n) in p.iter_mut().zip(n) {
            *p = n - *p;
        }
    });
}

/// Type-II Anderson mixing over the last `m` iterates:
/// `x_next = g_k - sum_j theta_j (g_(j+1) - g_j)` with `theta` minimising
/// `|f_k - sum_j theta_j (f_(j+1) - f_j)|`, `f = g - x`. The Gram matrix of the `f`
/// differences is kept up to date (one new row per step, not the whole matrix).
#[derive(Debug, Clone)]
pub struct Anderson {
    m: usize,
    last: Option<(Vec<f64>, Vec<f64>)>,
    dg: VecDeque<Vec<f64>>,
    df: VecDeque<Vec<f64>>,
    /// `gram[i][j] = df_i . df_j`, `j <= i`.
    gram: VecDeque<Vec<f64>>,
    /// Buffers of vectors that left the window, reused (no allocation per step).
    pool: Vec<Vec<f64>>,
}

impl Anderson {
    /// A window of `m` differences.
    pub fn new(m: usize) -> Self {
        Self { m, last: None, dg: VecDeque::new(), df: VecDeque::new(), gram: VecDeque::new(), pool: Vec::new() }
    }

    /// Forgets the history (after a rejected step).
    pub fn reset(&mut self) {
        if let Some((g, f)) = self.last.take() {
            self.pool.extend([g, f]);
        }
        self.pool.extend(self.dg.drain(..).chain(self.df.drain(..)));
        self.gram.clear();
    }

    /// A buffer of length `n` (contents unspecified) from the pool.
    fn buffer(&mut self, n: usize) -> Vec<f64> {
        let mut v = self.pool.pop().unwrap_or_default();
        v.resize(n, 0.0);
        v
    }

    /// Records the pair `(x, g = G(x))` and returns the accelerated next iterate.
    pub fn step(&mut self, x: &[f64], g: &[f64]) -> Vec<f64> {
        let mut f = self.buffer(x.len());
        difference_into(&mut f, g, x);
        if let Some((mut dg, mut df)) = self.last.take() {
            // The previous g and f become the differences g - g_prev, f - f_prev.
            subtract_from(&mut dg, g);
            subtract_from(&mut df, &f);
            if self.df.len() == self.m {
                self.pool.extend(self.dg.pop_front().into_iter().chain(self.df.pop_front()));
                self.gram.pop_front();
                for row in &mut self.gram {
                    row.remove(0);
                }
            }
            let mut row: Vec<f64> = self.df.iter().map(|d| dot(d, &df)).collect();
            row.push(dot(&df, &df));
            self.gram.push_back(row);
            self.dg.push_back(dg);
            self.df.push_back(df);
        }
        let rhs: Vec<f64> = self.df.iter().map(|d| dot(d, &f)).collect();
        let mut g_copy = self.buffer(g.len());
        g_copy.par_chunks_mut(PIECE).zip(g.par_chunks(PIECE)).for_each(|(c, g)| c.copy_from_slice(g));
        self.last = Some((g_copy, f));
        let k = self.df.len();
        if k == 0 {
            return g.to_vec();
        }
        // Normal equations of the small least-squares problem, solved by SVD.
        let a = DMatrix::<f64>::from_fn(k, k, |i, j| if j <= i { self.gram[i][j] } else { self.gram[j][i] });
        let rhs = DVector::<f64>::from_vec(rhs);
        let scale = (0..k).map(|i| a[(i, i)]).fold(0.0, f64::max);
        let theta = match a.svd(true, true).solve(&rhs, 1e-12 * scale) {
            Ok(t) if t.iter().all(|v| v.is_finite()) => t,
            _ => return g.to_vec(),
        };
        let mut next = g.to_vec();
        let dg: Vec<&[f64]> = self.dg.iter().map(Vec::as_slice).collect();
        next.par_chunks_mut(PIECE).enumerate().for_each(|(piece, out)| {
            let (start, len) = (piece * PIECE, out.len());
            for (t, d) in theta.iter().zip(&dg) {
                for (n, d) in out.iter_mut().zip(&d[start..start + len]) {
                    *n -= t * d;
                }
            }
        });
        next
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a linear map `G(x) = M x + c` Anderson with a full window is GMRES in
    /// disguise: it reaches the fixed point of a 3-dimensional problem in a few steps,
    /// where the plain iteration (contraction 0.9) needs hundreds.
    #[test]
    fn solves_a_linear_fixed_point_in_a_few_steps() {
        let m = nalgebra::Matrix3::new(0.9, 0.05, 0.0, 0.0, 0.5, 0.1, 0.02, 0.0, 0.3);
        let c = nalgebra::Vector3::new(1.0, -2.0, 0.5);
        let fixed = (nalgebra::Matrix3::identity() - m).try_inverse().unwrap() * c;
        let g = |x: &[f64]| {
            let y = m * nalgebra::Vector3::from_column_slice(x) + c;
            y.as_slice().to_vec()
        };
        let mut acc = Anderson::new(6);
        let mut x = vec![0.0; 3];
        for _ in 0..6 {
            let gx = g(&x);
            x = acc.step(&x, &gx);
        }
        let err = (nalgebra::Vector3::from_column_slice(&x) - fixed).norm();
        assert!(err < 1e-10 * fixed.norm(), "{err:e}");
    }

    /// The incrementally kept Gram matrix equals the one computed afresh after the
    /// window has slid.
    #[test]
    fn the_gram_matrix_follows_the_window() {
        let mut acc = Anderson::new(3);
        let mut x: Vec<f64> = (0..40_000).map(|i| (i as f64 * 0.37).sin()).collect();
        for s in 0..7 {
            let g: Vec<f64> = x.iter().enumerate().map(|(i, v)| 0.8 * v + ((i + s) as f64 * 0.11).cos()).collect();
            x = acc.step(&x, &g);
        }
        assert_eq!(acc.df.len(), 3);
        for i in 0..3 {
            for j in 0..=i {
                let fresh: f64 = acc.df[i].iter().zip(&acc.df[j]).map(|(a, b)| a * b).sum();
                assert!((acc.gram[i][j] - fresh).abs() <= 1e-10 * fresh.abs().max(1.0), "{i} {j}");
            }
        }
    }
}
