//! `cargo xtask peers arap`: static ARAP beside libigl, and the paper-size 4D edit.

use super::{json_field, json_line, json_number};
use crate::{cargo, stdout_of, succeeds, write_json_array};
use std::process::Command;

/// Static ARAP beside libigl's `arap` (spokes energy, 10 iterations, three handle
/// regions chosen by xtask/peers/arap.py) on spot.obj and the ellipsoid's first frame:
/// agreement of the results and the time per iteration, in one run; and both results
/// against the script's double-precision repetition of libigl's iteration (libigl's
/// rotations are fitted in single precision), and that repetition with libigl's own
/// single-precision `fit_rotations` against it.
pub(crate) fn arap_peer(root: &std::path::Path, py: &std::path::Path, out: &std::path::Path, ell: &std::path::Path) {
    let built =
        succeeds(cargo().args(["build", "--quiet", "--release", "-p", "spacetime-arap", "--example", "static_arap"]));
    if !built {
        eprintln!("peers: could not build the static_arap example");
        return;
    }
    let ours = root.join("target/release/examples/static_arap");
    let first_frame = std::fs::read_dir(ell).ok().and_then(|d| {
        d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "obj")).min()
    });
    let meshes: Vec<std::path::PathBuf> = [Some(root.join("../shared/data/static/spot.obj")), first_frame]
        .into_iter()
        .flatten()
        .filter(|p| p.exists())
        .collect();
    println!();
    println!("| mesh | V | handles | igl arap_solve / iteration | ours / iteration | ratio | max distance / diagonal | energy rel. difference | ours to double ref. | libigl to double ref. | double ref. with igl's single-precision fit_rotations, to double ref. |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let mut json = Vec::new();
    for mesh in meshes {
        let dir = out.join(format!("arap-{}", mesh.file_stem().unwrap_or_default().to_string_lossy()));
        let _ = std::fs::create_dir_all(&dir);
        let theirs = stdout_of(
            Command::new(py).arg(root.join("xtask/peers/arap.py")).arg(&mesh).arg(&dir).env("OMP_NUM_THREADS", "1"),
        );
        let ours = stdout_of(
            Command::new(&ours)
                .arg(&mesh)
                .arg(dir.join("handles.txt"))
                .arg("--compare")
                .arg(dir.join("igl_result.txt"))
                .arg("--reference")
                .arg(dir.join("double_result.txt")),
        );
        let num = json_number;
        let (igl, us) = (num(&theirs, "igl_arap_solve_per_iteration_s"), num(&ours, "ours_per_iteration_s"));
        println!(
            "| {} | {} | {} | {:.2} ms | {:.2} ms | {:.2}x | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |",
            mesh.file_name().unwrap_or_default().to_string_lossy(),
            num(&ours, "vertices"),
            num(&theirs, "handles"),
            igl * 1e3,
            us * 1e3,
            us / igl,
            num(&ours, "max_distance_over_diagonal"),
            num(&ours, "energy_relative_difference"),
            num(&ours, "reference_max_distance_over_diagonal"),
            num(&theirs, "igl_to_double_max_distance_over_diagonal"),
            num(&theirs, "igl_fit_rotations_single_to_double_max_distance_over_diagonal")
        );
        json.push(serde_json::json!({"igl": json_line(&theirs), "ours": json_line(&ours)}));
    }
    write_json_array(&out.join("arap.json"), &json);
    println!("(ours: median of 5 runs; written to {})", out.join("arap.json").display());
}

/// The 4D edit at the paper's size (19 x 10,242, whole mesh as ROI), PCG and direct in
/// one run (the `paper_size_edit` example of spacetime-arap); table and
/// `target/peers/edit.json`.
pub(crate) fn paper_size_edit(out: &std::path::Path) {
    let run = stdout_of(cargo().args([
        "run",
        "--quiet",
        "--release",
        "-p",
        "spacetime-arap",
        "--example",
        "paper_size_edit",
    ]));
    println!();
    println!(
        "| solver | operator | set-up | key frame | local | global | iterations | per iteration | CG steps | total |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for line in run.lines() {
        let n = |k: &str| json_number(line, k);
        println!(
            "| {} | {:.2} s | {:.2} s | {:.2} s | {:.2} s | {:.2} s | {} | {:.3} s | {} | {:.2} s |",
            json_field(line, "solver").unwrap_or_default(),
            n("operator_s"),
            n("factorize_s"),
            n("keyframe_s"),
            n("local_s"),
            n("global_s"),
            n("iterations"),
            n("per_iteration_s"),
            n("cg_steps"),
            n("total_s")
        );
    }
    let _ = std::fs::write(out.join("edit.json"), &run);
    println!("(one run each; written to {})", out.join("edit.json").display());
}
