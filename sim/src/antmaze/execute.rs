//! [`execute_actions`] and [`follow_path`]: run a candidate in the same
//! simulated ant the generator records demonstrations with, for evaluation.
//!
//! Both start from an episode's start state, the 29-number observation 0 of
//! a demonstration (`observations()[0]` of `vtla::episode::Demonstration`;
//! each demonstration has its own, the start is jittered per rollout). Every
//! rollout of the generator starts from a standing ant ([`Ant::new`]: torso
//! at `(x, y, 0.57)`, upright, hips 0, ankles +-1 rad, at rest), so the start
//! state is its torso xy plus that posture; a start that is not a standing ant
//! (within [`START_TOLERANCE`] in every number) is refused with
//! [`AntMazeError::UnsupportedStart`] rather than silently replaced.
//!
//! Alignment, as in the episode: observation `t` is the state before action
//! `t`, so `n` actions give `n + 1` observations and the path
//! [`Execution::xy`] is the torso xy of observations `0..n` (for 512 actions,
//! the 512 samples of the episode's `xy` array; observation 512 is left out
//! of it, as the generator does). Each action is held for one 0.05 s control
//! step of five 0.01 s physics steps ([`Ant::step`], actions clamped to
//! [-1, 1], non-finite ones read as 0).
//!
//! Replaying a stored demonstration's own actions from its start reproduces
//! its observations and `xy` bit for bit: the simulation is a fresh rapier
//! world stepped single-threaded in `f64` by the same calls in the same
//! order, and the episode stores the actions and observations as raw `f64`
//! (the test `antmaze_execute` checks it).
//!
//! [`Execution::fell_at`] is the first step at which the ant is not upright
//! ([`upright`]: torso above [`super::ant::MIN_TORSO_Z`] and its up axis above the
//! horizontal). The generator applies the same check to every rollout
//! ([`super::rollout`]) and rejects a rollout that falls.

use super::ant::{ACT_DIM, Ant, OBS_DIM, torso_xy, upright};
use super::error::{AntMazeError, Result};
use super::follower::{Follower, FollowerParams};
use super::gait::GaitParams;
use super::maze::Maze;
use super::rollout::{HORIZON, Rollout};

/// Largest difference, in any of the 29 numbers, between a start state and
/// the standing ant at its xy that [`execute_actions`] and [`follow_path`]
/// accept.
pub const START_TOLERANCE: f64 = 1e-9;

/// An executed candidate.
#[derive(Clone, Debug, PartialEq)]
pub struct Execution {
    /// Torso xy of observations `0..n` (`n` = the number of actions): the
    /// episode's `xy` alignment.
    pub xy: Vec<[f64; 2]>,
    /// The `n + 1` observations (layout in [`super::ant`]).
    pub observations: Vec<[f64; OBS_DIM]>,
    /// The `n` actions applied.
    pub actions: Vec<[f64; ACT_DIM]>,
    /// The first step whose observation is not [`upright`] (`None`: upright
    /// throughout).
    pub fell_at: Option<usize>,
}

impl Execution {
    pub(super) fn new(
        observations: Vec<[f64; OBS_DIM]>,
        actions: Vec<[f64; ACT_DIM]>,
    ) -> Execution {
        let n = actions.len();
        Execution {
            xy: torso_xy(&observations[..n]),
            fell_at: observations.iter().position(|o| !upright(o)),
            observations,
            actions,
        }
    }

    /// Whether the ant stayed upright at every step.
    pub fn upright(&self) -> bool {
        self.fell_at.is_none()
    }
}

/// The standing ant at `start`'s xy in `maze`, after checking that `start`
/// is that ant's observation.
pub(super) fn standing_ant(maze: &Maze, start: &[f64; OBS_DIM]) -> Result<Ant> {
    let ant = Ant::new(Some(maze), [start[0], start[1]]);
    let fresh = ant.observation();
    if let Some(i) = (0..OBS_DIM).find(|&i| {
        let d = (fresh[i] - start[i]).abs();
        d.is_nan() || d > START_TOLERANCE
    }) {
        return Err(AntMazeError::UnsupportedStart {
            index: i,
            value: start[i],
            standing: fresh[i],
        });
    }
    Ok(ant)
}

/// Runs `actions` (a candidate's 512 x 8, or any number) open loop in the
/// maze's ant from `start`.
pub fn execute_actions(
    maze: &Maze,
    start: &[f64; OBS_DIM],
    actions: &[[f64; ACT_DIM]],
) -> Result<Execution> {
    let mut ant = standing_ant(maze, start)?;
    let mut observations = Vec::with_capacity(actions.len() + 1);
    observations.push(ant.observation());
    for a in actions {
        ant.step(a);
        observations.push(ant.observation());
    }
    Ok(Execution::new(observations, actions.to_vec()))
}

/// Spacing (m) of the waypoints [`follow_path`] keeps of a path: half a
/// cell, so the follower steers through every cell the path crosses.
pub const FOLLOW_SPACING: f64 = 2.0;

/// The points of `path` kept as waypoints: greedily from the first, each
/// point at least `spacing` from the last one kept, and always the last
/// point. A dense path (512 samples, a few centimetres apart while the ant
/// is slow) would otherwise turn every sample into a waypoint, and the
/// follower's braking before turns would read the sway between samples as
/// sharp turns.
pub fn thin_path(path: &[[f64; 2]], spacing: f64) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(path.len());
    for (i, &p) in path.iter().enumerate() {
        let far = out
            .last()
            .is_none_or(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= spacing);
        if far || i + 1 == path.len() {
            out.push(p);
        }
    }
    out
}

/// Follows the xy `path` (a candidate's 512 samples, or any waypoints) for
/// [`HORIZON`] control steps from `start` with the generator's controller:
/// [`Follower`] (steer at the current waypoint, take the next within
/// `switch_radius`, slow down and stop at the last) driving the [`super::Gait`]
/// with yaw 0, as [`Rollout::run`] does for the demonstrations (which follow
/// jittered cell centres instead), through the points [`thin_path`] keeps
/// [`FOLLOW_SPACING`] apart. The follower tracks the path's geometry,
/// not its timing. `follower` and `gait` are the dataset's settings
/// (`dataset.toml` `[antmaze.follower]`, `[antmaze.gait]`; defaults
/// [`FollowerParams::default`], [`GaitParams::default`]).
pub fn follow_path(
    maze: &Maze,
    start: &[f64; OBS_DIM],
    path: &[[f64; 2]],
    follower: &FollowerParams,
    gait: &GaitParams,
) -> Result<Execution> {
    standing_ant(maze, start)?;
    let r = Rollout::run(
        maze,
        [start[0], start[1]],
        Follower::new(follower.clone(), thin_path(path, FOLLOW_SPACING)),
        gait,
        HORIZON,
        false,
    );
    Ok(Execution::new(r.observations, r.actions))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples 0.1 m apart along x from 0 to 2.1 m, thinned at 0.45 m:
    /// every fifth sample (0.5 m apart) and the last one.
    #[test]
    fn thin_path_keeps_points_a_spacing_apart_and_the_end() {
        let path: Vec<[f64; 2]> = (0..=21).map(|k| [0.1 * k as f64, 0.0]).collect();
        let kept: Vec<f64> = thin_path(&path, 0.45).iter().map(|p| p[0]).collect();
        let want = [0.0, 0.5, 1.0, 1.5, 2.0, 2.1];
        assert_eq!(kept.len(), want.len(), "{kept:?}");
        for (k, w) in kept.iter().zip(want) {
            assert!((k - w).abs() < 1e-9, "{kept:?}");
        }
        assert!(thin_path(&[], 0.45).is_empty());
    }

    #[test]
    fn a_start_that_is_not_a_standing_ant_is_refused() {
        let maze = Maze::large();
        let [x, y] = maze.cell_centre((1, 1));
        let mut start = Ant::new(Some(&maze), [x, y]).observation();
        assert!(execute_actions(&maze, &start, &[[0.0; ACT_DIM]; 2]).is_ok());
        start[21] = 0.5; // a moving hip
        assert!(matches!(
            execute_actions(&maze, &start, &[]),
            Err(AntMazeError::UnsupportedStart { index: 21, .. })
        ));
    }
}
