//! `datagen robot`: summary, `--fk` JSON output and error exit codes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn datagen(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_datagen"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

#[test]
fn fk_json_puts_link8_at_the_published_point() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let q = dir.join("robot_cli_q.json");
    // Seven values for an 8-dof robot: the finger is padded with 0.
    std::fs::write(
        &q,
        r#"{"q": [[0, 0, 0, -2.0, 0, 1.867502, 0], [0, 0, 0, -2.0, 0, 1.867502, 0, 0.04]]}"#,
    )
    .unwrap();
    let out = datagen(&[
        "robot",
        "--urdf",
        "assets/panda/panda.urdf",
        "--fk",
        q.to_str().unwrap(),
        "--link",
        "panda_link8",
        "--link",
        "panda_leftfinger",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let frames = v["frames"].as_object().unwrap();
    assert_eq!(frames.len(), 2);
    let m = frames["panda_link8"][0].as_array().unwrap();
    assert_eq!(m.len(), 16);
    // docs/reference.md section 3: (0.5391, 0, 1.0465) with the base at z 0.6; FK is in the root frame.
    let (x, y, z) = (
        m[3].as_f64().unwrap(),
        m[7].as_f64().unwrap(),
        m[11].as_f64().unwrap(),
    );
    assert!(
        (x - 0.5391).abs() < 1e-4 && y.abs() < 1e-9 && (z - 0.4465).abs() < 1e-4,
        "{x} {y} {z}"
    );
    assert_eq!(m[15].as_f64().unwrap(), 1.0);
    // The open finger moved 4 cm along the hand's y axis relative to the closed one.
    let f0: Vec<f64> = frames["panda_leftfinger"][0]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let f1: Vec<f64> = frames["panda_leftfinger"][1]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let d = ((f1[3] - f0[3]).powi(2) + (f1[7] - f0[7]).powi(2) + (f1[11] - f0[11]).powi(2)).sqrt();
    assert!((d - 0.04).abs() < 1e-12, "{d}");
}

#[test]
fn summary_and_errors() {
    let out = datagen(&["robot", "--urdf", "assets/panda/panda.urdf"]);
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(
        s.contains("panda_joint4 (revolute)")
            && s.contains("[-3.0718, -0.0698]")
            && s.contains("capsule r=0.0550"),
        "{s}"
    );
    let out = datagen(&["robot", "--urdf", "does/not/exist.urdf"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("exist.urdf"));
    let out = datagen(&[
        "robot",
        "--urdf",
        "assets/panda/panda.urdf",
        "--package-path",
        "nonsense",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn franka_ros_urdf_loads_with_package_path() {
    let Some(erd) = super::shared::example_robot_data(&root()) else {
        return;
    };
    let urdf = erd.join("robots/panda_description/urdf/panda.urdf");
    let out = datagen(&[
        "robot",
        "--urdf",
        urdf.to_str().unwrap(),
        "--package-path",
        &format!("example-robot-data={}", erd.display()),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(
        s.contains("visual mesh link3.dae") && s.contains("mimic panda_finger_joint1"),
        "{s}"
    );
}
