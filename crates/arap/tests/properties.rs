//! The editor's properties of docs/conventions.md, on the still bar and an
//! icosphere.

use nalgebra::{Rotation3, Vector3};
use spacetime_arap::edit::*;
use spacetime_arap::*;
use spacetime_blocktri::SolverMethod;
use spacetime_dec::WeightingKind;
use spacetime_geometry::fixtures;
use spacetime_geometry::Sequence;

fn bar_edit(alpha: f64, acceleration: Acceleration, max_iterations: usize, tolerance: f64) -> (Sequence, ResolvedEdit) {
    let seq = fixtures::bar(5);
    let x = seq.frame(4);
    let (bottom, top) = fixtures::bar_end_rings();
    let roi: Vec<usize> = (0..x.len()).filter(|i| !bottom.contains(i)).collect();
    let file = EditFile::from_json(&format!(
        r#"{{"keyframe": 4, "window": [0, 4], "alpha": {alpha}, "roi": {{"vertices": {roi:?}}},
            "handles": [{{"select": {{"vertices": {top:?}}}, "translate": [3.0, 0.0, 0.0]}}],
            "acceleration": "{}", "max_iterations": {max_iterations}, "tolerance": {tolerance:e}}}"#,
        if acceleration == Acceleration::None { "none" } else { "anderson" }
    ))
    .unwrap();
    let edit = ResolvedEdit::resolve(file, 5, |k| seq.frame(k).to_vec()).unwrap();
    (seq, edit)
}

fn mean_displacement(seq: &Sequence, out: &EditOutcome, k: usize) -> f64 {
    let x = seq.frame(k);
    out.frames[k].iter().zip(x).map(|(a, b)| (a - b).norm()).sum::<f64>() / x.len() as f64
}

#[test]
fn energy_never_increases_plain_or_accelerated() {
    for acc in [Acceleration::None, Acceleration::Anderson] {
        let (seq, edit) = bar_edit(1.0, acc, 60, 1e-4);
        let out = run_edit(&seq, &edit, &mut quiet).unwrap();
        let e = &out.report.energy;
        assert!(e.len() > 2);
        for w in e.windows(2) {
            assert!(w[1] <= w[0] * (1.0 + 1e-12) + 1e-12, "{acc:?}: energy rose from {} to {}", w[0], w[1]);
        }
        let k = &out.report.keyframe_energy;
        for w in k.windows(2) {
            assert!(w[1] <= w[0] * (1.0 + 1e-12) + 1e-12, "key frame energy rose from {} to {}", w[0], w[1]);
        }
    }
}

#[test]
fn large_alpha_confines_the_change_small_alpha_spreads_it() {
    let mut profile = Vec::new();
    for alpha in [0.1, 10.0, 1000.0] {
        let (seq, edit) = bar_edit(alpha, Acceleration::Anderson, 3000, 1e-7);
        let out = run_edit(&seq, &edit, &mut quiet).unwrap();
        let d: Vec<f64> = (0..5).map(|k| mean_displacement(&seq, &out, k)).collect();
        let energy = *out.report.energy.last().unwrap();
        eprintln!(
            "alpha {alpha}: iterations {}, converged {}, energy {energy:.7}, mean displacement per frame {d:.4?}",
            out.report.iterations, out.report.converged,
        );
        assert!(out.report.converged, "alpha {alpha}");
        assert_eq!(d[0], 0.0, "the anchored end does not move");
        profile.push(d[1]);
        // the independent implementation of docs/conventions.md (editor property 4), run to convergence: frame 1
        // 0.37, 0.29 and 0.05, frame 3 1.14, 1.19 and 0.79 at alpha 0.1, 10 and 1000.
        let (d1, d3) = match alpha {
            0.1 => (0.37, 1.14),
            10.0 => (0.29, 1.19),
            _ => (0.05, 0.79),
        };
        assert!((d[1] - d1).abs() <= 0.005 && (d[3] - d3).abs() <= 0.005, "alpha {alpha}: {d:?}");
    }
    assert!(
        profile[0] > profile[1] && profile[1] > profile[2],
        "frame 1 displacement {profile:?} must decrease with alpha"
    );
}

#[test]
fn the_still_bar_at_alpha_1000_reaches_the_reference_energy_plain_and_accelerated() {
    // docs/conventions.md, editor property 4: 2,094 plain and 116 accelerated iterations to the same energy,
    // 6.264965, on an independent implementation. The energy pins the bar's dimensions:
    // 5.587 with rings 1/4 apart (length 10.5), 6.264965 with length 10.
    // Stopped at 1e-9 with inner solves tied to that tolerance, both land within
    // 1e-6 of the reference (7 printed digits); run to 1e-12 they reach 6.2649645.
    for (acceleration, max_iterations) in [(Acceleration::Anderson, 500), (Acceleration::None, 6000)] {
        let (seq, edit) = bar_edit(1000.0, acceleration, max_iterations, 1e-9);
        let out = run_edit(&seq, &edit, &mut quiet).unwrap();
        let energy = *out.report.energy.last().unwrap();
        eprintln!("{acceleration:?}: {} iterations, energy {energy:.9}", out.report.iterations);
        assert!(out.report.converged, "{acceleration:?}");
        assert!((energy - 6.264965).abs() < 1e-6, "{acceleration:?}: energy {energy}");
    }
}

/// At the tightest tolerance an edit may ask (1.01e-14 of the diagonal), the still bar
/// at alpha 1e4 takes PCG's global solves to their rounding floor, where some break
/// down near the end; those are done again by sparse Cholesky (counted in the report),
/// and the edit reaches the energy of the direct solver's edit (before, such edits
/// stopped with "conjugate gradients broke down"). A looser tolerance needs no fallback.
#[test]
fn global_solves_beyond_pcgs_reach_are_done_directly() {
    let run = |tolerance: f64, solver: &str| {
        let (seq, edit) = bar_edit(1e4, Acceleration::Anderson, 3000, tolerance);
        let mut file = edit.file.clone();
        file.solver = serde_json::from_str(&format!("{solver:?}")).unwrap();
        let edit = ResolvedEdit::resolve(file, 5, |k| seq.frame(k).to_vec()).unwrap();
        run_edit(&seq, &edit, &mut quiet).unwrap()
    };
    let (pcg, direct) = (run(1.01e-14, "pcg"), run(1.01e-14, "direct"));
    assert!(pcg.report.converged && direct.report.converged);
    assert!(pcg.report.direct_fallbacks > 0);
    assert_eq!(direct.report.direct_fallbacks, 0);
    let (e1, e2) = (*pcg.report.energy.last().unwrap(), *direct.report.energy.last().unwrap());
    assert!((e1 - e2).abs() <= 1e-10 * e2, "{e1} against {e2}");
    assert_eq!(run(1e-9, "pcg").report.direct_fallbacks, 0);
}

#[test]
fn an_identity_edit_returns_the_input() {
    let seq = fixtures::wobbling_sphere(4);
    let file = EditFile::from_json(
        r#"{"keyframe": 2, "handles": [{"select": {"vertices": [0, 5, 9]}, "translate": [0, 0, 0]}]}"#,
    )
    .unwrap();
    let edit = ResolvedEdit::resolve(file, 4, |k| seq.frame(k).to_vec()).unwrap();
    let out = run_edit(&seq, &edit, &mut quiet).unwrap();
    for k in 0..4 {
        for (a, b) in out.frames[k].iter().zip(seq.frame(k)) {
            assert!((a - b).norm() <= out.report.tolerance, "frame {k}");
        }
    }
}

/// Runs `edit` on `seq` and on `seq` moved by the rigid motion `x -> q x + t` (the
/// handle targets moved alike); returns the two outcomes.
fn with_rigid_motion(
    seq: &Sequence,
    edit: &ResolvedEdit,
    q: Rotation3<f64>,
    t: Vector3<f64>,
) -> (EditOutcome, EditOutcome) {
    let out = run_edit(seq, edit, &mut quiet).unwrap();
    let moved: Vec<Vec<Vector3<f64>>> = (0..5).map(|k| seq.frame(k).iter().map(|p| q * p + t).collect()).collect();
    let seq2 = Sequence::new(seq.surface().clone(), moved).unwrap();
    let mut edit2 = edit.clone();
    edit2.handles = edit.handles.iter().map(|&(i, p)| (i, q * p + t)).collect();
    (out, run_edit(&seq2, &edit2, &mut quiet).unwrap())
}

#[test]
fn a_rigid_motion_of_input_and_targets_moves_the_output_rigidly() {
    let q = Rotation3::from_euler_angles(0.3, -0.7, 1.1);
    let t = Vector3::new(2.0, -1.0, 0.5);
    // Exact global steps: every iterate moves rigidly, so 40 plain iterations (far from
    // converged) already agree.
    let (seq, mut edit) = bar_edit(1.0, Acceleration::None, 40, 1e-14);
    edit.file.solver = SolverChoice::Direct;
    let (out, out2) = with_rigid_motion(&seq, &edit, q, t);
    assert_eq!(out.report.iterations, out2.report.iterations);
    for k in 0..5 {
        for (a, b) in out.frames[k].iter().zip(&out2.frames[k]) {
            assert!((q * a + t - b).norm() < 1e-6, "direct, frame {k}: {}", (q * a + t - b).norm());
        }
    }
    // Inexact PCG global steps (each column stops at its own residual) are not
    // equivariant iterate by iterate; the converged outputs agree to the tolerance.
    let (seq, edit) = bar_edit(1.0, Acceleration::Anderson, 500, 1e-7);
    let (out, out2) = with_rigid_motion(&seq, &edit, q, t);
    assert!(out.report.converged && out2.report.converged);
    assert_eq!(out.report.solver, SolverMethod::PcgBlockGaussSeidel);
    for k in 0..5 {
        for (a, b) in out.frames[k].iter().zip(&out2.frames[k]) {
            assert!((q * a + t - b).norm() < 10.0 * out.report.tolerance, "pcg, frame {k}: {}", (q * a + t - b).norm());
        }
    }
}

#[test]
fn the_4d_system_is_non_singular_with_only_the_key_frame_constrained() {
    let seq = fixtures::wobbling_sphere(5);
    let file = EditFile::from_json(
        r#"{"keyframe": 2, "anchor_window_ends": false, "handles": [{"select": {"vertices": [3]}, "translate": [0.2, 0, 0]}], "max_iterations": 50}"#,
    )
    .unwrap();
    let edit = ResolvedEdit::resolve(file, 5, |k| seq.frame(k).to_vec()).unwrap();
    let out = run_edit(&seq, &edit, &mut quiet).unwrap();
    assert!(out.frames.iter().flatten().all(|p| p.iter().all(|c| c.is_finite())));
    assert!((out.frames[0][3] - seq.frame(0)[3]).norm() > 1e-4, "the unanchored end follows the edit");
    // With no constraint at all, a clear error.
    let none = EditFile::from_json(r#"{"keyframe": 2, "handles": []}"#).unwrap();
    let err = ResolvedEdit::resolve(none, 5, |k| seq.frame(k).to_vec()).unwrap_err();
    assert!(err.to_string().contains("at least one handle"), "{err}");
    let targets = vec![None; seq.n_vertices()];
    assert_eq!(StaticProblem::new(seq.surface(), seq.frame(0), &targets, 0.0).err(), Some(ArapError::Unconstrained));
}

#[test]
fn a_prepared_key_frame_edit_moved_to_new_targets_is_the_fresh_edit_with_them() {
    let seq = fixtures::wobbling_sphere(3);
    let (surface, rest) = (seq.surface(), seq.frame(1));
    let targets_at = |shift: f64| -> Vec<Option<Vector3<f64>>> {
        (0..rest.len())
            .map(|i| match i % 17 {
                0 => Some(rest[i] + Vector3::new(shift, 0.5 * shift, 0.0)),
                1 => Some(rest[i]),
                _ => None,
            })
            .collect()
    };
    let options = StaticOptions { max_iterations: 30, tolerance: 1e-9 };
    for editor in [&Arap as &dyn KeyframeEditor, &SrArap::default()] {
        let mut prepared = editor.prepare(surface, rest, &targets_at(0.0)).unwrap();
        for shift in [0.1, 0.25, -0.05] {
            prepared.set_targets(&targets_at(shift)).unwrap();
            let again = prepared.deform(rest, &options).unwrap();
            let fresh = editor.deform(surface, rest, &targets_at(shift), rest, &options).unwrap();
            assert_eq!(again, fresh, "{} at {shift}", editor.name());
            let moved = (again.positions[0] - rest[0] - Vector3::new(shift, 0.5 * shift, 0.0)).norm();
            assert!(moved < 1e-12, "{} at {shift}: the handle is {moved} off its target", editor.name());
        }
        // Another constrained set is another factorisation: an error, not a wrong answer.
        let mut other = targets_at(0.1);
        other[5] = Some(rest[5]);
        let err = prepared.set_targets(&other).unwrap_err().to_string();
        assert!(err.contains("vertex 5 is constrained now"), "{err}");
        let err = prepared.set_targets(&other[1..]).unwrap_err().to_string();
        assert!(err.contains(&format!("{} targets for {} vertices", rest.len() - 1, rest.len())), "{err}");
    }
}

#[test]
fn frames_outside_the_window_are_returned_bit_for_bit() {
    let seq = fixtures::wobbling_sphere(7);
    let file = EditFile::from_json(
        r#"{"keyframe": 3, "window": [2, 5], "handles": [{"select": {"vertices": [1]}, "translate": [0, 0.3, 0]}]}"#,
    )
    .unwrap();
    let edit = ResolvedEdit::resolve(file, 7, |k| seq.frame(k).to_vec()).unwrap();
    let out = run_edit(&seq, &edit, &mut quiet).unwrap();
    for k in [0, 1, 6] {
        assert_eq!(out.frames[k], seq.frame(k), "frame {k}");
    }
    assert!(out.report.converged);
}

#[test]
fn every_weighting_and_mode_runs_and_agrees_where_it_must() {
    let seq = fixtures::wobbling_sphere(5);
    let base = r#""keyframe": 2, "alpha": 0.5, "handles": [{"select": {"vertices": [3, 4]}, "translate": [0.1, 0.2, 0]}], "max_iterations": 200"#;
    let run = |extra: &str| {
        let file = EditFile::from_json(&format!("{{{base}{extra}}}")).unwrap();
        let edit = ResolvedEdit::resolve(file, 5, |k| seq.frame(k).to_vec()).unwrap();
        run_edit(&seq, &edit, &mut quiet).unwrap()
    };
    let pcg = run(r#", "solver": "pcg", "acceleration": "none""#);
    let direct = run(r#", "solver": "direct", "acceleration": "none""#);
    assert_eq!(pcg.report.solver.name(), "pcg-block-gauss-seidel");
    assert_eq!(direct.report.solver.name(), "cholesky-nested-dissection");
    for k in 0..5 {
        for (a, b) in pcg.frames[k].iter().zip(&direct.frames[k]) {
            assert!((a - b).norm() < 1e-5, "pcg and direct differ in frame {k}");
        }
    }
    for extra in [
        r#", "weights": "uniform""#,
        r#", "weights": "gaussian-temporal", "beta": 1.0"#,
        r#", "weights": "per-frame""#,
        r#", "constraints": "soft""#,
    ] {
        let out = run(extra);
        assert!(out.frames.iter().flatten().all(|p| p.iter().all(|c| c.is_finite())), "{extra}");
        assert!(out.report.converged, "{extra}");
    }
}

/// Soft constraints with a stiff penalty: the right-hand side is `lambda / w` times the
/// stiffness's scale (`w` its mean diagonal), and PCG's tolerance follows it, so PCG
/// reaches the direct solver's edit (it used to stop before any step from `lambda`
/// about `1e4 w` on); beyond `1e8 w` the penalty is refused, naming it.
#[test]
fn a_stiff_soft_penalty_is_solved_as_the_direct_solver_solves_it() {
    let seq = fixtures::wobbling_sphere(5);
    let base = r#""keyframe": 2, "alpha": 0.5, "constraints": "soft", "acceleration": "none", "tolerance": 1e-6,
        "handles": [{"select": {"vertices": [3, 4]}, "translate": [0.1, 0.2, 0]}], "max_iterations": 500"#;
    let run = |extra: &str| {
        let file = EditFile::from_json(&format!("{{{base}{extra}}}")).unwrap();
        let edit = ResolvedEdit::resolve(file, 5, |k| seq.frame(k).to_vec()).unwrap();
        run_edit(&seq, &edit, &mut quiet)
    };
    // The default penalty is 100 times the mean diagonal.
    let mean_diag = run(r#", "solver": "direct""#).unwrap().report.lambda.unwrap() / 100.0;
    for ratio in [1e2, 1e5, 1e7] {
        let lambda = format!(r#", "lambda": {:e}"#, ratio * mean_diag);
        let pcg = run(&format!(r#"{lambda}, "solver": "pcg""#)).unwrap();
        let direct = run(&format!(r#"{lambda}, "solver": "direct""#)).unwrap();
        assert!(pcg.report.converged && direct.report.converged);
        assert!(
            pcg.report.linear_iterations.iter().skip(1).all(|&i| i > 0),
            "{ratio}: {:?}",
            pcg.report.linear_iterations
        );
        let (e1, e2) = (pcg.report.energy.last().unwrap(), direct.report.energy.last().unwrap());
        assert!((e1 - e2).abs() <= 1e-6 * e2, "lambda {ratio} w: energy {e1} against {e2}");
        for k in 0..5 {
            for (a, b) in pcg.frames[k].iter().zip(&direct.frames[k]) {
                assert!((a - b).norm() < 1e-6, "lambda {ratio} w: frame {k} differs by {}", (a - b).norm());
            }
        }
    }
    for solver in ["pcg", "direct"] {
        let err = run(&format!(r#", "lambda": {:e}, "solver": "{solver}""#, 2e8 * mean_diag)).unwrap_err().to_string();
        assert!(err.contains("lambda") && err.contains("hard constraints"), "{err}");
    }
}

/// An edit file with every optional field at its default, as the schema spells them
/// out (`"weights": "dec"` beside `"beta": 1.0`, which only the Gaussian weights read),
/// is read as the same edit as the file without them.
#[test]
fn an_edit_file_with_its_defaults_spelled_out_is_the_same_edit() {
    let handles = r#""handles": [{"select": {"vertices": [1]}, "translate": [0.1, 0, 0]}]"#;
    let defaults = r#", "roi": "all", "anchor_window_ends": true, "keyframe_method": "arap", "weights": "dec",
        "beta": 1.0, "constraints": "hard", "acceleration": "anderson", "tolerance": 1e-3, "max_iterations": 500"#;
    let short = EditFile::from_json(&format!(r#"{{"keyframe": 1, "alpha": 1.0, {handles}}}"#)).unwrap();
    let mut long = EditFile::from_json(&format!(r#"{{"keyframe": 1, "alpha": 1.0, {handles}{defaults}}}"#)).unwrap();
    // `"roi": "all"` is the default's meaning, written out.
    assert_eq!(long.roi.take(), Some(spacetime_arap::edit::Roi::All(spacetime_arap::edit::All::All)));
    assert_eq!(short, long);
}

#[test]
fn bad_edits_are_refused_before_any_work() {
    let seq = fixtures::wobbling_sphere(4);
    let cases = [
        (r#"{"keyframe": 9, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#, "keyframe"),
        (
            r#"{"keyframe": 1, "window": [2, 3], "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            "does not hold the key frame",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [100000]}, "translate": [0,0,0]}]}"#,
            "vertex 100000 does not exist",
        ),
        (
            r#"{"keyframe": 1, "roi": {"vertices": [2]}, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            "outside the region of interest",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1, 2]}, "positions": [[0,0,0]]}]}"#,
            "1 position for 2 selected vertices: one position per selected vertex",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1]}, "positions": [[0,0,0], [1,1,1]]}]}"#,
            "2 positions for 1 selected vertex: one",
        ),
        // Objects of the schema are objects: serde's derived reading took an array of
        // the fields in order (this rotation, with its centre as a third value `null`,
        // turned the selection by 90 degrees), and an empty one was "expected struct
        // BoxKeys with 2 elements".
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1]}, "rotate": [[0,0,1], 90, null]}]}"#,
            r#"handles[0].rotate: invalid type: sequence, expected a rotation: {"axis": [x, y, z], "degrees": d}"#,
        ),
        (
            r#"{"keyframe": 1, "handles": [[{"vertices": [1]}, null, [0.1,0,0], null]]}"#,
            r#"handles[0]: invalid type: sequence, expected a handle: {"select": {...}} with "translate""#,
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"box": []}, "translate": [0,0,0]}]}"#,
            r#"handles[0].select.box: invalid type: sequence, expected a box: {"min": [x, y, z], "max": [x, y, z]}"#,
        ),
        (
            r#"{"keyframe": 1, "roi": {"sphere": [[0,0,0], 1]}, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            r#"roi.sphere: invalid type: sequence, expected a sphere: {"center": [x, y, z], "radius": r}"#,
        ),
        (
            r#"{"keyframe": 1, "alpha": -1, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            "alpha: must be positive and finite, got -1",
        ),
        // Named as the field it is (it said "alpha:").
        (
            r#"{"keyframe": 1, "alpha_relative": 0, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            "alpha_relative: must be positive and finite, got 0",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"sphere": {"center": [9,9,9], "radius": 0.01}}, "translate": [0,0,0]}]}"#,
            "selects no vertex",
        ),
        (r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1]}}]}"#, "give positions"),
        // The parser's errors name their field, in the file's words (they named none, and
        // said "expected usize").
        (
            r#"{"keyframe": -1, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            "keyframe: invalid value: integer `-1`, expected a whole number from 0",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1]}, "translate": [0,0]}]}"#,
            "handles[0].translate: invalid length 2, expected an array of length 3",
        ),
        // One value too many is named as one too few is (serde_json said "trailing
        // characters"), in every fixed-length array of the schema.
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0,0]}]}"#,
            "handles[0].translate: invalid length 4, expected an array of length 3",
        ),
        (
            r#"{"keyframe": 1, "window": [0, 2, 3], "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            "window: invalid length 3, expected an array of length 2",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1]}, "positions": [[0,0,0,[]]]}]}"#,
            "handles[0].positions[0]: invalid length 4, expected an array of length 3",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1]}, "rotate": {"axis": [0,0,1,0,0], "degrees": 1}}]}"#,
            "handles[0].rotate.axis: invalid length 5, expected an array of length 3",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1]}, "rotate": {"axis": [0,0,1], "degrees": 1, "center": [0,0,0,0]}}]}"#,
            "handles[0].rotate.center: invalid length 4, expected an array of length 3",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"sphere": {"center": [0,0,0,0], "radius": 1}}, "translate": [0,0,0]}]}"#,
            "handles[0].select.sphere.center: invalid length 4, expected an array of length 3",
        ),
        (
            r#"{"keyframe": 1, "roi": {"box": {"min": [0,0,0], "max": [1,1,1,1]}}, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            "roi.box.max: invalid length 4, expected an array of length 3",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1]}, "translate": [0,"x",0]}]}"#,
            r#"handles[0].translate[1]: invalid type: string "x", expected f64"#,
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1, 2.5]}, "translate": [0,0,0]}]}"#,
            "handles[0].select.vertices[1]: invalid type: floating point `2.5`, expected a whole number from 0",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0], "speed": 1}]}"#,
            "handles[0]: unknown field `speed`, expected one of",
        ),
        // Not serde's "data did not match any variant of untagged enum Roi", and the
        // value named.
        (
            r#"{"keyframe": 1, "roi": "none", "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            r#"roi: invalid value: string "none", expected "all" or a selection: {"vertices": [ids]}, {"sphere": "#,
        ),
        (
            r#"{"keyframe": 1, "roi": 3, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            r#"roi: invalid type: integer `3`, expected "all" or a selection: {"vertices": [ids]}, {"sphere": "#,
        ),
        // A selection's own errors, where the untagged reading said only that `roi` was
        // neither "all" nor a selection.
        (
            r#"{"keyframe": 1, "roi": {"sphere": {"center": [0,0,0]}}, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            "roi.sphere: missing field `radius`",
        ),
        (
            r#"{"keyframe": 1, "roi": {"vertices": [1], "box": {"min": [0,0,0], "max": [1,1,1]}}, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            r#"roi: a selection is one of "vertices", "sphere" and "box", not two of them"#,
        ),
        // A selection of two kinds, or of none: serde's enum reading said "expected
        // value"; an array was read as a struct's fields in order.
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1], "sphere": {"center": [0,0,0], "radius": 1}}, "translate": [0,0,0]}]}"#,
            r#"a selection is one of "vertices", "sphere" and "box", not two of them at line 1 column 100"#,
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {}, "translate": [0,0,0]}]}"#,
            r#"a selection needs one of "vertices", "sphere" and "box" at line 1 column 41"#,
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": {"vertices": [1], "vertices": [2]}, "translate": [0,0,0]}]}"#,
            "duplicate field `vertices`",
        ),
        (
            r#"{"keyframe": 1, "handles": [{"select": [1], "translate": [0,0,0]}]}"#,
            r#"invalid type: sequence, expected a selection: {"vertices": [ids]}, {"sphere": "#,
        ),
        (r#"  [1, []]"#, r#"an edit file is one JSON object, {"keyframe": ..., "handles": [...]} at line 1 column 3"#),
        (" \n\t\n", "the edit file is empty"),
        (
            r#"{"keyframe": 1, "weights": "gaussian-temporal", "beta": 0, "handles": [{"select": {"vertices": [1]}, "translate": [0,0,0]}]}"#,
            "beta: must be positive and finite, got 0",
        ),
    ];
    for (json, expected) in cases {
        let err =
            EditFile::from_json(json).and_then(|f| ResolvedEdit::resolve(f, 4, |k| seq.frame(k).to_vec())).unwrap_err();
        assert!(err.to_string().contains(expected), "{json}: {err}");
    }
    let err = EditFile::from_json("{\"keyframe\": 1,\n \"handles\": [], \"typo\": 1}").unwrap_err();
    assert!(
        matches!(&err, ArapError::Parse { line: 2, message, .. } if message.starts_with("unknown field `typo`")),
        "{err:?}"
    );
    assert!(err.to_string().ends_with("at line 2 column 22"), "{err}");
    // A key with an escaped line break: the parser quotes it decoded; the message
    // writes it escaped and stays one line (found by the corruption property test).
    let err = EditFile::from_json(r#"{"keyframe": 1, "handles": [], "toler\nce": 1}"#).unwrap_err().to_string();
    assert!(!err.contains('\n') && err.contains(r"toler\nce"), "{err}");
}

#[test]
fn the_same_edit_gives_the_same_bits_on_one_and_two_threads() {
    // Every parallel reduction runs in a fixed order: the thread count changes nothing.
    let seq = fixtures::bending_bar(7);
    let (_, top) = fixtures::bar_end_rings();
    let file = EditFile::from_json(&format!(
        r#"{{"keyframe": 3, "handles": [{{"select": {{"vertices": {top:?}}}, "translate": [0.5, 0.0, 1.0]}}],
            "tolerance": 1e-6}}"#
    ))
    .unwrap();
    for solver in ["pcg", "direct"] {
        let mut f = file.clone();
        f.solver = serde_json::from_value(serde_json::json!(solver)).unwrap();
        let edit = ResolvedEdit::resolve(f, 7, |k| seq.frame(k).to_vec()).unwrap();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| run_edit(&seq, &edit, &mut quiet).unwrap())
        };
        let (one, two) = (run(1), run(2));
        assert!(one.report.iterations > 1, "{solver}: a real iteration");
        let bits = |o: &EditOutcome| -> Vec<u64> {
            o.frames.iter().flatten().flat_map(|p| p.iter().map(|c| c.to_bits())).collect()
        };
        assert!(bits(&one) == bits(&two), "{solver}: frames differ between 1 and 2 threads");
        assert_eq!(one.report.energy, two.report.energy, "{solver}");
    }
}

#[test]
fn a_tolerance_below_the_linear_solver_floor_is_reached_by_real_steps() {
    // The inner (PCG) tolerance follows the outer one: at 1e-12 of the diagonal the
    // edit does real conjugate-gradient work every step and ends converged, its last
    // step below the tolerance (before, a fixed 1e-7 floor gave 0 CG iterations, a zero
    // step and a false "converged").
    let (seq, edit) = bar_edit(1.0, Acceleration::Anderson, 3000, 1e-12);
    let out = run_edit(&seq, &edit, &mut quiet).unwrap();
    let r = &out.report;
    assert!(r.converged && r.stop_reason == StopReason::Converged, "{:?}", r.stop_reason);
    let last = *r.max_displacement.last().unwrap();
    assert!(last > 0.0 && last < r.tolerance, "last step {last} against {}", r.tolerance);
    assert!(r.linear_iterations.iter().skip(1).all(|&n| n > 0), "{:?}", r.linear_iterations);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: if std::env::var_os("SPACETIME_DEEP").is_some() { 1024 } else { 128 }, failure_persistence: None, ..Default::default() })]
    /// Edit files corrupted at random bytes (or given extreme numbers) are read and
    /// resolved, or refused with one line naming the field; never a panic.
    #[test]
    fn corrupted_edit_files_are_refused_on_one_line(
        hits in proptest::collection::vec((0usize..400, 0u8..128), 0..4),
        exponent in -320i32..320,
    ) {
        let seq = fixtures::bar(3);
        let text = format!(
            r#"{{"keyframe": 2, "alpha": 1e{exponent}, "tolerance": 1e-3, "roi": {{"box": {{"min": [-1, 0.5, -1], "max": [2, 11, 2]}}}},
                "handles": [{{"select": {{"sphere": {{"center": [0, 10, 0], "radius": 0.6}}}}, "translate": [1e{exponent}, 0, 0]}}]}}"#
        );
        let mut bytes = text.into_bytes();
        for (i, b) in hits {
            let i = i % bytes.len();
            bytes[i] = b;
        }
        let text = String::from_utf8_lossy(&bytes);
        let result = EditFile::from_json(&text).and_then(|f| ResolvedEdit::resolve(f, 3, |k| seq.frame(k).to_vec()));
        if let Err(e) = result {
            let m = e.to_string();
            proptest::prop_assert!(!m.contains('\n') && m.starts_with("edit file: "), "{}", m);
        }
    }
}

#[test]
fn a_vertex_of_no_face_keeps_its_place() {
    // It has no edges and no mass: nothing determines it, and it used to make the
    // systems singular.
    let bar = fixtures::bar(4);
    let v = bar.n_vertices();
    let surface = spacetime_topology::SurfaceTopology::new(v + 1, bar.surface().faces().to_vec()).unwrap();
    let frames = (0..4)
        .map(|k| {
            let mut f = bar.frame(k).to_vec();
            f.push(Vector3::new(5.0, 5.0, 5.0 + k as f64));
            f
        })
        .collect();
    let seq = Sequence::new(surface, frames).unwrap();
    let (_, top) = fixtures::bar_end_rings();
    let file = EditFile::from_json(&format!(
        r#"{{"keyframe": 3, "handles": [{{"select": {{"vertices": {top:?}}}, "translate": [1.0, 0.0, 0.0]}}]}}"#
    ))
    .unwrap();
    let edit = ResolvedEdit::resolve(file, 4, |k| seq.frame(k).to_vec()).unwrap();
    let out = run_edit(&seq, &edit, &mut quiet).unwrap();
    assert!(out.report.converged);
    for k in 0..4 {
        assert_eq!(out.frames[k][v], seq.frame(k)[v]);
    }
    assert!((out.frames[2][top[0]] - seq.frame(2)[top[0]]).norm() > 0.1, "the rest is edited");
}

#[test]
fn run_edit_solving_step_1_beside_the_set_up_gives_a_prepared_editors_bits() {
    // run_edit solves the key frame while the 4D systems are set up; a prepared
    // editor's first solve at the same targets solves it afterwards, from the same start.
    let (seq, edit) = bar_edit(1.0, Acceleration::Anderson, 3000, 1e-6);
    let one = run_edit(&seq, &edit, &mut quiet).unwrap();
    let targets: Vec<Vector3<f64>> = edit.handles.iter().map(|h| h.1).collect();
    let two = Editor::prepare(&seq, &edit).unwrap().solve(&targets).unwrap();
    assert_eq!(one.frames, two.frames);
    assert_eq!(one.report.keyframe_energy, two.report.keyframe_energy);
    assert_eq!(one.report.energy, two.report.energy);
    assert!(one.report.keyframe_energy.len() > 2 && one.report.timings.keyframe > 0.0);
}

#[test]
fn a_refused_drag_step_changes_nothing() {
    // Targets a prepared editor refuses (as far as an edit file may not move a handle,
    // or not finite) leave it as it was: the next solve gives the bits it gives without
    // the refused one in between.
    let (seq, edit) = bar_edit(1.0, Acceleration::Anderson, 3000, 1e-6);
    let key = seq.frame(4);
    let diagonal = {
        let (lo, hi) = spacetime_geometry::bounding_box(key);
        (hi - lo).norm()
    };
    let targets = |d: Vector3<f64>| -> Vec<Vector3<f64>> { edit.handles.iter().map(|&(i, _)| key[i] + d).collect() };
    let (mut refusing, mut plain) = (Editor::prepare(&seq, &edit).unwrap(), Editor::prepare(&seq, &edit).unwrap());
    for editor in [&mut refusing, &mut plain] {
        editor.solve(&targets(Vector3::new(0.5, 0.0, 0.0))).unwrap();
        editor.solve(&targets(Vector3::new(1.0, 0.0, 0.0))).unwrap();
    }
    let far = 1.01 * MAX_HANDLE_MOVE * diagonal;
    let mut bad = targets(Vector3::new(1.0, 0.0, 0.0));
    bad[1].y += far;
    let e = refusing.solve(&bad).unwrap_err().to_string();
    let vertex = refusing.handle_vertices()[1];
    assert!(
        e.starts_with("targets: a target is too large for the mesh's scale")
            && e.contains(&format!("vertex {vertex} ")),
        "{e}"
    );
    bad[1].y = f64::NAN;
    // About the targets given, not the edit file ("edit file: targets: ..." before).
    assert_eq!(refusing.solve(&bad).unwrap_err().to_string(), "targets: target 1 is not finite");
    // Just within the reach: not refused for its size.
    let mut near = targets(Vector3::new(1.0, 0.0, 0.0));
    near[1].y += 0.99 * MAX_HANDLE_MOVE * diagonal;
    let mut probe = Editor::prepare(&seq, &edit).unwrap();
    if let Err(e) = probe.solve(&near) {
        assert!(!e.to_string().contains("too large for the mesh's scale"), "{e}");
    }
    let next = targets(Vector3::new(1.5, 0.0, 0.0));
    let (a, b) = (refusing.solve(&next).unwrap(), plain.solve(&next).unwrap());
    assert_eq!(a.frames, b.frames);
    assert_eq!(a.report.energy, b.report.energy);
}

#[test]
fn a_prepared_drag_reaches_what_cold_edits_reach() {
    // The bar's top ring dragged in four equal steps, then back across: each warm
    // (extrapolated) solve of the prepared editor ends where a cold edit to the same
    // targets ends, to the tolerance (both converge to it from different starts).
    let (seq, edit) = bar_edit(10.0, Acceleration::Anderson, 3000, 1e-9);
    let mut editor = Editor::prepare(&seq, &edit).unwrap();
    let key = seq.frame(4);
    let moves = [0.2, 0.4, 0.6, 0.8, 0.4].map(|x| Vector3::new(x, 0.0, 0.3 * x));
    let (mut warm_iterations, mut cold_iterations) = (0, 0);
    for (step, shift) in moves.iter().enumerate() {
        let targets: Vec<Vector3<f64>> = edit.handles.iter().map(|&(i, _)| key[i] + shift).collect();
        let warm = editor.solve(&targets).unwrap();
        let mut cold_edit = edit.clone();
        for (h, t) in cold_edit.handles.iter_mut().zip(&targets) {
            h.1 = *t;
        }
        let cold = run_edit(&seq, &cold_edit, &mut quiet).unwrap();
        assert!(warm.report.converged && cold.report.converged, "step {step}");
        let gap = warm
            .frames
            .iter()
            .flatten()
            .zip(cold.frames.iter().flatten())
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(gap < 1e-6, "step {step}: warm and cold results {gap} apart");
        let (ew, ec) = (*warm.report.energy.last().unwrap(), *cold.report.energy.last().unwrap());
        assert!((ew - ec).abs() <= 1e-5 * ec, "step {step}: energies {ew} and {ec}");
        if (1..4).contains(&step) {
            (warm_iterations, cold_iterations) =
                (warm_iterations + warm.report.iterations, cold_iterations + cold.report.iterations);
        }
    }
    // Along the equal steps the warm starts save work (145 against 203 iterations here;
    // 156 before Anderson continued from the previous solve's window).
    assert!(warm_iterations < cold_iterations, "{warm_iterations} warm iterations against {cold_iterations} cold");
}

#[test]
fn the_names_printed_are_the_names_in_edit_files() {
    let spacetime = WeightingKind::ALL.map(WeightsKind::Spacetime);
    for w in spacetime.into_iter().chain([WeightsKind::PerFrame]) {
        assert_eq!(serde_json::to_value(w).unwrap(), w.name(), "{w:?}");
        assert_eq!(serde_json::from_value::<WeightsKind>(w.name().into()).unwrap(), w);
    }
    let names: Vec<&str> = spacetime.iter().map(|w| w.name()).collect();
    assert_eq!(names, ["dec", "uniform", "gaussian-temporal"]);
    let e = serde_json::from_value::<WeightsKind>("cotan".into()).unwrap_err().to_string();
    assert_eq!(e, "unknown variant `cotan`, expected one of `dec`, `uniform`, `gaussian-temporal`, `per-frame`");
    for k in WeightingKind::ALL {
        assert_eq!(serde_json::to_value(k).unwrap(), k.name(), "{k:?}");
        assert_eq!(k.with_beta(2.0).kind(), k);
    }
    for m in [SolverMethod::PcgBlockGaussSeidel, SolverMethod::CholeskyNestedDissection, SolverMethod::CholeskyPerFrame]
    {
        assert_eq!(serde_json::to_value(m).unwrap(), m.name(), "{m:?}");
    }
    for c in [ConstraintMode::Hard, ConstraintMode::Soft] {
        assert_eq!(serde_json::to_value(c).unwrap(), c.name(), "{c:?}");
    }
}

/// A 4D edit of the wobbling sphere: the vertices near `+x` at the key frame moved by
/// `(0.2, 0.1, 0)`, those near `-x` held.
fn sphere_edit(seq: &Sequence) -> ResolvedEdit {
    let file = EditFile::from_json(
        r#"{"keyframe": 3, "alpha": 0.5, "tolerance": 1e-7, "max_iterations": 400,
            "handles": [{"select": {"sphere": {"center": [1, 0, 0], "radius": 0.5}}, "translate": [0.2, 0.1, 0]},
                        {"select": {"sphere": {"center": [-1, 0, 0], "radius": 0.5}}, "translate": [0, 0, 0]}]}"#,
    )
    .unwrap();
    ResolvedEdit::resolve(file, seq.n_frames(), |k| seq.frame(k).to_vec()).unwrap()
}

/// `seq` with vertex `old` numbered `(old * stride) mod V` (`stride` coprime to `V`).
fn scrambled(seq: &Sequence, stride: usize) -> (Sequence, spacetime_topology::Renumbering) {
    let v = seq.n_vertices();
    let mut old_of_new = vec![0; v];
    for old in 0..v {
        old_of_new[old * stride % v] = old;
    }
    let order = spacetime_topology::Renumbering::from_old_of_new(old_of_new).unwrap();
    (seq.renumbered(&order).unwrap(), order)
}

#[test]
fn an_edit_does_not_depend_on_how_the_input_numbers_its_vertices() {
    use spacetime_topology::Renumbering;
    // The sphere's subdivision numbering is far from local: the editor works in
    // reverse Cuthill-McKee order. Given the sequence already in that order (which it
    // keeps), it computes the same bits, vertex for vertex.
    let seq = fixtures::wobbling_sphere(7);
    let order = Renumbering::locality(seq.surface()).expect("the subdivision numbering is not local");
    let local = seq.renumbered(&order).unwrap();
    assert_eq!(Renumbering::locality(local.surface()), None, "kept as it is");
    let (edit, edit_local) = (sphere_edit(&seq), sphere_edit(&local));
    let a = run_edit(&seq, &edit, &mut quiet).unwrap();
    let b = run_edit(&local, &edit_local, &mut quiet).unwrap();
    assert_eq!(a.report.energy, b.report.energy);
    for k in 0..seq.n_frames() {
        for i in 0..seq.n_vertices() {
            assert_eq!(a.frames[k][i], b.frames[k][order.new_id(i)], "frame {k}, vertex {i}");
        }
    }
    let editor = Editor::prepare(&seq, &edit).unwrap();
    assert_eq!(editor.handle_vertices(), edit.handles.iter().map(|h| h.0).collect::<Vec<_>>(), "the input's ids");
    // Any other numbering (here each gives its own working order) gives the same
    // edit to rounding: positions within 1e-9 of the sphere's size, energy to 1e-10.
    assert!(a.report.converged && a.report.iterations > 3);
    for stride in [5, 37, 161] {
        let (other, relabel) = scrambled(&seq, stride);
        let c = run_edit(&other, &sphere_edit(&other), &mut quiet).unwrap();
        let (ea, ec) = (a.report.energy.last().unwrap(), c.report.energy.last().unwrap());
        assert!((ea - ec).abs() <= 1e-10 * ea, "stride {stride}: energy {ea} against {ec}");
        for k in 0..seq.n_frames() {
            for i in 0..seq.n_vertices() {
                let d = (a.frames[k][i] - c.frames[k][relabel.new_id(i)]).norm();
                assert!(d < 1e-9, "stride {stride}, frame {k}, vertex {i}: {d:e}");
            }
        }
    }
}

#[test]
fn a_set_up_error_names_the_inputs_own_vertices_and_edges() {
    // One face of frame 2 collapsed to a point: its three edges have zero length. The
    // error names the first of them in the input's edge order, as the operator's own
    // check on the input does, although the edit runs in another vertex order.
    let seq = fixtures::wobbling_sphere(7);
    assert!(spacetime_topology::Renumbering::locality(seq.surface()).is_some());
    let surface = seq.surface();
    let face = surface.faces()[100];
    let mut frames: Vec<Vec<Vector3<f64>>> = (0..seq.n_frames()).map(|k| seq.frame(k).to_vec()).collect();
    frames[2][face[1]] = frames[2][face[0]];
    frames[2][face[2]] = frames[2][face[0]];
    let bad = Sequence::new(surface.clone(), frames).unwrap();
    let mut pairs: Vec<[usize; 2]> = [(face[0], face[1]), (face[1], face[2]), (face[0], face[2])]
        .iter()
        .map(|&(a, b)| [a.min(b), a.max(b)])
        .collect();
    pairs.sort_unstable();
    let [a, b] = pairs[0];
    let edge = surface.edge_id(a, b).unwrap();
    let err = run_edit(&bad, &sphere_edit(&bad), &mut quiet).unwrap_err().to_string();
    assert!(err.contains(&format!("frame 2: edge {edge} (vertices {a}, {b}) has zero length")), "{err}");
}

/// The report's `unknowns` are the window's vertex-frames less those held, counted from
/// the edit's definition: with hard constraints the key frame, the anchored window ends
/// and the vertices outside the region of interest are held; with soft ones nothing is;
/// the per-frame baseline has no 4D system.
#[test]
fn the_report_counts_the_vertex_frames_the_global_step_solves_for() {
    let seq = fixtures::bar(7);
    let v = seq.n_vertices();
    let (bottom, top) = fixtures::bar_end_rings();
    let roi: Vec<usize> = (0..v).filter(|i| !bottom.contains(i)).collect();
    let run = |extra: &str| {
        let file = EditFile::from_json(&format!(
            r#"{{"keyframe": 3, "window": [1, 6], "roi": {{"vertices": {roi:?}}},
                "handles": [{{"select": {{"vertices": {top:?}}}, "translate": [0.5, 0.0, 0.0]}}],
                "max_iterations": 5{extra}}}"#
        ))
        .unwrap();
        let edit = ResolvedEdit::resolve(file, 7, |k| seq.frame(k).to_vec()).unwrap();
        run_edit(&seq, &edit, &mut quiet).unwrap().report.unknowns
    };
    // Window frames 1..=6; frames 1 and 6 anchored, 3 the key frame: 3 free frames, each
    // with the region of interest free.
    assert_eq!(run(""), 3 * roi.len());
    assert_eq!(run(r#", "anchor_window_ends": false"#), 5 * roi.len());
    assert_eq!(run(r#", "constraints": "soft""#), 6 * v);
    assert_eq!(run(r#", "weights": "per-frame""#), 0);
}

/// An edit is covariant under a similarity of spacetime: positions, times and targets
/// multiplied by `2^e` (alpha kept) give the frames multiplied by `2^e`, the energies by
/// `2^3e`, the time drift by `2^e`, to the ends of the coordinate range (the bar's top
/// at `2^-332` is 1.1e-99, at `2^328` 5.2e99). Powers of two scale every operation
/// exactly, so the bits agree. Alphas of 1e120 and 1e-120, at time steps that make
/// `sqrt(alpha) dt` the bar's own size, used to fail at one end or the other ("alpha
/// must be positive and finite, got inf"): the editor brought the sequence to unit size
/// by scaling alpha by `2^-2e` and not the times, and that left `f64`'s range.
#[test]
fn an_edit_is_covariant_under_scaling_space_and_time_to_the_ends_of_the_range() {
    let base = fixtures::bar(5);
    let (_, top) = fixtures::bar_end_rings();
    for (alpha, dt) in [(1.0, 1.0), (1e120, 1e-60), (1e-120, 1e60)] {
        let run = |e: i32| {
            let s = 2f64.powi(e);
            let file = EditFile::from_json(&format!(
                r#"{{"keyframe": 4, "alpha": {alpha:e}, "handles": [{{"select": {{"vertices": {top:?}}},
                    "translate": [{:e}, 0.0, 0.0]}}, {{"select": {{"vertices": [0, 1, 2]}}, "translate": [0, 0, 0]}}]}}"#,
                3.0 * s
            ))
            .unwrap();
            let frames = (0..5).map(|k| base.frame(k).iter().map(|p| p * s).collect()).collect();
            let times = (0..5).map(|k| k as f64 * dt * s).collect();
            let seq = Sequence::new(base.surface().clone(), frames).unwrap().with_times(times).unwrap();
            let edit = ResolvedEdit::resolve(file, 5, |k| seq.frame(k).to_vec()).unwrap();
            run_edit(&seq, &edit, &mut quiet).unwrap_or_else(|err| panic!("alpha {alpha:e}, 2^{e}: {err}"))
        };
        let unit = run(0);
        assert!(unit.report.iterations > 1 && unit.report.energy.last().unwrap() > &0.0);
        for e in [-332, -200, 150, 328] {
            let out = run(e);
            let s = 2f64.powi(e);
            for k in 0..5 {
                for (i, (p, q)) in out.frames[k].iter().zip(&unit.frames[k]).enumerate() {
                    assert_eq!(*p, q * s, "alpha {alpha:e}, 2^{e}, frame {k}, vertex {i}");
                }
            }
            let r = &out.report;
            assert_eq!(r.alpha, alpha);
            assert_eq!(r.iterations, unit.report.iterations);
            let scaled = |v: &[f64], d: i32| v.iter().map(|x| x * 2f64.powi(d * e)).collect::<Vec<_>>();
            assert_eq!(r.energy, scaled(&unit.report.energy, 3), "alpha {alpha:e}, 2^{e}");
            assert_eq!(r.max_time_drift, unit.report.max_time_drift * s, "alpha {alpha:e}, 2^{e}");
        }
    }
}

/// Times that cannot be scaled with the positions (1e300 at the bar's `2^-332`) are a
/// time step out of range, named as the operator names it (it was "frame times must be
/// finite: t[0] = inf"), and a single frame's time, which enters nothing, may be any.
#[test]
fn times_beyond_the_scaled_range_are_named_as_a_time_step() {
    let (_, top) = fixtures::bar_end_rings();
    let run = |frames: usize, times: Vec<f64>| {
        let seq = fixtures::bar(frames).scaled_by_power_of_two(-332).with_times(times).unwrap();
        let file = EditFile::from_json(&format!(
            r#"{{"keyframe": 0, "handles": [{{"select": {{"vertices": {top:?}}}, "translate": [1e-100, 0, 0]}}]}}"#
        ))
        .unwrap();
        let edit = ResolvedEdit::resolve(file, frames, |k| seq.frame(k).to_vec()).unwrap();
        run_edit(&seq, &edit, &mut quiet)
    };
    let err = run(2, vec![1e300, 2e300]).unwrap_err().to_string();
    assert!(err.starts_with("slab 0 (t[0] to t[1]): time step 1e300 at alpha 1 gives sqrt(alpha) dt = 1e300"), "{err}");
    let one = run(1, vec![1e300]).unwrap();
    assert_eq!(one.report.alpha, 1.0);
}

/// An edit file's numbers are read correctly rounded, as Rust's own parser reads them:
/// `1.8669045833583425e-60` (`3 * 2^-200`) was read one unit in the last place off by
/// serde_json's default parser (so an edit scaled by `2^-200` went another way than
/// the same edit at unit size from its third iteration on).
#[test]
fn an_edit_files_numbers_are_read_correctly_rounded() {
    let file = EditFile::from_json(
        r#"{"keyframe": 0, "handles": [{"select": {"vertices": [0]}, "translate": [1.8669045833583425e-60, 0.1, 3.0000000000000004]}]}"#,
    )
    .unwrap();
    let t = file.handles[0].translate.unwrap();
    assert_eq!(t[0], 3.0 * 2f64.powi(-200));
    assert_eq!(t, ["1.8669045833583425e-60", "0.1", "3.0000000000000004"].map(|x| x.parse::<f64>().unwrap()));
}

/// A rotation's angle is reduced modulo 360 exactly before it becomes radians: `2^70`
/// degrees is `304` degrees (`2^70 mod 360`, in exact integers) and `36000000090` is
/// `90`. Turned into radians first, `2^70` degrees was a rotation by some other angle,
/// and `36000000090` missed `90` by `1e-7`.
#[test]
fn a_rotation_by_a_huge_angle_turns_by_its_remainder_modulo_360() {
    let seq = fixtures::bar(2);
    let (_, top) = fixtures::bar_end_rings();
    let targets = |degrees: &str| {
        let file = EditFile::from_json(&format!(
            r#"{{"keyframe": 0, "handles": [{{"select": {{"vertices": {top:?}}},
                "rotate": {{"axis": [0, 0, 2], "degrees": {degrees}, "center": [0, 0, 0]}}}}]}}"#
        ))
        .unwrap();
        ResolvedEdit::resolve(file, 2, |k| seq.frame(k).to_vec()).unwrap().handles
    };
    for (huge, angle) in [("1180591620717411303424", 304.0), ("36000000090", 90.0), ("-36000000090", -90.0)] {
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), f64::to_radians(angle));
        for (&(i, q), &(j, p)) in targets(huge).iter().zip(&targets(&angle.to_string())) {
            assert_eq!(i, j);
            let x = seq.frame(0)[i];
            assert!((q - r * x).norm() <= 1e-15 * x.norm(), "{huge} degrees: vertex {i} to {q:?}, not {:?}", r * x);
            assert!((q - p).norm() <= 1e-15 * x.norm(), "{huge} degrees against {angle}");
        }
    }
}

/// A rotation's axis may have any non-zero length: an axis of `1e-300` was refused as
/// zero (its squares underflow), and one of `1e300` gave a rotation by another matrix
/// (they overflow). A centre far along the axis lost every digit of the selection's
/// positions in `x - c` (the top ring went to `[0, 0, -0.43]`); beyond `1e6` key-frame
/// diagonals from the selection it is refused, and short of that it keeps the digits
/// that `x - c` leaves.
#[test]
fn a_rotation_takes_any_axis_length_and_refuses_a_centre_too_far_to_keep_digits() {
    let seq = fixtures::bar(2);
    let (_, top) = fixtures::bar_end_rings();
    let targets = |axis: &str, center: &str| {
        let file = EditFile::from_json(&format!(
            r#"{{"keyframe": 0, "handles": [{{"select": {{"vertices": {top:?}}},
                "rotate": {{"axis": {axis}, "degrees": 30, "center": {center}}}}}]}}"#
        ))
        .unwrap();
        ResolvedEdit::resolve(file, 2, |k| seq.frame(k).to_vec()).map(|e| e.handles)
    };
    let unit = Vector3::new(1.0, 1.0, 0.0).normalize();
    let r = Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(unit), f64::to_radians(30.0));
    for (axis, center, tolerance) in [
        ("[1, 1, 0]", "[0, 0, 0]", 4e-15),
        ("[1e-300, 1e-300, 0]", "[0, 0, 0]", 4e-15),
        ("[5e-324, 5e-324, 0]", "[0, 0, 0]", 4e-15),
        ("[1e300, 1e300, 0]", "[0, 0, 0]", 4e-15),
        ("[1, 1, 0]", "[-5e6, -5e6, 0]", 1e-8),
    ] {
        for (i, q) in targets(axis, center).unwrap() {
            let x = seq.frame(0)[i];
            let miss = (q - r * x).norm();
            assert!(miss <= tolerance * x.norm(), "axis {axis}, centre {center}: vertex {i} to {q:?}, not {:?}", r * x);
        }
    }
    for center in ["[1e300, 1e300, 0]", "[-3e15, -3e15, 0]"] {
        let e = targets("[1, 1, 0]", center).unwrap_err().to_string();
        assert!(
            e.contains("handles[0].rotate.center: is ") && e.contains("give a point of the axis near the mesh"),
            "{e}"
        );
    }
}

/// `progress(i, max)` is called as each iteration of the 4D run starts, `i` the
/// iterations done, and once more with the report's count: it was called only before
/// and after the run, so the CLI's "iteration N" stood at 0 for a whole edit.
#[test]
fn progress_is_called_at_every_iteration() {
    for acc in [Acceleration::None, Acceleration::Anderson] {
        let (seq, edit) = bar_edit(1.0, acc, 60, 1e-4);
        let mut calls = Vec::new();
        let mut record = |i, max| {
            calls.push((i, max));
            std::ops::ControlFlow::Continue(())
        };
        let out = run_edit(&seq, &edit, &mut record).unwrap();
        let n = out.report.iterations;
        assert!(n > 2, "{acc:?}: {n} iterations");
        let want: Vec<(usize, usize)> = (0..n).chain([n]).map(|i| (i, 60)).collect();
        assert_eq!(calls, want, "{acc:?}");
    }
}
