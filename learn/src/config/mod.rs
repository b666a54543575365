//! Run configuration: [`RunConfig`] = [`ModelConfig`] + [`TrainConfig`] +
//! [`DataConfig`], resolved from a preset ([`Preset`]: `paper`, the
//! defaults, or `small`), the dataset's domain, an optional TOML file and the
//! command line, then written to `RUN/config.toml`.
//!
//! The defaults are the paper's (sections "Model" and "Training" of the
//! paper; where it says "following TeLoGraF", TeLoGraF's public code,
//! `code/train_gstl_v1.py` for its command-line defaults and
//! `code/run_icml2025_train.sh` for the per-domain flags): `d` 256; GCN 5
//! layers 256 wide (TeLoGraF `--hiddens 256 256 256 256` plus the
//! `--condition_dim 256` output layer, `code/z_models.py` `GCN`), for `vtla`,
//! `fusion` and the oracle; `d_obj` 32; 2 fusion layers of 4 heads; visual
//! tokens 8 x 8 Panda (128 px, four stride-2 stages) and native 16 x 16
//! AntMaze (64 px, two stride-2 stages then two stride-1 stages: no pooling
//! copies features into blocks); U-Net base 64 with mults (1,2,4,8) Panda /
//! (1,2,4,16) AntMaze (TeLoGraF `--tconv_dim 64 --dim_mults 1 2 4 16`);
//! Adam 5e-4 with a cosine decay to 5e-5 (TeLoGraF `--lr 5e-4 --decay_lr
//! 5e-5 --decay_mode cosine`, `code/utils.py` `create_custom_lr_scheduler`)
//! and no gradient clipping (TeLoGraF's training loop clips none); batch 256
//! / 128; `lambda_g` 0.003 / 0.002; normalisation scale 0.9 / 2.5 (per time
//! step for AntMaze, TeLoGraF `--stat_decay 2.5`); AntMaze loss channel
//! weights xy 1, actions 0.05 (TeLoGraF `--partial_traj`, `-pxy 1 -pa 0.05`);
//! 100 Euler steps. Choices the paper leaves open are documented on each
//! field.
//!
//! A TOML file overrides any subset of fields:
//! ```toml
//! [model]
//! grid = 4
//! [train]
//! batch_size = 32
//! [[train.stages]]
//! name = "main"
//! steps = 200
//! ```

use serde::{Deserialize, Serialize};
use vtla::episode::Domain;
use vtla::palette::Palette;

use crate::data::TrajectoryLayout;
use crate::error::{LearnError, Result};

/// Which model: the paper's, or one of its two baselines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// Vision-TL-Action: graph tokens + addressable visual tokens, fusion, grounding loss.
    Vtla,
    /// TeLoGraF oracle state: exact object geometry in the graph, no images.
    Oracle,
    /// Visual fusion: the same fusion without address encoding or grounding loss.
    Fusion,
}

impl ModelKind {
    /// `vtla`, `oracle` or `fusion`.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Vtla => "vtla",
            ModelKind::Oracle => "oracle",
            ModelKind::Fusion => "fusion",
        }
    }
}

/// Named configurations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The paper's sizes and schedule (the defaults; meant for a GPU).
    Paper,
    /// A model and schedule that train on a 2-core CPU in under 20 minutes
    /// on 2,000 records and still learn.
    Small,
}

/// The network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Model kind (default: vtla).
    pub kind: ModelKind,
    /// Token width `d` (default: 256).
    pub d_model: i64,
    /// GCN hidden width (default: 256).
    pub gcn_width: i64,
    /// GCN layers (default: 5, TeLoGraF's `GCN`: four hidden layers of
    /// `gcn_width` and the output layer, `code/z_models.py`).
    pub gcn_layers: usize,
    /// Object-id embedding width `d_obj` (default: 32).
    pub d_obj: i64,
    /// Object ids `0..max_objects` (default: 16; the scenes use O0..O10).
    pub max_objects: i64,
    /// Visual token grid side `n` in 4, 8, 16 (default: 8 Panda, 16 AntMaze).
    pub grid: i64,
    /// Channels of the backbone's stages (default: [32, 64, 128, 256]).
    pub cnn_channels: Vec<i64>,
    /// Stride (1 or 2) of each backbone stage, as many as `cnn_channels`
    /// (default: [2, 2, 2, 2] Panda: 128 px / 16 = the 8 x 8 grid; [2, 2, 1,
    /// 1] AntMaze: 64 px / 4 = the native 16 x 16 grid). `image_size /
    /// product(strides)` must be at least `grid`; a larger feature map is
    /// average-pooled to the grid. Empty (run files written before this
    /// field) means stride 2 everywhere.
    #[serde(default)]
    pub cnn_strides: Vec<i64>,
    /// Attention heads (default: 4).
    pub heads: i64,
    /// Bidirectional fusion layers (default: 2).
    pub fusion_layers: usize,
    /// U-Net channels at the first level (default: 64).
    pub unet_base: i64,
    /// U-Net channel multipliers (default: [1, 2, 4, 8] Panda, [1, 2, 4, 16] AntMaze).
    pub unet_mults: Vec<i64>,
    /// Trajectory steps `T` (from the domain: 64 Panda, 512 AntMaze).
    pub horizon: i64,
    /// Trajectory channels `D` (14 Panda `[q, u]`, 10 AntMaze `[x, y, a]`).
    pub traj_dim: i64,
    /// Initial-state width (7 Panda `q0`, 29 AntMaze observation).
    pub ego_dim: i64,
    /// Views per record (2 in both domains).
    pub views: i64,
    /// Weight of each trajectory channel in the flow loss, normalised by
    /// their mean (default: none = uniform for Panda; AntMaze `[x, y]` 1 and
    /// the 8 actions 0.05, TeLoGraF's `--partial_traj` loss
    /// `mean((v - u)^2 * w / mean(w))`, `code/train_gstl_v1.py`).
    #[serde(default)]
    pub loss_channel_weights: Vec<f64>,
    /// Scale the oracle's raw node features as TeLoGraF's `--normalize`
    /// (`type / 8`, times / horizon, `x / 24`, `y / 16`; its AntMaze flag,
    /// `code/run_icml2025_train.sh`) (default: false Panda, true AntMaze).
    #[serde(default)]
    pub oracle_normalize: bool,
}

impl ModelConfig {
    /// The stride of every backbone stage (`cnn_strides`, or 2 each when empty).
    pub fn backbone_strides(&self) -> Vec<i64> {
        if self.cnn_strides.is_empty() {
            vec![2; self.cnn_channels.len()]
        } else {
            self.cnn_strides.clone()
        }
    }
}

/// The data pipeline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    /// Palette of the images the model sees (default: unique).
    pub palette: Palette,
    /// Image side the cache stores and the model reads (default: 128 Panda, 64 AntMaze;
    /// episodes rendered at another size are resized with a triangle filter).
    pub image_size: u32,
    /// Normalisation half-range `s` (default: 0.9 Panda, 2.5 AntMaze).
    pub norm_scale: f64,
    /// Min-max statistics per time step as well as per channel (default: false Panda, true AntMaze).
    pub norm_per_step: bool,
    /// What the model generates (default: states with the `paper` preset,
    /// the paper's parameterisation; controls for Panda with `small`, which
    /// measured better on the small experiment, formula and executable
    /// Success@128 alike: `docs/results/experiment-small/panda`): see [`Plan`].
    #[serde(default)]
    pub plan: Plan,
}

/// What a Panda model generates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Plan {
    /// The dataset's trajectory rows (Panda `[q_{t+1}, u_t]`, 14 channels;
    /// AntMaze `[x, y, a]`), the paper's parameterisation.
    #[default]
    States,
    /// Panda only: the 7 controls `u_t` (`model.traj_dim = 7`), bounded by
    /// construction (clamped to `|u| <= 1` rad/s after denormalisation) and
    /// integrated from `q_0` (`q_{t+1} = q_t + u_t dt`) by the sampler
    /// ([`crate::Policy::sample_input`] returns the 14-channel rows). The
    /// flow-matching loss is on the normalised controls themselves, which the
    /// integration maps one to one onto the states, so the loss needs no
    /// integration.
    Controls,
}

impl Plan {
    /// Channels of the model's trajectory (`model.traj_dim`) under this plan.
    pub fn traj_dim(self, domain: Domain) -> i64 {
        match self {
            Plan::States => domain_shape(domain).1,
            Plan::Controls => 7,
        }
    }
}

/// One training stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    /// `main`, `grounding` or `adapt` (a label; what a stage does is the fields below).
    pub name: String,
    /// Length in epochs over the training demonstrations (ignored when `steps` is set).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epochs: Option<f64>,
    /// Length in optimiser steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    /// Weight of the grounding loss in this stage (used by `vtla` only).
    pub grounding_weight: f64,
    /// Train only the U-Net's condition/time projections (time and condition
    /// MLPs and every block's embedding projection), everything else frozen.
    pub condition_time_only: bool,
}

/// The optimisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Seed of every random draw (batches, noise, flow times, init).
    pub seed: u64,
    /// Batch size (default: 256 Panda, 128 AntMaze).
    pub batch_size: i64,
    /// Adam learning rate at the start of each stage (default: 5e-4).
    pub lr: f64,
    /// Learning rate at the end of each stage's cosine schedule (default:
    /// 5e-5, TeLoGraF's `--decay_lr`). The cosine is evaluated per step over
    /// the stage; TeLoGraF's `create_custom_lr_scheduler` (`code/utils.py`)
    /// steps the same curve once an epoch, so a stage of E epochs here
    /// follows it sampled finer, with no constant tail (TeLoGraF decays over
    /// its first 900 of 1000 epochs; the paper trains 100).
    pub lr_min: f64,
    /// Adam betas (default: 0.9, 0.999).
    pub betas: [f64; 2],
    /// Adam epsilon (default: 1e-8).
    pub adam_eps: f64,
    /// Gradient-norm clip (default: 0 = none, as TeLoGraF's training loop;
    /// a positive value clips the global norm).
    pub grad_clip: f64,
    /// The stages, in order (default Panda: main 100 epochs, grounding 5 epochs
    /// with `lambda_g` 0.003, adapt 30 epochs condition/time only; AntMaze: main
    /// 100 epochs with `lambda_g` 0.002, adapt 30 epochs).
    pub stages: Vec<Stage>,
    /// Validation every this many steps (default: 1000).
    pub eval_every: u64,
    /// Validation batches per evaluation (default: 8).
    pub eval_batches: u64,
    /// Checkpoint every this many steps, and at the end (default: 1000).
    pub checkpoint_every: u64,
    /// Euler steps `N_s` when sampling (default: 100).
    pub sample_steps: i64,
    /// Candidates per forward pass when sampling (default: 256).
    pub sample_batch: i64,
    /// libtorch intra-op threads (default: 0 = libtorch's choice).
    pub threads: i32,
}

/// Everything a run is made from; written to `RUN/config.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Preset the run started from.
    pub preset: Preset,
    /// Domain of the dataset.
    pub domain: Domain,
    /// The network.
    pub model: ModelConfig,
    /// The data pipeline.
    pub data: DataConfig,
    /// The optimisation.
    pub train: TrainConfig,
}

/// Trajectory layout of a domain: (horizon, channels, ego width), from its
/// [`TrajectoryLayout`].
pub fn domain_shape(domain: Domain) -> (i64, i64, i64) {
    TrajectoryLayout::of(domain).shape()
}

impl RunConfig {
    /// The preset's configuration for a domain and model kind.
    pub fn preset(preset: Preset, domain: Domain, kind: ModelKind) -> RunConfig {
        let panda = domain == Domain::Panda;
        let (horizon, traj_dim, ego_dim) = domain_shape(domain);
        let lambda = if panda { 0.003 } else { 0.002 };
        let stage = |name: &str, epochs: f64, w: f64, adapt: bool| Stage {
            name: name.into(),
            epochs: Some(epochs),
            steps: None,
            grounding_weight: w,
            condition_time_only: adapt,
        };
        let mut cfg = RunConfig {
            preset,
            domain,
            model: ModelConfig {
                kind,
                d_model: 256,
                gcn_width: 256,
                gcn_layers: 5,
                d_obj: 32,
                max_objects: 16,
                grid: if panda { 8 } else { 16 },
                cnn_channels: vec![32, 64, 128, 256],
                cnn_strides: if panda {
                    vec![2, 2, 2, 2]
                } else {
                    vec![2, 2, 1, 1]
                },
                heads: 4,
                fusion_layers: 2,
                unet_base: 64,
                unet_mults: if panda {
                    vec![1, 2, 4, 8]
                } else {
                    vec![1, 2, 4, 16]
                },
                horizon,
                traj_dim,
                ego_dim,
                views: 2,
                loss_channel_weights: if panda {
                    Vec::new()
                } else {
                    let mut w = vec![1.0, 1.0];
                    w.extend([0.05; 8]);
                    w
                },
                oracle_normalize: !panda,
            },
            data: DataConfig {
                palette: Palette::Unique,
                image_size: if panda { 128 } else { 64 },
                norm_scale: if panda { 0.9 } else { 2.5 },
                norm_per_step: !panda,
                plan: Plan::States,
            },
            train: TrainConfig {
                seed: 0,
                batch_size: if panda { 256 } else { 128 },
                lr: 5e-4,
                lr_min: 5e-5,
                betas: [0.9, 0.999],
                adam_eps: 1e-8,
                grad_clip: 0.0,
                stages: if panda {
                    vec![
                        stage("main", 100.0, 0.0, false),
                        stage("grounding", 5.0, lambda, false),
                        stage("adapt", 30.0, lambda, true),
                    ]
                } else {
                    vec![
                        stage("main", 100.0, lambda, false),
                        stage("adapt", 30.0, lambda, true),
                    ]
                },
                eval_every: 1000,
                eval_batches: 8,
                checkpoint_every: 1000,
                sample_steps: 100,
                sample_batch: 256,
                threads: 0,
            },
        };
        if preset == Preset::Small {
            let m = &mut cfg.model;
            m.d_model = 64;
            m.gcn_width = 64;
            m.gcn_layers = 2;
            m.d_obj = 16;
            m.grid = 8;
            m.cnn_channels = vec![16, 32, 64];
            m.cnn_strides = vec![2, 2, 2];
            m.unet_base = 32;
            m.unet_mults = if panda {
                vec![1, 2, 4]
            } else {
                vec![1, 2, 4, 8]
            };
            cfg.data.image_size = 64;
            if panda {
                cfg.data.plan = Plan::Controls;
                cfg.model.traj_dim = Plan::Controls.traj_dim(domain);
            }
            let t = &mut cfg.train;
            t.batch_size = if panda { 64 } else { 32 };
            t.lr = 1e-3;
            t.lr_min = 1e-4;
            // Few steps at a high rate: the small preset keeps its clip.
            t.grad_clip = 1.0;
            t.stages = if panda {
                vec![
                    stage("main", 20.0, 0.0, false),
                    stage("grounding", 2.0, lambda, false),
                    stage("adapt", 2.0, lambda, true),
                ]
            } else {
                vec![
                    stage("main", 12.0, lambda, false),
                    stage("adapt", 1.0, lambda, true),
                ]
            };
            t.eval_every = 200;
            t.eval_batches = 4;
            t.checkpoint_every = 200;
            t.sample_batch = 128;
        }
        cfg
    }

    /// Applies a TOML override document (any subset of fields) on top.
    pub fn merge_toml(self, text: &str, origin: &str) -> Result<RunConfig> {
        let over: toml::Table = toml::from_str(text).map_err(|e| LearnError::Config {
            origin: origin.into(),
            reason: e.to_string(),
        })?;
        let mut base = toml::Table::try_from(&self).map_err(|e| LearnError::Config {
            origin: origin.into(),
            reason: e.to_string(),
        })?;
        // A document that chooses the plan but not the width gets the plan's width.
        let plan_only = over.get("data").and_then(|d| d.get("plan")).is_some()
            && over.get("model").and_then(|m| m.get("traj_dim")).is_none();
        merge(&mut base, over);
        let mut cfg: RunConfig =
            base.try_into()
                .map_err(|e: toml::de::Error| LearnError::Config {
                    origin: origin.into(),
                    reason: e.to_string(),
                })?;
        if plan_only {
            cfg.model.traj_dim = cfg.data.plan.traj_dim(cfg.domain);
        }
        cfg.validate(origin)?;
        Ok(cfg)
    }

    /// Checks every number against its allowed range.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let bad = |key: &str, value: String, range: &str| {
            Err(LearnError::Config {
                origin: origin.into(),
                reason: format!("{key} = {value}: must be {range}"),
            })
        };
        let m = &self.model;
        let t = &self.train;
        let pos = |x: i64| x > 0;
        for (key, v) in [
            ("model.d_model", m.d_model),
            ("model.gcn_width", m.gcn_width),
            ("model.d_obj", m.d_obj),
            ("model.max_objects", m.max_objects),
            ("model.heads", m.heads),
            ("model.unet_base", m.unet_base),
            ("train.batch_size", t.batch_size),
            ("train.sample_steps", t.sample_steps),
            ("train.sample_batch", t.sample_batch),
        ] {
            if !pos(v) {
                return bad(key, v.to_string(), "> 0");
            }
        }
        if m.d_model % m.heads != 0 {
            return bad(
                "model.d_model",
                m.d_model.to_string(),
                "a multiple of model.heads",
            );
        }
        if ![4, 8, 16].contains(&m.grid) {
            return bad("model.grid", m.grid.to_string(), "4, 8 or 16");
        }
        if m.cnn_channels.is_empty() || m.cnn_channels.iter().any(|&c| c <= 0) {
            return bad(
                "model.cnn_channels",
                format!("{:?}", m.cnn_channels),
                "non-empty, each > 0",
            );
        }
        let strides = m.backbone_strides();
        if strides.len() != m.cnn_channels.len() || strides.iter().any(|s| ![1, 2].contains(s)) {
            return bad(
                "model.cnn_strides",
                format!("{:?}", m.cnn_strides),
                &format!(
                    "1 or 2 for each of the {} stages of model.cnn_channels",
                    m.cnn_channels.len()
                ),
            );
        }
        let total: i64 = strides.iter().product();
        let side = i64::from(self.data.image_size) / total;
        if side < m.grid {
            return bad(
                "model.grid",
                m.grid.to_string(),
                &format!(
                    "at most data.image_size / product(model.cnn_strides) = {} / {total} = {side} \
                     (the backbone's feature map; fewer strides or larger images give a finer one)",
                    self.data.image_size
                ),
            );
        }
        if !m.loss_channel_weights.is_empty()
            && (m.loss_channel_weights.len() != m.traj_dim as usize
                || m.loss_channel_weights
                    .iter()
                    .any(|w| !(w.is_finite() && *w >= 0.0))
                || m.loss_channel_weights.iter().sum::<f64>() <= 0.0)
        {
            return bad(
                "model.loss_channel_weights",
                format!("{:?}", m.loss_channel_weights),
                &format!("empty or {} finite weights >= 0, not all 0", m.traj_dim),
            );
        }
        if m.unet_base % 8 != 0 {
            return bad(
                "model.unet_base",
                m.unet_base.to_string(),
                "a multiple of 8 (GroupNorm 8)",
            );
        }
        if m.unet_mults.is_empty() || m.unet_mults.iter().any(|&c| c <= 0) {
            return bad(
                "model.unet_mults",
                format!("{:?}", m.unet_mults),
                "non-empty, each > 0",
            );
        }
        let down = 1i64 << (m.unet_mults.len() - 1).min(30);
        if m.horizon % down != 0 {
            return bad(
                "model.unet_mults",
                format!("{:?}", m.unet_mults),
                &format!("at most log2 of the horizon {} + 1 levels", m.horizon),
            );
        }
        if self.data.image_size < 8 || self.data.image_size > 1024 {
            return bad(
                "data.image_size",
                self.data.image_size.to_string(),
                "in 8..=1024",
            );
        }
        if self.data.plan == Plan::States && m.traj_dim != Plan::States.traj_dim(self.domain) {
            return bad(
                "model.traj_dim",
                m.traj_dim.to_string(),
                &format!(
                    "{} (the dataset's rows) with data.plan = \"states\"",
                    Plan::States.traj_dim(self.domain)
                ),
            );
        }
        if self.data.plan == Plan::Controls {
            if self.domain != Domain::Panda {
                return bad(
                    "data.plan",
                    "controls".into(),
                    "states (controls are Panda only)",
                );
            }
            if m.traj_dim != 7 {
                return bad(
                    "model.traj_dim",
                    m.traj_dim.to_string(),
                    "7 with data.plan = \"controls\"",
                );
            }
        }
        if !(self.data.norm_scale.is_finite() && self.data.norm_scale > 0.0) {
            return bad(
                "data.norm_scale",
                self.data.norm_scale.to_string(),
                "finite and > 0",
            );
        }
        for (key, v) in [
            ("train.lr", t.lr),
            ("train.lr_min", t.lr_min),
            ("train.adam_eps", t.adam_eps),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, v.to_string(), "finite and > 0");
            }
        }
        if !(t.grad_clip.is_finite() && t.grad_clip >= 0.0) {
            return bad(
                "train.grad_clip",
                t.grad_clip.to_string(),
                "finite and >= 0",
            );
        }
        for (i, b) in t.betas.iter().enumerate() {
            if !(0.0..1.0).contains(b) {
                return bad(&format!("train.betas[{i}]"), b.to_string(), "in [0, 1)");
            }
        }
        if t.stages.is_empty() {
            return bad("train.stages", "[]".into(), "at least one stage");
        }
        for (i, s) in t.stages.iter().enumerate() {
            match (s.steps, s.epochs) {
                (Some(0), _) | (None, None) => {
                    return bad(
                        &format!("train.stages[{i}].steps"),
                        format!("{:?}", s.steps),
                        "> 0 (or epochs > 0)",
                    );
                }
                (None, Some(e)) if !(e.is_finite() && e > 0.0) => {
                    return bad(
                        &format!("train.stages[{i}].epochs"),
                        e.to_string(),
                        "finite and > 0",
                    );
                }
                _ => {}
            }
            if !(s.grounding_weight.is_finite() && s.grounding_weight >= 0.0) {
                return bad(
                    &format!("train.stages[{i}].grounding_weight"),
                    s.grounding_weight.to_string(),
                    "finite and >= 0",
                );
            }
        }
        for (key, v) in [
            ("train.eval_every", t.eval_every),
            ("train.checkpoint_every", t.checkpoint_every),
        ] {
            if v == 0 {
                return bad(key, "0".into(), "> 0");
            }
        }
        Ok(())
    }
}

/// Deep merge of TOML tables: `over` wins; arrays are replaced whole.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

#[cfg(test)]
mod tests;
