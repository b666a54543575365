//! Episode format helpers and reader errors on input that is not a dataset:
//! the array codec is bit-exact, splits follow the documented rule, and
//! missing, empty, garbage or mis-versioned input gives an error naming the
//! path (and offset), never a panic.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use vtla::episode::{Dataset, EpisodeError, EpisodeReader, FORMAT_VERSION, NdArray, split_of};

#[test]
fn arrays_round_trip_bit_exact_and_reject_bad_shapes() {
    let rows = vec![
        [0.1, -2.5e-300, f64::MAX],
        [f64::MIN_POSITIVE, -0.0, 1.0 / 3.0],
    ];
    let a = NdArray::from_rows(&rows);
    assert_eq!(a.shape, vec![2, 3]);
    assert_eq!(a.dtype, "<f8");
    let back: Vec<[f64; 3]> = a.rows("x").unwrap();
    for (r, s) in back.iter().zip(&rows) {
        for (x, y) in r.iter().zip(s) {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }
    // Independent decoding of the documented layout: base64 of little-endian f64.
    use base64::Engine as _;
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(&a.data)
        .unwrap();
    assert_eq!(bytes.len(), 48);
    assert_eq!(&bytes[..8], &0.1f64.to_le_bytes());
    assert!(a.rows::<4>("x").is_err());
    let mut short = a.clone();
    short.shape = vec![3, 3];
    assert!(matches!(short.values("x"), Err(EpisodeError::Array { .. })));
    let mut bad = a.clone();
    bad.data.push('!');
    assert!(bad.values("x").is_err());
    let mut huge = a;
    huge.shape = vec![usize::MAX, 2];
    assert!(huge.values("x").is_err());
}

#[test]
fn split_is_by_formula_id() {
    assert_eq!(split_of("0000000500000000"), "val");
    assert_eq!(split_of("0000000600000000"), "train");
    assert_eq!(split_of("zz"), "train");
    let ids: Vec<String> = (0..1000u32)
        .map(|i| format!("{:08x}00000000", i.wrapping_mul(2654435761)))
        .collect();
    let val = ids.iter().filter(|i| split_of(i) == "val").count();
    assert!((150..250).contains(&val), "{val}");
}

#[test]
fn bad_inputs_name_the_path_and_offset() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.mcap");
    let e = EpisodeReader::open(&missing).unwrap_err();
    assert!(
        matches!(e, EpisodeError::Io { .. }) && e.to_string().contains("nope.mcap"),
        "{e}"
    );
    let empty = dir.path().join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    match EpisodeReader::open(&empty).unwrap_err() {
        EpisodeError::Truncated { offset, len, path } => {
            assert_eq!((offset, len), (0, 0));
            assert!(path.ends_with("empty.mcap"));
        }
        e => panic!("{e}"),
    }
    let garbage = dir.path().join("garbage.mcap");
    std::fs::write(&garbage, vec![0x42u8; 4096]).unwrap();
    match EpisodeReader::open(&garbage).unwrap_err() {
        EpisodeError::Malformed { offset, .. } => assert_eq!(offset, 0),
        e => panic!("{e}"),
    }
    // Magic, then a record claiming more bytes than the file has.
    let mut b = b"\x89MCAP0\r\n".to_vec();
    b.push(0x01);
    b.extend_from_slice(&1000u64.to_le_bytes());
    b.extend_from_slice(&[0u8; 20]);
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &b).unwrap();
    match EpisodeReader::open(&cut).unwrap_err() {
        EpisodeError::Truncated { offset, .. } => assert_eq!(offset, 8),
        e => panic!("{e}"),
    }
    // Dataset directories: missing index, bad JSON, other version, escaping file names.
    assert!(matches!(
        Dataset::open(dir.path()),
        Err(EpisodeError::Io { .. })
    ));
    std::fs::write(dir.path().join("index.json"), b"{").unwrap();
    assert!(matches!(
        Dataset::open(dir.path()),
        Err(EpisodeError::Index { .. })
    ));
    let idx = |v: u32, file: &str| {
        format!(
            r#"{{"format_version":{v},"domain":"panda","records":1,"records_per_file":1,"files":["{file}"],"entries":[{{"record":0,"file":"{file}","start_ns":0,"end_ns":1,"formula_id":"00","family":0,"split":"val","demos":1}}]}}"#
        )
    };
    std::fs::write(dir.path().join("index.json"), idx(99, "a.mcap")).unwrap();
    assert!(matches!(
        Dataset::open(dir.path()),
        Err(EpisodeError::Version { found: 99, .. })
    ));
    std::fs::write(
        dir.path().join("index.json"),
        idx(FORMAT_VERSION, "../a.mcap"),
    )
    .unwrap();
    assert!(matches!(
        Dataset::open(dir.path()),
        Err(EpisodeError::Index { .. })
    ));
    std::fs::write(dir.path().join("index.json"), idx(FORMAT_VERSION, "a.mcap")).unwrap();
    let ds = Dataset::open(dir.path()).unwrap();
    assert_eq!(ds.len(), 1);
    let e = ds.get(0).unwrap_err();
    assert!(e.to_string().contains("a.mcap"), "{e}");
}

#[test]
fn version_2_rows_read_and_version_3_writes_objects() {
    use vtla::episode::format::{DemoMsg, GraphMsg};
    // Version 2 stored rows as arrays of arrays, version 3 as objects; both read the same.
    let v2 = r#"{"features":[[4,10,40,-1,-1,-1,-1],[0,-1,-1,0,3,1,-1]],"edges":[[1,0]],"object_nodes":[[1,3]]}"#;
    let v3 = r#"{"features":[{"type":4.0,"t_start":10.0,"t_end":40.0,"ap_type":-1.0,"object_id":-1.0,"shape":-1.0,"left":-1.0},{"type":0.0,"t_start":-1.0,"t_end":-1.0,"ap_type":0.0,"object_id":3.0,"shape":1.0,"left":-1.0}],"edges":[{"child":1,"parent":0}],"object_nodes":[{"node":1,"id":3}]}"#;
    let a: GraphMsg = serde_json::from_str(v2).unwrap();
    let b: GraphMsg = serde_json::from_str(v3).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.features[0], [4.0, 10.0, 40.0, -1.0, -1.0, -1.0, -1.0]);
    assert_eq!(a.features[1], [0.0, -1.0, -1.0, 0.0, 3.0, 1.0, -1.0]);
    assert_eq!((a.edges[0], a.object_nodes[0]), ([1, 0], (1, 3)));
    // Written as objects, so a schema-driven viewer sees no array of arrays.
    let out: serde_json::Value = serde_json::to_value(&a).unwrap();
    assert_eq!(out, serde_json::from_str::<serde_json::Value>(v3).unwrap());
    // A row of the wrong length is an error, not a silent truncation.
    assert!(
        serde_json::from_str::<GraphMsg>(
            r#"{"features":[[4,10,40]],"edges":[],"object_nodes":[]}"#
        )
        .is_err()
    );

    let demo = |route: &str| {
        format!(
            r#"{{"format_version":2,"index":0,"demo":0,"robustness":0.5,"arrays":{{}},"scalars":{{}},"route":{route}}}"#
        )
    };
    let d2: DemoMsg = serde_json::from_str(&demo("[[1,2],[3,4]]")).unwrap();
    let d3: DemoMsg =
        serde_json::from_str(&demo(r#"[{"row":1,"col":2},{"row":3,"col":4}]"#)).unwrap();
    assert_eq!(d2.route, vec![[1, 2], [3, 4]]);
    assert_eq!(d2, d3);
    assert_eq!(
        serde_json::to_value(&d2).unwrap()["route"],
        serde_json::json!([{"row": 1, "col": 2}, {"row": 3, "col": 4}])
    );
}

/// A dataset written in format version 2 (`tests/data/episodes-v2/panda`:
/// one Panda record, 32 px, by the version-2 writer: `datagen --domain panda
/// --records 1 --resolution 32` with `[panda.solver] iterations = 100,
/// restarts = 0`) still reads: its graph rows, stored as arrays of arrays,
/// equal the graph rebuilt from its formula and predicate table, and its
/// demonstrations decode. (AntMaze routes of version 2 are read by
/// `version_2_rows_read_and_version_3_writes_objects`.)
#[test]
fn regress_version_2_datasets_still_read() {
    use vtla::episode::format::GraphMsg;
    use vtla::stl::TaskGraph;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/episodes-v2/panda");
    let ds = Dataset::open(&dir).unwrap();
    assert_eq!(ds.index().format_version, 2);
    assert!(!ds.is_empty());
    for k in 0..ds.len() {
        let ep = ds.get(k).unwrap();
        assert_eq!(ep.record.format_version, 2);
        let g = TaskGraph::new(&ep.record.formula_json, &ep.record.aps).unwrap();
        assert_eq!(
            GraphMsg::from_graph(&g),
            ep.record.graph,
            "record {}",
            ep.index()
        );
        assert!(!ep.record.graph.edges.is_empty());
        assert!(!ep.demos.is_empty());
        for d in &ep.demos {
            assert_eq!(d.q().unwrap().len(), 65);
            assert!(d.route.is_empty());
        }
    }
}
