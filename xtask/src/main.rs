//! The project's tasks: `cargo xtask verify [--deep]` (formatting, lint, docs and every
//! layer's tests, [`verify`]) and `cargo xtask peers [part]` (our code beside libigl,
//! CHOLMOD and scipy in one run, [`peers`]).

mod peers;
mod verify;

use std::process::{Command, ExitCode};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("verify") => verify::verify(args.iter().any(|a| a == "--deep")),
        Some("peers") => match args.get(1).map(String::as_str) {
            None => peers::peers(peers::Part::All),
            Some("assembly") => peers::peers(peers::Part::Assembly),
            Some("arap") => peers::peers(peers::Part::Arap),
            Some("solvers") => peers::peers(peers::Part::Solvers),
            Some("smoothing") => peers::smoothing_peer(),
            Some("spectrum") => peers::spectrum_peer(),
            Some(other) => {
                eprintln!("peers: unknown part {other:?} (assembly, arap, solvers, smoothing or spectrum)");
                ExitCode::from(2)
            }
        },
        _ => {
            eprintln!("usage: cargo xtask verify [--deep] | cargo xtask peers [assembly|arap|solvers|smoothing|spectrum]\n  verify   cargo fmt --check, clippy -D warnings, then each layer's tests\n  --deep   property tests with 8x the default cases\n  peers    in one run: 3D+t assembly beside K calls of libigl's cotmatrix, static ARAP beside\n           libigl's arap, solvers beside CHOLMOD and their dense kernels beside MKL (pip and apt,\n           in target/); a part name runs the assembly and that part only;\n           smoothing: 3D+t smoothing beside libigl per-frame and scipy temporal filtering;\n           spectrum: spacetime.eigs beside scipy eigsh (SuperLU, CHOLMOD)");
            ExitCode::from(2)
        }
    }
}

pub(crate) fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

/// Runs `cmd` and tells whether it started and exited with success.
pub(crate) fn succeeds(cmd: &mut Command) -> bool {
    cmd.status().is_ok_and(|s| s.success())
}

/// Runs `cmd` and returns its standard output (empty if it could not start).
pub(crate) fn stdout_of(cmd: &mut Command) -> String {
    cmd.output().map(|o| String::from_utf8_lossy(&o.stdout).into_owned()).unwrap_or_default()
}

/// Writes `items` as a pretty-printed JSON array; a failed write only loses the file,
/// the table is printed anyway.
pub(crate) fn write_json_array(path: &std::path::Path, items: &[serde_json::Value]) {
    let text = serde_json::to_string_pretty(items).unwrap_or_default();
    let _ = std::fs::write(path, text + "\n");
}
