//! `tools/read_episodes.py --check` (PyPI `mcap` + `mcap-protobuf-support`)
//! decodes every message of a small generated dataset and finds every array
//! in its documented shape. Installs the pip packages when missing; fails,
//! not skips, when CI=true and python3/pip are unavailable.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// python3 with mcap, mcap_protobuf and numpy importable, installing them if
/// needed. `VTLA_PYTHON` names the interpreter (`tools/test` points it at a
/// virtual environment it prepares); otherwise `python3`.
fn python() -> Option<String> {
    let py = std::env::var("VTLA_PYTHON").unwrap_or_else(|_| "python3".to_owned());
    let probe = || {
        Command::new(&py)
            .args(["-c", "import mcap, mcap_protobuf, numpy"])
            .output()
            .map(|o| o.status.success())
    };
    match probe() {
        Ok(true) => return Some(py),
        Ok(false) => {}
        Err(e) => {
            assert!(!ci(), "CI=true but python3 cannot run: {e}");
            eprintln!("skipping: python3 not available ({e})");
            return None;
        }
    }
    let install = Command::new(&py)
        .args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "mcap",
            "mcap-protobuf-support",
            "numpy",
        ])
        .status();
    match (install, probe()) {
        (Ok(s), Ok(true)) if s.success() => Some(py),
        (r, _) => {
            assert!(
                !ci(),
                "CI=true but the pip packages could not be installed: {r:?}"
            );
            eprintln!("skipping: pip install of mcap, mcap-protobuf-support failed ({r:?})");
            None
        }
    }
}

fn check(args: &[&str]) {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ds");
    let made = Command::new(env!("CARGO_BIN_EXE_datagen"))
        .args(args)
        .args([
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "2",
            "--records-per-file",
            "2",
        ])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        made.status.success(),
        "datagen failed: {}",
        String::from_utf8_lossy(&made.stderr)
    );
    let run = Command::new(&py)
        .args(["tools/read_episodes.py", "--check", out.to_str().unwrap()])
        .current_dir(root())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "read_episodes.py --check failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.starts_with("ok: "), "{stdout}");
}

#[test]
fn python_reader_checks_a_panda_dataset() {
    let cfg = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(
        cfg.path(),
        "[panda.solver]\niterations = 100\nrestarts = 0\n",
    )
    .unwrap();
    check(&[
        "--domain",
        "panda",
        "--records",
        "3",
        "--resolution",
        "64",
        "--palette",
        "both",
        "--config",
        cfg.path().to_str().unwrap(),
    ]);
}

#[test]
fn python_reader_checks_an_antmaze_dataset() {
    check(&["--domain", "antmaze", "--records", "2"]);
}
