//! The Python side of the episode format, on small generated datasets:
//! `tools/read_episodes.py --check` (PyPI `mcap` + `mcap-protobuf-support`)
//! validates every CRC, decodes every message and finds every array in its
//! documented shape, and names the file, byte offset and problem of any
//! damage; `tools/rescore_episodes.py` re-scores every demonstration from
//! `docs/episode-format.md` alone (numpy). Installs the pip packages when
//! missing; fails, not skips, when CI=true and python3/pip are unavailable.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// python3 with mcap, mcap_protobuf, numpy and PIL importable, installing them if
/// needed. `VTLA_PYTHON` names the interpreter (`tools/test` points it at a
/// virtual environment it prepares); otherwise `python3`.
fn python() -> Option<String> {
    let py = std::env::var("VTLA_PYTHON").unwrap_or_else(|_| "python3".to_owned());
    let probe = || {
        Command::new(&py)
            .args(["-c", "import mcap, mcap_protobuf, numpy, PIL"])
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
            "Pillow",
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

/// Generates a dataset with `args` into a fresh temporary directory.
fn make(args: &[&str]) -> (tempfile::TempDir, PathBuf) {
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
    (dir, out)
}

/// Runs `tools/<script> args...` with `py`.
fn tool(py: &str, script: &str, args: &[&str]) -> std::process::Output {
    Command::new(py)
        .arg(format!("tools/{script}"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

/// `--check` and the spec-only re-scoring both pass on a fresh dataset.
fn check(args: &[&str]) {
    let Some(py) = python() else { return };
    let (_dir, out) = make(args);
    let out = out.to_str().unwrap();
    let run = tool(&py, "read_episodes.py", &["--check", out]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "read_episodes.py --check failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.starts_with("ok: "), "{stdout}");
    // Every demonstration re-scored from docs/episode-format.md alone (numpy)
    // matches the stored robustness to 1e-9, at t = 0 and at every step.
    let run = tool(&py, "rescore_episodes.py", &[out, "--tol", "1e-9"]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "rescore_episodes.py failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.starts_with("ok: "), "{stdout}");
}

fn fast_panda_config() -> tempfile::NamedTempFile {
    let cfg = tempfile::NamedTempFile::new().unwrap();
    std::fs::write(
        cfg.path(),
        "[panda.solver]\niterations = 100\nrestarts = 0\n",
    )
    .unwrap();
    cfg
}

#[test]
fn python_reader_checks_a_panda_dataset() {
    let cfg = fast_panda_config();
    check(&[
        "--domain",
        "panda",
        "--records",
        "3",
        "--resolution",
        "64",
        "--palette",
        "both",
        "--demos-per-record",
        "2",
        "--config",
        cfg.path().to_str().unwrap(),
    ]);
}

#[test]
fn python_reader_checks_an_antmaze_dataset() {
    check(&["--domain", "antmaze", "--records", "2"]);
}

/// A format-2 dataset (`tests/data/episodes-v2/panda`, written by the
/// version-2 writer) still checks and re-scores: the graph rows stored as
/// arrays of arrays, the old robustness stand-in.
#[test]
fn python_reader_checks_version_2_datasets() {
    let Some(py) = python() else { return };
    for domain in ["panda"] {
        let dir = root().join("tests/data/episodes-v2").join(domain);
        let dir = dir.to_str().unwrap();
        for (script, args) in [
            ("read_episodes.py", vec!["--check", dir]),
            ("rescore_episodes.py", vec![dir, "--tol", "1e-9"]),
        ] {
            let run = tool(&py, script, &args);
            let stdout = String::from_utf8_lossy(&run.stdout);
            assert!(
                run.status.success() && stdout.starts_with("ok: "),
                "{script} {domain}:\n{stdout}\n{}",
                String::from_utf8_lossy(&run.stderr)
            );
        }
    }
}

/// A byte changed anywhere in an episode file (or the file cut short) is
/// either reported by `--check` as `FILE: byte N: what` (exit 1, no
/// traceback) or leaves every decoded value unchanged.
#[test]
fn regress_check_names_every_corruption() {
    let Some(py) = python() else { return };
    let cfg = fast_panda_config();
    let (_dir, out) = make(&[
        "--domain",
        "panda",
        "--records",
        "2",
        "--resolution",
        "32",
        "--config",
        cfg.path().to_str().unwrap(),
    ]);
    let out_s = out.to_str().unwrap();
    let mcap = out.join("episodes-00000.mcap");
    let clean = std::fs::read(&mcap).unwrap();
    let digest = |what: &str| {
        let d = tool(&py, "read_episodes.py", &["--digest", out_s]);
        assert!(d.status.success(), "{what}: --digest failed");
        String::from_utf8_lossy(&d.stdout).trim().to_owned()
    };
    let reference = digest("clean file");
    let n = clean.len();
    // Offsets spread over the whole file, and densely over the summary,
    // footer and end magic.
    let mut damage: Vec<(String, Vec<u8>)> = Vec::new();
    let mut offsets: Vec<usize> = (0..40).map(|k| k * (n - 1) / 39).collect();
    offsets.extend((1..=24).map(|k| n - 3 * k));
    offsets.sort_unstable();
    offsets.dedup();
    for &at in &offsets {
        let mut bytes = clean.clone();
        bytes[at] ^= if at % 2 == 0 { 0xff } else { 0x01 };
        damage.push((format!("byte {at} changed"), bytes));
    }
    for cut in [n / 3, n - 20, n - 1] {
        damage.push((format!("cut to {cut} bytes"), clean[..cut].to_vec()));
    }
    let name = mcap.to_string_lossy().into_owned();
    let mut named = 0;
    for (what, bytes) in &damage {
        std::fs::write(&mcap, bytes).unwrap();
        let run = tool(&py, "read_episodes.py", &["--check", out_s]);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!stderr.contains("Traceback"), "{what}: traceback\n{stderr}");
        if run.status.success() {
            assert_eq!(
                digest(what),
                reference,
                "{what}: --check said ok but values changed"
            );
            continue;
        }
        assert_eq!(run.status.code(), Some(1), "{what}: {stderr}");
        let line = stderr.lines().next().unwrap_or_default();
        let offset: Option<usize> = line
            .strip_prefix(&format!("{name}: byte "))
            .and_then(|r| r.split(':').next())
            .and_then(|o| o.parse().ok());
        assert!(
            offset.is_some_and(|o| o <= n) && line.len() > name.len() + 12,
            "{what}: the report does not name file, offset and reason:\n{stderr}"
        );
        named += 1;
    }
    std::fs::write(&mcap, &clean).unwrap();
    assert_eq!(digest("restored file"), reference);
    // CRCs cover every byte of the file, so every change is detected.
    assert_eq!(named, damage.len(), "some damage went unreported");
}

/// `pip install ./tools` (what the README says) installs `read_episodes` as
/// a module that imports from anywhere, and its `image()` decodes a stored
/// view with Pillow, which `tools/pyproject.toml` lists.
#[test]
fn regress_reader_installs_and_imports_as_documented() {
    let Some(py) = python() else { return };
    let (dir, out) = make(&["--domain", "antmaze", "--records", "1"]);
    let src = dir.path().join("src");
    std::fs::create_dir(&src).unwrap();
    for f in ["pyproject.toml", "read_episodes.py", "rescore_episodes.py"] {
        std::fs::copy(root().join("tools").join(f), src.join(f)).unwrap();
    }
    let site = dir.path().join("site");
    let pip = Command::new(&py)
        .args(["-m", "pip", "install", "--quiet", "--no-deps", "--target"])
        .args([site.as_os_str(), src.as_os_str()])
        .output()
        .unwrap();
    if !pip.status.success() {
        let err = String::from_utf8_lossy(&pip.stderr);
        assert!(!ci(), "CI=true but pip install ./tools failed: {err}");
        eprintln!("skipping: pip install ./tools failed (offline?): {err}");
        return;
    }
    let deps = std::fs::read_to_string(src.join("pyproject.toml")).unwrap();
    for d in [
        "\"mcap\"",
        "\"mcap-protobuf-support\"",
        "\"numpy\"",
        "\"Pillow\"",
    ] {
        assert!(deps.contains(d), "pyproject.toml lacks {d}");
    }
    let code = "import sys, read_episodes as r\n\
                ep = next(r.read_dataset(sys.argv[1]))\n\
                img = r.image(ep['images']['/raster/map/none'])\n\
                print(img.size, ep['demos'][0]['xy'].shape)";
    let run = Command::new(&py)
        .args(["-c", code, out.to_str().unwrap()])
        .env("PYTHONPATH", &site)
        .current_dir(dir.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert_eq!(stdout.trim(), "(64, 64) (512, 2)");
}
