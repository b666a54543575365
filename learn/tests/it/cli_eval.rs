//! `vtla-eval robustness` end to end: output format and error handling.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Write;
use std::process::{Command, Output};

fn eval(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vtla-eval"))
        .args(args)
        .output()
        .expect("run vtla-eval")
}

fn demo() -> String {
    format!(
        "{}/../tests/data/eval/demo-signals.json",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn temp_file(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::NamedTempFile::new().unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

fn path(f: &tempfile::NamedTempFile) -> &str {
    f.path().to_str().unwrap()
}

#[test]
fn robustness_at_zero_and_all_times() {
    let f = "(!inB U[0,3] (inA | inC))";
    let out = eval(&["robustness", "--formula", f, "--signals", &demo()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Trace 0: !inB = 2 everywhere; inA|inC = max(inA, inC) = [-1, -0.5, 0.5, 1, 0.2];
    //   window [0,3]: max over t' of min(x(t'), 2) = 1.
    // Trace 1: !inB = [2, -0.3, 2, 2, 2]; x = [-1, -1, -1, 0.25, -1];
    //   t'=3: min(0.25, min(2, -0.3, 2, 2)) = -0.3; t'=0: min(-1, 2) = -1 -> -0.3.
    // Trace 2: x = [-1, -1, -1, -1, inf], window [0,3] never sees inf -> -1.
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        r#"{"robustness":[1.0,-0.3,-1.0]}"#
    );

    let out = eval(&[
        "robustness",
        "--formula",
        "F[3,10] inC",
        "--signals",
        &demo(),
        "--all-times",
    ]);
    assert!(out.status.success());
    // Trace 2: window [t+3, 4]: t=0 -> max(-1, inf) = inf, t=1 -> inf, t>=2 -> empty -> -inf.
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(r#"["inf","inf","-inf","-inf","-inf"]"#),
        "{text}"
    );
}

#[test]
fn errors_exit_2_with_clear_messages() {
    let bad_formula = eval(&["robustness", "--formula", "F[0,5 inA", "--signals", &demo()]);
    assert_eq!(bad_formula.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad_formula.stderr);
    assert!(
        err.contains("invalid --formula") && err.contains("column 7") && err.contains('^'),
        "{err}"
    );

    let unknown = eval(&[
        "robustness",
        "--formula",
        "F[0,2] inZ",
        "--signals",
        &demo(),
    ]);
    assert_eq!(unknown.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("`inZ`"));

    let uneven = temp_file(r#"{"traces": [{"a": [1, 2, 3]}, {"a": [1, 2]}]}"#);
    let out = eval(&["robustness", "--formula", "a", "--signals", path(&uneven)]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("same number of steps"));

    let broken = temp_file("{\"traces\": [\n  {\"a\": [1, 2,]}\n]}");
    let out = eval(&["robustness", "--formula", "a", "--signals", path(&broken)]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("line 2") && err.contains(path(&broken)),
        "{err}"
    );

    let missing = eval(&[
        "robustness",
        "--formula",
        "a",
        "--signals",
        "/nonexistent/x.json",
    ]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("cannot read signals file"));
}

#[test]
fn smooth_option_prints_log_sum_exp() {
    let sig = temp_file(r#"{"traces": [{"a": [0, 0]}]}"#);
    let out = eval(&[
        "robustness",
        "--formula",
        "F[0,1] a",
        "--signals",
        path(&sig),
        "--smooth",
        "10",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rho = v["robustness"][0].as_f64().unwrap();
    assert!((rho - 2f64.ln() / 10.0).abs() < 1e-12);
}
