//! The objective: the expanded smooth-robustness hinge, joint limits, link
//! heights, collision penalties and smoothness of a candidate, with its
//! analytic gradient (chain Jacobians, reverse-mode smooth robustness).

// Index loops over the seven joints and the 65 states read clearer than zips.
#![allow(clippy::needless_range_loop)]

use std::collections::BTreeMap;

use nalgebra::{Point3, Vector3};
use vtla::robot::{Obstacle, PANDA_TABLE_Z, Pose};
use vtla::scene::ObjectRole;
use vtla::stl::predicate::{PandaGoal, panda_obstacle};
use vtla::stl::{Formula, SmoothMonitor, SmoothWorkspace, Trace};

use super::*;
use crate::panda::tasks::{PandaTask, goal_predicate, obstacle_predicate};

/// Predicate signal kinds of the expanded (solver) formula.
#[derive(Clone, Copy, Debug)]
enum Signal {
    Reach(PandaGoal),
    Down,
    Obstacle(Vector3<f64>, f64),
}

/// Temperatures of the smooth robustness: `tau * 2^level`, level < this.
const SHARPNESS_LEVELS: usize = 5;

/// Controls `u = tanh(raw)` of a raw candidate.
pub(super) fn controls(raw: &[f64]) -> Vec<[f64; DOF]> {
    raw.chunks(DOF)
        .map(|ch| std::array::from_fn(|k| ch[k].tanh()))
        .collect()
}

/// An obstacle with its bounding ball (`None`: the table top).
type ObstacleBall = (Obstacle, Option<(Vector3<f64>, f64)>);

/// What [`PandaSolver::loss_and_grad`] optimises for one task.
pub(super) struct Problem {
    /// The smooth monitor of the expanded formula at each sharpness level
    /// (its predicates are `signals`, in order).
    monitors: Vec<SmoothMonitor<f64>>,
    signals: Vec<Signal>,
    obstacles: Vec<ObstacleBall>,
}

/// Scratch buffers reused across loss evaluations.
#[derive(Default)]
pub(super) struct Scratch {
    q: Vec<[f64; DOF]>,
    frames: Vec<Vec<Pose>>,
    dh: Vec<[f64; DOF]>,
    cols: Vec<Vector3<f64>>,
    smooth: SmoothWorkspace<f64>,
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

impl PandaSolver {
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
    pub(super) fn loss_and_grad(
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
    pub(super) fn problem(&self, task: &PandaTask, cfg: &SolverConfig) -> Problem {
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
