//! The core scorers and the ant execution API on episodes read back from
//! disk: what evaluation will do with a candidate, tried on the stored
//! demonstrations themselves.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use vtla::episode::Dataset;
use vtla::eval::{MotionViolation, PandaScorer, antmaze_robustness};
use vtla_datagen::antmaze::{FollowerParams, GaitParams, Maze, upright};
use vtla_sim::antmaze::{execute_actions, follow_path};
use vtla_datagen::panda::VERIFY_CLEARANCE;

use crate::episode_roundtrip::{fast_antmaze, fast_panda, make};

/// `PandaScorer::score` on the record and the stored q/u gives back the
/// stored robustness and clearance (the generator's verification is the same
/// scorer), and a control pushed over 1 rad/s fails the motion verdict only.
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
                Err(MotionViolation::Control {
                    step: 7,
                    joint: 2,
                    ..
                })
            ));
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
