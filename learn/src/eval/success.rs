//! [`run_success`]: Success@K of one trained run on a fixed task set
//! (docs/reference.md section 6), written to an output directory that resumes.
//!
//! Per task and sampling seed the model draws one candidate sequence of
//! `max K` ([`crate::Policy::sample_input`], noise keyed by
//! `(mix(seed, record), chunk)`); Success@k uses its first `k` (nested
//! prefixes): a task succeeds at `k` when one of its first `k` candidates has
//! exact robustness at t = 0 > 0 under the task's formula, scored by the core
//! scorer ([`super::TaskScorer`]; Panda samples are first projected onto
//! executable motions unless `--raw`). Interventions change only the model
//! input. With `--strict`, the executable verdict ([`super::TaskScorer::strict`])
//! runs on the candidates with robustness > 0 in candidate order and stops at
//! the first pass (which decides every prefix); its time is `strict_s`, and
//! the best candidate's failure reasons are recorded.
//!
//! The output directory is the evaluation store (`super::store`):
//! `OUT/eval.json` holds the resolved [`EvalSpec`]; `OUT/tasks.jsonl` one
//! [`TaskResult`] per (task, seed), appended and flushed as each finishes, so
//! a rerun skips finished pairs and a rerun with another spec is refused.
//! `summary.json` and `report.md` are written by [`super::Summary`].

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::time::Instant;

use tch::{Device, Kind, Tensor};
use vtla::episode::{Dataset, Domain};

use super::intervention::{self, Intervention, ViewRenderer};
use super::scorer::{ScoredTask, TaskScorer};
use super::store::{self, EVAL_FORMAT, EvalSpec, ResultsLog, TaskResult, read_results};
use super::task_set::{self, SetSizes, Task, TaskKey, TaskSet};
use crate::error::{LearnError, Result};
use crate::train::dataset_id;
use crate::{EpisodeInput, Policy, mix};

/// The protocol's candidate budgets per domain.
pub fn default_ks(domain: Domain) -> Vec<usize> {
    match domain {
        Domain::Panda => vec![1, 16, 64, 128, 256, 512, 1024],
        Domain::Antmaze => vec![1, 16, 64, 128, 256],
    }
}

/// The protocol's sampling seeds.
pub const DEFAULT_SEEDS: [u64; 3] = [1007, 2027, 3407];

/// Options of [`run_success`].
#[derive(Clone, Debug)]
pub struct SuccessOptions {
    /// Run directory (latest checkpoint) or checkpoint file.
    pub run: PathBuf,
    /// Dataset directory.
    pub data: PathBuf,
    /// Output directory.
    pub out: PathBuf,
    /// Task set.
    pub set: TaskSet,
    /// Its sizes.
    pub sizes: SetSizes,
    /// Candidate budgets (`None`: the domain's).
    pub ks: Option<Vec<usize>>,
    /// Sampling seeds.
    pub seeds: Vec<u64>,
    /// Euler steps (`None`: the run's `sample_steps`).
    pub steps: Option<i64>,
    /// Candidates per sampling batch (`None`: the run's `sample_batch`).
    pub sample_batch: Option<i64>,
    /// Device.
    pub device: Device,
    /// Intervention.
    pub intervention: Intervention,
    /// Compute the strict verdict too.
    pub strict: bool,
    /// Panda: score the raw samples (no projection).
    pub raw: bool,
}

/// Progress of [`run_success`].
#[derive(Debug)]
pub enum Progress<'a> {
    /// `done` of `total` (task, seed) pairs are finished before starting.
    Start {
        /// Already finished.
        done: usize,
        /// All pairs.
        total: usize,
    },
    /// One pair finished.
    Finished(&'a TaskResult),
}

/// An argument the evaluation refuses.
fn bad_arg(reason: String) -> LearnError {
    LearnError::Config {
        origin: "command line".into(),
        reason,
    }
}

/// Success@k of a first-success index for each budget.
pub fn prefix_success(first: Option<usize>, ks: &[usize]) -> Vec<bool> {
    ks.iter().map(|&k| first.is_some_and(|i| i < k)).collect()
}

/// Runs (or resumes) the evaluation; returns every result of OUT.
pub fn run_success<'r>(
    opts: &SuccessOptions,
    mut renderer: Option<&mut (dyn ViewRenderer + 'r)>,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<(EvalSpec, Vec<TaskResult>)> {
    let (mut g, ck) = Policy::load(&opts.run, opts.device)?;
    if let Some(b) = opts.sample_batch {
        if b < 1 {
            return Err(bad_arg(format!("--sample-batch {b}: must be >= 1")));
        }
        g.config.train.sample_batch = b;
    }
    let ds = Dataset::open(&opts.data)?;
    let domain = ds.index().domain;
    if domain != g.config.domain {
        return Err(bad_arg(format!(
            "run {} was trained on {:?}, dataset {} is {:?}",
            opts.run.display(),
            g.config.domain,
            opts.data.display(),
            domain
        )));
    }
    let mut ks = opts.ks.clone().unwrap_or_else(|| default_ks(domain));
    ks.sort_unstable();
    ks.dedup();
    if ks.first().is_none_or(|&k| k == 0) {
        return Err(bad_arg("--k needs budgets >= 1".into()));
    }
    if opts.seeds.is_empty() {
        return Err(bad_arg("--seeds needs at least one seed".into()));
    }
    let did = dataset_id(&opts.data)?;
    let tasks = task_set::select(&ds, &did, opts.set, opts.sizes)?;
    let steps = opts.steps.unwrap_or(g.config.train.sample_steps);
    let spec = EvalSpec {
        format: EVAL_FORMAT,
        domain,
        model: g.config.model.kind.name().to_owned(),
        run: opts.run.display().to_string(),
        checkpoint: crate::train::checkpoint::file_name(ck.step),
        checkpoint_step: ck.step,
        data: opts.data.display().to_string(),
        dataset: did,
        set: opts.set,
        sizes: opts.sizes,
        ks: ks.clone(),
        seeds: opts.seeds.clone(),
        steps,
        sample_batch: g.config.train.sample_batch,
        intervention: opts.intervention,
        strict: opts.strict,
        raw: opts.raw,
        git_revision: crate::GIT_REVISION.to_owned(),
    };
    store::prepare(&opts.out, &spec)?;
    let mut results = read_results(&opts.out)?;
    let wanted: BTreeSet<(TaskKey, u64)> = tasks
        .iter()
        .flat_map(|t| opts.seeds.iter().map(|&s| (t.key.clone(), s)))
        .collect();
    results.retain(|r| wanted.contains(&(r.key.clone(), r.seed)));
    let done: BTreeSet<(TaskKey, u64)> = results.iter().map(|r| (r.key.clone(), r.seed)).collect();
    progress(Progress::Start {
        done: done.len(),
        total: wanted.len(),
    });
    let mut log = ResultsLog::open(&opts.out)?;
    let scorer = TaskScorer::new(domain)?.with_raw(opts.raw);
    let kmax = *ks.last().unwrap_or(&1);
    for task in &tasks {
        let todo: Vec<u64> = (opts.seeds.iter().copied())
            .filter(|&s| !done.contains(&(task.key.clone(), s)))
            .collect();
        if todo.is_empty() {
            continue;
        }
        // Read once per task; every seed scores the same stored episode.
        let episode = ds.record(task.key.record)?;
        for seed in todo {
            let r = evaluate_task(
                &g,
                &episode,
                &scorer,
                task,
                seed,
                &spec,
                kmax,
                renderer.as_deref_mut(),
            )?;
            log.append(&r)?;
            progress(Progress::Finished(&r));
            results.push(r);
        }
    }
    Ok((spec, results))
}

/// The model input of episode `ep` under intervention `iv` (sampling seed
/// `seed` keys its permutations): the one-row condition on the model's
/// device, the initial ego state (CPU, `[e]`) and what the intervention did.
pub fn model_input<'r>(
    g: &Policy,
    ep: &vtla::episode::Episode,
    iv: Intervention,
    seed: u64,
    renderer: Option<&mut (dyn ViewRenderer + 'r)>,
) -> Result<(crate::model::ConditionInput, Tensor, intervention::Applied)> {
    let mut ep = ep.clone();
    let applied = intervention::apply(iv, &mut ep, seed, g.config.data.palette, renderer)?;
    let EpisodeInput { ego, mut input, .. } = g.episode_input(ep)?;
    let device = g.vs.device();
    let views = input.images.size()[1] as usize;
    let mask = iv.view_mask(views);
    if mask.iter().any(|&m| m != 1.0) {
        let m = Tensor::from_slice(&mask)
            .to_kind(Kind::Float)
            .view([1, views as i64, 1, 1, 1])
            .to_device(device);
        input.images = &input.images * m;
    }
    Ok((input, ego, applied))
}

/// One (task, seed) of the stored episode `original`: intervene, sample, score.
#[allow(clippy::too_many_arguments)]
fn evaluate_task<'r>(
    g: &Policy,
    original: &vtla::episode::Episode,
    scorer: &TaskScorer,
    task: &Task,
    seed: u64,
    spec: &EvalSpec,
    kmax: usize,
    renderer: Option<&mut (dyn ViewRenderer + 'r)>,
) -> Result<TaskResult> {
    let (input, ego, applied) = model_input(g, original, spec.intervention, seed, renderer)
        .map_err(|e| match e {
            LearnError::Dataset { reason, .. } => LearnError::Dataset {
                path: PathBuf::from(&spec.data),
                reason,
            },
            e => e,
        })?;
    let t0 = Instant::now();
    let x = g.sample_input(&input, kmax as i64, mix(seed, task.key.record), spec.steps);
    let sampling_s = t0.elapsed().as_secs_f64();
    let (_, t, d) = x.size3()?;
    let flat = Vec::<f32>::try_from(&x.flatten(0, -1))?;
    let per = (t * d) as usize;
    let ego_v = Vec::<f32>::try_from(&ego)?;
    let scored = ScoredTask::new(original, &ego_v);
    let t1 = Instant::now();
    let (cands, rhos): (Vec<Vec<f64>>, Vec<f64>) = {
        use rayon::prelude::*;
        flat.par_chunks(per)
            .map(|c| {
                let cand = scorer.prepare(&scored, c);
                let rho = scorer.robustness(&scored, &cand);
                (cand, rho)
            })
            .unzip()
    };
    let scoring_s = t1.elapsed().as_secs_f64();
    let first_success = rhos.iter().position(|&r| r > 0.0);
    let (best_index, best) = rhos
        .iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, f64::NEG_INFINITY));
    let t2 = Instant::now();
    let mut strict_checked = 0;
    let mut strict_failures = BTreeMap::new();
    let mut best_verdict = None;
    let (strict_success, first_strict) = if spec.strict {
        // In candidate order, only where the formula holds, up to the first
        // pass: the first pass decides every prefix.
        let mut first = None;
        for i in (0..rhos.len()).filter(|&i| rhos[i] > 0.0) {
            let v = scorer.strict(&scored, &cands[i]);
            strict_checked += 1;
            let pass = v.pass;
            for why in &v.reasons {
                *strict_failures.entry(why.clone()).or_insert(0u32) += 1;
            }
            if i == best_index {
                best_verdict = Some(v);
            }
            if pass {
                first = Some(i);
                break;
            }
        }
        (Some(prefix_success(first, &spec.ks)), first)
    } else {
        (None, None)
    };
    let strict_s = t2.elapsed().as_secs_f64();
    // The best candidate's reasons (its verdict computed here when the
    // search above did not reach it; not counted in strict_s).
    let mut best_reasons = Vec::new();
    if best.is_nan() || best <= 0.0 {
        best_reasons.push("formula".to_owned());
    }
    let best_verdict = match (spec.strict, best_verdict) {
        (true, None) => cands.get(best_index).map(|c| scorer.strict(&scored, c)),
        (_, v) => v,
    };
    if let Some(v) = &best_verdict {
        best_reasons.extend(v.reasons.iter().cloned());
    }
    let best_trajectory = cands
        .get(best_index)
        .map(|c| {
            c.chunks(d as usize)
                .map(|r| r.iter().map(|&v| v as f32).collect())
                .collect()
        })
        .unwrap_or_default();
    Ok(TaskResult {
        key: task.key.clone(),
        family: task.family,
        seed,
        ks: spec.ks.clone(),
        success: prefix_success(first_success, &spec.ks),
        first_success,
        strict_failures,
        strict_success,
        first_strict,
        strict_checked,
        best_reasons,
        best_wall_crossing: best_verdict.as_ref().and_then(|v| v.wall_crossing),
        best_wall_contact_steps: best_verdict.as_ref().and_then(|v| v.wall_contact_steps),
        best_robustness: best.is_finite().then_some(best),
        best_index,
        sampling_s,
        scoring_s,
        strict_s,
        intervened: applied.changed,
        best_trajectory,
    })
}
