//! [`generate_record`] and [`Summary`]: per-record generation and its statistics.
//!
//! Record `i` of a dataset with seed `s` draws every random choice from
//! [`record_rng`]`(s, i)`; its family is `i mod 4`. Steps: sample a
//! [`TaskPlan`] -> waypoints (jittered cell centres) -> a 512-step [`Rollout`]
//! -> keep it if it ends within [`GOAL_TOLERANCE`] of the goal -> calibrate the
//! formula -> keep it if its exact robustness is > 0. Further demonstrations
//! (`demos_per_record > 1`) re-plan the route with fresh A* modes and jitter
//! and are verified against the same formula. [`generate`] runs records in
//! parallel with rayon; the output does not depend on the thread count.

use std::time::Instant;

use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::seed::record_rng;
use crate::summary::{RecordTally, Summary};

use vtla::eval::antmaze_robustness;

use super::calibrate::{LAST_STEP, antmaze_aps, calibrate};
use super::follower::{Follower, FollowerParams};
use super::gait::GaitParams;
use super::maze::Maze;
use super::record::{AntRecord, Demo};
use super::rollout::{HORIZON, Rollout};
use super::tasks::{Family, TaskPlan};

/// A rollout is kept only if it ends this close to the goal centre (m).
pub const GOAL_TOLERANCE: f64 = 0.35;

/// Generation settings.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerateConfig {
    /// Dataset seed (default: 0).
    pub seed: u64,
    /// Number of records (default: 100).
    pub records: u64,
    /// Rollouts tried per record; each verified one is a demo (default: 1).
    pub demos_per_record: usize,
    /// Gait parameters (default: [`GaitParams::default`]).
    pub gait: GaitParams,
    /// Follower parameters (default: [`FollowerParams::default`]).
    pub follower: FollowerParams,
}

impl Default for GenerateConfig {
    fn default() -> Self {
        GenerateConfig {
            seed: 0,
            records: 100,
            demos_per_record: 1,
            gait: GaitParams::default(),
            follower: FollowerParams::default(),
        }
    }
}

/// Why a record has no demonstration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    /// No plan could be sampled.
    NoPlan,
    /// The rollout did not end within the tolerance of the goal.
    MissedGoal,
    /// The trace missed a region the formula needs.
    Uncalibrated,
    /// The calibrated formula has robustness <= 0 on the rollout.
    Unverified,
}

/// The result of one record.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Record index.
    pub index: u64,
    /// Family.
    pub family: Family,
    /// The record, when at least one demonstration was verified.
    pub record: Option<AntRecord>,
    /// Why the first rollout failed, if it did.
    pub failure: Option<Failure>,
}

fn demo_of(plan: &TaskPlan, r: &Rollout, route: &[(usize, usize)], rho: f64) -> Demo {
    let goal = plan.objects_goal_xy();
    Demo {
        xy: r.xy()[..=LAST_STEP as usize].to_vec(),
        observations: r.observations.clone(),
        actions: r.actions.clone(),
        route: route.iter().map(|&(a, b)| [a, b]).collect(),
        robustness: rho,
        final_distance: r.final_distance(goal),
    }
}

fn run_route(
    maze: &Maze,
    plan: &TaskPlan,
    route: &[(usize, usize)],
    cfg: &GenerateConfig,
    rng: &mut impl Rng,
) -> Rollout {
    let wps = Follower::waypoints_for(maze, route, &plan.visits, cfg.follower.jitter, rng);
    let [x, y] = maze.cell_centre(plan.start);
    let start = [
        x + rng.random_range(-0.5..=0.5),
        y + rng.random_range(-0.5..=0.5),
    ];
    Rollout::run(
        maze,
        start,
        Follower::new(cfg.follower.clone(), wps),
        &cfg.gait,
        HORIZON,
    )
}

/// Generates record `index` (deterministic in `(cfg.seed, index)`).
pub fn generate_record(maze: &Maze, cfg: &GenerateConfig, index: u64) -> Outcome {
    let mut rng = record_rng(cfg.seed, index);
    let family = Family::ALL[(index % 4) as usize];
    let fail = |f| Outcome {
        index,
        family,
        record: None,
        failure: Some(f),
    };
    let Some(plan) = TaskPlan::sample(maze, family, &mut rng) else {
        return fail(Failure::NoPlan);
    };
    let goal = plan.objects_goal_xy();
    let first = run_route(maze, &plan, &plan.route, cfg, &mut rng);
    if first.final_distance(goal) >= GOAL_TOLERANCE {
        tracing::debug!(index, "rollout missed the goal");
        return fail(Failure::MissedGoal);
    }
    let xy = first.xy();
    let Some(formula) = calibrate(&plan, &xy[..=LAST_STEP as usize], &mut rng) else {
        return fail(Failure::Uncalibrated);
    };
    let aps = antmaze_aps(&plan.objects);
    let rho = antmaze_robustness(&formula, &aps, &xy[..=LAST_STEP as usize]);
    if rho <= 0.0 {
        tracing::debug!(index, rho, %formula, "calibrated formula not satisfied");
        return fail(Failure::Unverified);
    }
    let mut demos = vec![demo_of(&plan, &first, &plan.route, rho)];
    for _ in 1..cfg.demos_per_record {
        let Some(route) = plan.reroute(maze, &mut rng) else {
            continue;
        };
        let r = run_route(maze, &plan, &route, cfg, &mut rng);
        if r.final_distance(goal) >= GOAL_TOLERANCE {
            continue;
        }
        let rho = antmaze_robustness(&formula, &aps, &r.xy()[..=LAST_STEP as usize]);
        if rho > 0.0 {
            demos.push(demo_of(&plan, &r, &route, rho));
        }
    }
    let goal_cell = plan.goal();
    Outcome {
        index,
        family,
        record: Some(AntRecord {
            index,
            seed: cfg.seed,
            family,
            family_code: family.code(),
            formula: formula.to_string(),
            objects: plan.objects.clone(),
            start_cell: [plan.start.0, plan.start.1],
            goal_cell: [goal_cell.0, goal_cell.1],
            demos,
        }),
        failure: None,
    }
}

/// Failure reason as written in `summary.json`.
fn failure_name(f: Failure) -> String {
    serde_json::to_value(f)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default()
}

/// The shared [`Summary`] of `outcomes`; `seconds` is the total wall-clock time.
pub fn summarize(outcomes: &[Outcome], seconds: f64) -> Summary {
    let tallies = outcomes.iter().map(|o| RecordTally {
        family: o.family.code() as u8,
        demos: o.record.as_ref().map_or(0, |r| r.demos.len() as u64),
        failure: o.failure.map(failure_name),
        rejected_scenes: 0,
    });
    Summary::new(tallies, &Family::ALL.map(Family::name), seconds)
}

/// Generates all records of `cfg` in parallel (rayon's current pool), calling
/// `progress` once per finished record; outcomes are in index order.
pub fn generate(cfg: &GenerateConfig, progress: &(dyn Fn() + Sync)) -> (Vec<Outcome>, Summary) {
    let maze = Maze::large();
    let t0 = Instant::now();
    let outcomes: Vec<Outcome> = (0..cfg.records)
        .into_par_iter()
        .map(|i| {
            let o = generate_record(&maze, cfg, i);
            progress();
            o
        })
        .collect();
    let summary = summarize(&outcomes, t0.elapsed().as_secs_f64());
    tracing::info!(
        records = summary.records,
        solved = summary.solved,
        "antmaze generation done"
    );
    (outcomes, summary)
}
