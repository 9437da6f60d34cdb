//! The methods the 3D+t step is measured against: the static implicit step on each
//! frame alone, and a Gaussian filter of every vertex's path.

use crate::SmoothError;
use rayon::prelude::*;
use spacetime_blocktri::faer::sparse::{SparseColMat, Triplet};
use spacetime_blocktri::faer::Mat;
use spacetime_blocktri::{DirectSolver, Factorisation, Ordering, Solver};
use spacetime_geometry::{unit_scale_exponent, Compact, Sequence, Vector3};
use spacetime_topology::SurfaceTopology;

/// A frame's barycentric-dual stiffness and areas (docs/operator.md, the static
/// identity): `W_s` with `w_ij = sum over faces f of ij of |c_f - m_ij| / |x_i - x_j|`
/// (off-diagonal `-w_ij`, rows summing to zero), as `(i, j, w_ij)` for each edge, and
/// `A_i`, a third of the area of the faces around `i`.
pub fn static_barycentric(surface: &SurfaceTopology, x: &[Vector3<f64>]) -> (Vec<(usize, usize, f64)>, Vec<f64>) {
    let mut w = vec![0.0; surface.n_edges()];
    let mut area = vec![0.0; x.len()];
    for (f, t) in surface.faces().iter().enumerate() {
        let c = (x[t[0]] + x[t[1]] + x[t[2]]) / 3.0;
        let a = (x[t[1]] - x[t[0]]).cross(&(x[t[2]] - x[t[0]])).norm() / 2.0;
        for &i in t {
            area[i] += a / 3.0;
        }
        for &e in &surface.face_edges(f) {
            let [i, j] = surface.edges()[e];
            w[e] += (c - (x[i] + x[j]) / 2.0).norm() / (x[j] - x[i]).norm();
        }
    }
    let edges = surface.edges().iter().zip(w).map(|(&[i, j], w)| (i, j, w)).collect();
    (edges, area)
}

/// The static implicit step `(A + h W_s) x' = A x` on each frame alone (in parallel),
/// `h = strength * mean_edge^2` as in [`crate::smooth`]; vertices of no face are held.
/// Computed at unit size (a power-of-two scaling, exact), so that the squares in the
/// areas stay inside `f64`'s range across the supported coordinates.
pub fn smooth_per_frame(seq: &Sequence, strength: f64) -> Result<Sequence, SmoothError> {
    if !(strength.is_finite() && strength > 0.0) {
        return Err(SmoothError::positive("strength", strength));
    }
    let e = unit_scale_exponent(seq.max_abs_coordinate());
    if e != 0 {
        return Ok(smooth_per_frame(&seq.scaled_by_power_of_two(-e), strength)?.scaled_by_power_of_two(e));
    }
    let l = seq.mean_edge_length();
    let h = strength * l * l;
    let surface = seq.surface();
    let v = seq.n_vertices();
    let frames: Vec<Result<Vec<Vector3<f64>>, SmoothError>> = (0..seq.n_frames())
        .into_par_iter()
        .map(|k| {
            let x = seq.frame(k);
            let (edges, area) = static_barycentric(surface, x);
            let free: Vec<usize> = (0..v).filter(|&i| area[i] > 0.0).collect();
            let mut index = vec![usize::MAX; v];
            for (j, &i) in free.iter().enumerate() {
                index[i] = j;
            }
            let mut diag: Vec<f64> = free.iter().map(|&i| area[i]).collect();
            let mut t = Vec::new();
            for &(i, j, w) in &edges {
                let (a, b) = (index[i], index[j]);
                diag[a] += h * w;
                diag[b] += h * w;
                t.push(Triplet::new(a, b, -h * w));
                t.push(Triplet::new(b, a, -h * w));
            }
            t.extend(diag.iter().enumerate().map(|(j, &d)| Triplet::new(j, j, d)));
            let m = SparseColMat::try_new_from_triplets(free.len(), free.len(), &t)
                .map_err(|e| SmoothError::invalid("system", format!("{e:?}")))?;
            let solver = DirectSolver::new(&m, &Ordering::NestedDissection, Factorisation::Supernodal)?;
            let rhs = Mat::<f64>::from_fn(free.len(), 3, |j, c| area[free[j]] * x[free[j]][c]);
            let (out, _) = solver.solve_new(rhs.as_ref())?;
            let mut next = x.to_vec();
            for (j, &i) in free.iter().enumerate() {
                next[i] = Vector3::new(out[(j, 0)], out[(j, 1)], out[(j, 2)]);
            }
            Ok(next)
        })
        .collect();
    let frames = frames.into_iter().collect::<Result<Vec<_>, _>>()?;
    Ok(Sequence::new(surface.clone(), frames)?.with_times(seq.times().to_vec())?)
}

/// Every vertex's path filtered by a Gaussian of `sigma` frames, truncated at 4 sigma,
/// the ends mirrored (`reflect`: `x[-1-i] = x[i]`): scipy's `gaussian_filter1d` along
/// the frames, with its defaults.
pub fn smooth_temporal(seq: &Sequence, sigma: f64) -> Result<Sequence, SmoothError> {
    if !(sigma.is_finite() && sigma > 0.0) {
        return Err(SmoothError::positive("sigma", sigma));
    }
    let radius = (4.0 * sigma + 0.5) as i64;
    if radius > 100_000 {
        return Err(SmoothError::invalid("sigma", format!("{} frames is beyond any sequence", Compact(sigma))));
    }
    let weights: Vec<f64> = (-radius..=radius).map(|d| (-0.5 * (d as f64 / sigma).powi(2)).exp()).collect();
    let total: f64 = weights.iter().sum();
    let k = seq.n_frames() as i64;
    let reflect = |mut f: i64| {
        // Mirror about the ends until inside (the ends themselves repeated).
        let period = 2 * k;
        f = f.rem_euclid(period);
        if f >= k {
            period - 1 - f
        } else {
            f
        }
    };
    let frames: Vec<Vec<Vector3<f64>>> = (0..k)
        .into_par_iter()
        .map(|f| {
            let mut out = vec![Vector3::zeros(); seq.n_vertices()];
            for (d, w) in (-radius..=radius).zip(&weights) {
                let src = seq.frame(reflect(f + d) as usize);
                for (o, p) in out.iter_mut().zip(src) {
                    *o += p * (w / total);
                }
            }
            out
        })
        .collect();
    Ok(Sequence::new(seq.surface().clone(), frames)?.with_times(seq.times().to_vec())?)
}
