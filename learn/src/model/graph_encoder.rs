//! [`GraphEncoder`]: the GCN over the coordinate-free task graph (node
//! tokens kept), and [`OracleGraphEncoder`]: TeLoGraF's oracle-state GCN over
//! its raw 8-d features with exact geometry, mean-pooled.
//!
//! Node features come from the episodes' `graph.features`
//! (`[type, t_start, t_end, ap_type, object_id, shape, left]`, see
//! `vtla::stl::graph`). Categorical fields are embedded: `type` (9 codes),
//! `ap_type` (-1, 0, 1), `object_id` (-1 reserved, 0..W-1, `d_obj` = 32
//! wide), `shape` (-1, 0, 1, 2). `t_start` and `t_end` enter as numbers
//! divided by the horizon (untimed nodes stay at -1), `left` as +-1.
//!
//! GCN layer (PyG's `GCNConv`, as TeLoGraF): `H' = A_hat H W + b` with `A_hat = D^-1/2 (A + I) D^-1/2`,
//! `A[parent, child] = 1` for every edge child -> parent (messages flow
//! towards the root, as TeLoGraF's directed graph convolution), `D` the row
//! sums (in-degree + 1). ReLU between layers, none after the last.

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

/// Number of node-type codes (`vtla::stl::NodeType::code`).
pub const NODE_TYPES: i64 = 9;

/// A stack of GCN layers sharing one normalised adjacency, each as
/// PyG's `GCNConv` that TeLoGraF uses: `H' = A_hat (H W) + b` (the bias
/// added after the aggregation), Glorot-uniform `W`, zero `b`.
#[derive(Debug)]
pub struct Gcn {
    layers: Vec<(Tensor, Tensor)>,
}

impl Gcn {
    /// `layers` maps `input -> width -> ... -> out` (variables `i.weight`
    /// `[c_out, c_in]` and `i.bias` `[c_out]`).
    pub fn new(p: nn::Path, input: i64, width: i64, out: i64, layers: usize) -> Gcn {
        let layers = layers.max(1);
        let mut v = Vec::with_capacity(layers);
        for i in 0..layers {
            let c_in = if i == 0 { input } else { width };
            let c_out = if i + 1 == layers { out } else { width };
            let q = &p / i;
            let bound = (6.0 / (c_in + c_out) as f64).sqrt();
            let w = q.var(
                "weight",
                &[c_out, c_in],
                nn::Init::Uniform {
                    lo: -bound,
                    up: bound,
                },
            );
            let b = q.var("bias", &[c_out], nn::Init::Const(0.0));
            v.push((w, b));
        }
        Gcn { layers: v }
    }

    /// # Shapes
    /// `h`: `[B, N, F]`, `a_hat`: `[B, N, N]` -> `[B, N, out]`.
    pub fn forward(&self, h: &Tensor, a_hat: &Tensor) -> Tensor {
        let mut h = h.shallow_clone();
        for (i, (w, b)) in self.layers.iter().enumerate() {
            h = a_hat.matmul(&h.matmul(&w.tr())) + b; // [B, N, width]
            if i + 1 < self.layers.len() {
                h = h.relu();
            }
        }
        h
    }
}

/// The normalised adjacency `D^-1/2 (A + I) D^-1/2` of padded graphs.
///
/// # Shapes
/// `adj`: `[B, N, N]` with `adj[b, parent, child] = 1`, `mask`: `[B, N]`
/// (1 for real nodes) -> `[B, N, N]`. Padded nodes get no self-loop and an
/// all-zero row and column.
pub fn normalised_adjacency(adj: &Tensor, mask: &Tensor) -> Tensor {
    let n = adj.size()[1];
    let eye = Tensor::eye(n, (adj.kind(), adj.device())).unsqueeze(0); // [1, N, N]
    let m = mask.to_kind(adj.kind());
    let a = (adj + eye * m.unsqueeze(-1)) * m.unsqueeze(-1) * m.unsqueeze(1); // [B, N, N]
    let deg = a.sum_dim_intlist(-1, false, None); // [B, N]
    let inv = deg.clamp_min(1.0).pow_tensor_scalar(-0.5) * m; // [B, N]
    inv.unsqueeze(-1) * a * inv.unsqueeze(1)
}

/// Embeds the coordinate-free node features.
#[derive(Debug)]
pub struct NodeEmbedding {
    node_type: nn::Embedding,
    ap_type: nn::Embedding,
    object: nn::Embedding,
    shape: nn::Embedding,
    horizon: f64,
}

impl NodeEmbedding {
    /// Width of the embedded features.
    pub fn width(d_obj: i64) -> i64 {
        16 + 2 + 8 + d_obj + 8 + 1
    }

    /// Embeddings for object ids `-1..max_objects` and times up to `horizon`.
    pub fn new(p: nn::Path, max_objects: i64, d_obj: i64, horizon: i64) -> NodeEmbedding {
        let e = Default::default();
        NodeEmbedding {
            node_type: nn::embedding(&p / "type", NODE_TYPES, 16, e),
            ap_type: nn::embedding(&p / "ap_type", 3, 8, e),
            object: nn::embedding(&p / "object", max_objects + 1, d_obj, e),
            shape: nn::embedding(&p / "shape", 4, 8, e),
            horizon: horizon.max(1) as f64,
        }
    }

    /// # Shapes
    /// `f`: `[B, N, 7]` (float codes, padded rows all zero) -> `[B, N, width]`.
    pub fn forward(&self, f: &Tensor) -> Tensor {
        let col = |i: i64| f.select(-1, i); // [B, N]
        let cat = |i: i64| (col(i) + 1.0).clamp_min(0.0).to_kind(Kind::Int64); // -1 -> 0
        let node_type = col(0).clamp_min(0.0).to_kind(Kind::Int64);
        let time = |i: i64| {
            let t = col(i);
            // Untimed (-1) stays -1; timed steps are scaled into [0, 1].
            t.ge(0.0).to_kind(t.kind()) * (&t / self.horizon + 1.0) - 1.0
        };
        Tensor::cat(
            &[
                self.node_type.forward(&node_type),
                time(1).unsqueeze(-1),
                time(2).unsqueeze(-1),
                self.ap_type.forward(&cat(3)),
                self.object.forward(&cat(4)),
                self.shape.forward(&cat(5)),
                col(6).unsqueeze(-1),
            ],
            -1,
        )
    }
}

/// The VTLA graph encoder: node embedding + GCN; every node stays a token.
#[derive(Debug)]
pub struct GraphEncoder {
    embed: NodeEmbedding,
    gcn: Gcn,
}

impl GraphEncoder {
    /// A `layers`-deep GCN `width` wide with `d`-wide output tokens.
    pub fn new(
        p: nn::Path,
        max_objects: i64,
        d_obj: i64,
        horizon: i64,
        width: i64,
        d: i64,
        layers: usize,
    ) -> GraphEncoder {
        GraphEncoder {
            embed: NodeEmbedding::new(&p / "embed", max_objects, d_obj, horizon),
            gcn: Gcn::new(&p / "gcn", NodeEmbedding::width(d_obj), width, d, layers),
        }
    }

    /// # Shapes
    /// `features`: `[B, N, 7]`, `a_hat`: `[B, N, N]` -> tokens `[B, N, d]`.
    pub fn forward(&self, features: &Tensor, a_hat: &Tensor) -> Tensor {
        self.gcn.forward(&self.embed.forward(features), a_hat)
    }
}

/// TeLoGraF's node-type code of each `vtla::stl::NodeType::code`
/// (`code/generate_scene_v1.py` `check_stl_type`: and 0, or 1, not 2,
/// eventually 5, always 6, until 7, reach 8). Predicates are `8` (reach, as
/// TeLoGraF's obstacle predicates); the constants True / False, which
/// TeLoGraF's grammar lacks, are leaves too and get `8`.
const TELOGRAF_TYPE: [f64; NODE_TYPES as usize] = [8.0, 2.0, 0.0, 1.0, 5.0, 6.0, 7.0, 8.0, 8.0];

/// TeLoGraF's oracle-state encoder exactly (`code/z_models.py` `GCN` with
/// its defaults): its raw 8-d node features `[type, ts, te, x, y, z, r,
/// left]` (`code/train_gstl_v1.py` `get_graph_stl_embed_from_tree`: TeLoGraF
/// type codes, `-1` times for untimed nodes and `-1` geometry for nodes
/// without an object; with `--normalize`, `type / 8`, times / horizon, `x /
/// 24`, `y / 16`), a GCN `8 -> width x (layers - 1) -> d`, and the mean over
/// nodes as its readout.
#[derive(Debug)]
pub struct OracleGraphEncoder {
    gcn: Gcn,
    types: Tensor,
    horizon: f64,
    normalize: bool,
}

impl OracleGraphEncoder {
    /// A `layers`-deep GCN `width` wide with `d`-wide output, pooled;
    /// `normalize` is TeLoGraF's `--normalize`.
    pub fn new(
        p: nn::Path,
        horizon: i64,
        width: i64,
        d: i64,
        layers: usize,
        normalize: bool,
    ) -> OracleGraphEncoder {
        OracleGraphEncoder {
            gcn: Gcn::new(&p / "gcn", 8, width, d, layers),
            types: Tensor::from_slice(&TELOGRAF_TYPE)
                .to_kind(Kind::Float)
                .to_device(p.device()),
            horizon: horizon.max(1) as f64,
            normalize,
        }
    }

    /// TeLoGraF's feature rows of the stored oracle features (this crate's
    /// type codes, `0` geometry for nodes without an object).
    ///
    /// # Shapes
    /// `oracle`: `[B, N, 8]` -> `[B, N, 8]`.
    pub fn features(&self, oracle: &Tensor) -> Tensor {
        let code = oracle.select(-1, 0).clamp(0.0, (NODE_TYPES - 1) as f64);
        let ty = self
            .types
            .to_kind(oracle.kind())
            .index_select(0, &code.to_kind(Kind::Int64).flatten(0, -1))
            .view_as(&code); // [B, N]
        // Predicates (this crate's code 0) carry geometry; others get -1.
        let has_object = code.eq(0.0).to_kind(oracle.kind()).unsqueeze(-1); // [B, N, 1]
        let geometry = oracle.narrow(-1, 3, 4) * &has_object + (&has_object - 1.0); // [B, N, 4]
        let times = oracle.narrow(-1, 1, 2); // [B, N, 2]
        let left = oracle.narrow(-1, 7, 1);
        let (ty, times, geometry) = if self.normalize {
            let scale = Tensor::from_slice(&[1.0 / 24.0, 1.0 / 16.0, 1.0, 1.0])
                .to_kind(oracle.kind())
                .to_device(oracle.device());
            (ty / 8.0, times / self.horizon, geometry * scale)
        } else {
            (ty, times, geometry)
        };
        Tensor::cat(&[ty.unsqueeze(-1), times, geometry, left], -1)
    }

    /// # Shapes
    /// `oracle`: `[B, N, 8]`, `a_hat`: `[B, N, N]`, `mask`: `[B, N]` -> `[B, d]`.
    pub fn forward(&self, oracle: &Tensor, a_hat: &Tensor, mask: &Tensor) -> Tensor {
        masked_mean(&self.gcn.forward(&self.features(oracle), a_hat), mask)
    }
}

/// Mean over the valid rows.
///
/// # Shapes
/// `x`: `[B, N, d]`, `mask`: `[B, N]` -> `[B, d]`.
pub fn masked_mean(x: &Tensor, mask: &Tensor) -> Tensor {
    let m = mask.to_kind(x.kind()).unsqueeze(-1); // [B, N, 1]
    (x * &m).sum_dim_intlist(1, false, None) / m.sum_dim_intlist(1, false, None).clamp_min(1.0)
}
