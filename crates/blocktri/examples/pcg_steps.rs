//! Times conjugate-gradient steps with the two-level preconditioner (red-black block
//! Gauss-Seidel under the block-constant coarse level) on the model problem
//! [`grid_in_time`], at the sizes given:
//!
//! ```text
//! cargo run --release -p spacetime-blocktri --example pcg_steps -- [SIDE K]... [--steps S] [--repeat R]
//! ```
//!
//! Default: `101 19` (193,819 unknowns, about the paper-size edit's) and `202 48`
//! (1,958,592, about the 2 M vertex-frame edit's). Each case runs `R` solves (default
//! 7) of four right-hand sides for exactly `S` steps (default 10) and prints one JSON
//! line: the fastest and the median solve per step and per step and unknown. The
//! fastest is the figure to compare builds by on a noisy machine (noise only adds).

use faer::Mat;
use spacetime_blocktri::model::grid_in_time;
use spacetime_blocktri::{BlockGaussSeidel, Pcg, PcgOptions, Solver, SweepOrder, TwoLevel};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |name: &str, default: usize| -> Result<usize, Box<dyn std::error::Error>> {
        match args.iter().position(|a| a == name) {
            Some(i) => Ok(args.get(i + 1).ok_or(format!("{name} N"))?.parse()?),
            None => Ok(default),
        }
    };
    let (steps, repeat) = (flag("--steps", 10)?, flag("--repeat", 7)?.max(1));
    let sizes: Vec<usize> =
        args.iter().take_while(|a| !a.starts_with("--")).map(|a| a.parse()).collect::<Result<_, _>>()?;
    let cases: Vec<(usize, usize)> =
        if sizes.is_empty() { vec![(101, 19), (202, 48)] } else { sizes.chunks(2).map(|c| (c[0], c[1])).collect() };
    for (side, frames) in cases {
        let a = grid_in_time(side, frames, 1.0, 1e-3)?;
        let n = a.dim();
        let pre = TwoLevel::new(&a, BlockGaussSeidel::new(&a, SweepOrder::RedBlack)?);
        let options = PcgOptions { tolerance: 1e-300, max_iterations: steps, reduction: None };
        let pcg = Pcg::new(a, pre, options);
        let b = Mat::<f64>::from_fn(n, 4, |i, j| ((i * 13 + j * 7) % 17) as f64 - 8.0);
        let mut x = Mat::<f64>::zeros(n, 4);
        let mut times = Vec::with_capacity(repeat);
        for _ in 0..repeat {
            x.fill(0.0);
            let t = Instant::now();
            let _ = pcg.solve(b.as_ref(), x.as_mut()); // stops at the step limit
            times.push(t.elapsed().as_secs_f64() / steps as f64);
        }
        times.sort_by(f64::total_cmp);
        let (fastest, median) = (times[0], times[times.len() / 2]);
        println!(
            "{{\"side\": {side}, \"frames\": {frames}, \"unknowns\": {n}, \"steps\": {steps}, \"repeat\": {repeat}, \
             \"fastest_step_s\": {fastest:.6}, \"median_step_s\": {median:.6}, \"fastest_ns_per_unknown\": {:.2}, \
             \"median_ns_per_unknown\": {:.2}, \"x_sum\": {:e}}}",
            fastest * 1e9 / n as f64,
            median * 1e9 / n as f64,
            x.col(0).iter().sum::<f64>(),
        );
    }
    Ok(())
}
