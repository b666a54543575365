//! [`PandaSolver`]: verified expert trajectories for Panda tasks.
//!
//! A trajectory is 64 joint-velocity controls `u_t` (`|u| <= 1` rad/s through
//! `u = tanh(u_raw)`) applied for `dt = 0.05` s from the fixed start `q0`
//! (`q_{t+1} = q_t + u_t dt`, 65 states). Candidates are optimised with Adam on
//! the reference objective, with two changes:
//! - collisions use the arm's real collision geometry (parry distances of every
//!   link to each obstacle sphere and to the table, with their analytic
//!   gradients), not a skeleton of points; a bounding-ball test skips the
//!   link/obstacle pairs that are far apart;
//! - candidates start from IK waypoints: each candidate draws a *plan* (which
//!   targets to reach and when, following the formula: a time inside every F
//!   window, one branch of every OR, the stay of G) and interpolates joint-space
//!   moves between gripper-down IK solutions, so the optimiser only repairs.
//!
//! Every `check_every` iterations the candidates are *verified* by the core
//! scorer [`vtla::eval::PandaScorer`], the one evaluation uses: exact
//! robustness of the task formula > 0, then the motion verdict (joint
//! position and velocity limits, `|u| <= 1`, and the swept collision check
//! of obstacles, table and self between all states, with
//! [`VERIFY_CLEARANCE`](super::VERIFY_CLEARANCE) to spare). A verified candidate
//! is frozen and kept when it differs from every kept one
//! ([`Demonstration::differs_from`]); the solve stops once `keep` are kept, or
//! after `restarts` fresh rounds.
//!
//! Two rules stop work that does not pay (most of the solver's time went to
//! the few records that never verify): a candidate whose best exact
//! robustness is still not positive and has risen by less than `stall_gain`
//! over its last `stall_checks` checks is *retired* (the round ends when every
//! candidate is verified or retired), and the solve *gives up* when the best
//! exact robustness of all its candidates so far has risen by less than
//! `patience_gain` over the last `patience` rounds. In 512 records of seed 0
//! (a different shard from the one `tools/bench-datagen` measures), every
//! record solved in round 1 to 4, each record that solved after round 2 had
//! raised its best robustness within the two rounds before, and the failures
//! stayed within a few hundredths of zero or far below it round after round.
//!
//! The code, one concern a file: [`config`] (the options), [`warm_start`]
//! (plans and IK waypoints), [`objective`] (the loss and its gradient),
//! [`optimise`] (the Adam loop and its stop rules), [`verify`] (the exact
//! verdict) and [`posture`] (clear goal postures, the unreachable-task rule).
//!
//! Objective per candidate (sums over states `t = 1..64`):
//! `relu(margin - rho_smooth) + w_limits * hinge(q) + sum relu(0.8 - z)` over
//! links 4..6 `+ 10 sum relu(0.65 - z)` over links 2..8 `+ w_collision * sum
//! relu(d_margin - d)` `+ w_smooth * mean (u_{t+1} - u_t)^2`, with
//! `rho_smooth` at `tau = 500` of the formula whose goal predicates are
//! expanded into their reach and gripper-down terms. All gradients are analytic
//! (chain Jacobians, reverse-mode smooth robustness). Adam runs with
//! `eps = 1e-2`: controls whose gradient is tiny then stay put instead of
//! taking full-size steps that would spoil a warm start.
//!
//! Warm starts draw one of up to four gripper-down IK postures per target
//! (found from `q0` and from perturbations of it; under a floating obstacle
//! also postures with the hand tilted 20 degrees, which swing link 7 away
//! from the sphere while the gripper still counts as down; when every one of
//! them touches an obstacle, the clear goal postures of a wider search,
//! `posture.rs`), and a hop whose straight
//! joint-space move would carry the flange through an obstacle's predicate
//! zone is sent round it through a via point outside the zone. During the
//! optimisation each candidate adapts its own penalties at every check: a
//! contact doubles its collision weight (and widens its margin), a near miss
//! (exact robustness in `(-0.02, 0]`) doubles its smooth-robustness
//! temperature, so the objective tracks the exact robustness it is judged by.
//!
//! Measured on 200 records per seed (release build), with the default
//! unreachable-task scene rule (`SceneConfig::reject_unreachable_tasks`):
//! seed 0 194 solved (97%), seed 1 195, seed 2 193, seed 3 196; every
//! family at 90% or more; 2.8% of records had a scene redrawn. Under the reference
//! distribution (rule off): 189, 190, 189, 191. The failures left are mostly
//! windows too close in time for the 1 rad/s joint-speed limit, or targets
//! whose best goal posture clears the obstacle by a millimetre. The tasks
//! the rule redraws need a target right under a floating obstacle, for which
//! no collision-free gripper-down goal posture is known
//! (`examples/panda_reach_static.rs` samples thousands and finds none), or
//! have every OR branch out of reach.

// Index loops over the seven joints and the 65 states read clearer than zips.
#![allow(clippy::needless_range_loop)]

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use vtla::eval::{PANDA_DT, PANDA_STEPS, PandaScorer};
use vtla::robot::{Chain, CollisionModel, PANDA_Q0, Pose, RobotError, panda_base};

mod config;
mod objective;
mod optimise;
mod posture;
mod verify;
mod warm_start;

pub use config::SolverConfig;
pub use posture::GoalAccess;
pub use verify::Rejection;

/// Number of controls per trajectory ([`PANDA_STEPS`]).
pub const STEPS: usize = PANDA_STEPS;
/// Seconds per control step ([`PANDA_DT`]).
pub const DT: f64 = PANDA_DT;
pub(super) const DOF: usize = 7;

/// One verified demonstration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Demonstration {
    /// 65 joint configurations, `q[0] = q0`.
    pub q: Vec<[f64; DOF]>,
    /// 64 joint velocities, `q[t+1] = q[t] + u[t] * dt` (rad/s).
    pub u: Vec<[f64; DOF]>,
    /// Exact robustness of the task formula at `t = 0` (> 0).
    pub robustness: f64,
    /// Smallest distance of the arm to obstacles, table and itself over the
    /// swept trajectory (m).
    pub clearance: f64,
}

/// What [`PandaSolver::solve`] did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// Verified demonstrations (at most `keep`).
    pub demos: Vec<Demonstration>,
    /// Adam iterations run (summed over rounds).
    pub iterations: usize,
    /// Rounds run.
    pub rounds: usize,
    /// Why the candidates of the last round were rejected at their last check.
    pub rejections: BTreeMap<String, u64>,
    /// When nothing verified: the controls of the last round's candidate with
    /// the highest exact robustness, for diagnosis (see [`PandaSolver::explain`]).
    #[serde(skip)]
    pub closest: Option<Vec<[f64; DOF]>>,
}

/// A Panda expert-trajectory solver: kinematics and collision geometry built once.
pub struct PandaSolver {
    /// The judge of candidates (shared with evaluation).
    scorer: PandaScorer,
    chain: Chain,
    collision: CollisionModel,
    base: Pose,
    link7: usize,
    link8: usize,
    /// Links whose origin must stay above 0.8 m (links 4..6).
    high_links: Vec<usize>,
    /// Links whose origin must stay above 0.65 m (links 2..8).
    low_links: Vec<usize>,
    q0: [f64; DOF],
}

impl PandaSolver {
    /// The solver for the embedded Panda URDF.
    pub fn new() -> Result<PandaSolver, RobotError> {
        let scorer = PandaScorer::new()?;
        let chain = scorer.chain().clone();
        let collision = scorer.collision().clone();
        let link = |i: u32| chain.link_index(&format!("panda_link{i}"));
        Ok(PandaSolver {
            scorer,
            link7: link(7)?,
            link8: link(8)?,
            high_links: (4..=6).map(link).collect::<Result<_, _>>()?,
            low_links: (2..=8).map(link).collect::<Result<_, _>>()?,
            base: panda_base(),
            chain,
            collision,
            q0: PANDA_Q0,
        })
    }

    /// States of a control sequence.
    pub fn rollout(&self, u: &[[f64; DOF]]) -> Vec<[f64; DOF]> {
        let mut q = vec![self.q0];
        for ut in u {
            let last = q[q.len() - 1];
            q.push(std::array::from_fn(|k| last[k] + ut[k] * DT));
        }
        q
    }
}
