//! Reading a sequence argument: a directory of frames, one file, or frame times.

use anyhow::{Context, Result};
use clap::Args;
use spacetime_dec::{Weighting, WeightingKind};
use spacetime_geometry::{Metric, Sequence};
use spacetime_io::{read_sequence, FrameTimes, Inputs, LoadedSequence, Polygons, ReadOptions, SequenceSource};
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};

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
    #[arg(long, value_delimiter = ',', value_parser = number, conflicts_with = "fps", allow_hyphen_values = true)]
    pub times: Option<Vec<f64>>,
    /// Frame rate: t^k = k / FPS.
    #[arg(long, value_parser = number)]
    pub fps: Option<f64>,
    /// Fan-triangulate faces with more than three vertices instead of refusing them.
    #[arg(long)]
    pub triangulate: bool,
}

/// A real option value, spaces around it allowed (as in a list: `--times "0, 0.5, 1"`).
/// A literal beyond `f64`'s range is an error naming it (`1e400` read as `inf`, and
/// `1e-400` as `0`, which the value's own check then called "got inf" or "got 0": values
/// never typed); `inf` and `nan` spelled out pass on to that check.
pub fn number(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let x: f64 = t.parse().map_err(|e| match t.starts_with('-') {
        // A list option (`--times`, `--hks`) takes any value starting with '-': one that
        // is no number is most likely the next option.
        true => format!("'{t}' is not a number: is the option's value missing?"),
        false => format!("{e}"),
    })?;
    let mantissa = t.split(['e', 'E']).next().unwrap_or(t);
    if mantissa.bytes().any(|b| (b'1'..=b'9').contains(&b)) {
        if x.is_infinite() {
            return Err(format!("{t} is beyond the range of a double (magnitude at most 1.8e308)"));
        }
        if x == 0.0 {
            return Err(format!("{t} is nearer 0 than any double but 0 (4.9e-324) and would read as 0"));
        }
    }
    Ok(x)
}

/// A frame or vertex id of a comma-separated list (`--fixed-frames 0, 4`): a whole
/// number from 0, spaces around it allowed; `-1` and `1.5` are named as what they are
/// (Rust's parser said "invalid digit found in string").
pub fn id(s: &str) -> Result<usize, String> {
    let t = s.trim();
    match parse_whole(t) {
        Ok(n) => usize::try_from(n).map_err(|_| format!("{t} is beyond the largest id, {}", usize::MAX)),
        Err(NotWhole::Negative) => Err(format!("{t} is negative; ids count from 0")),
        Err(NotWhole::Fraction) => Err(format!("{t} is not a whole number; ids are 0, 1, 2, ...")),
        Err(NotWhole::TooLarge) => Err(format!("{t} is beyond the largest id, {}", usize::MAX)),
        Err(NotWhole::Other(why)) => Err(format!("'{t}' is not an id ({why})")),
    }
}

/// The parser of a whole-number option (`--steps`, `--seed`, `--count`, `--size`, ...)
/// within `range`, which its type `T` holds: a negative value, a fraction and a value
/// outside the range (beyond the type's too) are each named so, with the range. Rust's
/// parser said "invalid digit found in string" for `-1` and "number too large to fit in
/// target type" beyond the type.
pub fn whole<T>(range: RangeInclusive<u64>) -> impl Fn(&str) -> Result<T, String> + Clone + Send + Sync + 'static
where
    T: TryFrom<u64> + Clone + Send + Sync + 'static,
{
    move |s: &str| {
        let t = s.trim();
        let (lo, hi) = (*range.start(), *range.end());
        let why = match parse_whole(t) {
            Ok(n) if range.contains(&n) => return T::try_from(n).map_err(|_| format!("{t} is not in {lo}..={hi}")),
            Ok(_) | Err(NotWhole::TooLarge) => "is not in",
            Err(NotWhole::Negative) => "is negative: a whole number in",
            Err(NotWhole::Fraction) => "is not a whole number: one in",
            Err(NotWhole::Other(why)) => return Err(format!("'{t}' is not a whole number ({why})")),
        };
        Err(format!("{t} {why} {lo}..={hi}"))
    }
}

/// Why a text is no whole number from 0 to `u64::MAX` in digits.
enum NotWhole {
    Negative,
    Fraction,
    /// Digits beyond `u64::MAX`.
    TooLarge,
    Other(String),
}

/// `t` as a whole number from 0 to `u64::MAX` written in digits, or what it is instead.
fn parse_whole(t: &str) -> Result<u64, NotWhole> {
    let e = match t.parse::<u64>() {
        Ok(n) => return Ok(n),
        Err(e) => e,
    };
    let digits = t.strip_prefix('+').unwrap_or(t);
    if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) {
        return Err(NotWhole::TooLarge);
    }
    Err(match t.parse::<f64>() {
        Ok(x) if x < 0.0 || t.starts_with('-') => NotWhole::Negative,
        Ok(x) if x.fract() != 0.0 => NotWhole::Fraction,
        Ok(_) => NotWhole::Other("write it in digits".into()),
        Err(_) => NotWhole::Other(e.to_string()),
    })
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
            let files: Vec<PathBuf> = std::iter::once(self.seq.clone()).chain(self.more.iter().cloned()).collect();
            if let Some(dir) = files.iter().find(|f| f.is_dir()) {
                // Read as a frame, it was "unknown mesh format".
                anyhow::bail!("{}: is a directory; with --then, SEQ and every --then are frame files", dir.display());
            }
            SequenceSource::Files(files)
        };
        let times = match (&self.times, self.fps) {
            (Some(t), _) => FrameTimes::List(t.clone()),
            (None, Some(f)) => FrameTimes::FrameRate(f),
            (None, None) => FrameTimes::Indices,
        };
        let polygons = if self.triangulate { Polygons::FanTriangulate } else { Polygons::Refuse };
        let by_position = !matches!(times, FrameTimes::List(_)) && self.more.is_empty();
        let loaded = read_sequence(&source, &ReadOptions { polygons, times })?;
        if let Some(line) = by_position.then(|| spacetime_io::numbering_gap(&loaded.files)).flatten() {
            eprintln!("note: {}: {line}", self.seq.display());
        }
        Ok(loaded)
    }
}

/// Records a loaded sequence's directory and frame files as inputs (`label`: how errors
/// name it, e.g. `sequence`).
pub fn add_inputs(inputs: &mut Inputs, args: &SequenceArgs, loaded: &LoadedSequence, label: &str) {
    inputs.add_sequence(&args.seq, &loaded.files, label);
}

/// Loads `input` and, where given, the sequence at `compare` (default times), recording
/// both as inputs.
pub fn load_with_compare(
    input: &SequenceArgs,
    compare: Option<&std::path::Path>,
    inputs: &mut Inputs,
) -> Result<(Sequence, Option<Sequence>)> {
    let loaded = input.load()?;
    add_inputs(inputs, input, &loaded, "sequence");
    let compared = match compare {
        Some(other) => {
            let c_args = SequenceArgs::from_path(other.to_path_buf());
            let c = c_args.load()?;
            add_inputs(inputs, &c_args, &c, "compared sequence");
            Some(c.sequence)
        }
        None => None,
    };
    Ok((loaded.sequence, compared))
}

/// Creates the output directory `dir` (and its parents), refusing a path that exists
/// and is not a directory, and a new one named `-` or as a mesh file.
pub fn create_output_dir(outputs: &mut spacetime_io::Outputs, dir: &std::path::Path, what: &str) -> Result<()> {
    spacetime_io::check_directory_output(dir, what)?;
    if let Ok(m) = std::fs::metadata(dir) {
        if !m.is_dir() {
            anyhow::bail!("{}: exists and is not a directory; give --out a directory (new or existing)", dir.display());
        }
    }
    outputs.create_dir_all(dir).with_context(|| format!("cannot create the directory {}", dir.display()))
}

/// The metric `Diag(alpha, 1, 1, 1)`: exactly one of an absolute and a relative alpha.
#[derive(Args, Debug, Clone)]
#[group(required = true, multiple = false)]
pub struct MetricArgs {
    /// Absolute alpha of the metric Diag(alpha, 1, 1, 1).
    #[arg(long, value_parser = number)]
    pub alpha: Option<f64>,
    /// Relative alpha a: alpha = a * (mean spatial edge length / mean time step)^2.
    #[arg(long, value_parser = number)]
    pub alpha_relative: Option<f64>,
}

impl MetricArgs {
    /// The metric for `seq`, read from `name` (a relative alpha is taken on `seq`, and
    /// its errors name it).
    pub fn metric(&self, seq: &Sequence, name: &Path) -> Result<Metric> {
        Ok(match (self.alpha, self.alpha_relative) {
            (Some(a), _) => Metric::new(a)?,
            (None, Some(a)) => Metric::relative(a, seq).with_context(|| name.display().to_string())?,
            (None, None) => anyhow::bail!("give --alpha or --alpha-relative"),
        })
    }
}

/// Stiffness weights: the DEC operator, or a comparison scheme of docs/editing.md.
#[derive(Args, Debug, Clone)]
pub struct WeightArgs {
    /// Stiffness weights: the DEC operator, or a comparison scheme.
    #[arg(long, value_enum, default_value = "dec")]
    pub weights: WeightingKind,
    /// Gaussian width in frames, for --weights gaussian-temporal [default: 1].
    #[arg(long, value_parser = number)]
    pub beta: Option<f64>,
}

impl WeightArgs {
    /// The weighting asked for; a `--beta` for weights without a width is an error (it
    /// would be ignored).
    pub fn weighting(&self) -> Result<Weighting> {
        self.weights.with_given_beta(self.beta).ok_or_else(|| {
            anyhow::anyhow!(
                "--beta applies only to --weights gaussian-temporal (the {} weights have no width)",
                self.weights
            )
        })
    }
}

/// Where a command that writes a whole sequence puts its frames and its report.
#[derive(clap::Args)]
pub struct FrameOutputArgs {
    /// Output directory: each frame under its input file's name and in its format (never the
    /// input's directory; all frames are written or none).
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// Write the report (JSON) here (never an input or one of the written frames).
    #[arg(long)]
    pub report: Option<std::path::PathBuf>,
    /// Write into --out even where it already holds other frame files (by default
    /// refused: they would join the written sequence when it is read back).
    #[arg(long)]
    pub force: bool,
    /// Also write --out/view.html: the browser viewer of the result beside the input,
    /// coloured by its displacement from it (see `spacetime view`).
    #[arg(long)]
    pub view: bool,
}

impl FrameOutputArgs {
    /// Checks a write of frames `names` of `seq`, the report and the viewer against
    /// `inputs`: none may replace an input, the report may not be the output directory or
    /// where a frame goes and needs its directory, and the viewer of `seq` and its result
    /// must fit one page.
    pub fn check(&self, inputs: &Inputs, names: &[String], seq: &spacetime_geometry::Sequence) -> Result<()> {
        inputs.check_output_dir(&self.out, names, self.force)?;
        if self.view {
            inputs.check_output(&self.view_path())?;
            spacetime_viz::check_viewer_size(seq.n_frames(), seq.n_vertices(), 2).context("--view")?;
        }
        if let Some(report) = &self.report {
            inputs.check_output(report)?;
            let r = spacetime_io::resolve_path(report);
            let out = spacetime_io::resolve_path(&self.out);
            if r == out {
                anyhow::bail!("{}: is the output directory (--out); give the report a file path", report.display());
            }
            // Its directory exists, or is --out, which the write creates (reached without
            // `..`, which the system resolves through directories that must exist).
            let dotdot = report.components().any(|c| c == std::path::Component::ParentDir);
            if r.parent() != Some(out.as_path()) || dotdot {
                spacetime_io::check_parent_exists(report)?;
            }
            if let Some(name) = names.iter().find(|n| spacetime_io::resolve_path(&self.out.join(n)) == r) {
                anyhow::bail!("{}: is where frame '{name}' is written; give the report another path", report.display());
            }
            if self.view && spacetime_io::resolve_path(&self.view_path()) == r {
                anyhow::bail!("{}: is where --view writes the viewer; give the report another path", report.display());
            }
        }
        Ok(())
    }

    /// Where `--view` writes the viewer.
    pub fn view_path(&self) -> PathBuf {
        self.out.join("view.html")
    }

    /// Writes `result`'s frames under `names`, with `--view` the viewer of `result`
    /// beside `input` (read from `input_path`), and with `--report` the text `report`
    /// gives once those are staged: all or none ([`spacetime_io::Outputs`]), so a failure
    /// (a full disk) leaves every earlier file as it was, never new frames beside an
    /// earlier run's report. Without `--view`, a viewer already there is from an earlier
    /// run and shows that run's frames, not these: a note says so (as `spectrum` notes
    /// its stale pictures).
    pub fn write(
        &self,
        names: &[String],
        (input, input_path): (&spacetime_geometry::Sequence, &std::path::Path),
        result: &spacetime_geometry::Sequence,
        report: impl FnOnce() -> Result<String>,
    ) -> Result<()> {
        let mut outputs = spacetime_io::Outputs::new();
        let options = spacetime_io::FrameWriteOptions { force: self.force };
        outputs.add_frames_by_name(&self.out, names, result, &options)?;
        if self.view {
            let page = crate::commands::view::view_page(
                (input, input_path),
                Some((result, &self.out)),
                spacetime_viz::ViewerColour::Displacement,
            )?;
            outputs.add(&self.view_path(), page.as_bytes())?;
        }
        if let Some(path) = &self.report {
            outputs.add(path, report()?.as_bytes())?;
        }
        outputs.commit()?;
        note_other_frames(&self.out, names, self.force);
        if !self.view && self.view_path().exists() {
            let stale = self.view_path();
            eprintln!("note: {} is from an earlier run; this one did not write it (--view does)", stale.display());
        }
        Ok(())
    }
}

/// After a `--force` write of frames `names` into `dir`, says on standard error which
/// other frame files there will join them when the directory is read back.
pub fn note_other_frames(dir: &std::path::Path, names: &[String], force: bool) {
    if let Some(line) = force.then(|| spacetime_io::joining_frames(dir, names)).flatten() {
        eprintln!("note: {line}");
    }
}
