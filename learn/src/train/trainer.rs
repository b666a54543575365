//! [`train`]: the training loop of `vtla-train`.
//!
//! A run directory holds `config.toml` (the resolved [`RunConfig`] plus the
//! dataset id, data directory and git revision), `checkpoints/` and
//! `metrics.jsonl`. Rerunning the same command resumes from the latest
//! checkpoint; every random draw is a function of `(seed, step)` (batches:
//! per-epoch permutations from ChaCha8 seeded by `(seed, epoch)`; noise and
//! flow times: libtorch seeded by `(seed, step)`), so a resumed run reaches
//! the same weights as an uninterrupted one (bitwise on the CPU).
//!
//! Stages run in order; each has its own cosine learning-rate schedule from
//! `lr` to `lr_min`, its grounding weight (vtla only) and, for `adapt`, only
//! the U-Net's condition/time projections trainable.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use tch::{Device, Tensor};
use vtla::episode::Split;

use super::adam::Adam;
use super::checkpoint;
use crate::config::{ModelKind, Plan, RunConfig};
use crate::data::{Batch, CacheSpec, EpisodeTensors, Normaliser};
use crate::error::{LearnError, Result, io};
use crate::model::{TemporalUnet, hit_at_k};
use crate::policy::{Draws, Policy, mix};

/// What `vtla-train` was asked to do.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// Dataset directory.
    pub data: PathBuf,
    /// Run directory.
    pub out: PathBuf,
    /// Resolved configuration.
    pub config: RunConfig,
    /// Device.
    pub device: Device,
    /// Stop (with a checkpoint) after this many steps in total, as if
    /// interrupted; `None` runs to the end.
    pub stop_after: Option<u64>,
}

/// `RUN/config.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunFile {
    /// Provenance.
    pub run: RunMeta,
    /// The resolved configuration.
    #[serde(flatten)]
    pub config: RunConfig,
}

/// Provenance of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunMeta {
    /// First 16 hex digits of SHA-256 of the dataset's `index.json`.
    pub dataset_id: String,
    /// The dataset directory as given.
    pub data: String,
    /// Git revision of the build.
    pub git_revision: String,
    /// Training demonstrations / records.
    pub train_demos: usize,
    /// Validation demonstrations.
    pub val_demos: usize,
}

/// Progress events for the binary's progress bar.
#[derive(Debug)]
pub enum Event<'a> {
    /// Decoding episodes into the cache: (done, total).
    Decoding(usize, usize),
    /// Training starts (or resumes) at `step` of `total`.
    Start {
        /// First step to run.
        step: u64,
        /// Total steps of all stages.
        total: u64,
    },
    /// One optimiser step done.
    Step(&'a StepMetrics),
    /// A validation pass.
    Eval(&'a EvalMetrics),
}

/// One `metrics.jsonl` line per step.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StepMetrics {
    /// Steps done (1-based).
    pub step: u64,
    /// Stage name.
    pub stage: String,
    /// Flow-matching loss.
    pub flow_loss: f64,
    /// Grounding loss (0 when not used).
    pub ground_loss: f64,
    /// Learning rate used.
    pub lr: f64,
}

/// One `metrics.jsonl` line per evaluation.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EvalMetrics {
    /// Steps done.
    pub step: u64,
    /// Validation flow loss (fixed noise and batches).
    pub val_flow_loss: f64,
    /// Object-region hit@5 of the final-layer attention on validation
    /// records (`null` for the oracle model or without object nodes).
    pub val_hit5: Option<f64>,
}

/// What a finished (or stopped) run reports.
#[derive(Debug)]
pub struct TrainSummary {
    /// Steps done.
    pub step: u64,
    /// Total steps planned.
    pub total: u64,
    /// Last training flow loss.
    pub last_flow_loss: f64,
    /// Path of the last checkpoint.
    pub checkpoint: PathBuf,
}

/// First 16 hex digits of SHA-256 of `DIR/index.json`.
pub fn dataset_id(dir: &Path) -> Result<String> {
    let p = dir.join(vtla::episode::INDEX_FILE);
    let bytes = std::fs::read(&p).map_err(|source| LearnError::Io { path: p, source })?;
    Ok(Sha256::digest(&bytes)
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// The cache spec a configuration needs.
pub fn cache_spec(cfg: &RunConfig) -> CacheSpec {
    CacheSpec {
        domain: cfg.domain,
        grid: cfg.model.grid,
        image_size: cfg.data.image_size,
        palette: cfg.data.palette.clone(),
        max_objects: cfg.model.max_objects,
    }
}

/// `main 30 + adapt 4`: each stage's name and length, as the run prints it
/// before training (`--steps` sets the main stage; the others keep theirs).
pub fn stage_breakdown(cfg: &RunConfig, lens: &[u64]) -> String {
    cfg.train
        .stages
        .iter()
        .zip(lens)
        .map(|(s, n)| format!("{} {n}", s.name))
        .collect::<Vec<_>>()
        .join(" + ")
}

/// Steps of each stage for `n_train` training demonstrations.
pub fn stage_steps(cfg: &RunConfig, n_train: usize) -> Vec<u64> {
    let per_epoch = (n_train as f64 / cfg.train.batch_size as f64).max(1.0);
    cfg.train
        .stages
        .iter()
        .map(|s| {
            s.steps
                .unwrap_or_else(|| (s.epochs.unwrap_or(1.0) * per_epoch).ceil().max(1.0) as u64)
        })
        .collect()
}

/// Cosine schedule from `hi` to `lo` over `n` steps, at step `k` (0-based).
pub fn cosine_lr(hi: f64, lo: f64, k: u64, n: u64) -> f64 {
    let x = if n <= 1 {
        0.0
    } else {
        k as f64 / (n - 1) as f64
    };
    lo + 0.5 * (hi - lo) * (1.0 + (std::f64::consts::PI * x).cos())
}

/// Demonstration rows of global step `step` (0-based): positions
/// `[step * b, (step + 1) * b)` of the concatenation of per-epoch
/// permutations of `demos`.
fn batch_rows(
    demos: &[i64],
    b: usize,
    seed: u64,
    step: u64,
    perm: &mut Option<(u64, Vec<i64>)>,
) -> Vec<i64> {
    let n = demos.len() as u64;
    let mut out = Vec::with_capacity(b);
    for pos in step * b as u64..(step + 1) * b as u64 {
        let epoch = pos / n;
        if perm.as_ref().is_none_or(|(e, _)| *e != epoch) {
            let mut p = demos.to_vec();
            p.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(mix(
                seed, epoch,
            )));
            *perm = Some((epoch, p));
        }
        if let Some((_, p)) = perm.as_ref() {
            out.push(p[(pos % n) as usize]);
        }
    }
    out
}

/// Writes `config.toml`, or checks that an existing one matches.
fn prepare_run_dir(out: &Path, file: &RunFile) -> Result<()> {
    std::fs::create_dir_all(out.join("checkpoints")).map_err(io(out))?;
    let path = out.join("config.toml");
    let text = toml::to_string(file).map_err(|e| LearnError::Run {
        path: out.to_owned(),
        reason: e.to_string(),
    })?;
    if path.exists() {
        let old = std::fs::read_to_string(&path).map_err(io(&path))?;
        let old: RunFile = toml::from_str(&old).map_err(|e| LearnError::Run {
            path: path.clone(),
            reason: format!("unreadable config.toml: {e}"),
        })?;
        if old.config != file.config || old.run.dataset_id != file.run.dataset_id {
            let a = toml::to_string(&old.config).unwrap_or_default();
            let b = toml::to_string(&file.config).unwrap_or_default();
            let diff: Vec<String> = b
                .lines()
                .filter(|l| !a.lines().any(|x| x == *l))
                .map(|l| format!("  now {l}"))
                .take(8)
                .collect();
            return Err(LearnError::Run {
                path: out.to_owned(),
                reason: format!(
                    "was made with another config or dataset (dataset {} vs {}); use a new --out or the same command\n{}",
                    old.run.dataset_id,
                    file.run.dataset_id,
                    diff.join("\n")
                ),
            });
        }
        return Ok(());
    }
    crate::tensor_io::write_atomic(&path, text.as_bytes())
}

/// Keeps the `metrics.jsonl` lines of steps `<= step` (after a resume).
fn truncate_metrics(path: &Path, step: u64) -> Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| {
            serde_json::from_str::<serde_json::Value>(l)
                .ok()
                .and_then(|v| v.get("step").and_then(|s| s.as_u64()))
                .is_some_and(|s| s <= step)
        })
        .collect();
    let mut body = kept.join("\n");
    if !body.is_empty() {
        body.push('\n');
    }
    std::fs::write(path, body).map_err(io(path))
}

/// Warns when validation trajectories leave the training split's min-max
/// range by more than its half-width (a small dataset): their normalised
/// targets are then several times larger than any training target and the
/// validation flow loss reads far above the training loss.
fn warn_val_excursion(cache: &EpisodeTensors, norm: &Normaliser, val: &[i64], plan: Plan) {
    if val.is_empty() {
        return;
    }
    let traj = cache.traj.index_select(0, &Tensor::from_slice(val));
    let ex = norm.excursion(&crate::data::plan_traj(&traj, plan));
    if let Some((c, &x)) = ex
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .filter(|(_, x)| **x > 2.0)
    {
        tracing::warn!(
            "validation trajectories reach {x:.1} times the normalised range on channel {c} \
             (the training split's min-max; {} validation demos): the validation flow loss \
             is not comparable with the training loss; more records fix it",
            val.len()
        );
    }
}

/// Whether every value of every tensor is finite.
fn all_finite(vars: &std::collections::BTreeMap<String, Tensor>) -> bool {
    let _guard = tch::no_grad_guard();
    vars.values()
        .all(|t| t.isfinite().all().int64_value(&[]) == 1)
}

/// Name of the lock file in a run directory.
pub const LOCK_FILE: &str = "lock";

/// Takes the run's lock (an OS file lock on `RUN/lock`, released when the
/// returned file is dropped or the process dies), or refuses when another
/// trainer holds it.
fn lock_run(out: &Path) -> Result<std::fs::File> {
    let path = out.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(io(&path))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(LearnError::Run {
            path: out.to_owned(),
            reason: format!(
                "another trainer is using this run (it holds the lock on {}); wait for it to \
                 finish or use another --out",
                path.display()
            ),
        }),
        Err(std::fs::TryLockError::Error(source)) => Err(LearnError::Io { path, source }),
    }
}

/// Trains (or resumes) the run `opts` describes.
pub fn train(
    opts: &TrainOptions,
    on_event: &mut (dyn FnMut(Event<'_>) + Send),
) -> Result<TrainSummary> {
    if opts.config.train.threads > 0 {
        tch::set_num_threads(opts.config.train.threads);
    }
    let cache = {
        let cfg = &opts.config;
        let report = std::sync::Mutex::new(&mut *on_event);
        let progress = |d: usize, t: usize| {
            if let Ok(mut f) = report.lock() {
                f(Event::Decoding(d, t));
            }
        };
        EpisodeTensors::open(&opts.data, &cache_spec(cfg), &progress)?
    };
    train_with_cache(opts, &cache, on_event)
}

/// [`train`] on a cache already in memory (built from `opts.data`).
pub fn train_with_cache(
    opts: &TrainOptions,
    cache: &EpisodeTensors,
    on_event: &mut (dyn FnMut(Event<'_>) + Send),
) -> Result<TrainSummary> {
    let cfg = &opts.config;
    if cfg.train.threads > 0 {
        tch::set_num_threads(cfg.train.threads);
    }
    let id = dataset_id(&opts.data)?;
    let train_demos = cache.demos_of(Split::Train);
    let val_demos = cache.demos_of(Split::Val);
    if train_demos.is_empty() {
        return Err(LearnError::Dataset {
            path: opts.data.clone(),
            reason: "no training demonstration".into(),
        });
    }
    let file = RunFile {
        run: RunMeta {
            dataset_id: id.clone(),
            data: opts.data.display().to_string(),
            git_revision: crate::GIT_REVISION.into(),
            train_demos: train_demos.len(),
            val_demos: val_demos.len(),
        },
        config: cfg.clone(),
    };
    std::fs::create_dir_all(&opts.out).map_err(io(&opts.out))?;
    let _lock = lock_run(&opts.out)?;
    prepare_run_dir(&opts.out, &file)?;
    let ck_dir = opts.out.join("checkpoints");
    let metrics_path = opts.out.join("metrics.jsonl");

    // Fresh model with training-split statistics, or the latest checkpoint.
    let train_idx = Tensor::from_slice(&train_demos);
    let norm = Normaliser::fit(
        &crate::data::plan_traj(&cache.traj.index_select(0, &train_idx), cfg.data.plan),
        cfg.data.norm_scale,
        cfg.data.norm_per_step,
    );
    warn_val_excursion(cache, &norm, &val_demos, cfg.data.plan);
    let mut generator = Policy::new(cfg.clone(), norm, opts.device);
    let mut adam = Adam::new(cfg.train.betas, cfg.train.adam_eps);
    let mut step = 0u64;
    let mut resumed = None;
    for (_, path) in checkpoint::all(&ck_dir) {
        match checkpoint::load(&path) {
            Ok(ck) => {
                resumed = Some((path, ck));
                break;
            }
            // A file cut short (a kill during a write on a filesystem without
            // atomic rename, a full disk): the one before it is used.
            Err(e) => tracing::warn!("{e}; resuming from the checkpoint before it"),
        }
    }
    let mut last_ck = PathBuf::new();
    if let Some((path, ck)) = resumed {
        if ck.config != *cfg || ck.dataset_id != id {
            return Err(LearnError::Run {
                path: opts.out.clone(),
                reason: format!(
                    "checkpoint {} was made with another config or dataset",
                    path.display()
                ),
            });
        }
        generator.load_weights(&ck, &path)?;
        generator.norm = Normaliser::from_tensor(&ck.norm, cfg.data.norm_scale);
        for (name, mut s) in ck.adam {
            s.m = s.m.to_device(opts.device);
            s.v = s.v.to_device(opts.device);
            adam.state.insert(name, s);
        }
        step = ck.step;
        last_ck = path;
        truncate_metrics(&metrics_path, step)?;
        tracing::info!("resuming {} at step {step}", opts.out.display());
    }

    let lens = stage_steps(cfg, train_demos.len());
    let total: u64 = lens.iter().sum();
    let stop = opts.stop_after.unwrap_or(total).min(total);
    tracing::info!("{total} optimiser steps: {}", stage_breakdown(cfg, &lens));
    on_event(Event::Start { step, total });
    let mut metrics = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&metrics_path)
        .map_err(io(&metrics_path))?;
    let vars: Vec<(String, Tensor)> = generator.vars().into_iter().collect();
    let b = cfg.train.batch_size as usize;
    let (t, d) = generator.model.shape();
    let mut perm = None;
    let mut last_flow = f64::NAN;
    let uses_grounding = cfg.model.kind == ModelKind::Vtla;
    let good = |ck: &Path| {
        if ck.as_os_str().is_empty() {
            "none (no checkpoint written yet)".to_owned()
        } else {
            ck.display().to_string()
        }
    };
    let save = |step: u64, stage: &str, g: &Policy, adam: &Adam, last: &Path| -> Result<PathBuf> {
        if !all_finite(&g.vars()) {
            return Err(LearnError::NonFiniteWeights {
                step,
                stage: stage.to_owned(),
                checkpoint: good(last),
            });
        }
        let path = ck_dir.join(checkpoint::file_name(step));
        checkpoint::save(&path, cfg, step, &id, &g.vars(), adam, &g.norm.to_tensor())?;
        Ok(path)
    };
    while step < stop {
        // Stage of this step.
        let (mut si, mut local) = (0usize, step);
        while si + 1 < lens.len() && local >= lens[si] {
            local -= lens[si];
            si += 1;
        }
        let stage = &cfg.train.stages[si];
        let trainable: Vec<(String, Tensor)> = vars
            .iter()
            .filter(|(n, _)| !stage.condition_time_only || TemporalUnet::is_condition_time_param(n))
            .map(|(n, v)| (n.clone(), v.shallow_clone()))
            .collect();
        for (n, v) in &vars {
            let on = !stage.condition_time_only || TemporalUnet::is_condition_time_param(n);
            let _ = v.set_requires_grad(on);
        }
        let lr = cosine_lr(cfg.train.lr, cfg.train.lr_min, local, lens[si]);
        let rows = batch_rows(&train_demos, b, cfg.train.seed, step, &mut perm);
        let batch = Batch::gather_plan(cache, &generator.norm, &rows, opts.device, cfg.data.plan);
        let mut draws = Draws::new(cfg.train.seed, step);
        let x0 = draws.normal(&[b as i64, t, d], opts.device);
        let s = draws.uniform(&[b as i64], opts.device);
        let w = if uses_grounding {
            stage.grounding_weight
        } else {
            0.0
        };
        let targets = (w > 0.0).then_some(&batch.targets);
        let losses = generator
            .model
            .flow_loss(&batch.input, &batch.x1, &x0, &s, targets);
        let loss = &losses.flow + &losses.grounding * w;
        let flow = losses.flow.double_value(&[]);
        let ground = losses.grounding.double_value(&[]);
        if !(flow.is_finite() && ground.is_finite()) {
            return Err(LearnError::NonFinite {
                step: step + 1,
                stage: stage.name.clone(),
                flow,
                grounding: ground,
                checkpoint: good(&last_ck),
            });
        }
        loss.backward();
        adam.step(&trainable, lr, cfg.train.grad_clip);
        step += 1;
        last_flow = flow;
        let m = StepMetrics {
            step,
            stage: stage.name.clone(),
            flow_loss: flow,
            ground_loss: ground,
            lr,
        };
        let line = serde_json::to_string(&m).unwrap_or_default();
        writeln!(metrics, "{line}").map_err(io(&metrics_path))?;
        on_event(Event::Step(&m));
        if step.is_multiple_of(cfg.train.eval_every) || step == total {
            let e = evaluate(&generator, cache, &val_demos, step, opts.device);
            let line = serde_json::to_string(&e).unwrap_or_default();
            writeln!(metrics, "{line}").map_err(io(&metrics_path))?;
            on_event(Event::Eval(&e));
        }
        if step.is_multiple_of(cfg.train.checkpoint_every) || step == stop {
            metrics.flush().map_err(io(&metrics_path))?;
            last_ck = save(step, &stage.name, &generator, &adam, &last_ck)?;
        }
    }
    if last_ck.as_os_str().is_empty() {
        last_ck = save(step, "start", &generator, &adam, &last_ck)?;
    }
    Ok(TrainSummary {
        step,
        total,
        last_flow_loss: last_flow,
        checkpoint: last_ck,
    })
}

/// Validation flow loss and hit@5 with fixed batches and noise.
pub fn evaluate(
    g: &Policy,
    cache: &EpisodeTensors,
    val: &[i64],
    step: u64,
    device: Device,
) -> EvalMetrics {
    let _guard = tch::no_grad_guard();
    let cfg = &g.config;
    let b = cfg.train.batch_size as usize;
    let (t, d) = g.model.shape();
    let (mut loss, mut n) = (0.0, 0.0);
    let (mut hits, mut count) = (0.0, 0i64);
    for (i, rows) in val
        .chunks(b)
        .take(cfg.train.eval_batches as usize)
        .enumerate()
    {
        let batch = Batch::gather_plan(cache, &g.norm, rows, device, cfg.data.plan);
        let k = rows.len() as i64;
        let mut draws = Draws::new(cfg.train.seed ^ 0x0005_eed0_f7a1, i as u64);
        let x0 = draws.normal(&[k, t, d], device);
        let s = draws.uniform(&[k], device);
        let l = g.model.flow_loss(&batch.input, &batch.x1, &x0, &s, None);
        loss += l.flow.double_value(&[]) * k as f64;
        n += k as f64;
        if let Some(a) = &l.attention
            && let Some((h, c)) = hit_at_k(a, &batch.targets, 5)
        {
            hits += h * c as f64;
            count += c;
        }
    }
    EvalMetrics {
        step,
        val_flow_loss: if n > 0.0 { loss / n } else { f64::NAN },
        val_hit5: (count > 0).then(|| hits / count as f64),
    }
}

#[cfg(test)]
#[path = "trainer_tests.rs"]
mod tests;
