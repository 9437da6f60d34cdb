//! `cargo xtask verify [--deep]`: formatting, clippy with warnings denied, then the tests
//! of every layer in dependency order, with a summary saying which layer failed.

use std::process::{Command, ExitCode};
use std::time::Instant;

/// Layers in dependency order: (package, what it holds). Packages not yet in the
/// workspace are skipped.
const LAYERS: &[(&str, &str)] = &[
    ("spacetime-topology", "1 topology"),
    ("spacetime-geometry", "2 geometry"),
    ("spacetime-dec", "3 dec"),
    ("spacetime-blocktri", "4 blocktri"),
    ("spacetime-arap", "5 arap"),
    ("spacetime-io", "6 io"),
    ("spacetime-viz", "6 viz"),
    ("spacetime-cli", "6 cli"),
    ("spacetime-tests", "workspace tests (real data)"),
    ("xtask", "xtask"),
];

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("verify") => verify(args.iter().any(|a| a == "--deep")),
        _ => {
            eprintln!("usage: cargo xtask verify [--deep]\n  verify   cargo fmt --check, clippy -D warnings, then each layer's tests\n  --deep   property tests with 8x the default cases");
            ExitCode::from(2)
        }
    }
}

fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

fn run(name: &str, cmd: &mut Command, results: &mut Vec<(String, bool, f64)>) -> bool {
    println!("\n==> {name}");
    let t = Instant::now();
    let ok = cmd.status().map(|s| s.success()).unwrap_or(false);
    let secs = t.elapsed().as_secs_f64();
    println!("<== {name}: {} ({secs:.1} s)", if ok { "passed" } else { "FAILED" });
    results.push((name.to_string(), ok, secs));
    ok
}

fn workspace_packages() -> String {
    let out = cargo().args(["metadata", "--no-deps", "--format-version", "1"]).output();
    out.map(|o| String::from_utf8_lossy(&o.stdout).into_owned()).unwrap_or_default()
}

fn verify(deep: bool) -> ExitCode {
    let mut results = Vec::new();
    let fmt_ok = run("format (cargo fmt --check)", cargo().args(["fmt", "--all", "--", "--check"]), &mut results);
    let lint_ok = run(
        "lint (clippy, warnings denied)",
        cargo().args(["clippy", "--workspace", "--all-targets", "--quiet", "--", "-D", "warnings"]),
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
    println!("\nsummary{}:", if deep { " (deep)" } else { "" });
    for (name, ok, secs) in &results {
        println!("  {:<8} {name} ({secs:.1} s)", if *ok { "passed" } else { "FAILED" });
    }
    let failed: Vec<&str> = results.iter().filter(|r| !r.1).map(|r| r.0.as_str()).collect();
    let passed = results.len() - failed.len();
    println!("{passed} passed, {} failed", failed.len());
    if fmt_ok && lint_ok && tests_ok {
        ExitCode::SUCCESS
    } else {
        println!("failed: {}", failed.join("; "));
        ExitCode::FAILURE
    }
}
