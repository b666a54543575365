//! Rollout health checks against physical ground truth: a fall (the torso
//! flips or drops) is detected and the record rejected and counted, a walk
//! into a wall touches it and gets stuck, a standing ant touches nothing;
//! and the generator's solve rate per family on a small sample.

use vtla_datagen::antmaze::generate::Failure;
use vtla_datagen::summary::RolloutCounts;

use crate::episode_roundtrip::{fast_antmaze, make};
use vtla_datagen::antmaze::{
    Family, Follower, FollowerParams, GaitParams, GenerateConfig, HORIZON, Maze, Rollout,
    generate_record, summarize,
};

/// A gait that throws the ant over: full stiffness, the widest hip sweep
/// and a 2.5 Hz stride with the ankle profile a quarter cycle early.
fn flipping_gait() -> GaitParams {
    GaitParams {
        kp: 8.0,
        kd: 0.0,
        hip_amplitude: 0.6,
        frequency: 2.5,
        ankle_base: 0.6,
        ankle_lift: 0.7,
        ankle_push: 0.6,
        ankle_phase: 1.5,
        ..GaitParams::default()
    }
}

/// Up-axis z of the torso from the quaternion (w, x, y, z) at 3..7,
/// computed here from the rotation matrix: R_zz = 1 - 2 (x^2 + y^2).
fn up_z(o: &[f64; 29]) -> f64 {
    1.0 - 2.0 * (o[4] * o[4] + o[5] * o[5])
}

#[test]
fn a_flipped_ant_is_detected_and_its_record_rejected_and_counted() {
    let maze = Maze::large();
    let start = maze.cell_centre((3, 1));
    let wps = vec![maze.cell_centre((3, 6))];
    let follower = Follower::new(FollowerParams::default(), wps);
    let r = Rollout::run(&maze, start, follower, &flipping_gait(), HORIZON, false);
    // ground truth: the first observation upside down or with the torso
    // within 5 cm of lying on the floor (torso radius 0.25 m)
    let truth = r
        .observations
        .iter()
        .position(|o| up_z(o) <= 0.0 || o[2] <= 0.30);
    assert!(truth.is_some(), "this gait should throw the ant over");
    assert_eq!(r.fell_at, truth);
    // the generator rejects every such rollout and counts it
    let cfg = GenerateConfig {
        seed: 2,
        records: 4,
        gait: flipping_gait(),
        ..GenerateConfig::default()
    };
    let outcomes: Vec<_> = (0..4).map(|i| generate_record(&maze, &cfg, i)).collect();
    for o in &outcomes {
        assert!(o.record.is_none());
        assert_eq!(o.failure, Some(Failure::Fell));
        assert_eq!(o.rollouts.run, cfg.rollouts_per_record as u64);
        assert_eq!(o.rollouts.fell, o.rollouts.run);
    }
    let s = summarize(&outcomes, 1.0);
    assert_eq!(s.rollouts.fell, 4 * cfg.rollouts_per_record as u64);
    assert_eq!(s.failures.get("fell"), Some(&4));
    assert_eq!(s.solved, 0);
}

/// Cell (3,1) of the large maze has a wall to its west (cell (3,0), whose
/// east face is at x = -20). Told to walk to the wall cell's centre the ant
/// presses against the face, never gets its torso (radius 0.25 m) through
/// it, and stops more than 1 m from the waypoint: stuck, with wall contacts.
#[test]
fn walking_into_a_wall_touches_it_and_gets_stuck() {
    let maze = Maze::large();
    assert!(!maze.is_free((3, 0)) && maze.is_free((3, 1)));
    let [x, y] = maze.cell_centre((3, 1));
    let wall = maze.cell_centre((3, 0));
    let follower = Follower::new(FollowerParams::default(), vec![wall]);
    let r = Rollout::run(
        &maze,
        [x, y],
        follower,
        &GaitParams::default(),
        HORIZON,
        false,
    );
    assert!(r.wall_contact_steps > 20, "{} steps", r.wall_contact_steps);
    assert!(r.stuck_at.is_some());
    let face = -20.0;
    for o in &r.observations {
        assert!(o[0] > face + 0.25 - 0.02, "torso at x = {}", o[0]);
    }
}

#[test]
fn an_ant_standing_in_a_cell_touches_no_wall() {
    let maze = Maze::large();
    let c = maze.cell_centre((3, 3));
    let follower = Follower::new(FollowerParams::default(), vec![c]);
    let r = Rollout::run(&maze, c, follower, &GaitParams::default(), 200, false);
    assert_eq!(r.wall_contact_steps, 0);
    assert_eq!((r.fell_at, r.stuck_at), (None, None));
    // it holds its place: within 0.35 m at the end
    assert!(r.final_distance(c) < 0.35, "{}", r.final_distance(c));
}

/// Each family solves at least 80% of its records on a small sample (10
/// records per family, seed 11), and every kept demonstration was upright
/// at every step.
#[test]
fn each_family_solves_at_least_80_percent() {
    let maze = Maze::large();
    let cfg = GenerateConfig {
        seed: 11,
        records: 40,
        ..GenerateConfig::default()
    };
    let outcomes: Vec<_> = (0..cfg.records)
        .map(|i| generate_record(&maze, &cfg, i))
        .collect();
    for fam in Family::ALL {
        let of: Vec<_> = outcomes.iter().filter(|o| o.family == fam).collect();
        let solved = of.iter().filter(|o| o.record.is_some()).count();
        assert!(
            solved * 10 >= of.len() * 8,
            "{fam:?}: {solved} of {} solved",
            of.len()
        );
    }
    let (mut two, mut distinct_routes, mut solved) = (0, 0, 0);
    for rec in outcomes.iter().filter_map(|o| o.record.as_ref()) {
        solved += 1;
        for d in &rec.demos {
            assert!(d.observations.iter().all(|o| up_z(o) > 0.0 && o[2] > 0.3));
        }
        if let [a, b, ..] = rec.demos.as_slice() {
            two += 1;
            assert_ne!(a.xy, b.xy, "record {}: identical demonstrations", rec.index);
            distinct_routes += usize::from(a.route != b.route);
        }
    }
    // most records keep two demonstrations (distinct trajectories); a
    // re-planned route that differs is kept only when it also meets the
    // windows calibrated on the first rollout, which a longer detour rarely
    // does, so only some pairs differ in their route
    assert!(two * 10 >= solved * 6, "{two} of {solved} with two demos");
    assert!(distinct_routes >= 1, "no pair on distinct routes");
}

/// `summary.json` of a generated dataset carries the rollout counts (runs,
/// falls, stuck, missed goals, wall contacts), equal to the counts of the
/// same records generated again in memory.
#[test]
fn summary_json_counts_rollouts_and_wall_contacts() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = fast_antmaze();
    make(tmp.path(), &cfg, 2);
    let text = std::fs::read_to_string(tmp.path().join("summary.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let on_disk: RolloutCounts = serde_json::from_value(json["rollouts"].clone()).unwrap();
    for key in [
        "run",
        "fell",
        "stuck",
        "missed_goal",
        "with_wall_contact",
        "wall_contact_steps",
    ] {
        assert!(json["rollouts"][key].is_u64(), "rollouts.{key} in {text}");
    }
    let maze = Maze::large();
    let gcfg = cfg.antmaze_generate_config();
    let mut want = RolloutCounts::default();
    for i in 0..cfg.records {
        want.add(&generate_record(&maze, &gcfg, i).rollouts);
    }
    assert_eq!(on_disk, want);
    // every record runs at least one rollout, two when it keeps two demos
    assert!(want.run >= cfg.records);
    assert!(want.with_wall_contact <= want.run);
    assert!(want.wall_contact_steps >= want.with_wall_contact);
}
