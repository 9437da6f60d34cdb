//! Atomic writes of meshes and frame sequences.

use crate::error::IoError;
use crate::obj::obj_string;
use crate::off::off_string;
use crate::ply::{ply_bytes, PlyEncoding};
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
/// `path` is untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let tmp = stage(path, bytes)?;
    tmp.persist(path).map_err(|e| IoError::Write { path: path.to_path_buf(), source: e.error })?;
    Ok(())
}

fn stage(path: &Path, bytes: &[u8]) -> Result<tempfile::NamedTempFile, IoError> {
    let err = |source| IoError::Write { path: path.to_path_buf(), source };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new().prefix(".spacetime-").suffix(".tmp").tempfile_in(dir).map_err(err)?;
    // tempfile creates 0600 files; outputs are ordinary files (0644 on Unix).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644)).map_err(err)?;
    }
    tmp.write_all(bytes).map_err(err)?;
    tmp.as_file().sync_all().map_err(err)?;
    Ok(tmp)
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
    write_atomic(path, &encode(positions, faces, format))
}

/// Writes every frame of `seq` into `dir` under `names` (one per frame), all or
/// nothing: every frame is staged to a temporary file first and the renames happen only
/// once all are complete. Creates `dir` if needed.
pub fn write_frames(
    dir: &Path,
    names: &[String],
    seq: &Sequence,
    format: FrameFormat,
) -> Result<Vec<PathBuf>, IoError> {
    std::fs::create_dir_all(dir).map_err(|source| IoError::Write { path: dir.to_path_buf(), source })?;
    if names.len() != seq.n_frames() {
        let msg = format!("{} file names for {} frames", names.len(), seq.n_frames());
        return Err(IoError::Write {
            path: dir.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::InvalidInput, msg),
        });
    }
    let faces = seq.surface().faces();
    let staged = (0..seq.n_frames())
        .map(|k| {
            let p: Vec<[f64; 3]> = seq.frame(k).iter().map(|v| [v.x, v.y, v.z]).collect();
            let path = dir.join(&names[k]);
            stage(&path, &encode(&p, faces, format)).map(|t| (path, t))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut written = Vec::with_capacity(staged.len());
    for (path, tmp) in staged {
        tmp.persist(&path).map_err(|e| IoError::Write { path: path.clone(), source: e.error })?;
        written.push(path);
    }
    Ok(written)
}

/// Writes `m` as a Matrix Market file (`coordinate real general`, 1-based, every stored
/// entry, shortest round-trip digits), atomically. `scipy.io.mmread` reads it.
pub fn write_matrix_market(path: &Path, m: &sprs::CsMat<f64>) -> Result<(), IoError> {
    let mut bytes = Vec::with_capacity(32 * m.nnz() + 128);
    sprs::io::write_matrix_market_to_bufwrite(&mut bytes, m)
        .map_err(|source| IoError::Write { path: path.to_path_buf(), source })?;
    write_atomic(path, &bytes)
}
