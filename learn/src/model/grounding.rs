//! The predicate-to-object grounding loss and the object-region hit@k.
//!
//! For each object-referenced AP node `i` with a non-empty token set `R_k(i)`
//! (the episodes' `tokens[].view_major` for the model's grid), the
//! head-averaged final-layer graph-to-vision attention mass on `R_k(i)` is
//! `m_i = sum_{j in R} mean_h A[h, i, j]`, and the loss of a sample is
//! `-(1/|Q|) sum_i log(max(m_i, 1e-8))` (0 when `Q` is empty). A batch's loss
//! is the mean over its samples.

use tch::{Kind, Tensor};

/// Lower bound of the target mass inside the log.
pub const EPS: f64 = 1e-8;

/// The grounding loss of a batch.
///
/// # Shapes
/// `attention`: `[B, heads, N, L]`, `targets`: `[B, N, L]` (1 on the token
/// indices of the node's object, 0 elsewhere and on nodes without an
/// object) -> scalar.
pub fn grounding_loss(attention: &Tensor, targets: &Tensor) -> Tensor {
    let a = attention.mean_dim(1, false, None); // [B, N, L]
    let t = targets.to_kind(attention.kind());
    let mass = (a * &t).sum_dim_intlist(-1, false, None); // [B, N]
    let q = t
        .sum_dim_intlist(-1, false, None)
        .gt(0.0)
        .to_kind(attention.kind()); // [B, N]
    let nll = -mass.clamp_min(EPS).log() * &q; // [B, N]
    let per_sample =
        nll.sum_dim_intlist(-1, false, None) / q.sum_dim_intlist(-1, false, None).clamp_min(1.0); // [B]
    per_sample.mean(None)
}

/// Fraction of object-referenced AP nodes whose `k` most-attended visual
/// tokens (head-averaged) include one of the object's tokens; `None` when the
/// batch has no such node.
///
/// # Shapes
/// `attention`: `[B, heads, N, L]`, `targets`: `[B, N, L]`.
pub fn hit_at_k(attention: &Tensor, targets: &Tensor, k: i64) -> Option<(f64, i64)> {
    let a = attention.mean_dim(1, false, None); // [B, N, L]
    let t = targets.to_kind(attention.kind());
    let q = t.sum_dim_intlist(-1, false, None).gt(0.0); // [B, N]
    let count = q.sum(Kind::Int64).int64_value(&[]);
    if count == 0 {
        return None;
    }
    let k = k.min(a.size()[2]);
    let (_, top) = a.topk(k, -1, true, false); // [B, N, k]
    let hit = t
        .gather(-1, &top, false)
        .amax([-1].as_slice(), false)
        .gt(0.5); // [B, N]
    let hits = hit.logical_and(&q).sum(Kind::Int64).int64_value(&[]);
    Some((hits as f64 / count as f64, count))
}
