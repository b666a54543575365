//! The `vtla` binary (core crate, no libtorch): `vtla robustness` on
//! `tests/data/eval/demo-signals.json`, values derived by hand, and its
//! errors (exit status 2, the chain printed once).

use std::process::{Command, Output};

fn vtla(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vtla"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run vtla")
}

const DEMO: &str = "tests/data/eval/demo-signals.json";

/// `(formula, extra flags, stdout)`. The demo traces (inB = -2 except
/// trace 1 at t = 1: 0.3; inC = -1 except trace 1 at t = 3: 0.25 and
/// trace 2 at t = 4: +inf; inA of trace 0 = [-1, -0.5, 0.5, 1, 0.2], else -1):
/// - `!inB U[0,3] (inA | inC)`: trace 0 reaches max(inA, inC) = 1 at t' = 3
///   with !inB = 2 throughout -> 1; trace 1 best at t' = 3:
///   min(0.25, !inB(1) = -0.3) -> -0.3; trace 2 never sees the inf -> -1;
/// - `G[0,4] !inB`: 2, -0.3, 2 (the only positive inB is trace 1's 0.3);
/// - `F[3,10] inC` at every step of trace 2: windows [t+3, 4] hold the inf
///   for t <= 1 and are empty (-inf) after.
const CASES: &[(&str, &[&str], &str)] = &[
    (
        "(!inB U[0,3] (inA | inC))",
        &[],
        r#"{"robustness":[1.0,-0.3,-1.0]}"#,
    ),
    ("G[0,4] !inB", &[], r#"{"robustness":[2.0,-0.3,2.0]}"#),
    (
        "F[3,10] inC",
        &["--all-times"],
        r#"{"robustness":[[-1.0,-1.0,"-inf","-inf","-inf"],[0.25,-1.0,"-inf","-inf","-inf"],["inf","inf","-inf","-inf","-inf"]]}"#,
    ),
];

#[test]
fn vtla_robustness_prints_hand_derived_values() {
    for (formula, extra, expected) in CASES {
        let mut args = vec!["robustness", "--formula", formula, "--signals", DEMO];
        args.extend_from_slice(extra);
        let out = vtla(&args);
        assert!(
            out.status.success(),
            "{formula}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            String::from_utf8_lossy(&out.stdout).trim(),
            *expected,
            "{formula}"
        );
    }
}

/// `--smooth TAU` on trace 2 of `G[0,4] !inB` (five equal values 2):
/// smin = 2 - ln(5) / tau.
#[test]
fn vtla_robustness_smooth_is_log_sum_exp() {
    let out = vtla(&[
        "robustness",
        "--formula",
        "G[0,4] !inB",
        "--signals",
        DEMO,
        "--smooth",
        "10",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rho = v["robustness"][2].as_f64().unwrap();
    assert!((rho - (2.0 - 5f64.ln() / 10.0)).abs() < 1e-12, "{rho}");
}

#[test]
fn vtla_robustness_errors_exit_2_naming_the_problem_once() {
    for (args, wanted) in [
        (
            vec!["--formula", "F[0,5 inA", "--signals", DEMO],
            &["error: invalid --formula: expected `]`", "column 7", "^"][..],
        ),
        (
            vec!["--formula", "F[0,2] inZ", "--signals", DEMO],
            &["does not fit the formula", "`inZ`"][..],
        ),
        (
            vec!["--formula", "a", "--signals", "no/such/file.json"],
            &["cannot read signals file no/such/file.json"][..],
        ),
        (
            vec!["--formula", "inA", "--signals", DEMO, "--smooth", "0"],
            &["--smooth needs a positive temperature, got 0"][..],
        ),
    ] {
        let mut all = vec!["robustness"];
        all.extend(args);
        let out = vtla(&all);
        assert_eq!(out.status.code(), Some(2), "{all:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        for w in wanted {
            assert!(err.contains(w), "{all:?}: {w:?} missing in\n{err}");
        }
        assert_eq!(err.matches("error:").count(), 1, "{err}");
    }
}
