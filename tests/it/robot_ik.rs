//! Inverse kinematics to "gripper down" targets over the table, checked by
//! forward kinematics (itself checked against pinocchio in robot_fk.rs).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vtla::robot::{IkOptions, IkSolver, IkTarget, OrientationGoal, PANDA_Q0, Robot};

#[test]
fn gripper_down_targets_over_the_table_are_reached_within_limits() {
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let hand = chain.link_index("panda_hand").unwrap();
    // Finger centre: 0.1034 m along the hand z axis (franka_ros panda_hand_tcp).
    let tool_point = Point3::new(0.0, 0.0, 0.1034);
    let solver = IkSolver::new(&chain, IkOptions::default());
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut solved = 0;
    for _ in 0..20 {
        // Root frame; the table top is at root z 0.02.
        let position = Point3::new(
            rng.random_range(0.3..0.6),
            rng.random_range(-0.3..0.3),
            rng.random_range(0.1..0.4),
        );
        let target = IkTarget {
            link: hand,
            tool_point,
            position,
            orientation: OrientationGoal::gripper_down(),
        };
        let sol = solver.solve(&target, &PANDA_Q0).unwrap();
        chain.check_limits(&sol.q).unwrap();
        if !sol.converged {
            continue;
        }
        solved += 1;
        let f = chain.fk(&sol.q).unwrap()[hand];
        assert!(((f * tool_point) - position).norm() < 1e-5);
        let z = f.rotation * Vector3::z();
        assert!(z.angle(&-Vector3::z()) < 1e-4, "{z}");
    }
    assert!(solved >= 19, "solved {solved}/20");
}

#[test]
fn position_only_and_unreachable_targets() {
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let link8 = chain.link_index("panda_link8").unwrap();
    let solver = IkSolver::new(&chain, IkOptions::default());
    let t = IkTarget {
        link: link8,
        tool_point: Point3::origin(),
        position: Point3::new(0.4, 0.2, 0.5),
        orientation: OrientationGoal::Free,
    };
    let sol = solver.solve(&t, &PANDA_Q0).unwrap();
    assert!(sol.converged && sol.orientation_error == 0.0);
    // 2 m away is out of reach (arm length ~1.1 m): no convergence, error reported honestly.
    let far = IkTarget {
        position: Point3::new(2.0, 0.0, 0.3),
        ..t
    };
    let sol = solver.solve(&far, &PANDA_Q0).unwrap();
    assert!(!sol.converged && sol.position_error > 0.8);
    chain.check_limits(&sol.q).unwrap();
}
