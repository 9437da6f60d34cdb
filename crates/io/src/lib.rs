//! Files in and out: mesh sequences as directories (or lists) of frame files, and
//! single static meshes.
//!
//! Formats: OBJ (`v`/`f`), PLY (ascii, binary little- and big-endian) and, for static
//! meshes, OFF. Every error names the file and the line (text) or element (binary) at
//! fault; a frame that disagrees with frame 0 names the frame and the first face or
//! count that differs. Writes are atomic: a temporary file in the target directory,
//! renamed into place once complete, so nothing half-written is ever left behind.
//!
//! | concept (docs/file-formats.md) | item |
//! |---|---|
//! | a sequence from a directory or a file list, frame times | [`read_sequence`], [`SequenceSource`], [`FrameTimes`] |
//! | one mesh file, its raw polygons | [`read_mesh`], [`read_raw`], [`RawMesh`] |
//! | OBJ, PLY (ascii, binary), OFF: parse and write | [`parse_obj`], [`parse_ply`], [`parse_off`], [`obj_string`], [`ply_bytes`], [`off_string`] |
//! | frames written all or nothing | [`write_frames`] |
//! | one file written atomically (whole or not at all) | [`write_atomic`], [`write_atomic_with`] |
//! | files written together, all or none, Ctrl-C included | [`Outputs`], [`interrupt`] |
//! | no output replaces an input (links, `..`, hard links) | [`Inputs`], [`check_replaceable`], [`check_frame_targets`] |
//! | frame files in natural order (`1, 2, ..., 10`) | [`natural_cmp`], [`frame_files`] |
//! | `spacetime info`: counts, topology, motion | [`SequenceInfo`] |
//! | scipy's `.npz` sparse layout, Matrix Market | [`write_npz`], [`write_matrix_market`] |
//! | an error and its causes on one printable line | [`error_line`], [`IoError`] |
//!
//! ```no_run
//! use spacetime_io::{read_sequence, SequenceSource, ReadOptions};
//! let seq = read_sequence(&SequenceSource::Directory("frames/".into()), &ReadOptions::default())?;
//! println!("{} frames of {} vertices", seq.sequence.n_frames(), seq.sequence.n_vertices());
//! # Ok::<(), spacetime_io::IoError>(())
//! ```

mod error;
mod first_error;
mod guard;
mod info;
pub mod interrupt;
mod natural;
mod obj;
mod off;
mod ply;
mod raw;
mod read;
mod write;

pub use error::{error_line, plain_line, IoError, Location};
pub use guard::{
    check_directory_output, check_frame_targets, check_parent_exists, check_replaceable, joining_frames,
    other_frame_files, output_format, resolve_path, Inputs,
};
pub use info::{BoundingBox, SequenceInfo, SlabMotion, Stats};
pub use natural::{natural_cmp, numbering_gap};
pub use obj::{obj_string, parse_obj};
pub use off::{off_string, parse_off};
pub use ply::{parse_ply, ply_bytes, PlyEncoding};
pub use raw::{Polygons, RawMesh};
pub use read::{
    file_names, frame_files, output_names, read_mesh, read_raw, read_regular, read_sequence, read_text, FrameTimes,
    LoadedMesh, LoadedSequence, ReadOptions, SequenceSource,
};
pub use write::{
    write_atomic, write_atomic_with, write_frames, write_frames_by_name, write_matrix_market, write_mesh, write_npz,
    FrameFormat, FrameWriteOptions, Outputs, MATRIX_FORMATS,
};

use std::path::Path;

/// A mesh file format, chosen by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Wavefront OBJ.
    Obj,
    /// Stanford PLY (any encoding).
    Ply,
    /// Object File Format.
    Off,
}

impl Format {
    /// Every format.
    pub const ALL: [Format; 3] = [Format::Obj, Format::Ply, Format::Off];

    /// The format named by `path`'s extension (case-insensitive).
    pub fn from_path(path: &Path) -> Option<Self> {
        Self::from_extension(&path.extension()?.to_str()?.to_ascii_lowercase())
    }

    /// The format whose [`extension`](Format::extension) is `ext` (lowercase, no dot).
    pub fn from_extension(ext: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.extension() == ext)
    }

    /// The extension of the format's files, lowercase, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Obj => "obj",
            Format::Ply => "ply",
            Format::Off => "off",
        }
    }

    /// The format's name: `OBJ`, `PLY`, `OFF`.
    pub fn name(self) -> &'static str {
        match self {
            Format::Obj => "OBJ",
            Format::Ply => "PLY",
            Format::Off => "OFF",
        }
    }
}
