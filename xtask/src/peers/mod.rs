//! `cargo xtask peers [part]`: our code beside the peers (libigl, CHOLMOD, scipy) in one
//! run; one module per harness, the shared set-up (the peers venv, CHOLMOD's BLAS) here.

mod arap;
mod smoothing;
mod solvers;
mod spectrum;

pub(crate) use smoothing::smoothing_peer;
pub(crate) use spectrum::spectrum_peer;

use crate::{cargo, stdout_of, succeeds, write_json_array};
use arap::{arap_peer, paper_size_edit};
use solvers::solver_peer;
use std::process::{Command, ExitCode};

/// Which peers [`peers`] runs after the assembly.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Part {
    /// The assembly only.
    Assembly,
    /// The assembly, static ARAP and the paper-size edit.
    Arap,
    /// The assembly and the solvers.
    Solvers,
    /// Everything above.
    All,
}

/// Rounds of the assembly timings, ours then libigl's in each.
const ASSEMBLY_ROUNDS: usize = 5;

/// `cargo xtask peers`: in one run, the 3D+t assembly (release, 1 and 2 threads) and
/// K calls of libigl's `igl.cotmatrix` (Python package `libigl`, installed by pip into
/// `target/peers-venv`) on the same frames: horse-gallop (where `../shared/data` is
/// present) and a generated 19-frame ellipsoid of 10,242 vertices. Writes
/// `target/peers/assembly.json` and prints a table with the ratios, from
/// [`ASSEMBLY_ROUNDS`] rounds of both sides one after the other (the median of the
/// rounds' ratios). Then, where asked,
/// the ARAP and solver peers (which use the ellipsoid written here).
pub(crate) fn peers(part: Part) -> ExitCode {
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
    let mut igl = Command::new(&py);
    igl.arg(root.join("xtask/peers/cotmatrix.py")).args(&dirs).env("OMP_NUM_THREADS", "1");
    // Rounds of ours then theirs, each side's figure the median of its 7 runs: a round
    // sees one phase of a noisy machine, so its ratio is the figure to trust.
    let rounds: Vec<(String, String)> =
        (0..ASSEMBLY_ROUNDS).map(|_| (stdout_of(&mut ours), stdout_of(&mut igl))).collect();
    let field = json_field;
    let mut json = Vec::new();
    println!("| case | K x V | igl.cotmatrix x K | ours, 1 thread | ratio | ours, 2 threads | ratio |");
    println!("|---|---|---|---|---|---|---|");
    for t in rounds.first().map(|(_, theirs)| theirs.as_str()).unwrap_or_default().lines() {
        let case = field(t, "case").unwrap_or_default();
        // Per round: igl's time, and ours on 1 and 2 threads.
        let per_round: Vec<[f64; 3]> = rounds
            .iter()
            .map(|(ours, theirs)| {
                let igl = theirs
                    .lines()
                    .filter(|l| field(l, "case").as_deref() == Some(case.as_str()))
                    .map(|l| json_number(l, "igl_cotmatrix_K_calls_s"))
                    .next()
                    .unwrap_or(f64::NAN);
                let ours_for = |threads: &str| {
                    ours.lines()
                        .filter(|l| {
                            field(l, "case").is_some_and(|c| c.starts_with(&case))
                                && field(l, "threads").as_deref() == Some(threads)
                        })
                        .map(|l| json_number(l, "build_s"))
                        .find(|x| !x.is_nan())
                        .unwrap_or(f64::NAN)
                };
                [igl, ours_for("1"), ours_for("2")]
            })
            .collect();
        let med = |f: &dyn Fn(&[f64; 3]) -> f64| solvers::median(per_round.iter().map(f)).unwrap_or(f64::NAN);
        let (igl, o1, o2) = (med(&|r| r[0]), med(&|r| r[1]), med(&|r| r[2]));
        let ratios = |i: usize| per_round.iter().map(|r| r[i] / r[0]).collect::<Vec<_>>();
        let (r1, r2) = (ratios(1), ratios(2));
        let ratio_median = |r: &[f64]| solvers::median(r.iter().copied()).unwrap_or(f64::NAN);
        let (q1, q2) = (ratio_median(&r1), ratio_median(&r2));
        let kv = format!("{} x {}", field(t, "frames").unwrap_or_default(), field(t, "vertices").unwrap_or_default());
        println!("| {case} | {kv} | {igl:.3} s | {o1:.3} s | {q1:.2}x | {o2:.3} s | {q2:.2}x |");
        json.push(serde_json::json!({"case": case, "igl_cotmatrix_K_calls_s": igl, "ours_1_thread_s": o1,
            "ours_2_threads_s": o2, "ratio_1_thread": q1, "ratio_2_threads": q2,
            "ratio_1_thread_per_round": r1, "ratio_2_threads_per_round": r2}));
    }
    write_json_array(&out.join("assembly.json"), &json);
    println!(
        "(medians of {ASSEMBLY_ROUNDS} rounds, each side's time in a round the median of 7 runs; a ratio is the median of \
         the rounds' ratios; written to {})",
        out.join("assembly.json").display()
    );
    if matches!(part, Part::All | Part::Arap) {
        arap_peer(&root, &py, &out, &ell);
        paper_size_edit(&out);
    }
    if matches!(part, Part::All | Part::Solvers) {
        solver_peer(&root, &py, &out, &ell, &horse);
    }
    ExitCode::SUCCESS
}

/// The peers venv with numpy, scipy, libigl and the package (a release build, as pip
/// gives it to users); its python, or `None` with the reason on stderr.
pub(crate) fn peers_venv_with_package(root: &std::path::Path) -> Option<std::path::PathBuf> {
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

/// CHOLMOD for the peers venv: Debian's libsuitesparse-dev and OpenBLAS by apt,
/// scikit-sparse 0.4.16 and MKL by pip; false (with the reason on stderr) where either
/// cannot be had. Debian's CHOLMOD calls whichever `libblas.so.3` is installed: the
/// reference BLAS, alone, makes its supernodal factorisation 7x slower (horse-gallop
/// 1-19: 11.2 s against 1.5 s), so OpenBLAS is installed for a fair comparison.
pub(crate) fn install_cholmod(py: &std::path::Path) -> bool {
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

/// The `lib` folder of the venv whose interpreter is `py` (`venv/bin/python`).
fn venv_lib(py: &std::path::Path) -> std::path::PathBuf {
    py.parent().and_then(|b| b.parent()).map(|v| v.join("lib")).unwrap_or_default()
}

/// MKL's single dynamic library, `libmkl_rt`, as pip installs it in the venv of `py`.
pub(crate) fn mkl_runtime(py: &std::path::Path) -> std::path::PathBuf {
    venv_lib(py).join("libmkl_rt.so.3")
}

/// The `LD_LIBRARY_PATH` under which Debian's CHOLMOD calls MKL (pip's, in the peers
/// venv) for its BLAS and LAPACK: `libblas.so.3` and `liblapack.so.3` links to
/// `libmkl_rt` in `out/blas`.
pub(crate) fn mkl_library_path(py: &std::path::Path, out: &std::path::Path) -> String {
    let venv_lib = venv_lib(py);
    let blas = out.join("blas");
    let _ = std::fs::create_dir_all(&blas);
    for name in ["libblas.so.3", "liblapack.so.3"] {
        let _ = std::fs::remove_file(blas.join(name));
        #[cfg(unix)]
        let _ = std::os::unix::fs::symlink(mkl_runtime(py), blas.join(name));
    }
    format!("{}:{}", blas.display(), venv_lib.display())
}

/// The JSON object on one line of a peer's output (`Null` where the line is not JSON).
pub(crate) fn json_line(line: &str) -> serde_json::Value {
    serde_json::from_str(line.trim()).unwrap_or(serde_json::Value::Null)
}

/// The value of `key` in a peer's JSON line as text: a string as it is, any other value
/// as JSON; `None` where absent.
pub(crate) fn json_field(line: &str, key: &str) -> Option<String> {
    match json_line(line).get(key)? {
        serde_json::Value::String(s) => Some(s.clone()),
        other => Some(other.to_string()),
    }
}

/// The number at `key` in a peer's JSON line, NaN where absent or not a number.
pub(crate) fn json_number(line: &str, key: &str) -> f64 {
    json_line(line).get(key).and_then(serde_json::Value::as_f64).unwrap_or(f64::NAN)
}
