//! Every sequence and static mesh in `../shared/data` reads, with the counts its README
//! gives. Skipped, with a message, where that folder is absent (a fresh checkout).

use spacetime_io::{read_mesh, read_sequence, ReadOptions, SequenceSource};
use std::path::PathBuf;

fn data() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("skipped: {} is absent (real data lives beside the checkout)", d.display());
        None
    }
}

#[test]
fn sequences_match_the_readme() {
    let Some(d) = data() else { return };
    for (name, frames, v, f, first, last) in [
        ("horse-gallop", 48, 8431, 16843, "0001.obj", "0048.obj"),
        ("crane-40", 40, 10002, 20000, "mesh_0000.obj", "mesh_0039.obj"),
        ("pcow-60", 60, 2904, 5804, "1.obj", "60.obj"),
    ] {
        let s = read_sequence(&SequenceSource::Directory(d.join("sequences").join(name)), &ReadOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let names = s.file_names();
        assert_eq!(
            (s.sequence.n_frames(), s.sequence.n_vertices(), s.sequence.surface().n_faces()),
            (frames, v, f),
            "{name}"
        );
        assert_eq!((names[0].as_str(), names[frames - 1].as_str()), (first, last), "{name}");
        if name == "pcow-60" {
            // Natural order: 1, 2, ..., 9, 10, not 1, 10, 11, ...
            assert_eq!(names[9], "10.obj");
            assert!(s.sequence.surface().summary().is_closed());
        }
    }
}

#[test]
fn static_meshes_match_the_readme() {
    let Some(d) = data() else { return };
    for (file, v, f, genus, boundary, unused) in [
        ("spot.obj", 2930, 5856, Some(0), 0, 0),
        ("armadillo.obj", 25002, 50000, Some(0), 0, 0),
        ("fertility.off", 23188, 46388, Some(4), 0, 0),
        ("nefertiti.obj", 49971, 99938, Some(0), 0, 0),
        ("stanford-bunny.obj", 35947, 69451, None, 223, 1113),
    ] {
        let m = read_mesh(&d.join("static").join(file), spacetime_io::Polygons::Refuse)
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        let s = m.mesh.surface();
        let sum = s.summary();
        assert_eq!((s.n_vertices(), s.n_faces()), (v, f), "{file}");
        assert_eq!(sum.boundary_edges, boundary, "{file}");
        assert_eq!(s.unused_vertices().len(), unused, "{file}");
        if genus.is_some() {
            assert_eq!(sum.genus, genus, "{file}");
            assert_eq!(sum.components, 1, "{file}");
        }
    }
}
