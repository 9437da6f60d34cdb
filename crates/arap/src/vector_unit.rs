//! Running plain Rust loops on the CPU's widest vector unit.

/// A loop to compile for the widest vector unit: [`vector_unit`] runs it. Its
/// [`Self::run`] and everything that does the work inside it must be
/// `#[inline(always)]`: a closure, or a function left to the compiler's inlining, stays
/// a call compiled for the baseline.
pub(crate) trait Kernel {
    type Output;

    /// The loop.
    fn run(self) -> Self::Output;
}

/// `kernel.run()` compiled for the widest vector unit the CPU has: pulp's runtime
/// dispatch, AVX2 on x86-64 where present, the baseline elsewhere. The local step's
/// covariances and energies and the global step's right-hand sides are nalgebra loops
/// over small vectors; built for the baseline (SSE2) they use half-width vectors.
/// Multiplies and adds are not fused by the compiler either way, so the bits are the
/// baseline build's.
#[inline(always)]
pub(crate) fn vector_unit<K: Kernel>(kernel: K) -> K::Output {
    pulp::Arch::new().dispatch(Run(kernel))
}

/// `kernel.run()` compiled for the baseline, whatever the CPU: what [`vector_unit`]
/// gives on a CPU without a wider vector unit (for tests of its bits).
#[cfg(test)]
pub(crate) fn baseline<K: Kernel>(kernel: K) -> K::Output {
    pulp::Arch::Scalar.dispatch(Run(kernel))
}

/// A [`Kernel`] inside pulp's dispatch.
struct Run<K>(K);

impl<K: Kernel> pulp::WithSimd for Run<K> {
    type Output = K::Output;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> K::Output {
        self.0.run()
    }
}
