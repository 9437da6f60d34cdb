//! Wavefront OBJ: `v x y z` and `f a b c ...` statements (1-based or negative relative
//! indices, `v/vt/vn` forms accepted, each vt and vn index naming one of the file's,
//! `\` continuing a line); every other statement is ignored, but a line that starts
//! with a number, which no statement does, is an error.
//!
//! Hand-written rather than `tobj`: tobj renumbers vertices per object in order of
//! first use and drops vertices that no face uses, while here vertex ids must be the
//! positions in the file (edit files name them), and errors must name the line.

use crate::error::{IoError, Location};
use crate::raw::RawMesh;
use std::borrow::Cow;
use std::fmt::Write as _;
use std::path::Path;

/// Parses OBJ text; `path` only names the file in errors.
pub fn parse_obj(text: &str, path: &Path) -> Result<RawMesh, IoError> {
    let mut m = RawMesh::default();
    // Texture coordinates and normals: how many so far, and the largest positive index
    // a face corner gave each (checked against the file's count at the end).
    let mut attributes = [Attribute::new("vt", "texture coordinate"), Attribute::new("vn", "normal")];
    for (line_no, line) in statements(text) {
        let err = |message: String| IoError::parse(path, Location::Line(line_no), message);
        let mut tok = line.split_whitespace();
        match tok.next() {
            Some("v") => {
                let vertex = m.positions.len();
                let values: Vec<&str> = tok.collect();
                // x y z, then a weight w (for rational curves: the position is x y z
                // still) or a colour r g b (a): read past, but numbers all the same.
                if !matches!(values.len(), 3 | 4 | 6 | 7) {
                    let message = format!(
                        "vertex {vertex} has {} values; a vertex is x y z, then optionally w, or r g b, or r g b a",
                        values.len()
                    );
                    return Err(err(message));
                }
                let mut p = [0.0; 3];
                for (a, t) in values.iter().enumerate() {
                    let v: f64 = t.parse().map_err(|_| err(format!("vertex {vertex}: '{t}' is not a number")))?;
                    if let Some(slot) = p.get_mut(a) {
                        *slot = v;
                    }
                }
                m.positions.push(p);
                m.position_locations.push(Location::Line(line_no));
            }
            Some("vt") => attributes[0].count += 1,
            Some("vn") => attributes[1].count += 1,
            Some("f") => {
                let mut poly = Vec::with_capacity(3);
                for t in tok {
                    let bad = || err(format!("face {}: '{t}' is not a vertex index", m.polygons.len()));
                    // v, v/vt, v//vn or v/vt/vn: the texture and normal indices are read
                    // past, but must be integers (or absent) naming a vt or vn all the same.
                    let mut parts = t.split('/');
                    let idx = parts.next().unwrap_or("");
                    let rest: Vec<&str> = parts.collect();
                    if rest.len() > 2 {
                        return Err(bad());
                    }
                    for (attribute, r) in attributes.iter_mut().zip(&rest).filter(|(_, r)| !r.is_empty()) {
                        let j: i64 = r.parse().map_err(|_| bad())?;
                        let face = m.polygons.len();
                        if j == 0 {
                            let message = format!(
                                "face {face}: '{t}': {} indices start at 1 (or count back from -1)",
                                attribute.name
                            );
                            return Err(err(message));
                        }
                        if j < -(attribute.count as i64) {
                            return Err(err(attribute.beyond(face, t, j)));
                        }
                        if j > attribute.largest.as_ref().map_or(0, |l| l.index) {
                            attribute.largest = Some(Corner { index: j, line: line_no, face, corner: t.to_string() });
                        }
                    }
                    let i: i64 = idx.parse().map_err(|_| bad())?;
                    let n = m.positions.len() as i64;
                    // 1-based, or negative: relative to the vertices read so far.
                    let zero_based = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        n + i
                    } else {
                        let face = m.polygons.len();
                        return Err(err(format!(
                            "face {face}: '{t}': vertex indices start at 1 (or count back from -1)"
                        )));
                    };
                    if zero_based < 0 {
                        return Err(err(format!(
                            "face {}: relative index {i} points before the first vertex",
                            m.polygons.len()
                        )));
                    }
                    poly.push(zero_based as usize);
                }
                m.polygons.push(poly);
                m.polygon_locations.push(Location::Line(line_no));
            }
            // Every OBJ statement starts with a keyword; numbers alone are a damaged
            // line (a `v` or `f` lost), which skipped would drop a vertex or a face.
            Some(t) if t.starts_with(|c: char| c.is_ascii_digit() || matches!(c, '-' | '+' | '.')) => {
                return Err(err(format!(
                    "'{t}' starts the line where a statement keyword (v, f, vt, ...) should: a line of numbers \
                     alone is damaged (a lost 'v' or 'f'?)"
                )));
            }
            _ => {}
        }
    }
    for attribute in &attributes {
        if let Some(c) = attribute.largest.as_ref().filter(|c| c.index > attribute.count as i64) {
            let message = attribute.beyond(c.face, &c.corner, c.index);
            return Err(IoError::parse(path, Location::Line(c.line), message));
        }
    }
    Ok(m)
}

/// A face corner's texture or normal index, where it was read.
struct Corner {
    index: i64,
    line: usize,
    face: usize,
    corner: String,
}

/// The texture coordinates (`vt`) or normals (`vn`) of an OBJ file, as far as faces
/// index them: a positive index may name one defined later in the file, a negative one
/// counts back from the last defined so far.
struct Attribute {
    statement: &'static str,
    name: &'static str,
    count: usize,
    largest: Option<Corner>,
}

impl Attribute {
    fn new(statement: &'static str, name: &'static str) -> Attribute {
        Attribute { statement, name, count: 0, largest: None }
    }

    /// The error of face `face`'s `corner` naming `index`, beyond the `count` so far.
    fn beyond(&self, face: usize, corner: &str, index: i64) -> String {
        let (statement, name, count) = (self.statement, self.name, self.count);
        let (verb, plural) = if count == 1 { ("is", "") } else { ("are", "s") };
        let defined = if index < 0 { "defined before it" } else { "in the file" };
        format!("face {face}: '{corner}' names {name} {index}, and there {verb} {count} {name}{plural} ({statement}) {defined}")
    }
}

/// The statements of OBJ text with their (first) line numbers, comments dropped: a
/// line that ends in `\` continues on the next, as the format allows.
fn statements(text: &str) -> impl Iterator<Item = (usize, Cow<'_, str>)> {
    fn uncommented(line: &str) -> &str {
        line.split('#').next().unwrap_or("")
    }
    let mut lines = text.lines().enumerate();
    std::iter::from_fn(move || {
        let (l, first) = lines.next()?;
        let mut statement = Cow::Borrowed(uncommented(first));
        while let Some(head) = statement.trim_end().strip_suffix('\\') {
            let next = lines.next().map_or("", |(_, next)| uncommented(next));
            statement = Cow::Owned(format!("{head} {next}"));
        }
        Some((l + 1, statement))
    })
}

/// OBJ text of `positions` and triangles `faces` (1-based), every coordinate written
/// with the shortest digits that read back to the same `f64`.
pub fn obj_string(positions: &[[f64; 3]], faces: &[[usize; 3]]) -> String {
    let mut s = String::with_capacity(40 * positions.len() + 20 * faces.len());
    for p in positions {
        let _ = writeln!(s, "v {} {} {}", Shortest(p[0]), Shortest(p[1]), Shortest(p[2]));
    }
    for f in faces {
        let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    s
}

pub(crate) use spacetime_geometry::Compact as Shortest;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_vertex_and_face_forms() {
        let text = "# c\nv 0 0 0\nv 1 0 0 1.0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2//1 -1\n";
        let m = parse_obj(text, Path::new("t.obj")).unwrap();
        assert_eq!(m.positions.len(), 3);
        assert_eq!(m.polygons, vec![vec![0, 1, 2]]);
        assert_eq!(m.polygon_locations, vec![Location::Line(7)]);
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_obj("v 0 0 0\nv 1 x 0\n", Path::new("a.obj")).unwrap_err().to_string();
        assert_eq!(e, "a.obj: line 2: vertex 1: 'x' is not a number");
        let e = parse_obj("v 0 0 0\nf 1 0 1\n", Path::new("a.obj")).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("'0'"), "{e}");
    }

    /// A vertex is x y z, then a weight or a colour; a face corner v/vt/vn, each index
    /// an integer. Anything else is a file this reader does not understand, and says
    /// so; a line ending in `\` continues on the next.
    #[test]
    fn vertex_values_and_face_corners_are_checked() {
        let read = |text: &str| parse_obj(text, Path::new("a.obj")).map_err(|e| e.to_string());
        let tri = "f 1 2 3\n";
        for v in ["0 1 0", "0 1 0 1", "0 1 0 0.5 0.5 0.5", "0 1 0 0.5 0.5 0.5 1"] {
            let m = read(&format!("v 0 0 0\nv 1 0 0\nv {v}\n{tri}")).unwrap();
            assert_eq!(m.positions[2], [0.0, 1.0, 0.0], "{v}");
        }
        let e = read(&format!("v 0 0 0\nv 1 0 0 1 0\nv 0 1 0\n{tri}")).unwrap_err();
        assert_eq!(
            e,
            "a.obj: line 2: vertex 1 has 5 values; a vertex is x y z, then optionally w, or r g b, or r g b a"
        );
        let e = read(&format!("v 0 0 0\nv 1 0 0 red\nv 0 1 0\n{tri}")).unwrap_err();
        assert_eq!(e, "a.obj: line 2: vertex 1: 'red' is not a number");
        let vertices = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        let three = format!("{vertices}vt 0 0\nvt 1 0\nvn 0 0 1\nvn 0 1 0\nvt 0 1\nvn 1 0 0\n");
        for f in ["1 2 3", "1/1 2/2 3/3", "1//1 2//2 3//3", "1/1/1 2/2/2 3/3/3", "1/ 2/ 3/", "-3 -2/-1 -1//-1"] {
            assert_eq!(read(&format!("{three}f {f}\n")).unwrap().polygons, vec![vec![0, 1, 2]], "{f}");
        }
        let e = read(&format!("{three}f 0/1 2 3\n")).unwrap_err();
        assert_eq!(e, "a.obj: line 10: face 0: '0/1': vertex indices start at 1 (or count back from -1)");
        for corner in ["1/a", "1//x", "1/1/1/1", "1/1.5"] {
            let e = read(&format!("{three}f {corner} 2 3\n")).unwrap_err();
            assert_eq!(e, format!("a.obj: line 10: face 0: '{corner}' is not a vertex index"));
        }
        // A texture or normal index names one that the file defines: a positive one
        // anywhere in it (the largest beyond is reported), a negative one before it.
        let e = read(&format!("{three}f 1/4 2/2 3/3\nf 1/3 2/9 3\nvt 1 1\n")).unwrap_err();
        assert_eq!(e, "a.obj: line 11: face 1: '2/9' names texture coordinate 9, and there are 4 texture coordinates (vt) in the file");
        assert_eq!(read(&format!("{three}f 1/4 2/2 3/3\nvt 1 1\n")).unwrap().polygons, vec![vec![0, 1, 2]]);
        let e = read(&format!("{vertices}vn 0 0 1\nf 1 2//-2 3\nvn 0 1 0\n")).unwrap_err();
        assert_eq!(e, "a.obj: line 5: face 0: '2//-2' names normal -2, and there is 1 normal (vn) defined before it");
        let e = read(&format!("{vertices}vn 0 0 1\nf 1 2 3//2\n")).unwrap_err();
        assert_eq!(e, "a.obj: line 5: face 0: '3//2' names normal 2, and there is 1 normal (vn) in the file");
        let e = read(&format!("{vertices}f 1/1 2/1 3/1\n")).unwrap_err();
        assert_eq!(e, "a.obj: line 4: face 0: '1/1' names texture coordinate 1, and there are 0 texture coordinates (vt) in the file");
        let e = read(&format!("{three}f 1/0 2 3\n")).unwrap_err();
        assert_eq!(e, "a.obj: line 10: face 0: '1/0': texture coordinate indices start at 1 (or count back from -1)");
        let m = read("v 0 0 \\\n 0\nv 1 0 0\nv 0 1 0\nf 1 2 \\\n3 # c \\\nv 9 9 9\n").unwrap();
        assert_eq!(m.positions, vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [9.0; 3]]);
        assert_eq!(m.polygons, vec![vec![0, 1, 2]]);
        assert_eq!(m.polygon_locations, vec![Location::Line(5)]);
        assert_eq!(m.position_locations[3], Location::Line(7));
    }

    #[test]
    fn shortest_digits_round_trip() {
        for x in [0.1, 1.0 / 3.0, -2.5e-300, 1e300, 123456.789, f64::MIN_POSITIVE, 0.0, -0.0] {
            let s = Shortest(x).to_string();
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
        }
    }
}
