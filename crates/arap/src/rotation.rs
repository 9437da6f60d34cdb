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

use nalgebra::{Matrix3, Matrix4};

/// The most Newton steps before the SVD takes over (a condition number of about
/// `1e12` needs 10 with the scaling).
pub const NEWTON_STEPS: usize = 30;

macro_rules! fit {
    ($name:ident, $newton:ident, $svd:ident, $m:ty, $d:expr) => {
        /// The rotation `R` minimising `sum_j w_j |e'_j - R e_j|^2` for the covariance
        /// `S = sum_j w_j e_j e'_j^T`, sign fix included (see the module documentation).
        pub fn $name(s: &$m) -> $m {
            if !s.iter().all(|x| x.is_finite()) || s.iter().all(|&x| x == 0.0) {
                return <$m>::identity();
            }
            $newton(s).unwrap_or_else(|| $svd(s))
        }

        /// The orthogonal polar factor of `S^T` by scaled Newton steps, if `det S > 0`
        /// clearly (`det S > 1e-8 |S|_F^d`) and the iteration converges (else `None`).
        fn $newton(s: &$m) -> Option<$m> {
            let scale = s.norm();
            let mut x = s.transpose() / scale;
            let mut scaled = true;
            for step in 0..NEWTON_STEPS {
                let (adj, det) = x.adjugate_det();
                // The sign of a determinant below about `eps |S|^d` is rounding noise;
                // such nearly singular covariances go to the SVD.
                if step == 0 && !(det > 1e-8) {
                    return None;
                }
                let inv_t = adj.transpose() * (1.0 / det);
                // g = sqrt(|X^-1|_F / |X|_F), from the squared norms.
                let g = if scaled { (inv_t.norm_squared() / x.norm_squared()).sqrt().sqrt() } else { 1.0 };
                if !(g.is_finite() && g > 0.0) || g > 1e6 {
                    return None;
                }
                let next = x * (0.5 * g) + inv_t * (0.5 / g);
                let change2 = (next - x).norm_squared();
                x = next;
                if change2 < 1e-8 && !scaled {
                    // Unscaled and this close, the error of `x` is about
                    // `change^2 / 2 < 5e-9`: one Newton-Schulz step
                    // `x (3 I - x^T x) / 2` (error `3 e^2 / 2`, below 1e-16) finishes
                    // without another inverse.
                    let identity = <$m>::identity();
                    return Some(x * (identity * 3.0 - x.transpose() * x) * 0.5);
                }
                // Scaling only speeds up the early steps; near the end it would spoil
                // the quadratic convergence.
                scaled = change2 > 1e-4;
            }
            None
        }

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

/// The adjugate and the determinant, `M adj(M) = det(M) I`, by cofactors.
trait AdjugateDet: Sized {
    fn adjugate_det(&self) -> (Self, f64);
}

impl AdjugateDet for Matrix3<f64> {
    /// The cofactor rows are cross products of the rows of `M`.
    fn adjugate_det(&self) -> (Self, f64) {
        let r = |i: usize| self.row(i).transpose();
        let (c0, c1, c2) = (r(1).cross(&r(2)), r(2).cross(&r(0)), r(0).cross(&r(1)));
        let det = r(0).dot(&c0);
        (Matrix3::from_columns(&[c0, c1, c2]), det)
    }
}

impl AdjugateDet for Matrix4<f64> {
    /// Laplace expansion along the 2 x 2 minors of the first two and the last two rows.
    fn adjugate_det(&self) -> (Self, f64) {
        let a = |i: usize, j: usize| self[(i, j)];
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
        #[rustfmt::skip]
        let adj = Matrix4::new(
            a(1, 1) * c5 - a(1, 2) * c4 + a(1, 3) * c3,
            -a(0, 1) * c5 + a(0, 2) * c4 - a(0, 3) * c3,
            a(3, 1) * s5 - a(3, 2) * s4 + a(3, 3) * s3,
            -a(2, 1) * s5 + a(2, 2) * s4 - a(2, 3) * s3,
            -a(1, 0) * c5 + a(1, 2) * c2 - a(1, 3) * c1,
            a(0, 0) * c5 - a(0, 2) * c2 + a(0, 3) * c1,
            -a(3, 0) * s5 + a(3, 2) * s2 - a(3, 3) * s1,
            a(2, 0) * s5 - a(2, 2) * s2 + a(2, 3) * s1,
            a(1, 0) * c4 - a(1, 1) * c2 + a(1, 3) * c0,
            -a(0, 0) * c4 + a(0, 1) * c2 - a(0, 3) * c0,
            a(3, 0) * s4 - a(3, 1) * s2 + a(3, 3) * s0,
            -a(2, 0) * s4 + a(2, 1) * s2 - a(2, 3) * s0,
            -a(1, 0) * c3 + a(1, 1) * c1 - a(1, 2) * c0,
            a(0, 0) * c3 - a(0, 1) * c1 + a(0, 2) * c0,
            -a(3, 0) * s3 + a(3, 1) * s1 - a(3, 2) * s0,
            a(2, 0) * s3 - a(2, 1) * s1 + a(2, 2) * s0,
        );
        (adj, det)
    }
}

fit!(fit_rotation3, polar_newton3, fit_by_svd3, Matrix3<f64>, 3);
fit!(fit_rotation4, polar_newton4, fit_by_svd4, Matrix4<f64>, 4);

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
    fn adjugates_satisfy_m_adj_equals_det_times_identity() {
        let mut next = stream(5);
        for _ in 0..200 {
            let m4 = Matrix4::from_fn(|_, _| next());
            let (adj, det) = m4.adjugate_det();
            assert!((m4 * adj - Matrix4::identity() * det).norm() < 1e-13, "{m4}");
            assert!((det - m4.determinant()).abs() < 1e-13);
            let m3 = Matrix3::from_fn(|_, _| next());
            let (adj, det) = m3.adjugate_det();
            assert!((m3 * adj - Matrix3::identity() * det).norm() < 1e-13, "{m3}");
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
            let newton = polar_newton4(&s).is_some();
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
    fn three_dimensional_fits_of_random_covariances() {
        let mut next = stream(11);
        for case in 0..4000 {
            let s = Matrix3::from_fn(|_, _| next());
            let symmetry = if polar_newton3(&s).is_some() { 1e-14 } else { 1e-10 };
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
