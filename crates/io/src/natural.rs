//! Natural ("human") order of file names (`2.obj < 10.obj`), the order a directory's
//! frames are read in, and the key under which two names are one frame (`7.obj`, `07.ply`).

use std::cmp::Ordering;
use std::path::Path;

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
