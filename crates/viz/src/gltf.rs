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
    /// Frame times that are not finite and strictly increasing once rounded to `f32`.
    #[error("t[{index}] = {} is not after t[{}] = {} once rounded to glTF's f32 times; rescale or shift the times (--fps, --times)", Compact(*value), index - 1, Compact(*prev))]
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

/// The smallest largest-coordinate a glTF export accepts: `f32` keeps its 24 bits
/// of precision from about `1.2e-38`; this leaves room for the mesh's own detail.
const MIN_GLTF_SIZE: f64 = 1e-30;

/// Checks that every value of `seq` fits glTF: positions, displacements from frame 0
/// and times finite as `f32`, times strictly increasing as `f32`, the file under 4 GiB.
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
    for index in 1..k {
        let (a, b) = (t[index - 1] as f32, t[index] as f32);
        if !(b.is_finite() && a.is_finite() && b > a) {
            return Err(GltfError::TimeRange { index, value: t[index], prev: t[index - 1] });
        }
    }
    Ok(())
}

/// The `.glb` bytes of `seq`: base positions are frame 0; morph target `k` holds
/// `x^k - x^0` (POSITION, f32); the animation's `weights` channel samples a one-hot
/// weight vector at each frame time with STEP interpolation, so at time `t^k` the mesh
/// shows frame k exactly (to f32). Refused where a value does not fit ([`GltfError`]).
pub fn glb_bytes(seq: &Sequence) -> Result<Vec<u8>, GltfError> {
    check(seq)?;
    let surface = seq.surface();
    let (v, k) = (seq.n_vertices(), seq.n_frames());
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: Option<u32>| -> usize {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let mut view = json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        bin.extend_from_slice(bytes);
        views.push(view);
        views.len() - 1
    };
    let indices: Vec<u8> = surface.faces().iter().flatten().flat_map(|&i| (i as u32).to_le_bytes()).collect();
    let iv = push_view(&mut bin, &indices, Some(34963));
    let f32s = |p: &[Vector3<f64>]| -> Vec<u8> {
        p.iter().flat_map(|q| [q.x as f32, q.y as f32, q.z as f32]).flat_map(f32::to_le_bytes).collect()
    };
    let bounds = |p: &[[f32; 3]]| {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for q in p {
            for d in 0..3 {
                lo[d] = lo[d].min(q[d]);
                hi[d] = hi[d].max(q[d]);
            }
        }
        (lo, hi)
    };
    let base = seq.frame(0);
    let pv = push_view(&mut bin, &f32s(base), Some(34962));
    let mut accessors =
        vec![json!({"bufferView": iv, "componentType": 5125, "count": indices.len() / 4, "type": "SCALAR"})];
    let base32: Vec<[f32; 3]> = base.iter().map(|q| [q.x as f32, q.y as f32, q.z as f32]).collect();
    let (lo, hi) = bounds(&base32);
    accessors.push(json!({"bufferView": pv, "componentType": 5126, "count": v, "type": "VEC3", "min": lo, "max": hi}));
    let mut targets = Vec::new();
    for f in 0..k {
        let d: Vec<Vector3<f64>> = seq.frame(f).iter().zip(base).map(|(a, b)| a - b).collect();
        let d32: Vec<[f32; 3]> = d.iter().map(|q| [q.x as f32, q.y as f32, q.z as f32]).collect();
        let (lo, hi) = bounds(&d32);
        let view = push_view(&mut bin, &f32s(&d), Some(34962));
        accessors
            .push(json!({"bufferView": view, "componentType": 5126, "count": v, "type": "VEC3", "min": lo, "max": hi}));
        targets.push(json!({"POSITION": accessors.len() - 1}));
    }
    let times: Vec<f32> = seq.times().iter().map(|&t| t as f32).collect();
    let tv = push_view(&mut bin, &times.iter().flat_map(|t| t.to_le_bytes()).collect::<Vec<u8>>(), None);
    accessors.push(json!({"bufferView": tv, "componentType": 5126, "count": k, "type": "SCALAR",
        "min": [times[0]], "max": [times[k - 1]]}));
    let time_accessor = accessors.len() - 1;
    let weights: Vec<u8> = (0..k)
        .flat_map(|f| (0..k).map(move |j| if j == f { 1.0f32 } else { 0.0 }))
        .flat_map(f32::to_le_bytes)
        .collect();
    let wv = push_view(&mut bin, &weights, None);
    accessors.push(json!({"bufferView": wv, "componentType": 5126, "count": k * k, "type": "SCALAR"}));
    let weight_accessor = accessors.len() - 1;
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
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
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
    });
    // A `Value` of numbers and strings always serialises.
    let mut text = serde_json::to_vec(&doc).unwrap_or_default();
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
    out.extend_from_slice(&bin);
    Ok(out)
}
