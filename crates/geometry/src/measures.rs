//! Primal and barycentric dual measures of the 3D+t complex (docs/conventions.md, "Measures").
//!
//! Slab `k` joins frames `k` and `k+1`; inside it every point moves linearly,
//! `p(b) = x^k + b (x^{k+1} - x^k)`, with constant 4D speed `l_p = sqrt(alpha dt_k^2 + |d_p|^2)`.
//! A frame-`k` dual cell takes the near half of each adjacent slab: `b in [0, 1/2]` of slab
//! `k` and `b in [1/2, 1]` of slab `k-1`, both integrated exactly.
//!
//! | measure | formula |
//! |---|---|
//! | spatial edge `ij`, frame `k` | `|x_j^k - x_i^k|` |
//! | temporal edge `(i,k)-(i,k+1)` | `l_i` |
//! | vertex dual `*v_(i,k)` | `sum_slabs sum_{f ni i} l_i int_near Area_f(b)/3 db` |
//! | spatial edge dual `*e_(ij,k)` | `sum_slabs sum_{f ni ij} l_{m_ij} int_near |c_f(b) - m_ij(b)| db` |
//! | temporal edge dual | `sum_{f ni i} Area_f(1/2) / 3` |

use crate::swept::{swept_segment_length, swept_triangle_area};
use crate::{GeometryError, Metric, Sequence};
use nalgebra::Vector3;
use rayon::prelude::*;

/// Every measure the 3D+t operator needs, by name, in global index order (frame-major).
///
/// Built once with [`Measures::new`]; [`Measures::update`] refills the same buffers for
/// new positions or a new `alpha` without reallocating.
#[derive(Debug, Clone, PartialEq)]
pub struct Measures {
    alpha: f64,
    n_vertices: usize,
    n_edges: usize,
    /// `|e|` of spatial edge `e` at frame `k`, at `k E + e`.
    pub spatial_edge_length: Vec<f64>,
    /// `l_i` of the temporal edge `(i,k)-(i,k+1)`, at `k V + i`.
    pub temporal_edge_length: Vec<f64>,
    /// `|*v|` of vertex `(i, k)`, at `k V + i`.
    pub vertex_dual_volume: Vec<f64>,
    /// `|*e|` of spatial edge `e` at frame `k`, at `k E + e`.
    pub spatial_edge_dual_area: Vec<f64>,
    /// `|*e|` of the temporal edge `(i,k)-(i,k+1)`, at `k V + i`.
    pub temporal_edge_dual_area: Vec<f64>,
}

impl Measures {
    /// Computes every measure of `seq` under `metric` (frames in parallel).
    ///
    /// Refuses a sequence of fewer than two frames, a spatial edge of zero length and a
    /// triangle of zero area in any frame (their weights would be infinite or undefined).
    pub fn new(seq: &Sequence, metric: Metric) -> Result<Self, GeometryError> {
        let (k, v, e) = (seq.n_frames(), seq.n_vertices(), seq.surface().n_edges());
        let mut m = Self {
            alpha: metric.alpha(),
            n_vertices: v,
            n_edges: e,
            spatial_edge_length: vec![0.0; k * e],
            temporal_edge_length: vec![0.0; k.saturating_sub(1) * v],
            vertex_dual_volume: vec![0.0; k * v],
            spatial_edge_dual_area: vec![0.0; k * e],
            temporal_edge_dual_area: vec![0.0; k.saturating_sub(1) * v],
        };
        m.update(seq, metric)?;
        Ok(m)
    }

    /// Recomputes every measure in place for `seq` (same topology and frame count as at
    /// construction) under `metric`.
    pub fn update(&mut self, seq: &Sequence, metric: Metric) -> Result<(), GeometryError> {
        let (k, v, e) = (seq.n_frames(), seq.n_vertices(), seq.surface().n_edges());
        if k < 2 {
            return Err(GeometryError::TooFewFrames { what: "the 3D+t measures", got: k, needed: 2 });
        }
        if v != self.n_vertices || e != self.n_edges || self.vertex_dual_volume.len() != k * v {
            return Err(GeometryError::VertexCount { frame: 0, got: k * v, expected: self.vertex_dual_volume.len() });
        }
        // Positions scaled to unit size by a power of two (exact both ways), so that no
        // intermediate square or product underflows or overflows: the measures of
        // `2^-e X` under `alpha 2^-2e` are those of `X` under `alpha`, times `2^-e` per
        // length dimension. Sequences of ordinary size are computed as they are.
        // Times are scaled the same way where alpha would leave f64's comfortable
        // range: `alpha dt^2` is all the measures see of time.
        let exponent = unit_scale_exponent(seq.max_abs_coordinate());
        check_time_steps(seq, metric, exponent)?;
        let unit_alpha = times_power_of_two(metric.alpha(), -2 * exponent);
        let time_exponent = if (2f64.powi(-200)..=2f64.powi(200)).contains(&unit_alpha) {
            0
        } else {
            (-(metric.alpha().log2() - 2.0 * exponent as f64) / 2.0).round() as i32
        };
        if exponent == 0 && time_exponent == 0 {
            return self.fill(seq, metric);
        }
        let unit_alpha = Metric::new(times_power_of_two(metric.alpha(), 2 * time_exponent - 2 * exponent))?;
        let times: Vec<f64> = seq.times().iter().map(|t| times_power_of_two(*t, -time_exponent)).collect();
        let unit_seq = seq.scaled_by_power_of_two(-exponent).with_times(times)?;
        self.fill(&unit_seq, unit_alpha)?;
        let scale = |values: &mut [f64], dimension: i32| {
            let f = 2f64.powi(dimension * exponent);
            values.par_iter_mut().for_each(|x| *x *= f);
        };
        scale(&mut self.spatial_edge_length, 1);
        scale(&mut self.temporal_edge_length, 1);
        scale(&mut self.vertex_dual_volume, 3);
        scale(&mut self.spatial_edge_dual_area, 2);
        scale(&mut self.temporal_edge_dual_area, 2);
        self.alpha = metric.alpha();
        Ok(())
    }

    /// [`Measures::update`] on positions of ordinary size.
    fn fill(&mut self, seq: &Sequence, metric: Metric) -> Result<(), GeometryError> {
        let (k, v, e) = (seq.n_frames(), seq.n_vertices(), seq.surface().n_edges());
        check_degenerate(seq)?;
        self.alpha = metric.alpha();
        // Slabs first: the temporal edge length l_i is also vertex i's 4D speed, which
        // weights its dual volume.
        let slabs = self.temporal_edge_length.par_chunks_mut(v).zip(self.temporal_edge_dual_area.par_chunks_mut(v));
        slabs.enumerate().for_each(|(s, (tl, ta))| slab_temporal_measures(seq, metric, s, tl, ta));
        // Each slab's two near halves in one pass over its faces (the face data is set
        // up once for both), then each frame adds its two halves, in a fixed order.
        // Per slab, the near-half contributions to its two frames' vertex and edge duals
        // (`V + E` values each, slab after slab): scratch, freed once the frames have
        // them (7 bytes per stiffness nonzero if kept).
        let speeds = &self.temporal_edge_length;
        let slabs = k.saturating_sub(1) * (v + e);
        let (mut lower, mut upper) = (vec![0.0; slabs], vec![0.0; slabs]);
        let halves = lower.par_chunks_mut(v + e).zip(upper.par_chunks_mut(v + e)).enumerate();
        halves.for_each(|(slab, (lo, up))| slab_near_halves(seq, metric, speeds, slab, lo, up));
        let (lower, upper) = (&lower, &upper);
        let frames = self
            .vertex_dual_volume
            .par_chunks_mut(v)
            .zip(self.spatial_edge_dual_area.par_chunks_mut(e))
            .zip(self.spatial_edge_length.par_chunks_mut(e))
            .enumerate();
        frames.for_each(|(f, ((vd, ed), el))| {
            let x = seq.frame(f);
            for (edge, &[i, j]) in seq.surface().edges().iter().enumerate() {
                el[edge] = (x[j] - x[i]).norm();
            }
            // Frame f: the lower half of slab f (if any) plus the upper half of slab f-1.
            let lo = (f + 1 < k).then(|| &lower[f * (v + e)..(f + 1) * (v + e)]);
            let up = (f > 0).then(|| &upper[(f - 1) * (v + e)..f * (v + e)]);
            let at = |h: Option<&[f64]>, idx: usize| h.map_or(0.0, |h| h[idx]);
            for (i, d) in vd.iter_mut().enumerate() {
                *d = at(lo, i) + at(up, i);
            }
            for (edge, d) in ed.iter_mut().enumerate() {
                *d = at(lo, v + edge) + at(up, v + edge);
            }
        });
        Ok(())
    }

    /// The `alpha` these measures were computed with.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// `K`, the number of frames.
    pub fn n_frames(&self) -> usize {
        self.vertex_dual_volume.len() / self.n_vertices.max(1)
    }

    /// `V`, vertices per frame.
    pub fn n_vertices(&self) -> usize {
        self.n_vertices
    }

    /// `E`, spatial edges per frame.
    pub fn n_edges(&self) -> usize {
        self.n_edges
    }

    /// The Hodge star `*1` of spatial edge `e` at frame `k`, `|*e| / |e|` (paper Eq. 20:
    /// the DEC stiffness weight), at `index = k E + e`.
    pub fn spatial_star1(&self, index: usize) -> f64 {
        self.spatial_edge_dual_area[index] / self.spatial_edge_length[index]
    }

    /// The Hodge star `*1` of the temporal edge `(i,k)-(i,k+1)`, `|*e| / l_i`, at
    /// `index = k V + i`.
    pub fn temporal_star1(&self, index: usize) -> f64 {
        self.temporal_edge_dual_area[index] / self.temporal_edge_length[index]
    }
}

/// Coordinates up to this power of two (and down to its inverse) are computed as they
/// are: products of four of them stay far inside `f64`'s range.
const UNSCALED_EXPONENT: i32 = 64;

/// The `e` with `2^-e max_abs` in `[1/2, 1)`, or 0 where `max_abs` (a largest
/// coordinate magnitude) is of ordinary size, `2^-64 ..= 2^64`: the power of two that
/// brings a sequence to unit size exactly, where it needs bringing.
pub fn unit_scale_exponent(max_abs: f64) -> i32 {
    let limit = 2f64.powi(UNSCALED_EXPONENT);
    if max_abs == 0.0 || (1.0 / limit..=limit).contains(&max_abs) {
        return 0;
    }
    max_abs.log2().floor() as i32 + 1
}

/// `x 2^n` in two exact steps, so that `2^n` itself may lie beyond `f64`'s range.
fn times_power_of_two(x: f64, n: i32) -> f64 {
    x * 2f64.powi(n / 2) * 2f64.powi(n - n / 2)
}

/// Smallest and largest `sqrt(alpha) dt / s` accepted (`s` the largest coordinate):
/// the squares of temporal lengths stay far inside `f64`'s range.
const TIME_STEP_RANGE: (f64, f64) = (1e-120, 1e120);

/// Every slab's `sqrt(alpha) dt` under `metric`, relative to the size of `seq`, within the
/// range its measures can be computed in (`1e-120 .. 1e120`, docs/file-formats.md), as
/// [`Measures::new`] checks it before any work.
pub fn check_time_steps_in_range(seq: &Sequence, metric: Metric) -> Result<(), GeometryError> {
    check_time_steps(seq, metric, unit_scale_exponent(seq.max_abs_coordinate()))
}

/// Every slab's `sqrt(alpha) dt`, relative to the sequence's size, in [`TIME_STEP_RANGE`].
fn check_time_steps(seq: &Sequence, metric: Metric, e: i32) -> Result<(), GeometryError> {
    let (lo, hi) = TIME_STEP_RANGE;
    let unit = 2f64.powi(e);
    let sqrt_alpha = metric.alpha().sqrt();
    for slab in 0..seq.n_frames() - 1 {
        let dt = seq.dt(slab);
        let relative = sqrt_alpha * dt / unit;
        if !(lo..=hi).contains(&relative) {
            let scale = seq.max_abs_coordinate();
            let scale = if scale > 0.0 { scale } else { 1.0 };
            return Err(GeometryError::TimeStepOutOfRange { slab, dt, alpha: metric.alpha(), scale, lo, hi });
        }
    }
    Ok(())
}

/// The first zero-length edge or zero-area face, in frame order.
fn check_degenerate(seq: &Sequence) -> Result<(), GeometryError> {
    let s = seq.surface();
    let per_frame: Vec<Result<(), GeometryError>> = (0..seq.n_frames())
        .into_par_iter()
        .map(|k| {
            let x = seq.frame(k);
            for (edge, &[i, j]) in s.edges().iter().enumerate() {
                if x[i] == x[j] {
                    return Err(GeometryError::DegenerateEdge { frame: k, edge, vertices: [i, j] });
                }
            }
            for (face, t) in s.faces().iter().enumerate() {
                let (u, w) = (x[t[1]] - x[t[0]], x[t[2]] - x[t[0]]);
                // Zero to working precision: |u x w| <= eps |u| |w| (sine of the angle).
                let (cross, lengths) = (u.cross(&w).norm(), u.norm() * w.norm());
                if cross <= f64::EPSILON * lengths {
                    let sine = cross / lengths;
                    return Err(GeometryError::DegenerateFace { frame: k, face, vertices: *t, sine });
                }
            }
            Ok(())
        })
        .collect();
    per_frame.into_iter().collect()
}

/// The near halves of slab `k`: `b in [0, 1/2]` (frame `k`'s) into `lower`, `b in
/// [1/2, 1]` (frame `k+1`'s) into `upper`, each `V` vertex-dual then `E` edge-dual
/// values (`speeds`: the temporal edge lengths, `l_i` of slab `k` at `k V + i`). Sums
/// run over faces in order: the same bits for any number of threads.
fn slab_near_halves(seq: &Sequence, metric: Metric, speeds: &[f64], k: usize, lower: &mut [f64], upper: &mut [f64]) {
    let s = seq.surface();
    let v = seq.n_vertices();
    let (x, y) = (seq.frame(k), seq.frame(k + 1));
    let l = &speeds[k * v..(k + 1) * v];
    let dt = seq.dt(k);
    let speed = |d: &Vector3<f64>| metric.length(dt, d.norm_squared());
    lower.fill(0.0);
    upper.fill(0.0);
    for (fi, t) in s.faces().iter().enumerate() {
        let d = [y[t[0]] - x[t[0]], y[t[1]] - x[t[1]], y[t[2]] - x[t[2]]];
        let p = [&x[t[0]], &x[t[1]], &x[t[2]]];
        let centroid = (p[0] + p[1] + p[2]) / 3.0;
        let d_centroid = (d[0] + d[1] + d[2]) / 3.0;
        let edges = s.face_edges(fi);
        for (out, (b0, b1)) in [(&mut *lower, (0.0, 0.5)), (&mut *upper, (0.5, 1.0))] {
            let area = swept_triangle_area(p, [&d[0], &d[1], &d[2]], b0, b1);
            for &i in t {
                out[i] += l[i] * area / 3.0;
            }
        }
        for c in 0..3 {
            let (a, b) = ((c + 1) % 3, (c + 2) % 3);
            let mid = (p[a] + p[b]) / 2.0;
            let d_mid = (d[a] + d[b]) / 2.0;
            let (e0, de) = (centroid - mid, d_centroid - d_mid);
            let l_mid = speed(&d_mid);
            lower[v + edges[c]] += l_mid * swept_segment_length(&e0, &de, 0.0, 0.5);
            upper[v + edges[c]] += l_mid * swept_segment_length(&e0, &de, 0.5, 1.0);
        }
    }
}

/// Temporal edge lengths and dual areas (barycentric cells of the mid-slab mesh) of slab `k`.
fn slab_temporal_measures(seq: &Sequence, metric: Metric, k: usize, tl: &mut [f64], ta: &mut [f64]) {
    let (x, y) = (seq.frame(k), seq.frame(k + 1));
    let dt = seq.dt(k);
    for i in 0..tl.len() {
        tl[i] = metric.length(dt, (y[i] - x[i]).norm_squared());
    }
    ta.fill(0.0);
    for t in seq.surface().faces() {
        let mid = |i: usize| (x[i] + y[i]) / 2.0;
        let (p0, p1, p2) = (mid(t[0]), mid(t[1]), mid(t[2]));
        let third = (p1 - p0).cross(&(p2 - p0)).norm() / 6.0;
        for &i in t {
            ta[i] += third;
        }
    }
}
