//! Edits of real captures converge: lifting a hoof of horse-gallop on one frame with a
//! 9-frame window, and a foot of crane-40. Skipped where ../shared/data is absent.

use spacetime_arap::{quiet, run_edit, EditFile, ResolvedEdit};
use spacetime_io::{read_sequence, ReadOptions, SequenceSource};
use std::path::PathBuf;

fn edit(name: &str, json: &str) {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/sequences").join(name);
    if !d.is_dir() {
        eprintln!("skipped: {} is absent", d.display());
        return;
    }
    let seq = read_sequence(&SequenceSource::Directory(d), &ReadOptions::default()).unwrap().sequence;
    let file = EditFile::from_json(json).unwrap();
    let edit = ResolvedEdit::resolve(file, seq.n_frames(), |k| seq.frame(k).to_vec()).unwrap();
    let t = std::time::Instant::now();
    let out = run_edit(&seq, &edit, &mut quiet).unwrap();
    let r = &out.report;
    eprintln!(
        "{name}: {} iterations, converged {}, energy {:.4e} -> {:.4e}, {} handle vertices, {:.2?} ({:?})",
        r.iterations,
        r.converged,
        r.energy[0],
        r.energy.last().unwrap(),
        edit.handles.len(),
        t.elapsed(),
        r.timings
    );
    assert!(r.converged, "{name}: did not converge in {} iterations", r.iterations);
    let (h, target) = edit.handles[0];
    assert!((out.frames[edit.keyframe][h] - target).norm() < 1e-9, "{name}: the handle reaches its target");
    let moved = (out.frames[edit.keyframe - 1][h] - seq.frame(edit.keyframe - 1)[h]).norm();
    assert!(moved > 1e-3, "{name}: the edit propagates to the neighbouring frame ({moved:e})");
}

#[test]
fn horse_gallop_lift_a_hoof_over_a_9_frame_window() {
    edit(
        "horse-gallop",
        r#"{"keyframe": 4, "window": [0, 8], "alpha_relative": 1.0,
            "roi": {"sphere": {"center": [0.114, 0.0997, -0.5816], "radius": 0.5}},
            "handles": [{"select": {"sphere": {"center": [0.114, 0.0997, -0.5816], "radius": 0.08}}, "translate": [0.0, 0.25, 0.0]}]}"#,
    );
}

#[test]
fn crane_40_lift_a_foot() {
    edit(
        "crane-40",
        r#"{"keyframe": 20, "window": [16, 24], "alpha_relative": 1.0,
            "roi": {"sphere": {"center": [1.2739, 0.0061, 0.0780], "radius": 0.5}},
            "handles": [{"select": {"sphere": {"center": [1.2739, 0.0061, 0.0780], "radius": 0.06}}, "translate": [0.0, 0.15, 0.1]}]}"#,
    );
}
