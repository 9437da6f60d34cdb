//! Cost per iteration against size: the paper-size edit (`paper_size_edit.json`) on
//! `fixtures::breathing_ellipsoid_subdivided(s, K)`, the key frame in the middle:
//!
//! ```text
//! cargo run --release -p spacetime-arap --example scaling -- [S K]...
//! ```
//!
//! Default: `5 19` (the paper's 194,598 vertex-frames) and `6 48` (1,966,176). Prints one
//! JSON object per case: the phase times, iterations, conjugate-gradient steps, the time
//! per iteration (and its local and global parts) and per CG step, the global step's
//! unknowns (the vertex-frames not held: the key frame and the window's two ends are,
//! so 16 of 19 frames and 45 of 48), and the process's peak resident memory so far
//! (Linux `VmHWM`; run one case per process for a clean figure).

use spacetime_arap::{run_edit, EditFile, ResolvedEdit};
use spacetime_geometry::fixtures;
use std::time::Instant;

fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    Some(line.split_whitespace().nth(1)?.parse::<f64>().ok()? / 1024.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse()).collect::<Result<_, _>>()?;
    let cases: Vec<(usize, usize)> =
        if args.is_empty() { vec![(5, 19), (6, 48)] } else { args.chunks(2).map(|c| (c[0], c[1])).collect() };
    for (subdivisions, frames) in cases {
        let seq = fixtures::breathing_ellipsoid_subdivided(subdivisions, frames);
        let mut file = EditFile::from_json(include_str!("paper_size_edit.json"))?;
        file.keyframe = frames / 2;
        let edit = ResolvedEdit::resolve(file, seq.n_frames(), |k| seq.frame(k).to_vec())?;
        let t = Instant::now();
        let out = run_edit(&seq, &edit, &mut |_, _| {})?;
        let total = t.elapsed().as_secs_f64();
        let r = &out.report;
        let tm = r.timings;
        let cg: usize = r.linear_iterations.iter().sum();
        println!(
            "{}",
            serde_json::json!({
                "frames": frames, "vertices": seq.n_vertices(), "vertex_frames": frames * seq.n_vertices(),
                "total_s": total, "operator_s": tm.operator, "factorize_s": tm.factorize, "local_s": tm.local,
                "global_s": tm.global, "iterations": r.iterations, "cg_steps": cg,
                "per_iteration_s": (tm.local + tm.global) / (r.iterations + 1) as f64,
                "local_per_iteration_s": tm.local / (r.iterations + 1) as f64,
                "global_per_iteration_s": tm.global / (r.iterations + 1) as f64, "unknowns": r.unknowns,
                "per_cg_step_s": tm.global / cg.max(1) as f64, "converged": r.converged,
                "energy": r.energy.last(), "peak_mb": peak_memory_mb(),
            })
        );
    }
    Ok(())
}
