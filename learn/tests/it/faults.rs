//! The learning side under faults: a loss that turns non-finite, a
//! checkpoint cut short, two trainers on one run, truncated or foreign
//! safetensors given to `vtla-eval`.

use std::path::Path;
use std::process::{Command, Stdio};

use tch::Device;
use vtla::episode::Domain;
use vtla_learn::Policy;
use vtla_learn::config::ModelKind;
use vtla_learn::train::{self, checkpoint};

use crate::fixture;
use crate::fixture::train_opts as opts;

fn weights(run: &Path) -> Vec<(String, Vec<u32>)> {
    let (g, _) = Policy::load(run, Device::Cpu).unwrap();
    g.vars()
        .into_iter()
        .map(|(k, v)| {
            let f = Vec::<f32>::try_from(&v.flatten(0, -1)).unwrap();
            (k, f.iter().map(|x| x.to_bits()).collect())
        })
        .collect()
}

const TINY: &str = "[model]\nd_model = 32\ngcn_width = 32\ngcn_layers = 2\nd_obj = 8\ngrid = 4\n\
    cnn_channels = [8]\ncnn_strides = [2]\nunet_base = 16\nunet_mults = [1, 2]\n\
    [train]\nbatch_size = 4\nthreads = 2\ncheckpoint_every = 1\n";

fn stages(steps: u64) -> String {
    format!(
        "[[train.stages]]\nname = \"main\"\nsteps = {steps}\ngrounding_weight = 0.0\ncondition_time_only = false\n"
    )
}

fn train_cmd(data: &Path, run: &Path, cfg: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vtla-train"));
    c.arg("--data")
        .arg(data)
        .arg("--out")
        .arg(run)
        .args(["--preset", "small", "--device", "cpu", "--config"])
        .arg(cfg);
    c
}

#[test]
fn a_non_finite_loss_stops_with_the_step_and_the_last_good_checkpoint() {
    let data = fixture::panda();
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("hot.toml");
    let hot = TINY.replace("[train]\n", "[train]\nlr = 1e30\nlr_min = 1e30\n");
    std::fs::write(&cfg, format!("{hot}{}", stages(20))).unwrap();
    let run = tmp.path().join("run");
    let o = train_cmd(data, &run, &cfg).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let line = err.lines().find(|l| l.starts_with("error: ")).unwrap();
    assert!(
        line.contains("the run stopped; last good checkpoint: "),
        "{line}"
    );
    // The step it names: the first whose loss (or weights) went non-finite,
    // long before the 20 planned.
    assert!(line.contains("non-finite"), "{line}");
    let named = line.rsplit("last good checkpoint: ").next().unwrap();
    // Every checkpoint on disk has finite weights, and the named one is the last.
    let on_disk = checkpoint::all(&run.join("checkpoints"));
    match on_disk.first() {
        Some((_, latest)) => {
            assert_eq!(named, latest.display().to_string());
            for (_, p) in &on_disk {
                let ck = checkpoint::load(p).unwrap();
                for (n, t) in &ck.model {
                    assert_eq!(
                        t.isfinite().all().int64_value(&[]),
                        1,
                        "{n} in {}",
                        p.display()
                    );
                }
            }
        }
        None => assert!(named.starts_with("none"), "{line}"),
    }
    // metrics.jsonl has no NaN line.
    let metrics = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap_or_default();
    assert!(
        !metrics.contains("NaN") && !metrics.contains("null,"),
        "{metrics}"
    );
}

#[test]
fn a_truncated_checkpoint_is_detected_and_the_run_resumes_from_the_one_before() {
    let data = fixture::panda();
    let mut cfg = fixture::tiny(Domain::Panda, ModelKind::Vtla, 4);
    cfg.train.checkpoint_every = 1;
    let (_a, whole) = fixture::run_dir();
    let (_b, parts) = fixture::run_dir();
    train::train(&opts(data, &whole, cfg.clone(), None), &mut |_| {}).unwrap();
    let s = train::train(&opts(data, &parts, cfg.clone(), Some(3)), &mut |_| {}).unwrap();
    assert_eq!(s.step, 3);
    // A kill during the write of step 3 on a filesystem without atomic rename.
    let ck3 = parts.join("checkpoints").join(checkpoint::file_name(3));
    let bytes = std::fs::read(&ck3).unwrap();
    std::fs::write(&ck3, &bytes[..bytes.len() / 2]).unwrap();
    let e = checkpoint::load(&ck3).unwrap_err().to_string();
    assert!(
        e.contains(&ck3.display().to_string()) && e.contains("truncated"),
        "{e}"
    );
    let s = train::train(&opts(data, &parts, cfg, None), &mut |_| {}).unwrap();
    assert_eq!(s.step, 4);
    // Resumed from step 2: the same weights as the uninterrupted run, bitwise.
    assert_eq!(weights(&whole), weights(&parts));
    let lines = std::fs::read_to_string(parts.join("metrics.jsonl")).unwrap();
    let steps: Vec<u64> = lines
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v.get("flow_loss").is_some())
        .map(|v| v["step"].as_u64().unwrap())
        .collect();
    assert_eq!(steps, [1, 2, 3, 4]);
}

#[test]
fn a_second_trainer_on_one_run_is_refused() {
    let data = fixture::panda();
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("long.toml");
    std::fs::write(&cfg, format!("{TINY}{}", stages(100_000))).unwrap();
    let run = tmp.path().join("run");
    let mut first = train_cmd(data, &run, &cfg)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the first trainer is training (a step written).
    let metrics = run.join("metrics.jsonl");
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&metrics).map_or(true, |s| s.is_empty()) {
        assert!(
            t0.elapsed().as_secs() < 120,
            "the first trainer never started"
        );
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let second = train_cmd(data, &run, &cfg).output().unwrap();
    let _ = first.kill();
    let _ = first.wait();
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(!second.status.success(), "{err}");
    assert!(err.contains("another trainer is using this run"), "{err}");
    assert!(
        err.contains(&run.join("lock").display().to_string()),
        "{err}"
    );
    // The lock dies with its holder: a third trainer may resume.
    let third = train_cmd(data, &run, &cfg)
        .arg("--stop-after")
        .arg("1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&third.stderr);
    assert!(!err.contains("another trainer"), "{err}");
}

#[test]
fn vtla_eval_names_a_truncated_or_foreign_checkpoint() {
    let data = fixture::panda();
    let cfg = fixture::tiny(Domain::Panda, ModelKind::Vtla, 1);
    let (tmp, run) = fixture::run_dir();
    let s = train::train(&opts(data, &run, cfg, None), &mut |_| {}).unwrap();
    let bytes = std::fs::read(&s.checkpoint).unwrap();
    let cut = tmp.path().join("cut.safetensors");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    // A valid safetensors file written by another program.
    let foreign = tmp.path().join("foreign.safetensors");
    let data_bytes = vec![0u8; 16];
    let view = safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![4], &data_bytes)
        .unwrap();
    let st = safetensors::serialize([("w".to_owned(), view)], None).unwrap();
    std::fs::write(&foreign, st).unwrap();
    for (file, what) in [(&cut, "truncated"), (&foreign, "not a vtla checkpoint")] {
        let o = Command::new(env!("CARGO_BIN_EXE_vtla-eval"))
            .args(["success", "--device", "cpu", "--tasks", "holdout", "--run"])
            .arg(file)
            .arg("--data")
            .arg(data)
            .arg("--out")
            .arg(tmp.path().join("eval"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(&file.display().to_string()), "{err}");
        assert!(err.contains(what), "{err}");
    }
}
