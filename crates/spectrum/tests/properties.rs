//! The spectrum against dense, independent computations: the still-sequence Kronecker
//! sum (docs/conventions.md, Property 2), residuals and M-orthonormality, the constant pair,
//! continuity in alpha, and the heat kernel signature against its definition.

use nalgebra::{DMatrix, Vector3};
use spacetime_dec::{SpacetimeOperator, Weighting};
use spacetime_geometry::{fixtures, Metric, Sequence};
use spacetime_spectrum::{heat_kernel_signature, spectrum, spectrum_by, EigenSolver, SpectrumError};
use std::ops::ControlFlow;

/// A jittered icosphere (no symmetry, so no repeated eigenvalues), moving or still.
fn sphere(frames: usize, moving: bool) -> Sequence {
    let (s, p) = fixtures::icosphere(1).into_parts();
    let base = fixtures::jittered(&p, 0.1, 0x2545_F491_4F6C_DD1D);
    let data = (0..frames)
        .map(|k| {
            let t = if moving { k as f64 * 0.4 } else { 0.0 };
            base.iter().map(|x| Vector3::new(x.x * (1.0 + 0.2 * t.sin()), x.y, x.z + 0.1 * t)).collect()
        })
        .collect();
    Sequence::new(s, data).unwrap()
}

/// The generalised eigenvalues of `(a, b)`, `b` diagonal positive, ascending (dense).
fn pencil_values(a: &DMatrix<f64>, b: &[f64]) -> Vec<f64> {
    let n = b.len();
    let s = DMatrix::from_fn(n, n, |i, j| a[(i, j)] / (b[i] * b[j]).sqrt());
    let mut v: Vec<f64> = s.symmetric_eigen().eigenvalues.iter().copied().collect();
    v.sort_by(f64::total_cmp);
    v
}

/// The Laplacian of the path graph of `k` vertices (unit weights).
fn path_laplacian(k: usize) -> DMatrix<f64> {
    let mut lp = DMatrix::<f64>::zeros(k, k);
    for j in 0..k - 1 {
        lp[(j, j)] += 1.0;
        lp[(j + 1, j + 1)] += 1.0;
        lp[(j, j + 1)] -= 1.0;
        lp[(j + 1, j)] -= 1.0;
    }
    lp
}

/// The barycentric-dual stiffness and areas of one frame, from their formulas.
fn static_pencil(seq: &Sequence) -> (DMatrix<f64>, Vec<f64>) {
    let x = seq.frame(0);
    let n = x.len();
    let mut w = DMatrix::<f64>::zeros(n, n);
    let mut area = vec![0.0; n];
    for t in seq.surface().faces() {
        let c = (x[t[0]] + x[t[1]] + x[t[2]]) / 3.0;
        let ar = (x[t[1]] - x[t[0]]).cross(&(x[t[2]] - x[t[0]])).norm() / 2.0;
        for &i in t {
            area[i] += ar / 3.0;
        }
        for (p, q) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let e = (c - (x[p] + x[q]) / 2.0).norm() / (x[p] - x[q]).norm();
            w[(p, q)] -= e;
            w[(q, p)] -= e;
            w[(p, p)] += e;
            w[(q, q)] += e;
        }
    }
    (w, area)
}

#[test]
fn a_still_sequence_has_the_kronecker_sum_spectrum() {
    // W = H (x) sqrt(alpha) W_s + L_path (x) A / (sqrt(alpha) dt), M = sqrt(alpha) H (x) A:
    // lambda = mu + nu, W_s v = mu A v, L_path u = nu alpha dt H u (dt uniform).
    let (k, dt, alpha) = (6usize, 0.5, 0.8);
    let seq = sphere(k, false).with_times((0..k).map(|j| j as f64 * dt).collect()).unwrap();
    let (ws, area) = static_pencil(&seq);
    let mu = pencil_values(&ws, &area);
    let lp = path_laplacian(k);
    let h: Vec<f64> = (0..k).map(|j| if j == 0 || j == k - 1 { dt / 2.0 } else { dt } * alpha * dt).collect();
    let nu = pencil_values(&lp, &h);
    let mut sums: Vec<f64> = mu.iter().flat_map(|m| nu.iter().map(move |n| m + n)).collect();
    sums.sort_by(f64::total_cmp);
    let count = 24;
    let s = spectrum(&seq, Metric::new(alpha).unwrap(), Weighting::Dec, count).unwrap();
    let top = sums[count - 1];
    for (j, (got, want)) in s.values.iter().zip(&sums).enumerate() {
        assert!((got - want).abs() <= 1e-10 * top, "lambda_{j}: {got} against {want}");
    }
    assert_eq!(s.constant, Some(0));
}

#[test]
fn pairs_are_accurate_and_m_orthonormal() {
    let seq = sphere(5, true);
    let s = spectrum(&seq, Metric::new(2.0).unwrap(), Weighting::Dec, 30).unwrap();
    let op = SpacetimeOperator::new(&seq, Metric::new(2.0).unwrap()).unwrap();
    let mass = op.mass();
    assert!(s.residuals.iter().all(|r| *r <= 1e-10), "{:?} {:?} {:?}", s.residuals, s.values, s.stats);
    for i in 0..30 {
        for j in 0..30 {
            let g: f64 = (0..mass.len()).map(|a| s.vectors[(a, i)] * mass[a] * s.vectors[(a, j)]).sum();
            let want = if i == j { 1.0 } else { 0.0 };
            assert!((g - want).abs() <= 1e-10, "<phi_{i}, phi_{j}>_M = {g}");
        }
    }
    // Against a dense solve of the same pencil.
    let w = op.stiffness().to_dense();
    let dense = pencil_values(&DMatrix::from_fn(w.nrows(), w.ncols(), |i, j| w[[i, j]]), mass);
    for (got, want) in s.values.iter().zip(&dense) {
        assert!((got - want).abs() <= 1e-10 * dense[29], "{got} against {want}");
    }
    assert!(s.values[0].abs() <= 1e-12 * s.values[29] && s.constant == Some(0));
}

/// LOBPCG gives a moving sequence's pairs as a dense solve does, `M`-orthonormal, the
/// constant first, for a sequence of two frames and of six: the method a spectrum too
/// large for one factor takes.
#[test]
fn lobpcg_agrees_with_a_dense_solve() {
    for frames in [2, 6] {
        let seq = sphere(frames, true);
        let metric = Metric::new(2.0).unwrap();
        let count = 12;
        let s =
            spectrum_by(&seq, metric, Weighting::Dec, count, EigenSolver::Lobpcg, &mut |_| ControlFlow::Continue(()))
                .unwrap();
        assert_eq!(s.stats.method, "lobpcg");
        let op = SpacetimeOperator::new(&seq, metric).unwrap();
        let mass = op.mass();
        let w = op.stiffness().to_dense();
        let dense = pencil_values(&DMatrix::from_fn(w.nrows(), w.ncols(), |i, j| w[[i, j]]), mass);
        for (got, want) in s.values.iter().zip(&dense) {
            assert!((got - want).abs() <= 1e-9 * dense[count - 1], "{frames} frames: {got} against {want}");
        }
        assert!(s.residuals.iter().all(|r| *r <= 1e-10), "{:?}", s.residuals);
        for i in 0..count {
            for j in 0..count {
                let g: f64 = (0..mass.len()).map(|a| s.vectors[(a, i)] * mass[a] * s.vectors[(a, j)]).sum();
                assert!((g - f64::from(u8::from(i == j))).abs() <= 1e-10, "<phi_{i}, phi_{j}>_M = {g}");
            }
        }
        assert_eq!(s.constant, Some(0));
    }
}

/// `seq` scaled by `2^e` in space and in time.
fn scaled_with_its_times(seq: &Sequence, e: i32) -> Sequence {
    let times = seq.times().iter().map(|t| t * 2f64.powi(e)).collect();
    seq.scaled_by_power_of_two(e).with_times(times).unwrap()
}

/// LOBPCG too at the ends of the range: the sequence scaled by `2^±300` with its times
/// has the eigenvalues times `2^-2e` and the vectors times `2^(-3e/2)`, to `1e-12`
/// (LOBPCG solves the pencil as it is, unscaled: no threshold of it may be absolute).
#[test]
fn lobpcg_is_covariant_under_scaling_to_the_ends_of_the_range() {
    let seq = sphere(4, true);
    let scaled = |e: i32| scaled_with_its_times(&seq, e);
    let metric = Metric::new(1.5).unwrap();
    let by = |s: &Sequence| {
        spectrum_by(s, metric, Weighting::Dec, 6, EigenSolver::Lobpcg, &mut |_| ControlFlow::Continue(()))
    };
    let reference = by(&seq).unwrap();
    for e in [-300, 300] {
        let s = by(&scaled(e)).unwrap_or_else(|err| panic!("2^{e}: {err}"));
        assert_eq!(s.constant, reference.constant);
        for j in (0..6).filter(|&j| Some(j) != s.constant) {
            let want = reference.values[j] * 2f64.powi(-2 * e);
            assert!((s.values[j] - want).abs() <= 1e-12 * want, "2^{e}: lambda_{j} {} against {want}", s.values[j]);
            let dot: f64 = (0..s.vectors.nrows()).map(|a| s.vectors[(a, j)] * reference.vectors[(a, j)]).sum();
            let norms: f64 = (0..s.vectors.nrows()).map(|a| reference.vectors[(a, j)].powi(2)).sum();
            // The same vector up to sign, scaled.
            assert!(
                (dot.abs() / norms - 2f64.powi(-3 * e / 2)).abs() <= 1e-9 * 2f64.powi(-3 * e / 2),
                "2^{e}: phi_{j}"
            );
        }
    }
}

/// The spectrum is covariant under scaling: the sequence scaled by `2^e` with the
/// times, its metric the same, has the eigenvalues times `2^-2e` and the eigenvectors
/// times `2^(-3e/2)` (the vertex volumes grow as the cube), bit for bit, to coordinates
/// near 1e90 and 1e-90. Before the pencil was scaled into range, the eigensolver failed
/// at both ends.
#[test]
fn the_spectrum_is_covariant_under_scaling_to_the_ends_of_the_range() {
    let seq = sphere(4, true);
    let scaled = |e: i32| scaled_with_its_times(&seq, e);
    let metric = Metric::new(1.5).unwrap();
    let reference = spectrum(&seq, metric, Weighting::Dec, 6).unwrap();
    for e in [-300, 300] {
        let s = spectrum(&scaled(e), metric, Weighting::Dec, 6).unwrap_or_else(|err| panic!("2^{e}: {err}"));
        assert_eq!(s.constant, reference.constant);
        for j in (0..6).filter(|&j| Some(j) != s.constant) {
            assert_eq!(s.values[j].to_bits(), (reference.values[j] * 2f64.powi(-2 * e)).to_bits(), "2^{e}: lambda_{j}");
            for a in 0..s.vectors.nrows() {
                let want = reference.vectors[(a, j)] * 2f64.powi(-3 * e / 2);
                assert_eq!(s.vectors[(a, j)].to_bits(), want.to_bits(), "2^{e}: phi_{j}[{a}]");
            }
        }
    }
}

#[test]
fn eigenvalues_move_continuously_with_alpha() {
    let seq = sphere(4, true);
    let a = spectrum(&seq, Metric::new(1.0).unwrap(), Weighting::Dec, 12).unwrap();
    let b = spectrum(&seq, Metric::new(1.0 + 1e-6).unwrap(), Weighting::Dec, 12).unwrap();
    for (x, y) in a.values.iter().zip(&b.values).skip(1) {
        assert!((x - y).abs() <= 1e-5 * x.abs(), "{x} against {y}");
    }
}

#[test]
fn the_heat_kernel_signature_is_its_definition() {
    let seq = sphere(4, true);
    let metric = Metric::new(1.5).unwrap();
    let s = spectrum(&seq, metric, Weighting::Dec, 20).unwrap();
    let hks = heat_kernel_signature(&s, &[0.1, 1.0]).unwrap();
    // Dense: eigenvectors of M^-1/2 W M^-1/2, phi = M^-1/2 z.
    let op = SpacetimeOperator::new(&seq, metric).unwrap();
    let (w, mass) = (op.stiffness().to_dense(), op.mass());
    let n = mass.len();
    let sym = DMatrix::from_fn(n, n, |i, j| w[[i, j]] / (mass[i] * mass[j]).sqrt());
    let e = sym.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]));
    for (ti, t) in [0.1, 1.0].iter().enumerate() {
        for a in 0..n {
            let want: f64 = order[..20]
                .iter()
                .map(|&c| (-e.eigenvalues[c].max(0.0) * t).exp() * e.eigenvectors[(a, c)].powi(2) / mass[a])
                .sum();
            assert!(
                (hks[ti][a] - want).abs() <= 1e-9 * want.abs().max(1e-12),
                "t {t}, row {a}: {} against {want}",
                hks[ti][a]
            );
        }
    }
    assert!(heat_kernel_signature(&s, &[0.0]).is_err());
    // A time given twice would be two equal columns: likely a typo for another.
    let e = heat_kernel_signature(&s, &[0.1, 1.0, 0.1]).unwrap_err().to_string();
    assert!(e.contains("hks") && e.contains("times 0 and 2 are both 0.1"), "{e}");
}

#[test]
fn on_a_still_sequence_the_heat_kernel_signature_is_the_static_one_times_the_paths() {
    // phi = u (x) v, lambda = mu + nu: HKS(x_k, t) = HKS_s(x, t) P(k, t), with
    // HKS_s = sum exp(-mu t) v^2 (v A-orthonormal) and P = sum exp(-nu t) u_k^2
    // (u orthonormal in sqrt(alpha) H, so that phi is M-orthonormal). Every pair but the
    // top one is computed; at these times its weight exp(-lambda_max t) is negligible.
    let (k, dt, alpha) = (3usize, 0.7, 2.5);
    let (s, p) = fixtures::icosphere(0).into_parts();
    let frame: Vec<Vector3<f64>> = p.iter().enumerate().map(|(i, x)| x * (1.0 + 0.05 * (i % 3) as f64)).collect();
    let seq = Sequence::new(s, vec![frame; k]).unwrap().with_times((0..k).map(|j| j as f64 * dt).collect()).unwrap();
    let n = seq.n_vertices() * k;
    let spec = spectrum(&seq, Metric::new(alpha).unwrap(), Weighting::Dec, n - 1).unwrap();
    let lambda_max = spec.values[n - 2] * 2.0;
    let times = [60.0 / lambda_max, 100.0 / lambda_max];
    let hks = heat_kernel_signature(&spec, &times).unwrap();
    // The frame's pencil (W_s, A) and the path's (L_path, alpha dt H), densely.
    let (ws, area) = static_pencil(&seq);
    let v = area.len();
    let generalised = |a: &DMatrix<f64>, b: &[f64]| {
        let m = b.len();
        let e = DMatrix::from_fn(m, m, |i, j| a[(i, j)] / (b[i] * b[j]).sqrt()).symmetric_eigen();
        // Vectors b-orthonormal: z / sqrt(b).
        let vectors = DMatrix::from_fn(m, m, |i, j| e.eigenvectors[(i, j)] / b[i].sqrt());
        (e.eigenvalues, vectors)
    };
    let (mu, vs) = generalised(&ws, &area);
    let lp = path_laplacian(k);
    let h: Vec<f64> = (0..k).map(|j| if j == 0 || j == k - 1 { dt / 2.0 } else { dt }).collect();
    let path_mass: Vec<f64> = h.iter().map(|x| x * alpha * dt).collect();
    let (nu, us) = generalised(&lp, &path_mass);
    for (ti, &t) in times.iter().enumerate() {
        for f in 0..k {
            // u orthonormal in sqrt(alpha) H: the path_mass-orthonormal u times sqrt(alpha dt / sqrt(alpha)).
            let path: f64 =
                (0..k).map(|j| (-nu[j].max(0.0) * t).exp() * us[(f, j)].powi(2) * alpha * dt / alpha.sqrt()).sum();
            for i in 0..v {
                let stat: f64 = (0..v).map(|c| (-mu[c].max(0.0) * t).exp() * vs[(i, c)].powi(2)).sum();
                let got = hks[ti][f * v + i];
                assert!(
                    (got - stat * path).abs() <= 1e-9 * got.abs(),
                    "t {t}, frame {f}, vertex {i}: {got} against {}",
                    stat * path
                );
            }
        }
    }
}

/// Far from the natural alpha a still sequence's lowest eigenvalues are the Kronecker
/// sum's `mu_j + nu_0 = mu_j` (alpha small: the temporal `nu_1` is far above) or
/// `mu_0 + nu_i = nu_i` (alpha large), but the operator's rounding, `eps` times its
/// largest `W_ii / M_ii`, outgrows them: at 1e-16 and 1e16 times the natural alpha the
/// solver returned rounding as converged pairs (1.24 .. 2.98 for `mu_0 .. mu_5 = 0 ..
/// 1.67` on the bar). Such a spectrum is refused, naming it; at 1e-6 and 1e6 times it is
/// the Kronecker sum's.
#[test]
fn a_spectrum_double_precision_cannot_resolve_is_refused() {
    let (k, count) = (4usize, 6);
    let seq = sphere(k, false);
    let (ws, area) = static_pencil(&seq);
    let mu = pencil_values(&ws, &area);
    let natural = Metric::relative(1.0, &seq).unwrap().alpha();
    let nu = |alpha: f64| {
        let h: Vec<f64> = (0..k).map(|j| if j == 0 || j == k - 1 { 0.5 } else { 1.0 } * alpha).collect();
        pencil_values(&path_laplacian(k), &h)
    };
    for relative in [1e-6, 1e6] {
        let alpha = natural * relative;
        let nu = nu(alpha);
        let mut sums: Vec<f64> = mu.iter().flat_map(|m| nu.iter().map(move |n| m + n)).collect();
        sums.sort_by(f64::total_cmp);
        let s = spectrum(&seq, Metric::new(alpha).unwrap(), Weighting::Dec, count).unwrap();
        for (j, (got, want)) in s.values.iter().zip(&sums).enumerate().skip(1) {
            assert!((got - want).abs() <= 1e-6 * want, "{relative:e}: lambda_{j}: {got} against {want}");
        }
    }
    for relative in [1e-16, 1e16] {
        let err = spectrum(&seq, Metric::new(natural * relative).unwrap(), Weighting::Dec, count).unwrap_err();
        let SpectrumError::Unresolved { unresolved, count: 6, floor, scale, .. } = &err else { panic!("{err}") };
        assert!(*unresolved >= 2 && *floor == 1024.0 * f64::EPSILON * scale, "{relative:e}: {err}");
        assert!(err.to_string().contains("choose an alpha nearer it (--alpha-relative 1 gives it)"), "{err}");
    }
    // Where the solver does not converge there, the error says the alpha is the cause,
    // not its generic advice (fewer pairs or a larger Krylov basis).
    let bar = fixtures::bar(3);
    let natural = Metric::relative(1.0, &bar).unwrap().alpha();
    let err = spectrum(&bar, Metric::new(natural * 1e-13).unwrap(), Weighting::Dec, count).unwrap_err();
    assert!(matches!(err, SpectrumError::AlphaOutOfScale { restarts: 200, .. }), "{err}");
    let e = err.to_string();
    assert!(e.contains("is 1e-13 times this sequence's natural alpha") && !e.contains("Krylov"), "{e}");
}

/// A sequence of two separate meshes has a null vector on each (two eigenvalues 0, the
/// second below the resolution like any 0): it is not refused, and its spectrum is the
/// dense pencil's.
#[test]
fn a_sequence_of_two_components_keeps_both_null_vectors() {
    let one = sphere(3, true);
    let (s, _) = fixtures::icosphere(1).into_parts();
    let v = s.n_vertices();
    let faces: Vec<[usize; 3]> = s
        .faces()
        .iter()
        .chain(s.faces())
        .enumerate()
        .map(|(f, t)| {
            let shift = if f < s.faces().len() { 0 } else { v };
            [t[0] + shift, t[1] + shift, t[2] + shift]
        })
        .collect();
    let two = spacetime_geometry::topology::SurfaceTopology::new(2 * v, faces).unwrap();
    let frames = (0..3)
        .map(|k| {
            let x = one.frame(k);
            x.iter().copied().chain(x.iter().map(|p| p * 0.5 + Vector3::new(3.0, 0.0, 0.0))).collect()
        })
        .collect();
    let seq = Sequence::new(two, frames).unwrap();
    let op = SpacetimeOperator::new(&seq, Metric::new(1.0).unwrap()).unwrap();
    let w = DMatrix::from_fn(op.stiffness().rows(), op.stiffness().cols(), |i, j| {
        *op.stiffness().get(i, j).unwrap_or(&0.0)
    });
    let want = pencil_values(&w, op.mass());
    let got = spectrum(&seq, Metric::new(1.0).unwrap(), Weighting::Dec, 8).unwrap();
    assert!(got.values[1].abs() < 1e-12 && got.values[2] > 1e-3, "{:?}", got.values);
    for (j, (g, x)) in got.values.iter().zip(&want).enumerate() {
        assert!((g - x).abs() <= 1e-9 * want[7], "lambda_{j}: {g} against {x}");
    }
}
