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
//! Every `check_every` iterations the candidates are *verified*: exact
//! robustness of the task formula > 0, joint position and velocity limits, and
//! the swept collision check (obstacles, table, self) between all states. A
//! verified candidate is frozen; the solve stops once `keep` are verified, or
//! after `restarts` fresh rounds.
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
//! Tuned on 200 records (seed 3): 189 solved (94.5%); per family 46/47,
//! 48/54, 58/61, 37/38.

// Index loops over the seven joints and the 65 states read clearer than zips.
#![allow(clippy::needless_range_loop)]

use std::collections::BTreeMap;

use nalgebra::{Point3, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};
use vtla::robot::{
    Chain, CollisionModel, CollisionOptions, IkOptions, IkSolver, IkTarget, Obstacle,
    OrientationGoal, PANDA_Q0, Pose, Robot, RobotError, SweepChecker, SweepOptions, panda_base,
};
use vtla::scene::{ObjectRole, SceneObject};
use vtla::stl::predicate::{PandaGoal, panda_obstacle};
use vtla::stl::{Formula, Monitor, SmoothMonitor, SmoothWorkspace, Trace};

use super::tasks::{PandaTask, goal_predicate, obstacle_predicate};

/// Number of controls per trajectory.
pub const STEPS: usize = 64;
/// Seconds per control step.
pub const DT: f64 = 0.05;
const DOF: usize = 7;

/// Options of [`PandaSolver::solve`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// Extra rounds with fresh warm starts when a round verifies nothing (default: 10).
    pub restarts: usize,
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
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            candidates: 16,
            plans_per_candidate: 1,
            iterations: 300,
            check_every: 10,
            restarts: 10,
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
}

/// Why a trajectory failed verification.
#[derive(Clone, Debug, PartialEq)]
pub enum Rejection {
    /// Exact robustness is not positive.
    Robustness(f64),
    /// Joint position or velocity limit.
    Limits(String),
    /// Contact found by the swept check.
    Collision(String),
}

impl Rejection {
    /// A short label: `robustness`, `limits`, `collision`.
    pub fn kind(&self) -> &'static str {
        match self {
            Rejection::Robustness(_) => "robustness",
            Rejection::Limits(_) => "limits",
            Rejection::Collision(_) => "collision",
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

/// How far above a target the optional via point of a hop is (m).
const VIA_LIFT: f64 = 0.15;

/// IK solutions per scene object: at the reach-ball centre and above it.
struct Waypoints {
    at: Vec<Option<[f64; DOF]>>,
    above: Vec<Option<[f64; DOF]>>,
}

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
}

impl PandaSolver {
    /// The solver for the embedded Panda URDF.
    pub fn new() -> Result<PandaSolver, RobotError> {
        let robot = Robot::panda()?;
        let chain = robot.panda_arm_chain()?;
        let collision = CollisionModel::new(&robot, &chain, &CollisionOptions::panda())?;
        let link = |i: u32| chain.link_index(&format!("panda_link{i}"));
        Ok(PandaSolver {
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

    /// The obstacles a trajectory must not touch: the spheres and the table.
    fn obstacles(scene_objects: &[SceneObject]) -> Vec<Obstacle> {
        let mut obs: Vec<Obstacle> = scene_objects
            .iter()
            .filter(|o| o.role == ObjectRole::Obstacle)
            .map(|o| Obstacle::sphere(Point3::from(o.centre), o.size))
            .collect();
        obs.push(Obstacle::panda_table());
        obs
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

    /// Exact robustness of `task` on the states `q`, from the flange and link7
    /// positions (goal = min(reach, gripper down)).
    pub fn exact_robustness(&self, task: &PandaTask, q: &[[f64; DOF]]) -> f64 {
        let monitor = Monitor::<f64>::new(&task.formula);
        let objects: BTreeMap<String, &SceneObject> = task
            .scene
            .objects
            .iter()
            .map(|o| {
                let name = match o.role {
                    ObjectRole::Obstacle => obstacle_predicate(o.id),
                    _ => goal_predicate(o.id),
                };
                (name, o)
            })
            .collect();
        let mut frames = vec![Pose::identity(); self.chain.num_links()];
        let mut cols: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for qt in q {
            if self.chain.fk_into(qt, &mut frames).is_err() {
                return f64::NEG_INFINITY;
            }
            let flange = (self.base * frames[self.link8]).translation.vector;
            let link7 = (self.base * frames[self.link7]).translation.vector;
            for (name, o) in &objects {
                let c = Vector3::from(o.centre);
                let h = match o.role {
                    ObjectRole::Obstacle => panda_obstacle(&flange, &c, o.size).0,
                    _ => PandaGoal {
                        centre: c,
                        half_size: o.size,
                    }
                    .value(&flange, &link7),
                };
                cols.entry(name.clone()).or_default().push(h);
            }
        }
        match monitor.trace_from_columns(&cols) {
            Ok(trace) => monitor.robustness(&trace),
            Err(_) => f64::NEG_INFINITY,
        }
    }

    /// Full verification of a control sequence; `Ok` carries the demonstration.
    pub fn verify(&self, task: &PandaTask, u: &[[f64; DOF]]) -> Result<Demonstration, Rejection> {
        let q = self.rollout(u);
        let rho = self.exact_robustness(task, &q);
        if rho.is_nan() || rho <= 0.0 {
            return Err(Rejection::Robustness(rho));
        }
        self.chain
            .check_trajectory(&q, DT)
            .map_err(|e| Rejection::Limits(e.to_string()))?;
        if u.iter().flatten().any(|v| v.abs() > 1.0) {
            return Err(Rejection::Limits("a control exceeds 1 rad/s".into()));
        }
        let obstacles = Self::obstacles(&task.scene.objects);
        let sweep = SweepChecker::new(&self.chain, &self.collision, SweepOptions::default());
        let report = sweep
            .check(&q, &obstacles)
            .map_err(|e| Rejection::Collision(e.to_string()))?;
        if let Some(hit) = report.first_hit {
            return Err(Rejection::Collision(format!(
                "{:?} at step {}",
                hit.kind, hit.step
            )));
        }
        Ok(Demonstration {
            q,
            u: u.to_vec(),
            robustness: rho,
            clearance: report.min_distance,
        })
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
        rng: &mut R,
    ) -> Vec<f64> {
        const SPEED: f64 = 0.97;
        let targets: BTreeMap<String, usize> = task
            .scene
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.role != ObjectRole::Obstacle)
            .map(|(i, o)| (goal_predicate(o.id), i))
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
            (far / (SPEED * DT)).ceil() as usize
        };
        for &i in &order {
            let v = visits[i];
            let Some(qk) = waypoints.at[v.target] else {
                continue;
            };
            // Half of the hops come down onto the target from above it, which
            // clears obstacles on the table between two targets.
            let via = waypoints.above[v.target].filter(|_| rng.random_bool(0.5));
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
                let u = ((target[k] - q[k]) / (steps_left * DT)).clamp(-SPEED, SPEED);
                q[k] += u * DT;
                raw.push(u.atanh());
            }
        }
        raw
    }

    /// Gripper-down IK solution of the flange at each target's reach-ball
    /// centre (`None` for obstacles and unreachable targets).
    fn waypoints(&self, task: &PandaTask) -> Waypoints {
        Waypoints {
            at: self.ik_waypoints(task, 0.0),
            above: self.ik_waypoints(task, VIA_LIFT),
        }
    }

    /// Gripper-down IK of the flange `lift` metres above each target's
    /// reach-ball centre (`None` for obstacles and unreachable points).
    fn ik_waypoints(&self, task: &PandaTask, lift: f64) -> Vec<Option<[f64; DOF]>> {
        let ik = IkSolver::new(&self.chain, IkOptions::default());
        let inv = self.base.inverse();
        task.scene
            .objects
            .iter()
            .map(|o| {
                if o.role == ObjectRole::Obstacle {
                    return None;
                }
                let world = Point3::new(
                    o.centre[0],
                    o.centre[1],
                    o.centre[2] + PandaGoal::HEIGHT_OFFSET + lift,
                );
                let target = IkTarget {
                    link: self.link8,
                    tool_point: Point3::origin(),
                    position: inv * world,
                    orientation: OrientationGoal::gripper_down(),
                };
                let sol = ik.solve(&target, &self.q0).ok()?;
                // Joint 7 turns the hand about the flange axis, which moves
                // neither the flange nor the link7 -> link8 direction: the goal
                // does not depend on it, so the warm start leaves it at q0's.
                (sol.position_error < 0.5 * o.size).then(|| {
                    std::array::from_fn(|k| if k == DOF - 1 { self.q0[k] } else { sol.q[k] })
                })
            })
            .collect()
    }

    /// Loss and gradient with respect to `raw` of one candidate.
    #[allow(clippy::too_many_arguments)]
    fn loss_and_grad(
        &self,
        raw: &[f64],
        problem: &Problem,
        cfg: &SolverConfig,
        ws: &mut Scratch,
        grad_raw: &mut [f64],
    ) -> (f64, f64) {
        let Problem {
            conjuncts,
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
            let flange_root = frames[self.link8].translation.vector;
            let link7_root = frames[self.link7].translation.vector;
            let flange = (self.base * frames[self.link8]).translation.vector;
            let link7 = (self.base * frames[self.link7]).translation.vector;
            self.chain.point_jacobian_into(
                frames,
                self.link8,
                &Point3::from(flange_root),
                &mut cols,
            );
            self.chain.point_jacobian_into(
                frames,
                self.link7,
                &Point3::from(link7_root),
                &mut cols7,
            );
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
                let rot = self.base.rotation;
                let (d8, d7) = (rot.inverse() * d8, rot.inverse() * d7);
                ws.dh[p * n + t] = std::array::from_fn(|k| cols[k].dot(&d8) + cols7[k].dot(&d7));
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
                        None => origin.z - rl - 0.62 > cfg.collision_margin,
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
        // Smooth robustness hinge(s).
        let mut rho = f64::INFINITY;
        for (monitor, cols) in conjuncts {
            let mut vals = Vec::with_capacity(cols.len() * n);
            for &p in cols {
                vals.extend_from_slice(&values[p * n..(p + 1) * n]);
            }
            let trace = Trace::new(n, vals).unwrap_or_else(|_| Trace::zeros(cols.len(), n));
            let mut grad = Trace::zeros(cols.len(), n);
            let r = monitor.gradient(&mut ws.smooth, &trace, &mut grad);
            rho = rho.min(r);
            if r < cfg.margin {
                loss += cfg.margin - r;
                for (local, &p) in cols.iter().enumerate() {
                    for t in 1..n {
                        let g = grad.column(local)[t];
                        if g != 0.0 {
                            for k in 0..DOF {
                                dq[t][k] -= g * ws.dh[p * n + t][k];
                            }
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
        // tried and solved fewer records: the conjuncts then fight each other).
        let conjuncts = vec![(
            SmoothMonitor::new(&expanded, cfg.tau),
            (0..names.len()).collect(),
        )];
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
            conjuncts,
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
        let waypoints = self.waypoints(task);
        let mut report = SolveReport::default();
        let mut ws = Scratch::default();
        let mut grad = vec![0.0; STEPS * DOF];
        let (b1, b2, eps) = (0.9, 0.999, 1e-2);
        for _round in 0..=cfg.restarts {
            report.rounds += 1;
            report.rejections.clear();
            // Draw `plans_per_candidate` warm starts per candidate slot and keep
            // the ones with the best exact robustness (cheap: FK + monitor).
            let mut starts: Vec<(f64, Vec<f64>)> = (0..cfg.candidates.max(1)
                * cfg.plans_per_candidate.max(1))
                .map(|_| {
                    let raw = self.warm_start(task, &waypoints, rng);
                    let u: Vec<[f64; DOF]> = raw
                        .chunks(DOF)
                        .map(|ch| std::array::from_fn(|k| ch[k].tanh()))
                        .collect();
                    (self.exact_robustness(task, &self.rollout(&u)), raw)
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
                })
                .collect();
            for it in 0..=cfg.iterations {
                let check = it % cfg.check_every.max(1) == 0 || it == cfg.iterations;
                if check {
                    for c in cands.iter_mut().filter(|c| !c.frozen) {
                        let u: Vec<[f64; DOF]> = c
                            .raw
                            .chunks(DOF)
                            .map(|ch| std::array::from_fn(|k| ch[k].tanh()))
                            .collect();
                        match self.verify(task, &u) {
                            Ok(demo) => {
                                c.frozen = true;
                                report.demos.push(demo);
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
                    }
                }
                if it == cfg.iterations {
                    break;
                }
                report.iterations += 1;
                let step = (it + 1) as i32;
                for c in cands.iter_mut().filter(|c| !c.frozen) {
                    let (_, rho) = self.loss_and_grad(&c.raw, &problem, cfg, &mut ws, &mut grad);
                    c.smooth_rho = rho;
                    for i in 0..c.raw.len() {
                        c.m[i] = b1 * c.m[i] + (1.0 - b1) * grad[i];
                        c.v[i] = b2 * c.v[i] + (1.0 - b2) * grad[i] * grad[i];
                        let mh = c.m[i] / (1.0 - b1.powi(step));
                        let vh = c.v[i] / (1.0 - b2.powi(step));
                        c.raw[i] -= cfg.learning_rate * mh / (vh.sqrt() + eps);
                    }
                }
                if cands.iter().all(|c| c.frozen) {
                    break;
                }
            }
            if !report.demos.is_empty() {
                break;
            }
        }
        report
    }
}

/// An obstacle with its bounding ball (`None`: the table top).
type ObstacleBall = (Obstacle, Option<(Vector3<f64>, f64)>);

/// What [`PandaSolver::loss_and_grad`] optimises for one task.
struct Problem {
    /// One smooth monitor per top-level conjunct, with the indices of its
    /// predicates among `signals`.
    conjuncts: Vec<(SmoothMonitor<f64>, Vec<usize>)>,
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
    match f {
        Formula::Pred { name } if name.starts_with("goal_") => Formula::and(vec![
            Formula::pred(format!("{name}_reach")),
            Formula::pred(format!("{name}_down")),
        ]),
        Formula::Pred { .. } | Formula::True | Formula::False => f.clone(),
        Formula::Not { arg } => Formula::not(expand_goals(arg)),
        Formula::And { args } => Formula::And {
            args: args.iter().map(expand_goals).collect(),
        },
        Formula::Or { args } => Formula::Or {
            args: args.iter().map(expand_goals).collect(),
        },
        Formula::Eventually { interval, arg } => Formula::Eventually {
            interval: *interval,
            arg: Box::new(expand_goals(arg)),
        },
        Formula::Always { interval, arg } => Formula::Always {
            interval: *interval,
            arg: Box::new(expand_goals(arg)),
        },
        Formula::Until {
            interval,
            left,
            right,
        } => Formula::Until {
            interval: *interval,
            left: Box::new(expand_goals(left)),
            right: Box::new(expand_goals(right)),
        },
    }
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;
    use crate::panda::{SceneConfig, Skeleton};
    use crate::seed::record_rng;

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
            let waypoints = solver.waypoints(&task);
            let mut raw = solver.warm_start(&task, &waypoints, &mut rng);
            for r in raw.iter_mut() {
                *r += rng.random_range(-0.3..0.3);
            }
            let mut ws = Scratch::default();
            let mut grad = vec![0.0; raw.len()];
            solver.loss_and_grad(&raw, &problem, &cfg, &mut ws, &mut grad);
            let mut scratch = vec![0.0; raw.len()];
            let h = 1e-6;
            for _ in 0..40 {
                let i = rng.random_range(0..raw.len());
                let mut plus = raw.clone();
                plus[i] += h;
                let mut minus = raw.clone();
                minus[i] -= h;
                let lp = solver
                    .loss_and_grad(&plus, &problem, &cfg, &mut ws, &mut scratch)
                    .0;
                let lm = solver
                    .loss_and_grad(&minus, &problem, &cfg, &mut ws, &mut scratch)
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
