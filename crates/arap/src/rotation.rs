//! Best-fitting rotations (the ARAP local step).
//!
//! With the covariance `S = sum_j w_j e_j e'_j^T = U Sigma V^T`, the rotation
//! `R = V U^T` minimises `sum_j w_j |e'_j - R e_j|^2`; where `det(V U^T) < 0` the column
//! of `U` of the smallest singular value changes sign (the sign fix of Sorkine & Alexa
//! 2007). Equivalently, `R` maximises `tr(R S) = <R, S^T>_F` over the rotations.
//!
//! **3D** ([`fit_rotation3`]): `R` is the orthogonal polar factor of `S^T` whenever
//! `det S > 0` (`S^T = (V U^T)(U Sigma U^T)`), computed by Newton's iteration
//! `X <- (g X + (g X)^-T) / 2` from `X = S^T`, with Higham's scaling
//! `g = sqrt(|X^-1|_F / |X|_F)` while far from convergence (Higham, *Functions of
//! Matrices*, 2008, Alg. 8.20). It converges quadratically, so it stops once a step
//! changes `X` by less than `1e-8` (Frobenius), the next error being of order `1e-16`.
//! Where `det S` is not clearly positive (`det S <= 1e-8 |S|_F^d`: the sign fix may be
//! needed, or `S` is nearly singular), or the iteration has not converged in
//! [`NEWTON_STEPS`] steps, the SVD gives the answer.
//!
//! **4D** ([`fit_rotation4`], [`fit_rotations4`]): every rotation of `R^4 = H` is
//! `x -> p x conj(q)` for unit quaternions `p`, `q` (unique up to a common sign). Its
//! matrix `R(p, q)` is bilinear in them, so `<R(p, q), M>_F = p^T K q` for `M = S^T`,
//! with `K` (the *associate matrix* of `M`) a signed rearrangement of `M`'s entries.
//! The best rotation is `R(p, q)` for the top singular pair of `K`: `q` the top
//! eigenvector of `A = K^T K`, `p = K q / |K q|`.
//! - `q` comes from repeated squaring, `C <- C^2 / tr(C^2)` from `C = A / tr A`. `C`'s
//!   eigenvalues `c_i` sum to one, so `1 - tr(C^2) = 2 sum_(i<j) c_i c_j` bounds the
//!   second one; once it is below `1e-10`, one more squaring leaves `C = q q^T` to
//!   rounding, and `q` is `C`'s column of largest diagonal entry, normalised.
//! - With `S`'s singular values `s_1 >= .. >= s_4`, the sign of `det S` on `s_4`, `K`'s
//!   are `s_1 + s_2 + s_3 + s_4`, `s_1 + s_2 - s_3 - s_4`, `s_1 - s_2 + s_3 - s_4` and
//!   `s_1 - s_2 - s_3 + s_4` (in absolute value). The squarings need a gap between the
//!   top two, `2 (s_3 + s_4)`, and nothing else: the tiny `s_4` of spacetime covariances
//!   (their spokes span the 3-manifold's tangent space) does not slow them, and
//!   `det S <= 0` needs no separate sign fix (the answer is the sign-fixed SVD's).
//! - Where the gap is too small for [`SQUARINGS`] squarings (the best rotation then
//!   nearly or exactly not unique), the 3D path's Newton iteration, or failing that
//!   the SVD, gives the answer. The paper-size edit's covariances take 5 or 6
//!   squarings (docs/editing.md).
//!
//! A zero or non-finite `S` gives the identity, in both dimensions. The iterations are
//! written once, over a lane type: `f64` for one covariance, or four covariances side
//! by side ([`fit_rotations4`]), each lane taking the steps it would take alone.

use nalgebra::{Matrix3, Matrix4, SMatrix, Vector4};
use simba::simd::{AutoF64x4, SimdBool, SimdRealField, SimdValue};

/// The lanes of [`fit_rotations4`]: one covariance each.
type Lanes = AutoF64x4;
const LANES: usize = Lanes::LANES;

/// The most Newton steps of a 3D fit before the SVD takes over (a condition number of
/// about `1e12` needs 10 with the scaling).
pub const NEWTON_STEPS: usize = 30;

/// The most squarings of a 4D fit before Newton's iteration, then the SVD, take over:
/// enough while `K`'s second singular value is below about 0.99 of its first
/// (`0.98^(2^12) < 1e-35`).
pub const SQUARINGS: usize = 12;

/// The rotation `R` minimising `sum_j w_j |e'_j - R e_j|^2` for the 3 x 3 covariance
/// `S = sum_j w_j e_j e'_j^T`, sign fix included (see the module documentation).
pub fn fit_rotation3(s: &Matrix3<f64>) -> Matrix3<f64> {
    newton_or_svd(s, fit_by_svd3)
}

/// The rotation `R` minimising `sum_j w_j |e'_j - R e_j|^2` for the 4 x 4 covariance
/// `S = sum_j w_j e_j e'_j^T`, sign fix included (see the module documentation).
/// [`fit_rotations4`] gives the same bits for many covariances, faster.
pub fn fit_rotation4(s: &Matrix4<f64>) -> Matrix4<f64> {
    if is_trivial(s) {
        return Matrix4::identity();
    }
    match best_rotation4(&Square::<f64, 4>::from_matrix(s)) {
        (r, true) => Matrix4::from_fn(|i, j| r.0[j][i]),
        _ => newton_or_svd(s, fit_by_svd4),
    }
}

/// [`fit_rotation4`] of every covariance of `covariances`, into `rotations` (of the
/// same length), bit for bit: four at a time, one per lane of simba's [`AutoF64x4`]
/// (nalgebra's scalar types), compiled for the widest vector unit the CPU has (AVX2 on x86-64
/// where present). Lanes whose squarings do not converge (see the module documentation)
/// are finished one by one, as [`fit_rotation4`] finishes them.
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

/// The fit of one covariance by Newton's polar iteration where it applies, else by
/// `svd(s)`: the 3D fit, and the 4D one where the squarings do not converge.
fn newton_or_svd<const D: usize>(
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
            // (its own fit), so that no lane computes on a non-finite value.
            let trivial: [bool; LANES] = std::array::from_fn(|l| s.get(l).map_or(true, is_trivial));
            let mut lanes = Square::<Lanes, 4>::identity();
            for (l, s) in s.iter().enumerate().filter(|&(l, _)| !trivial[l]) {
                for j in 0..4 {
                    for i in 0..4 {
                        lanes.0[j][i].replace(l, s[(i, j)]);
                    }
                }
            }
            let (x, ok) = best_rotation4(&lanes);
            for (l, r) in r.iter_mut().enumerate() {
                *r = if trivial[l] {
                    Matrix4::identity()
                } else if ok.extract(l) {
                    Matrix4::from_fn(|i, j| x.0[j][i].extract(l))
                } else {
                    newton_or_svd(&s[l], fit_by_svd4)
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

/// The rotation maximising `<R, S^T>_F` by the quaternion pair of the module
/// documentation, lane by lane (`T` as for [`polar_newton`]), and the lanes where the
/// squarings converged within [`SQUARINGS`]; the other lanes' values are meaningless.
/// Every lane takes exactly the squarings it would take alone.
#[inline(always)]
fn best_rotation4<T>(s: &Square<T, 4>) -> (Square<T, 4>, T::SimdBool)
where
    T: SimdRealField<Element = f64> + Copy,
    T::SimdBool: SimdValue<Element = bool>,
{
    let c = T::splat;
    let k = associate(s);
    // K's scale is immaterial; |K|_F = 1 keeps every product below one.
    let k = k.scaled(c(1.0) / k.norm_squared().simd_sqrt());
    // A = K^T K, then C = A / tr A.
    let a = Symmetric4::from_fn(|i, j| pairwise_sum::<T, 4>(std::array::from_fn(|r| k.0[i][r] * k.0[j][r])));
    let mut m = a.scaled(c(1.0) / a.trace());
    let mut done = T::SimdBool::splat(false);
    for _ in 0..SQUARINGS {
        let square = m.square();
        let t = square.trace();
        // 1 - tr(C^2) bounds C's second eigenvalue (module documentation): this squaring
        // is the one more that leaves C = q q^T.
        let converged = (c(1.0) - t).simd_lt(c(1e-10));
        m = square.scaled(c(1.0) / t).select(!done, &m);
        done = done | converged;
        if done.all() {
            break;
        }
    }
    // q: the column of largest diagonal entry (at least 1/4 of the trace), normalised.
    let (mut q, mut largest) = (m.column(0), m.get(0, 0));
    for j in 1..4 {
        let larger = m.get(j, j).simd_gt(largest);
        let column = m.column(j);
        for (q, v) in q.iter_mut().zip(column) {
            *q = v.select(larger, *q);
        }
        largest = m.get(j, j).select(larger, largest);
    }
    let q = normalised(q);
    let p = normalised(std::array::from_fn(|a| pairwise_sum::<T, 4>(std::array::from_fn(|b| k.0[b][a] * q[b]))));
    (quaternion_pair_rotation(&p, &q), done)
}

/// `v / |v|`.
#[inline(always)]
fn normalised<T: SimdRealField + Copy>(v: [T; 4]) -> [T; 4] {
    let inv = T::one() / pairwise_sum(v.map(|x| x * x)).simd_sqrt();
    v.map(|x| x * inv)
}

/// The associate matrix `K` of `M = S^T` (`s` holds `S`): `p^T K q = <R(p, q), M>_F` for
/// the rotation matrix [`quaternion_pair_rotation`]. Entry `(a, b)` is
/// `K.0[b][a]`; each is `<R(e_a, e_b), M>_F`, four signed entries of `M`.
#[inline(always)]
fn associate<T: SimdRealField + Copy>(s: &Square<T, 4>) -> Square<T, 4> {
    // m(r, i) = M_ri = S_ir.
    let m = |r: usize, i: usize| s.0[r][i];
    #[rustfmt::skip]
    let rows = [
        [(m(0, 0) + m(1, 1)) + (m(2, 2) + m(3, 3)), (m(0, 1) - m(1, 0)) + (m(3, 2) - m(2, 3)),
         (m(0, 2) - m(2, 0)) + (m(1, 3) - m(3, 1)), (m(0, 3) - m(3, 0)) + (m(2, 1) - m(1, 2))],
        [(m(1, 0) - m(0, 1)) + (m(3, 2) - m(2, 3)), (m(0, 0) + m(1, 1)) - (m(2, 2) + m(3, 3)),
         (m(2, 1) - m(3, 0)) + (m(1, 2) - m(0, 3)), (m(2, 0) + m(3, 1)) + (m(0, 2) + m(1, 3))],
        [(m(2, 0) - m(3, 1)) + (m(1, 3) - m(0, 2)), (m(3, 0) + m(2, 1)) + (m(1, 2) + m(0, 3)),
         (m(0, 0) - m(1, 1)) + (m(2, 2) - m(3, 3)), (m(3, 2) - m(1, 0)) + (m(2, 3) - m(0, 1))],
        [(m(3, 0) + m(2, 1)) - (m(1, 2) + m(0, 3)), (m(3, 1) - m(2, 0)) + (m(1, 3) - m(0, 2)),
         (m(1, 0) + m(0, 1)) + (m(3, 2) + m(2, 3)), (m(0, 0) - m(1, 1)) + (m(3, 3) - m(2, 2))],
    ];
    Square(std::array::from_fn(|b| std::array::from_fn(|a| rows[a][b])))
}

/// The matrix of the rotation `x -> p x conj(q)` of `R^4 = H` (`x = x_0 + x_1 i + x_2 j +
/// x_3 k`), for unit quaternions `p` and `q`: bilinear in them, `R = sum_ab p_a q_b R(e_a, e_b)`.
/// Each `R(e_a, e_b)` is a signed permutation matrix, and `R(e_a, e_b)_ri = R(e_r, e_i)_ab`,
/// so `R(p, q)` is [`associate`] of the matrix `p q^T`: the same signed sums.
#[inline(always)]
fn quaternion_pair_rotation<T: SimdRealField + Copy>(p: &[T; 4], q: &[T; 4]) -> Square<T, 4> {
    // `associate` reads entry (a, b) of its argument's transpose at `.0[a][b]`.
    associate(&Square(std::array::from_fn(|a| std::array::from_fn(|b| p[a] * q[b]))))
}

/// A symmetric 4 x 4 matrix of `T` by its upper triangle, row by row.
#[derive(Clone, Copy)]
struct Symmetric4<T>([T; 10]);

/// The position of entry `(i, j)` of a [`Symmetric4`].
#[inline(always)]
const fn upper(i: usize, j: usize) -> usize {
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    // Rows 0, 1, 2, 3 start at 0, 4, 7, 9.
    i * 4 - i * (i + 1) / 2 + j
}

impl<T: SimdRealField + Copy> Symmetric4<T> {
    /// The matrix of `f(i, j)`, `i <= j`.
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize, usize) -> T) -> Self {
        let mut m = [T::zero(); 10];
        for i in 0..4 {
            for j in i..4 {
                m[upper(i, j)] = f(i, j);
            }
        }
        Symmetric4(m)
    }

    #[inline(always)]
    fn get(&self, i: usize, j: usize) -> T {
        self.0[upper(i, j)]
    }

    #[inline(always)]
    fn column(&self, j: usize) -> [T; 4] {
        std::array::from_fn(|i| self.get(i, j))
    }

    #[inline(always)]
    fn trace(&self) -> T {
        pairwise_sum([self.get(0, 0), self.get(1, 1), self.get(2, 2), self.get(3, 3)])
    }

    #[inline(always)]
    fn scaled(&self, a: T) -> Self {
        Symmetric4(self.0.map(|x| x * a))
    }

    /// `self^2`, symmetric: entry `(i, j)` and `(j, i)` are the same sum.
    #[inline(always)]
    fn square(&self) -> Self {
        Self::from_fn(|i, j| pairwise_sum::<T, 4>(std::array::from_fn(|k| self.get(i, k) * self.get(k, j))))
    }

    /// `self` in the lanes of `mask`, `other` in the others.
    #[inline(always)]
    fn select(&self, mask: T::SimdBool, other: &Self) -> Self {
        Symmetric4(std::array::from_fn(|e| self.0[e].select(mask, other.0[e])))
    }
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

/// A rotation as a buffer of them keeps it between the local and the global step:
/// `Matrix4<f64>`, or `Matrix4<f32>` (half the memory; the fit rounded).
pub trait StoredRotation: Copy + Send + Sync {
    /// The precision of the run's other kept state (Anderson's differences).
    type Scalar: crate::anderson::Difference;
    /// Whether the local step's energy comes from the covariance pass (single precision:
    /// see [`crate::SpacetimeProblem::local_step_into`]) rather than from the spokes.
    const ENERGY_FROM_COVARIANCE: bool;
    /// The fitted rotation, stored.
    fn from_fit(r: &Matrix4<f64>) -> Self;
    /// The identity.
    fn identity() -> Self;
    /// `R v`, in double precision.
    fn times(&self, v: &Vector4<f64>) -> Vector4<f64>;
}

impl StoredRotation for Matrix4<f64> {
    type Scalar = f64;
    const ENERGY_FROM_COVARIANCE: bool = false;

    #[inline]
    fn from_fit(r: &Matrix4<f64>) -> Self {
        *r
    }

    fn identity() -> Self {
        Matrix4::identity()
    }

    #[inline(always)]
    fn times(&self, v: &Vector4<f64>) -> Vector4<f64> {
        self * v
    }
}

impl StoredRotation for Matrix4<f32> {
    type Scalar = f32;
    const ENERGY_FROM_COVARIANCE: bool = true;

    #[inline]
    fn from_fit(r: &Matrix4<f64>) -> Self {
        Matrix4::from_fn(|i, j| r[(i, j)] as f32)
    }

    fn identity() -> Self {
        Matrix4::identity()
    }

    /// Column by column, as nalgebra's product adds: `((r0 v0 + r1 v1) + r2 v2) + r3 v3`.
    #[inline(always)]
    fn times(&self, v: &Vector4<f64>) -> Vector4<f64> {
        let column = |j: usize| {
            let c = self.column(j);
            Vector4::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]), f64::from(c[3])) * v[j]
        };
        column(0) + column(1) + column(2) + column(3)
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
        let mut quaternions_used = 0;
        for case in 0..4000 {
            // S = Q1 diag(sigma) Q2 with singular values spread over up to 10 decades.
            let spread = 10f64.powf((case % 11) as f64);
            let q1 = Matrix4::from_fn(|_, _| next()).qr().q();
            let q2 = Matrix4::from_fn(|_, _| next()).qr().q();
            let sigma = Matrix4::from_diagonal(&Vector4::from_fn(|i, _| spread.powf(-(i as f64) / 3.0)));
            let s = q1 * sigma * q2 * 10f64.powf(3.0 * next());
            let quaternions = best_rotation4(&Square::<f64, 4>::from_matrix(&s)).1;
            let newton = !quaternions && polar_newton(&Square::<f64, 4>::from_matrix(&s)).1;
            quaternions_used += quaternions as usize;
            // The SVD's polar factor is accurate to about eps x cond(S) = eps x spread
            // (its singular vectors of the smallest values move by that much).
            let symmetry = if quaternions || newton { 1e-14 } else { (10.0 * f64::EPSILON * spread).max(1e-12) };
            check!(Matrix4<f64>, &s, fit_rotation4(&s), fit_by_svd4(&s), symmetry, case);
        }
        // The squarings converge while s_3 + s_4 is not too small against s_1 + s_2:
        // spreads up to 1e3, either sign of det S (Newton took those with det S > 0).
        assert!(quaternions_used > 1200, "{quaternions_used}");
    }

    #[test]
    fn covariances_at_extreme_scales_are_fitted_as_at_unit_scale() {
        // |K|_F^2 overflows above about 1e154 and underflows below about 1e-154: those
        // lanes do not converge and the SVD (which scales) fits them, to the unit-scale
        // answer, lanes or not.
        let mut next = stream(29);
        for case in 0..60 {
            let s = with_singular_values(&mut next, Vector4::new(1.0, 0.7, 0.4, 1e-3));
            let unit = fit_rotation4(&s);
            for scale in [1e-300, 1e-160, 1e160, 1e300] {
                let scaled = s * scale;
                let fitted = fit_rotation4(&scaled);
                assert!((fitted - unit).norm() < 1e-12, "case {case}, scale {scale:e}");
                let mut lanes = [Matrix4::zeros(), Matrix4::zeros()];
                fit_rotations4(&[s, scaled], &mut lanes);
                assert_eq!(lanes, [unit, fitted]);
            }
        }
    }

    #[test]
    fn newton_finishes_the_fits_whose_squarings_do_not_converge() {
        // s = (1, 1, 1e-3, 1e-3 x [0.5, 2]): K's top two singular values within 0.2%,
        // too close for the squarings, and det S clearly positive for Newton.
        let mut next = stream(23);
        for case in 0..200 {
            let mut q1 = Matrix4::from_fn(|_, _| next()).qr().q();
            let q2 = Matrix4::from_fn(|_, _| next()).qr().q();
            if (q1 * q2).determinant() < 0.0 {
                q1.column_mut(0).neg_mut();
            }
            let s = q1 * Matrix4::from_diagonal(&Vector4::new(1.0, 1.0, 1e-3, 1e-3 * (1.25 + 0.75 * next()))) * q2;
            let square = Square::<f64, 4>::from_matrix(&s);
            assert!(!best_rotation4(&square).1 && polar_newton(&square).1, "case {case}");
            check!(Matrix4<f64>, &s, fit_rotation4(&s), fit_by_svd4(&s), 1e-13, case);
            let mut lanes = [Matrix4::zeros()];
            fit_rotations4(&[s], &mut lanes);
            assert_eq!(lanes[0], fit_rotation4(&s));
        }
    }

    /// `Q1 diag(sigma) Q2` for random orthogonal `Q1`, `Q2` (either determinant).
    fn with_singular_values(next: &mut impl FnMut() -> f64, sigma: Vector4<f64>) -> Matrix4<f64> {
        let q1 = Matrix4::from_fn(|_, _| next()).qr().q();
        let q2 = Matrix4::from_fn(|_, _| next()).qr().q();
        q1 * Matrix4::from_diagonal(&sigma) * q2
    }

    /// The quaternion product `a b` (Hamilton's rules, `i^2 = j^2 = k^2 = ijk = -1`).
    fn hamilton(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
        [
            a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
        ]
    }

    #[test]
    fn the_quaternion_pair_matrices_are_those_of_quaternion_products() {
        let mut next = stream(17);
        let unit = |v: [f64; 4]| Vector4::from(v).normalize();
        for _ in 0..200 {
            let (p, q) = (unit(std::array::from_fn(|_| next())), unit(std::array::from_fn(|_| next())));
            let x: [f64; 4] = std::array::from_fn(|_| next());
            let r = quaternion_pair_rotation(&[p[0], p[1], p[2], p[3]], &[q[0], q[1], q[2], q[3]]);
            let r = Matrix4::from_fn(|i, j| r.0[j][i]);
            let expected = hamilton(hamilton([p[0], p[1], p[2], p[3]], x), [q[0], -q[1], -q[2], -q[3]]);
            assert!((r * Vector4::from(x) - Vector4::from(expected)).norm() < 1e-15);
            // K_ab = <R(e_a, e_b), M>_F, M = S^T.
            let s = Matrix4::from_fn(|_, _| next());
            let k = associate(&Square::<f64, 4>::from_matrix(&s));
            for (a, b) in (0..4).flat_map(|a| (0..4).map(move |b| (a, b))) {
                let e = |c: usize| std::array::from_fn(|i| if i == c { 1.0 } else { 0.0 });
                let basis = quaternion_pair_rotation(&e(a), &e(b));
                let basis = Matrix4::from_fn(|i, j| basis.0[j][i]);
                assert!((k.0[b][a] - basis.component_mul(&s.transpose()).sum()).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn spacetime_like_covariances_take_the_squarings_either_sign_of_det() {
        // Three healthy singular values and a fourth tiny, zero or of either sign: the
        // covariances of spokes spanning a 3D tangent space. Newton would leave those
        // with det S <= 1e-8 |S|^4 to the SVD.
        let mut next = stream(19);
        for case in 0..2000 {
            let fourth = [0.0, 1e-4, -1e-4, 1e-12, -1e-12][case % 5];
            let sigma = Vector4::new(1.0, 0.5 + 0.4 * next(), 0.3 + 0.2 * next(), fourth);
            let s = with_singular_values(&mut next, sigma);
            assert!(best_rotation4(&Square::<f64, 4>::from_matrix(&s)).1, "case {case}: did not converge");
            check!(Matrix4<f64>, &s, fit_rotation4(&s), fit_by_svd4(&s), 1e-14, case);
        }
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
