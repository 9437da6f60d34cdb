//! The viewer page's data, read back from the HTML as a browser would; the browser test
//! (`cargo xtask verify`, layer viewer) checks what the page draws.

use base64::Engine;
use spacetime_geometry::{fixtures, Sequence, Vector3};
use spacetime_viz::{
    check_viewer_size, glb_bytes, viewer_html, CompareError, ViewedSequence, ViewerColour, ViewerError,
    MAX_VIEWER_POSITION_BYTES,
};

/// The JSON data of a page.
fn data(page: &str) -> serde_json::Value {
    let start = page.find(r#"type="application/json">"#).unwrap() + r#"type="application/json">"#.len();
    let end = start + page[start..].find("</script>").unwrap();
    serde_json::from_str(&page[start..end]).unwrap()
}

fn floats(text: &serde_json::Value) -> Vec<f32> {
    let bytes = base64::engine::general_purpose::STANDARD.decode(text.as_str().unwrap()).unwrap();
    bytes.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect()
}

fn view<'a>(seq: &'a Sequence, name: &'a str) -> ViewedSequence<'a> {
    ViewedSequence { sequence: seq, name }
}

#[test]
fn positions_read_back_as_the_frames_in_the_unit_sphere() {
    // Far from the origin and far from unit size: the page's f32 positions are
    // (p - centre) / radius of the bounding box, so every frame keeps its shape.
    let seq = fixtures::wobbling_sphere(5).scaled_by_power_of_two(-60);
    let shift = Vector3::new(3e-12, -1e-12, 5e-13);
    let moved: Vec<Vector3<f64>> = seq.positions().iter().map(|p| p + shift).collect();
    let mut seq = seq;
    seq.set_positions(moved).unwrap();
    let page = viewer_html(&view(&seq, "sphere"), None, ViewerColour::Displacement, "t").unwrap();
    let d = data(&page);
    let (lo, hi) = seq.bounding_box();
    let (centre, radius) = ((lo + hi) / 2.0, (hi - lo).norm() / 2.0);
    assert_eq!(d["scale"].as_f64().unwrap(), radius);
    let got = floats(&d["sequences"][0]["positions"]);
    assert_eq!(got.len(), 3 * seq.positions().len());
    for (i, p) in seq.positions().iter().enumerate() {
        for c in 0..3 {
            let want = (p[c] - centre[c]) / radius;
            assert!((got[3 * i + c] as f64 - want).abs() <= 1e-7 * want.abs().max(1.0), "{i} {c}");
            assert!(want.abs() <= 1.0 + 1e-12);
        }
    }
    assert_eq!(d["times"].as_array().unwrap().len(), 5);
    assert_eq!(d["vertices"].as_u64().unwrap() as usize, seq.n_vertices());
}

#[test]
fn a_translated_copy_is_displaced_by_the_translation_everywhere() {
    let a = fixtures::twisting_cylinder(4);
    let t = Vector3::new(0.3, -0.4, 1.2); // |t| = 1.3
    let mut b = a.clone();
    b.set_positions(a.positions().iter().map(|p| p + t).collect()).unwrap();
    let page = viewer_html(&view(&a, "a"), Some(&view(&b, "b")), ViewerColour::Displacement, "t").unwrap();
    let d = &data(&page)["displacement"];
    for key in ["mean", "max"] {
        for x in d[key].as_array().unwrap() {
            assert!((x.as_f64().unwrap() - 1.3).abs() < 1e-12, "{key}: {x}");
        }
    }
    assert!((d["range"].as_f64().unwrap() - 1.3).abs() < 1e-12);
    assert!(page.contains(r#"id="legend-bar""#) && page.contains(r#"id="layout""#));
    // One sequence: the displacement is the motion from frame 0; frame 0 has none.
    let page = viewer_html(&view(&a, "a"), None, ViewerColour::Displacement, "t").unwrap();
    let d = &data(&page)["displacement"];
    assert_eq!(d["max"][0].as_f64().unwrap(), 0.0);
    let last = a.n_frames() - 1;
    let want = a.frame(0).iter().zip(a.frame(last)).map(|(p, q)| (q - p).norm()).fold(0.0, f64::max);
    assert_eq!(d["max"][last].as_f64().unwrap(), want);
}

#[test]
fn the_page_is_under_one_and_a_half_times_the_glb() {
    let seq = fixtures::wobbling_icosphere(3, 24);
    let page = viewer_html(&view(&seq, "sphere"), None, ViewerColour::Displacement, "t").unwrap();
    let glb = glb_bytes(&seq).unwrap();
    let ratio = page.len() as f64 / glb.len() as f64;
    assert!(ratio < 1.5, "page {} bytes, glb {} bytes: {ratio:.2}x", page.len(), glb.len());
}

#[test]
fn names_cannot_close_the_script_or_inject_markup() {
    let seq = fixtures::bar(3);
    let name = r#"</script><script>alert(1)</script><b>"x"&"#;
    let page = viewer_html(&view(&seq, name), None, ViewerColour::None, name).unwrap();
    assert_eq!(page.matches("</script>").count(), 2, "the data's and the renderer's script elements only");
    assert!(!page.contains("<b>"));
    assert_eq!(data(&page)["sequences"][0]["name"].as_str().unwrap(), name);
    assert!(!page.contains(r#"id="legend-bar""#), "no colour, one sequence: no legend");
}

#[test]
fn bad_pairs_and_empty_boxes_are_refused_with_what_is_wrong() {
    let a = fixtures::bar(3);
    let b = fixtures::bar(4);
    let err = viewer_html(&view(&a, "a"), Some(&view(&b, "b")), ViewerColour::Displacement, "t").unwrap_err();
    assert_eq!(err, ViewerError::Compare(CompareError::Mismatch { what: "frames", got: 4, expected: 3 }));
    assert!(err.to_string().contains("4 frames, the first 3"), "{err}");
    // Same counts, one face reordered differently.
    let mut faces = a.surface().faces().to_vec();
    faces[5] = [faces[5][0], faces[5][2], faces[5][1]];
    let surface = spacetime_topology::SurfaceTopology::new(a.n_vertices(), faces).unwrap();
    let c = Sequence::new(surface, (0..3).map(|k| a.frame(k).to_vec()).collect()).unwrap();
    let err = viewer_html(&view(&a, "a"), Some(&view(&c, "c")), ViewerColour::Displacement, "t").unwrap_err();
    assert_eq!(err, ViewerError::Compare(CompareError::OtherTriangles { face: 5 }));
    // Every vertex at one point.
    let point = Sequence::new(a.surface().clone(), vec![vec![Vector3::new(1.0, 2.0, 3.0); a.n_vertices()]; 2]).unwrap();
    let err = viewer_html(&view(&point, "p"), None, ViewerColour::Displacement, "t").unwrap_err();
    assert!(matches!(err, ViewerError::NothingToDraw { .. }), "{err}");
}

#[test]
fn the_size_limit_counts_every_frame_of_every_sequence() {
    // 200 MB of f32 positions: 16,666,666 vertex-frames of one sequence, half with two.
    assert!(check_viewer_size(1000, 16_666, 1).is_ok());
    assert!(check_viewer_size(1000, 16_667, 1).is_err());
    let err = check_viewer_size(1000, 16_666, 2).unwrap_err();
    assert_eq!(
        err,
        ViewerError::TooLarge {
            bytes: 399_984_000,
            frames: 1000,
            vertices: 16_666,
            sequences: 2,
            limit: MAX_VIEWER_POSITION_BYTES
        }
    );
    assert!(err.to_string().contains("over its limit of 200000000"), "{err}");
    assert!(check_viewer_size(usize::MAX, usize::MAX, 2).is_err(), "no overflow");
}
