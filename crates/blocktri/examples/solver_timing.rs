//! Times every solver of this crate on a block-tridiagonal Matrix Market file, the
//! first and last blocks softly constrained (`+ lambda I`, lambda = 100 x the mean
//! diagonal, as the CHOLMOD runs of docs/solvers.md) or eliminated (`--hard`):
//!
//! ```text
//! cargo run --release -p spacetime-blocktri --example solver_timing -- W.mtx --blocks K [--hard] [--json out.json]
//! ```
//!
//! Prints, per path: set-up (analyse + factorise, or the preconditioner's
//! factorisations), one 4-column solve to a relative residual of 1e-10, nnz(L), and the
//! residual reached. `cargo xtask peers` runs it beside CHOLMOD on the same files.
//! nnz(L) counts the lower trapezoid of each supernode, as CHOLMOD's `L` does
//! (`CholeskySymbolic::factor_nnz`). `--perm FILE` also times faer with a given
//! permutation (CHOLMOD's, say), separating the ordering from the numeric speed.

use anyhow::{Context, Result};
use faer::Mat;
use spacetime_blocktri::*;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .context("usage: solver_timing W.mtx --blocks K [--hard] [--json out.json] [--repeat R] [--perm FILE]")?;
    let value = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).cloned();
    let k: usize = value("--blocks").context("--blocks K")?.parse()?;
    let repeat: usize = value("--repeat").map_or(Ok(3), |s| s.parse())?;
    let hard = args.iter().any(|a| a == "--hard");
    let tri: sprs::TriMat<f64> = sprs::io::read_matrix_market(path).with_context(|| path.clone())?;
    let w: sprs::CsMat<f64> = tri.to_csr();
    let n = w.rows() / k;
    let full = BlockTridiagonal::from_csr(w.view(), n)?;
    let a = if hard {
        full.principal(1..k - 1, &(0..n).collect::<Vec<_>>())?
    } else {
        let mean = (0..w.rows()).map(|i| w.get(i, i).copied().unwrap_or(0.0)).sum::<f64>() / w.rows() as f64;
        let mut t = sprs::TriMat::new((w.rows(), w.cols()));
        for i in (0..n).chain((k - 1) * n..k * n) {
            t.add_triplet(i, i, 100.0 * mean);
        }
        BlockTridiagonal::from_csr((&w + &t.to_csr::<usize>()).view(), n)?
    };
    let b = Mat::<f64>::from_fn(a.dim(), 4, |i, c| ((i * 31 + c * 17) % 23) as f64 / 23.0 - 0.5);
    let residual = |x: &Mat<f64>| {
        let mut ax = Mat::zeros(b.nrows(), 4);
        a.apply(x.as_ref(), ax.as_mut());
        (0..4).map(|c| (ax.col(c) - b.col(c)).norm_l2() / b.col(c).norm_l2()).fold(0.0, f64::max)
    };
    let threads = rayon::current_num_threads();
    let mut rows = Vec::new();
    let sparse = a.to_sparse();
    let mut orderings = vec![("faer-nd", Ordering::NestedDissection), ("faer-amd", Ordering::Amd)];
    // `--direct-only nd`: the nested-dissection factorisation alone (AMD's takes minutes);
    // `--direct-only none`: the iterative paths alone.
    match value("--direct-only").as_deref() {
        Some("nd") => orderings.truncate(1),
        Some("none") => orderings.clear(),
        _ => {}
    }
    // `--perm FILE`: a permutation (one index per line, `perm[new] = old`, as CHOLMOD's
    // `P()`), to time faer's numeric factorisation apart from the ordering.
    if let Some(file) = value("--perm") {
        let text = std::fs::read_to_string(&file).with_context(|| file.clone())?;
        let perm = text.split_whitespace().map(str::parse).collect::<Result<Vec<usize>, _>>()?;
        orderings.push(("faer-given-perm", Ordering::Custom(perm)));
    }
    for (name, ordering) in orderings {
        let (mut an, mut fa, mut so) = (vec![], vec![], vec![]);
        let mut info = (0, 0.0);
        for _ in 0..repeat {
            let t = Instant::now();
            let symbolic = CholeskySymbolic::analyse(sparse.symbolic(), &ordering, Factorisation::Supernodal)?;
            an.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let factor = symbolic.factorise(sparse.as_ref())?;
            fa.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let mut x = b.clone();
            factor.solve_in_place(x.as_mut());
            so.push(t.elapsed().as_secs_f64());
            info = (symbolic.factor_nnz(), residual(&x));
        }
        println!(
            "{name:<14} analyse {:7.3} s  factorise {:7.3} s  solve(4) {:6.3} s  nnz(L) {:>11}  residual {:.1e}",
            median(an.clone()),
            median(fa.clone()),
            median(so.clone()),
            info.0,
            info.1
        );
        rows.push(format!(
            r#"{{"solver":"{name}","threads":{threads},"analyse_s":{},"factorise_s":{},"solve4_s":{},"nnz_l":{},"residual":{}}}"#,
            median(an),
            median(fa),
            median(so),
            info.0,
            info.1
        ));
    }
    let options = PcgOptions { tolerance: 1e-10, max_iterations: 1000, reduction: None };
    // Each path is handed its own copy of the matrix (made before the clock starts):
    // set-up is what an application that owns the matrix pays.
    type Build = Box<dyn Fn(BlockTridiagonal) -> Result<Box<dyn Solver>>>;
    let paths: Vec<(&str, Build)> = vec![
        (
            "pcg-sgs",
            Box::new(move |m| {
                let sgs = BlockGaussSeidel::new(&m, SweepOrder::RedBlack)?;
                Ok(Box::new(Pcg::new(m, sgs, options)))
            }),
        ),
        (
            "pcg-sgs-2level",
            Box::new(move |m| {
                let sgs = BlockGaussSeidel::new(&m, SweepOrder::RedBlack)?;
                let two = TwoLevel::new(&m, sgs);
                Ok(Box::new(Pcg::new(m, two, options)))
            }),
        ),
        (
            "pcg-jacobi",
            Box::new(move |m| {
                let jacobi = BlockJacobi::new(&m)?;
                Ok(Box::new(Pcg::new(m, jacobi, options)))
            }),
        ),
        (
            "pcg-fastdiag",
            Box::new(move |m| {
                let fd = FastDiagonalisation::approximating(&m)?;
                Ok(Box::new(Pcg::new(m, fd, options)))
            }),
        ),
    ];
    // `--paths a,b`: only the named iterative paths.
    let chosen = value("--paths");
    for (name, build) in paths {
        if chosen.as_deref().is_some_and(|list| !list.split(',').any(|p| p == name)) {
            continue;
        }
        let (mut setup, mut solve) = (vec![], vec![]);
        let mut info = (0, 0.0);
        let mut failure = None;
        for _ in 0..repeat {
            let owned = a.clone();
            let t = Instant::now();
            let s = build(owned)?;
            setup.push(t.elapsed().as_secs_f64());
            let t = Instant::now();
            match s.solve_new(b.as_ref()) {
                Ok((x, i)) => info = (i.iterations, residual(&x)),
                Err(e) => failure = Some(e.to_string()),
            }
            solve.push(t.elapsed().as_secs_f64());
        }
        let (su, sv) = (median(setup), median(solve));
        if let Some(e) = failure {
            println!("{name:<14} set-up  {su:7.3} s  failed after {sv:.3} s: {e}");
            rows.push(format!(
                r#"{{"solver":"{name}","threads":{threads},"setup_s":{su},"error":"{}"}}"#,
                e.replace('"', "'")
            ));
            continue;
        }
        println!(
            "{name:<14} set-up  {su:7.3} s  solve(4)  {sv:7.3} s  total {:7.3} s  {} iterations  residual {:.1e}",
            su + sv,
            info.0,
            info.1
        );
        rows.push(format!(
            r#"{{"solver":"{name}","threads":{threads},"setup_s":{su},"solve4_s":{sv},"iterations":{},"residual":{}}}"#,
            info.0, info.1
        ));
    }
    if let Some(out) = value("--json") {
        std::fs::write(&out, format!("[{}]\n", rows.join(",\n")))?;
    }
    Ok(())
}
