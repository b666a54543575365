//! [`Fusion`]: bidirectional graph-vision cross-attention (the paper's
//! section "Graph-Vision Cross-Attention").
//!
//! Each of the `layers` (2) layers does
//! `X <- LN(X + MHA(X, Z, Z))` then `Z <- LN(Z + MHA(Z, X, X))` with
//! [`MultiHeadAttention`] of `heads` (4) heads; padded graph nodes are masked
//! as keys. [`Fusion::forward`] returns the fused tokens and every layer's
//! graph-to-vision attention `A^{g<-v}` (per head), of which the last feeds
//! the grounding loss.

use tch::Tensor;
use tch::nn::{self, Module};

/// Multi-head attention that also returns its attention probabilities.
#[derive(Debug)]
pub struct MultiHeadAttention {
    q: nn::Linear,
    k: nn::Linear,
    v: nn::Linear,
    o: nn::Linear,
    heads: i64,
}

impl MultiHeadAttention {
    /// `d` wide (`d % heads == 0`).
    pub fn new(p: nn::Path, d: i64, heads: i64) -> MultiHeadAttention {
        let c = Default::default();
        MultiHeadAttention {
            q: nn::linear(&p / "q", d, d, c),
            k: nn::linear(&p / "k", d, d, c),
            v: nn::linear(&p / "v", d, d, c),
            o: nn::linear(&p / "o", d, d, c),
            heads,
        }
    }

    /// # Shapes
    /// `query`: `[B, Nq, d]`, `kv`: `[B, Nk, d]`, `key_mask`: `[B, Nk]` (1 =
    /// attend) or `None` -> (`[B, Nq, d]`, attention `[B, heads, Nq, Nk]`).
    pub fn forward(
        &self,
        query: &Tensor,
        kv: &Tensor,
        key_mask: Option<&Tensor>,
    ) -> (Tensor, Tensor) {
        let (out, attn, _) = self.forward_projected(query, kv, key_mask);
        (out, attn)
    }

    /// [`Self::forward`] that also returns the projected queries and keys
    /// (`[B, Nq, d]`, `[B, Nk, d]`, heads concatenated), which the grounding
    /// audit compares.
    pub fn forward_projected(
        &self,
        query: &Tensor,
        kv: &Tensor,
        key_mask: Option<&Tensor>,
    ) -> (Tensor, Tensor, (Tensor, Tensor)) {
        let s = query.size();
        let (b, nq, d) = (s[0], s[1], s[2]);
        let nk = kv.size()[1];
        let dh = d / self.heads;
        let split = |t: &Tensor, n: i64| t.reshape([b, n, self.heads, dh]).transpose(1, 2); // [B, H, n, dh]
        let (qp, kp) = (self.q.forward(query), self.k.forward(kv));
        let q = split(&qp, nq);
        let k = split(&kp, nk);
        let v = split(&self.v.forward(kv), nk);
        let mut scores = q.matmul(&k.transpose(-1, -2)) / (dh as f64).sqrt(); // [B, H, Nq, Nk]
        if let Some(m) = key_mask {
            let blocked = m.le(0.5).view([b, 1, 1, nk]);
            scores = scores.masked_fill(&blocked, f64::NEG_INFINITY);
        }
        let attn = scores.softmax(-1, None); // [B, H, Nq, Nk]
        let out = attn.matmul(&v).transpose(1, 2).reshape([b, nq, d]); // [B, Nq, d]
        (self.o.forward(&out), attn, (qp, kp))
    }
}

/// One bidirectional layer.
#[derive(Debug)]
struct FusionLayer {
    g_from_v: MultiHeadAttention,
    v_from_g: MultiHeadAttention,
    ln_x: nn::LayerNorm,
    ln_z: nn::LayerNorm,
}

/// Output of [`Fusion::forward`].
#[derive(Debug)]
pub struct Fused {
    /// Graph tokens `[B, N, d]`.
    pub x: Tensor,
    /// Visual tokens `[B, L, d]`.
    pub z: Tensor,
    /// Graph-to-vision attention of every layer, `[B, heads, N, L]` each.
    pub attention: Vec<Tensor>,
    /// Per layer, the graph-to-vision attention's projected graph queries
    /// `[B, N, d]` and visual keys `[B, L, d]`.
    pub projections: Vec<(Tensor, Tensor)>,
}

/// The fusion stack.
#[derive(Debug)]
pub struct Fusion {
    layers: Vec<FusionLayer>,
}

impl Fusion {
    /// `layers` bidirectional layers of `heads` heads, `d` wide.
    pub fn new(p: nn::Path, d: i64, heads: i64, layers: usize) -> Fusion {
        Fusion {
            layers: (0..layers)
                .map(|i| {
                    let q = &p / i;
                    FusionLayer {
                        g_from_v: MultiHeadAttention::new(&q / "g_from_v", d, heads),
                        v_from_g: MultiHeadAttention::new(&q / "v_from_g", d, heads),
                        ln_x: nn::layer_norm(&q / "ln_x", vec![d], Default::default()),
                        ln_z: nn::layer_norm(&q / "ln_z", vec![d], Default::default()),
                    }
                })
                .collect(),
        }
    }

    /// # Shapes
    /// `x`: `[B, N, d]`, `z`: `[B, L, d]`, `node_mask`: `[B, N]`.
    pub fn forward(&self, x: &Tensor, z: &Tensor, node_mask: &Tensor) -> Fused {
        let (mut x, mut z) = (x.shallow_clone(), z.shallow_clone());
        let mut attention = Vec::with_capacity(self.layers.len());
        let mut projections = Vec::with_capacity(self.layers.len());
        for l in &self.layers {
            let (dx, a, qk) = l.g_from_v.forward_projected(&x, &z, None);
            projections.push(qk);
            x = l.ln_x.forward(&(&x + dx)); // [B, N, d]
            let (dz, _) = l.v_from_g.forward(&z, &x, Some(node_mask));
            z = l.ln_z.forward(&(&z + dz)); // [B, L, d]
            attention.push(a);
        }
        Fused {
            x,
            z,
            attention,
            projections,
        }
    }
}
