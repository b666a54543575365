//! [`FlowModel`]: conditional flow matching with a Temporal U-Net.
//!
//! Training: `x_s = s x1 + (1 - s) x0`, `x0 ~ N(0, I)`, `s ~ U(0, 1)`,
//! target `x1 - x0`, loss `mean((v(c, s, x_s) - (x1 - x0))^2 * w / mean(w))`
//! with per-channel weights `w` (`ModelConfig::loss_channel_weights`; all 1
//! by default).
//! Sampling: `x <- x + v(c, s_k, x) / N_s` for `s_k = k / N_s`,
//! `k = 0..N_s`, from `x ~ N(0, I)`.

use tch::Tensor;
use tch::nn;

use super::conditioner::{ConditionInput, Conditioner};
use super::grounding::grounding_loss;
use super::unet::TemporalUnet;
use crate::config::ModelConfig;

/// The full model.
#[derive(Debug)]
pub struct FlowModel {
    /// Condition network.
    pub conditioner: Conditioner,
    /// Velocity field.
    pub unet: TemporalUnet,
    horizon: i64,
    dim: i64,
    /// `w / mean(w)` as `[1, 1, D]`, or `None` for uniform weights.
    channel_weights: Option<Tensor>,
}

/// The losses of one batch.
#[derive(Debug)]
pub struct FlowLosses {
    /// Flow-matching MSE (scalar).
    pub flow: Tensor,
    /// Grounding loss (scalar; 0 when the model has no fusion attention or
    /// `targets` is `None`).
    pub grounding: Tensor,
    /// Final-layer graph-to-vision attention `[B, heads, N, L]`, if any.
    pub attention: Option<Tensor>,
}

impl FlowModel {
    /// The model `cfg` describes, with its variables under `p`
    /// (`cond.*` and `unet.*`).
    pub fn new(p: nn::Path, cfg: &ModelConfig) -> FlowModel {
        let cond_dim = cfg.d_model + cfg.ego_dim;
        FlowModel {
            conditioner: Conditioner::new(&p / "cond", cfg),
            unet: TemporalUnet::new(
                &p / "unet",
                cfg.traj_dim,
                cond_dim,
                cfg.unet_base,
                &cfg.unet_mults,
            ),
            horizon: cfg.horizon,
            dim: cfg.traj_dim,
            channel_weights: (!cfg.loss_channel_weights.is_empty()).then(|| {
                let w = &cfg.loss_channel_weights;
                let mean = w.iter().sum::<f64>() / w.len() as f64;
                let w: Vec<f32> = w.iter().map(|x| (x / mean) as f32).collect();
                Tensor::from_slice(&w)
                    .view([1, 1, -1])
                    .to_device(p.device())
            }),
        }
    }

    /// Flow-matching and grounding losses for normalised trajectories `x1`
    /// with noise `x0` and flow times `s` supplied by the caller (so the
    /// trainer owns every random draw).
    ///
    /// # Shapes
    /// `x1`, `x0`: `[B, T, D]`; `s`: `[B]`; `targets`: `[B, N, L]`.
    pub fn flow_loss(
        &self,
        input: &ConditionInput,
        x1: &Tensor,
        x0: &Tensor,
        s: &Tensor,
        targets: Option<&Tensor>,
    ) -> FlowLosses {
        let cond = self.conditioner.forward(input);
        let sv = s.view([-1, 1, 1]);
        let xs = &sv * x1 + (1.0 - &sv) * x0; // [B, T, D]
        let v = self.unet.forward(&xs, s, &cond.c); // [B, T, D]
        let sq = (v - (x1 - x0)).square(); // [B, T, D]
        let flow = match &self.channel_weights {
            Some(w) => (sq * w.to_kind(x1.kind())).mean(None),
            None => sq.mean(None),
        };
        let attention = cond.attention.last().map(|a| a.shallow_clone());
        let grounding = match (&attention, targets) {
            (Some(a), Some(t)) => grounding_loss(a, t),
            _ => Tensor::zeros([], (x1.kind(), x1.device())),
        };
        FlowLosses {
            flow,
            grounding,
            attention,
        }
    }

    /// Integrates the flow from the noise `x0` with `steps` Euler steps.
    ///
    /// # Shapes
    /// `input`: `B` conditions, `x0`: `[B, T, D]` -> `[B, T, D]` (normalised).
    pub fn sample(&self, input: &ConditionInput, x0: &Tensor, steps: i64) -> Tensor {
        let _guard = tch::no_grad_guard();
        let c = self.conditioner.forward(input).c;
        let b = x0.size()[0];
        let mut x = x0.shallow_clone();
        let n = steps.max(1);
        for k in 0..n {
            let s = Tensor::full([b], k as f64 / n as f64, (x0.kind(), x0.device()));
            x = &x + self.unet.forward(&x, &s, &c) / n as f64;
        }
        x
    }

    /// Horizon `T` and channels `D` of the trajectories.
    pub fn shape(&self) -> (i64, i64) {
        (self.horizon, self.dim)
    }
}
