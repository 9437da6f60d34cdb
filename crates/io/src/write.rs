//! Atomic writes of meshes, frame sequences and sparse matrices.

use crate::error::IoError;
use crate::first_error::FirstError;
use crate::guard::{check_frame_targets, check_parent_exists, check_replaceable};
use crate::interrupt::{self, Writing};
use crate::obj::obj_string;
use crate::off::off_string;
use crate::ply::{ply_bytes, PlyEncoding};
use crate::Format;
use spacetime_geometry::Sequence;
use spacetime_topology::Triangle;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The format a frame is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameFormat {
    /// OBJ text, shortest round-trip digits.
    Obj,
    /// PLY in the given encoding (binary keeps every bit).
    Ply(PlyEncoding),
    /// OFF text, shortest round-trip digits.
    Off,
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, synced,
/// then renamed over `path`. On any error nothing is left behind and an existing
/// `path` is untouched. Only a regular file is replaced: a directory, FIFO, socket or
/// device at `path` is an error; a symbolic link is written through (its target is
/// replaced, the link kept).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// [`write_atomic`] with the contents streamed by `write` into the temporary file (no
/// copy of them in memory), which is synced and renamed over `path` once `write`
/// returns; on any error nothing is left behind.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), IoError> {
    let _writing = Writing::start();
    let target = check_replaceable(path)?;
    let tmp = stage_with(&target, write)?;
    // Checked again at the last moment: the rename must never replace another kind of node.
    check_replaceable(&target)?;
    tmp.persist(&target).map_err(|e| IoError::Write { path: path.to_path_buf(), source: e.error })?;
    Ok(())
}

/// `bytes` staged for `path`, the temporary file written, synced and closed: a
/// sequence of thousands of frames stages as many files, and kept open they ran past
/// the usual limit of 1,024 open files ("too many open files" at frame 124 under a limit
/// of 128).
fn stage(path: &Path, bytes: &[u8]) -> Result<tempfile::TempPath, IoError> {
    stage_with(path, |f| f.write_all(bytes)).map(|t| t.into_temp_path())
}

fn stage_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<tempfile::NamedTempFile, IoError> {
    let err = |source| IoError::Write { path: path.to_path_buf(), source };
    let dir = check_parent_exists(path)?;
    interrupt::check()?;
    let mut tmp = tempfile::Builder::new().prefix(".spacetime-").suffix(".tmp").tempfile_in(dir).map_err(err)?;
    // tempfile creates 0600 files; outputs are ordinary files (0644 on Unix).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644)).map_err(err)?;
    }
    write(tmp.as_file_mut()).map_err(err)?;
    tmp.as_file().sync_all().map_err(err)?;
    Ok(tmp)
}

impl FrameFormat {
    /// How a file read in `format` is written back: the same, PLY as binary (every bit
    /// kept).
    pub fn keeping(format: Format) -> FrameFormat {
        match format {
            Format::Obj => FrameFormat::Obj,
            Format::Ply => FrameFormat::Ply(PlyEncoding::BinaryLittleEndian),
            Format::Off => FrameFormat::Off,
        }
    }

    /// The format the file reads back as, by its extension.
    pub fn read_as(self) -> Format {
        match self {
            FrameFormat::Obj => Format::Obj,
            FrameFormat::Ply(_) => Format::Ply,
            FrameFormat::Off => Format::Off,
        }
    }
}

/// Checks that a file written in `format` is named `name` with that format's extension
/// (any case): files are read back by their extensions, so OBJ text as `a.ply` would
/// not read, and `a.txt` would be no frame of its directory.
fn check_named_for(dir: &Path, frame: Option<usize>, name: &str, format: FrameFormat) -> Result<(), IoError> {
    let want = format.read_as();
    if Format::from_path(Path::new(name)) == Some(want) {
        return Ok(());
    }
    let ext = want.extension();
    let which = frame.map_or(String::new(), |k| format!("frame {k}: "));
    let message = format!(
        "{which}'{name}' does not end in .{ext}: a file is read back by its extension, so {} is named *.{ext}",
        want.name()
    );
    Err(IoError::Output { path: dir.to_path_buf(), message })
}

fn encode(positions: &[[f64; 3]], faces: &[Triangle], format: FrameFormat) -> Vec<u8> {
    match format {
        FrameFormat::Obj => obj_string(positions, faces).into_bytes(),
        FrameFormat::Ply(enc) => ply_bytes(positions, faces, enc),
        FrameFormat::Off => off_string(positions, faces).into_bytes(),
    }
}

/// Writes one mesh atomically, keeping vertex order and faces.
pub fn write_mesh(path: &Path, positions: &[[f64; 3]], faces: &[Triangle], format: FrameFormat) -> Result<(), IoError> {
    let name = path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default();
    check_named_for(path, None, &name, format)?;
    write_atomic(path, &encode(positions, faces, format))
}

/// How a sequence is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameWriteOptions {
    /// Write even where the directory already holds other frame files (by default
    /// refused: they would join the sequence when it is read back).
    pub force: bool,
}

/// Writes every frame of `seq` into `dir` under `names` (one per frame, each ending in
/// `format`'s extension), all or nothing. Every target is checked first
/// ([`check_frame_targets`]: plain, distinct names, regular files, no other frame files
/// unless forced), every frame is staged to a temporary file, and only then are they
/// renamed into place; should a rename still fail, the frames already moved are put
/// back as they were. Creates `dir` if needed.
pub fn write_frames(
    dir: &Path,
    names: &[String],
    seq: &Sequence,
    format: FrameFormat,
    options: &FrameWriteOptions,
) -> Result<Vec<PathBuf>, IoError> {
    for (k, name) in names.iter().enumerate() {
        check_named_for(dir, Some(k), name, format)?;
    }
    write_each(dir, names, seq, &vec![format; names.len()], options)
}

/// [`write_frames`] with each frame in the format its name's extension names, as
/// [`FrameFormat::keeping`] writes it: a sequence read from `0.obj`, `1.ply` is
/// written back as OBJ and PLY, under the same names.
pub fn write_frames_by_name(
    dir: &Path,
    names: &[String],
    seq: &Sequence,
    options: &FrameWriteOptions,
) -> Result<Vec<PathBuf>, IoError> {
    let formats = formats_by_name(dir, names)?;
    write_each(dir, names, seq, &formats, options)
}

/// The format each frame's name names ([`FrameFormat::keeping`]).
fn formats_by_name(dir: &Path, names: &[String]) -> Result<Vec<FrameFormat>, IoError> {
    names
        .iter()
        .enumerate()
        .map(|(k, name)| match Format::from_path(Path::new(name)) {
            Some(f) => Ok(FrameFormat::keeping(f)),
            None => {
                let message = format!("frame {k}: '{name}' does not end in .obj, .ply or .off, so names no format");
                Err(IoError::Output { path: dir.to_path_buf(), message })
            }
        })
        .collect()
}

/// Writes frame `k` of `seq` as `dir/names[k]` in `formats[k]`, all or nothing.
fn write_each(
    dir: &Path,
    names: &[String],
    seq: &Sequence,
    formats: &[FrameFormat],
    options: &FrameWriteOptions,
) -> Result<Vec<PathBuf>, IoError> {
    let mut outputs = Outputs::new();
    stage_frames(&mut outputs, dir, names, seq, formats, options)?;
    outputs.commit()
}

/// Stages frame `k` of `seq` as `dir/names[k]` in `formats[k]` into `outputs`, the
/// targets checked first ([`check_frame_targets`]); creates `dir` if needed.
fn stage_frames(
    outputs: &mut Outputs,
    dir: &Path,
    names: &[String],
    seq: &Sequence,
    formats: &[FrameFormat],
    options: &FrameWriteOptions,
) -> Result<(), IoError> {
    if names.len() != seq.n_frames() {
        let msg = format!("{} file names for {} frames", names.len(), seq.n_frames());
        return Err(IoError::Output { path: dir.to_path_buf(), message: msg });
    }
    check_frame_targets(dir, names, options.force)?;
    outputs.create_dir_all(dir)?;
    let faces = seq.surface().faces();
    for (k, name) in names.iter().enumerate() {
        let p: Vec<[f64; 3]> = seq.frame(k).iter().map(|v| [v.x, v.y, v.z]).collect();
        outputs.add(&dir.join(name), &encode(&p, faces, formats[k]))?;
    }
    Ok(())
}

/// Files written together, all or none. Each is staged in a temporary file beside its
/// target as it is added; [`Outputs::commit`] then renames them all into place and,
/// should a rename fail, undoes the ones made (a replaced file comes back). Dropped
/// without a commit, the staged files are removed and no target is touched, and the
/// directories it created ([`Outputs::create_dir_all`]) are removed where still empty.
///
/// A command with several outputs (frames, a report, a viewer page) stages them all
/// before any is in place: a failure, a full disk say, then leaves every earlier file
/// as it was, never new frames beside an old run's report.
///
/// ```
/// # let dir = tempfile::tempdir().unwrap();
/// let mut outputs = spacetime_io::Outputs::new();
/// outputs.add(&dir.path().join("a.json"), b"{}").unwrap();
/// outputs.add(&dir.path().join("b.txt"), b"b").unwrap();
/// assert!(!dir.path().join("a.json").exists()); // staged, not yet in place
/// outputs.commit().unwrap();
/// assert_eq!(std::fs::read(dir.path().join("b.txt")).unwrap(), b"b");
/// ```
#[derive(Debug, Default)]
pub struct Outputs {
    staged: Vec<(PathBuf, tempfile::TempPath)>,
    /// The targets of `staged`, to refuse one written twice.
    targets: std::collections::HashSet<PathBuf>,
    /// Directories created for the outputs, parents first.
    created: Vec<PathBuf>,
    /// Open from the first file or directory made until all are in place or removed: a
    /// signal meanwhile is held ([`interrupt`]). Declared last, so dropped last.
    writing: Option<Writing>,
}

impl Outputs {
    /// No files yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Stages `bytes` for `path` (a regular file or nothing there yet: see
    /// [`write_atomic`]); a path staged already is an error, naming it.
    pub fn add(&mut self, path: &Path, bytes: &[u8]) -> Result<(), IoError> {
        self.writing.get_or_insert_with(Writing::start);
        let target = check_replaceable(path)?;
        if !self.targets.insert(target.clone()) {
            let message = "is written twice by one command".to_string();
            return Err(IoError::Output { path: path.to_path_buf(), message });
        }
        let tmp = stage(&target, bytes)?;
        self.staged.push((target, tmp));
        Ok(())
    }

    /// Stages every frame of `seq` into `dir` under `names`, as
    /// [`write_frames_by_name`] writes them.
    pub fn add_frames_by_name(
        &mut self,
        dir: &Path,
        names: &[String],
        seq: &Sequence,
        options: &FrameWriteOptions,
    ) -> Result<(), IoError> {
        let formats = formats_by_name(dir, names)?;
        stage_frames(self, dir, names, seq, &formats, options)
    }

    /// Creates `dir` and its missing parents; should the outputs not be committed, they
    /// are removed again where they are still empty.
    pub fn create_dir_all(&mut self, dir: &Path) -> Result<(), IoError> {
        let missing: Vec<PathBuf> = dir
            .ancestors()
            .take_while(|d| !d.as_os_str().is_empty() && std::fs::symlink_metadata(d).is_err())
            .map(Path::to_path_buf)
            .collect();
        self.writing.get_or_insert_with(Writing::start);
        std::fs::create_dir_all(dir).map_err(|source| IoError::Write { path: dir.to_path_buf(), source })?;
        self.created.extend(missing.into_iter().rev());
        Ok(())
    }

    /// Puts every staged file in place, in the order added, all or none; the paths
    /// written. A signal held before the first rename ([`interrupt`]) stops it, with
    /// none made; one that comes during the renames waits for their end.
    pub fn commit(mut self) -> Result<Vec<PathBuf>, IoError> {
        interrupt::check()?;
        let written = commit(std::mem::take(&mut self.staged))?;
        self.created.clear();
        Ok(written)
    }
}

impl Drop for Outputs {
    /// The staged files removed, then the directories created for them, deepest first,
    /// where empty (`remove_dir` leaves any other).
    fn drop(&mut self) {
        self.staged.clear();
        for dir in self.created.iter().rev() {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

/// Renames every staged file over its target, in order; on a failure, undoes the
/// renames already made (each replaced file was first kept under a hard link, or a
/// copy where links are not supported) and removes the rest.
fn commit(staged: Vec<(PathBuf, tempfile::TempPath)>) -> Result<Vec<PathBuf>, IoError> {
    let mut backups: Vec<Option<tempfile::TempPath>> = Vec::with_capacity(staged.len());
    let mut done: Vec<PathBuf> = Vec::with_capacity(staged.len());
    let undo = |done: &[PathBuf], backups: &mut Vec<Option<tempfile::TempPath>>| {
        for (path, backup) in done.iter().zip(backups.drain(..)).rev() {
            match backup {
                Some(b) => {
                    let _ = b.persist(path);
                }
                None => {
                    let _ = std::fs::remove_file(path);
                }
            }
        }
    };
    for (path, tmp) in staged {
        let result = check_replaceable(&path).and_then(|_| backup(&path)).and_then(|b| {
            backups.push(b);
            tmp.persist(&path).map_err(|e| IoError::Write { path: path.clone(), source: e.error })
        });
        match result {
            Ok(_) => done.push(path),
            Err(e) => {
                backups.truncate(done.len());
                undo(&done, &mut backups);
                return Err(e);
            }
        }
    }
    Ok(done) // the backups are removed as they drop
}

/// A temporary second name for an existing `path` (none when `path` does not exist).
fn backup(path: &Path) -> Result<Option<tempfile::TempPath>, IoError> {
    if !path.exists() {
        return Ok(None);
    }
    let err = |source| IoError::Write { path: path.to_path_buf(), source };
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = tempfile::Builder::new()
        .prefix(".spacetime-")
        .suffix(".bak")
        .make_in(dir, |p| std::fs::hard_link(path, p).or_else(|_| std::fs::copy(path, p).map(|_| ())));
    Ok(Some(name.map_err(err)?.into_temp_path()))
}

/// The extensions of [`write_matrix_market`]'s and [`write_npz`]'s files, for
/// [`output_format`](crate::output_format).
pub const MATRIX_FORMATS: [(&str, &str); 2] = [("mtx", "Matrix Market"), ("npz", "scipy's save_npz")];

/// Writes `m` as a Matrix Market file (`coordinate real general`, 1-based, every stored
/// entry, shortest round-trip digits), atomically. `scipy.io.mmread` reads it.
///
/// A matrix with an entry that is not finite is refused, naming the entry: nothing is
/// written.
pub fn write_matrix_market(path: &Path, m: &sprs::CsMat<f64>) -> Result<(), IoError> {
    check_finite_entries(path, m)?;
    // Streamed into the temporary file: no copy of the text in memory.
    write_atomic_with(path, |file| {
        let mut w = std::io::BufWriter::new(file);
        sprs::io::write_matrix_market_to_bufwrite(&mut w, m)?;
        w.flush()
    })
}

/// Writes `m` in the layout of `scipy.sparse.save_npz` (a zip of `format.npy` = `b"csr"`,
/// `shape.npy`, `indptr.npy`, `indices.npy` and `data.npy`, the indices `int32` where
/// they fit as scipy's are), atomically; `scipy.sparse.load_npz` reads it. The entries
/// are stored uncompressed: binary, so 12 bytes per nonzero instead of a Matrix Market
/// line, and read without parsing. A CSC matrix is written as its CSR equivalent.
///
/// A matrix with an entry that is not finite is refused, naming the entry: nothing is
/// written.
pub fn write_npz(path: &Path, m: &sprs::CsMat<f64>) -> Result<(), IoError> {
    check_finite_entries(path, m)?;
    let csr;
    let m = if m.is_csr() {
        m
    } else {
        csr = m.to_csr();
        &csr
    };
    // Streamed into the temporary file: no copy of the matrix in memory.
    write_atomic_with(path, |file| {
        let wide = m.nnz() > i32::MAX as usize || m.cols() > i32::MAX as usize;
        // Behind `FirstError`: dropped unfinished after a failed write, the zip writer
        // would print its own failure to finish.
        let mut zip = zip::ZipWriter::new(FirstError::new(std::io::BufWriter::new(file))?);
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored)
            .large_file(12 * m.nnz() > u32::MAX as usize);
        let zip_err = std::io::Error::other;
        zip.start_file("format.npy", options).map_err(zip_err)?;
        npy_scalar_bytes(&mut zip, b"csr")?;
        zip.start_file("shape.npy", options).map_err(zip_err)?;
        npy_array(&mut zip, [m.rows() as i64, m.cols() as i64].into_iter())?;
        let indptr = m.indptr();
        let indptr = indptr.raw_storage();
        zip.start_file("indices.npy", options).map_err(zip_err)?;
        if wide {
            npy_array(&mut zip, m.indices().iter().map(|&i| i as i64))?;
        } else {
            npy_array(&mut zip, m.indices().iter().map(|&i| i as i32))?;
        }
        zip.start_file("indptr.npy", options).map_err(zip_err)?;
        if wide {
            npy_array(&mut zip, indptr.iter().map(|&i| i as i64))?;
        } else {
            npy_array(&mut zip, indptr.iter().map(|&i| i as i32))?;
        }
        zip.start_file("data.npy", options).map_err(zip_err)?;
        npy_array(&mut zip, m.data().iter().copied())?;
        zip.finish().map_err(zip_err)?.into_inner()?.into_inner().map_err(|e| e.into_error())?;
        Ok(())
    })
}

/// A one-dimensional `.npy` array of `values`, written to `w`.
fn npy_array<T: npyz::AutoSerialize>(w: impl Write, values: impl ExactSizeIterator<Item = T>) -> std::io::Result<()> {
    use npyz::WriterBuilder;
    let mut writer = npyz::WriteOptions::new().default_dtype().shape(&[values.len() as u64]).writer(w).begin_nd()?;
    writer.extend(values)?;
    writer.finish()
}

/// A zero-dimensional `.npy` byte string (dtype `|S<len>`), as scipy stores the format.
fn npy_scalar_bytes(w: impl Write, value: &[u8]) -> std::io::Result<()> {
    use npyz::WriterBuilder;
    let dtype = npyz::DType::Plain(format!("|S{}", value.len()).parse().map_err(std::io::Error::other)?);
    let mut writer = npyz::WriteOptions::new().dtype(dtype).shape(&[]).writer(w).begin_nd()?;
    writer.push(value)?;
    writer.finish()
}

/// Refuses a matrix with an entry that is not finite, naming the entry.
fn check_finite_entries(path: &Path, m: &sprs::CsMat<f64>) -> Result<(), IoError> {
    if m.data().iter().all(|x| x.is_finite()) {
        return Ok(());
    }
    let (value, (row, col)) =
        m.iter().find(|(x, _)| !x.is_finite()).map(|(x, rc)| (*x, rc)).unwrap_or((f64::NAN, (0, 0)));
    let message = format!(
        "not written: entry ({row}, {col}) (0-based) is {}; every value written must be finite",
        spacetime_geometry::Compact(value)
    );
    Err(IoError::Unwritable { path: path.to_path_buf(), message })
}
