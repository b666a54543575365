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
//! `OUT/eval.json` holds the resolved [`EvalSpec`]; `OUT/tasks.jsonl` one
//! [`TaskResult`] per (task, seed), appended and flushed as each finishes, so
//! a rerun skips finished pairs (a torn last line is dropped) and a rerun with
//! another spec is refused. `summary.json` and `report.md` are written by
//! [`super::Summary`].

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor};
use vtla::episode::{Dataset, Domain};

use super::intervention::{self, Intervention, ViewRenderer};
use super::scorer::{ScoredTask, TaskScorer};
use super::task_set::{self, SetSizes, Task, TaskKey, TaskSet};
use crate::data::{EpisodeTensors, condition_input};
use crate::error::{LearnError, Result, io};
use crate::train::{cache_spec, dataset_id};
use crate::{Policy, mix};

/// Version of the files this module writes.
/// 2: Panda candidates are projected unless `raw` ([`EvalSpec::raw`]), and
/// the strict verdict records reasons.
pub const EVAL_FORMAT: u32 = 2;

/// The protocol's candidate budgets per domain.
pub fn default_ks(domain: Domain) -> Vec<usize> {
    match domain {
        Domain::Panda => vec![1, 16, 64, 128, 256, 512, 1024],
        Domain::Antmaze => vec![1, 16, 64, 128, 256],
    }
}

/// The protocol's sampling seeds.
pub const DEFAULT_SEEDS: [u64; 3] = [1007, 2027, 3407];

/// Everything that determines an evaluation's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalSpec {
    /// File format version.
    pub format: u32,
    /// Domain.
    pub domain: Domain,
    /// Model kind of the run.
    pub model: String,
    /// Run directory (as given; not compared on resume).
    pub run: String,
    /// Checkpoint file name and its optimiser step.
    pub checkpoint: String,
    /// Step of that checkpoint.
    pub checkpoint_step: u64,
    /// Dataset directory (as given; not compared on resume).
    pub data: String,
    /// Dataset id.
    pub dataset: String,
    /// Task set.
    pub set: TaskSet,
    /// Its sizes.
    pub sizes: SetSizes,
    /// Candidate budgets, ascending.
    pub ks: Vec<usize>,
    /// Sampling seeds.
    pub seeds: Vec<u64>,
    /// Euler steps.
    pub steps: i64,
    /// Candidates integrated per batch (the noise of chunk `j` is keyed by
    /// `j`, so results depend on it; default: the run's `sample_batch`).
    pub sample_batch: i64,
    /// Intervention.
    pub intervention: Intervention,
    /// Whether the strict verdict is computed.
    pub strict: bool,
    /// Panda: candidates scored as generated, without the projection onto
    /// executable motions (the paper's protocol; `--raw`).
    #[serde(default)]
    pub raw: bool,
    /// Git revision of the evaluating build (not compared on resume).
    pub git_revision: String,
}

impl EvalSpec {
    /// A short label for figures and tables: the run directory's name (or
    /// the model kind) and the intervention, e.g. `panda-vtla (dual)`, with
    /// `, raw` for a Panda evaluation scored as generated (`--raw`).
    pub fn label(&self) -> String {
        let name = Path::new(&self.run)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| !n.is_empty())
            .unwrap_or_else(|| self.model.clone());
        let raw = if self.raw { ", raw" } else { "" };
        format!("{name} ({}{raw})", self.intervention.label(self.domain))
    }

    /// The fields a resumed evaluation must share.
    fn identity(&self) -> EvalSpec {
        EvalSpec {
            run: String::new(),
            data: String::new(),
            git_revision: String::new(),
            ..self.clone()
        }
    }
}

/// The result of one (task, seed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskResult {
    /// Task key.
    pub key: TaskKey,
    /// Formula family code.
    pub family: u32,
    /// Sampling seed.
    pub seed: u64,
    /// Candidate budgets.
    pub ks: Vec<usize>,
    /// Success@k per budget.
    pub success: Vec<bool>,
    /// Index of the first candidate with robustness > 0.
    pub first_success: Option<usize>,
    /// Strict success@k per budget (when computed).
    pub strict_success: Option<Vec<bool>>,
    /// Index of the first candidate passing the strict verdict.
    pub first_strict: Option<usize>,
    /// Why the formula-satisfying candidates before the first strict pass
    /// (all of them when none passes) failed the strict verdict: cause
    /// ([`super::TaskScorer::strict_failure`]) -> count.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub strict_failures: BTreeMap<String, u32>,
    /// Candidates the strict verdict ran on (those with robustness > 0, in
    /// candidate order, up to the first pass).
    #[serde(default)]
    pub strict_checked: usize,
    /// Why the best candidate (`best_index`) fails, as keys: `formula`
    /// (robustness not positive) and, with the strict verdict, its reasons
    /// ([`super::Verdict::reasons`]). Empty when it passes.
    #[serde(default)]
    pub best_reasons: Vec<String>,
    /// AntMaze, strict: whether the best candidate's generated path crosses
    /// a wall cell.
    #[serde(default)]
    pub best_wall_crossing: Option<bool>,
    /// AntMaze, strict: control steps with a wall contact when the best
    /// candidate is executed.
    #[serde(default)]
    pub best_wall_contact_steps: Option<usize>,
    /// Best robustness over all candidates (`None` = -inf).
    pub best_robustness: Option<f64>,
    /// Index of the best candidate.
    pub best_index: usize,
    /// Seconds spent sampling the candidates.
    pub sampling_s: f64,
    /// Seconds spent scoring them (formula robustness).
    pub scoring_s: f64,
    /// Seconds spent on the strict verdict.
    pub strict_s: f64,
    /// Whether the intervention changed this task's input.
    pub intervened: bool,
    /// The best candidate, `[T][D]` in the dataset's units.
    pub best_trajectory: Vec<Vec<f32>>,
}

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

fn bad_out(out: &Path, reason: String) -> LearnError {
    LearnError::Evaluation {
        path: out.to_owned(),
        reason,
    }
}

/// `OUT/tasks.jsonl.gz`, the compressed copy a committed report keeps
/// beside its `eval.json` (read only; every line must parse), or no result
/// when it is absent too.
fn read_compressed_results(out: &Path) -> Result<Vec<TaskResult>> {
    use std::io::Read as _;
    let path = out.join("tasks.jsonl.gz");
    let file = match std::fs::File::open(&path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(&path)(e)),
    };
    let mut text = String::new();
    flate2::read::GzDecoder::new(file)
        .read_to_string(&mut text)
        .map_err(io(&path))?;
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l)
                .map_err(|e| bad_out(out, format!("tasks.jsonl.gz line {}: {e}", i + 1)))
        })
        .collect()
}

/// Reads `OUT/tasks.jsonl` (or its compressed copy `tasks.jsonl.gz`),
/// truncating a torn last line of the former; a corrupt earlier
/// line is an error naming its line.
pub fn read_results(out: &Path) -> Result<Vec<TaskResult>> {
    let path = out.join("tasks.jsonl");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return read_compressed_results(out);
        }
        Err(e) => return Err(io(&path)(e)),
    };
    let mut results = Vec::new();
    let mut good = 0usize;
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    for (i, line) in lines.iter().enumerate() {
        let parsed = serde_json::from_str::<TaskResult>(line.trim_end());
        let last = i + 1 == lines.len();
        match parsed {
            Ok(r) if line.ends_with('\n') => {
                results.push(r);
                good += line.len();
            }
            // A last line cut short by an interruption (no newline, or not
            // JSON yet): drop it; the pair is evaluated again.
            _ if last => {
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .open(&path)
                    .map_err(io(&path))?;
                f.set_len(good as u64).map_err(io(&path))?;
                tracing::warn!("{}: dropped a torn last line", path.display());
            }
            Err(e) => {
                return Err(bad_out(out, format!("tasks.jsonl line {}: {e}", i + 1)));
            }
            // Only the last line can lack its newline.
            Ok(_) => {
                return Err(bad_out(
                    out,
                    format!("tasks.jsonl line {}: no newline", i + 1),
                ));
            }
        }
    }
    Ok(results)
}

/// Reads `OUT/eval.json`.
pub fn read_spec(out: &Path) -> Result<EvalSpec> {
    let path = out.join("eval.json");
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    serde_json::from_str(&text).map_err(|e| bad_out(out, format!("eval.json: {e}")))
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
    let tasks =
        task_set::select(&ds, &did, opts.set, opts.sizes).map_err(|e| LearnError::Dataset {
            path: opts.data.clone(),
            reason: e.to_string(),
        })?;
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
    std::fs::create_dir_all(&opts.out).map_err(io(&opts.out))?;
    let spec_path = opts.out.join("eval.json");
    if spec_path.exists() {
        let old = read_spec(&opts.out)?;
        if old.identity() != spec.identity() {
            let a = serde_json::to_value(old.identity()).unwrap_or_default();
            let b = serde_json::to_value(spec.identity()).unwrap_or_default();
            let diff: Vec<String> = a
                .as_object()
                .into_iter()
                .flatten()
                .filter(|(k, v)| b.get(k.as_str()) != Some(v))
                .map(|(k, v)| {
                    format!(
                        "{k}: {v} -> {}",
                        b.get(k.as_str()).cloned().unwrap_or_default()
                    )
                })
                .collect();
            return Err(bad_out(
                &opts.out,
                format!(
                    "made by another evaluation ({}); use a new --out",
                    diff.join(", ")
                ),
            ));
        }
    } else {
        crate::tensor_io::write_atomic(
            &spec_path,
            serde_json::to_string_pretty(&spec)
                .unwrap_or_default()
                .as_bytes(),
        )?;
    }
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
    let jsonl = opts.out.join("tasks.jsonl");
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&jsonl)
        .map_err(io(&jsonl))?;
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
            let mut line =
                serde_json::to_string(&r).map_err(|e| bad_out(&opts.out, e.to_string()))?;
            line.push('\n');
            file.write_all(line.as_bytes()).map_err(io(&jsonl))?;
            file.sync_data().map_err(io(&jsonl))?;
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
    let cspec = cache_spec(&g.config);
    let mut ep = ep.clone();
    let applied =
        intervention::apply(iv, &mut ep, seed, cspec.palette, renderer).map_err(|e| {
            LearnError::Dataset {
                path: ep.file.clone(),
                reason: e.to_string(),
            }
        })?;
    let cache = EpisodeTensors::from_episodes(vec![ep], &cspec)?;
    let ego = cache.ego.get(0);
    let device = g.vs.device();
    let mut input = condition_input(
        &cache,
        &Tensor::from_slice(&[0i64]),
        &ego.reshape([1, -1]),
        device,
    );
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

#[cfg(test)]
#[path = "success_tests.rs"]
mod tests;
