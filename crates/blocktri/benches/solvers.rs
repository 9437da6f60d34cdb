//! Criterion benches of the hot paths on the model problem (a 32 x 32 grid in space,
//! 19 frames): Meurant's recursions on a small grid, the product with 4 columns, per-frame factorisations, the
//! direct factorisation, PCG solves with 4 right-hand sides, and one application of the
//! block Gauss-Seidel and two-level preconditioners; then the product and the two-level
//! application at the size of a 2 M vertex-frame edit (202 x 202 x 48).
#![allow(missing_docs)] // criterion_group! generates undocumented items.

use criterion::{criterion_group, criterion_main, Criterion};
use faer::Mat;
use spacetime_blocktri::model::grid_in_time;
use spacetime_blocktri::*;

fn benches(c: &mut Criterion) {
    let small = grid_in_time(8, 19, 1.0, 1e-3).unwrap();
    c.bench_function("meurant_setup_64x19", |b| b.iter(|| Meurant::new(&small).unwrap()));
    let a = grid_in_time(32, 19, 1.0, 1e-3).unwrap();
    let rhs = Mat::<f64>::from_fn(a.dim(), 4, |i, j| ((i * 13 + j * 7) % 17) as f64 - 8.0);
    let mut y = Mat::<f64>::zeros(a.dim(), 4);
    c.bench_function("apply4_1024x19", |b| b.iter(|| a.apply(rhs.as_ref(), y.as_mut())));
    c.bench_function("frame_factors_1024x19", |b| b.iter(|| FrameFactors::new(&a).unwrap()));
    c.bench_function("direct_factorise_nd_1024x19", |b| {
        b.iter(|| DirectSolver::from_block_tridiagonal(&a, &Ordering::NestedDissection).unwrap())
    });
    let direct = DirectSolver::from_block_tridiagonal(&a, &Ordering::NestedDissection).unwrap();
    c.bench_function("direct_solve4_1024x19", |b| b.iter(|| direct.solve_new(rhs.as_ref()).unwrap()));
    let options = PcgOptions { tolerance: 1e-10, max_iterations: 500, reduction: None };
    let sgs = Pcg::new(a.clone(), BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap(), options);
    c.bench_function("pcg_sgs_solve4_1024x19", |b| b.iter(|| sgs.solve_new(rhs.as_ref()).unwrap()));
    let two = TwoLevel::new(&a, BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap());
    let mut z = Mat::<f64>::zeros(a.dim(), 4);
    c.bench_function("sgs_apply4_1024x19", |b| b.iter(|| two.smoother().apply(rhs.as_ref(), z.as_mut())));
    c.bench_function("two_level_sgs_apply4_1024x19", |b| b.iter(|| two.apply(rhs.as_ref(), z.as_mut())));
    let two_level = Pcg::new(a.clone(), two, options);
    c.bench_function("pcg_two_level_sgs_solve4_1024x19", |b| b.iter(|| two_level.solve_new(rhs.as_ref()).unwrap()));
    let jacobi = Pcg::new(a.clone(), BlockJacobi::new(&a).unwrap(), options);
    c.bench_function("pcg_jacobi_solve4_1024x19", |b| b.iter(|| jacobi.solve_new(rhs.as_ref()).unwrap()));
    let fd = Pcg::new(a.clone(), FastDiagonalisation::approximating(&a).unwrap(), options);
    c.bench_function("pcg_fastdiag_solve4_1024x19", |b| b.iter(|| fd.solve_new(rhs.as_ref()).unwrap()));
    // The size of a 2 M vertex-frame edit (48 frames of 40,804 unknowns), where the
    // vectors and the frames' factors no longer fit in cache: one CG step's product with
    // its dot product, and its preconditioner application with its dot product.
    let big = grid_in_time(202, 48, 1.0, 1e-3).unwrap();
    let rhs = Mat::<f64>::from_fn(big.dim(), 4, |i, j| ((i * 13 + j * 7) % 17) as f64 - 8.0);
    let mut y = Mat::<f64>::zeros(big.dim(), 4);
    c.bench_function("apply4_and_dot_40804x48", |b| b.iter(|| big.apply_and_dot(rhs.as_ref(), y.as_mut())));
    let two = TwoLevel::new(&big, BlockGaussSeidel::new(&big, SweepOrder::RedBlack).unwrap());
    c.bench_function("two_level_sgs_apply4_and_dot_40804x48", |b| {
        b.iter(|| two.apply_and_dot(rhs.as_ref(), y.as_mut()))
    });
}

criterion_group! {
    name = solvers;
    config = Criterion::default().sample_size(10);
    targets = benches
}
criterion_main!(solvers);
