//! `cargo xtask peers spectrum`.

use super::{install_cholmod, peers_venv_with_package};
use crate::succeeds;
use std::process::{Command, ExitCode};

/// `cargo xtask peers spectrum`: the lowest 20 and 100 eigenpairs of horse-gallop frames
/// 1-19 with `spacetime.eigs` beside scipy's `eigsh` (SuperLU, and CHOLMOD where it can
/// be installed), each in its own process (`xtask/peers/spectrum.py`).
pub(crate) fn spectrum_peer() -> ExitCode {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let Some(py) = peers_venv_with_package(&root) else { return ExitCode::FAILURE };
    install_cholmod(&py);
    let horse = root.join("../shared/data/sequences/horse-gallop");
    if !horse.is_dir() {
        eprintln!("peers: {} absent", horse.display());
        return ExitCode::FAILURE;
    }
    let out = root.join("target/peers");
    let _ = std::fs::create_dir_all(&out);
    let json = out.join("spectrum.json");
    // CHOLMOD's BLAS: the system's OpenBLAS (install_cholmod), two threads (spectrum.py).
    // MKL through LD_LIBRARY_PATH, as `peers solvers` does, factorised horse-gallop 1-19
    // in 8.6-14 s here against OpenBLAS's 1.5 s.
    let ok = succeeds(
        Command::new(&py)
            .arg(root.join("xtask/peers/spectrum.py"))
            .arg(&json)
            .arg(&horse)
            .args(["1", "19", "20", "100"]),
    );
    println!("(written to {})", json.display());
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
