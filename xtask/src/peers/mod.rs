//! `cargo xtask peers [part]`: our code beside the peers (libigl, CHOLMOD, scipy) in one
//! run; one module per harness, the shared set-up (the peers venv, CHOLMOD's BLAS) here.

mod arap;
mod smoothing;
mod solvers;
mod spectrum;

pub(crate) use smoothing::smoothing_peer;
pub(crate) use spectrum::spectrum_peer;

use crate::{cargo, succeeds, write_json_array};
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

/// Timed triples per case: libigl's K calls, ours on 1 thread, ours on 2, one after
/// the other in an order that rotates, each timed run after an untimed one of its own.
const ASSEMBLY_TRIPLES: usize = 15;

/// Untimed runs of each side before the triples (the first build pays the page faults).
const ASSEMBLY_WARM_UP: usize = 2;

/// `cargo xtask peers`: in one run, the 3D+t assembly (release, 1 and 2 threads) and
/// K calls of libigl's `igl.cotmatrix` (Python package `libigl`, installed by pip into
/// `target/peers-venv`) on the same frames: horse-gallop (where `../shared/data` is
/// present) and a generated 19-frame ellipsoid of 10,242 vertices. Writes
/// `target/peers/assembly.json` and prints a table with the ratios. Both sides run as
/// timing servers (`--serve`: their data loaded once, one timing per request), and
/// each ratio is the median of [`ASSEMBLY_TRIPLES`] timings taken back to back, so that
/// both sides of a ratio see the same phase of a noisy machine. Then, where asked,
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
    ours.arg("--write-ellipsoid").arg(&ell).arg("--serve");
    dirs.push(ell.clone());
    // Ours first: it writes the ellipsoid that libigl reads.
    let Some(mut ours) = TimingServer::start(&mut ours) else {
        eprintln!("peers: the assembly_timing example did not start");
        return ExitCode::FAILURE;
    };
    let mut igl = Command::new(&py);
    igl.arg(root.join("xtask/peers/cotmatrix.py")).arg("--serve").args(&dirs).env("OMP_NUM_THREADS", "1");
    let Some(mut igl) = TimingServer::start(&mut igl) else {
        eprintln!("peers: xtask/peers/cotmatrix.py did not start");
        return ExitCode::FAILURE;
    };
    let mut json = Vec::new();
    println!("| case | K x V | igl.cotmatrix x K | ours, 1 thread | ratio | ours, 2 threads | ratio |");
    println!("|---|---|---|---|---|---|---|");
    for header in ours.cases.clone() {
        let case = json_field(&header, "case").unwrap_or_default();
        let time = |side: usize, ours: &mut TimingServer, igl: &mut TimingServer| match side {
            0 => igl.time(&case, 1),
            1 => ours.time(&case, 1),
            _ => ours.time(&case, 2),
        };
        for _ in 0..ASSEMBLY_WARM_UP {
            for side in 0..3 {
                time(side, &mut ours, &mut igl);
            }
        }
        // Per triple: igl's time, and ours on 1 and 2 threads.
        let triples: Vec<[f64; 3]> = (0..ASSEMBLY_TRIPLES)
            .map(|i| {
                let mut t = [f64::NAN; 3];
                for j in 0..3 {
                    let side = (i + j) % 3;
                    // Each timed run right after an untimed one of the same side: its
                    // data in cache, as in a run of several (the other side's run
                    // between would evict it, and cost libigl's 10 MB ellipsoid 1.7x).
                    time(side, &mut ours, &mut igl);
                    t[side] = time(side, &mut ours, &mut igl);
                }
                t
            })
            .collect();
        let med = |i: usize| solvers::median(triples.iter().map(|t| t[i])).unwrap_or(f64::NAN);
        let (igl_s, o1, o2) = (med(0), med(1), med(2));
        let ratios = |i: usize| triples.iter().map(|t| t[i] / t[0]).collect::<Vec<_>>();
        let (r1, r2) = (ratios(1), ratios(2));
        let ratio_median = |r: &[f64]| solvers::median(r.iter().copied()).unwrap_or(f64::NAN);
        let (q1, q2) = (ratio_median(&r1), ratio_median(&r2));
        let (k, v) =
            (json_field(&header, "frames").unwrap_or_default(), json_field(&header, "vertices").unwrap_or_default());
        println!("| {case} | {k} x {v} | {igl_s:.3} s | {o1:.3} s | {q1:.2}x | {o2:.3} s | {q2:.2}x |");
        json.push(serde_json::json!({"case": case, "igl_cotmatrix_K_calls_s": igl_s, "ours_1_thread_s": o1,
            "ours_2_threads_s": o2, "ratio_1_thread": q1, "ratio_2_threads": q2,
            "ratio_1_thread_per_pair": r1, "ratio_2_threads_per_pair": r2}));
    }
    drop((ours, igl));
    write_json_array(&out.join("assembly.json"), &json);
    println!(
        "(medians of {ASSEMBLY_TRIPLES} timings of each, taken in turn in a rotating order, each after an untimed \
         run of its own; a ratio is the median of the {ASSEMBLY_TRIPLES} ratios; written to {})",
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

/// A timing program in its `--serve` mode (the `assembly_timing` example,
/// `xtask/peers/cotmatrix.py`): its cases' header lines, then one timing per request.
struct TimingServer {
    child: std::process::Child,
    input: Option<std::process::ChildStdin>,
    output: std::io::BufReader<std::process::ChildStdout>,
    /// One JSON object per case (`case`, `frames`, `vertices`).
    cases: Vec<String>,
}

impl TimingServer {
    /// Starts `cmd` and reads its header up to `ready`; `None` if it did not get there.
    fn start(cmd: &mut Command) -> Option<Self> {
        use std::io::BufRead;
        use std::process::Stdio;
        let mut child = cmd.stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().ok()?;
        let (input, output) = (child.stdin.take(), child.stdout.take());
        let mut server = Self { child, input, output: std::io::BufReader::new(output?), cases: Vec::new() };
        loop {
            let mut line = String::new();
            if server.output.read_line(&mut line).ok()? == 0 {
                return None;
            }
            match line.trim() {
                "ready" => return Some(server),
                header => server.cases.push(header.to_string()),
            }
        }
    }

    /// The seconds of one run of `case` on `threads` threads (NaN if it gave none).
    fn time(&mut self, case: &str, threads: usize) -> f64 {
        use std::io::{BufRead, Write};
        let asked =
            self.input.as_mut().is_some_and(|i| writeln!(i, "{case} {threads}").and_then(|_| i.flush()).is_ok());
        let mut line = String::new();
        if !asked || self.output.read_line(&mut line).is_err() {
            return f64::NAN;
        }
        line.trim().parse().unwrap_or(f64::NAN)
    }
}

impl Drop for TimingServer {
    /// Its input closed, the server ends; waited for.
    fn drop(&mut self) {
        self.input = None;
        let _ = self.child.wait();
    }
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
