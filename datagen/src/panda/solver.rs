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

use nalgebra::{Point3, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};
use vtla::eval::{MotionViolation, PANDA_DT, PANDA_STEPS, PandaScorer, panda_obstacles};
use vtla::robot::{
    Chain, CollisionModel, IkOptions, IkSolver, IkTarget, Obstacle, OrientationGoal, PANDA_Q0,
    PANDA_TABLE_Z, Pose, RobotError, panda_base,
};
use vtla::scene::{ObjectRole, SceneObject};
use vtla::stl::predicate::{PandaGoal, panda_obstacle};
use vtla::stl::{Formula, SmoothMonitor, SmoothWorkspace, Trace};

use super::tasks::{PandaTask, goal_predicate, obstacle_predicate, panda_aps};

/// Number of controls per trajectory ([`PANDA_STEPS`]).
pub const STEPS: usize = PANDA_STEPS;
/// Seconds per control step ([`PANDA_DT`]).
pub const DT: f64 = PANDA_DT;
pub(super) const DOF: usize = 7;

/// Options of [`PandaSolver::solve`].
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

/// Why a trajectory failed verification.
#[derive(Debug)]
pub enum Rejection {
    /// Exact robustness is not positive.
    Robustness(f64),
    /// The motion verdict of [`PandaScorer::check_motion`]: a joint
    /// position, velocity or control limit, or a contact of the swept check.
    Motion(MotionViolation),
}

impl Rejection {
    /// A short label: `robustness`, `limits`, `collision`.
    pub fn kind(&self) -> &'static str {
        match self {
            Rejection::Robustness(_) => "robustness",
            Rejection::Motion(m) => m.kind(),
        }
    }
}

/// Predicate signal kinds of the expanded (solver) formula.
#[derive(Clone, Copy, Debug)]
enum Signal {
    Reach(PandaGoal),
    Down,
    Obstacle(Vector3<f64>, f64),
}

/// A Panda expert-trajectory solver: kinematics and collision geometry built once.
pub struct PandaSolver {
    /// The judge of candidates (shared with evaluation).
    scorer: PandaScorer,
    pub(super) chain: Chain,
    pub(super) collision: CollisionModel,
    pub(super) base: Pose,
    pub(super) link7: usize,
    pub(super) link8: usize,
    /// Links whose origin must stay above 0.8 m (links 4..6).
    high_links: Vec<usize>,
    /// Links whose origin must stay above 0.65 m (links 2..8).
    low_links: Vec<usize>,
    pub(super) q0: [f64; DOF],
}

/// A candidate's collision weight grows at most to this multiple of the
/// configured one.
const COLLISION_BOOST_CAP: f64 = 32.0;

/// Temperatures of the smooth robustness: `tau * 2^level`, level < this.
const SHARPNESS_LEVELS: usize = 5;

/// Exact robustness above `-NEAR_MISS` counts as a near miss.
const NEAR_MISS: f64 = 0.02;

/// How far above a target the optional via point of a hop is (m).
const VIA_LIFT: f64 = 0.15;

/// IK solutions per scene object, at the reach-ball centre and above it;
/// the first of each list is the one found from `q0`; for a target all of
/// whose IK postures touch something, the clear postures of
/// [`PandaSolver::clear_postures`] come next.
struct Waypoints {
    at: Vec<Vec<[f64; DOF]>>,
    above: Vec<Vec<[f64; DOF]>>,
}

/// A goal posture closer than this to anything (m) counts as touching it
/// (the swept check's resolution is 1 mm).
pub(super) const CLEAR: f64 = 2e-3;

/// IK seeds per waypoint: `q0` and this many minus one perturbations.
const IK_VARIANTS: usize = 4;
/// Half-width of the uniform perturbation of the IK seeds (rad).
const IK_SEED_JITTER: f64 = 0.6;

/// One planned visit of a target.
#[derive(Clone, Copy, Debug)]
struct Visit {
    /// Index into the scene's objects.
    target: usize,
    /// The drawn absolute step (orders the visits).
    step: usize,
    /// Steps to stay once there.
    stay: usize,
    /// The visit whose arrival the window is relative to (`None`: step 0).
    anchor: Option<usize>,
    /// The window `[a, b]` relative to the anchor (`(0, 0)`: at the anchor).
    window: (usize, usize),
    /// The drawn offset within the window.
    offset: usize,
}

/// Per-candidate optimisation state.
struct Candidate {
    raw: Vec<f64>,
    m: Vec<f64>,
    v: Vec<f64>,
    frozen: bool,
    smooth_rho: f64,
    /// This candidate's collision weight and margin: raised each time a
    /// check finds its only fault to be a contact (an adaptive penalty).
    w_collision: f64,
    collision_margin: f64,
    /// This candidate's smooth-robustness temperature level (`tau * 2^level`):
    /// raised each time a check finds it a near miss, so the smooth
    /// objective tracks the exact robustness it is judged by.
    sharpness: usize,
    /// Retired for stalling (see [`SolverConfig::stall_checks`]).
    retired: bool,
    /// Its best exact robustness after each check so far.
    best: Vec<f64>,
}

impl Candidate {
    /// Records the exact robustness `rho` of a check; true when the
    /// candidate has stalled: its best is still not positive and rose by
    /// less than `gain` over the last `checks` checks.
    fn stalled(&mut self, rho: f64, checks: usize, gain: f64) -> bool {
        let best = self.best.last().map_or(rho, |b| b.max(rho));
        self.best.push(best);
        best <= 0.0 && no_progress(&self.best, checks, gain)
    }
}

/// Whether the running maximum `best` rose by less than `gain` over its last
/// `window` entries (never while it has `window` entries or fewer, nor for
/// `window = 0`; a rise from `-inf` to `-inf` is no progress).
fn no_progress(best: &[f64], window: usize, gain: f64) -> bool {
    let n = best.len();
    window > 0
        && n > window
        && (best[n - 1] - best[n - 1 - window])
            .partial_cmp(&gain)
            .is_none_or(|o| o.is_lt())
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

    /// Exact robustness of `task` on the states `q`: the core scorer
    /// ([`PandaScorer::robustness`]) on the task's predicate table
    /// ([`panda_aps`]).
    pub fn exact_robustness(&self, task: &PandaTask, q: &[[f64; DOF]]) -> f64 {
        self.scorer
            .robustness(&task.formula, &panda_aps(&task.scene.objects), q)
    }

    /// Full verification of a control sequence; `Ok` carries the demonstration.
    pub fn verify(&self, task: &PandaTask, u: &[[f64; DOF]]) -> Result<Demonstration, Rejection> {
        self.judge(task, u).1
    }

    /// [`Self::verify`] with the exact robustness (NaN counted as `-inf`),
    /// which a trajectory rejected for its limits or a contact has too. The
    /// motion verdict ([`PandaScorer::check_motion`]) runs only once the
    /// robustness is positive.
    fn judge(&self, task: &PandaTask, u: &[[f64; DOF]]) -> (f64, Result<Demonstration, Rejection>) {
        let q = self.rollout(u);
        let rho = self.exact_robustness(task, &q);
        let tracked = if rho.is_nan() { f64::NEG_INFINITY } else { rho };
        let verdict = if rho.is_nan() || rho <= 0.0 {
            Err(Rejection::Robustness(rho))
        } else {
            match self.scorer.check_motion(&q, u, &task.scene.objects) {
                Ok(clearance) => Ok(Demonstration {
                    q,
                    u: u.to_vec(),
                    robustness: rho,
                    clearance,
                }),
                Err(m) => Err(Rejection::Motion(m)),
            }
        };
        (tracked, verdict)
    }

    /// Exact robustness of each top-level conjunct of the task formula on the
    /// controls `u`, with its text, and the verification verdict: what a
    /// failed solve was missing.
    pub fn explain(&self, task: &PandaTask, u: &[[f64; DOF]]) -> (Vec<(String, f64)>, String) {
        let q = self.rollout(u);
        fn flatten(f: &Formula, out: &mut Vec<Formula>) {
            match f {
                Formula::And { args } => args.iter().for_each(|a| flatten(a, out)),
                f => out.push(f.clone()),
            }
        }
        let mut parts = Vec::new();
        flatten(&task.formula, &mut parts);
        let rows = parts
            .into_iter()
            .map(|f| {
                let sub = PandaTask {
                    formula: f,
                    ..task.clone()
                };
                (sub.text(), self.exact_robustness(&sub, &q))
            })
            .collect();
        let verdict = match self.verify(task, u) {
            Ok(_) => "verified".to_owned(),
            Err(why) => format!("{why:?}"),
        };
        (rows, verdict)
    }

    /// Draws a plan from the formula: one [`Visit`] per goal to reach, with
    /// a step drawn in every F/U window (biased early, so later visits have
    /// time), one branch of every OR, and the stay of a G around a goal. A
    /// window nested under a goal (`F[a,b](X & F[c,d] Y)`) is relative to the
    /// visit of that goal (`anchor`).
    fn plan<R: Rng + ?Sized>(
        f: &Formula,
        t0: usize,
        anchor: Option<usize>,
        targets: &BTreeMap<String, usize>,
        rng: &mut R,
        out: &mut Vec<Visit>,
    ) {
        match f {
            Formula::Pred { name } => {
                if let Some(&k) = targets.get(name) {
                    out.push(Visit {
                        target: k,
                        step: t0,
                        stay: 0,
                        anchor,
                        window: (0, 0),
                        offset: 0,
                    });
                }
            }
            Formula::Always { interval, arg } => {
                let start = out.len();
                Self::plan(arg, t0, anchor, targets, rng, out);
                for visit in &mut out[start..] {
                    visit.stay += interval.b() as usize;
                }
            }
            Formula::Eventually { interval, arg }
            | Formula::Until {
                interval,
                right: arg,
                ..
            } => {
                let (a, b) = (interval.a() as usize, interval.b() as usize);
                let u: f64 = rng.random();
                let offset = a + ((b.min(STEPS) - a.min(STEPS)) as f64 * u * u).round() as usize;
                let start = out.len();
                Self::plan(arg, (t0 + offset).min(STEPS), anchor, targets, rng, out);
                // The visits this window creates directly (not nested deeper) take its timing.
                for visit in &mut out[start..] {
                    if visit.anchor == anchor && visit.window == (0, 0) {
                        visit.window = (a, b);
                        visit.offset = offset;
                    }
                }
            }
            Formula::And { args } => {
                // Goals first: they anchor the windows of their sibling F's.
                let start = out.len();
                for a in args
                    .iter()
                    .filter(|a| !matches!(a, Formula::Eventually { .. } | Formula::Until { .. }))
                {
                    Self::plan(a, t0, anchor, targets, rng, out);
                }
                let inner = if out.len() > start {
                    Some(start)
                } else {
                    anchor
                };
                for a in args
                    .iter()
                    .filter(|a| matches!(a, Formula::Eventually { .. } | Formula::Until { .. }))
                {
                    Self::plan(a, t0, inner, targets, rng, out);
                }
            }
            Formula::Or { args } => {
                let pick = rng.random_range(0..args.len());
                Self::plan(&args[pick], t0, anchor, targets, rng, out);
            }
            Formula::Not { .. } | Formula::True | Formula::False => {}
        }
    }

    /// A warm-start control sequence for one random plan (raw, pre-tanh):
    /// visits in order of their drawn steps, each reached at its drawn offset
    /// from its anchor's arrival, or as soon as the joint speed allows, and
    /// held for its stay.
    fn warm_start<R: Rng + ?Sized>(
        &self,
        task: &PandaTask,
        waypoints: &Waypoints,
        speed: f64,
        rng: &mut R,
    ) -> Vec<f64> {
        let targets: BTreeMap<String, usize> = task
            .scene
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.role != ObjectRole::Obstacle)
            .map(|(i, o)| (goal_predicate(o.id), i))
            .collect();
        let obstacle_zones: Vec<(Vector3<f64>, f64)> = task
            .scene
            .obstacles()
            .map(|o| (Vector3::from(o.centre), o.size))
            .collect();
        let mut visits = Vec::new();
        Self::plan(&task.formula, 0, None, &targets, rng, &mut visits);
        // `!X U Y`: every visit of X comes after the first visit of Y.
        // Repeated to a fixed point for chains (`!X U Y & !Y U Z`).
        let pairs = until_pairs(&task.formula, &targets);
        for _ in 0..=pairs.len() {
            let mut changed = false;
            for &(x, y) in &pairs {
                let y_step = visits
                    .iter()
                    .filter(|v| v.target == y)
                    .map(|v| v.step)
                    .min();
                if let Some(ys) = y_step {
                    for v in visits.iter_mut().filter(|v| v.target == x && v.step <= ys) {
                        v.step = ys + 1;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let mut order: Vec<usize> = (0..visits.len()).collect();
        order.sort_by_key(|&i| (visits[i].step, i));
        // Schedule: (joint target, arrive step, leave step), in visit order.
        let mut arrival = vec![0usize; visits.len()];
        let mut schedule = Vec::new();
        let (mut t_cur, mut q_cur) = (0usize, self.q0);
        let travel = |a: &[f64; DOF], b: &[f64; DOF]| {
            let far = (0..DOF).map(|k| (b[k] - a[k]).abs()).fold(0.0, f64::max);
            (far / (speed * DT)).ceil() as usize
        };
        for &i in &order {
            let v = visits[i];
            // Half of the visits use the posture found from q0, the others
            // one of the alternatives.
            let pick = |list: &Vec<[f64; DOF]>, rng: &mut R| match list.len() {
                0 => None,
                1 => Some(list[0]),
                _ if rng.random_bool(0.5) => Some(list[0]),
                n => Some(list[rng.random_range(1..n)]),
            };
            let Some(qk) = pick(&waypoints.at[v.target], rng) else {
                continue;
            };
            // Half of the hops come down onto the target from above it, which
            // clears obstacles on the table between two targets.
            let mut via = if rng.random_bool(0.5) {
                pick(&waypoints.above[v.target], rng)
            } else {
                None
            };
            // A straight joint-space hop whose flange path crosses an
            // obstacle's predicate zone goes round it instead.
            if via.is_none() {
                via = self.detour(&q_cur, &qk, &obstacle_zones);
            }
            let mut ready = t_cur + travel(&q_cur, &qk);
            if let Some(qv) = via {
                let at_via = (t_cur + travel(&q_cur, &qv)).min(STEPS);
                schedule.push((qv, at_via, at_via));
                ready = at_via + travel(&qv, &qk);
            }
            let base = v.anchor.map_or(0, |a| arrival[a]);
            let arrive = ready.max(base + v.offset).min(STEPS);
            arrival[i] = arrive;
            let leave = (arrive + v.stay).min(STEPS);
            schedule.push((qk, arrive, leave));
            (t_cur, q_cur) = (leave, qk);
        }
        let mut q = self.q0;
        let mut raw = Vec::with_capacity(STEPS * DOF);
        let mut next = 0;
        for t in 0..STEPS {
            while next < schedule.len() && t >= schedule[next].2 && schedule[next].2 > 0 {
                next += 1;
            }
            let (target, arrive) = schedule.get(next).map_or((q, t), |s| (s.0, s.1));
            let steps_left = arrive.saturating_sub(t).max(1) as f64;
            for k in 0..DOF {
                let u = ((target[k] - q[k]) / (steps_left * DT)).clamp(-speed, speed);
                q[k] += u * DT;
                raw.push(u.atanh());
            }
        }
        raw
    }

    /// A via configuration that takes the flange round the obstacle zone
    /// which the straight joint-space move `from -> to` crosses deepest, or
    /// `None` when the move stays clear (or no gripper-down IK reaches the
    /// detour point). The detour point lies `DETOUR_CLEARANCE` outside the
    /// zone (`sqrt(3) r` around the centre), on the side of the crossing,
    /// tilted upwards so it never dives towards the table.
    fn detour(
        &self,
        from: &[f64; DOF],
        to: &[f64; DOF],
        zones: &[(Vector3<f64>, f64)],
    ) -> Option<[f64; DOF]> {
        const SAMPLES: usize = 12;
        const DETOUR_CLEARANCE: f64 = 0.04;
        if zones.is_empty() {
            return None;
        }
        let mut frames = vec![Pose::identity(); self.chain.num_links()];
        // Deepest crossing: (zone value, flange, obstacle, configuration).
        let mut worst: Option<(f64, Vector3<f64>, usize, [f64; DOF])> = None;
        for i in 1..SAMPLES {
            let s = i as f64 / SAMPLES as f64;
            let q: [f64; DOF] = std::array::from_fn(|k| from[k] + s * (to[k] - from[k]));
            self.chain.fk_into(&q, &mut frames).ok()?;
            let flange = (self.base * frames[self.link8]).translation.vector;
            for (j, (c, r)) in zones.iter().enumerate() {
                let h = panda_obstacle(&flange, c, *r).0;
                if h > 0.0 && worst.is_none_or(|w| h > w.0) {
                    worst = Some((h, flange, j, q));
                }
            }
        }
        let (_, flange, j, seed) = worst?;
        let (c, r) = zones[j];
        let mut dir = flange - c;
        dir.z = dir.z.max(0.5 * dir.norm());
        let dir = dir.try_normalize(1e-9).unwrap_or_else(Vector3::z);
        let point = c + dir * (3f64.sqrt() * r + DETOUR_CLEARANCE);
        let ik = IkSolver::new(&self.chain, IkOptions::default());
        let target = IkTarget {
            link: self.link8,
            tool_point: Point3::origin(),
            position: self.base.inverse() * Point3::from(point),
            orientation: OrientationGoal::gripper_down(),
        };
        let sol = ik.solve(&target, &seed).ok()?;
        (sol.position_error < 0.02).then(|| std::array::from_fn(|k| sol.q[k]))
    }

    /// Gripper-down IK solutions of the flange at each target's reach-ball
    /// centre and `VIA_LIFT` above it: the one found from `q0`, then up to
    /// `IK_VARIANTS - 1` more from random perturbations of `q0` (other elbow
    /// and wrist postures, which some obstacles above a target require).
    fn waypoints<R: Rng + ?Sized>(&self, task: &PandaTask, rng: &mut R) -> Waypoints {
        let seeds = self.ik_seeds(rng);
        let objects = &task.scene.objects;
        let mut at = self.ik_waypoints(objects, 0.0, &seeds);
        // A target whose every IK posture touches something gets the
        // postures of a wider search that clear it, right after the one
        // found from `q0`.
        let obstacles = panda_obstacles(objects);
        for (o, postures) in objects.iter().zip(at.iter_mut()) {
            if o.role == ObjectRole::Obstacle || self.any_clear(postures, &obstacles) {
                continue;
            }
            let found = self.clear_postures_of(o, &obstacles);
            let at = 1.min(postures.len());
            postures.splice(at..at, found);
        }
        Waypoints {
            at,
            above: self.ik_waypoints(objects, VIA_LIFT, &seeds),
        }
    }

    /// IK seeds: `q0`, then `IK_VARIANTS - 1` perturbations of it (joint 7
    /// kept, see [`Self::target_postures`]).
    pub(super) fn ik_seeds<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<[f64; DOF]> {
        (0..IK_VARIANTS)
            .map(|i| {
                std::array::from_fn(|k| {
                    let jitter = if i == 0 || k == DOF - 1 {
                        0.0
                    } else {
                        rng.random_range(-IK_SEED_JITTER..IK_SEED_JITTER)
                    };
                    self.q0[k] + jitter
                })
            })
            .collect()
    }

    /// Whether one of `postures` is farther than `CLEAR` from every obstacle,
    /// the table and itself.
    pub(super) fn any_clear(&self, postures: &[[f64; DOF]], obstacles: &[Obstacle]) -> bool {
        postures
            .iter()
            .any(|q| self.posture_clearance(q, obstacles) > CLEAR)
    }

    /// [`Self::target_postures`] of every scene object (empty for obstacles).
    fn ik_waypoints(
        &self,
        objects: &[SceneObject],
        lift: f64,
        seeds: &[[f64; DOF]],
    ) -> Vec<Vec<[f64; DOF]>> {
        objects
            .iter()
            .map(|o| self.target_postures(o, objects, lift, seeds))
            .collect()
    }

    /// Distinct gripper-down IK solutions (one per seed at most) of the
    /// flange `lift` metres above target `o`'s reach-ball centre (empty for
    /// obstacles and unreachable points); `objects` is the scene, whose
    /// obstacles decide whether a tilted hand comes first.
    pub(super) fn target_postures(
        &self,
        o: &SceneObject,
        objects: &[SceneObject],
        lift: f64,
        seeds: &[[f64; DOF]],
    ) -> Vec<[f64; DOF]> {
        self.target_postures_until(o, objects, lift, seeds, |_| false)
    }

    /// [`Self::target_postures`] in their order, stopping after the first
    /// for which `stop` returns `true` (the postures up to and including it).
    pub(super) fn target_postures_until(
        &self,
        o: &SceneObject,
        objects: &[SceneObject],
        lift: f64,
        seeds: &[[f64; DOF]],
        mut stop: impl FnMut(&[f64; DOF]) -> bool,
    ) -> Vec<[f64; DOF]> {
        let ik = IkSolver::new(&self.chain, IkOptions::default());
        let inv = self.base.inverse();
        let mut found: Vec<[f64; DOF]> = Vec::new();
        if o.role == ObjectRole::Obstacle {
            return found;
        }
        let goal = Vector3::new(
            o.centre[0],
            o.centre[1],
            o.centre[2] + PandaGoal::HEIGHT_OFFSET + lift,
        );
        // Under an obstacle the tilted posture comes first: it is
        // the one the warm start prefers.
        let mut goals = vec![(goal, -Vector3::z())];
        if lift == 0.0
            && let Some(tilted) = Self::tilted_goal(&goal, o.size, objects)
        {
            goals.insert(0, tilted);
        }
        for (point, axis) in goals {
            let target = IkTarget {
                link: self.link8,
                tool_point: Point3::origin(),
                position: inv * Point3::from(point),
                orientation: OrientationGoal::Axis {
                    tool: Vector3::z(),
                    root: inv.rotation * axis,
                },
            };
            for seed in seeds {
                let Ok(sol) = ik.solve(&target, seed) else {
                    continue;
                };
                if sol.position_error >= 0.5 * o.size {
                    continue;
                }
                // Joint 7 turns the hand about the flange axis, which
                // moves neither the flange nor the link7 -> link8
                // direction: the goal does not depend on it, so the
                // warm start leaves it at q0's.
                let q: [f64; DOF] =
                    std::array::from_fn(|k| if k == DOF - 1 { self.q0[k] } else { sol.q[k] });
                let distinct = found
                    .iter()
                    .all(|f| (0..DOF).any(|k| (f[k] - q[k]).abs() > 0.1));
                if distinct {
                    found.push(q);
                    if stop(&q) {
                        return found;
                    }
                }
            }
        }
        found
    }

    /// For a goal point with an obstacle sphere above it (within reach of
    /// link 7, 0.107 m above the flange): a flange point inside the reach
    /// ball but shifted away from the obstacle, and a hand axis tilted
    /// `TILT` towards it, which swings link 7 and the wrist away from the
    /// sphere while the gripper still counts as down (`u_z >= 0.9`).
    fn tilted_goal(
        goal: &Vector3<f64>,
        half_size: f64,
        objects: &[SceneObject],
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        const TILT: f64 = 0.35; // rad, about 20 degrees (the limit is ~25.8)
        const REACH: f64 = 0.25; // how far up an obstacle counts as above, m
        let blocker = objects
            .iter()
            .filter(|b| b.role == ObjectRole::Obstacle)
            .map(|b| (Vector3::from(b.centre), b.size))
            .filter(|(c, r)| {
                let h = (c.xy() - goal.xy()).norm();
                c.z > goal.z && c.z - r < goal.z + REACH && h < r + 0.12
            })
            .min_by(|a, b| (a.0 - goal).norm().total_cmp(&(b.0 - goal).norm()))?;
        let (c, _) = blocker;
        // Horizontal unit vector from the goal towards the obstacle (any
        // direction, here towards the robot base, when it is straight above).
        let towards = Vector3::new(c.x - goal.x, c.y - goal.y, 0.0)
            .try_normalize(1e-3)
            .unwrap_or_else(|| Vector3::new(-goal.x, -goal.y, 0.0).normalize());
        let point = goal - towards * (0.5 * half_size) - Vector3::z() * (0.3 * half_size);
        let axis = -Vector3::z() * TILT.cos() + towards * TILT.sin();
        Some((point, axis))
    }

    /// Jacobian columns (root frame) of the flange and link-7 origins at
    /// `frames` (from [`Chain::fk_into`]), for [`Self::joint_gradient`].
    pub(super) fn goal_jacobians(
        &self,
        frames: &[Pose],
        cols: &mut [Vector3<f64>],
        cols7: &mut [Vector3<f64>],
    ) {
        let origin = |l: usize| Point3::from(frames[l].translation.vector);
        self.chain
            .point_jacobian_into(frames, self.link8, &origin(self.link8), cols);
        self.chain
            .point_jacobian_into(frames, self.link7, &origin(self.link7), cols7);
    }

    /// The joint-space gradient of a term whose derivatives with respect to
    /// the flange and link-7 origins (world frame) are `d_flange`, `d_link7`;
    /// `cols`, `cols7` from [`Self::goal_jacobians`].
    pub(super) fn joint_gradient(
        &self,
        cols: &[Vector3<f64>],
        cols7: &[Vector3<f64>],
        d_flange: &Vector3<f64>,
        d_link7: &Vector3<f64>,
    ) -> [f64; DOF] {
        let rot = self.base.rotation.inverse();
        let (d8, d7) = (rot * d_flange, rot * d_link7);
        std::array::from_fn(|k| cols[k].dot(&d8) + cols7[k].dot(&d7))
    }

    /// Loss and gradient with respect to `raw` of one candidate.
    #[allow(clippy::too_many_arguments)]
    fn loss_and_grad(
        &self,
        raw: &[f64],
        problem: &Problem,
        cfg: &SolverConfig,
        sharpness: usize,
        ws: &mut Scratch,
        grad_raw: &mut [f64],
    ) -> (f64, f64) {
        let Problem {
            monitors,
            signals,
            obstacles,
        } = problem;
        let n = STEPS + 1;
        let u: Vec<f64> = raw.iter().map(|r| r.tanh()).collect();
        // States.
        ws.q.clear();
        ws.q.push(self.q0);
        for t in 0..STEPS {
            let last = ws.q[t];
            ws.q.push(std::array::from_fn(|k| last[k] + u[t * DOF + k] * DT));
        }
        let mut dq = vec![[0.0f64; DOF]; n];
        let mut loss = 0.0;
        let nl = self.chain.num_links();
        ws.frames.resize(n, vec![Pose::identity(); nl]);
        // Predicate signals and their q-gradients.
        let np = signals.len();
        let mut values = vec![0.0; np * n];
        ws.dh.clear();
        ws.dh.resize(np * n, [0.0; DOF]);
        let mut cols = vec![Vector3::zeros(); DOF];
        let mut cols7 = vec![Vector3::zeros(); DOF];
        ws.cols.resize(DOF, Vector3::zeros());
        for t in 0..n {
            let frames = &mut ws.frames[t];
            if self.chain.fk_into(&ws.q[t], frames).is_err() {
                continue;
            }
            let flange = (self.base * frames[self.link8]).translation.vector;
            let link7 = (self.base * frames[self.link7]).translation.vector;
            self.goal_jacobians(frames, &mut cols, &mut cols7);
            for (p, s) in signals.iter().enumerate() {
                let (h, d8, d7) = match s {
                    Signal::Reach(goal) => {
                        let term = goal.reach(&flange);
                        (term.value, term.d_flange, term.d_link7)
                    }
                    Signal::Down => {
                        let term = PandaGoal::down(&flange, &link7);
                        (term.value, term.d_flange, term.d_link7)
                    }
                    Signal::Obstacle(c, r) => {
                        let (h, g) = panda_obstacle(&flange, c, *r);
                        (h, g, Vector3::zeros())
                    }
                };
                values[p * n + t] = h;
                ws.dh[p * n + t] = self.joint_gradient(&cols, &cols7, &d8, &d7);
                // Every step inside an obstacle's zone is pushed out at once
                // (the smooth minimum alone only pushes the worst steps).
                if matches!(s, Signal::Obstacle(..)) && t > 0 && h > -cfg.zone_margin {
                    loss += cfg.w_zone * (h + cfg.zone_margin);
                    for k in 0..DOF {
                        dq[t][k] += cfg.w_zone * ws.dh[p * n + t][k];
                    }
                }
            }
            if t == 0 {
                continue;
            }
            // Joint limits.
            for (k, l) in self.chain.limits().iter().enumerate().take(DOF) {
                let qk = ws.q[t][k];
                if qk > l.upper {
                    loss += cfg.w_limits * (qk - l.upper);
                    dq[t][k] += cfg.w_limits;
                } else if qk < l.lower {
                    loss += cfg.w_limits * (l.lower - qk);
                    dq[t][k] -= cfg.w_limits;
                }
            }
            // Height terms of the reference.
            for (links, floor, w) in [(&self.high_links, 0.8, 1.0), (&self.low_links, 0.65, 10.0)] {
                for &l in links.iter() {
                    let p = (self.base * frames[l]).translation.vector;
                    if p.z < floor {
                        loss += w * (floor - p.z);
                        let origin = Point3::from(frames[l].translation.vector);
                        self.chain
                            .point_jacobian_into(frames, l, &origin, &mut ws.cols);
                        for k in 0..DOF {
                            dq[t][k] -= w * ws.cols[k].z;
                        }
                    }
                }
            }
            // Collisions with the real geometry, far pairs skipped by bounding balls.
            let radius = self.collision.link_radius();
            for (obstacle, ball) in obstacles {
                for (l, &rl) in radius.iter().enumerate().take(nl) {
                    if !self.collision.has_geometry(l) {
                        continue;
                    }
                    let origin = (self.base * frames[l]).translation.vector;
                    let far = match ball {
                        Some((c, r)) => (origin - c).norm() - rl - r > cfg.collision_margin,
                        None => origin.z - rl - PANDA_TABLE_Z > cfg.collision_margin,
                    };
                    if far {
                        continue;
                    }
                    let Some(prox) = self.collision.link_distance(frames, l, obstacle) else {
                        continue;
                    };
                    if prox.distance < cfg.collision_margin {
                        loss += cfg.w_collision * (cfg.collision_margin - prox.distance);
                        let g = self.collision.distance_gradient(&self.chain, frames, &prox);
                        for k in 0..DOF {
                            dq[t][k] -= cfg.w_collision * g[k];
                        }
                    }
                }
            }
        }
        // Smooth robustness hinge, at this candidate's sharpness.
        let monitor = &monitors[sharpness.min(monitors.len() - 1)];
        let trace = Trace::new(n, values).unwrap_or_else(|_| Trace::zeros(np, n));
        let mut grad = Trace::zeros(np, n);
        let rho = monitor.gradient(&mut ws.smooth, &trace, &mut grad);
        if rho < cfg.margin {
            loss += cfg.margin - rho;
            for p in 0..np {
                for t in 1..n {
                    let g = grad.column(p)[t];
                    if g != 0.0 {
                        for k in 0..DOF {
                            dq[t][k] -= g * ws.dh[p * n + t][k];
                        }
                    }
                }
            }
        }
        // Back through the integrator: dL/du_s = dt * sum_{t > s} dL/dq_t.
        let mut acc = [0.0; DOF];
        let smooth_scale = cfg.w_smooth / ((STEPS - 1) * DOF) as f64;
        for s in (0..STEPS).rev() {
            for k in 0..DOF {
                acc[k] += dq[s + 1][k];
                let i = s * DOF + k;
                let mut g = acc[k] * DT;
                if s + 1 < STEPS {
                    let d = u[i + DOF] - u[i];
                    g -= 2.0 * smooth_scale * d;
                }
                if s > 0 {
                    let d = u[i] - u[i - DOF];
                    g += 2.0 * smooth_scale * d;
                    loss += smooth_scale * d * d;
                }
                grad_raw[i] = g * (1.0 - u[i] * u[i]);
            }
        }
        (loss, rho)
    }

    /// The optimisation problem of `task`: the expanded smooth formula, its
    /// predicate signals and the obstacles (spheres, then the table).
    fn problem(&self, task: &PandaTask, cfg: &SolverConfig) -> Problem {
        // The solver's formula: every goal split into its reach and down terms.
        let expanded = expand_goals(&task.formula);
        let names = expanded.predicates();
        // One hinge on the whole formula (a hinge per top-level conjunct was
        // tried and solved fewer records: the conjuncts then fight each other),
        // at `SHARPNESS_LEVELS` temperatures `tau * 2^level`.
        let monitors = (0..SHARPNESS_LEVELS)
            .map(|level| SmoothMonitor::new(&expanded, cfg.tau * f64::from(1u32 << level)))
            .collect();
        let mut by_name: BTreeMap<String, Signal> = BTreeMap::new();
        for o in &task.scene.objects {
            let c = Vector3::from(o.centre);
            match o.role {
                ObjectRole::Obstacle => {
                    by_name.insert(obstacle_predicate(o.id), Signal::Obstacle(c, o.size));
                }
                _ => {
                    let g = goal_predicate(o.id);
                    by_name.insert(
                        format!("{g}_reach"),
                        Signal::Reach(PandaGoal {
                            centre: c,
                            half_size: o.size,
                        }),
                    );
                    by_name.insert(format!("{g}_down"), Signal::Down);
                }
            }
        }
        let signals: Vec<Signal> = names
            .iter()
            .filter_map(|p| by_name.get(p).copied())
            .collect();
        let obstacles: Vec<ObstacleBall> = task
            .scene
            .obstacles()
            .map(|o| {
                (
                    Obstacle::sphere(Point3::from(o.centre), o.size),
                    Some((Vector3::from(o.centre), o.size)),
                )
            })
            .chain(std::iter::once((Obstacle::panda_table(), None)))
            .collect();
        Problem {
            monitors,
            signals,
            obstacles,
        }
    }

    /// Optimises and verifies candidates for `task`.
    pub fn solve<R: Rng + ?Sized>(
        &self,
        task: &PandaTask,
        cfg: &SolverConfig,
        rng: &mut R,
    ) -> SolveReport {
        let problem = self.problem(task, cfg);
        let waypoints = self.waypoints(task, rng);
        let mut report = SolveReport::default();
        let mut ws = Scratch::default();
        let mut grad = vec![0.0; STEPS * DOF];
        let (b1, b2, eps) = (0.9, 0.999, 1e-2);
        // The best exact robustness of any candidate so far, after each round.
        let mut record_best: Vec<f64> = Vec::new();
        let mut best = f64::NEG_INFINITY;
        for _round in 0..=cfg.restarts {
            report.rounds += 1;
            report.rejections.clear();
            // Draw `plans_per_candidate` warm starts per candidate slot and keep
            // the ones with the best exact robustness (cheap: FK + monitor).
            let mut starts: Vec<(f64, Vec<f64>)> = (0..cfg.candidates.max(1)
                * cfg.plans_per_candidate.max(1))
                .map(|_| {
                    let raw = self.warm_start(task, &waypoints, cfg.warm_speed, rng);
                    let rho = self.exact_robustness(task, &self.rollout(&controls(&raw)));
                    (rho, raw)
                })
                .collect();
            starts.sort_by(|a, b| b.0.total_cmp(&a.0));
            starts.truncate(cfg.candidates.max(1));
            let mut cands: Vec<Candidate> = starts
                .into_iter()
                .map(|(_, raw)| Candidate {
                    m: vec![0.0; raw.len()],
                    v: vec![0.0; raw.len()],
                    raw,
                    frozen: false,
                    smooth_rho: f64::NEG_INFINITY,
                    w_collision: cfg.w_collision,
                    collision_margin: cfg.collision_margin,
                    sharpness: 0,
                    retired: false,
                    best: Vec::new(),
                })
                .collect();
            for it in 0..=cfg.iterations {
                let check = it % cfg.check_every.max(1) == 0 || it == cfg.iterations;
                if check {
                    for c in cands.iter_mut().filter(|c| !c.frozen && !c.retired) {
                        let (rho, verdict) = self.judge(task, &controls(&c.raw));
                        best = best.max(rho);
                        if let Err(Rejection::Motion(
                            MotionViolation::Collision(_) | MotionViolation::Sweep(_),
                        )) = verdict
                            && c.w_collision < cfg.w_collision * COLLISION_BOOST_CAP
                        {
                            c.w_collision *= 2.0;
                            c.collision_margin += cfg.collision_margin;
                        }
                        if let Err(Rejection::Robustness(r)) = verdict
                            && r > -NEAR_MISS
                        {
                            c.sharpness += 1;
                        }
                        match verdict {
                            Ok(demo) => {
                                c.frozen = true;
                                if report.demos.iter().all(|d| d.differs_from(&demo)) {
                                    report.demos.push(demo);
                                } else {
                                    *report.rejections.entry("duplicate".into()).or_insert(0) += 1;
                                }
                            }
                            Err(why) if it == cfg.iterations || it == 0 => {
                                let key = if it == 0 {
                                    format!("warm_start_{}", why.kind())
                                } else {
                                    why.kind().to_owned()
                                };
                                tracing::trace!(iteration = it, ?why, "candidate rejected");
                                *report.rejections.entry(key).or_insert(0) += 1;
                            }
                            Err(_) => {}
                        }
                        if report.demos.len() >= cfg.keep {
                            return report;
                        }
                        if !c.frozen && c.stalled(rho, cfg.stall_checks, cfg.stall_gain) {
                            c.retired = true;
                            *report.rejections.entry("stalled".to_owned()).or_insert(0) += 1;
                        }
                    }
                }
                if it == cfg.iterations {
                    break;
                }
                report.iterations += 1;
                let step = (it + 1) as i32;
                for c in cands.iter_mut().filter(|c| !c.frozen && !c.retired) {
                    let ccfg = SolverConfig {
                        w_collision: c.w_collision,
                        collision_margin: c.collision_margin,
                        ..*cfg
                    };
                    let (_, rho) = self.loss_and_grad(
                        &c.raw,
                        &problem,
                        &ccfg,
                        c.sharpness,
                        &mut ws,
                        &mut grad,
                    );
                    c.smooth_rho = rho;
                    for i in 0..c.raw.len() {
                        c.m[i] = b1 * c.m[i] + (1.0 - b1) * grad[i];
                        c.v[i] = b2 * c.v[i] + (1.0 - b2) * grad[i] * grad[i];
                        let mh = c.m[i] / (1.0 - b1.powi(step));
                        let vh = c.v[i] / (1.0 - b2.powi(step));
                        c.raw[i] -= cfg.learning_rate * mh / (vh.sqrt() + eps);
                    }
                }
                if cands.iter().all(|c| c.frozen || c.retired) {
                    break;
                }
            }
            if !report.demos.is_empty() {
                break;
            }
            report.closest = cands
                .iter()
                .map(|c| {
                    let u = controls(&c.raw);
                    (self.exact_robustness(task, &self.rollout(&u)), u)
                })
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, u)| u);
            // Give up when the last `patience` rounds did not raise the best
            // robustness by `patience_gain`.
            record_best.push(best);
            if no_progress(&record_best, cfg.patience, cfg.patience_gain) {
                break;
            }
        }
        report
    }
}

/// Controls `u = tanh(raw)` of a raw candidate.
fn controls(raw: &[f64]) -> Vec<[f64; DOF]> {
    raw.chunks(DOF)
        .map(|ch| std::array::from_fn(|k| ch[k].tanh()))
        .collect()
}

/// An obstacle with its bounding ball (`None`: the table top).
type ObstacleBall = (Obstacle, Option<(Vector3<f64>, f64)>);

/// What [`PandaSolver::loss_and_grad`] optimises for one task.
struct Problem {
    /// The smooth monitor of the expanded formula at each sharpness level
    /// (its predicates are `signals`, in order).
    monitors: Vec<SmoothMonitor<f64>>,
    signals: Vec<Signal>,
    obstacles: Vec<ObstacleBall>,
}

/// Scratch buffers reused across loss evaluations.
#[derive(Default)]
struct Scratch {
    q: Vec<[f64; DOF]>,
    frames: Vec<Vec<Pose>>,
    dh: Vec<[f64; DOF]>,
    cols: Vec<Vector3<f64>>,
    smooth: SmoothWorkspace<f64>,
}

/// `(X, Y)` target indices of every `!X U[a,b] Y` with goal predicates X, Y.
fn until_pairs(f: &Formula, targets: &BTreeMap<String, usize>) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    if let Formula::Until { left, right, .. } = f
        && let (Formula::Not { arg }, Formula::Pred { name: y }) = (left.as_ref(), right.as_ref())
        && let (Formula::Pred { name: x }, Some(&yi)) = (arg.as_ref(), targets.get(y))
        && let Some(&xi) = targets.get(x)
    {
        out.push((xi, yi));
    }
    for c in f.children() {
        out.extend(until_pairs(c, targets));
    }
    out
}

/// `goal_O<k>` -> `(goal_O<k>_reach & goal_O<k>_down)`.
fn expand_goals(f: &Formula) -> Formula {
    f.substitute(&|name| {
        if name.starts_with("goal_") {
            Formula::and(vec![
                Formula::pred(format!("{name}_reach")),
                Formula::pred(format!("{name}_down")),
            ])
        } else {
            Formula::pred(name)
        }
    })
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;
    use crate::panda::{SceneConfig, Skeleton};
    use crate::seed::record_rng;

    /// The tilted posture under an obstacle: the flange point is inside the
    /// reach ball, the hand still counts as down, and link 7 (0.107 m up the
    /// hand axis) is farther from the obstacle than with the hand straight down.
    #[test]
    fn tilted_goal_keeps_the_goal_and_clears_the_obstacle() {
        use crate::panda::test_objects::{cube, sphere};
        let cube = cube(3, [0.45, 0.2, 0.66], 0.04);
        let sphere = sphere(5, [0.47, 0.19, 0.9], 0.06);
        let goal = PandaGoal {
            centre: Vector3::from(cube.centre),
            half_size: cube.size,
        };
        let point = Vector3::new(0.45, 0.2, 0.76);
        let objects = vec![cube, sphere];
        let (flange, axis) = PandaSolver::tilted_goal(&point, 0.04, &objects).unwrap();
        let link7 = flange - 0.107 * axis;
        assert!(goal.reach(&flange).value > 0.0);
        assert!(PandaGoal::down(&flange, &link7).value > 0.0);
        let c: Vector3<f64> = Vector3::from(objects[1].centre);
        let straight: Vector3<f64> = point + 0.107 * Vector3::z();
        assert!((link7 - c).norm() > (straight - c).norm() + 0.03);
        // Nothing above: no tilted posture.
        assert!(PandaSolver::tilted_goal(&point, 0.04, &objects[..1]).is_none());
    }

    /// Stall and patience: the running maximum must rise by `gain` within
    /// `window` entries; sequences worked by hand.
    #[test]
    fn no_progress_needs_a_rise_of_gain_within_the_window() {
        // Too short, or no window: never.
        assert!(!no_progress(&[-1.0, -1.0], 2, 0.01));
        assert!(!no_progress(&[-1.0; 9], 0, 0.01));
        // -1.0 -> -0.995 over 2 entries: a rise of 0.005 < 0.01.
        assert!(no_progress(&[-1.0, -0.999, -0.995], 2, 0.01));
        // -1.0 -> -0.98: 0.02 >= 0.01; the window looks back 2 entries only.
        assert!(!no_progress(&[-1.0, -0.99, -0.98], 2, 0.01));
        assert!(no_progress(&[-1.0, -0.98, -0.98, -0.975], 2, 0.01));
        // -inf stays -inf: no progress (NaN difference).
        assert!(no_progress(&[f64::NEG_INFINITY; 3], 2, 0.01));
        assert!(!no_progress(&[f64::NEG_INFINITY, -2.0, -1.0], 2, 0.01));
    }

    /// A candidate stalls only while its best exact robustness is not positive.
    #[test]
    fn a_candidate_with_positive_robustness_never_stalls() {
        let mut c = Candidate {
            raw: Vec::new(),
            m: Vec::new(),
            v: Vec::new(),
            frozen: false,
            smooth_rho: 0.0,
            w_collision: 1.0,
            collision_margin: 0.005,
            sharpness: 0,
            retired: false,
            best: Vec::new(),
        };
        // Best -0.1, -0.1, -0.1: stalled at the third check with window 2.
        assert!(!c.stalled(-0.1, 2, 0.003));
        assert!(!c.stalled(-0.2, 2, 0.003));
        assert!(c.stalled(-0.15, 2, 0.003));
        // A positive robustness (a contact kept it from verifying) ends stalling.
        assert!(!c.stalled(0.01, 2, 0.003));
        assert!(!c.stalled(0.01, 2, 0.003));
        assert!(!c.stalled(-0.5, 2, 0.003));
        assert_eq!(c.best, vec![-0.1, -0.1, -0.1, 0.01, 0.01, 0.01]);
    }

    /// `explain` splits the formula into its top-level conjuncts: the exact
    /// robustness of a conjunction is the minimum over them.
    #[test]
    fn explained_conjuncts_recompose_the_robustness() {
        let solver = PandaSolver::new().unwrap();
        let skeleton = Skeleton::panda_q0().unwrap();
        let cfg = SolverConfig::default();
        for record in 0..8 {
            let mut rng = record_rng(11, record);
            let task =
                PandaTask::sample(&mut rng, &SceneConfig::default(), &skeleton, None).unwrap();
            let waypoints = solver.waypoints(&task, &mut rng);
            let u = controls(&solver.warm_start(&task, &waypoints, cfg.warm_speed, &mut rng));
            let (rows, verdict) = solver.explain(&task, &u);
            assert!(!rows.is_empty());
            let min = rows.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
            let whole = solver.exact_robustness(&task, &solver.rollout(&u));
            assert_eq!(min, whole, "record {record}");
            assert_eq!(verdict == "verified", solver.verify(&task, &u).is_ok());
        }
    }

    /// The analytic gradient of the whole objective (chain Jacobians, smooth
    /// robustness, collision distances, integrator, tanh) against central
    /// finite differences of the objective itself.
    #[test]
    fn objective_gradient_matches_finite_differences() {
        let solver = PandaSolver::new().unwrap();
        let skeleton = Skeleton::panda_q0().unwrap();
        // A soft temperature keeps the objective smooth at the FD scale.
        let cfg = SolverConfig {
            tau: 20.0,
            ..SolverConfig::default()
        };
        for record in 0..6 {
            let mut rng = record_rng(3, record);
            let task =
                PandaTask::sample(&mut rng, &SceneConfig::default(), &skeleton, None).unwrap();
            let problem = solver.problem(&task, &cfg);
            let waypoints = solver.waypoints(&task, &mut rng);
            let mut raw = solver.warm_start(&task, &waypoints, cfg.warm_speed, &mut rng);
            for r in raw.iter_mut() {
                *r += rng.random_range(-0.3..0.3);
            }
            let mut ws = Scratch::default();
            let mut grad = vec![0.0; raw.len()];
            solver.loss_and_grad(&raw, &problem, &cfg, 0, &mut ws, &mut grad);
            let mut scratch = vec![0.0; raw.len()];
            let h = 1e-6;
            for _ in 0..40 {
                let i = rng.random_range(0..raw.len());
                let mut plus = raw.clone();
                plus[i] += h;
                let mut minus = raw.clone();
                minus[i] -= h;
                let lp = solver
                    .loss_and_grad(&plus, &problem, &cfg, 0, &mut ws, &mut scratch)
                    .0;
                let lm = solver
                    .loss_and_grad(&minus, &problem, &cfg, 0, &mut ws, &mut scratch)
                    .0;
                let fd = (lp - lm) / (2.0 * h);
                assert!(
                    (fd - grad[i]).abs() < 1e-4 * (1.0 + fd.abs()),
                    "record {record} coordinate {i}: fd {fd} analytic {}",
                    grad[i]
                );
            }
        }
    }
}
