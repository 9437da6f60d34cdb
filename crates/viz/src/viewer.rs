//! The browser viewer: one self-contained HTML page that plays a sequence (or two,
//! compared) in WebGL2, with no network access and no third-party code.
//!
//! The page's code is `viewer/viewer.js` (a small renderer of our own: one mesh per view,
//! per-vertex colour, Lambert shading, an orbit camera), inlined with the data. The data
//! are the frame times, the triangles (base64 `u32`) and every frame's positions (base64
//! little-endian `f32`), centred on and divided by the radius of every frame's bounding
//! box, so any coordinate range the library accepts keeps `f32`'s relative precision.

use crate::{bounds, check_comparable, CompareError};
use base64::Engine;
use serde_json::json;
use spacetime_geometry::{Compact, Sequence, Vector3};
use thiserror::Error;

/// The renderer, inlined into every page.
const VIEWER_JS: &str = include_str!("../viewer/viewer.js");

/// The most bytes of `f32` positions one page holds (every frame of every sequence).
pub const MAX_VIEWER_POSITION_BYTES: u64 = 200_000_000;

/// What the mesh is coloured by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ViewerColour {
    /// Per-vertex displacement on viridis: of the compared sequence from the first, or
    /// (one sequence) of each frame from frame 0.
    #[default]
    Displacement,
    /// Plain grey.
    None,
}

/// A sequence on the page and its name (shown above its view).
#[derive(Debug, Clone, Copy)]
pub struct ViewedSequence<'a> {
    /// The sequence.
    pub sequence: &'a Sequence,
    /// Its name, e.g. the directory it was read from.
    pub name: &'a str,
}

/// Why a page cannot be written.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ViewerError {
    /// The compared sequence cannot be shown beside the first.
    #[error(transparent)]
    Compare(#[from] CompareError),
    /// Every vertex of every frame is at one point (or the box is beyond `f64`).
    #[error("the bounding box of every frame has size {}: there is nothing a camera can frame", Compact(*size))]
    NothingToDraw {
        /// The box's diagonal.
        size: f64,
    },
    /// The positions would make the page too large to open.
    #[error("the viewer would hold {bytes} bytes of positions ({frames} frames x {vertices} vertices x {sequences} sequence(s) x 12 bytes), over its limit of {limit}; view fewer frames or a coarser mesh")]
    TooLarge {
        /// Bytes of positions.
        bytes: u64,
        /// Frames.
        frames: usize,
        /// Vertices.
        vertices: usize,
        /// Sequences on the page.
        sequences: usize,
        /// [`MAX_VIEWER_POSITION_BYTES`].
        limit: u64,
    },
}

/// Per-vertex displacement statistics per frame: `|b_i^k - a_i^k|` for a compared pair,
/// `|a_i^k - a_i^0|` for one sequence, in the sequence's units.
#[derive(Debug, Clone, PartialEq)]
pub struct DisplacementStats {
    /// Mean over the vertices, per frame.
    pub mean: Vec<f64>,
    /// Maximum over the vertices, per frame.
    pub max: Vec<f64>,
}

impl DisplacementStats {
    /// The statistics of `b` against `a` (`b = None`: of `a` against its frame 0).
    pub fn new(a: &Sequence, b: Option<&Sequence>) -> Self {
        let v = a.n_vertices().max(1) as f64;
        let (mean, max) = (0..a.n_frames())
            .map(|k| {
                let (base, moved) = match b {
                    Some(b) => (a.frame(k), b.frame(k)),
                    None => (a.frame(0), a.frame(k)),
                };
                let d = base.iter().zip(moved).map(|(p, q)| (q - p).norm());
                let (sum, max) = d.fold((0.0, 0.0f64), |(s, m), x| (s + x, m.max(x)));
                (sum / v, max)
            })
            .unzip();
        Self { mean, max }
    }

    /// The largest displacement of every frame (the colour map's top).
    pub fn range(&self) -> f64 {
        self.max.iter().copied().fold(0.0, f64::max)
    }
}

/// The extensions of [`viewer_html`]'s pages, for `spacetime_io::output_format`.
pub const HTML_FORMAT: [(&str, &str); 2] = [("html", "HTML"), ("htm", "HTML")];

/// The HTML page showing `first` (and `second` beside it or overlaid, coloured by its
/// displacement from `first`), titled `title`.
///
/// ```
/// use spacetime_viz::{viewer_html, ViewedSequence, ViewerColour};
/// let seq = spacetime_geometry::fixtures::wobbling_sphere(4);
/// let page = viewer_html(&ViewedSequence { sequence: &seq, name: "ellipsoid" }, None, ViewerColour::Displacement, "demo")?;
/// assert!(page.starts_with("<!doctype html>") && page.contains("spacetime-data"));
/// # Ok::<(), spacetime_viz::ViewerError>(())
/// ```
pub fn viewer_html(
    first: &ViewedSequence,
    second: Option<&ViewedSequence>,
    colour: ViewerColour,
    title: &str,
) -> Result<String, ViewerError> {
    let a = first.sequence;
    if let Some(b) = second.map(|s| s.sequence) {
        check_comparable(a, b)?;
    }
    let sequences: Vec<&ViewedSequence> = std::iter::once(first).chain(second).collect();
    check_viewer_size(a.n_frames(), a.n_vertices(), sequences.len())?;
    let seqs: Vec<&Sequence> = sequences.iter().map(|s| s.sequence).collect();
    let (lo, hi) = bounds(&seqs);
    let radius = (hi - lo).norm() / 2.0;
    if !(radius.is_finite() && radius > 0.0) {
        return Err(ViewerError::NothingToDraw { size: 2.0 * radius });
    }
    let centre = (lo + hi) / 2.0;
    let engine = base64::engine::general_purpose::STANDARD;
    let encoded: Vec<_> = sequences
        .iter()
        .map(|s| json!({ "name": s.name, "positions": engine.encode(normalised_f32(s.sequence, &centre, radius)) }))
        .collect();
    let faces: Vec<u8> = a
        .surface()
        .faces()
        .iter()
        .flatten()
        // Below u32::MAX: check_viewer_size bounds the vertex count far under it.
        .flat_map(|&i| (i as u32).to_le_bytes())
        .collect();
    let stats = DisplacementStats::new(a, second.map(|s| s.sequence));
    let data = json!({
        "title": title,
        "times": a.times(),
        "vertices": a.n_vertices(),
        "faces": engine.encode(faces),
        "colour": match colour { ViewerColour::Displacement => "displacement", ViewerColour::None => "none" },
        "scale": radius,
        "sequences": encoded,
        "displacement": { "range": stats.range(), "mean": stats.mean, "max": stats.max },
    });
    Ok(page(title, &sequences, colour, &data.to_string()))
}

/// Checks that `sequences` sequences of `frames` frames of `vertices` vertices fit one
/// page ([`MAX_VIEWER_POSITION_BYTES`] of positions), before any work that would end in
/// a page.
pub fn check_viewer_size(frames: usize, vertices: usize, sequences: usize) -> Result<(), ViewerError> {
    let bytes = 12u64.saturating_mul(frames as u64).saturating_mul(vertices as u64).saturating_mul(sequences as u64);
    if bytes > MAX_VIEWER_POSITION_BYTES {
        return Err(ViewerError::TooLarge { bytes, frames, vertices, sequences, limit: MAX_VIEWER_POSITION_BYTES });
    }
    Ok(())
}

/// Every frame's positions as little-endian `f32` of `(p - centre) / radius`.
fn normalised_f32(seq: &Sequence, centre: &Vector3<f64>, radius: f64) -> Vec<u8> {
    seq.positions()
        .iter()
        .flat_map(|p| {
            let q = (p - centre) / radius;
            [q.x as f32, q.y as f32, q.z as f32]
        })
        .flat_map(f32::to_le_bytes)
        .collect()
}

/// `text` safe inside HTML (element content and attribute values).
fn escape_html(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The page around the data (JSON, inlined in a script element: `<` written as `\u003c`
/// so no string in it can close the element).
fn page(title: &str, sequences: &[&ViewedSequence], colour: ViewerColour, data: &str) -> String {
    let compare = sequences.len() == 2;
    let coloured = colour == ViewerColour::Displacement;
    let names = match sequences {
        [a, b] if coloured => format!(
            "left: {} · right: {}, coloured by its displacement from {}",
            escape_html(a.name),
            escape_html(b.name),
            escape_html(a.name)
        ),
        [a, b] => format!("left: {} · right: {}", escape_html(a.name), escape_html(b.name)),
        [a] if coloured => format!("{}, coloured by the displacement from frame 0", escape_html(a.name)),
        [a, ..] => escape_html(a.name),
        [] => String::new(),
    };
    let layout = if compare {
        r#"<select id="layout" title="layout"><option value="side-by-side">side by side</option><option value="overlay">overlay (first as edges)</option></select>"#
    } else {
        ""
    };
    let side = if coloured || compare {
        let what = if compare { "displacement from the first" } else { "displacement from frame 0" };
        format!(
            r#"<aside id="side"><div id="legend"><div>{what}</div><div id="legend-bar"></div><div class="ends"><span>0</span><span id="legend-max"></span></div></div>
<div>per frame: <span style="color:#2c3e94">mean</span>, <span style="color:#c0392b">max</span></div><canvas id="plot" width="300" height="120"></canvas></aside>"#
        )
    } else {
        String::new()
    };
    let k = sequences.first().map_or(0, |s| s.sequence.n_frames());
    format!(
        r#"<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width">
<title>{title} · spacetime viewer</title>
<style>
html, body {{ margin: 0; height: 100%; font: 13px system-ui, sans-serif; color: #222; background: #fff; }}
body {{ display: flex; flex-direction: column; }}
#bar {{ display: flex; gap: 8px; align-items: center; padding: 6px 8px; border-bottom: 1px solid #ddd; flex-wrap: wrap; }}
#slider {{ flex: 1; min-width: 120px; }}
#names {{ padding: 2px 8px; color: #555; }}
#main {{ flex: 1; display: flex; min-height: 0; }}
#view {{ flex: 1; min-width: 0; height: 100%; display: block; touch-action: none; }}
#side {{ width: 310px; padding: 8px; border-left: 1px solid #ddd; }}
#legend-bar {{ height: 14px; margin: 4px 0 2px; }}
.ends {{ display: flex; justify-content: space-between; margin-bottom: 12px; }}
</style></head>
<body>
<div id="bar"><button id="prev" title="previous frame (left arrow)">&#9664;</button><button id="play" title="play / pause (space)">pause</button><button id="next" title="next frame (right arrow)">&#9654;</button>
<input id="slider" type="range" min="0" max="{last}" step="1" value="0"><span id="frame-label" data-frame="0">frame 0</span>
<label title="e"><input type="checkbox" id="edges"> edges</label>
<label>speed <select id="speed"><option>0.1</option><option>0.25</option><option>0.5</option><option selected>1</option><option>2</option><option>5</option><option>10</option><option>30</option></select></label>{layout}</div>
<div id="names">{names} · drag: orbit, shift-drag: pan, wheel: zoom, r: reset</div>
<div id="main"><canvas id="view"></canvas>{side}</div>
<script id="spacetime-data" type="application/json">{data}</script>
<script>
{VIEWER_JS}
</script>
</body></html>
"#,
        title = escape_html(title),
        last = k.saturating_sub(1),
        data = data.replace('<', "\\u003c"),
    )
}
