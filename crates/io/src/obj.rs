//! Wavefront OBJ: `v x y z` and `f a b c ...` lines (1-based or negative relative
//! indices, `v/vt/vn` forms accepted); every other statement is ignored.
//!
//! Hand-written rather than `tobj`: tobj renumbers vertices per object in order of
//! first use and drops vertices that no face uses, while here vertex ids must be the
//! positions in the file (edit files name them), and errors must name the line.

use crate::error::{IoError, Location};
use crate::raw::RawMesh;
use std::fmt::Write as _;
use std::path::Path;

/// Parses OBJ text; `path` only names the file in errors.
pub fn parse_obj(text: &str, path: &Path) -> Result<RawMesh, IoError> {
    let mut m = RawMesh::default();
    for (l, line) in text.lines().enumerate() {
        let line_no = l + 1;
        let line = line.split('#').next().unwrap_or("");
        let mut tok = line.split_whitespace();
        match tok.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for (a, slot) in p.iter_mut().enumerate() {
                    let t = tok.next().ok_or_else(|| {
                        IoError::parse(
                            path,
                            Location::Line(line_no),
                            format!("vertex {} has {a} coordinates, expected 3", m.positions.len()),
                        )
                    })?;
                    *slot = t.parse().map_err(|_| {
                        IoError::parse(
                            path,
                            Location::Line(line_no),
                            format!("vertex {}: '{t}' is not a number", m.positions.len()),
                        )
                    })?;
                }
                m.positions.push(p);
                m.position_locations.push(Location::Line(line_no));
            }
            Some("f") => {
                let mut poly = Vec::with_capacity(3);
                for t in tok {
                    let idx = t.split('/').next().unwrap_or("");
                    let bad = || {
                        IoError::parse(
                            path,
                            Location::Line(line_no),
                            format!("face {}: '{t}' is not a vertex index", m.polygons.len()),
                        )
                    };
                    let i: i64 = idx.parse().map_err(|_| bad())?;
                    let n = m.positions.len() as i64;
                    // 1-based, or negative: relative to the vertices read so far.
                    let zero_based = if i > 0 {
                        i - 1
                    } else if i < 0 {
                        n + i
                    } else {
                        return Err(bad());
                    };
                    if zero_based < 0 {
                        return Err(IoError::parse(
                            path,
                            Location::Line(line_no),
                            format!("face {}: relative index {i} points before the first vertex", m.polygons.len()),
                        ));
                    }
                    poly.push(zero_based as usize);
                }
                m.polygons.push(poly);
                m.polygon_locations.push(Location::Line(line_no));
            }
            _ => {}
        }
    }
    Ok(m)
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
        let text = "# c\nv 0 0 0\nv 1 0 0 1.0\nv 0 1 0\nvn 0 0 1\nf 1/1/1 2//1 -1\n";
        let m = parse_obj(text, Path::new("t.obj")).unwrap();
        assert_eq!(m.positions.len(), 3);
        assert_eq!(m.polygons, vec![vec![0, 1, 2]]);
        assert_eq!(m.polygon_locations, vec![Location::Line(6)]);
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_obj("v 0 0 0\nv 1 x 0\n", Path::new("a.obj")).unwrap_err().to_string();
        assert_eq!(e, "a.obj: line 2: vertex 1: 'x' is not a number");
        let e = parse_obj("v 0 0 0\nf 1 0 1\n", Path::new("a.obj")).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("'0'"), "{e}");
    }

    #[test]
    fn shortest_digits_round_trip() {
        for x in [0.1, 1.0 / 3.0, -2.5e-300, 1e300, 123456.789, f64::MIN_POSITIVE, 0.0, -0.0] {
            let s = Shortest(x).to_string();
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
        }
    }
}
