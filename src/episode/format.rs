//! The on-disk vocabulary of episode files, shared by the writer
//! (`vtla_datagen::episode`) and the reader: format version, topics, schema
//! names, time windows, the JSON message types and the array codec.
//! `docs/episode-format.md` is the normative description; keep both in step.

use std::collections::BTreeMap;

use base64::Engine as _;
use serde::{Deserialize, Serialize};
use sha2::{Digest as _, Sha256};

use super::{EpisodeError, Result};
use crate::camera::CameraCalibration;
use crate::scene::SceneObject;
use crate::stl::{ApTable, Formula};

/// Version of the episode format (the `vtla.*` JSON schemas, topics and
/// index layout) that the writer writes. Bumped on any incompatible change.
///
/// Version 3: the schemas have no array of arrays (a Foxglove-family viewer
/// rejects a channel whose schema has one), so the graph's `features`,
/// `edges`, `object_nodes` and a demonstration's `route` are arrays of
/// objects ([`NodeRow`], [`EdgeRow`], [`ObjectNodeRow`], [`CellRow`]).
pub const FORMAT_VERSION: u32 = 3;

/// The oldest format version the readers still read: version 2 differs from
/// 3 only in storing those four fields as arrays of arrays, and their
/// deserialisation accepts both forms.
pub const OLDEST_READ_VERSION: u32 = 2;

/// Whether the readers read format version `v`
/// ([`OLDEST_READ_VERSION`]`..=`[`FORMAT_VERSION`]).
pub fn readable_version(v: u32) -> bool {
    (OLDEST_READ_VERSION..=FORMAT_VERSION).contains(&v)
}

/// MCAP profile string of episode files.
pub const PROFILE: &str = "vtla-episodes";

/// Topic of the record message (`vtla.Record`, JSON), one per record at the
/// start of its window.
pub const TOPIC_RECORD: &str = "/vtla/record";
/// Topic of the demonstrations (`vtla.Demonstration`, JSON), one message per
/// demonstration at the start of the window.
pub const TOPIC_DEMO: &str = "/vtla/demo";
/// Topic of the per-step exact robustness of demonstration 0 (`vtla.Robustness`, JSON).
pub const TOPIC_ROBUSTNESS: &str = "/vtla/robustness";
/// Topic of the record's task text for Foxglove's text panels (`foxglove.Log`).
pub const TOPIC_TASK: &str = "/vtla/task";
/// Topic of the scene (`foxglove.SceneUpdate`): table or maze, objects, path.
pub const TOPIC_SCENE: &str = "/scene";
/// Topic of the robot's link geometry (`foxglove.SceneUpdate`), once per file.
pub const TOPIC_ROBOT: &str = "/robot";
/// Topic of the link frames (`foxglove.FrameTransforms`).
pub const TOPIC_TF: &str = "/tf";
/// Root frame of every scene.
pub const WORLD_FRAME: &str = "world";

/// Image topic of a view and palette: `/camera/<view>/<palette>` (Panda) or
/// `/raster/<view>/<palette>` (AntMaze; the map raster has palette `none`).
pub fn image_topic(domain: Domain, view: &str, palette: &str) -> String {
    match domain {
        Domain::Panda => format!("/camera/{view}/{palette}"),
        Domain::Antmaze => format!("/raster/{view}/{palette}"),
    }
}

/// Calibration topic of a Panda view: `/camera/<view>/calibration`.
pub fn calibration_topic(view: &str) -> String {
    format!("/camera/{view}/calibration")
}

/// Optical frame id of a Panda view: `camera_<view>`.
pub fn camera_frame(view: &str) -> String {
    format!("camera_{view}")
}

/// The two domains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Domain {
    /// Franka Panda tabletop.
    Panda,
    /// AntMaze.
    Antmaze,
}

impl Domain {
    /// `panda` or `antmaze`.
    pub fn name(self) -> &'static str {
        match self {
            Domain::Panda => "panda",
            Domain::Antmaze => "antmaze",
        }
    }

    /// Length of each record's time window in nanoseconds: record `i` owns
    /// `[i * window, (i + 1) * window)` of the simulation clock. Panda: 4 s
    /// (65 states of 0.05 s = 3.2 s); AntMaze: 30 s (513 states = 25.6 s).
    pub fn window_ns(self) -> u64 {
        match self {
            Domain::Panda => 4_000_000_000,
            Domain::Antmaze => 30_000_000_000,
        }
    }

    /// Simulation step (s): 0.05 in both domains.
    pub fn dt(self) -> f64 {
        0.05
    }
}

/// Stable formula id of a canonical formula text: the first 16 hex digits of
/// its SHA-256, the dataset's split key ([`split_of`]), for both domains.
pub fn formula_id(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The side of the train/validation split a record is on, written `train`
/// or `val` (the `split` field of records and index entries).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Training records (80% of the formulas).
    Train,
    /// Validation records (20% of the formulas), the evaluation's task pool.
    Val,
}

impl Split {
    /// Both splits.
    pub const ALL: [Split; 2] = [Split::Train, Split::Val];

    /// The split of a formula id: `val` when the first 8 hex digits, read
    /// as an integer, are divisible by 5 (20%), else `train`. Splitting by
    /// formula keeps every trajectory of one formula on one side.
    pub fn of(formula_id: &str) -> Split {
        let head = formula_id.get(..8).unwrap_or(formula_id);
        match u64::from_str_radix(head, 16) {
            Ok(v) if v % 5 == 0 => Split::Val,
            _ => Split::Train,
        }
    }

    /// `train` or `val`, as the episode files write it.
    pub fn as_str(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
        }
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A split name that is neither `train` nor `val`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("split {0:?}: expected train or val")]
pub struct UnknownSplit(pub String);

impl std::str::FromStr for Split {
    type Err = UnknownSplit;

    fn from_str(s: &str) -> std::result::Result<Split, UnknownSplit> {
        Split::ALL
            .into_iter()
            .find(|x| x.as_str() == s)
            .ok_or_else(|| UnknownSplit(s.to_owned()))
    }
}

/// Train/validation split of a formula id as the files write it
/// ([`Split::of`]).
pub fn split_of(formula_id: &str) -> &'static str {
    Split::of(formula_id).as_str()
}

#[cfg(test)]
mod split_tests {
    use super::Split;

    /// Every split parses back from its `Display`, serde writes the same
    /// text, and other names are refused.
    #[test]
    fn split_names_round_trip() {
        for s in Split::ALL {
            assert_eq!(s.to_string().parse::<Split>(), Ok(s));
            assert_eq!(serde_json::to_string(&s).ok(), Some(format!("\"{s}\"")));
        }
        assert_eq!(Split::Val.as_str(), "val");
        assert!("validation".parse::<Split>().is_err());
        assert_eq!(Split::of("0000000500000000"), Split::Val);
        assert_eq!(Split::of("zz"), Split::Train);
    }
}

/// A dense little-endian `f64` array: `{"shape": [..], "dtype": "<f8",
/// "data": base64}` (row-major). Stored this way because JSON decimal text is
/// ~2.5x larger and not bit-exact in every reader.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NdArray {
    /// Dimensions, row-major.
    pub shape: Vec<usize>,
    /// Always `<f8`.
    pub dtype: String,
    /// Base64 (standard alphabet, padded) of the little-endian values.
    pub data: String,
}

impl NdArray {
    /// Encodes `rows` (all of equal length `N`) as a `[rows.len(), N]` array.
    pub fn from_rows<const N: usize>(rows: &[[f64; N]]) -> NdArray {
        let mut bytes = Vec::with_capacity(rows.len() * N * 8);
        for r in rows {
            for v in r {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
        NdArray {
            shape: vec![rows.len(), N],
            dtype: "<f8".into(),
            data: base64::engine::general_purpose::STANDARD.encode(bytes),
        }
    }

    /// Decodes the values, checking dtype, base64 and that the byte count
    /// matches the shape.
    pub fn values(&self, name: &str) -> Result<Vec<f64>> {
        let err = |reason: String| EpisodeError::Array {
            name: name.to_owned(),
            reason,
        };
        if self.dtype != "<f8" {
            return Err(err(format!("dtype {:?}, expected \"<f8\"", self.dtype)));
        }
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(&self.data)
            .map_err(|e| err(format!("bad base64: {e}")))?;
        let n = self
            .shape
            .iter()
            .try_fold(1usize, |a, &d| a.checked_mul(d))
            .ok_or_else(|| err(format!("shape {:?} overflows", self.shape)))?;
        if bytes.len() != n * 8 {
            return Err(err(format!(
                "{} bytes for shape {:?} ({} expected)",
                bytes.len(),
                self.shape,
                n * 8
            )));
        }
        Ok(bytes
            .chunks_exact(8)
            .map(|c| {
                let mut b = [0u8; 8];
                b.copy_from_slice(c);
                f64::from_le_bytes(b)
            })
            .collect())
    }

    /// Decodes a 2-D array into rows of `N`, checking the shape.
    pub fn rows<const N: usize>(&self, name: &str) -> Result<Vec<[f64; N]>> {
        if self.shape.len() != 2 || self.shape[1] != N {
            return Err(EpisodeError::Array {
                name: name.to_owned(),
                reason: format!("shape {:?}, expected [_, {N}]", self.shape),
            });
        }
        let v = self.values(name)?;
        Ok(v.chunks_exact(N)
            .map(|c| {
                let mut r = [0.0; N];
                r.copy_from_slice(c);
                r
            })
            .collect())
    }
}

/// The task graph in the model's coordinate-free form (see
/// [`crate::stl::TaskGraph`]). In memory as rows; in JSON (version 3) as
/// arrays of objects, one object per row, and read from either form.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraphMsg {
    /// Node features `[type, t_start, t_end, ap_type, object_id, shape, left]`, BFS order.
    #[serde(
        serialize_with = "rows::serialize::<NodeRow, _, _>",
        deserialize_with = "rows::deserialize::<NodeRow, _, _>"
    )]
    pub features: Vec<[f32; 7]>,
    /// Edges child -> parent.
    #[serde(
        serialize_with = "rows::serialize::<EdgeRow, _, _>",
        deserialize_with = "rows::deserialize::<EdgeRow, _, _>"
    )]
    pub edges: Vec<[usize; 2]>,
    /// `(node, object id)` of object-referencing predicate nodes.
    #[serde(
        serialize_with = "rows::serialize::<ObjectNodeRow, _, _>",
        deserialize_with = "rows::deserialize::<ObjectNodeRow, _, _>"
    )]
    pub object_nodes: Vec<(usize, u32)>,
}

/// One node's features in JSON (`graph.features[k]`, version 3); version 2
/// stored the same seven numbers as an array in this order.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NodeRow {
    /// Node type code (pred 0, not 1, and 2, or 3, F 4, G 5, U 6, true 7, false 8).
    #[serde(rename = "type")]
    pub kind: f32,
    /// Interval start, or -1.
    pub t_start: f32,
    /// Interval end, or -1.
    pub t_end: f32,
    /// 0 reach, 1 obstacle, or -1.
    pub ap_type: f32,
    /// Object identity, or -1.
    pub object_id: f32,
    /// Cube 0, sphere 1, disc 2, or -1.
    pub shape: f32,
    /// 1 for the first argument of an Until, else -1.
    pub left: f32,
}

impl From<[f32; 7]> for NodeRow {
    fn from(f: [f32; 7]) -> NodeRow {
        let [kind, t_start, t_end, ap_type, object_id, shape, left] = f;
        NodeRow {
            kind,
            t_start,
            t_end,
            ap_type,
            object_id,
            shape,
            left,
        }
    }
}

impl From<NodeRow> for [f32; 7] {
    fn from(r: NodeRow) -> [f32; 7] {
        [
            r.kind,
            r.t_start,
            r.t_end,
            r.ap_type,
            r.object_id,
            r.shape,
            r.left,
        ]
    }
}

/// One edge in JSON (`graph.edges[k]`, version 3; version 2: `[child, parent]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EdgeRow {
    /// Child node.
    pub child: usize,
    /// Parent node.
    pub parent: usize,
}

impl From<[usize; 2]> for EdgeRow {
    fn from([child, parent]: [usize; 2]) -> EdgeRow {
        EdgeRow { child, parent }
    }
}

impl From<EdgeRow> for [usize; 2] {
    fn from(r: EdgeRow) -> [usize; 2] {
        [r.child, r.parent]
    }
}

/// One object-referencing node in JSON (`graph.object_nodes[k]`, version 3;
/// version 2: `[node, id]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectNodeRow {
    /// Node index.
    pub node: usize,
    /// Object identity `O<id>`.
    pub id: u32,
}

impl From<(usize, u32)> for ObjectNodeRow {
    fn from((node, id): (usize, u32)) -> ObjectNodeRow {
        ObjectNodeRow { node, id }
    }
}

impl From<ObjectNodeRow> for (usize, u32) {
    fn from(r: ObjectNodeRow) -> (usize, u32) {
        (r.node, r.id)
    }
}

/// One maze cell of a route in JSON (`route[k]`, version 3; version 2: `[row, col]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellRow {
    /// Row.
    pub row: usize,
    /// Column.
    pub col: usize,
}

impl From<[usize; 2]> for CellRow {
    fn from([row, col]: [usize; 2]) -> CellRow {
        CellRow { row, col }
    }
}

impl From<CellRow> for [usize; 2] {
    fn from(r: CellRow) -> [usize; 2] {
        [r.row, r.col]
    }
}

/// Rows stored through a row object `R`: written as objects; read from
/// objects (version 3) or from arrays (version 2: serde reads a struct from a
/// JSON array of its fields in order).
mod rows {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<R, T, S>(v: &[T], s: S) -> Result<S::Ok, S::Error>
    where
        R: From<T> + Serialize,
        T: Copy,
        S: Serializer,
    {
        s.collect_seq(v.iter().map(|&x| R::from(x)))
    }

    pub fn deserialize<'de, R, T, D>(d: D) -> Result<Vec<T>, D::Error>
    where
        R: Deserialize<'de> + Into<T>,
        D: Deserializer<'de>,
    {
        Ok(Vec::<R>::deserialize(d)?
            .into_iter()
            .map(Into::into)
            .collect())
    }
}

impl GraphMsg {
    /// The message of a task graph (what datagen stores, and what evaluation
    /// rebuilds after a graph intervention).
    pub fn from_graph(g: &crate::stl::TaskGraph) -> GraphMsg {
        GraphMsg {
            features: g.features(),
            edges: g.edges(),
            object_nodes: g.object_nodes(),
        }
    }
}

/// One image view of a record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewMsg {
    /// View name (`custom`, `birds_eye`, `map`, `targets`); index in this list = view index `c`.
    pub name: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pinhole calibration (Panda views), as also published on the calibration topic.
    pub calibration: Option<CameraCalibration>,
    /// World rectangle `[x_min, x_max, y_min, y_max]` of an orthographic raster (AntMaze).
    pub raster_rect: Option<[f64; 4]>,
    /// Image topics of this view, by palette name.
    pub images: BTreeMap<String, String>,
}

/// Visual-token indices of one object on one grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TokenMsg {
    /// Object identity `O<id>`.
    pub id: u32,
    /// Grid side (`4`, `8`, `16`: an `n x n` grid).
    pub grid: u32,
    /// Row-major token index of the object centre per view (`null` when outside the image).
    pub per_view: Vec<Option<usize>>,
    /// View-major indices `c * n * n + p` over the views where it is visible
    /// (the grounding loss's set `R_k`).
    pub view_major: Vec<usize>,
}

/// `vtla.Record` (topic [`TOPIC_RECORD`]): everything about a record except
/// pixels and trajectories.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordMsg {
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Domain.
    pub domain: Domain,
    /// Record index in the dataset (also fixes the time window).
    pub index: u64,
    /// Dataset seed.
    pub seed: u64,
    /// Start of the record's window, ns.
    pub start_ns: u64,
    /// End (exclusive) of the window, ns.
    pub end_ns: u64,
    /// Family name (`reach_stay`, `and_or`, ... / `reach`, `key_door`, ...).
    pub family: String,
    /// Family code 0..3.
    pub family_code: u32,
    /// Canonical formula text.
    pub formula: String,
    /// The formula's JSON form ([`Formula`] serde).
    pub formula_json: Formula,
    /// Formula id: first 16 hex digits of SHA-256 of the text (split key).
    pub formula_id: String,
    /// `train` or `val` ([`split_of`]).
    pub split: String,
    /// Scene objects with geometry.
    pub objects: Vec<SceneObject>,
    /// Predicate name -> kind and object: rebuilds the task graph.
    pub aps: ApTable,
    /// The coordinate-free task graph.
    pub graph: GraphMsg,
    /// Object colour per palette: palette name -> `O<id>` -> RGB.
    pub palettes: BTreeMap<String, BTreeMap<String, [u8; 3]>>,
    /// Image views, in view-index order.
    pub views: Vec<ViewMsg>,
    /// Token indices per object and grid.
    pub tokens: Vec<TokenMsg>,
    /// Number of demonstrations (messages on [`TOPIC_DEMO`]).
    pub demos: u32,
    /// Domain extras (AntMaze: `start_cell`, `goal_cell`).
    pub extra: BTreeMap<String, serde_json::Value>,
}

/// `vtla.Demonstration` (topic [`TOPIC_DEMO`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemoMsg {
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Record index.
    pub index: u64,
    /// Demonstration number within the record.
    pub demo: u32,
    /// Exact robustness of the formula at t = 0 (> 0).
    pub robustness: f64,
    /// Arrays: Panda `q` [65, 7], `u` [64, 7], `ee` [65, 3] (flange position),
    /// `hand_axis` [65, 3] (unit vector flange -> link7); AntMaze
    /// `observations` [513, 29], `actions` [512, 8], `xy` [512, 2].
    pub arrays: BTreeMap<String, NdArray>,
    /// Scalars: Panda `clearance`; AntMaze `final_distance`.
    pub scalars: BTreeMap<String, f64>,
    /// AntMaze: planned cell route `[row, col]` (JSON: [`CellRow`] objects); empty for Panda.
    #[serde(
        serialize_with = "rows::serialize::<CellRow, _, _>",
        deserialize_with = "rows::deserialize::<CellRow, _, _>"
    )]
    pub route: Vec<[usize; 2]>,
}

/// `vtla.Robustness` (topic [`TOPIC_ROBUSTNESS`]): exact robustness of the
/// formula at step `t` of demonstration 0, stamped at that step's time.
///
/// JSON has no infinity and a Foxglove-family plot draws only numbers, so an
/// infinite value (an empty `F`/`U`/`G` window near the horizon) is carried
/// as a finite stand-in in `rho` plus the flag `inf`: the stand-in of `+inf`
/// is the largest finite value of the same trace, that of `-inf` the
/// smallest (`0` when no step is finite), so the plot's y range stays the
/// trace's finite range (format version 3; version 2 used `+-max |rho|`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobustnessMsg {
    /// Record index.
    pub index: u64,
    /// Step.
    pub t: u32,
    /// `rho(tau, t)` when finite (`inf == 0`); the plotted stand-in otherwise
    /// (the trace's largest finite value for `+inf`, its smallest for `-inf`).
    pub rho: f64,
    /// `+1` / `-1` when the value is `+inf` / `-inf`, else `0`.
    pub inf: i8,
}

impl RobustnessMsg {
    /// The messages of a whole robustness trace `rhos` (step `t` = position)
    /// of record `index`, infinities replaced by the trace's stand-in.
    pub fn trace(index: u64, rhos: &[f64]) -> Vec<RobustnessMsg> {
        let finite = || rhos.iter().copied().filter(|v| v.is_finite());
        let (lo, hi) = match finite().next() {
            Some(first) => finite().fold((first, first), |(lo, hi), v| (lo.min(v), hi.max(v))),
            None => (0.0, 0.0),
        };
        rhos.iter()
            .enumerate()
            .map(|(t, &rho)| {
                let (rho, inf) = if rho == f64::INFINITY {
                    (hi, 1)
                } else if rho == f64::NEG_INFINITY {
                    (lo, -1)
                } else {
                    (rho, 0)
                };
                RobustnessMsg {
                    index,
                    t: t as u32,
                    rho,
                    inf,
                }
            })
            .collect()
    }

    /// The value (`+-inf` restored from `inf`; NaN never occurs).
    pub fn value(&self) -> f64 {
        match self.inf {
            0 => self.rho,
            i if i < 0 => f64::NEG_INFINITY,
            _ => f64::INFINITY,
        }
    }
}

/// JSON schema (draft 2020-12) text of `vtla.Record` v3.
///
/// The three `vtla.*` schemas follow what Foxglove-family viewers accept:
/// one plain `type` per field (`integer`, `number`, `string`, `object`,
/// `array` with `items`, never an array of arrays), no `const`, no `enum`, no
/// type lists. Fields that
/// may be `null` (`views[].calibration`, `views[].raster_rect`,
/// `tokens[].per_view`) are left out of `properties` rather than typed with a
/// list.
pub const RECORD_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","$id":"vtla.Record/3","title":"vtla.Record","type":"object","properties":{"format_version":{"type":"integer"},"domain":{"type":"string"},"index":{"type":"integer"},"seed":{"type":"integer"},"start_ns":{"type":"integer"},"end_ns":{"type":"integer"},"family":{"type":"string"},"family_code":{"type":"integer"},"formula":{"type":"string"},"formula_json":{"type":"object"},"formula_id":{"type":"string"},"split":{"type":"string"},"objects":{"type":"array","items":{"type":"object","properties":{"id":{"type":"integer"},"role":{"type":"string"},"shape":{"type":"string"},"centre":{"type":"array","items":{"type":"number"}},"size":{"type":"number"}}}},"aps":{"type":"object","additionalProperties":{"type":"object","properties":{"ap_type":{"type":"string"}}}},"graph":{"type":"object","properties":{"features":{"type":"array","items":{"type":"object","properties":{"type":{"type":"number"},"t_start":{"type":"number"},"t_end":{"type":"number"},"ap_type":{"type":"number"},"object_id":{"type":"number"},"shape":{"type":"number"},"left":{"type":"number"}}}},"edges":{"type":"array","items":{"type":"object","properties":{"child":{"type":"integer"},"parent":{"type":"integer"}}}},"object_nodes":{"type":"array","items":{"type":"object","properties":{"node":{"type":"integer"},"id":{"type":"integer"}}}}}},"palettes":{"type":"object","additionalProperties":{"type":"object","additionalProperties":{"type":"array","items":{"type":"integer"}}}},"views":{"type":"array","items":{"type":"object","properties":{"name":{"type":"string"},"width":{"type":"integer"},"height":{"type":"integer"},"images":{"type":"object","additionalProperties":{"type":"string"}}}}},"tokens":{"type":"array","items":{"type":"object","properties":{"id":{"type":"integer"},"grid":{"type":"integer"},"view_major":{"type":"array","items":{"type":"integer"}}}}},"demos":{"type":"integer"},"extra":{"type":"object"}},"required":["format_version","domain","index","seed","start_ns","end_ns","family","family_code","formula","formula_json","formula_id","split","objects","aps","graph","palettes","views","tokens","demos","extra"]}"#;

/// JSON schema text of `vtla.Demonstration` v3 (rules as [`RECORD_SCHEMA`]).
pub const DEMO_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","$id":"vtla.Demonstration/3","title":"vtla.Demonstration","type":"object","properties":{"format_version":{"type":"integer"},"index":{"type":"integer"},"demo":{"type":"integer"},"robustness":{"type":"number"},"arrays":{"type":"object","additionalProperties":{"type":"object","properties":{"shape":{"type":"array","items":{"type":"integer"}},"dtype":{"type":"string"},"data":{"type":"string"}},"required":["shape","dtype","data"]}},"scalars":{"type":"object","additionalProperties":{"type":"number"}},"route":{"type":"array","items":{"type":"object","properties":{"row":{"type":"integer"},"col":{"type":"integer"}}}}},"required":["format_version","index","demo","robustness","arrays","scalars","route"]}"#;

/// JSON schema text of `vtla.Robustness` v3 (rules as [`RECORD_SCHEMA`]).
pub const ROBUSTNESS_SCHEMA: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","$id":"vtla.Robustness/3","title":"vtla.Robustness","type":"object","properties":{"index":{"type":"integer"},"t":{"type":"integer"},"rho":{"type":"number"},"inf":{"type":"integer"}},"required":["index","t","rho","inf"]}"#;

/// One record's entry in a dataset index.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IndexEntry {
    /// Record index.
    pub record: u64,
    /// File name relative to the dataset directory.
    pub file: String,
    /// Window start, ns.
    pub start_ns: u64,
    /// Window end (exclusive), ns.
    pub end_ns: u64,
    /// Formula id.
    pub formula_id: String,
    /// Family code.
    pub family: u32,
    /// `train` or `val`.
    pub split: String,
    /// Demonstrations.
    pub demos: u32,
}

/// `index.json` of a dataset, and the per-file `episodes-NNNNN.json` sidecars.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatasetIndex {
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Domain.
    pub domain: Domain,
    /// Records in the dataset (solved or not).
    pub records: u64,
    /// Records per file.
    pub records_per_file: u64,
    /// Episode files, in order.
    pub files: Vec<String>,
    /// Solved records, in index order.
    pub entries: Vec<IndexEntry>,
}
