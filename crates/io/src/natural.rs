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
    chunks_cmp(a, b, false)
}

/// [`natural_cmp`] with `digits.digits` read as one decimal number (`0.25 < 0.5`, where
/// by runs of digits `0.5 < 0.25`): where the two orders of a directory's names differ,
/// which one is meant is a guess.
pub(crate) fn decimal_cmp(a: &str, b: &str) -> Ordering {
    chunks_cmp(a, b, true)
}

/// Compares chunk by chunk: runs of digits (with `decimals`, a run, a `.` and a run)
/// by value, other text byte by byte.
fn chunks_cmp(a: &str, b: &str, decimals: bool) -> Ordering {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        if a[i].is_ascii_digit() && b[j].is_ascii_digit() {
            let (na, ni) = number_at(a, i, decimals);
            let (nb, nj) = number_at(b, j, decimals);
            let ord = digits_cmp(na.0, nb.0).then_with(|| fraction_cmp(na.1, nb.1));
            if ord != Ordering::Equal {
                return ord;
            }
            (i, j) = (ni, nj);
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

/// The number starting at `s[i]`: its run of digits, with `decimals` the run after a
/// `.` that follows it (empty if none), and where it ends.
fn number_at(s: &[u8], i: usize, decimals: bool) -> ((&[u8], &[u8]), usize) {
    let run_end = |from: usize| from + s[from..].iter().take_while(|c| c.is_ascii_digit()).count();
    let end = run_end(i);
    match decimals && s.get(end) == Some(&b'.') && s.get(end + 1).is_some_and(u8::is_ascii_digit) {
        true => {
            let frac_end = run_end(end + 1);
            ((&s[i..end], &s[end + 1..frac_end]), frac_end)
        }
        false => ((&s[i..end], &[]), end),
    }
}

/// Two runs of digits by value (leading zeros ignored), then fewer zeros first.
fn digits_cmp(da: &[u8], db: &[u8]) -> Ordering {
    let strip = |d: &[u8]| d.len() - d.iter().take_while(|&&c| c == b'0').count();
    let (la, lb) = (strip(da), strip(db));
    la.cmp(&lb).then_with(|| da[da.len() - la..].cmp(&db[db.len() - lb..])).then_with(|| da.len().cmp(&db.len()))
}

/// Two fractions' digits as decimals (`5` is more than `25`; trailing zeros ignored).
fn fraction_cmp(fa: &[u8], fb: &[u8]) -> Ordering {
    let trim = |f: &[u8]| f.len() - f.iter().rev().take_while(|&&c| c == b'0').count();
    fa[..trim(fa)].cmp(&fb[..trim(fb)])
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

#[cfg(test)]
mod tests {
    use super::*;
    use Ordering::{Equal, Greater, Less};

    /// `(a, b, natural order, decimal order)`: the two differ only where a run, a `.` and
    /// a run are one number with a fraction, and there only where the fractions' lengths
    /// differ.
    #[test]
    fn decimals_compare_as_numbers_and_everything_else_in_natural_order() {
        let cases = [
            ("0.25.obj", "0.5.obj", Greater, Less),
            ("0.25.obj", "0.50.obj", Less, Less),
            ("0.5.obj", "0.50.obj", Less, Equal),
            ("1.9.obj", "1.10.obj", Less, Greater),
            ("t_1.25.obj", "t_1.3.obj", Greater, Less),
            ("2.obj", "10.obj", Less, Less),
            ("frame.9.obj", "frame.10.obj", Less, Less),
            ("a1.obj", "a1.5.obj", Greater, Less),
        ];
        for (a, b, natural, decimal) in cases {
            assert_eq!((natural_cmp(a, b), decimal_cmp(a, b)), (natural, decimal), "{a} against {b}");
        }
    }
}
