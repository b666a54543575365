//! [`SolverConfig`]: the options of [`PandaSolver::solve`] with their defaults
//! (`[panda.solver]` of `dataset.toml`).

use serde::{Deserialize, Serialize};

/// Options of [`PandaSolver::solve`](super::PandaSolver::solve).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverConfig {
    /// Candidates optimised together per round (default: 16).
    pub candidates: usize,
    /// Warm starts drawn per candidate; the best by exact robustness are
    /// optimised (default: 1).
    pub plans_per_candidate: usize,
    /// Adam iterations per round (default: 300).
    pub iterations: usize,
    /// Verify every this many iterations (default: 10).
    pub check_every: usize,
    /// Extra rounds with fresh warm starts when a round verifies nothing, at
    /// most (default: 10; see `patience`).
    pub restarts: usize,
    /// A candidate whose best exact robustness is still not positive and has
    /// risen by less than `stall_gain` over its last `stall_checks` checks is
    /// retired: it is no longer optimised (default: 8; 0 keeps every
    /// candidate to the end of its round).
    pub stall_checks: usize,
    /// See `stall_checks` (default: 0.003).
    pub stall_gain: f64,
    /// The solve gives up when the best exact robustness of all candidates
    /// so far has risen by less than `patience_gain` over the last
    /// `patience` rounds that verified nothing (default: 2; 0 runs every
    /// restart).
    pub patience: usize,
    /// See `patience` (default: 0.005).
    pub patience_gain: f64,
    /// Verified demonstrations to keep (default: 2).
    pub keep: usize,
    /// Adam learning rate on `u_raw` (default: 0.03).
    pub learning_rate: f64,
    /// Smooth robustness temperature (default: 500).
    pub tau: f64,
    /// Robustness margin of the hinge `relu(margin - rho)` (default: 0.5).
    pub margin: f64,
    /// Distance below which collision terms act, m (default: 0.005; the swept
    /// check, not this margin, decides what is a collision).
    pub collision_margin: f64,
    /// Weight of the collision hinge (default: 1; heavier weights fight the
    /// reach terms near the table and solved fewer records).
    pub w_collision: f64,
    /// Weight of the hinge that keeps the flange out of every obstacle's
    /// predicate zone at every step (default: 1).
    pub w_zone: f64,
    /// Margin of that hinge, in predicate units (default: 0.005).
    pub zone_margin: f64,
    /// Weight of the joint-limit hinge (default: 10).
    pub w_limits: f64,
    /// Weight of the control smoothness term (default: 0.2).
    pub w_smooth: f64,
    /// Joint speed of the warm start's moves, rad/s (default: 0.97; below
    /// the 1 rad/s limit so `tanh` is not saturated where it starts).
    pub warm_speed: f64,
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            candidates: 16,
            plans_per_candidate: 1,
            iterations: 300,
            check_every: 10,
            restarts: 10,
            stall_checks: 8,
            stall_gain: 0.003,
            patience: 2,
            patience_gain: 0.005,
            keep: 2,
            learning_rate: 0.03,
            tau: 500.0,
            margin: 0.5,
            collision_margin: 0.005,
            w_collision: 1.0,
            w_zone: 1.0,
            zone_margin: 0.005,
            w_limits: 10.0,
            w_smooth: 0.2,
            warm_speed: 0.97,
        }
    }
}
