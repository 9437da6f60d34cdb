//! The 4D edit at the paper's size, with the structure-exploiting solver and with the
//! direct one, in one run (release, all threads rayon gives):
//! `cargo run --release -p spacetime-arap --example paper_size_edit [-- pcg|direct]`.
//!
//! `fixtures::breathing_ellipsoid(19)` (19 x 10,242), the whole mesh as ROI, key frame 9:
//! the vertices within 0.3 of `(1.6, 0, 0)` moved by `(0.3, 0.2, 0)`, those within 0.3 of
//! `(-1.6, 0, 0)` held, alpha 1, hard constraints, window ends anchored
//! (`paper_size_edit.json`, also the edit of the `editing` bench). Prints one JSON
//! object per solver, for the run of median total time out of 3 (and the fastest total):
//! the phase times of the report, the iterations, the mean time per iteration and the
//! conjugate-gradient steps.

use spacetime_arap::edit::SolverChoice;
use spacetime_arap::{quiet, run_edit, EditFile, ResolvedEdit};
use spacetime_geometry::fixtures;
use std::time::Instant;

/// Runs per solver; the median is reported.
const RUNS: usize = 3;

const EDIT: &str = include_str!("paper_size_edit.json");

fn main() {
    let seq = fixtures::breathing_ellipsoid(19);
    let only = std::env::args().nth(1);
    let solvers = [("pcg", SolverChoice::Pcg), ("direct", SolverChoice::Direct)];
    for (_, solver) in solvers.into_iter().filter(|s| only.as_deref().map_or(true, |o| o == s.0)) {
        let mut file = EditFile::from_json(EDIT).expect("valid edit file");
        file.solver = solver;
        let edit = ResolvedEdit::resolve(file, seq.n_frames(), |k| seq.frame(k).to_vec()).expect("valid edit");
        // The run of median total time out of RUNS (this machine is noisy).
        let mut runs: Vec<(f64, _)> = (0..RUNS)
            .map(|_| {
                let t = Instant::now();
                let out = run_edit(&seq, &edit, &mut quiet).expect("the edit runs");
                (t.elapsed().as_secs_f64(), out)
            })
            .collect();
        runs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (total, out) = &runs[RUNS / 2];
        let r = &out.report;
        let tm = r.timings;
        println!(
            "{{\"solver\": \"{}\", \"frames\": {}, \"vertices\": {}, \"threads\": {}, \"runs\": {RUNS}, \"total_s\": {total:.3}, \"fastest_s\": {:.3}, \"operator_s\": {:.3}, \"factorize_s\": {:.3}, \"iterate_s\": {:.3}, \"keyframe_s\": {:.3}, \"local_s\": {:.3}, \"global_s\": {:.3}, \"iterations\": {}, \"per_iteration_s\": {:.3}, \"cg_steps\": {}, \"converged\": {}, \"energy\": {:.9e}}}",
            r.solver,
            seq.n_frames(),
            seq.n_vertices(),
            rayon::current_num_threads(),
            runs[0].0,
            tm.operator,
            tm.factorize,
            tm.iterate,
            tm.keyframe,
            tm.local,
            tm.global,
            r.iterations,
            (tm.local + tm.global) / (r.iterations + 1) as f64,
            r.linear_iterations.iter().sum::<usize>(),
            r.converged,
            r.energy.last().copied().unwrap_or(f64::NAN),
        );
    }
}
