//! The grounding metrics of one task (see `super`'s docs for their
//! definitions), each a named function of one AP node's attention row:
//! [`dominance`], [`top5_hit`], [`swap_shift`], [`localisation_errors`];
//! their node averages per attention ([`head_metrics`]); the Q/K retrieval
//! of a layer ([`qk_retrieval`]); the JS separation ([`js_separation`]); and
//! the camera geometry they need (object centres in pixels, token centres).

use serde::{Deserialize, Serialize};
use vtla::camera::{ImageProjection, PandaView, RasterFrame};
use vtla::episode::{Domain, Episode};

use super::probe::Rows;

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
    /// The token set of object `id`.
    pub(super) fn tokens_of(&self, id: u32) -> &[bool] {
        &self.tokens[id as usize]
    }

    /// The attention mass of `row` on object `id`'s tokens.
    fn mass_of(&self, row: &[f64], id: u32) -> f64 {
        mass(row, self.tokens_of(id))
    }
}

/// The attention mass of `row` on the tokens of `set`.
pub(super) fn mass(row: &[f64], set: &[bool]) -> f64 {
    row.iter()
        .zip(set)
        .filter(|(_, s)| **s)
        .map(|(a, _)| a)
        .sum()
}

/// The mean of `xs` (`None` when empty).
pub(super) fn avg(xs: &[f64]) -> Option<f64> {
    (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
}

/// Correct-object dominance of a node naming `o`: 1 when its mass on `o`
/// exceeds every other visible object's, 0 otherwise; `None` with fewer than
/// two visible objects.
pub fn dominance(l: &AuditLayout<'_>, row: &[f64], o: u32) -> Option<f64> {
    if l.visible.len() <= 1 {
        return None;
    }
    let m_o = l.mass_of(row, o);
    let best_other = l
        .visible
        .iter()
        .filter(|&&x| x != o)
        .map(|&x| l.mass_of(row, x))
        .fold(f64::NEG_INFINITY, f64::max);
    Some((m_o > best_other) as u8 as f64)
}

/// Top-5 hit of a node naming `o`: 1 when one of the 5 most-attended tokens
/// is in `o`'s token set.
pub fn top5_hit(l: &AuditLayout<'_>, row: &[f64], o: u32) -> f64 {
    let mut order: Vec<usize> = (0..row.len()).collect();
    order.sort_by(|&a, &b| row[b].total_cmp(&row[a]));
    order.iter().take(5).any(|&j| l.tokens_of(o)[j]) as u8 as f64
}

/// ID-swap shift of a node naming `o`, one of the swapped pair `(X, Y)`
/// (both visible): `p(row) - p(row_swapped)` with the preference
/// `p = (m_X - m_Y) / (m_X + m_Y)`; `None` for other nodes.
pub fn swap_shift(l: &AuditLayout<'_>, row: &[f64], row_swapped: &[f64], o: u32) -> Option<f64> {
    let (a, b) = l.swap?;
    if !((o == a || o == b) && l.visible.contains(&a) && l.visible.contains(&b)) {
        return None;
    }
    let y = if o == a { b } else { a };
    let pref = |r: &[f64]| {
        let (mx, my) = (l.mass_of(r, o), l.mass_of(r, y));
        if mx + my > 0.0 {
            (mx - my) / (mx + my)
        } else {
            0.0
        }
    };
    Some(pref(row) - pref(row_swapped))
}

/// Localisation errors of a node naming `o`: per view where `o` is visible
/// (and the view has attention), the pixel distance between the
/// attention-weighted centroid of the view's token centres and `o`'s
/// projected centre.
pub fn localisation_errors(l: &AuditLayout<'_>, row: &[f64], o: u32) -> Vec<f64> {
    let mut out = Vec::new();
    let Some((_, px)) = l.pixels.iter().find(|(id, _)| *id == o) else {
        return out;
    };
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
            out.push(((c[0] / s - t[0]).powi(2) + (c[1] / s - t[1]).powi(2)).sqrt());
        }
    }
    out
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
        dom.extend(dominance(l, row, o));
        top.push(top5_hit(l, row, o));
        shift.extend(swap_shift(l, row, &att_swapped[n], o));
        loc.extend(localisation_errors(l, row, o));
    }
    HeadMetrics {
        dominance: avg(&dom),
        top5: avg(&top),
        swap_shift: avg(&shift),
        loc_error_px: avg(&loc),
    }
}

/// Q/K retrieval of one layer: each AP node's projected query `q` (`[N][d]`)
/// against each visible object's mean projected key over its tokens (`k`,
/// `[L][d]`), scored `q . k`; (Acc@1, mean reciprocal rank) of the named
/// object over the nodes; `None` with fewer than two visible objects.
pub fn qk_retrieval(l: &AuditLayout<'_>, q: &Rows, k: &Rows) -> (Option<f64>, Option<f64>) {
    let (mut acc, mut rr) = (vec![], vec![]);
    if l.visible.len() > 1 {
        let keys: Vec<(u32, Vec<f64>)> = l
            .visible
            .iter()
            .map(|&id| {
                let set = l.tokens_of(id);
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
        for &(n, o) in l.ap_nodes {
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
    (avg(&acc), avg(&rr))
}

/// Cross-object JS separation: the mean Jensen-Shannon divergence between
/// the attention rows (`att`, head-averaged final layer) of AP nodes naming
/// different objects (`None` without such a pair).
pub fn js_separation(ap_nodes: &[(usize, u32)], att: &Rows) -> Option<f64> {
    let mut js = Vec::new();
    for (i, &(n1, o1)) in ap_nodes.iter().enumerate() {
        for &(n2, o2) in &ap_nodes[i + 1..] {
            if o1 != o2 {
                js.push(js_divergence(&att[n1], &att[n2]));
            }
        }
    }
    avg(&js)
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

/// View and pixel centre of token `j` (view-major order) on a `grid` x
/// `grid` grid of a `w x h` image.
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
pub(super) fn object_pixels(ep: &Episode, id: u32) -> Vec<Option<[f64; 2]>> {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Two objects on four tokens of one 2 x 2 view: object 0 on tokens
    /// 0 and 1, object 1 on tokens 2 and 3, swapped pair (0, 1).
    fn layout<'a>(
        tokens: &'a [Vec<bool>],
        ap: &'a [(usize, u32)],
        pixels: &'a [(u32, Vec<Option<[f64; 2]>>)],
    ) -> AuditLayout<'a> {
        AuditLayout {
            ap_nodes: ap,
            visible: &[0, 1],
            tokens,
            swap: Some((0, 1)),
            pixels,
            grid: 2,
            sizes: &[(4, 4)],
        }
    }

    #[test]
    fn node_metrics_of_a_hand_made_attention() {
        let tokens = vec![
            vec![true, true, false, false],
            vec![false, false, true, true],
        ];
        let ap = [(0usize, 0u32)];
        // Object 0's centre at the centre of token 0 (pixel (0.5, 0.5)).
        let pixels = vec![(0u32, vec![Some([0.5, 0.5])])];
        let l = layout(&tokens, &ap, &pixels);
        let row = [0.7, 0.1, 0.1, 0.1];
        let swapped = [0.1, 0.1, 0.7, 0.1];
        assert_eq!(dominance(&l, &row, 0), Some(1.0));
        assert_eq!(dominance(&l, &swapped, 0), Some(0.0));
        assert_eq!(top5_hit(&l, &row, 0), 1.0);
        // p(row) = (0.8 - 0.2) / 1 = 0.6, p(swapped) = (0.2 - 0.8) = -0.6.
        let s = swap_shift(&l, &row, &swapped, 0).unwrap();
        assert!((s - 1.2).abs() < 1e-12, "{s}");
        // All attention on token 0: no localisation error.
        let e = localisation_errors(&l, &[1.0, 0.0, 0.0, 0.0], 0);
        assert_eq!(e.len(), 1);
        assert!(e[0].abs() < 1e-12);
        let h = head_metrics(&l, &[row.to_vec()], &[swapped.to_vec()]);
        assert_eq!(h.dominance, Some(1.0));
        assert_eq!(h.top5, Some(1.0));
        // Identical distributions have JS 0; disjoint ones 1 bit.
        assert!(js_divergence(&row, &row).abs() < 1e-12);
        assert!((js_divergence(&[1.0, 0.0], &[0.0, 1.0]) - 1.0).abs() < 1e-12);
    }
}
