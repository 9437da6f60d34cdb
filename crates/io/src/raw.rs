//! What a mesh file holds before validation: points and polygons, with their locations.

use crate::error::{IoError, Location};
use spacetime_topology::{listed_ids, TopologyError, Triangle};
use std::path::Path;

/// Points and polygons as read, each polygon with the location it came from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawMesh {
    /// One point per vertex, in file order.
    pub positions: Vec<[f64; 3]>,
    /// Where each point came from.
    pub position_locations: Vec<Location>,
    /// Polygons (0-based vertex ids), in file order.
    pub polygons: Vec<Vec<usize>>,
    /// Where each polygon came from.
    pub polygon_locations: Vec<Location>,
}

/// What a reader does with a polygon of more than three vertices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Polygons {
    /// Refuses it, naming the face and its vertex count.
    #[default]
    Refuse,
    /// Splits it into the fan `(0, i, i+1)`.
    FanTriangulate,
}

impl RawMesh {
    /// Checks coordinates and indices and returns triangles; polygons with more than three
    /// vertices are an error unless `polygons` asks for fan triangulation `(0, i, i+1)`.
    pub fn triangles(&self, path: &Path, polygons: Polygons) -> Result<Vec<Triangle>, IoError> {
        for (i, p) in self.positions.iter().enumerate() {
            if let Some(a) = (0..3).find(|&a| !p[a].is_finite()) {
                return Err(IoError::parse(
                    path,
                    self.position_locations[i].clone(),
                    format!(
                        "vertex {i}: coordinate {} is {}{}, not a finite number",
                        ['x', 'y', 'z'][a],
                        p[a],
                        // A text `1e5000` reads as inf.
                        if p[a].is_infinite() { " (or beyond the largest double, 1.8e308)" } else { "" }
                    ),
                ));
            }
        }
        let n = self.positions.len();
        let mut out = Vec::with_capacity(self.polygons.len());
        for (f, poly) in self.polygons.iter().enumerate() {
            let loc = &self.polygon_locations[f];
            if poly.len() < 3 {
                return Err(IoError::parse(
                    path,
                    loc.clone(),
                    format!("face {f} has {} vertices; a face needs 3", poly.len()),
                ));
            }
            if let Some(&bad) = poly.iter().find(|&&v| v >= n) {
                return Err(IoError::parse(
                    path,
                    loc.clone(),
                    format!("face {f} refers to vertex {bad} (0-based), but the file has {n} vertices"),
                ));
            }
            if let Some(v) = repeated_vertex(poly) {
                // Its fan would hold a triangle with the vertex twice, or a pinch.
                let message = format!("face {f} repeats vertex {v}: {}", listed_ids(poly));
                return Err(IoError::parse(path, loc.clone(), message));
            }
            if poly.len() > 3 && polygons == Polygons::Refuse {
                return Err(IoError::NotTriangle {
                    path: path.to_path_buf(),
                    location: loc.clone(),
                    face: f,
                    count: poly.len(),
                });
            }
            for i in 1..poly.len() - 1 {
                out.push([poly[0], poly[i], poly[i + 1]]);
            }
        }
        Ok(out)
    }

    /// Where the faces and the vertex that `e` (an error of [`RawMesh::triangles`]'s
    /// triangles) names stand in the file: `" (face 3: line 8; face 5: line 10)"`. After
    /// fan triangulation a triangle is named with the file's face it came from
    /// (`"triangle 4: of the file's face 2, line 7"`). Empty where the file's own numbers
    /// say it all (a binary file's faces are its elements).
    pub fn locate(&self, e: &TopologyError) -> String {
        const SHOWN: usize = 4;
        let triangulated = self.polygons.iter().any(|p| p.len() > 3);
        let mut polygon_of = Vec::new();
        if triangulated {
            for (p, poly) in self.polygons.iter().enumerate() {
                polygon_of.extend(std::iter::repeat(p).take(poly.len().saturating_sub(2)));
            }
        }
        let faces = e.faces();
        let mut parts: Vec<String> = faces
            .iter()
            .take(SHOWN)
            .filter_map(|&t| {
                if triangulated {
                    let p = *polygon_of.get(t)?;
                    Some(format!("triangle {t}: of the file's face {p}, {}", self.polygon_locations.get(p)?))
                } else {
                    let loc = self.polygon_locations.get(t)?;
                    matches!(loc, Location::Line(_)).then(|| format!("face {t}: {loc}"))
                }
            })
            .collect();
        if faces.len() > SHOWN && !parts.is_empty() {
            parts.push("...".into());
        }
        if let Some(v) = e.vertex() {
            if let Some(loc @ Location::Line(_)) = self.position_locations.get(v) {
                parts.push(format!("vertex {v}: {loc}"));
            }
        }
        if parts.is_empty() {
            String::new()
        } else {
            format!(" ({})", parts.join("; "))
        }
    }
}

/// A vertex that `poly` holds twice, if any: pairwise for a small polygon, by sorting a
/// copy for a large one (a hostile file's polygon may hold millions).
fn repeated_vertex(poly: &[usize]) -> Option<usize> {
    if poly.len() <= 16 {
        return poly.iter().enumerate().find_map(|(i, v)| poly[i + 1..].contains(v).then_some(*v));
    }
    let mut sorted = poly.to_vec();
    sorted.sort_unstable();
    sorted.windows(2).find(|w| w[0] == w[1]).map(|w| w[0])
}

/// `bytes` with every carriage return that ends a line by itself (classic Mac OS line
/// ends, `\r` alone) made a line feed; `\r\n` and text without a lone `\r` are kept as
/// they are (borrowed). Readers split lines at `\n`: a file of `\r`-ended lines was one
/// line to them ("vertex 0 has 15 values").
pub(crate) fn lone_cr_as_lf(bytes: &[u8]) -> std::borrow::Cow<'_, [u8]> {
    let lone = |i: usize| bytes[i] == b'\r' && bytes.get(i + 1) != Some(&b'\n');
    if !(0..bytes.len()).any(lone) {
        return std::borrow::Cow::Borrowed(bytes);
    }
    std::borrow::Cow::Owned((0..bytes.len()).map(|i| if lone(i) { b'\n' } else { bytes[i] }).collect())
}

/// A whitespace tokenizer over text lines that remembers the 1-based line of each token.
#[derive(Clone)]
pub(crate) struct Tokens<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    current: std::str::SplitWhitespace<'a>,
    line: usize,
    comment: Option<char>,
}

impl<'a> Tokens<'a> {
    /// Tokens of `text`, whose first line is line `first_line` (1-based) of its file,
    /// skipping from `comment` to the end of each line.
    pub(crate) fn new(text: &'a str, first_line: usize, comment: Option<char>) -> Self {
        let line = first_line.saturating_sub(1);
        Self { lines: text.lines().enumerate(), current: "".split_whitespace(), line, comment }
    }

    /// The line of the last token returned (or the last line read).
    pub(crate) fn line(&self) -> usize {
        self.line
    }

    /// Takes the rest of the current line's tokens (trailing values such as colours).
    pub(crate) fn rest_of_line(&mut self) -> std::str::SplitWhitespace<'a> {
        std::mem::replace(&mut self.current, "".split_whitespace())
    }

    /// The next token if the current line has one left.
    pub(crate) fn next_on_line(&mut self) -> Option<&'a str> {
        self.current.next()
    }

    /// The next token of the current line, left to be read.
    pub(crate) fn peek_on_line(&self) -> Option<&'a str> {
        self.current.clone().next()
    }

    /// The next token and its line.
    pub(crate) fn next_token(&mut self) -> Option<&'a str> {
        loop {
            if let Some(t) = self.current.next() {
                return Some(t);
            }
            let (_, l) = self.lines.next()?;
            self.line += 1;
            let l = match self.comment.and_then(|c| l.find(c)) {
                Some(p) => &l[..p],
                None => l,
            };
            self.current = l.split_whitespace();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A polygon that repeats a vertex is refused naming it, at any size; one of a
    /// million vertices is checked in a moment (pairwise it would take minutes).
    #[test]
    fn a_polygon_repeating_a_vertex_is_refused_at_any_size() {
        for (poly, want) in [(vec![0, 1, 2, 1], Some(1)), (vec![0, 1, 2, 3], None), (vec![2, 2, 0], Some(2))] {
            assert_eq!(repeated_vertex(&poly), want, "{poly:?}");
        }
        let n = 1_000_000;
        let mut big: Vec<usize> = (0..n).collect();
        assert_eq!(repeated_vertex(&big), None);
        big[n - 1] = 500_000;
        assert_eq!(repeated_vertex(&big), Some(500_000));
        let mesh = RawMesh {
            positions: vec![[0.0; 3]; n],
            position_locations: vec![Location::File; n],
            polygons: vec![big],
            polygon_locations: vec![Location::Line(9)],
        };
        let started = std::time::Instant::now();
        let e = mesh.triangles(Path::new("big.obj"), Polygons::FanTriangulate).unwrap_err().to_string();
        assert_eq!(e, "big.obj: line 9: face 0 repeats vertex 500000: [0, 1, 2, 3, 4, 5, 6, 7] and 999992 more");
        assert!(started.elapsed().as_secs_f64() < 10.0);
    }
}
