//! Where Meurant's dense path stops paying off: set-up plus one 4-column solve, against
//! faer's sparse Cholesky (nested dissection), on the model problem (a side x side grid
//! per frame, 19 frames) for growing n.
//!
//! `cargo run --release -p spacetime-blocktri --example meurant_crossover`

use faer::Mat;
use spacetime_blocktri::model::grid_in_time;
use spacetime_blocktri::*;
use std::time::Instant;

fn main() {
    println!("| n per block | Meurant set-up + solve | one inverse block (0, 18) | sparse Cholesky analyse + factorise + solve |");
    println!("|---|---|---|---|");
    for side in [4, 8, 12, 16, 24, 32] {
        let a = grid_in_time(side, 19, 1.0, 1e-3).unwrap();
        let b = Mat::<f64>::from_fn(a.dim(), 4, |i, c| ((i * 31 + c * 17) % 23) as f64 / 23.0 - 0.5);
        let t = Instant::now();
        let m = Meurant::new(&a).unwrap();
        let _ = m.solve_new(b.as_ref()).unwrap();
        let meurant = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let _ = m.inverse_block(0, 18).unwrap();
        let block = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let d = DirectSolver::from_block_tridiagonal(&a, &Ordering::NestedDissection).unwrap();
        let _ = d.solve_new(b.as_ref()).unwrap();
        let direct = t.elapsed().as_secs_f64();
        println!("| {} | {:.4} s | {:.4} s | {:.4} s |", side * side, meurant, block, direct);
    }
}
