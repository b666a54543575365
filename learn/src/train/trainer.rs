//! [`train`]: the training loop of `vtla-train`, on the run directory
//! (`super::run_dir`), the schedule (`super::schedule`), the step
//! (`super::step`) and the metrics log (`super::metrics`).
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

use std::path::{Path, PathBuf};

use tch::{Device, Tensor};

use super::adam::Adam;
use super::checkpoint;
use super::metrics::{self, EvalMetrics, MetricsLog, StepMetrics};
use super::run_dir::{self, RunFile, RunMeta, dataset_id};
use super::schedule::{batch_rows, cosine_lr, stage_at, stage_breakdown, stage_steps};
use super::step::{self, StepInput, evaluate};
use crate::config::{Plan, RunConfig};
use crate::data::{CacheSpec, EpisodeTensors, Normaliser};
use crate::error::{LearnError, Result, io};
use crate::policy::Policy;
use vtla::episode::Split;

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

/// The cache spec a configuration needs.
pub fn cache_spec(cfg: &RunConfig) -> CacheSpec {
    CacheSpec {
        domain: cfg.domain,
        grid: cfg.model.grid,
        image_size: cfg.data.image_size,
        palette: cfg.data.palette,
        max_objects: cfg.model.max_objects,
    }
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
    let _lock = run_dir::lock(&opts.out)?;
    run_dir::prepare(&opts.out, &file)?;
    let ck_dir = run_dir::checkpoint_dir(&opts.out);

    // Fresh model with training-split statistics, or the latest checkpoint.
    let train_idx = Tensor::from_slice(&train_demos);
    let norm = Normaliser::fit(
        &crate::data::plan_traj(&cache.traj.index_select(0, &train_idx), cfg.data.plan),
        cfg.data.norm_scale,
        cfg.data.norm_per_step,
    );
    warn_val_excursion(cache, &norm, &val_demos, cfg.data.plan);
    let mut policy = Policy::new(cfg.clone(), norm, opts.device);
    let mut adam = Adam::new(cfg.train.betas, cfg.train.adam_eps);
    let mut step = 0u64;
    let mut last_ck: Option<PathBuf> = None;
    if let Some((path, ck)) = run_dir::latest_checkpoint(&opts.out) {
        if ck.config != *cfg || ck.dataset_id != id {
            return Err(LearnError::Run {
                path: opts.out.clone(),
                reason: format!(
                    "checkpoint {} was made with another config or dataset",
                    path.display()
                ),
            });
        }
        policy.load_weights(&ck, &path)?;
        policy.norm = Normaliser::from_tensor(&ck.norm, cfg.data.norm_scale);
        for (name, mut s) in ck.adam {
            s.m = s.m.to_device(opts.device);
            s.v = s.v.to_device(opts.device);
            adam.state.insert(name, s);
        }
        step = ck.step;
        last_ck = Some(path);
        metrics::truncate(&opts.out, step)?;
        tracing::info!("resuming {} at step {step}", opts.out.display());
    }

    let lens = stage_steps(cfg, train_demos.len());
    let total: u64 = lens.iter().sum();
    let stop = opts.stop_after.unwrap_or(total).min(total);
    tracing::info!("{total} optimiser steps: {}", stage_breakdown(cfg, &lens));
    on_event(Event::Start { step, total });
    let mut log = MetricsLog::open(&opts.out)?;
    let vars = step::tagged_vars(&policy);
    let b = cfg.train.batch_size as usize;
    let mut perm = None;
    let mut last_flow = f64::NAN;
    let save =
        |step: u64, stage: &str, g: &Policy, adam: &Adam, last: Option<&Path>| -> Result<PathBuf> {
            if !step::all_finite(&g.vars()) {
                return Err(LearnError::NonFiniteWeights {
                    step,
                    stage: stage.to_owned(),
                    checkpoint: step::checkpoint_label(last),
                });
            }
            let path = ck_dir.join(checkpoint::file_name(step));
            checkpoint::save(&path, cfg, step, &id, &g.vars(), adam, &g.norm.to_tensor())?;
            Ok(path)
        };
    while step < stop {
        let (si, local) = stage_at(&lens, step);
        let stage = &cfg.train.stages[si];
        let trainable = step::trainable(&vars, stage);
        let lr = cosine_lr(cfg.train.lr, cfg.train.lr_min, local, lens[si]);
        let rows = batch_rows(&train_demos, b, cfg.train.seed, step, &mut perm);
        let input = StepInput {
            cache,
            rows: &rows,
            stage,
            step,
            lr,
            device: opts.device,
            last_checkpoint: last_ck.as_deref(),
        };
        let losses = step::train_step(&policy, &mut adam, &trainable, &input)?;
        step += 1;
        last_flow = losses.flow;
        let m = StepMetrics {
            step,
            stage: stage.name.clone(),
            flow_loss: losses.flow,
            ground_loss: losses.ground,
            lr,
        };
        log.step(&m)?;
        on_event(Event::Step(&m));
        if step.is_multiple_of(cfg.train.eval_every) || step == total {
            let e = evaluate(&policy, cache, &val_demos, step, opts.device);
            log.validation(&e)?;
            on_event(Event::Eval(&e));
        }
        if step.is_multiple_of(cfg.train.checkpoint_every) || step == stop {
            log.flush()?;
            last_ck = Some(save(step, &stage.name, &policy, &adam, last_ck.as_deref())?);
        }
    }
    let checkpoint = match last_ck {
        Some(path) => path,
        None => save(step, "start", &policy, &adam, None)?,
    };
    Ok(TrainSummary {
        step,
        total,
        last_flow_loss: last_flow,
        checkpoint,
    })
}
