//! Cross-task statistics of the grounding audit: each task's headline
//! metrics by name ([`headline`]), their means with task-bootstrap intervals
//! ([`summarise`]) and task-paired differences ([`paired`]), values matched
//! across tasks by metric name.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::TaskGrounding;
use crate::eval::stats;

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
    pub value: stats::Interval,
    /// Two-sided sign-flip p against a zero mean: for paired differences
    /// (the effect against a baseline) and for the ID-swap shift, whose
    /// no-effect value is 0; NaN (`null`) for absolute metrics whose chance
    /// level is not 0 (dominance, top-5 hit, Q/K retrieval, localisation,
    /// JS separation), which are tested against the baseline only.
    pub p_zero: f64,
}

/// The headline metrics of a task (final layer, head average, unless named),
/// in report order.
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

/// A task's headline values by metric name (metrics without a value left
/// out).
fn by_name(t: &TaskGrounding) -> BTreeMap<String, f64> {
    headline(t)
        .into_iter()
        .filter_map(|(n, x)| Some((n, x?)))
        .collect()
}

/// The metric names of a report: the first task's, in [`headline`] order.
fn names(tasks: &[TaskGrounding]) -> Vec<String> {
    tasks
        .first()
        .map(|t| headline(t).into_iter().map(|(n, _)| n).collect())
        .unwrap_or_default()
}

/// Per metric over `tasks`.
pub fn summarise(tasks: &[TaskGrounding]) -> Vec<MetricSummary> {
    let rows: Vec<BTreeMap<String, f64>> = tasks.iter().map(by_name).collect();
    names(tasks)
        .into_iter()
        .filter_map(|name| {
            let xs: Vec<f64> = rows.iter().filter_map(|r| r.get(&name).copied()).collect();
            let value = stats::bootstrap(&xs, stats::RESAMPLES)?;
            let p_zero = if zero_is_chance(&name) {
                stats::sign_flip_p(&xs, stats::RESAMPLES).unwrap_or(f64::NAN)
            } else {
                f64::NAN
            };
            Some(MetricSummary {
                tasks: xs.len(),
                metric: name,
                value,
                p_zero,
            })
        })
        .collect()
}

/// Whether 0 is the no-effect value of a metric's absolute value (only the
/// ID-swap shift: 0 when the swap changes nothing).
pub fn zero_is_chance(metric: &str) -> bool {
    metric.contains("swap_shift")
}

/// Task-paired differences `a - b` of every metric (tasks matched by key,
/// metrics by name; only tasks where both have a value).
pub fn paired(a: &[TaskGrounding], b: &[TaskGrounding]) -> Vec<MetricSummary> {
    let pairs: Vec<(BTreeMap<String, f64>, BTreeMap<String, f64>)> = a
        .iter()
        .filter_map(|ta| {
            let tb = b.iter().find(|tb| tb.task.key == ta.task.key)?;
            Some((by_name(ta), by_name(tb)))
        })
        .collect();
    names(a)
        .into_iter()
        .filter_map(|name| {
            let d: Vec<f64> = pairs
                .iter()
                .filter_map(|(x, y)| Some(x.get(&name)? - y.get(&name)?))
                .collect();
            let value = stats::bootstrap(&d, stats::RESAMPLES)?;
            Some(MetricSummary {
                tasks: d.len(),
                metric: name,
                value,
                p_zero: stats::sign_flip_p(&d, stats::RESAMPLES).unwrap_or(f64::NAN),
            })
        })
        .collect()
}
