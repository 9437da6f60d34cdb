//! Anderson acceleration of a fixed-point map `x -> G(x)` (Walker & Ni 2011; Peng et
//! al. 2018 for geometry optimisation).

use nalgebra::{DMatrix, DVector};
use std::collections::VecDeque;

/// Type-II Anderson mixing over the last `m` iterates:
/// `x_next = g_k - sum_j theta_j (g_(j+1) - g_j)` with `theta` minimising
/// `|f_k - sum_j theta_j (f_(j+1) - f_j)|`, `f = g - x`.
#[derive(Debug, Clone)]
pub struct Anderson {
    m: usize,
    last: Option<(Vec<f64>, Vec<f64>)>,
    dg: VecDeque<Vec<f64>>,
    df: VecDeque<Vec<f64>>,
}

impl Anderson {
    /// A window of `m` differences.
    pub fn new(m: usize) -> Self {
        Self { m, last: None, dg: VecDeque::new(), df: VecDeque::new() }
    }

    /// Forgets the history (after a rejected step).
    pub fn reset(&mut self) {
        self.last = None;
        self.dg.clear();
        self.df.clear();
    }

    /// Records the pair `(x, g = G(x))` and returns the accelerated next iterate.
    pub fn step(&mut self, x: &[f64], g: &[f64]) -> Vec<f64> {
        let f: Vec<f64> = g.iter().zip(x).map(|(a, b)| a - b).collect();
        if let Some((g_prev, f_prev)) = self.last.take() {
            self.dg.push_back(g.iter().zip(&g_prev).map(|(a, b)| a - b).collect());
            self.df.push_back(f.iter().zip(&f_prev).map(|(a, b)| a - b).collect());
            if self.dg.len() > self.m {
                self.dg.pop_front();
                self.df.pop_front();
            }
        }
        self.last = Some((g.to_vec(), f.clone()));
        let k = self.df.len();
        if k == 0 {
            return g.to_vec();
        }
        // Normal equations of the small least-squares problem, solved by SVD.
        let mut a = DMatrix::<f64>::zeros(k, k);
        let mut rhs = DVector::<f64>::zeros(k);
        for i in 0..k {
            for j in 0..=i {
                let v: f64 = self.df[i].iter().zip(&self.df[j]).map(|(p, q)| p * q).sum();
                a[(i, j)] = v;
                a[(j, i)] = v;
            }
            rhs[i] = self.df[i].iter().zip(&f).map(|(p, q)| p * q).sum();
        }
        let scale = (0..k).map(|i| a[(i, i)]).fold(0.0, f64::max);
        let theta = match a.svd(true, true).solve(&rhs, 1e-12 * scale) {
            Ok(t) if t.iter().all(|v| v.is_finite()) => t,
            _ => return g.to_vec(),
        };
        let mut next = g.to_vec();
        for (j, t) in theta.iter().enumerate() {
            for (n, d) in next.iter_mut().zip(&self.dg[j]) {
                *n -= t * d;
            }
        }
        next
    }
}
