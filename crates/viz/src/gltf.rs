//! glTF 2.0 binary (.glb) export of a sequence: the mesh, one morph target per frame and
//! an animation stepping through them at the frame times.

use serde_json::json;
use spacetime_geometry::{Compact, Sequence, Vector3};
use thiserror::Error;

/// Why a sequence cannot be stored as glTF, whose positions and times are `f32`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GltfError {
    /// A position or a displacement from frame 0 beyond `f32`'s finite range.
    #[error("frame {frame}, vertex {vertex}: {what} {} is beyond glTF's f32 range (|x| <= 3.4e38)", Compact(*value))]
    PositionRange {
        /// The frame.
        frame: usize,
        /// The vertex.
        vertex: usize,
        /// `coordinate` or `displacement from frame 0`.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// A sequence so small that `f32` would flush it to zero or keep too few digits.
    #[error("the sequence's largest coordinate is {}, below what glTF's f32 positions keep ({} and up); scale it first", Compact(*max), Compact(MIN_GLTF_SIZE))]
    TooSmall {
        /// The largest coordinate magnitude.
        max: f64,
    },
    /// A first frame time before 0 or beyond `f32`: glTF's animation times start at 0
    /// or later.
    #[error("t[0] = {} is {}, and glTF's animation times start at 0 or later and are f32; shift the times (--times)", Compact(*value), if *value < 0.0 { "before 0" } else { "beyond f32" })]
    TimeStart {
        /// The first time.
        value: f64,
    },
    /// Frame times that are not finite and strictly increasing once rounded to `f32`.
    #[error("{}", time_range_message(*index, *value, *prev))]
    TimeRange {
        /// The time's index.
        index: usize,
        /// The time.
        value: f64,
        /// The previous time.
        prev: f64,
    },
    /// The binary would exceed glTF's 4 GiB limit.
    #[error("the .glb would take {bytes} bytes, beyond glTF's 4 GiB limit ({frames} frames of {vertices} vertices)")]
    TooLarge {
        /// Estimated size.
        bytes: u128,
        /// Frames.
        frames: usize,
        /// Vertices.
        vertices: usize,
    },
}

/// A time that `f32` cannot hold (beyond its range), or that rounds onto the one before.
fn time_range_message(index: usize, value: f64, prev: f64) -> String {
    if (value as f32).is_infinite() {
        format!(
            "t[{index}] = {} is beyond glTF's f32 times (at most 3.4e38); rescale the times (--fps, --times)",
            Compact(value)
        )
    } else {
        format!(
            "t[{index}] = {} is not after t[{}] = {} once rounded to glTF's f32 times; rescale or shift the times \
             (--fps, --times)",
            Compact(value),
            index - 1,
            Compact(prev)
        )
    }
}

/// The smallest largest-coordinate a glTF export accepts: `f32` keeps its 24 bits
/// of precision from about `1.2e-38`; this leaves room for the mesh's own detail.
const MIN_GLTF_SIZE: f64 = 1e-30;

/// Checks that every value of `seq` fits glTF: positions, displacements from frame 0
/// and times finite as `f32`, times from 0 on and strictly increasing as `f32`, the file
/// under 4 GiB.
fn check(seq: &Sequence) -> Result<(), GltfError> {
    let (v, k) = (seq.n_vertices(), seq.n_frames());
    let bytes = 12 * (k * v) as u128 + 4 * (k * k) as u128 + 12 * seq.surface().faces().len() as u128 + 65536;
    if bytes > u32::MAX as u128 {
        return Err(GltfError::TooLarge { bytes, frames: k, vertices: v });
    }
    let max = seq.max_abs_coordinate();
    if max > 0.0 && max < MIN_GLTF_SIZE {
        return Err(GltfError::TooSmall { max });
    }
    let base = seq.frame(0);
    for f in 0..k {
        for (i, (a, b)) in seq.frame(f).iter().zip(base).enumerate() {
            for (what, q) in [("coordinate", a), ("displacement from frame 0", &(a - b))] {
                if let Some(&value) = q.iter().find(|x| !(x.abs() <= f32::MAX as f64)) {
                    return Err(GltfError::PositionRange { frame: f, vertex: i, what, value });
                }
            }
        }
    }
    let t = seq.times();
    if !(t[0] >= 0.0 && (t[0] as f32).is_finite()) {
        return Err(GltfError::TimeStart { value: t[0] });
    }
    for index in 1..k {
        let (a, b) = (t[index - 1] as f32, t[index] as f32);
        if !(b.is_finite() && a.is_finite() && b > a) {
            return Err(GltfError::TimeRange { index, value: t[index], prev: t[index - 1] });
        }
    }
    Ok(())
}

/// The extension of [`glb_bytes`]'s files, for `spacetime_io::output_format` (the
/// text form, `.gltf` with its buffers beside it, is not written).
pub const GLB_FORMAT: [(&str, &str); 1] = [("glb", "binary glTF")];

/// The `.glb` bytes of `seq`: base positions are frame 0; morph target `k` holds
/// `x^k - x^0` (POSITION, f32); the animation's `weights` channel samples a one-hot
/// weight vector at each frame time with STEP interpolation, so at time `t^k` the mesh
/// shows frame k exactly (to f32). Refused where a value does not fit ([`GltfError`]).
pub fn glb_bytes(seq: &Sequence) -> Result<Vec<u8>, GltfError> {
    check(seq)?;
    let (v, k) = (seq.n_vertices(), seq.n_frames());
    let mut buffer = Buffer::default();
    let indices: Vec<u8> = seq.surface().faces().iter().flatten().flat_map(|&i| (i as u32).to_le_bytes()).collect();
    let iv = buffer.push_view(&indices, Some(ELEMENT_ARRAY_BUFFER));
    let mut accessors =
        vec![json!({"bufferView": iv, "componentType": UNSIGNED_INT, "count": indices.len() / 4, "type": "SCALAR"})];
    // Frame 0 as the base positions, every frame as a morph target (its displacement).
    let base = seq.frame(0);
    accessors.push(buffer.vec3_accessor(base, v));
    let mut targets = Vec::new();
    for f in 0..k {
        let d: Vec<Vector3<f64>> = seq.frame(f).iter().zip(base).map(|(a, b)| a - b).collect();
        accessors.push(buffer.vec3_accessor(&d, v));
        targets.push(json!({"POSITION": accessors.len() - 1}));
    }
    // The animation: at t^f, weight 1 on target f and 0 on the others (step).
    let times: Vec<f32> = seq.times().iter().map(|&t| t as f32).collect();
    let tv = buffer.push_view(&times.iter().flat_map(|t| t.to_le_bytes()).collect::<Vec<u8>>(), None);
    accessors.push(json!({"bufferView": tv, "componentType": FLOAT, "count": k, "type": "SCALAR",
        "min": [times[0]], "max": [times[k - 1]]}));
    let time_accessor = accessors.len() - 1;
    let weights: Vec<u8> = (0..k)
        .flat_map(|f| (0..k).map(move |j| if j == f { 1.0f32 } else { 0.0 }))
        .flat_map(f32::to_le_bytes)
        .collect();
    let wv = buffer.push_view(&weights, None);
    accessors.push(json!({"bufferView": wv, "componentType": FLOAT, "count": k * k, "type": "SCALAR"}));
    let weight_accessor = accessors.len() - 1;
    buffer.pad();
    let mut initial = vec![0.0; k];
    initial[0] = 1.0;
    let doc = json!({
        "asset": {"version": "2.0", "generator": "spacetime"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0, "name": "sequence"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 1}, "indices": 0, "mode": 4, "targets": targets}],
                    "weights": initial}],
        "animations": [{"name": "frames",
                        "samplers": [{"input": time_accessor, "output": weight_accessor, "interpolation": "STEP"}],
                        "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}]}],
        "buffers": [{"byteLength": buffer.bin.len()}],
        "bufferViews": buffer.views,
        "accessors": accessors,
    });
    Ok(glb_container(&doc, &buffer.bin))
}

/// glTF's `target` of index and vertex buffer views, and its component types.
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const ARRAY_BUFFER: u32 = 34962;
const UNSIGNED_INT: u32 = 5125;
const FLOAT: u32 = 5126;

/// The binary chunk and its buffer views, each view 4-byte aligned.
#[derive(Default)]
struct Buffer {
    bin: Vec<u8>,
    views: Vec<serde_json::Value>,
}

impl Buffer {
    /// Pads the chunk to a multiple of 4 bytes (zeros).
    fn pad(&mut self) {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
    }

    /// Appends `bytes` as a new view (with `target` where given); its index.
    fn push_view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        self.pad();
        let mut view = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }

    /// Appends `points` as float32 and returns their VEC3 accessor, with the bounds
    /// glTF requires of positions (of the float32 values).
    fn vec3_accessor(&mut self, points: &[Vector3<f64>], count: usize) -> serde_json::Value {
        let p32: Vec<[f32; 3]> = points.iter().map(|q| [q.x as f32, q.y as f32, q.z as f32]).collect();
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for q in &p32 {
            for d in 0..3 {
                lo[d] = lo[d].min(q[d]);
                hi[d] = hi[d].max(q[d]);
            }
        }
        let bytes: Vec<u8> = p32.iter().flatten().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.push_view(&bytes, Some(ARRAY_BUFFER));
        json!({"bufferView": view, "componentType": FLOAT, "count": count, "type": "VEC3", "min": lo, "max": hi})
    }
}

/// The GLB container: the 12-byte header, the JSON chunk (space-padded) and the BIN
/// chunk (already padded).
fn glb_container(doc: &serde_json::Value, bin: &[u8]) -> Vec<u8> {
    // A `Value` of numbers and strings always serialises.
    let mut text = serde_json::to_vec(doc).unwrap_or_default();
    while text.len() % 4 != 0 {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}
