//! `cargo xtask verify [--deep]`: formatting, clippy and rustdoc with warnings denied, then
//! the tests of every layer in dependency order, with a summary saying which layer failed.

use crate::{cargo, stdout_of, succeeds};
use std::process::{Command, ExitCode};
use std::time::Instant;

/// Layers in dependency order: (package, what it holds). Packages not yet in the
/// workspace are skipped.
pub(crate) const LAYERS: &[(&str, &str)] = &[
    ("spacetime-topology", "1 topology"),
    ("spacetime-geometry", "2 geometry"),
    ("spacetime-dec", "3 dec"),
    ("spacetime-blocktri", "4 blocktri"),
    ("spacetime-arap", "5 arap"),
    ("spacetime-smooth", "5 smooth"),
    ("spacetime-spectrum", "5 spectrum"),
    ("spacetime-io", "6 io"),
    ("spacetime-viz", "6 viz"),
    ("spacetime-cli", "6 cli"),
    ("spacetime-tests", "workspace tests (real data)"),
    ("xtask", "xtask"),
];

/// The Python package's layer as one shell command: the CLI binary (the tests compare
/// against it), a venv under `target/python-venv` with numpy, scipy, pytest,
/// `dask[distributed]`, libigl and maturin, the package installed by pip, then pytest.
///
/// The wheel is built with the `dev` profile here (dependencies and the numeric crates
/// optimised, as for every other test), reusing the test build's artifacts: a release
/// build would rebuild every dependency (about 8 minutes). `pip install ./crates/python`
/// without `MATURIN_PEP517_ARGS` is a release build.
pub(crate) fn python_layer() -> Command {
    let venv = "target/python-venv";
    let script = format!(
        "set -e\n\
         cargo build --quiet --package spacetime-cli\n\
         [ -x {venv}/bin/python ] || python3 -m venv {venv}\n\
         {venv}/bin/python -m pip install --quiet --disable-pip-version-check numpy scipy pytest 'dask[distributed]' libigl 'maturin>=1.7,<2'\n\
         PATH=\"$PWD/{venv}/bin:$PATH\" MATURIN_PEP517_ARGS='--profile dev' {venv}/bin/python -m pip install --quiet --disable-pip-version-check --no-build-isolation --no-deps --force-reinstall ./crates/python\n\
         SPACETIME_BIN=\"$PWD/target/debug/spacetime\" {venv}/bin/python -m pytest -q -p no:cacheprovider crates/python/tests\n"
    );
    let mut cmd = Command::new("bash");
    cmd.args(["-c", &script]);
    cmd
}

pub(crate) fn run(name: &str, cmd: &mut Command, results: &mut Vec<(String, bool, f64)>) -> bool {
    println!("\n==> {name}");
    let t = Instant::now();
    let ok = succeeds(cmd);
    let secs = t.elapsed().as_secs_f64();
    println!("<== {name}: {} ({secs:.1} s)", if ok { "passed" } else { "FAILED" });
    results.push((name.to_string(), ok, secs));
    ok
}

pub(crate) fn workspace_packages() -> String {
    stdout_of(cargo().args(["metadata", "--no-deps", "--format-version", "1"]))
}

pub(crate) fn verify(deep: bool) -> ExitCode {
    let mut results = Vec::new();
    let fmt_ok = run("format (cargo fmt --check)", cargo().args(["fmt", "--all", "--", "--check"]), &mut results);
    let lint_ok = run(
        "lint (clippy, warnings denied)",
        cargo().args(["clippy", "--workspace", "--all-targets", "--quiet", "--", "-D", "warnings"]),
        &mut results,
    );
    let docs_ok = run(
        "docs (cargo doc, warnings denied)",
        cargo().args(["doc", "--workspace", "--no-deps", "--quiet"]).env("RUSTDOCFLAGS", "-D warnings"),
        &mut results,
    );
    let meta = workspace_packages();
    let mut tests_ok = true;
    for (pkg, layer) in LAYERS {
        if !meta.contains(&format!("\"name\":\"{pkg}\"")) {
            continue;
        }
        let mut cmd = cargo();
        cmd.args(["test", "--package", pkg]);
        if deep {
            cmd.env("PROPTEST_CASES", "2048").env("SPACETIME_DEEP", "1");
        }
        tests_ok &= run(&format!("layer {layer} ({pkg})"), &mut cmd, &mut results);
    }
    tests_ok &= run("layer 6 python (crates/python, pytest)", &mut python_layer(), &mut results);
    tests_ok &= run(
        "layer 6 viewer (crates/viz/viewer, node and headless chromium)",
        Command::new("bash").arg("crates/viz/viewer/tests/run.sh"),
        &mut results,
    );
    println!("\nsummary{}:", if deep { " (deep)" } else { "" });
    for (name, ok, secs) in &results {
        println!("  {:<8} {name} ({secs:.1} s)", if *ok { "passed" } else { "FAILED" });
    }
    let failed: Vec<&str> = results.iter().filter(|r| !r.1).map(|r| r.0.as_str()).collect();
    let passed = results.len() - failed.len();
    println!("{passed} passed, {} failed", failed.len());
    if fmt_ok && lint_ok && docs_ok && tests_ok {
        ExitCode::SUCCESS
    } else {
        println!("failed: {}", failed.join("; "));
        ExitCode::FAILURE
    }
}
