//! `spacetime info`: what a sequence is made of.

use crate::input::SequenceArgs;
use anyhow::Result;
use spacetime_geometry::Compact;
use spacetime_io::SequenceInfo;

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

/// Runs `spacetime info`.
pub fn run(args: Args) -> Result<()> {
    let loaded = args.input.load()?;
    let info = SequenceInfo::of_loaded(&args.input.seq.display().to_string(), &loaded);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&info)?);
    } else {
        print_text(&info);
    }
    Ok(())
}

fn print_text(i: &SequenceInfo) {
    let first_last = match (i.frame_files.first(), i.frame_files.last()) {
        (Some(a), Some(b)) if i.frames > 1 => format!("{a} .. {b}"),
        (Some(a), _) => a.clone(),
        _ => String::new(),
    };
    let (path, format) = (i.path.as_deref().unwrap_or("(in memory)"), i.format.as_deref().unwrap_or("-"));
    println!("{path}  ({}, {format}: {first_last})", super::counted(i.frames, "frame"));
    println!("  times          {} .. {}", Compact(i.times[0]), Compact(i.times[i.times.len() - 1]));
    println!("  V E F          {} {} {}", i.vertices, i.edges, i.faces);
    if i.unused_vertices > 0 {
        let unused = match i.unused_vertices {
            1 => "1 vertex belongs".to_string(),
            n => format!("{n} vertices belong"),
        };
        println!("  unused         {unused} to no face");
    }
    let genus = i.genus.map(|g| g.to_string()).unwrap_or_else(|| "n/a (non-orientable)".into());
    println!(
        "  topology       manifold, {}, {}, chi = {}, genus {genus}, {}",
        if i.closed {
            "closed".to_string()
        } else {
            let edges = super::counted(i.boundary_edges, "boundary edge");
            format!("{edges} in {}", super::counted(i.boundary_loops, "loop"))
        },
        super::counted(i.components, "component"),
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
