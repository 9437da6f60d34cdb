//! Every swept measure against an independent adaptive Gauss-Kronrod (7, 15) quadrature
//! of the integrand evaluated directly from moving points: relative error below 1e-12,
//! for random and near-degenerate inputs. And the paper's printed constant fails.
//! (Kronrod nodes and weights are quoted to the published 33 digits.)
#![allow(clippy::excessive_precision)]

use nalgebra::Vector3;
use proptest::prelude::*;
use spacetime_geometry::swept::{swept_segment_length, swept_segment_length_as_printed, swept_triangle_area};

const XK: [f64; 8] = [
    0.991455371120812639206854697526329,
    0.949107912342758524526189684047851,
    0.864864423359769072789712788640926,
    0.741531185599394439863864773280788,
    0.586087235467691130294144845693013,
    0.405845151377397166906606412076961,
    0.207784955007898467600689403773245,
    0.000000000000000000000000000000000,
];
const WK: [f64; 8] = [
    0.022935322010529224963732008058970,
    0.063092092629978553290700663189204,
    0.104790010322250183839876322541518,
    0.140653259715525918745189590510238,
    0.169004726639267902826583426598550,
    0.190350578064785409913256402421014,
    0.204432940075298892414161999234649,
    0.209482141084727828012999174891714,
];

fn gk(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let (c, h) = ((a + b) / 2.0, (b - a) / 2.0);
    let mut k = WK[7] * f(c);
    for j in 0..7 {
        k += WK[j] * (f(c - h * XK[j]) + f(c + h * XK[j]));
    }
    k * h
}

/// Adaptive Gauss-Kronrod 15: a piece is accepted when its K15 value agrees with the sum
/// of K15 on its two halves to `1e-15` of the whole, after at least three halvings.
/// `breaks` are points where the integrand may have a kink (a known near-zero).
fn reference(f: &dyn Fn(f64) -> f64, a: f64, b: f64, breaks: &[f64]) -> f64 {
    fn rec(f: &dyn Fn(f64) -> f64, a: f64, b: f64, whole: f64, scale: f64, depth: u32) -> f64 {
        let m = (a + b) / 2.0;
        let (l, r) = (gk(f, a, m), gk(f, m, b));
        if depth > 60 || (depth >= 3 && (l + r - whole).abs() <= 1e-15 * scale) {
            return l + r;
        }
        rec(f, a, m, l, scale, depth + 1) + rec(f, m, b, r, scale, depth + 1)
    }
    let mut pts = vec![a];
    pts.extend(breaks.iter().copied().filter(|&x| x > a && x < b));
    pts.push(b);
    let scale = gk(f, a, b).abs().max(f64::MIN_POSITIVE);
    pts.windows(2).map(|w| rec(f, w[0], w[1], gk(f, w[0], w[1]), scale, 0)).sum()
}

fn segment_reference(e0: Vector3<f64>, de: Vector3<f64>, b0: f64, b1: f64) -> f64 {
    // The closest approach of the segment to zero length is the only possible kink.
    let closest = if de.norm() > 0.0 { -e0.dot(&de) / de.norm_squared() } else { 0.0 };
    reference(&|b| (e0 + de * b).norm(), b0, b1, &[closest])
}

fn triangle_reference(p: [Vector3<f64>; 3], d: [Vector3<f64>; 3], b0: f64, b1: f64, breaks: &[f64]) -> f64 {
    reference(
        &|b| {
            let q = [p[0] + d[0] * b, p[1] + d[1] * b, p[2] + d[2] * b];
            (q[1] - q[0]).cross(&(q[2] - q[0])).norm() / 2.0
        },
        b0,
        b1,
        breaks,
    )
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

fn vec3() -> impl Strategy<Value = Vector3<f64>> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// Sub-intervals the operator uses, and a random one.
fn interval() -> impl Strategy<Value = (f64, f64)> {
    prop_oneof![
        Just((0.0, 0.5)),
        Just((0.5, 1.0)),
        Just((0.0, 1.0)),
        (0.0..1.0f64, 0.0..1.0f64).prop_map(|(a, b)| (a.min(b), a.max(b) + 1e-3))
    ]
}

proptest! {
    #[test]
    fn segment_random(e0 in vec3(), de in vec3(), scale in -6i32..7, (b0, b1) in interval()) {
        let de = de * 10f64.powi(scale);
        let got = swept_segment_length(&e0, &de, b0, b1);
        let want = segment_reference(e0, de, b0, b1);
        prop_assert!(rel(got, want) < 1e-12, "{got} vs {want}: {}", rel(got, want));
    }

    #[test]
    fn segment_near_degenerate(e0 in vec3(), t in 0.0..1.0f64, eps_exp in -14i32..0, (b0, b1) in interval(), which in 0usize..4) {
        let eps = 10f64.powi(eps_exp);
        let (e0, de) = match which {
            // Shrinks through (nearly) zero length at b = t.
            0 => { let de = e0 * (-1.0 / t.max(1e-3)); (e0 + Vector3::new(eps, -eps, 0.5 * eps), de) }
            // Parallel: e1 = s e0.
            1 => (e0, e0 * (t - 0.5)),
            // Tiny motion.
            2 => (e0, Vector3::new(eps, 0.3 * eps, -eps)),
            // No motion at all.
            _ => (e0, Vector3::zeros()),
        };
        let got = swept_segment_length(&e0, &de, b0, b1);
        let want = segment_reference(e0, de, b0, b1);
        prop_assert!(rel(got, want) < 1e-12, "case {which}: {got} vs {want}: {}", rel(got, want));
    }

    #[test]
    fn triangle_random(p in [vec3(), vec3(), vec3()], d in [vec3(), vec3(), vec3()], scale in -6i32..2, (b0, b1) in interval()) {
        let d = d.map(|v| v * 10f64.powi(scale));
        let got = swept_triangle_area([&p[0], &p[1], &p[2]], [&d[0], &d[1], &d[2]], b0, b1);
        let want = triangle_reference(p, d, b0, b1, &[]);
        prop_assert!(rel(got, want) < 1e-12, "{got} vs {want}: {}", rel(got, want));
    }

    #[test]
    fn triangle_nearly_collapsing(p in [vec3(), vec3()], t in 0.05..0.95f64, eps_exp in -12i32..-1, (b0, b1) in interval(), off in vec3()) {
        // The third vertex crosses the line through the other two at b = t, missing it by eps.
        let eps = 10f64.powi(eps_exp);
        let on_line = p[0] + (p[1] - p[0]) * 0.3;
        let side = (p[1] - p[0]).cross(&off).normalize();
        let q2 = on_line - side * t + (p[1] - p[0]).cross(&side).normalize() * eps;
        let d = [Vector3::zeros(), Vector3::zeros(), side];
        let pts = [p[0], p[1], q2];
        let got = swept_triangle_area([&pts[0], &pts[1], &pts[2]], [&d[0], &d[1], &d[2]], b0, b1);
        let want = triangle_reference(pts, d, b0, b1, &[t]);
        prop_assert!(rel(got, want) < 1e-12, "{got} vs {want}: {}", rel(got, want));
    }
}

#[test]
fn still_triangle_is_area_times_interval() {
    let p = [Vector3::zeros(), Vector3::x(), Vector3::y()];
    let z = Vector3::zeros();
    assert_eq!(swept_triangle_area([&p[0], &p[1], &p[2]], [&z, &z, &z], 0.0, 0.5), 0.25);
}

#[test]
fn the_printed_constant_fails_the_comparison() {
    // A generic moving segment: |de| != 1, so C = |e0 x e1| differs from |e0 x e1| / |de|^2.
    let e0 = Vector3::new(1.0, 0.2, -0.3);
    let de = Vector3::new(0.3, 0.9, 0.4);
    let want = segment_reference(e0, de, 0.0, 1.0);
    let corrected = swept_segment_length(&e0, &de, 0.0, 1.0);
    let printed = swept_segment_length_as_printed(&e0, &de);
    assert!(rel(corrected, want) < 1e-13, "corrected: {}", rel(corrected, want));
    assert!(rel(printed, want) > 1e-3, "the printed C agrees: {printed} vs {want}");
}

proptest! {
    #[test]
    fn triangle_collapsing_through_zero(p in [vec3(), vec3()], t in 0.05..0.95f64, (b0, b1) in interval(), off in vec3()) {
        // The third vertex passes exactly through the line of the other two at b = t.
        let side = (p[1] - p[0]).cross(&off).normalize();
        let q2 = p[0] + (p[1] - p[0]) * 0.3 - side * t;
        let d = [Vector3::zeros(), Vector3::zeros(), side];
        let pts = [p[0], p[1], q2];
        let got = swept_triangle_area([&pts[0], &pts[1], &pts[2]], [&d[0], &d[1], &d[2]], b0, b1);
        let want = triangle_reference(pts, d, b0, b1, &[t]);
        prop_assert!(rel(got, want) < 1e-12, "{got} vs {want}: {}", rel(got, want));
    }
}

/// The assembled duals of a moving sequence (non-uniform times), against their
/// definitions summed here face by face with the reference quadrature: frame `f`'s
/// vertex dual takes `b in [0, 1/2]` of slab `f` and `b in [1/2, 1]` of slab `f-1`,
/// `l_i int Area(b) / 3 db` per face; its edge dual `l_mid int |c(b) - m(b)| db`.
#[test]
fn assembled_duals_of_a_moving_sequence_match_their_definitions() {
    use spacetime_geometry::{fixtures, Measures, Metric, Sequence};
    let base = fixtures::twisting_cylinder(4);
    let times = [0.0, 0.7, 1.1, 2.3];
    let frames: Vec<Vec<Vector3<f64>>> = (0..4).map(|k| base.frame(k).to_vec()).collect();
    let seq = Sequence::new(base.surface().clone(), frames).unwrap().with_times(times.to_vec()).unwrap();
    let metric = Metric::new(0.37).unwrap();
    let m = Measures::new(&seq, metric).unwrap();
    let s = seq.surface();
    let (v, e) = (seq.n_vertices(), s.n_edges());
    let halves = |f: usize| {
        let mut h = Vec::new();
        if f + 1 < seq.n_frames() {
            h.push((f, 0.0, 0.5));
        }
        if f > 0 {
            h.push((f - 1, 0.5, 1.0));
        }
        h
    };
    for f in 0..seq.n_frames() {
        let mut vd = vec![0.0; v];
        let mut ed = vec![0.0; e];
        for (k, b0, b1) in halves(f) {
            let (x, y, dt) = (seq.frame(k), seq.frame(k + 1), times[k + 1] - times[k]);
            let d = |i: usize| y[i] - x[i];
            let l = |dd: Vector3<f64>| (0.37 * dt * dt + dd.norm_squared()).sqrt();
            for t in s.faces() {
                let area = triangle_reference([x[t[0]], x[t[1]], x[t[2]]], [d(t[0]), d(t[1]), d(t[2])], b0, b1, &[]);
                for &i in t {
                    vd[i] += l(d(i)) * area / 3.0;
                }
                for c in 0..3 {
                    let (a, b) = (t[(c + 1) % 3], t[(c + 2) % 3]);
                    let edge = s.edges().iter().position(|&[p, q]| [p, q] == [a.min(b), a.max(b)]).unwrap();
                    let centre = |q: [usize; 3]| (x[q[0]] + x[q[1]] + x[q[2]]) / 3.0;
                    let dcentre = (d(t[0]) + d(t[1]) + d(t[2])) / 3.0;
                    let e0 = centre(*t) - (x[a] + x[b]) / 2.0;
                    let de = dcentre - (d(a) + d(b)) / 2.0;
                    ed[edge] += l((d(a) + d(b)) / 2.0) * segment_reference(e0, de, b0, b1);
                }
            }
        }
        for (i, (&got, want)) in m.vertex_dual_volume[f * v..(f + 1) * v].iter().zip(&vd).enumerate() {
            assert!(rel(got, *want) < 1e-12, "frame {f}, vertex {i}: {got} vs {want}");
        }
        for (j, (&got, want)) in m.spatial_edge_dual_area[f * e..(f + 1) * e].iter().zip(&ed).enumerate() {
            assert!(rel(got, *want) < 1e-12, "frame {f}, edge {j}: {got} vs {want}");
        }
    }
}

#[test]
fn one_frame_is_too_few_for_time_steps_and_the_error_says_so() {
    let still = spacetime_geometry::fixtures::bar(1);
    let err = spacetime_geometry::Metric::relative(1.0, &still).unwrap_err();
    assert_eq!(err, spacetime_geometry::GeometryError::TooFewFrames { what: "relative alpha", got: 1, needed: 2 });
    assert_eq!(err.to_string(), "relative alpha needs at least 2 frames (one time step), got 1");
    let metric = spacetime_geometry::Metric::new(1.0).unwrap();
    let err = spacetime_geometry::Measures::new(&still, metric).unwrap_err();
    assert!(matches!(err, spacetime_geometry::GeometryError::TooFewFrames { got: 1, .. }), "{err}");
}

/// A needle whose angle's sine is 1e-20 (below `f64::EPSILON`) is refused, the error
/// giving the sine it measured; one at 1e-8 is measured.
#[test]
fn a_face_of_zero_area_to_working_precision_is_refused_with_its_sine() {
    use spacetime_geometry::{Metric, Sequence};
    use spacetime_topology::SurfaceTopology;
    let needle = |eps: f64| {
        let x = vec![Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0), Vector3::new(1.0, eps, 0.0)];
        let s = SurfaceTopology::new(3, vec![[0, 1, 2]]).unwrap();
        Sequence::new(s, vec![x.clone(), x]).unwrap()
    };
    let metric = Metric::new(1.0).unwrap();
    let err = spacetime_geometry::Measures::new(&needle(1e-20), metric).unwrap_err().to_string();
    // |(1, 0, 0) x (1, 1e-20, 0)| / (1 sqrt(1 + 1e-40)) = 1e-20.
    assert_eq!(
        err,
        "frame 0: face 0 (vertices [0, 1, 2]) has zero area to working precision (the sine of its angle at vertex 0 \
         is 1e-20, at most 2.2e-16): remove or repair the face"
    );
    assert!(spacetime_geometry::Measures::new(&needle(1e-8), metric).is_ok());
}
