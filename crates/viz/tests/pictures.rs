//! The renderer on scenes whose pictures are known, and the glTF export read back.

use spacetime_geometry::{fixtures, Compact, Sequence, Vector3};
use spacetime_topology::SurfaceTopology;
use spacetime_viz::*;

fn options(w: u32) -> RenderOptions {
    RenderOptions { width: w, height: w, background: [255, 255, 255], colour: [200, 100, 50] }
}

#[test]
fn a_flat_triangle_covers_its_area_in_its_colour() {
    // Right triangle over half of the framed square, facing the camera.
    let s = SurfaceTopology::new(4, vec![[0, 1, 2]]).unwrap();
    let p = vec![
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(1.0, 1.0, 0.0),
    ];
    let cam =
        Camera::framing(Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 1.0, 0.0), Vector3::new(0.0, 0.0, -1.0), 0.0);
    let img = render(&s, &p, None, &cam, &options(100));
    let covered = img.pixels().filter(|px| px.0 != [255, 255, 255]).count();
    assert!((covered as i64 - 5000).abs() <= 110, "coverage {covered} of the expected 5,000 pixels");
    // Facing the headlight: shading 1, the colour itself. Lower-left is inside, upper-right outside.
    assert_eq!(img.get_pixel(10, 90).0, [200, 100, 50]);
    assert_eq!(img.get_pixel(90, 10).0, [255, 255, 255]);
}

#[test]
fn the_nearer_surface_wins_whatever_the_order() {
    let s = SurfaceTopology::new(6, vec![[0, 1, 2], [3, 4, 5]]).unwrap();
    let tri = |z: f64| vec![Vector3::new(0.0, 0.0, z), Vector3::new(1.0, 0.0, z), Vector3::new(0.0, 1.0, z)];
    let cam =
        Camera::framing(Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 1.0, 1.0), Vector3::new(0.0, 0.0, -1.0), 0.05);
    for (near_first, far_first) in [(0.0, 1.0), (1.0, 0.0)] {
        // Looking along -z, larger z is nearer.
        let mut p = tri(near_first);
        p.extend(tri(far_first));
        let mut c = vec![[255, 0, 0]; 3];
        c.extend(vec![[0, 0, 255]; 3]);
        let img = render(&s, &p, Some(&c), &cam, &options(80));
        let nearer_is_red = near_first > far_first;
        let px = img.get_pixel(15, 60).0;
        assert_eq!(px, if nearer_is_red { [255, 0, 0] } else { [0, 0, 255] });
    }
}

#[test]
fn a_cube_shows_three_shades_and_a_silhouette() {
    let mut p = Vec::new();
    for c in 0..8 {
        p.push(Vector3::new((c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64));
    }
    let faces = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    let s = SurfaceTopology::new(8, faces).unwrap();
    let cam = Camera::default_view(Vector3::zeros(), Vector3::repeat(1.0));
    let img = render(&s, &p, None, &cam, &options(120));
    let mut shades: Vec<[u8; 3]> = img.pixels().map(|q| q.0).filter(|q| *q != [255, 255, 255]).collect();
    let covered = shades.len();
    shades.sort();
    shades.dedup();
    assert_eq!(shades.len(), 3, "three visible faces, three flat shades: {shades:?}");
    assert!(covered > 120 * 120 / 4 && covered < 120 * 120, "coverage {covered}");
}

#[test]
fn the_glb_reads_back_with_a_morph_target_per_frame_and_the_frame_times() {
    let shared = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/sequences/pcow-60");
    let seq: Sequence = if shared.is_dir() {
        spacetime_io::read_sequence(&spacetime_io::SequenceSource::Directory(shared), &Default::default())
            .unwrap()
            .sequence
    } else {
        fixtures::bending_bar(12).with_frame_rate(24.0).unwrap()
    };
    let k = seq.n_frames();
    let bytes = glb_bytes(&seq).unwrap();
    let g = gltf::Gltf::from_slice(&bytes).unwrap();
    let blob = g.blob.as_deref().unwrap();
    let mesh = g.meshes().next().unwrap();
    let prim = mesh.primitives().next().unwrap();
    assert_eq!(prim.morph_targets().count(), k);
    assert_eq!(g.animations().count(), 1);
    let anim = g.animations().next().unwrap();
    let channel = anim.channels().next().unwrap();
    let reader = channel.reader(|_| Some(blob));
    let times: Vec<f32> = reader.read_inputs().unwrap().collect();
    assert_eq!(times, seq.times().iter().map(|&t| t as f32).collect::<Vec<_>>());
    // Base + target k is frame k (to f32).
    let r = prim.reader(|_| Some(blob));
    let base: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
    let last = r.read_morph_targets().nth(k - 1).unwrap().0.unwrap().collect::<Vec<[f32; 3]>>();
    for (i, (b, d)) in base.iter().zip(&last).enumerate() {
        let x = seq.frame(k - 1)[i];
        for c in 0..3 {
            assert!(((b[c] + d[c]) as f64 - x[c]).abs() < 1e-5 * (1.0 + x[c].abs()));
        }
    }
}

#[test]
fn a_plot_too_small_for_its_margins_is_an_error_not_a_panic() {
    let s = Series { label: "a long legend entry".into(), points: vec![(0.0, 1.0), (1.0, 10.0)] };
    for size in [(0, 0), (1, 1), (110, 300), (300, 84)] {
        let err = line_plot("tiny", "x", "y", std::slice::from_ref(&s), YScale::Log, size).unwrap_err();
        assert!(err.to_string().contains("needs more than 110 x 84 pixels"), "{size:?}: {err}");
    }
    // Just above the margins it draws, legend clipped. No drawable point (none, or
    // none positive on a log axis) draws an empty frame: it used to hang, its x range
    // being 0 to infinity.
    assert!(line_plot("small", "x", "y", std::slice::from_ref(&s), YScale::Log, (111, 85)).is_ok());
    assert!(line_plot("empty", "x", "y", &[], YScale::Log, (300, 200)).is_ok());
    let negative = Series { label: "negative".into(), points: vec![(0.0, -1.0), (1.0, 0.0)] };
    assert!(line_plot("negative", "x", "y", &[negative], YScale::Log, (300, 200)).is_ok());
}

#[test]
fn a_line_plot_draws_its_series_in_its_colour_between_the_margins() {
    let s = Series { label: "y = x".into(), points: (0..=10).map(|i| (i as f64, i as f64)).collect() };
    let img = line_plot("test", "x", "y", &[s], YScale::Linear, (300, 200)).unwrap();
    assert_eq!((img.width(), img.height()), (300, 200));
    // The first palette colour (plotters' Palette99 entry 0) appears along the diagonal.
    let colour = img.get_pixel(10, 10).0;
    let coloured: Vec<(u32, u32)> = (0..300)
        .flat_map(|x| (0..200).map(move |y| (x, y)))
        .filter(|&(x, y)| {
            let p = img.get_pixel(x, y).0;
            p[0] > 200 && p[1] < 60 && p[2] < 100 && p != colour
        })
        .collect();
    assert!(coloured.len() > 100, "the line is drawn ({} pixels)", coloured.len());
    // The line rises from lower left to upper right.
    let left = coloured.iter().filter(|p| p.0 < 150).map(|p| p.1).sum::<u32>() as f64;
    let right = coloured.iter().filter(|p| p.0 >= 150).map(|p| p.1).sum::<u32>() as f64;
    assert!(
        left / coloured.iter().filter(|p| p.0 < 150).count() as f64
            > right / coloured.iter().filter(|p| p.0 >= 150).count() as f64
    );
}

#[test]
fn a_mesh_far_from_unit_size_is_drawn_as_at_unit_size() {
    // The camera frames any size; normals of triangles whose cross products under- or
    // overflow are taken from the edges scaled to unit size.
    let bar = fixtures::bar(1);
    let draw = |s: f64| {
        let p: Vec<Vector3<f64>> = bar.frame(0).iter().map(|q| q * s).collect();
        let (lo, hi) = spacetime_geometry::bounding_box(&p);
        render(bar.surface(), &p, None, &Camera::default_view(lo, hi), &options(120))
    };
    let unit = draw(1.0);
    let covered = |img: &image::RgbImage| img.pixels().filter(|px| px.0 != [255, 255, 255]).count();
    assert!(covered(&unit) > 1000);
    for s in [1e-100, 1e90] {
        let img = draw(s);
        let diff = unit.pixels().zip(img.pixels()).filter(|(a, b)| a != b).count();
        assert!(diff * 100 <= covered(&unit), "scale {s:e}: {diff} pixels differ of {}", covered(&unit));
    }
}

/// A triangle in two frames, frame 1 at `b`, at times `times`.
fn two_frames(a: [f64; 3], b: [f64; 3], times: Vec<f64>) -> Sequence {
    let s = SurfaceTopology::new(3, vec![[0, 1, 2]]).unwrap();
    let frame = |p: [f64; 3]| vec![Vector3::from(p), Vector3::new(1.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 0.0)];
    Sequence::new(s, vec![frame(a), frame(b)]).unwrap().with_times(times).unwrap()
}

/// What glTF's `f32` values and animation times cannot hold is refused, naming it:
/// each case a value just past the limit, beside one just inside it that is written.
#[test]
fn values_gltf_cannot_hold_are_refused_naming_them() {
    let (zero, t01) = ([0.0; 3], vec![0.0, 1.0]);
    let big = f32::MAX as f64;
    let refused = |seq: Sequence| glb_bytes(&seq).unwrap_err().to_string();
    assert!(glb_bytes(&two_frames([big, 0.0, 0.0], zero, t01.clone())).is_ok());
    assert_eq!(
        refused(two_frames([big * 1.01, 0.0, 0.0], zero, t01.clone())),
        format!("frame 0, vertex 0: coordinate {} is beyond glTF's f32 range (|x| <= 3.4e38)", Compact(big * 1.01))
    );
    // Both coordinates fit; the displacement of frame 1 from frame 0 does not.
    assert_eq!(
        refused(two_frames([-big, 0.0, 0.0], [big, 0.0, 0.0], t01.clone())),
        format!(
            "frame 1, vertex 0: displacement from frame 0 {} is beyond glTF's f32 range (|x| <= 3.4e38)",
            Compact(2.0 * big)
        )
    );
    let tiny = two_frames([0.0, 0.0, 1e-31], zero, t01.clone());
    let tiny = Sequence::new(
        tiny.surface().clone(),
        (0..2).map(|k| tiny.frame(k).iter().map(|p| p * 1e-31).collect()).collect(),
    );
    assert!(refused(tiny.unwrap()).contains("below what glTF's f32 positions keep (1e-30 and up)"));
    // Times: from 0 on, finite and increasing once rounded to f32.
    assert!(glb_bytes(&two_frames(zero, zero, vec![0.0, 1e38])).is_ok());
    assert_eq!(
        refused(two_frames(zero, zero, vec![1e8, 1e8 + 1.0])),
        "t[1] = 100000001 is not after t[0] = 100000000 once rounded to glTF's f32 times; rescale or shift the times (--fps, --times)"
    );
    // Beyond f32 is said so (it was "is not after t[0] = 0 once rounded").
    assert_eq!(
        refused(two_frames(zero, zero, vec![0.0, 1e39])),
        "t[1] = 1e39 is beyond glTF's f32 times (at most 3.4e38); rescale the times (--fps, --times)"
    );
    assert_eq!(
        refused(two_frames(zero, zero, vec![-1.0, 1.0])),
        "t[0] = -1 is before 0, and glTF's animation times start at 0 or later and are f32; shift the times (--times)"
    );
    let one = fixtures::bar(1).with_times(vec![1e39]).unwrap();
    assert_eq!(
        glb_bytes(&one).unwrap_err().to_string(),
        "t[0] = 1e39 is beyond f32, and glTF's animation times start at 0 or later and are f32; shift the times (--times)"
    );
    assert!(glb_bytes(&fixtures::bar(1).with_times(vec![3.0]).unwrap()).is_ok());
}
