//! Reading static meshes and sequences of frame files.

use crate::error::{IoError, Location};
use crate::natural::{decimal_cmp, frame_key, natural_cmp};
use crate::raw::{lone_cr_as_lf, Polygons, RawMesh};
use crate::{obj, off, ply, Format};
use rayon::prelude::*;
use spacetime_geometry::{GeometryError, Mesh, Sequence, Vector3};
use spacetime_topology::{SurfaceTopology, Triangle};
use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Where a sequence's frames come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SequenceSource {
    /// Every `.obj` / `.ply` file of a directory, in natural order of names.
    Directory(PathBuf),
    /// These files, in this order.
    Files(Vec<PathBuf>),
}

impl SequenceSource {
    /// A directory, or a single file taken as a one-frame sequence.
    pub fn from_path(path: &Path) -> Self {
        if path.is_dir() {
            SequenceSource::Directory(path.to_path_buf())
        } else {
            SequenceSource::Files(vec![path.to_path_buf()])
        }
    }
}

/// Frame times of a sequence.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum FrameTimes {
    /// `t^k = k`.
    #[default]
    Indices,
    /// One time per frame, strictly increasing.
    List(Vec<f64>),
    /// `t^k = k / fps`.
    FrameRate(f64),
}

/// How to read.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReadOptions {
    /// Polygons with more than three vertices: refused, or fan-triangulated.
    pub polygons: Polygons,
    /// Frame times.
    pub times: FrameTimes,
}

/// A sequence and where it came from.
#[derive(Debug, Clone)]
pub struct LoadedSequence {
    /// The validated sequence.
    pub sequence: Sequence,
    /// The frame files, in frame order.
    pub files: Vec<PathBuf>,
    /// The format of frame 0.
    pub format: Format,
}

impl LoadedSequence {
    /// The frame files' names, for display.
    pub fn file_names(&self) -> Vec<String> {
        file_names(&self.files)
    }

    /// The frame files' names, to write edited frames under ([`output_names`]).
    pub fn output_names(&self) -> Result<Vec<String>, IoError> {
        output_names(&self.files)
    }
}

/// The names (last components) of `files`, in order, to write frames under: an error
/// naming the first that is not UTF-8 (written under its lossy form, `\u{FFFD}1.obj`,
/// it would be another file's name).
pub fn output_names(files: &[PathBuf]) -> Result<Vec<String>, IoError> {
    files
        .iter()
        .map(|p| match p.file_name().map(|n| n.to_str()) {
            Some(Some(name)) => Ok(name.to_string()),
            _ => Err(IoError::Output {
                path: p.clone(),
                message: "its name is not UTF-8, and the output would be written under it: rename the input files"
                    .to_string(),
            }),
        })
        .collect()
}

/// The names (last components) of `files`, in order (lossily where not UTF-8: for display).
pub fn file_names(files: &[PathBuf]) -> Vec<String> {
    files.iter().map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()).collect()
}

/// A static mesh and its format.
#[derive(Debug, Clone)]
pub struct LoadedMesh {
    /// The validated mesh.
    pub mesh: Mesh,
    /// The file's format.
    pub format: Format,
}

/// The bytes of the regular file at `path` (symbolic links followed), a leading UTF-8
/// byte-order mark removed. Anything else (a FIFO, a device, a directory) is refused
/// before it is opened: it could be read forever.
pub fn read_regular(path: &Path) -> Result<Vec<u8>, IoError> {
    check_regular(path)?;
    let mut bytes = std::fs::read(path).map_err(|source| IoError::Read { path: path.to_path_buf(), source })?;
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    Ok(bytes)
}

/// Whether `path` is a regular file (symbolic links followed), or why not: a dangling
/// or looping link, another kind of node, or the operating system's reason.
fn check_regular(path: &Path) -> Result<(), IoError> {
    let meta = std::fs::metadata(path).map_err(|source| {
        if std::fs::symlink_metadata(path).is_ok() {
            IoError::NotRegular { path: path.to_path_buf(), message: "is a dangling or looping symbolic link".into() }
        } else {
            IoError::Read { path: path.to_path_buf(), source }
        }
    })?;
    if !meta.is_file() {
        return Err(IoError::NotRegular {
            path: path.to_path_buf(),
            message: format!("is {}, not a regular file", crate::guard::node_kind(&meta)),
        });
    }
    Ok(())
}

/// The UTF-8 text of the regular file at `path` ([`read_regular`]), for formats where
/// every byte matters (JSON): bytes that are not UTF-8 are an error naming the line.
pub fn read_text(path: &Path) -> Result<String, IoError> {
    let bytes = read_regular(path)?;
    String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..valid].iter().filter(|&&b| b == b'\n').count() + 1;
        IoError::parse(path, Location::Line(line), "not valid UTF-8 text")
    })
}

/// Reads a file's points and polygons, by extension, without validation. Text formats
/// tolerate bytes that are not UTF-8 where they are ignored anyway (comments); in a
/// number or an index they make that token an error naming its line.
pub fn read_raw(path: &Path) -> Result<(RawMesh, Format), IoError> {
    let format = Format::from_path(path).ok_or_else(|| IoError::UnknownFormat { path: path.to_path_buf() })?;
    let bytes = read_regular(path)?;
    if bytes.is_empty() {
        return Err(IoError::parse(path, Location::File, "the file is empty"));
    }
    if matches!(format, Format::Obj | Format::Off) {
        check_no_nul(&bytes, path, format)?;
    }
    let raw = match format {
        Format::Obj => obj::parse_obj(&String::from_utf8_lossy(&lone_cr_as_lf(&bytes)), path)?,
        Format::Off => off::parse_off(&String::from_utf8_lossy(&lone_cr_as_lf(&bytes)), path)?,
        Format::Ply => ply::parse_ply(&bytes, path)?,
    };
    if raw.positions.is_empty() {
        return Err(IoError::parse(path, Location::File, "no vertices"));
    }
    if raw.polygons.is_empty() {
        return Err(IoError::parse(path, Location::File, "no faces"));
    }
    Ok((raw, format))
}

/// A text format's file holds no NUL byte: one is a binary file, UTF-16 text, or a
/// tail zero-filled by a crash or a failed copy, which an OBJ reader would skip as an
/// unknown statement, losing what the zeros replaced without a word.
fn check_no_nul(bytes: &[u8], path: &Path, format: Format) -> Result<(), IoError> {
    let Some(at) = bytes.iter().position(|&b| b == 0) else { return Ok(()) };
    let line = lone_cr_as_lf(&bytes[..at]).iter().filter(|&&b| b == b'\n').count() + 1;
    let kind = match bytes {
        [0xFF, 0xFE, ..] | [0xFE, 0xFF, ..] => "UTF-16 text (save it as UTF-8)",
        _ => "binary or damaged (zeros where text was, as a crash or a failed copy leaves)",
    };
    Err(IoError::parse(
        path,
        Location::Line(line),
        format!("byte {at} is NUL: the file is {kind}, not {} text", format.name()),
    ))
}

fn to_points(raw: &RawMesh) -> Vec<Vector3<f64>> {
    raw.positions.iter().map(|p| Vector3::new(p[0], p[1], p[2])).collect()
}

/// Reads and validates one static mesh (OBJ, PLY or OFF).
pub fn read_mesh(path: &Path, polygons: Polygons) -> Result<LoadedMesh, IoError> {
    let (raw, format) = read_raw(path)?;
    let tris = raw.triangles(path, polygons)?;
    let surface = surface(path, &raw, tris)?;
    let mesh = Mesh::new(surface, to_points(&raw))
        .map_err(|source| IoError::Geometry { context: path.display().to_string(), source })?;
    Ok(LoadedMesh { mesh, format })
}

/// The surface of `raw`'s `triangles`, or the error naming where in `path` its faces stand.
fn surface(path: &Path, raw: &RawMesh, triangles: Vec<Triangle>) -> Result<SurfaceTopology, IoError> {
    SurfaceTopology::new(raw.positions.len(), triangles).map_err(|source| {
        let at = raw.locate(&source);
        IoError::Topology { path: path.to_path_buf(), source, at }
    })
}

/// A file's name, as text.
fn file_name(p: &Path) -> Cow<'_, str> {
    p.file_name().unwrap_or_default().to_string_lossy()
}

/// Whether `p` names a compressed frame file (`0002.obj.gz`): a frame format's
/// extension, then a compressor's.
pub(crate) fn is_compressed_frame(p: &Path) -> bool {
    const COMPRESSED: [&str; 9] = ["gz", "bz2", "xz", "zst", "lz4", "lzma", "z", "zip", "7z"];
    let compressed = p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    compressed.is_some_and(|e| COMPRESSED.contains(&e.as_str())) && Format::from_path(&p.with_extension("")).is_some()
}

/// The frame files of a source, in frame order: for a directory, its `.obj`, `.ply`
/// and `.off` files (any case) in natural order, hidden files left out.
pub fn frame_files(source: &SequenceSource) -> Result<Vec<PathBuf>, IoError> {
    match source {
        SequenceSource::Files(f) if f.is_empty() => Err(IoError::NoFrames { path: PathBuf::from("(empty file list)") }),
        SequenceSource::Files(f) => Ok(f.clone()),
        SequenceSource::Directory(dir) => {
            let rd = std::fs::read_dir(dir).map_err(|source| IoError::Read { path: dir.clone(), source })?;
            let mut files: Vec<PathBuf> = Vec::new();
            for entry in rd {
                let p = entry.map_err(|source| IoError::Read { path: dir.clone(), source })?.path();
                if file_name(&p).starts_with('.') {
                    continue; // hidden, as a shell's `*.obj` leaves it (macOS's `._0001.obj`)
                }
                if Format::from_path(&p).is_none() {
                    if is_compressed_frame(&p) {
                        // Skipped, it would drop its frame from the middle of the sequence.
                        return Err(IoError::CompressedFrame { path: p });
                    }
                    continue;
                }
                // A frame-named entry that is not a readable regular file is an error,
                // never skipped: the sequence would silently lose a frame.
                check_regular(&p)?;
                files.push(p);
            }
            if files.is_empty() {
                return Err(IoError::NoFrames { path: dir.clone() });
            }
            files.sort_by(|a, b| natural_cmp(&file_name(a), &file_name(b)));
            // Two names of one frame need not sort side by side (another name may fall
            // between them): each name's key is checked against all before it.
            let mut seen: HashMap<String, String> = HashMap::new();
            for p in &files {
                let name = file_name(p).into_owned();
                if let Some(first) = seen.insert(frame_key(p), name.clone()) {
                    return Err(IoError::AmbiguousFrames { dir: dir.clone(), first, second: name });
                }
            }
            // Names that are decimal numbers of unequal fractions (times, say) sort one way
            // by their runs of digits and the other read as numbers: refused, as a guess.
            if let Some(w) = files.windows(2).find(|w| decimal_cmp(&file_name(&w[0]), &file_name(&w[1])).is_gt()) {
                let (first, second) = (file_name(&w[0]).into_owned(), file_name(&w[1]).into_owned());
                return Err(IoError::AmbiguousOrder { dir: dir.clone(), first, second });
            }
            Ok(files)
        }
    }
}

/// Reads a temporally coherent sequence: every frame must have frame 0's vertex count
/// and exactly its face list. Frames are parsed in parallel, each checked against frame
/// 0 and reduced to its points as soon as it is parsed (so only the frames in flight
/// hold their text and polygon lists); the first error in frame order is reported.
pub fn read_sequence(source: &SequenceSource, options: &ReadOptions) -> Result<LoadedSequence, IoError> {
    let files = frame_files(source)?;
    let (first, format) = read_raw(&files[0])?;
    // Frame 0's surface first: a bad mesh is an error before any other frame is read.
    let surface = surface(&files[0], &first, first.triangles(&files[0], options.polygons)?)?;
    let faces0 = surface.faces();
    let v0 = first.positions.len();
    let mut points: Vec<Vec<Vector3<f64>>> = vec![to_points(&first)];
    drop(first);
    let rest: Vec<Result<Vec<Vector3<f64>>, IoError>> = files[1..]
        .par_iter()
        .enumerate()
        .map(|(i, path)| {
            let k = i + 1;
            let (raw, _) = read_raw(path)?;
            let incoherent = |message: String| IoError::Incoherent { path: path.clone(), frame: k, message };
            if raw.positions.len() != v0 {
                return Err(incoherent(format!(
                    "{} vertices, but frame 0 ({}) has {v0}",
                    raw.positions.len(),
                    files[0].display()
                )));
            }
            let faces = raw.triangles(path, options.polygons)?;
            if faces.len() != faces0.len() {
                return Err(incoherent(format!("{} faces, but frame 0 has {}", faces.len(), faces0.len())));
            }
            if let Some(f) = (0..faces.len()).find(|&f| faces[f] != faces0[f]) {
                return Err(incoherent(format!(
                    "face {f} is {:?}, but in frame 0 it is {:?} (0-based vertex ids): frames must share one face list",
                    faces[f], faces0[f]
                )));
            }
            Ok(to_points(&raw))
        })
        .collect();
    for frame in rest {
        points.push(frame?);
    }
    let geometry_err = |e| IoError::Geometry { context: describe(source, &files, &e), source: e };
    let mut sequence = Sequence::new(surface, points).map_err(geometry_err)?;
    sequence = match &options.times {
        FrameTimes::Indices => sequence,
        FrameTimes::List(t) => sequence.with_times(t.clone()).map_err(geometry_err)?,
        FrameTimes::FrameRate(fps) => sequence.with_frame_rate(*fps).map_err(geometry_err)?,
    };
    Ok(LoadedSequence { sequence, files, format })
}

/// What a geometry error is about: the frame's file where it names a frame, else the
/// sequence (its directory, its one file, or its first and last files).
fn describe(source: &SequenceSource, files: &[PathBuf], e: &GeometryError) -> String {
    let frame = match e {
        GeometryError::NonFiniteCoordinate { frame, .. }
        | GeometryError::CoordinateOutOfRange { frame, .. }
        | GeometryError::VertexCount { frame, .. }
        | GeometryError::DegenerateEdge { frame, .. }
        | GeometryError::DegenerateFace { frame, .. } => Some(*frame),
        _ => None,
    };
    match (frame.and_then(|k| files.get(k)), source) {
        (Some(file), _) => file.display().to_string(),
        (None, SequenceSource::Directory(dir)) => dir.display().to_string(),
        (None, SequenceSource::Files(_)) => match files {
            [one] => one.display().to_string(),
            [first, .., last] => format!("{} .. {}", first.display(), last.display()),
            [] => String::new(),
        },
    }
}
