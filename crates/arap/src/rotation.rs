//! Best-fitting rotations (the ARAP local step).

use nalgebra::{Matrix3, Matrix4};

macro_rules! fit {
    ($name:ident, $m:ty, $d:expr) => {
        /// With the covariance `S = sum_j w_j e_j e'_j^T = U Sigma V^T`, the rotation
        /// `R = V U^T` minimises `sum_j w_j |e'_j - R e_j|^2`; where `det(V U^T) < 0` the
        /// column of `U` of the smallest singular value changes sign (the sign fix of
        /// Sorkine & Alexa 2007). A zero or non-finite `S` gives the identity.
        pub fn $name(s: &$m) -> $m {
            if !s.iter().all(|x| x.is_finite()) || s.iter().all(|&x| x == 0.0) {
                return <$m>::identity();
            }
            let svd = s.svd(true, true);
            let mut u = svd.u.expect("U requested");
            let v = svd.v_t.expect("V^T requested").transpose();
            let mut r = v * u.transpose();
            if r.determinant() < 0.0 {
                let smallest = (0..$d)
                    .min_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]))
                    .expect("non-empty");
                for i in 0..$d {
                    u[(i, smallest)] = -u[(i, smallest)];
                }
                r = v * u.transpose();
            }
            r
        }
    };
}

fit!(fit_rotation3, Matrix3<f64>, 3);
fit!(fit_rotation4, Matrix4<f64>, 4);
