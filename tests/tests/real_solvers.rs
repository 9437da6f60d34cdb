//! The stiffness of real sequences with constraints solves to a relative residual below
//! 1e-10 with every solver of spacetime-blocktri. Skipped where ../shared/data is absent.

use spacetime_blocktri::faer::Mat;
use spacetime_blocktri::*;
use spacetime_dec::SpacetimeOperator;
use spacetime_geometry::{Metric, Sequence};
use spacetime_io::{read_sequence, ReadOptions, SequenceSource};
use std::path::PathBuf;

fn sequence(name: &str, frames: std::ops::Range<usize>) -> Option<Sequence> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/sequences").join(name);
    if !d.is_dir() {
        eprintln!("skipped: {} is absent", d.display());
        return None;
    }
    let s = read_sequence(&SequenceSource::Directory(d), &ReadOptions::default()).unwrap().sequence;
    let positions = frames.map(|k| s.frame(k).to_vec()).collect();
    Some(Sequence::new(s.surface().clone(), positions).unwrap())
}

fn residual(a: &BlockTridiagonal, x: &Mat<f64>, b: &Mat<f64>) -> f64 {
    let mut ax = Mat::zeros(b.nrows(), b.ncols());
    a.apply(x.as_ref(), ax.as_mut());
    (0..b.ncols()).map(|c| (ax.col(c) - b.col(c)).norm_l2() / b.col(c).norm_l2()).fold(0.0, f64::max)
}

/// W with its first and last frames eliminated (hard) and W + lambda I on them (soft).
fn systems(seq: &Sequence, alpha_relative: f64) -> [(String, BlockTridiagonal); 2] {
    let op = SpacetimeOperator::new(seq, Metric::relative(alpha_relative, seq).unwrap()).unwrap();
    let v = seq.n_vertices();
    let k = seq.n_frames();
    let w = op.stiffness();
    let full = BlockTridiagonal::from_csr(w.view(), v).unwrap();
    let hard = full.principal(1..k - 1, &(0..v).collect::<Vec<_>>()).unwrap();
    let mean_diag = (0..w.rows()).map(|i| *w.get(i, i).unwrap()).sum::<f64>() / w.rows() as f64;
    let mut tri = sprs::TriMat::new((w.rows(), w.cols()));
    for i in (0..v).chain((k - 1) * v..k * v) {
        tri.add_triplet(i, i, 100.0 * mean_diag);
    }
    let soft_matrix = w + &tri.to_csr::<usize>();
    let soft = BlockTridiagonal::from_csr(soft_matrix.view(), v).unwrap();
    [("hard".into(), hard), ("soft".into(), soft)]
}

fn check_all(name: &str, seq: &Sequence, alpha_relative: f64, with_meurant: bool) {
    let t = std::time::Instant::now();
    let systems = systems(seq, alpha_relative);
    eprintln!("{name}: systems in {:.2?}", t.elapsed());
    for (mode, a) in systems {
        let b = Mat::<f64>::from_fn(a.dim(), 4, |i, c| ((i * 31 + c * 17) % 23) as f64 / 23.0 - 0.5);
        let options = PcgOptions { tolerance: 1e-11, max_iterations: 2000, reduction: None };
        type Build<'a> = Box<dyn Fn() -> Box<dyn Solver> + 'a>;
        let mut solvers: Vec<(&str, Build)> = vec![
            (
                "cholesky-nd",
                Box::new(|| Box::new(DirectSolver::from_block_tridiagonal(&a, &Ordering::NestedDissection).unwrap())),
            ),
            ("pcg-jacobi", Box::new(|| Box::new(Pcg::new(a.clone(), BlockJacobi::new(&a).unwrap(), options)))),
            (
                "pcg-sgs",
                Box::new(|| {
                    Box::new(Pcg::new(a.clone(), BlockGaussSeidel::new(&a, SweepOrder::RedBlack).unwrap(), options))
                }),
            ),
            (
                "pcg-fastdiag",
                Box::new(|| Box::new(Pcg::new(a.clone(), FastDiagonalisation::approximating(&a).unwrap(), options))),
            ),
        ];
        if with_meurant {
            solvers.push(("meurant", Box::new(|| Box::new(Meurant::new(&a).unwrap()))));
        }
        for (solver, build) in &solvers {
            let t = std::time::Instant::now();
            let s = build();
            let setup = t.elapsed();
            let (x, info) = s.solve_new(b.as_ref()).unwrap_or_else(|e| panic!("{name} {mode} {solver}: {e}"));
            let solve = t.elapsed() - setup;
            let r = residual(&a, &x, &b);
            eprintln!(
                "{name} {mode} {solver}: set-up {setup:.2?}, solve {solve:.2?}, {} iterations, residual {r:.2e}",
                info.iterations
            );
            assert!(r < 1e-10, "{name} {mode} {solver}: residual {r:e}");
        }
    }
}

#[test]
fn horse_gallop_window_solves_with_every_solver() {
    // Frames 1-9: Meurant's dense O(K V^3) path is left out at V = 8,431.
    let Some(seq) = sequence("horse-gallop", 0..9) else { return };
    check_all("horse-gallop[0..9]", &seq, 1.0, false);
}

#[test]
fn pcow_60_solves_with_every_solver() {
    let Some(seq) = sequence("pcow-60", 0..60) else { return };
    check_all("pcow-60", &seq, 1.0, false);
    // Meurant (dense 2,904 x 2,904 pivots) on a 6-frame window.
    let Some(window) = sequence("pcow-60", 0..6) else { return };
    check_all("pcow-60[0..6]", &window, 1.0, true);
}
