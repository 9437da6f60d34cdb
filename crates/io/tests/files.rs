//! Write-then-read round trips and every kind of bad input, on real files in a
//! temporary directory.

use spacetime_geometry::fixtures;
use spacetime_io::*;
use std::path::{Path, PathBuf};

fn write_seq(dir: &Path, seq: &spacetime_geometry::Sequence, format: FrameFormat, ext: &str) -> Vec<PathBuf> {
    let names: Vec<String> = (1..=seq.n_frames()).map(|k| format!("{k}.{ext}")).collect();
    write_frames(dir, &names, seq, format, &FrameWriteOptions::default()).unwrap()
}

fn read_dir(dir: &Path) -> Result<LoadedSequence, IoError> {
    read_sequence(&SequenceSource::Directory(dir.to_path_buf()), &ReadOptions::default())
}

#[test]
fn frames_round_trip_bit_exactly_in_natural_order() {
    let seq = fixtures::wobbling_sphere(12);
    for (format, ext) in [
        (FrameFormat::Obj, "obj"),
        (FrameFormat::Ply(PlyEncoding::BinaryLittleEndian), "ply"),
        (FrameFormat::Ply(PlyEncoding::BinaryBigEndian), "ply"),
        (FrameFormat::Ply(PlyEncoding::Ascii), "ply"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        write_seq(dir.path(), &seq, format, ext);
        let back = read_dir(dir.path()).unwrap();
        // 1..12 in numeric order, not 1, 10, 11, 12, 2, ...
        assert_eq!(back.file_names()[..4], ["1", "2", "3", "4"].map(|s| format!("{s}.{ext}")));
        assert_eq!(back.sequence.surface().faces(), seq.surface().faces(), "{format:?}");
        for (a, b) in back.sequence.positions().iter().zip(seq.positions()) {
            for c in 0..3 {
                assert_eq!(a[c].to_bits(), b[c].to_bits(), "{format:?}");
            }
        }
        // No temporary file left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 12);
    }
}

/// Two files of one directory that name the same frame (`1.obj` beside `01.obj`, or
/// `frame_7.obj` beside `frame_7.ply`) are refused, naming both: natural order would
/// put one first by a tie-break (fewer zeros first), a guess, and a sequence converted
/// to another format in place would read every frame twice. Padded names that are
/// different numbers read as before.
#[test]
fn two_files_of_one_frame_are_refused() {
    let seq = fixtures::wobbling_sphere(3);
    let dir = tempfile::tempdir().unwrap();
    let names = ["1.obj", "2.obj", "3.obj"].map(String::from);
    write_frames(dir.path(), &names, &seq, FrameFormat::Obj, &FrameWriteOptions::default()).unwrap();
    std::fs::copy(dir.path().join("2.obj"), dir.path().join("01.obj")).unwrap();
    let e = read_dir(dir.path()).unwrap_err().to_string();
    assert!(e.ends_with(": 1.obj and 01.obj name the same frame (their names differ only in zero padding or format): remove or rename one, or list the frames in order with --then"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let names = ["frame_6.obj", "frame_7.obj", "frame_8.obj"].map(String::from);
    write_frames(dir.path(), &names, &seq, FrameFormat::Obj, &FrameWriteOptions::default()).unwrap();
    let again = ["frame_7.ply".to_string()];
    let one = spacetime_geometry::Sequence::new(seq.surface().clone(), vec![seq.frame(1).to_vec()]).unwrap();
    write_frames(dir.path(), &again, &one, FrameFormat::Ply(PlyEncoding::Ascii), &FrameWriteOptions { force: true })
        .unwrap();
    let e = read_dir(dir.path()).unwrap_err().to_string();
    assert!(e.contains("frame_7.obj and frame_7.ply name the same frame"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let names = ["f_0009.obj", "f_0010.obj", "f_100.obj"].map(String::from);
    write_frames(dir.path(), &names, &seq, FrameFormat::Obj, &FrameWriteOptions::default()).unwrap();
    assert_eq!(read_dir(dir.path()).unwrap().file_names(), names);
}

/// Names that are decimal numbers with fractions of unequal lengths (frame times, say)
/// sort one way by their runs of digits (`0.5 < 0.25`: 5 < 25) and the other read as
/// numbers: which is meant is a guess, so such a directory is refused, naming the two
/// (it was read as 0.5, 0.25, 0.75, 1.0, silently out of time order). Fractions of one
/// length agree both ways and are read; a `.` between a word and digits is no decimal.
#[test]
fn names_ordered_otherwise_as_decimals_are_refused() {
    let seq = fixtures::wobbling_sphere(4);
    let write = |names: [&str; 4]| {
        let dir = tempfile::tempdir().unwrap();
        for (k, name) in names.iter().enumerate() {
            let one = spacetime_geometry::Sequence::new(seq.surface().clone(), vec![seq.frame(k).to_vec()]).unwrap();
            write_frames(dir.path(), &[name.to_string()], &one, FrameFormat::Obj, &FrameWriteOptions { force: true })
                .unwrap();
        }
        dir
    };
    let dir = write(["0.25.obj", "0.5.obj", "0.75.obj", "1.0.obj"]);
    let e = read_dir(dir.path()).unwrap_err().to_string();
    assert!(e.ends_with(": 0.5.obj comes before 0.25.obj by their runs of digits, after it read as decimal numbers: which order is meant is a guess; write the numbers' fractions with one count of digits (0.50, 0.25), or list the frames in order with --then"), "{e}");
    for names in
        [["0.25.obj", "0.50.obj", "0.75.obj", "1.00.obj"], ["frame.9.obj", "frame.10.obj", "t_1.2.obj", "t_1.3.obj"]]
    {
        let dir = write(names);
        assert_eq!(read_dir(dir.path()).unwrap().file_names(), names.map(String::from), "{names:?}");
    }
}

/// A hidden file is no frame (as a shell's `*.obj` leaves it out; macOS leaves
/// `._0001.obj` beside copied files): it used to be read, and sorted first. A compressed
/// frame among plain ones is an error: skipped as an unknown file, it dropped its frame
/// from the middle of the sequence.
#[test]
fn hidden_files_are_no_frames_and_compressed_frames_are_refused() {
    let seq = fixtures::wobbling_sphere(3);
    let dir = tempfile::tempdir().unwrap();
    let names = ["0.obj", "1.obj", "2.obj"].map(String::from);
    write_frames(dir.path(), &names, &seq, FrameFormat::Obj, &FrameWriteOptions::default()).unwrap();
    std::fs::write(dir.path().join("._0.obj"), b"\0\x05\x16\x07 resource fork").unwrap();
    std::fs::copy(dir.path().join("2.obj"), dir.path().join(".3.obj")).unwrap();
    std::fs::write(dir.path().join("notes.txt"), "not a frame").unwrap();
    assert_eq!(read_dir(dir.path()).unwrap().file_names(), names);
    for compressed in ["1.obj.gz", "1.PLY.xz", "1.off.zst"] {
        let path = dir.path().join(compressed);
        std::fs::write(&path, b"compressed").unwrap();
        let e = read_dir(dir.path()).unwrap_err().to_string();
        assert_eq!(
            e,
            format!("{}: compressed frame files are not read: decompress it (gunzip, unxz, ...) or move it out of the directory; the sequence would lose its frame", path.display())
        );
        std::fs::remove_file(path).unwrap();
    }
    std::fs::write(dir.path().join("archive.tar.gz"), b"not a frame").unwrap();
    assert_eq!(read_dir(dir.path()).unwrap().file_names(), names);
}

/// A frame file whose name is not UTF-8 is read (its name shown lossily), but frames are
/// not written under its name: the lossy form, `\u{FFFD}1.obj`, is another file's name.
#[cfg(unix)]
#[test]
fn frames_are_not_written_under_a_name_that_is_not_utf8() {
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().unwrap();
    let seq = fixtures::bar(2);
    let names: Vec<PathBuf> = (1..=2)
        .map(|k| dir.path().join(std::ffi::OsStr::from_bytes(&[0xff, b'0' + k, b'.', b'o', b'b', b'j'])))
        .collect();
    for (k, name) in names.iter().enumerate() {
        std::fs::write(
            name,
            obj_string(&seq.frame(k).iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(), seq.surface().faces()),
        )
        .unwrap();
    }
    let back = read_dir(dir.path()).unwrap();
    assert_eq!(back.file_names(), ["\u{FFFD}1.obj", "\u{FFFD}2.obj"]);
    let e = back.output_names().unwrap_err().to_string();
    assert!(
        e.ends_with("1.obj: its name is not UTF-8, and the output would be written under it: rename the input files"),
        "{e}"
    );
}

#[test]
fn times_from_a_list_or_a_rate() {
    let dir = tempfile::tempdir().unwrap();
    write_seq(dir.path(), &fixtures::bar(3), FrameFormat::Obj, "obj");
    let src = SequenceSource::Directory(dir.path().to_path_buf());
    let s = read_sequence(&src, &ReadOptions { times: FrameTimes::FrameRate(24.0), ..Default::default() }).unwrap();
    assert_eq!(s.sequence.times()[2], 2.0 / 24.0);
    let s = read_sequence(&src, &ReadOptions { times: FrameTimes::List(vec![0.0, 0.1, 0.5]), ..Default::default() })
        .unwrap();
    assert_eq!(s.sequence.times(), &[0.0, 0.1, 0.5]);
    let e = read_sequence(&src, &ReadOptions { times: FrameTimes::List(vec![0.0, 0.1, 0.1]), ..Default::default() })
        .unwrap_err();
    assert!(e.to_string().contains("strictly increasing"), "{e}");
}

/// A geometry error names the file it is about: the frame's file for a coordinate out
/// of range, the sequence for its times. A single file was named by its parent, and
/// one in the working directory by an empty name: "error: : frame 0, vertex 0: ...".
#[test]
fn a_geometry_error_names_the_file_or_the_sequence() {
    let dir = tempfile::tempdir().unwrap();
    let files = write_seq(dir.path(), &fixtures::bar(3), FrameFormat::Obj, "obj");
    let text = std::fs::read_to_string(&files[1]).unwrap().replacen("v ", "v 1e200 0 0 # ", 1);
    std::fs::write(&files[1], text).unwrap();
    let read = |src: &SequenceSource, times: FrameTimes| {
        read_sequence(src, &ReadOptions { times, ..Default::default() }).unwrap_err().to_string()
    };
    let e = read(&SequenceSource::Directory(dir.path().to_path_buf()), FrameTimes::Indices);
    assert_eq!(
        e,
        format!(
            "{}: frame 1, vertex 0: coordinate x = 1e200 is outside the supported range |x| <= 1e100",
            files[1].display()
        )
    );
    let e = read(&SequenceSource::Files(vec![files[1].clone()]), FrameTimes::Indices);
    assert!(e.starts_with(&format!("{}: frame 0, vertex 0: coordinate x = 1e200", files[1].display())), "{e}");
    let e = read(&SequenceSource::Files(vec![files[0].clone(), files[2].clone()]), FrameTimes::List(vec![1.0, 1.0]));
    assert_eq!(
        e,
        format!(
            "{} .. {}: frame times must be strictly increasing: t[1] = 1 after t[0] = 1",
            files[0].display(),
            files[2].display()
        )
    );
}

/// A sequence whose largest coordinate is below the smallest scale, 1e-100, is refused
/// naming the sequence and that coordinate (it was read, and its edits and smoothing
/// went wrong in the ways docs/file-formats.md lists).
#[test]
fn a_sequence_below_the_smallest_scale_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let tiny = fixtures::bar(2).scaled_by_power_of_two(-570);
    write_seq(dir.path(), &tiny, FrameFormat::Obj, "obj");
    let e = read_dir(dir.path()).unwrap_err().to_string();
    let want =
        format!("{}: its largest coordinate, y = 2.5876317516494047e-171 (frame 0, vertex 168)", dir.path().display());
    assert!(e.starts_with(&want) && e.contains("is below the supported scale 1e-100"), "{e}");
}

/// Writes the bar's 3 frames as OBJ and lets `corrupt` edit the text of frame `k`.
fn corrupted(k: usize, corrupt: impl Fn(String) -> String) -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let files = write_seq(dir.path(), &fixtures::bending_bar(3), FrameFormat::Obj, "obj");
    let text = std::fs::read_to_string(&files[k]).unwrap();
    std::fs::write(&files[k], corrupt(text)).unwrap();
    let err = read_dir(dir.path()).unwrap_err().to_string();
    (dir, err)
}

fn replace_line(text: &str, line: usize, with: &str) -> String {
    text.lines()
        .enumerate()
        .map(|(i, l)| if i + 1 == line { with.to_string() } else { l.to_string() })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn different_face_lists_name_frame_and_face() {
    // Line 172 + 6 is face 5; reorder its vertices in frame 2.
    let (_d, e) = corrupted(2, |t| replace_line(&t, 178, "f 2 1 7"));
    assert!(e.contains("3.obj (frame 2)") && e.contains("face 5"), "{e}");
}

#[test]
fn a_missing_vertex_names_the_frame() {
    let (_d, e) = corrupted(1, |t| replace_line(&t, 172, ""));
    assert!(e.contains("2.obj (frame 1)") && e.contains("171 vertices"), "{e}");
}

#[test]
fn a_nan_names_file_and_line() {
    let (_d, e) = corrupted(1, |t| replace_line(&t, 10, "v 0 nan 1"));
    assert!(e.contains("2.obj: line 10") && e.contains("vertex 9") && e.contains("NaN"), "{e}");
    let (_d, e) = corrupted(0, |t| replace_line(&t, 3, "v inf 0 1"));
    assert!(e.contains("1.obj: line 3") && e.contains("inf"), "{e}");
}

#[test]
fn a_non_manifold_edge_is_named() {
    // A third face on edge (1, 2) (0-based 0, 1), in every frame.
    let dir = tempfile::tempdir().unwrap();
    let files = write_seq(dir.path(), &fixtures::bar(2), FrameFormat::Obj, "obj");
    for f in &files {
        let t = std::fs::read_to_string(f).unwrap() + "f 1 2 9\n";
        std::fs::write(f, t).unwrap();
    }
    let e = read_dir(dir.path()).unwrap_err().to_string();
    assert!(e.contains("non-manifold edge (0, 1)") && e.contains("1.obj"), "{e}");
}

/// A topology error names where its faces (or its vertex) stand in the file: the lines
/// of a text file, and after fan triangulation the file's face each triangle came from
/// (the triangle numbers alone would send a user to the wrong faces).
#[test]
fn a_topology_error_names_where_its_faces_stand() {
    let dir = tempfile::tempdir().unwrap();
    let v = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 1 1 1\nv 2 2 2\n";
    let cases = [
        (
            format!("{v}f 1 2 3\n# a comment\nf 3 2 1\n"),
            Polygons::Refuse,
            "faces 0 and 1 are duplicates (vertices [0, 1, 2]) (face 0: line 7; face 1: line 9)",
        ),
        (
            format!("{v}f 1 2 3\nf 1 2 4\nf 2 1 5\n"),
            Polygons::Refuse,
            "non-manifold edge (0, 1): shared by 3 faces [0, 1, 2] (face 0: line 7; face 1: line 8; face 2: line 9)",
        ),
        (
            format!("{v}f 1 2 3 4\nf 1 2 5\nf 2 1 6\n"),
            Polygons::FanTriangulate,
            "non-manifold edge (0, 1): shared by 3 faces [0, 2, 3] (triangle 0: of the file's face 0, line 7; \
             triangle 2: of the file's face 1, line 8; triangle 3: of the file's face 2, line 9)",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv -1 0 0\nf 1 2 3\nf 1 4 5\n".to_string(),
            Polygons::Refuse,
            "non-manifold vertex 0: its faces form 2 separate fans, not one (vertex 0: line 1)",
        ),
    ];
    for (text, polygons, want) in cases {
        let e = read_mesh_error(&dir, &text, polygons);
        assert!(e.ends_with(want), "{e}");
    }
    // A face that repeats a vertex is named with its line, before its fan is formed.
    let e = read_mesh_error(&dir, &format!("{v}f 1 2 3 3\n"), Polygons::FanTriangulate);
    assert!(e.ends_with("m.obj: line 7: face 0 repeats vertex 2: [0, 1, 2, 2]"), "{e}");
    // A binary file's faces are its elements: their numbers say it all.
    let mut ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for p in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]] {
        p.iter().for_each(|c| ply.extend(c.to_le_bytes()));
    }
    for f in [[0i32, 1, 2], [2, 1, 0]] {
        ply.push(3);
        f.iter().for_each(|i| ply.extend(i.to_le_bytes()));
    }
    let path = dir.path().join("b.ply");
    std::fs::write(&path, &ply).unwrap();
    let e = read_mesh(&path, Polygons::Refuse).unwrap_err().to_string();
    assert!(e.ends_with("b.ply: faces 0 and 1 are duplicates (vertices [0, 1, 2])"), "{e}");
}

fn read_mesh_error(dir: &tempfile::TempDir, text: &str, polygons: Polygons) -> String {
    let path = dir.path().join("m.obj");
    std::fs::write(&path, text).unwrap();
    read_mesh(&path, polygons).unwrap_err().to_string()
}

#[test]
fn an_index_out_of_range_names_the_line() {
    let (_d, e) = corrupted(0, |t| replace_line(&t, 173, "f 1 2 999"));
    assert!(e.contains("1.obj: line 173") && e.contains("vertex 998"), "{e}");
}

#[test]
fn a_quad_face_is_refused_unless_triangulated() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("quad.obj");
    std::fs::write(&p, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
    let e = read_mesh(&p, Polygons::Refuse).unwrap_err().to_string();
    assert!(e.contains("quad.obj: line 5") && e.contains("4 vertices") && e.contains("triangulat"), "{e}");
    let m = read_mesh(&p, Polygons::FanTriangulate).unwrap();
    assert_eq!(m.mesh.surface().faces(), &[[0, 1, 2], [0, 2, 3]]);
}

#[test]
fn empty_and_missing_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let e = read_dir(dir.path()).unwrap_err().to_string();
    assert!(e.contains("no frame files"), "{e}");
    let e = read_dir(&dir.path().join("nope")).unwrap_err().to_string();
    assert!(e.starts_with("cannot read") && e.contains("nope"), "{e}");
    let p = dir.path().join("empty.obj");
    std::fs::write(&p, "").unwrap();
    let e = read_mesh(&p, Polygons::Refuse).unwrap_err().to_string();
    assert!(e.contains("empty.obj") && e.contains("empty"), "{e}");
}

#[test]
fn a_truncated_binary_ply_names_the_element() {
    let dir = tempfile::tempdir().unwrap();
    let files = write_seq(dir.path(), &fixtures::bar(2), FrameFormat::Ply(PlyEncoding::BinaryLittleEndian), "ply");
    let b = std::fs::read(&files[1]).unwrap();
    std::fs::write(&files[1], &b[..b.len() / 2]).unwrap();
    let e = read_dir(dir.path()).unwrap_err().to_string();
    assert!(e.contains("2.ply") && e.contains("truncated") && e.contains("vertex"), "{e}");
}

#[test]
fn a_failed_write_leaves_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.obj");
    std::fs::write(&p, "old").unwrap();
    // A directory where the file should go: the rename fails, the old file stays.
    std::fs::create_dir(dir.path().join("b.obj")).unwrap();
    let e = write_atomic(&dir.path().join("b.obj"), b"new");
    assert!(e.is_err());
    assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "no temporary file left");
}

#[test]
fn static_formats_read() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.off");
    std::fs::write(&p, "OFF\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n").unwrap();
    let m = read_mesh(&p, Polygons::Refuse).unwrap();
    assert_eq!(m.format, Format::Off);
    assert_eq!(m.mesh.surface().n_edges(), 6);
    let e = read_mesh(&dir.path().join("t.stl"), Polygons::Refuse).unwrap_err().to_string();
    assert!(e.contains("unknown mesh format"), "{e}");
}

#[cfg(unix)]
#[test]
fn written_files_are_readable_by_others_as_ordinary_files() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.obj");
    spacetime_io::write_atomic(&path, b"v 0 0 0\n").unwrap();
    let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode & 0o644, 0o644, "mode {mode:o}");
}

/// A gap in the numbering of frames named alike is found where it is, and even steps,
/// names not alike, and numbers beyond `u64` are no gap.
#[test]
fn a_gap_in_the_frame_numbers_is_named() {
    let files = |names: &[&str]| names.iter().map(|n| Path::new("d").join(n)).collect::<Vec<_>>();
    let gap = |names: &[&str]| numbering_gap(&files(names));
    let e = gap(&["m_0000.obj", "m_0001.obj", "m_0002.ply", "m_0005.obj", "m_0006.obj"]).unwrap();
    assert_eq!(
        e,
        "the frame numbers step by 1 but jump from 2 to 5 (m_0002.ply to m_0005.obj): 2 frame file(s) may be missing \
         there; frames are timed by position, not number (m_0005.obj is frame 3), so that time step is as long as \
         the others"
    );
    // Steps of 10 with one of 20: one file missing.
    assert!(gap(&["10.obj", "20.obj", "40.obj"]).unwrap().contains("step by 10 but jump from 20 to 40"));
    // The natural order's classic 1, 2, 10 is a jump too.
    assert!(gap(&["1.obj", "2.obj", "10.obj"]).unwrap().contains("7 frame file(s)"));
    for even in [
        &["0.obj", "2.obj", "4.obj", "6.obj"][..],
        &["a1.obj", "a2.obj"],
        &["a1.obj", "b2.obj", "a4.obj"],
        &["x.obj", "y.obj", "z.obj"],
        &["1_a.obj", "2_a.obj", "4_b.obj"],
        &["1.obj", "2.obj", "99999999999999999999999.obj"],
    ] {
        assert_eq!(gap(even), None, "{even:?}");
    }
    // From a directory read, in its order.
    let dir = tempfile::tempdir().unwrap();
    let written = write_seq(dir.path(), &fixtures::bar(4), FrameFormat::Obj, "obj");
    std::fs::rename(&written[3], dir.path().join("9.obj")).unwrap();
    let loaded = read_dir(dir.path()).unwrap();
    assert!(numbering_gap(&loaded.files).unwrap().contains("jump from 3 to 9 (3.obj to 9.obj)"));
}

/// Lines ended by `\r` alone (classic Mac OS) read as lines, in OBJ, OFF, ascii PLY and
/// a binary PLY's header, as `\n` and `\r\n` do: they were one line ("vertex 0 has 15
/// values", "file ends before vertex 0", "no 'end_header' line"). Errors name the line.
#[test]
fn lines_ended_by_a_carriage_return_alone_are_lines() {
    let dir = tempfile::tempdir().unwrap();
    let ply_header = |format: &str| {
        format!(
            "ply\nformat {format} 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
             element face 1\nproperty list uchar int vertex_indices\nend_header\n"
        )
    };
    let mut binary = ply_header("binary_little_endian").replace('\n', "\r").into_bytes();
    for x in [0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        binary.extend_from_slice(&x.to_le_bytes());
    }
    binary.extend_from_slice(&[3, 0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0]);
    let texts = [
        ("t.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_string()),
        ("t.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n".to_string()),
        ("t.ply", format!("{}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", ply_header("ascii"))),
    ];
    let read = |name: &str, bytes: &[u8]| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        read_mesh(&path, Polygons::Refuse).map(|m| m.mesh.positions().to_vec()).map_err(|e| e.to_string())
    };
    for (name, text) in &texts {
        let lf = read(name, text.as_bytes()).unwrap();
        assert_eq!(lf[1], spacetime_geometry::Vector3::new(1.0, 0.0, 0.0));
        assert_eq!(read(name, text.replace('\n', "\r").as_bytes()).unwrap(), lf, "{name}");
        assert_eq!(read(name, text.replace('\n', "\r\n").as_bytes()).unwrap(), lf, "{name}");
    }
    assert_eq!(read("b.ply", &binary).unwrap()[1], spacetime_geometry::Vector3::new(1.0, 0.0, 0.0));
    let e = read("bad.obj", b"v 0 0 0\rv 1 0 0\rv 0 1 x\rf 1 2 3\r").unwrap_err();
    assert!(e.ends_with("bad.obj: line 3: vertex 2: 'x' is not a number"), "{e}");
}
