//! Dataset driver: byte-identical output for `--jobs 1` and `--jobs 2`,
//! resume keeps complete files, a different config or generator revision is
//! refused, shards merge
//! into the same index.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::Path;

use vtla_datagen::episode::{
    self, DatasetConfig, EpisodeWriteError, GENERATOR_REVISION, Shard, build_index,
};

fn cfg() -> DatasetConfig {
    let mut c = DatasetConfig {
        records: 5,
        seed: 11,
        records_per_file: 2,
        resolution: 64,
        ..DatasetConfig::default()
    };
    c.panda.solver.iterations = 100;
    c.panda.solver.restarts = 0;
    c
}

fn run(
    dir: &Path,
    c: &DatasetConfig,
    jobs: usize,
    shard: Shard,
) -> episode::Result<episode::RunReport> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .unwrap();
    pool.install(|| episode::generate(dir, c, shard, &|_| {}))
}

/// Every deterministic file of a dataset (all but timing files and summary.json).
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy().into_owned();
            !n.ends_with(".timing.json") && n != "summary.json"
        })
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect()
}

#[test]
fn jobs_1_and_2_give_identical_bytes_and_resume_keeps_files() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let c = cfg();
    assert!(run(a.path(), &c, 1, Shard::default()).unwrap().complete);
    assert!(run(b.path(), &c, 2, Shard::default()).unwrap().complete);
    let fa = files(a.path());
    let fb = files(b.path());
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    for (name, bytes) in &fa {
        assert!(
            bytes == &fb[name],
            "{name} differs between --jobs 1 and --jobs 2"
        );
    }
    for name in [
        "episodes-00000.mcap",
        "episodes-00001.mcap",
        "episodes-00002.mcap",
        "index.json",
        "dataset.toml",
    ] {
        assert!(fa.contains_key(name), "{name} missing");
    }
    // No absolute path of this machine in any file.
    let root = a.path().to_string_lossy().into_owned();
    for (name, bytes) in &fa {
        assert!(
            !String::from_utf8_lossy(bytes).contains(&root),
            "{name} contains {root}"
        );
    }
    // Summary counts agree with what was written: solved records and their
    // demonstrations read back, families 0..3 partitioning the records, and
    // the redrawn scenes of the sidecars' tallies.
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.path().join("summary.json")).unwrap()).unwrap();
    let ds = vtla::episode::Dataset::open(a.path()).unwrap();
    assert_eq!(s["records"], 5);
    assert_eq!(s["solved"].as_u64().unwrap(), ds.len() as u64);
    let demos: usize = (0..ds.len()).map(|k| ds.get(k).unwrap().demos.len()).sum();
    assert_eq!(s["demos"].as_u64().unwrap(), demos as u64);
    let fam = s["per_family"].as_object().unwrap();
    assert_eq!(fam.keys().collect::<Vec<_>>(), ["0", "1", "2", "3"]);
    let sum = |key: &str| fam.values().map(|f| f[key].as_u64().unwrap()).sum::<u64>();
    assert_eq!((sum("records"), sum("solved")), (5, ds.len() as u64));
    assert!(s["seconds_per_record"].as_f64().unwrap() > 0.0);
    let redrawn: u64 = (0..3)
        .map(|k| {
            let side: serde_json::Value = serde_json::from_slice(
                &std::fs::read(a.path().join(format!("episodes-{k:05}.json"))).unwrap(),
            )
            .unwrap();
            side["tallies"]
                .as_array()
                .unwrap()
                .iter()
                .map(|t| t["rejected_scenes"].as_u64().unwrap())
                .sum::<u64>()
        })
        .sum();
    assert_eq!(s["rejected_scenes"].as_u64().unwrap(), redrawn);

    // Resume: the same command keeps every file.
    let r = run(a.path(), &c, 2, Shard::default()).unwrap();
    assert_eq!((r.files_written, r.files_resumed), (0, 3));
    // A crash that lost one file: only that file is redone, identically.
    std::fs::remove_file(a.path().join("episodes-00001.mcap")).unwrap();
    std::fs::write(a.path().join(".episodes-00001.mcap.tmp"), b"half a file").unwrap();
    let r = run(a.path(), &c, 2, Shard::default()).unwrap();
    assert_eq!((r.files_written, r.files_resumed), (1, 2));
    assert!(!a.path().join(".episodes-00001.mcap.tmp").exists());
    assert_eq!(files(a.path()), fa);

    // A different configuration into the same directory is a clear error.
    let mut other = c.clone();
    other.seed = 12;
    match run(a.path(), &other, 1, Shard::default()) {
        Err(EpisodeWriteError::ConfigMismatch { diff, .. }) => {
            assert!(diff.contains("seed"), "{diff}")
        }
        r => panic!(
            "expected a config mismatch, got {:?}",
            r.map(|r| r.files_written)
        ),
    }
    assert_eq!(files(a.path()), fa);

    // A dataset made by an earlier generator revision (its dataset.toml
    // has another `generator_revision`, or none) is not extended either.
    let toml = a.path().join("dataset.toml");
    let text = std::fs::read_to_string(&toml).unwrap();
    let line = format!("generator_revision = {GENERATOR_REVISION}\n");
    assert!(text.contains(&line), "{text}");
    for old in [
        text.replace(&line, "generator_revision = 1\n"),
        text.replace(&line, ""),
    ] {
        std::fs::write(&toml, &old).unwrap();
        match run(a.path(), &c, 1, Shard::default()) {
            Err(EpisodeWriteError::ConfigMismatch { .. }) => {}
            r => panic!(
                "expected a config mismatch, got {:?}",
                r.map(|r| r.files_written)
            ),
        }
    }
    // And a config asking for another revision is refused up front.
    let stale = DatasetConfig {
        generator_revision: GENERATOR_REVISION - 1,
        ..c.clone()
    };
    assert!(matches!(
        stale.validate(),
        Err(EpisodeWriteError::Config(_))
    ));
}

#[test]
fn shards_merge_into_the_same_index() {
    let whole = tempfile::tempdir().unwrap();
    let parts = tempfile::tempdir().unwrap();
    let mut c = cfg();
    c.records = 3;
    assert!(run(whole.path(), &c, 2, Shard::default()).unwrap().complete);
    let first = run(parts.path(), &c, 1, "0/2".parse().unwrap()).unwrap();
    assert!(!first.complete);
    assert!(matches!(
        build_index(parts.path()),
        Err(EpisodeWriteError::Incomplete { missing: 1, .. })
    ));
    let second = run(parts.path(), &c, 1, "1/2".parse().unwrap()).unwrap();
    assert!(second.complete);
    build_index(parts.path()).unwrap();
    assert_eq!(files(parts.path()), files(whole.path()));
    assert!("2/2".parse::<Shard>().is_err());
}

/// The AntMaze gait and follower settings are part of `dataset.toml` and
/// reach the generator: a follower without waypoint jitter gives other
/// trajectories, and its value is written down.
#[test]
fn antmaze_follower_settings_are_recorded_and_used() {
    let base = DatasetConfig {
        domain: vtla::episode::format::Domain::Antmaze,
        records: 2,
        seed: 3,
        ..DatasetConfig::default()
    };
    let mut still = base.clone();
    still.antmaze.follower.jitter = 0.0;
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    run(a.path(), &base, 1, Shard::default()).unwrap();
    run(b.path(), &still, 1, Shard::default()).unwrap();
    let text = std::fs::read_to_string(b.path().join("dataset.toml")).unwrap();
    let parsed: toml::Value = toml::from_str(&text).unwrap();
    assert_eq!(
        parsed["antmaze"]["follower"]["jitter"].as_float(),
        Some(0.0)
    );
    assert_eq!(
        parsed["antmaze"]["gait"]["frequency"].as_float(),
        Some(1.797)
    );
    let mcap = |d: &Path| std::fs::read(d.join("episodes-00000.mcap")).unwrap();
    assert_ne!(mcap(a.path()), mcap(b.path()));
    // An unknown key in the follower table is refused.
    let bad = text.replace("jitter = 0.0", "jiter = 0.0");
    assert!(toml::from_str::<DatasetConfig>(&bad).is_err());
    // Out-of-range values are refused before anything is generated.
    let mut frozen = base.clone();
    frozen.antmaze.gait.frequency = 0.0;
    assert!(frozen.validate().is_err());
    let mut inverted = base;
    inverted.antmaze.follower.stop_radius = inverted.antmaze.follower.slow_radius;
    assert!(inverted.validate().is_err());
}

/// A truncated or bit-flipped episode file fails `datagen index`, naming the
/// file, and a rerun makes it again: the directory then holds the bytes of a
/// clean run.
#[test]
fn damaged_episode_files_fail_the_index_and_a_rerun_makes_them_again() {
    let clean = tempfile::tempdir().unwrap();
    let mut c = cfg();
    c.records = 3;
    assert!(run(clean.path(), &c, 1, Shard::default()).unwrap().complete);
    let want = files(clean.path());
    let name = |k: u64| episode::file_name(k);
    type Damage = fn(&mut Vec<u8>);
    let damages: [(&str, u64, Damage); 5] = [
        ("truncated to half", 1, |b| b.truncate(b.len() / 2)),
        ("last 5 bytes cut", 0, |b| b.truncate(b.len() - 5)),
        ("a bit flipped in the first chunk", 0, |b| b[200] ^= 0x10),
        ("a bit flipped in the middle", 1, |b| {
            let i = b.len() / 2;
            b[i] ^= 0x01
        }),
        ("a bit flipped in the summary", 1, |b| {
            let i = b.len() - 100;
            b[i] ^= 0x80
        }),
    ];
    for (what, k, damage) in damages {
        let dir = tempfile::tempdir().unwrap();
        for (n, bytes) in &want {
            std::fs::write(dir.path().join(n), bytes).unwrap();
        }
        let path = dir.path().join(name(k));
        let mut bytes = std::fs::read(&path).unwrap();
        damage(&mut bytes);
        std::fs::write(&path, &bytes).unwrap();
        match build_index(dir.path()) {
            Err(e @ EpisodeWriteError::Damaged { .. }) => {
                assert!(e.to_string().contains(&name(k)), "{what}: {e}");
            }
            r => panic!("{what}: index gave {r:?}"),
        }
        let report = run(dir.path(), &c, 1, Shard::default()).unwrap();
        assert_eq!(report.files_written, 1, "{what}");
        assert!(report.complete, "{what}");
        assert_eq!(files(dir.path()), want, "{what}");
    }
}
