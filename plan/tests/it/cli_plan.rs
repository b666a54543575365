//! `vtla-plan` end to end with tiny trained runs: both shipped example
//! scenes plan; `plan.mcap` reads back with the project's reader (and the
//! output directory with `tools/read_episodes.py --check`); the same
//! command gives the same bytes; no passing candidate exits 1; every bad
//! scene file exits 2 with its message and leaves the output directory
//! uncreated; `vtla-plan scene` writes a record as a scene file that checks.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use tch::Device;
use vtla::episode::format::GraphMsg;
use vtla::episode::{Dataset, Domain};
use vtla::stl::TaskGraph;
use vtla_learn::config::ModelKind;
use vtla_learn::train::{self, TrainOptions};

use crate::fixture;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn plan_cmd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vtla-plan"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run vtla-plan")
}

fn trained(domain: Domain) -> PathBuf {
    static PANDA: OnceLock<tempfile::TempDir> = OnceLock::new();
    static ANT: OnceLock<tempfile::TempDir> = OnceLock::new();
    let (cell, data) = match domain {
        Domain::Panda => (&PANDA, fixture::panda()),
        Domain::Antmaze => (&ANT, fixture::antmaze()),
    };
    cell.get_or_init(|| {
        let tmp = tempfile::tempdir().unwrap();
        let o = TrainOptions {
            data: data.to_owned(),
            out: tmp.path().join("run"),
            config: fixture::tiny(domain, ModelKind::Vtla, 20),
            device: Device::Cpu,
            stop_after: None,
        };
        train::train(&o, &mut |_| {}).unwrap();
        tmp
    })
    .path()
    .join("run")
}

fn scene(domain: Domain) -> String {
    root()
        .join("assets/scenes")
        .join(format!("{}.toml", domain.name()))
        .to_string_lossy()
        .into_owned()
}

/// A task the untrained-to-tiny model satisfies: stay clear of a region far
/// from the start (so a formula-satisfying candidate exists to keep).
fn easy_task(domain: Domain) -> &'static str {
    match domain {
        Domain::Panda => "G[0,64] !obs_O5",
        Domain::Antmaze => "G[0,511] !O2",
    }
}

fn run_plan(domain: Domain, out: &Path, extra: &[&str]) -> Output {
    let run = trained(domain);
    let sc = scene(domain);
    let mut args = vec![
        "--run",
        run.to_str().unwrap(),
        "--scene",
        &sc,
        "--out",
        out.to_str().unwrap(),
        "--device",
        "cpu",
        "--k",
        "8",
        "--seed",
        "3",
    ];
    args.extend_from_slice(extra);
    plan_cmd(&args)
}

fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn plans_on_both_example_scenes_and_reads_back() {
    for domain in [Domain::Panda, Domain::Antmaze] {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("plan");
        let o = run_plan(
            domain,
            &out,
            &["--task", easy_task(domain), "--fallback", "--top", "2"],
        );
        assert_eq!(o.status.code(), Some(0), "{domain:?}: {}", text(&o));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout.contains("| candidates | formula-satisfying | executable | best robustness |"),
            "{stdout}"
        );
        let plan: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
        assert_eq!(plan["candidates"], 8);
        let plans = plan["plans"].as_array().unwrap();
        assert!(!plans.is_empty() && plans.len() <= 2);
        // The directory is a one-record dataset in the dataset's format.
        let ds = Dataset::open(&out).unwrap();
        let ep = ds.get(0).unwrap();
        assert_eq!(ep.record.family, "user");
        assert_eq!(ep.demos.len(), plans.len());
        // The stored graph is the one rebuilt from the stored formula and predicates.
        let g = TaskGraph::new(&ep.record.formula_json, &ep.record.aps).unwrap();
        assert_eq!(GraphMsg::from_graph(&g), ep.record.graph);
        let want: vtla::stl::Formula = easy_task(domain).parse().unwrap();
        assert_eq!(ep.record.formula_json, want);
        // Each demonstration is the plan as the robot runs it: Panda the
        // executable joint path, AntMaze the executed rollout (its
        // robustness is the executed torso path's).
        for (d, p) in ep.demos.iter().zip(plans) {
            let rho = match domain {
                Domain::Panda => &p["robustness"],
                Domain::Antmaze => &p["executed"]["robustness"],
            };
            assert_eq!(d.robustness, rho.as_f64().unwrap());
            if p["verified"].as_bool().unwrap() {
                assert!(d.robustness > 0.0);
            }
        }
        // Best first.
        let rhos: Vec<f64> = plans
            .iter()
            .map(|p| p["robustness"].as_f64().unwrap())
            .collect();
        let verified: Vec<bool> = plans
            .iter()
            .map(|p| p["verified"].as_bool().unwrap())
            .collect();
        for w in 0..rhos.len().saturating_sub(1) {
            assert!(verified[w] >= verified[w + 1]);
            if verified[w] == verified[w + 1] {
                assert!(rhos[w] >= rhos[w + 1], "{rhos:?}");
            }
        }
        if domain == Domain::Panda {
            // Executable by construction (the default projection), checked
            // here from plan.json alone: the start, q_{t+1} = q_t + u_t dt
            // (dt 0.05 s) and |u| <= 1 rad/s.
            let ego: Vec<f64> = plan["ego"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            for p in plans {
                let q = p["trajectory"].as_array().unwrap();
                let u = p["controls"].as_array().unwrap();
                assert_eq!((q.len(), u.len()), (65, 64));
                let at = |v: &serde_json::Value, j: usize| v[j].as_f64().unwrap();
                for (j, &start) in ego.iter().take(7).enumerate() {
                    assert!((at(&q[0], j) - start).abs() <= 1e-6);
                    for t in 0..64 {
                        let (q0, q1, ut) = (at(&q[t], j), at(&q[t + 1], j), at(&u[t], j));
                        assert!((q1 - (q0 + ut * 0.05)).abs() <= 1e-6, "t {t} joint {j}");
                        assert!(ut.abs() <= 1.0 + 1e-9, "t {t} joint {j}: u {ut}");
                    }
                }
            }
        } else {
            // The executed rollout is the plan: 512 actions, the torso path.
            for p in plans {
                assert_eq!(p["executed"]["xy"].as_array().unwrap().len(), 512);
                assert_eq!(p["controls"].as_array().unwrap().len(), 512);
            }
        }
        // The per-step robustness of demo 0 starts at its robustness.
        assert!((ep.robustness[0] - ep.demos[0].robustness).abs() < 1e-9);
        assert!(out.join("plan.timing.json").exists());
        python_check(&out);
    }
}

/// `tools/read_episodes.py --check DIR` when python3 and its packages are
/// there (the datagen tests install them and fail under CI=true without).
fn python_check(dir: &Path) {
    let py = std::env::var("VTLA_PYTHON").unwrap_or_else(|_| "python3".to_owned());
    let probe = Command::new(&py)
        .args(["-c", "import mcap, mcap_protobuf, numpy"])
        .output();
    if !probe.is_ok_and(|o| o.status.success()) {
        let ci = std::env::var("CI").is_ok_and(|v| v == "true" || v == "1");
        assert!(
            !ci,
            "CI=true but python3 with mcap, mcap-protobuf-support, numpy is missing"
        );
        eprintln!("skipping read_episodes.py --check: python3 packages missing");
        return;
    }
    let o = Command::new(&py)
        .arg("tools/read_episodes.py")
        .arg("--check")
        .arg(dir)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn same_command_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for out in [&a, &b] {
        let o = run_plan(
            Domain::Panda,
            out,
            &["--task", easy_task(Domain::Panda), "--fallback"],
        );
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    }
    for f in ["plan.json", "plan.mcap", "index.json"] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
    // A second plan into the same directory is refused, nothing replaced.
    let o = run_plan(
        Domain::Panda,
        &a,
        &["--task", easy_task(Domain::Panda), "--fallback"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("already holds"), "{}", text(&o));
}

#[test]
fn no_passing_candidate_exits_1_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("plan");
    // A contradiction: no trajectory satisfies it.
    let o = run_plan(
        Domain::Panda,
        &out,
        &["--task", "G[0,64] obs_O5 & G[0,64] !obs_O5", "--fallback"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no candidate passed") && err.contains("formula_not_satisfied 8"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn every_bad_scene_file_exits_2_and_writes_nothing() {
    let dir = root().join("tests/data/scenes");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("bad-"))
        .collect();
    files.sort();
    let tmp = tempfile::tempdir().unwrap();
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let body = std::fs::read_to_string(f).unwrap();
        let domain = if body.contains("domain = \"antmaze\"") {
            Domain::Antmaze
        } else {
            Domain::Panda
        };
        let out = tmp.path().join(&name);
        let run = trained(domain);
        let o = plan_cmd(&[
            "--run",
            run.to_str().unwrap(),
            "--scene",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--device",
            "cpu",
            "--k",
            "2",
        ]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&name), "{name}: {err}");
        for want in body.lines().filter_map(|l| l.strip_prefix("# expect: ")) {
            assert!(err.contains(want), "{name}: lacks {want:?}: {err}");
        }
        assert!(!out.exists(), "{name}: the output directory was created");
    }
    // A scene of the other domain than the run's.
    let out = tmp.path().join("other-domain");
    let run = trained(Domain::Antmaze);
    let o = plan_cmd(&[
        "--run",
        run.to_str().unwrap(),
        "--scene",
        &scene(Domain::Panda),
        "--out",
        out.to_str().unwrap(),
        "--device",
        "cpu",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("was trained on antmaze, the scene is panda"),
        "{}",
        text(&o)
    );
    assert!(!out.exists());
}

#[test]
fn scene_export_of_a_record_checks() {
    let tmp = tempfile::tempdir().unwrap();
    for (domain, data) in [
        (Domain::Panda, fixture::panda()),
        (Domain::Antmaze, fixture::antmaze()),
    ] {
        let ds = Dataset::open(data).unwrap();
        let record = ds.entries()[0].record.to_string();
        let out = tmp.path().join(format!("{}.toml", domain.name()));
        let export = || {
            plan_cmd(&[
                "scene",
                "--data",
                data.to_str().unwrap(),
                "--record",
                &record,
                "--out",
                out.to_str().unwrap(),
            ])
        };
        let o = export();
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        let o = plan_cmd(&["check", "--scene", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stdout).starts_with("ok: "),
            "{}",
            text(&o)
        );
        // Never overwritten.
        let o = export();
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    }
}

/// The binary keeps libtorch's CUDA backend in its dynamic section when the
/// wheel has one (`learn/build.rs`, this crate's build script too), so
/// `--device cuda` finds the GPU.
#[test]
fn the_binary_links_the_cuda_backend_when_the_wheel_has_it() {
    let bytes = std::fs::read(env!("CARGO_BIN_EXE_vtla-plan")).unwrap();
    let elf = goblin::elf::Elf::parse(&bytes).unwrap();
    let libs: Vec<&str> = elf.libraries.to_vec();
    assert!(libs.contains(&"libtorch_cpu.so"), "{libs:?}");
    let lib = std::env::var_os("LIBTORCH")
        .map(PathBuf::from)
        .or_else(|| option_env!("LIBTORCH").map(PathBuf::from))
        .expect("LIBTORCH is set by .cargo/config.toml")
        .join("lib");
    if lib.join("libtorch_cuda.so").exists() {
        assert!(libs.contains(&"libtorch_cuda.so"), "{libs:?}");
    }
}
