//! Dot products in a fixed order of additions.

/// `sum_i a_i b_i` in four interleaved partial sums (`i mod 4`), added
/// `(s0 + s1) + (s2 + s3)` and then the tail: four independent chains of additions for
/// the processor, and the same result however the caller splits its work over threads.
/// `a` may be single precision (read as `f64`).
///
/// ```
/// use spacetime_blocktri::dot4;
/// assert_eq!(dot4(&[1.0f32, 2.0, 3.0, 4.0, 5.0], &[1.0, 1.0, 1.0, 1.0, 2.0]), 20.0);
/// ```
pub fn dot4<T: Copy + Into<f64>>(a: &[T], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = a4.remainder().iter().zip(b4.remainder()).map(|(&x, y)| x.into() * y).sum();
    for (x, y) in a4.zip(b4) {
        for l in 0..4 {
            acc[l] += x[l].into() * y[l];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Per-block partial sums of several columns (`parts[k][c]`) added in block order: the
/// same sums on any number of threads. Empty where every part is.
pub(crate) fn in_block_order(parts: Vec<Vec<f64>>, cols: usize) -> Vec<f64> {
    let mut sums = vec![0.0; if parts.iter().all(Vec::is_empty) { 0 } else { cols }];
    for part in parts {
        sums.iter_mut().zip(part).for_each(|(s, p)| *s += p);
    }
    sums
}

/// `[a_0 . x, a_1 . x, a_2 . x, a_3 . x]` in one pass over `x`, each exactly as
/// [`dot4`]`(a_m, x)` sums it (four partial sums by `i mod 4`, then the tail).
pub(crate) fn dots4(a: [&[f64]; 4], x: &[f64]) -> [f64; 4] {
    let (n, whole) = (x.len(), x.len() / 4 * 4);
    let a = a.map(|am| &am[..n]);
    let mut acc = [[0.0; 4]; 4];
    fn chunks(v: &[f64], whole: usize) -> std::slice::ChunksExact<'_, f64> {
        v[..whole].chunks_exact(4)
    }
    let [c0, c1, c2, c3] = a.map(|am| chunks(am, whole));
    for ((((x4, a0), a1), a2), a3) in chunks(x, whole).zip(c0).zip(c1).zip(c2).zip(c3) {
        for l in 0..4 {
            acc[0][l] += a0[l] * x4[l];
            acc[1][l] += a1[l] * x4[l];
            acc[2][l] += a2[l] * x4[l];
            acc[3][l] += a3[l] * x4[l];
        }
    }
    let mut out = [0.0; 4];
    for (m, out) in out.iter_mut().enumerate() {
        let tail: f64 = a[m][whole..].iter().zip(&x[whole..]).map(|(a, x)| a * x).sum();
        *out = (acc[m][0] + acc[m][1]) + (acc[m][2] + acc[m][3]) + tail;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{dot4, dots4};

    /// The fused sums are `dot4`'s, bit for bit, on lengths around the four lanes.
    #[test]
    fn four_sums_in_one_pass_are_dot4s() {
        for n in [0, 1, 3, 4, 5, 8, 11, 1000, 1003] {
            let v = |seed: usize| -> Vec<f64> { (0..n).map(|i| ((i * 7 + seed) % 13) as f64 / 3.0 - 1.9).collect() };
            let (a, x) = ([v(1), v(2), v(3), v(4)], v(5));
            let sums = dots4([&a[0], &a[1], &a[2], &a[3]], &x);
            for m in 0..4 {
                assert_eq!(sums[m].to_bits(), dot4(&a[m], &x).to_bits(), "n = {n}, sum {m}");
            }
        }
    }
}
