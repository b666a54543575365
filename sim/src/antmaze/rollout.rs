//! [`Rollout`]: one closed-loop episode of the ant following waypoints, with
//! its health checks.
//!
//! Data flow per control step `t = 0..steps`: observation `o_t` ->
//! [`Follower::command`] (heading, speed from the torso xy and velocity) ->
//! [`Gait::control`] (8 actions `a_t`) -> [`Ant::step`] -> `o_{t+1}`. A
//! rollout of `steps` control steps has `steps + 1` observations and `steps`
//! actions.
//!
//! Every step is checked:
//! - upright ([`upright`]: torso above [`super::execute::MIN_TORSO_Z`] and its
//!   up axis above the horizontal); the first step that is not is
//!   [`Rollout::fell_at`];
//! - stuck: the torso more than [`STUCK_GOAL_RADIUS`] from the final
//!   waypoint and, throughout the last [`STUCK_STEPS`] steps, within
//!   [`STUCK_DISTANCE`] of where it was at their start (a turn back at a
//!   reversal moves it farther) ([`Rollout::stuck_at`]);
//! - wall contact: steps in which a part of the ant touched a wall
//!   ([`Ant::touched_wall`]) are counted in [`Rollout::wall_contact_steps`].
//!
//! With `stop_early` the rollout ends at the first fall or stuck step (the
//! generator rejects it anyway).

use super::ant::{ACT_DIM, Ant, OBS_DIM, torso_xy, upright};
use super::follower::Follower;
use super::gait::{Gait, GaitParams};
use super::maze::Maze;

/// Control steps of an AntMaze episode (docs/reference.md section 4).
pub const HORIZON: usize = 512;

/// Window of the stuck check (control steps; 3 s).
pub const STUCK_STEPS: usize = 60;

/// Least excursion (m) of the torso from its position [`STUCK_STEPS`] steps
/// earlier of an ant that is not stuck.
pub const STUCK_DISTANCE: f64 = 0.3;

/// Beyond this distance (m) from the final waypoint a standing ant is stuck
/// (closer, it is arriving or holding).
pub const STUCK_GOAL_RADIUS: f64 = 1.0;

/// The recorded episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Rollout {
    /// `steps + 1` observations (29 numbers each, layout in [`super::ant`];
    /// fewer when stopped early).
    pub observations: Vec<[f64; OBS_DIM]>,
    /// `steps` actions sent to the motors (fewer when stopped early).
    pub actions: Vec<[f64; ACT_DIM]>,
    /// First observation index at which the ant was not upright.
    pub fell_at: Option<usize>,
    /// First observation index at which the ant was stuck.
    pub stuck_at: Option<usize>,
    /// Control steps in which the ant touched a wall.
    pub wall_contact_steps: usize,
}

impl Rollout {
    /// Runs `steps` control steps of an ant standing at `start` in `maze` and
    /// following `follower`, with the gait holding yaw 0; with `stop_early`
    /// it ends at the first fall or stuck step.
    pub fn run(
        maze: &Maze,
        start: [f64; 2],
        mut follower: Follower,
        gait: &GaitParams,
        steps: usize,
        stop_early: bool,
    ) -> Rollout {
        let goal = follower.waypoints().last().copied().unwrap_or(start);
        let steer =
            |_: usize, obs: &[f64; OBS_DIM]| follower.command([obs[0], obs[1]], [obs[15], obs[16]]);
        Self::run_with(maze, start, goal, steer, gait, steps, stop_early)
    }

    /// [`Rollout::run`] with any controller: `steer(t, o_t)` gives the gait's
    /// heading and speed at control step `t`; `goal` is the point the stuck
    /// check measures the distance to.
    pub fn run_with(
        maze: &Maze,
        start: [f64; 2],
        goal: [f64; 2],
        mut steer: impl FnMut(usize, &[f64; OBS_DIM]) -> (f64, f64),
        gait: &GaitParams,
        steps: usize,
        stop_early: bool,
    ) -> Rollout {
        let mut ant = Ant::new(Some(maze), start);
        let mut gait = Gait::new(gait.clone(), 0.0);
        let mut observations = Vec::with_capacity(steps + 1);
        let mut actions = Vec::with_capacity(steps);
        let mut obs = ant.observation();
        observations.push(obs);
        let (mut fell_at, mut stuck_at, mut wall_contact_steps) = (None, None, 0);
        for t in 0..steps {
            let (heading, speed) = steer(t, &obs);
            let a = gait.control(heading, speed, &obs);
            ant.step(&a);
            obs = ant.observation();
            observations.push(obs);
            actions.push(a);
            wall_contact_steps += usize::from(ant.touched_wall());
            if fell_at.is_none() && !upright(&obs) {
                fell_at = Some(t + 1);
            }
            if stuck_at.is_none() && t + 1 >= STUCK_STEPS {
                // the farthest the torso got from where it was STUCK_STEPS ago
                let window = &observations[t + 1 - STUCK_STEPS..];
                let past = window[0];
                let moved = window
                    .iter()
                    .map(|o| (o[0] - past[0]).hypot(o[1] - past[1]))
                    .fold(0.0, f64::max);
                let to_goal = (obs[0] - goal[0]).hypot(obs[1] - goal[1]);
                if moved < STUCK_DISTANCE && to_goal > STUCK_GOAL_RADIUS {
                    stuck_at = Some(t + 1);
                }
            }
            if stop_early && (fell_at.is_some() || stuck_at.is_some()) {
                break;
            }
        }
        Rollout {
            observations,
            actions,
            fell_at,
            stuck_at,
            wall_contact_steps,
        }
    }

    /// Torso xy of observations `0..n` (`n` = the number of actions): the
    /// episode's `xy` alignment, as [`super::Execution::xy`] (observation `n`,
    /// the state after the last action, is left out).
    pub fn xy(&self) -> Vec<[f64; 2]> {
        torso_xy(&self.observations[..self.actions.len()])
    }

    /// Distance of the final torso xy to `goal` (m).
    pub fn final_distance(&self, goal: [f64; 2]) -> f64 {
        self.observations
            .last()
            .map(|o| ((o[0] - goal[0]).powi(2) + (o[1] - goal[1]).powi(2)).sqrt())
            .unwrap_or(f64::INFINITY)
    }

    /// First control step at which the torso was within `radius` of `goal`.
    pub fn arrival(&self, goal: [f64; 2], radius: f64) -> Option<usize> {
        self.observations
            .iter()
            .position(|o| (o[0] - goal[0]).hypot(o[1] - goal[1]) < radius)
    }
}
