//! The memory checks before the large allocations: with `SPACETIME_MEMORY_LIMIT` below
//! what a solve needs, the eigensolver, the frame factors and the direct fallback of PCG
//! are refused before they allocate, with figures no smaller than what they would hold;
//! with room, the same solves run. The variable is read by the whole process, so each
//! case runs in a child process of this test binary.

use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use spacetime_blocktri::memory::{MemorySource, LIMIT_VARIABLE};
use spacetime_blocktri::model::grid_in_time;
use spacetime_blocktri::{
    lowest_eigenpairs, BlockGaussSeidel, BlockTriError, CholeskySymbolic, EigenOptions, Factorisation, FrameFactors,
    Ordering, Pcg, PcgOptions, PcgOrDirect, Solver, SweepOrder,
};
use std::process::Command;

/// Set in the child processes: run the case and print its outcome.
const CHILD: &str = "SPACETIME_BLOCKTRI_MEMORY_CHILD";

/// Runs test `name` of this binary in a child with the limit `limit`; its last line of
/// output (`ok` or the error's `Debug`).
fn in_child(name: &str, limit: &str) -> String {
    let out = Command::new(std::env::current_exe().unwrap())
        .args([name, "--exact", "--nocapture", "--test-threads=1"])
        .env(LIMIT_VARIABLE, limit)
        .env(CHILD, "1")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "child {name} ({limit}) failed: {text}{}", String::from_utf8_lossy(&out.stderr));
    let line = text
        .lines()
        .find_map(|l| l.split_once("OUTCOME ").map(|(_, o)| o))
        .unwrap_or_else(|| panic!("no outcome: {text}"));
    line.to_string()
}

/// In a child: prints the outcome of `case`. In the parent: `None`.
fn report(case: impl FnOnce() -> Result<(), BlockTriError>) -> bool {
    if std::env::var_os(CHILD).is_none() {
        return false;
    }
    match case() {
        Ok(()) => println!("OUTCOME ok"),
        Err(e) => println!("OUTCOME {e:?}"),
    }
    true
}

/// `needed` of an `OutOfMemory` outcome, its `what`, with the limit checked.
fn refused(outcome: &str, limit: u64) -> (u64, String) {
    let field = |name: &str| {
        let start =
            outcome.find(&format!("{name}: ")).unwrap_or_else(|| panic!("no {name} in {outcome}")) + name.len() + 2;
        outcome[start..].split([',', ' ']).next().unwrap().to_string()
    };
    assert!(outcome.starts_with("OutOfMemory"), "{outcome}");
    assert_eq!(field("available").parse::<u64>().unwrap(), limit, "{outcome}");
    assert!(outcome.contains(&format!("limited_by: {:?}", MemorySource::Variable)), "{outcome}");
    let what = outcome.split("what: \"").nth(1).unwrap().split('"').next().unwrap().to_string();
    (field("needed").parse().unwrap(), what)
}

fn path(n: usize) -> SparseColMat<usize, f64> {
    let mut t = Vec::new();
    for i in 0..n - 1 {
        t.extend([Triplet::new(i, i, 1.0), Triplet::new(i + 1, i + 1, 1.0)]);
        t.extend([Triplet::new(i, i + 1, -1.0), Triplet::new(i + 1, i, -1.0)]);
    }
    SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
}

const PATH: usize = 2000;

#[test]
fn the_eigensolver_counts_its_krylov_basis() {
    if report(|| {
        let options = EigenOptions { count: 12, ..Default::default() };
        lowest_eigenpairs(path(PATH).as_ref(), &vec![1.0; PATH], &options).map(|_| ())
    }) {
        return;
    }
    // The path's factor is a few tens of kB; its basis of at least 71 vectors is 1.1 MB.
    let (needed, what) = refused(&in_child("the_eigensolver_counts_its_krylov_basis", "1000000"), 1_000_000);
    assert!(needed >= (PATH * 71 * 8) as u64, "{needed}: {what}");
    assert!(what.starts_with(&format!("shift-invert Lanczos on {PATH} unknowns")), "{what}");
    assert_eq!(in_child("the_eigensolver_counts_its_krylov_basis", "1G"), "ok");
}

#[test]
fn frame_factors_count_every_frame() {
    let (side, frames) = (30, 6);
    if report(|| FrameFactors::new(&grid_in_time(side, frames, 0.5, 0.1)?).map(|_| ())) {
        return;
    }
    let a = grid_in_time(side, frames, 0.5, 0.1).unwrap();
    let one = CholeskySymbolic::analyse(a.diagonal_block(0).symbolic(), &Ordering::Amd, Factorisation::Auto).unwrap();
    // Each frame keeps its entries in single precision at least.
    let at_least = (frames * one.factor_nnz() * 4) as u64;
    let (needed, what) = refused(&in_child("frame_factors_count_every_frame", &at_least.to_string()), at_least);
    assert!(needed > at_least, "{needed}: {what}");
    assert!(what.starts_with(&format!("the factors of {frames} frames of {} unknowns", side * side)), "{what}");
    assert_eq!(in_child("frame_factors_count_every_frame", "1G"), "ok");
}

#[test]
fn the_direct_fallback_names_why_it_was_needed() {
    let a = || grid_in_time(12, 5, 0.5, 0.1);
    if report(|| {
        let a = a()?;
        // One iteration cannot reach 1e-14: the solve falls back on the direct factor.
        let options = PcgOptions { tolerance: 1e-14, max_iterations: 1, reduction: None };
        let pcg = Pcg::new(a.clone(), BlockGaussSeidel::new(&a, SweepOrder::RedBlack)?, options);
        let b = Mat::from_fn(a.block_size() * a.num_blocks(), 1, |i, _| (i % 7) as f64);
        let mut x = Mat::zeros(b.nrows(), 1);
        PcgOrDirect::new(pcg).solve(b.as_ref(), x.as_mut()).map(|info| assert!(info.direct_fallback))
    }) {
        return;
    }
    // The frames' factors (the preconditioner's, 5 x 144 unknowns) fit in 1 MB; the
    // whole matrix's factor beside them does not fit in 1 kB more than the frames need.
    let whole = CholeskySymbolic::analyse(
        a().unwrap().to_sparse().symbolic(),
        &Ordering::NestedDissection,
        Factorisation::Supernodal,
    )
    .unwrap();
    let limit = whole.factorisation_bytes() - 1;
    let (needed, what) = refused(&in_child("the_direct_fallback_names_why_it_was_needed", &limit.to_string()), limit);
    assert_eq!(needed, whole.factorisation_bytes());
    assert!(what.starts_with("conjugate gradients with the"), "{what}");
    assert!(what.contains("; the direct solve instead, the sparse Cholesky factor of 720 unknowns"), "{what}");
    assert_eq!(in_child("the_direct_fallback_names_why_it_was_needed", &(limit + 1).to_string()), "ok");
}
