//! One optimiser step ([`train_step`]: the stage's trainable variables, the
//! batch and draws of the step, flow + grounding loss, Adam) and the
//! validation pass ([`evaluate`]), each a function of `(seed, step)`.

use std::collections::BTreeMap;
use std::path::Path;

use tch::{Device, Tensor};

use super::adam::Adam;
use super::metrics::EvalMetrics;
use crate::config::{ModelKind, Stage};
use crate::data::{Batch, EpisodeTensors};
use crate::error::{LearnError, Result};
use crate::model::hit_at_k;
use crate::policy::{Draws, Policy};

/// The losses of one step.
#[derive(Clone, Copy, Debug)]
pub(super) struct StepLosses {
    /// Flow-matching loss.
    pub flow: f64,
    /// Grounding loss (0 when not used).
    pub ground: f64,
}

/// How an error names the last good checkpoint (`None`: none written yet).
pub(super) fn checkpoint_label(last: Option<&Path>) -> String {
    match last {
        Some(p) => p.display().to_string(),
        None => "none (no checkpoint written yet)".to_owned(),
    }
}

/// The model's variables, each with whether it is a condition/time
/// projection (tagged once, when the trainer builds the model).
pub(super) type TaggedVars = Vec<(String, Tensor, bool)>;

/// The variables of `policy`, tagged ([`TaggedVars`]).
pub(super) fn tagged_vars(policy: &Policy) -> TaggedVars {
    policy
        .vars()
        .into_iter()
        .map(|(n, v)| {
            let adapt = policy.is_condition_time(&n);
            (n, v, adapt)
        })
        .collect()
}

/// The variables `stage` trains (all, or for a condition/time-only stage
/// the U-Net's condition/time projections, `adapt`), with `requires_grad`
/// set on exactly those.
pub(super) fn trainable(vars: &TaggedVars, stage: &Stage) -> Vec<(String, Tensor)> {
    let on = |adapt: bool| !stage.condition_time_only || adapt;
    for (_, v, adapt) in vars {
        let _ = v.set_requires_grad(on(*adapt));
    }
    vars.iter()
        .filter(|(_, _, adapt)| on(*adapt))
        .map(|(n, v, _)| (n.clone(), v.shallow_clone()))
        .collect()
}

/// What one step needs besides the model and the optimiser.
pub(super) struct StepInput<'a> {
    /// The decoded dataset.
    pub cache: &'a EpisodeTensors,
    /// Demonstration rows of the batch.
    pub rows: &'a [i64],
    /// The stage of the step.
    pub stage: &'a Stage,
    /// Steps done before this one.
    pub step: u64,
    /// Learning rate.
    pub lr: f64,
    /// Device.
    pub device: Device,
    /// The last checkpoint written (for the error of a non-finite loss).
    pub last_checkpoint: Option<&'a Path>,
}

/// One optimiser step on `trainable`: the batch of `input.rows`, the noise
/// and flow times of [`Draws`] `(seed, step)`, flow loss plus the stage's
/// grounding weight times the grounding loss (vtla only); a non-finite loss
/// stops the run before the update.
pub(super) fn train_step(
    policy: &Policy,
    adam: &mut Adam,
    trainable: &[(String, Tensor)],
    input: &StepInput<'_>,
) -> Result<StepLosses> {
    let cfg = &policy.config;
    let b = cfg.train.batch_size;
    let (t, d) = policy.model.shape();
    let batch = Batch::gather_plan(
        input.cache,
        &policy.norm,
        input.rows,
        input.device,
        cfg.data.plan,
    );
    let mut draws = Draws::new(cfg.train.seed, input.step);
    let x0 = draws.normal(&[b, t, d], input.device);
    let s = draws.uniform(&[b], input.device);
    let w = if cfg.model.kind == ModelKind::Vtla {
        input.stage.grounding_weight
    } else {
        0.0
    };
    let targets = (w > 0.0).then_some(&batch.targets);
    let losses = policy
        .model
        .flow_loss(&batch.input, &batch.x1, &x0, &s, targets);
    let loss = &losses.flow + &losses.grounding * w;
    let flow = losses.flow.double_value(&[]);
    let ground = losses.grounding.double_value(&[]);
    if !(flow.is_finite() && ground.is_finite()) {
        return Err(LearnError::NonFinite {
            step: input.step + 1,
            stage: input.stage.name.clone(),
            flow,
            grounding: ground,
            checkpoint: checkpoint_label(input.last_checkpoint),
        });
    }
    loss.backward();
    adam.step(trainable, input.lr, cfg.train.grad_clip);
    Ok(StepLosses { flow, ground })
}

/// Whether every value of every tensor is finite.
pub(super) fn all_finite(vars: &BTreeMap<String, Tensor>) -> bool {
    let _guard = tch::no_grad_guard();
    vars.values()
        .all(|t| t.isfinite().all().int64_value(&[]) == 1)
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
