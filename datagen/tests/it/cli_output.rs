//! What a user reads from `datagen` when its stderr is a file or a pipe:
//! no colour codes, a progress line, no Mesa `XDG_RUNTIME_DIR` error when the
//! variable is unset, each OS error once.

use std::process::Command;

fn datagen() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_datagen"));
    c.env_remove("XDG_RUNTIME_DIR")
        .env_remove("RUST_LOG")
        .env_remove("NO_COLOR");
    c
}

#[test]
fn regress_piped_run_logs_progress_without_colour_or_mesa_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("fast.toml");
    std::fs::write(&cfg, "[panda.solver]\niterations = 60\nrestarts = 0\n").unwrap();
    let out = dir.path().join("ds");
    let run = datagen()
        .args(["--domain", "panda", "--records", "2", "--resolution", "32"])
        .args(["--jobs", "1", "--config", cfg.to_str().unwrap()])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(
        !stderr.contains('\u{1b}'),
        "colour codes in piped output:\n{stderr}"
    );
    assert!(!stderr.contains("XDG_RUNTIME_DIR"), "{stderr}");
    assert!(
        stderr
            .lines()
            .any(|l| l.contains("2/2 records") && l.contains("records/s")),
        "no progress line:\n{stderr}"
    );
}

#[test]
fn regress_os_error_printed_once() {
    let dir = tempfile::tempdir().unwrap();
    // `--out` names an existing file: creating the directory fails with EEXIST.
    let out = dir.path().join("taken");
    std::fs::write(&out, b"").unwrap();
    let run = datagen()
        .args(["--domain", "antmaze", "--records", "1"])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    let os = std::io::Error::from_raw_os_error(17).to_string();
    assert_eq!(stderr.matches(&os).count(), 1, "{stderr}");
    assert!(stderr.contains("taken"), "{stderr}");
}
