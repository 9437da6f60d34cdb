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
