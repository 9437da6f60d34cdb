//! End-to-end runs of the `spacetime` binary: output, exit codes, one-line errors.

use std::path::Path;
use std::process::{Command, Output};

fn spacetime(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_spacetime")).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A failing run: exit code 1, a single `error:` line, no panic.
fn fails_with(args: &[&str], needle: &str) {
    let o = spacetime(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
    assert_eq!(e.lines().count(), 1, "one line: {e}");
    assert!(e.starts_with("error: ") && e.contains(needle), "{args:?}: {e}");
    assert!(!e.contains("panicked") && !e.contains("internal error"), "{e}");
}

fn fixture(dir: &Path, name: &str, frames: usize) -> String {
    let out = dir.join(name);
    let o = spacetime(&["fixture", name, "--frames", &frames.to_string(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    out.to_str().unwrap().to_string()
}

#[test]
fn info_json_describes_a_fixture() {
    let d = tempfile::tempdir().unwrap();
    let seq = fixture(d.path(), "twisting-cylinder", 12);
    let o = spacetime(&["info", &seq, "--json", "--fps", "24"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["frames"], 12);
    assert_eq!(j["vertices"], 272);
    assert_eq!(j["faces"], 512);
    assert_eq!(j["boundary_edges"], 32);
    assert_eq!(j["boundary_loops"], 2);
    assert_eq!(j["closed"], false);
    assert_eq!(j["euler_characteristic"], 0);
    assert_eq!(j["genus"], 0);
    assert_eq!(j["frame_files"][10], "0010.obj");
    assert_eq!(j["times"][3], 3.0 / 24.0);
    assert_eq!(j["motion"].as_array().unwrap().len(), 11);
    assert_eq!(j["complex"]["temporal_edges"], 11 * 272);
}

/// A directory whose frame numbers jump (a file missing) is read, with a note on
/// standard error naming the jump; not where the times are given, nor with none.
#[test]
fn a_gap_in_the_frame_numbers_is_noted() {
    let d = tempfile::tempdir().unwrap();
    let seq = fixture(d.path(), "bar", 4);
    let o = spacetime(&["info", &seq, "--json"]);
    assert!(o.status.success() && stderr(&o).is_empty(), "{}", stderr(&o));
    std::fs::remove_file(Path::new(&seq).join("0002.obj")).unwrap();
    let o = spacetime(&["info", &seq, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["frames"], 3);
    assert_eq!(
        stderr(&o),
        format!(
            "note: {seq}: the frame numbers step by 1 but jump from 1 to 3 (0001.obj to 0003.obj): 1 frame file(s) \
             may be missing there; frames are timed by position, not number (0003.obj is frame 2), so that time \
             step is as long as the others\n"
        )
    );
    let o = spacetime(&["info", &seq, "--times", "0,1,3"]);
    assert!(o.status.success() && stderr(&o).is_empty(), "{}", stderr(&o));
}

#[test]
fn bad_inputs_are_one_line_errors() {
    let d = tempfile::tempdir().unwrap();
    fails_with(&["info", d.path().join("missing").to_str().unwrap()], "no such file or directory");
    let empty = d.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    fails_with(&["info", empty.to_str().unwrap()], "no frame files");
    let seq = fixture(d.path(), "bar", 3);
    fails_with(&["info", &seq, "--times", "0,1"], "3 frames");
    fails_with(&["info", &seq, "--fps", "-2"], "frame rate");
    // A value that looks like a negative number meets the option's own check, not
    // "unexpected argument '-3' found".
    let o = d.path().join("o");
    let o = o.to_str().unwrap();
    fails_with(
        &["spectrum", &seq, "--alpha", "1", "--count", "-3", "--out", o],
        "invalid value '-3' for '--count <COUNT>': -3 is negative: a whole number in 1..=2000",
    );
    fails_with(
        &["smooth", &seq, "--alpha", "1", "--strength", "1", "--fixed-frames", "-1", "--out", o],
        "invalid value '-1' for '--fixed-frames <FIXED_FRAMES>'",
    );
    let many: Vec<String> = (1..=65).map(|t| t.to_string()).collect();
    let many = many.join(",");
    for (hks, needle) in
        [(many.as_str(), "--hks: at most 64 times, got 65"), ("1,2,1", "hks: times 0 and 2 are both 1")]
    {
        fails_with(&["spectrum", &seq, "--alpha", "1", "--count", "3", "--hks", hks, "--out", o], needle);
    }
    fails_with(
        &["fixture", "bar", "--frames", "-1", "--out", o],
        "invalid value '-1' for '--frames <FRAMES>': -1 is negative: a whole number in 1..=10000",
    );
    let frame = format!("{seq}/0000.obj");
    for args in [["info", &seq, "--then", &frame], ["info", &frame, "--then", &seq]] {
        fails_with(&args, &format!("{seq}: is a directory; with --then, SEQ and every --then are frame files"));
    }
    // A list may have spaces after its commas (" 1" used to be "invalid float literal").
    let o = spacetime(&["info", &seq, "--times", "0, 0.5, 2"]);
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stdout).contains("times          0 .. 2"),
        "{}",
        stderr(&o)
    );
    fails_with(
        &["info", &seq, "--times", "0, x, 2"],
        "invalid value ' x' for '--times <TIMES>': invalid float literal",
    );
    // A literal beyond a double's range names itself; it read as inf or 0, and the
    // value's check said "got inf" / "got 0", values never typed.
    fails_with(
        &["info", &seq, "--times", "0, 1e400, 2"],
        "invalid value ' 1e400' for '--times <TIMES>': 1e400 is beyond the range of a double (magnitude at most 1.8e308)",
    );
    fails_with(
        &["operator", &seq, "--alpha", "-2.5E-400", "--out", "W.mtx"],
        "invalid value '-2.5E-400' for '--alpha <ALPHA>': -2.5E-400 is nearer 0 than any double but 0 (4.9e-324) and would read as 0",
    );
    fails_with(&["operator", &seq, "--alpha", "0e-400", "--out", "W.mtx"], "alpha must be positive and finite, got 0");
    // A negative number with a signed exponent is a value, not the flags `-2...`.
    fails_with(
        &["operator", &seq, "--alpha", "-2.5e-4", "--out", "W.mtx"],
        "alpha must be positive and finite, got -0.00025",
    );
    fails_with(&["operator", &seq, "--alpha", "--out", "W.mtx"], "a value is required for '--alpha <ALPHA>'");
    let quad = d.path().join("quad.obj");
    std::fs::write(&quad, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
    fails_with(&["info", quad.to_str().unwrap()], "line 5");
    let o = spacetime(&["info", quad.to_str().unwrap(), "--triangulate"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A face degenerate in one frame: every command names the sequence (edit used not to).
    let flat = d.path().join("flat");
    std::fs::create_dir(&flat).unwrap();
    std::fs::write(flat.join("0.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n").unwrap();
    std::fs::write(flat.join("1.obj"), "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n").unwrap();
    let e = d.path().join("e.json");
    std::fs::write(&e, r#"{"keyframe": 0, "handles": [{"select": {"vertices": [3]}, "translate": [0.1, 0, 0]}]}"#)
        .unwrap();
    let (flat, e, o) = (flat.to_str().unwrap(), e.to_str().unwrap(), d.path().join("o"));
    let o = o.to_str().unwrap();
    for args in [
        vec!["edit", flat, "--edit", e, "--out", o],
        vec!["smooth", flat, "--alpha", "1", "--strength", "0.1", "--out", o],
    ] {
        fails_with(&args, &format!("error: {flat}: frame 1: face 0 (vertices [0, 1, 2]) has zero area"));
    }
    // A width for weights that have none would be ignored.
    fails_with(
        &["operator", &seq, "--alpha", "1", "--beta", "2", "--out", d.path().join("W.mtx").to_str().unwrap()],
        "--beta applies only to --weights gaussian-temporal (the dec weights have no width)",
    );
    // Counts of one in the singular ("1 loop(s)", "1 vertices" before).
    std::fs::write(&quad, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 5 5\nf 1 2 3 4\n").unwrap();
    let text = String::from_utf8(spacetime(&["info", quad.to_str().unwrap(), "--triangulate"]).stdout).unwrap();
    assert!(text.contains("unused         1 vertex belongs to no face"), "{text}");
    assert!(text.contains("manifold, 4 boundary edges in 1 loop, 1 component, chi = 1"), "{text}");
    fails_with(&["fixture", "teapot", "--out", d.path().join("t").to_str().unwrap()], "unknown fixture");
    // Either alpha, exactly one: a missing one names both (it used to name --alpha only).
    let w = d.path().join("W.mtx");
    let w = w.to_str().unwrap();
    fails_with(&["operator", &seq, "--out", w], "not provided: <--alpha <ALPHA>|--alpha-relative <ALPHA_RELATIVE>>");
    fails_with(&["operator", &seq, "--alpha", "1", "--alpha-relative", "1", "--out", w], "cannot be used with");
}

#[test]
fn every_command_has_help() {
    for cmd in
        [&["--help"][..], &["info", "--help"], &["fixture", "--help"], &["operator", "--help"], &["edit", "--help"]]
    {
        let o = spacetime(cmd);
        assert!(o.status.success());
        assert!(String::from_utf8_lossy(&o.stdout).contains("Usage"));
    }
}

#[test]
fn operator_writes_matrix_market_with_the_formula_nnz() {
    let d = tempfile::tempdir().unwrap();
    let seq = fixture(d.path(), "twisting-cylinder", 4);
    let out = d.path().join("W.mtx");
    let o = spacetime(&[
        "operator",
        &seq,
        "--alpha-relative",
        "1",
        "--matrix",
        "stiffness",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("alpha = "));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('%'));
    let header: Vec<usize> = lines.next().unwrap().split_whitespace().map(|x| x.parse().unwrap()).collect();
    let (k, v, e) = (4, 272, 784);
    assert_eq!(header, vec![k * v, k * v, k * (v + 2 * e) + 2 * v * (k - 1)]);
    // Entries are 1-based, symmetric, and rows sum to zero.
    let mut rows = vec![0.0f64; k * v];
    let mut scale = 0.0f64;
    for l in lines {
        let t: Vec<&str> = l.split_whitespace().collect();
        let (r, x): (usize, f64) = (t[0].parse().unwrap(), t[2].parse().unwrap());
        rows[r - 1] += x;
        scale = scale.max(x.abs());
    }
    assert!(rows.iter().all(|s| s.abs() < 1e-12 * scale));
    fails_with(&["operator", &seq, "--alpha", "-1", "--out", out.to_str().unwrap()], "alpha must be positive");
    fails_with(
        &["operator", &seq, "--alpha", "1", "--weights", "uniform", "--matrix", "mass", "--out", out.to_str().unwrap()],
        "stiffness only",
    );
}

/// Each frame is written back in its input file's format: here OFF, OBJ, OFF (a frame
/// read from `f1.obj` was written as OFF text under that name, which no reader took).
#[test]
fn edit_writes_each_frame_in_its_input_format() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("tet");
    std::fs::create_dir_all(&seq).unwrap();
    // A tetrahedron in three frames, moving up; the apex is lifted on the last frame.
    for k in 0..3 {
        let z = 0.1 * k as f64;
        let (name, text) = if k == 1 {
            let faces = "f 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n";
            ("f1.obj".to_string(), format!("v 0 0 {z}\nv 1 0 {z}\nv 0 1 {z}\nv 0 0 {}\n{faces}", 1.0 + z))
        } else {
            let faces = "3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";
            (format!("f{k}.off"), format!("OFF\n4 4 6\n0 0 {z}\n1 0 {z}\n0 1 {z}\n0 0 {}\n{faces}", 1.0 + z))
        };
        std::fs::write(seq.join(name), text).unwrap();
    }
    let edit = dir.path().join("edit.json");
    std::fs::write(&edit, r#"{"keyframe": 2, "handles": [{"select": {"vertices": [3]}, "translate": [0, 0, 0.2]}, {"select": {"vertices": [0]}, "translate": [0, 0, 0]}]}"#).unwrap();
    let out = dir.path().join("out");
    let o =
        spacetime(&["edit", seq.to_str().unwrap(), "--edit", edit.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for k in [0, 2] {
        let text = std::fs::read_to_string(out.join(format!("f{k}.off"))).unwrap();
        assert!(text.starts_with("OFF\n4 4 0\n"), "{text}");
    }
    let obj = std::fs::read_to_string(out.join("f1.obj")).unwrap();
    assert!(obj.starts_with("v ") && obj.ends_with("f 1 4 3\n"), "{obj}");
    let o = spacetime(&["info", out.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "the output reads back: {}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains(r#""format": "off,obj""#), "info names both formats");
    let last = std::fs::read_to_string(out.join("f2.off")).unwrap();
    let apex: Vec<f64> = last.lines().nth(5).unwrap().split_whitespace().map(|t| t.parse().unwrap()).collect();
    assert!((apex[2] - 1.4).abs() < 1e-9, "the apex moved to its target: {apex:?}");
}

#[test]
fn edit_writes_frames_under_the_input_names_and_a_report() {
    let dir = tempfile::tempdir().unwrap();
    let bar = fixture(dir.path(), "bar", 5);
    let edit = dir.path().join("edit.json");
    std::fs::write(
        &edit,
        r#"{"keyframe": 4, "alpha": 1.0, "roi": {"box": {"min": [-10, 0.01, -10], "max": [10, 100, 10]}},
            "handles": [{"select": {"box": {"min": [-10, 9.9, -10], "max": [10, 11, 10]}}, "translate": [3, 0, 0]}]}"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let report = dir.path().join("report.json");
    let o = spacetime(&[
        "edit",
        &bar,
        "--edit",
        edit.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("converged"));
    let names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names.len(), 5);
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    for field in ["iterations", "converged", "energy", "max_displacement", "max_time_drift", "alpha", "timings"] {
        assert!(r.get(field).is_some(), "report lacks {field}");
    }
    for phase in ["load", "operator", "factorize", "iterate", "write"] {
        assert!(r["timings"].get(phase).is_some(), "timings lack {phase}");
    }
    // Frame 0 is anchored: bit for bit the input.
    assert_eq!(std::fs::read(out.join("0000.obj")).unwrap(), std::fs::read(Path::new(&bar).join("0000.obj")).unwrap());
    std::fs::write(&edit, r#"{"keyframe": 7, "handles": [{"select": {"vertices": [1]}, "translate": [0, 0, 0]}]}"#)
        .unwrap();
    fails_with(
        &["edit", &bar, "--edit", edit.to_str().unwrap(), "--out", out.to_str().unwrap()],
        "keyframe: frame 7 does not exist",
    );
}

#[test]
fn demo_render_and_gltf_write_their_files() {
    let dir = tempfile::tempdir().unwrap();
    let demo = dir.path().join("demo");
    let o = spacetime(&["demo", "--out", demo.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "fig3-alpha-sweep.png",
        "fig4-weightings.png",
        "report.json",
        "still-bar/alpha-0.1/0004.obj",
        "bending-bar/dec/0008.obj",
        "view.html",
    ] {
        assert!(demo.join(f).is_file(), "demo wrote no {f}");
    }
    let png = std::fs::read(demo.join("fig3-alpha-sweep.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let film = dir.path().join("film.png");
    let input = demo.join("still-bar/input");
    let edited = demo.join("still-bar/alpha-10");
    let o = spacetime(&[
        "render",
        input.to_str().unwrap(),
        "--compare",
        edited.to_str().unwrap(),
        "--out",
        film.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(film.is_file());
    let glb = dir.path().join("bar.glb");
    let o = spacetime(&["export-gltf", input.to_str().unwrap(), "--out", glb.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(&std::fs::read(&glb).unwrap()[0..4], b"glTF");
    fails_with(
        &["render", input.to_str().unwrap(), "--compare", "/nonexistent", "--out", film.to_str().unwrap()],
        "no such file",
    );
}

#[test]
fn view_writes_one_page_and_refuses_what_it_cannot_show() {
    let dir = tempfile::tempdir().unwrap();
    let bar = fixture(dir.path(), "bar", 4);
    let bend = fixture(dir.path(), "bending-bar", 4);
    let page = dir.path().join("view.html");
    let o = spacetime(&["view", &bar, "--compare", &bend, "--out", page.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.starts_with("<!doctype html>") && html.contains(r#"id="legend-bar""#));
    assert!(!html.contains("http://") && !html.contains("https://"), "nothing fetched at view time");
    // Another frame count, and a path that is no sequence.
    let short = fixture(&dir.path().join("short"), "bending-bar", 3);
    fails_with(&["view", &bar, "--compare", &short, "--out", page.to_str().unwrap()], "3 frames, the first 4");
    // A filmstrip's compared row says the same (it said only "needs the same triangles
    // and frame count" before, not which differs).
    let film = dir.path().join("film.png");
    fails_with(&["render", &bar, "--compare", &short, "--out", film.to_str().unwrap()], "3 frames, the first 4");
    fails_with(&["view", "/nonexistent", "--out", page.to_str().unwrap()], "no such file");
    // A non-finite coordinate names its file and line, as every reader does.
    let broken = dir.path().join("broken");
    std::fs::create_dir(&broken).unwrap();
    std::fs::write(broken.join("0.obj"), "v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n").unwrap();
    fails_with(&["view", broken.to_str().unwrap(), "--out", page.to_str().unwrap()], "0.obj");
    // --view on smooth: the viewer beside the frames.
    let smooth_view = ["smooth", &bend, "--alpha-relative", "1", "--strength", "0.2", "--view", "--out"];
    let out = dir.path().join("smoothed");
    let o = spacetime(&[&smooth_view[..], &[out.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(out.join("view.html")).unwrap().contains("smoothed"));
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 5, "four frames and view.html");
    // Run again without --view, the viewer there shows the earlier frames: a note says so.
    let again = ["smooth", &bend, "--alpha-relative", "1", "--strength", "0.4", "--out", out.to_str().unwrap()];
    let o = spacetime(&again);
    assert!(o.status.success(), "{}", stderr(&o));
    let note = format!(
        "note: {} is from an earlier run; this one did not write it (--view does)",
        out.join("view.html").display()
    );
    assert!(stderr(&o).contains(&note), "{}", stderr(&o));
    let o = spacetime(&[&smooth_view[..], &[out.to_str().unwrap()]].concat());
    assert!(o.status.success() && !stderr(&o).contains("earlier run"), "{}", stderr(&o));
    // The report may not be where the viewer goes.
    let clash = dir.path().join("clash");
    let report = clash.join("view.html");
    fails_with(
        &[&smooth_view[..], &[clash.to_str().unwrap(), "--report", report.to_str().unwrap()]].concat(),
        "is where --view writes the viewer",
    );
    assert!(!report.exists(), "nothing written");
}

#[test]
fn smooth_and_noise_write_frames_and_refuse_bad_options() {
    let d = tempfile::tempdir().unwrap();
    let seq = fixture(d.path(), "wobbling-sphere", 4);
    let noisy = d.path().join("noisy");
    let o = spacetime(&["noise", &seq, "--sigma", "0.01", "--seed", "2", "--out", noisy.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let noisy = noisy.to_str().unwrap();
    let out = d.path().join("smoothed");
    let report = d.path().join("r.json");
    let o = spacetime(&[
        "smooth",
        noisy,
        "--alpha-relative",
        "1",
        "--strength",
        "0.5",
        "--steps",
        "2",
        "--fixed-frames",
        "0",
        "--preserve-volume",
        "--out",
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["steps"], 2);
    assert_eq!(r["fixed_frames"][0], 0);
    assert_eq!(r["preserve_volume"], true);
    // Frame 0 is fixed: byte for byte the input's frame.
    let name = "0000.obj";
    assert_eq!(std::fs::read(out.join(name)).unwrap(), std::fs::read(Path::new(noisy).join(name)).unwrap());
    let o2 = d.path().join("o2");
    let o2 = o2.to_str().unwrap();
    fails_with(
        &["smooth", noisy, "--alpha-relative", "1", "--strength", "-1", "--out", o2],
        "strength: must be positive",
    );
    fails_with(&["smooth", noisy, "--alpha", "0", "--strength", "1", "--out", o2], "alpha");
    fails_with(
        &["smooth", noisy, "--alpha", "1", "--strength", "1", "--fixed-frames", "0,9", "--out", o2],
        "frame 9 does not exist",
    );
    fails_with(
        &["smooth", noisy, "--alpha", "1", "--strength", "1", "--steps", "0", "--out", o2],
        "steps: must be 1 to 1000",
    );
    fails_with(&["smooth", noisy, "--strength", "1", "--out", o2], "--alpha");
    fails_with(&["noise", noisy, "--sigma", "nan", "--out", o2], "sigma");
    // An id that is no whole number from 0 says what it is ("invalid digit found in
    // string" before).
    for (ids, why) in [("0, -1", "-1 is negative; ids count from 0"), ("2.5", "2.5 is not a whole number")] {
        fails_with(&["smooth", noisy, "--alpha", "1", "--strength", "1", "--fixed-vertices", ids, "--out", o2], why);
    }
    assert!(!Path::new(o2).exists());
}

/// A whole-number option says what its value is and the range it takes: Rust's parser
/// said "invalid digit found in string" for `-1` and `2.5`, and "number too large to fit
/// in target type" beyond the option's type.
#[test]
fn whole_number_options_name_what_is_wrong_with_their_value() {
    let d = tempfile::tempdir().unwrap();
    let seq = &fixture(d.path(), "bar", 3);
    let out = d.path().join("out");
    let (o, png) = (out.to_str().unwrap(), &format!("{}.png", out.display()));
    let big = "18446744073709551616"; // 2^64
    for (args, value, why) in [
        (vec!["render", seq, "--out", png, "--columns"], "-1", "-1 is negative: a whole number in 1..=64"),
        (vec!["render", seq, "--out", png, "--columns"], "2.5", "2.5 is not a whole number: one in 1..=64"),
        (vec!["render", seq, "--out", png, "--columns"], big, "18446744073709551616 is not in 1..=64"),
        (vec!["render", seq, "--out", png, "--size"], "1099511627776", "1099511627776 is not in 16..=4096"),
        (vec!["spectrum", seq, "--alpha", "1", "--out", o, "--count"], big, "is not in 1..=2000"),
        (vec!["noise", seq, "--sigma", "0.1", "--out", o, "--seed"], "-1", "-1 is negative: a whole number in 0..="),
        (vec!["smooth", seq, "--alpha", "1", "--strength", "1", "--out", o, "--steps"], big, "is not in 0..="),
        (vec!["fixture", "bar", "--out", o, "--frames"], "1e3", "'1e3' is not a whole number (write it in digits)"),
        (vec!["fixture", "bar", "--out", o, "--frames"], "0", "0 is not in 1..=10000"),
    ] {
        let mut args = args;
        args.push(value);
        fails_with(&args, &format!("invalid value '{value}' for '{}", args[args.len() - 2]));
        fails_with(&args, why);
    }
    assert!(!out.exists() && !Path::new(png).exists());
}

#[test]
fn spectrum_writes_its_files_and_refuses_bad_counts() {
    let d = tempfile::tempdir().unwrap();
    let seq = fixture(d.path(), "wobbling-sphere", 4);
    let out = d.path().join("spec");
    let o =
        spacetime(&["spectrum", &seq, "--alpha", "1", "--count", "8", "--hks", "1", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("eigenvalues.json")).unwrap()).unwrap();
    let values: Vec<f64> = r["eigenvalues"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(values.len(), 8);
    assert!(values.windows(2).all(|w| w[0] <= w[1]) && values[0].abs() < 1e-12 && values[1] > 0.0);
    assert_eq!(r["constant"], 0);
    let npy = std::fs::read(out.join("eigenvectors.npy")).unwrap();
    assert!(npy.starts_with(b"\x93NUMPY") && String::from_utf8_lossy(&npy[..128]).contains("(648, 8"));
    for f in ["spectrum.png", "eigenfunctions.png", "hks.npy", "hks.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    assert_eq!(r["files"].as_array().unwrap().len(), 6);
    // Again without --hks: the report lists what this run wrote, and the earlier run's
    // hks files are named as such.
    let o = spacetime(&["spectrum", &seq, "--alpha", "1", "--count", "8", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("eigenvalues.json")).unwrap()).unwrap();
    assert!(r["files"].as_array().unwrap().iter().all(|f| !f.as_str().unwrap().starts_with("hks")), "{r}");
    let notes = stderr(&o);
    assert!(
        notes.contains("hks.npy is from an earlier run") && notes.contains("hks.png is from an earlier run"),
        "{notes}"
    );
    assert_eq!(notes.lines().count(), 2, "{notes}");
    let o2 = d.path().join("s2");
    let o2 = o2.to_str().unwrap();
    fails_with(&["spectrum", &seq, "--alpha", "1", "--count", "0", "--out", o2], "--count");
    fails_with(&["spectrum", &seq, "--alpha", "1", "--count", "2000", "--out", o2], "count: must be 1 to 647");
    fails_with(&["spectrum", &seq, "--alpha", "1", "--count", "4", "--hks", "-1", "--out", o2], "hks");
    fails_with(&["spectrum", &seq, "--alpha", "1", "--count", "4", "--out", &seq], "is the sequence directory");
    assert!(!Path::new(o2).exists());
}

/// A solve larger than the memory it may take is refused before it allocates, in one
/// line with both figures, and nothing is written: the spectrum's factor and Krylov
/// basis, a direct smoothing's factor, an edit's frame factors and iterations (SPACETIME_MEMORY_LIMIT
/// standing for a small machine). With room, the same runs succeed; a limit that is not
/// a size is named.
#[test]
fn a_solve_larger_than_the_memory_available_is_refused_up_front() {
    let d = tempfile::tempdir().unwrap();
    let seq = fixture(d.path(), "twisting-cylinder", 12);
    let edit = d.path().join("edit.json");
    std::fs::write(&edit, r#"{"keyframe": 6, "handles": [{"select": {"vertices": [0]}, "translate": [0.1, 0, 0]}]}"#)
        .unwrap();
    let out = d.path().join("out");
    let out = out.to_str().unwrap();
    let runs: [(&[&str], &str); 3] = [
        (
            &["spectrum", &seq, "--alpha-relative", "1", "--count", "4", "--out", out],
            "12 frames of 272 vertices are too large for the eigensolver: LOBPCG on 3264 unknowns",
        ),
        (
            &["smooth", &seq, "--alpha-relative", "1", "--strength", "1", "--solver", "direct", "--out", out],
            "the sparse Cholesky factor of 3264 unknowns",
        ),
        (
            &["edit", &seq, "--edit", edit.to_str().unwrap(), "--out", out],
            "a 4D edit of 12 frames of 272 vertices: the factors of 9 frames of 272 unknowns",
        ),
    ];
    let run_with = |limit: &str, args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_spacetime")).args(args).env("SPACETIME_MEMORY_LIMIT", limit).output().unwrap()
    };
    for (args, what) in runs {
        let o = run_with("200k", args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(
            e.contains(what) && e.contains("more than the 204.8 kB available (as SPACETIME_MEMORY_LIMIT sets)"),
            "{e}"
        );
        assert!(!Path::new(out).exists(), "{args:?} wrote {out}");
        let o = run_with("2G", args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        std::fs::remove_dir_all(out).unwrap();
    }
    // Where one factor does not fit and LOBPCG does, the spectrum is LOBPCG's, with a note.
    let o = run_with("4M", runs[0].0);
    assert!(o.status.success(), "{}", stderr(&o));
    let note = stderr(&o);
    assert!(
        note.starts_with("note: computed by LOBPCG, since one factor was refused: shift-invert Lanczos on 3264")
            && note.contains("more than the 4.2 MB available")
            && note.lines().count() == 1,
        "{note}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Path::new(out).join("eigenvalues.json")).unwrap()).unwrap();
    assert_eq!(report["solver"]["method"], "lobpcg", "{report}");
    assert!(report["solver"]["factor_refused"].as_str().unwrap().contains("would take"), "{report}");
    // --eigensolver shift-invert refuses instead.
    let mut forced = runs[0].0.to_vec();
    forced.extend(["--eigensolver", "shift-invert"]);
    let o = run_with("4M", &forced);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("too large for the eigensolver: shift-invert Lanczos on 3264 unknowns"),
        "{}",
        stderr(&o)
    );
    // An edit's alpha far from the sequence's own scale is not named as the cause of a
    // refusal for want of memory (it was, as it is of a failed factorisation).
    std::fs::write(
        &edit,
        r#"{"keyframe": 6, "alpha": 1e20, "handles": [{"select": {"vertices": [0]}, "translate": [0.1, 0, 0]}]}"#,
    )
    .unwrap();
    let o = run_with("200k", runs[2].0);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("a 4D edit of 12 frames of 272 vertices") && !e.contains("alpha"), "{e}");
    let o = run_with("2G", runs[2].0);
    assert!(stderr(&o).contains("times this sequence's natural alpha"), "{}", stderr(&o));
    let o = run_with("lots", runs[1].0);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("SPACETIME_MEMORY_LIMIT is 'lots', not a size"), "{}", stderr(&o));
}

/// An output file's extension names its format: a PNG written as `film.jpg`, binary
/// glTF as `a.gltf` (the text form) or Matrix Market text as `W.npy` misleads whatever
/// opens it, so each is refused before any work, and nothing is written. A fitting
/// extension in any case is written in its format.
#[test]
fn outputs_are_named_for_their_format() {
    let d = tempfile::tempdir().unwrap();
    let seq = fixture(d.path(), "bar", 3);
    let at = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    for (args, name, formats) in [
        (
            &["operator", &seq, "--alpha", "1"][..],
            "W.npy",
            "a matrix is written as Matrix Market (.mtx) or scipy's save_npz (.npz)",
        ),
        (
            &["operator", &seq, "--alpha", "1"],
            "W",
            "a matrix is written as Matrix Market (.mtx) or scipy's save_npz (.npz)",
        ),
        (&["render", &seq], "film.jpg", "a filmstrip is written as PNG (.png)"),
        (&["export-gltf", &seq], "a.gltf", "a glTF export is written as binary glTF (.glb)"),
        (&["view", &seq], "v.png", "a viewer page is written as HTML (.html or .htm)"),
    ] {
        let out = at(name);
        let mut a = args.to_vec();
        a.extend(["--out", &out]);
        let not = name.split_once('.').map_or("it has no extension".to_string(), |(_, e)| format!("not .{e}"));
        fails_with(&a, &format!("{out}: {formats}: name the file so ({not})"));
        assert!(!Path::new(&out).exists(), "{a:?} wrote {out}");
    }
    for (args, name, magic) in [
        (&["operator", &seq, "--alpha", "1"][..], "W.MTX", &b"%%MatrixMarket"[..]),
        (&["operator", &seq, "--alpha", "1"], "W.npz", b"PK"),
        (&["render", &seq], "film.PNG", b"\x89PNG"),
        (&["export-gltf", &seq], "a.glb", b"glTF"),
        (&["view", &seq], "v.htm", b"<!doctype html>"),
    ] {
        let out = at(name);
        let mut a = args.to_vec();
        a.extend(["--out", &out]);
        let o = spacetime(&a);
        assert!(o.status.success(), "{a:?}: {}", stderr(&o));
        assert!(std::fs::read(&out).unwrap().starts_with(magic), "{out}");
    }
}

/// A command that writes files into a directory refuses a new directory named as a mesh
/// file (`bar.obj`, where a mesh file was meant) or `-` (standard output), before any
/// work and creating nothing.
#[test]
fn directory_outputs_are_not_named_as_files() {
    let d = tempfile::tempdir().unwrap();
    let seq = fixture(d.path(), "bar", 3);
    let at = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    for (args, name, what) in [
        (&["fixture", "bar"][..], "bar.obj", "a sequence"),
        (&["smooth", &seq, "--alpha", "1", "--strength", "0.1"], "smooth.PLY", "a sequence"),
        (&["noise", &seq, "--sigma", "0.1"], "noisy.off", "a sequence"),
        (&["spectrum", &seq, "--alpha", "1", "--count", "3"], "s.obj", "the spectrum"),
        (&["demo"], "demo.obj", "the demo"),
    ] {
        let out = at(name);
        let mut a = args.to_vec();
        a.extend(["--out", &out]);
        let (stem, ext) = name.split_once('.').unwrap();
        fails_with(
            &a,
            &format!(
                "{out}: {what} is written as files in a directory, and '{name}' would be a directory named as an \
                 .{ext} file: name the directory without it (e.g. {}/)",
                at(stem)
            ),
        );
        assert!(!Path::new(&out).exists(), "{a:?} made {out}");
    }
    for args in
        [&["fixture", "bar", "--out", "-"][..], &["smooth", &seq, "--alpha", "1", "--strength", "0.1", "--out", "-"]]
    {
        let o = Command::new(env!("CARGO_BIN_EXE_spacetime")).args(args).current_dir(d.path()).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert_eq!(
            stderr(&o),
            "error: -: a sequence is written as files in a directory, never to standard output: name a directory\n"
        );
        assert!(!d.path().join("-").exists());
    }
    // A directory that cannot be created, under a file, is refused before the work
    // too (smoothing used to compute, then fail on creating it).
    let file = at("a-file");
    std::fs::write(&file, "x").unwrap();
    let under = format!("{file}/smoothed");
    fails_with(
        &["smooth", &seq, "--alpha", "1", "--strength", "0.1", "--out", &under],
        &format!("{under}: cannot be created: {file} is a regular file, not a directory"),
    );
    // An existing directory keeps working whatever its name.
    std::fs::create_dir(d.path().join("old.obj")).unwrap();
    let o = spacetime(&["fixture", "bar", "--frames", "2", "--out", &at("old.obj")]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Output piped into a reader that has stopped (`spacetime info seq | head -1`) ends the
/// command quietly, as it ends `cat`: it used to report an internal error on stderr.
#[cfg(unix)]
#[test]
fn a_closed_output_pipe_ends_the_command_quietly() {
    let d = tempfile::tempdir().unwrap();
    let seq = fixture(d.path(), "bar", 3);
    let mut child = Command::new(env!("CARGO_BIN_EXE_spacetime"))
        .args(["info", &seq, "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader is gone before the first line is printed
    let o = child.wait_with_output().unwrap();
    assert_eq!(stderr(&o), "", "nothing on stderr");
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(o.status.signal(), Some(13), "ended by SIGPIPE, as other tools are");
}

/// An output file whose directory is missing, or a report at the output directory
/// itself, is refused before any work: smoothing used to write its frames, then fail
/// on the report.
#[test]
fn an_output_with_no_directory_to_go_in_is_refused_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let seq = fixture(d.path(), "bar", 3);
    let at = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    for (args, out) in [
        (&["operator", &seq, "--alpha", "1", "--out"][..], "none/W.mtx"),
        (&["render", &seq, "--out"], "none/film.png"),
        (&["export-gltf", &seq, "--out"], "none/a.glb"),
        (&["view", &seq, "--out"], "none/v.html"),
    ] {
        let mut a = args.to_vec();
        let out = at(out);
        a.push(&out);
        fails_with(&a, &format!("{out}: its directory does not exist"));
    }
    let smooth = |out: &str, report: &str| {
        spacetime(&["smooth", &seq, "--alpha", "1", "--strength", "0.1", "--out", &at(out), "--report", &at(report)])
    };
    for (out, report, message) in [
        ("s1", "none/r.json", "its directory does not exist"),
        ("s2", "s2/sub/r.json", "its directory does not exist"),
        ("s3", "s3", "is the output directory (--out); give the report a file path"),
    ] {
        let o = smooth(out, report);
        assert_eq!(stderr(&o), format!("error: {}: {message}\n", at(report)));
        assert!(!Path::new(&at(out)).exists(), "nothing written for {report}");
    }
    // Beside the frames, in the directory the write creates, the report is written.
    let o = smooth("s4", "s4/r.json");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(Path::new(&at("s4/r.json")).is_file() && Path::new(&at("s4/0000.obj")).is_file());
}
