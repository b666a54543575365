//! `datagen tasks`: the listed scenes and formulas are exactly those that
//! generation uses for the same seed and config (solved records read back
//! from the episodes, every record's family and redraw count from the
//! sidecar tallies), for any `--jobs`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use vtla::episode::Dataset;
use vtla_datagen::antmaze::{self, GenerateConfig, Maze};
use vtla_datagen::task_list::TaskLine;

fn datagen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_datagen"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap()
}

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn lines(text: &[u8]) -> Vec<TaskLine> {
    String::from_utf8(text.to_vec())
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn panda_listing_is_what_generation_samples() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("fast.toml");
    std::fs::write(
        &cfg,
        "domain = \"panda\"\nrecords = 8\nseed = 3\nrecords_per_file = 4\nresolution = 32\n\
         [panda.solver]\niterations = 100\nrestarts = 0\n",
    )
    .unwrap();
    let dir = tmp.path().join("data");
    ok(datagen(&[
        "--config",
        s(&cfg),
        "--out",
        s(&dir),
        "--jobs",
        "2",
    ]));
    // The dataset's own resolved config, written by generation.
    let resolved = dir.join("dataset.toml");
    let out = tmp.path().join("tasks.jsonl");
    ok(datagen(&[
        "tasks",
        "--config",
        s(&resolved),
        "--out",
        s(&out),
    ]));
    let listed = lines(&std::fs::read(&out).unwrap());
    assert_eq!(
        listed.iter().map(|l| l.index).collect::<Vec<_>>(),
        (0..8).collect::<Vec<_>>()
    );

    // Every record, solved or not: family and redrawn scenes as tallied.
    for k in 0..2 {
        let side: serde_json::Value = serde_json::from_slice(
            &std::fs::read(dir.join(format!("episodes-{k:05}.json"))).unwrap(),
        )
        .unwrap();
        for t in side["tallies"].as_array().unwrap() {
            let l = &listed[t["index"].as_u64().unwrap() as usize];
            assert_eq!(u64::from(l.family_code), t["family"].as_u64().unwrap());
            assert_eq!(
                u64::from(l.rejected_scenes),
                t["rejected_scenes"].as_u64().unwrap()
            );
            assert_eq!(l.redrawn, l.rejected_scenes > 0);
        }
    }
    // Solved records: the scene and formula written to the episodes.
    let ds = Dataset::open(&dir).unwrap();
    assert!(!ds.is_empty());
    for k in 0..ds.len() {
        let ep = ds.get(k).unwrap();
        let l = &listed[ep.index() as usize];
        assert_eq!(l.formula.as_deref(), Some(ep.record.formula.as_str()));
        assert_eq!(l.formula_json.as_ref(), Some(&ep.record.formula_json));
        assert_eq!(l.formula_id.as_deref(), Some(ep.record.formula_id.as_str()));
        assert_eq!(l.objects, ep.record.objects);
        assert_eq!(u32::from(l.family_code), ep.record.family_code);
        assert_eq!(l.family.as_deref(), Some(ep.record.family.as_str()));
    }

    // The same flags on the command line, on one thread, to stdout: the same bytes.
    let stdout = ok(datagen(&[
        "tasks",
        "--domain",
        "panda",
        "--records",
        "8",
        "--seed",
        "3",
        "--jobs",
        "1",
    ]))
    .stdout;
    assert_eq!(stdout, std::fs::read(&out).unwrap());
    // An existing file is not overwritten.
    let again = datagen(&["tasks", "--config", s(&resolved), "--out", s(&out)]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("not overwriting"));
}

#[test]
fn antmaze_listing_is_what_generation_plans() {
    let listed = lines(
        &ok(datagen(&[
            "tasks",
            "--domain",
            "antmaze",
            "--records",
            "4",
            "--seed",
            "5",
        ]))
        .stdout,
    );
    assert_eq!(listed.len(), 4);
    let maze = Maze::large();
    let cfg = GenerateConfig {
        seed: 5,
        records: 4,
        ..GenerateConfig::default()
    };
    let mut solved = 0;
    for l in &listed {
        let o = antmaze::generate_record(&maze, &cfg, l.index);
        assert_eq!(l.family_code, o.family.code());
        let Some(r) = o.record else { continue };
        solved += 1;
        assert_eq!(l.objects, r.objects);
        assert_eq!(l.start_cell, Some(r.start_cell));
        assert_eq!(l.route.as_ref().and_then(|x| x.last()), Some(&r.goal_cell));
        // The structure names the predicates the calibrated formula reads.
        let formula: vtla::stl::Formula = r.formula.parse().unwrap();
        let structure = l.structure.as_deref().unwrap();
        let names: std::collections::BTreeSet<&str> = structure
            .split(|c: char| !c.is_ascii_alphanumeric())
            .filter(|w| w.starts_with('O'))
            .collect();
        let want: std::collections::BTreeSet<String> = formula.predicates().into_iter().collect();
        assert_eq!(
            names,
            want.iter().map(String::as_str).collect(),
            "{structure} vs {formula}"
        );
        assert!(l.formula.is_none() && !l.redrawn);
    }
    assert!(solved >= 2, "{solved}");
}

#[test]
fn tasks_without_a_domain_is_an_error() {
    let out = datagen(&["tasks", "--records", "2"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--domain"));
    let missing = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("no-such-config.toml");
    let out = datagen(&["tasks", "--config", s(&missing)]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no-such-config.toml"));
}
