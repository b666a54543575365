//! Verification: a candidate's exact robustness through the core scorer
//! ([`vtla::eval::PandaScorer`], the one evaluation uses), the motion verdict,
//! and [`Rejection`], why a candidate failed.

// Index loops over the seven joints and the 65 states read clearer than zips.
#![allow(clippy::needless_range_loop)]

use vtla::eval::MotionViolation;
use vtla::stl::Formula;

use super::*;
use crate::panda::tasks::{PandaTask, panda_aps};

/// Why a trajectory failed verification.
#[derive(Debug)]
pub enum Rejection {
    /// Exact robustness is not positive.
    Robustness(f64),
    /// The motion verdict of [`PandaScorer::check_motion`] (the one
    /// evaluation applies to candidates): the start, the integration of the
    /// controls, a control or joint limit, or a contact of the swept check.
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

impl PandaSolver {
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
    pub(super) fn judge(
        &self,
        task: &PandaTask,
        u: &[[f64; DOF]],
    ) -> (f64, Result<Demonstration, Rejection>) {
        let q = self.rollout(u);
        let rho = self.exact_robustness(task, &q);
        let tracked = if rho.is_nan() { f64::NEG_INFINITY } else { rho };
        let verdict = if rho.is_nan() || rho <= 0.0 {
            Err(Rejection::Robustness(rho))
        } else {
            match self
                .scorer
                .check_motion(&self.q0, &q, u, &task.scene.objects)
            {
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
}

#[cfg(test)]
mod tests {

    use super::*;
    use crate::panda::solver::objective::controls;
    use crate::panda::{SceneConfig, Skeleton};
    use crate::seed::record_rng;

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
}
