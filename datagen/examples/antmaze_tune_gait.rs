//! CMA-ES search of the AntMaze gait and follower parameters in the rapier
//! simulation.
//!
//! `cargo run --release -p vtla-datagen --example antmaze_tune_gait -- [EVALS] [SEED]`
//! (default 420 evaluations, seed 1) prints the best parameters found as the
//! `[antmaze.gait]` and `[antmaze.follower]` tables of a `dataset.toml`,
//! starting from the current defaults of [`GaitParams`] and
//! [`FollowerParams`]. (The walking defaults came from an earlier search of
//! the open-floor speed; the follower's were chosen by sweeps over 12-move
//! routes and generation samples, see the README's AntMaze section. A
//! search with this objective takes about 2 s per evaluation on one core.)
//!
//! Objective (minimised): the mean over four training routes of the large
//! maze (12 moves each, shortest paths between cells drawn with
//! `record_rng(1000 + k, 0)`, jittered waypoints and start noise as in
//! generation, so not the routes `tools/bench-antmaze` measures) of the time
//! (s) until the torso is within 0.35 m of the goal, or for a rollout that
//! does not arrive 25.6 s plus twice its final distance (m), plus 30 for a
//! fall or a stuck rollout and 10 per metre the rollout ends beyond 0.2 m
//! of the goal. The search works on 14 coordinates: the eight walking
//! parameters (frequency, hip amplitude, ankle base, lift, push and phase,
//! kp, kd), the yaw loop (yaw_gain, turn_weight) and the follower's cruise,
//! corner and reverse speeds and braking deceleration, each scaled by its own
//! step around the current defaults.

use cmaes::{CMAESOptions, DVector};
use vtla_datagen::antmaze::astar::random_route;
use vtla_datagen::antmaze::generate::{GOAL_TOLERANCE, start_position};
use vtla_datagen::antmaze::{Cell, Follower, FollowerParams, GaitParams, HORIZON, Maze, Rollout};
use vtla_datagen::seed::record_rng;

/// Scaled search coordinates -> parameters (clamped to usable ranges).
fn params(x: &DVector<f64>) -> (GaitParams, FollowerParams) {
    let d = GaitParams::default();
    let f = FollowerParams::default();
    let s = [
        0.3, 0.08, 0.08, 0.08, 0.05, 0.3, 0.3, 0.05, 0.5, 0.15, 0.3, 0.4, 0.3, 1.0,
    ];
    let v = |i: usize, base: f64| base + s[i] * x[i];
    let gait = GaitParams {
        frequency: v(0, d.frequency).clamp(0.5, 4.0),
        hip_amplitude: v(1, d.hip_amplitude).clamp(0.05, 0.6),
        ankle_base: v(2, d.ankle_base).clamp(0.5, 1.2),
        ankle_lift: v(3, d.ankle_lift).clamp(0.0, 0.7),
        ankle_push: v(4, d.ankle_push).clamp(0.0, 0.6),
        ankle_phase: v(5, d.ankle_phase).clamp(-3.0, 3.0),
        kp: v(6, d.kp).clamp(0.05, 8.0),
        kd: v(7, d.kd).clamp(0.0, 1.0),
        yaw_gain: v(8, d.yaw_gain).clamp(0.0, 6.0),
        turn_weight: v(9, d.turn_weight).clamp(0.0, 1.0),
        ..d
    };
    let follower = FollowerParams {
        cruise_speed: v(10, f.cruise_speed).clamp(1.0, 5.0),
        corner_speed: v(11, f.corner_speed).clamp(0.0, 4.0),
        reverse_speed: v(12, f.reverse_speed).clamp(0.0, 3.0),
        brake: v(13, f.brake).clamp(0.5, 10.0),
        ..f
    };
    (gait, follower)
}

/// One training route: the cells, the start xy and the waypoints.
type Route = (Vec<Cell>, [f64; 2], Vec<[f64; 2]>);

/// The training routes.
fn routes() -> Vec<Route> {
    let maze = Maze::large();
    (0..4)
        .filter_map(|k| {
            let mut rng = record_rng(1000 + k, 0);
            let route = random_route(&maze, 12, 10_000, &mut rng)?;
            let wps = Follower::waypoints_for(
                &maze,
                &route,
                &[],
                FollowerParams::default().jitter,
                &mut rng,
            );
            let start = start_position(&maze, route[0], &mut rng);
            Some((route, start, wps))
        })
        .collect()
}

fn objective(x: &DVector<f64>, maze: &Maze, set: &[Route]) -> f64 {
    let (gait, follower) = params(x);
    let mut cost = 0.0;
    for (_, start, wps) in set {
        let goal = *wps.last().unwrap_or(start);
        let r = Rollout::run(
            maze,
            *start,
            Follower::new(follower.clone(), wps.clone()),
            &gait,
            HORIZON,
            true,
        );
        let fd = r.final_distance(goal);
        cost += match r.arrival(goal, GOAL_TOLERANCE) {
            Some(t) => t as f64 * 0.05,
            None => 25.6 + 2.0 * fd,
        };
        if r.fell_at.is_some() || r.stuck_at.is_some() {
            cost += 30.0;
        }
        cost += 10.0 * (fd - 0.2).max(0.0);
    }
    cost / set.len() as f64
}

fn main() {
    let mut args = std::env::args().skip(1);
    let evals: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(420);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let maze = Maze::large();
    let set = routes();
    let f = |x: &DVector<f64>| objective(x, &maze, &set);
    let x0 = DVector::zeros(14);
    println!("start: {:.4}", f(&x0));
    let mut state = match CMAESOptions::new(x0, 1.0)
        .population_size(12)
        .max_function_evals(evals)
        .seed(seed)
        .build(f)
    {
        Ok(s) => s,
        Err(e) => {
            eprintln!("cmaes options: {e:?}");
            std::process::exit(2);
        }
    };
    let mut generation = 0;
    let result = loop {
        if let Some(done) = state.next_parallel() {
            break done;
        }
        generation += 1;
        if let Some(best) = state.overall_best_individual() {
            let (g, f) = params(&best.point);
            println!(
                "generation {generation}: best {:.4}: {g:?} {f:?}",
                best.value
            );
        }
    };
    let Some(best) = result.overall_best else {
        eprintln!("no evaluation finished");
        std::process::exit(1);
    };
    let (gait, follower) = params(&best.point);
    println!("best objective {:.4} (mean seconds per route)", best.value);
    match (toml::to_string(&gait), toml::to_string(&follower)) {
        (Ok(g), Ok(f)) => println!("[antmaze.gait]\n{g}\n[antmaze.follower]\n{f}"),
        (Err(e), _) | (_, Err(e)) => eprintln!("{e}"),
    }
}
