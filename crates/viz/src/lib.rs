//! Pictures of mesh sequences with no GPU and no display, glTF export and the browser viewer.
//!
//! - [`render`]: z-buffered, shaded triangles to an RGB image, optional per-vertex colour;
//! - [`Camera::default_view`]: one orthographic camera framing a whole sequence;
//! - [`viridis`], [`legend`]: a perceptual colour map and its labelled bar;
//! - [`filmstrip`]: labelled rows by columns, as the paper's Figs. 3 to 5;
//! - [`comparison_strip`]: sequences side by side, coloured by displacement, with a legend;
//! - [`line_plot`]: energy or displacement per iteration, propagation profiles;
//! - [`glb_bytes`]: a glTF 2.0 binary with one morph target per frame and an animation;
//! - [`viewer_html`]: one self-contained HTML page playing a sequence (or two compared) in
//!   WebGL2, its renderer `viewer/viewer.js` (no third-party code, no network).

// `!(x > y)` is meant: NaN counts as failure.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod camera;
mod colormap;
mod compare;
mod filmstrip;
mod gltf;
mod plot;
mod render;
mod strip;
mod text;
mod viewer;

pub use camera::Camera;
pub use colormap::{diverging, viridis};
pub use compare::{check_comparable, CompareError};
pub use filmstrip::{beside, filmstrip, legend};
pub use gltf::{glb_bytes, GltfError, GLB_FORMAT};
pub use plot::{line_plot, PlotError, Series, YScale};
pub use render::{render, RenderOptions};
pub use strip::{comparison_strip, scalar_strip, spaced};
pub use text::{draw_text, text_width};
pub use viewer::{
    check_viewer_size, viewer_html, DisplacementStats, ViewedSequence, ViewerColour, ViewerError, HTML_FORMAT,
    MAX_VIEWER_POSITION_BYTES,
};

use spacetime_geometry::{Sequence, Vector3};

/// The bounding box of every frame of every sequence given.
pub fn bounds(seqs: &[&Sequence]) -> (Vector3<f64>, Vector3<f64>) {
    let empty = (Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY));
    seqs.iter().map(|s| s.bounding_box()).fold(empty, |(lo, hi), (a, b)| (lo.inf(&a), hi.sup(&b)))
}

/// Colours per vertex of `values` on viridis, over `[min, max]`.
pub fn colours(values: &[f64], min: f64, max: f64) -> Vec<[u8; 3]> {
    let span = if max > min { max - min } else { 1.0 };
    values.iter().map(|&x| viridis((x - min) / span)).collect()
}

pub use image;

/// The extension of [`png_bytes`]'s files, for `spacetime_io::output_format`.
pub const PNG_FORMAT: [(&str, &str); 1] = [("png", "PNG")];

/// The PNG bytes of `img`.
pub fn png_bytes(img: &image::RgbImage) -> Result<Vec<u8>, image::ImageError> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    Ok(bytes)
}
