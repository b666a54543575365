//! The Adam loop of [`PandaSolver::solve`]: rounds of candidates optimised
//! from warm starts, verified every `check_every` iterations, with adaptive
//! penalties and the stall and patience rules.

// Index loops over the seven joints and the 65 states read clearer than zips.
#![allow(clippy::needless_range_loop)]

use rand::Rng;
use vtla::eval::MotionViolation;

use super::objective::{Scratch, controls};
use super::*;
use crate::panda::tasks::PandaTask;

/// A candidate's collision weight grows at most to this multiple of the
/// configured one.
const COLLISION_BOOST_CAP: f64 = 32.0;

/// Exact robustness above `-NEAR_MISS` counts as a near miss.
const NEAR_MISS: f64 = 0.02;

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

#[cfg(test)]
mod tests {

    use super::*;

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
}
