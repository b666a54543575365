//! Walking-speed, route and rollout-time measurements for the AntMaze ant.
//!
//! Run with `tools/bench-antmaze [OUT_DIR]` (release build; default
//! `out/bench-antmaze`). Prints
//! 1. sustained speed on open floor for the four axis headings (mean speed
//!    along the heading over steps 100..400, i.e. 15 s after a 5 s start-up),
//! 2. the straight corridor of the large maze (row 3, cells (3,1) -> (3,6),
//!    20 m) with the generator's follower: the cruise speed between the
//!    centres of (3,2) and (3,5) (12 m) and the mean speed from the standing
//!    start until the torso is within 0.35 m of the end,
//! 3. the turning radius at cruise speed: on open floor, full speed along +x
//!    for 5 s, then along +y; the overshoot along +x after the switch,
//! 4. twelve 12-move routes (shortest paths between cells 12 moves apart,
//!    drawn with seed 1) with the generator's follower, jittered waypoints
//!    and start noise: mean speed (48 m over the time until the torso is
//!    within 0.35 m of the goal), falls, stuck rollouts and wall contacts,
//! 5. the route-length histogram (cell moves) of 2,000 sampled plans per
//!    family (records 0, 4, 8, ... of seed 1 for family 0, and so on), also
//!    drawn to `OUT_DIR/route-lengths.png`,
//! 6. the wall-clock time of full 512-step rollouts on one thread.

use std::time::Instant;

use image::{Rgb, RgbImage};
use vtla_datagen::antmaze::astar::random_route;
use vtla_datagen::antmaze::generate::{GOAL_TOLERANCE, start_position};
use vtla_datagen::antmaze::{
    Ant, Family, Follower, FollowerParams, Gait, GaitParams, HORIZON, Maze, Rollout, TaskPlan,
};
use vtla_datagen::seed::record_rng;
use vtla_sim::render::{LABEL_SCALE, draw_text, write_png};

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

fn turning_radius() -> f64 {
    let mut ant = Ant::new(None, [0.0, 0.0]);
    let mut gait = Gait::new(GaitParams::default(), 0.0);
    let mut obs = ant.observation();
    for _ in 0..100 {
        let a = gait.control(0.0, 1.0, &obs);
        ant.step(&a);
        obs = ant.observation();
    }
    let x0 = obs[0];
    let mut x_max = x0;
    for _ in 0..100 {
        let a = gait.control(std::f64::consts::FRAC_PI_2, 1.0, &obs);
        ant.step(&a);
        obs = ant.observation();
        x_max = x_max.max(obs[0]);
    }
    x_max - x0
}

fn corridor() {
    let maze = Maze::large();
    let path: Vec<(usize, usize)> = (1..=6).map(|c| (3, c)).collect();
    let wps: Vec<[f64; 2]> = path[1..].iter().map(|&c| maze.cell_centre(c)).collect();
    let goal = maze.cell_centre((3, 6));
    let r = Rollout::run(
        &maze,
        maze.cell_centre((3, 1)),
        Follower::new(FollowerParams::default(), wps),
        &GaitParams::default(),
        HORIZON,
        false,
    );
    let (xa, xb) = (maze.cell_centre((3, 2))[0], maze.cell_centre((3, 5))[0]);
    let cross = |x: f64| r.observations.iter().position(|o| o[0] >= x);
    if let (Some(a), Some(b)) = (cross(xa), cross(xb)) {
        println!(
            "corridor (3,1)->(3,6): cruise {:.3} m/s between the centres of (3,2) and (3,5)",
            (xb - xa) / ((b - a) as f64 * 0.05)
        );
    }
    match r.arrival(goal, GOAL_TOLERANCE) {
        Some(k) => println!(
            "corridor (3,1)->(3,6), 20 m: arrived at step {k} ({:.2} s), {:.3} m/s from standing; {} wall-contact steps; upright: {}",
            k as f64 * 0.05,
            20.0 / (k as f64 * 0.05),
            r.wall_contact_steps,
            r.fell_at.is_none()
        ),
        None => println!(
            "corridor (3,1)->(3,6): did not arrive; final distance {:.2} m",
            r.final_distance(goal)
        ),
    }
}

fn routes_12() {
    let maze = Maze::large();
    let mut rng = record_rng(1, 0);
    let mut speeds = Vec::new();
    let (mut fell, mut stuck, mut missed, mut contact_runs, mut contact_steps) = (0, 0, 0, 0, 0);
    let mut turns_total = 0;
    while speeds.len() + missed + fell + stuck < 12 {
        let Some(route) = random_route(&maze, 12, 10_000, &mut rng) else {
            println!("12-move routes: none found");
            return;
        };
        let (a, b) = (route[0], route[route.len() - 1]);
        let turns = route
            .windows(3)
            .filter(|w| (w[0].0 == w[1].0) != (w[1].0 == w[2].0))
            .count();
        turns_total += turns;
        let p = FollowerParams::default();
        let wps = Follower::waypoints_for(&maze, &route, &[], p.jitter, &mut rng);
        let start = start_position(&maze, a, &mut rng);
        let goal = maze.cell_centre(b);
        let r = Rollout::run(
            &maze,
            start,
            Follower::new(p, wps),
            &GaitParams::default(),
            HORIZON,
            false,
        );
        contact_steps += r.wall_contact_steps;
        contact_runs += usize::from(r.wall_contact_steps > 0);
        if r.fell_at.is_some() {
            fell += 1;
        } else if r.stuck_at.is_some() {
            stuck += 1;
        } else if r.final_distance(goal) >= GOAL_TOLERANCE {
            missed += 1;
        }
        if let Some(k) = r.arrival(goal, GOAL_TOLERANCE)
            && r.fell_at.is_none()
        {
            speeds.push(48.0 / (k as f64 * 0.05));
        }
    }
    let mean = speeds.iter().sum::<f64>() / speeds.len().max(1) as f64;
    let min = speeds.iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "12-move routes: {} of 12 arrived, mean {mean:.3} m/s, slowest {min:.3} m/s ({:.1} turns per route); fell {fell}, stuck {stuck}, missed {missed}; {contact_runs} touched a wall ({contact_steps} steps)",
        speeds.len(),
        turns_total as f64 / 12.0
    );
}

const MAX_MOVES: usize = 16;

fn histograms(out: &std::path::Path) {
    let maze = Maze::large();
    let n = 2000u64;
    let mut hist = [[0u64; MAX_MOVES + 1]; 4];
    for (k, fam) in Family::ALL.into_iter().enumerate() {
        for i in 0..n {
            let index = 4 * i + k as u64;
            let mut rng = record_rng(1, index);
            if let Some(p) = TaskPlan::sample(&maze, fam, &mut rng) {
                let m = (p.route.len() - 1).min(MAX_MOVES);
                hist[k][m] += 1;
            }
        }
        let mean: f64 = hist[k]
            .iter()
            .enumerate()
            .map(|(m, &c)| (m as u64 * c) as f64)
            .sum::<f64>()
            / n as f64;
        let longest = hist[k].iter().rposition(|&c| c > 0).unwrap_or(0);
        let row: Vec<String> = hist[k].iter().map(|c| c.to_string()).collect();
        println!(
            "route moves, family {} ({}), {n} plans: mean {mean:.2}, longest {longest}; counts for 0..={MAX_MOVES}: {}",
            fam.code(),
            fam.name(),
            row.join(" ")
        );
    }
    // 4 panels of bars, one per family
    let (pw, ph, margin) = (360u32, 260u32, 40u32);
    let mut img = RgbImage::from_pixel(4 * pw, ph + 2 * margin, Rgb([255, 255, 255]));
    let bar_w = (pw - 2 * margin) / (MAX_MOVES as u32 + 1);
    let top = hist.iter().flatten().copied().max().unwrap_or(1).max(1);
    let colours = [
        Rgb([31, 119, 180]),
        Rgb([255, 127, 14]),
        Rgb([44, 160, 44]),
        Rgb([214, 39, 40]),
    ];
    let black = Rgb([0, 0, 0]);
    let s = i64::from(LABEL_SCALE);
    for (k, fam) in Family::ALL.into_iter().enumerate() {
        let x0 = k as u32 * pw + margin;
        let base = ph + margin;
        for (m, &c) in hist[k].iter().enumerate() {
            let h = (c as f64 / top as f64 * (ph - margin) as f64).round() as u32;
            for x in 0..bar_w.saturating_sub(2) {
                for y in 0..h {
                    img.put_pixel(x0 + m as u32 * bar_w + x, base - 1 - y, colours[k]);
                }
            }
            if m % 4 == 0 {
                let label = m.to_string();
                draw_text(
                    &mut img,
                    i64::from(x0 + m as u32 * bar_w),
                    i64::from(base + 4),
                    &label,
                    black,
                );
            }
        }
        for x in x0..x0 + (MAX_MOVES as u32 + 1) * bar_w {
            img.put_pixel(x, base, black);
        }
        let title = format!("{} {}", fam.code(), fam.name());
        draw_text(&mut img, i64::from(x0), 8, &title, black);
        draw_text(&mut img, i64::from(x0), 8 + 10 * s, "moves", black);
    }
    if let Err(e) = std::fs::create_dir_all(out) {
        eprintln!("{}: {e}", out.display());
        return;
    }
    let path = out.join("route-lengths.png");
    match write_png(&img, &path) {
        Ok(()) => println!("route-length histogram: {}", path.display()),
        Err(e) => eprintln!("{}: {e}", path.display()),
    }
}

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/bench-antmaze".to_owned());
    for h in [0.0, 90.0, 180.0, 270.0] {
        println!(
            "open floor heading {h:>5} deg: {:.3} m/s",
            open_floor_speed(h)
        );
    }
    println!(
        "turning radius at cruise speed (overshoot along +x after a +x -> +y command): {:.2} m",
        turning_radius()
    );
    corridor();
    routes_12();
    histograms(std::path::Path::new(&out));
    let maze = Maze::large();
    let path: Vec<(usize, usize)> = (1..=6).map(|c| (3, c)).collect();
    let mut times = Vec::new();
    for _ in 0..5 {
        let wps: Vec<[f64; 2]> = path[1..].iter().map(|&c| maze.cell_centre(c)).collect();
        let t = Instant::now();
        let _ = Rollout::run(
            &maze,
            maze.cell_centre((3, 1)),
            Follower::new(FollowerParams::default(), wps),
            &GaitParams::default(),
            HORIZON,
            false,
        );
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    println!(
        "512-step rollout, one thread: median {:.3} s, min {:.3} s, max {:.3} s (5 runs)",
        times[2], times[0], times[4]
    );
}
