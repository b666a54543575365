//! The core scorers and the ant execution API on episodes read back from
//! disk: what evaluation will do with a candidate, tried on the stored
//! demonstrations themselves.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use vtla::episode::Dataset;
use vtla::eval::{MotionViolation, PandaScorer, antmaze_robustness};
use vtla_datagen::antmaze::{FollowerParams, GaitParams, Maze, upright};
use vtla_datagen::panda::VERIFY_CLEARANCE;
use vtla_sim::antmaze::{execute_actions, follow_path};

use crate::episode_roundtrip::{fast_antmaze, fast_panda, make};

/// `PandaScorer::score` on the record and the stored q/u gives back the
/// stored robustness and clearance (the generator's verification is the same
/// scorer), and a control pushed over 1 rad/s without its states fails the
/// motion verdict only (first for the q/u mismatch, for the bound too).
#[test]
fn panda_scorer_on_an_episode_gives_the_stored_verdicts() {
    let tmp = tempfile::tempdir().unwrap();
    make(tmp.path(), &fast_panda(3), 2);
    let ds = Dataset::open(tmp.path()).unwrap();
    let scorer = PandaScorer::new().unwrap();
    let mut demos = 0;
    for k in 0..ds.len() {
        let ep = ds.get(k).unwrap();
        for d in &ep.demos {
            let (q, mut u) = (d.q().unwrap(), d.u().unwrap());
            let score = scorer.score(&ep.record, &q, &u);
            assert!(score.success());
            assert_eq!(score.robustness.to_bits(), d.robustness.to_bits());
            let clearance = score.motion.unwrap();
            assert_eq!(clearance.to_bits(), d.scalars["clearance"].to_bits());
            assert!(clearance > VERIFY_CLEARANCE);
            u[7][2] = 1.2;
            let fast = scorer.score(&ep.record, &q, &u);
            assert_eq!(fast.robustness.to_bits(), d.robustness.to_bits());
            assert!(matches!(
                fast.motion,
                Err(MotionViolation::Consistency {
                    step: 7,
                    joint: 2,
                    ..
                })
            ));
            let keys: Vec<&str> = scorer
                .motion_reasons(&q[0], &q, &u, &ep.record.objects)
                .iter()
                .map(|r| r.key())
                .collect();
            assert_eq!(keys, ["consistency", "control"]);
            demos += 1;
        }
    }
    assert!(demos > 0);
}

/// Replaying a stored demonstration's own actions from its start state
/// reproduces its stored observations and `xy` bit for bit (same rapier
/// world, same calls, raw f64 storage), and the core robustness of the
/// replayed path is the stored one. Following the stored path with the
/// follower stays upright and ends where the path ends.
#[test]
fn antmaze_replay_of_a_stored_demonstration_reproduces_its_xy() {
    let tmp = tempfile::tempdir().unwrap();
    make(tmp.path(), &fast_antmaze(), 2);
    let ds = Dataset::open(tmp.path()).unwrap();
    assert!(!ds.is_empty());
    let maze = Maze::large();
    for k in 0..ds.len() {
        let ep = ds.get(k).unwrap();
        let d = &ep.demos[0];
        let obs = d.observations().unwrap();
        let actions = d.actions().unwrap();
        let xy = d.arrays["xy"].rows::<2>().unwrap();
        assert_eq!((obs.len(), actions.len(), xy.len()), (513, 512, 512));
        let run = execute_actions(&maze, &obs[0], &actions).unwrap();
        assert_eq!(run.xy.len(), 512);
        assert!(run.xy == xy, "record {}: replayed xy differs", ep.index());
        assert!(run.observations == obs, "record {}", ep.index());
        assert!(run.upright() && obs.iter().all(upright));
        let rho = antmaze_robustness(&ep.record.formula_json, &ep.record.aps, &run.xy);
        assert_eq!(rho.to_bits(), d.robustness.to_bits());

        let followed = follow_path(
            &maze,
            &obs[0],
            &xy,
            &FollowerParams::default(),
            &GaitParams::default(),
        )
        .unwrap();
        assert_eq!(followed.xy.len(), 512);
        assert_eq!(followed.xy[0], xy[0]);
        assert!(followed.upright());
        let end = followed.observations[512];
        let last = xy[511];
        let miss = ((end[0] - last[0]).powi(2) + (end[1] - last[1]).powi(2)).sqrt();
        // The follower stands still within `stop_radius` (0.15 m) of the last
        // waypoint; twice that allows for the stop's drift. (It tracks the
        // path's geometry, not its timing: the F windows of the formula may
        // not hold on the followed path.)
        let stop = FollowerParams::default().stop_radius;
        assert!(
            miss < 2.0 * stop,
            "record {}: ends {miss} m from the path's end",
            ep.index()
        );
    }
}

/// The motion verdict is the generator's own: it passes every stored
/// demonstration from the task's start and catches each fault planted in
/// one (a start offset, a q/u mismatch, |u| = 1.01, a joint limit, a path
/// into an obstacle), each for its own reason.
#[test]
fn panda_verdict_catches_each_planted_fault_in_a_stored_demonstration() {
    use vtla::eval::{MotionReason, PANDA_DT};
    use vtla::robot::{PANDA_Q0, panda_base};
    use vtla::scene::{ObjectRole, SceneObject, Shape};

    let tmp = tempfile::tempdir().unwrap();
    make(tmp.path(), &fast_panda(3), 2);
    let ds = Dataset::open(tmp.path()).unwrap();
    let scorer = PandaScorer::new().unwrap();
    let ep = (0..ds.len())
        .map(|k| ds.get(k).unwrap())
        .find(|ep| !ep.demos.is_empty())
        .expect("a record with a demonstration");
    let d = &ep.demos[0];
    let (q, u) = (d.q().unwrap(), d.u().unwrap());
    let objects = &ep.record.objects;
    assert_eq!(q[0], PANDA_Q0);
    let reasons = |q: &[[f64; 7]], u: &[[f64; 7]], objects: &[SceneObject]| {
        scorer.motion_reasons(&PANDA_Q0, q, u, objects)
    };
    assert!(scorer.check_motion(&PANDA_Q0, &q, &u, objects).is_ok());
    assert!(reasons(&q, &u, objects).is_empty());
    let integrate = |u: &[[f64; 7]]| {
        let mut q = vec![PANDA_Q0];
        for ut in u {
            let last = q[q.len() - 1];
            q.push(std::array::from_fn(|j| last[j] + ut[j] * PANDA_DT));
        }
        q
    };

    // The whole motion 1e-4 rad off the start on joint 1: consistent, but
    // not from the task's start.
    let shifted: Vec<[f64; 7]> = q
        .iter()
        .map(|s| {
            let mut s = *s;
            s[0] += 1e-4;
            s
        })
        .collect();
    assert!(matches!(
        scorer.check_motion(&PANDA_Q0, &shifted, &u, objects),
        Err(MotionViolation::Start { joint: 0, .. })
    ));
    assert_eq!(reasons(&shifted, &u, objects), vec![MotionReason::Start]);

    // A control changed by 1e-4 rad/s without its state: 5e-6 rad off.
    let (t, j) = (20, 3);
    let mut bad_u = u.clone();
    assert!(bad_u[t][j].abs() < 0.99);
    bad_u[t][j] += 1e-4;
    assert!(matches!(
        scorer.check_motion(&PANDA_Q0, &q, &bad_u, objects),
        Err(MotionViolation::Consistency {
            step: 20,
            joint: 3,
            ..
        })
    ));
    assert_eq!(
        reasons(&q, &bad_u, objects),
        vec![MotionReason::Consistency]
    );

    // |u| = 1.01 for one step, the states integrated from the controls.
    let mut fast = u.clone();
    fast[t][j] = 1.01;
    let err = scorer
        .check_motion(&PANDA_Q0, &integrate(&fast), &fast, objects)
        .unwrap_err();
    assert!(
        matches!(err, MotionViolation::Control { step: 20, joint: 3, value } if value == 1.01),
        "{err}"
    );

    // Joint 1 turned at 1 rad/s throughout: 3.2 rad at the end, past its
    // 2.8973 rad limit, every other check holds up to the limit.
    let mut sweep = u.clone();
    for ut in &mut sweep {
        ut[0] = 1.0;
    }
    let err = scorer
        .check_motion(&PANDA_Q0, &integrate(&sweep), &sweep, objects)
        .unwrap_err();
    assert_eq!(err.reason(), MotionReason::JointLimit, "{err}");

    // An obstacle sphere (radius 5 cm) around the flange at step 32.
    let chain = scorer.chain();
    let frames = chain.fk(&q[32]).unwrap();
    let flange = (panda_base() * frames[chain.link_index("panda_link8").unwrap()])
        .translation
        .vector;
    let mut crowded = objects.clone();
    crowded.push(SceneObject {
        id: 99,
        role: ObjectRole::Obstacle,
        shape: Shape::Sphere,
        centre: flange.into(),
        size: 0.05,
    });
    let err = scorer
        .check_motion(&PANDA_Q0, &q, &u, &crowded)
        .unwrap_err();
    assert!(
        matches!(err, MotionViolation::Collision(h) if h.step <= 32),
        "{err}"
    );
    assert_eq!(reasons(&q, &u, &crowded), vec![MotionReason::Collision]);
}
