//! Cost per iteration against size: the paper-size edit (`paper_size_edit.json`) on
//! `fixtures::breathing_ellipsoid_subdivided(s, K)`, the key frame in the middle:
//!
//! ```text
//! cargo run --release -p spacetime-arap --example scaling -- [S K]... [--rounds R]
//! ```
//!
//! Default: `5 19` (the paper's 194,598 vertex-frames) and `6 48` (1,966,176). Prints one
//! JSON object per case: the phase times, iterations, conjugate-gradient steps, the time
//! per iteration (and its local and global parts) and per CG step, the global step's
//! unknowns (the vertex-frames not held: the key frame and the window's two ends are,
//! so 16 of 19 frames and 45 of 48), and the process's peak resident memory so far
//! (Linux `VmHWM`; run one case per process for a clean figure).
//!
//! With `--rounds R` the cases run in turn `R` times, after one uncounted run of the
//! first case (a process's first edit pays for its thread pool and its first page
//! faults), and a last object compares the last case with the first: per round, its
//! time per iteration over the first's divided by the ratio of their vertex-frames (and
//! of their unknowns), and the median of those (the cases run seconds apart, so a
//! round sees one phase of a noisy machine). The peak memory is then the process's.

use spacetime_arap::{quiet, run_edit, EditFile, ResolvedEdit};
use spacetime_geometry::fixtures;
use std::time::Instant;

fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    Some(line.split_whitespace().nth(1)?.parse::<f64>().ok()? / 1024.0)
}

/// What a round's comparison needs of one run.
struct Run {
    per_iteration: f64,
    vertex_frames: usize,
    unknowns: usize,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// The paper-size edit on `breathing_ellipsoid_subdivided(subdivisions, frames)`, the key
/// frame in the middle: its JSON object, and what a round's comparison needs of it.
fn run_case(subdivisions: usize, frames: usize) -> Result<(serde_json::Value, Run), Box<dyn std::error::Error>> {
    let seq = fixtures::breathing_ellipsoid_subdivided(subdivisions, frames);
    let mut file = EditFile::from_json(include_str!("paper_size_edit.json"))?;
    file.keyframe = frames / 2;
    let edit = ResolvedEdit::resolve(file, seq.n_frames(), |k| seq.frame(k).to_vec())?;
    let t = Instant::now();
    let out = run_edit(&seq, &edit, &mut quiet)?;
    let total = t.elapsed().as_secs_f64();
    let r = &out.report;
    let tm = r.timings;
    let cg: usize = r.linear_iterations.iter().sum();
    let steps = (r.iterations + 1) as f64;
    let per_iteration = (tm.local + tm.global) / steps;
    let vertex_frames = frames * seq.n_vertices();
    let json = serde_json::json!({
        "frames": frames, "vertices": seq.n_vertices(), "vertex_frames": vertex_frames,
        "total_s": total, "operator_s": tm.operator, "factorize_s": tm.factorize, "local_s": tm.local,
        "global_s": tm.global, "iterations": r.iterations, "cg_steps": cg,
        "per_iteration_s": per_iteration, "local_per_iteration_s": tm.local / steps,
        "global_per_iteration_s": tm.global / steps, "unknowns": r.unknowns,
        "per_cg_step_s": tm.global / cg.max(1) as f64, "converged": r.converged,
        "energy": r.energy.last(), "peak_mb": peak_memory_mb(),
    });
    Ok((json, Run { per_iteration, vertex_frames, unknowns: r.unknowns }))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let rounds = match args.iter().position(|a| a == "--rounds") {
        Some(i) => {
            let r: usize = args.get(i + 1).ok_or("--rounds R")?.parse()?;
            args.drain(i..i + 2);
            r.max(1)
        }
        None => 1,
    };
    let sizes: Vec<usize> = args.iter().map(|a| a.parse()).collect::<Result<_, _>>()?;
    let cases: Vec<(usize, usize)> =
        if sizes.is_empty() { vec![(5, 19), (6, 48)] } else { sizes.chunks(2).map(|c| (c[0], c[1])).collect() };
    if rounds > 1 {
        // The uncounted warm-up.
        let (subdivisions, frames) = cases[0];
        run_case(subdivisions, frames)?;
    }
    let mut per_round = Vec::with_capacity(rounds);
    for _ in 0..rounds {
        let mut runs = Vec::with_capacity(cases.len());
        for &(subdivisions, frames) in &cases {
            let (json, run) = run_case(subdivisions, frames)?;
            println!("{json}");
            runs.push(run);
        }
        per_round.push(runs);
    }
    if rounds > 1 && cases.len() > 1 {
        // The last case against the first, round by round.
        let ratio = |by: fn(&Run) -> usize| -> Vec<f64> {
            per_round
                .iter()
                .map(|runs| {
                    let (a, b) = (&runs[0], &runs[runs.len() - 1]);
                    (b.per_iteration / a.per_iteration) / (by(b) as f64 / by(a) as f64)
                })
                .collect()
        };
        let (by_size, by_unknowns) = (ratio(|r| r.vertex_frames), ratio(|r| r.unknowns));
        println!(
            "{}",
            serde_json::json!({
                "rounds": rounds, "per_iteration_over_size_ratio": by_size,
                "median_over_size_ratio": median(by_size.clone()),
                "per_iteration_over_unknowns_ratio": by_unknowns,
                "median_over_unknowns_ratio": median(by_unknowns.clone()),
            })
        );
    }
    Ok(())
}
