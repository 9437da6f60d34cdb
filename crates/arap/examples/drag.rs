//! Interactive-style editing with a prepared [`Editor`]: the first handle dragged along
//! its `translate` in `N` equal steps, each a warm-started re-solve:
//!
//! ```text
//! cargo run --release -p spacetime-arap --example drag -- [SEQ EDIT.json] [--steps N]
//! ```
//!
//! Without `SEQ EDIT.json`, the paper-size case of `paper_size_edit`
//! (`fixtures::breathing_ellipsoid(19)`, 19 x 10,242, `paper_size_edit.json`). The other
//! handles stay at their full targets. Prints the set-up, then one JSON line per step:
//! `{"step": i, "ms": ..., "iterations": ..., "energy": ...}` (step 0 is the first solve,
//! from the initial guess, with the first handle at its input position), then the median
//! time of steps 1 to N (the upper median for an even N).

use nalgebra::Vector3;
use spacetime_arap::{EditFile, Editor, ResolvedEdit};
use spacetime_geometry::{fixtures, Sequence};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: usize = match args.iter().position(|a| a == "--steps") {
        Some(i) => args.get(i + 1).ok_or("--steps N")?.parse()?,
        None => 10,
    };
    let positional: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| !a.starts_with("--") && (*i == 0 || args[i - 1] != "--steps"))
        .map(|(_, a)| a)
        .collect();
    let (seq, text): (Sequence, String) = match positional.as_slice() {
        [] => (fixtures::breathing_ellipsoid(19), include_str!("paper_size_edit.json").to_string()),
        [seq, edit] => {
            let source = spacetime_io::SequenceSource::from_path(std::path::Path::new(seq));
            let loaded = spacetime_io::read_sequence(&source, &Default::default())?;
            (loaded.sequence, std::fs::read_to_string(edit)?)
        }
        _ => return Err("usage: drag [SEQ EDIT.json] [--steps N]".into()),
    };
    let file = EditFile::from_json(&text)?;
    let first = file.handles.first().ok_or("the edit has no handle")?;
    let translate = Vector3::from(first.translate.ok_or("the first handle has no translate to drag along")?);
    // The first handle's vertices: the edit resolved with that handle alone.
    let mut alone = file.clone();
    alone.handles.truncate(1);
    let resolve = |f: EditFile| ResolvedEdit::resolve(f, seq.n_frames(), |k| seq.frame(k).to_vec());
    let dragged: Vec<usize> = resolve(alone)?.handles.iter().map(|h| h.0).collect();
    let edit = resolve(file)?;
    let t = Instant::now();
    let mut editor = Editor::prepare(&seq, &edit)?;
    println!(
        "{}",
        serde_json::json!({"prepare_ms": 1e3 * t.elapsed().as_secs_f64(), "frames": seq.n_frames(),
            "vertices": seq.n_vertices(), "dragged_vertices": dragged.len(), "steps": steps})
    );
    let key = seq.frame(edit.keyframe);
    let mut drag_ms = Vec::new();
    for step in 0..=steps {
        let along = step as f64 / steps.max(1) as f64;
        let targets: Vec<Vector3<f64>> = edit
            .handles
            .iter()
            .map(|&(i, full)| if dragged.contains(&i) { key[i] + along * translate } else { full })
            .collect();
        let t = Instant::now();
        let outcome = editor.solve(&targets)?;
        let ms = 1e3 * t.elapsed().as_secs_f64();
        if step > 0 {
            drag_ms.push(ms);
        }
        let r = &outcome.report;
        println!(
            "{}",
            serde_json::json!({"step": step, "ms": ms, "iterations": r.iterations,
                "energy": r.energy.last().copied().unwrap_or(0.0), "converged": r.converged,
                "keyframe_ms": 1e3 * r.timings.keyframe, "local_ms": 1e3 * r.timings.local,
                "global_ms": 1e3 * r.timings.global, "cg_steps": r.linear_iterations.iter().sum::<usize>()})
        );
    }
    drag_ms.sort_by(f64::total_cmp);
    if let Some(&median) = drag_ms.get(drag_ms.len() / 2) {
        println!("{}", serde_json::json!({"drag_steps": drag_ms.len(), "median_ms": median}));
    }
    Ok(())
}
