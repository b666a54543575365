//! [`Conditioner`]: builds the condition vector `c` of the three models.
//!
//! - `vtla`: graph tokens (GCN) and addressable visual tokens, fused;
//!   `f_gv = W_o[masked_mean(X) + mean(Z)]`, `c = [f_gv ; E_q(q0)]`.
//! - `fusion`: the same without the address encoding (and trained without the
//!   grounding loss).
//! - `oracle`: TeLoGraF's oracle-state GCN over its raw `[type, ts, te, x,
//!   y, z, r, left]`, its mean readout as `f` (`code/z_models.py` `GCN`,
//!   `aggr_type` 0); `c = [f ; E_q(q0)]`; no images.
//!
//! `E_q` is the MLP `ego -> 64 -> 64 -> ego` (ReLU). The coordinate-free
//! models read no geometry: [`ConditionInput::oracle`] is used only by `oracle`.

use tch::Tensor;
use tch::nn::{self, Module};

use super::fusion::Fusion;
use super::graph_encoder::{GraphEncoder, OracleGraphEncoder, masked_mean, normalised_adjacency};
use super::visual_encoder::VisualEncoder;
use crate::config::{ModelConfig, ModelKind};

/// The model inputs of a batch of conditions (all on the model's device).
#[derive(Debug)]
pub struct ConditionInput {
    /// Coordinate-free node features `[B, N, 7]`.
    pub features: Tensor,
    /// Oracle-state node features `[B, N, 8]` (only read by `oracle`).
    pub oracle: Tensor,
    /// Adjacency `[B, N, N]`, `adj[b, parent, child] = 1`.
    pub adjacency: Tensor,
    /// Valid nodes `[B, N]` (1 / 0).
    pub node_mask: Tensor,
    /// Images `[B, C, 3, H, W]`, float in [0, 1].
    pub images: Tensor,
    /// Initial ego state `[B, ego]` (Panda `q0`, AntMaze the 29-d observation).
    pub ego: Tensor,
}

impl ConditionInput {
    /// The same conditions repeated `k` times each (row `b` becomes rows
    /// `b*k .. (b+1)*k`).
    pub fn repeat_each(&self, k: i64) -> ConditionInput {
        self.map(|t| t.repeat_interleave_self_int(k, 0, None))
    }

    /// The same op applied to every input tensor (e.g. selecting rows).
    pub fn map(&self, f: impl Fn(&Tensor) -> Tensor) -> ConditionInput {
        ConditionInput {
            features: f(&self.features),
            oracle: f(&self.oracle),
            adjacency: f(&self.adjacency),
            node_mask: f(&self.node_mask),
            images: f(&self.images),
            ego: f(&self.ego),
        }
    }
}

/// What the conditioner computes.
#[derive(Debug)]
pub struct Condition {
    /// `c`: `[B, d + ego]`.
    pub c: Tensor,
    /// Graph-to-vision attention per fusion layer, `[B, heads, N, L]` each
    /// (empty for `oracle`).
    pub attention: Vec<Tensor>,
    /// Per fusion layer, projected graph queries `[B, N, d]` and visual keys
    /// `[B, L, d]` of that attention (empty for `oracle`).
    pub projections: Vec<(Tensor, Tensor)>,
}

#[derive(Debug)]
#[allow(clippy::large_enum_variant)] // one per model, built once
enum Encoder {
    Visual {
        graph: GraphEncoder,
        visual: VisualEncoder,
        fusion: Fusion,
        out: nn::Linear,
    },
    Oracle {
        graph: OracleGraphEncoder,
    },
}

/// The condition network of one model kind.
#[derive(Debug)]
pub struct Conditioner {
    encoder: Encoder,
    ego: (nn::Linear, nn::Linear, nn::Linear),
}

impl Conditioner {
    /// Builds the network `cfg` describes.
    pub fn new(p: nn::Path, cfg: &ModelConfig) -> Conditioner {
        let d = cfg.d_model;
        let c = Default::default();
        let encoder = match cfg.kind {
            ModelKind::Vtla | ModelKind::Fusion => Encoder::Visual {
                graph: GraphEncoder::new(
                    &p / "graph",
                    cfg.max_objects,
                    cfg.d_obj,
                    cfg.horizon,
                    cfg.gcn_width,
                    d,
                    cfg.gcn_layers,
                ),
                visual: VisualEncoder::new(
                    &p / "visual",
                    &cfg.cnn_channels,
                    &cfg.backbone_strides(),
                    cfg.grid,
                    d,
                    cfg.kind == ModelKind::Vtla,
                ),
                fusion: Fusion::new(&p / "fusion", d, cfg.heads, cfg.fusion_layers),
                out: nn::linear(&p / "out", d, d, c),
            },
            ModelKind::Oracle => Encoder::Oracle {
                graph: OracleGraphEncoder::new(
                    &p / "graph",
                    cfg.horizon,
                    cfg.gcn_width,
                    d,
                    cfg.gcn_layers,
                    cfg.oracle_normalize,
                ),
            },
        };
        let e = cfg.ego_dim;
        Conditioner {
            encoder,
            ego: (
                nn::linear(&p / "ego" / 0, e, 64, c),
                nn::linear(&p / "ego" / 1, 64, 64, c),
                nn::linear(&p / "ego" / 2, 64, e, c),
            ),
        }
    }

    /// # Shapes
    /// see [`ConditionInput`] -> `c` `[B, d + ego]`.
    pub fn forward(&self, input: &ConditionInput) -> Condition {
        let a_hat = normalised_adjacency(&input.adjacency, &input.node_mask); // [B, N, N]
        let (f, attention, projections) = match &self.encoder {
            Encoder::Visual {
                graph,
                visual,
                fusion,
                out,
            } => {
                let x = graph.forward(&input.features, &a_hat); // [B, N, d]
                let z = visual.forward(&input.images); // [B, L, d]
                let fused = fusion.forward(&x, &z, &input.node_mask);
                let pooled =
                    masked_mean(&fused.x, &input.node_mask) + fused.z.mean_dim(1, false, None); // [B, d]
                (out.forward(&pooled), fused.attention, fused.projections)
            }
            Encoder::Oracle { graph } => {
                let pooled = graph.forward(&input.oracle, &a_hat, &input.node_mask); // [B, d]
                (pooled, Vec::new(), Vec::new())
            }
        };
        let (l0, l1, l2) = &self.ego;
        let e = l2.forward(&l1.forward(&l0.forward(&input.ego).relu()).relu()); // [B, ego]
        Condition {
            c: Tensor::cat(&[f, e], -1),
            attention,
            projections,
        }
    }
}
