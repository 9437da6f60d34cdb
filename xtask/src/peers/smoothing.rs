//! `cargo xtask peers smoothing`.

use super::peers_venv_with_package;
use crate::succeeds;
use std::process::{Command, ExitCode};

/// `cargo xtask peers smoothing`: denoising horse-gallop (first 16 frames) and pcow-60
/// (first 20) with the 3D+t step beside libigl per-frame and scipy temporal filtering,
/// in one run (`xtask/peers/smoothing.py`); the package is installed in the peers venv
/// by pip as users get it (a release build).
pub(crate) fn smoothing_peer() -> ExitCode {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let Some(py) = peers_venv_with_package(&root) else { return ExitCode::FAILURE };
    let data = root.join("../shared/data/sequences");
    let cases: Vec<String> = [("horse-gallop", 16), ("pcow-60", 20)]
        .iter()
        .filter(|(name, _)| data.join(name).is_dir())
        .map(|(name, frames)| format!("{}:{frames}", data.join(name).display()))
        .collect();
    if cases.is_empty() {
        eprintln!("peers: no sequence of ../shared/data to smooth");
        return ExitCode::FAILURE;
    }
    let out = root.join("target/peers");
    let _ = std::fs::create_dir_all(&out);
    let json = out.join("smoothing.json");
    let ok = succeeds(
        Command::new(&py).arg(root.join("xtask/peers/smoothing.py")).arg(&json).args(&cases).current_dir(&root),
    );
    println!("(written to {})", json.display());
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
