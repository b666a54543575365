//! [`write_outputs`]: `plan.mcap`, `plan.json` and `plan.timing.json`.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;
use vtla::episode::format::{DatasetIndex, FORMAT_VERSION, IndexEntry};
use vtla::episode::{Domain, INDEX_FILE};
use vtla_datagen::scene_file::{Scene, SceneDemos, USER_FAMILY_CODE, write_scene_episode};

use super::pipeline::{Candidate, Planned, StageTimes, Verdict, run_palette};
use crate::Generator;
use crate::error::{LearnError, Result, io};
use crate::eval::TaskScorer;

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
    /// The strict verdict.
    verdict: Verdict,
    /// Panda: joint angles `q_0 ..= q_64` (rad); AntMaze: torso xy of the 512 steps (m).
    trajectory: Vec<Vec<f64>>,
    /// Panda: joint velocities `u_0 .. u_63` (rad/s); AntMaze: the 512 actions.
    controls: Vec<Vec<f64>>,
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
fn panda_arrays(ego: &[f32], rows: &[f32]) -> (Vec<[f64; 7]>, Vec<[f64; 7]>) {
    let q = TaskScorer::panda_states(ego, rows);
    let u = rows
        .chunks_exact(14)
        .map(|r| std::array::from_fn(|j| f64::from(r[7 + j])))
        .collect();
    (q, u)
}

/// AntMaze `(xy, actions)` of a candidate's rows.
fn antmaze_arrays(rows: &[f32]) -> (Vec<[f64; 2]>, Vec<[f64; 8]>) {
    let xy = TaskScorer::antmaze_path(rows);
    let a = rows
        .chunks_exact(10)
        .map(|r| std::array::from_fn(|j| f64::from(r[2 + j])))
        .collect();
    (xy, a)
}

/// The demonstrations of `plans` for the episode file. AntMaze
/// observations are a kinematic stand-in: the start observation with the
/// torso xy of each step (the plan's path; the last step repeated for
/// observation 512), so that `xy` is `observations[0:512, 0:2]` as in the
/// dataset.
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
                        clearance: c.clearance.unwrap_or(0.0),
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
                        let (xy, actions) = antmaze_arrays(&c.rows);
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
                            actions,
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
#[allow(clippy::too_many_arguments)]
pub fn write_outputs(
    dir: &Path,
    g: &Generator,
    scene: &Scene,
    planned: &Planned,
    kept: &[usize],
    opts: (&str, u64, &str, u64, i64),
) -> Result<PlanSummary> {
    let (run, step, dataset_id, seed, steps) = opts;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let plans: Vec<&Candidate> = kept.iter().map(|&i| &planned.candidates[i]).collect();
    let mcap = dir.join(PLAN_MCAP);
    write_scene_episode(
        &mcap,
        scene,
        &[run_palette(g)?],
        g.config.data.image_size,
        seed,
        demos(scene, &planned.ego, &plans),
    )
    .map_err(|e| LearnError::Dataset {
        path: mcap.clone(),
        reason: e.to_string(),
    })?;
    let entries = plans
        .iter()
        .enumerate()
        .map(|(rank, c)| {
            let (trajectory, controls): (Vec<Vec<f64>>, Vec<Vec<f64>>) = match scene.domain {
                Domain::Panda => {
                    let (q, u) = panda_arrays(&planned.ego, &c.rows);
                    (
                        q.iter().map(|r| r.to_vec()).collect(),
                        u.iter().map(|r| r.to_vec()).collect(),
                    )
                }
                Domain::Antmaze => {
                    let (xy, a) = antmaze_arrays(&c.rows);
                    (
                        xy.iter().map(|r| r.to_vec()).collect(),
                        a.iter().map(|r| r.to_vec()).collect(),
                    )
                }
            };
            PlanEntry {
                rank,
                candidate: c.index,
                robustness: c.robustness,
                verified: c.verdict == Verdict::Executable,
                verdict: c.verdict.clone(),
                trajectory,
                controls,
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
        candidates: planned.candidates.len(),
        formula_satisfying: planned.formula_satisfying(),
        executable: planned.executable(),
        best_robustness: best.is_finite().then_some(best),
        failures: planned.failures(),
        ego: planned.ego.clone(),
        plans: entries,
    };
    let json = serde_json::to_vec_pretty(&summary).map_err(|e| LearnError::Dataset {
        path: dir.join(PLAN_JSON),
        reason: e.to_string(),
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
    let index = serde_json::to_vec_pretty(&index).map_err(|e| LearnError::Dataset {
        path: dir.join(INDEX_FILE),
        reason: e.to_string(),
    })?;
    write(INDEX_FILE, &index)?;
    Ok(summary)
}

/// Writes `dir/name` whole (temporary name, published without replacing).
fn write_new(dir: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    let path = dir.join(name);
    vtla_datagen::episode::write_file(&path, bytes, false).map_err(|e| LearnError::Dataset {
        path: path.clone(),
        reason: e.to_string(),
    })
}

/// Writes `plan.timing.json`: the wall-clock seconds per stage.
pub fn write_timing(dir: &Path, times: &StageTimes) -> Result<()> {
    let timing = serde_json::to_vec_pretty(times).map_err(|e| LearnError::Dataset {
        path: dir.join(PLAN_TIMING),
        reason: e.to_string(),
    })?;
    write_new(dir, PLAN_TIMING, &timing)
}
