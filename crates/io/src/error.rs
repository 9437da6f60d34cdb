//! Read and write errors: each names the file, and the line or element, at fault.

use spacetime_geometry::GeometryError;
use spacetime_topology::TopologyError;
use std::path::PathBuf;
use thiserror::Error;

/// Where in a file a problem is: a text line, or an element of a binary file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// A 1-based line of a text file.
    Line(usize),
    /// The `index`-th (0-based) element of kind `element` (`vertex`, `face`, ...).
    Element {
        /// The element kind.
        element: String,
        /// Its 0-based index.
        index: usize,
    },
    /// The file as a whole.
    File,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::Line(l) => write!(f, "line {l}"),
            Location::Element { element, index } => write!(f, "{element} {index}"),
            Location::File => write!(f, "file"),
        }
    }
}

/// Why a mesh or a sequence could not be read or written.
#[derive(Debug, Error)]
pub enum IoError {
    /// The path does not exist or cannot be read.
    #[error("cannot read {path}: {}", os_reason(source))]
    Read {
        /// The path.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file's contents are malformed.
    #[error("{path}: {location}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Where.
        location: Location,
        /// What is wrong.
        message: String,
    },
    /// A face has more than three vertices (and fan triangulation was not asked for).
    #[error("{path}: {location}: face {face} has {count} vertices; only triangles are supported (ask for fan triangulation, e.g. --triangulate)")]
    NotTriangle {
        /// The file.
        path: PathBuf,
        /// Where.
        location: Location,
        /// The 0-based face index.
        face: usize,
        /// Its vertex count.
        count: usize,
    },
    /// The triangle list is not a valid 2-manifold.
    #[error("{path}: {source}{at}")]
    Topology {
        /// The file.
        path: PathBuf,
        /// The topological problem.
        source: TopologyError,
        /// Where the faces or vertex it names stand in the file (`" (face 3: line 8)"`,
        /// [`RawMesh::locate`](crate::RawMesh::locate)), or empty.
        at: String,
    },
    /// Frames of a sequence disagree (vertex count or face list).
    #[error("{path} (frame {frame}): {message}")]
    Incoherent {
        /// The frame's file.
        path: PathBuf,
        /// The 0-based frame index.
        frame: usize,
        /// What differs from frame 0.
        message: String,
    },
    /// Two frame files of a directory name the same frame: their names agree but for
    /// the zeros that pad their numbers, or for their format (`1.obj` and `01.obj`,
    /// `7.obj` and `7.ply`), so which comes first is a guess.
    #[error("{dir}: {first} and {second} name the same frame (their names differ only in zero padding or format): remove or rename one, or list the frames in order with --then")]
    AmbiguousFrames {
        /// The directory.
        dir: PathBuf,
        /// The first of the two names, in natural order.
        first: String,
        /// The second.
        second: String,
    },
    /// Two frame files whose order by runs of digits (`0.5.obj`, `0.25.obj`) is not
    /// their order read as decimal numbers (`0.25`, `0.5`), so which is meant is a guess.
    #[error("{dir}: {first} comes before {second} by their runs of digits, after it read as decimal numbers: which order is meant is a guess; write the numbers' fractions with one count of digits (0.50, 0.25), or list the frames in order with --then")]
    AmbiguousOrder {
        /// The directory.
        dir: PathBuf,
        /// The first of the two names, in natural order.
        first: String,
        /// The second.
        second: String,
    },
    /// A directory holds a compressed frame file, which is not read: skipped, it would
    /// drop its frame from the sequence.
    #[error("{path}: compressed frame files are not read: decompress it (gunzip, unxz, ...) or move it out of the directory; the sequence would lose its frame")]
    CompressedFrame {
        /// The file.
        path: PathBuf,
    },
    /// A directory holds no frame file.
    #[error("{path}: no frame files (.obj, .ply or .off) in this directory")]
    NoFrames {
        /// The directory.
        path: PathBuf,
    },
    /// A file's extension names no supported format.
    #[error("{path}: unknown mesh format (expected .obj, .ply or .off)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// Positions or times are not valid.
    #[error("{context}: {source}")]
    Geometry {
        /// Which input.
        context: String,
        /// The problem.
        source: GeometryError,
    },
    /// An output path was refused before anything was written: it names an input, or
    /// a node that is not a regular file, or a directory that already holds frames.
    #[error("{path}: {message}")]
    Output {
        /// The output path.
        path: PathBuf,
        /// Why it is refused.
        message: String,
    },
    /// An input is not a regular file (a FIFO or a device would be read forever), or
    /// a directory entry is a dangling or looping symbolic link.
    #[error("{path}: {message}")]
    NotRegular {
        /// The input path.
        path: PathBuf,
        /// What it is instead.
        message: String,
    },
    /// A value to be written is not finite, or beyond what the format can hold.
    #[error("{path}: {message}")]
    Unwritable {
        /// The output path.
        path: PathBuf,
        /// Which value, and the range that works.
        message: String,
    },
    /// A signal (Ctrl-C, say) came while outputs were staged: the staged files are
    /// removed, no output is put in place (docs/file-formats.md).
    #[error("interrupted by {signal} before the outputs were in place: none was written, and every earlier file is as it was")]
    Interrupted {
        /// The signal's name (`SIGINT`).
        signal: &'static str,
    },
    /// A file could not be written (nothing was left behind).
    #[error("cannot write {path}: {}", os_reason(source))]
    Write {
        /// The path.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
}

/// An operating-system error in words, without the trailing `(os error N)`.
pub(crate) fn os_reason(e: &std::io::Error) -> String {
    let s = e.to_string();
    let s = match s.find(" (os error") {
        Some(p) => s[..p].to_string(),
        None => s,
    };
    let mut c = s.chars();
    match c.next() {
        Some(first) => first.to_lowercase().chain(c).collect(),
        None => s,
    }
}

impl IoError {
    pub(crate) fn parse(path: &std::path::Path, location: Location, message: impl Into<String>) -> Self {
        IoError::Parse { path: path.to_path_buf(), location, message: message.into() }
    }
}

/// An error and its causes on one line, each cause once: a cause whose text is already
/// in the message is left out (typed errors name their source in their own words), and
/// so are operating-system errors, which every error here gives with its path. Line
/// breaks become spaces and other control characters (from a file name or a quoted
/// token) are written escaped (`\u{1b}`), so a terminal shows one plain line. The CLI
/// prints this after `error: `; the Python package raises it.
pub fn error_line(e: &(dyn std::error::Error + 'static)) -> String {
    let mut msg = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        if c.downcast_ref::<std::io::Error>().is_none() {
            let text = c.to_string();
            if !msg.contains(&text) {
                msg = format!("{msg}: {text}");
            }
        }
        cause = c.source();
    }
    plain_line(&msg)
}

/// `text` as one plain terminal line: line breaks become spaces, other control
/// characters (from a file name) are written escaped (`\u{1b}`).
pub fn plain_line(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            '\n' | '\r' => " ".to_string(),
            c if c.is_control() => c.escape_debug().to_string(),
            c => c.to_string(),
        })
        .collect()
}
