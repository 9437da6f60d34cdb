//! The operator's properties of docs/conventions.md, each checked against an independent computation
//! (explicit `d0^T *1 d0`, closed-form static operators, dense spectra, cotangent
//! weights), over random meshes (closed and with boundary), random smooth motions,
//! random non-uniform times and alpha from 1e-6 to 1e6.
#![allow(clippy::needless_range_loop)] // index loops mirror the matrix formulas

use nalgebra::{DMatrix, Matrix3, Rotation3, Vector3};
use proptest::prelude::*;
use spacetime_dec::{SpacetimeOperator, Weighting};
use spacetime_geometry::{fixtures, Metric, Sequence};
use spacetime_topology::SurfaceTopology;
use sprs::CsMat;

/// A random irregular mesh: a jittered icosphere (closed) or open cylinder (boundary).
fn mesh(closed: bool, seed: u64) -> (SurfaceTopology, Vec<Vector3<f64>>) {
    let m = if closed { fixtures::icosphere(1) } else { fixtures::cylinder(7, 5, 1.0, 1.5) };
    let (s, p) = m.into_parts();
    (s, fixtures::jittered(&p, 0.08, seed))
}

/// `K` frames: a smooth non-rigid wave plus a rotation growing with time.
fn moving(s: &SurfaceTopology, p: &[Vector3<f64>], times: &[f64], amp: f64, axis: Vector3<f64>) -> Sequence {
    let frames = times
        .iter()
        .map(|&t| {
            let rot = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), 0.3 * t);
            p.iter()
                .map(|x| rot * (x + amp * (t * 1.3).sin() * Vector3::new(x.y.sin(), x.z.cos(), (2.0 * x.x).sin())))
                .collect()
        })
        .collect();
    Sequence::new(s.clone(), frames).unwrap().with_times(times.to_vec()).unwrap()
}

fn times_strategy() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(0.3..2.0f64, 1..4).prop_map(|dts| {
        let mut t = vec![0.0];
        for d in dts {
            t.push(t.last().unwrap() + d);
        }
        t
    })
}

prop_compose! {
    fn sequence()(closed in any::<bool>(), seed in any::<u64>(), times in times_strategy(),
                  amp in 0.0..0.2f64, ax in -1.0..1.0f64, log_alpha in -6.0..6.0f64)
                 -> (Sequence, f64) {
        let (s, p) = mesh(closed, seed);
        (moving(&s, &p, &times, amp, Vector3::new(ax, 1.0, 0.3)), 10f64.powf(log_alpha))
    }
}

fn dense(m: &CsMat<f64>) -> DMatrix<f64> {
    let mut d = DMatrix::zeros(m.rows(), m.cols());
    for (v, (r, c)) in m.iter() {
        d[(r, c)] = *v;
    }
    d
}

fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0, |a: f64, x| a.max(x.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: if std::env::var_os("SPACETIME_DEEP").is_some() { 384 } else { 48 }, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn stiffness_is_d0t_star1_d0_symmetric_psd_with_exact_nnz((seq, alpha) in sequence()) {
        let op = SpacetimeOperator::new(&seq, Metric::new(alpha).unwrap()).unwrap();
        let w = op.stiffness();
        let (k, v, e) = (seq.n_frames(), seq.n_vertices(), seq.surface().n_edges());
        prop_assert_eq!(w.nnz(), k * (v + 2 * e) + 2 * v * (k - 1));
        // Independent assembly: the product d0^T *1 d0 by sprs.
        let d0 = seq.complex().d0();
        let star1 = op.star1();
        let s1 = CsMat::new((star1.len(), star1.len()), (0..=star1.len()).collect(), (0..star1.len()).collect(), star1.clone());
        let d0t = d0.transpose_view().to_csr();
        let prod = &(&d0t * &s1) * &d0;
        let (wd, pd) = (dense(w), dense(&prod));
        let scale = max_abs(&wd);
        prop_assert!(max_abs(&(&wd - &pd)) <= 1e-13 * scale, "W != d0^T *1 d0");
        prop_assert_eq!(&wd, &wd.transpose());
        for r in 0..wd.nrows() {
            prop_assert!(wd.row(r).sum().abs() <= 1e-13 * scale);
        }
        let eig = wd.clone().symmetric_eigen().eigenvalues;
        prop_assert!(eig.min() >= -1e-12 * scale, "negative eigenvalue {}", eig.min());
        // Laplacians: Delta symmetric with null vector M^1/2 1; zero-row-sum rows; Delta_u 1 = 0.
        let l = dense(&op.laplacian().unwrap());
        let sqrt_m = nalgebra::DVector::from_iterator(k * v, op.mass().iter().map(|m| m.sqrt()));
        let ls = max_abs(&l);
        prop_assert!((&l * &sqrt_m).amax() <= 1e-12 * ls * sqrt_m.amax());
        let z = dense(&op.laplacian_zero_row_sum().unwrap());
        for r in 0..z.nrows() {
            prop_assert!(z.row(r).sum().abs() <= 1e-12 * ls);
            for c in 0..z.ncols() {
                if r != c { prop_assert_eq!(z[(r, c)], l[(r, c)]); }
            }
        }
        let du = op.laplacian_unsymmetrised().unwrap().apply(&vec![1.0; k * v]);
        prop_assert!(du.iter().all(|x| x.abs() <= 1e-11 * ls));
    }

    #[test]
    fn static_sequence_identity(closed in any::<bool>(), seed in any::<u64>(), times in times_strategy(), log_alpha in -6.0..6.0f64) {
        let alpha = 10f64.powf(log_alpha);
        let (s, p) = mesh(closed, seed);
        let seq = Sequence::new(s.clone(), vec![p.clone(); times.len()]).unwrap().with_times(times.clone()).unwrap();
        let op = SpacetimeOperator::new(&seq, Metric::new(alpha).unwrap()).unwrap();
        let w = dense(op.stiffness());
        let (k, v) = (times.len(), p.len());
        // Independent spatial quantities: barycentric dual lengths and areas.
        let mut ws = DMatrix::<f64>::zeros(v, v);
        let mut area = vec![0.0; v];
        for t in s.faces() {
            let c = (p[t[0]] + p[t[1]] + p[t[2]]) / 3.0;
            let a = (p[t[1]] - p[t[0]]).cross(&(p[t[2]] - p[t[0]])).norm() / 2.0;
            for q in 0..3 {
                let (i, j) = (t[(q + 1) % 3], t[(q + 2) % 3]);
                let wij = (c - (p[i] + p[j]) / 2.0).norm() / (p[i] - p[j]).norm();
                ws[(i, j)] -= wij; ws[(j, i)] -= wij; ws[(i, i)] += wij; ws[(j, j)] += wij;
                area[t[q]] += a / 3.0;
            }
        }
        let sa = alpha.sqrt();
        let dt = |k: usize| times[k + 1] - times[k];
        let h = |kk: usize| (if kk > 0 { dt(kk - 1) } else { 0.0 } + if kk + 1 < k { dt(kk) } else { 0.0 }) / 2.0;
        let mut want = DMatrix::<f64>::zeros(k * v, k * v);
        for kk in 0..k {
            let block = want.view((kk * v, kk * v), (v, v)) + &ws * (sa * h(kk));
            want.view_mut((kk * v, kk * v), (v, v)).copy_from(&block);
            for i in 0..v {
                if kk + 1 < k {
                    let t = area[i] / (sa * dt(kk));
                    want[(kk * v + i, (kk + 1) * v + i)] -= t; want[((kk + 1) * v + i, kk * v + i)] -= t;
                    want[(kk * v + i, kk * v + i)] += t; want[((kk + 1) * v + i, (kk + 1) * v + i)] += t;
                }
                let m = op.mass()[kk * v + i];
                prop_assert!((m - sa * h(kk) * area[i]).abs() <= 1e-13 * m);
            }
        }
        for r in 0..k * v {
            let scale = want[(r, r)].abs();
            for c in 0..k * v {
                prop_assert!((w[(r, c)] - want[(r, c)]).abs() <= 1e-13 * scale, "({r}, {c}): {} vs {}", w[(r, c)], want[(r, c)]);
            }
        }
    }

    #[test]
    fn rigid_motion_and_scaling((seq, alpha) in sequence(), angle in 0.0..6.0f64, shift in -5.0..5.0f64, log_s in -2.0..2.0f64) {
        let op = SpacetimeOperator::new(&seq, Metric::new(alpha).unwrap()).unwrap();
        let rot = Rotation3::from_axis_angle(&Vector3::y_axis(), angle);
        let mut moved = seq.clone();
        moved.set_positions(seq.positions().iter().map(|x| rot * x + Vector3::new(shift, -shift, 0.5)).collect()).unwrap();
        let op2 = SpacetimeOperator::new(&moved, Metric::new(alpha).unwrap()).unwrap();
        let (a, b) = (dense(op.stiffness()), dense(op2.stiffness()));
        prop_assert!(max_abs(&(&a - &b)) <= 1e-12 * max_abs(&a));
        for (x, y) in op.mass().iter().zip(op2.mass()) { prop_assert!((x - y).abs() <= 1e-12 * x); }
        // Scale space by s and alpha by s^2: W by s, *0 by s^3, Delta by 1/s^2.
        let s = 10f64.powf(log_s);
        let mut scaled = seq.clone();
        scaled.set_positions(seq.positions().iter().map(|x| x * s).collect()).unwrap();
        let op3 = SpacetimeOperator::new(&scaled, Metric::new(alpha * s * s).unwrap()).unwrap();
        let c = dense(op3.stiffness());
        prop_assert!(max_abs(&(&c - &a * s)) <= 1e-12 * max_abs(&a) * s);
        for (x, y) in op.mass().iter().zip(op3.mass()) { prop_assert!((x * s.powi(3) - y).abs() <= 1e-12 * y); }
        let (l, l3) = (dense(&op.laplacian().unwrap()), dense(&op3.laplacian().unwrap()));
        prop_assert!(max_abs(&(&l3 * (s * s) - &l)) <= 1e-11 * max_abs(&l));
    }

    #[test]
    fn refill_equals_a_fresh_build((seq, alpha) in sequence(), log_alpha2 in -6.0..6.0f64) {
        let alpha2 = 10f64.powf(log_alpha2);
        let mut op = SpacetimeOperator::new(&seq, Metric::new(alpha).unwrap()).unwrap();
        op.update(&seq, Metric::new(alpha2).unwrap()).unwrap();
        let fresh = SpacetimeOperator::new(&seq, Metric::new(alpha2).unwrap()).unwrap();
        prop_assert_eq!(op.stiffness().data(), fresh.stiffness().data());
        prop_assert_eq!(op.mass(), fresh.mass());
    }
}

#[test]
fn uniform_time_steps_give_the_kronecker_sum_spectrum() {
    let (s, p) = mesh(true, 7);
    let (k, v, dt, alpha) = (4, p.len(), 0.7, 2.5);
    let times: Vec<f64> = (0..k).map(|i| i as f64 * dt).collect();
    let seq = Sequence::new(s.clone(), vec![p.clone(); k]).unwrap().with_times(times).unwrap();
    let op = SpacetimeOperator::new(&seq, Metric::new(alpha).unwrap()).unwrap();
    let mut got: Vec<f64> = dense(&op.laplacian().unwrap()).symmetric_eigen().eigenvalues.iter().copied().collect();
    // Spatial Laplacian A^-1/2 W_s A^-1/2 from frame 0's operator block (static: exact).
    let blocks = op.blocks().unwrap();
    let h0 = dt / 2.0;
    let ws = dense(&blocks.diagonal_block(0));
    let t0: Vec<f64> = (0..v).map(|i| -blocks.off_diagonal_entry(0, i)).collect();
    let area: Vec<f64> = (0..v).map(|i| op.mass()[i] / (alpha.sqrt() * h0)).collect();
    let mut ls = DMatrix::<f64>::zeros(v, v);
    for i in 0..v {
        for j in 0..v {
            let sp = ws[(i, j)] - if i == j { t0[i] } else { 0.0 };
            ls[(i, j)] = sp / (alpha.sqrt() * h0) / (area[i] * area[j]).sqrt();
        }
    }
    // Temporal: H^-1/2 P H^-1/2 / alpha, P the path Laplacian with weights 1/dt.
    let h: Vec<f64> = (0..k).map(|i| if i == 0 || i == k - 1 { dt / 2.0 } else { dt }).collect();
    let mut lt = DMatrix::<f64>::zeros(k, k);
    for i in 0..k - 1 {
        let w = 1.0 / dt / alpha;
        lt[(i, i)] += w / h[i];
        lt[(i + 1, i + 1)] += w / h[i + 1];
        lt[(i, i + 1)] -= w / (h[i] * h[i + 1]).sqrt();
        lt[(i + 1, i)] -= w / (h[i] * h[i + 1]).sqrt();
    }
    let (es, et) = (ls.symmetric_eigen().eigenvalues, lt.symmetric_eigen().eigenvalues);
    let mut want: Vec<f64> = es.iter().flat_map(|a: &f64| et.iter().map(move |b: &f64| a + b)).collect();
    got.sort_by(f64::total_cmp);
    want.sort_by(f64::total_cmp);
    let top = want[want.len() - 1];
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() <= 1e-10 * top, "{g} vs {w}");
    }
}

#[test]
fn large_alpha_decouples_frames_like_one_over_alpha() {
    let (s, p) = mesh(false, 3);
    let seq = moving(&s, &p, &[0.0, 1.0, 2.5], 0.1, Vector3::new(0.2, 1.0, 0.0));
    let parts = |alpha: f64| {
        let op = SpacetimeOperator::new(&seq, Metric::new(alpha).unwrap()).unwrap();
        let l = op.laplacian().unwrap();
        let b = spacetime_dec::BlockView::new(&l, op.pattern()).unwrap();
        let d: f64 = (0..p.len()).map(|i| b.off_diagonal_entry(0, i).abs()).fold(0.0, f64::max);
        (d, dense(&b.diagonal_block(1)))
    };
    let (d1, l1) = parts(1e6);
    let (d2, l2) = parts(1e7);
    let (_, l3) = parts(1e8);
    // D^(k) * alpha converges: off-diagonal blocks vanish like 1/alpha.
    assert!((d1 * 1e6 / (d2 * 1e7) - 1.0).abs() < 1e-4, "{d1} {d2}");
    // Diagonal blocks converge, their increments shrinking tenfold per decade.
    let (a, b) = (max_abs(&(&l1 - &l2)), max_abs(&(&l2 - &l3)));
    assert!(b < 0.2 * a && a < 1e-4 * max_abs(&l1), "{a} {b}");
}

#[test]
fn small_alpha_and_small_motion_make_time_dominate() {
    let (s, p) = mesh(true, 11);
    for delta in [1e-3, 1e-4] {
        // Every vertex moves by about delta per frame: a small translation plus a wave.
        let frames: Vec<Vec<Vector3<f64>>> = (0..3)
            .map(|k| p.iter().map(|x| x + Vector3::new(1.0, 0.5 * x.y.sin(), 0.3) * (delta * k as f64)).collect())
            .collect();
        let seq = Sequence::new(s.clone(), frames.clone()).unwrap();
        let op = SpacetimeOperator::new(&seq, Metric::new(1e-14).unwrap()).unwrap();
        let l = op.laplacian().unwrap();
        let b = spacetime_dec::BlockView::new(&l, op.pattern()).unwrap();
        let l1 = dense(&b.diagonal_block(1));
        let max_spatial = (0..p.len())
            .flat_map(|i| (0..p.len()).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| l1[(i, j)].abs())
            .fold(0.0, f64::max);
        for i in 0..p.len() {
            let d = (frames[1][i] - frames[0][i]).norm();
            let dii = b.off_diagonal_entry(0, i).abs();
            // Like 1 / |x^{k+1} - x^k|^2 ...
            assert!((0.3..3.0).contains(&(dii * d * d)), "D_ii |d|^2 = {}", dii * d * d);
            // ... and dominating the spatial coefficients.
            assert!(dii > 1e4 * max_spatial, "{dii} vs {max_spatial}");
        }
    }
}

#[test]
fn equilateral_lattice_gives_cotangent_weights() {
    // A flat patch of equilateral triangles, static, 3 frames.
    let (n, m) = (5, 4);
    let id = |i: usize, j: usize| i * (m + 1) + j;
    let mut p = Vec::new();
    for i in 0..=n {
        for j in 0..=m {
            p.push(Vector3::new(j as f64 + 0.5 * i as f64, i as f64 * 3f64.sqrt() / 2.0, 0.0));
        }
    }
    let mut f = Vec::new();
    for i in 0..n {
        for j in 0..m {
            f.push([id(i, j), id(i, j + 1), id(i + 1, j)]);
            f.push([id(i, j + 1), id(i + 1, j + 1), id(i + 1, j)]);
        }
    }
    let s = SurfaceTopology::new(p.len(), f.clone()).unwrap();
    let alpha = 3.0;
    let seq = Sequence::new(s, vec![p.clone(); 3]).unwrap();
    let op = SpacetimeOperator::new(&seq, Metric::new(alpha).unwrap()).unwrap();
    let ws = dense(&op.blocks().unwrap().diagonal_block(1));
    // Cotangent weights, computed from angles: w_ij = sum over faces of cot(opposite) / 2.
    let mut cot = DMatrix::<f64>::zeros(p.len(), p.len());
    for t in &f {
        for q in 0..3 {
            let (o, i, j) = (t[q], t[(q + 1) % 3], t[(q + 2) % 3]);
            let (a, b) = (p[i] - p[o], p[j] - p[o]);
            let w = a.dot(&b) / a.cross(&b).norm() / 2.0;
            cot[(i, j)] -= w;
            cot[(j, i)] -= w;
        }
    }
    let scale = alpha.sqrt() * 1.0; // h_1 = 1 for unit steps
    for i in 0..p.len() {
        for j in 0..p.len() {
            if i != j {
                assert!((ws[(i, j)] / scale - cot[(i, j)]).abs() < 1e-14, "({i},{j})");
            }
        }
    }
    let _ = Matrix3::<f64>::identity();
}

#[test]
fn same_bits_on_one_and_two_threads() {
    let seq = fixtures::wobbling_sphere(6);
    let build = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| SpacetimeOperator::new(&seq, Metric::new(0.7).unwrap()).unwrap().stiffness().data().to_vec())
    };
    assert_eq!(build(1), build(2));
}

#[test]
fn degenerate_inputs_are_named_errors() {
    let bar = fixtures::bar(3);
    let mut frames: Vec<Vec<Vector3<f64>>> = (0..3).map(|k| bar.frame(k).to_vec()).collect();
    frames[2][1] = frames[2][0]; // edge (0, 1) collapses in frame 2
    let seq = Sequence::new(bar.surface().clone(), frames).unwrap();
    let e = SpacetimeOperator::new(&seq, Metric::new(1.0).unwrap()).unwrap_err().to_string();
    assert!(e.contains("frame 2") && e.contains("(vertices 0, 1)") && e.contains("zero length"), "{e}");
    let one = Sequence::new(bar.surface().clone(), vec![bar.frame(0).to_vec()]).unwrap();
    assert!(SpacetimeOperator::new(&one, Metric::new(1.0).unwrap()).is_err());
    assert!(
        Metric::new(0.0).is_err()
            && Metric::new(f64::NAN).is_err()
            && Metric::new(-1.0).is_err()
            && Metric::new(f64::INFINITY).is_err()
    );
    // A vertex no face uses: stiffness and mass defined (zero rows), Laplacians refused.
    let (s, mut p) = fixtures::icosphere(1).into_parts();
    p.push(Vector3::new(5.0, 5.0, 5.0));
    let s2 = SurfaceTopology::new(p.len(), s.faces().to_vec()).unwrap();
    let seq = Sequence::new(s2, vec![p.clone(), p]).unwrap();
    let op = SpacetimeOperator::new(&seq, Metric::new(1.0).unwrap()).unwrap();
    assert_eq!(op.mass()[42], 0.0);
    let e = op.laplacian().unwrap_err().to_string();
    assert!(e.contains("[42]") && e.contains("no face"), "{e}");
}

#[test]
fn comparison_weightings() {
    let seq = fixtures::bending_bar(6);
    let alpha = 4.0;
    let u = SpacetimeOperator::with_weighting(&seq, Metric::new(alpha).unwrap(), Weighting::Uniform).unwrap();
    let b = u.blocks().unwrap();
    assert_eq!(b.off_diagonal_entry(2, 5), -1.0 / alpha);
    let (cols, vals) = b.diagonal_block_row(1, 5);
    for (c, x) in cols.zip(vals) {
        if c != 5 {
            assert_eq!(*x, -1.0);
        }
    }
    let beta = 0.8;
    let g = SpacetimeOperator::with_weighting(&seq, Metric::new(alpha).unwrap(), Weighting::GaussianTemporal { beta })
        .unwrap();
    let (k, v, e, r) = (6usize, 172usize, 510usize, 3usize); // r = ceil(3 * 0.8)
    let temporal: usize = (1..=r).map(|d| 2 * v * (k - d)).sum();
    assert_eq!(g.stiffness().nnz(), k * (v + 2 * e) + temporal);
    let w = g.stiffness();
    assert!((w.get(5, 2 * v + 5).unwrap() + (-4.0 / (2.0 * beta * beta)).exp() / alpha).abs() < 1e-16);
    assert!(g.blocks().is_none(), "banded, not block tridiagonal");
}
