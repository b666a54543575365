//! Observation layout on a known pose, the actuator order, and mass/geometry
//! against closed forms of the MuJoCo Ant.

use std::f64::consts::PI;

use vtla_sim::antmaze::ant::{ACT_DIM, Ant, INITIAL_ANKLE, INITIAL_Z, OBS_DIM};
use vtla_sim::antmaze::gait::yaw_of;

#[test]
fn initial_observation_has_the_documented_layout() {
    let ant = Ant::new(None, [1.5, -2.0]);
    let o = ant.observation();
    assert_eq!(o.len(), OBS_DIM);
    let a = INITIAL_ANKLE;
    // 0,1 xy; 2 z; 3..7 quaternion w x y z
    let expect_head = [1.5, -2.0, INITIAL_Z, 1.0, 0.0, 0.0, 0.0];
    // 7..15 hip_1 ankle_1 hip_2 ankle_2 hip_3 ankle_3 hip_4 ankle_4
    let expect_q = [0.0, a, 0.0, -a, 0.0, -a, 0.0, a];
    for i in 0..7 {
        assert!((o[i] - expect_head[i]).abs() < 1e-9, "obs[{i}] = {}", o[i]);
    }
    for j in 0..8 {
        assert!(
            (o[7 + j] - expect_q[j]).abs() < 1e-9,
            "obs[{}] = {}",
            7 + j,
            o[7 + j]
        );
    }
    // 15..29 velocities are zero at rest
    for (i, v) in o.iter().enumerate().skip(15) {
        assert!(v.abs() < 1e-12, "obs[{i}] = {v}");
    }
}

#[test]
fn feet_sit_where_the_geometry_puts_them() {
    let ant = Ant::new(None, [0.0, 0.0]);
    // ankle pivot at 0.4 (sx, sy); the 0.4 (sx, sy) shin tilted down by the ankle angle
    let horiz = 0.4 + 0.4 * INITIAL_ANKLE.cos();
    let down = 0.4 * 2f64.sqrt() * INITIAL_ANKLE.sin();
    let signs = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]];
    for (leg, f) in ant.foot_positions().iter().enumerate() {
        let e = [
            signs[leg][0] * horiz,
            signs[leg][1] * horiz,
            INITIAL_Z - down,
        ];
        for k in 0..3 {
            assert!((f[k] - e[k]).abs() < 1e-9, "leg {leg}: {f:?} vs {e:?}");
        }
    }
}

#[test]
fn mass_matches_ant_xml_density() {
    // sphere r 0.25 + 8 capsules of length 0.2 sqrt 2 + 4 of 0.4 sqrt 2, r 0.08, density 5
    let r: f64 = 0.08;
    let cap = |l: f64| PI * r * r * l + 4.0 / 3.0 * PI * r.powi(3);
    let vol = 4.0 / 3.0 * PI * 0.25f64.powi(3)
        + 8.0 * cap(0.2 * 2f64.sqrt())
        + 4.0 * cap(0.4 * 2f64.sqrt());
    let ant = Ant::new(None, [0.0, 0.0]);
    assert!(
        (ant.mass() - 5.0 * vol).abs() < 1e-9,
        "{} vs {}",
        ant.mass(),
        5.0 * vol
    );
}

#[test]
fn actions_follow_mujoco_actuator_order() {
    // action 2 drives hip_1 (obs 7); action 0 drives hip_4 (obs 13)
    for (act, obs_idx) in [(2usize, 7usize), (0, 13), (4, 9), (6, 11)] {
        let mut ant = Ant::new(None, [0.0, 0.0]);
        let mut a = [0.0; ACT_DIM];
        a[act] = 0.3;
        ant.step(&a);
        let o = ant.observation();
        for hip in [7, 9, 11, 13] {
            if hip == obs_idx {
                assert!(
                    o[hip] > 0.01,
                    "action {act} should turn obs[{hip}] positive: {}",
                    o[hip]
                );
                assert!(o[hip + 14] > 0.0, "joint velocity obs[{}]", hip + 14);
            } else {
                assert!(
                    o[hip].abs() < 0.5 * o[obs_idx],
                    "action {act} moved obs[{hip}] = {}",
                    o[hip]
                );
            }
        }
    }
}

#[test]
fn yaw_of_reads_the_quaternion() {
    let mut o = [0.0; OBS_DIM];
    let yaw: f64 = 0.7;
    o[3] = (yaw / 2.0).cos();
    o[6] = (yaw / 2.0).sin();
    assert!((yaw_of(&o) - yaw).abs() < 1e-12);
}
