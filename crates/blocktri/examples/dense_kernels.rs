//! The dense kernels under faer's supernodal Cholesky, timed on one thread: the
//! factorisation of a dense front (`cholesky_in_place`, as the supernodal
//! factorisation calls it, no copy) and the update products `C -= A B^T` at shapes a
//! factorisation meets. `cargo xtask peers solvers` runs it beside MKL's `dpotrf` and
//! `dgemm` (`xtask/peers/dense_mkl.py`, the same shapes); docs/solvers.md quotes the
//! table.
//!
//! ```text
//! cargo run --release -p spacetime-blocktri --example dense_kernels
//! ```
//!
//! Prints one JSON line per kernel and shape: the median seconds of 5 runs and the
//! rate in GFlop/s (`n^3 / 3` flops for a Cholesky factorisation, `2 m n k` for a
//! product).

use spacetime_blocktri::faer::dyn_stack::{MemBuffer, MemStack};
use spacetime_blocktri::faer::linalg::cholesky::llt::factor::{
    cholesky_in_place, cholesky_in_place_scratch, LltParams, LltRegularization,
};
use spacetime_blocktri::faer::linalg::matmul::matmul;
use spacetime_blocktri::faer::{Accum, Auto, Mat, Par, Spec};
use std::time::Instant;

/// The Cholesky factorisations' orders.
const CHOLESKY: [usize; 2] = [1000, 3000];
/// The products' `(m, n, k)`: `C (m x n) -= A (m x k) B^T (k x n)`.
const PRODUCTS: [(usize, usize, usize); 4] = [(2000, 2000, 2000), (3000, 256, 256), (1000, 128, 512), (500, 64, 64)];

fn main() {
    let mut state = 1u64;
    // Uniform in [0, 1), reproducible (a linear congruential stream).
    let mut next = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for n in CHOLESKY {
        let b = Mat::<f64>::from_fn(n, n, |_, _| next());
        // B B^T + n I: symmetric positive definite, well conditioned.
        let a = &b * b.transpose() + Mat::<f64>::identity(n, n) * (n as f64);
        let params: Spec<LltParams, f64> = <LltParams as Auto<f64>>::auto().into();
        let mut mem = MemBuffer::new(cholesky_in_place_scratch::<f64>(n, Par::Seq, params));
        let seconds = median(|| {
            let mut l = a.clone();
            let t = Instant::now();
            cholesky_in_place(l.as_mut(), LltRegularization::default(), Par::Seq, MemStack::new(&mut mem), params)
                .expect("positive definite");
            t.elapsed().as_secs_f64()
        });
        let flops = (n * n * n) as f64 / 3.0;
        println!(
            "{{\"kernel\": \"cholesky\", \"shape\": \"{n}\", \"seconds\": {seconds:.6}, \"gflops\": {:.2}}}",
            flops / seconds / 1e9
        );
    }
    for (m, n, k) in PRODUCTS {
        let a = Mat::<f64>::from_fn(m, k, |_, _| next());
        let b = Mat::<f64>::from_fn(n, k, |_, _| next());
        let mut c = Mat::<f64>::zeros(m, n);
        let flops = 2.0 * (m * n * k) as f64;
        // About 2 GFlop per timing, so that the small shapes are timed over many calls.
        let reps = (2e9 / flops).ceil() as usize;
        let seconds = median(|| {
            let t = Instant::now();
            for _ in 0..reps {
                matmul(c.as_mut(), Accum::Add, a.as_ref(), b.transpose(), -1.0, Par::Seq);
            }
            t.elapsed().as_secs_f64() / reps as f64
        });
        println!(
            "{{\"kernel\": \"gemm\", \"shape\": \"{m}x{n}x{k}\", \"seconds\": {seconds:.6}, \"gflops\": {:.2}}}",
            flops / seconds / 1e9
        );
    }
}

/// The median of 5 timings.
fn median(mut time: impl FnMut() -> f64) -> f64 {
    let mut t: Vec<f64> = (0..5).map(|_| time()).collect();
    t.sort_by(f64::total_cmp);
    t[2]
}
