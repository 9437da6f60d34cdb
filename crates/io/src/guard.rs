//! What may be written: outputs are checked against every input before anything is
//! written, and only regular files are ever created or replaced.
//!
//! | guarantee | where |
//! |---|---|
//! | no output names an input (through symlinks, `..`, hard links: compared by file identity) | [`Inputs::check_output`], [`Inputs::check_output_dir`] |
//! | an existing output is a regular file (never a directory, FIFO, device or socket) | [`check_replaceable`], called by every writer |
//! | a sequence is written into a directory that holds no other frame files, unless forced | [`check_frame_targets`] |
//! | two frames never share an output name | [`check_frame_targets`] |
//! | a written sequence reads back in its frame order, each frame once (natural order, no two names of one frame, none differing only in case) | [`check_frame_targets`] |
//! | a new output directory is not named `-` or as a mesh file (`bar.obj`), nor goes up (`..`) out of a directory still to be created | [`check_directory_output`] |
//!
//! ```
//! use spacetime_io::Inputs;
//! let dir = tempfile::tempdir()?;
//! let frame = dir.path().join("0000.obj");
//! std::fs::write(&frame, "v 0 0 0\n")?;
//! let mut inputs = Inputs::default();
//! inputs.add(&frame, "frame 0 of the sequence");
//! // The same file through `..` is still the input.
//! let alias = dir.path().join("sub/../0000.obj");
//! std::fs::create_dir(dir.path().join("sub"))?;
//! assert!(inputs.check_output(&alias).is_err());
//! assert!(inputs.check_output(&dir.path().join("W.mtx")).is_ok());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::error::IoError;
use crate::natural::{decimal_cmp, frame_key, natural_cmp};
use crate::Format;
use std::cmp::Ordering;
use std::collections::HashMap;
use std::fs::Metadata;
use std::path::{Path, PathBuf};

/// A file's identity: device and inode on Unix (so hard links and every alias of a
/// path compare equal), the canonical path elsewhere.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Identity {
    #[cfg(unix)]
    dev_ino: (u64, u64),
    #[cfg(not(unix))]
    canonical: PathBuf,
}

fn identity(path: &Path) -> Option<Identity> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let m = std::fs::metadata(path).ok()?;
        Some(Identity { dev_ino: (m.dev(), m.ino()) })
    }
    #[cfg(not(unix))]
    {
        Some(Identity { canonical: std::fs::canonicalize(path).ok()? })
    }
}

/// What kind of file system node `m` is, in words (for errors).
pub(crate) fn node_kind(m: &Metadata) -> &'static str {
    let t = m.file_type();
    if t.is_dir() {
        return "a directory";
    }
    if t.is_file() {
        return "a regular file";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_socket() {
            return "a socket";
        }
        if t.is_block_device() || t.is_char_device() {
            return "a device";
        }
    }
    "not a regular file"
}

fn output_error(path: &Path, message: impl Into<String>) -> IoError {
    IoError::Output { path: path.to_path_buf(), message: message.into() }
}

/// The format an output file's extension names (case-insensitive), among `formats`:
/// `(extension, format)` pairs, the extension without its dot. Any other extension, or
/// none, is an error saying what to name the file: bytes of one format under another's
/// extension (a PNG as `film.jpg`, Matrix Market text as `W.npy`) mislead whatever
/// opens them.
///
/// ```
/// use std::path::Path;
/// let matrices = [("mtx", "Matrix Market"), ("npz", "scipy's save_npz")];
/// let f = spacetime_io::output_format(Path::new("out/W.NPZ"), &matrices, "a matrix").unwrap();
/// assert_eq!(f, "npz");
/// let e = spacetime_io::output_format(Path::new("W.npy"), &matrices, "a matrix").unwrap_err();
/// assert_eq!(
///     e.to_string(),
///     "W.npy: a matrix is written as Matrix Market (.mtx) or scipy's save_npz (.npz): name the file so (not .npy)"
/// );
/// ```
pub fn output_format<'a>(path: &Path, formats: &[(&'a str, &str)], what: &str) -> Result<&'a str, IoError> {
    let ext = path.extension().map(|e| e.to_string_lossy());
    if let Some(&(found, _)) = formats.iter().find(|(e, _)| ext.as_deref().is_some_and(|x| x.eq_ignore_ascii_case(e))) {
        return Ok(found);
    }
    // Each format once, with its extensions: "HTML (.html or .htm)".
    let mut named: Vec<(&str, Vec<String>)> = Vec::new();
    for &(e, f) in formats {
        match named.iter_mut().find(|(g, _)| *g == f) {
            Some((_, exts)) => exts.push(format!(".{e}")),
            None => named.push((f, vec![format!(".{e}")])),
        }
    }
    let named: Vec<String> = named.iter().map(|(f, exts)| format!("{f} ({})", exts.join(" or "))).collect();
    let not = match ext {
        Some(x) => format!("not .{x}"),
        None => "it has no extension".to_string(),
    };
    Err(output_error(path, format!("{what} is written as {}: name the file so ({not})", named.join(" or "))))
}

/// The directory a file written to `path` goes in (`.` for a bare name): an error
/// where it does not exist or is not a directory.
pub fn check_parent_exists(path: &Path) -> Result<&Path, IoError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        let message = if dir.exists() { "its parent is not a directory" } else { "its directory does not exist" };
        return Err(output_error(path, message));
    }
    Ok(dir)
}

/// Where a write to `path` lands: `path` itself, or the file a symbolic link at `path`
/// points to (so that writing through a link replaces its target, not the link).
///
/// Errors when `path` exists and is not a regular file (or a link to one): a directory,
/// FIFO, socket or device is never replaced, and a dangling or looping link is refused.
pub fn check_replaceable(path: &Path) -> Result<PathBuf, IoError> {
    let Ok(own) = std::fs::symlink_metadata(path) else {
        return Ok(path.to_path_buf());
    };
    if own.file_type().is_symlink() {
        let target = std::fs::metadata(path)
            .map_err(|_| output_error(path, "is a dangling or looping symbolic link; refusing to write through it"))?;
        if !target.is_file() {
            return Err(output_error(
                path,
                format!("is a symbolic link to {}, not to a regular file", node_kind(&target)),
            ));
        }
        return std::fs::canonicalize(path).map_err(|_| output_error(path, "cannot resolve this symbolic link"));
    }
    if !own.is_file() {
        return Err(output_error(
            path,
            format!("is {}, not a regular file; only regular files are written", node_kind(&own)),
        ));
    }
    Ok(path.to_path_buf())
}

/// Checks that `dir`, where `what` (e.g. "a sequence") is written as files in a
/// directory, is one: an existing directory, or a new name that can be created (its
/// nearest existing ancestor a directory), is not `-` (standard output is not written
/// to), does not end in a frame file's extension (`bar.obj` would be a directory
/// where a mesh file was meant) and has no `..` after a directory still to be created
/// (`out/new/..` is `out` once `new` is made, and every check of a new, empty
/// directory would be of the wrong place).
///
/// ```
/// use std::path::Path;
/// assert!(spacetime_io::check_directory_output(Path::new("out/bar"), "a sequence").is_ok());
/// let e = spacetime_io::check_directory_output(Path::new("out/bar.obj"), "a sequence").unwrap_err();
/// assert_eq!(
///     e.to_string(),
///     "out/bar.obj: a sequence is written as files in a directory, and 'bar.obj' would be a directory \
///      named as an .obj file: name the directory without it (e.g. out/bar/)"
/// );
/// ```
pub fn check_directory_output(dir: &Path, what: &str) -> Result<(), IoError> {
    if std::fs::symlink_metadata(dir).is_ok() {
        return Ok(()); // an existing directory, or refused as what it is by the writer
    }
    if dir == Path::new("-") {
        let message = format!("{what} is written as files in a directory, never to standard output: name a directory");
        return Err(output_error(dir, message));
    }
    let mut prefix = PathBuf::new();
    let mut missing: Option<PathBuf> = None;
    for part in dir.components() {
        if part == std::path::Component::ParentDir {
            if let Some(m) = &missing {
                let message = format!(
                    "goes up ('..') out of {}, which does not exist: name the directory without it ({})",
                    m.display(),
                    resolve_path(dir).display()
                );
                return Err(output_error(dir, message));
            }
        }
        prefix.push(part);
        if missing.is_none() && std::fs::symlink_metadata(&prefix).is_err() {
            missing = Some(prefix.clone());
        }
    }
    // The nearest existing ancestor must be a directory for `dir` to be created in it.
    if let Some((a, m)) = dir.ancestors().skip(1).find_map(|a| {
        let a = if a.as_os_str().is_empty() { Path::new(".") } else { a };
        std::fs::metadata(a).ok().map(|m| (a, m))
    }) {
        if !m.is_dir() {
            let message = format!("cannot be created: {} is {}, not a directory", a.display(), node_kind(&m));
            return Err(output_error(dir, message));
        }
    }
    if Format::from_path(dir).is_some() {
        let name = dir.file_name().map(|n| n.to_string_lossy()).unwrap_or_default();
        let ext = dir.extension().map(|e| e.to_string_lossy()).unwrap_or_default();
        let stem = dir.with_extension("");
        let message = format!(
            "{what} is written as files in a directory, and '{name}' would be a directory named as an .{ext} file: \
             name the directory without it (e.g. {}/)",
            stem.display()
        );
        return Err(output_error(dir, message));
    }
    Ok(())
}

/// Checks a sequence write of `names` into `dir` before anything is written: `dir` is a
/// directory (or absent, and [`check_directory_output`] holds), every name is a plain file name used once, every existing
/// target is a regular file, the names read back as the frames they hold (in natural
/// order, no two of one frame or differing only in case), and, unless `force`, `dir`
/// holds no other frame files (they would join the sequence when it is read back).
pub fn check_frame_targets(dir: &Path, names: &[String], force: bool) -> Result<(), IoError> {
    if let Ok(m) = std::fs::metadata(dir) {
        if !m.is_dir() {
            return Err(output_error(dir, format!("exists and is {}, not a directory", node_kind(&m))));
        }
    } else if std::fs::symlink_metadata(dir).is_ok() {
        return Err(output_error(dir, "is a dangling or looping symbolic link"));
    }
    check_directory_output(dir, "a sequence")?;
    let mut seen: HashMap<&str, usize> = HashMap::new();
    for (k, name) in names.iter().enumerate() {
        let plain = Path::new(name).file_name().map(|n| n == std::ffi::OsStr::new(name)).unwrap_or(false);
        if !plain {
            return Err(output_error(dir, format!("frame {k}: '{name}' is not a plain file name")));
        }
        if let Some(j) = seen.insert(name.as_str(), k) {
            return Err(output_error(
                dir,
                format!("frames {j} and {k} would both be written as '{name}' (their input files share a name)"),
            ));
        }
        check_replaceable(&dir.join(name))?;
    }
    check_read_back(dir, names)?;
    if force {
        return Ok(());
    }
    let others = other_frame_files(dir, names);
    if !others.is_empty() {
        return Err(output_error(
            dir,
            format!(
                "already holds {} other frame file(s) ({}{}) that would join the written sequence when it is read back; \
                 write into an empty directory, or pass --force",
                others.len(),
                others[0],
                if others.len() > 1 { ", ..." } else { "" }
            ),
        ));
    }
    Ok(())
}

/// After a forced write of `names` into `dir`, one plain line saying which other frame
/// files there join them when the directory is read back; `None` where there are none.
pub fn joining_frames(dir: &Path, names: &[String]) -> Option<String> {
    let others = other_frame_files(dir, names);
    let first = others.first()?;
    let more = if others.len() > 1 { ", ..." } else { "" };
    let compressed = others.iter().find(|n| crate::read::is_compressed_frame(Path::new(n)));
    let stops = compressed.map(|n| format!("; {n}, compressed, stops the read")).unwrap_or_default();
    let line = format!(
        "{} also holds {} other frame file(s) ({first}{more}), which join these {} frames when it is read back{stops}",
        dir.display(),
        others.len(),
        names.len()
    );
    Some(crate::error::plain_line(&line))
}

/// The frame files in `dir` other than `names`, in natural order: those a directory read
/// would add to a sequence written there as `names` (hidden files are skipped; a
/// compressed frame such as `0009.obj.gz` counts, since it stops the read). Empty where
/// `dir` is absent.
pub fn other_frame_files(dir: &Path, names: &[String]) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let names: std::collections::HashSet<&str> = names.iter().map(String::as_str).collect();
    let mut others: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| {
            let frame = Format::from_path(Path::new(n)).is_some() || crate::read::is_compressed_frame(Path::new(n));
            !n.starts_with('.') && frame && !names.contains(n.as_str())
        })
        .collect();
    others.sort_by(|a, b| natural_cmp(a, b));
    others
}

/// Checks that `names`, written into one directory, read back as the frames they hold:
/// in the order given (a directory's frames are read in natural order, so `z.obj`,
/// `a.obj` would come back as `a.obj`, `z.obj`), no two of them one frame to the reader
/// (`1.obj` and `01.obj`, `7.obj` and `7.ply`: such a directory is refused), none in an
/// order that decimal numbers reverse (`0.5.obj`, `0.25.obj`: refused too), and no two
/// one file on a case-insensitive file system (`A.obj` and `a.obj`, as on macOS and
/// Windows, where the second would replace the first).
fn check_read_back(dir: &Path, names: &[String]) -> Result<(), IoError> {
    let mut keys: HashMap<String, usize> = HashMap::new();
    let mut folded: HashMap<String, usize> = HashMap::new();
    for (k, name) in names.iter().enumerate() {
        if let Some(j) = keys.insert(frame_key(Path::new(name)), k) {
            let message = format!(
                "frames {j} and {k} would be written as '{}' and '{name}', which name one frame when the \
                 directory is read (they differ only in zero padding or format)",
                names[j]
            );
            return Err(output_error(dir, message));
        }
        if let Some(j) = folded.insert(name.to_lowercase(), k) {
            let message = format!(
                "frames {j} and {k} would be written as '{}' and '{name}', which differ only in case: one file \
                 on a case-insensitive file system (macOS, Windows), where one frame would replace the other",
                names[j]
            );
            return Err(output_error(dir, message));
        }
        if k > 0 && natural_cmp(&names[k - 1], name) != Ordering::Less {
            let message = format!(
                "frame {k}, '{name}', would sort before frame {}, '{}': a directory's frames are read in the \
                 natural order of their names, so the sequence would read back in another order; name the \
                 frames so that they sort in frame order (0000.obj, 0001.obj, ...)",
                k - 1,
                names[k - 1]
            );
            return Err(output_error(dir, message));
        }
        if k > 0 && decimal_cmp(&names[k - 1], name).is_gt() {
            let message = format!(
                "frames {} and {k} would be written as '{}' and '{name}', which sort in that order by their runs of \
                 digits and the other read as decimal numbers: the directory would be refused when read; write \
                 the numbers' fractions with one count of digits (0.50, 0.25)",
                k - 1,
                names[k - 1]
            );
            return Err(output_error(dir, message));
        }
    }
    Ok(())
}

/// The files and directories a command reads, so that none of its outputs replaces one.
#[derive(Debug, Clone, Default)]
pub struct Inputs {
    entries: Vec<(Identity, PathBuf, String)>,
}

impl Inputs {
    /// Records `path` (a file or directory that exists), described as `what` in errors
    /// (e.g. `"frame 3 of the sequence"`, `"the edit file"`). A path that does not exist
    /// is not recorded: nothing can overwrite it.
    pub fn add(&mut self, path: &Path, what: impl Into<String>) {
        if let Some(id) = identity(path) {
            self.entries.push((id, path.to_path_buf(), what.into()));
        }
    }

    /// Records every frame file of a read sequence, and the directory it was read from
    /// when `source` is one.
    pub fn add_sequence(&mut self, source: &Path, files: &[PathBuf], label: &str) {
        if source.is_dir() {
            self.add(source, format!("the {label} directory"));
        }
        for (k, f) in files.iter().enumerate() {
            self.add(f, format!("frame {k} of the {label}"));
        }
    }

    /// What `path` is among the inputs (`"frame 3 of the sequence"`, ...), by identity.
    pub fn describe(&self, path: &Path) -> Option<&str> {
        self.find(path).map(|(_, _, what)| what.as_str())
    }

    /// The input `path` is, by identity; a path that does not exist yet is taken where
    /// it will be ([`resolve_path`]): `bar/new/..` is `bar` once `new` is created.
    fn find(&self, path: &Path) -> Option<&(Identity, PathBuf, String)> {
        let id = identity(path).or_else(|| identity(&resolve_path(path)))?;
        self.entries.iter().find(|(i, _, _)| *i == id)
    }

    /// Checks one output file: it must not be any input (by identity, so every alias
    /// counts), and where it exists it must be a regular file.
    pub fn check_output(&self, path: &Path) -> Result<(), IoError> {
        if let Some((_, p, what)) = self.find(path) {
            let alias = if p == path { String::new() } else { format!(" ({})", p.display()) };
            return Err(output_error(path, format!("is {what}{alias}; refusing to overwrite an input")));
        }
        self.check_not_in_input_sequence(path)?;
        check_replaceable(path)?;
        Ok(())
    }

    /// Checks a single-file output before any work: [`Inputs::check_output`], the
    /// extension one of `formats` ([`output_format`], whose extension it returns), and
    /// its directory there ([`check_parent_exists`]), so that a typo in the directory
    /// fails at once rather than after the computation.
    pub fn check_output_file<'a>(
        &self,
        path: &Path,
        formats: &[(&'a str, &str)],
        what: &str,
    ) -> Result<&'a str, IoError> {
        self.check_output(path)?;
        let format = output_format(path, formats, what)?;
        check_parent_exists(path)?;
        Ok(format)
    }

    /// A frame-named output (file or directory) in an input sequence's directory would
    /// join that sequence, or break it, the next time it is read: refused.
    fn check_not_in_input_sequence(&self, path: &Path) -> Result<(), IoError> {
        if Format::from_path(path).is_none() {
            return Ok(());
        }
        let parent = resolve_path(path).parent().map(Path::to_path_buf);
        if let Some((_, p, what)) = parent.as_deref().and_then(|d| self.find(d)) {
            if p.is_dir() {
                let message =
                    format!("is frame-named and inside {what} ({}): it would join that sequence", p.display());
                return Err(output_error(path, format!("{message}; write it elsewhere")));
            }
        }
        Ok(())
    }

    /// Checks a sequence write of `names` into `dir`: `dir` is no input directory,
    /// no target is an input, and [`check_frame_targets`] holds.
    pub fn check_output_dir(&self, dir: &Path, names: &[String], force: bool) -> Result<(), IoError> {
        if let Some((_, p, what)) = self.find(dir) {
            let alias = if p == dir { String::new() } else { format!(" ({})", p.display()) };
            return Err(output_error(dir, format!("is {what}{alias}; write the output into another directory")));
        }
        self.check_not_in_input_sequence(dir)?;
        for name in names {
            let target = dir.join(name);
            if let Some((_, p, what)) = self.find(&target) {
                return Err(output_error(
                    &target,
                    format!("is {what} ({}); refusing to overwrite an input", p.display()),
                ));
            }
        }
        check_frame_targets(dir, names, force)
    }
}

/// `path` made absolute with symbolic links and `..` resolved as far as it exists (the
/// longest existing prefix of its components canonicalised, the rest applied
/// lexically, `..` dropping the component before it): two paths that name the same
/// place, existing or not, resolve equal. `bar/new/..` is `bar`, though `bar/new` does
/// not exist yet: creating it makes it so.
pub fn resolve_path(path: &Path) -> PathBuf {
    use std::path::Component;
    if let Ok(c) = std::fs::canonicalize(path) {
        return c;
    }
    let absolute = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().map(|d| d.join(path)).unwrap_or_else(|_| path.to_path_buf())
    };
    let parts: Vec<Component> = absolute.components().collect();
    for existing in (1..parts.len()).rev() {
        let Ok(mut out) = std::fs::canonicalize(parts[..existing].iter().collect::<PathBuf>()) else { continue };
        for part in &parts[existing..] {
            match part {
                Component::ParentDir => {
                    out.pop();
                }
                Component::Normal(name) => out.push(name),
                Component::CurDir | Component::RootDir | Component::Prefix(_) => {}
            }
        }
        return out;
    }
    absolute
}
