//! [`write_outputs`]: `plan.mcap`, `plan.json` and `plan.timing.json`.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;
use vtla::episode::format::{DatasetIndex, FORMAT_VERSION, IndexEntry};
use vtla::episode::{Domain, INDEX_FILE};
use vtla_datagen::scene_file::{Scene, SceneDemos, USER_FAMILY_CODE, write_scene_episode};

use vtla_learn::Policy;
use vtla_learn::eval::TaskScorer;

use crate::error::{PlanError, Result};
use crate::pipeline::{Candidate, Outcome, Planned, StageTimes, run_palette};

/// The episode file of the plans.
pub const PLAN_MCAP: &str = "plan.mcap";
/// The plans as JSON (deterministic).
pub const PLAN_JSON: &str = "plan.json";
/// Wall-clock seconds per stage (not deterministic).
pub const PLAN_TIMING: &str = "plan.timing.json";

/// One kept plan in `plan.json`.
#[derive(Debug, Serialize)]
struct PlanEntry {
    /// 0 = best.
    rank: usize,
    /// Position in sampling order.
    candidate: usize,
    /// Exact robustness at t = 0.
    robustness: f64,
    /// Whether it passed the strict verdict (false: kept by `--fallback`).
    verified: bool,
    /// Why it failed the strict verdict (empty when verified).
    reasons: Vec<String>,
    /// Panda: joint angles `q_0 ..= q_64` (rad), executable (projected
    /// unless `--raw`); AntMaze: the generated torso xy of the 512 steps (m),
    /// `xy_0` anchored at the real start by the tracker.
    trajectory: Vec<Vec<f64>>,
    /// Panda: joint velocities `u_0 .. u_63` (rad/s); AntMaze: the 512
    /// actions the closed-loop tracker applied (empty without an execution).
    controls: Vec<Vec<f64>>,
    /// Panda: smallest clearance of the swept arm (m) when verified.
    #[serde(skip_serializing_if = "Option::is_none")]
    clearance: Option<f64>,
    /// AntMaze: the executed rollout.
    #[serde(skip_serializing_if = "Option::is_none")]
    executed: Option<Executed>,
}

/// AntMaze: what the rapier ant did when the plan was tracked closed loop.
#[derive(Debug, Serialize)]
struct Executed {
    /// Torso xy of observations 0..512 (m).
    xy: Vec<[f64; 2]>,
    /// The formula's robustness on `xy`.
    robustness: Option<f64>,
    /// The first step at which the ant was not upright.
    fell_at: Option<usize>,
    /// Control steps with a wall contact.
    wall_contact_steps: Option<usize>,
    /// Whether the generated path crosses a wall cell.
    wall_crossing: Option<bool>,
}

/// `plan.json`.
#[derive(Debug, Serialize)]
pub struct PlanSummary {
    /// Layout version of this file.
    pub format: u32,
    /// The run directory or checkpoint, as given.
    pub run: String,
    /// Optimiser steps of the checkpoint.
    pub checkpoint_step: u64,
    /// Dataset id the run trained on.
    pub dataset_id: String,
    /// Domain.
    pub domain: Domain,
    /// The task (canonical text).
    pub task: String,
    /// Sampling seed.
    pub seed: u64,
    /// Euler steps.
    pub steps: i64,
    /// Whether Panda samples were scored as generated (`--raw`), not
    /// projected onto executable motions.
    pub raw: bool,
    /// Candidates sampled.
    pub candidates: usize,
    /// Candidates with robustness > 0.
    pub formula_satisfying: usize,
    /// Candidates that passed the strict verdict.
    pub executable: usize,
    /// Highest robustness of any candidate (`null` when none is finite).
    pub best_robustness: Option<f64>,
    /// Candidates per failure reason.
    pub failures: BTreeMap<String, usize>,
    /// The start state the plans start from (Panda `q_0`, AntMaze the 29-d observation).
    pub ego: Vec<f32>,
    /// The kept plans, best first.
    plans: Vec<PlanEntry>,
}

/// Panda `(q, u)` of a candidate's rows.
fn panda_arrays(ego: &[f32], rows: &[f64]) -> (Vec<[f64; 7]>, Vec<[f64; 7]>) {
    (
        TaskScorer::panda_states(ego, rows),
        TaskScorer::panda_controls(rows),
    )
}

/// The demonstrations of `plans` for the episode file. AntMaze: the
/// executed rollout (observations, the tracker's actions, the executed torso
/// path and its robustness) when the candidate was executed; otherwise (a
/// `--fallback` plan without a standing start) a kinematic stand-in, the
/// start observation with the plan's torso xy of each step (the last
/// repeated for observation 512), so that `xy` is `observations[0:512, 0:2]`
/// as in the dataset, and no actions.
fn demos(scene: &Scene, ego: &[f32], plans: &[&Candidate]) -> SceneDemos {
    match scene.domain {
        Domain::Panda => SceneDemos::Panda(
            plans
                .iter()
                .map(|c| {
                    let (q, u) = panda_arrays(ego, &c.rows);
                    vtla_datagen::panda::Demonstration {
                        q,
                        u,
                        robustness: c.robustness,
                        clearance: c.verdict.as_ref().and_then(|v| v.clearance).unwrap_or(0.0),
                    }
                })
                .collect(),
        ),
        Domain::Antmaze => {
            let start: [f64; 29] =
                std::array::from_fn(|j| ego.get(j).map_or(0.0, |&v| f64::from(v)));
            let cell = scene.start_cell.unwrap_or((0, 0));
            SceneDemos::Antmaze(
                plans
                    .iter()
                    .map(|c| {
                        let executed = c
                            .verdict
                            .as_ref()
                            .and_then(|v| Some((v.execution.as_ref()?, v.executed_robustness?)));
                        if let Some((run, rho)) = executed {
                            return vtla_datagen::antmaze::Demonstration {
                                observations: run.observations.clone(),
                                actions: run.actions.clone(),
                                xy: run.xy.clone(),
                                route: vec![[cell.0, cell.1]],
                                robustness: rho,
                                final_distance: 0.0,
                            };
                        }
                        let xy = TaskScorer::antmaze_path(&c.rows);
                        let mut observations: Vec<[f64; 29]> = xy
                            .iter()
                            .map(|p| {
                                let mut o = start;
                                o[0] = p[0];
                                o[1] = p[1];
                                o
                            })
                            .collect();
                        if let Some(&last) = observations.last() {
                            observations.push(last);
                        }
                        vtla_datagen::antmaze::Demonstration {
                            observations,
                            actions: vec![[0.0; 8]; xy.len()],
                            xy,
                            route: vec![[cell.0, cell.1]],
                            robustness: c.robustness,
                            final_distance: 0.0,
                        }
                    })
                    .collect(),
            )
        }
    }
}

/// Writes the outputs of `planned` into `dir` (created if missing): the
/// first `top` of `kept` (candidate indices, best first). `run` is the run
/// as given; `step`, `dataset_id` from its checkpoint ([`write_timing`]
/// adds the seconds afterwards). Files are written
/// whole under a temporary name and published without replacing any.
pub fn write_outputs(
    dir: &Path,
    g: &Policy,
    scene: &Scene,
    planned: &Planned,
    kept: &[usize],
    opts: (&str, u64, &str, &crate::PlanOptions),
) -> Result<PlanSummary> {
    let (run, step, dataset_id, o) = opts;
    let (seed, steps, raw) = (o.seed, o.steps, o.raw);
    std::fs::create_dir_all(dir).map_err(|source| PlanError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let plans: Vec<&Candidate> = kept.iter().map(|&i| &planned.candidates[i]).collect();
    let mcap = dir.join(PLAN_MCAP);
    write_scene_episode(
        &mcap,
        scene,
        &[run_palette(g)],
        g.config.data.image_size,
        seed,
        demos(scene, &planned.ego, &plans),
    )?;
    let entries = plans
        .iter()
        .enumerate()
        .map(|(rank, c)| {
            let rows = |r: &[[f64; 7]]| r.iter().map(|x| x.to_vec()).collect::<Vec<_>>();
            let verdict = c.verdict.as_ref();
            let execution = verdict.and_then(|v| v.execution.as_ref());
            let (trajectory, controls) = match scene.domain {
                Domain::Panda => {
                    let (q, u) = panda_arrays(&planned.ego, &c.rows);
                    (rows(&q), rows(&u))
                }
                Domain::Antmaze => (
                    TaskScorer::antmaze_path(&c.rows)
                        .iter()
                        .map(|p| p.to_vec())
                        .collect(),
                    execution
                        .map(|e| e.actions.iter().map(|a| a.to_vec()).collect())
                        .unwrap_or_default(),
                ),
            };
            PlanEntry {
                rank,
                candidate: c.index,
                robustness: c.robustness,
                verified: c.outcome == Outcome::Executable,
                reasons: c.outcome.reasons().iter().map(|r| r.to_string()).collect(),
                trajectory,
                controls,
                clearance: verdict.and_then(|v| v.clearance),
                executed: execution.map(|e| Executed {
                    xy: e.xy.clone(),
                    robustness: verdict.and_then(|v| v.executed_robustness),
                    fell_at: e.fell_at,
                    wall_contact_steps: verdict.and_then(|v| v.wall_contact_steps),
                    wall_crossing: verdict.and_then(|v| v.wall_crossing),
                }),
            }
        })
        .collect();
    let best = planned.best_robustness();
    let summary = PlanSummary {
        format: 1,
        run: run.to_owned(),
        checkpoint_step: step,
        dataset_id: dataset_id.to_owned(),
        domain: scene.domain,
        task: scene.formula.to_string(),
        seed,
        steps,
        raw,
        candidates: planned.candidates.len(),
        formula_satisfying: planned.formula_satisfying(),
        executable: planned.executable(),
        best_robustness: best.is_finite().then_some(best),
        failures: planned.failures(),
        ego: planned.ego.clone(),
        plans: entries,
    };
    let json = serde_json::to_vec_pretty(&summary).map_err(|source| PlanError::Json {
        path: dir.join(PLAN_JSON),
        source,
    })?;
    let write = |name: &str, bytes: &[u8]| write_new(dir, name, bytes);
    write(PLAN_JSON, &json)?;
    // A one-record dataset index, so DIR opens like a dataset
    // (`vtla::episode::Dataset`, `tools/read_episodes.py --check DIR`).
    let ep = &planned.episode.record;
    let index = DatasetIndex {
        format_version: FORMAT_VERSION,
        domain: scene.domain,
        records: 1,
        records_per_file: 1,
        files: vec![PLAN_MCAP.to_owned()],
        entries: vec![IndexEntry {
            record: 0,
            file: PLAN_MCAP.to_owned(),
            start_ns: 0,
            end_ns: scene.domain.window_ns(),
            formula_id: ep.formula_id.clone(),
            family: USER_FAMILY_CODE,
            split: ep.split.clone(),
            demos: plans.len() as u32,
        }],
    };
    let index = serde_json::to_vec_pretty(&index).map_err(|source| PlanError::Json {
        path: dir.join(INDEX_FILE),
        source,
    })?;
    write(INDEX_FILE, &index)?;
    Ok(summary)
}

/// Writes `dir/name` whole (temporary name, published without replacing).
fn write_new(dir: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    let path = dir.join(name);
    Ok(vtla_datagen::episode::write_file(&path, bytes, false)?)
}

/// Writes `plan.timing.json`: the wall-clock seconds per stage.
pub fn write_timing(dir: &Path, times: &StageTimes) -> Result<()> {
    let timing = serde_json::to_vec_pretty(times).map_err(|source| PlanError::Json {
        path: dir.join(PLAN_TIMING),
        source,
    })?;
    write_new(dir, PLAN_TIMING, &timing)
}
