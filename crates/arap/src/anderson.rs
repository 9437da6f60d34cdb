//! Anderson acceleration of a fixed-point map `x -> G(x)` (Walker & Ni 2011; Peng et
//! al. 2018 for geometry optimisation).

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use std::collections::VecDeque;

/// Length of the pieces the long vector operations are split into (in parallel). The
/// pieces and the order their partial sums are added in are fixed, so results do not
/// depend on the number of threads.
const PIECE: usize = 1 << 14;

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
        let mut next = vec![0.0; g.len()];
        self.step_into(x, g, &mut next);
        next
    }

    /// [`Self::step`] into `next` (of the length of `x` and `g`). Two passes over the
    /// long vectors: one forms `f = g - x`, the new differences and every dot product
    /// the small least-squares problem needs, the other the mixed iterate.
    ///
    /// # Panics
    ///
    /// Where `x`, `g` and `next` differ in length.
    pub fn step_into(&mut self, x: &[f64], g: &[f64], next: &mut [f64]) {
        assert!(x.len() == g.len() && g.len() == next.len(), "Anderson step on vectors of different lengths");
        let (mut f, mut g_copy) = (self.buffer(x.len()), self.buffer(g.len()));
        let mut last = self.last.take();
        if last.is_some() && self.df.len() == self.m {
            self.pool.extend(self.dg.pop_front().into_iter().chain(self.df.pop_front()));
            self.gram.pop_front();
            for row in &mut self.gram {
                row.remove(0);
            }
        }
        let sums = self.first_pass(x, g, &mut f, &mut g_copy, last.as_mut());
        let old = self.df.len();
        // `df_i . f` over the window (the new difference's last).
        let rhs = match last {
            Some((dg, df)) => {
                // The new Gram row: `df_i . df_new` over the window, then `df_new . df_new`.
                self.gram.push_back(sums[..=old].to_vec());
                self.dg.push_back(dg);
                self.df.push_back(df);
                sums[old + 1..].to_vec()
            }
            None => sums,
        };
        self.last = Some((g_copy, f));
        let k = self.df.len();
        let theta = if k == 0 { None } else { self.coefficients(rhs) };
        let dg: Vec<&[f64]> = self.dg.iter().map(Vec::as_slice).collect();
        let theta = theta.unwrap_or_default();
        next.par_chunks_mut(PIECE).zip(g.par_chunks(PIECE)).enumerate().for_each(|(piece, (out, g))| {
            let start = piece * PIECE;
            for (i, (n, g)) in out.iter_mut().zip(g).enumerate() {
                let mut v = *g;
                for (t, d) in theta.iter().zip(&dg) {
                    v -= t * d[start + i];
                }
                *n = v;
            }
        });
    }

    /// `f = g - x` and `g_copy = g`; where there is a previous pair `(g_prev, f_prev)`,
    /// it becomes the differences `(g - g_prev, f - f_prev)` in place. Returns the dot
    /// products of the differences in the window and the new one, `df_i . df_new`
    /// then `df_new . df_new` (none without a new difference), then `df_i . f` for
    /// each difference in the window and the new one last. Every dot product is summed
    /// per piece in order and then over the pieces in order (the same bits on any
    /// number of threads).
    fn first_pass(
        &self,
        x: &[f64],
        g: &[f64],
        f: &mut [f64],
        g_copy: &mut [f64],
        last: Option<&mut (Vec<f64>, Vec<f64>)>,
    ) -> Vec<f64> {
        let window: Vec<&[f64]> = self.df.iter().map(Vec::as_slice).collect();
        let sums_len = if last.is_some() { 2 * window.len() + 2 } else { window.len() };
        let pieces =
            f.par_chunks_mut(PIECE).zip(g_copy.par_chunks_mut(PIECE)).zip(x.par_chunks(PIECE).zip(g.par_chunks(PIECE)));
        let piece = |index: usize, ((f, g_copy), (x, g)), new| Piece { start: index * PIECE, x, g, f, g_copy, new };
        let partials: Vec<Vec<f64>> = match last {
            Some((dg, df)) => pieces
                .zip(dg.par_chunks_mut(PIECE).zip(df.par_chunks_mut(PIECE)))
                .enumerate()
                .map(|(i, (p, new))| piece(i, p, Some(new)).sums(&window, sums_len))
                .collect(),
            None => pieces.enumerate().map(|(i, p)| piece(i, p, None).sums(&window, sums_len)).collect(),
        };
        let mut sums = vec![-0.0; sums_len];
        for p in &partials {
            for (s, v) in sums.iter_mut().zip(p) {
                *s += v;
            }
        }
        sums
    }

    /// `theta` of the least-squares problem from the Gram matrix and `rhs = df_i . f`
    /// (its normal equations, solved by SVD); `None` where it has no finite solution.
    fn coefficients(&self, rhs: Vec<f64>) -> Option<DVector<f64>> {
        let k = rhs.len();
        let a = DMatrix::<f64>::from_fn(k, k, |i, j| if j <= i { self.gram[i][j] } else { self.gram[j][i] });
        let rhs = DVector::<f64>::from_vec(rhs);
        let scale = (0..k).map(|i| a[(i, i)]).fold(0.0, f64::max);
        match a.svd(true, true).solve(&rhs, 1e-12 * scale) {
            Ok(t) if t.iter().all(|v| v.is_finite()) => Some(t),
            _ => None,
        }
    }
}

/// One piece of the vectors of [`Anderson::step_into`]'s first pass, from row `start`.
struct Piece<'a> {
    start: usize,
    x: &'a [f64],
    g: &'a [f64],
    f: &'a mut [f64],
    g_copy: &'a mut [f64],
    /// The previous `(g, f)`, to become the new differences.
    new: Option<(&'a mut [f64], &'a mut [f64])>,
}

impl Piece<'_> {
    /// Fills the piece (`f = g - x`, `g_copy = g`, the new differences) and returns
    /// its partial dot products, laid out as [`Anderson::first_pass`] returns them,
    /// each summed from `-0.0` in row order (as `Iterator::sum` adds).
    fn sums(mut self, window: &[&[f64]], len: usize) -> Vec<f64> {
        let old = window.len();
        let mut acc = vec![-0.0; len];
        let (sum_df, sum_f) = acc.split_at_mut(if self.new.is_some() { old + 1 } else { 0 });
        for i in 0..self.f.len() {
            let (gi, row) = (self.g[i], self.start + i);
            let fi = gi - self.x[i];
            self.f[i] = fi;
            self.g_copy[i] = gi;
            if let Some((dg, df)) = self.new.as_mut() {
                dg[i] = gi - dg[i];
                let d = fi - df[i];
                df[i] = d;
                for (s, w) in sum_df.iter_mut().zip(window) {
                    *s += w[row] * d;
                }
                sum_df[old] += d * d;
                sum_f[old] += d * fi;
            }
            for (s, w) in sum_f.iter_mut().zip(window) {
                *s += w[row] * fi;
            }
        }
        acc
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
