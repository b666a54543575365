//! [`generate`]: Panda records in parallel, each from `record_rng(seed, i)`;
//! [`sample_record_task`]: the task of a record, drawn the same way by
//! generation and by `datagen render` (which uses the default scene config).

use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use vtla::scene::SceneObject;
use vtla::stl::Formula;

use super::scene::{SceneConfig, Skeleton};
use super::solver::{Demonstration, PandaSolver, SolverConfig};
use super::tasks::{CheckedTask, Family, PandaTask, TaskError};
use crate::seed::record_rng;
use crate::summary::{RecordTally, Summary};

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
    pub failure: Option<String>,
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
        !cfg.reject_unreachable_tasks || solver.unreachable_requirement(task).is_none()
    })
}

/// The failure key of a record whose task could not be drawn (stable for the
/// summary's counts, the message with its numbers goes to the log) and the
/// scenes the unreachable-task rule rejected before it gave up.
pub fn task_failure(e: &TaskError) -> (String, u32) {
    match e {
        TaskError::Rejected { scenes } => ("scene_rejected".to_owned(), *scenes),
        e => (format!("scene: {e}"), 0),
    }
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
            let (failure, rejected_scenes) = task_failure(&e);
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
            .map_or("robustness", |r| r.kind());
        tracing::debug!(index, formula = %task.text(), why, "no verified demonstration");
        return PandaOutcome {
            index,
            family: Some(task.family),
            record: None,
            failure: Some(format!("unsolved_{why}")),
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

/// Generates records `0..records` in rayon's current pool, calling `progress`
/// after each; outcomes are in index order whatever the thread count.
pub fn generate(
    cfg: &PandaConfig,
    seed: u64,
    records: u64,
    progress: &(dyn Fn(bool) + Sync),
) -> Result<(Vec<PandaOutcome>, Summary), vtla::robot::RobotError> {
    let solver = PandaSolver::new()?;
    let skeleton = Skeleton::panda_q0()?;
    let t0 = Instant::now();
    let outcomes: Vec<(PandaOutcome, f64)> = (0..records)
        .into_par_iter()
        .map(|i| {
            let t = Instant::now();
            let o = generate_record(&solver, &skeleton, cfg, seed, i);
            progress(o.record.is_some());
            (o, t.elapsed().as_secs_f64())
        })
        .collect();
    let (outcomes, record_s): (Vec<PandaOutcome>, Vec<f64>) = outcomes.into_iter().unzip();
    let tallies = outcomes.iter().map(|o| RecordTally {
        family: o.family.map_or(u8::MAX, Family::code),
        demos: o.record.as_ref().map_or(0, |r| r.demos.len() as u64),
        failure: o.failure.clone(),
        rejected_scenes: u64::from(o.rejected_scenes),
        rollouts: Default::default(),
    });
    let summary = Summary::new(
        tallies,
        &Family::ALL.map(Family::name),
        t0.elapsed().as_secs_f64(),
    )
    .with_record_seconds(record_s);
    Ok((outcomes, summary))
}
