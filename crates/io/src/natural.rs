//! Natural ("human") order of file names (`2.obj < 10.obj`), the order a directory's
//! frames are read in, the key under which two names are one frame (`7.obj`, `07.ply`),
//! and the gaps in a sequence's numbering.

use std::cmp::Ordering;
use std::path::{Path, PathBuf};

/// Compares two names chunk by chunk: runs of ASCII digits by numeric value (leading
/// zeros ignored, then fewer zeros first), other text byte by byte.
///
/// ```
/// use spacetime_io::natural_cmp;
/// let mut v = vec!["10.obj", "2.obj", "1.obj", "frame_002.obj", "frame_010.obj"];
/// v.sort_by(|a, b| natural_cmp(a, b));
/// assert_eq!(v, ["1.obj", "2.obj", "10.obj", "frame_002.obj", "frame_010.obj"]);
/// ```
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        if a[i].is_ascii_digit() && b[j].is_ascii_digit() {
            let (si, sj) = (i, j);
            while i < a.len() && a[i].is_ascii_digit() {
                i += 1;
            }
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            let (da, db) = (&a[si..i], &b[sj..j]);
            let strip = |d: &[u8]| {
                let z = d.iter().take_while(|&&c| c == b'0').count();
                d.len() - z
            };
            let (la, lb) = (strip(da), strip(db));
            let ord = la
                .cmp(&lb)
                .then_with(|| da[da.len() - la..].cmp(&db[db.len() - lb..]))
                .then_with(|| da.len().cmp(&db.len()));
            if ord != Ordering::Equal {
                return ord;
            }
        } else {
            if a[i] != b[j] {
                return a[i].cmp(&b[j]);
            }
            i += 1;
            j += 1;
        }
    }
    (a.len() - i).cmp(&(b.len() - j))
}

/// A frame file's name without its extension and with the leading zeros of each run
/// of digits dropped: two files of one directory with the same key name the same frame.
pub(crate) fn frame_key(p: &Path) -> String {
    let stem = p.file_stem().unwrap_or_default().to_string_lossy();
    let mut key = String::with_capacity(stem.len());
    let mut chars = stem.chars().peekable();
    while let Some(c) = chars.next() {
        let run_start = c.is_ascii_digit() && !key.chars().last().is_some_and(|l| l.is_ascii_digit());
        if run_start && c == '0' && chars.peek().is_some_and(|n| n.is_ascii_digit()) {
            continue; // a padding zero (the run's last digit is kept)
        }
        key.push(c);
    }
    key
}

/// Where the numbers of frame files named alike (`frame_0001.obj`, `frame_0002.obj`:
/// one text around their last run of digits) stop stepping evenly: the first step
/// longer than the shortest, as one plain line, or `None` (fewer than three files, names
/// not alike, or even steps, as in `0.obj, 2.obj, 4.obj`). Frames are timed by their
/// position, not their number, so a missing file makes that time step as long as the
/// others without a word.
///
/// ```
/// use spacetime_io::numbering_gap;
/// use std::path::PathBuf;
/// let files = |names: &[&str]| names.iter().map(PathBuf::from).collect::<Vec<_>>();
/// assert_eq!(numbering_gap(&files(&["f_01.obj", "f_02.obj", "f_03.obj"])), None);
/// let gap = numbering_gap(&files(&["d/1.obj", "d/2.obj", "d/4.obj", "d/5.obj"])).unwrap();
/// assert!(gap.starts_with("the frame numbers step by 1 but jump from 2 to 4 (2.obj to 4.obj)"), "{gap}");
/// ```
pub fn numbering_gap(files: &[PathBuf]) -> Option<String> {
    if files.len() < 3 {
        return None;
    }
    let parts: Vec<(&str, u64, &str)> = files.iter().map(|f| numbered(f)).collect::<Option<_>>()?;
    if parts.iter().any(|&(pre, _, post)| (pre, post) != (parts[0].0, parts[0].2)) {
        return None;
    }
    let numbers: Vec<u64> = parts.iter().map(|p| p.1).collect();
    let steps: Vec<u64> = numbers.windows(2).map(|w| w[1].checked_sub(w[0])).collect::<Option<_>>()?;
    let shortest = *steps.iter().min()?;
    let at = steps.iter().position(|&s| s != shortest)?;
    let name = |k: usize| files[k].file_name().unwrap_or_default().to_string_lossy().into_owned();
    let missing = (steps[at] / shortest.max(1)).saturating_sub(1).max(1);
    let line = format!(
        "the frame numbers step by {shortest} but jump from {} to {} ({} to {}): {missing} frame file(s) may be \
         missing there; frames are timed by position, not number ({} is frame {}), so that time step is as long as \
         the others",
        numbers[at],
        numbers[at + 1],
        name(at),
        name(at + 1),
        name(at + 1),
        at + 1
    );
    Some(crate::error::plain_line(&line))
}

/// A file stem's text before its last run of ASCII digits, that run's value, and the
/// text after it; `None` without digits or beyond `u64`.
fn numbered(p: &Path) -> Option<(&str, u64, &str)> {
    let stem = p.file_stem()?.to_str()?;
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end].rfind(|c: char| !c.is_ascii_digit()).map_or(0, |i| i + 1);
    Some((&stem[..start], stem[start..end].parse().ok()?, &stem[end..]))
}
