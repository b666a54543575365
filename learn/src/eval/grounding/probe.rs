//! The model probe: one episode through the conditioner ([`Probe::run`]),
//! its graph-to-vision attention per layer and head, the projected queries
//! and keys, and the episode's AP nodes and token sets, on the CPU.

use tch::{Kind, Tensor};
use vtla::episode::Episode;

use crate::Policy;
use crate::error::{LearnError, Result};

/// Rows of vectors, `[n][d]`.
pub(super) type Rows = Vec<Vec<f64>>;

/// Per AP node: its index, its object id and its attention per view
/// (`[view][grid * grid]`).
pub type NodeMaps = Vec<(usize, u32, Rows)>;

/// Model outputs on one record, on the CPU.
pub(super) struct Probe {
    /// `[layers][H][N][L]`.
    pub attention: Vec<Vec<Rows>>,
    /// `[layers]` of (`[N][d]` queries, `[L][d]` keys).
    pub qk: Vec<(Rows, Rows)>,
    /// `[N]` object id of each node (-1 none).
    pub node_object: Vec<i64>,
    /// `[W][L]` token membership.
    pub tokens: Vec<Vec<bool>>,
}

/// A `[a, b, c]` tensor as nested vectors of `f64`.
fn to_3d(t: &Tensor) -> Result<Vec<Rows>> {
    let t = t.to_kind(Kind::Double).to_device(tch::Device::Cpu);
    let s = t.size();
    let flat = Vec::<f64>::try_from(&t.flatten(0, -1))?;
    let (a, b, c) = (s[0] as usize, s[1] as usize, s[2] as usize);
    Ok((0..a)
        .map(|i| {
            (0..b)
                .map(|j| flat[(i * b + j) * c..][..c].to_vec())
                .collect()
        })
        .collect())
}

impl Probe {
    /// Runs the conditioner of `g` on `ep` (the model input of
    /// [`Policy::episode_input`]); refuses a model without graph-to-vision
    /// attention (the oracle).
    pub fn run(g: &Policy, ep: Episode) -> Result<Probe> {
        let one = g.episode_input(ep)?;
        let _guard = tch::no_grad_guard();
        let cond = g.model.conditioner.forward(&one.input);
        if cond.attention.is_empty() {
            return Err(LearnError::Run {
                path: "<model>".into(),
                reason: format!(
                    "the {} model has no graph-to-vision attention to audit",
                    g.config.model.kind.name()
                ),
            });
        }
        let attention = cond
            .attention
            .iter()
            .map(|a| to_3d(&a.get(0)))
            .collect::<Result<_>>()?;
        let qk = cond
            .projections
            .iter()
            .map(|(q, k)| {
                let q = to_3d(q)?.swap_remove(0);
                let k = to_3d(k)?.swap_remove(0);
                Ok((q, k))
            })
            .collect::<Result<_>>()?;
        let cache = &one.tensors;
        let node_object = Vec::<i64>::try_from(&cache.node_object.get(0))?;
        let tok = cache.object_tokens.get(0);
        let (w, l) = (tok.size()[0] as usize, tok.size()[1] as usize);
        let flat = Vec::<u8>::try_from(&tok.flatten(0, -1))?;
        let tokens = (0..w)
            .map(|i| flat[i * l..(i + 1) * l].iter().map(|&v| v != 0).collect())
            .collect();
        Ok(Probe {
            attention,
            qk,
            node_object,
            tokens,
        })
    }

    /// The head average of the last layer's attention, `[N][L]`.
    pub fn final_mean(&self) -> Rows {
        head_mean(&self.attention[self.attention.len() - 1])
    }
}

/// The mean over heads of `[H][N][L]` attention.
pub(super) fn head_mean(heads: &[Rows]) -> Rows {
    let h = heads.len() as f64;
    let mut out = heads[0].clone();
    for other in &heads[1..] {
        for (r, o) in out.iter_mut().zip(other) {
            for (a, b) in r.iter_mut().zip(o) {
                *a += b;
            }
        }
    }
    for r in &mut out {
        for a in r.iter_mut() {
            *a /= h;
        }
    }
    out
}

/// Final-layer head-averaged attention of `ep` reshaped per view,
/// `[AP node][view][grid * grid]`, for heatmaps.
pub fn attention_maps(g: &Policy, ep: &Episode) -> Result<NodeMaps> {
    let f = Probe::run(g, ep.clone())?;
    let grid = g.config.model.grid as usize;
    let att = f.final_mean();
    Ok(f.node_object
        .iter()
        .enumerate()
        .filter(|(_, o)| **o >= 0)
        .map(|(n, &o)| {
            let per_view = att[n].chunks(grid * grid).map(<[f64]>::to_vec).collect();
            (n, o as u32, per_view)
        })
        .collect())
}
