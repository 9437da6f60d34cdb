//! Implicit 3D+t smoothing against independent computations: the static step on a still
//! sequence (a dense solve of the spec's static identity, computed here), rigid motions,
//! the small-strength limit, the decoupling rate of Property 4.5, and every option.

use nalgebra::{DMatrix, DVector, Rotation3, Vector3};
use spacetime_dec::Weighting;
use spacetime_geometry::{fixtures, Sequence};
use spacetime_smooth::*;

/// A jittered icosphere (closed, irregular), moving.
fn moving_sphere(frames: usize, seed: u64) -> Sequence {
    let (s, p) = fixtures::icosphere(2).into_parts();
    let base = fixtures::jittered(&p, 0.05, seed);
    let data = (0..frames)
        .map(|k| {
            let t = k as f64 * 0.3;
            base.iter().map(|x| Vector3::new(x.x * (1.0 + 0.1 * t.sin()), x.y + 0.05 * t, x.z)).collect()
        })
        .collect();
    Sequence::new(s, data).unwrap()
}

fn still(frames: usize, times: Vec<f64>) -> Sequence {
    let m = moving_sphere(1, 7);
    Sequence::new(m.surface().clone(), vec![m.frame(0).to_vec(); frames]).unwrap().with_times(times).unwrap()
}

/// The static step `(A + h W_s) x' = A x`, dense, with W_s and A from their formulas.
fn static_step(seq: &Sequence, h: f64) -> Vec<Vector3<f64>> {
    let x = seq.frame(0);
    let s = seq.surface();
    let n = x.len();
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut area = vec![0.0; n];
    for t in s.faces() {
        let c = (x[t[0]] + x[t[1]] + x[t[2]]) / 3.0;
        let ar = (x[t[1]] - x[t[0]]).cross(&(x[t[2]] - x[t[0]])).norm() / 2.0;
        for &i in t {
            area[i] += ar / 3.0;
        }
        for (p, q) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let w = (c - (x[p] + x[q]) / 2.0).norm() / (x[p] - x[q]).norm();
            a[(p, q)] -= h * w;
            a[(q, p)] -= h * w;
            a[(p, p)] += h * w;
            a[(q, q)] += h * w;
        }
    }
    for i in 0..n {
        a[(i, i)] += area[i];
    }
    let lu = a.lu();
    let cols: Vec<DVector<f64>> =
        (0..3).map(|c| lu.solve(&DVector::from_iterator(n, (0..n).map(|i| area[i] * x[i][c]))).unwrap()).collect();
    (0..n).map(|i| Vector3::new(cols[0][i], cols[1][i], cols[2][i])).collect()
}

fn max_diff(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max)
}

fn options(alpha: Alpha, strength: f64) -> SmoothOptions {
    SmoothOptions { strength, ..SmoothOptions::new(alpha) }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: if std::env::var_os("SPACETIME_DEEP").is_some() { 256 } else { 32 }, failure_persistence: None, ..Default::default() })]

    /// A still sequence of a random jittered sphere, random times and frame count, takes
    /// the static step (dense, from its formulas) in every frame at any alpha over 45
    /// decades below and above the natural one: one solve of a step far below it kept
    /// only the rounding of each path's mean; the split into paths and deviations
    /// keeps the step's digits.
    #[test]
    fn a_still_sequence_takes_the_static_step_at_any_alpha(
        seed in 0u64..1000,
        steps in proptest::collection::vec(0.05f64..3.0, 1..5),
        log_relative in -40.0f64..5.0,
        log_strength in -2.0f64..2.0,
        direct in proptest::bool::ANY,
    ) {
        let (s, p) = fixtures::icosphere(1).into_parts();
        let base = fixtures::jittered(&p, 0.05, seed);
        let times: Vec<f64> = std::iter::once(0.0).chain(steps.iter().scan(0.0, |t, d| { *t += d; Some(*t) })).collect();
        let seq = Sequence::new(s, vec![base; times.len()]).unwrap().with_times(times).unwrap();
        let solver = if direct { SolverChoice::Direct } else { SolverChoice::Pcg };
        let o = SmoothOptions { solver, ..options(Alpha::Relative(10f64.powf(log_relative)), 10f64.powf(log_strength)) };
        let (out, report) = smooth(&seq, &o).unwrap();
        let expected = static_step(&seq, report.h);
        let reach = max_diff(&expected, seq.frame(0)).max(1e-3);
        for k in 0..seq.n_frames() {
            let d = max_diff(out.frame(k), &expected);
            proptest::prop_assert!(d <= 1e-9 * reach, "frame {}: {:e} of {:e} (split steps {})", k, d, reach, report.split_steps);
        }
    }
}

#[test]
fn a_still_sequence_takes_the_static_step_in_every_frame_for_any_alpha() {
    let seq = still(5, vec![0.0, 0.4, 1.5, 1.7, 3.0]);
    for alpha in [1e-3, 0.3, 50.0, 1e4] {
        for solver in [SolverChoice::Direct, SolverChoice::Pcg] {
            let o = SmoothOptions { solver, ..options(Alpha::Absolute(alpha), 0.8) };
            let (out, report) = smooth(&seq, &o).unwrap();
            let expected = static_step(&seq, report.h);
            let tol = if solver == SolverChoice::Direct { 1e-12 } else { 1e-9 };
            for k in 0..5 {
                let d = max_diff(out.frame(k), &expected);
                assert!(d <= tol, "alpha {alpha}, {solver:?}, frame {k}: {d:e}");
            }
        }
    }
}

#[test]
fn the_per_frame_baseline_is_the_static_step() {
    let seq = moving_sphere(3, 3);
    let out = smooth_per_frame(&seq, 0.6).unwrap();
    let l = seq.mean_edge_length();
    for k in 0..3 {
        let one = Sequence::new(seq.surface().clone(), vec![seq.frame(k).to_vec()]).unwrap();
        assert!(max_diff(out.frame(k), &static_step(&one, 0.6 * l * l)) <= 1e-12);
    }
}

/// The per-frame baseline is the same step at any scale of the supported range: at
/// `2^300` its areas overflowed in the squares of the edges' cross products (and
/// underflowed at `2^-330`), and the solve failed as "not positive definite".
#[test]
fn the_per_frame_baseline_scales_exactly_across_the_range() {
    let seq = moving_sphere(3, 3);
    let unit = smooth_per_frame(&seq, 0.6).unwrap();
    assert!(max_diff(unit.frame(1), seq.frame(1)) > 1e-3, "the step moves the sphere");
    for e in [300, -330] {
        let out = smooth_per_frame(&seq.scaled_by_power_of_two(e), 0.6).unwrap();
        assert_eq!(out.scaled_by_power_of_two(-e).positions(), unit.positions(), "2^{e}");
    }
}

#[test]
fn rigid_motions_commute_with_smoothing() {
    let seq = moving_sphere(4, 11);
    let r = Rotation3::from_euler_angles(0.3, -1.1, 2.0);
    let t = Vector3::new(3.0, -2.0, 0.5);
    let moved = Sequence::new(
        seq.surface().clone(),
        (0..4).map(|k| seq.frame(k).iter().map(|p| r * p + t).collect()).collect(),
    )
    .unwrap();
    let o = SmoothOptions { steps: 2, solver: SolverChoice::Direct, ..options(Alpha::Relative(1.0), 1.5) };
    let (a, _) = smooth(&seq, &o).unwrap();
    let (b, _) = smooth(&moved, &o).unwrap();
    for k in 0..4 {
        let rotated: Vec<Vector3<f64>> = a.frame(k).iter().map(|p| r * p + t).collect();
        assert!(max_diff(b.frame(k), &rotated) <= 1e-11, "frame {k}");
    }
}

#[test]
fn a_vanishing_strength_returns_the_input() {
    let seq = moving_sphere(3, 5);
    let (out, _) = smooth(&seq, &options(Alpha::Relative(1.0), 1e-12)).unwrap();
    let d = max_diff(out.positions(), seq.positions());
    assert!(d <= 1e-10, "{d:e}");
    let (out, _) = smooth(&seq, &options(Alpha::Relative(1.0), 1.0)).unwrap();
    assert!(max_diff(out.positions(), seq.positions()) > 1e-3, "a real step moves");
}

/// Frame 1's result moved by a change of frame 2's input, as alpha grows.
fn spill(seq: &Sequence, changed: &Sequence, alphas: &[f64]) -> Vec<f64> {
    alphas
        .iter()
        .map(|&alpha| {
            let o = SmoothOptions { solver: SolverChoice::Direct, ..options(Alpha::Absolute(alpha), 1.0) };
            let (a, _) = smooth(seq, &o).unwrap();
            let (b, _) = smooth(changed, &o).unwrap();
            max_diff(a.frame(1), b.frame(1))
        })
        .collect()
}

fn with_frame(seq: &Sequence, k: usize, f: impl Fn(usize, &Vector3<f64>) -> Vector3<f64>) -> Sequence {
    let mut frames: Vec<Vec<Vector3<f64>>> = (0..seq.n_frames()).map(|j| seq.frame(j).to_vec()).collect();
    frames[k] = frames[k].iter().enumerate().map(|(i, p)| f(i, p)).collect();
    Sequence::new(seq.surface().clone(), frames).unwrap()
}

#[test]
fn frames_decouple_as_alpha_grows_at_the_rate_of_property_4_5() {
    // Frame 2 of a still sequence moved rigidly: the swept cells keep their shapes, so
    // frame 1 feels frame 2 only through the temporal couplings, A_i / (sqrt(alpha) dt)
    // against the frame's own sqrt(alpha) h (A + h W_s): its result moves by O(1/alpha),
    // a tenth per decade.
    let seq = still(5, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
    let moved = with_frame(&seq, 2, |_, p| p + Vector3::new(2e-3, -1e-3, 5e-4));
    let s = spill(&seq, &moved, &[1e2, 1e3, 1e4, 1e5]);
    for w in s.windows(2) {
        let ratio = w[0] / w[1];
        assert!((9.0..11.0).contains(&ratio), "spill {s:?}: ratio {ratio}");
    }
}

#[test]
fn a_frames_shape_reaches_its_neighbours_through_the_half_slab_measures_at_any_alpha() {
    // Found while testing the decoupling (and not in the spec's Property 4.5, which is
    // about the off-diagonal blocks): frame k's dual cells take the near halves of the
    // slabs to frames k-1 and k+1, so a non-rigid change of frame 2 reshapes frame 1's
    // own spatial weights. That part of the spill does not vanish as alpha grows: it
    // tends to a constant, here about 1% of the change.
    let seq = moving_sphere(5, 9);
    let bumped = with_frame(&seq, 2, |i, p| p + Vector3::new(1e-3 * ((i * 7919) % 13) as f64 / 13.0, 0.0, 0.0));
    let s = spill(&seq, &bumped, &[1e2, 1e3, 1e4, 1e5]);
    assert!(s.iter().all(|&x| x > 1e-6), "{s:?}");
    assert!((s[3] / s[2] - 1.0).abs() < 1e-2 && (s[2] / s[1] - 1.0).abs() < 1e-1, "converges: {s:?}");
}

#[test]
fn every_option_does_what_it_says() {
    let seq = moving_sphere(6, 13);
    // Steps re-evaluate the operator: two steps are one step on one step's output.
    let o = SmoothOptions { solver: SolverChoice::Direct, ..options(Alpha::Relative(2.0), 0.7) };
    let (two, report) = smooth(&seq, &SmoothOptions { steps: 2, ..o.clone() }).unwrap();
    assert_eq!(report.steps, 2);
    let (one, r1) = smooth(&seq, &o).unwrap();
    let mut next = h_strength_of(&seq, &one, 0.7);
    next.alpha = Alpha::Absolute(r1.alpha);
    let (again, _) = smooth(&one, &next).unwrap();
    assert!(max_diff(two.positions(), again.positions()) <= 1e-12);
    // Fixed frames and vertices keep their input bits.
    let fixed = SmoothOptions { fixed_frames: vec![0, 5], fixed_vertices: vec![3, 17], ..o.clone() };
    let (out, report) = smooth(&seq, &fixed).unwrap();
    assert_eq!(report.fixed_frames, vec![0, 5]);
    for k in [0, 5] {
        assert_eq!(out.frame(k), seq.frame(k));
    }
    for k in 0..6 {
        assert_eq!(out.frame(k)[3], seq.frame(k)[3]);
        assert_eq!(out.frame(k)[17], seq.frame(k)[17]);
    }
    assert!(max_diff(out.frame(2), seq.frame(2)) > 1e-4);
    // Volume preservation: every frame's volume is its input's.
    let (out, _) = smooth(&seq, &SmoothOptions { preserve_volume: true, steps: 3, ..o.clone() }).unwrap();
    let vol = |s: &Sequence, k: usize| -> f64 {
        let x = s.frame(k);
        s.surface().faces().iter().map(|t| x[t[0]].dot(&x[t[1]].cross(&x[t[2]])) / 6.0).sum()
    };
    let (shrunk, _) = smooth(&seq, &SmoothOptions { steps: 3, ..o.clone() }).unwrap();
    for k in 0..6 {
        assert!((vol(&out, k) / vol(&seq, k) - 1.0).abs() <= 1e-12);
        assert!(vol(&shrunk, k) < 0.99 * vol(&seq, k), "without it, smoothing shrinks");
    }
    // The comparison weightings run, on both solvers where they apply; PCG matches direct.
    for weighting in [Weighting::Uniform, Weighting::GaussianTemporal { beta: 1.5 }] {
        let (w, r) = smooth(&seq, &SmoothOptions { weighting, ..o.clone() }).unwrap();
        assert!(max_diff(w.positions(), seq.positions()) > 1e-4, "{}", r.weights);
    }
    let (pcg, r) = smooth(&seq, &SmoothOptions { solver: SolverChoice::Pcg, ..o.clone() }).unwrap();
    assert_eq!(r.solver.name(), "pcg-block-gauss-seidel");
    assert!(r.linear_iterations[0] > 0);
    assert!(max_diff(pcg.positions(), one.positions()) <= 1e-9);
}

/// A stiff step, where PCG's recurrence breaks down at a rounding floor above the 1e-12
/// it asks for (on the bar from strength 300 on; before, the smoothing failed there
/// with "the matrix is not positive definite"), is solved again by sparse Cholesky:
/// the direct solver's result, counted in the report. A mild step needs no fallback,
/// and a strength above 1e12 is refused, naming it.
#[test]
fn a_stiff_step_beyond_pcgs_reach_is_solved_directly() {
    let seq = fixtures::bar(5);
    let run = |strength: f64, solver: SolverChoice| {
        smooth(&seq, &SmoothOptions { strength, solver, ..SmoothOptions::new(Alpha::Absolute(1.0)) })
    };
    for strength in [1e8, 1e12] {
        let (pcg, r) = run(strength, SolverChoice::Pcg).unwrap();
        let (direct, d) = run(strength, SolverChoice::Direct).unwrap();
        assert_eq!(r.solver.name(), "pcg-block-gauss-seidel");
        assert_eq!((r.direct_fallbacks, d.direct_fallbacks), (1, 0), "strength {strength}");
        assert!(max_diff(pcg.positions(), direct.positions()) <= 1e-12, "strength {strength}");
        assert!(max_diff(pcg.positions(), seq.positions()) > 1e-3, "strength {strength}: the step smooths");
    }
    let (_, mild) = run(1.0, SolverChoice::Pcg).unwrap();
    assert_eq!(mild.direct_fallbacks, 0);
    assert!(mild.linear_iterations[0] > 0);
    let err = run(1e13, SolverChoice::Pcg).unwrap_err().to_string();
    assert!(err.starts_with("strength: must be at most"), "{err}");
}

/// Smoothing is covariant under scaling: with a relative alpha (which scales the time
/// axis with the mesh) and the strength relative to the mean edge, the sequence scaled
/// by `2^e` smooths to the smoothed sequence scaled by `2^e`, to the ends of the
/// coordinate range (the bar at `2^328` reaches 5e99, at `2^-332` 1e-99). A power of two scales every
/// operation exactly, so the bits agree, through PCG, its direct fallback and the
/// direct solver alike. The unscaled system `(M + h W) X' = M X` left `f64`'s range at
/// these sizes: at `2^200` its right-hand side's norm overflowed and PCG stopped at the
/// input (5% off), at `2^300` `h W` overflowed, at `2^-300` `M X` underflowed to zero.
#[test]
fn smoothing_is_covariant_under_scaling_to_the_ends_of_the_range() {
    let seq = fixtures::bar(5);
    for (strength, solver, fixed_frames) in
        [(1.0, SolverChoice::Pcg, vec![]), (1e6, SolverChoice::Pcg, vec![]), (1.0, SolverChoice::Direct, vec![2])]
    {
        let o = SmoothOptions { strength, solver, fixed_frames, ..SmoothOptions::new(Alpha::Relative(1.0)) };
        let (reference, _) = smooth(&seq, &o).unwrap();
        for e in [-332, -300, -100, 100, 200, 300, 328] {
            let (out, _) = smooth(&seq.scaled_by_power_of_two(e), &o).unwrap();
            let want = reference.scaled_by_power_of_two(e);
            for (g, (p, q)) in out.positions().iter().zip(want.positions()).enumerate() {
                for c in 0..3 {
                    assert_eq!(
                        p[c].to_bits(),
                        q[c].to_bits(),
                        "2^{e}, strength {strength}, {solver:?}: {g}: {p} against {q}"
                    );
                }
            }
        }
    }
}

/// Time steps 1e-30 of the mesh's size at alpha 1 make the temporal stiffness 1e60
/// times the rest of a row: one solve of the step's matrix is numerically singular
/// (refused, saying what to change, until 2026-12-25; a bare "sparse Cholesky failed"
/// before 2026-12-17). Solved as the paths' positions and deviations it is the still
/// bar's step, which does not depend on alpha: the unit bar's at its natural alpha,
/// scaled by `2^100`. A fixed frame pins the paths, and the same step runs too.
#[test]
fn a_numerically_singular_step_is_solved_as_paths_and_deviations() {
    let unit = fixtures::bar(5);
    let seq = unit.scaled_by_power_of_two(100);
    for solver in [SolverChoice::Direct, SolverChoice::Pcg] {
        let o = SmoothOptions { solver, ..SmoothOptions::new(Alpha::Absolute(1.0)) };
        let (out, report) = smooth(&seq, &o).unwrap();
        assert_eq!(report.split_steps, 1, "{solver:?}");
        let (reference, _) =
            smooth(&unit, &SmoothOptions { solver, ..SmoothOptions::new(Alpha::Relative(1.0)) }).unwrap();
        let reach = reference.positions().iter().zip(unit.positions()).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max);
        for (p, q) in out.scaled_by_power_of_two(-100).positions().iter().zip(reference.positions()) {
            assert!((p - q).amax() <= 1e-12 * reach, "{solver:?}: {p} against {q}");
        }
        let pinned = SmoothOptions { fixed_frames: vec![0], ..o };
        let (out, _) = smooth(&seq, &pinned).unwrap();
        assert!(out.positions().iter().all(|p| p.iter().all(|c| c.is_finite())));
    }
}

/// Steps that collapse the frames are named as such: the error was the geometry's for
/// an input ("frame 0: face 0 ... has zero area ...: remove or repair the face"), though
/// the input's faces are sound and the smoothed ones collapsed.
#[test]
fn frames_collapsed_by_the_steps_are_named_as_the_smoothed_ones() {
    let seq = fixtures::bar(5);
    let o = SmoothOptions { preserve_volume: true, steps: 1000, ..options(Alpha::Absolute(1.0), 1.0) };
    let err = smooth(&seq, &o).unwrap_err();
    let SmoothError::Degenerated { done, steps: 1000, .. } = &err else { panic!("{err}") };
    assert!((1..1000).contains(done), "{err}");
    let e = err.to_string();
    assert!(
        e.starts_with(&format!("after {done} of 1000 steps the smoothed frames are degenerate, not the input (")),
        "{e}"
    );
    assert!(e.ends_with("): use fewer steps or a lower strength") && !e.contains("repair"), "{e}");
    // The steps before it were sound.
    smooth(&seq, &SmoothOptions { steps: *done, ..o.clone() }).unwrap();
    // With a frame fixed the other frames collapse too, until the operator cannot be
    // built on them.
    let pinned = SmoothOptions { fixed_frames: vec![0], ..o.clone() };
    let err = smooth(&seq, &pinned).unwrap_err();
    let SmoothError::Degenerated { done, steps: 1000, .. } = &err else { panic!("{err}") };
    let e = err.to_string();
    assert!(
        e.starts_with(&format!("after {done} of 1000 steps the smoothed frames are degenerate, not the input (")),
        "{e}"
    );
    assert!(e.ends_with("): use fewer steps or a lower strength") && !e.contains("repair"), "{e}");
}

/// The options of one more step on `one` with the absolute alpha and `h` of the first.
fn h_strength_of(seq: &Sequence, one: &Sequence, strength: f64) -> SmoothOptions {
    // h = s * mean_edge^2 of the input: the second step's strength keeps the first's h.
    let (l0, l1) = (seq.mean_edge_length(), one.mean_edge_length());
    SmoothOptions {
        strength: strength * (l0 / l1).powi(2),
        solver: SolverChoice::Direct,
        ..SmoothOptions::new(Alpha::Absolute(1.0))
    }
}

#[test]
fn bad_options_are_named() {
    let seq = moving_sphere(3, 1);
    let open = fixtures::twisting_cylinder(3);
    let o = options(Alpha::Relative(1.0), 1.0);
    for (opts, s, needle) in [
        (options(Alpha::Relative(1.0), 0.0), &seq, "strength: must be positive and finite, got 0"),
        (options(Alpha::Relative(1.0), f64::NAN), &seq, "strength: must be positive and finite, got NaN"),
        (options(Alpha::Absolute(-1.0), 1.0), &seq, "alpha: must be positive"),
        (options(Alpha::Relative(f64::INFINITY), 1.0), &seq, "alpha_relative: must be positive"),
        (SmoothOptions { steps: 0, ..o.clone() }, &seq, "steps: must be 1 to 1000, got 0"),
        (SmoothOptions { fixed_frames: vec![3], ..o.clone() }, &seq, "fixed_frames: frame 3 does not exist"),
        (SmoothOptions { fixed_frames: vec![0, 1, 2], ..o.clone() }, &seq, "every frame is fixed"),
        (SmoothOptions { fixed_vertices: vec![100_000], ..o.clone() }, &seq, "vertex 100000 does not exist"),
        (SmoothOptions { fixed_frames: vec![1, 0, 1], ..o.clone() }, &seq, "fixed_frames: frame 1 is listed twice"),
        (
            SmoothOptions { fixed_vertices: vec![4, 2, 4], ..o.clone() },
            &seq,
            "fixed_vertices: vertex 4 is listed twice",
        ),
        (SmoothOptions { preserve_volume: true, ..o.clone() }, &open, "needs a closed mesh"),
        (
            SmoothOptions {
                weighting: Weighting::GaussianTemporal { beta: 1.0 },
                solver: SolverChoice::Pcg,
                ..o.clone()
            },
            &seq,
            "pcg needs block-tridiagonal weights",
        ),
    ] {
        let e = smooth(s, &opts).unwrap_err().to_string();
        assert!(e.contains(needle), "{e}");
    }
    assert!(smooth_temporal(&seq, 0.0).is_err() && smooth_per_frame(&seq, -1.0).is_err());
    assert!(add_noise(&seq, f64::NAN, 1).is_err());
    // Noise beyond the coordinates' range is named as the noise's (it read as the
    // input's coordinate out of range).
    let e = add_noise(&seq, 1e300, 1).unwrap_err().to_string();
    assert!(
        e.starts_with("sigma: 1e300 x the diagonal ") && e.contains("is noise beyond the coordinates' range: frame "),
        "{e}"
    );
}

#[test]
fn the_temporal_filter_is_scipys_gaussian_filter1d() {
    // A path along x of a single moving vertex value per frame: frames 0..6 with x = k^2;
    // scipy.ndimage.gaussian_filter1d([0, 1, 4, 9, 16, 25, 36], 1.0) (mode reflect,
    // truncate 4):
    let expected = [
        0.572887049436,
        1.931972134423,
        4.995094646333,
        9.998054371082,
        16.937094404407,
        25.116501749577,
        31.448395644742,
    ];
    let (s, p) = fixtures::icosphere(0).into_parts();
    let frames = (0..7).map(|k| p.iter().map(|x| x + Vector3::new((k * k) as f64, 0.0, 0.0)).collect()).collect();
    let seq = Sequence::new(s, frames).unwrap();
    let out = smooth_temporal(&seq, 1.0).unwrap();
    for (k, want) in expected.iter().enumerate() {
        let x = out.frame(k)[0].x - p[0].x;
        assert!((x - want).abs() <= 1e-10, "frame {k}: {x} against {want}");
    }
}

#[test]
fn noise_is_reproducible_and_of_the_asked_size() {
    let seq = moving_sphere(4, 2);
    let a = add_noise(&seq, 0.01, 7).unwrap();
    assert_eq!(a, add_noise(&seq, 0.01, 7).unwrap());
    assert_ne!(a, add_noise(&seq, 0.01, 8).unwrap());
    // The RMS vertex displacement is sqrt(3) sigma d.
    let rms = rms_error(&a, &seq);
    assert!((rms / (0.01 * 3f64.sqrt()) - 1.0).abs() < 0.05, "{rms}");
}

/// A still sequence's exact step does not depend on alpha (`W_s`, `M` both scale with
/// `sqrt(alpha) dt` and `W_t` vanishes on positions constant in time), so the step at
/// any alpha is the step at the natural one. Far below it the time steps' stiffness
/// outweighs the rest of a row (2.9e12 and 5.7e15 times at 1e-13 and 1e-16), and one
/// solve's result was the rounding's: the bar moved 0.496 and 36.4 for 0.486 (refused
/// from 2026-12-25 on), 2.7e-3 off at 1e-12 and 2.3e-9 at 1e-6. Solved as the paths'
/// frame-0 positions and deviations, every such step is the natural one's to 1e-12.
/// A fixed frame pins the paths (nothing moves); stiffness in space is no cause.
#[test]
fn a_step_whose_time_stiffness_outweighs_the_rest_keeps_its_digits() {
    let seq = fixtures::bar(3);
    let moved =
        |out: &Sequence| out.positions().iter().zip(seq.positions()).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max);
    let (at_natural, report) = smooth(&seq, &options(Alpha::Relative(1.0), 1.0)).unwrap();
    assert_eq!(report.split_steps, 0);
    let reach = moved(&at_natural);
    assert!(reach > 0.4, "{reach}");
    for relative in [1e-6, 1e-9, 1e-12, 1e-13, 1e-16, 1e-30, 1e-60] {
        let (far, report) = smooth(&seq, &options(Alpha::Relative(relative), 1.0)).unwrap();
        assert_eq!(report.split_steps, 1, "{relative:e}");
        for (p, q) in far.positions().iter().zip(at_natural.positions()) {
            assert!((p - q).amax() <= 1e-12 * reach, "{relative:e}: {p} against {q}");
        }
        let pinned = SmoothOptions { fixed_frames: vec![0], ..options(Alpha::Relative(relative), 1.0) };
        let (out, report) = smooth(&seq, &pinned).unwrap();
        assert_eq!(report.split_steps, 0);
        if relative <= 1e-13 {
            assert!(moved(&out) < 1e-10, "{relative:e}: {}", moved(&out));
        }
    }
    smooth(&seq, &options(Alpha::Relative(1.0), 1e12)).unwrap();
    // A vertex still across one slab and moving across the next is a stiff segment and
    // a free frame, where one solve was refused (a ratio of 3e14 at frame 0). Such
    // steps are checked against exact rational arithmetic in crates/python/tests
    // (`still-slabs`).
    let mut frames: Vec<Vec<_>> = (0..3).map(|k| seq.frame(k).to_vec()).collect();
    frames[2][0].x += 0.5;
    let part = Sequence::new(seq.surface().clone(), frames).unwrap();
    let (_, report) = smooth(&part, &options(Alpha::Relative(1e-20), 1.0)).unwrap();
    assert_eq!(report.split_steps, 1);
}
