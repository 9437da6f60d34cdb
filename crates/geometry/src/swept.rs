//! Measures of cells swept through a slab: a moving segment's length and a moving
//! triangle's area, integrated over the slab parameter `b`.

use crate::quadrature::{integrate_norm, integrate_norm_linear_unsplit, VectorQuadratic};
use nalgebra::Vector3;

/// `integral_{b0}^{b1} |e0 + b de| db`: the length of a linearly moving segment
/// `e(b) = e0 + b de` integrated over `[b0, b1]` (paper Appendix (a), corrected).
///
/// Closed form: with `A = (e0 . de) / |de|^2`, `c = |e0 x e1| / |de|^2` (`e1 = e0 + de`;
/// **the paper prints `C = |e0 x e1|`, without the division by `|de|^2`**) and
/// `G(u) = (u sqrt(u^2 + c^2) + c^2 asinh(u / c)) / 2`, the integral is
/// `|de| (G(A + b1) - G(A + b0))`.
///
/// Branches (the documented rule): `de = 0` gives `|e0| (b1 - b0)` exactly. Otherwise, where
/// the rule of [`crate::quadrature`] certifies a Gauss-Legendre rule (the zero of `|e(b)|^2`
/// in the complex plane, `b = -A +- i c`, lies far from the interval: this is exactly
/// where `G(A + b1) - G(A + b0)` cancels, `|de|` being small against `|e0|`), that rule is used.
/// Else the segment nearly passes through zero length near the interval, and the closed
/// form is evaluated, with its limit `G(u) = u |u| / 2` at `c = 0`; there `|u|` and `c` are
/// at most a few interval widths, so at most a digit or two cancels.
///
/// Always inlined, as [`swept_triangle_area`] is: called with vectors just computed, a
/// call stores them and reloads them with wider loads than the stores, which stalls
/// store-to-load forwarding (a quarter of this function's time, seen in `perf annotate`).
#[inline(always)]
pub fn swept_segment_length(e0: &Vector3<f64>, de: &Vector3<f64>, b0: f64, b1: f64) -> f64 {
    let dd = de.norm_squared();
    if dd == 0.0 {
        return e0.norm() * (b1 - b0);
    }
    match integrate_norm_linear_unsplit(e0, de, b0, b1) {
        Some(integral) => integral,
        None => swept_segment_closed_form(e0, de, dd, b0, b1),
    }
}

/// The closed form of [`swept_segment_length`], where no rule is certified (rare: kept
/// out of line, so that the common path inlines small).
#[inline(never)]
fn swept_segment_closed_form(e0: &Vector3<f64>, de: &Vector3<f64>, dd: f64, b0: f64, b1: f64) -> f64 {
    let a = e0.dot(de) / dd;
    let c = e0.cross(de).norm() / dd;
    dd.sqrt() * (g(a + b1, c) - g(a + b0, c))
}

/// `G(u) = (u sqrt(u^2 + c^2) + c^2 asinh(u / c)) / 2`, an antiderivative of `sqrt(u^2 + c^2)`.
fn g(u: f64, c: f64) -> f64 {
    if c == 0.0 {
        return 0.5 * u * u.abs();
    }
    0.5 * (u * u.hypot(c) + c * c * (u / c).asinh())
}

/// `integral_{b0}^{b1} Area(b) db` for the triangle `(p0, p1, p2)` moving linearly by
/// `(d0, d1, d2)`: `Area(b) = |b^2 A + b B + C| / 2` with the cross products of paper
/// Eq. (27), integrated by the Gauss-Legendre rule with adaptive subdivision of
/// [`crate::quadrature`].
#[inline(always)]
pub fn swept_triangle_area(p: [&Vector3<f64>; 3], d: [&Vector3<f64>; 3], b0: f64, b1: f64) -> f64 {
    let (u0, v0) = (p[1] - p[0], p[2] - p[0]);
    let (du, dv) = (d[1] - d[0], d[2] - d[0]);
    let q = VectorQuadratic { c: u0.cross(&v0), b: du.cross(&v0) + u0.cross(&dv), a: du.cross(&dv) };
    0.5 * integrate_norm(&q, b0, b1)
}

/// The paper's printed closed form (Appendix (a), Eq. 24), with `C = |e0 x e1|`: kept only
/// so that a test can show it is wrong.
#[doc(hidden)]
pub fn swept_segment_length_as_printed(e0: &Vector3<f64>, de: &Vector3<f64>) -> f64 {
    let dd = de.norm_squared();
    let a = e0.dot(de) / dd;
    let c = e0.cross(&(e0 + de)).norm();
    dd.sqrt() * (g(a + 1.0, c) - g(a, c))
}
