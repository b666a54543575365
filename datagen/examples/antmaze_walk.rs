//! Walking-speed and rollout-time measurement for the AntMaze ant.
//!
//! Run with `tools/bench-antmaze` (release build). Prints
//! 1. sustained speed on open floor for the four axis headings (mean speed
//!    along the heading over steps 100..400, i.e. 15 s after a 5 s start-up),
//! 2. the straight corridor of the large maze (row 3, cells (3,1) -> (3,6),
//!    20 m): time from the start until the torso is within 0.35 m of the end,
//! 3. the wall-clock time of full 512-step rollouts on one thread.

use std::time::Instant;

use vtla_datagen::antmaze::{
    Ant, Follower, FollowerParams, Gait, GaitParams, HORIZON, Maze, Rollout,
};

fn open_floor_speed(heading_deg: f64) -> f64 {
    let heading = heading_deg.to_radians();
    let mut ant = Ant::new(None, [0.0, 0.0]);
    let mut gait = Gait::new(GaitParams::default(), 0.0);
    let mut obs = ant.observation();
    let (t0, t1) = (100, 400);
    let mut p0 = [0.0; 2];
    for t in 0..t1 {
        if t == t0 {
            p0 = [obs[0], obs[1]];
        }
        let a = gait.control(heading, 1.0, &obs);
        ant.step(&a);
        obs = ant.observation();
    }
    let d = [obs[0] - p0[0], obs[1] - p0[1]];
    (d[0] * heading.cos() + d[1] * heading.sin()) / ((t1 - t0) as f64 * 0.05)
}

fn main() {
    for h in [0.0, 90.0, 180.0, 270.0] {
        println!(
            "open floor heading {h:>5} deg: {:.3} m/s",
            open_floor_speed(h)
        );
    }
    let maze = Maze::large();
    let path: Vec<(usize, usize)> = (1..=6).map(|c| (3, c)).collect();
    let wps: Vec<[f64; 2]> = path[1..].iter().map(|&c| maze.cell_centre(c)).collect();
    let goal = maze.cell_centre((3, 6));
    let t = Instant::now();
    let r = Rollout::run(
        &maze,
        maze.cell_centre((3, 1)),
        Follower::new(FollowerParams::default(), wps),
        &GaitParams::default(),
        HORIZON,
    );
    let elapsed = t.elapsed().as_secs_f64();
    let arrive = r
        .observations
        .iter()
        .position(|o| ((o[0] - goal[0]).powi(2) + (o[1] - goal[1]).powi(2)).sqrt() < 0.35);
    match arrive {
        Some(k) => println!(
            "corridor (3,1)->(3,6), 20 m: arrived at step {k} ({:.2} s), {:.3} m/s",
            k as f64 * 0.05,
            20.0 / (k as f64 * 0.05)
        ),
        None => println!(
            "corridor (3,1)->(3,6): did not arrive; final distance {:.2} m",
            r.final_distance(goal)
        ),
    }
    let mut times = vec![elapsed];
    for _ in 0..4 {
        let wps: Vec<[f64; 2]> = path[1..].iter().map(|&c| maze.cell_centre(c)).collect();
        let t = Instant::now();
        let _ = Rollout::run(
            &maze,
            maze.cell_centre((3, 1)),
            Follower::new(FollowerParams::default(), wps),
            &GaitParams::default(),
            HORIZON,
        );
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    println!(
        "512-step rollout, one thread: median {:.3} s, min {:.3} s, max {:.3} s (5 runs)",
        times[2], times[0], times[4]
    );
}
