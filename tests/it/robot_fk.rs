//! Forward kinematics and Jacobians against pinocchio (golden file written by
//! `tools/pinocchio_fk_golden.py`), finite differences and the hand-checkable
//! reference point of docs/reference.md section 3.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;
use vtla::robot::{
    FK_BATCH_CHUNK, PANDA_Q0, PackageMap, Pose, Robot, panda_base, pose_to_row_major,
};

fn golden() -> Value {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/robot/pinocchio_fk_golden.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn franka_ros() -> Option<Robot> {
    let erd = super::shared::example_robot_data(Path::new(env!("CARGO_MANIFEST_DIR")))?;
    let urdf = erd.join("robots/panda_description/urdf/panda.urdf");
    Some(Robot::from_urdf_file(urdf, &PackageMap::new().with("example-robot-data", erd)).unwrap())
}

fn check_against_golden(robot: &Robot, key: &str) {
    let g = golden();
    let configs = g["robots"][key]["configs"].as_array().unwrap();
    assert!(configs.len() >= 20);
    let chain = robot.chain();
    assert_eq!(
        chain.dof_names().len(),
        8,
        "7 arm joints + panda_finger_joint1"
    );
    let mut worst: f64 = 0.0;
    for c in configs {
        let q: Vec<f64> = c["q"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let frames = chain.fk(&q).unwrap();
        let expected = c["frames"].as_object().unwrap();
        assert_eq!(
            expected.len(),
            robot.links.len(),
            "pinocchio and we see the same links"
        );
        for (name, m) in expected {
            let i = chain.link_index(name).unwrap();
            let ours = pose_to_row_major(&frames[i]);
            for (a, b) in ours.iter().zip(m.as_array().unwrap()) {
                worst = worst.max((a - b.as_f64().unwrap()).abs());
            }
        }
        // Jacobian of the link8 origin (linear rows then angular rows).
        let j = chain.frame_jacobian(&frames, chain.link_index("panda_link8").unwrap());
        for (r, row) in c["jacobian_link8"].as_array().unwrap().iter().enumerate() {
            for (k, v) in row.as_array().unwrap().iter().enumerate() {
                assert!(
                    (j[(r, k)] - v.as_f64().unwrap()).abs() < 1e-9,
                    "jacobian ({r},{k})"
                );
            }
        }
    }
    assert!(worst < 1e-9, "worst FK matrix entry difference {worst:e}");
}

#[test]
fn panda_fk_matches_pinocchio() {
    check_against_golden(&Robot::panda().unwrap(), "vtla");
}

#[test]
fn franka_ros_fk_matches_pinocchio() {
    if let Some(r) = franka_ros() {
        check_against_golden(&r, "franka_ros");
    }
}

#[test]
fn reference_q0_puts_link8_at_published_point() {
    // docs/reference.md section 3: base at (0,0,0.6), q0 -> link8 at (0.5391, 0, 1.0465).
    // The figure is independent of our code and of pinocchio; it has 4 decimals.
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let frames = chain.fk(&PANDA_Q0).unwrap();
    let p = panda_base() * frames[chain.link_index("panda_link8").unwrap()];
    let t = p.translation.vector;
    assert!((t - Vector3::new(0.5391, 0.0, 1.0465)).norm() < 1e-4, "{t}");
    // The gripper points roughly down at q0 (flange z within 10 deg of -world z).
    let z = p.rotation * Vector3::z();
    assert!(z.z < -(10f64.to_radians().cos()), "{z}");
}

#[test]
fn elbow_position_by_hand() {
    // q = 0: links 1..3 stack along z: link4 frame at (0.0825, 0, 0.333 + 0.316).
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let f = chain.fk(&[0.0; 7]).unwrap();
    let t = f[chain.link_index("panda_link4").unwrap()]
        .translation
        .vector;
    assert!((t - Vector3::new(0.0825, 0.0, 0.649)).norm() < 1e-12, "{t}");
    // q1 = pi/2 turns it onto the y axis.
    let f = chain
        .fk(&[
            std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
            -0.0698,
            0.0,
            0.0,
            0.0,
        ])
        .unwrap();
    let t3 = f[chain.link_index("panda_link3").unwrap()]
        .translation
        .vector;
    assert!((t3 - Vector3::new(0.0, 0.0, 0.649)).norm() < 1e-12);
    let t4 = f[chain.link_index("panda_link4").unwrap()]
        .translation
        .vector;
    assert!(
        (t4 - Vector3::new(0.0, 0.0825, 0.649)).norm() < 1e-12,
        "{t4}"
    );
}

#[test]
fn mimic_fingers_open_symmetrically() {
    let robot = Robot::panda().unwrap();
    let chain = robot.chain();
    let mut q = vec![0.0; 8];
    q[7] = 0.03;
    let f = chain.fk(&q).unwrap();
    let hand = f[chain.link_index("panda_hand").unwrap()];
    let l = hand.inverse() * f[chain.link_index("panda_leftfinger").unwrap()];
    let r = hand.inverse() * f[chain.link_index("panda_rightfinger").unwrap()];
    assert!((l.translation.vector - Vector3::new(0.0, 0.03, 0.0584)).norm() < 1e-12);
    assert!((r.translation.vector - Vector3::new(0.0, -0.03, 0.0584)).norm() < 1e-12);
}

fn random_q(rng: &mut ChaCha8Rng, chain: &vtla::robot::Chain) -> Vec<f64> {
    chain
        .limits()
        .iter()
        .map(|l| rng.random_range(l.lower..l.upper))
        .collect()
}

#[test]
fn point_jacobian_matches_finite_differences() {
    let mut robots = vec![Robot::panda().unwrap()];
    robots.extend(franka_ros());
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for robot in &robots {
        let chain = robot.chain();
        for _ in 0..20 {
            let q = random_q(&mut rng, &chain);
            let link = rng.random_range(0..chain.num_links());
            let local = Point3::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
            );
            let frames = chain.fk(&q).unwrap();
            let p = frames[link] * local;
            let j = chain.point_jacobian(&frames, link, &p);
            let h = 1e-6;
            for k in 0..chain.dof() {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[k] += h;
                qm[k] -= h;
                let pp = chain.fk(&qp).unwrap()[link] * local;
                let pm = chain.fk(&qm).unwrap()[link] * local;
                let fd = (pp - pm) / (2.0 * h);
                assert!(
                    (fd - j.column(k)).norm() < 1e-8,
                    "{} link {link} dof {k}: {fd} vs {}",
                    robot.name,
                    j.column(k)
                );
            }
        }
    }
}

#[test]
fn fk_batch_equals_single_fk() {
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // Serial (below two chunks) and parallel batches, with a partial last chunk.
    for n in [0, 1, 64, 2 * FK_BATCH_CHUNK + 37] {
        let qs: Vec<Vec<f64>> = (0..n).map(|_| random_q(&mut rng, &chain)).collect();
        let batch = chain.fk_batch(&qs).unwrap();
        assert_eq!(batch.len(), n);
        assert_eq!(batch.iter().len(), n);
        for (i, (q, frames)) in qs.iter().zip(batch.iter()).enumerate() {
            let single: Vec<Pose> = chain.fk(q).unwrap();
            assert_eq!(single.as_slice(), frames);
            assert_eq!(batch.get(i), Some(frames));
        }
        assert_eq!(batch.get(n), None);
    }
    // One configuration of the wrong length fails the whole batch.
    let mut qs: Vec<Vec<f64>> = (0..2 * FK_BATCH_CHUNK)
        .map(|_| random_q(&mut rng, &chain))
        .collect();
    qs[300].pop();
    assert!(chain.fk_batch(&qs).is_err());
}

#[test]
fn wrong_length_and_limits_are_errors() {
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    assert!(chain.fk(&[0.0; 6]).is_err());
    let mut q = PANDA_Q0;
    assert!(chain.check_limits(&q).is_ok());
    q[3] = 0.0; // joint 4 upper limit is -0.0698
    let e = chain.check_limits(&q).unwrap_err().to_string();
    assert!(e.contains("panda_joint4"), "{e}");
    let mut q1 = PANDA_Q0;
    q1[0] += 0.2; // 0.2 rad in 0.05 s = 4 rad/s > 2.175
    let e = chain
        .check_trajectory(&[PANDA_Q0, q1], 0.05)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("panda_joint1") && e.contains("steps 0 and 1"),
        "{e}"
    );
    q1[0] = 0.05; // 1 rad/s is fine
    chain.check_trajectory(&[PANDA_Q0, q1], 0.05).unwrap();
}
