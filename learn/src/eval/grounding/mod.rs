//! [`audit_task`]: the grounding audit of one task (the paper's "TL Graph
//! Grounding in Vision" and its appendix), over both fusion layers and every
//! head of the graph-to-vision attention, into a [`TaskGrounding`].
//!
//! Files: `probe.rs` (the model probe: one episode through the conditioner,
//! attention, queries and keys on the CPU; [`attention_maps`]), `metrics.rs`
//! (the metrics below as named functions, [`HeadMetrics`], [`LayerMetrics`],
//! [`AuditLayout`]), `summary.rs` (cross-task statistics by metric name,
//! [`MetricSummary`], [`summarise`], [`paired`]).
//!
//! For each object-referenced predicate (AP) node `n` naming object `o`, with
//! `R_o` the object's view-major token set on the model's grid and `m_x` the
//! attention mass of `n` on `R_x` (a row of `A^{g<-v}`, which sums to 1):
//! - **dominance**: 1 when `m_o` exceeds every other visible object's mass;
//! - **top-5 hit**: 1 when one of the 5 most-attended tokens is in `R_o`;
//! - **ID-swap shift**: with `(A, B)` the pair [`super::intervention::swap_pair`]
//!   exchanges, for a node naming `X` in `{A, B}` (`Y` the other),
//!   preference `p = (m_X - m_Y) / (m_X + m_Y)` in `[-1, 1]`; shift =
//!   `p(original graph) - p(swapped graph)`, in `[-2, 2]`: 2 when attention
//!   follows the identity completely, 0 when the swap changes nothing;
//! - **Q/K retrieval**: the node's projected query against each visible
//!   object's mean projected key (`q . k`); Acc@1 and reciprocal rank of `o`;
//! - **localisation error**: per view where `o` is visible, the distance in
//!   pixels (the episode's image size) between the attention-weighted
//!   centroid of the view's token centres and `o`'s projected centre;
//! - **JS separation** (per task): mean Jensen-Shannon divergence (bits, in
//!   `[0, 1]`) between the head-averaged final-layer attention rows of AP
//!   nodes naming different objects.
//!
//! A task's value of a metric is the mean over its AP nodes; tasks without an
//! applicable node (e.g. one visible object) have none.

mod metrics;
mod probe;
mod summary;

use serde::{Deserialize, Serialize};
use vtla::episode::Episode;

use super::intervention::{self, Intervention};
use super::task_set::Task;
use crate::Policy;
use crate::error::Result;
pub use metrics::{
    AuditLayout, HeadMetrics, LayerMetrics, dominance, head_metrics, js_divergence, js_separation,
    localisation_errors, qk_retrieval, swap_shift, top5_hit,
};
use metrics::{mass, object_pixels};
pub use probe::{NodeMaps, attention_maps};
use probe::{Probe, head_mean};
pub use summary::{MetricSummary, headline, paired, summarise, zero_is_chance};

/// The audit of one task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskGrounding {
    /// The task.
    pub task: Task,
    /// AP nodes whose object is visible.
    pub nodes: usize,
    /// Per fusion layer (the last is the one the grounding loss trains).
    pub layers: Vec<LayerMetrics>,
    /// Cross-object JS separation of the final layer (head average).
    pub js_separation: Option<f64>,
    /// The pair the swap exchanged.
    pub swap: Option<(u32, u32)>,
    /// AP-to-object attention mass, final layer, head average, rows = AP
    /// nodes, columns = `objects` (original graph).
    pub matrix: Vec<Vec<f64>>,
    /// The same after the swap.
    pub matrix_swapped: Vec<Vec<f64>>,
    /// Visible object ids (matrix columns).
    pub objects: Vec<u32>,
    /// AP node indices (matrix rows) and the object each names.
    pub ap_nodes: Vec<(usize, u32)>,
}

/// Audits one task with the model of `g`.
pub fn audit_task(g: &Policy, ep: &Episode, task: &Task) -> Result<TaskGrounding> {
    let grid = g.config.model.grid as usize;
    let sizes: Vec<(u32, u32)> = ep
        .record
        .views
        .iter()
        .map(|v| (v.width, v.height))
        .collect();
    let swap = intervention::swap_pair(ep);
    let mut swapped_ep = ep.clone();
    intervention::apply(
        Intervention::IdSwap,
        &mut swapped_ep,
        0,
        g.config.data.palette,
        None,
    )?;
    let f0 = Probe::run(g, ep.clone())?;
    let f1 = Probe::run(g, swapped_ep)?;
    let visible: Vec<u32> = (0..f0.tokens.len())
        .filter(|&k| f0.tokens[k].iter().any(|&t| t))
        .map(|k| k as u32)
        .filter(|id| ep.record.objects.iter().any(|o| o.id == *id))
        .collect();
    let ap_nodes: Vec<(usize, u32)> = f0
        .node_object
        .iter()
        .enumerate()
        .filter(|(_, o)| **o >= 0 && visible.contains(&(**o as u32)))
        .map(|(n, o)| (n, *o as u32))
        .collect();
    let pixels: Vec<(u32, Vec<Option<[f64; 2]>>)> = visible
        .iter()
        .map(|&id| (id, object_pixels(ep, id)))
        .collect();
    let layout = AuditLayout {
        ap_nodes: &ap_nodes,
        visible: &visible,
        tokens: &f0.tokens,
        swap,
        pixels: &pixels,
        grid,
        sizes: &sizes,
    };
    let layers = f0
        .attention
        .iter()
        .zip(&f1.attention)
        .zip(&f0.qk)
        .map(|((heads, heads1), (q, k))| {
            let (qk_acc1, qk_mrr) = qk_retrieval(&layout, q, k);
            LayerMetrics {
                mean: head_metrics(&layout, &head_mean(heads), &head_mean(heads1)),
                heads: heads
                    .iter()
                    .zip(heads1)
                    .map(|(a, b)| head_metrics(&layout, a, b))
                    .collect(),
                qk_acc1,
                qk_mrr,
            }
        })
        .collect();
    let final_mean = f0.final_mean();
    let final_swapped = f1.final_mean();
    let js = js_separation(&ap_nodes, &final_mean);
    let matrix_of = |att: &[Vec<f64>]| -> Vec<Vec<f64>> {
        ap_nodes
            .iter()
            .map(|&(n, _)| {
                visible
                    .iter()
                    .map(|&id| mass(&att[n], layout.tokens_of(id)))
                    .collect()
            })
            .collect()
    };
    Ok(TaskGrounding {
        task: task.clone(),
        nodes: ap_nodes.len(),
        matrix: matrix_of(&final_mean),
        matrix_swapped: matrix_of(&final_swapped),
        layers,
        js_separation: js,
        swap,
        objects: visible,
        ap_nodes,
    })
}
