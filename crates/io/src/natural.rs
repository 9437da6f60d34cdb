//! Natural ("human") order of file names: `2.obj < 10.obj`.

use std::cmp::Ordering;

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
