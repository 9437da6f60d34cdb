//! What a mesh file holds before validation: points and polygons, with their locations.

use crate::error::{IoError, Location};
use spacetime_topology::{TopologyError, Triangle};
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
                    format!("vertex {i}: coordinate {} is {}, not a finite number", ['x', 'y', 'z'][a], p[a]),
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
            if let Some(v) = poly.iter().enumerate().find_map(|(i, v)| poly[i + 1..].contains(v).then_some(*v)) {
                // Its fan would hold a triangle with the vertex twice, or a pinch.
                return Err(IoError::parse(path, loc.clone(), format!("face {f} repeats vertex {v}: {poly:?}")));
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
}

impl RawMesh {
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

/// A whitespace tokenizer over text lines that remembers the 1-based line of each token.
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
