//! Stanford PLY, ascii and binary (either byte order): the `vertex` element's `x y z`
//! and the `face` element's `vertex_indices` (or `vertex_index`) list; other elements
//! and properties are read past. An ascii item is one line of values.
//!
//! Hand-written rather than `ply-rs` (unmaintained since 2020): every read is bounds
//! checked so that a truncated or corrupted file is an error naming the element, never
//! a panic or an allocation sized by a corrupt header.

use crate::error::{IoError, Location};
use crate::obj::Shortest;
use crate::raw::{RawMesh, Tokens};
use std::fmt::Write as _;
use std::path::Path;

/// A PLY file's encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyEncoding {
    /// Text.
    Ascii,
    /// Little-endian binary.
    BinaryLittleEndian,
    /// Big-endian binary.
    BinaryBigEndian,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    /// The type's name as PLY headers spell it.
    fn name(self) -> &'static str {
        match self {
            Scalar::I8 => "char",
            Scalar::U8 => "uchar",
            Scalar::I16 => "short",
            Scalar::U16 => "ushort",
            Scalar::I32 => "int",
            Scalar::U32 => "uint",
            Scalar::F32 => "float",
            Scalar::F64 => "double",
        }
    }

    /// Why the text value `v` cannot be stored in this type, if it cannot: an integer
    /// type's values are integers in its range, a `float`'s at most `f32::MAX` in
    /// magnitude. (Binary values hold by construction; a non-finite float is left to
    /// the mesh's own checks, which name it.)
    fn refuses(self, v: f64) -> Option<String> {
        let (lo, hi) = match self {
            Scalar::I8 => (i8::MIN as f64, i8::MAX as f64),
            Scalar::U8 => (0.0, u8::MAX as f64),
            Scalar::I16 => (i16::MIN as f64, i16::MAX as f64),
            Scalar::U16 => (0.0, u16::MAX as f64),
            Scalar::I32 => (i32::MIN as f64, i32::MAX as f64),
            Scalar::U32 => (0.0, u32::MAX as f64),
            Scalar::F32 => {
                let fits = !v.is_finite() || v.abs() <= f32::MAX as f64;
                return (!fits).then(|| format!("beyond the range of float (at most {:e} in magnitude)", f32::MAX));
            }
            Scalar::F64 => return None,
        };
        if v.fract() != 0.0 || !v.is_finite() {
            return Some(format!("not an integer, as type {} must be", self.name()));
        }
        (v < lo || v > hi).then(|| format!("beyond the range of {} ({lo} to {hi})", self.name()))
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Debug, Clone)]
enum Property {
    Scalar(String, Scalar),
    List(String, Scalar, Scalar),
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar(name, _) | Property::List(name, _, _) => name,
        }
    }
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

/// A parsed PLY header: the encoding, the elements in file order, and where the body
/// starts (its byte offset and, for ascii files, its first line number).
struct Header {
    encoding: PlyEncoding,
    elements: Vec<Element>,
    body_start: usize,
    first_body_line: usize,
}

/// Which properties of an element the mesh takes: the `x y z` positions of `vertex`,
/// the index list of `face`.
#[derive(Clone, Copy)]
struct Roles {
    xyz: Option<[usize; 3]>,
    faces: Option<usize>,
}

/// Parses a PLY file's bytes; `path` only names the file in errors.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<RawMesh, IoError> {
    let converted = with_lf_line_ends(bytes);
    let bytes = converted.as_deref().unwrap_or(bytes);
    let header = parse_header(bytes, path)?;
    let body = &bytes[header.body_start..];
    // Bytes that are not UTF-8 make their token an error that names its line.
    let ascii_text = String::from_utf8_lossy(body);
    let mut reader: Box<dyn ValueReader> = match header.encoding {
        PlyEncoding::Ascii => Box::new(AsciiReader { tokens: Tokens::new(&ascii_text, header.first_body_line, None) }),
        PlyEncoding::BinaryLittleEndian => Box::new(BinaryReader { data: body, pos: 0, big_endian: false }),
        PlyEncoding::BinaryBigEndian => Box::new(BinaryReader { data: body, pos: 0, big_endian: true }),
    };
    if !header.elements.iter().any(|e| e.name == "vertex") {
        return Err(IoError::parse(path, Location::File, "no vertex element"));
    }
    let mut m = RawMesh::default();
    for e in &header.elements {
        let roles = e.roles(path)?;
        if e.properties.is_empty() {
            continue; // nothing to read, however large the count
        }
        for index in 0..e.count {
            read_item(&mut *reader, path, e, index, roles, &mut m)?;
        }
    }
    if let Some((location, what)) = reader.trailing() {
        // More data than the header declares: a count is wrong, and what it left out
        // (faces, say) would be lost without a word.
        let counts: Vec<String> = header.elements.iter().map(|e| format!("'element {} {}'", e.name, e.count)).collect();
        let message = format!(
            "{what} after the last element: the header declares {}, and the file holds more; correct the counts",
            counts.join(", ")
        );
        return Err(IoError::parse(path, location, message));
    }
    Ok(m)
}

/// Reads the header up to `end_header`: the `ply` magic, `format`, `element` and
/// `property` lines (comments and `obj_info` skipped).
fn parse_header(bytes: &[u8], path: &Path) -> Result<Header, IoError> {
    let header_err = |line: usize, msg: String| IoError::parse(path, Location::Line(line), msg);
    let (text_end, body_start) = find_end_header(bytes).ok_or_else(|| {
        // A line that starts with the keyword but holds more is named as such.
        let lines = bytes.split(|&b| b == b'\n').take_while(|l| !l.contains(&0)).take(10_000);
        match lines.enumerate().find(|(_, l)| l.split(u8::is_ascii_whitespace).next() == Some(b"end_header")) {
            Some((i, l)) => {
                let l = String::from_utf8_lossy(l);
                header_err(i + 1, format!("'{}': the header ends in a line of 'end_header' alone", l.trim_end()))
            }
            None => header_err(1, "no 'end_header' line: not a PLY file, or a truncated header".into()),
        }
    })?;
    let text = String::from_utf8_lossy(&bytes[..text_end]);
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, l)) if l.trim_end() == "ply" => {}
        _ => return Err(header_err(1, "the first line must be 'ply'".into())),
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for (i, line) in lines {
        let n = i + 1;
        let t: Vec<&str> = line.split_whitespace().collect();
        let mut add_property = |p: Property, name: &str| {
            let e = elements.last_mut().ok_or_else(|| header_err(n, format!("property {name} before any element")))?;
            if e.properties.iter().any(|q| q.name() == name) {
                // Which of the two the file means is anyone's guess.
                return Err(header_err(n, format!("element {}: property {name} declared twice", e.name)));
            }
            e.properties.push(p);
            Ok::<(), IoError>(())
        };
        match t.as_slice() {
            ["format", f, version] => {
                if encoding.is_some() {
                    // Which of the two the data is written in is a guess.
                    return Err(header_err(n, "the format is declared twice".to_string()));
                }
                if version.parse::<f64>() != Ok(1.0) {
                    // The only PLY version there is; another would be read by rules it may not keep.
                    return Err(header_err(n, format!("format version '{version}': only PLY 1.0 is known")));
                }
                encoding = Some(match *f {
                    "ascii" => PlyEncoding::Ascii,
                    "binary_little_endian" => PlyEncoding::BinaryLittleEndian,
                    "binary_big_endian" => PlyEncoding::BinaryBigEndian,
                    other => return Err(header_err(n, format!("unknown format '{other}'"))),
                })
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, count] => {
                let count =
                    count.parse().map_err(|_| header_err(n, format!("element {name}: '{count}' is not a count")))?;
                if elements.iter().any(|e| e.name == *name) {
                    return Err(header_err(n, format!("element {name} declared twice")));
                }
                elements.push(Element { name: name.to_string(), count, properties: Vec::new() });
            }
            ["property", "list", c, item, name] => {
                let (Some(c), Some(item)) = (Scalar::parse(c), Scalar::parse(item)) else {
                    return Err(header_err(n, format!("property {name}: unknown list types")));
                };
                if matches!(c, Scalar::F32 | Scalar::F64) {
                    // A count of 2.5 items, or one that binary data reads as a float, is no count.
                    let message = format!("property {name}: a list's count is of an integer type, not {}", c.name());
                    return Err(header_err(n, message));
                }
                add_property(Property::List(name.to_string(), c, item), name)?;
            }
            ["property", ty, name] => {
                let ty =
                    Scalar::parse(ty).ok_or_else(|| header_err(n, format!("property {name}: unknown type '{ty}'")))?;
                add_property(Property::Scalar(name.to_string(), ty), name)?;
            }
            _ => return Err(header_err(n, format!("unrecognised header line '{line}'"))),
        }
    }
    let encoding = encoding.ok_or_else(|| header_err(2, "no 'format' line".into()))?;
    Ok(Header { encoding, elements, body_start, first_body_line: text.lines().count() + 2 })
}

impl Element {
    /// The properties the mesh takes from this element; an error where `vertex` lacks
    /// an axis or `face` its index list.
    fn roles(&self, path: &Path) -> Result<Roles, IoError> {
        let mut roles = Roles { xyz: None, faces: None };
        if self.name == "vertex" {
            let find = |axis: &str| {
                self.properties.iter().position(|p| matches!(p, Property::Scalar(n, _) if n == axis)).ok_or_else(|| {
                    let list = self.properties.iter().any(|p| matches!(p, Property::List(n, _, _) if n == axis));
                    let message = match list {
                        true => format!("the vertex element's '{axis}' is a list; a coordinate is one scalar property"),
                        false => format!("the vertex element has no '{axis}' property"),
                    };
                    IoError::parse(path, Location::File, message)
                })
            };
            roles.xyz = Some([find("x")?, find("y")?, find("z")?]);
        }
        if self.name == "face" {
            // The faces' index list, by either of its usual names.
            let indices = |n: &str| n == "vertex_indices" || n == "vertex_index";
            let mut lists =
                self.properties.iter().enumerate().filter(|(_, p)| matches!(p, Property::List(n, _, _) if indices(n)));
            let (list, _) = lists.next().ok_or_else(|| {
                let scalar = self.properties.iter().any(|p| matches!(p, Property::Scalar(n, _) if indices(n)));
                let message = match scalar {
                    true => "the face element's 'vertex_indices' is a scalar property; it must be a list (property list uchar int vertex_indices)",
                    false => "the face element has no 'vertex_indices' list",
                };
                IoError::parse(path, Location::File, message)
            })?;
            if lists.next().is_some() {
                // Which of the two holds the faces would be a guess.
                let message = "the face element has both a 'vertex_indices' and a 'vertex_index' list: keep one";
                return Err(IoError::parse(path, Location::File, message));
            }
            roles.faces = Some(list);
        }
        Ok(roles)
    }
}

/// Reads item `index` of element `e`, every property in order, into `m` where `roles`
/// says the mesh takes it.
fn read_item(
    reader: &mut dyn ValueReader,
    path: &Path,
    e: &Element,
    index: usize,
    roles: Roles,
    m: &mut RawMesh,
) -> Result<(), IoError> {
    let loc = |r: &dyn ValueReader| match r.line() {
        Some(l) => Location::Line(l),
        None => Location::Element { element: e.name.clone(), index },
    };
    let mut point = [0.0; 3];
    for (pi, p) in e.properties.iter().enumerate() {
        let (Property::Scalar(_, first_ty) | Property::List(_, first_ty, _)) = *p;
        let name = p.name();
        let value = |r: &mut dyn ValueReader, ty, first| {
            r.value(ty, first).map_err(|bad| truncated(path, loc(r), &e.name, index, name, bad))
        };
        let v = value(reader, first_ty, pi == 0)?;
        let Property::List(_, _, item_ty) = p else {
            if let Some(a) = roles.xyz.and_then(|xyz| xyz.iter().position(|&q| q == pi)) {
                point[a] = v;
            }
            continue;
        };
        let c = as_index(v).ok_or_else(|| {
            IoError::parse(path, loc(reader), format!("{} {index}: list '{name}' has invalid length {v}", e.name))
        })?;
        let is_faces = roles.faces == Some(pi);
        let mut poly = Vec::with_capacity(if is_faces { c.min(16) } else { 0 });
        for _ in 0..c {
            let v = value(reader, *item_ty, false)?;
            if is_faces {
                let i = as_index(v).ok_or_else(|| {
                    IoError::parse(path, loc(reader), format!("face {index}: {v} is not a vertex index"))
                })?;
                poly.push(i);
            }
        }
        if is_faces {
            m.polygons.push(poly);
            m.polygon_locations.push(loc(reader));
        }
    }
    if let Some(extra) = reader.rest_of_item() {
        let last = e.properties.last().map_or("", |p| p.name());
        let message = format!(
            "{} {index}: '{extra}' after its last property '{last}' on its line (an item is one line of its \
             properties' values)",
            e.name
        );
        return Err(IoError::parse(path, loc(reader), message));
    }
    if roles.xyz.is_some() {
        m.positions.push(point);
        m.position_locations.push(loc(reader));
    }
    Ok(())
}

fn truncated(path: &Path, loc: Location, element: &str, index: usize, property: &str, bad: Option<String>) -> IoError {
    if let Some(why) = bad {
        return IoError::parse(path, loc, format!("{element} {index}, property '{property}': {why}"));
    }
    let message = match loc {
        Location::Element { .. } => format!("truncated: the file ends in property '{property}'"),
        _ => format!("truncated: the file ends in {element} {index}, property '{property}'"),
    };
    IoError::parse(path, loc, message)
}

fn as_index(v: f64) -> Option<usize> {
    (v >= 0.0 && v.fract() == 0.0 && v < u32::MAX as f64 + 1.0).then_some(v as usize)
}

/// A file whose lines end in `\r` alone (classic Mac OS) with its header's, and an
/// ascii body's, line ends made `\n` (a binary body is kept as it is, from after
/// `end_header\r`); `None` for any other file, which is read as it is.
fn with_lf_line_ends(bytes: &[u8]) -> Option<Vec<u8>> {
    if !(bytes.starts_with(b"ply\r") && bytes.get(4) != Some(&b'\n')) {
        return None;
    }
    let key = b"\rend_header\r";
    let body_start = bytes.windows(key.len()).position(|w| w == key)? + key.len();
    // The slice ends in `end_header\r`, a lone `\r` in it whatever the body starts with.
    let mut out = crate::raw::lone_cr_as_lf(&bytes[..body_start]).into_owned();
    let ascii = out.windows(12).any(|w| w == b"format ascii");
    match ascii {
        true => out.extend_from_slice(&crate::raw::lone_cr_as_lf(&bytes[body_start..])),
        false => out.extend_from_slice(&bytes[body_start..]),
    }
    Some(out)
}

/// `(end of header text, start of body)`: the body starts after `end_header`, any
/// spaces or tabs after it, and its line break (`\n` or `\r\n`). Spaces or tabs may
/// stand before it on its line too.
fn find_end_header(bytes: &[u8]) -> Option<(usize, usize)> {
    let key = b"end_header";
    let mut from = 0;
    while let Some(p) = bytes[from..].windows(key.len()).position(|w| w == key) {
        let at = from + p;
        let after = at + key.len();
        let indent = bytes[..at].iter().rev().take_while(|&&b| b == b' ' || b == b'\t').count();
        let line_start = at == indent || bytes[at - indent - 1] == b'\n';
        if line_start {
            // Spaces or tabs may end the line, as on any header line.
            let after = after + bytes[after..].iter().take_while(|&&b| b == b' ' || b == b'\t').count();
            match bytes.get(after..after + 2) {
                Some([b'\r', b'\n']) => return Some((at, after + 2)),
                _ if bytes.get(after) == Some(&b'\n') => return Some((at, after + 1)),
                _ => {}
            }
        }
        from = after;
    }
    None
}

/// Reads scalars in order; `Err(None)` at the end of the data, `Err(Some(why))` for
/// a text token that is not a number of its declared type (`why` quotes it).
trait ValueReader {
    /// The next value, the `first` of an item's or not: ascii items are one line each,
    /// so only a first value may start a line (`Err(Some(..))` where a line ends early).
    fn value(&mut self, ty: Scalar, first: bool) -> Result<f64, Option<String>>;
    /// What follows an item's last value on its line (ascii), if anything.
    fn rest_of_item(&mut self) -> Option<String>;
    fn line(&self) -> Option<usize>;
    /// What is left after the last element, other than white space: where, and what.
    fn trailing(&mut self) -> Option<(Location, String)>;
}

struct AsciiReader<'a> {
    tokens: Tokens<'a>,
}

impl ValueReader for AsciiReader<'_> {
    fn value(&mut self, ty: Scalar, first: bool) -> Result<f64, Option<String>> {
        let t = match first {
            true => self.tokens.next_token().ok_or(None)?,
            false => match self.tokens.next_on_line() {
                Some(t) => t,
                // Read on into the next line, one short item shifted every later one.
                None if self.tokens.clone().next_token().is_some() => {
                    return Err(Some(
                        "its line ends before this value (an item is one line of its properties' \
                                     values)"
                            .into(),
                    ))
                }
                None => return Err(None),
            },
        };
        let v: f64 = t.parse().map_err(|_| Some(format!("'{t}' is not a number")))?;
        match ty.refuses(v) {
            Some(why) => Err(Some(format!("'{t}' is {why}"))),
            None => Ok(v),
        }
    }
    fn rest_of_item(&mut self) -> Option<String> {
        self.tokens.rest_of_line().next().map(str::to_string)
    }
    fn line(&self) -> Option<usize> {
        Some(self.tokens.line())
    }
    fn trailing(&mut self) -> Option<(Location, String)> {
        let t = self.tokens.next_token()?;
        Some((Location::Line(self.tokens.line()), format!("'{t}'")))
    }
}

struct BinaryReader<'a> {
    data: &'a [u8],
    pos: usize,
    big_endian: bool,
}

impl ValueReader for BinaryReader<'_> {
    fn value(&mut self, ty: Scalar, _first: bool) -> Result<f64, Option<String>> {
        let n = ty.size();
        let b = self.data.get(self.pos..self.pos + n).ok_or(None)?;
        self.pos += n;
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(b);
        if self.big_endian {
            a[..n].reverse();
        }
        Ok(match ty {
            Scalar::I8 => a[0] as i8 as f64,
            Scalar::U8 => a[0] as f64,
            Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(a),
        })
    }
    fn rest_of_item(&mut self) -> Option<String> {
        None
    }
    fn line(&self) -> Option<usize> {
        None
    }
    fn trailing(&mut self) -> Option<(Location, String)> {
        let rest = self.data.get(self.pos..).unwrap_or_default();
        let first = rest.iter().position(|b| !b.is_ascii_whitespace())?;
        Some((Location::File, format!("{} bytes from body byte {}", rest.len() - first, self.pos + first)))
    }
}

/// A PLY file of `positions` (as `double`) and triangles (`list uchar int`).
pub fn ply_bytes(positions: &[[f64; 3]], faces: &[[usize; 3]], encoding: PlyEncoding) -> Vec<u8> {
    let format = match encoding {
        PlyEncoding::Ascii => "ascii",
        PlyEncoding::BinaryLittleEndian => "binary_little_endian",
        PlyEncoding::BinaryBigEndian => "binary_big_endian",
    };
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment written by spacetime\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        positions.len(),
        faces.len()
    )
    .into_bytes();
    match encoding {
        PlyEncoding::Ascii => {
            let mut s = String::new();
            for p in positions {
                let _ = writeln!(s, "{} {} {}", Shortest(p[0]), Shortest(p[1]), Shortest(p[2]));
            }
            for f in faces {
                let _ = writeln!(s, "3 {} {} {}", f[0], f[1], f[2]);
            }
            out.extend_from_slice(s.as_bytes());
        }
        PlyEncoding::BinaryLittleEndian | PlyEncoding::BinaryBigEndian => {
            let be = encoding == PlyEncoding::BinaryBigEndian;
            out.reserve(24 * positions.len() + 13 * faces.len());
            for p in positions {
                for x in p {
                    out.extend_from_slice(&if be { x.to_be_bytes() } else { x.to_le_bytes() });
                }
            }
            for f in faces {
                out.push(3);
                for &i in f {
                    let i = i as i32;
                    out.extend_from_slice(&if be { i.to_be_bytes() } else { i.to_le_bytes() });
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRI: ([[f64; 3]; 3], [[usize; 3]; 1]) = ([[0.0, 0.0, 0.0], [1.0, 0.1, 0.0], [0.0, 1.0, 1e-300]], [[0, 1, 2]]);

    #[test]
    fn every_encoding_round_trips_bit_exactly() {
        for enc in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian, PlyEncoding::BinaryBigEndian] {
            let b = ply_bytes(&TRI.0, &TRI.1, enc);
            let m = parse_ply(&b, Path::new("t.ply")).unwrap();
            assert_eq!(m.positions, TRI.0.to_vec(), "{enc:?}");
            assert_eq!(m.polygons, vec![vec![0, 1, 2]]);
        }
    }

    /// An `end_header` line that holds more is named (it was "line 1: no 'end_header'
    /// line").
    #[test]
    fn an_end_header_line_with_more_is_named() {
        let b = ply_bytes(&TRI.0, &TRI.1, PlyEncoding::Ascii);
        let text = String::from_utf8(b).unwrap().replace("end_header", "end_header x");
        let e = parse_ply(text.as_bytes(), Path::new("t.ply")).unwrap_err().to_string();
        assert!(e.starts_with("t.ply: line ") && e.contains("'end_header x': the header ends in a line"), "{e}");
        let e = parse_ply(b"ply\nformat ascii 1.0\n", Path::new("t.ply")).unwrap_err().to_string();
        assert_eq!(e, "t.ply: line 1: no 'end_header' line: not a PLY file, or a truncated header");
    }

    /// Spaces or tabs after `end_header` end its line, as after any header line's
    /// words (it was "'end_header': the header ends in a line of 'end_header' alone"):
    /// a binary body starts after the line break, not after the keyword. Before it they
    /// indent it, as they may any header line (it was "no 'end_header' line").
    #[test]
    fn spaces_after_end_header_end_its_line() {
        for encoding in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian, PlyEncoding::BinaryBigEndian] {
            let b = ply_bytes(&TRI.0, &TRI.1, encoding);
            let at = b.windows(10).position(|w| w == b"end_header").unwrap() + 10;
            for (pad, eol) in [(&b" "[..], &b"\n"[..]), (b" \t ", b"\n"), (b"\t", b"\r\n")] {
                let start = at - 10;
                for spaced in [[&b[..at], pad, eol, &b[at + 1..]].concat(), [&b[..start], pad, &b[start..]].concat()] {
                    let m = parse_ply(&spaced, Path::new("t.ply")).unwrap();
                    let want = (TRI.0.to_vec(), vec![TRI.1[0].to_vec()]);
                    assert_eq!((m.positions, m.polygons), want, "{encoding:?} {pad:?}");
                }
            }
        }
    }

    #[test]
    fn truncated_binary_names_the_element() {
        let b = ply_bytes(&TRI.0, &TRI.1, PlyEncoding::BinaryLittleEndian);
        let e = parse_ply(&b[..b.len() - 3], Path::new("t.ply")).unwrap_err().to_string();
        assert_eq!(e, "t.ply: face 0: truncated: the file ends in property 'vertex_indices'");
        let e = parse_ply(&b[..b.len() - 30], Path::new("t.ply")).unwrap_err().to_string();
        assert!(e.contains("vertex 2") && e.contains("truncated"), "{e}");
    }

    /// An ascii item is one line of its properties' values: one that stops short, or
    /// holds more, is an error naming its line. Read as a stream of values, a vertex
    /// line with a value too many and a later one with one too few read as two wrong
    /// vertices, and every face between them took the wrong indices, without an error.
    #[test]
    fn an_ascii_item_is_one_line() {
        let head = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                    element face 2\nproperty list uchar int vertex_indices\nend_header\n";
        let read =
            |body: &str| parse_ply(format!("{head}{body}").as_bytes(), Path::new("t.ply")).map_err(|e| e.to_string());
        let e = read("0 0 0\n1 0 0 5\n0 1\n0 0 1\n3 0 1 2\n3 0 1 3\n").unwrap_err();
        assert_eq!(
            e,
            "t.ply: line 11: vertex 1: '5' after its last property 'z' on its line (an item is one line of its \
             properties' values)"
        );
        let e = read("0 0 0\n1 0 0\n0 1\n0 0 1\n3 0 1 2\n3 0 1 3\n").unwrap_err();
        assert!(e.starts_with("t.ply: line 12: vertex 2, property 'z': its line ends before this value"), "{e}");
        let e = read("0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1\n2\n3 0 1 3\n").unwrap_err();
        assert!(e.starts_with("t.ply: line 14: face 0, property 'vertex_indices': its line ends"), "{e}");
        // At the end of the file the item is truncated, as before.
        let e = read("0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1").unwrap_err();
        assert_eq!(e, "t.ply: line 15: truncated: the file ends in face 1, property 'vertex_indices'");
        // An empty list is a line of its count alone (the mesh check refuses the face).
        assert_eq!(read("0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n0\n").unwrap().polygons[1], Vec::<usize>::new());
        assert!(read("0 0 0\n  1\t0 0  \n\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 3\n").is_ok());
    }

    /// Data after the last element, ascii or binary, is an error: the header's counts
    /// are wrong, and reading them as they are would drop what follows (here a second
    /// face). Trailing white space is not data.
    #[test]
    fn data_after_the_last_element_is_an_error() {
        let ascii = ply_bytes(&TRI.0, &TRI.1, PlyEncoding::Ascii);
        let text = format!("{}3 2 1 0\n", String::from_utf8(ascii.clone()).unwrap());
        let e = parse_ply(text.as_bytes(), Path::new("t.ply")).unwrap_err().to_string();
        assert!(
            e.starts_with(
                "t.ply: line 15: '3' after the last element: the header declares 'element vertex 3', 'element face 1'"
            ),
            "{e}"
        );
        for enc in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian, PlyEncoding::BinaryBigEndian] {
            let mut b = ply_bytes(&TRI.0, &TRI.1, enc);
            b.extend_from_slice(b"\r\n \n");
            assert!(parse_ply(&b, Path::new("t.ply")).is_ok(), "{enc:?}: white space after the body");
        }
        // The body: three vertices of three doubles, a face of a count and three 32-bit
        // indices (72 + 13 bytes), then the start of another face.
        let mut b = ply_bytes(&TRI.0, &TRI.1, PlyEncoding::BinaryLittleEndian);
        b.extend_from_slice(&[3, 2, 0, 0, 0]);
        let e = parse_ply(&b, Path::new("t.ply")).unwrap_err().to_string();
        assert!(e.starts_with("t.ply: file: 5 bytes from body byte 85 after the last element"), "{e}");
    }

    #[test]
    fn reads_extra_properties_and_float_types() {
        let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face 1\nproperty uchar flags\nproperty list uchar uint vertex_index\nend_header\n0 0 0 255\n1 0 0 0\n0 1 0 7\n9 4 0 1 2 0\n";
        let m = parse_ply(text.as_bytes(), Path::new("c.ply")).unwrap();
        assert_eq!(m.positions[1], [1.0, 0.0, 0.0]);
        assert_eq!(m.polygons, vec![vec![0, 1, 2, 0]]);
        assert_eq!(m.polygon_locations, vec![Location::Line(15)]);
    }

    /// A format version other than 1.0 (the only one there is), a second format line
    /// and a list count of a float type are errors naming their line: `format ascii
    /// 2.0` was read as 1.0, of two format lines the last was taken, and a count of
    /// `float` type was read.
    #[test]
    fn unknown_versions_and_two_formats_are_errors() {
        let body = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
        let read = |format: &str| {
            parse_ply(format!("ply\n{format}{body}").as_bytes(), Path::new("v.ply")).map_err(|e| e.to_string())
        };
        assert_eq!(read("format ascii 1.0\n").unwrap().positions[1], [1.0, 0.0, 0.0]);
        assert!(read("format ascii 1\n").is_ok());
        assert_eq!(
            read("format ascii 2.0\n").unwrap_err(),
            "v.ply: line 2: format version '2.0': only PLY 1.0 is known"
        );
        assert_eq!(
            read("format ascii 1.0\nformat binary_little_endian 1.0\n").unwrap_err(),
            "v.ply: line 3: the format is declared twice"
        );
        let float_count = body.replace("list uchar int", "list float int");
        let e = parse_ply(format!("ply\nformat ascii 1.0\n{float_count}").as_bytes(), Path::new("v.ply")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "v.ply: line 8: property vertex_indices: a list's count is of an integer type, not float"
        );
    }

    /// A header that names one property (or element) twice, or a text value its
    /// declared type cannot hold, is an error naming it: which `x` the file means, or
    /// what a `uchar` of 300 was, is a guess (a binary file could not hold either).
    #[test]
    fn ambiguous_headers_and_values_beyond_their_type_are_errors() {
        let ply = |vertex: &str, face: &str, body: &str| {
            let text =
                format!("ply\nformat ascii 1.0\nelement vertex 3\n{vertex}element face 1\n{face}end_header\n{body}");
            parse_ply(text.as_bytes(), Path::new("t.ply")).map(|m| m.positions).map_err(|e| e.to_string())
        };
        let xyz = "property float x\nproperty float y\nproperty float z\n";
        let list = "property list uchar int vertex_indices\n";
        let tri = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
        assert_eq!(ply(xyz, list, tri).unwrap()[1], [1.0, 0.0, 0.0]);
        let twice = format!("{xyz}property double x\n");
        assert_eq!(ply(&twice, list, tri).unwrap_err(), "t.ply: line 7: element vertex: property x declared twice");
        let e = ply(xyz, &format!("{list}element vertex 1\nproperty float x\n"), tri).unwrap_err();
        assert_eq!(e, "t.ply: line 9: element vertex declared twice");
        // Two index lists, in opposite orientations here: which holds the faces is a guess.
        let both = format!("{list}property list uchar int vertex_index\n");
        let e = ply(xyz, &both, "0 0 0\n1 0 0\n0 1 0\n3 0 1 2 3 0 2 1\n").unwrap_err();
        assert_eq!(e, "t.ply: file: the face element has both a 'vertex_indices' and a 'vertex_index' list: keep one");
        // A coordinate declared as a list, or the index list as a scalar: said so (it was
        // "has no 'x' property", "has no 'vertex_indices' list", both declared).
        let x_list = "property list uchar float x\nproperty float y\nproperty float z\n";
        let e = ply(x_list, list, "1 0 0 0\n1 1 0 0\n1 0 1 0\n3 0 1 2\n").unwrap_err();
        assert_eq!(e, "t.ply: file: the vertex element's 'x' is a list; a coordinate is one scalar property");
        let e = ply(xyz, "property int vertex_indices\n", "0 0 0\n1 0 0\n0 1 0\n3\n").unwrap_err();
        assert_eq!(
            e,
            "t.ply: file: the face element's 'vertex_indices' is a scalar property; it must be a list (property \
             list uchar int vertex_indices)"
        );
        let bytes = "property uchar x\nproperty uchar y\nproperty uchar z\n";
        assert_eq!(ply(bytes, list, tri).unwrap()[1], [1.0, 0.0, 0.0]);
        let cases = [
            (bytes, list, "0 0 0\n300 0 0\n0 1 0\n3 0 1 2\n", "line 11: vertex 1, property 'x': '300' is beyond the range of uchar (0 to 255)"),
            (bytes, list, "0 0 0\n1 -1 0\n0 1 0\n3 0 1 2\n", "line 11: vertex 1, property 'y': '-1' is beyond the range of uchar (0 to 255)"),
            (bytes, list, "0 0 0\n1 0 0.5\n0 1 0\n3 0 1 2\n", "line 11: vertex 1, property 'z': '0.5' is not an integer, as type uchar must be"),
            (xyz, list, "0 0 0\n1e39 0 0\n0 1 0\n3 0 1 2\n", "line 11: vertex 1, property 'x': '1e39' is beyond the range of float (at most 3.4028235e38 in magnitude)"),
            (xyz, list, "0 0 0\n1 0 0\n0 1 0\n256 0 1 2\n", "line 13: face 0, property 'vertex_indices': '256' is beyond the range of uchar (0 to 255)"),
            (xyz, "property list uchar short vertex_indices\n", "0 0 0\n1 0 0\n0 1 0\n3 0 1 40000\n", "line 13: face 0, property 'vertex_indices': '40000' is beyond the range of short (-32768 to 32767)"),
        ];
        for (vertex, face, body, want) in cases {
            assert_eq!(ply(vertex, face, body).unwrap_err(), format!("t.ply: {want}"));
        }
    }
}
