//! Preconditioned conjugate gradients on a block-tridiagonal matrix, several
//! right-hand sides at once.

use crate::solver::check_solve_shapes;
use crate::{BlockTriError, BlockTridiagonal, BreakdownCause, SolveInfo, Solver};
use faer::{Mat, MatMut, MatRef};

/// `z = M^-1 r` for a symmetric positive definite preconditioner `M`.
pub trait Preconditioner: Send + Sync {
    /// Applies `M^-1` to every column of `r`.
    fn apply(&self, r: MatRef<'_, f64>, z: MatMut<'_, f64>);

    /// Its name in errors ("block Gauss-Seidel").
    fn name(&self) -> &'static str {
        "custom"
    }
}

/// No preconditioning (plain conjugate gradients).
#[derive(Debug, Clone, Copy, Default)]
pub struct IdentityPreconditioner;

impl Preconditioner for IdentityPreconditioner {
    fn apply(&self, r: MatRef<'_, f64>, mut z: MatMut<'_, f64>) {
        z.copy_from(r);
    }

    fn name(&self) -> &'static str {
        "identity"
    }
}

/// Stop rule of [`Pcg`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PcgOptions {
    /// Relative residual `|b - A x| / |b|` to reach in every column.
    pub tolerance: f64,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Where set, a column also stops once its residual is this fraction of the warm
    /// start's, `|b - A x| <= reduction |b - A x_0|` (an inexact solve for an outer
    /// iteration, the forcing term of inexact Newton methods).
    pub reduction: Option<f64>,
}

impl Default for PcgOptions {
    fn default() -> Self {
        Self { tolerance: 1e-10, max_iterations: 1000, reduction: None }
    }
}

/// Preconditioned conjugate gradients (Hestenes-Stiefel) for a symmetric positive
/// definite block-tridiagonal matrix. Each column runs its own recurrence; the matrix
/// product and the preconditioner act on all unfinished columns together. The
/// recurrence residual is confirmed by a true residual `b - A x` before stopping.
pub struct Pcg<P> {
    matrix: BlockTridiagonal,
    preconditioner: P,
    options: PcgOptions,
}

impl<P: Preconditioner> Pcg<P> {
    /// A solver for `matrix` with the given preconditioner.
    pub fn new(matrix: BlockTridiagonal, preconditioner: P, options: PcgOptions) -> Self {
        Self { matrix, preconditioner, options }
    }

    /// The matrix.
    pub fn matrix(&self) -> &BlockTridiagonal {
        &self.matrix
    }

    /// The preconditioner.
    pub fn preconditioner(&self) -> &P {
        &self.preconditioner
    }

    /// The stop rule.
    pub fn options(&self) -> PcgOptions {
        self.options
    }

    /// Changes the stop rule.
    pub fn set_options(&mut self, options: PcgOptions) {
        self.options = options;
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn col(m: &Mat<f64>, c: usize) -> &[f64] {
    m.col(c).try_as_col_major().expect("contiguous column").as_slice()
}

fn col_mut(m: &mut Mat<f64>, c: usize) -> &mut [f64] {
    m.col_mut(c).try_as_col_major_mut().expect("contiguous column").as_slice_mut()
}

impl<P: Preconditioner> Solver for Pcg<P> {
    fn dim(&self) -> usize {
        self.matrix.dim()
    }

    fn solve(&self, b: MatRef<'_, f64>, mut x_out: MatMut<'_, f64>) -> Result<SolveInfo, BlockTriError> {
        check_solve_shapes(self.dim(), b, &x_out)?;
        let n = self.dim();
        let cols = b.ncols();
        let b = b.to_owned();
        let mut x = x_out.to_owned();
        let norm = |m: &Mat<f64>, c: usize| dot(col(m, c), col(m, c)).sqrt();
        let b_norm: Vec<f64> = (0..cols).map(|c| norm(&b, c)).collect();
        let tol = self.options.tolerance;
        let mut r = Mat::<f64>::zeros(n, cols);
        let mut ax = Mat::<f64>::zeros(n, cols);
        let residual = |x: &Mat<f64>, r: &mut Mat<f64>, ax: &mut Mat<f64>| {
            self.matrix.apply(x.as_ref(), ax.as_mut());
            for c in 0..cols {
                for ((ri, bi), ai) in col_mut(r, c).iter_mut().zip(col(&b, c)).zip(col(ax, c)) {
                    *ri = bi - ai;
                }
            }
        };
        residual(&x, &mut r, &mut ax);
        // Per column: stop at |r| <= max(tol |b|, reduction |r_0|).
        let target: Vec<f64> = (0..cols)
            .map(|c| {
                let by_rhs = if b_norm[c] == 0.0 { tol } else { tol * b_norm[c] };
                by_rhs.max(self.options.reduction.map_or(0.0, |f| f * norm(&r, c)))
            })
            .collect();
        let done = |r: &Mat<f64>, c: usize| norm(r, c) <= target[c];
        let rel = |r: &Mat<f64>, c: usize| if b_norm[c] == 0.0 { norm(r, c) } else { norm(r, c) / b_norm[c] };
        let mut active: Vec<bool> = (0..cols).map(|c| !done(&r, c)).collect();
        for c in 0..cols {
            if b_norm[c] == 0.0 {
                col_mut(&mut x, c).fill(0.0);
                col_mut(&mut r, c).fill(0.0);
                active[c] = false;
            }
        }
        let mut z = Mat::<f64>::zeros(n, cols);
        if active.iter().any(|&a| a) {
            self.preconditioner.apply(r.as_ref(), z.as_mut());
        }
        let mut p = z.clone();
        let mut rz: Vec<f64> = (0..cols).map(|c| dot(col(&r, c), col(&z, c))).collect();
        // A breakdown: the first (iteration, column, cause); x keeps its last finite iterate.
        let mut breakdown: Option<(usize, BreakdownCause)> = None;
        let check_rz = |value: f64| {
            if !value.is_finite() {
                Some(BreakdownCause::PreconditionerNotFinite)
            } else if value <= 0.0 {
                Some(BreakdownCause::PreconditionerIndefinite)
            } else {
                None
            }
        };
        for c in 0..cols {
            if let Some(cause) = check_rz(rz[c]).filter(|_| active[c]) {
                breakdown = breakdown.or(Some((0, cause)));
                active[c] = false;
            }
        }
        let mut ap = Mat::<f64>::zeros(n, cols);
        let mut iterations = 0;
        let mut true_r = Mat::<f64>::zeros(n, cols);
        let mut true_r_current = false;
        while active.iter().any(|&a| a) && iterations < self.options.max_iterations {
            iterations += 1;
            true_r_current = false;
            self.matrix.apply(p.as_ref(), ap.as_mut());
            for c in 0..cols {
                if !active[c] {
                    continue;
                }
                let pap = dot(col(&p, c), col(&ap, c));
                let step = rz[c] / pap;
                if !(pap > 0.0 && step.is_finite()) {
                    breakdown = breakdown.or(Some((iterations, BreakdownCause::MatrixIndefinite)));
                    active[c] = false;
                    continue;
                }
                for (xi, pi) in col_mut(&mut x, c).iter_mut().zip(col(&p, c)) {
                    *xi += step * pi;
                }
                for (ri, ai) in col_mut(&mut r, c).iter_mut().zip(col(&ap, c)) {
                    *ri -= step * ai;
                }
            }
            let mut confirm = false;
            for c in (0..cols).filter(|&c| active[c]) {
                if done(&r, c) {
                    confirm = true;
                }
            }
            if confirm {
                // Confirm converged columns with the true residual (guards against drift).
                residual(&x, &mut true_r, &mut ax);
                true_r_current = true;
                for c in 0..cols {
                    if active[c] && done(&r, c) && done(&true_r, c) {
                        active[c] = false;
                    }
                }
            }
            if !active.iter().any(|&a| a) {
                break;
            }
            // The preconditioner only for a next step (not after the last one).
            self.preconditioner.apply(r.as_ref(), z.as_mut());
            for c in 0..cols {
                if !active[c] {
                    continue;
                }
                let rz_new = dot(col(&r, c), col(&z, c));
                if let Some(cause) = check_rz(rz_new) {
                    breakdown = breakdown.or(Some((iterations, cause)));
                    active[c] = false;
                    continue;
                }
                let beta = rz_new / rz[c];
                rz[c] = rz_new;
                for (pi, zi) in col_mut(&mut p, c).iter_mut().zip(col(&z, c)) {
                    *pi = zi + beta * *pi;
                }
            }
        }
        // The final check uses the true residual, from the last confirmation if x has
        // not moved since.
        if true_r_current {
            std::mem::swap(&mut r, &mut true_r);
        } else {
            residual(&x, &mut r, &mut ax);
        }
        // x is finite (no non-finite step is taken), and so is its residual.
        let worst = (0..cols).map(|c| rel(&r, c)).fold(0.0, f64::max);
        x_out.copy_from(&x);
        if !(0..cols).all(|c| done(&r, c)) {
            if let Some((iteration, cause)) = breakdown {
                return Err(BlockTriError::Breakdown {
                    preconditioner: self.preconditioner.name(),
                    iteration,
                    cause,
                    residual: worst,
                    tolerance: tol,
                });
            }
            return Err(BlockTriError::NotConverged {
                preconditioner: self.preconditioner.name(),
                iterations,
                residual: worst,
                tolerance: tol,
            });
        }
        Ok(SolveInfo { iterations, relative_residual: Some(worst) })
    }
}
