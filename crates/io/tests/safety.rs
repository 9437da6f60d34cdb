//! What may be written and what may be read: outputs that name an input (through any
//! alias) or a node that is not a regular file are refused, sequence writes are all or
//! nothing, and inputs that are not regular files are refused at once.

use spacetime_geometry::fixtures;
use spacetime_io::*;
use std::path::{Path, PathBuf};

fn bar_dir(dir: &Path, frames: usize) -> Vec<PathBuf> {
    let names: Vec<String> = (0..frames).map(|k| format!("{k:04}.obj")).collect();
    write_frames(dir, &names, &fixtures::bar(frames), FrameFormat::Obj, &FrameWriteOptions::default()).unwrap()
}

fn bytes_of(files: &[PathBuf]) -> Vec<Vec<u8>> {
    files.iter().map(|f| std::fs::read(f).unwrap()).collect()
}

#[test]
fn every_alias_of_an_input_is_refused_as_an_output() {
    let d = tempfile::tempdir().unwrap();
    let seq_dir = d.path().join("seq");
    let files = bar_dir(&seq_dir, 3);
    let before = bytes_of(&files);
    let mut inputs = Inputs::default();
    inputs.add_sequence(&seq_dir, &files, "sequence");
    std::fs::create_dir(d.path().join("sub")).unwrap();
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(&files[2], d.path().join("link.obj")).unwrap();
        std::os::unix::fs::symlink(&seq_dir, d.path().join("dirlink")).unwrap();
    }
    std::fs::hard_link(&files[1], d.path().join("hard.obj")).unwrap();
    let aliases = [
        files[0].clone(),
        d.path().join("sub/../seq/0001.obj"),
        d.path().join("new/../seq/0001.obj"),
        d.path().join("seq/./0002.obj"),
        #[cfg(unix)]
        d.path().join("link.obj"),
        #[cfg(unix)]
        d.path().join("dirlink/0000.obj"),
        d.path().join("hard.obj"),
    ];
    for a in &aliases {
        let e = inputs.check_output(a).unwrap_err().to_string();
        assert!(e.contains("frame ") && e.contains("refusing to overwrite an input"), "{}: {e}", a.display());
    }
    let e = inputs.check_output_dir(&seq_dir, &["0000.obj".into()], true).unwrap_err().to_string();
    assert!(e.contains("sequence directory"), "{e}");
    #[cfg(unix)]
    {
        let e = inputs.check_output_dir(&d.path().join("dirlink"), &[], true).unwrap_err().to_string();
        assert!(e.contains("sequence directory"), "{e}");
    }
    // Through `..` after directories that do not exist yet (which a write creates): the
    // sequence directory still. `seq/new/..` was taken for a new directory.
    for alias in ["seq/new/..", "new/../seq", "a/b/../../seq/", "seq/new/../../seq"] {
        let e = inputs.check_output_dir(&d.path().join(alias), &["0000.obj".into()], true).unwrap_err().to_string();
        assert!(e.contains("is the sequence directory"), "{alias}: {e}");
    }
    let canonical = std::fs::canonicalize(d.path()).unwrap();
    assert_eq!(resolve_path(&d.path().join("seq/new/..")), canonical.join("seq"));
    assert_eq!(resolve_path(&d.path().join("new/./x/../y")), canonical.join("new/y"));
    // A directory of other frames, not an input, through `..` after a directory still
    // to be created: refused even when forced, where it was taken for a new, empty
    // directory and its frames replaced without --force.
    let other = d.path().join("other");
    bar_dir(&other, 2);
    for force in [false, true] {
        let e = check_frame_targets(&other.join("new/.."), &["0000.obj".into()], force).unwrap_err().to_string();
        assert!(
            e.ends_with(&format!(
                "new/..: goes up ('..') out of {}, which does not exist: name the directory without it ({})",
                other.join("new").display(),
                canonical.join("other").display()
            )),
            "{e}"
        );
    }
    check_frame_targets(&d.path().join("sub/../fresh"), &["0000.obj".into()], false).unwrap();
    // An unrelated path is fine, and nothing above touched the inputs.
    inputs.check_output(&d.path().join("W.mtx")).unwrap();
    assert_eq!(bytes_of(&files), before);
    assert!(!d.path().join("seq/new").exists() && !d.path().join("new").exists(), "a check creates nothing");
}

#[test]
fn only_regular_files_are_replaced() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("a-dir.obj");
    std::fs::create_dir(&dir).unwrap();
    let e = write_atomic(&dir, b"x").unwrap_err().to_string();
    assert!(e.contains("is a directory, not a regular file"), "{e}");
    assert!(dir.is_dir());
    #[cfg(unix)]
    {
        let fifo = d.path().join("fifo");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let e = write_atomic(&fifo, b"x").unwrap_err().to_string();
        assert!(e.contains("FIFO"), "{e}");
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the FIFO is still there");
        let e = write_atomic(Path::new("/dev/null"), b"x").unwrap_err().to_string();
        assert!(e.contains("device"), "{e}");
        assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
        // A link to a regular file is written through: the target changes, the link stays.
        let target = d.path().join("target.txt");
        std::fs::write(&target, "old").unwrap();
        let link = d.path().join("link.txt");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        // A dangling link is refused, not followed into a new file.
        let dangling = d.path().join("dangling.txt");
        std::os::unix::fs::symlink(d.path().join("nowhere"), &dangling).unwrap();
        let e = write_atomic(&dangling, b"x").unwrap_err().to_string();
        assert!(e.contains("dangling"), "{e}");
        assert!(!d.path().join("nowhere").exists());
    }
}

#[test]
fn a_sequence_write_is_all_or_nothing() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let old = bar_dir(&out, 3);
    let before = bytes_of(&old);
    let moved = fixtures::bending_bar(4);
    let names: Vec<String> = (0..4).map(|k| format!("{k:04}.obj")).collect();
    // One target is a directory: nothing is written, the old frames are untouched.
    std::fs::create_dir(out.join("0003.obj")).unwrap();
    let e = write_frames(&out, &names, &moved, FrameFormat::Obj, &FrameWriteOptions::default()).unwrap_err();
    assert!(e.to_string().contains("0003.obj") && e.to_string().contains("directory"), "{e}");
    assert_eq!(bytes_of(&old), before);
    std::fs::remove_dir(out.join("0003.obj")).unwrap();
    // Two frames under one name.
    let twice = vec!["a.obj".to_string(), "b.obj".into(), "a.obj".into(), "c.obj".into()];
    let e = write_frames(&out, &twice, &moved, FrameFormat::Obj, &FrameWriteOptions::default()).unwrap_err();
    assert!(e.to_string().contains("frames 0 and 2 would both be written as 'a.obj'"), "{e}");
    // Names that would not read back as the frames they hold, in their order: refused
    // before anything is written. In natural order `z.obj, a.obj` reads back as
    // `a.obj, z.obj`; `1.obj` and `01.obj` name one frame (the reader refuses such a
    // directory); `A.obj` and `a.obj` are one file where case does not count.
    let fresh = d.path().join("fresh");
    let unread = [
        (["0.obj", "2.obj", "10.obj", "9.obj"], "frame 3, '9.obj', would sort before frame 2, '10.obj'"),
        (["z.obj", "a.obj", "b.obj", "c.obj"], "frame 1, 'a.obj', would sort before frame 0, 'z.obj'"),
        (
            ["0.obj", "1.obj", "01.ply", "3.obj"],
            "frames 1 and 2 would be written as '1.obj' and '01.ply', which name one frame",
        ),
        (
            ["0.obj", "7.obj", "7.ply", "9.obj"],
            "frames 1 and 2 would be written as '7.obj' and '7.ply', which name one frame",
        ),
        (
            ["A.obj", "B.obj", "a.obj", "c.obj"],
            "frames 0 and 2 would be written as 'A.obj' and 'a.obj', which differ only in case",
        ),
        (
            ["a.obj", "b_0.5.obj", "b_0.25.obj", "c.obj"],
            "frames 1 and 2 would be written as 'b_0.5.obj' and 'b_0.25.obj', which sort in that order by their runs",
        ),
    ];
    for (names, expected) in unread {
        let names = names.map(String::from);
        let e = write_frames_by_name(&fresh, &names, &moved, &FrameWriteOptions::default()).unwrap_err().to_string();
        assert!(e.contains(expected), "{e}");
        assert!(!fresh.exists());
    }
    // Names in natural order, padded or not, are written (and read back in order).
    let sorted = ["f_9.obj", "f_0010.obj", "f_11.ply", "g.obj"].map(String::from);
    write_frames_by_name(&fresh, &sorted, &moved, &FrameWriteOptions::default()).unwrap();
    let back = read_sequence(&SequenceSource::Directory(fresh.clone()), &ReadOptions::default()).unwrap();
    assert_eq!(back.file_names(), sorted);
    // Other frame files in the directory: refused unless forced.
    let others: Vec<String> = (0..4).map(|k| format!("edited-{k}.obj")).collect();
    let e = write_frames(&out, &others, &moved, FrameFormat::Obj, &FrameWriteOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("3 other frame file(s) (0000.obj, ...)") && e.to_string().contains("--force"),
        "{e}"
    );
    assert_eq!(bytes_of(&old), before);
    // Hidden files are no frames when a directory is read, so they are no other frame
    // files either; a compressed frame would stop the directory being read.
    let beside = d.path().join("beside");
    std::fs::create_dir(&beside).unwrap();
    std::fs::write(beside.join("._0000.obj"), "macOS metadata").unwrap();
    write_frames(&beside, &names, &moved, FrameFormat::Obj, &FrameWriteOptions::default()).unwrap();
    std::fs::write(beside.join("0009.obj.gz"), "").unwrap();
    let e = write_frames(&beside, &names, &moved, FrameFormat::Obj, &FrameWriteOptions::default()).unwrap_err();
    assert!(e.to_string().contains("1 other frame file(s) (0009.obj.gz)"), "{e}");
    // What a forced write then says of them (the hidden file is none).
    let note = spacetime_io::joining_frames(&beside, &names).unwrap();
    assert!(
        note.contains("also holds 1 other frame file(s) (0009.obj.gz)") && note.contains("compressed, stops the read"),
        "{note}"
    );
    assert_eq!(spacetime_io::joining_frames(&beside, &[names.clone(), vec!["0009.obj.gz".into()]].concat()), None);
    write_frames(&out, &others, &moved, FrameFormat::Obj, &FrameWriteOptions { force: true }).unwrap();
    // Rewriting the same names is not "other files"; no temporary or backup file stays.
    write_frames(&out, &names, &moved, FrameFormat::Obj, &FrameWriteOptions { force: true }).unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".spacetime-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// A frame is read back by its name's extension, so it is written in the format its
/// name names: `write_frames` refuses a name of another format (OBJ text as `a.ply`
/// read as no PLY, `a.txt` as no frame), `write_frames_by_name` writes each frame in
/// its own (a sequence read from OBJ and PLY files is written back as both).
#[test]
fn frames_are_written_in_the_format_their_names_name() {
    let d = tempfile::tempdir().unwrap();
    let seq = fixtures::bending_bar(3);
    let obj = |names: &[&str]| {
        let names: Vec<String> = names.iter().map(|n| n.to_string()).collect();
        write_frames(&d.path().join("a"), &names, &seq, FrameFormat::Obj, &FrameWriteOptions::default())
    };
    let e = obj(&["0.obj", "1.ply", "2.obj"]).unwrap_err().to_string();
    assert!(
        e.ends_with(
            "frame 1: '1.ply' does not end in .obj: a file is read back by its extension, so OBJ is named *.obj"
        ),
        "{e}"
    );
    assert!(obj(&["0.obj", "1.obj", "2"]).unwrap_err().to_string().contains("frame 2: '2' does not end in .obj"));
    assert!(!d.path().join("a").exists());
    assert!(obj(&["0.OBJ", "1.obj", "2.Obj"]).is_ok());
    let mixed: Vec<String> = ["0.obj", "1.ply", "2.off"].iter().map(|n| n.to_string()).collect();
    let dir = d.path().join("mixed");
    write_frames_by_name(&dir, &mixed, &seq, &FrameWriteOptions::default()).unwrap();
    let back = read_sequence(&SequenceSource::Directory(dir.clone()), &Default::default()).unwrap();
    for k in 0..3 {
        assert_eq!(back.sequence.frame(k), seq.frame(k), "frame {k} reads back bit for bit");
    }
    assert!(std::fs::read(dir.join("1.ply")).unwrap().starts_with(b"ply\nformat binary_little_endian"));
    assert!(std::fs::read_to_string(dir.join("2.off")).unwrap().starts_with("OFF\n"));
    let e = write_frames_by_name(
        &d.path().join("b"),
        &["0.obj".into(), "1.txt".into(), "2.obj".into()],
        &seq,
        &FrameWriteOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().ends_with("frame 1: '1.txt' does not end in .obj, .ply or .off, so names no format"), "{e}");
}

#[test]
fn inputs_that_are_not_regular_files_are_refused_at_once() {
    let d = tempfile::tempdir().unwrap();
    #[cfg(unix)]
    {
        let fifo = d.path().join("frame.obj");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let started = std::time::Instant::now();
        let e = read_mesh(&fifo, Polygons::Refuse).unwrap_err().to_string();
        assert!(e.contains("frame.obj") && e.contains("FIFO"), "{e}");
        assert!(started.elapsed().as_secs() < 5, "refused without reading");
        let e = read_text(Path::new("/dev/urandom")).unwrap_err().to_string();
        assert!(e.contains("device"), "{e}");
    }
    // A directory named like a frame, and a dangling link, inside a sequence directory.
    let seq = d.path().join("seq");
    let files = bar_dir(&seq, 2);
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(seq.join("missing.obj"), seq.join("0002.obj")).unwrap();
        let e = read_sequence(&SequenceSource::Directory(seq.clone()), &ReadOptions::default()).unwrap_err();
        assert!(e.to_string().contains("0002.obj: is a dangling or looping symbolic link"), "{e}");
        std::fs::remove_file(seq.join("0002.obj")).unwrap();
        // A link to a frame elsewhere is followed.
        let elsewhere = d.path().join("elsewhere.obj");
        std::fs::copy(&files[1], &elsewhere).unwrap();
        std::os::unix::fs::symlink(&elsewhere, seq.join("0002.obj")).unwrap();
        let s = read_sequence(&SequenceSource::Directory(seq.clone()), &ReadOptions::default()).unwrap();
        assert_eq!(s.sequence.n_frames(), 3);
        std::fs::remove_file(seq.join("0002.obj")).unwrap();
    }
    std::fs::create_dir(seq.join("0005.obj")).unwrap();
    let e = read_sequence(&SequenceSource::Directory(seq.clone()), &ReadOptions::default()).unwrap_err();
    assert!(e.to_string().contains("0005.obj: is a directory"), "{e}");
}

#[test]
fn valid_text_variants_are_read() {
    let d = tempfile::tempdir().unwrap();
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    // A byte-order mark keeps vertex 0 (it used to swallow the first line).
    let bom = d.path().join("bom.obj");
    std::fs::write(&bom, [b"\xEF\xBB\xBF".as_slice(), tri.as_bytes()].concat()).unwrap();
    let m = read_mesh(&bom, Polygons::Refuse).unwrap();
    assert_eq!(m.mesh.positions().len(), 3);
    assert_eq!(m.mesh.positions()[1].x, 1.0);
    // Bytes that are not UTF-8 in a comment are ignored; in a number they name the line.
    let latin1 = d.path().join("latin1.obj");
    std::fs::write(&latin1, [b"# caf\xE9\n".as_slice(), tri.as_bytes()].concat()).unwrap();
    assert_eq!(read_mesh(&latin1, Polygons::Refuse).unwrap().mesh.positions().len(), 3);
    let bad = d.path().join("bad.obj");
    std::fs::write(&bad, b"v 0 0 0\nv 1 \xE9 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let e = read_mesh(&bad, Polygons::Refuse).unwrap_err().to_string();
    assert!(e.contains("bad.obj: line 2") && e.contains("not a number"), "{e}");
    // A number beyond f64's range reads as inf; the error says why the file's 1e5000 is inf.
    std::fs::write(&bad, b"v 0 0 0\nv 1 1e5000 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let e = read_mesh(&bad, Polygons::Refuse).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("coordinate y is inf (or beyond the largest double"), "{e}");
    // A line of numbers without its keyword is damaged: skipped, it dropped a face.
    std::fs::write(&bad, b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\n2 4 3\n").unwrap();
    let e = read_mesh(&bad, Polygons::Refuse).unwrap_err().to_string();
    assert!(e.contains("bad.obj: line 6: '2' starts the line where a statement keyword"), "{e}");
    for damaged in ["-1 2 3", "+0.5 1 1", ".5 1 1"] {
        std::fs::write(&bad, format!("{tri}{damaged}\n")).unwrap();
        let e = read_mesh(&bad, Polygons::Refuse).unwrap_err().to_string();
        assert!(e.contains("line 5") && e.contains("a lost 'v' or 'f'"), "{damaged}: {e}");
    }
    // A zero-filled tail (a crash, a failed copy) was read as an unknown statement and
    // skipped; a NUL byte in OBJ or OFF text is an error naming where it starts.
    std::fs::write(&bad, b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n\0\0\0\0").unwrap();
    let e = read_mesh(&bad, Polygons::Refuse).unwrap_err().to_string();
    assert!(e.contains("bad.obj: line 5: byte 32 is NUL: the file is binary or damaged"), "{e}");
    let utf16: Vec<u8> = [0xFF, 0xFE].into_iter().chain("v 0 0 0\n".bytes().flat_map(|b| [b, 0])).collect();
    std::fs::write(&bad, utf16).unwrap();
    let e = read_mesh(&bad, Polygons::Refuse).unwrap_err().to_string();
    assert!(e.ends_with("line 1: byte 3 is NUL: the file is UTF-16 text (save it as UTF-8), not OBJ text"), "{e}");
    let nul_off = d.path().join("z.off");
    std::fs::write(&nul_off, b"OFF\n3 1 0\n0 0 0\n1 0 0\n0\x001 0\n3 0 1 2\n").unwrap();
    let e = read_mesh(&nul_off, Polygons::Refuse).unwrap_err().to_string();
    assert!(e.ends_with("z.off: line 5: byte 23 is NUL: the file is binary or damaged (zeros where text was, as a crash or a failed copy leaves), not OFF text"), "{e}");
    // OFF with colour columns on faces and vertices, a COFF header and a BOM.
    let off = d.path().join("c.off");
    std::fs::write(
        &off,
        "\u{FEFF}COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2 255 0 0\n",
    )
    .unwrap();
    let m = read_mesh(&off, Polygons::Refuse).unwrap();
    assert_eq!(m.mesh.surface().faces(), &[[0, 1, 2]]);
    assert_eq!(m.mesh.positions()[2].y, 1.0);
    // An ascii PLY with a word for a number names it.
    let ply = d.path().join("w.ply");
    std::fs::write(&ply, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 zz 0\n0 1 0\n3 0 1 2\n").unwrap();
    let e = read_mesh(&ply, Polygons::Refuse).unwrap_err().to_string();
    assert!(e.contains("line 11") && e.contains("'zz' is not a number"), "{e}");
}

#[test]
fn a_matrix_with_a_non_finite_entry_is_not_written_in_either_format() {
    let d = tempfile::tempdir().unwrap();
    let m = sprs::CsMat::new((2, 2), vec![0, 1, 2], vec![0, 1], vec![1.0, f64::NAN]);
    for name in ["m.mtx", "m.npz"] {
        let path = d.path().join(name);
        std::fs::write(&path, b"earlier").unwrap();
        let write = if name.ends_with("npz") { write_npz } else { write_matrix_market };
        let e = write(&path, &m).unwrap_err().to_string();
        assert!(e.contains("entry (1, 1)") && e.contains("NaN"), "{e}");
        assert_eq!(std::fs::read(&path).unwrap(), b"earlier", "{name} replaced");
    }
}

#[test]
fn npz_holds_scipys_five_arrays() {
    // The archive's entries and the data array read back by npyz's reader (scipy's
    // load_npz reads these files in crates/python/tests/test_operator.py).
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("m.npz");
    let m = sprs::CsMat::new((3, 4), vec![0, 2, 2, 3], vec![0, 3, 1], vec![1.5, -2.0, 1e-300]);
    write_npz(&path, &m).unwrap();
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&path).unwrap()).unwrap();
    let mut names: Vec<String> = zip.file_names().map(String::from).collect();
    names.sort();
    assert_eq!(names, ["data.npy", "format.npy", "indices.npy", "indptr.npy", "shape.npy"]);
    let read = |zip: &mut zip::ZipArchive<std::fs::File>, name: &str| {
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut zip.by_name(name).unwrap(), &mut bytes).unwrap();
        npyz::NpyFile::new(std::io::Cursor::new(bytes)).unwrap()
    };
    assert_eq!(read(&mut zip, "data.npy").into_vec::<f64>().unwrap(), [1.5, -2.0, 1e-300]);
    assert_eq!(read(&mut zip, "indices.npy").into_vec::<i32>().unwrap(), [0, 3, 1]);
    assert_eq!(read(&mut zip, "indptr.npy").into_vec::<i32>().unwrap(), [0, 2, 2, 3]);
    assert_eq!(read(&mut zip, "shape.npy").into_vec::<i64>().unwrap(), [3, 4]);
    let format = read(&mut zip, "format.npy");
    assert_eq!(format.header().shape(), &[] as &[u64]);
}

/// Several outputs of one command are written all or none: frames and a report staged
/// together leave the earlier run's frames and report as they were when the last one
/// cannot be written (here its target is a directory; a full disk fails the same way,
/// at staging), and no temporary file behind; staged files are not in place before the
/// commit, and a set dropped without one writes nothing.
#[test]
fn outputs_staged_together_are_written_all_or_none() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let mut old = bar_dir(&out, 3);
    let report = d.path().join("report.json");
    std::fs::write(&report, b"{\"run\": 1}").unwrap();
    old.push(report.clone());
    let before = bytes_of(&old);
    let names: Vec<String> = (0..3).map(|k| format!("{k:04}.obj")).collect();
    let moved = fixtures::bending_bar(3);
    let listing = |dir: &Path| {
        let mut names: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    };
    let (out_files, top_files) = (listing(&out), listing(d.path()));
    // The last output fails: nothing changes.
    let view = out.join("view.html");
    std::fs::create_dir(&view).unwrap();
    let mut outputs = Outputs::new();
    outputs.add_frames_by_name(&out, &names, &moved, &FrameWriteOptions { force: false }).unwrap();
    outputs.add(&report, b"{\"run\": 2}").unwrap();
    let e = outputs.add(&view, b"<html>").unwrap_err().to_string();
    assert!(e.contains("view.html") && e.contains("directory"), "{e}");
    drop(outputs);
    assert_eq!(bytes_of(&old), before);
    std::fs::remove_dir(&view).unwrap();
    assert_eq!((listing(&out), listing(d.path())), (out_files.clone(), top_files.clone()));
    // Staged is not in place; committed, all are.
    let mut outputs = Outputs::new();
    outputs.add_frames_by_name(&out, &names, &moved, &FrameWriteOptions { force: false }).unwrap();
    outputs.add(&report, b"{\"run\": 2}").unwrap();
    outputs.add(&view, b"<html>").unwrap();
    assert_eq!(bytes_of(&old), before);
    assert!(!view.exists());
    // One path twice is refused, naming it.
    let e = outputs.add(&report, b"{}").unwrap_err().to_string();
    assert!(e.contains("report.json") && e.contains("written twice"), "{e}");
    let written = outputs.commit().unwrap();
    assert_eq!(written.len(), 5);
    assert_eq!(std::fs::read(&report).unwrap(), b"{\"run\": 2}");
    assert_eq!(std::fs::read(&view).unwrap(), b"<html>");
    let back = read_sequence(&SequenceSource::Directory(out.clone()), &ReadOptions::default()).unwrap();
    assert_eq!(back.sequence.frame(2), moved.frame(2));
    let mut with_view = out_files;
    with_view.push("view.html".into());
    with_view.sort();
    assert_eq!((listing(&out), listing(d.path())), (with_view, top_files));
}

/// The directories a set of outputs created are removed with it when it is not written
/// (they were left behind, empty), and only those: one that was there stays.
#[test]
fn outputs_not_written_leave_no_directory_they_made() {
    let d = tempfile::tempdir().unwrap();
    let names: Vec<String> = (0..3).map(|k| format!("{k:04}.obj")).collect();
    let seq = fixtures::bar(3);
    let blocked = d.path().join("blocked");
    std::fs::create_dir(&blocked).unwrap();
    for (dir, stays) in [(d.path().join("new/deeper/out"), None), (d.path().join("was-here"), Some(()))] {
        if stays.is_some() {
            std::fs::create_dir(&dir).unwrap();
        }
        let mut outputs = Outputs::new();
        outputs.add_frames_by_name(&dir, &names, &seq, &FrameWriteOptions::default()).unwrap();
        assert!(dir.is_dir());
        // The set fails at its last file (a directory where it goes): nothing is written.
        assert!(outputs.add(&blocked, b"x").is_err());
        drop(outputs);
        match stays {
            None => assert!(!d.path().join("new").exists()),
            Some(()) => assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0),
        }
    }
    // Committed, the directories stay.
    let dir = d.path().join("made/out");
    let mut outputs = Outputs::new();
    outputs.add_frames_by_name(&dir, &names, &seq, &FrameWriteOptions::default()).unwrap();
    outputs.commit().unwrap();
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 3);
}
