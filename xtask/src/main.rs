//! `cargo xtask verify [--deep]`: formatting, clippy and rustdoc with warnings denied, then the tests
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
    ("spacetime-smooth", "5 smooth"),
    ("spacetime-spectrum", "5 spectrum"),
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
        Some("peers") => match args.get(1).map(String::as_str) {
            None => peers(true, true),
            Some("assembly") => peers(false, false),
            Some("arap") => peers(true, false),
            Some("solvers") => peers(false, true),
            Some("smoothing") => smoothing_peer(),
            Some("spectrum") => spectrum_peer(),
            Some(other) => {
                eprintln!("peers: unknown part {other:?} (assembly, arap, solvers, smoothing or spectrum)");
                ExitCode::from(2)
            }
        },
        _ => {
            eprintln!("usage: cargo xtask verify [--deep] | cargo xtask peers [assembly|arap|solvers|smoothing|spectrum]\n  verify   cargo fmt --check, clippy -D warnings, then each layer's tests\n  --deep   property tests with 8x the default cases\n  peers    in one run: 3D+t assembly beside K calls of libigl's cotmatrix, static ARAP beside\n           libigl's arap, solvers beside CHOLMOD (pip and apt, in target/); a part name runs\n           the assembly and that part only;\n           smoothing: 3D+t smoothing beside libigl per-frame and scipy temporal filtering;\n           spectrum: spacetime.eigs beside scipy eigsh (SuperLU, CHOLMOD)");
            ExitCode::from(2)
        }
    }
}

fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

/// The Python package's layer as one shell command: the CLI binary (the tests compare
/// against it), a venv under `target/python-venv` with numpy, scipy, pytest,
/// `dask[distributed]`, libigl and maturin, the package installed by pip, then pytest.
///
/// The wheel is built with the `dev` profile here (dependencies and the numeric crates
/// optimised, as for every other test), reusing the test build's artifacts: a release
/// build would rebuild every dependency (about 8 minutes). `pip install ./crates/python`
/// without `MATURIN_PEP517_ARGS` is a release build.
fn python_layer() -> Command {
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

/// `cargo xtask peers spectrum`: the lowest 20 and 100 eigenpairs of horse-gallop frames
/// 1-19 with `spacetime.eigs` beside scipy's `eigsh` (SuperLU, and CHOLMOD where it can
/// be installed), each in its own process (`xtask/peers/spectrum.py`).
fn spectrum_peer() -> ExitCode {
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

/// The peers venv with numpy, scipy, libigl and the package (a release build, as pip
/// gives it to users); its python, or `None` with the reason on stderr.
fn peers_venv_with_package(root: &std::path::Path) -> Option<std::path::PathBuf> {
    let venv = root.join("target/peers-venv");
    let py = venv.join("bin/python");
    if !py.exists() && !succeeds(Command::new("python3").args(["-m", "venv"]).arg(&venv)) {
        eprintln!("peers: could not create a Python venv at {}", venv.display());
        return None;
    }
    let pip = |args: &[&str]| succeeds(Command::new(&py).args(["-m", "pip", "install", "-q"]).args(args));
    let package = root.join("crates/python").display().to_string();
    if !pip(&["numpy", "scipy", "libigl"]) || !pip(&["--force-reinstall", "--no-deps", &package]) {
        eprintln!("peers: pip could not install numpy, scipy, libigl and ./crates/python");
        return None;
    }
    Some(py)
}

/// `cargo xtask peers smoothing`: denoising horse-gallop (first 16 frames) and pcow-60
/// (first 20) with the 3D+t step beside libigl per-frame and scipy temporal filtering,
/// in one run (`xtask/peers/smoothing.py`); the package is installed in the peers venv
/// by pip as users get it (a release build).
fn smoothing_peer() -> ExitCode {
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

/// Runs `cmd` and tells whether it started and exited with success.
fn succeeds(cmd: &mut Command) -> bool {
    cmd.status().is_ok_and(|s| s.success())
}

/// Runs `cmd` and returns its standard output (empty if it could not start).
fn stdout_of(cmd: &mut Command) -> String {
    cmd.output().map(|o| String::from_utf8_lossy(&o.stdout).into_owned()).unwrap_or_default()
}

/// Writes `items` (JSON values, one per line) as a JSON array; a failed write only
/// loses the file, the table is printed anyway.
fn write_json_array(path: &std::path::Path, items: &[String]) {
    let _ = std::fs::write(path, format!("[\n{}\n]\n", items.join(",\n")));
}

fn run(name: &str, cmd: &mut Command, results: &mut Vec<(String, bool, f64)>) -> bool {
    println!("\n==> {name}");
    let t = Instant::now();
    let ok = succeeds(cmd);
    let secs = t.elapsed().as_secs_f64();
    println!("<== {name}: {} ({secs:.1} s)", if ok { "passed" } else { "FAILED" });
    results.push((name.to_string(), ok, secs));
    ok
}

fn workspace_packages() -> String {
    stdout_of(cargo().args(["metadata", "--no-deps", "--format-version", "1"]))
}

fn verify(deep: bool) -> ExitCode {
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

/// `cargo xtask peers`: in one run, the 3D+t assembly (release, 1 and 2 threads) and
/// K calls of libigl's `igl.cotmatrix` (Python package `libigl`, installed by pip into
/// `target/peers-venv`) on the same frames: horse-gallop (where `../shared/data` is
/// present) and a generated 19-frame ellipsoid of 10,242 vertices. Writes
/// `target/peers/assembly.json` and prints a table with the ratios. Then, where asked,
/// the ARAP and solver peers (which use the ellipsoid written here).
fn peers(arap: bool, solvers: bool) -> ExitCode {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let venv = root.join("target/peers-venv");
    let py = venv.join("bin/python");
    if !py.exists() && !succeeds(Command::new("python3").args(["-m", "venv"]).arg(&venv)) {
        eprintln!("peers: could not create a Python venv at {}", venv.display());
        return ExitCode::FAILURE;
    }
    if !succeeds(Command::new(&py).args(["-m", "pip", "install", "-q", "numpy", "scipy", "libigl"])) {
        eprintln!("peers: pip could not install numpy, scipy, libigl");
        return ExitCode::FAILURE;
    }
    let out = root.join("target/peers");
    let ell = out.join("ellipsoid-10242x19");
    let _ = std::fs::create_dir_all(&out);
    let horse = root.join("../shared/data/sequences/horse-gallop");
    let mut ours = cargo();
    ours.args(["run", "--quiet", "--release", "-p", "spacetime-dec", "--example", "assembly_timing", "--"]);
    let mut dirs = Vec::new();
    if horse.is_dir() {
        ours.arg(&horse);
        dirs.push(horse.clone());
    } else {
        eprintln!("peers: {} absent, timing the ellipsoid only", horse.display());
    }
    ours.arg("--write-ellipsoid").arg(&ell);
    dirs.push(ell.clone());
    let ours = stdout_of(&mut ours);
    let theirs =
        stdout_of(Command::new(&py).arg(root.join("xtask/peers/cotmatrix.py")).args(&dirs).env("OMP_NUM_THREADS", "1"));
    let field = json_field;
    let mut json = Vec::new();
    println!("| case | K x V | igl.cotmatrix x K | ours, 1 thread | ratio | ours, 2 threads | ratio |");
    println!("|---|---|---|---|---|---|---|");
    for t in theirs.lines() {
        let case = field(t, "case").unwrap_or_default();
        let igl: f64 = field(t, "igl_cotmatrix_K_calls_s").and_then(|s| s.parse().ok()).unwrap_or(f64::NAN);
        let ours_for = |threads: &str| {
            ours.lines()
                .filter(|l| {
                    field(l, "case").is_some_and(|c| c.starts_with(&case))
                        && field(l, "threads").as_deref() == Some(threads)
                })
                .find_map(|l| field(l, "build_s").and_then(|s| s.parse::<f64>().ok()))
                .unwrap_or(f64::NAN)
        };
        let (o1, o2) = (ours_for("1"), ours_for("2"));
        let kv = format!("{} x {}", field(t, "frames").unwrap_or_default(), field(t, "vertices").unwrap_or_default());
        println!("| {case} | {kv} | {igl:.3} s | {o1:.3} s | {:.2}x | {o2:.3} s | {:.2}x |", o1 / igl, o2 / igl);
        json.push(format!("  {{\"case\": \"{case}\", \"igl_cotmatrix_K_calls_s\": {igl}, \"ours_1_thread_s\": {o1}, \"ours_2_threads_s\": {o2}}}"));
    }
    write_json_array(&out.join("assembly.json"), &json);
    println!("(medians of 7; written to {})", out.join("assembly.json").display());
    if arap {
        arap_peer(&root, &py, &out, &ell);
        paper_size_edit(&out);
    }
    if solvers {
        solver_peer(&root, &py, &out, &ell, &horse);
    }
    ExitCode::SUCCESS
}

/// CHOLMOD for the peers venv: Debian's libsuitesparse-dev and OpenBLAS by apt,
/// scikit-sparse 0.4.16 and MKL by pip; false (with the reason on stderr) where either
/// cannot be had. Debian's CHOLMOD calls whichever `libblas.so.3` is installed: the
/// reference BLAS, alone, makes its supernodal factorisation 7x slower (horse-gallop
/// 1-19: 11.2 s against 1.5 s), so OpenBLAS is installed for a fair comparison.
fn install_cholmod(py: &std::path::Path) -> bool {
    let packages = ["libsuitesparse-dev", "libopenblas0-pthread"];
    let apt_install = || succeeds(Command::new("apt-get").args(["install", "-y", "-q"]).args(packages));
    let installed = apt_install() || (succeeds(Command::new("apt-get").args(["update", "-q"])) && apt_install());
    if !installed {
        eprintln!("peers: apt-get could not install {}; CHOLMOD skipped", packages.join(" and "));
        return false;
    }
    if !succeeds(Command::new(py).args(["-m", "pip", "install", "-q", "scikit-sparse==0.4.16", "mkl"])) {
        eprintln!("peers: pip could not install scikit-sparse==0.4.16 and mkl; CHOLMOD skipped");
        return false;
    }
    true
}

/// The `LD_LIBRARY_PATH` under which Debian's CHOLMOD calls MKL (pip's, in the peers
/// venv) for its BLAS and LAPACK: `libblas.so.3` and `liblapack.so.3` links to
/// `libmkl_rt` in `out/blas`.
fn mkl_library_path(py: &std::path::Path, out: &std::path::Path) -> String {
    let venv_lib = py.parent().and_then(|b| b.parent()).map(|v| v.join("lib")).unwrap_or_default();
    let blas = out.join("blas");
    let _ = std::fs::create_dir_all(&blas);
    for name in ["libblas.so.3", "liblapack.so.3"] {
        let _ = std::fs::remove_file(blas.join(name));
        #[cfg(unix)]
        let _ = std::os::unix::fs::symlink(venv_lib.join("libmkl_rt.so.3"), blas.join(name));
    }
    format!("{}:{}", blas.display(), venv_lib.display())
}

/// Sparse direct and frame-parallel solves beside CHOLMOD (scikit-sparse 0.4.16 over
/// Debian's libsuitesparse-dev, MKL's BLAS through private symlinks, one OpenMP thread),
/// on the soft-constrained stiffness of the ellipsoid and of horse-gallop frames 1-19.
fn solver_peer(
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
    let bin = root.join("target/release/spacetime");
    let timing = root.join("target/release/examples/solver_timing");
    let mut cases: Vec<(String, std::path::PathBuf, usize)> = Vec::new();
    let ell_mtx = out.join("W-ellipsoid-10242x19.mtx");
    if succeeds(
        Command::new(&bin)
            .arg("operator")
            .arg(ell)
            .args(["--alpha", "1", "--matrix", "stiffness", "--out"])
            .arg(&ell_mtx),
    ) {
        cases.push(("ellipsoid 19 x 10242".into(), ell_mtx, 19));
    }
    let mut frames: Vec<std::path::PathBuf> = std::fs::read_dir(horse)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "obj")).collect()
        })
        .unwrap_or_default();
    frames.sort();
    if frames.len() >= 19 {
        let horse_mtx = out.join("W-horse-gallop-1-19.mtx");
        let mut cmd = Command::new(&bin);
        cmd.arg("operator").arg(&frames[0]).arg("--then").args(&frames[1..19]);
        cmd.args(["--alpha", "1", "--matrix", "stiffness", "--out"]).arg(&horse_mtx);
        if succeeds(&mut cmd) {
            cases.push(("horse-gallop 19 x 8431".into(), horse_mtx, 19));
        }
    }
    println!();
    println!("| matrix | solver | threads | analyse | factorise | solve (4) | set-up + solve (spread) | nnz(L) | iterations | residual |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut json = Vec::new();
    for (name, mtx, k) in &cases {
        // Three rounds, each running CHOLMOD and ours on one thread, then on two, each
        // run its own process: the machine's drift falls on both alike.
        let mut runs: Vec<(String, usize, serde_json::Value)> = Vec::new();
        for _round in 0..ROUNDS {
            for threads in [1usize, 2] {
                runs.extend(
                    cholmod_run(py, root, mtx, *k, threads, &mkl_path).into_iter().map(|r| (r.0, threads, r.1)),
                );
                runs.extend(ours_run(&timing, out, mtx, *k, threads).into_iter().map(|r| (r.0, threads, r.1)));
            }
        }
        let mut keys: Vec<(String, usize)> = runs.iter().map(|r| (r.0.clone(), r.1)).collect();
        keys.dedup();
        keys.sort_by(|a, b| a.1.cmp(&b.1).then(a.0.cmp(&b.0)));
        keys.dedup();
        for (solver, threads) in keys {
            let rows: Vec<&serde_json::Value> =
                runs.iter().filter(|r| r.0 == solver && r.1 == threads).map(|r| &r.2).collect();
            let field = |key: &str| median(rows.iter().filter_map(|r| r.get(key).and_then(serde_json::Value::as_f64)));
            let totals: Vec<f64> = rows.iter().filter_map(|r| total_seconds(r)).collect();
            let total = median(totals.iter().copied());
            let spread =
                totals.iter().copied().fold(f64::INFINITY, f64::min)..=totals.iter().copied().fold(0.0, f64::max);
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
    }
    let text = serde_json::to_string_pretty(&json).unwrap_or_default();
    let path = out.join("solvers.json");
    if std::fs::write(&path, text + "\n").is_err() {
        eprintln!("peers: could not write {}", path.display());
    }
    println!("(medians of {ROUNDS} interleaved runs, spread in brackets; written to {})", path.display());
}

/// Interleaved rounds of `peers solvers`.
const ROUNDS: usize = 3;

/// The median of `values` (the upper one of an even count), `None` if empty.
fn median(values: impl Iterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

/// Set-up plus one 4-column solve of a `solver_timing` or `cholmod.py` row.
fn total_seconds(row: &serde_json::Value) -> Option<f64> {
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
fn cholmod_run(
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
fn ours_run(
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
fn parse_rows(text: &str) -> Vec<(String, serde_json::Value)> {
    text.lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l.trim()).ok())
        .map(|r| (solver_name(&r), r))
        .collect()
}

fn solver_name(row: &serde_json::Value) -> String {
    row.get("solver").and_then(serde_json::Value::as_str).unwrap_or("?").to_string()
}

/// Static ARAP beside libigl's `arap` (spokes energy, 10 iterations, three handle
/// regions chosen by xtask/peers/arap.py) on spot.obj and the ellipsoid's first frame:
/// agreement of the results and the time per iteration, in one run; and both results
/// against the script's double-precision repetition of libigl's iteration (libigl's
/// rotations are fitted in single precision), and that repetition with libigl's own
/// single-precision `fit_rotations` against it.
fn arap_peer(root: &std::path::Path, py: &std::path::Path, out: &std::path::Path, ell: &std::path::Path) {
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
        json.push(format!("  {{\"igl\": {}, \"ours\": {}}}", theirs.trim(), ours.trim()));
    }
    write_json_array(&out.join("arap.json"), &json);
    println!("(ours: median of 5 runs; written to {})", out.join("arap.json").display());
}

/// The 4D edit at the paper's size (19 x 10,242, whole mesh as ROI), PCG and direct in
/// one run (the `paper_size_edit` example of spacetime-arap); table and
/// `target/peers/edit.json`.
fn paper_size_edit(out: &std::path::Path) {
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

/// The value of `"key":` in one line of flat JSON (the peers' output), quotes trimmed.
fn json_field(line: &str, key: &str) -> Option<String> {
    let at = line.find(&format!("\"{key}\":"))? + key.len() + 3;
    let rest = line[at..].trim_start();
    let end = rest.find([',', '}']).unwrap_or(rest.len());
    Some(rest[..end].trim().trim_matches('"').to_string())
}

/// [`json_field`] as a number, NaN where absent.
fn json_number(line: &str, key: &str) -> f64 {
    json_field(line, key).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)
}
