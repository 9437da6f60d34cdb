//! A sequence's positions and frame times, validated.

use crate::error::GeometryError;
use nalgebra::Vector3;
use spacetime_topology::{Renumbering, SequenceComplex, SurfaceTopology};

/// `K` frames of one triangle mesh: the complex, `K V` positions (frame-major, vertex
/// `i` of frame `k` at `k V + i`) and strictly increasing frame times (default `t^k = k`).
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    complex: SequenceComplex,
    positions: Vec<Vector3<f64>>,
    times: Vec<f64>,
}

impl Sequence {
    /// Builds a sequence from one position list per frame; times default to `0, 1, ...`.
    ///
    /// Every frame must have `V` finite points, each coordinate at most
    /// [`MAX_COORDINATE`] in magnitude, and the largest at least [`MIN_SCALE`] (or 0).
    pub fn new(surface: SurfaceTopology, frames: Vec<Vec<Vector3<f64>>>) -> Result<Self, GeometryError> {
        let v = surface.n_vertices();
        for (k, f) in frames.iter().enumerate() {
            if f.len() != v {
                return Err(GeometryError::VertexCount { frame: k, got: f.len(), expected: v });
            }
            check_finite(k, f)?;
        }
        check_scale(frames.iter().map(|f| f.as_slice()))?;
        let times = (0..frames.len()).map(|k| k as f64).collect();
        let complex = SequenceComplex::new(surface, frames.len())?;
        Ok(Self { complex, positions: frames.into_iter().flatten().collect(), times })
    }

    /// Replaces the frame times; they must be finite and strictly increasing.
    pub fn with_times(mut self, times: Vec<f64>) -> Result<Self, GeometryError> {
        check_times(&times, self.n_frames())?;
        self.times = times;
        Ok(self)
    }

    /// Frame times `t^k = k / fps`.
    pub fn with_frame_rate(self, fps: f64) -> Result<Self, GeometryError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(GeometryError::InvalidFrameRate(fps));
        }
        let last = self.n_frames() - 1;
        if !(last as f64 / fps).is_finite() {
            return Err(GeometryError::FrameRateOverflow { fps, frame: last });
        }
        let times = (0..self.n_frames()).map(|k| k as f64 / fps).collect();
        self.with_times(times)
    }

    /// The CW complex (topology only).
    pub fn complex(&self) -> &SequenceComplex {
        &self.complex
    }

    /// The shared surface topology.
    pub fn surface(&self) -> &SurfaceTopology {
        self.complex.surface()
    }

    /// Number of frames `K`.
    pub fn n_frames(&self) -> usize {
        self.complex.n_frames()
    }

    /// Vertices per frame `V`.
    pub fn n_vertices(&self) -> usize {
        self.complex.n_vertices_per_frame()
    }

    /// The positions of frame `k`.
    pub fn frame(&self, k: usize) -> &[Vector3<f64>] {
        let v = self.n_vertices();
        &self.positions[k * v..(k + 1) * v]
    }

    /// All `K V` positions, frame-major.
    pub fn positions(&self) -> &[Vector3<f64>] {
        &self.positions
    }

    /// Replaces every position (same topology, so every pattern stays valid).
    pub fn set_positions(&mut self, positions: Vec<Vector3<f64>>) -> Result<(), GeometryError> {
        let v = self.n_vertices();
        if positions.len() != self.positions.len() {
            return Err(GeometryError::VertexCount {
                frame: positions.len() / v.max(1),
                got: positions.len(),
                expected: self.positions.len(),
            });
        }
        for (k, f) in positions.chunks(v).enumerate() {
            check_finite(k, f)?;
        }
        check_scale(positions.chunks(v))?;
        self.positions = positions;
        Ok(())
    }

    /// Frame times `t^0 < ... < t^{K-1}`.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// `dt_k = t^{k+1} - t^k`, the length of slab `k`.
    pub fn dt(&self, k: usize) -> f64 {
        self.times[k + 1] - self.times[k]
    }

    /// This sequence with every position multiplied by `2^exponent`: exact (no
    /// rounding) for positions in the supported range, so measures computed on it
    /// scale back exactly.
    pub fn scaled_by_power_of_two(&self, exponent: i32) -> Self {
        let f = 2f64.powi(exponent);
        Self {
            complex: self.complex.clone(),
            positions: self.positions.iter().map(|p| p * f).collect(),
            times: self.times.clone(),
        }
    }

    /// This sequence with every position and every time multiplied by `2^exponent`: a
    /// similarity of spacetime, under which the 4D lengths at a given alpha scale by
    /// `2^exponent`. Exact where the results are normal numbers; an error where a time
    /// leaves `f64`'s range (then no alpha gives a usable time step) or times merge.
    pub fn scaled_in_space_and_time(&self, exponent: i32) -> Result<Self, GeometryError> {
        let f = 2f64.powi(exponent);
        let times = self.times.iter().map(|t| t * f).collect();
        self.scaled_by_power_of_two(exponent).with_times(times)
    }

    /// This sequence with its vertices renumbered by `order`
    /// ([`SurfaceTopology::renumbered`]): every frame's positions permuted, the times
    /// the same. Positions are moved, not recomputed, so every bit is kept.
    pub fn renumbered(&self, order: &Renumbering) -> Result<Self, GeometryError> {
        let surface = self.surface().renumbered(order)?;
        let positions = (0..self.n_frames()).flat_map(|k| order.forward(self.frame(k))).collect();
        Ok(Self { complex: SequenceComplex::new(surface, self.n_frames())?, positions, times: self.times.clone() })
    }

    /// The largest coordinate magnitude over every frame.
    pub fn max_abs_coordinate(&self) -> f64 {
        self.positions.iter().map(|p| p.amax()).fold(0.0, f64::max)
    }

    /// Axis-aligned bounding box of all frames, `(min, max)`.
    pub fn bounding_box(&self) -> (Vector3<f64>, Vector3<f64>) {
        bounding_box(&self.positions)
    }
}

/// Axis-aligned bounding box `(min, max)` of a point set (infinite and empty, with
/// `min > max`, for no points).
pub fn bounding_box(points: &[Vector3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, hi)
}

/// The largest coordinate magnitude a sequence or mesh may have: far enough from
/// `f64`'s limits that every measure (up to a cube of a length, and the quadrature's
/// squares of areas, computed on positions scaled to unit size) stays finite.
pub const MAX_COORDINATE: f64 = 1e100;

/// The smallest the largest coordinate magnitude of a sequence or mesh may be (unless
/// every coordinate is 0, a degenerate mesh): the mirror of [`MAX_COORDINATE`]. Below
/// it a volume (a cube of a length) or an edit's energy underflows even at a time step
/// of the mesh's own size, so the results could not be told from 0.
pub const MIN_SCALE: f64 = 1e-100;

/// The largest coordinate of `frames`, checked against [`MIN_SCALE`].
pub(crate) fn check_scale<'a>(frames: impl Iterator<Item = &'a [Vector3<f64>]>) -> Result<(), GeometryError> {
    let mut largest: Option<(usize, usize, usize, f64)> = None;
    for (frame, points) in frames.enumerate() {
        for (vertex, p) in points.iter().enumerate() {
            let a = p.iamax();
            if largest.map_or(true, |(.., value)| p[a].abs() > value.abs()) {
                largest = Some((frame, vertex, a, p[a]));
            }
        }
    }
    match largest {
        Some((frame, vertex, a, value)) if value != 0.0 && value.abs() < MIN_SCALE => {
            Err(GeometryError::ScaleOutOfRange { frame, vertex, axis: ['x', 'y', 'z'][a], value })
        }
        _ => Ok(()),
    }
}

pub(crate) fn check_finite(frame: usize, points: &[Vector3<f64>]) -> Result<(), GeometryError> {
    for (vertex, p) in points.iter().enumerate() {
        for (a, axis) in ['x', 'y', 'z'].into_iter().enumerate() {
            if !p[a].is_finite() {
                return Err(GeometryError::NonFiniteCoordinate { frame, vertex, axis, value: p[a] });
            }
            if p[a].abs() > MAX_COORDINATE {
                return Err(GeometryError::CoordinateOutOfRange { frame, vertex, axis, value: p[a] });
            }
        }
    }
    Ok(())
}

fn check_times(times: &[f64], frames: usize) -> Result<(), GeometryError> {
    if times.len() != frames {
        return Err(GeometryError::TimeCount { got: times.len(), frames });
    }
    for (i, &t) in times.iter().enumerate() {
        let prev = if i == 0 { f64::NAN } else { times[i - 1] };
        if !t.is_finite() || (i > 0 && t <= prev) {
            return Err(GeometryError::TimesNotIncreasing { index: i, value: t, prev });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures;

    /// Renumbering moves each vertex's positions bit for bit, keeps the times, and the
    /// inverse renumbering gives the original sequence back.
    #[test]
    fn a_renumbered_sequence_is_the_same_motion_relabelled() {
        let s = fixtures::wobbling_sphere(4).with_frame_rate(30.0).unwrap();
        let order = Renumbering::reverse_cuthill_mckee(s.surface());
        let r = s.renumbered(&order).unwrap();
        assert_eq!(r.times(), s.times());
        for k in 0..s.n_frames() {
            for i in 0..s.n_vertices() {
                assert_eq!(r.frame(k)[order.new_id(i)], s.frame(k)[i], "frame {k}, vertex {i}");
            }
        }
        let inverse = Renumbering::from_old_of_new((0..s.n_vertices()).map(|old| order.new_id(old)).collect()).unwrap();
        assert_eq!(r.renumbered(&inverse).unwrap(), s);
    }

    #[test]
    fn times_are_validated() {
        let s = fixtures::bar(3);
        assert!(s.clone().with_times(vec![0.0, 0.5, 2.0]).is_ok());
        assert!(matches!(
            s.clone().with_times(vec![0.0, 0.5, 0.5]),
            Err(GeometryError::TimesNotIncreasing { index: 2, .. })
        ));
        assert!(matches!(
            s.clone().with_times(vec![0.0, f64::NAN, 1.0]),
            Err(GeometryError::TimesNotIncreasing { index: 1, .. })
        ));
        assert!(matches!(s.clone().with_times(vec![0.0, 1.0]), Err(GeometryError::TimeCount { got: 2, frames: 3 })));
        let s = s.with_frame_rate(25.0).unwrap();
        assert_eq!(s.dt(1), 1.0 / 25.0 * 2.0 - 1.0 / 25.0);
        assert!(fixtures::bar(2).with_frame_rate(0.0).is_err());
        // 1 / 1e-320 overflows: the error names the rate, not a time the user never gave.
        let err = fixtures::bar(3).with_frame_rate(1e-320).unwrap_err();
        assert!(matches!(err, GeometryError::FrameRateOverflow { frame: 2, .. }), "{err}");
        assert!(err.to_string().contains("frame 2's time 2 / fps infinite"), "{err}");
        assert_eq!(fixtures::bar(1).with_frame_rate(1e-320).unwrap().times(), &[0.0]);
    }

    #[test]
    fn non_finite_and_miscounted_frames_are_named() {
        let s = fixtures::bar(2);
        let mut f1 = s.frame(1).to_vec();
        f1[17].y = f64::NAN;
        let err = Sequence::new(s.surface().clone(), vec![s.frame(0).to_vec(), f1]).unwrap_err();
        assert!(matches!(err, GeometryError::NonFiniteCoordinate { frame: 1, vertex: 17, axis: 'y', .. }), "{err}");
        let short = s.frame(0)[1..].to_vec();
        let err = Sequence::new(s.surface().clone(), vec![s.frame(0).to_vec(), short]).unwrap_err();
        assert_eq!(err, GeometryError::VertexCount { frame: 1, got: 171, expected: 172 });
    }

    /// A sequence whose largest coordinate is below `MIN_SCALE` is refused, naming that
    /// coordinate, in `new`, `set_positions` and `Mesh::new` alike; at `MIN_SCALE`, and
    /// where every coordinate is 0 (a degenerate mesh, named as such elsewhere), it is not.
    /// Such a sequence was read, and then an edit's energy underflowed to 0 and its
    /// handles were "too large" for a bounding-box diagonal whose square underflowed.
    #[test]
    fn a_sequence_below_the_smallest_scale_is_named() {
        let s = fixtures::bar(2);
        let largest = s.max_abs_coordinate();
        assert_eq!(largest, 10.0, "the bar's top ring");
        let at = |scale: f64| -> Vec<Vec<Vector3<f64>>> {
            (0..2).map(|k| s.frame(k).iter().map(|p| p * (scale / largest)).collect()).collect()
        };
        let err = Sequence::new(s.surface().clone(), at(0.9e-100)).unwrap_err();
        let GeometryError::ScaleOutOfRange { frame: 0, axis: 'y', value, .. } = err else { panic!("{err}") };
        assert_eq!(value, 0.9e-100);
        assert!(err.to_string().contains("y = 9e-101 (frame 0, vertex "), "{err}");
        assert!(err.to_string().contains("is below the supported scale 1e-100"), "{err}");
        let mut exact = Sequence::new(s.surface().clone(), at(MIN_SCALE)).unwrap();
        assert_eq!(exact.max_abs_coordinate(), MIN_SCALE);
        let below: Vec<Vector3<f64>> = at(1e-200).concat();
        assert!(matches!(exact.set_positions(below.clone()), Err(GeometryError::ScaleOutOfRange { .. })));
        let mesh = crate::Mesh::new(s.surface().clone(), below[..s.n_vertices()].to_vec());
        assert!(matches!(mesh, Err(GeometryError::ScaleOutOfRange { frame: 0, .. })));
        let zero = vec![vec![Vector3::zeros(); s.n_vertices()]; 2];
        assert!(Sequence::new(s.surface().clone(), zero).is_ok());
    }
}
