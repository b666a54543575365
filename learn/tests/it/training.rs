//! Training end to end on generated episodes: overfitting 16 records,
//! bitwise resume, checkpoint round trips (Rust and PyTorch), the run
//! directory's contract and the command line.

use std::path::{Path, PathBuf};
use std::process::Command;

use tch::{Device, Kind, Tensor};
use vtla::episode::{Dataset, Domain};
use vtla::eval::PandaScorer;
use vtla_learn::Policy;
use vtla_learn::config::ModelKind;
use vtla_learn::data::EpisodeTensors;
use vtla_learn::train::{self, cache_spec};

use crate::fixture;
use crate::fixture::train_opts as opts;

fn weights(run: &Path) -> Vec<(String, Vec<f32>)> {
    let (g, _) = Policy::load(run, Device::Cpu).unwrap();
    g.vars()
        .into_iter()
        .map(|(k, v)| (k, Vec::<f32>::try_from(&v.flatten(0, -1)).unwrap()))
        .collect()
}

fn metrics(run: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(run.join("metrics.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// Successes among `k` candidates per record of `rows` (first demo's start
/// state), scored by the core scorer.
fn successes(
    g: &Policy,
    cache: &EpisodeTensors,
    ds: &Dataset,
    k: i64,
    rows: &[i64],
) -> (usize, usize) {
    let scorer = PandaScorer::new().unwrap();
    let (mut ok, mut n) = (0, 0);
    for &row in rows {
        let ep = ds.record(cache.records[row as usize]).unwrap();
        let demo = Vec::<i64>::try_from(&cache.demo_record)
            .unwrap()
            .iter()
            .position(|&r| r == row)
            .unwrap();
        let ego = cache.ego.get(demo as i64);
        let x = g.sample(cache, row, &ego, k, 1007, 20);
        let q0: Vec<f64> = Vec::<f64>::try_from(&ego.to_kind(Kind::Double)).unwrap();
        for c in 0..k {
            let rows =
                Vec::<f64>::try_from(&x.get(c).to_kind(Kind::Double).flatten(0, -1)).unwrap();
            let mut q = vec![std::array::from_fn::<f64, 7, _>(|j| q0[j])];
            q.extend(
                rows.chunks(14)
                    .map(|r| std::array::from_fn::<f64, 7, _>(|j| r[j])),
            );
            let rho = scorer.robustness(&ep.record.formula_json, &ep.record.aps, &q);
            ok += usize::from(rho > 0.0);
            n += 1;
        }
    }
    (ok, n)
}

/// The share of satisfied samples an overfit model must reach on its
/// training records: 1 in 8 (12 of the 96 samples), where the untrained
/// model satisfies none. Measured on the CPU: 20 of 96 (0.21) after the
/// 2000 steps, flow loss 1.35 -> 0.10.
const MIN_SHARE: f64 = 0.125;

/// Long (2000 optimiser steps, about 19 minutes on 2 cores, more than half
/// the suite's budget on its own): run by `tools/test-long`, not by the
/// suite. Last run: passed in 1134 s with the share above.
#[test]
#[ignore = "long: 19 min on 2 cores; run by tools/test-long"]
fn overfitting_sixteen_records_learns_trajectories_that_satisfy_their_tasks() {
    let data = fixture::panda();
    let (_tmp, run) = fixture::run_dir();
    let mut cfg = fixture::tiny(Domain::Panda, ModelKind::Vtla, 2000);
    // Overfit the training split (the validation records are never seen).
    cfg.train.batch_size = 16;
    cfg.train.lr = 4e-3;
    cfg.train.lr_min = 4e-4;
    cfg.model.d_model = 64;
    cfg.model.unet_base = 32;
    let ds = Dataset::open(data).unwrap();
    let cache = EpisodeTensors::build(data, &cache_spec(&cfg), &|_, _| {}).unwrap();
    let train_rows = cache.rows_of(vtla::episode::Split::Train);
    assert!(train_rows.len() >= 8 && train_rows.len() < cache.records.len());
    let untrained = {
        let train = cache.traj.index_select(
            0,
            &Tensor::from_slice(&cache.demos_of(vtla::episode::Split::Train)),
        );
        let norm = vtla_learn::data::Normaliser::fit(&train, cfg.data.norm_scale, false);
        let g = Policy::new(cfg.clone(), norm, Device::Cpu);
        successes(&g, &cache, &ds, 8, &train_rows)
    };
    let summary = train_on(&cache, data, &run, cfg);
    let m = metrics(&run);
    let flows: Vec<f64> = m
        .iter()
        .filter_map(|v| v.get("flow_loss").and_then(|x| x.as_f64()))
        .collect();
    let first: f64 = flows[..10].iter().sum::<f64>() / 10.0;
    let last: f64 = flows[flows.len() - 10..].iter().sum::<f64>() / 10.0;
    let (g, _) = Policy::load(&summary, Device::Cpu).unwrap();
    let trained = successes(&g, &cache, &ds, 8, &train_rows);
    println!(
        "flow loss {first:.4} -> {last:.4} ({:.1}x); satisfied samples: untrained {}/{}, trained {}/{}",
        first / last,
        untrained.0,
        untrained.1,
        trained.0,
        trained.1
    );
    assert!(
        first / last >= 10.0,
        "flow loss fell only {:.2}x",
        first / last
    );
    // A meaningful share of the training tasks' samples satisfy their formula.
    let share = trained.0 as f64 / trained.1 as f64;
    assert!(
        share >= MIN_SHARE && trained.0 >= 3 * untrained.0.max(1),
        "trained {}/{} ({share:.2}) vs untrained {} satisfied samples",
        trained.0,
        trained.1,
        untrained.0
    );
}

/// Trains on an already-built cache (so a test can relabel splits); returns the run dir.
fn train_on(
    cache: &EpisodeTensors,
    data: &Path,
    run: &Path,
    cfg: vtla_learn::config::RunConfig,
) -> PathBuf {
    let o = opts(data, run, cfg, None);
    train::train_with_cache(&o, cache, &mut |_| {}).unwrap();
    run.to_owned()
}

#[test]
fn a_resumed_run_reaches_the_weights_of_an_uninterrupted_one_bitwise() {
    let data = fixture::panda();
    let cfg = fixture::tiny(Domain::Panda, ModelKind::Vtla, 12);
    let (_a, whole) = fixture::run_dir();
    let (_b, parts) = fixture::run_dir();
    train::train(&opts(data, &whole, cfg.clone(), None), &mut |_| {}).unwrap();
    let s = train::train(&opts(data, &parts, cfg.clone(), Some(5)), &mut |_| {}).unwrap();
    assert_eq!(s.step, 5);
    let s = train::train(&opts(data, &parts, cfg, None), &mut |_| {}).unwrap();
    assert_eq!(s.step, 12);
    let (w1, w2) = (weights(&whole), weights(&parts));
    assert_eq!(w1.len(), w2.len());
    for ((n1, a), (n2, b)) in w1.iter().zip(&w2) {
        assert_eq!(n1, n2);
        assert!(
            a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
            "{n1} differs after resume"
        );
    }
    // metrics.jsonl holds each step once.
    let steps: Vec<u64> = metrics(&parts)
        .iter()
        .filter(|v| v.get("flow_loss").is_some())
        .map(|v| v["step"].as_u64().unwrap())
        .collect();
    assert_eq!(steps, (1..=12).collect::<Vec<_>>());
}

#[test]
fn checkpoints_round_trip_in_rust_and_open_in_pytorch() {
    let data = fixture::panda();
    let (_t, run) = fixture::run_dir();
    let cfg = fixture::tiny(Domain::Panda, ModelKind::Fusion, 3);
    let s = train::train(&opts(data, &run, cfg.clone(), None), &mut |_| {}).unwrap();
    let cache = EpisodeTensors::build(data, &cache_spec(&cfg), &|_, _| {}).unwrap();
    let ego = cache.ego.get(0);
    let (g1, _) = Policy::load(&run, Device::Cpu).unwrap();
    let (g2, ck) = Policy::load(&s.checkpoint, Device::Cpu).unwrap();
    assert_eq!(ck.config, cfg);
    let a = g1.sample(&cache, 0, &ego, 4, 7, 5);
    let b = g2.sample(&cache, 0, &ego, 4, 7, 5);
    assert_eq!(a.size(), vec![4, 64, 14]);
    assert!(a.equal(&b));
    // Nested prefixes: the first 2 of 4 candidates equal a request for 2 (same batch size).
    let c = g1.sample(&cache, 0, &ego, 2, 7, 5);
    assert!(c.equal(&a.narrow(0, 0, 2)));

    // PyTorch reads the file and its config header.
    let py = workspace().join(".libtorch/venv/bin/python");
    assert!(
        py.exists(),
        "{} missing: run tools/install-libtorch",
        py.display()
    );
    let script = r#"
import json, sys
from safetensors import safe_open
from safetensors.torch import load_file
path = sys.argv[1]
t = load_file(path)
with safe_open(path, "pt") as f:
    meta = f.metadata()
cfg = json.loads(meta["config"])
w = t["model.unet.final_conv.weight"]
print(json.dumps({"kind": cfg["model"]["kind"], "step": int(meta["step"]), "shape": list(w.shape),
                  "sum": float(w.double().sum()), "n": len(t)}))
"#;
    let out = Command::new(py)
        .arg("-c")
        .arg(script)
        .arg(&s.checkpoint)
        .output()
        .unwrap();
    let v = stdout_json(out);
    assert_eq!(v["kind"], "fusion");
    assert_eq!(v["step"], 3);
    let w = &g1.vars()["unet.final_conv.weight"];
    assert_eq!(v["shape"], serde_json::json!(w.size()));
    let sum = w.to_kind(Kind::Double).sum(None).double_value(&[]);
    assert!((v["sum"].as_f64().unwrap() - sum).abs() < 1e-9);
    assert_eq!(
        v["n"].as_u64().unwrap() as usize,
        ck.model.len() + 2 * ck.adam.len() + 1
    );
}

/// The JSON a successful command printed on stdout.
fn stdout_json(out: std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_owned()
}

fn vtla_train() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vtla-train"))
}

/// `vtla-train --data DATA --out RUN --preset small --device cpu --config CFG EXTRA..`.
fn train_cli(data: &Path, run: &Path, cfg: &Path, extra: &[&str]) -> std::process::Output {
    vtla_train()
        .arg("--data")
        .arg(data)
        .arg("--out")
        .arg(run)
        .args(["--preset", "small", "--device", "cpu", "--config"])
        .arg(cfg)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn the_command_line_trains_samples_and_refuses_a_foreign_run() {
    let data = fixture::antmaze();
    let (tmp, run) = fixture::run_dir();
    let cfg = tmp.path().join("tiny.toml");
    std::fs::write(
        &cfg,
        "[model]\nd_model = 32\ngcn_width = 32\nd_obj = 8\ngrid = 4\ncnn_channels = [8]\ncnn_strides = [2]\nunet_base = 16\nunet_mults = [1, 2]\n\
         [train]\nbatch_size = 4\nsample_steps = 4\nthreads = 2\n[[train.stages]]\nname = \"main\"\nsteps = 3\ngrounding_weight = 0.002\ncondition_time_only = false\n",
    )
    .unwrap();
    let ok = train_cli(data, &run, &cfg, &[]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let resolved = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(
        resolved.contains("dataset_id")
            && resolved.contains("git_revision")
            && resolved.contains("domain = \"antmaze\"")
    );
    // Same command again: resumes, nothing left to do.
    let again = train_cli(data, &run, &cfg, &[]);
    assert!(again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("3 of 3 steps"));
    // Another config into the same run: refused, naming the run.
    let other = train_cli(data, &run, &cfg, &["--seed", "9"]);
    assert!(!other.status.success());
    let err = String::from_utf8_lossy(&other.stderr);
    assert!(
        err.contains("another config") && err.contains("seed = 9"),
        "{err}"
    );
    // Sampling writes K candidates of [x, y, 8 actions] over 512 steps.
    let ds = Dataset::open(data).unwrap();
    let record = ds.entries()[0].record.to_string();
    let out = vtla_train()
        .args([
            "sample",
            "--run",
            run.to_str().unwrap(),
            "--data",
            data.to_str().unwrap(),
            "--record",
            &record,
        ])
        .args(["--k", "3", "--device", "cpu"])
        .output()
        .unwrap();
    let v = stdout_json(out);
    let c = v["candidates"].as_array().unwrap();
    assert_eq!(c.len(), 3);
    assert_eq!(c[0].as_array().unwrap().len(), 512);
    assert_eq!(c[0][0].as_array().unwrap().len(), 10);
    // A non-finite loss stops the run and names the step.
    let (_t2, run2) = fixture::run_dir();
    let hot = tmp.path().join("hot.toml");
    std::fs::write(
        &hot,
        std::fs::read_to_string(&cfg).unwrap().replace(
            "[train]\n",
            "[train]\nlr = 1e30\nlr_min = 1e30\ngrad_clip = 0.0\n",
        ),
    )
    .unwrap();
    let nan = train_cli(data, &run2, &hot, &[]);
    assert!(!nan.status.success());
    let err = String::from_utf8_lossy(&nan.stderr);
    assert!(err.contains("non-finite loss at step"), "{err}");
    // A bad value is refused with its key and range.
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, "[train]\nlr = nan\n").unwrap();
    let out = vtla_train()
        .args([
            "--data",
            data.to_str().unwrap(),
            "--out",
            tmp.path().join("r3").to_str().unwrap(),
            "--config",
            bad.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("train.lr = NaN"));
    assert!(!tmp.path().join("r3").exists());
    // --help describes the binary.
    let help = vtla_train().arg("--help").output().unwrap();
    assert!(String::from_utf8_lossy(&help.stdout).contains("Train Vision-TL-Action models"));
    let _ = Tensor::zeros([1], (Kind::Float, Device::Cpu));
}

/// The controls parameterisation (`data.plan = "controls"`): a tiny run
/// trains on the 7 control channels and its samples come back as the
/// dataset's `[q_{t+1}, u_t]` rows with `|u| <= 1` and `q` integrating `u`
/// from the task's `q_0` (checked here in f64 from the f32 rows); the
/// config refuses controls without `model.traj_dim = 7`.
#[test]
fn a_controls_model_trains_and_samples_bounded_integrated_motions() {
    use vtla_learn::config::Plan;
    let data = fixture::panda();
    let (_t, run) = fixture::run_dir();
    let mut cfg = fixture::tiny(Domain::Panda, ModelKind::Fusion, 6);
    cfg.data.plan = Plan::Controls;
    assert!(cfg.validate("test").is_err(), "traj_dim 14 with controls");
    cfg.model.traj_dim = 7;
    cfg.validate("test").unwrap();
    let s = train::train(&opts(data, &run, cfg.clone(), None), &mut |_| {}).unwrap();
    assert!(s.last_flow_loss.is_finite());
    let cache = EpisodeTensors::build(data, &cache_spec(&cfg), &|_, _| {}).unwrap();
    let ego = cache.ego.get(0);
    let (g, _) = Policy::load(&run, Device::Cpu).unwrap();
    assert_eq!(g.model.shape(), (64, 7));
    let x = g.sample(&cache, 0, &ego, 8, 7, 5);
    assert_eq!(x.size(), vec![8, 64, 14]);
    let q0: Vec<f64> = Vec::<f32>::try_from(&ego)
        .unwrap()
        .iter()
        .map(|&v| v as f64)
        .collect();
    let rows: Vec<f64> = Vec::<f32>::try_from(&x.flatten(0, -1))
        .unwrap()
        .iter()
        .map(|&v| v as f64)
        .collect();
    for cand in rows.chunks(64 * 14) {
        let mut last: Vec<f64> = q0[..7].to_vec();
        for r in cand.chunks(14) {
            for j in 0..7 {
                assert!(r[7 + j].abs() <= 1.0, "u = {}", r[7 + j]);
                let e = r[j] - last[j] - r[7 + j] * 0.05;
                assert!(e.abs() <= 1e-6, "q/u mismatch {e}");
            }
            last = r[..7].to_vec();
        }
    }
}
