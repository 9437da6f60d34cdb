//! What a sequence is made of, as `spacetime info --json` prints it (and the Python
//! package's `Sequence.info()` returns): counts, topology, the 3D+t complex, bounding
//! box, edge lengths and per-slab motion.

use crate::read::LoadedSequence;
use serde::Serialize;
use spacetime_geometry::{Sequence, Summary};
use spacetime_topology::CellCounts;

/// Minimum, maximum and mean.
#[derive(Debug, Clone, Serialize)]
pub struct Stats {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Mean.
    pub mean: f64,
}

impl From<Summary> for Stats {
    fn from(s: Summary) -> Self {
        Stats { min: s.min, max: s.max, mean: s.mean }
    }
}

/// The displacement of the used vertices across one slab.
#[derive(Debug, Clone, Serialize)]
pub struct SlabMotion {
    /// The slab `k` (frames `k`, `k+1`).
    pub slab: usize,
    /// `|x^{k+1} - x^k|` over used vertices.
    #[serde(flatten)]
    pub displacement: Stats,
}

/// An axis-aligned box over every frame.
#[derive(Debug, Clone, Serialize)]
pub struct BoundingBox {
    /// Lower corner.
    pub min: [f64; 3],
    /// Upper corner.
    pub max: [f64; 3],
    /// `|max - min|`.
    pub diagonal: f64,
}

/// Everything `spacetime info` reports.
#[derive(Debug, Clone, Serialize)]
pub struct SequenceInfo {
    /// The path read (`null` for a sequence made in memory).
    pub path: Option<String>,
    /// `obj`, `ply`, `off`, or for frames of several formats each once in frame order,
    /// comma separated (`obj,ply`); `null` in memory.
    pub format: Option<String>,
    /// `K`.
    pub frames: usize,
    /// Frame file names, in frame order (empty in memory).
    pub frame_files: Vec<String>,
    /// Frame times.
    pub times: Vec<f64>,
    /// `V`.
    pub vertices: usize,
    /// `E`.
    pub edges: usize,
    /// `F`.
    pub faces: usize,
    /// Vertices of no face.
    pub unused_vertices: usize,
    /// Always true: reading refuses non-manifold input.
    pub manifold: bool,
    /// No boundary.
    pub closed: bool,
    /// Boundary edges.
    pub boundary_edges: usize,
    /// Boundary loops.
    pub boundary_loops: usize,
    /// Connected components.
    pub components: usize,
    /// `V - E + F`.
    pub euler_characteristic: i64,
    /// Genus where orientable.
    pub genus: Option<i64>,
    /// Orientable.
    pub orientable: bool,
    /// Every pair of adjacent faces agrees.
    pub consistently_oriented: bool,
    /// The 3D+t complex's cells.
    pub complex: CellCounts,
    /// Over every frame.
    pub bounding_box: BoundingBox,
    /// Spatial edge lengths over every frame.
    pub edge_length: Stats,
    /// Per slab.
    pub motion: Vec<SlabMotion>,
}

impl SequenceInfo {
    /// The report of a sequence read from `path`.
    pub fn of_loaded(path: &str, loaded: &LoadedSequence) -> Self {
        Self::of(&loaded.sequence).with_files(path, &loaded.files, loaded.format)
    }

    /// This report with where its sequence was read: `path`, the frame `files` and
    /// their formats (`first`'s where no file names one).
    pub fn with_files(mut self, path: &str, files: &[std::path::PathBuf], first: crate::Format) -> Self {
        let mut formats: Vec<&str> = Vec::new();
        for f in files.iter().filter_map(|p| crate::Format::from_path(p)) {
            if !formats.contains(&f.extension()) {
                formats.push(f.extension());
            }
        }
        if formats.is_empty() {
            formats.push(first.extension());
        }
        self.path = Some(path.to_string());
        self.format = Some(formats.join(","));
        self.frame_files = crate::file_names(files);
        self
    }

    /// The report of a sequence made in memory (no path, format or file names).
    pub fn of(seq: &Sequence) -> Self {
        let topo = seq.surface().summary();
        let c = seq.complex().counts();
        let (lo, hi) = seq.bounding_box();
        SequenceInfo {
            path: None,
            format: None,
            frames: seq.n_frames(),
            frame_files: Vec::new(),
            times: seq.times().to_vec(),
            vertices: seq.n_vertices(),
            edges: topo.edges,
            faces: topo.faces,
            unused_vertices: seq.n_vertices() - topo.used_vertices,
            manifold: true,
            closed: topo.is_closed(),
            boundary_edges: topo.boundary_edges,
            boundary_loops: topo.boundary_loops,
            components: topo.components,
            euler_characteristic: topo.euler_characteristic,
            genus: topo.genus,
            orientable: topo.orientable,
            consistently_oriented: topo.consistently_oriented,
            complex: c,
            bounding_box: BoundingBox { min: lo.into(), max: hi.into(), diagonal: (hi - lo).norm() },
            edge_length: seq.edge_length_summary().into(),
            motion: (0..seq.complex().n_slabs())
                .map(|k| SlabMotion { slab: k, displacement: seq.slab_motion(k).into() })
                .collect(),
        }
    }
}
