//! The CLI never loses a file: every writing command refuses outputs that name an input
//! (by any alias) or a node that is not a regular file, with exit code 1 and one line,
//! and leaves every input byte for byte as it was; values out of the finite range are
//! refused the same way, with nothing written.

#![cfg(unix)]

use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn spacetime(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_spacetime")).args(args).output().unwrap()
}

fn one_line_error(o: &Output, args: &[&str]) -> String {
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
    assert_eq!(e.lines().count(), 1, "{args:?}: one line: {e}");
    assert!(e.starts_with("error: ") && !e.contains("panicked") && !e.contains("internal error"), "{e}");
    e
}

/// A sequence directory, an edit file, and a snapshot of every input's bytes.
struct Setup {
    _dir: tempfile::TempDir,
    root: PathBuf,
    seq: PathBuf,
    edit: PathBuf,
    frames: Vec<PathBuf>,
}

impl Setup {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().to_path_buf();
        let seq = root.join("seq");
        let o = spacetime(&["fixture", "bending-bar", "--frames", "3", "--out", seq.to_str().unwrap()]);
        assert!(o.status.success());
        let edit = root.join("edit.json");
        std::fs::write(
            &edit,
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [0]}, "translate": [0.1, 0, 0]}]}"#,
        )
        .unwrap();
        let frames = (0..3).map(|k| seq.join(format!("{k:04}.obj"))).collect();
        Self { _dir: dir, root, seq, edit, frames }
    }

    /// The inputs of `command` (the edit file is an input of `edit` only).
    fn inputs(&self, command: &str) -> Vec<(PathBuf, Vec<u8>)> {
        let mut v: Vec<PathBuf> = self.frames.clone();
        if command == "edit" {
            v.push(self.edit.clone());
        }
        v.into_iter().map(|p| (p.clone(), std::fs::read(&p).unwrap())).collect()
    }

    fn assert_unchanged(&self, before: &[(PathBuf, Vec<u8>)]) {
        for (p, b) in before {
            assert!(std::fs::symlink_metadata(p).unwrap().is_file(), "{} is still a regular file", p.display());
            assert_eq!(&std::fs::read(p).unwrap(), b, "{} changed", p.display());
        }
        let names: Vec<String> =
            std::fs::read_dir(&self.seq).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
        assert_eq!(names.len(), 3, "nothing added to the input directory: {names:?}");
    }

    /// Every writing command with `out` as its output (`--out`, or `--report`).
    fn commands(&self, out: &str) -> Vec<Vec<String>> {
        let (seq, edit) = (self.seq.to_str().unwrap().to_string(), self.edit.to_str().unwrap().to_string());
        let fresh = self.root.join("fresh-out").to_str().unwrap().to_string();
        let v = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<String>>();
        vec![
            v(&["operator", &seq, "--alpha", "1", "--out", out]),
            v(&["render", &seq, "--out", out, "--size", "32", "--columns", "2"]),
            v(&["export-gltf", &seq, "--out", out]),
            v(&["view", &seq, "--out", out]),
            v(&["edit", &seq, "--edit", &edit, "--out", out]),
            v(&["edit", &seq, "--edit", &edit, "--out", &fresh, "--report", out]),
            v(&["smooth", &seq, "--alpha-relative", "1", "--strength", "0.5", "--out", out]),
            v(&["smooth", &seq, "--alpha-relative", "1", "--strength", "0.5", "--out", &fresh, "--report", out]),
            v(&["noise", &seq, "--sigma", "0.01", "--out", out]),
        ]
    }
}

#[test]
fn no_command_overwrites_an_input_through_any_alias() {
    let s = Setup::new();
    std::fs::create_dir(s.root.join("sub")).unwrap();
    std::os::unix::fs::symlink(&s.frames[1], s.root.join("link.obj")).unwrap();
    std::os::unix::fs::symlink(&s.seq, s.root.join("seqlink")).unwrap();
    std::fs::hard_link(&s.frames[2], s.root.join("hard.obj")).unwrap();
    let aliases = [
        s.frames[0].clone(),
        s.root.join("sub/../seq/0001.obj"),
        s.root.join("new/../seq/0001.obj"),
        s.root.join("link.obj"),
        s.root.join("seqlink/0002.obj"),
        s.root.join("hard.obj"),
        s.edit.clone(),
    ];
    for alias in &aliases {
        for args in s.commands(alias.to_str().unwrap()) {
            let a: Vec<&str> = args.iter().map(|x| x.as_str()).collect();
            if alias == &s.edit && a[0] != "edit" {
                continue; // not an input of this command
            }
            let before = s.inputs(a[0]);
            let e = one_line_error(&spacetime(&a), &a);
            assert!(
                e.contains("refusing to overwrite an input")
                    || e.contains("directory")
                    || e.contains("not a directory"),
                "{a:?}: {e}"
            );
            s.assert_unchanged(&before);
        }
    }
    // A new frame-named file or directory inside the input's directory would join it.
    let inside = s.seq.join("new.obj");
    for args in s.commands(inside.to_str().unwrap()) {
        let a: Vec<&str> = args.iter().map(|x| x.as_str()).collect();
        let e = one_line_error(&spacetime(&a), &a);
        assert!(e.contains("would join that sequence"), "{a:?}: {e}");
        s.assert_unchanged(&s.inputs(a[0]));
    }
    // The sequence directory itself, through a link, and through `..` after
    // directories that do not exist yet, as each directory output. `seq/new/..` was
    // taken for a new directory: `new` was created and every frame replaced.
    let dirs = [
        s.seq.clone(),
        s.root.join("seqlink"),
        s.root.join("sub/../seq"),
        s.seq.join("new/.."),
        s.root.join("a/b/../../seq"),
    ];
    for dir in dirs {
        let d = dir.to_str().unwrap();
        for args in s.commands(d).into_iter().filter(|a| matches!(a[0].as_str(), "edit" | "smooth" | "noise")) {
            let a: Vec<&str> = args.iter().map(|x| x.as_str()).collect();
            if a.contains(&"--report") {
                continue;
            }
            let before = s.inputs(a[0]);
            let e = one_line_error(&spacetime(&a), &a);
            assert!(e.contains("is the sequence directory"), "{a:?}: {e}");
            s.assert_unchanged(&before);
        }
    }
}

#[test]
fn outputs_that_are_not_regular_files_are_refused() {
    let s = Setup::new();
    let fifo = s.root.join("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let dir = s.root.join("a-dir");
    std::fs::create_dir(&dir).unwrap();
    let before = s.inputs("edit");
    for out in [fifo.as_path(), dir.as_path(), Path::new("/dev/null")] {
        for args in s.commands(out.to_str().unwrap()) {
            let a: Vec<&str> = args.iter().map(|x| x.as_str()).collect();
            let o = spacetime(&a);
            if matches!(a[0], "edit" | "smooth" | "noise") && out == dir.as_path() && !a.contains(&"--report") {
                assert!(o.status.success(), "an existing empty directory takes the edited frames");
                continue;
            }
            let e = one_line_error(&o, &a);
            assert!(e.contains("not a regular file") || e.contains("not a directory"), "{a:?}: {e}");
        }
    }
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
    s.assert_unchanged(&before);
}

#[test]
fn values_out_of_range_are_refused_with_nothing_written() {
    let s = Setup::new();
    let seq = s.seq.to_str().unwrap();
    let out = s.root.join("W.mtx");
    let o = out.to_str().unwrap();
    for (args, needle) in [
        (vec!["operator", seq, "--fps", "1e-300", "--alpha", "1", "--out", o], "outside 1e-120 .. 1e120"),
        (vec!["operator", seq, "--times", "0,1e-300,2e-300", "--alpha", "1", "--out", o], "time step 1e-300"),
        (vec!["operator", seq, "--alpha", "1e300", "--out", o], "outside 1e-120 .. 1e120"),
        (
            vec!["operator", seq, "--fps", "1e-300", "--alpha-relative", "1", "--out", o],
            "relative alpha 1 gives alpha = 0",
        ),
        (vec!["operator", seq, "--alpha", "-1", "--out", o], "alpha must be positive"),
        (vec!["render", seq, "--out", o, "--columns", "0"], "--columns"),
        (vec!["render", seq, "--out", o, "--size", "4294967295"], "16..=4096"),
        (vec!["fixture", "bar", "--frames", "100000000", "--out", o], "1..=10000"),
        // 1.6 G vertex-frames: an allocation failure (an abort) before this limit.
        (
            vec!["fixture", "wobbling-sphere", "--subdivisions", "7", "--frames", "10000", "--out", o],
            "163842 vertices, so 10000 frames would be 1638420000 vertex-frames (39.3 GB of positions); \
             at most 50000000 are generated: at most 305 frames at this subdivision",
        ),
    ] {
        let e = one_line_error(&spacetime(&args), &args);
        assert!(e.contains(needle), "{args:?}: {e}");
        if args.contains(&"--fps") || args.contains(&"--times") {
            // Each names the sequence whose times they are.
            assert!(e.starts_with(&format!("error: {seq}: ")), "{args:?}: {e}");
        }
        assert!(!out.exists(), "{args:?} wrote {o}");
    }
    // Negative times are times like any other.
    let ok = spacetime(&["info", seq, "--times", "-4,-3,-2", "--json"]);
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    // Coordinates at 1e200: refused at reading, with the range, instead of printing inf.
    let big = s.root.join("big.obj");
    std::fs::write(&big, "v 0 0 0\nv 1e200 0 0\nv 0 1e200 0\nf 1 2 3\n").unwrap();
    let e = one_line_error(&spacetime(&["info", big.to_str().unwrap()]), &["info"]);
    assert!(e.contains("vertex 1") && e.contains("|x| <= 1e100"), "{e}");
    // A handle moved far beyond the mesh names the field and the scale.
    let edit = s.root.join("far.json");
    std::fs::write(&edit, r#"{"keyframe": 1, "handles": [{"select": {"vertices": [0]}, "translate": [1e200, 0, 0]}]}"#)
        .unwrap();
    let far = s.root.join("far");
    let args = ["edit", seq, "--edit", edit.to_str().unwrap(), "--out", far.to_str().unwrap()];
    let e = one_line_error(&spacetime(&args), &args);
    assert!(e.contains("handles[0].translate: is too large for the mesh's scale") && e.contains("1e200"), "{e}");
    assert!(!s.root.join("far").exists());
}

#[test]
fn a_sequence_is_not_written_over_other_frames_unless_forced() {
    let s = Setup::new();
    let out = s.root.join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("stale.obj"), "v 0 0 0\n").unwrap();
    let args = ["edit", s.seq.to_str().unwrap(), "--edit", s.edit.to_str().unwrap(), "--out", out.to_str().unwrap()];
    let e = one_line_error(&spacetime(&args), &args);
    assert!(e.contains("stale.obj") && e.contains("--force"), "{e}");
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1);
    let mut forced = args.to_vec();
    forced.push("--force");
    let run = spacetime(&forced);
    assert!(run.status.success());
    // Forced, the write says which files will join it.
    let note = String::from_utf8_lossy(&run.stderr);
    assert!(note.starts_with("note: ") && note.contains("1 other frame file(s) (stale.obj)"), "{note}");
    assert_eq!(note.lines().count(), 1, "{note}");
    // Two inputs of one name.
    let (a, b) = (s.root.join("a"), s.root.join("b"));
    std::fs::create_dir(&a).unwrap();
    std::fs::create_dir(&b).unwrap();
    std::fs::copy(&s.frames[0], a.join("f.obj")).unwrap();
    std::fs::copy(&s.frames[1], b.join("f.obj")).unwrap();
    let edit0 = s.root.join("e0.json");
    std::fs::write(&edit0, r#"{"keyframe": 0, "handles": [{"select": {"vertices": [0]}, "translate": [0.1, 0, 0]}]}"#)
        .unwrap();
    let af = a.join("f.obj");
    let bf = b.join("f.obj");
    let o2 = s.root.join("o2");
    let args = [
        "edit",
        af.to_str().unwrap(),
        "--then",
        bf.to_str().unwrap(),
        "--edit",
        edit0.to_str().unwrap(),
        "--out",
        o2.to_str().unwrap(),
    ];
    let e = one_line_error(&spacetime(&args), &args);
    assert!(e.contains("frames 0 and 1 would both be written as 'f.obj'"), "{e}");
    assert!(!o2.exists());
    // Frames listed out of their names' natural order: written under those names they
    // would read back in another order (`z.obj --then a.obj` as `a.obj`, `z.obj`), so
    // `smooth` and `noise` refuse them before any work, as `edit` does.
    let (z, a0) = (s.root.join("z.obj"), s.root.join("a0.obj"));
    std::fs::copy(&s.frames[0], &z).unwrap();
    std::fs::copy(&s.frames[1], &a0).unwrap();
    let o3 = s.root.join("o3");
    let (z, a0, o3s) = (z.to_str().unwrap(), a0.to_str().unwrap(), o3.to_str().unwrap());
    for args in [
        vec!["smooth", z, "--then", a0, "--alpha", "1", "--strength", "1", "--out", o3s],
        vec!["noise", z, "--then", a0, "--sigma", "0.01", "--out", o3s],
        vec!["edit", z, "--then", a0, "--edit", edit0.to_str().unwrap(), "--out", o3s],
    ] {
        let e = one_line_error(&spacetime(&args), &args);
        assert!(e.contains("frame 1, 'a0.obj', would sort before frame 0, 'z.obj'"), "{e}");
        assert!(!o3.exists());
    }
}

/// The extension of a fresh output of each of [`Setup::commands`], in order: a file's
/// names its format (a directory's is free). The edit file, `edit.json`, is a fresh
/// output only for a report.
const FRESH_EXTENSIONS: [&str; 9] = ["mtx", "png", "glb", "html", "out", "json", "out", "json", "out"];

proptest! {
    #![proptest_config(ProptestConfig { cases: if std::env::var_os("SPACETIME_DEEP").is_some() { 320 } else { 40 }, failure_persistence: None, ..ProptestConfig::default() })]
    /// Random output paths (inputs, aliases, links, `..` through directories not yet
    /// made, directories, FIFOs, devices, fresh paths) for every writing command: inputs
    /// never change, and a refused output is one line with exit code 1.
    #[test]
    fn random_output_paths_never_change_an_input(command in 0usize..9, target in 0usize..15) {
        let s = Setup::new();
        std::fs::create_dir(s.root.join("sub")).unwrap();
        std::os::unix::fs::symlink(&s.frames[0], s.root.join("link.obj")).unwrap();
        std::os::unix::fs::symlink(s.root.join("nowhere"), s.root.join("dangling.obj")).unwrap();
        std::os::unix::fs::symlink(&s.seq, s.root.join("seqlink")).unwrap();
        assert!(Command::new("mkfifo").arg(s.root.join("fifo")).status().unwrap().success());
        // A device node of our own where we may make one (root), else /dev/null.
        let device = s.root.join("device");
        let made = Command::new("mknod").arg(&device).args(["c", "1", "3"]).status().map(|st| st.success()).unwrap_or(false);
        let device = if made { device } else { PathBuf::from("/dev/null") };
        let targets = [
            s.frames[1].clone(),
            s.root.join("seq/../seq/./0002.obj"),
            s.root.join("link.obj"),
            s.root.join("seqlink/0000.obj"),
            s.edit.clone(),
            s.seq.clone(),
            s.root.join("fifo"),
            device,
            s.root.join("sub"),
            s.root.join("dangling.obj"),
            s.root.join(format!("fresh.{}", FRESH_EXTENSIONS[command])),
            s.root.join(format!("sub/fresh.{}", FRESH_EXTENSIONS[command])),
            s.root.join("seq/new.obj"),
            s.seq.join("new/.."),
            s.root.join("new/../seq/0001.obj"),
        ];
        let out = targets[target].to_str().unwrap().to_string();
        let args = s.commands(&out).swap_remove(command);
        let a: Vec<&str> = args.iter().map(|x| x.as_str()).collect();
        let before = s.inputs(a[0]);
        let o = spacetime(&a);
        if !o.status.success() {
            one_line_error(&o, &a);
        }
        let writes_a_directory = matches!(a[0], "edit" | "smooth" | "noise") && !a.contains(&"--report");
        let fresh = (10..12).contains(&target)
            || (target == 8 && writes_a_directory)
            || (target == 4 && a[0] == "smooth" && a.contains(&"--report"));
        prop_assert_eq!(o.status.success(), fresh, "{:?}: {}", a, String::from_utf8_lossy(&o.stderr));
        s.assert_unchanged(&before);
    }
}

/// A long sequence is written under a small limit of open files: the staged frames are
/// closed once written (kept open, 300 frames under a limit of 128 failed at frame 124
/// with "too many open files"; the usual limit is 1,024), and written again over
/// themselves (their backups are closed too).
#[test]
fn a_long_sequence_is_written_under_a_small_open_file_limit() {
    let d = tempfile::tempdir().unwrap();
    let (long, out) = (d.path().join("long"), d.path().join("out"));
    let bin = env!("CARGO_BIN_EXE_spacetime");
    let o = spacetime(&["fixture", "bar", "--frames", "300", "--out", long.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for sigma in ["0.001", "0.002"] {
        let script = format!("ulimit -n 64 && exec \"$0\" noise \"$1\" --sigma {sigma} --out \"$2\"");
        let o = Command::new("sh")
            .args(["-c", &script, bin, long.to_str().unwrap(), out.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(o.status.success(), "sigma {sigma}: {}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 300);
    }
}

/// Every file of `dir`, hidden ones included, by name.
fn files_of(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| (e.file_name().into_string().unwrap(), std::fs::read(e.path()).unwrap()))
        .collect()
}

/// A signal (Ctrl-C's SIGINT, SIGTERM, SIGHUP) while a sequence is written over an
/// earlier one leaves all of the new frames or all of the old, and nothing else: killed
/// while staging, a 3,000-frame write left 2,000 hidden temporary files; killed while
/// renaming, 2,960 old frames beside 40 new ones and 40 backups. Signalled at several
/// points of the run, each run must leave one whole set (the old one where the run says
/// it was interrupted while staging, the new one where while renaming), and at least one
/// SIGTERM must have come while files were staged.
#[test]
fn a_signal_while_writing_leaves_all_outputs_or_none() {
    use std::os::unix::process::ExitStatusExt;
    let d = tempfile::tempdir().unwrap();
    let path = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let (long, old, new, out) = (path("long"), path("old"), path("new"), path("out"));
    let o = spacetime(&["fixture", "bar", "--frames", "1000", "--out", &long]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let noise =
        |seed: &str, to: &str| ["noise", &long, "--sigma", "0.01", "--seed", seed, "--out", to].map(String::from);
    assert!(spacetime(&noise("1", &old).each_ref().map(String::as_str)).status.success());
    let started = std::time::Instant::now();
    assert!(spacetime(&noise("2", &new).each_ref().map(String::as_str)).status.success());
    let run_time = started.elapsed();
    let (old_files, new_files) = (files_of(Path::new(&old)), files_of(Path::new(&new)));
    assert_ne!(old_files, new_files);
    let mut interrupted_while_staging = 0;
    // SIGTERM in even rounds: a process started in the background, or under nohup,
    // ignores SIGINT or SIGHUP, and so do its children.
    let fractions = [0.15, 0.3, 0.45, 0.6, 0.75, 0.9, 1.0, 0.5, 0.35];
    for (round, fraction) in fractions.into_iter().enumerate() {
        let signal = [libc::SIGTERM, libc::SIGINT, libc::SIGTERM, libc::SIGHUP][round % 4];
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir(&out).unwrap();
        for (name, bytes) in &old_files {
            std::fs::write(Path::new(&out).join(name), bytes).unwrap();
        }
        let child = Command::new(env!("CARGO_BIN_EXE_spacetime"))
            .args(noise("2", &out))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(run_time.mul_f64(fraction));
        // SAFETY: a plain kill(2) of our own child, which is not yet waited for.
        unsafe { libc::kill(child.id() as libc::pid_t, signal) };
        let o = child.wait_with_output().unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        let left = files_of(Path::new(&out));
        let what = format!("round {round} (signal {signal} at {fraction} of {run_time:?}): {:?}, {e}", o.status);
        assert!(left == old_files || left == new_files, "{what}: {} files, neither set", left.len());
        assert!(o.status.success() || o.status.signal() == Some(signal), "{what}");
        if e.starts_with("note: interrupted by") {
            assert!(left == new_files, "{what}: interrupted while renaming, the renames are finished");
        }
        if e.starts_with("error: interrupted by") {
            assert_eq!(o.status.signal(), Some(signal), "{what}: ends by the signal");
            assert!(left == old_files, "{what}: interrupted while staging, the old frames stay");
            assert_eq!(e.lines().count(), 1, "{what}");
            interrupted_while_staging += usize::from(signal == libc::SIGTERM);
        }
    }
    assert!(interrupted_while_staging >= 1, "no SIGTERM came while frames were staged");
}
