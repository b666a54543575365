//! [`audit_task`]: the grounding audit of one task (the paper's "TL Graph
//! Grounding in Vision" and its appendix), over both fusion layers and every
//! head of the graph-to-vision attention.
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

use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};
use vtla::camera::{ImageProjection, PandaView, RasterFrame};
use vtla::episode::{Domain, Episode};

use super::intervention::{self, Intervention};
use super::task_set::Task;
use crate::Policy;
use crate::data::{EpisodeTensors, condition_input};
use crate::error::{LearnError, Result};

/// The node-averaged metrics of one attention (one layer and head, or the
/// head average).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HeadMetrics {
    /// Correct-object dominance.
    pub dominance: Option<f64>,
    /// Top-5 hit.
    pub top5: Option<f64>,
    /// ID-swap shift.
    pub swap_shift: Option<f64>,
    /// Localisation error (pixels).
    pub loc_error_px: Option<f64>,
}

/// The metrics of one fusion layer.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LayerMetrics {
    /// Head-averaged attention.
    pub mean: HeadMetrics,
    /// Each head.
    pub heads: Vec<HeadMetrics>,
    /// Q/K retrieval Acc@1.
    pub qk_acc1: Option<f64>,
    /// Q/K retrieval mean reciprocal rank.
    pub qk_mrr: Option<f64>,
}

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

/// Rows of vectors, `[n][d]`.
type Rows = Vec<Vec<f64>>;

/// Per AP node: its index, its object id and its attention per view
/// (`[view][grid * grid]`).
pub type NodeMaps = Vec<(usize, u32, Rows)>;

/// Model outputs on one record, on the CPU.
struct Forward {
    /// `[layers][H][N][L]`.
    attention: Vec<Vec<Vec<Vec<f64>>>>,
    /// `[layers]` of (`[N][d]` queries, `[L][d]` keys).
    qk: Vec<(Rows, Rows)>,
    /// `[N]` object id of each node (-1 none).
    node_object: Vec<i64>,
    /// `[W][L]` token membership.
    tokens: Vec<Vec<bool>>,
}

fn to_3d(t: &Tensor) -> Result<Vec<Vec<Vec<f64>>>> {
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

fn forward(g: &Policy, ep: Episode) -> Result<Forward> {
    let spec = crate::train::cache_spec(&g.config);
    let cache = EpisodeTensors::from_episodes(vec![ep], &spec)?;
    let device = g.vs.device();
    let ego = cache.ego.get(0).reshape([1, -1]);
    let input = condition_input(&cache, &Tensor::from_slice(&[0i64]), &ego, device);
    let _guard = tch::no_grad_guard();
    let cond = g.model.conditioner.forward(&input);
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
    let node_object = Vec::<i64>::try_from(&cache.node_object.get(0))?;
    let tok = cache.object_tokens.get(0);
    let (w, l) = (tok.size()[0] as usize, tok.size()[1] as usize);
    let flat = Vec::<u8>::try_from(&tok.flatten(0, -1))?;
    let tokens = (0..w)
        .map(|i| flat[i * l..(i + 1) * l].iter().map(|&v| v != 0).collect())
        .collect();
    Ok(Forward {
        attention,
        qk,
        node_object,
        tokens,
    })
}

fn mass(row: &[f64], set: &[bool]) -> f64 {
    row.iter()
        .zip(set)
        .filter(|(_, s)| **s)
        .map(|(a, _)| a)
        .sum()
}

fn avg(xs: &[f64]) -> Option<f64> {
    (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
}

fn head_mean(heads: &[Vec<Vec<f64>>]) -> Vec<Vec<f64>> {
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

/// Jensen-Shannon divergence in bits of two distributions (normalised here).
pub fn js_divergence(p: &[f64], q: &[f64]) -> f64 {
    let (sp, sq) = (p.iter().sum::<f64>(), q.iter().sum::<f64>());
    let kl = |a: &[f64], sa: f64, m: &[f64]| -> f64 {
        a.iter()
            .zip(m)
            .filter(|(x, _)| **x > 0.0)
            .map(|(x, y)| (x / sa) * ((x / sa) / y).log2())
            .sum()
    };
    let m: Vec<f64> = p
        .iter()
        .zip(q)
        .map(|(a, b)| 0.5 * (a / sp + b / sq))
        .collect();
    0.5 * kl(p, sp, &m) + 0.5 * kl(q, sq, &m)
}

/// Pixel centres of the tokens of view `v` on a `grid` x `grid` grid of a
/// `w x h` image (view-major token order).
fn token_centre(j: usize, grid: usize, (w, h): (u32, u32)) -> (usize, [f64; 2]) {
    let per = grid * grid;
    let (v, p) = (j / per, j % per);
    let (row, col) = (p / grid, p % grid);
    let u = (col as f64 + 0.5) * w as f64 / grid as f64 - 0.5;
    let y = (row as f64 + 0.5) * h as f64 / grid as f64 - 0.5;
    (v, [u, y])
}

/// Projected centre of object `id` in each view of `ep` (`None` where it is
/// outside the image).
fn object_pixels(ep: &Episode, id: u32) -> Vec<Option<[f64; 2]>> {
    let Some(o) = ep.record.objects.iter().find(|o| o.id == id) else {
        return vec![None; ep.record.views.len()];
    };
    ep.record
        .views
        .iter()
        .map(|v| {
            let uv = match ep.record.domain {
                Domain::Panda => {
                    let view = if v.name == "custom" {
                        PandaView::Custom
                    } else {
                        PandaView::BirdsEye
                    };
                    view.camera(v.width, v.height).ok()?.project(o.centre)
                }
                Domain::Antmaze => RasterFrame::antmaze(v.width, v.height)
                    .ok()?
                    .project(o.centre),
            }?;
            (uv[0] >= -0.5
                && uv[1] >= -0.5
                && uv[0] < v.width as f64 - 0.5
                && uv[1] < v.height as f64 - 0.5)
                .then_some(uv)
        })
        .collect()
}

/// What [`head_metrics`] needs besides the attention: the AP nodes and the
/// object each names, the visible objects, each object's token set (`[W][L]`),
/// the pair the ID swap exchanges, each visible object's projected centre per
/// view, the grid side and the image size of each view.
#[derive(Clone, Copy, Debug)]
pub struct AuditLayout<'a> {
    /// `(node, object)` of every AP node whose object is visible.
    pub ap_nodes: &'a [(usize, u32)],
    /// Visible object ids.
    pub visible: &'a [u32],
    /// Token membership per object id, `[W][L]`.
    pub tokens: &'a [Vec<bool>],
    /// The pair the ID swap exchanges.
    pub swap: Option<(u32, u32)>,
    /// Per visible object, its centre in pixels per view (`None`: not in view).
    pub pixels: &'a [(u32, Vec<Option<[f64; 2]>>)],
    /// Grid side.
    pub grid: usize,
    /// `(width, height)` of each view.
    pub sizes: &'a [(u32, u32)],
}

impl AuditLayout<'_> {
    fn tokens_of(&self, id: u32) -> &[bool] {
        &self.tokens[id as usize]
    }
}

/// Dominance, top-5 hit, ID-swap shift and localisation error (see the module
/// docs) of one attention `att` (`[N][L]`, rows of AP nodes summing to 1) and
/// the same attention on the swapped graph, averaged over the AP nodes.
pub fn head_metrics(
    l: &AuditLayout<'_>,
    att: &[Vec<f64>],
    att_swapped: &[Vec<f64>],
) -> HeadMetrics {
    let (mut dom, mut top, mut shift, mut loc) = (vec![], vec![], vec![], vec![]);
    for &(n, o) in l.ap_nodes {
        let row = &att[n];
        let m_o = mass(row, l.tokens_of(o));
        if l.visible.len() > 1 {
            let best_other = l
                .visible
                .iter()
                .filter(|&&x| x != o)
                .map(|&x| mass(row, l.tokens_of(x)))
                .fold(f64::NEG_INFINITY, f64::max);
            dom.push((m_o > best_other) as u8 as f64);
        }
        let mut order: Vec<usize> = (0..row.len()).collect();
        order.sort_by(|&a, &b| row[b].total_cmp(&row[a]));
        top.push(order.iter().take(5).any(|&j| l.tokens_of(o)[j]) as u8 as f64);
        if let Some((a, b)) = l.swap
            && (o == a || o == b)
            && l.visible.contains(&a)
            && l.visible.contains(&b)
        {
            let y = if o == a { b } else { a };
            let pref = |r: &[f64]| {
                let (mx, my) = (mass(r, l.tokens_of(o)), mass(r, l.tokens_of(y)));
                if mx + my > 0.0 {
                    (mx - my) / (mx + my)
                } else {
                    0.0
                }
            };
            shift.push(pref(row) - pref(&att_swapped[n]));
        }
        if let Some((_, px)) = l.pixels.iter().find(|(id, _)| *id == o) {
            for (v, target) in px.iter().enumerate() {
                let Some(t) = target else { continue };
                let (mut s, mut c) = (0.0, [0.0, 0.0]);
                for (j, a) in row.iter().enumerate() {
                    let (vj, uv) = token_centre(j, l.grid, l.sizes[v]);
                    if vj == v {
                        s += a;
                        c[0] += a * uv[0];
                        c[1] += a * uv[1];
                    }
                }
                if s > 0.0 {
                    loc.push(((c[0] / s - t[0]).powi(2) + (c[1] / s - t[1]).powi(2)).sqrt());
                }
            }
        }
    }
    HeadMetrics {
        dominance: avg(&dom),
        top5: avg(&top),
        swap_shift: avg(&shift),
        loc_error_px: avg(&loc),
    }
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
    )
    .map_err(|e| LearnError::Dataset {
        path: ep.file.clone(),
        reason: e.to_string(),
    })?;
    let f0 = forward(g, ep.clone())?;
    let f1 = forward(g, swapped_ep)?;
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
    let tokens_of = |id: u32| &f0.tokens[id as usize];
    let layout = AuditLayout {
        ap_nodes: &ap_nodes,
        visible: &visible,
        tokens: &f0.tokens,
        swap,
        pixels: &pixels,
        grid,
        sizes: &sizes,
    };
    let metrics =
        |att: &[Vec<f64>], att_swapped: &[Vec<f64>]| head_metrics(&layout, att, att_swapped);
    let mut layers = Vec::new();
    for (l, heads) in f0.attention.iter().enumerate() {
        let heads1 = &f1.attention[l];
        let per_head = heads
            .iter()
            .zip(heads1)
            .map(|(a, b)| metrics(a, b))
            .collect();
        let mean = metrics(&head_mean(heads), &head_mean(heads1));
        let (q, k) = &f0.qk[l];
        let (mut acc, mut rr) = (vec![], vec![]);
        if visible.len() > 1 {
            let keys: Vec<(u32, Vec<f64>)> = visible
                .iter()
                .map(|&id| {
                    let set = tokens_of(id);
                    let n = set.iter().filter(|&&s| s).count().max(1) as f64;
                    let mut kk = vec![0.0; k[0].len()];
                    for (j, row) in k.iter().enumerate() {
                        if set[j] {
                            for (a, b) in kk.iter_mut().zip(row) {
                                *a += b / n;
                            }
                        }
                    }
                    (id, kk)
                })
                .collect();
            for &(n, o) in &ap_nodes {
                let score = |kk: &[f64]| q[n].iter().zip(kk).map(|(a, b)| a * b).sum::<f64>();
                let s_o = keys
                    .iter()
                    .find(|(id, _)| *id == o)
                    .map(|(_, kk)| score(kk));
                if let Some(s_o) = s_o {
                    let rank = 1 + keys
                        .iter()
                        .filter(|(id, kk)| *id != o && score(kk) > s_o)
                        .count();
                    acc.push((rank == 1) as u8 as f64);
                    rr.push(1.0 / rank as f64);
                }
            }
        }
        layers.push(LayerMetrics {
            mean,
            heads: per_head,
            qk_acc1: avg(&acc),
            qk_mrr: avg(&rr),
        });
    }
    let last = f0.attention.len() - 1;
    let final_mean = head_mean(&f0.attention[last]);
    let final_swapped = head_mean(&f1.attention[last]);
    let mut js = Vec::new();
    for (i, &(n1, o1)) in ap_nodes.iter().enumerate() {
        for &(n2, o2) in &ap_nodes[i + 1..] {
            if o1 != o2 {
                js.push(js_divergence(&final_mean[n1], &final_mean[n2]));
            }
        }
    }
    let matrix_of = |att: &[Vec<f64>]| -> Vec<Vec<f64>> {
        ap_nodes
            .iter()
            .map(|&(n, _)| {
                visible
                    .iter()
                    .map(|&id| mass(&att[n], tokens_of(id)))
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
        js_separation: avg(&js),
        swap,
        objects: visible,
        ap_nodes,
    })
}

/// Final-layer head-averaged attention of `ep` reshaped per view,
/// `[AP node][view][grid * grid]`, for heatmaps.
pub fn attention_maps(g: &Policy, ep: &Episode) -> Result<NodeMaps> {
    let f = forward(g, ep.clone())?;
    let grid = g.config.model.grid as usize;
    let last = f.attention.len() - 1;
    let att = head_mean(&f.attention[last]);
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

/// One metric over tasks: mean with its 95% task-bootstrap interval and the
/// two-sided sign-flip p-value against 0 (meaningful for the swap shift and
/// for paired differences).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricSummary {
    /// Metric name.
    pub metric: String,
    /// Tasks with a value.
    pub tasks: usize,
    /// Mean and interval.
    pub value: super::stats::Interval,
    /// Two-sided sign-flip p against a zero mean: for paired differences
    /// (the effect against a baseline) and for the ID-swap shift, whose
    /// no-effect value is 0; NaN (`null`) for absolute metrics whose chance
    /// level is not 0 (dominance, top-5 hit, Q/K retrieval, localisation,
    /// JS separation), which are tested against the baseline only.
    pub p_zero: f64,
}

/// The headline metrics of a task (final layer, head average, unless named).
pub fn headline(t: &TaskGrounding) -> Vec<(String, Option<f64>)> {
    let mut v = Vec::new();
    for (l, layer) in t.layers.iter().enumerate() {
        let m = &layer.mean;
        v.push((format!("layer{l}.dominance"), m.dominance));
        v.push((format!("layer{l}.top5_hit"), m.top5));
        v.push((format!("layer{l}.swap_shift"), m.swap_shift));
        v.push((format!("layer{l}.loc_error_px"), m.loc_error_px));
        v.push((format!("layer{l}.qk_acc1"), layer.qk_acc1));
        v.push((format!("layer{l}.qk_mrr"), layer.qk_mrr));
        for (h, hm) in layer.heads.iter().enumerate() {
            v.push((format!("layer{l}.head{h}.dominance"), hm.dominance));
            v.push((format!("layer{l}.head{h}.top5_hit"), hm.top5));
            v.push((format!("layer{l}.head{h}.swap_shift"), hm.swap_shift));
        }
    }
    v.push(("js_separation".into(), t.js_separation));
    v
}

/// Per metric over `tasks`.
pub fn summarise(tasks: &[TaskGrounding]) -> Vec<MetricSummary> {
    let Some(first) = tasks.first() else {
        return Vec::new();
    };
    let names: Vec<String> = headline(first).into_iter().map(|(n, _)| n).collect();
    let rows: Vec<Vec<(String, Option<f64>)>> = tasks.iter().map(headline).collect();
    names
        .iter()
        .enumerate()
        .filter_map(|(i, name)| {
            let xs: Vec<f64> = rows
                .iter()
                .filter_map(|r| r.get(i).and_then(|x| x.1))
                .collect();
            let value = super::stats::bootstrap(&xs, super::stats::RESAMPLES)?;
            Some(MetricSummary {
                metric: name.clone(),
                tasks: xs.len(),
                value,
                p_zero: if zero_is_chance(name) {
                    super::stats::sign_flip_p(&xs, super::stats::RESAMPLES).unwrap_or(f64::NAN)
                } else {
                    f64::NAN
                },
            })
        })
        .collect()
}

/// Whether 0 is the no-effect value of a metric's absolute value (only the
/// ID-swap shift: 0 when the swap changes nothing).
pub fn zero_is_chance(metric: &str) -> bool {
    metric.contains("swap_shift")
}

/// Task-paired differences `a - b` of every metric (tasks matched by key;
/// only tasks where both have a value).
pub fn paired(a: &[TaskGrounding], b: &[TaskGrounding]) -> Vec<MetricSummary> {
    let Some(first) = a.first() else {
        return Vec::new();
    };
    let names: Vec<String> = headline(first).into_iter().map(|(n, _)| n).collect();
    names
        .iter()
        .enumerate()
        .filter_map(|(i, name)| {
            let d: Vec<f64> = a
                .iter()
                .filter_map(|ta| {
                    let tb = b.iter().find(|tb| tb.task.key == ta.task.key)?;
                    let x = headline(ta).get(i)?.1?;
                    let y = headline(tb).get(i)?.1?;
                    Some(x - y)
                })
                .collect();
            let value = super::stats::bootstrap(&d, super::stats::RESAMPLES)?;
            Some(MetricSummary {
                metric: name.clone(),
                tasks: d.len(),
                value,
                p_zero: super::stats::sign_flip_p(&d, super::stats::RESAMPLES).unwrap_or(f64::NAN),
            })
        })
        .collect()
}
