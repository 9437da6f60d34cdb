//! The edit file (docs/editing.md): schema, defaults and validation.

use crate::shape::{self, Expecting};
use crate::ArapError;
use nalgebra::{Rotation3, Unit, Vector3};
use serde::{Deserialize, Serialize};
use serde_path_to_error::Segment;
pub use spacetime_blocktri::SolverChoice;
use spacetime_dec::WeightingKind;
use spacetime_geometry::Compact;
use spacetime_topology::Renumbering;

/// A vertex selection, evaluated on the key frame's input positions. Written as an
/// object with one key, the kind: `{"vertices": [ids]}`, `{"sphere": {...}}` or
/// `{"box": {...}}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Selection {
    /// Vertex ids (0-based positions in the frame files), in this order.
    Vertices(Vec<usize>),
    /// Every vertex within `radius` of `center`, by increasing id.
    Sphere {
        /// Centre.
        center: [f64; 3],
        /// Radius.
        radius: f64,
    },
    /// Every vertex in the axis-aligned box, by increasing id.
    Box {
        /// Lower corner.
        min: [f64; 3],
        /// Upper corner.
        max: [f64; 3],
    },
}

/// What a selection is, for errors.
const SELECTION: &str = "a selection: {\"vertices\": [ids]}, {\"sphere\": {\"center\": [x, y, z], \"radius\": r}} \
                         or {\"box\": {\"min\": [x, y, z], \"max\": [x, y, z]}}";

/// Read from an object only (not, as a derived reading would also take, from an array
/// of its fields), with exactly one kind's key: a second kind
/// (`{"vertices": [0], "sphere": ...}`) is an error saying so, where serde's enum
/// reading said only "expected value".
impl<'de> Deserialize<'de> for Selection {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let keys: SelectionKeys = shape::object(deserializer)?;
        Selection::try_from(keys).map_err(serde::de::Error::custom)
    }
}

/// A selection's object as read: each kind's key, at most once, no other.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SelectionKeys {
    vertices: Option<Vec<usize>>,
    #[serde(default, deserialize_with = "shape::option_object")]
    sphere: Option<SphereKeys>,
    #[serde(rename = "box", default, deserialize_with = "shape::option_object")]
    cuboid: Option<BoxKeys>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SphereKeys {
    #[serde(deserialize_with = "shape::array")]
    center: [f64; 3],
    radius: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxKeys {
    #[serde(deserialize_with = "shape::array")]
    min: [f64; 3],
    #[serde(deserialize_with = "shape::array")]
    max: [f64; 3],
}

impl Expecting for SelectionKeys {
    const EXPECTING: &'static str = SELECTION;
}

impl Expecting for SphereKeys {
    const EXPECTING: &'static str = "a sphere: {\"center\": [x, y, z], \"radius\": r}";
}

impl Expecting for BoxKeys {
    const EXPECTING: &'static str = "a box: {\"min\": [x, y, z], \"max\": [x, y, z]}";
}

impl Expecting for RotateSpec {
    const EXPECTING: &'static str =
        "a rotation: {\"axis\": [x, y, z], \"degrees\": d} (and optionally \"center\": [x, y, z])";
}

impl Expecting for HandleSpec {
    const EXPECTING: &'static str =
        "a handle: {\"select\": {...}} with \"translate\": [x, y, z], \"rotate\": {...} or \"positions\": [[x, y, z], ...]";
}

impl TryFrom<SelectionKeys> for Selection {
    type Error = &'static str;

    fn try_from(keys: SelectionKeys) -> Result<Self, Self::Error> {
        match (keys.vertices, keys.sphere, keys.cuboid) {
            (Some(ids), None, None) => Ok(Selection::Vertices(ids)),
            (None, Some(SphereKeys { center, radius }), None) => Ok(Selection::Sphere { center, radius }),
            (None, None, Some(BoxKeys { min, max })) => Ok(Selection::Box { min, max }),
            (None, None, None) => Err("a selection needs one of \"vertices\", \"sphere\" and \"box\""),
            _ => Err("a selection is one of \"vertices\", \"sphere\" and \"box\", not two of them"),
        }
    }
}

/// `"all"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum All {
    /// Every vertex.
    All,
}

/// The region of interest: `"all"` or a selection.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Roi {
    /// Every vertex.
    All(All),
    /// A selection.
    Select(Selection),
}

/// Read as `"all"` or as a [`Selection`]'s object, whose errors are then the
/// selection's own (`roi.box.max: invalid length 4, ...`): serde's untagged reading
/// tried each variant and said only that none matched.
impl<'de> Deserialize<'de> for Roi {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct AllOrObject;
        impl<'de> serde::de::Visitor<'de> for AllOrObject {
            type Value = Roi;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "\"all\" or {SELECTION}")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Roi, E> {
                match v {
                    "all" => Ok(Roi::All(All::All)),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(v), &self)),
                }
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<Roi, A::Error> {
                Selection::deserialize(serde::de::value::MapAccessDeserializer::new(map)).map(Roi::Select)
            }
        }
        deserializer.deserialize_any(AllOrObject)
    }
}

/// A rotation about an axis through a centre.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotateSpec {
    /// The axis (any non-zero length).
    #[serde(deserialize_with = "shape::array")]
    pub axis: [f64; 3],
    /// The angle in degrees (right-hand rule). Any finite angle: it is reduced modulo
    /// 360 before it is turned into radians, and that remainder is exact in floating
    /// point, so `360 k + 90` turns as `90` does however large `k` is.
    pub degrees: f64,
    /// A point of the axis; default: the centroid of the selection. At most
    /// [`MAX_HANDLE_MOVE`] key-frame diagonals from that centroid.
    #[serde(default, deserialize_with = "shape::option")]
    pub center: Option<[f64; 3]>,
}

/// One handle: a selection and its targets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandleSpec {
    /// Which vertices.
    pub select: Selection,
    /// Explicit targets, one per selected vertex in selection order.
    #[serde(default, deserialize_with = "shape::option_list")]
    pub positions: Option<Vec<[f64; 3]>>,
    /// A translation (applied after the rotation).
    #[serde(default, deserialize_with = "shape::option")]
    pub translate: Option<[f64; 3]>,
    /// A rotation.
    #[serde(default, deserialize_with = "shape::option_object")]
    pub rotate: Option<RotateSpec>,
}

/// Step-1 editor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum KeyframeMethod {
    /// Static ARAP.
    #[default]
    Arap,
    /// SR-ARAP.
    SrArap,
}

/// Space-time weights of an edit: one of the operator's weightings, or the per-frame
/// baseline (static ARAP of every frame, no propagation). Edit files and reports name
/// them `dec`, `uniform`, `gaussian-temporal` (the operator's names) and `per-frame`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightsKind {
    /// The 3D+t stiffness with this weighting.
    Spacetime(WeightingKind),
    /// Static ARAP of every frame, no propagation.
    PerFrame,
}

impl Default for WeightsKind {
    fn default() -> Self {
        WeightsKind::Spacetime(WeightingKind::Dec)
    }
}

impl WeightsKind {
    const PER_FRAME: &'static str = "per-frame";
    const NAMES: &'static [&'static str] = &["dec", "uniform", "gaussian-temporal", Self::PER_FRAME];

    /// The name in edit files and reports (`dec`, `uniform`, `gaussian-temporal`, `per-frame`).
    pub fn name(self) -> &'static str {
        match self {
            WeightsKind::Spacetime(kind) => kind.name(),
            WeightsKind::PerFrame => Self::PER_FRAME,
        }
    }

    /// The kind named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            Self::PER_FRAME => Some(WeightsKind::PerFrame),
            _ => WeightingKind::from_name(name).map(WeightsKind::Spacetime),
        }
    }

    /// The operator's weighting (`beta` for Gaussian temporal weights); `None` for the
    /// per-frame baseline, which has no spacetime operator.
    pub fn weighting(self, beta: f64) -> Option<spacetime_dec::Weighting> {
        match self {
            WeightsKind::Spacetime(kind) => Some(kind.with_beta(beta)),
            WeightsKind::PerFrame => None,
        }
    }
}

impl Serialize for WeightsKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for WeightsKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        Self::from_name(&name).ok_or_else(|| serde::de::Error::unknown_variant(&name, Self::NAMES))
    }
}

/// How constraints enter the 4D system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ConstraintMode {
    /// Constrained vertices eliminated (exact, smaller).
    #[default]
    Hard,
    /// The paper's penalty.
    Soft,
}

impl ConstraintMode {
    /// The name in edit files and reports (`hard`, `soft`).
    pub fn name(self) -> &'static str {
        match self {
            ConstraintMode::Hard => "hard",
            ConstraintMode::Soft => "soft",
        }
    }
}

/// Acceleration of the local-global iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Acceleration {
    /// Anderson acceleration with an energy safeguard.
    #[default]
    Anderson,
    /// Plain local-global iterations (the paper's).
    None,
}

fn yes() -> bool {
    true
}
fn one() -> f64 {
    1.0
}
fn default_tolerance() -> f64 {
    1e-3
}
fn default_max_iterations() -> usize {
    500
}

/// The edit file as written (JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EditFile {
    /// Key frame (0-based).
    pub keyframe: usize,
    /// `[k0, k1]`, default the whole sequence.
    #[serde(default, deserialize_with = "shape::option")]
    pub window: Option<[usize; 2]>,
    /// Absolute alpha (default 1 unless `alpha_relative`).
    pub alpha: Option<f64>,
    /// Relative alpha (docs/conventions.md, "Input and indexing").
    pub alpha_relative: Option<f64>,
    /// Region of interest, default all.
    pub roi: Option<Roi>,
    /// Handles on the key frame.
    #[serde(deserialize_with = "shape::objects")]
    pub handles: Vec<HandleSpec>,
    /// Anchor frames `k0` and `k1` at their input positions.
    #[serde(default = "yes")]
    pub anchor_window_ends: bool,
    /// Step-1 editor.
    #[serde(default)]
    pub keyframe_method: KeyframeMethod,
    /// Space-time weights.
    #[serde(default)]
    pub weights: WeightsKind,
    /// Width of the gaussian-temporal weights, in frames.
    #[serde(default = "one")]
    pub beta: f64,
    /// Constraint mode.
    #[serde(default)]
    pub constraints: ConstraintMode,
    /// Soft-constraint penalty (absolute); default 100 times the mean diagonal of W.
    pub lambda: Option<f64>,
    /// Acceleration.
    #[serde(default)]
    pub acceleration: Acceleration,
    /// Stop tolerance, relative to the key frame's bounding-box diagonal.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Iteration limit.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// Linear solver of the 4D global step (an extension of the spec's schema).
    #[serde(default)]
    pub solver: SolverChoice,
}

impl EditFile {
    /// Parses JSON text. The parser's message quotes the text at fault (an unknown
    /// key, say); control characters in it (a `\n` escape decoded inside a key) are
    /// written escaped, so the message stays one printable line.
    pub fn from_json(text: &str) -> Result<Self, ArapError> {
        if text.trim().is_empty() {
            return Err(ArapError::Parse { message: "the edit file is empty".into(), line: 1, column: 1 });
        }
        if let Some((line, l)) = text.lines().enumerate().find(|(_, l)| !l.trim().is_empty()) {
            if let Some(column) = l.find(|c: char| !c.is_whitespace()).filter(|&c| !l[c..].starts_with('{')) {
                // serde would read an array as the fields in order ("expected struct
                // EditFile with 16 elements").
                let message = "an edit file is one JSON object, {\"keyframe\": ..., \"handles\": [...]}".into();
                return Err(ArapError::Parse { message, line: line + 1, column: column + 1 });
            }
        }
        let mut reader = serde_json::Deserializer::from_str(text);
        let parse_error = |e: serde_json::Error, path: Option<String>| {
            let printable = |c: char| if c.is_control() { c.escape_debug().to_string() } else { c.to_string() };
            let (line, column) = (e.line(), e.column());
            let full = e.to_string();
            // serde_json appends the position to its message: kept apart here.
            let message = full.strip_suffix(&format!(" at line {line} column {column}")).unwrap_or(&full);
            // Its words for an index or a count are Rust's: said as the file's.
            let message = message.replace("expected usize", "expected a whole number from 0");
            let message = match path {
                Some(field) => format!("{field}: {message}"),
                None => message,
            };
            ArapError::Parse { message: message.chars().map(printable).collect(), line, column }
        };
        // The field at fault is named (`handles[0].translate: invalid length 2, ...`),
        // as the checks after parsing name theirs.
        let file = serde_path_to_error::deserialize(&mut reader).map_err(|e| {
            // The path as the crate writes it (`handles[0].translate`, `.` at the top);
            // an unknown key is its last segment and the message names it: the path is
            // its object's.
            let full = e.path().to_string();
            let path = match e.path().iter().next_back() {
                Some(Segment::Map { key }) if e.inner().to_string().starts_with("unknown field") => {
                    let parent = full.strip_suffix(key.as_str()).unwrap_or(&full);
                    parent.strip_suffix('.').unwrap_or(parent).to_string()
                }
                _ => full,
            };
            parse_error(e.into_inner(), (!path.is_empty() && path != ".").then_some(path))
        })?;
        reader.end().map_err(|e| parse_error(e, None))?;
        Ok(file)
    }
}

/// An edit with every reference resolved and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedEdit {
    /// Key frame.
    pub keyframe: usize,
    /// First window frame.
    pub k0: usize,
    /// Last window frame (inclusive).
    pub k1: usize,
    /// `alpha` as given, or `None` with `alpha_relative` set.
    pub alpha: Option<f64>,
    /// Relative alpha, if given.
    pub alpha_relative: Option<f64>,
    /// Per vertex: inside the region of interest.
    pub in_roi: Vec<bool>,
    /// Handle vertices and their key-frame targets, by increasing vertex id.
    pub handles: Vec<(usize, Vector3<f64>)>,
    /// The file's options.
    pub file: EditFile,
}

/// `|d|` without overflow or underflow of the squares.
pub(crate) fn length(d: &Vector3<f64>) -> f64 {
    let m = d.amax();
    if m > 0.0 && m.is_finite() {
        m * (d / m).norm()
    } else {
        m
    }
}

fn select(sel: &Selection, x: &[Vector3<f64>], field: &str) -> Result<Vec<usize>, ArapError> {
    let n = x.len();
    let ids: Vec<usize> = match sel {
        Selection::Vertices(v) => {
            if let Some(&bad) = v.iter().find(|&&i| i >= n) {
                return Err(ArapError::invalid(
                    field,
                    format!("vertex {bad} does not exist (the mesh has {n} vertices, ids 0..{})", n - 1),
                ));
            }
            let mut seen = vec![false; n];
            for &i in v {
                if std::mem::replace(&mut seen[i], true) {
                    return Err(ArapError::invalid(field, format!("vertex {i} is listed twice")));
                }
            }
            v.clone()
        }
        Selection::Sphere { center, radius } => {
            if !(*radius > 0.0 && radius.is_finite()) || center.iter().any(|c| !c.is_finite()) {
                return Err(ArapError::invalid(
                    field,
                    format!("a sphere needs a finite centre and a positive radius, got radius {radius}"),
                ));
            }
            let c = Vector3::from(*center);
            (0..n).filter(|&i| length(&(x[i] - c)) <= *radius).collect()
        }
        Selection::Box { min, max } => {
            if (0..3).any(|d| !(min[d] <= max[d]) || !min[d].is_finite() || !max[d].is_finite()) {
                return Err(ArapError::invalid(field, format!("a box needs finite min <= max, got {min:?}, {max:?}")));
            }
            (0..n).filter(|&i| (0..3).all(|d| min[d] <= x[i][d] && x[i][d] <= max[d])).collect()
        }
    };
    if ids.is_empty() {
        return Err(ArapError::invalid(field, "selects no vertex"));
    }
    Ok(ids)
}

/// Tightest stop tolerance, relative to the key frame's bounding-box diagonal: about
/// a hundred ulps, below which no `f64` iteration can tell steps apart.
pub const MIN_TOLERANCE: f64 = 1e-14;
/// Loosest stop tolerance (the whole diagonal).
pub const MAX_TOLERANCE: f64 = 1.0;
/// Most iterations an edit may ask for.
pub const MAX_ITERATIONS: usize = 100_000;
/// Farthest a handle may move a vertex, in key-frame bounding-box diagonals: beyond
/// it the linear solves lose every digit of the mesh's own scale.
pub const MAX_HANDLE_MOVE: f64 = 1e6;

impl ResolvedEdit {
    /// Checks every reference of `file` against a sequence of `frames` frames whose key
    /// frame has positions `key` (the selections are evaluated there).
    pub fn resolve(
        file: EditFile,
        frames: usize,
        key_positions: impl Fn(usize) -> Vec<Vector3<f64>>,
    ) -> Result<Self, ArapError> {
        let (kf, k0, k1) = check_frames(&file, frames)?;
        check_numbers(&file)?;
        let x = key_positions(kf);
        let n = x.len();
        let (lo, hi) = spacetime_geometry::bounding_box(&x);
        let diagonal = length(&(hi - lo));
        let in_roi = match &file.roi {
            None | Some(Roi::All(_)) => vec![true; n],
            Some(Roi::Select(s)) => {
                let mut m = vec![false; n];
                for i in select(s, &x, "roi")? {
                    m[i] = true;
                }
                m
            }
        };
        if file.handles.is_empty() {
            return Err(ArapError::invalid("handles", "an edit needs at least one handle"));
        }
        let mut target: Vec<Option<Vector3<f64>>> = vec![None; n];
        for (h, spec) in file.handles.iter().enumerate() {
            let field = format!("handles[{h}]");
            let (ids, targets) = handle_targets(spec, &field, &x, &in_roi, diagonal)?;
            for (&i, q) in ids.iter().zip(targets) {
                if target[i].is_some() {
                    return Err(ArapError::invalid(&field, format!("vertex {i} belongs to two handles")));
                }
                target[i] = Some(q);
            }
        }
        let handles = target.iter().enumerate().filter_map(|(i, t)| t.map(|t| (i, t))).collect();
        Ok(Self { keyframe: kf, k0, k1, alpha: file.alpha, alpha_relative: file.alpha_relative, in_roi, handles, file })
    }

    /// The weighting of step 2, the 4D edit: `None` where there is none (per-frame
    /// weights, or a window of one frame).
    pub(crate) fn spacetime_weighting(&self) -> Option<spacetime_dec::Weighting> {
        self.file.weights.weighting(self.file.beta).filter(|_| self.k0 != self.k1)
    }

    /// The same edit on the sequence renumbered by `order`
    /// ([`spacetime_geometry::Sequence::renumbered`]): the region of interest permuted,
    /// each handle vertex renamed, the handles in their order (so no longer by
    /// increasing id).
    pub(crate) fn renumbered(&self, order: &Renumbering) -> Self {
        Self {
            in_roi: order.forward(&self.in_roi),
            handles: self.handles.iter().map(|&(i, t)| (order.new_id(i), t)).collect(),
            ..self.clone()
        }
    }
}

/// The key frame and the window `(kf, k0, k1)` of `file` on a sequence of `frames`
/// frames, checked: the window a range of frames holding the key frame.
fn check_frames(file: &EditFile, frames: usize) -> Result<(usize, usize, usize), ArapError> {
    let kf = file.keyframe;
    if kf >= frames {
        return Err(ArapError::invalid(
            "keyframe",
            format!("frame {kf} does not exist (the sequence has {frames} frames, 0..{})", frames - 1),
        ));
    }
    let [k0, k1] = file.window.unwrap_or([0, frames - 1]);
    if k1 >= frames || k0 > k1 {
        return Err(ArapError::invalid("window", format!("[{k0}, {k1}] is not a range of frames 0..{}", frames - 1)));
    }
    if !(k0 <= kf && kf <= k1) {
        return Err(ArapError::invalid("window", format!("[{k0}, {k1}] does not hold the key frame {kf}")));
    }
    Ok((kf, k0, k1))
}

/// The numbers of `file` in their ranges: alpha, tolerance, iteration limit, beta, lambda.
fn check_numbers(file: &EditFile) -> Result<(), ArapError> {
    match (file.alpha, file.alpha_relative) {
        (Some(_), Some(_)) => return Err(ArapError::invalid("alpha", "give alpha or alpha_relative, not both")),
        (Some(a), None) if !(a > 0.0 && a.is_finite()) => {
            return Err(ArapError::invalid("alpha", format!("must be positive and finite, got {}", Compact(a))));
        }
        (None, Some(a)) if !(a > 0.0 && a.is_finite()) => {
            let message = format!("must be positive and finite, got {}", Compact(a));
            return Err(ArapError::invalid("alpha_relative", message));
        }
        _ => {}
    }
    if !(file.tolerance > 0.0 && file.tolerance.is_finite()) {
        return Err(ArapError::invalid(
            "tolerance",
            format!("must be positive and finite, got {}", Compact(file.tolerance)),
        ));
    }
    if !(MIN_TOLERANCE..=MAX_TOLERANCE).contains(&file.tolerance) {
        return Err(ArapError::invalid(
            "tolerance",
            format!(
                "{} is outside {} .. {} (relative to the key frame's bounding-box diagonal: tighter than f64 \
                 resolves, or looser than any edit)",
                Compact(file.tolerance),
                Compact(MIN_TOLERANCE),
                Compact(MAX_TOLERANCE)
            ),
        ));
    }
    if file.max_iterations == 0 || file.max_iterations > MAX_ITERATIONS {
        return Err(ArapError::invalid(
            "max_iterations",
            format!("must be 1 to {MAX_ITERATIONS}, got {}", file.max_iterations),
        ));
    }
    if file.weights == WeightsKind::Spacetime(WeightingKind::GaussianTemporal)
        && !(file.beta > 0.0 && file.beta.is_finite())
    {
        return Err(ArapError::invalid("beta", format!("must be positive and finite, got {}", Compact(file.beta))));
    }
    if let Some(l) = file.lambda {
        if !(l > 0.0 && l.is_finite()) {
            return Err(ArapError::invalid("lambda", format!("must be positive and finite, got {}", Compact(l))));
        }
        if file.constraints != ConstraintMode::Soft {
            return Err(ArapError::invalid("lambda", "applies only to \"constraints\": \"soft\""));
        }
    }
    Ok(())
}

/// Refuses the first of `moves` (vertex id, its key-frame position, its target) that
/// goes farther than [`MAX_HANDLE_MOVE`] times the key frame's bounding-box `diagonal`:
/// the error's message ("is too large for the mesh's scale: ..."), for the caller to
/// say whose move it is.
pub(crate) fn check_reach(
    diagonal: f64,
    mut moves: impl Iterator<Item = (usize, Vector3<f64>, Vector3<f64>)>,
) -> Result<(), String> {
    let reach = MAX_HANDLE_MOVE * diagonal;
    match moves.find(|(_, x, q)| !(length(&(q - x)) <= reach)) {
        None => Ok(()),
        Some((i, x, q)) => Err(format!(
            "is too large for the mesh's scale: it moves vertex {i} by {}, more than {} times the key frame's \
             bounding-box diagonal ({})",
            Compact(length(&(q - x))),
            Compact(MAX_HANDLE_MOVE),
            Compact(diagonal)
        )),
    }
}

/// Handle `spec`'s vertices and their targets, checked: inside the region of interest,
/// finite, and within [`MAX_HANDLE_MOVE`] key-frame diagonals of where they start.
fn handle_targets(
    spec: &HandleSpec,
    field: &str,
    x: &[Vector3<f64>],
    in_roi: &[bool],
    diagonal: f64,
) -> Result<(Vec<usize>, Vec<Vector3<f64>>), ArapError> {
    let ids = select(&spec.select, x, &format!("{field}.select"))?;
    if let Some(&i) = ids.iter().find(|&&i| !in_roi[i]) {
        return Err(ArapError::invalid(
            format!("{field}.select"),
            format!("vertex {i} is outside the region of interest"),
        ));
    }
    let targets: Vec<Vector3<f64>> = match (&spec.positions, &spec.translate, &spec.rotate) {
        (Some(p), None, None) => {
            if p.len() != ids.len() {
                return Err(ArapError::invalid(
                    format!("{field}.positions"),
                    format!(
                        "{} {} for {} selected {}: one position per selected vertex",
                        p.len(),
                        if p.len() == 1 { "position" } else { "positions" },
                        ids.len(),
                        if ids.len() == 1 { "vertex" } else { "vertices" }
                    ),
                ));
            }
            p.iter().map(|q| Vector3::from(*q)).collect()
        }
        (None, None, None) => {
            return Err(ArapError::invalid(field, "give positions, or rotate and/or translate"));
        }
        (Some(_), _, _) => return Err(ArapError::invalid(field, "positions exclude rotate and translate")),
        (None, t, r) => {
            let t = Vector3::from(t.unwrap_or([0.0; 3]));
            let rot = match r {
                None => None,
                Some(r) => {
                    // Scaled to a largest component of 1 first: the squares of an axis of
                    // 1e-300 underflow to a zero length, and those of 1e300 overflow.
                    let axis = Vector3::from(r.axis);
                    let largest = axis.amax();
                    if !(largest > 0.0 && largest.is_finite() && r.degrees.is_finite()) {
                        return Err(ArapError::invalid(
                            format!("{field}.rotate"),
                            "needs a non-zero axis and a finite angle",
                        ));
                    }
                    let u = Unit::new_normalize(axis / largest);
                    let centroid = ids.iter().map(|&i| x[i]).sum::<Vector3<f64>>() / ids.len() as f64;
                    let centre = r.center.map(Vector3::from).unwrap_or(centroid);
                    // `x - c` keeps the positions' digits only for a centre near them (a
                    // far one across the axis moves the targets too far; one far along
                    // it lost them without a word).
                    let far = length(&(centre - centroid));
                    if !(far <= MAX_HANDLE_MOVE * diagonal) {
                        return Err(ArapError::invalid(
                            format!("{field}.rotate.center"),
                            format!(
                                "is {} from the selection's centroid, more than {} times the key frame's \
                                 bounding-box diagonal ({}), so the rotation would lose the positions' digits: \
                                 give a point of the axis near the mesh",
                                Compact(far),
                                Compact(MAX_HANDLE_MOVE),
                                Compact(diagonal)
                            ),
                        ));
                    }
                    Some((Rotation3::from_axis_angle(&u, (r.degrees % 360.0).to_radians()), centre))
                }
            };
            ids.iter()
                .map(|&i| match &rot {
                    Some((q, c)) => q * (x[i] - c) + c + t,
                    None => x[i] + t,
                })
                .collect()
        }
    };
    let source = match (&spec.positions, &spec.translate) {
        (Some(_), _) => format!("{field}.positions"),
        (None, Some(_)) => format!("{field}.translate"),
        (None, None) => format!("{field}.rotate"),
    };
    if let Some(q) = targets.iter().find(|q| !q.iter().all(|c| c.is_finite())) {
        return Err(ArapError::invalid(
            &source,
            format!("gives a target that is not finite: [{}, {}, {}]", Compact(q.x), Compact(q.y), Compact(q.z)),
        ));
    }
    check_reach(diagonal, ids.iter().zip(&targets).map(|(&i, q)| (i, x[i], *q)))
        .map_err(|message| ArapError::invalid(&source, message))?;
    Ok((ids, targets))
}
