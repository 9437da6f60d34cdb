//! The paper's bar experiment (Table 1, Fig. 3): 5 identical frames of the 172-vertex bar,
//! bottom ring outside the ROI, top ring of the last frame moved 3 units; plain
//! local-global iterations (the paper's) and Anderson, stop at an absolute 1e-3.
//!
//! `cargo run --release -p spacetime-arap --example bar_table1`

use spacetime_arap::{quiet, run_edit, EditFile, ResolvedEdit};
use spacetime_geometry::{bounding_box, fixtures};
use std::time::Instant;

fn main() {
    let seq = fixtures::bar(5);
    let x = seq.frame(4);
    let (lo, hi) = bounding_box(x);
    let diag = (hi - lo).norm();
    let (bottom, top) = fixtures::bar_end_rings();
    let roi: Vec<usize> = (0..x.len()).filter(|i| !bottom.contains(i)).collect();
    println!("| alpha | plain: iterations | first d < 1e-3 | time | Anderson: iterations | time | paper |");
    println!("|---|---|---|---|---|---|---|");
    for (alpha, paper) in [(0.1, "33"), (1.0, "74"), (10.0, ""), (100.0, ""), (1000.0, "")] {
        let mut cells = Vec::new();
        for acc in ["none", "anderson"] {
            let json = format!(
                r#"{{"keyframe": 4, "alpha": {alpha}, "roi": {{"vertices": {roi:?}}}, "acceleration": "{acc}",
                    "tolerance": {}, "max_iterations": 20000,
                    "handles": [{{"select": {{"vertices": {top:?}}}, "translate": [3.0, 0.0, 0.0]}}]}}"#,
                1e-3 / diag
            );
            let edit =
                ResolvedEdit::resolve(EditFile::from_json(&json).unwrap(), 5, |k| seq.frame(k).to_vec()).unwrap();
            let t = Instant::now();
            let out = run_edit(&seq, &edit, &mut quiet).unwrap();
            let secs = t.elapsed().as_secs_f64();
            let first = out.report.max_displacement.iter().position(|&d| d < 1e-3).map_or(0, |p| p + 1);
            cells.push((out.report.iterations, out.report.converged, first, secs));
        }
        let (p, a) = (cells[0], cells[1]);
        println!(
            "| {alpha} | {}{} | {} | {:.3} s | {}{} | {:.3} s | {paper} |",
            p.0,
            if p.1 { "" } else { " (limit)" },
            p.2,
            p.3,
            a.0,
            if a.1 { "" } else { " (limit)" },
            a.3
        );
    }
}
