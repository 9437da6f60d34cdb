//! Best-fitting rotations (the ARAP local step).
//!
//! With the covariance `S = sum_j w_j e_j e'_j^T = U Sigma V^T`, the rotation
//! `R = V U^T` minimises `sum_j w_j |e'_j - R e_j|^2`; where `det(V U^T) < 0` the column
//! of `U` of the smallest singular value changes sign (the sign fix of Sorkine & Alexa
//! 2007). `R` is then the orthogonal polar factor of `S^T` whenever `det S > 0`
//! (`S^T = (V U^T)(U Sigma U^T)`), and that factor is what the fast path computes:
//! Newton's iteration `X <- (g X + (g X)^-T) / 2` from `X = S^T`, with Higham's scaling
//! `g = sqrt(|X^-1|_F / |X|_F)` while far from convergence (Higham, *Functions of
//! Matrices*, 2008, Alg. 8.20). It converges quadratically, so it stops once a step
//! changes `X` by less than `1e-8` (Frobenius), the next error being of order `1e-16`.
//! Where `det S` is not clearly positive (`det S <= 1e-8 |S|_F^d`: the sign fix may be
//! needed, or `S` is nearly singular), or the iteration has not converged in
//! [`NEWTON_STEPS`] steps, the SVD gives the answer. A zero or non-finite `S` gives the identity.
//!
//! The iteration is written once, over a lane type: `f64` for one covariance, or four
//! covariances side by side ([`fit_rotations4`]), each lane taking the steps it would
//! take alone.

use nalgebra::{Matrix3, Matrix4, SMatrix};
use simba::simd::{AutoF64x4, SimdBool, SimdRealField, SimdValue};

/// The lanes of [`fit_rotations4`]: one covariance each.
type Lanes = AutoF64x4;
const LANES: usize = Lanes::LANES;

/// The most Newton steps before the SVD takes over (a condition number of about
/// `1e12` needs 10 with the scaling).
pub const NEWTON_STEPS: usize = 30;

/// The rotation `R` minimising `sum_j w_j |e'_j - R e_j|^2` for the 3 x 3 covariance
/// `S = sum_j w_j e_j e'_j^T`, sign fix included (see the module documentation).
pub fn fit_rotation3(s: &Matrix3<f64>) -> Matrix3<f64> {
    fit_one(s, fit_by_svd3)
}

/// The rotation `R` minimising `sum_j w_j |e'_j - R e_j|^2` for the 4 x 4 covariance
/// `S = sum_j w_j e_j e'_j^T`, sign fix included (see the module documentation).
/// [`fit_rotations4`] gives the same bits for many covariances, faster.
pub fn fit_rotation4(s: &Matrix4<f64>) -> Matrix4<f64> {
    fit_one(s, fit_by_svd4)
}

/// [`fit_rotation4`] of every covariance of `covariances`, into `rotations` (of the
/// same length), bit for bit: four at a time, one per lane of simba's [`AutoF64x4`]
/// (nalgebra's scalar types), compiled for the widest vector unit the CPU has (AVX2 on x86-64
/// where present). Lanes that leave the Newton path (see the module documentation)
/// are finished one by one.
///
/// ```
/// use nalgebra::Matrix4;
/// use spacetime_arap::{fit_rotation4, fit_rotations4};
/// let s: Vec<Matrix4<f64>> =
///     (0..6).map(|i| Matrix4::from_fn(|r, c| ((3 * r + 5 * c + i) % 7) as f64 - 2.5)).collect();
/// let mut r = vec![Matrix4::zeros(); 6];
/// fit_rotations4(&s, &mut r);
/// for (s, r) in s.iter().zip(&r) {
///     assert_eq!(*r, fit_rotation4(s));
/// }
/// ```
///
/// # Panics
///
/// If the two slices differ in length.
pub fn fit_rotations4(covariances: &[Matrix4<f64>], rotations: &mut [Matrix4<f64>]) {
    assert_eq!(covariances.len(), rotations.len(), "one rotation per covariance");
    pulp::Arch::new().dispatch(FitLanes { covariances, rotations });
}

/// Whether the fit of `s` is the identity without any work: a zero or non-finite `S`.
fn is_trivial<const D: usize>(s: &SMatrix<f64, D, D>) -> bool {
    !s.iter().all(|x| x.is_finite()) || s.iter().all(|&x| x == 0.0)
}

/// The fit of one covariance: Newton where it applies, else `svd(s)`.
fn fit_one<const D: usize>(
    s: &SMatrix<f64, D, D>,
    svd: fn(&SMatrix<f64, D, D>) -> SMatrix<f64, D, D>,
) -> SMatrix<f64, D, D>
where
    Square<f64, D>: Cofactors<f64>,
{
    if is_trivial(s) {
        return SMatrix::identity();
    }
    match polar_newton(&Square::<f64, D>::from_matrix(s)) {
        (x, true) => SMatrix::from_fn(|i, j| x.0[j][i]),
        _ => svd(s),
    }
}

/// [`fit_rotations4`] inside pulp's dispatch: everything it calls is inlined there.
struct FitLanes<'a> {
    covariances: &'a [Matrix4<f64>],
    rotations: &'a mut [Matrix4<f64>],
}

impl pulp::WithSimd for FitLanes<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        for (s, r) in self.covariances.chunks(LANES).zip(self.rotations.chunks_mut(LANES)) {
            // Lane l holds s[l]; trivial lanes and those past the end hold the identity
            // (Newton's fixed point), so that no lane computes on a non-finite value.
            let trivial: [bool; LANES] = std::array::from_fn(|l| s.get(l).map_or(true, is_trivial));
            let mut lanes = Square::<Lanes, 4>::identity();
            for (l, s) in s.iter().enumerate().filter(|&(l, _)| !trivial[l]) {
                for j in 0..4 {
                    for i in 0..4 {
                        lanes.0[j][i].replace(l, s[(i, j)]);
                    }
                }
            }
            let (x, ok) = polar_newton(&lanes);
            for (l, r) in r.iter_mut().enumerate() {
                *r = if trivial[l] {
                    Matrix4::identity()
                } else if ok.extract(l) {
                    Matrix4::from_fn(|i, j| x.0[j][i].extract(l))
                } else {
                    fit_by_svd4(&s[l])
                };
            }
        }
    }
}

/// The orthogonal polar factor of `S^T` by scaled Newton steps, lane by lane (`T` is
/// `f64`, one lane, or a vector of lanes, each its own covariance), and the lanes where
/// it applies: `det S > 1e-8 |S|_F^d` clearly and the iteration converged. The other
/// lanes' values are meaningless. Every lane takes exactly the steps it would take alone:
/// a lane's iterate stops changing once it has converged or failed.
#[inline(always)]
fn polar_newton<T, const D: usize>(s: &Square<T, D>) -> (Square<T, D>, T::SimdBool)
where
    T: SimdRealField<Element = f64> + Copy,
    T::SimdBool: SimdValue<Element = bool>,
    Square<T, D>: Cofactors<T>,
{
    let c = T::splat;
    let mut x = s.transpose().scaled(c(1.0) / s.norm_squared().simd_sqrt());
    let none = T::SimdBool::splat(false);
    let (mut scaled, mut done, mut failed) = (!none, none, none);
    for step in 0..NEWTON_STEPS {
        let (cofactors, det) = x.cofactors_det();
        // The sign of a determinant below about `eps |S|^d` is rounding noise; such
        // nearly singular covariances go to the SVD.
        if step == 0 {
            failed = !det.simd_gt(c(1e-8));
        }
        let inv_t = cofactors.scaled(c(1.0) / det);
        // g = sqrt(|X^-1|_F / |X|_F), from the squared norms.
        let g = (inv_t.norm_squared() / x.norm_squared()).simd_sqrt().simd_sqrt().select(scaled, c(1.0));
        // Also false where g is not a number.
        failed = failed | (!done & !(g.simd_gt(c(0.0)) & g.simd_le(c(1e6))));
        let next = x.combine(c(0.5) * g, &inv_t, c(0.5) / g);
        let change2 = next.distance_squared(&x);
        let active = !(done | failed);
        x = next.select(active, &x);
        done = done | (active & change2.simd_lt(c(1e-8)) & !scaled);
        // Scaling only speeds up the early steps; near the end it would spoil the
        // quadratic convergence.
        scaled = (active & change2.simd_gt(c(1e-4))) | (!active & scaled);
        if (done | failed).all() {
            break;
        }
    }
    // Unscaled and this close, the error of `x` is about `change^2 / 2 < 5e-9`: one
    // Newton-Schulz step `x (3 I - x^T x) / 2` (error `3 e^2 / 2`, below 1e-16) finishes
    // without another inverse.
    let x_tx = x.transpose().product(&x);
    let finished = x.product(&Square::identity().combine(c(1.5), &x_tx, c(-0.5)));
    (finished, done & !failed)
}

/// A `D x D` matrix of `T` (`f64`, or a vector of lanes, each lane its own matrix) with
/// the few operations Newton's iteration needs, each inlined: compiled inside pulp's
/// dispatch, unlike nalgebra's operations (calls at the baseline vector width). Entry
/// `(i, j)` is `self.0[j][i]`.
#[derive(Clone, Copy)]
struct Square<T, const D: usize>([[T; D]; D]);

impl<T: SimdRealField<Element = f64> + Copy, const D: usize> Square<T, D> {
    #[inline(always)]
    fn identity() -> Self {
        let mut m = [[T::splat(0.0); D]; D];
        for (i, column) in m.iter_mut().enumerate() {
            column[i] = T::splat(1.0);
        }
        Square(m)
    }

    #[inline(always)]
    fn from_matrix(s: &SMatrix<f64, D, D>) -> Self {
        let mut m = [[T::splat(0.0); D]; D];
        for (j, column) in m.iter_mut().enumerate() {
            for (i, e) in column.iter_mut().enumerate() {
                *e = T::splat(s[(i, j)]);
            }
        }
        Square(m)
    }

    #[inline(always)]
    fn transpose(&self) -> Self {
        let mut m = self.0;
        for (j, column) in m.iter_mut().enumerate() {
            for (i, e) in column.iter_mut().enumerate() {
                *e = self.0[i][j];
            }
        }
        Square(m)
    }

    /// `a self + b other`.
    #[inline(always)]
    fn combine(&self, a: T, other: &Self, b: T) -> Self {
        let mut m = self.0;
        for j in 0..D {
            for i in 0..D {
                m[j][i] = self.0[j][i] * a + other.0[j][i] * b;
            }
        }
        Square(m)
    }

    #[inline(always)]
    fn scaled(&self, a: T) -> Self {
        let mut m = self.0;
        for j in 0..D {
            for i in 0..D {
                m[j][i] = self.0[j][i] * a;
            }
        }
        Square(m)
    }

    /// The squared Frobenius norm.
    #[inline(always)]
    fn norm_squared(&self) -> T {
        self.distance_squared(&Square([[T::splat(0.0); D]; D]))
    }

    /// `|self - other|_F^2`, summed row by row and then pairwise (short dependency chains).
    #[inline(always)]
    fn distance_squared(&self, other: &Self) -> T {
        let mut rows = [T::splat(0.0); D];
        for j in 0..D {
            for i in 0..D {
                let d = self.0[j][i] - other.0[j][i];
                rows[i] += d * d;
            }
        }
        pairwise_sum(rows)
    }

    /// `self b`.
    #[inline(always)]
    fn product(&self, b: &Self) -> Self {
        let mut m = [[T::splat(0.0); D]; D];
        for (j, column) in m.iter_mut().enumerate() {
            for (i, e) in column.iter_mut().enumerate() {
                let mut acc = self.0[0][i] * b.0[j][0];
                for k in 1..D {
                    acc += self.0[k][i] * b.0[j][k];
                }
                *e = acc;
            }
        }
        Square(m)
    }

    /// `self` in the lanes of `mask`, `other` in the others.
    #[inline(always)]
    fn select(&self, mask: T::SimdBool, other: &Self) -> Self {
        let mut m = self.0;
        for j in 0..D {
            for i in 0..D {
                m[j][i] = self.0[j][i].select(mask, other.0[j][i]);
            }
        }
        Square(m)
    }
}

macro_rules! svd_fit {
    ($svd:ident, $m:ty, $d:expr) => {
        /// `V U^T` from the SVD of `S`, with the sign fix.
        fn $svd(s: &$m) -> $m {
            let svd = s.svd(true, true);
            // Invariant: both factors were asked for, so nalgebra computed both.
            let (Some(mut u), Some(v_t)) = (svd.u, svd.v_t) else {
                debug_assert!(false, "U and V^T were requested");
                return <$m>::identity();
            };
            let v = v_t.transpose();
            let mut r = v * u.transpose();
            if r.determinant() < 0.0 {
                let smallest = svd.singular_values.imin();
                for i in 0..$d {
                    u[(i, smallest)] = -u[(i, smallest)];
                }
                r = v * u.transpose();
            }
            r
        }
    };
}

svd_fit!(fit_by_svd3, Matrix3<f64>, 3);
svd_fit!(fit_by_svd4, Matrix4<f64>, 4);

/// `v[0] + v[1] + ...`, adding neighbours pairwise: `(v0 + v1) + (v2 + v3)` for four,
/// `(v0 + v1) + v2` for three. Written out for those two (a loop over the halvings
/// stayed a loop through memory in the compiled code, a chain of stores and loads in
/// every Newton step).
#[inline(always)]
fn pairwise_sum<T: SimdRealField + Copy, const D: usize>(mut v: [T; D]) -> T {
    match D {
        3 => (v[0] + v[1]) + v[2],
        4 => (v[0] + v[1]) + (v[2] + v[3]),
        _ => {
            let mut n = D;
            while n > 1 {
                for i in 0..n / 2 {
                    v[i] = v[2 * i] + v[2 * i + 1];
                }
                if n % 2 == 1 {
                    v[n / 2] = v[n - 1];
                }
                n = n.div_ceil(2);
            }
            v[0]
        }
    }
}

/// The cofactor matrix `C` and the determinant, `M C^T = det(M) I` (so `M^-T = C / det M`).
trait Cofactors<T>: Sized {
    fn cofactors_det(&self) -> (Self, T);
}

impl<T: SimdRealField + Copy> Cofactors<T> for Square<T, 3> {
    /// Row `i` of `C` is the cross product of the other two rows of `M`, in cyclic order.
    #[inline(always)]
    fn cofactors_det(&self) -> (Self, T) {
        let a = |i: usize, j: usize| self.0[j][i];
        let cross = |i: usize, k: usize| {
            [
                a(i, 1) * a(k, 2) - a(i, 2) * a(k, 1),
                a(i, 2) * a(k, 0) - a(i, 0) * a(k, 2),
                a(i, 0) * a(k, 1) - a(i, 1) * a(k, 0),
            ]
        };
        let rows = [cross(1, 2), cross(2, 0), cross(0, 1)];
        let det = a(0, 0) * rows[0][0] + a(0, 1) * rows[0][1] + a(0, 2) * rows[0][2];
        // Column j of C holds entry j of each row.
        (Square(std::array::from_fn(|j| std::array::from_fn(|i| rows[i][j]))), det)
    }
}

impl<T: SimdRealField + Copy> Cofactors<T> for Square<T, 4> {
    /// Laplace expansion along the 2 x 2 minors of the first two and the last two rows.
    #[inline(always)]
    fn cofactors_det(&self) -> (Self, T) {
        let a = |i: usize, j: usize| self.0[j][i];
        let s0 = a(0, 0) * a(1, 1) - a(1, 0) * a(0, 1);
        let s1 = a(0, 0) * a(1, 2) - a(1, 0) * a(0, 2);
        let s2 = a(0, 0) * a(1, 3) - a(1, 0) * a(0, 3);
        let s3 = a(0, 1) * a(1, 2) - a(1, 1) * a(0, 2);
        let s4 = a(0, 1) * a(1, 3) - a(1, 1) * a(0, 3);
        let s5 = a(0, 2) * a(1, 3) - a(1, 2) * a(0, 3);
        let c5 = a(2, 2) * a(3, 3) - a(3, 2) * a(2, 3);
        let c4 = a(2, 1) * a(3, 3) - a(3, 1) * a(2, 3);
        let c3 = a(2, 1) * a(3, 2) - a(3, 1) * a(2, 2);
        let c2 = a(2, 0) * a(3, 3) - a(3, 0) * a(2, 3);
        let c1 = a(2, 0) * a(3, 2) - a(3, 0) * a(2, 2);
        let c0 = a(2, 0) * a(3, 1) - a(3, 0) * a(2, 1);
        let det = s0 * c5 - s1 * c4 + s2 * c3 + s3 * c2 - s4 * c1 + s5 * c0;
        // Column j of C is row j of the adjugate C^T.
        #[rustfmt::skip]
        let cofactors = Square([
            [
                a(1, 1) * c5 - a(1, 2) * c4 + a(1, 3) * c3,
                -a(0, 1) * c5 + a(0, 2) * c4 - a(0, 3) * c3,
                a(3, 1) * s5 - a(3, 2) * s4 + a(3, 3) * s3,
                -a(2, 1) * s5 + a(2, 2) * s4 - a(2, 3) * s3,
            ],
            [
                -a(1, 0) * c5 + a(1, 2) * c2 - a(1, 3) * c1,
                a(0, 0) * c5 - a(0, 2) * c2 + a(0, 3) * c1,
                -a(3, 0) * s5 + a(3, 2) * s2 - a(3, 3) * s1,
                a(2, 0) * s5 - a(2, 2) * s2 + a(2, 3) * s1,
            ],
            [
                a(1, 0) * c4 - a(1, 1) * c2 + a(1, 3) * c0,
                -a(0, 0) * c4 + a(0, 1) * c2 - a(0, 3) * c0,
                a(3, 0) * s4 - a(3, 1) * s2 + a(3, 3) * s0,
                -a(2, 0) * s4 + a(2, 1) * s2 - a(2, 3) * s0,
            ],
            [
                -a(1, 0) * c3 + a(1, 1) * c1 - a(1, 2) * c0,
                a(0, 0) * c3 - a(0, 1) * c1 + a(0, 2) * c0,
                -a(3, 0) * s3 + a(3, 1) * s1 - a(3, 2) * s0,
                a(2, 0) * s3 - a(2, 1) * s1 + a(2, 2) * s0,
            ],
        ]);
        (cofactors, det)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector4;

    /// A deterministic stream in [-1, 1) ([`spacetime_geometry::fixtures::stream`]).
    fn stream(seed: u64) -> impl FnMut() -> f64 {
        let mut draw = spacetime_geometry::fixtures::stream(seed);
        move || 2.0 * draw() - 1.0
    }

    /// Checks `r` against the characterisation of the answer, independent of how it was
    /// computed: a rotation; where `det S > 0`, the unique one with `R^T S^T` symmetric
    /// positive semidefinite (the polar factor); always at least as good a fit as the
    /// SVD's (the energy is `const - 2 tr(R S)`). `symmetry`: the tolerance on
    /// `|R^T S^T - S R| / |S|` (nalgebra's SVD leaves about `1e-12`; Newton `1e-16`).
    macro_rules! check {
        ($m:ty, $s:expr, $r:expr, $svd:expr, $symmetry:expr, $case:expr) => {{
            let (s, r, svd, case): (&$m, $m, $m, usize) = ($s, $r, $svd, $case);
            let n = s.norm();
            assert!((r.transpose() * r - <$m>::identity()).norm() < 1e-13, "case {case}: not orthogonal");
            assert!((r.determinant() - 1.0).abs() < 1e-13, "case {case}: det {}", r.determinant());
            if s.determinant() > 0.0 {
                let h = r.transpose() * s.transpose();
                let asymmetry = (h - h.transpose()).norm() / n;
                assert!(asymmetry < $symmetry, "case {case}: R^T S^T asymmetric by {asymmetry:e}");
                let smallest = h.symmetric_eigen().eigenvalues.min();
                assert!(smallest > -1e-12 * n, "case {case}: R^T S^T has eigenvalue {smallest}");
            }
            let (f, f_svd) = ((r * s).trace(), (svd * s).trace());
            assert!(f >= f_svd - 1e-13 * n, "case {case}: fit {f} worse than the SVD's {f_svd}");
        }};
    }

    #[test]
    fn cofactors_satisfy_m_c_transpose_equals_det_times_identity() {
        let mut next = stream(5);
        for _ in 0..200 {
            let m4 = Matrix4::from_fn(|_, _| next());
            let (c, det) = Square::<f64, 4>::from_matrix(&m4).cofactors_det();
            let c = Matrix4::from_fn(|i, j| c.0[j][i]);
            assert!((m4 * c.transpose() - Matrix4::identity() * det).norm() < 1e-13, "{m4}");
            assert!((det - m4.determinant()).abs() < 1e-13);
            let m3 = Matrix3::from_fn(|_, _| next());
            let (c, det) = Square::<f64, 3>::from_matrix(&m3).cofactors_det();
            let c = Matrix3::from_fn(|i, j| c.0[j][i]);
            assert!((m3 * c.transpose() - Matrix3::identity() * det).norm() < 1e-13, "{m3}");
            assert!((det - m3.determinant()).abs() < 1e-14);
        }
    }

    #[test]
    fn four_dimensional_fits_over_ten_decades_of_conditioning() {
        let mut next = stream(7);
        let mut newton_used = 0;
        for case in 0..4000 {
            // S = Q1 diag(sigma) Q2 with singular values spread over up to 10 decades.
            let spread = 10f64.powf((case % 11) as f64);
            let q1 = Matrix4::from_fn(|_, _| next()).qr().q();
            let q2 = Matrix4::from_fn(|_, _| next()).qr().q();
            let sigma = Matrix4::from_diagonal(&Vector4::from_fn(|i, _| spread.powf(-(i as f64) / 3.0)));
            let s = q1 * sigma * q2 * 10f64.powf(3.0 * next());
            let newton = polar_newton(&Square::<f64, 4>::from_matrix(&s)).1;
            newton_used += newton as usize;
            // The SVD's polar factor is accurate to about eps x cond(S) = eps x spread
            // (its singular vectors of the smallest values move by that much).
            let symmetry = if newton { 1e-14 } else { (10.0 * f64::EPSILON * spread).max(1e-12) };
            check!(Matrix4<f64>, &s, fit_rotation4(&s), fit_by_svd4(&s), symmetry, case);
        }
        // Half the cases have det S > 0; those up to a spread of 1e4 take the Newton path.
        assert!(newton_used > 600, "{newton_used}");
    }

    #[test]
    fn lanes_give_the_bits_of_one_at_a_time_whatever_their_neighbours() {
        // Mixed batches (lengths not a multiple of 4): well and badly conditioned
        // covariances, det S < 0 (the SVD's sign fix), zero, non-finite and nearly
        // singular ones side by side, so that lanes leave the Newton path at different
        // steps and for different reasons.
        let mut next = stream(13);
        let mut kinds = [0usize; 6];
        for batch in 0..300 {
            let s: Vec<Matrix4<f64>> = (0..1 + batch % 11)
                .map(|i| {
                    let kind = (batch * 7 + i * 3) % 6;
                    kinds[kind] += 1;
                    let q1 = Matrix4::from_fn(|_, _| next()).qr().q();
                    let q2 = Matrix4::from_fn(|_, _| next()).qr().q();
                    let spread = 10f64.powf(8.0 * (next() + 1.0));
                    let sigma = Vector4::from_fn(|i, _| spread.powf(-(i as f64) / 3.0));
                    match kind {
                        0 => Matrix4::from_fn(|_, _| next()),
                        1 => q1 * Matrix4::from_diagonal(&sigma) * q2,
                        2 => Matrix4::zeros(),
                        3 => Matrix4::from_fn(|r, c| if (r, c) == (1, 2) { f64::NAN } else { next() }),
                        4 => q1 * Matrix4::from_diagonal(&Vector4::new(1.0, 1.0, 1.0, 1e-13)) * q2,
                        _ => Matrix4::identity() + Matrix4::from_fn(|_, _| 1e-3 * next()),
                    }
                })
                .collect();
            let mut r = vec![Matrix4::from_element(f64::NAN); s.len()];
            fit_rotations4(&s, &mut r);
            for (i, (s, r)) in s.iter().zip(&r).enumerate() {
                let one = fit_rotation4(s);
                assert!(r.iter().zip(one.iter()).all(|(a, b)| a.to_bits() == b.to_bits()), "batch {batch}, {i}: {s}");
            }
        }
        assert!(kinds.iter().all(|&k| k > 100), "{kinds:?}");
    }

    #[test]
    fn three_dimensional_fits_of_random_covariances() {
        let mut next = stream(11);
        for case in 0..4000 {
            let s = Matrix3::from_fn(|_, _| next());
            let symmetry = if polar_newton(&Square::<f64, 3>::from_matrix(&s)).1 { 1e-14 } else { 1e-10 };
            check!(Matrix3<f64>, &s, fit_rotation3(&s), fit_by_svd3(&s), symmetry, case);
        }
    }

    #[test]
    fn the_sign_fix_case_is_a_rotation_in_both_dimensions() {
        // det S < 0: a reflection is the best orthogonal fit; the answer must not be one.
        let s4 = Matrix4::from_diagonal(&Vector4::new(3.0, 2.0, 1.0, -0.5));
        assert!((fit_rotation4(&s4) - Matrix4::identity()).norm() < 1e-14);
        let s3 = Matrix3::from_diagonal(&nalgebra::Vector3::new(2.0, 1.0, -0.25));
        assert!((fit_rotation3(&s3) - Matrix3::identity()).norm() < 1e-14);
        assert_eq!(fit_rotation4(&Matrix4::zeros()), Matrix4::identity());
        assert_eq!(fit_rotation3(&Matrix3::from_element(f64::NAN)), Matrix3::identity());
    }
}
