//! [`compare`]: the paired effect of two evaluations per budget (docs/reference.md
//! section 6): average the seeds within each task, take the per-task
//! difference A - B, bootstrap the tasks 20,000 times for a 95% interval, and
//! give the two-sided sign-flip p-value beside it. The two evaluations must
//! cover exactly the same task keys; any mismatch aborts.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::stats::{Interval, RESAMPLES, bootstrap, sign_flip_p};
use super::store::{TaskResult, read_results, read_spec};
use super::task_set::TaskKey;
use crate::error::Result;

/// The paired effect at one budget, in percentage points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairedEffect {
    /// Budget.
    pub k: usize,
    /// Mean success of A (%).
    pub a: f64,
    /// Mean success of B (%).
    pub b: f64,
    /// A - B with its 95% task-bootstrap interval (pp).
    pub diff: Interval,
    /// Two-sided sign-flip p-value of A - B.
    pub p: f64,
}

/// A comparison of two evaluation directories.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Comparison {
    /// Label of A (model and intervention).
    pub a: String,
    /// Label of B.
    pub b: String,
    /// Paired tasks.
    pub tasks: usize,
    /// One effect per common budget.
    pub effects: Vec<PairedEffect>,
    /// Whether the effects are on the strict verdict's success.
    #[serde(default)]
    pub strict: bool,
}

/// Why two evaluations cannot be paired.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// The task keys differ.
    #[error(
        "task keys differ: {only_a} only in {a}, {only_b} only in {b} (first: {first}); paired effects need the same tasks"
    )]
    KeyMismatch {
        /// Directory A.
        a: String,
        /// Directory B.
        b: String,
        /// Keys only in A.
        only_a: usize,
        /// Keys only in B.
        only_b: usize,
        /// One differing key.
        first: String,
    },
    /// No budget in common.
    #[error("no candidate budget in common ({a:?} vs {b:?})")]
    NoCommonK {
        /// Budgets of A.
        a: Vec<usize>,
        /// Budgets of B.
        b: Vec<usize>,
    },
    /// `--strict` asked of an evaluation without the strict verdict.
    #[error("{0} has no strict verdict (run `vtla-eval success --strict`)")]
    NoStrict(String),
    /// An evaluation has no results.
    #[error("{0} has no finished task (run `vtla-eval success` first)")]
    Empty(String),
}

/// Per task key: the seed-averaged success (0..1) at each budget index
/// (the strict verdict's with `strict`; a result without it counts as a
/// failure).
fn per_task(
    results: &[TaskResult],
    ks: &[usize],
    all_ks: &[usize],
    strict: bool,
) -> BTreeMap<TaskKey, Vec<f64>> {
    let idx: Vec<usize> = ks
        .iter()
        .filter_map(|k| all_ks.iter().position(|x| x == k))
        .collect();
    let mut acc: BTreeMap<TaskKey, (Vec<f64>, usize)> = BTreeMap::new();
    for r in results {
        let e = acc
            .entry(r.key.clone())
            .or_insert_with(|| (vec![0.0; idx.len()], 0));
        for (j, &i) in idx.iter().enumerate() {
            let hit = if strict {
                r.strict_success.as_ref().and_then(|v| v.get(i).copied())
            } else {
                r.success.get(i).copied()
            };
            e.0[j] += hit.unwrap_or(false) as u8 as f64;
        }
        e.1 += 1;
    }
    acc.into_iter()
        .map(|(k, (v, n))| (k, v.into_iter().map(|x| x / n as f64).collect()))
        .collect()
}

/// Per budget, `100 * successes / results` (the strict verdict's with
/// `strict`): the mean of the seed-averaged task rates when every task has
/// the same seeds, computed from counts so that it prints as the summary's
/// mean over seeds does (9.375, not 9.3749999...).
fn pooled_percent(
    results: &[TaskResult],
    ks: &[usize],
    all_ks: &[usize],
    strict: bool,
) -> Vec<f64> {
    ks.iter()
        .map(|k| {
            let i = all_ks.iter().position(|x| x == k);
            let hits = results
                .iter()
                .filter(|r| {
                    i.and_then(|i| {
                        if strict {
                            r.strict_success.as_ref().and_then(|v| v.get(i).copied())
                        } else {
                            r.success.get(i).copied()
                        }
                    })
                    .unwrap_or(false)
                })
                .count();
            100.0 * hits as f64 / results.len().max(1) as f64
        })
        .collect()
}

/// Paired effects of A - B from their results and budgets, on formula
/// success or (`strict`) on the strict verdict's.
pub fn paired(
    (la, ra, ka): (&str, &[TaskResult], &[usize]),
    (lb, rb, kb): (&str, &[TaskResult], &[usize]),
    strict: bool,
) -> std::result::Result<Comparison, CompareError> {
    if ra.is_empty() {
        return Err(CompareError::Empty(la.to_owned()));
    }
    if rb.is_empty() {
        return Err(CompareError::Empty(lb.to_owned()));
    }
    let ks: Vec<usize> = ka.iter().copied().filter(|k| kb.contains(k)).collect();
    if ks.is_empty() {
        return Err(CompareError::NoCommonK {
            a: ka.to_vec(),
            b: kb.to_vec(),
        });
    }
    if strict {
        for (l, r) in [(la, ra), (lb, rb)] {
            if r.iter().any(|r| r.strict_success.is_none()) {
                return Err(CompareError::NoStrict(l.to_owned()));
            }
        }
    }
    let ta = per_task(ra, &ks, ka, strict);
    let tb = per_task(rb, &ks, kb, strict);
    let keys_a: BTreeSet<&TaskKey> = ta.keys().collect();
    let keys_b: BTreeSet<&TaskKey> = tb.keys().collect();
    if keys_a != keys_b {
        let only_a: Vec<_> = keys_a.difference(&keys_b).collect();
        let only_b: Vec<_> = keys_b.difference(&keys_a).collect();
        let first = only_a
            .first()
            .or(only_b.first())
            .map(|k| k.to_string())
            .unwrap_or_default();
        return Err(CompareError::KeyMismatch {
            a: la.to_owned(),
            b: lb.to_owned(),
            only_a: only_a.len(),
            only_b: only_b.len(),
            first,
        });
    }
    let (pa, pb) = (
        pooled_percent(ra, &ks, ka, strict),
        pooled_percent(rb, &ks, kb, strict),
    );
    let effects = ks
        .iter()
        .enumerate()
        .map(|(j, &k)| {
            let a: Vec<f64> = ta.values().map(|v| 100.0 * v[j]).collect();
            let b: Vec<f64> = tb.values().map(|v| 100.0 * v[j]).collect();
            let d: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
            PairedEffect {
                k,
                a: pa[j],
                b: pb[j],
                diff: bootstrap(&d, RESAMPLES).unwrap_or(Interval {
                    mean: f64::NAN,
                    lo: f64::NAN,
                    hi: f64::NAN,
                }),
                p: sign_flip_p(&d, RESAMPLES).unwrap_or(f64::NAN),
            }
        })
        .collect();
    Ok(Comparison {
        a: la.to_owned(),
        b: lb.to_owned(),
        tasks: ta.len(),
        effects,
        strict,
    })
}

/// Compares evaluation directories `a` and `b` (on the strict verdict's
/// success with `strict`).
pub fn compare(a: &Path, b: &Path, strict: bool) -> Result<Comparison> {
    let load = |d: &Path| -> Result<(String, Vec<TaskResult>, Vec<usize>)> {
        let spec = read_spec(d)?;
        Ok((spec.label(), read_results(d)?, spec.ks))
    };
    let (la, ra, ka) = load(a)?;
    let (lb, rb, kb) = load(b)?;
    let la = format!("{la} [{}]", a.display());
    let lb = format!("{lb} [{}]", b.display());
    Ok(paired((&la, &ra, &ka), (&lb, &rb, &kb), strict)?)
}

impl Comparison {
    /// A Markdown table of the effects.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "A = {}, B = {}; {} paired tasks (seeds averaged within a task), {}, 95% task-bootstrap intervals ({RESAMPLES} resamples), two-sided sign-flip p.\n\n| K | A (%) | B (%) | A - B (pp) | 95% interval | p |\n| --- | --- | --- | --- | --- | --- |\n",
            self.a,
            self.b,
            self.tasks,
            if self.strict {
                "strict (executable / executed) success"
            } else {
                "formula success"
            }
        );
        for e in &self.effects {
            s.push_str(&format!(
                "| {} | {:.2} | {:.2} | {:+.2} | [{:.2}, {:.2}] | {:.4} |\n",
                e.k, e.a, e.b, e.diff.mean, e.diff.lo, e.diff.hi, e.p
            ));
        }
        s
    }
}
