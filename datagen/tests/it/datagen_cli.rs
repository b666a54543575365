//! `datagen` generation flags and `--config` files: every number out of range
//! is refused with exit 2 and a message naming the key, the value and the
//! allowed range, before anything is written; `--resolution 0` and a
//! configurable table height are refused; a run ends with a summary table.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn datagen(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_datagen"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    if d.exists() {
        std::fs::remove_dir_all(&d).unwrap();
    }
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `datagen --domain DOMAIN --records N --out OUT` plus `extra`.
fn generate(domain: &str, records: u64, out: &Path, extra: &[&str]) -> std::process::Output {
    let records = records.to_string();
    let mut args = vec!["--domain", domain, "--records", &records, "--out"];
    args.push(out.to_str().unwrap());
    args.extend_from_slice(extra);
    datagen(&args)
}

/// Runs `datagen --config FILE --out DIR` with `toml` as the file.
fn with_config(dir: &Path, toml: &str) -> (std::process::Output, PathBuf) {
    let cfg = dir.join("bad.toml");
    std::fs::write(&cfg, toml).unwrap();
    let out = dir.join("out");
    let o = generate("panda", 1, &out, &["--config", cfg.to_str().unwrap()]);
    (o, out)
}

#[test]
fn every_bad_number_in_a_config_file_is_refused_before_anything_is_written() {
    let dir = scratch("datagen_cli_bad_numbers");
    // (TOML text, key named in the message, value as printed)
    let cases: &[(&str, &str, &str)] = &[
        (
            "[panda.scene]\nfloat_probability = nan",
            "panda.scene.float_probability",
            "NaN",
        ),
        (
            "[panda.scene]\nfloat_probability = 2.0",
            "panda.scene.float_probability",
            "2",
        ),
        (
            "[panda.scene]\nfloat_probability = -0.5",
            "panda.scene.float_probability",
            "-0.5",
        ),
        (
            "[panda.scene]\ncube_half_size = [-0.05, 0.05]",
            "panda.scene.cube_half_size",
            "[-0.05, 0.05]",
        ),
        (
            "[panda.scene]\ncube_half_size = [0.05, 0.03]",
            "panda.scene.cube_half_size",
            "[0.05, 0.03]",
        ),
        (
            "[panda.scene]\nobstacle_count_probs = [0.5, -0.1, 0.6]",
            "panda.scene.obstacle_count_probs[1]",
            "-0.1",
        ),
        (
            "[panda.scene]\nobstacle_count_probs = [0.0, 0.0]",
            "panda.scene.obstacle_count_probs",
            "[0.0, 0.0]",
        ),
        (
            "[panda.scene]\ntarget_x = [0.25, 1.5]",
            "panda.scene.target_x",
            "[0.25, 1.5]",
        ),
        (
            "[panda.scene]\nmax_attempts = 0",
            "panda.scene.max_attempts",
            "0",
        ),
        (
            "[panda.solver]\nlearning_rate = nan",
            "panda.solver.learning_rate",
            "NaN",
        ),
        (
            "[panda.solver]\niterations = 0",
            "panda.solver.iterations",
            "0",
        ),
        (
            "[panda.solver]\ncandidates = 0",
            "panda.solver.candidates",
            "0",
        ),
        ("[panda.solver]\ntau = 0.0", "panda.solver.tau", "0"),
        ("[panda.solver]\ntau = -3.0", "panda.solver.tau", "-3"),
        (
            "[panda.solver]\nw_smooth = inf",
            "panda.solver.w_smooth",
            "inf",
        ),
        ("[antmaze.gait]\nkp = nan", "antmaze.gait.kp", "NaN"),
        (
            "[antmaze.follower]\nmin_speed = 1.5",
            "antmaze.follower.min_speed",
            "1.5",
        ),
    ];
    for (toml, key, value) in cases {
        let (o, out) = with_config(&dir, toml);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{toml}: {err}");
        assert!(
            err.contains(&format!("{key} = {value}: allowed ")),
            "{toml}: the message must name key, value and range: {err}"
        );
        assert!(!err.contains("panicked"), "{toml}: {err}");
        assert!(!out.exists(), "{toml}: {} was created", out.display());
    }
}

#[test]
fn table_height_and_resolution_zero_are_refused() {
    let dir = scratch("datagen_cli_table_z");
    let (o, out) = with_config(&dir, "[panda.scene]\ntable_z = 0.7");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("table_z"), "{err}");
    assert!(!out.exists());
    let out = dir.join("res0");
    let o = generate("panda", 1, &out, &["--resolution", "0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--resolution"), "{err}");
    assert!(!out.exists());
    // `datagen render` calls the image side `--resolution` too.
    let o = datagen(&["render", "--size", "64", "--out", "x.png"]);
    assert_eq!(o.status.code(), Some(2));
    let o = datagen(&["render", "--resolution", "0", "--out", "x.png"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resolution"));
}

#[test]
fn a_run_ends_with_a_summary_table_and_summary_json_names_families() {
    let dir = scratch("datagen_cli_table");
    let out = dir.join("ds");
    let o = generate("antmaze", 2, &out, &["--seed", "3", "--jobs", "1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let names: Vec<&str> = ["0", "1", "2", "3"]
        .iter()
        .map(|c| summary["per_family"][c]["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["reach", "and_or", "sequential", "key_door"]);
    // One row per family by name with its counts, the totals, failures, time.
    for (code, name) in ["0", "1", "2", "3"].iter().zip(&names) {
        let f = &summary["per_family"][code];
        let row = err
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no row for {name}: {err}"));
        let cols: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(cols[1], f["records"].to_string(), "{row}");
        assert_eq!(cols[2], f["solved"].to_string(), "{row}");
    }
    let all = err
        .lines()
        .find(|l| l.starts_with("all "))
        .unwrap_or_else(|| panic!("no totals row: {err}"));
    let cols: Vec<&str> = all.split_whitespace().collect();
    assert_eq!(cols[1], "2");
    assert_eq!(cols[2], summary["solved"].to_string());
    assert_eq!(cols[4], summary["demos"].to_string());
    assert!(err.lines().any(|l| l.starts_with("failures: ")), "{err}");
    assert!(err.lines().any(|l| l.starts_with("time: ")), "{err}");
}
