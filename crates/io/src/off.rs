//! Object File Format (OFF): `OFF`, then `V F E`, `V` lines `x y z`, `F` lines
//! `n i_1 ... i_n` (0-based); `#` starts a comment.

use crate::error::{IoError, Location};
use crate::raw::{RawMesh, Tokens};
use std::path::Path;

/// Parses OFF text; `path` only names the file in errors.
pub fn parse_off(text: &str, path: &Path) -> Result<RawMesh, IoError> {
    let mut t = Tokens::new(text, 1, Some('#'));
    let err = |t: &Tokens, msg: String| IoError::parse(path, Location::Line(t.line().max(1)), msg);
    match t.next_token() {
        Some("OFF") => {}
        _ => return Err(err(&t, "the file must start with 'OFF'".into())),
    }
    let count = |t: &mut Tokens, what: &str| -> Result<usize, IoError> {
        let s = t.next_token().ok_or_else(|| err(t, format!("missing the {what} count")))?;
        s.parse().map_err(|_| err(t, format!("'{s}' is not a {what} count")))
    };
    let (nv, nf, _ne) = (count(&mut t, "vertex")?, count(&mut t, "face")?, count(&mut t, "edge")?);
    let mut m = RawMesh::default();
    for v in 0..nv {
        let mut p = [0.0; 3];
        for x in p.iter_mut() {
            let s = t.next_token().ok_or_else(|| err(&t, format!("file ends inside vertex {v}: truncated")))?;
            *x = s.parse().map_err(|_| err(&t, format!("vertex {v}: '{s}' is not a number")))?;
        }
        m.positions.push(p);
        m.position_locations.push(Location::Line(t.line()));
    }
    for f in 0..nf {
        let n =
            count(&mut t, "face-vertex").map_err(|_| err(&t, format!("face {f}: missing or invalid vertex count")))?;
        let mut poly = Vec::with_capacity(n.min(16));
        for _ in 0..n {
            let s = t.next_token().ok_or_else(|| err(&t, format!("file ends inside face {f}: truncated")))?;
            poly.push(s.parse().map_err(|_| err(&t, format!("face {f}: '{s}' is not a vertex index")))?);
        }
        m.polygons.push(poly);
        m.polygon_locations.push(Location::Line(t.line()));
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
