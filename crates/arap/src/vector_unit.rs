//! Running plain Rust loops on the CPU's widest vector unit.

/// `f()`, compiled (with what it inlines) for the widest vector unit the CPU has: pulp's
/// runtime dispatch, AVX2 on x86-64 where present, the baseline elsewhere. The local
/// step's covariances and energies and the global step's right-hand sides are nalgebra
/// loops over small vectors; built for the baseline (SSE2) they use half-width
/// vectors. Multiplies and adds are not fused by the compiler either way, so the bits
/// are the baseline build's.
#[inline(always)]
pub(crate) fn vector_unit<T>(f: impl FnOnce() -> T) -> T {
    pulp::Arch::new().dispatch(Run(f))
}

/// [`vector_unit`]'s closure inside pulp's dispatch.
struct Run<F>(F);

impl<T, F: FnOnce() -> T> pulp::WithSimd for Run<F> {
    type Output = T;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> T {
        (self.0)()
    }
}
