//! Exact scalings by powers of two, which keep problems of extreme size within `f64`'s
//! range: a product, quotient or square root scaled by a power of two (a square root by
//! a power of four) is the unscaled one scaled, bit for bit, wherever neither result
//! overflows or falls below the normal range. So a solve or an eigensolve on a scaled
//! problem gives the unscaled answer's bits, scaled back, and on a problem of extreme
//! size it gives the answer that the unscaled arithmetic would lose: squares near
//! `1e170` overflow, near `1e-170` underflow.

use rayon::prelude::*;

/// Rows per task of [`scale_by_power_of_two`] and [`largest_magnitude`].
const CHUNK: usize = 4096;

/// `floor(log2 v)` of a finite `v > 0`, subnormals included (exact, where `log2`
/// rounds: `f64::MAX.log2()` is 1024).
pub(crate) fn exponent(v: f64) -> i32 {
    let bits = v.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    if biased == 0 {
        // `v = m 2^-1074`, `m < 2^52`: the mantissa's highest set bit.
        63 - (bits & ((1 << 52) - 1)).leading_zeros() as i32 - 1074
    } else {
        biased - 1023
    }
}

/// `max_i |v_i|` (0 for an empty `v`; NaNs are passed over), in parallel: a maximum is
/// the same in any order of comparison.
pub(crate) fn largest_magnitude(v: &[f64]) -> f64 {
    v.par_chunks(CHUNK).map(|c| c.iter().fold(0.0, |m: f64, x| m.max(x.abs()))).reduce(|| 0.0, f64::max)
}

/// `2^e`, `e` in `-1022..=1023`.
fn pow2(e: i32) -> f64 {
    debug_assert!((-1022..=1023).contains(&e));
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// `v *= 2^e` (`|e| <= 2044`), in two steps of at most `2^±1022` each: exact wherever
/// the results neither overflow nor fall below the normal range.
pub(crate) fn scale_by_power_of_two(v: &mut [f64], e: i32) {
    v.par_chunks_mut(CHUNK).for_each(|c| c.iter_mut().for_each(|x| *x = scaled_by_power_of_two(*x, e)));
}

/// `x 2^e`, as [`scale_by_power_of_two`] forms it.
pub(crate) fn scaled_by_power_of_two(x: f64, e: i32) -> f64 {
    x * pow2(e / 2) * pow2(e - e / 2)
}

/// The power of four `c` with `c largest` in `[1, 4)`, for scaling a problem whose
/// largest entry is `largest` before solving it (as far as `2^±1022` reaches); 1 where
/// `largest` is not positive and finite.
///
/// ```
/// use spacetime_blocktri::power_of_four_below;
/// assert_eq!(power_of_four_below(3e200), 4f64.powi(-332)); // 3e200 / 4^332 = 1.96
/// assert_eq!(power_of_four_below(0.3), 4.0);
/// assert_eq!(power_of_four_below(0.0), 1.0);
/// ```
pub fn power_of_four_below(largest: f64) -> f64 {
    if !(largest.is_finite() && largest > 0.0) {
        return 1.0;
    }
    pow2(-2 * exponent(largest).div_euclid(2).clamp(-511, 511))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `exponent` is `floor(log2 v)` for normal and subnormal `v` alike; the scalings
    /// land where they say.
    #[test]
    fn exponents_and_scales() {
        for v in [1.0, 1.5, 2.0, 3.99, 1e-300, 1e300, f64::MIN_POSITIVE, 5e-324, 3e-320, 1e-310] {
            assert_eq!(exponent(v), v.log2().floor() as i32, "{v:e}");
        }
        assert_eq!((exponent(5e-324), exponent(f64::MAX)), (-1074, 1023));
        for v in [1.0, 3.99, 4.0, 0.3, 1e-300, 1e300, f64::MAX, f64::MIN_POSITIVE] {
            let c = power_of_four_below(v);
            assert!((1.0..4.0).contains(&(c * v)), "{v:e}: {}", c * v);
            assert_eq!(exponent(c) % 2, 0, "{v:e}: a power of four");
        }
        // A subnormal up past 2^1023, and back; large and small numbers down and back.
        let mut b = vec![3e-320];
        scale_by_power_of_two(&mut b, 1060);
        assert_eq!(b[0], 3e-320 * 2f64.powi(530) * 2f64.powi(530));
        assert!(b[0].is_normal());
        scale_by_power_of_two(&mut b, -1060);
        assert_eq!(b[0], 3e-320);
        let mut c = vec![1e300, -1.5];
        scale_by_power_of_two(&mut c, -1060);
        scale_by_power_of_two(&mut c, 1060);
        assert_eq!(c, [1e300, -1.5]);
    }
}
