//! The pencil eigensolver against closed forms and dense solves, with and without the
//! locked constant vector, through thick restarts.

use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use spacetime_blocktri::{lowest_eigenpairs, EigenOptions};
use std::ops::ControlFlow;

/// A monitor that lets the eigensolver run to the end.
fn to_the_end(_: &spacetime_blocktri::EigenProgress) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

/// The path graph of `n` vertices, each edge weighted `w`, plus `shift` on the diagonal.
fn path(n: usize, shift: f64) -> SparseColMat<usize, f64> {
    let mut t = Vec::new();
    for i in 0..n - 1 {
        t.extend([Triplet::new(i, i, 1.0), Triplet::new(i + 1, i + 1, 1.0)]);
        t.extend([Triplet::new(i, i + 1, -1.0), Triplet::new(i + 1, i, -1.0)]);
    }
    t.extend((0..n).map(|i| Triplet::new(i, i, shift)));
    SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
}

#[test]
fn the_path_graph_spectrum_through_restarts() {
    // 4 sin^2(pi j / 2n): exact, where 2 - 2 cos loses digits.
    let n = 2000;
    for krylov in [None, Some(24)] {
        let options = EigenOptions { count: 12, krylov_dimension: krylov, ..Default::default() };
        let p = lowest_eigenpairs(path(n, 0.0).as_ref(), &vec![1.0; n], &options).unwrap();
        for (j, v) in p.values.iter().enumerate() {
            let exact = 4.0 * (std::f64::consts::PI * j as f64 / (2 * n) as f64).sin().powi(2);
            assert!((v - exact).abs() <= 1e-12 * p.values[11], "{krylov:?}: lambda_{j} {v} against {exact}");
        }
        assert_eq!(p.constant, Some(0));
        assert!(p.residuals.iter().all(|r| *r <= 1e-10), "{:?}", p.residuals);
        if krylov.is_some() {
            assert!(p.restarts > 0, "a small basis restarts");
        }
    }
}

#[test]
fn a_definite_pencil_with_masses_against_a_dense_solve() {
    // W = path + 0.3 I (no null vector, nothing locked), M random positive.
    let n = 300;
    let w = path(n, 0.3);
    let mass: Vec<f64> = (0..n).map(|i| 0.5 + ((i * 7919) % 101) as f64 / 101.0).collect();
    let p = lowest_eigenpairs(w.as_ref(), &mass, &EigenOptions { count: 8, ..Default::default() }).unwrap();
    let dense = Mat::<f64>::from_fn(n, n, |i, j| {
        let d = w.as_ref().to_dense()[(i, j)];
        d / (mass[i] * mass[j]).sqrt()
    });
    let exact = dense.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    for j in 0..8 {
        assert!((p.values[j] - exact[j]).abs() <= 1e-12 * exact[7], "{} against {}", p.values[j], exact[j]);
    }
    assert_eq!(p.constant, None);
    for i in 0..8 {
        for j in 0..8 {
            let g: f64 = (0..n).map(|a| p.vectors[(a, i)] * mass[a] * p.vectors[(a, j)]).sum();
            assert!((g - if i == j { 1.0 } else { 0.0 }).abs() <= 1e-10);
        }
    }
}

#[test]
fn bad_requests_are_errors() {
    let w = path(10, 0.0);
    let e = |count, mass: &[f64]| {
        lowest_eigenpairs(w.as_ref(), mass, &EigenOptions { count, ..Default::default() }).unwrap_err().to_string()
    };
    assert!(e(0, &[1.0; 10]).contains("1 to 9"));
    assert!(e(10, &[1.0; 10]).contains("1 to 9"));
    let mut bad = vec![1.0; 10];
    bad[3] = 0.0;
    assert!(e(2, &bad).contains("(3, 3)"));
    assert!(e(2, &[1.0; 9]).contains("masses"));
}

#[test]
fn a_solve_that_cannot_converge_says_so() {
    // No restarts allowed and a basis barely larger than the request: not converged.
    let n = 3000;
    let options = EigenOptions { count: 10, krylov_dimension: Some(12), max_restarts: 0, ..Default::default() };
    let e = lowest_eigenpairs(path(n, 0.0).as_ref(), &vec![1.0; n], &options).unwrap_err().to_string();
    assert!(e.contains("eigensolver did not reach") && e.contains("0 restarts"), "{e}");
}

/// Two disjoint copies of `path(n, 0)`: every eigenvalue twice, 0 among them (the
/// constant vector locked, the difference of the two halves' constants not).
fn two_paths(n: usize) -> SparseColMat<usize, f64> {
    let mut t = Vec::new();
    for offset in [0, n] {
        for i in offset..offset + n - 1 {
            t.extend([Triplet::new(i, i, 1.0), Triplet::new(i + 1, i + 1, 1.0)]);
            t.extend([Triplet::new(i, i + 1, -1.0), Triplet::new(i + 1, i, -1.0)]);
        }
    }
    SparseColMat::try_new_from_triplets(2 * n, 2 * n, &t).unwrap()
}

#[test]
fn double_eigenvalues_are_all_found() {
    // Single-vector Krylov spaces see one vector of each double eigenvalue; the block
    // start (and the fresh directions of an invariant subspace) must find both.
    let n = 400;
    let w = two_paths(n);
    let p =
        lowest_eigenpairs(w.as_ref(), &vec![1.0; 2 * n], &EigenOptions { count: 12, ..Default::default() }).unwrap();
    for (j, v) in p.values.iter().enumerate() {
        let exact = 4.0 * (std::f64::consts::PI * (j / 2) as f64 / (2 * n) as f64).sin().powi(2);
        assert!((v - exact).abs() <= 1e-12 * p.values[11], "lambda_{j} {v} against {exact}");
    }
    assert!(p.residuals.iter().all(|r| *r <= 1e-12), "{:?}", p.residuals);
}

#[test]
fn small_pencils_up_to_every_pair() {
    // Spaces hardly larger than the pairs asked for (the block narrows to one vector
    // there), against a dense solve, with masses.
    for n in [3usize, 4, 7, 12, 25, 40, 61] {
        let w = path(n, 0.0);
        let mass: Vec<f64> = (0..n).map(|i| 0.5 + ((i * 7919) % 101) as f64 / 101.0).collect();
        let dense = Mat::<f64>::from_fn(n, n, |i, j| w.as_ref().to_dense()[(i, j)] / (mass[i] * mass[j]).sqrt());
        let exact = dense.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
        for count in [1, 2, n / 2, n - 1].into_iter().filter(|&c| c >= 1 && c < n) {
            let p = lowest_eigenpairs(w.as_ref(), &mass, &EigenOptions { count, ..Default::default() })
                .unwrap_or_else(|e| panic!("n {n}, count {count}: {e}"));
            for j in 0..count {
                assert!(
                    (p.values[j] - exact[j]).abs() <= 1e-11 * exact[n - 1],
                    "n {n}, count {count}: lambda_{j} {} against {}",
                    p.values[j],
                    exact[j]
                );
            }
            assert_eq!(p.constant, Some(0), "n {n}, count {count}");
        }
    }
}

#[test]
fn solves_count_every_application() {
    // Only the constant pair: no Lanczos cycle, the polish's one application.
    let p = lowest_eigenpairs(path(10, 0.0).as_ref(), &[1.0; 10], &EigenOptions { count: 1, ..Default::default() })
        .unwrap();
    assert_eq!((p.constant, p.solves, p.restarts), (Some(0), 1, 0));
    // Otherwise the Lanczos blocks plus one per polished column: more than the pairs.
    let p = lowest_eigenpairs(path(40, 0.0).as_ref(), &[1.0; 40], &EigenOptions { count: 3, ..Default::default() })
        .unwrap();
    assert!(p.solves > 3, "{}", p.solves);
}

#[test]
fn slack_after_the_columns_is_never_read() {
    // The path graph of 50 vertices stored with one slot of garbage after each column:
    // the spectrum of the compact matrix, bit for bit.
    use faer::sparse::SymbolicSparseColMat;
    let n = 50;
    let compact = path(n, 0.0);
    let (mut col_ptr, mut col_nnz, mut row_idx, mut val) = (vec![0], Vec::new(), Vec::new(), Vec::new());
    for j in 0..n {
        row_idx.extend(compact.as_ref().row_idx_of_col(j));
        val.extend_from_slice(compact.as_ref().val_of_col(j));
        col_nnz.push(row_idx.len() - col_ptr[j]);
        row_idx.push(j);
        val.push(f64::NAN);
        col_ptr.push(row_idx.len());
    }
    let slack = SparseColMat::new(SymbolicSparseColMat::new_checked(n, n, col_ptr, Some(col_nnz), row_idx), val);
    let options = EigenOptions { count: 4, ..Default::default() };
    let (a, b) = (
        lowest_eigenpairs(slack.as_ref(), &vec![1.0; n], &options).unwrap(),
        lowest_eigenpairs(compact.as_ref(), &vec![1.0; n], &options).unwrap(),
    );
    assert_eq!(a.values, b.values);
    assert!(a.values.iter().all(|v| v.is_finite()));
}

/// `W` and `M` scaled by `2^a` and `2^b` (`a`, `b` even: the vectors scale by `2^(-b/2)`)
/// give the eigenvalues times `2^(a - b)` and the vectors times `2^(-b/2)`, bit for bit,
/// where the entries of either lie far outside the unit range, within `f64`'s: such a
/// pencil is solved scaled back into it, and a power of four changes no bit. Unscaled,
/// the Lanczos process on them failed (the Rayleigh-Ritz step or the polish's Cholesky
/// QR, their squares beyond range).
#[test]
fn pencils_of_extreme_scale_are_solved_scaled() {
    let n = 300;
    let mass: Vec<f64> = (0..n).map(|i| 0.5 + ((i * 7919) % 101) as f64 / 101.0).collect();
    for shift in [0.0, 0.3] {
        let options = EigenOptions { count: 5, ..Default::default() };
        let reference = lowest_eigenpairs(path(n, shift).as_ref(), &mass, &options).unwrap();
        for (a, b) in [(600, 0), (-600, 0), (0, 900), (0, -900), (600, -300), (-400, 400)] {
            let mut w = path(n, shift);
            w.val_mut().iter_mut().for_each(|v| *v *= 2f64.powi(a));
            let m: Vec<f64> = mass.iter().map(|v| v * 2f64.powi(b)).collect();
            let p = lowest_eigenpairs(w.as_ref(), &m, &options).unwrap_or_else(|e| panic!("2^{a}, 2^{b}: {e}"));
            assert_eq!(p.constant, reference.constant);
            for j in 0..5 {
                // The constant pair's eigenvalue is rounding (about 1e-16 of the scale).
                if Some(j) != p.constant {
                    let want = reference.values[j] * 2f64.powi(a - b);
                    assert_eq!(p.values[j].to_bits(), want.to_bits(), "2^{a}, 2^{b}: lambda_{j}");
                }
                for i in 0..n {
                    let want = reference.vectors[(i, j)] * 2f64.powi(-b / 2);
                    assert_eq!(p.vectors[(i, j)].to_bits(), want.to_bits(), "2^{a}, 2^{b}: phi_{j}[{i}]");
                }
                assert_eq!(p.residuals[j].to_bits(), reference.residuals[j].to_bits());
            }
        }
    }
}

/// The Neumann grid Laplacian in time (`grid_in_time` without a shift): eigenvalues
/// `4 sin^2(pi i / 2s) + 4 sin^2(pi j / 2s) + c (4 sin^2(pi l / 2K))`, the constant first.
#[test]
fn lobpcg_finds_the_grid_in_time_spectrum() {
    use spacetime_blocktri::model::grid_in_time;
    use spacetime_blocktri::{lowest_eigenpairs_preconditioned, LobpcgOptions};
    let (side, frames, coupling) = (24, 10, 0.7);
    let w = grid_in_time(side, frames, coupling, 0.0).unwrap();
    let n = side * side * frames;
    let s2 = |i: usize, m: usize| 4.0 * (std::f64::consts::PI * i as f64 / (2 * m) as f64).sin().powi(2);
    let mut exact: Vec<f64> = (0..side)
        .flat_map(|i| (0..side).flat_map(move |j| (0..frames).map(move |l| (i, j, l))))
        .map(|(i, j, l)| s2(i, side) + s2(j, side) + coupling * s2(l, frames))
        .collect();
    exact.sort_by(f64::total_cmp);
    let count = 10;
    let p = lowest_eigenpairs_preconditioned(
        &w,
        &vec![1.0; n],
        &LobpcgOptions { count, ..Default::default() },
        &mut to_the_end,
    )
    .unwrap();
    assert_eq!(p.values.len(), count);
    for (j, v) in p.values.iter().enumerate() {
        assert!((v - exact[j]).abs() <= 1e-9 * exact[count - 1], "lambda_{j} {v} against {}", exact[j]);
    }
    assert_eq!(p.constant, Some(0));
    assert!(p.residuals.iter().all(|r| *r <= 1e-10), "{:?}", p.residuals);
    let gram = p.vectors.transpose() * &p.vectors;
    for i in 0..count {
        for j in 0..count {
            assert!((gram[(i, j)] - f64::from(u8::from(i == j))).abs() < 1e-10, "{i} {j}: {}", gram[(i, j)]);
        }
    }
    eprintln!("steps {} solves {}", p.restarts, p.solves);
}

/// A definite block-tridiagonal pencil with uneven masses (nothing locked): LOBPCG's
/// pairs against a dense solve of `M^-1/2 W M^-1/2`, `M`-orthonormal.
#[test]
fn lobpcg_on_a_definite_pencil_with_masses_against_a_dense_solve() {
    use spacetime_blocktri::model::grid_in_time;
    use spacetime_blocktri::{lowest_eigenpairs_preconditioned, LobpcgOptions};
    let w = grid_in_time(9, 7, 2.5, 0.3).unwrap();
    let n = w.dim();
    let mass: Vec<f64> = (0..n).map(|i| 0.5 + ((i * 7919) % 101) as f64 / 101.0).collect();
    let count = 7;
    let p =
        lowest_eigenpairs_preconditioned(&w, &mass, &LobpcgOptions { count, ..Default::default() }, &mut to_the_end)
            .unwrap();
    let a = w.to_dense();
    let dense = Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)] / (mass[i] * mass[j]).sqrt());
    let exact = dense.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    for j in 0..count {
        assert!((p.values[j] - exact[j]).abs() <= 1e-9 * exact[count - 1], "{} against {}", p.values[j], exact[j]);
    }
    assert_eq!(p.constant, None);
    for i in 0..count {
        for j in 0..count {
            let g: f64 = (0..n).map(|r| p.vectors[(r, i)] * mass[r] * p.vectors[(r, j)]).sum();
            assert!((g - if i == j { 1.0 } else { 0.0 }).abs() <= 1e-10, "{i} {j}: {g}");
        }
    }
    let too_many = LobpcgOptions { count: n / 3 + 1, ..Default::default() };
    let e = lowest_eigenpairs_preconditioned(&w, &mass, &too_many, &mut to_the_end);
    assert_eq!(e.unwrap_err().to_string(), format!("dimension mismatch: {} eigenpairs of a 567 x 567 pencil: LOBPCG finds 1 to 189 (its search space is three blocks of them)", n / 3 + 1));
}

/// The monitor hears both solvers as they go: solves growing, steps in order, no more
/// pairs converged than wanted, the last it heard one step short of the pairs'; a
/// monitor that breaks stops the run there, with the step it stopped at.
#[test]
fn the_monitor_follows_both_solvers_and_stops_them() {
    use spacetime_blocktri::model::grid_in_time;
    use spacetime_blocktri::{
        lowest_eigenpairs_monitored, lowest_eigenpairs_preconditioned, BlockTriError, EigenMethod, EigenProgress,
        LobpcgOptions,
    };
    let w = grid_in_time(12, 6, 0.7, 0.0).unwrap();
    let n = w.dim();
    let mass = vec![1.0; n];
    let sparse = w.to_sparse();
    let check = |heard: &[EigenProgress], method: EigenMethod, wanted: usize| {
        assert!(!heard.is_empty());
        for pair in heard.windows(2) {
            assert!(pair[1].solves > pair[0].solves && pair[1].step >= pair[0].step, "{pair:?}");
        }
        assert!(heard.iter().all(|p| p.method == method && p.wanted == wanted && p.converged <= wanted), "{heard:?}");
    };
    // Shift-invert Lanczos through restarts (a basis of 20 for 12 pairs).
    let options = EigenOptions { count: 12, krylov_dimension: Some(20), ..Default::default() };
    let mut heard = Vec::new();
    let pairs = lowest_eigenpairs_monitored(sparse.as_ref(), &mass, &options, &mut |p| {
        heard.push(*p);
        ControlFlow::Continue(())
    })
    .unwrap();
    check(&heard, EigenMethod::ShiftInvertLanczos, 11);
    assert!(pairs.restarts >= 2, "{}", pairs.restarts);
    assert_eq!(heard.last().unwrap().step, pairs.restarts);
    assert!(heard.last().unwrap().solves <= pairs.solves);
    let mut calls = 0;
    let stopped = lowest_eigenpairs_monitored(sparse.as_ref(), &mass, &options, &mut |p| {
        calls += 1;
        if p.step == 1 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    assert_eq!(stopped.unwrap_err(), BlockTriError::Stopped { method: EigenMethod::ShiftInvertLanczos, step: 1 });
    assert!(calls > 1);
    // LOBPCG, one call per step that does not finish.
    let options = LobpcgOptions { count: 5, ..Default::default() };
    let mut heard = Vec::new();
    let pairs = lowest_eigenpairs_preconditioned(&w, &mass, &options, &mut |p| {
        heard.push(*p);
        ControlFlow::Continue(())
    })
    .unwrap();
    check(&heard, EigenMethod::Lobpcg, 4);
    assert_eq!(heard.len(), pairs.restarts);
    assert!(heard.iter().enumerate().all(|(i, p)| p.step == i));
    let stopped = lowest_eigenpairs_preconditioned(&w, &mass, &options, &mut |p| {
        if p.step == 3 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    let e = stopped.unwrap_err();
    assert_eq!(e, BlockTriError::Stopped { method: EigenMethod::Lobpcg, step: 3 });
    assert_eq!(e.to_string(), "lobpcg was stopped by its caller after 3 of its steps");
}
