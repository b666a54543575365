//! [`Follower`]: waypoint following for the ant.
//!
//! The waypoints are cell centres of a planned cell path; intermediate ones get
//! a small uniform jitter ([`FollowerParams::jitter`]), the final one (the goal)
//! none. The follower steers straight at the current waypoint and switches to
//! the next one once within [`FollowerParams::switch_radius`] (0.45 m, the
//! reference value). At the last waypoint it slows down inside
//! [`FollowerParams::slow_radius`] and stands still inside
//! [`FollowerParams::stop_radius`], so that the rollout ends at the goal.

use rand::Rng;

use super::maze::{Cell, Maze};

/// Follower parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FollowerParams {
    /// Distance at which the next waypoint is taken (m) (default: 0.45).
    pub switch_radius: f64,
    /// Half-width of the uniform jitter of intermediate waypoints (m) (default: 0.25).
    pub jitter: f64,
    /// Distance to the final waypoint below which the speed command falls (m) (default: 1.0).
    pub slow_radius: f64,
    /// Distance to the final waypoint below which the ant stands (m) (default: 0.15).
    pub stop_radius: f64,
    /// Smallest speed command while moving towards the final waypoint (default: 0.3).
    pub min_speed: f64,
}

impl Default for FollowerParams {
    fn default() -> Self {
        FollowerParams {
            switch_radius: 0.45,
            jitter: 0.25,
            slow_radius: 1.0,
            stop_radius: 0.15,
            min_speed: 0.3,
        }
    }
}

/// Waypoint follower state.
#[derive(Clone, Debug)]
pub struct Follower {
    /// Parameters.
    pub params: FollowerParams,
    waypoints: Vec<[f64; 2]>,
    current: usize,
}

impl Follower {
    /// A follower through `waypoints` (world xy); the last one is the goal.
    pub fn new(params: FollowerParams, waypoints: Vec<[f64; 2]>) -> Self {
        Follower {
            params,
            waypoints,
            current: 0,
        }
    }

    /// Waypoints for a cell path: the centres of `path[1..]` with jitter drawn
    /// from `rng` on every cell except those in `exact` (goals) and the last.
    pub fn waypoints_for(
        maze: &Maze,
        path: &[Cell],
        exact: &[Cell],
        jitter: f64,
        rng: &mut impl Rng,
    ) -> Vec<[f64; 2]> {
        let n = path.len();
        path.iter()
            .enumerate()
            .skip(1)
            .map(|(i, &cell)| {
                let [x, y] = maze.cell_centre(cell);
                if i + 1 == n || exact.contains(&cell) || jitter <= 0.0 {
                    [x, y]
                } else {
                    [
                        x + rng.random_range(-jitter..=jitter),
                        y + rng.random_range(-jitter..=jitter),
                    ]
                }
            })
            .collect()
    }

    /// The waypoints.
    pub fn waypoints(&self) -> &[[f64; 2]] {
        &self.waypoints
    }

    /// Index of the waypoint being approached.
    pub fn current(&self) -> usize {
        self.current
    }

    /// Heading (rad, world frame) and speed in [0, 1] for torso position `xy`.
    pub fn command(&mut self, xy: [f64; 2]) -> (f64, f64) {
        let Some(last) = self.waypoints.len().checked_sub(1) else {
            return (0.0, 0.0);
        };
        loop {
            let w = self.waypoints[self.current];
            let d = ((w[0] - xy[0]).powi(2) + (w[1] - xy[1]).powi(2)).sqrt();
            if self.current < last && d < self.params.switch_radius {
                self.current += 1;
                continue;
            }
            let heading = (w[1] - xy[1]).atan2(w[0] - xy[0]);
            if self.current < last {
                return (heading, 1.0);
            }
            let p = &self.params;
            let speed = if d < p.stop_radius {
                0.0
            } else {
                (d / p.slow_radius).clamp(p.min_speed, 1.0)
            };
            return (heading, speed);
        }
    }
}
