//! The rapier multibody (reduced coordinates) agrees with the f64 chain
//! (checked against pinocchio in robot_fk.rs), and rapier's IK moves the hand
//! toward a target.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d_f64::dynamics::InverseKinematicsOption;
use vtla::robot::{PANDA_Q0, RapierArm, Robot, panda_base};

#[test]
fn rapier_multibody_link_poses_match_chain() {
    let robot = Robot::panda().unwrap();
    let chain = robot.chain();
    let mut arm = RapierArm::new(&robot, &chain, &panda_base()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..10 {
        let q: Vec<f64> = chain
            .limits()
            .iter()
            .map(|l| rng.random_range(l.lower..l.upper))
            .collect();
        arm.set_q(&q).unwrap();
        let ours = chain.fk(&q).unwrap();
        for (i, (a, b)) in arm.link_poses().iter().zip(&ours).enumerate() {
            let dt = (a.translation.vector - b.translation.vector).norm();
            let dr = a.rotation.angle_to(&b.rotation);
            assert!(dt < 1e-9 && dr < 1e-9, "link {i}: {dt:e} m, {dr:e} rad");
        }
    }
}

#[test]
fn rapier_ik_reaches_a_pose() {
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let hand = chain.link_index("panda_hand").unwrap();
    let mut arm = RapierArm::new(&robot, &chain, &panda_base()).unwrap();
    // Target: the hand pose at a nearby configuration, so a solution exists.
    let mut q_goal = PANDA_Q0;
    q_goal[0] += 0.3;
    q_goal[1] += 0.2;
    let target = chain.fk(&q_goal).unwrap()[hand];
    arm.set_q(&PANDA_Q0).unwrap();
    let opts = InverseKinematicsOption {
        max_iters: 200,
        damping: 0.1,
        epsilon_linear: 1e-6,
        epsilon_angular: 1e-6,
        ..Default::default()
    };
    let q = arm.solve_ik(hand, &target, &opts).unwrap();
    let reached = chain.fk(&q).unwrap()[hand];
    let err: Vector3<f64> = reached.translation.vector - target.translation.vector;
    assert!(err.norm() < 1e-4, "{}", err.norm());
    assert!(reached.rotation.angle_to(&target.rotation) < 1e-3);
}
