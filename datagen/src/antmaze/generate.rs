//! [`generate_record`] and [`Summary`]: per-record generation and its statistics.
//!
//! Record `i` of a dataset with seed `s` draws every random choice from
//! [`record_rng`]`(s, i)`; its family is `i mod 4`. Steps: sample a
//! [`TaskPlan`] -> waypoints (jittered cell centres) -> a 512-step [`Rollout`]
//! from the start cell's centre plus uniform +-1 m ([`START_NOISE`]) in x and
//! y -> keep it if the ant stayed upright, never got stuck and ended within
//! [`GOAL_TOLERANCE`] of the goal -> calibrate the formula on the first kept
//! rollout -> keep it if its exact robustness is > 0. Further rollouts (up to
//! [`GenerateConfig::rollouts_per_record`] in all, until
//! [`GenerateConfig::demos_per_record`] demonstrations are verified) follow a
//! route re-planned with fresh A* modes (one that differs from the routes
//! already tried when the modes give one), fresh jitter and a fresh start, and
//! are verified against the same formula. Every rollout is counted in the
//! record's [`RolloutCounts`] (falls, stuck, missed goals, wall contacts),
//! which `summary.json` adds up. The dataset driver (`crate::episode::generate`) runs records in parallel with
//! rayon; the output does not depend on the thread count.

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::seed::record_rng;
use crate::summary::{RecordTally, RolloutCounts, Summary};

use vtla::eval::antmaze_robustness;
use vtla::stl::Formula;

use super::calibrate::{LAST_STEP, antmaze_aps, calibrate};
use super::follower::{Follower, FollowerParams};
use super::gait::GaitParams;
use super::maze::{Cell, Maze};
use super::record::{AntRecord, Demonstration};
use super::rollout::{HORIZON, Rollout};
use super::tasks::{Family, TaskPlan};

/// A rollout is kept only if it ends this close to the goal centre (m).
pub const GOAL_TOLERANCE: f64 = 0.35;

/// Half-width of the uniform start noise around the start cell's centre,
/// in x and in y (m; docs/reference.md section 4).
pub const START_NOISE: f64 = 1.0;

/// Generation settings.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerateConfig {
    /// Dataset seed (default: 0).
    pub seed: u64,
    /// Number of records (default: 100).
    pub records: u64,
    /// Verified demonstrations wanted per record (default: 2).
    pub demos_per_record: usize,
    /// Most rollouts run for one record (default: 4).
    pub rollouts_per_record: usize,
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
            demos_per_record: 2,
            rollouts_per_record: 4,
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
    /// The ant fell (torso too low or flipped) during the rollout.
    Fell,
    /// The ant got stuck (at a wall) far from the goal.
    Stuck,
    /// The rollout did not end within the tolerance of the goal.
    MissedGoal,
    /// The trace missed a region the formula needs.
    Uncalibrated,
    /// The calibrated formula has robustness <= 0 on the rollout.
    Unverified,
}

impl Failure {
    /// The failure's key in the tallies and `summary.json` (its snake_case
    /// name: `no_plan`, `missed_goal`, ...); the Panda counterpart is
    /// [`crate::panda::Failure::key`].
    pub fn key(self) -> String {
        crate::episode::serde_name(&self)
    }
}

/// The result of one record.
#[derive(Clone, Debug, PartialEq)]
pub struct AntOutcome {
    /// Record index.
    pub index: u64,
    /// Family.
    pub family: Family,
    /// The record, when at least one demonstration was verified.
    pub record: Option<AntRecord>,
    /// Why the first rollout failed, for a record without a demonstration.
    pub failure: Option<Failure>,
    /// What happened to the record's rollouts.
    pub rollouts: RolloutCounts,
    /// Planned route length (cell moves) of the record's plan (0 without a plan).
    pub route_moves: usize,
}

fn demo_of(plan: &TaskPlan, r: &Rollout, route: &[Cell], rho: f64) -> Demonstration {
    let goal = plan.objects_goal_xy();
    Demonstration {
        xy: r.xy()[..=LAST_STEP as usize].to_vec(),
        observations: r.observations.clone(),
        actions: r.actions.clone(),
        route: route.iter().map(|&(a, b)| [a, b]).collect(),
        robustness: rho,
        final_distance: r.final_distance(goal),
    }
}

/// The start xy of a rollout from `cell`: its centre plus uniform
/// +-[`START_NOISE`] in x and y.
pub fn start_position(maze: &Maze, cell: Cell, rng: &mut impl Rng) -> [f64; 2] {
    let [x, y] = maze.cell_centre(cell);
    [
        x + rng.random_range(-START_NOISE..=START_NOISE),
        y + rng.random_range(-START_NOISE..=START_NOISE),
    ]
}

fn run_route(
    maze: &Maze,
    plan: &TaskPlan,
    route: &[Cell],
    cfg: &GenerateConfig,
    rng: &mut impl Rng,
) -> Rollout {
    let wps = Follower::waypoints_for(maze, route, &plan.visits, cfg.follower.jitter, rng);
    let exact = route[1..].iter().map(|c| plan.visits.contains(c)).collect();
    let start = start_position(maze, plan.start, rng);
    Rollout::run(
        maze,
        start,
        Follower::new(cfg.follower.clone(), wps).with_exact(exact),
        &cfg.gait,
        HORIZON,
        true,
    )
}

/// Counts `r` into `counts` and says why it cannot be a demonstration.
fn check_rollout(r: &Rollout, goal: [f64; 2], counts: &mut RolloutCounts) -> Option<Failure> {
    counts.run += 1;
    counts.wall_contact_steps += r.wall_contact_steps as u64;
    counts.with_wall_contact += u64::from(r.wall_contact_steps > 0);
    if r.fell_at.is_some() {
        counts.fell += 1;
        Some(Failure::Fell)
    } else if r.stuck_at.is_some() {
        counts.stuck += 1;
        Some(Failure::Stuck)
    } else if r.final_distance(goal) >= GOAL_TOLERANCE {
        counts.missed_goal += 1;
        Some(Failure::MissedGoal)
    } else {
        None
    }
}

/// Generates record `index` (deterministic in `(cfg.seed, index)`).
pub fn generate_record(maze: &Maze, cfg: &GenerateConfig, index: u64) -> AntOutcome {
    let mut rng = record_rng(cfg.seed, index);
    let family = Family::ALL[(index % 4) as usize];
    let mut counts = RolloutCounts::default();
    let Some(plan) = TaskPlan::sample(maze, family, &mut rng) else {
        return AntOutcome {
            index,
            family,
            record: None,
            failure: Some(Failure::NoPlan),
            rollouts: counts,
            route_moves: 0,
        };
    };
    let goal = plan.objects_goal_xy();
    let aps = antmaze_aps(&plan.objects);
    let mut formula: Option<Formula> = None;
    let mut first_failure = None;
    let mut demos = Vec::new();
    let mut tried: Vec<Vec<Cell>> = Vec::new();
    for attempt in 0..cfg.rollouts_per_record.max(1) {
        if demos.len() >= cfg.demos_per_record.max(1) {
            break;
        }
        let route = if attempt == 0 {
            plan.route.clone()
        } else {
            match plan.reroute(maze, &tried, &mut rng) {
                Some(r) => r,
                None => plan.route.clone(),
            }
        };
        let r = run_route(maze, &plan, &route, cfg, &mut rng);
        tried.push(route.clone());
        if let Some(f) = check_rollout(&r, goal, &mut counts) {
            tracing::debug!(index, attempt, ?f, "rollout rejected");
            first_failure.get_or_insert(f);
            continue;
        }
        let xy = r.xy();
        let xy = &xy[..=LAST_STEP as usize];
        if formula.is_none() {
            match calibrate(&plan, xy, &mut rng) {
                Some(f) => formula = Some(f),
                None => {
                    first_failure.get_or_insert(Failure::Uncalibrated);
                    continue;
                }
            }
        }
        let Some(f) = formula.as_ref() else { continue };
        let rho = antmaze_robustness(f, &aps, xy);
        if rho <= 0.0 {
            tracing::debug!(index, rho, %f, "calibrated formula not satisfied");
            first_failure.get_or_insert(Failure::Unverified);
            if demos.is_empty() {
                // calibrate again on the next kept rollout
                formula = None;
            }
            continue;
        }
        demos.push(demo_of(&plan, &r, &route, rho));
    }
    let route_moves = plan.route.len().saturating_sub(1);
    let (Some(formula), false) = (formula, demos.is_empty()) else {
        return AntOutcome {
            index,
            family,
            record: None,
            failure: first_failure.or(Some(Failure::MissedGoal)),
            rollouts: counts,
            route_moves,
        };
    };
    let goal_cell = plan.goal();
    AntOutcome {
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
        rollouts: counts,
        route_moves,
    }
}

/// The shared [`Summary`] of `outcomes`; `seconds` is the total wall-clock time.
pub fn summarize(outcomes: &[AntOutcome], seconds: f64) -> Summary {
    let tallies = outcomes.iter().map(|o| RecordTally {
        family: o.family.code(),
        demos: o.record.as_ref().map_or(0, |r| r.demos.len() as u64),
        failure: o.failure.map(Failure::key),
        rejected_scenes: 0,
        rollouts: o.rollouts,
    });
    Summary::new(tallies, &Family::ALL.map(Family::name), seconds)
}
