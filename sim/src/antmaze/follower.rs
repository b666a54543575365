//! [`Follower`]: waypoint following for the ant, with braking before turns
//! and a hold at the goal.
//!
//! The waypoints are cell centres of a planned cell path; intermediate ones get
//! a small uniform jitter ([`FollowerParams::jitter`]), the final one (the goal)
//! none. The follower steers at the current waypoint and switches to the next
//! one once within [`FollowerParams::switch_radius`] (0.45 m, the reference
//! value).
//!
//! # Control law
//! With `p` the torso position, `v` its velocity low-passed with the time
//! constant [`FollowerParams::velocity_filter`] (a trotting torso sways
//! sideways at up to 2 m/s within each stride), `w` the current waypoint,
//! `d = |w - p|`:
//! - the speed the ant may have on reaching `w` is `v_end`: 0 at the last
//!   waypoint; otherwise a function of the turn angle `theta` at `w` (between
//!   the segment into `w` and the one out of it), piecewise linear from
//!   [`FollowerParams::cruise_speed`] at 0 deg through
//!   [`FollowerParams::corner_speed`] at 90 deg to
//!   [`FollowerParams::reverse_speed`] at 180 deg;
//! - the speed limit is `v_lim = min(cruise, sqrt(v_end^2 + 2 brake max(0,
//!   d - r)))` (`r` the switch radius, or the stop radius at the last
//!   waypoint), and at the last waypoint also `cruise d / slow_radius`;
//! - within [`FollowerParams::lookahead`] `L` of an intermediate waypoint the
//!   ant steers at the point `L - d` beyond it on the next segment (it cuts
//!   the corner) when the turn there is at most 120 degrees, with the
//!   smaller [`FollowerParams::exact_lookahead`] at waypoints marked exact
//!   ([`Follower::with_exact`]: goals, whose 1 m regions must be entered),
//!   else at `w`; `e` is the unit direction to that point; a waypoint is also
//!   passed once the ant is within `L` of it and beyond the line through it
//!   perpendicular to the next segment;
//! - the desired velocity is `v_des = v_lim e` and the command vector
//!   `u = (v_des + velocity_gain (v_des - v)) / cruise`: the gait is sent
//!   heading `atan2(u)` and speed `min(|u|, 1)`, so with a positive gain an
//!   ant that is too fast is driven against its motion (it brakes with its
//!   legs);
//! - at the last waypoint, once within [`FollowerParams::stop_radius`], the
//!   follower holds (speed 0: the gait stands with its standing gains) until
//!   the torso drifts beyond [`FollowerParams::hold_radius`]; outside the hold
//!   the speed is at least [`FollowerParams::min_speed`].

use rand::Rng;

use super::maze::{Cell, Maze};

/// The sharpest turn (rad, 120 degrees) whose corner the follower cuts.
pub const CUT_MAX_TURN: f64 = 2.0 * std::f64::consts::FRAC_PI_3;

/// Follower parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FollowerParams {
    /// Distance at which the next waypoint is taken (m) (default: 0.45).
    pub switch_radius: f64,
    /// Half-width of the uniform jitter of intermediate waypoints (m) (default: 0.25).
    pub jitter: f64,
    /// Top speed asked for, and the scale of the speed command (m/s) (default: 3.5).
    pub cruise_speed: f64,
    /// Speed allowed at a 90 degree turn (m/s) (default: 3.0).
    pub corner_speed: f64,
    /// Speed allowed at a reversal (180 degree turn) (m/s) (default: 0.5).
    pub reverse_speed: f64,
    /// Deceleration the speed limit assumes (m/s^2) (default: 4.0).
    pub brake: f64,
    /// Gain of the velocity error in the command (default: 0.0).
    pub velocity_gain: f64,
    /// Time constant of the first-order low-pass filter on the measured
    /// velocity (s; 0 = unfiltered) (default: 0.5).
    pub velocity_filter: f64,
    /// Corner cutting: within this distance `L` of an intermediate waypoint
    /// `w` the ant steers at `w + (L - d) u`, `u` the unit direction on to the
    /// next waypoint (m; 0 = steer at the waypoint itself) (default: 2.0).
    pub lookahead: f64,
    /// The look-ahead at waypoints marked exact ([`Follower::with_exact`]):
    /// small enough that the ant still passes well inside their 1 m goal
    /// regions (m) (default: 0.8).
    pub exact_lookahead: f64,
    /// Distance to the final waypoint below which the speed limit falls
    /// linearly to 0 (m) (default: 1.0).
    pub slow_radius: f64,
    /// Distance to the final waypoint below which the ant holds still (m) (default: 0.15).
    pub stop_radius: f64,
    /// Distance to the final waypoint beyond which a hold is given up (m) (default: 0.3).
    pub hold_radius: f64,
    /// Smallest speed command towards the final waypoint outside a hold (default: 0.1).
    pub min_speed: f64,
}

impl Default for FollowerParams {
    fn default() -> Self {
        FollowerParams {
            switch_radius: 0.45,
            jitter: 0.25,
            cruise_speed: 3.5,
            corner_speed: 3.0,
            reverse_speed: 0.5,
            brake: 4.0,
            velocity_gain: 0.0,
            velocity_filter: 0.5,
            lookahead: 2.0,
            exact_lookahead: 0.8,
            slow_radius: 1.0,
            stop_radius: 0.15,
            hold_radius: 0.3,
            min_speed: 0.1,
        }
    }
}

impl FollowerParams {
    /// The speed allowed on reaching a waypoint where the path turns by
    /// `theta` (rad, in [0, pi]).
    pub fn turn_speed(&self, theta: f64) -> f64 {
        let half = std::f64::consts::FRAC_PI_2;
        let theta = theta.abs().min(std::f64::consts::PI);
        if theta <= half {
            self.cruise_speed + (self.corner_speed - self.cruise_speed) * theta / half
        } else {
            self.corner_speed + (self.reverse_speed - self.corner_speed) * (theta - half) / half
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
    holding: bool,
    velocity: [f64; 2],
    /// Waypoints the ant must pass within the switch radius (no corner cutting).
    exact: Vec<bool>,
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

impl Follower {
    /// A follower through `waypoints` (world xy); the last one is the goal.
    pub fn new(params: FollowerParams, waypoints: Vec<[f64; 2]>) -> Self {
        Follower {
            params,
            waypoints,
            current: 0,
            holding: false,
            velocity: [0.0; 2],
            exact: Vec::new(),
        }
    }

    /// Marks the waypoints with `exact[k]` true as ones the ant must pass
    /// within the switch radius: their corners are not cut (goal regions of
    /// radius 1 m must be entered).
    #[must_use]
    pub fn with_exact(mut self, exact: Vec<bool>) -> Self {
        self.exact = exact;
        self
    }

    /// The look-ahead with which the corner at waypoint `k` is cut, 0 for
    /// none: [`FollowerParams::exact_lookahead`] at an exact waypoint, else
    /// [`FollowerParams::lookahead`], for turns of at most 120 degrees (a
    /// reversal is driven through its waypoint). Jittered right angles
    /// measure up to about 97 degrees, hence the 120-degree bound
    /// [`CUT_MAX_TURN`].
    fn cut_lookahead(&self, k: usize, from: [f64; 2]) -> f64 {
        if self.turn_at(k, from) > CUT_MAX_TURN {
            0.0
        } else if self.exact.get(k).copied().unwrap_or(false) {
            self.params.exact_lookahead
        } else {
            self.params.lookahead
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

    /// Whether the follower holds still at the final waypoint.
    pub fn holding(&self) -> bool {
        self.holding
    }

    /// The turn angle (rad, in [0, pi]) of the path at waypoint `k`, with
    /// `from` the point the segment into it starts at.
    fn turn_at(&self, k: usize, from: [f64; 2]) -> f64 {
        let w = self.waypoints[k];
        let Some(&next) = self.waypoints.get(k + 1) else {
            return std::f64::consts::PI;
        };
        let a = sub(w, from);
        let b = sub(next, w);
        let (na, nb) = (norm(a), norm(b));
        if na < 1e-9 || nb < 1e-9 {
            return 0.0;
        }
        ((a[0] * b[0] + a[1] * b[1]) / (na * nb))
            .clamp(-1.0, 1.0)
            .acos()
    }

    /// Heading (rad, world frame) and speed in [0, 1] for torso position `xy`
    /// and velocity `vel` (world, m/s); the control law is in the module docs.
    pub fn command(&mut self, xy: [f64; 2], vel: [f64; 2]) -> (f64, f64) {
        let Some(last) = self.waypoints.len().checked_sub(1) else {
            return (0.0, 0.0);
        };
        let p = self.params.clone();
        // v_f += a (v - v_f), a = dt / (tau + dt): the backward-Euler first-order filter
        let dt = super::ant::CONTROL_DT;
        let alpha = dt / (p.velocity_filter.max(0.0) + dt);
        for (f, v) in self.velocity.iter_mut().zip(vel) {
            *f += alpha * (v - *f);
        }
        let vel = self.velocity;
        loop {
            let w = self.waypoints[self.current];
            let d = norm(sub(w, xy));
            let from = if self.current == 0 {
                xy
            } else {
                self.waypoints[self.current - 1]
            };
            let look = if self.current < last {
                self.cut_lookahead(self.current, from)
            } else {
                0.0
            };
            if self.current < last {
                // past the waypoint while cutting its corner: take the next one too
                let next = self.waypoints[self.current + 1];
                let seg = sub(next, w);
                let rel = sub(xy, w);
                let past = d < look && rel[0] * seg[0] + rel[1] * seg[1] > 0.0;
                if d < p.switch_radius || past {
                    self.current += 1;
                    continue;
                }
            }
            let final_wp = self.current == last;
            let aim = if d >= look {
                w
            } else {
                let next = self.waypoints[self.current + 1];
                let seg = sub(next, w);
                let n = norm(seg).max(1e-12);
                let k = (look - d).min(n) / n;
                [w[0] + k * seg[0], w[1] + k * seg[1]]
            };
            let heading = (aim[1] - xy[1]).atan2(aim[0] - xy[0]);
            if final_wp {
                if d < p.stop_radius {
                    self.holding = true;
                } else if d > p.hold_radius {
                    self.holding = false;
                }
                if self.holding {
                    return (heading, 0.0);
                }
            }
            let v_lim = if final_wp {
                let brake = (2.0 * p.brake * (d - p.stop_radius).max(0.0)).sqrt();
                brake.min(p.cruise_speed * d / p.slow_radius)
            } else {
                let v_end = p.turn_speed(self.turn_at(self.current, from));
                (v_end * v_end + 2.0 * p.brake * (d - p.switch_radius).max(0.0)).sqrt()
            }
            .min(p.cruise_speed);
            let da = norm(sub(aim, xy));
            let e = if da > 1e-12 {
                [(aim[0] - xy[0]) / da, (aim[1] - xy[1]) / da]
            } else {
                [0.0, 0.0]
            };
            let v_des = [v_lim * e[0], v_lim * e[1]];
            let k = p.velocity_gain;
            let u = [
                (v_des[0] + k * (v_des[0] - vel[0])) / p.cruise_speed,
                (v_des[1] + k * (v_des[1] - vel[1])) / p.cruise_speed,
            ];
            let mut speed = norm(u).min(1.0);
            let heading = if speed > 1e-12 {
                u[1].atan2(u[0])
            } else {
                heading
            };
            if final_wp {
                speed = speed.max(p.min_speed);
            }
            return (heading, speed);
        }
    }
}
