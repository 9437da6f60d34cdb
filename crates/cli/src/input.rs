//! Reading a sequence argument: a directory of frames, one file, or frame times.

use anyhow::Result;
use clap::Args;
use spacetime_io::{
    read_sequence, Format, FrameFormat, FrameTimes, Inputs, LoadedSequence, PlyEncoding, ReadOptions, SequenceSource,
};
use std::path::PathBuf;

/// How to read a sequence (shared by every command that takes one).
#[derive(Args, Debug, Clone)]
pub struct SequenceArgs {
    /// A directory of frame files (.obj, .ply or .off, in natural order: 1, 2, ..., 10), or a
    /// single frame file.
    pub seq: PathBuf,
    /// More frame files after SEQ, in this order (SEQ is then the first file).
    #[arg(long = "then", value_name = "FILE", num_args = 1..)]
    pub more: Vec<PathBuf>,
    /// Frame times, comma separated and strictly increasing (default: 0, 1, 2, ...).
    #[arg(long, value_delimiter = ',', conflicts_with = "fps", allow_hyphen_values = true)]
    pub times: Option<Vec<f64>>,
    /// Frame rate: t^k = k / FPS.
    #[arg(long, allow_negative_numbers = true)]
    pub fps: Option<f64>,
    /// Fan-triangulate faces with more than three vertices instead of refusing them.
    #[arg(long)]
    pub triangulate: bool,
}

impl SequenceArgs {
    /// A plain path, with default times.
    pub fn from_path(seq: PathBuf) -> Self {
        Self { seq, more: Vec::new(), times: None, fps: None, triangulate: false }
    }

    /// Reads and validates the sequence.
    pub fn load(&self) -> Result<LoadedSequence> {
        let source = if self.more.is_empty() {
            if std::fs::symlink_metadata(&self.seq).is_err() {
                anyhow::bail!("{}: no such file or directory", self.seq.display());
            }
            SequenceSource::from_path(&self.seq)
        } else {
            SequenceSource::Files(std::iter::once(self.seq.clone()).chain(self.more.iter().cloned()).collect())
        };
        let times = match (&self.times, self.fps) {
            (Some(t), _) => FrameTimes::List(t.clone()),
            (None, Some(f)) => FrameTimes::FrameRate(f),
            (None, None) => FrameTimes::Indices,
        };
        Ok(read_sequence(&source, &ReadOptions { triangulate: self.triangulate, times })?)
    }
}

/// Records a loaded sequence's directory and frame files as inputs (`label`: how errors
/// name it, e.g. `sequence`).
pub fn add_inputs(inputs: &mut Inputs, args: &SequenceArgs, loaded: &LoadedSequence, label: &str) {
    inputs.add_sequence(&args.seq, &loaded.files, label);
}

/// The format a command writes a sequence read in `format` back in: the same, PLY as
/// binary (every bit kept).
pub fn output_format(format: Format) -> FrameFormat {
    match format {
        Format::Obj => FrameFormat::Obj,
        Format::Ply => FrameFormat::Ply(PlyEncoding::BinaryLittleEndian),
        Format::Off => FrameFormat::Off,
    }
}
