//! Property tests of the block-tridiagonal solvers against dense references.
#![allow(clippy::needless_range_loop)]

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, MatMut, MatRef, Side};
use proptest::prelude::*;
use spacetime_blocktri::*;

fn cases() -> u32 {
    if std::env::var_os("SPACETIME_DEEP").is_some() {
        256
    } else {
        32
    }
}

/// A random symmetric positive definite block-tridiagonal matrix: sparse diagonal
/// blocks, diagonally dominant, then congruence-scaled by `diag(s)` with `s` spread over
/// `10^±spread` (badly conditioned for spread > 0).
#[derive(Debug, Clone)]
struct Case {
    k: usize,
    n: usize,
    entries: Vec<(usize, usize, f64)>, // global, lower and upper
}

impl Case {
    fn matrix(&self) -> BlockTridiagonal {
        let n = self.n;
        let mut diag: Vec<Vec<Triplet<usize, usize, f64>>> = vec![Vec::new(); self.k];
        let mut off = vec![vec![0.0; n]; self.k - 1];
        for &(r, c, v) in &self.entries {
            let (br, bc) = (r / n, c / n);
            if br == bc {
                diag[br].push(Triplet::new(r % n, c % n, v));
            } else if r > c {
                off[bc][r % n] = v;
            }
        }
        let blocks = diag.into_iter().map(|t| SparseColMat::try_new_from_triplets(n, n, &t).unwrap()).collect();
        BlockTridiagonal::new(blocks, off).unwrap()
    }
}

fn case_strategy() -> impl Strategy<Value = Case> {
    (2usize..6, 1usize..9, 0.0f64..2.0, any::<u64>()).prop_map(|(k, n, spread, seed)| {
        let mut rng = Draws::new(seed);
        let dim = k * n;
        let mut a = vec![vec![0.0f64; dim]; dim];
        for b in 0..k {
            for i in 0..n {
                for j in 0..i {
                    if rng.next() < 0.4 {
                        let v = -rng.next();
                        a[b * n + i][b * n + j] = v;
                        a[b * n + j][b * n + i] = v;
                    }
                }
            }
            if b + 1 < k {
                for i in 0..n {
                    let v = -(0.05 + rng.next());
                    a[(b + 1) * n + i][b * n + i] = v;
                    a[b * n + i][(b + 1) * n + i] = v;
                }
            }
        }
        for i in 0..dim {
            let off: f64 = (0..dim).filter(|&j| j != i).map(|j| a[i][j].abs()).sum();
            a[i][i] = off + 0.01 + rng.next();
        }
        let s: Vec<f64> = (0..dim).map(|_| 10f64.powf(spread * (2.0 * rng.next() - 1.0))).collect();
        let mut entries = Vec::new();
        for i in 0..dim {
            for j in 0..dim {
                if a[i][j] != 0.0 {
                    let (lo, hi) = (i.min(j), i.max(j));
                    entries.push((i, j, s[lo] * a[lo][hi] * s[hi]));
                }
            }
        }
        Case { k, n, entries }
    })
}

/// Numbers uniform in `[0, 1)` from a case's seed: proptest's ChaCha generator.
struct Draws(proptest::test_runner::TestRng);
impl Draws {
    fn new(seed: u64) -> Self {
        let mut bytes = [0u8; 32];
        bytes[..8].copy_from_slice(&seed.to_le_bytes());
        Self(proptest::test_runner::TestRng::from_seed(proptest::test_runner::RngAlgorithm::ChaCha, &bytes))
    }
    fn next(&mut self) -> f64 {
        self.0.random()
    }
}

fn norm(m: MatRef<'_, f64>) -> f64 {
    m.norm_l2()
}

fn dense_inverse(a: &Mat<f64>) -> Mat<f64> {
    a.partial_piv_lu().inverse()
}

fn condition(a: &Mat<f64>) -> f64 {
    let ev = a.self_adjoint_eigenvalues(Side::Lower).unwrap();
    ev[ev.len() - 1] / ev[0]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn both_ldlt_forms_reconstruct_the_matrix(case in case_strategy()) {
        let a = case.matrix();
        let m = Meurant::new(&a).unwrap();
        let dense = a.to_dense();
        let (k, n) = (case.k, case.n);
        let mut lam = Mat::<f64>::zeros(k * n, k * n);
        let mut sig = Mat::<f64>::zeros(k * n, k * n);
        let mut lower = Mat::<f64>::zeros(k * n, k * n);
        for b in 0..k {
            lam.as_mut().submatrix_mut(b * n, b * n, n, n).copy_from(m.lambda(b));
            sig.as_mut().submatrix_mut(b * n, b * n, n, n).copy_from(m.sigma(b));
            if b + 1 < k {
                for i in 0..n {
                    lower[((b + 1) * n + i, b * n + i)] = a.off_diagonal(b)[i];
                }
            }
        }
        let upper = lower.transpose().to_owned();
        let forward = (&lam + &lower) * dense_inverse(&lam) * (&lam + &upper);
        let backward = (&sig + &upper) * dense_inverse(&sig) * (&sig + &lower);
        let scale = norm(dense.as_ref());
        prop_assert!(norm((&forward - &dense).as_ref()) <= 1e-12 * scale * condition(&lam).max(1.0).sqrt());
        prop_assert!(norm((&backward - &dense).as_ref()) <= 1e-12 * scale * condition(&sig).max(1.0).sqrt());
    }

    #[test]
    fn inverse_blocks_match_the_dense_inverse(case in case_strategy()) {
        let a = case.matrix();
        let m = Meurant::new(&a).unwrap();
        let dense = a.to_dense();
        let inv = dense_inverse(&dense);
        let (k, n) = (case.k, case.n);
        let cond = condition(&dense);
        let inv_scale = norm(inv.as_ref());
        for j in 0..k {
            // Column j of blocks of A^-1 from U_i V_j, then A times it must be e_j (x) I.
            let mut column = Mat::<f64>::zeros(k * n, n);
            for i in 0..k {
                let block = m.inverse_block(i, j).unwrap();
                let reference = inv.as_ref().submatrix(i * n, j * n, n, n);
                prop_assert!(norm((&block - reference).as_ref()) <= 1e-12 * cond * inv_scale,
                    "block ({i}, {j}) off by {:e}", norm((&block - reference).as_ref()) / inv_scale);
                column.as_mut().subrows_mut(i * n, n).copy_from(&block);
            }
            let product = &dense * &column;
            for i in 0..k {
                let expected = if i == j { Mat::<f64>::identity(n, n) } else { Mat::<f64>::zeros(n, n) };
                let got = product.as_ref().subrows(i * n, n);
                prop_assert!(norm((got - &expected).as_ref()) <= 1e-12 * cond * (n as f64).sqrt(),
                    "block ({i}, {j}) of A A^-1 off by {:e}", norm((got - &expected).as_ref()));
            }
        }
    }

    #[test]
    fn apply_is_the_dense_product_for_any_layout(case in case_strategy(), cols in 1usize..8) {
        let a = case.matrix();
        let dim = a.dim();
        let dense = a.to_dense();
        let x = Mat::<f64>::from_fn(dim, cols, |i, c| ((i * 5 + c * 11) % 13) as f64 - 6.0);
        let expected = &dense * &x;
        let scale = norm(expected.as_ref()).max(1.0);
        // Contiguous columns, and a row-major view (stride != 1) in and out.
        let mut y = Mat::<f64>::zeros(dim, cols);
        a.apply(x.as_ref(), y.as_mut());
        prop_assert!(norm((&y - &expected).as_ref()) <= 1e-13 * scale);
        let xt = x.transpose().to_owned();
        let mut yt = Mat::<f64>::zeros(cols, dim);
        a.apply(xt.as_ref().transpose(), yt.as_mut().transpose_mut());
        prop_assert!(norm((yt.transpose() - &expected).as_ref()) <= 1e-13 * scale);
    }

    /// `residual` is `b - A x` with `A x` as `apply` forms it, bit for bit, whatever the
    /// number of columns (the product runs four at a time), and the dense residual.
    #[test]
    fn the_fused_residual_is_b_minus_the_product(case in case_strategy(), cols in 1usize..8) {
        let a = case.matrix();
        let dim = a.dim();
        let x = Mat::<f64>::from_fn(dim, cols, |i, c| ((i * 5 + c * 11) % 13) as f64 - 6.0);
        let b = Mat::<f64>::from_fn(dim, cols, |i, c| ((i * 3 + c * 7) % 5) as f64 - 2.0);
        let mut ax = Mat::<f64>::zeros(dim, cols);
        a.apply(x.as_ref(), ax.as_mut());
        let mut r = Mat::<f64>::zeros(dim, cols);
        a.residual(b.as_ref(), x.as_ref(), r.as_mut());
        for c in 0..cols {
            for i in 0..dim {
                prop_assert_eq!(r[(i, c)].to_bits(), (b[(i, c)] - ax[(i, c)]).to_bits(), "row {} column {}", i, c);
            }
        }
        let expected = &b - &a.to_dense() * &x;
        prop_assert!(norm((&r - &expected).as_ref()) <= 1e-13 * norm(expected.as_ref()).max(1.0));
    }

    /// The fused sums: `apply_and_dot` writes `apply`'s bits and returns `x^T A x` per
    /// column, and every preconditioner's `apply_and_dot` writes its `apply`'s bits and
    /// returns `r^T z`, both against dense sums, for any layout.
    #[test]
    fn fused_sums_are_the_products_and_the_dense_dots(case in case_strategy(), cols in 1usize..8) {
        let a = case.matrix();
        let dim = a.dim();
        let x = Mat::<f64>::from_fn(dim, cols, |i, c| ((i * 5 + c * 11) % 13) as f64 - 6.0);
        let expected = |u: &Mat<f64>, v: &Mat<f64>, c: usize| -> (f64, f64) {
            (0..dim).fold((0.0, 0.0), |(s, m), i| (s + u[(i, c)] * v[(i, c)], m + (u[(i, c)] * v[(i, c)]).abs()))
        };
        let mut ax = Mat::<f64>::zeros(dim, cols);
        a.apply(x.as_ref(), ax.as_mut());
        let xt = x.transpose().to_owned();
        let mut fused = Mat::<f64>::zeros(cols, dim);
        let sums = a.apply_and_dot(xt.as_ref().transpose(), fused.as_mut().transpose_mut());
        prop_assert_eq!(sums.len(), cols);
        for c in 0..cols {
            for i in 0..dim {
                prop_assert_eq!(fused[(c, i)].to_bits(), ax[(i, c)].to_bits());
            }
            let (sum, magnitude) = expected(&x, &ax, c);
            prop_assert!((sums[c] - sum).abs() <= 1e-14 * magnitude.max(1e-300), "column {}: {} against {}", c, sums[c], sum);
        }
        let smoother = BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap();
        let preconditioners: Vec<Box<dyn Preconditioner>> =
            vec![Box::new(TwoLevel::new(&a, smoother.clone())), Box::new(smoother), Box::new(IdentityPreconditioner)];
        for m in &preconditioners {
            let mut z = Mat::<f64>::zeros(dim, cols);
            m.apply(x.as_ref(), z.as_mut());
            let mut fused = Mat::<f64>::zeros(cols, dim);
            let sums = m.apply_and_dot(xt.as_ref().transpose(), fused.as_mut().transpose_mut());
            prop_assert_eq!(sums.len(), cols);
            for c in 0..cols {
                for i in 0..dim {
                    prop_assert_eq!(fused[(c, i)].to_bits(), z[(i, c)].to_bits(), "{}", m.name());
                }
                let (sum, magnitude) = expected(&x, &z, c);
                prop_assert!((sums[c] - sum).abs() <= 1e-14 * magnitude.max(1e-300), "{}, column {}: {} against {}", m.name(), c, sums[c], sum);
            }
        }
    }

    /// The deferred form: `apply_deferring` writes `w` and returns the shift `t` with
    /// `w_i + t_k` (block `k` of row `i`) `apply`'s bits, and `r^T z` within rounding of
    /// the dense sum, for the two-level preconditioner around each smoother; a
    /// preconditioner without a coarse level writes `z` itself and no shift.
    #[test]
    fn a_deferred_shift_completes_the_application(case in case_strategy(), cols in 1usize..6) {
        let a = case.matrix();
        let (dim, n) = (a.dim(), a.block_size());
        let r = Mat::<f64>::from_fn(dim, cols, |i, c| ((i * 5 + c * 11) % 13) as f64 - 6.0);
        let gs = BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap();
        let preconditioners: Vec<Box<dyn Preconditioner>> = vec![
            Box::new(TwoLevel::new(&a, gs.clone())),
            Box::new(TwoLevel::new(&a, BlockGaussSeidel::new(&a, SweepOrder::Natural).unwrap())),
            Box::new(TwoLevel::new(&a, BlockJacobi::new(&a).unwrap())),
            Box::new(gs),
            Box::new(IdentityPreconditioner),
        ];
        for m in &preconditioners {
            let mut z = Mat::<f64>::zeros(dim, cols);
            m.apply(r.as_ref(), z.as_mut());
            let mut w = Mat::<f64>::zeros(dim, cols);
            let (dots, shift) = m.apply_deferring(r.as_ref(), w.as_mut());
            prop_assert_eq!(shift.is_some(), m.name().starts_with("two-level"), "{}", m.name());
            let t = |i: usize, c: usize| shift.as_ref().map_or(0.0, |s| {
                assert_eq!(s.block_size, n);
                s.shift[i / n][c]
            });
            for c in 0..cols {
                let (mut sum, mut magnitude) = (0.0, 0.0);
                for i in 0..dim {
                    let zi = match &shift {
                        Some(_) => w[(i, c)] + t(i, c),
                        None => w[(i, c)],
                    };
                    prop_assert_eq!(zi.to_bits(), z[(i, c)].to_bits(), "{}: row {} column {}", m.name(), i, c);
                    sum += r[(i, c)] * z[(i, c)];
                    magnitude += (r[(i, c)] * w[(i, c)]).abs() + (r[(i, c)] * t(i, c)).abs();
                }
                prop_assert!((dots[c] - sum).abs() <= 1e-13 * magnitude.max(1e-300), "{}, column {}: {} against {}", m.name(), c, dots[c], sum);
            }
        }
    }

    /// Every smoother's finishing application writes `apply_corrected`'s bits and gives
    /// each block's result computed from its final rows, for blocks of its own size and
    /// of another.
    #[test]
    fn smoothers_finish_each_block_on_its_final_rows(case in case_strategy(), cols in 1usize..4) {
        let a = case.matrix();
        let (dim, n) = (a.dim(), a.block_size());
        let r = Mat::<f64>::from_fn(dim, cols, |i, c| ((i * 7 + c * 3) % 11) as f64 - 5.0);
        let correction = |k: usize, c: usize, r_k: &[f64], out: &mut [f64]| {
            for (i, (v, r)) in out.iter_mut().zip(r_k).enumerate() {
                *v = r - (0.5 * (k + c) as f64 - 0.1 * i as f64);
            }
        };
        // Each block's sums of its columns, and its index.
        let finish = |k: usize, zk: MatRef<'_, f64>| -> Vec<f64> {
            std::iter::once(k as f64).chain((0..zk.ncols()).map(|c| zk.col(c).iter().map(|v| v * 1.5).sum())).collect()
        };
        let smoothers: Vec<Box<dyn Preconditioner>> = vec![
            Box::new(BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap()),
            Box::new(BlockGaussSeidel::new(&a, SweepOrder::Natural).unwrap()),
            Box::new(BlockJacobi::new(&a).unwrap()),
            Box::new(IdentityPreconditioner),
        ];
        for m in &smoothers {
            for block_size in [n, 2 * n] {
                let mut plain = Mat::<f64>::zeros(dim, cols);
                m.apply_corrected(r.as_ref(), block_size, &correction, plain.as_mut());
                let mut z = Mat::<f64>::zeros(dim, cols);
                let finished = m.apply_corrected_finishing(r.as_ref(), block_size, &correction, &finish, z.as_mut());
                prop_assert_eq!(&z, &plain, "{}, blocks of {}", m.name(), block_size);
                let blocks = dim.div_ceil(block_size);
                prop_assert_eq!(finished.len(), blocks);
                for (k, result) in finished.iter().enumerate() {
                    let rows = block_size.min(dim - k * block_size);
                    prop_assert_eq!(result, &finish(k, z.as_ref().subrows(k * block_size, rows)), "{}, block {}", m.name(), k);
                }
            }
        }
    }

    /// A principal submatrix is the dense matrix's rows and columns of the kept
    /// unknowns in the kept blocks, entry for entry.
    #[test]
    fn principal_submatrices_are_the_dense_ones(case in case_strategy(), first in 0usize..5, len in 1usize..5, mask in any::<u64>()) {
        let a = case.matrix();
        let (k, n) = (a.num_blocks(), a.block_size());
        let start = first % k;
        let end = (start + len).min(k);
        let keep: Vec<usize> = (0..n).filter(|&i| mask >> i & 1 == 1).collect();
        prop_assume!(!keep.is_empty());
        let sub = a.principal(start..end, &keep).unwrap();
        let dense = a.to_dense();
        let rows: Vec<usize> = (start..end).flat_map(|b| keep.iter().map(move |&i| b * n + i)).collect();
        let expected = Mat::<f64>::from_fn(rows.len(), rows.len(), |i, j| dense[(rows[i], rows[j])]);
        prop_assert_eq!(sub.to_dense(), expected);
    }

    /// Splitting into block ranges gives each range's principal submatrix with every
    /// unknown kept; ranges out of order, overlapping or out of bounds are refused.
    #[test]
    fn a_split_is_the_principal_submatrices_of_its_ranges(case in case_strategy(), cuts in any::<u8>()) {
        let a = case.matrix();
        let (k, n) = (a.num_blocks(), a.block_size());
        let all: Vec<usize> = (0..n).collect();
        // Ranges between cut points, every other one skipped where bit 7 says so.
        let mut ranges = Vec::new();
        let mut start = 0;
        for b in 1..=k {
            if b == k || cuts >> (b - 1) & 1 == 1 {
                if !(cuts >> 7 == 1 && ranges.len() % 2 == 1) {
                    ranges.push(start..b);
                }
                start = b;
            }
        }
        let expected: Vec<Mat<f64>> = ranges.iter().map(|r| a.principal(r.clone(), &all).unwrap().to_dense()).collect();
        let parts = a.clone().split(&ranges).unwrap();
        prop_assert_eq!(parts.len(), ranges.len());
        for (part, expected) in parts.iter().zip(&expected) {
            prop_assert_eq!(&part.to_dense(), expected);
        }
        prop_assert!(a.clone().split(&[0..1, 0..1]).is_err());
        prop_assert!(a.clone().split(std::slice::from_ref(&(0..k + 1))).is_err());
    }

    #[test]
    fn every_solver_agrees_with_a_dense_solve(case in case_strategy(), cols in 1usize..5) {
        let a = case.matrix();
        let dim = a.dim();
        let dense = a.to_dense();
        let b = Mat::<f64>::from_fn(dim, cols, |i, c| ((i * 7 + c * 3) % 11) as f64 - 5.0);
        let reference = dense.llt(Side::Lower).unwrap().solve(&b);
        let cond = condition(&dense);
        let scale = norm(reference.as_ref());
        // The attainable residual of an iterative solve is a few eps times cond(A).
        let options = PcgOptions { tolerance: 1e-12 + 4e-15 * cond, max_iterations: 20 * dim + 100, reduction: None };
        let solvers: Vec<(&str, Box<dyn Solver>)> = vec![
            ("meurant", Box::new(Meurant::new(&a).unwrap())),
            ("cholesky-nd", Box::new(DirectSolver::from_block_tridiagonal(&a, &Ordering::NestedDissection).unwrap())),
            ("cholesky-amd", Box::new(DirectSolver::from_block_tridiagonal(&a, &Ordering::Amd).unwrap())),
            ("cholesky-natural-simplicial", Box::new(DirectSolver::new(&a.to_sparse(), &Ordering::Natural, Factorisation::Simplicial).unwrap())),
            ("cg", Box::new(Pcg::new(a.clone(), IdentityPreconditioner, options))),
            ("pcg-jacobi", Box::new(Pcg::new(a.clone(), BlockJacobi::new(&a).unwrap(), options))),
            ("pcg-sgs-redblack", Box::new(Pcg::new(a.clone(), BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap(), options))),
            ("pcg-sgs-natural", Box::new(Pcg::new(a.clone(), BlockGaussSeidel::new(&a, SweepOrder::Natural).unwrap(), options))),
            ("pcg-sgs-two-level", Box::new(Pcg::new(a.clone(), TwoLevel::new(&a, BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap()), options))),
            // Supernodal frame factors: faer's column-major solves instead of the interleaved ones.
            ("pcg-sgs-supernodal-frames", Box::new(Pcg::new(a.clone(), BlockGaussSeidel::from_factors(supernodal_frames(&a), SweepOrder::RedBlack), options))),
            ("pcg-fastdiag", Box::new(Pcg::new(a.clone(), FastDiagonalisation::approximating(&a).unwrap(), options))),
        ];
        for (name, solver) in &solvers {
            let solved = solver.solve_new(b.as_ref());
            prop_assert!(solved.is_ok(), "{name}: {:?}", solved.err());
            let (x, _) = solved.unwrap();
            let err = norm((&x - &reference).as_ref());
            prop_assert!(err <= 1e-11 * cond * scale, "{name}: error {:e} (cond {cond:e})", err / scale);
            let mut ax = Mat::<f64>::zeros(dim, cols);
            a.apply(x.as_ref(), ax.as_mut());
            let res = norm((&ax - &b).as_ref()) / norm(b.as_ref());
            prop_assert!(res <= 1e-12 + 1e-14 * cond, "{name}: residual {res:e} (cond {cond:e})");
        }
    }

    #[test]
    fn fast_diagonalisation_is_exact_on_separable_matrices(k in 1usize..7, n in 1usize..10, seed in any::<u64>()) {
        let mut rng = Draws::new(seed);
        let h: Vec<f64> = (0..k).map(|_| 0.1 + rng.next()).collect();
        let mut p = Mat::<f64>::zeros(k, k);
        for i in 0..k.saturating_sub(1) {
            let w = 0.01 + 10.0 * rng.next();
            p[(i, i)] += w; p[(i + 1, i + 1)] += w; p[(i, i + 1)] -= w; p[(i + 1, i)] -= w;
        }
        let mut t = Vec::new();
        let mut row_mass = vec![0.0; n];
        for i in 0..n {
            for j in 0..i {
                if rng.next() < 0.5 {
                    let v = -rng.next();
                    t.push(Triplet::new(i, j, v)); t.push(Triplet::new(j, i, v));
                    row_mass[i] -= v;
                    row_mass[j] -= v;
                }
            }
        }
        for (i, m) in row_mass.iter().enumerate() {
            t.push(Triplet::new(i, i, 0.1 + m + rng.next()));
        }
        let sa = SparseColMat::try_new_from_triplets(n, n, &t).unwrap();
        let b: Vec<f64> = (0..n).map(|_| 0.1 + rng.next()).collect();
        let m = separable_matrix(&h, p.as_ref(), sa.as_ref(), &b).unwrap();
        let fd = FastDiagonalisation::new(&h, p.as_ref(), sa.as_ref(), &b).unwrap();
        let rhs = Mat::<f64>::from_fn(k * n, 3, |i, c| (i as f64 + 1.0).sin() + c as f64);
        let (x, _) = fd.solve_new(rhs.as_ref()).unwrap();
        let dense = m.to_dense();
        let reference = dense.llt(Side::Lower).unwrap().solve(&rhs);
        let err = norm((&x - &reference).as_ref()) / norm(reference.as_ref());
        prop_assert!(err <= 1e-12 * condition(&dense).max(1.0).sqrt(), "relative error {err:e}");
        // Its separable approximation of a separable matrix is the matrix itself.
        let approx = FastDiagonalisation::approximating(&m).unwrap();
        let (y, _) = approx.solve_new(rhs.as_ref()).unwrap();
        let err = norm((&y - &reference).as_ref()) / norm(reference.as_ref());
        prop_assert!(err <= 1e-11 * condition(&dense).max(1.0), "approximation: relative error {err:e}");
    }

    #[test]
    fn two_level_is_the_balancing_formula_and_exact_on_the_coarse_space(case in case_strategy()) {
        // P = Q + (I - Q A) M^-1 (I - A Q), Q = Z (Z^T A Z)^-1 Z^T, Z the block indicators,
        // formed densely; M^-1 is the smoother applied to the identity.
        let a = case.matrix();
        let (dim, k, n) = (a.dim(), a.num_blocks(), a.block_size());
        let dense = a.to_dense();
        let smoother = BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap();
        let two = TwoLevel::new(&a, smoother.clone());
        prop_assert!(two.has_coarse());
        let eye = Mat::<f64>::identity(dim, dim);
        let mut m_inv = Mat::<f64>::zeros(dim, dim);
        smoother.apply(eye.as_ref(), m_inv.as_mut());
        let z = Mat::<f64>::from_fn(dim, k, |i, c| if i / n == c { 1.0 } else { 0.0 });
        let e = z.transpose() * &dense * &z;
        let q = &z * dense_inverse(&e) * z.transpose();
        let expected = &q + (&eye - &q * &dense) * &m_inv * (&eye - &dense * &q);
        let mut got = Mat::<f64>::zeros(dim, dim);
        two.apply(eye.as_ref(), got.as_mut());
        let scale = norm(expected.as_ref());
        let cond = condition(&dense);
        prop_assert!(norm((&got - &expected).as_ref()) <= 1e-12 * cond * scale, "{:e}", norm((&got - &expected).as_ref()) / scale);
        // P A z = z on the coarse space, and P is symmetric positive definite.
        let az = &dense * &z;
        let mut paz = Mat::<f64>::zeros(dim, k);
        two.apply(az.as_ref(), paz.as_mut());
        prop_assert!(norm((&paz - &z).as_ref()) <= 1e-10 * cond * norm(z.as_ref()), "{:e}", norm((&paz - &z).as_ref()));
        prop_assert!(norm((&got - got.transpose()).as_ref()) <= 1e-12 * cond * scale);
        let sym = Mat::<f64>::from_fn(dim, dim, |i, j| 0.5 * (got[(i, j)] + got[(j, i)]));
        prop_assert!(sym.self_adjoint_eigenvalues(Side::Lower).unwrap()[0] > 0.0);
    }

    #[test]
    fn the_sparse_round_trip_keeps_every_entry(case in case_strategy()) {
        let a = case.matrix();
        let s = a.to_sparse();
        let mut tri = sprs::TriMat::new((a.dim(), a.dim()));
        for j in 0..a.dim() {
            for p in s.col_ptr()[j]..s.col_ptr()[j + 1] {
                tri.add_triplet(s.row_idx()[p], j, s.val()[p]);
            }
        }
        let csr: sprs::CsMat<f64> = tri.to_csr();
        let back = BlockTridiagonal::from_csr(csr.view(), case.n).unwrap();
        prop_assert_eq!(back.to_dense(), a.to_dense());
        // The same matrix from its blocks as sprs CSR (what dec's block view gives).
        let blocks: Vec<sprs::CsMat<f64>> = (0..a.num_blocks())
            .map(|k| {
                let b = a.diagonal_block(k);
                let mut t = sprs::TriMat::new((case.n, case.n));
                for j in 0..case.n {
                    for p in b.col_ptr()[j]..b.col_ptr()[j + 1] {
                        t.add_triplet(b.row_idx()[p], j, b.val()[p]);
                    }
                }
                t.to_csr()
            })
            .collect();
        let off = (0..a.num_blocks() - 1).map(|k| a.off_diagonal(k).to_vec()).collect();
        let from_blocks = BlockTridiagonal::from_symmetric_blocks(blocks, off).unwrap();
        prop_assert_eq!(from_blocks.to_dense(), a.to_dense());
    }
}

#[test]
fn blocks_that_are_not_symmetric_or_square_are_refused() {
    let csr = |n: usize, m: usize, t: &[(usize, usize, f64)]| {
        let mut tri = sprs::TriMat::new((n, m));
        t.iter().for_each(|&(i, j, x)| tri.add_triplet(i, j, x));
        tri.to_csr::<usize>()
    };
    let good = csr(2, 2, &[(0, 0, 2.0), (1, 1, 2.0)]);
    let skew = csr(2, 2, &[(0, 0, 2.0), (0, 1, 1.0), (1, 1, 2.0)]);
    let e = BlockTridiagonal::from_symmetric_blocks(vec![good.clone(), skew], vec![vec![0.5; 2]]).unwrap_err();
    assert!(matches!(e, BlockTriError::NotSymmetric { row: 3, col: 2, .. }), "{e}");
    assert!(e.to_string().ends_with("is 1e0 but (2, 3) is 0e0"), "{e}");
    let e = BlockTridiagonal::from_symmetric_blocks(vec![csr(2, 3, &[(0, 0, 1.0)])], vec![]).unwrap_err();
    assert!(matches!(e, BlockTriError::Shape(ShapeError::NotSquare { rows: 2, cols: 3 })), "{e}");
}

/// The graph Laplacian of a path in time times a path in space: singular (constants).
/// Frame factors whose first block (and every block of its pattern) is supernodal.
fn supernodal_frames(a: &BlockTridiagonal) -> FrameFactors {
    let symbolic = CholeskySymbolic::analyse(
        a.diagonal_block(0).symbolic(),
        &Ordering::NestedDissection,
        Factorisation::Supernodal,
    )
    .unwrap();
    FrameFactors::with_symbolic(a, &symbolic, &Ordering::NestedDissection).unwrap()
}

fn singular_laplacian(k: usize, n: usize) -> BlockTridiagonal {
    shifted_laplacian(k, n, 0.0)
}

/// The path-by-path Laplacian of [`singular_laplacian`] plus `shift` on the diagonal.
fn shifted_laplacian(k: usize, n: usize, shift: f64) -> BlockTridiagonal {
    let mut blocks = Vec::new();
    for b in 0..k {
        let temporal = if b == 0 || b + 1 == k { 1.0 } else { 2.0 };
        let mut t = Vec::new();
        for i in 0..n {
            let spatial = if i == 0 || i + 1 == n { 1.0 } else { 2.0 };
            t.push(Triplet::new(i, i, spatial + temporal + shift));
            if i + 1 < n {
                t.push(Triplet::new(i, i + 1, -1.0));
                t.push(Triplet::new(i + 1, i, -1.0));
            }
        }
        blocks.push(SparseColMat::try_new_from_triplets(n, n, &t).unwrap());
    }
    BlockTridiagonal::new(blocks, vec![vec![-1.0; n]; k - 1]).unwrap()
}

#[test]
fn a_singular_laplacian_is_refused_naming_the_block() {
    let a = singular_laplacian(5, 6);
    match Meurant::new(&a) {
        Err(BlockTriError::SingularBlock { block, which, .. }) => {
            assert_eq!((block, which), (4, "Lambda"), "the last forward pivot is the singular one");
        }
        other => panic!("expected a singular pivot error, got {other:?}"),
    }
    let msg = Meurant::new(&a).unwrap_err().to_string();
    assert!(msg.contains("singular") && msg.contains("block 4"), "{msg}");
}

#[test]
fn an_indefinite_matrix_is_refused_by_every_factorisation() {
    let mut a = singular_laplacian(3, 4);
    // Shift down: indefinite.
    let shifted: Vec<_> = (0..3)
        .map(|k| {
            let b = a.diagonal_block(k);
            let mut t = Vec::new();
            for j in 0..4 {
                for p in b.col_ptr()[j]..b.col_ptr()[j + 1] {
                    let i = b.row_idx()[p];
                    t.push(Triplet::new(i, j, b.val()[p] - if i == j { 1.0 } else { 0.0 }));
                }
            }
            SparseColMat::try_new_from_triplets(4, 4, &t).unwrap()
        })
        .collect();
    a = BlockTridiagonal::new(shifted, vec![vec![-1.0; 4]; 2]).unwrap();
    assert!(matches!(Meurant::new(&a), Err(BlockTriError::SingularBlock { .. })));
    assert!(matches!(
        DirectSolver::from_block_tridiagonal(&a, &Ordering::NestedDissection),
        Err(BlockTriError::NotPositiveDefinite { .. })
    ));
}

#[test]
fn structure_errors_name_the_entry() {
    let mut tri = sprs::TriMat::new((4, 4));
    for i in 0..4 {
        tri.add_triplet(i, i, 4.0);
    }
    tri.add_triplet(0, 3, -1.0);
    tri.add_triplet(3, 0, -1.0);
    let err = BlockTridiagonal::from_csr(tri.to_csr::<usize>().view(), 2).unwrap_err();
    assert!(matches!(err, BlockTriError::Structure { row: 0, col: 3, .. }), "{err}");
    let mut tri = sprs::TriMat::new((4, 4));
    for i in 0..4 {
        tri.add_triplet(i, i, 4.0);
    }
    tri.add_triplet(0, 1, -1.0);
    tri.add_triplet(1, 0, -2.0);
    let err = BlockTridiagonal::from_csr(tri.to_csr::<usize>().view(), 2).unwrap_err();
    assert!(matches!(err, BlockTriError::NotSymmetric { .. }), "{err}");
    let err = BlockTridiagonal::from_csr(tri.to_csr::<usize>().view(), 3).unwrap_err();
    assert_eq!(err, BlockTriError::Shape(ShapeError::BlockSize { dim: 4, block_size: 3 }));
    assert_eq!(err.to_string(), "dimension mismatch: dimension 4 is not a multiple of block size 3");
    // Sizes that disagree, each named with its numbers.
    let identity = |n: usize| {
        let t: Vec<Triplet<usize, usize, f64>> = (0..n).map(|i| Triplet::new(i, i, 4.0)).collect();
        SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
    };
    let shape = |r: Result<BlockTridiagonal, BlockTriError>| match r {
        Err(BlockTriError::Shape(e)) => e,
        other => panic!("not a shape error: {other:?}"),
    };
    assert_eq!(shape(BlockTridiagonal::new(vec![], vec![])), ShapeError::NoBlocks);
    assert_eq!(
        shape(BlockTridiagonal::new(vec![identity(2), identity(3)], vec![vec![0.0; 2]])),
        ShapeError::DiagonalBlock { block: 1, rows: 3, cols: 3, expected: 2 }
    );
    assert_eq!(
        shape(BlockTridiagonal::new(vec![identity(2), identity(2)], vec![])),
        ShapeError::OffDiagonalCount { diagonal: 2, got: 0 }
    );
    assert_eq!(
        shape(BlockTridiagonal::new(vec![identity(2), identity(2)], vec![vec![0.0; 3]])),
        ShapeError::OffDiagonalBlock { block: 0, len: 3, expected: 2 }
    );
    let a = BlockTridiagonal::new(vec![identity(2), identity(2)], vec![vec![-1.0; 2]]).unwrap();
    assert_eq!(shape(a.principal(1..3, &[0, 1])), ShapeError::BlockRange { start: 1, end: 3, blocks: 2 });
    assert_eq!(shape(a.principal(0..2, &[1, 0])), ShapeError::KeptUnknowns { block_size: 2 });
}

#[test]
fn pcg_warm_start_from_the_solution_takes_no_iteration() {
    let a = shifted_laplacian(4, 5, 1.0);
    let pcg = Pcg::new(a.clone(), BlockJacobi::new(&a).unwrap(), PcgOptions::default());
    let b = Mat::<f64>::from_fn(20, 2, |i, c| (i + c) as f64);
    let (x, cold) = pcg.solve_new(b.as_ref()).unwrap();
    assert!(cold.iterations > 1);
    let mut warm = x.clone();
    let info = pcg.solve(b.as_ref(), warm.as_mut()).unwrap();
    assert_eq!(info.iterations, 0);
    let tight = Pcg::new(
        a.clone(),
        IdentityPreconditioner,
        PcgOptions { tolerance: 1e-14, max_iterations: 2, reduction: None },
    );
    let e = tight.solve_new(b.as_ref()).unwrap_err();
    assert!(matches!(e, BlockTriError::NotConverged { iterations: 2, preconditioner: "identity", .. }), "{e}");
    assert!(e.to_string().contains("with the identity preconditioner"), "{e}");
    // The residual it reports is that of the iterate it leaves, against a dense product.
    let mut last = Mat::<f64>::zeros(20, 2);
    let Err(BlockTriError::NotConverged { residual, .. }) = tight.solve(b.as_ref(), last.as_mut()) else {
        panic!("two iterations cannot reach 1e-14")
    };
    let r = &b - a.to_dense() * &last;
    let worst = (0..2).map(|c| r.col(c).norm_l2() / b.col(c).norm_l2()).fold(0.0, f64::max);
    assert!((residual - worst).abs() <= 1e-12 * worst, "reported {residual:e}, actual {worst:e}");
}

#[test]
fn pcg_reads_right_hand_sides_and_iterates_of_any_layout() {
    let a = shifted_laplacian(5, 7, 0.5);
    let b = Mat::<f64>::from_fn(a.dim(), 3, |i, c| ((i * 5 + c * 3) % 7) as f64 - 3.0);
    let pcg = Pcg::new(a.clone(), BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap(), PcgOptions::default());
    let (x, _) = pcg.solve_new(b.as_ref()).unwrap();
    // The same columns with a row stride of 3 (a transposed copy): solved alike.
    let bt = b.transpose().to_owned();
    let (xt, _) = pcg.solve_new(bt.transpose()).unwrap();
    assert_eq!(x, xt);
    // And into an iterate with a row stride (solved in a copy), from a warm start: the
    // bits of a solve in place.
    let start = Mat::<f64>::from_fn(a.dim(), 3, |i, c| 0.01 * ((i + c) % 5) as f64);
    let mut in_place = start.clone();
    pcg.solve(b.as_ref(), in_place.as_mut()).unwrap();
    let mut rows = start.transpose().to_owned();
    pcg.solve(b.as_ref(), rows.as_mut().transpose_mut()).unwrap();
    assert_eq!(in_place, rows.transpose().to_owned());
    let r = &b - a.to_dense() * &x;
    assert!((0..3).all(|c| r.col(c).norm_l2() <= 1e-9 * b.col(c).norm_l2()));
}

#[test]
fn pcg_gives_the_same_bits_on_any_number_of_threads() {
    // 18,000 unknowns: the vector operations' sums span several parallel chunks.
    let a = shifted_laplacian(6, 3000, 1e-3);
    let b = Mat::<f64>::from_fn(a.dim(), 3, |i, c| ((i * 31 + c * 17) % 23) as f64 / 23.0 - 0.5);
    let solve = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let sgs = BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap();
            let plain = Pcg::new(a.clone(), sgs.clone(), PcgOptions::default()).solve_new(b.as_ref()).unwrap();
            let two = Pcg::new(a.clone(), TwoLevel::new(&a, sgs), PcgOptions::default()).solve_new(b.as_ref()).unwrap();
            [plain, two]
        })
    };
    for which in 0..2 {
        let solve = |threads: usize| solve(threads)[which].clone();
        let (x1, info1) = solve(1);
        assert!(info1.iterations > 1);
        for threads in [2, 3] {
            let (x, info) = solve(threads);
            assert_eq!(info.iterations, info1.iterations, "{threads} threads");
            for c in 0..x.ncols() {
                for i in 0..x.nrows() {
                    assert_eq!(x[(i, c)].to_bits(), x1[(i, c)].to_bits(), "row {i}, column {c}, {threads} threads");
                }
            }
        }
    }
}

/// PCG with sparse Cholesky behind it: where PCG finishes, its bits and no fallback;
/// where it runs out of iterations, the direct solution (against a dense solve), the
/// abandoned attempt's iterations and the fallback flagged; other errors as they are.
#[test]
fn pcg_or_direct_finishes_what_pcg_cannot() {
    let a = shifted_laplacian(6, 40, 1e-4);
    let b = Mat::<f64>::from_fn(a.dim(), 3, |i, c| ((i * 7 + c * 5) % 11) as f64 - 5.0);
    let pcg = |max_iterations: usize| {
        let pre = TwoLevel::new(&a, BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap());
        Pcg::new(a.clone(), pre, PcgOptions { tolerance: 1e-12, max_iterations, reduction: None })
    };
    let (alone, info) = pcg(500).solve_new(b.as_ref()).unwrap();
    assert!(info.iterations > 3 && !info.direct_fallback);
    let (backed, backed_info) = PcgOrDirect::new(pcg(500)).solve_new(b.as_ref()).unwrap();
    assert_eq!(backed_info, info);
    assert_eq!(backed, alone);
    // Three iterations are too few: PCG alone fails, the fallback solves.
    assert!(matches!(pcg(3).solve_new(b.as_ref()), Err(BlockTriError::NotConverged { iterations: 3, .. })));
    let fallback = PcgOrDirect::new(pcg(3));
    for _ in 0..2 {
        let (x, info) = fallback.solve_new(b.as_ref()).unwrap();
        assert!(info.direct_fallback && info.iterations == 3, "{info:?}");
        let dense = a.to_dense().llt(Side::Lower).unwrap().solve(&b);
        assert!(norm((&x - &dense).as_ref()) <= 1e-10 * norm(dense.as_ref()));
    }
    let wrong = Mat::<f64>::zeros(a.dim() + 1, 1);
    assert!(matches!(fallback.solve_new(wrong.as_ref()), Err(BlockTriError::Shape(_))));
}

/// Conjugate gradients add the two-level preconditioner's deferred shift as they form
/// each direction: the same iterations, and the same solution to rounding, as with the
/// preconditioner applied whole (`z` formed in a pass of its own), warm or cold.
#[test]
fn pcg_with_a_deferred_shift_iterates_as_with_the_whole_application() {
    /// The preconditioner without its deferred form.
    struct Whole<P>(P);
    impl<P: Preconditioner> Preconditioner for Whole<P> {
        fn apply(&self, r: MatRef<'_, f64>, z: MatMut<'_, f64>) {
            self.0.apply(r, z)
        }
        fn apply_and_dot(&self, r: MatRef<'_, f64>, z: MatMut<'_, f64>) -> Vec<f64> {
            self.0.apply_and_dot(r, z)
        }
    }
    let a = shifted_laplacian(7, 400, 1e-3);
    let b = Mat::<f64>::from_fn(a.dim(), 4, |i, c| ((i * 31 + c * 17) % 23) as f64 / 23.0 - 0.5);
    let two = || TwoLevel::new(&a, BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap());
    let options = PcgOptions { tolerance: 1e-11, max_iterations: 500, reduction: None };
    let (deferred, whole) = (Pcg::new(a.clone(), two(), options), Pcg::new(a.clone(), Whole(two()), options));
    for start in [Mat::<f64>::zeros(a.dim(), 4), Mat::<f64>::from_fn(a.dim(), 4, |i, c| ((i + c) % 5) as f64 * 0.1)] {
        let (mut x1, mut x2) = (start.clone(), start);
        let i1 = deferred.solve(b.as_ref(), x1.as_mut()).unwrap();
        let i2 = whole.solve(b.as_ref(), x2.as_mut()).unwrap();
        assert!(i1.iterations > 2);
        assert_eq!(i1.iterations, i2.iterations);
        assert!(i1.relative_residual.unwrap() <= 1e-11);
        let d = (&x1 - &x2).norm_l2() / x2.norm_l2();
        assert!(d < 1e-12, "{d:e}");
    }
}

/// A smoother whose finishing application leaves its blocks unfinished still gives the
/// two-level preconditioner its whole application: the blocks are finished afterwards.
#[test]
fn two_level_finishes_what_a_smoother_leaves_unfinished() {
    struct Unfinished(BlockGaussSeidel);
    impl Preconditioner for Unfinished {
        fn apply(&self, r: MatRef<'_, f64>, z: MatMut<'_, f64>) {
            self.0.apply(r, z)
        }
        fn apply_corrected_finishing(
            &self,
            r: MatRef<'_, f64>,
            block_size: usize,
            correction: &Correction<'_>,
            _: &Finish<'_>,
            z: MatMut<'_, f64>,
        ) -> Vec<Vec<f64>> {
            self.0.apply_corrected(r, block_size, correction, z);
            Vec::new()
        }
    }
    let a = shifted_laplacian(5, 6, 1e-2);
    let gs = BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap();
    let r = Mat::<f64>::from_fn(a.dim(), 3, |i, c| ((i * 5 + c * 3) % 7) as f64 - 3.0);
    let (mut z, mut expected) = (Mat::<f64>::zeros(a.dim(), 3), Mat::<f64>::zeros(a.dim(), 3));
    TwoLevel::new(&a, gs.clone()).apply(r.as_ref(), expected.as_mut());
    let unfinished = TwoLevel::new(&a, Unfinished(gs));
    unfinished.apply(r.as_ref(), z.as_mut());
    assert_eq!(z, expected);
    let (dots, shift) = unfinished.apply_deferring(r.as_ref(), z.as_mut());
    assert_eq!((dots.len(), shift.map(|s| s.shift.len())), (3, Some(5)));
}

#[test]
fn the_coarse_correction_removes_the_slow_temporal_modes() {
    // 32 frames, each the Laplacian of a complete graph of 6 vertices (every other
    // spatial eigenvalue 6) plus the temporal path's diagonal and 1e-4, coupled by -1:
    // nearly singular only on the frame-constant vectors, which block Gauss-Seidel
    // converges on slowly along the chain and the coarse level solves exactly.
    let (k, n) = (32, 6);
    let blocks = (0..k)
        .map(|b| {
            let temporal = if b == 0 || b + 1 == k { 1.0 } else { 2.0 };
            let t: Vec<_> = (0..n)
                .flat_map(|i| (0..n).map(move |j| (i, j)))
                .map(|(i, j)| Triplet::new(i, j, if i == j { (n - 1) as f64 + temporal + 1e-4 } else { -1.0 }))
                .collect();
            SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
        })
        .collect();
    let a = BlockTridiagonal::new(blocks, vec![vec![-1.0; n]; k - 1]).unwrap();
    let b = Mat::<f64>::from_fn(a.dim(), 2, |i, c| ((i * 13 + c * 5) % 17) as f64 / 17.0 - 0.5);
    let reference = a.to_dense().llt(Side::Lower).unwrap().solve(&b);
    let sgs = BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap();
    let two = TwoLevel::new(&a, sgs.clone());
    assert_eq!(two.name(), "two-level block Gauss-Seidel");
    let (x1, plain) = Pcg::new(a.clone(), sgs, PcgOptions::default()).solve_new(b.as_ref()).unwrap();
    let (x2, coarse) = Pcg::new(a.clone(), two, PcgOptions::default()).solve_new(b.as_ref()).unwrap();
    for x in [&x1, &x2] {
        assert!(norm((x - &reference).as_ref()) <= 1e-6 * norm(reference.as_ref()));
    }
    assert!(3 * coarse.iterations <= plain.iterations, "{} against {}", coarse.iterations, plain.iterations);
}

#[test]
fn two_level_reads_and_writes_any_layout() {
    let a = shifted_laplacian(5, 7, 0.1);
    let two = TwoLevel::new(&a, BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap());
    let r = Mat::<f64>::from_fn(a.dim(), 3, |i, c| ((i * 7 + c * 3) % 11) as f64 - 5.0);
    let mut z = Mat::<f64>::zeros(a.dim(), 3);
    two.apply(r.as_ref(), z.as_mut());
    // Row-major copies: neither operand has contiguous columns.
    let r_rows = Mat::<f64>::from_fn(3, a.dim(), |c, i| r[(i, c)]);
    let mut z_rows = Mat::<f64>::zeros(3, a.dim());
    two.apply(r_rows.transpose(), z_rows.as_mut().transpose_mut());
    for c in 0..3 {
        for i in 0..a.dim() {
            assert_eq!(z_rows[(c, i)].to_bits(), z[(i, c)].to_bits());
        }
    }
}

#[test]
fn two_level_leaves_out_a_coarse_matrix_that_is_not_positive_definite() {
    // Blocks summing to a negative number: E is not positive definite, so the
    // preconditioner is the smoother alone.
    let block =
        SparseColMat::try_new_from_triplets(2, 2, &[Triplet::new(0, 0, -1.0), Triplet::new(1, 1, -1.0)]).unwrap();
    let a = BlockTridiagonal::new(vec![block.clone(), block], vec![vec![0.0; 2]]).unwrap();
    let two = TwoLevel::new(&a, IdentityPreconditioner);
    assert!(!two.has_coarse());
    assert_eq!(two.name(), "identity");
    let r = Mat::<f64>::from_fn(4, 1, |i, _| i as f64 + 1.0);
    let mut z = Mat::<f64>::zeros(4, 1);
    two.apply(r.as_ref(), z.as_mut());
    assert_eq!(z, r);
}

/// A preconditioner that returns `factor * r`, or NaN from the second call on.
struct Scaled {
    factor: f64,
    nan_after_first: bool,
    calls: std::sync::atomic::AtomicUsize,
}

impl Preconditioner for Scaled {
    fn apply(&self, r: MatRef<'_, f64>, mut z: MatMut<'_, f64>) {
        let call = self.calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let f = if self.nan_after_first && call > 0 { f64::NAN } else { self.factor };
        z.copy_from(r);
        for c in 0..z.ncols() {
            for i in 0..z.nrows() {
                z[(i, c)] *= f;
            }
        }
    }

    fn name(&self) -> &'static str {
        "scaled"
    }
}

#[test]
fn a_preconditioner_that_breaks_down_is_an_error_naming_it_never_a_nan() {
    let reg = shifted_laplacian(4, 6, 1.0);
    let b = Mat::<f64>::from_fn(24, 2, |i, c| 1.0 + (i * (c + 1)) as f64);
    for (factor, nan, cause) in
        [(-1.0, false, BreakdownCause::PreconditionerIndefinite), (1.0, true, BreakdownCause::PreconditionerNotFinite)]
    {
        let pre = Scaled { factor, nan_after_first: nan, calls: 0.into() };
        let pcg = Pcg::new(reg.clone(), pre, PcgOptions::default());
        let mut x = Mat::<f64>::zeros(24, 2);
        let e = pcg.solve(b.as_ref(), x.as_mut()).unwrap_err();
        match &e {
            BlockTriError::Breakdown { preconditioner, cause: c, residual, .. } => {
                assert_eq!((*preconditioner, *c), ("scaled", cause));
                assert!(residual.is_finite() && *residual > 1e-10, "{e}");
            }
            other => panic!("{other}"),
        }
        assert!(e.to_string().contains("scaled preconditioner"), "{e}");
        assert!((0..24).all(|i| x[(i, 0)].is_finite() && x[(i, 1)].is_finite()), "a non-finite iterate returned");
    }
}

/// A grid Laplacian of `w x h x d` points in every one of `k` frames (plus 2 on the
/// diagonal), the frames coupled by -0.5.
fn grid_frames(k: usize, w: usize, h: usize, d: usize) -> BlockTridiagonal {
    let n = w * h * d;
    let mut t = Vec::new();
    let mut degree = vec![0.0; n];
    let mut edge = |a: usize, b: usize| {
        t.push(Triplet::new(a, b, -1.0));
        t.push(Triplet::new(b, a, -1.0));
        degree[a] += 1.0;
        degree[b] += 1.0;
    };
    for z in 0..d {
        for y in 0..h {
            for x in 0..w {
                let p = (z * h + y) * w + x;
                if x + 1 < w {
                    edge(p, p + 1);
                }
                if y + 1 < h {
                    edge(p, p + w);
                }
                if z + 1 < d {
                    edge(p, p + w * h);
                }
            }
        }
    }
    for (i, deg) in degree.iter().enumerate() {
        t.push(Triplet::new(i, i, deg + 2.0));
    }
    let block = SparseColMat::try_new_from_triplets(n, n, &t).unwrap();
    BlockTridiagonal::new(vec![block; k], vec![vec![-0.5; n]; k - 1]).unwrap()
}

#[test]
fn least_fill_frame_factors_are_those_of_the_chosen_ordering() {
    // FrameFactors::new factorises frames in AMD's order while METIS runs; whichever
    // ordering fills less, the preconditioner must be bit for bit the one built from
    // that ordering's analysis alone. Patterns where each ordering wins.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let mut winners = Vec::new();
    for (w, h, d) in [(70, 70, 1), (16, 16, 16)] {
        let a = grid_frames(7, w, h, d);
        let pattern = a.diagonal_block(0).symbolic();
        let nnz = |o: &Ordering| CholeskySymbolic::analyse(pattern, o, Factorisation::Auto).unwrap().factor_nnz();
        winners.push(nnz(&Ordering::Amd) < nnz(&Ordering::NestedDissection));
        let chosen = CholeskySymbolic::analyse(pattern, &Ordering::LeastFill, Factorisation::Auto).unwrap();
        let r = Mat::<f64>::from_fn(a.dim(), 4, |i, c| ((i * 31 + c * 17) % 23) as f64 / 23.0 - 0.5);
        let apply = |frames: FrameFactors| {
            let mut z = Mat::<f64>::zeros(a.dim(), 4);
            BlockJacobi::from_factors(frames).apply(r.as_ref(), z.as_mut());
            z
        };
        let got = apply(pool.install(|| FrameFactors::new(&a).unwrap()));
        let expected = apply(FrameFactors::with_symbolic(&a, &chosen, &Ordering::LeastFill).unwrap());
        for c in 0..4 {
            for i in 0..a.dim() {
                assert_eq!(got[(i, c)].to_bits(), expected[(i, c)].to_bits(), "{w} x {h} x {d}: row {i}, column {c}");
            }
        }
    }
    assert!(winners.contains(&true) && winners.contains(&false), "AMD wins: {winners:?}");
}

/// A frame smoother corrects its input block by block as it reads it: the same bits as
/// the default, which applies it to `r - c` formed in a copy (and so does a correction
/// by blocks of another size).
#[test]
fn frame_smoothers_correct_their_input_as_the_default_does() {
    let a = shifted_laplacian(5, 7, 0.5);
    let n = a.block_size();
    let r = Mat::<f64>::from_fn(a.dim(), 3, |i, c| ((i * 5 + c * 3) % 7) as f64 - 3.0);
    let correction = |k: usize, c: usize, r_k: &[f64], out: &mut [f64]| {
        for (i, (v, r)) in out.iter_mut().zip(r_k).enumerate() {
            *v = r - (0.25 * (k + 1) as f64 + 0.125 * c as f64 - 0.01 * i as f64);
        }
    };
    /// The preconditioner's default, whatever it overrides.
    struct Default<'a, P: ?Sized>(&'a P);
    impl<P: Preconditioner + ?Sized> Preconditioner for Default<'_, P> {
        fn apply(&self, r: MatRef<'_, f64>, z: MatMut<'_, f64>) {
            self.0.apply(r, z)
        }
    }
    let smoothers: Vec<(&str, Box<dyn Preconditioner>)> = vec![
        ("red-black", Box::new(BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap())),
        ("natural", Box::new(BlockGaussSeidel::new(&a, SweepOrder::Natural).unwrap())),
        ("jacobi", Box::new(BlockJacobi::new(&a).unwrap())),
    ];
    for (name, m) in &smoothers {
        for block_size in [n, 2 * n] {
            let mut fused = Mat::<f64>::zeros(a.dim(), 3);
            m.apply_corrected(r.as_ref(), block_size, &correction, fused.as_mut());
            let mut copied = Mat::<f64>::zeros(a.dim(), 3);
            Default(m.as_ref()).apply_corrected(r.as_ref(), block_size, &correction, copied.as_mut());
            assert_eq!(fused, copied, "{name}, blocks of {block_size}");
            assert!(fused.col(0).norm_l2() > 0.0);
        }
    }
}

/// Red-black block symmetric Gauss-Seidel is `M^-1 r` for
/// `M = (D + L) D^-1 (D + L^T)`, `D` the diagonal blocks and `L` the couplings of the odd
/// blocks to the even ones (the even blocks first, then the odd: the order of its three
/// phases), formed densely; for every chain length up to 25 blocks and 1 to 4 threads
/// (the sweep splits the chain into one run of blocks per thread), with the same bits
/// on any number of threads.
#[test]
fn red_black_gauss_seidel_is_the_dense_symmetric_sweep() {
    let n = 4;
    for k in 1..=25 {
        let mut blocks = Vec::new();
        for b in 0..k {
            let mut t = Vec::new();
            for i in 0..n {
                t.push(Triplet::new(i, i, 4.0 + 0.3 * ((b * 7 + i * 3) % 5) as f64));
                if i + 1 < n {
                    let v = -0.5 - 0.1 * ((b + i) % 3) as f64;
                    t.push(Triplet::new(i, i + 1, v));
                    t.push(Triplet::new(i + 1, i, v));
                }
            }
            blocks.push(SparseColMat::try_new_from_triplets(n, n, &t).unwrap());
        }
        let couplings = (0..k - 1).map(|b| (0..n).map(|i| -0.4 - 0.13 * ((b * 5 + i) % 4) as f64).collect()).collect();
        let a = BlockTridiagonal::new(blocks, couplings).unwrap();
        let dense = a.to_dense();
        let dim = a.dim();
        let (block, odd) = (|i: usize| i / n, |i: usize| (i / n) % 2 == 1);
        let d = Mat::<f64>::from_fn(dim, dim, |i, j| if block(i) == block(j) { dense[(i, j)] } else { 0.0 });
        let l = Mat::<f64>::from_fn(dim, dim, |i, j| if odd(i) && !odd(j) { dense[(i, j)] } else { 0.0 });
        let m = (&d + &l) * dense_inverse(&d) * (&d + l.transpose());
        let r = Mat::<f64>::from_fn(dim, 3, |i, c| ((i * 7 + c * 5) % 11) as f64 - 5.0);
        let expected = dense_inverse(&m) * &r;
        let apply = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let gs = BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap();
                let mut z = Mat::<f64>::zeros(dim, 3);
                gs.apply(r.as_ref(), z.as_mut());
                z
            })
        };
        let z1 = apply(1);
        // The frame factors are single precision: the blocks' inverses to about 1e-7.
        let err = norm((&z1 - &expected).as_ref()) / norm(expected.as_ref());
        assert!(err <= 1e-6, "{k} blocks: relative error {err:e}");
        for threads in 2..=4 {
            let z = apply(threads);
            for c in 0..3 {
                for i in 0..dim {
                    assert_eq!(z[(i, c)].to_bits(), z1[(i, c)].to_bits(), "{k} blocks, {threads} threads, row {i}");
                }
            }
        }
    }
}
