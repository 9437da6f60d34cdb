//! `spacetime info`: what a sequence is made of.

use crate::input::SequenceArgs;
use anyhow::Result;
use serde::Serialize;
use spacetime_geometry::{Compact, Summary};

/// Arguments of `spacetime info`.
#[derive(clap::Args)]
#[command(after_help = "Example:\n  spacetime info ../shared/data/sequences/pcow-60 --json")]
pub struct Args {
    #[command(flatten)]
    input: SequenceArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Stats {
    min: f64,
    max: f64,
    mean: f64,
}

impl From<Summary> for Stats {
    fn from(s: Summary) -> Self {
        Stats { min: s.min, max: s.max, mean: s.mean }
    }
}

#[derive(Serialize)]
struct SlabMotion {
    slab: usize,
    #[serde(flatten)]
    displacement: Stats,
}

#[derive(Serialize)]
struct Cells {
    vertices: usize,
    spatial_edges: usize,
    temporal_edges: usize,
    triangles: usize,
    temporal_quads: usize,
    prisms: usize,
}

#[derive(Serialize)]
struct BoundingBox {
    min: [f64; 3],
    max: [f64; 3],
    diagonal: f64,
}

#[derive(Serialize)]
struct Info {
    path: String,
    format: String,
    frames: usize,
    frame_files: Vec<String>,
    times: Vec<f64>,
    vertices: usize,
    edges: usize,
    faces: usize,
    unused_vertices: usize,
    manifold: bool,
    closed: bool,
    boundary_edges: usize,
    boundary_loops: usize,
    components: usize,
    euler_characteristic: i64,
    genus: Option<i64>,
    orientable: bool,
    consistently_oriented: bool,
    complex: Cells,
    bounding_box: BoundingBox,
    edge_length: Stats,
    motion: Vec<SlabMotion>,
}

/// Runs `spacetime info`.
pub fn run(args: Args) -> Result<()> {
    let loaded = args.input.load()?;
    let seq = &loaded.sequence;
    let topo = seq.surface().summary();
    let c = seq.complex().counts();
    let (lo, hi) = seq.bounding_box();
    let info = Info {
        path: args.input.seq.display().to_string(),
        format: format!("{:?}", loaded.format).to_lowercase(),
        frames: seq.n_frames(),
        frame_files: loaded.file_names(),
        times: seq.times().to_vec(),
        vertices: seq.n_vertices(),
        edges: topo.edges,
        faces: topo.faces,
        unused_vertices: seq.n_vertices() - topo.used_vertices,
        manifold: true, // reading refuses non-manifold input
        closed: topo.is_closed(),
        boundary_edges: topo.boundary_edges,
        boundary_loops: topo.boundary_loops,
        components: topo.components,
        euler_characteristic: topo.euler_characteristic,
        genus: topo.genus,
        orientable: topo.orientable,
        consistently_oriented: topo.consistently_oriented,
        complex: Cells {
            vertices: c.vertices,
            spatial_edges: c.spatial_edges,
            temporal_edges: c.temporal_edges,
            triangles: c.triangles,
            temporal_quads: c.temporal_quads,
            prisms: c.prisms,
        },
        bounding_box: BoundingBox { min: lo.into(), max: hi.into(), diagonal: (hi - lo).norm() },
        edge_length: seq.edge_length_summary().into(),
        motion: (0..seq.complex().n_slabs())
            .map(|k| SlabMotion { slab: k, displacement: seq.slab_motion(k).into() })
            .collect(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&info)?);
    } else {
        print_text(&info);
    }
    Ok(())
}

fn print_text(i: &Info) {
    let first_last = match (i.frame_files.first(), i.frame_files.last()) {
        (Some(a), Some(b)) if i.frames > 1 => format!("{a} .. {b}"),
        (Some(a), _) => a.clone(),
        _ => String::new(),
    };
    println!("{}  ({} frames, {}: {first_last})", i.path, i.frames, i.format);
    println!("  times          {} .. {}", Compact(i.times[0]), Compact(i.times[i.times.len() - 1]));
    println!("  V E F          {} {} {}", i.vertices, i.edges, i.faces);
    if i.unused_vertices > 0 {
        println!("  unused         {} vertices belong to no face", i.unused_vertices);
    }
    let genus = i.genus.map(|g| g.to_string()).unwrap_or_else(|| "n/a (non-orientable)".into());
    println!(
        "  topology       manifold, {}, {} component(s), chi = {}, genus {genus}, {}",
        if i.closed {
            "closed".to_string()
        } else {
            format!("{} boundary edges in {} loop(s)", i.boundary_edges, i.boundary_loops)
        },
        i.components,
        i.euler_characteristic,
        if i.consistently_oriented {
            "consistently oriented"
        } else if i.orientable {
            "orientable (not consistently oriented)"
        } else {
            "non-orientable"
        },
    );
    let c = &i.complex;
    println!(
        "  3D+t complex   {} vertices, {} + {} edges, {} + {} 2-cells, {} prisms",
        c.vertices, c.spatial_edges, c.temporal_edges, c.triangles, c.temporal_quads, c.prisms
    );
    let b = &i.bounding_box;
    let point = |p: &[f64; 3]| format!("[{}, {}, {}]", Compact(p[0]), Compact(p[1]), Compact(p[2]));
    println!("  bounding box   {} .. {} (diagonal {})", point(&b.min), point(&b.max), Short(b.diagonal));
    let e = &i.edge_length;
    println!("  edge length    min {}  mean {}  max {}", Short(e.min), Short(e.mean), Short(e.max));
    if !i.motion.is_empty() {
        let mean = i.motion.iter().map(|m| m.displacement.mean).sum::<f64>() / i.motion.len() as f64;
        let max = i.motion.iter().map(|m| m.displacement.max).fold(0.0, f64::max);
        println!("  motion/slab    mean {}  max {}  (--json for every slab)", Short(mean), Short(max));
    }
}

/// Seven significant digits, in exponent form outside `[1e-4, 1e7)`.
struct Short(f64);

impl std::fmt::Display for Short {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a != 0.0 && !(1e-4..1e7).contains(&a) {
            write!(f, "{:.6e}", self.0)
        } else {
            write!(f, "{:.6}", self.0)
        }
    }
}
