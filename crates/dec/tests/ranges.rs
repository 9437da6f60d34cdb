//! The finite range: sequences far from unit size give the operator of the unit-size
//! sequence scaled by the covariance law, and every input either gives finite matrices
//! or a one-line error naming what is out of range, never `inf`, NaN or a hang.
//!
//! Scaling positions by `s` and alpha by `s^2` scales every 4D length by `s`, so the
//! stiffness (`|*e| / |e|`, a length) scales by `s` and the mass (`|*v|`, a 3-volume)
//! by `s^3`: an identity independent of how the measures are computed.

use proptest::prelude::*;
use spacetime_dec::SpacetimeOperator;
use spacetime_geometry::{fixtures, Metric, Sequence};

fn scaled(seq: &Sequence, s: f64) -> Sequence {
    let frames = (0..seq.n_frames()).map(|k| seq.frame(k).iter().map(|p| p * s).collect()).collect();
    Sequence::new(seq.surface().clone(), frames).unwrap().with_times(seq.times().to_vec()).unwrap()
}

fn assert_close(a: &[f64], b: &[f64], factor: f64, what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let expected = y * factor;
        assert!(
            x.is_finite() && (x - expected).abs() <= 1e-12 * expected.abs(),
            "{what}[{i}]: {x:e} against {expected:e}"
        );
    }
}

#[test]
fn the_operator_follows_the_scaling_law_from_1e_minus_100_to_1e100() {
    let seq = fixtures::wobbling_sphere(4);
    let alpha = 0.7;
    let unit = SpacetimeOperator::new(&seq, Metric::new(alpha).unwrap()).unwrap();
    for s in [1e-100, 2f64.powi(-300), 1e-30, 3e25, 2f64.powi(290) / 10.0, 1e95] {
        let big = scaled(&seq, s);
        let op = SpacetimeOperator::new(&big, Metric::new(alpha * s * s).unwrap()).unwrap();
        assert_close(op.stiffness().data(), unit.stiffness().data(), s, &format!("W at scale {s:e}"));
        assert_close(op.mass(), unit.mass(), s * s * s, &format!("M at scale {s:e}"));
    }
}

#[test]
fn a_tiny_mesh_is_not_degenerate() {
    // At 1e-100 the cross products of edges are 1e-200 and their squares underflow:
    // the degeneracy test is relative to the mesh's size, and so is every measure.
    let seq = scaled(&fixtures::bending_bar(3), 1e-100);
    let op = SpacetimeOperator::new(&seq, Metric::relative(1.0, &seq).unwrap()).unwrap();
    assert!(op.mass().iter().all(|m| *m > 0.0 && m.is_finite()));
    assert!(op.laplacian().unwrap().data().iter().all(|x| x.is_finite()));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: if std::env::var_os("SPACETIME_DEEP").is_some() { 768 } else { 96 }, failure_persistence: None, ..ProptestConfig::default() })]
    /// Sizes 1e-110 .. 1e110, time steps and alpha 1e-310 .. 1e310 (through the
    /// boundaries of the range): finite positive matrices, or an error that names the
    /// range or the value.
    #[test]
    fn every_scale_gives_finite_matrices_or_a_clear_error(
        size in -110.0f64..110.0,
        step in -310.0f64..310.0,
        alpha in -310.0f64..310.0,
    ) {
        let base = fixtures::bending_bar(3);
        let frames = (0..3).map(|k| base.frame(k).iter().map(|p| p * 10f64.powf(size)).collect()).collect();
        let dt = 10f64.powf(step);
        let built = Sequence::new(base.surface().clone(), frames)
            .and_then(|s| s.with_times(vec![0.0, dt, 2.0 * dt]))
            .and_then(|s| Metric::new(10f64.powf(alpha)).map(|m| (s, m)));
        let (seq, metric) = match built {
            Ok(x) => x,
            Err(e) => {
                let m = e.to_string();
                prop_assert!(m.contains("range") || m.contains("finite") || m.contains("increasing"), "{}", m);
                return Ok(());
            }
        };
        match SpacetimeOperator::new(&seq, metric) {
            Ok(op) => {
                prop_assert!(op.stiffness().data().iter().all(|x| x.is_finite()));
                prop_assert!(op.mass().iter().all(|m| m.is_finite() && *m > 0.0));
            }
            Err(e) => {
                let m = e.to_string();
                prop_assert!(!m.contains('\n'));
                prop_assert!(m.contains("range") || m.contains("not finite") || m.contains("beyond"), "{}", m);
            }
        }
    }
}
