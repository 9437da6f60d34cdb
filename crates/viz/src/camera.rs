//! An automatic camera: orthographic, framing a bounding box from a fixed direction.

use spacetime_geometry::Vector3;

/// An orthographic camera: image `(u, v)` from the view basis, depth along the view
/// direction. One camera for every frame of a sequence keeps them comparable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    right: Vector3<f64>,
    up: Vector3<f64>,
    forward: Vector3<f64>,
    centre: Vector3<f64>,
    scale: f64,
}

impl Camera {
    /// Frames the box `[lo, hi]` seen from `direction` (pointing from the eye to the
    /// scene), with `margin` (e.g. 0.05) around it, for a square viewport.
    pub fn framing(lo: Vector3<f64>, hi: Vector3<f64>, direction: Vector3<f64>, margin: f64) -> Self {
        let forward = direction.normalize();
        let world_up = if forward.y.abs() > 0.95 { Vector3::z() } else { Vector3::y() };
        let right = forward.cross(&world_up).normalize();
        let up = right.cross(&forward);
        let centre = 0.5 * (lo + hi);
        let mut half = 0.0f64;
        for c in 0..8 {
            let corner = Vector3::new(
                if c & 1 == 0 { lo.x } else { hi.x },
                if c & 2 == 0 { lo.y } else { hi.y },
                if c & 4 == 0 { lo.z } else { hi.z },
            ) - centre;
            half = half.max(corner.dot(&right).abs()).max(corner.dot(&up).abs());
        }
        // A box of no extent (a single point) is framed as a unit box.
        let half = if half > 0.0 && half.is_finite() { half } else { 1.0 };
        Self { right, up, forward, centre, scale: 1.0 / (half * (1.0 + margin)) }
    }

    /// The default view of this crate: from the front, a little to the right and above.
    pub fn default_view(lo: Vector3<f64>, hi: Vector3<f64>) -> Self {
        Self::framing(lo, hi, Vector3::new(-0.45, -0.35, -1.0), 0.06)
    }

    /// Normalised image coordinates in `[-1, 1]^2` (x right, y up) and depth.
    pub fn project(&self, p: &Vector3<f64>) -> (f64, f64, f64) {
        let d = p - self.centre;
        (d.dot(&self.right) * self.scale, d.dot(&self.up) * self.scale, d.dot(&self.forward))
    }

    /// The direction the camera looks along.
    pub fn forward(&self) -> Vector3<f64> {
        self.forward
    }
}
