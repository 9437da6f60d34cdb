//! Anderson acceleration of a fixed-point map `x -> G(x)` (Walker & Ni 2011; Peng et
//! al. 2018 for geometry optimisation).

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use spacetime_blocktri::dot4 as dot;
use std::collections::VecDeque;

/// Length of the pieces the long vector operations are split into (in parallel). The
/// pieces and the order their partial sums are added in are fixed, so results do not
/// depend on the number of threads.
const PIECE: usize = 1 << 14;

/// Type-II Anderson mixing over the last `m` iterates:
/// `x_next = g_k - sum_j theta_j (g_(j+1) - g_j)` with `theta` minimising
/// `|f_k - sum_j theta_j (f_(j+1) - f_j)|`, `f = g - x`. The Gram matrix of the `f`
/// differences is kept up to date (one new row per step, not the whole matrix).
///
/// The differences are kept in single precision by default: the least-squares problem
/// and the mixing both use the rounded vectors (relative error `2^-24` in each difference, far
/// below what the mixing needs), which halves the history's memory (12 vectors of the
/// window's size: 750 MB at 2 M vertex-frames in double precision) and the traffic of
/// both passes over it. So is the last `f`, a difference itself (`g - x`, of the size
/// of the steps). The `g` differences are formed as `(f - f_prev) + (x - x_prev)`, so
/// no copy of `g` is kept: [`Self::step_into`] reads the previous iterate from the
/// buffer it then writes the next one into.
///
/// `T` is the precision the differences are kept in: `f32` by default, `f64` where
/// the iteration must get closer to its fixed point than single-precision differences
/// let Anderson's extrapolation see (the 4D edit at relative tolerances below `1e-5`).
#[derive(Debug, Clone)]
pub struct Anderson<T = f32> {
    m: usize,
    /// The last `f`, while there is a history to extend.
    last: Option<Vec<T>>,
    dg: VecDeque<Vec<T>>,
    df: VecDeque<Vec<T>>,
    /// `gram[i][j] = df_i . df_j`, `j <= i`.
    gram: VecDeque<Vec<f64>>,
    /// Buffers that left the window or the last `f`, reused (no allocation per step).
    pool: Vec<Vec<T>>,
    /// [`Self::step`]'s copy of the last iterate.
    x_copy: Vec<f64>,
}

/// A precision Anderson's differences are kept in: `f32` or `f64`.
pub trait Difference: Copy + Default + Into<f64> + Send + Sync {
    /// `v` rounded to this precision.
    fn round(v: f64) -> Self;
    /// The window of `w`, if it is of this precision.
    fn unwrap(w: Window) -> Option<Anderson<Self>>;
    /// `a` as a window of either precision.
    fn wrap(a: Anderson<Self>) -> Window;
}

impl Difference for f32 {
    #[inline]
    fn round(v: f64) -> Self {
        v as f32
    }

    fn unwrap(w: Window) -> Option<Anderson<Self>> {
        match w {
            Window::Single(a) => Some(a),
            Window::Double(_) => None,
        }
    }

    fn wrap(a: Anderson<Self>) -> Window {
        Window::Single(a)
    }
}

impl Difference for f64 {
    #[inline]
    fn round(v: f64) -> Self {
        v
    }

    fn unwrap(w: Window) -> Option<Anderson<Self>> {
        match w {
            Window::Double(a) => Some(a),
            Window::Single(_) => None,
        }
    }

    fn wrap(a: Anderson<Self>) -> Window {
        Window::Double(a)
    }
}

/// An [`Anderson`] of either precision, kept from one run of an iteration to the next
/// (see [`Anderson::new_map`]).
#[derive(Debug, Clone)]
pub enum Window {
    /// Single-precision differences.
    Single(Anderson<f32>),
    /// Double-precision differences.
    Double(Anderson<f64>),
}

/// A buffer of length `n` (contents unspecified) from `pool`, or a new one. A new one
/// is `vec![0; n]`, which the allocator takes from pages that are already zero (at
/// 2 M vertex-frames each buffer is 31 MB, and growing an empty one wrote its zeros
/// first, for the first pass to overwrite them all).
fn buffer<T: Difference>(pool: &mut Vec<Vec<T>>, n: usize) -> Vec<T> {
    match pool.pop() {
        Some(mut v) => {
            v.resize(n, T::default());
            v
        }
        None => vec![T::default(); n],
    }
}

impl<T: Difference> Anderson<T> {
    /// A window of `m` differences.
    pub fn new(m: usize) -> Self {
        Self {
            m,
            last: None,
            dg: VecDeque::new(),
            df: VecDeque::new(),
            gram: VecDeque::new(),
            pool: Vec::new(),
            x_copy: Vec::new(),
        }
    }

    /// Keeps the window of differences and forgets the last `f`: the next step is the
    /// first on a new map `G'(x) = G(x) + c`, `c` constant (the same system with new
    /// targets for its held vertices), whose differences `G'(x) - G'(y) = G(x) - G(y)`
    /// the window still describes; the last `f` belongs to the old map. The first step
    /// then mixes with the old window instead of being a plain step.
    pub fn new_map(&mut self) {
        self.pool.extend(self.last.take());
    }

    /// The length of the vectors in the window (`None` while it is empty).
    pub fn vector_len(&self) -> Option<usize> {
        self.df.front().map(Vec::len)
    }

    /// The number of differences the window holds at most.
    pub fn window_size(&self) -> usize {
        self.m
    }

    /// Forgets the history (after a rejected step).
    pub fn reset(&mut self) {
        self.pool.extend(self.last.take());
        self.pool.extend(self.dg.drain(..).chain(self.df.drain(..)));
        self.gram.clear();
    }

    /// Records the pair `(x, g = G(x))` and returns the accelerated next iterate
    /// (keeping a copy of `x` for the next step's differences).
    pub fn step(&mut self, x: &[f64], g: &[f64]) -> Vec<f64> {
        let mut next = std::mem::take(&mut self.x_copy);
        next.resize(x.len(), 0.0);
        self.step_into(x, g, &mut next);
        self.x_copy = x.to_vec();
        next
    }

    /// [`Self::step`] without the copy: `previous_then_next` holds, on entry, the `x`
    /// of the previous step (read only where there is a history: not at the first step
    /// nor after [`Self::reset`]), and on return the next iterate. Two passes over the
    /// long vectors: one forms `f = g - x`, the new differences and every dot product
    /// the small least-squares problem needs, the other the mixed iterate.
    ///
    /// # Panics
    ///
    /// Where `x`, `g` and `previous_then_next` differ in length.
    pub fn step_into(&mut self, x: &[f64], g: &[f64], previous_then_next: &mut [f64]) {
        let next = previous_then_next;
        assert!(x.len() == g.len() && g.len() == next.len(), "Anderson step on vectors of different lengths");
        let n = x.len();
        let last = self.last.take();
        if last.is_some() && self.df.len() == self.m {
            self.pool.extend(self.dg.pop_front().into_iter().chain(self.df.pop_front()));
            self.gram.pop_front();
            for row in &mut self.gram {
                row.remove(0);
            }
        }
        let mut f = buffer(&mut self.pool, n);
        let mut new = last.as_ref().map(|f_prev| (f_prev, buffer(&mut self.pool, n), buffer(&mut self.pool, n)));
        let sums = self.first_pass(x, g, &*next, &mut f, new.as_mut());
        let old = self.df.len();
        // `df_i . f` over the window (the new difference's last).
        let rhs = match new {
            Some((_, dg, df)) => {
                // The new Gram row: `df_i . df_new` over the window, then `df_new . df_new`.
                self.gram.push_back(sums[..=old].to_vec());
                self.dg.push_back(dg);
                self.df.push_back(df);
                sums[old + 1..].to_vec()
            }
            None => sums,
        };
        self.pool.extend(last);
        self.last = Some(f);
        let k = self.df.len();
        let theta = if k == 0 { None } else { self.coefficients(rhs) };
        let dg: Vec<&[T]> = self.dg.iter().map(Vec::as_slice).collect();
        let theta = theta.unwrap_or_default();
        // `next_i = g_i - theta_0 dg_0,i - theta_1 dg_1,i - ...`, each piece one
        // difference after another (the same operations on each entry in the same
        // order as entry by entry, but a loop along the rows, which vectorises).
        next.par_chunks_mut(PIECE).zip(g.par_chunks(PIECE)).enumerate().for_each(|(piece, (out, g))| {
            let start = piece * PIECE;
            out.copy_from_slice(g);
            for (&t, d) in theta.iter().zip(&dg) {
                for (n, &d) in out.iter_mut().zip(&d[start..start + g.len()]) {
                    *n -= t * d.into();
                }
            }
        });
    }

    /// Forms `f = g - x` (rounded to `T`) and, where there is a previous
    /// `f_prev` (in `new`, with the buffers of the new differences), `df = f - f_prev`
    /// and `dg = df + (x - x_prev)`, both rounded to `T` after. Returns
    /// the dot products of the (rounded) differences in the window and the new one,
    /// `df_i . df_new` then `df_new . df_new` (none without a new difference), then
    /// `df_i . f` for each difference in the window and the new one last. Every dot
    /// product is summed per piece in order and then over the pieces in order (the
    /// same bits on any number of threads).
    fn first_pass(
        &self,
        x: &[f64],
        g: &[f64],
        x_prev: &[f64],
        f: &mut [T],
        new: Option<&mut NewDifferences<'_, T>>,
    ) -> Vec<f64> {
        let window: Vec<&[T]> = self.df.iter().map(Vec::as_slice).collect();
        let sums_len = if new.is_some() { 2 * window.len() + 2 } else { window.len() };
        let pieces = f.par_chunks_mut(PIECE).zip(x.par_chunks(PIECE).zip(g.par_chunks(PIECE)));
        let piece = |index: usize, (f, (x, g)), new| Piece { start: index * PIECE, x, g, f, new };
        let partials: Vec<Vec<f64>> = match new {
            Some((f_prev, dg, df)) => pieces
                .zip(x_prev.par_chunks(PIECE).zip(f_prev.par_chunks(PIECE)))
                .zip(dg.par_chunks_mut(PIECE).zip(df.par_chunks_mut(PIECE)))
                .enumerate()
                .map(|(i, ((p, prev), new))| piece(i, p, Some((prev, new))).sums(&window, sums_len))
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

/// The previous `f`, and the buffers of the new differences `(dg, df)`.
type NewDifferences<'a, T> = (&'a Vec<T>, Vec<T>, Vec<T>);

/// The previous `x` and `f` of one piece and its new differences `(dg, df)`.
type NewPiece<'a, T> = ((&'a [f64], &'a [T]), (&'a mut [T], &'a mut [T]));

/// One piece of the vectors of [`Anderson::step_into`]'s first pass, from row `start`.
struct Piece<'a, T> {
    start: usize,
    x: &'a [f64],
    g: &'a [f64],
    f: &'a mut [T],
    new: Option<NewPiece<'a, T>>,
}

/// Rows of a piece handled together: their `f` and new `df` formed first (kept in two
/// small arrays), then each dot product over them.
const BLOCK: usize = 256;

impl<T: Difference> Piece<'_, T> {
    /// Fills the piece (`f = g - x` and the new differences, rounded to `T`) and
    /// returns its partial dot products, laid out as
    /// [`Anderson::first_pass`] returns them: block by block of [`BLOCK`] rows, each
    /// block's sums ([`dot4`](spacetime_blocktri::dot4)) added in order.
    fn sums(mut self, window: &[&[T]], len: usize) -> Vec<f64> {
        let (n, old) = (self.f.len(), window.len());
        let window: Vec<&[T]> = window.iter().map(|w| &w[self.start..self.start + n]).collect();
        let mut acc = vec![0.0; len];
        let (sum_df, sum_f) = acc.split_at_mut(if self.new.is_some() { old + 1 } else { 0 });
        let (mut f_block, mut df_block) = ([0.0; BLOCK], [0.0; BLOCK]);
        for first in (0..n).step_by(BLOCK) {
            let rows = first..(first + BLOCK).min(n);
            let (fb, db) = (&mut f_block[..rows.len()], &mut df_block[..rows.len()]);
            let (x, g) = (&self.x[rows.clone()], &self.g[rows.clone()]);
            for (j, (&xi, &gi)) in x.iter().zip(g).enumerate() {
                fb[j] = gi - xi;
            }
            for (f, &fi) in self.f[rows.clone()].iter_mut().zip(&*fb) {
                *f = T::round(fi);
            }
            if let Some(((x_prev, f_prev), (dg, df))) = self.new.as_mut() {
                for (j, i) in rows.clone().enumerate() {
                    let change = fb[j] - f_prev[i].into();
                    dg[i] = T::round(change + (x[j] - x_prev[i]));
                    let rounded = T::round(change);
                    df[i] = rounded;
                    db[j] = rounded.into();
                }
            }
            let (fb, db) = (&*fb, &*db);
            if self.new.is_some() {
                for (s, w) in sum_df.iter_mut().zip(&window) {
                    *s += dot(&w[rows.clone()], db);
                }
                sum_df[old] += dot(db, db);
                sum_f[old] += dot(db, fb);
            }
            for (s, w) in sum_f.iter_mut().zip(&window) {
                *s += dot(&w[rows.clone()], fb);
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
        let mut acc = Anderson::<f64>::new(6);
        let mut x = vec![0.0; 3];
        for _ in 0..6 {
            let gx = g(&x);
            x = acc.step(&x, &gx);
        }
        let err = (nalgebra::Vector3::from_column_slice(&x) - fixed).norm();
        assert!(err < 1e-10 * fixed.norm(), "{err:e}");
    }

    /// After a full window on `G(x) = M x + c`, the map `M x + c'` (new targets) is
    /// solved in one step by the kept window: its differences span the space, so the
    /// mixing is the exact secant (Newton) step, `x* = (I - M)^-1 c'`. A fresh window
    /// (or one whose last `f` still belonged to the old map) does not get there.
    #[test]
    fn a_kept_window_solves_a_shifted_map_in_one_step() {
        let m = nalgebra::Matrix3::new(0.9, 0.05, 0.0, 0.0, 0.5, 0.1, 0.02, 0.0, 0.3);
        let map = |c: nalgebra::Vector3<f64>| {
            move |x: &[f64]| (m * nalgebra::Vector3::from_column_slice(x) + c).as_slice().to_vec()
        };
        let (c, shifted) = (nalgebra::Vector3::new(1.0, -2.0, 0.5), nalgebra::Vector3::new(1.5, -1.0, 0.0));
        let fixed = (nalgebra::Matrix3::identity() - m).try_inverse().unwrap() * shifted;
        let error = |x: &[f64]| (nalgebra::Vector3::from_column_slice(x) - fixed).norm() / fixed.norm();
        let mut kept = Anderson::<f64>::new(6);
        let mut x = vec![0.0; 3];
        for _ in 0..6 {
            let gx = map(c)(&x);
            x = kept.step(&x, &gx);
        }
        let (g, g_shifted) = (map(c), map(shifted));
        let mut stale = kept.clone();
        kept.new_map();
        let continued = kept.step(&x, &g_shifted(&x));
        assert!(error(&continued) < 1e-10, "{:e}", error(&continued));
        let fresh = Anderson::<f64>::new(6).step(&x, &g_shifted(&x));
        assert!(error(&fresh) > 1e-2, "{:e}", error(&fresh));
        let mixed = stale.step(&x, &g_shifted(&x));
        assert!(error(&mixed) > 1e-6, "{:e}", error(&mixed));
        assert!(error(&g(&x)) > 1e-2);
    }

    /// The incrementally kept Gram matrix equals the one computed afresh after the
    /// window has slid.
    #[test]
    fn the_gram_matrix_follows_the_window() {
        let mut acc = Anderson::<f32>::new(3);
        let mut x: Vec<f64> = (0..40_000).map(|i| (i as f64 * 0.37).sin()).collect();
        for s in 0..7 {
            let g: Vec<f64> = x.iter().enumerate().map(|(i, v)| 0.8 * v + ((i + s) as f64 * 0.11).cos()).collect();
            x = acc.step(&x, &g);
        }
        assert_eq!(acc.df.len(), 3);
        for i in 0..3 {
            for j in 0..=i {
                let fresh: f64 = acc.df[i].iter().zip(&acc.df[j]).map(|(&a, &b)| f64::from(a) * f64::from(b)).sum();
                assert!((acc.gram[i][j] - fresh).abs() <= 1e-10 * fresh.abs().max(1.0), "{i} {j}");
            }
        }
    }
}
