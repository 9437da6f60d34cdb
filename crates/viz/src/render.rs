//! A z-buffered software rasteriser: shaded triangles to an RGB image.

use crate::Camera;
use image::{Rgb, RgbImage};
use spacetime_geometry::Vector3;
use spacetime_topology::SurfaceTopology;

/// Image size and colours of a render.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Background colour.
    pub background: [u8; 3],
    /// Surface colour where no per-vertex colour is given.
    pub colour: [u8; 3],
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self { width: 320, height: 320, background: [255, 255, 255], colour: [180, 190, 215] }
    }
}

/// Renders the triangles of `surface` at `positions`: flat Lambert shading under a
/// headlight (`0.3 + 0.7 |n . view|`, both sides lit), per-vertex `colours`
/// interpolated barycentrically where given, nearest surface wins per pixel.
pub fn render(
    surface: &SurfaceTopology,
    positions: &[Vector3<f64>],
    colours: Option<&[[u8; 3]]>,
    camera: &Camera,
    options: &RenderOptions,
) -> RgbImage {
    let (w, h) = (options.width, options.height);
    let mut img = RgbImage::from_pixel(w, h, Rgb(options.background));
    let mut depth = vec![f64::INFINITY; (w * h) as usize];
    let side = w.min(h) as f64;
    let (ox, oy) = (0.5 * (w as f64 - side), 0.5 * (h as f64 - side));
    let projected: Vec<(f64, f64, f64)> = positions
        .iter()
        .map(|p| {
            let (u, v, z) = camera.project(p);
            (ox + 0.5 * (u + 1.0) * side, oy + 0.5 * (1.0 - v) * side, z)
        })
        .collect();
    let view = camera.forward();
    for tri in surface.faces() {
        let [a, b, c] = *tri;
        let (e1, e2) = (positions[b] - positions[a], positions[c] - positions[a]);
        let mut n = e1.cross(&e2);
        let mut norm = n.norm();
        if !(norm > 1e-200 && norm < 1e200) {
            // Far from unit size the cross product's squares under- or overflow: take
            // the normal's direction from the edges scaled to unit size.
            let m = e1.amax().max(e2.amax());
            n = (e1 / m).cross(&(e2 / m));
            norm = n.norm();
        }
        if norm.is_nan() || norm <= 0.0 {
            continue;
        }
        let shade = 0.3 + 0.7 * (n.dot(&view) / norm).abs();
        let (pa, pb, pc) = (projected[a], projected[b], projected[c]);
        let area = (pb.0 - pa.0) * (pc.1 - pa.1) - (pb.1 - pa.1) * (pc.0 - pa.0);
        if area.abs() < 1e-12 {
            continue;
        }
        let x0 = pa.0.min(pb.0).min(pc.0).floor().max(0.0) as u32;
        let x1 = (pa.0.max(pb.0).max(pc.0).ceil() as i64).min(w as i64 - 1);
        let y0 = pa.1.min(pb.1).min(pc.1).floor().max(0.0) as u32;
        let y1 = (pa.1.max(pb.1).max(pc.1).ceil() as i64).min(h as i64 - 1);
        if x1 < 0 || y1 < 0 {
            continue;
        }
        for y in y0..=y1 as u32 {
            for x in x0..=x1 as u32 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let l0 = ((pb.0 - px) * (pc.1 - py) - (pb.1 - py) * (pc.0 - px)) / area;
                let l1 = ((pc.0 - px) * (pa.1 - py) - (pc.1 - py) * (pa.0 - px)) / area;
                let l2 = 1.0 - l0 - l1;
                if l0 < 0.0 || l1 < 0.0 || l2 < 0.0 {
                    continue;
                }
                let z = l0 * pa.2 + l1 * pb.2 + l2 * pc.2;
                let k = (y * w + x) as usize;
                if z >= depth[k] {
                    continue;
                }
                depth[k] = z;
                let base = match colours {
                    Some(col) => {
                        let mix = |ch: usize| l0 * col[a][ch] as f64 + l1 * col[b][ch] as f64 + l2 * col[c][ch] as f64;
                        [mix(0), mix(1), mix(2)]
                    }
                    None => options.colour.map(|v| v as f64),
                };
                img.put_pixel(x, y, Rgb(base.map(|v| (v * shade).round().clamp(0.0, 255.0) as u8)));
            }
        }
    }
    img
}
