//! Property test: valid OBJ, PLY and OFF files corrupted at random byte positions
//! (flipped, deleted, truncated; anywhere, or within the header) are read or refused
//! with an error naming the file, never a panic; what is read has finite positions.

use proptest::prelude::*;
use spacetime_geometry::fixtures;
use spacetime_io::*;

fn samples() -> Vec<(&'static str, Vec<u8>)> {
    let m = fixtures::icosphere(1);
    let p: Vec<[f64; 3]> = m.positions().iter().map(|v| [v.x, v.y, v.z]).collect();
    let f = m.surface().faces();
    vec![
        ("a.obj", obj_string(&p, f).into_bytes()),
        ("a.ply", ply_bytes(&p, f, PlyEncoding::BinaryLittleEndian)),
        ("b.ply", ply_bytes(&p, f, PlyEncoding::BinaryBigEndian)),
        ("c.ply", ply_bytes(&p, f, PlyEncoding::Ascii)),
        ("d.off", off_string(&p, f).into_bytes()),
    ]
}

#[derive(Debug, Clone)]
enum Damage {
    Set(usize, u8),
    Delete(usize, usize),
    Truncate(usize),
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Damage::Set(i, b)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Damage::Delete(i, n)),
        any::<usize>().prop_map(Damage::Truncate),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn corrupted_files_never_panic(
        which in 0usize..5,
        header_only in any::<bool>(),
        hits in prop::collection::vec(damage(), 1..6),
    ) {
        let (name, mut bytes) = samples().swap_remove(which);
        for d in hits {
            // Header damage: the first 160 bytes (PLY's header, OFF's counts, OBJ's first lines).
            let n = if header_only { bytes.len().clamp(1, 160) } else { bytes.len().max(1) };
            match d {
                Damage::Set(i, b) => { let i = i % n; if i < bytes.len() { bytes[i] = b; } }
                Damage::Delete(i, k) => { let i = i % n; let end = (i + k).min(bytes.len()); bytes.drain(i.min(end)..end); }
                Damage::Truncate(i) => bytes.truncate(i % n),
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, &bytes).unwrap();
        // Either outcome is fine; a panic fails the test. Errors must name the file.
        match read_mesh(&path, Polygons::Refuse) {
            Err(e) => {
                prop_assert!(e.to_string().contains(name), "{}", e);
                let line = error_line(&e);
                prop_assert!(!line.chars().any(char::is_control), "{:?}", line);
            }
            Ok(m) => prop_assert!(m.mesh.positions().iter().all(|p| p.iter().all(|c| c.is_finite()))),
        }
    }
}

#[test]
fn an_error_line_has_no_control_characters_even_from_a_hostile_file_name() {
    // A file name may hold a line break or a terminal escape; the one-line message
    // writes them visibly instead of passing them to the terminal.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad\nname\u{1b}[2J.obj");
    std::fs::write(&path, b"v 0 0 0\nf 1 2 3\n").unwrap();
    let e = read_mesh(&path, Polygons::Refuse).unwrap_err();
    let line = error_line(&e);
    assert!(!line.chars().any(char::is_control), "{line:?}");
    assert!(line.contains("bad name\\u{1b}[2J.obj"), "{line}");
}
