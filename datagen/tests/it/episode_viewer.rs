//! What a Foxglove-family viewer needs from the episode files and the shipped
//! layouts (the viewer's rules are listed in `docs/reference.md`
//! section 7): every JSON schema the writer registers uses one plain `type`
//! per field (no `const`, no type-less `enum`, no type lists, `array` with
//! `items` and never an array of arrays: the viewer rejects the channel with
//! `Unsupported type "array" for array item`), every JSON message fits its schema's types (so no infinities or
//! `null`s reach a plot), and each layout points only at topics and frames
//! its domain's files have, with preloading on and the 3D view centred on the
//! scene through `targetOffset`.

use std::collections::BTreeSet;
use std::path::Path;

use serde_json::Value;
use vtla::episode::Domain;
use vtla_datagen::antmaze::Maze;
use vtla_datagen::episode::DatasetConfig;

use super::episode_roundtrip::{fast_panda, make};
use vtla_sim::render::{TABLE_TOP_Z, TABLE_X, TABLE_Y};

const PLAIN_TYPES: [&str; 6] = ["number", "integer", "string", "boolean", "object", "array"];

/// Violations of the viewer's schema rules in `s` (at JSON pointer `at`).
fn schema_violations(s: &Value, at: &str, out: &mut Vec<String>) {
    let Some(obj) = s.as_object() else {
        out.push(format!("{at}: not an object"));
        return;
    };
    for key in ["const", "enum", "oneOf", "anyOf", "allOf"] {
        if obj.contains_key(key) {
            out.push(format!("{at}: uses `{key}`"));
        }
    }
    let ty = match obj.get("type") {
        Some(Value::String(t)) if PLAIN_TYPES.contains(&t.as_str()) => t.as_str(),
        Some(t) => {
            out.push(format!("{at}: type {t} is not one plain type"));
            return;
        }
        None => {
            out.push(format!("{at}: no type"));
            return;
        }
    };
    match ty {
        "array" => match obj.get("items") {
            Some(items) if items.get("type").and_then(Value::as_str) == Some("array") => {
                out.push(format!("{at}: array of arrays"));
            }
            Some(items) => schema_violations(items, &format!("{at}/items"), out),
            None => out.push(format!("{at}: array without items")),
        },
        "object" => {
            if let Some(props) = obj.get("properties").and_then(Value::as_object) {
                for (k, v) in props {
                    schema_violations(v, &format!("{at}/properties/{k}"), out);
                }
            }
            if let Some(extra) = obj.get("additionalProperties") {
                schema_violations(extra, &format!("{at}/additionalProperties"), out);
            }
        }
        _ => {}
    }
}

/// Mismatches between a JSON value and the types its schema declares.
fn type_mismatches(s: &Value, v: &Value, at: &str, out: &mut Vec<String>) {
    let ty = s.get("type").and_then(Value::as_str).unwrap_or("");
    let ok = match ty {
        "number" => v.is_number(),
        "integer" => v.is_i64() || v.is_u64(),
        "string" => v.is_string(),
        "boolean" => v.is_boolean(),
        "object" => v.is_object(),
        "array" => v.is_array(),
        _ => true,
    };
    if !ok {
        out.push(format!("{at}: {v} is not a(n) {ty}"));
        return;
    }
    if let (Some(items), Some(arr)) = (s.get("items"), v.as_array()) {
        for (i, x) in arr.iter().enumerate() {
            type_mismatches(items, x, &format!("{at}/{i}"), out);
        }
    }
    if let Some(map) = v.as_object() {
        let props = s.get("properties").and_then(Value::as_object);
        for (k, x) in map {
            match props.and_then(|p| p.get(k)) {
                Some(ps) => type_mismatches(ps, x, &format!("{at}/{k}"), out),
                None => {
                    if let Some(extra) = s.get("additionalProperties") {
                        type_mismatches(extra, x, &format!("{at}/{k}"), out);
                    }
                }
            }
        }
    }
}

/// Topics, frames and JSON schemas (by topic) of one episode file; checks the
/// schema rules and every JSON message against its schema on the way.
struct FileFacts {
    topics: BTreeSet<String>,
    frames: BTreeSet<String>,
    json_schemas: std::collections::BTreeMap<String, Value>,
}

fn facts(path: &Path) -> FileFacts {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut problems = Vec::new();
    let mut json_schemas = std::collections::BTreeMap::new();
    let mut topics = BTreeSet::new();
    for ch in summary.channels.values() {
        topics.insert(ch.topic.clone());
        if let Some(s) = &ch.schema
            && s.encoding == "jsonschema"
        {
            let v: Value = serde_json::from_slice(&s.data).unwrap();
            schema_violations(&v, &s.name, &mut problems);
            json_schemas.insert(ch.topic.clone(), v);
        }
    }
    assert_eq!(
        json_schemas.len(),
        3,
        "the vtla.* JSON channels: {json_schemas:?}"
    );
    let mut frames = BTreeSet::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if let Some(s) = json_schemas.get(&m.channel.topic) {
            let v: Value = serde_json::from_slice(&m.data).unwrap();
            type_mismatches(s, &v, &m.channel.topic, &mut problems);
        } else if m.channel.topic == "/tf" {
            use foxglove::Decode as _;
            let tf = foxglove::messages::FrameTransforms::decode(&m.data[..]).unwrap();
            for t in tf.transforms {
                frames.insert(t.parent_frame_id);
                frames.insert(t.child_frame_id);
            }
        }
    }
    problems.dedup();
    assert!(
        problems.is_empty(),
        "{}: {} problems, first: {:?}",
        path.display(),
        problems.len(),
        &problems[..problems.len().min(8)]
    );
    FileFacts {
        topics,
        frames,
        json_schemas,
    }
}

fn dataset(domain: Domain) -> (tempfile::TempDir, FileFacts) {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = DatasetConfig {
        domain,
        ..fast_panda(2)
    };
    make(tmp.path(), &cfg, 1);
    let f = facts(&tmp.path().join("episodes-00000.mcap"));
    (tmp, f)
}

fn layout(name: &str) -> Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tools/foxglove")
        .join(name);
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

fn xyz(v: &Value) -> [f64; 3] {
    let a: Vec<f64> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    [a[0], a[1], a[2]]
}

/// Checks a layout against a file's facts; `inside` tells whether a 3D
/// panel's orbit centre lies on the scene. Returns the 3D panels' follow frames.
fn check_layout(name: &str, f: &FileFacts, inside: impl Fn([f64; 3]) -> bool) -> Vec<String> {
    let l = layout(name);
    let panels = l["configById"].as_object().unwrap();
    let mut follows = Vec::new();
    let (mut images, mut views) = (0, 0);
    for (id, cfg) in panels {
        let preload = cfg["scene"]["transforms"]["enablePreloading"].as_bool();
        if id.starts_with("3D!") {
            views += 1;
            assert_eq!(preload, Some(true), "{name} {id}: preloading");
            let cam = &cfg["cameraState"];
            // The viewer orbits round targetOffset and ignores target.
            assert_eq!(xyz(&cam["target"]), [0.0; 3], "{name} {id}: target");
            let c = xyz(&cam["targetOffset"]);
            assert!(
                inside(c),
                "{name} {id}: targetOffset {c:?} is off the scene"
            );
            for (topic, t) in cfg["topics"].as_object().unwrap() {
                if t["visible"].as_bool() == Some(true) {
                    assert!(f.topics.contains(topic), "{name} {id}: no topic {topic}");
                }
            }
            for needed in ["/scene", "/robot"] {
                assert_eq!(
                    cfg["topics"][needed]["visible"].as_bool(),
                    Some(true),
                    "{name} {id}: {needed} hidden"
                );
            }
            let follow = cfg["followTf"].as_str().unwrap().to_owned();
            assert!(f.frames.contains(&follow), "{name} {id}: no frame {follow}");
            follows.push(follow);
        } else if id.starts_with("Image!") {
            images += 1;
            assert_eq!(preload, Some(true), "{name} {id}: preloading");
            let mode = &cfg["imageMode"];
            let topic = mode["imageTopic"].as_str().unwrap();
            assert!(f.topics.contains(topic), "{name} {id}: no topic {topic}");
            if let Some(cal) = mode.get("calibrationTopic") {
                let cal = cal.as_str().unwrap();
                assert!(f.topics.contains(cal), "{name} {id}: no calibration {cal}");
            }
        } else if id.starts_with("Plot!") {
            for p in cfg["paths"].as_array().unwrap() {
                let path = p["value"].as_str().unwrap();
                let (topic, field) = path.split_once('.').unwrap();
                let schema = &f.json_schemas[topic];
                assert!(
                    matches!(
                        schema["properties"][field]["type"].as_str(),
                        Some("number" | "integer")
                    ),
                    "{name} {id}: {path} is not a plotted number"
                );
            }
        } else if id.starts_with("RawMessages!") {
            let path = cfg["topicPath"].as_str().unwrap();
            let topic = path.split('.').next().unwrap();
            assert!(f.topics.contains(topic), "{name} {id}: no topic {topic}");
        }
    }
    assert_eq!(images, 2, "{name}: two image panels");
    assert!(views >= 1, "{name}: a 3D panel");
    follows
}

#[test]
fn regress_panda_schemas_and_layout_suit_the_viewer() {
    let (_tmp, f) = dataset(Domain::Panda);
    check_layout("vtla-layout.json", &f, |c| {
        (TABLE_X[0]..=TABLE_X[1]).contains(&c[0])
            && (TABLE_Y[0]..=TABLE_Y[1]).contains(&c[1])
            && (c[2] - TABLE_TOP_Z).abs() < 0.05
    });
}

#[test]
fn regress_antmaze_schemas_and_layout_suit_the_viewer() {
    let (_tmp, f) = dataset(Domain::Antmaze);
    let maze = Maze::large();
    let half = [
        0.5 * vtla_datagen::antmaze::maze::CELL_SIZE * maze.cols() as f64,
        0.5 * vtla_datagen::antmaze::maze::CELL_SIZE * maze.rows() as f64,
    ];
    let follows = check_layout("vtla-antmaze-layout.json", &f, |c| {
        c[0].abs() <= half[0] && c[1].abs() <= half[1]
    });
    // One view of the whole maze, one that follows the ant.
    assert!(follows.iter().any(|t| t == "world"), "{follows:?}");
    assert!(follows.iter().any(|t| t == "torso"), "{follows:?}");
}

#[test]
fn regress_infinite_robustness_is_plotted_finite_with_a_flag() {
    use vtla::episode::format::RobustnessMsg;
    let rhos = [0.25, -0.5, f64::INFINITY, f64::NEG_INFINITY];
    let m = RobustnessMsg::trace(7, &rhos);
    let json: Vec<Value> = m.iter().map(|x| serde_json::to_value(x).unwrap()).collect();
    // Every `rho` a JSON number; +inf at the largest finite value (0.25),
    // -inf at the smallest (-0.5), each with its flag: the plot's y range is
    // the finite range.
    let plotted: Vec<f64> = json.iter().map(|j| j["rho"].as_f64().unwrap()).collect();
    assert_eq!(plotted, [0.25, -0.5, 0.25, -0.5]);
    let flags: Vec<i64> = json.iter().map(|j| j["inf"].as_i64().unwrap()).collect();
    assert_eq!(flags, [0, 0, 1, -1]);
    let back: Vec<f64> = m.iter().map(RobustnessMsg::value).collect();
    assert_eq!(back, rhos);
    // No finite step at all: the stand-in is 0.
    let m = RobustnessMsg::trace(0, &[f64::NEG_INFINITY]);
    assert_eq!((m[0].rho, m[0].inf), (0.0, -1));
    // AntMaze-like: finite values in [1, 3], -inf drawn at 1, not at -3.
    let m = RobustnessMsg::trace(0, &[3.0, 1.0, f64::NEG_INFINITY]);
    assert_eq!((m[2].rho, m[2].inf), (1.0, -1));
}

#[test]
fn regress_array_of_arrays_fails_the_schema_rules() {
    // Version 2's `route` and `graph.edges`, which the viewer rejected with
    // `Unsupported type "array" for array item route`.
    let v2: Value = serde_json::from_str(
        r#"{"type":"object","properties":{"route":{"type":"array","items":{"type":"array","items":{"type":"integer"}}},"graph":{"type":"object","properties":{"edges":{"type":"array","items":{"type":"array","items":{"type":"integer"}}}}}}}"#,
    )
    .unwrap();
    let mut out = Vec::new();
    schema_violations(&v2, "v2", &mut out);
    assert_eq!(
        out,
        [
            "v2/properties/graph/properties/edges: array of arrays",
            "v2/properties/route: array of arrays"
        ]
    );
    // The current schemas: none anywhere (the file-based tests check the
    // registered ones; these are the constants themselves).
    for text in [
        vtla::episode::format::RECORD_SCHEMA,
        vtla::episode::format::DEMO_SCHEMA,
        vtla::episode::format::ROBUSTNESS_SCHEMA,
    ] {
        let mut out = Vec::new();
        schema_violations(&serde_json::from_str(text).unwrap(), "schema", &mut out);
        assert!(out.is_empty(), "{out:?}");
    }
}

#[test]
fn regress_plot_legend_outside_and_records_not_joined() {
    for name in ["vtla-layout.json", "vtla-antmaze-layout.json"] {
        let l = layout(name);
        let plot = &l["configById"]["Plot!robustness"];
        // A floating legend covers the top of the plot; `top` is a row above it.
        assert_eq!(plot["legendDisplay"].as_str(), Some("top"), "{name}");
        // A line would join one record's last step to the next record's first.
        for p in plot["paths"].as_array().unwrap() {
            assert_eq!(p["showLine"].as_bool(), Some(false), "{name}: {p}");
        }
    }
}
