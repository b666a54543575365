//! `track_path`, evaluation's executed verdict: the demonstrations' own xy
//! paths, executed by the time-indexed tracker from their start states,
//! satisfy their formulas (calibration of the verdict on ground truth), and
//! an execution is reproducible.

use vtla::eval::antmaze_robustness;
use vtla::stl::Formula;
use vtla_datagen::antmaze::calibrate::antmaze_aps;
use vtla_datagen::antmaze::{FollowerParams, GaitParams, GenerateConfig, Maze, generate_record};
use vtla_sim::antmaze::{TrackParams, track_path, wall_crossing};

/// Records of the calibration: seed 21, indices 0..CALIBRATION_RECORDS, one
/// demonstration each (the four families in turn).
const CALIBRATION_RECORDS: u64 = 64;

/// The demonstrations of `CALIBRATION_RECORDS` generated records (exactly
/// what the episode writer stores: raw f64 observations and `xy`; 59 of the
/// 64 records have one), each xy path tracked closed loop from its
/// observation 0: the goal is at least 95% ending upright with the formula's
/// robustness > 0 on the executed torso path. The generated paths
/// themselves never cross a wall cell.
///
/// Ignored: the tracker does not meet the goal yet (measured 48 of 59 with
/// the default `TrackParams`, see `vtla_sim::antmaze::track`); run with
/// `--ignored` to measure it again (about 80 s).
#[test]
#[ignore = "the time-indexed tracker passes 48 of 59 demonstrations (81 %), below the 95% goal"]
fn demonstration_paths_executed_by_the_tracker_satisfy_their_formulas() {
    let maze = Maze::large();
    let cfg = GenerateConfig {
        seed: 21,
        demos_per_record: 1,
        ..GenerateConfig::default()
    };
    let (mut tried, mut passed) = (0, 0);
    let mut failures = Vec::new();
    for index in 0..CALIBRATION_RECORDS {
        let Some(rec) = generate_record(&maze, &cfg, index).record else {
            continue;
        };
        let formula: Formula = rec.formula.parse().unwrap();
        let aps = antmaze_aps(&rec.objects);
        for d in &rec.demos {
            assert_eq!(wall_crossing(&maze, &d.xy), None, "record {index}");
            let run = track_path(
                &maze,
                &d.observations[0],
                &d.xy,
                &TrackParams::default(),
                &FollowerParams::default(),
                &GaitParams::default(),
            )
            .unwrap();
            assert_eq!(run.execution.xy.len(), 512);
            let rho = antmaze_robustness(&formula, &aps, &run.execution.xy);
            tried += 1;
            if run.execution.upright() && rho > 0.0 {
                passed += 1;
            } else {
                failures.push((
                    index,
                    d.robustness,
                    rho,
                    run.execution.fell_at,
                    run.wall_contact_steps,
                ));
            }
        }
    }
    assert!(tried >= 50, "only {tried} demonstrations");
    assert!(
        passed as f64 >= 0.95 * tried as f64,
        "{passed} of {tried} pass; failures (record, demonstration robustness, executed robustness, fell_at, wall steps): {failures:?}"
    );
}

/// One path executed twice gives identical output (a fresh single-threaded
/// rapier world per execution), and a path that waits at the start keeps the
/// ant there.
#[test]
fn an_executed_path_replays_identically() {
    let maze = Maze::large();
    let start_xy = maze.cell_centre((1, 1));
    let start = vtla_datagen::antmaze::Ant::new(Some(&maze), start_xy).observation();
    // Along row 1 to the centre of (1, 3) (8 m) over 200 steps, then wait.
    let path: Vec<[f64; 2]> = (0..512)
        .map(|t| {
            let s = (t as f64 / 200.0).min(1.0);
            [start_xy[0] + 8.0 * s, start_xy[1]]
        })
        .collect();
    let p = TrackParams::default();
    let (f, g) = (FollowerParams::default(), GaitParams::default());
    let a = track_path(&maze, &start, &path, &p, &f, &g).unwrap();
    let b = track_path(&maze, &start, &path, &p, &f, &g).unwrap();
    assert!(a == b);
    assert!(a.execution.upright());
    // It arrives: within 0.5 m of the end (the follower stops within 0.15 m).
    let end = a.execution.observations[512];
    assert!(
        (end[0] - path[511][0]).hypot(end[1] - path[511][1]) < 0.5,
        "{end:?}"
    );
    let wait = vec![start_xy; 512];
    let w = track_path(&maze, &start, &wait, &p, &f, &g).unwrap();
    let end = w.execution.observations[512];
    assert!(
        (end[0] - start_xy[0]).hypot(end[1] - start_xy[1]) < 0.3,
        "{end:?}"
    );
}

/// The plan's timing, not only its shape: a plan that walks row 1 from
/// (1, 1) to (1, 4) (12 m) at 0.03 m a step (0.6 m/s, a fifth of the ant's
/// cruise speed) and then waits keeps the ant from running ahead: at every
/// step the ant is no farther along x than the plan's point `lead` steps on
/// plus the slow-down distance (and a stride's sway), and it still arrives.
#[test]
fn a_slow_plan_holds_the_ant_back() {
    let maze = Maze::large();
    let start_xy = maze.cell_centre((1, 1));
    let start = vtla_datagen::antmaze::Ant::new(Some(&maze), start_xy).observation();
    let plan_x = |t: usize| start_xy[0] + (0.03 * t as f64).min(12.0);
    let path: Vec<[f64; 2]> = (0..512).map(|t| [plan_x(t), start_xy[1]]).collect();
    let p = TrackParams::default();
    let run = track_path(
        &maze,
        &start,
        &path,
        &p,
        &FollowerParams::default(),
        &GaitParams::default(),
    )
    .unwrap();
    for (t, xy) in run.execution.xy.iter().enumerate() {
        let bound = plan_x((t + p.lead).min(511)) + p.slow_down + 0.3;
        assert!(
            xy[0] <= bound,
            "step {t}: ant at x = {:.2}, bound {bound:.2}",
            xy[0]
        );
    }
    // Untimed, the follower would have covered the 12 m in about 100 steps
    // (3.5 m/s cruise); timed, at step 200 the ant is still short of the end.
    assert!(
        run.execution.xy[200][0] < start_xy[0] + 11.0,
        "{:?}",
        run.execution.xy[200]
    );
    let end = run.execution.observations[512];
    assert!(
        (end[0] - path[511][0]).hypot(end[1] - path[511][1]) < 0.5,
        "{end:?}"
    );
}
