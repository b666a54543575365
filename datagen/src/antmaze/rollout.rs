//! [`Rollout`]: one closed-loop episode of the ant following waypoints.
//!
//! Data flow per control step `t = 0..steps`: observation `o_t` ->
//! [`Follower::command`] (heading, speed) -> [`Gait::control`] (8 actions
//! `a_t`) -> [`Ant::step`] -> `o_{t+1}`. A rollout of `steps` control steps has
//! `steps + 1` observations and `steps` actions.

use super::ant::{ACT_DIM, Ant, OBS_DIM};
use super::follower::Follower;
use super::gait::{Gait, GaitParams};
use super::maze::Maze;

/// Control steps of an AntMaze episode (REFERENCE section 4).
pub const HORIZON: usize = 512;

/// The recorded episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Rollout {
    /// `steps + 1` observations (29 numbers each, layout in [`super::ant`]).
    pub observations: Vec<[f64; OBS_DIM]>,
    /// `steps` actions sent to the motors.
    pub actions: Vec<[f64; ACT_DIM]>,
}

impl Rollout {
    /// Runs `steps` control steps of an ant standing at `start` in `maze` and
    /// following `follower`, with the gait holding yaw 0.
    pub fn run(
        maze: &Maze,
        start: [f64; 2],
        mut follower: Follower,
        gait: &GaitParams,
        steps: usize,
    ) -> Rollout {
        let mut ant = Ant::new(Some(maze), start);
        let mut gait = Gait::new(gait.clone(), 0.0);
        let mut observations = Vec::with_capacity(steps + 1);
        let mut actions = Vec::with_capacity(steps);
        let mut obs = ant.observation();
        observations.push(obs);
        for _ in 0..steps {
            let (heading, speed) = follower.command([obs[0], obs[1]]);
            let a = gait.control(heading, speed, &obs);
            ant.step(&a);
            obs = ant.observation();
            observations.push(obs);
            actions.push(a);
        }
        Rollout {
            observations,
            actions,
        }
    }

    /// Torso xy of every observation.
    pub fn xy(&self) -> Vec<[f64; 2]> {
        self.observations.iter().map(|o| [o[0], o[1]]).collect()
    }

    /// Distance of the final torso xy to `goal` (m).
    pub fn final_distance(&self, goal: [f64; 2]) -> f64 {
        self.observations
            .last()
            .map(|o| ((o[0] - goal[0]).powi(2) + (o[1] - goal[1]).powi(2)).sqrt())
            .unwrap_or(f64::INFINITY)
    }
}
