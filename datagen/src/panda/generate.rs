//! [`generate_record`]: one Panda record from `record_rng(seed, i)` (the
//! dataset driver, `crate::episode::generate`, runs them in parallel);
//! [`sample_record_task`]: the task of a record, drawn the same way by
//! generation, `datagen tasks` and `datagen render`; [`Failure`]: why a record
//! has no demonstration.

use serde::{Deserialize, Serialize};
use vtla::scene::SceneObject;
use vtla::stl::Formula;

use super::scene::{SceneConfig, Skeleton};
use super::solver::{Demonstration, PandaSolver, Rejection, SolverConfig};
use super::tasks::{CheckedTask, Family, PandaTask, TaskError};
use crate::seed::record_rng;
use vtla::eval::MotionViolation;

/// Panda generation settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PandaConfig {
    /// Scene distributions.
    pub scene: SceneConfig,
    /// Expert solver options.
    pub solver: SolverConfig,
}

/// One generated record (written only when it has a verified demonstration).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PandaRecord {
    /// Record index.
    pub index: u64,
    /// Family.
    pub family: Family,
    /// Family code 0..3.
    pub family_code: u8,
    /// Canonical formula text.
    pub formula: String,
    /// The formula's JSON form.
    pub formula_json: Formula,
    /// Stable formula id (split key).
    pub formula_id: String,
    /// Scene objects (targets, then obstacles).
    pub objects: Vec<SceneObject>,
    /// Verified demonstrations.
    pub demos: Vec<Demonstration>,
}

/// Why a Panda record has no demonstration (AntMaze's counterpart is
/// [`crate::antmaze::Failure`]); [`Failure::key`] is its name in the
/// tallies and in `summary.json`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Failure {
    /// What the closest candidate of the last round (highest exact
    /// robustness) still lacked: positive robustness (`unsolved_robustness`),
    /// ...
    UnsolvedRobustness,
    /// ... the swept collision check (`unsolved_collision`) ...
    UnsolvedCollision,
    /// ... or the joint, velocity and control limits (`unsolved_limits`).
    UnsolvedLimits,
    /// Every placed scene broke the unreachable-task rule (`scene_rejected`).
    SceneRejected,
    /// No scene could be placed (`scene: ` and the reason).
    Scene(String),
}

impl Failure {
    /// The failure's key in the tallies and `summary.json`.
    pub fn key(&self) -> String {
        match self {
            Failure::UnsolvedRobustness => "unsolved_robustness".to_owned(),
            Failure::UnsolvedCollision => "unsolved_collision".to_owned(),
            Failure::UnsolvedLimits => "unsolved_limits".to_owned(),
            Failure::SceneRejected => "scene_rejected".to_owned(),
            Failure::Scene(why) => format!("scene: {why}"),
        }
    }

    /// The failure of a record whose closest candidate was rejected for `r`.
    pub fn unsolved(r: &Rejection) -> Failure {
        match r {
            Rejection::Robustness(_) => Failure::UnsolvedRobustness,
            Rejection::Motion(MotionViolation::Collision(_) | MotionViolation::Sweep(_)) => {
                Failure::UnsolvedCollision
            }
            Rejection::Motion(_) => Failure::UnsolvedLimits,
        }
    }

    /// The failure of a record whose task could not be drawn, and the scenes
    /// the unreachable-task rule rejected before it gave up.
    pub fn of_task(e: &TaskError) -> (Failure, u32) {
        match e {
            TaskError::Rejected { scenes } => (Failure::SceneRejected, *scenes),
            e => (Failure::Scene(e.to_string()), 0),
        }
    }
}

/// A record's result.
#[derive(Clone, Debug, PartialEq)]
pub struct PandaOutcome {
    /// Record index.
    pub index: u64,
    /// Family.
    pub family: Option<Family>,
    /// The record, if solved.
    pub record: Option<PandaRecord>,
    /// Why not.
    pub failure: Option<Failure>,
    /// Scenes the unreachable-task rule redrew before this record's.
    pub rejected_scenes: u32,
}

/// Draws a record's task from its generator `rng`:
/// [`PandaTask::sample_checked`] with the unreachable-task rule (the formula
/// may not need targets the arm cannot reach without contact,
/// [`PandaSolver::unreachable_requirement`]) when
/// `cfg.reject_unreachable_tasks`, else the reference rules alone.
pub fn sample_record_task<R: rand::Rng + ?Sized>(
    solver: &PandaSolver,
    skeleton: &Skeleton,
    cfg: &SceneConfig,
    rng: &mut R,
) -> Result<CheckedTask, TaskError> {
    PandaTask::sample_checked(rng, cfg, skeleton, None, |task| {
        !cfg.reject_unreachable_tasks || !solver.requires_unreachable(task)
    })
}

/// Makes record `index`.
pub fn generate_record(
    solver: &PandaSolver,
    skeleton: &Skeleton,
    cfg: &PandaConfig,
    seed: u64,
    index: u64,
) -> PandaOutcome {
    let mut rng = record_rng(seed, index);
    let (task, rejected_scenes) = match sample_record_task(solver, skeleton, &cfg.scene, &mut rng) {
        Ok(t) => (t.task, t.rejected_scenes),
        Err(e) => {
            tracing::debug!(index, error = %e, "no task");
            let (failure, rejected_scenes) = Failure::of_task(&e);
            return PandaOutcome {
                index,
                family: None,
                record: None,
                failure: Some(failure),
                rejected_scenes,
            };
        }
    };
    let report = solver.solve(&task, &cfg.solver, &mut rng);
    if report.demos.is_empty() {
        // The reason is what the closest candidate (highest exact
        // robustness) still lacked: `unsolved_robustness`,
        // `unsolved_collision` or `unsolved_limits`.
        let why = report
            .closest
            .as_ref()
            .and_then(|u| solver.verify(&task, u).err())
            .map_or(Failure::UnsolvedRobustness, |r| Failure::unsolved(&r));
        tracing::debug!(index, formula = %task.text(), why = why.key(), "no verified demonstration");
        return PandaOutcome {
            index,
            family: Some(task.family),
            record: None,
            failure: Some(why),
            rejected_scenes,
        };
    }
    PandaOutcome {
        index,
        family: Some(task.family),
        record: Some(PandaRecord {
            index,
            family: task.family,
            family_code: task.family.code(),
            formula: task.text(),
            formula_id: task.formula_id(),
            formula_json: task.formula.clone(),
            objects: task.scene.objects.clone(),
            demos: report.demos,
        }),
        failure: None,
        rejected_scenes,
    }
}
