//! Object File Format (OFF): `OFF`, then `V F E`, `V` lines `x y z`, `F` lines
//! `n i_1 ... i_n` (0-based); `#` starts a comment. Numbers after a vertex's
//! coordinates or a face's indices on the same line (colours, normals, texture
//! coordinates: the `COFF`, `NOFF`, `STOFF` variants) are read past; a line that
//! stops short, and data after the last face, are errors (the counts and the content
//! disagree).

use crate::error::{IoError, Location};
use crate::obj::Shortest;
use crate::raw::{RawMesh, Tokens};
use std::fmt::Write;
use std::path::Path;

/// OFF text of `positions` and triangles `faces` (0-based), every coordinate written
/// with the shortest digits that read back to the same `f64`; the edge count is 0
/// (readers ignore it, as [`parse_off`] does).
pub fn off_string(positions: &[[f64; 3]], faces: &[[usize; 3]]) -> String {
    let mut s = String::with_capacity(40 * positions.len() + 20 * faces.len() + 32);
    let _ = writeln!(s, "OFF\n{} {} 0", positions.len(), faces.len());
    for p in positions {
        let _ = writeln!(s, "{} {} {}", Shortest(p[0]), Shortest(p[1]), Shortest(p[2]));
    }
    for f in faces {
        let _ = writeln!(s, "3 {} {} {}", f[0], f[1], f[2]);
    }
    s
}

/// `OFF` and its prefixed variants: `ST` (texture coordinates), `C` (colours), `N`
/// (normals), in that order.
fn is_off_header(h: &str) -> bool {
    let Some(prefix) = h.strip_suffix("OFF") else { return false };
    let rest = prefix.strip_prefix("ST").unwrap_or(prefix);
    let rest = rest.strip_prefix('C').unwrap_or(rest);
    let rest = rest.strip_prefix('N').unwrap_or(rest);
    rest.is_empty()
}

/// `s` is a non-empty run of decimal digits.
fn digits(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

/// The vertex count run into the keyword, `490` of `OFF490` (ModelNet's OFF files lack
/// that line break): digits after the keyword are no keyword of Geomview's (its
/// dimension prefix, `4OFF`, stands before it), so they can only be the count.
fn count_run_into_keyword(h: &str) -> Option<&str> {
    let end = h.find("OFF")? + 3;
    (is_off_header(&h[..end]) && digits(&h[end..])).then(|| &h[end..])
}

/// Parses OFF text; `path` only names the file in errors.
pub fn parse_off(text: &str, path: &Path) -> Result<RawMesh, IoError> {
    let mut t = Tokens::new(text, 1, Some('#'));
    let err = |t: &Tokens, msg: String| IoError::parse(path, Location::Line(t.line().max(1)), msg);
    let parse_count = |t: &Tokens, s: &str, what: &str| -> Result<usize, IoError> {
        s.parse().map_err(|_| err(t, format!("'{s}' is not a {what} count")))
    };
    let count = |t: &mut Tokens, what: &str| -> Result<usize, IoError> {
        let s = t.next_token().ok_or_else(|| err(t, format!("missing the {what} count")))?;
        parse_count(t, s, what)
    };
    // The keyword is optional (Geomview: "recommended but optional, as many existing
    // files lack this keyword"): a file may start with its counts.
    let head = t.next_token();
    let nv = match (head, head.and_then(count_run_into_keyword)) {
        (Some(h), _) if is_off_header(h) => {
            if t.peek_on_line() == Some("BINARY") {
                return Err(err(&t, format!("'{h} BINARY': binary OFF is not read; write the mesh as OFF text")));
            }
            count(&mut t, "vertex")?
        }
        (_, Some(n)) => parse_count(&t, n, "vertex")?,
        (Some(h), _) if h.ends_with("OFF") && (h.contains('4') || h.contains('n')) => {
            return Err(err(&t, format!("'{h}': only 3D OFF files are read (no 4OFF / nOFF)")))
        }
        (Some(h), _) if digits(h) => parse_count(&t, h, "vertex")?,
        _ => {
            let message = "the file must start with 'OFF' (or COFF, NOFF, STOFF, ...) or its counts".into();
            return Err(err(&t, message));
        }
    };
    let nf = count(&mut t, "face")?;
    // The edge count is optional and its value ignored, but it is a whole number, and
    // nothing else follows on the counts line.
    let mut rest = t.rest_of_line();
    if let Some(s) = rest.next().filter(|s| s.parse::<u64>().is_err()).or_else(|| rest.next()) {
        return Err(err(
            &t,
            format!("'{s}' on the counts line: it holds V F and optionally the edge count E, whole numbers"),
        ));
    }
    // A vertex or a face is one line: one that stops short is an error, not a read
    // of the next line's values (which would shift every later vertex or face).
    let trailing = |t: &mut Tokens, what: &str| match t.rest_of_line().find(|s| s.parse::<f64>().is_err()) {
        Some(s) => Err(err(t, format!("{what}: '{s}' after it is not a number (a colour or normal value)"))),
        None => Ok(()),
    };
    let mut m = RawMesh::default();
    for v in 0..nv {
        let mut p = [0.0; 3];
        for (a, x) in p.iter_mut().enumerate() {
            let s = match a {
                0 => t.next_token().ok_or_else(|| err(&t, format!("file ends before vertex {v}: truncated")))?,
                _ => t.next_on_line().ok_or_else(|| {
                    err(&t, format!("vertex {v} has {a} coordinates on its line; a vertex line is x y z"))
                })?,
            };
            *x = s.parse().map_err(|_| err(&t, format!("vertex {v}: '{s}' is not a number")))?;
        }
        m.positions.push(p);
        m.position_locations.push(Location::Line(t.line()));
        trailing(&mut t, &format!("vertex {v}"))?;
    }
    for f in 0..nf {
        let s = t.next_token().ok_or_else(|| err(&t, format!("file ends before face {f}: truncated")))?;
        let n: usize = s.parse().map_err(|_| err(&t, format!("face {f}: '{s}' is not a vertex count")))?;
        let mut poly = Vec::with_capacity(n.min(16));
        for k in 0..n {
            let s = t.next_on_line().ok_or_else(|| {
                err(&t, format!("face {f} has {k} of its {n} vertex indices on its line; a face line is n i_1 ... i_n"))
            })?;
            poly.push(s.parse().map_err(|_| err(&t, format!("face {f}: '{s}' is not a vertex index")))?);
        }
        m.polygons.push(poly);
        m.polygon_locations.push(Location::Line(t.line()));
        trailing(&mut t, &format!("face {f}"))?;
    }
    if let Some(extra) = t.next_token() {
        // More lines than the counts say: a count is wrong, and what it left out
        // (faces, say) would be lost without a word.
        return Err(err(
            &t,
            format!(
                "'{extra}' after the last face: the counts line declares V = {nv}, F = {nf}, and the file holds \
                 more; correct the counts"
            ),
        ));
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_off_reads_back_bit_for_bit() {
        let p = [[0.1, -2.5e-7, 3.0], [1.0 / 3.0, 1e20, -0.0], [std::f64::consts::PI, 2.0, 7.25]];
        let text = off_string(&p, &[[0, 1, 2]]);
        assert!(text.starts_with("OFF\n3 1 0\n"), "{text}");
        let m = parse_off(&text, Path::new("t.off")).unwrap();
        assert_eq!(m.positions, p.to_vec());
        assert_eq!(m.polygons, vec![vec![0, 1, 2]]);
    }

    /// The `OFF` keyword is optional: a file that starts with its counts is read as
    /// one with it (it was "the file must start with 'OFF'").
    #[test]
    fn a_file_without_the_keyword_is_read() {
        let body = "# tet\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";
        let with = parse_off(&format!("OFF\n{body}"), Path::new("t.off")).unwrap();
        let without = parse_off(body, Path::new("t.off")).unwrap();
        assert_eq!((without.positions, without.polygons), (with.positions, with.polygons));
        let e = parse_off("x 4 4 6\n", Path::new("t.off")).unwrap_err().to_string();
        assert!(e.ends_with("line 1: the file must start with 'OFF' (or COFF, NOFF, STOFF, ...) or its counts"), "{e}");
    }

    /// ModelNet's OFF files run the keyword into the vertex count (`OFF490 518 0`):
    /// read as with the line break (it was "the file must start with 'OFF'"). Binary
    /// OFF is named as such (it was "'BINARY' is not a vertex count").
    #[test]
    fn a_keyword_run_into_the_counts_is_read() {
        let body = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n";
        let with = parse_off(&format!("OFF\n4 2 0\n{body}"), Path::new("t.off")).unwrap();
        for head in ["OFF4 2 0", "OFF4 2", "COFF4 2 0", "STCNOFF4 2 0"] {
            let run = parse_off(&format!("{head}\n{body}"), Path::new("t.off")).unwrap();
            assert_eq!((&run.positions, &run.polygons), (&with.positions, &with.polygons), "{head}");
            assert_eq!(run.polygon_locations, [Location::Line(6), Location::Line(7)], "{head}");
        }
        for (head, why) in [
            ("OFFx4 2 0", "line 1: the file must start with 'OFF' (or COFF, NOFF, STOFF, ...) or its counts"),
            ("OFF4x 2 0", "line 1: the file must start with 'OFF' (or COFF, NOFF, STOFF, ...) or its counts"),
            ("XOFF4 2 0", "line 1: the file must start with 'OFF' (or COFF, NOFF, STOFF, ...) or its counts"),
            ("OFF BINARY", "line 1: 'OFF BINARY': binary OFF is not read; write the mesh as OFF text"),
            ("OFF4 3 0", "line 7: file ends before face 2: truncated"),
        ] {
            let e = parse_off(&format!("{head}\n{body}"), Path::new("t.off")).unwrap_err().to_string();
            assert_eq!(e, format!("t.off: {why}"), "{head}");
        }
    }

    #[test]
    fn reads_a_tetrahedron() {
        let text = "OFF\n# tet\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n";
        let m = parse_off(text, Path::new("t.off")).unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.polygons[3], vec![0, 3, 2]);
        assert_eq!(m.polygon_locations[3], Location::Line(11));
        let e = parse_off("OFF\n4 4 6\n0 0 0\n", Path::new("t.off")).unwrap_err().to_string();
        assert!(e.contains("vertex 1") && e.contains("truncated"), "{e}");
    }

    /// A face (or anything) after the declared faces is an error naming its line: the
    /// counts are wrong, and reading them as they are would drop that face. Trailing
    /// comments and blank lines are not data.
    #[test]
    fn data_after_the_last_face_is_an_error() {
        let two = "OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n";
        let e = parse_off(two, Path::new("t.off")).unwrap_err().to_string();
        assert_eq!(
            e,
            "t.off: line 8: '3' after the last face: the counts line declares V = 4, F = 1, and the file holds \
             more; correct the counts"
        );
        let m =
            parse_off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 255 0 0\n\n# end\n  \n", Path::new("t.off")).unwrap();
        assert_eq!(m.polygons, vec![vec![0, 1, 2]]);
    }

    /// A vertex or face line that stops short is an error naming it. Read on into the
    /// next line, a face `3 0 1` took the next face's count as its last index, and
    /// every later face shifted, without an error whenever the counts still ran out at
    /// the end. Non-numbers after the values are errors too; numbers (colours) are not.
    #[test]
    fn a_short_line_is_an_error_not_a_read_of_the_next() {
        let read = |text: &str| parse_off(text, Path::new("t.off")).map_err(|e| e.to_string());
        let head = "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
        let e = read(&format!("{head}3 0 1\n3 0 1 3\n3 1 2 3\n")).unwrap_err();
        assert_eq!(e, "t.off: line 7: face 0 has 2 of its 3 vertex indices on its line; a face line is n i_1 ... i_n");
        let e = read("OFF\n4 2 0\n0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n").unwrap_err();
        assert_eq!(e, "t.off: line 3: vertex 0 has 2 coordinates on its line; a vertex line is x y z");
        let e = read(&format!("{head}3 0 1 2\n3 0 1 3 red\n")).unwrap_err();
        assert_eq!(e, "t.off: line 8: face 1: 'red' after it is not a number (a colour or normal value)");
        let e = read("OFF\n4 2 0\n0 0 0 x\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n").unwrap_err();
        assert_eq!(e, "t.off: line 3: vertex 0: 'x' after it is not a number (a colour or normal value)");
        // The counts line holds V F and optionally E: anything else is no count (it
        // was ignored, `4 2 1e` read as `4 2`).
        for counts in ["4 2 1e", "4 2 0 7", "4 2 -1"] {
            let e = read(&format!("OFF\n{counts}\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n")).unwrap_err();
            assert!(
                e.starts_with("t.off: line 2: '") && e.contains("on the counts line: it holds V F"),
                "{counts}: {e}"
            );
        }
        assert!(read("OFF\n4 2\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3 # c\n").is_ok());
        let m = read("COFF 4 2 0\n0 0 0 1 0 0 1\n1 0 0 0.5 0.5 0.5 1\n0 1 0\n0 0 1 # c\n3 0 1 2 255 0 0\n3 0 1 3\n")
            .unwrap();
        assert_eq!(m.positions[1], [1.0, 0.0, 0.0]);
        assert_eq!(m.polygons, vec![vec![0, 1, 2], vec![0, 1, 3]]);
    }
}
