//! `cargo xtask peers solvers`: sparse Cholesky and frame-parallel PCG beside CHOLMOD, and
//! the dense kernels under the factorisations beside MKL's.

use super::{install_cholmod, json_line, mkl_library_path, mkl_runtime};
use crate::{cargo, stdout_of, succeeds, write_json_array};
use std::process::Command;

/// Sparse direct and frame-parallel solves beside CHOLMOD (scikit-sparse 0.4.16 over
/// Debian's libsuitesparse-dev, MKL's BLAS through private symlinks, one OpenMP thread),
/// on the soft-constrained stiffness of the ellipsoid and of horse-gallop frames 1-19.
pub(crate) fn solver_peer(
    root: &std::path::Path,
    py: &std::path::Path,
    out: &std::path::Path,
    ell: &std::path::Path,
    horse: &std::path::Path,
) {
    if !install_cholmod(py) {
        return;
    }
    let mkl_path = mkl_library_path(py, out);
    let built = succeeds(cargo().args([
        "build",
        "--quiet",
        "--release",
        "-p",
        "spacetime-cli",
        "-p",
        "spacetime-blocktri",
        "--bins",
        "--examples",
    ]));
    if !built {
        eprintln!("peers: could not build the spacetime binary and the solver_timing example");
        return;
    }
    let timing = root.join("target/release/examples/solver_timing");
    let cases = write_cases(&root.join("target/release/spacetime"), out, ell, horse);
    println!();
    println!("| matrix | solver | threads | analyse | factorise | solve (4) | set-up + solve (spread) | nnz(L) | iterations | residual |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut json = Vec::new();
    for case in &cases {
        // Three rounds, each running CHOLMOD and ours on one thread, then on two, each
        // run its own process: the machine's drift falls on both alike.
        let mut runs: Vec<Run> = Vec::new();
        for _round in 0..ROUNDS {
            for threads in [1usize, 2] {
                let rows = cholmod_run(py, root, &case.matrix, case.blocks, threads, &mkl_path)
                    .into_iter()
                    .chain(ours_run(&timing, out, &case.matrix, case.blocks, threads));
                runs.extend(rows.map(|(solver, row)| Run { solver, threads, row }));
            }
        }
        json.extend(summarise(&case.name, &runs));
    }
    let text = serde_json::to_string_pretty(&json).unwrap_or_default();
    let path = out.join("solvers.json");
    if std::fs::write(&path, text + "\n").is_err() {
        eprintln!("peers: could not write {}", path.display());
    }
    println!("(medians of {ROUNDS} interleaved runs, spread in brackets; written to {})", path.display());
    dense_kernels(root, py, out);
}

/// The dense kernels under the supernodal factorisations, faer's (`dense_kernels`
/// example) beside MKL's (`xtask/peers/dense_mkl.py`), one thread each, in interleaved
/// rounds: a table of median seconds and their ratio, and `dense.json`.
fn dense_kernels(root: &std::path::Path, py: &std::path::Path, out: &std::path::Path) {
    let ours = root.join("target/release/examples/dense_kernels");
    let mut runs: Vec<(&str, serde_json::Value)> = Vec::new();
    for _round in 0..ROUNDS {
        let faer = stdout_of(Command::new(&ours).env("RAYON_NUM_THREADS", "1"));
        let mkl = stdout_of(Command::new(py).arg(root.join("xtask/peers/dense_mkl.py")).arg(mkl_runtime(py)));
        for (who, text) in [("faer", faer), ("MKL", mkl)] {
            runs.extend(text.lines().map(json_line).filter(|v| !v.is_null()).map(|v| (who, v)));
        }
    }
    let key = |v: &serde_json::Value| {
        let field = |k: &str| v.get(k).and_then(serde_json::Value::as_str).unwrap_or_default().to_string();
        (field("kernel"), field("shape"))
    };
    let mut shapes: Vec<(String, String)> = runs.iter().map(|(_, v)| key(v)).collect();
    shapes.sort();
    shapes.dedup();
    println!();
    println!("| dense kernel, one thread | shape | faer | MKL | faer / MKL |");
    println!("|---|---|---|---|---|");
    let mut json = Vec::new();
    for shape in shapes {
        let seconds = |who: &str| {
            median(
                runs.iter()
                    .filter(|(w, v)| *w == who && key(v) == shape)
                    .filter_map(|(_, v)| v.get("seconds").and_then(serde_json::Value::as_f64)),
            )
        };
        let (faer, mkl) = (seconds("faer"), seconds("MKL"));
        let cell = |s: Option<f64>| s.map_or(String::from("(not run)"), |s| format!("{:.2} ms", 1e3 * s));
        let ratio = faer.zip(mkl).map_or(String::new(), |(f, m)| format!("{:.2}x", f / m));
        println!("| {} | {} | {} | {} | {ratio} |", shape.0, shape.1, cell(faer), cell(mkl));
        json.push(serde_json::json!({"kernel": shape.0, "shape": shape.1, "faer_s": faer, "mkl_s": mkl}));
    }
    let path = out.join("dense.json");
    write_json_array(&path, &json);
    println!("(medians of {ROUNDS} interleaved rounds, each the median of 5 timings; written to {})", path.display());
}

/// One matrix of the comparison: its name, its Matrix Market file and its block count.
struct Case {
    name: String,
    matrix: std::path::PathBuf,
    blocks: usize,
}

/// One solver's row of one run.
struct Run {
    solver: String,
    threads: usize,
    row: serde_json::Value,
}

/// Writes the stiffness of the ellipsoid and of horse-gallop frames 1-19 (where there
/// are 19 frames) with `spacetime operator`; the cases that could be written.
fn write_cases(
    bin: &std::path::Path,
    out: &std::path::Path,
    ell: &std::path::Path,
    horse: &std::path::Path,
) -> Vec<Case> {
    let mut cases = Vec::new();
    let operator = |inputs: &[std::path::PathBuf], name: &str, file: &str| {
        let matrix = out.join(file);
        let mut cmd = Command::new(bin);
        cmd.arg("operator").arg(&inputs[0]);
        if inputs.len() > 1 {
            cmd.arg("--then").args(&inputs[1..]);
        }
        cmd.args(["--alpha", "1", "--matrix", "stiffness", "--out"]).arg(&matrix);
        succeeds(&mut cmd).then(|| Case { name: name.into(), matrix, blocks: 19 })
    };
    cases.extend(operator(&[ell.to_path_buf()], "ellipsoid 19 x 10242", "W-ellipsoid-10242x19.mtx"));
    let mut frames: Vec<std::path::PathBuf> = std::fs::read_dir(horse)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "obj")).collect()
        })
        .unwrap_or_default();
    frames.sort();
    if frames.len() >= 19 {
        cases.extend(operator(&frames[..19], "horse-gallop 19 x 8431", "W-horse-gallop-1-19.mtx"));
    }
    cases
}

/// Prints one table row per (solver, threads) of `runs` on matrix `name`: medians of
/// each phase, the total's spread, or the error a run reported; the rows as JSON.
fn summarise(name: &str, runs: &[Run]) -> Vec<serde_json::Value> {
    let mut keys: Vec<(&str, usize)> = runs.iter().map(|r| (r.solver.as_str(), r.threads)).collect();
    keys.sort_by(|a, b| a.1.cmp(&b.1).then(a.0.cmp(b.0)));
    keys.dedup();
    let mut json = Vec::new();
    for (solver, threads) in keys {
        let rows: Vec<&serde_json::Value> =
            runs.iter().filter(|r| r.solver == solver && r.threads == threads).map(|r| &r.row).collect();
        let field = |key: &str| median(rows.iter().filter_map(|r| r.get(key).and_then(serde_json::Value::as_f64)));
        let totals: Vec<f64> = rows.iter().filter_map(|r| total_seconds(r)).collect();
        let total = median(totals.iter().copied());
        let spread = totals.iter().copied().fold(f64::INFINITY, f64::min)..=totals.iter().copied().fold(0.0, f64::max);
        let error = rows.iter().find_map(|r| r.get("error").and_then(serde_json::Value::as_str));
        let fmt = |v: Option<f64>, unit: &str| v.map_or(String::new(), |v| format!("{v:.3}{unit}"));
        let total_text = match (total, error) {
            (_, Some(e)) => format!("failed: {e}"),
            (Some(t), None) => format!("{t:.3} s ({:.3}-{:.3})", spread.start(), spread.end()),
            (None, None) => String::new(),
        };
        println!(
            "| {name} | {solver} | {threads} | {} | {} | {} | {total_text} | {} | {} | {} |",
            fmt(field("analyse_s"), " s"),
            fmt(field("factorise_s"), " s"),
            fmt(field("solve4_s"), " s"),
            fmt(field("nnz_l").map(|v| v / 1e6), " M"),
            fmt(field("iterations"), ""),
            field("residual").map_or(String::new(), |v| format!("{v:.1e}")),
        );
        json.push(serde_json::json!({"matrix": name, "solver": solver, "threads": threads,
            "runs": rows.len(), "median_total_s": total, "min_total_s": spread.start(),
            "max_total_s": spread.end(), "rows": rows}));
    }
    json
}

/// Interleaved rounds of `peers solvers`.
pub(crate) const ROUNDS: usize = 3;

/// The median of `values` (the upper one of an even count), `None` if empty.
pub(crate) fn median(values: impl Iterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

/// Set-up plus one 4-column solve of a `solver_timing` or `cholmod.py` row.
pub(crate) fn total_seconds(row: &serde_json::Value) -> Option<f64> {
    let f = |k: &str| row.get(k).and_then(serde_json::Value::as_f64);
    match f("setup_s") {
        Some(setup) => Some(setup + f("solve4_s")?),
        None => Some(f("analyse_s")? + f("factorise_s")? + f("solve4_s")?),
    }
}

/// One run of `xtask/peers/cholmod.py` on `threads` threads: one thread on MKL,
/// sequential (its fastest here: horse-gallop 1-19 factorised in 1.2 s); two on the
/// system's OpenBLAS (1.5 s; MKL's threaded layers, nested in CHOLMOD's OpenMP,
/// took 14 s). Rows `(solver, json)`.
pub(crate) fn cholmod_run(
    py: &std::path::Path,
    root: &std::path::Path,
    mtx: &std::path::Path,
    k: usize,
    threads: usize,
    mkl_path: &str,
) -> Vec<(String, serde_json::Value)> {
    let mut cmd = Command::new(py);
    cmd.arg(root.join("xtask/peers/cholmod.py")).arg(mtx).arg(k.to_string()).arg("1");
    if threads == 1 {
        cmd.env("LD_LIBRARY_PATH", mkl_path).env("OMP_THREAD_LIMIT", "1").env("MKL_NUM_THREADS", "1");
    } else {
        cmd.env("OPENBLAS_NUM_THREADS", threads.to_string()).env("OMP_NUM_THREADS", threads.to_string());
    }
    parse_rows(&stdout_of(&mut cmd))
}

/// One run of the `solver_timing` example with `threads` rayon threads.
pub(crate) fn ours_run(
    timing: &std::path::Path,
    out: &std::path::Path,
    mtx: &std::path::Path,
    k: usize,
    threads: usize,
) -> Vec<(String, serde_json::Value)> {
    let json_path = out.join(format!("solvers-{threads}-ours.json"));
    let ok = succeeds(
        Command::new(timing)
            .arg(mtx)
            .args(["--blocks", &k.to_string(), "--repeat", "1", "--json"])
            .arg(&json_path)
            .env("RAYON_NUM_THREADS", threads.to_string())
            .stdout(std::process::Stdio::null()),
    );
    if !ok {
        return Vec::new();
    }
    let text = std::fs::read_to_string(&json_path).unwrap_or_default();
    match serde_json::from_str::<Vec<serde_json::Value>>(&text) {
        Ok(rows) => rows.into_iter().map(|r| (solver_name(&r), r)).collect(),
        Err(e) => {
            eprintln!("peers: {}: {e}", json_path.display());
            Vec::new()
        }
    }
}

/// One JSON object per line, each with its `solver`.
pub(crate) fn parse_rows(text: &str) -> Vec<(String, serde_json::Value)> {
    text.lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l.trim()).ok())
        .map(|r| (solver_name(&r), r))
        .collect()
}

pub(crate) fn solver_name(row: &serde_json::Value) -> String {
    row.get("solver").and_then(serde_json::Value::as_str).unwrap_or("?").to_string()
}
