//! Criterion benches of the editing hot paths: the 4D local step's rotation fit
//! (the quaternion pair by repeated squaring, one at a time and four lanes at a time,
//! beside nalgebra's SVD it replaces), and the whole
//! paper-size edit (`fixtures::breathing_ellipsoid(19)`, 19 x 10,242, PCG solver; the
//! `paper_size_edit` example prints its phases beside the direct solver).
#![allow(missing_docs)] // criterion_group! generates undocumented items.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Matrix4, Vector4};
use spacetime_arap::edit::{Acceleration, ConstraintMode, SolverChoice};
use spacetime_arap::{
    fit_rotation4, fit_rotations4, quiet, run_edit, EditFile, ResolvedEdit, SpacetimeOptions, SpacetimeProblem, Timings,
};
use spacetime_dec::Weighting;
use spacetime_geometry::fixtures;

/// 10,000 covariances as the local step sees them: a rotation times a positive
/// diagonal stretch (singular values 0.2 .. 2), deterministic. (Covariances with
/// `det S < 0`, which need the sign fix and take the SVD, are rare in ARAP: 363 of 2.4
/// million fits in the paper-size edit.)
fn covariances() -> Vec<Matrix4<f64>> {
    let mut next = fixtures::stream(3);
    (0..10_000)
        .map(|_| {
            let mut q = Matrix4::from_fn(|_, _| next() - 0.5).qr().q();
            if q.determinant() < 0.0 {
                q.column_mut(0).neg_mut();
            }
            let d = Vector4::from_fn(|_, _| 0.2 + 1.8 * next());
            q * Matrix4::from_diagonal(&d)
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    let s = covariances();
    c.bench_function("fit_rotation4_10k", |b| b.iter(|| s.iter().map(fit_rotation4).fold(0.0, |a, r| a + r[(0, 0)])));
    let mut r = vec![Matrix4::zeros(); s.len()];
    c.bench_function("fit_rotations4_10k", |b| b.iter(|| fit_rotations4(&s, &mut r)));
    c.bench_function("svd4_10k", |b| b.iter(|| s.iter().map(|m| m.svd(true, true).singular_values[0]).sum::<f64>()));
    let seq = fixtures::breathing_ellipsoid(19);
    // The edit of the paper_size_edit example.
    let mut file = EditFile::from_json(include_str!("../examples/paper_size_edit.json")).expect("valid edit file");
    file.solver = SolverChoice::Pcg;
    let edit = ResolvedEdit::resolve(file, seq.n_frames(), |k| seq.frame(k).to_vec()).expect("valid edit");
    // One local step (covariances, 4D fits, energy) of the paper-size problem, at the
    // input scaled by 1.01.
    let options = SpacetimeOptions {
        alpha: 1.0,
        weighting: Weighting::Dec,
        constraints: ConstraintMode::Hard,
        lambda: None,
        acceleration: Acceleration::Anderson,
        anderson_window: 6,
        tolerance: 1e-3,
        max_iterations: 1,
        solver: SolverChoice::Pcg,
        anchor_ends: true,
    };
    let (v, k) = (seq.n_vertices(), seq.n_frames());
    let problem = SpacetimeProblem::new(&seq, 9, seq.frame(9), &vec![true; v], &options, &mut Timings::default())
        .expect("problem");
    let p: Vec<nalgebra::Vector4<f64>> = (0..k * v)
        .map(|a| {
            let x = seq.frame(a / v)[a % v] * 1.01;
            nalgebra::Vector4::new(seq.times()[a / v], x.x, x.y, x.z)
        })
        .collect();
    c.bench_function("local_step_19x10242", |b| b.iter(|| problem.local_step(&p)));
    c.bench_function("edit_ellipsoid_19x10242_pcg", |b| b.iter(|| run_edit(&seq, &edit, &mut quiet).expect("edit")));
}

criterion_group! {
    name = editing;
    config = Criterion::default().sample_size(10);
    targets = benches
}
criterion_main!(editing);
