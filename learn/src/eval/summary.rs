//! [`Summary`]: the aggregate of an evaluation directory (`summary.json`)
//! and its human report (`report.md`, with the Success@K figure).
//!
//! Per budget `k`: the success rate over tasks for each seed, then the mean
//! and sample standard deviation over seeds (the paper's "mean +- std");
//! the same per formula family, and for the strict verdict where computed
//! (Panda *executable* Success@K, AntMaze *executed* Success@K), with the
//! counts of the best candidates' failure reasons. Runtime per task is split
//! into sampling, scoring and the strict verdict.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::stats::{mean, sample_std};
use super::store::{EvalSpec, TaskResult};
use crate::error::{LearnError, Result};

/// Family names by code (the episodes' `family_code`).
pub fn family_name(code: u32) -> &'static str {
    match code {
        0 => "reach_stay",
        1 => "and_or",
        2 => "sequential",
        3 => "until",
        _ => "other",
    }
}

/// Mean and sample std over seeds of a success rate, in percent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rate {
    /// Mean over seeds (%).
    pub mean: f64,
    /// Sample standard deviation over seeds (%).
    pub std: f64,
    /// Per seed (%), in the spec's seed order.
    pub per_seed: Vec<f64>,
}

/// The aggregate of one evaluation.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    /// The evaluation.
    pub spec: EvalSpec,
    /// Tasks with a result for every seed.
    pub tasks: usize,
    /// Whether every (task, seed) is present.
    pub complete: bool,
    /// Success@k by `k`.
    pub success: BTreeMap<usize, Rate>,
    /// Strict success@k by `k` (when computed).
    pub strict: Option<BTreeMap<usize, Rate>>,
    /// Success@k per family name.
    pub per_family: BTreeMap<String, BTreeMap<usize, Rate>>,
    /// Strict success@k per family name (when computed).
    #[serde(default)]
    pub per_family_strict: Option<BTreeMap<String, BTreeMap<usize, Rate>>>,
    /// (task, seed) pairs whose best candidate fails for each reason
    /// ([`TaskResult::best_reasons`]; a pair counts once per reason).
    #[serde(default)]
    pub reasons: BTreeMap<String, usize>,
    /// AntMaze, strict: (task, seed) pairs whose best candidate's generated
    /// path crosses a wall cell, and whose execution touched a wall.
    #[serde(default)]
    pub wall_crossings: Option<usize>,
    /// See [`Summary::wall_crossings`].
    #[serde(default)]
    pub wall_contacts: Option<usize>,
    /// Mean candidates per (task, seed) the strict verdict ran on.
    #[serde(default)]
    pub strict_checked: f64,
    /// Tasks per family.
    pub family_tasks: BTreeMap<String, usize>,
    /// Mean seconds per (task, seed) sampling the candidates.
    pub sampling_s: f64,
    /// Mean seconds per (task, seed) scoring them.
    pub scoring_s: f64,
    /// Mean seconds per (task, seed) of the strict verdict.
    pub strict_s: f64,
    /// Share of scoring in sampling + scoring.
    pub scoring_share: f64,
    /// Strict-verdict failure causes over every (task, seed): cause -> candidates.
    #[serde(default)]
    pub strict_failures: BTreeMap<String, u64>,
}

fn rate(results: &[&TaskResult], seeds: &[u64], ki: usize, strict: bool) -> Rate {
    let per_seed: Vec<f64> = seeds
        .iter()
        .map(|s| {
            let rs: Vec<f64> = results
                .iter()
                .filter(|r| r.seed == *s)
                .map(|r| {
                    let hit = if strict {
                        r.strict_success.as_ref().and_then(|v| v.get(ki).copied())
                    } else {
                        r.success.get(ki).copied()
                    };
                    hit.unwrap_or(false) as u8 as f64
                })
                .collect();
            100.0 * mean(&rs)
        })
        .filter(|v| v.is_finite())
        .collect();
    Rate {
        mean: mean(&per_seed),
        std: sample_std(&per_seed),
        per_seed,
    }
}

/// The `(task key, seed)` pairs of `spec` that `results` lacks, for the
/// tasks it has (a seed with no result at all lacks every task), in task
/// order.
pub fn missing_pairs(spec: &EvalSpec, results: &[TaskResult]) -> Vec<(super::TaskKey, u64)> {
    let mut seen: BTreeMap<&super::TaskKey, std::collections::BTreeSet<u64>> = BTreeMap::new();
    for r in results {
        seen.entry(&r.key).or_default().insert(r.seed);
    }
    seen.iter()
        .flat_map(|(k, have)| {
            spec.seeds
                .iter()
                .filter(move |s| !have.contains(*s))
                .map(move |&s| ((*k).clone(), s))
        })
        .collect()
}

impl Summary {
    /// Aggregates `results` of `spec`. Rates count only the tasks with a
    /// result for every seed, so a missing seed is never dropped from the
    /// mean of the others; [`missing_pairs`] lists what an incomplete
    /// evaluation lacks.
    pub fn new(spec: &EvalSpec, results: &[TaskResult]) -> Summary {
        let mut per_task: BTreeMap<&super::TaskKey, usize> = BTreeMap::new();
        for r in results {
            *per_task.entry(&r.key).or_default() += 1;
        }
        let all: Vec<&TaskResult> = results
            .iter()
            .filter(|r| per_task.get(&r.key) == Some(&spec.seeds.len()))
            .collect();
        let tasks = per_task
            .values()
            .filter(|&&n| n == spec.seeds.len())
            .count();
        let complete = tasks == per_task.len() && tasks > 0;
        let by_k = |rs: &[&TaskResult], strict: bool| -> BTreeMap<usize, Rate> {
            spec.ks
                .iter()
                .enumerate()
                .map(|(i, &k)| (k, rate(rs, &spec.seeds, i, strict)))
                .collect()
        };
        let mut per_family = BTreeMap::new();
        let mut per_family_strict = BTreeMap::new();
        let mut family_tasks = BTreeMap::new();
        let families: std::collections::BTreeSet<u32> = all.iter().map(|r| r.family).collect();
        for f in families {
            let rs: Vec<&TaskResult> = all.iter().copied().filter(|r| r.family == f).collect();
            let n = rs
                .iter()
                .map(|r| &r.key)
                .collect::<std::collections::BTreeSet<_>>()
                .len();
            family_tasks.insert(family_name(f).to_owned(), n);
            per_family.insert(family_name(f).to_owned(), by_k(&rs, false));
            per_family_strict.insert(family_name(f).to_owned(), by_k(&rs, true));
        }
        let mut strict_failures = BTreeMap::new();
        for r in &all {
            for (cause, n) in &r.strict_failures {
                *strict_failures.entry(cause.clone()).or_insert(0) += u64::from(*n);
            }
        }
        let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
        for r in &all {
            for why in r
                .best_reasons
                .iter()
                .collect::<std::collections::BTreeSet<_>>()
            {
                *reasons.entry(why.clone()).or_default() += 1;
            }
        }
        let count = |f: fn(&TaskResult) -> Option<bool>| {
            let seen: Vec<bool> = all.iter().filter_map(|r| f(r)).collect();
            (!seen.is_empty()).then(|| seen.iter().filter(|&&b| b).count())
        };
        let wall_crossings = count(|r| r.best_wall_crossing);
        let wall_contacts = count(|r| r.best_wall_contact_steps.map(|n| n > 0));
        let m = |f: fn(&TaskResult) -> f64| mean(&all.iter().map(|r| f(r)).collect::<Vec<_>>());
        let (sampling_s, scoring_s, strict_s) =
            (m(|r| r.sampling_s), m(|r| r.scoring_s), m(|r| r.strict_s));
        Summary {
            spec: spec.clone(),
            tasks,
            complete,
            success: by_k(&all, false),
            strict: spec.strict.then(|| by_k(&all, true)),
            per_family,
            per_family_strict: spec.strict.then_some(per_family_strict),
            reasons,
            wall_crossings,
            wall_contacts,
            strict_checked: m(|r| r.strict_checked as f64),
            family_tasks,
            sampling_s,
            scoring_s,
            strict_s,
            strict_failures,
            scoring_share: scoring_s / (sampling_s + scoring_s),
        }
    }

    /// Writes `summary.json`, `success.png` and `report.md` into `out`.
    /// `machine` names the hardware (CPU model / GPU) for the runtime line.
    pub fn write(&self, out: &Path, machine: &str) -> Result<()> {
        let json = serde_json::to_string_pretty(self).map_err(|e| LearnError::Evaluation {
            path: out.to_owned(),
            reason: e.to_string(),
        })?;
        crate::tensor_io::write_atomic(&out.join("summary.json"), json.as_bytes())?;
        let label = format!(
            "{} ({})",
            self.spec.model,
            self.spec.intervention.label(self.spec.domain)
        );
        crate::plot::success_curves(
            &[(label, self.curve())],
            &format!("Success@K, {} {}", domain_name(self), self.spec.set.name()),
            &out.join("success.png"),
        )?;
        crate::tensor_io::write_atomic(&out.join("report.md"), self.markdown(machine).as_bytes())
    }

    /// `(k, mean, std)` of formula success.
    pub fn curve(&self) -> Vec<(usize, f64, f64)> {
        self.success
            .iter()
            .map(|(&k, r)| (k, r.mean, r.std))
            .collect()
    }

    /// The report text.
    pub fn markdown(&self, machine: &str) -> String {
        let s = &self.spec;
        let mut md = String::new();
        let push = |md: &mut String, l: &str| {
            md.push_str(l);
            md.push('\n');
        };
        push(
            &mut md,
            &format!(
                "# Success@K: {} on {} ({})",
                s.model,
                domain_name(self),
                s.set.name()
            ),
        );
        push(&mut md, "");
        push(
            &mut md,
            &format!(
                "Run `{}` (checkpoint {}, step {}), dataset `{}` (id {}), intervention `{}`, {} tasks{}, seeds {:?}, {} Euler steps.",
                s.run,
                s.checkpoint,
                s.checkpoint_step,
                s.data,
                s.dataset,
                s.intervention.label(s.domain),
                self.tasks,
                if self.complete {
                    ""
                } else {
                    " (incomplete: rerun to finish)"
                },
                s.seeds,
                s.steps
            ),
        );
        push(&mut md, "");
        push(
            &mut md,
            "Success = exact robustness at t = 0 > 0 of the task's formula for one of the first K candidates (nested prefixes); mean +- sample std over seeds, in %.",
        );
        push(&mut md, "");
        let strict = self.strict.as_ref();
        let strict_name = match s.domain {
            vtla::episode::Domain::Panda => {
                "executable Success@K: formula + the motion verdict (start, q/u, |u| <= 1, limits, swept hulls 1 mm clear)"
            }
            vtla::episode::Domain::Antmaze => {
                "executed Success@K: the path tracked closed loop by the ant, formula on the executed path, no fall"
            }
        };
        if s.domain == vtla::episode::Domain::Panda {
            push(
                &mut md,
                if s.raw {
                    "Candidates are scored raw, as generated (`--raw`, the paper's protocol)."
                } else {
                    "Candidates are projected onto executable motions before scoring (rate limit |u| <= 1 rad/s, joint limits, controls from the states; `--raw` scores them as generated)."
                },
            );
            push(&mut md, "");
        }
        if strict.is_some() {
            push(
                &mut md,
                &format!("| K | Success@K (formula, as the paper) | {strict_name} |"),
            );
            push(&mut md, "| --- | --- | --- |");
        } else {
            push(&mut md, "| K | Success@K (formula, as the paper) |");
            push(&mut md, "| --- | --- |");
        }
        for (k, r) in &self.success {
            let mut line = format!("| {k} | {:.2} +- {:.2} |", r.mean, r.std);
            if let Some(st) = strict.and_then(|m| m.get(k)) {
                line.push_str(&format!(" {:.2} +- {:.2} |", st.mean, st.std));
            }
            push(&mut md, &line);
        }
        push(&mut md, "");
        if let Some(kmax) = s.ks.last() {
            push(&mut md, &format!("Per family at K = {kmax}:"));
            push(&mut md, "");
            let pfs = self.per_family_strict.as_ref();
            if pfs.is_some() {
                push(&mut md, "| family | tasks | Success (%) | strict (%) |");
                push(&mut md, "| --- | --- | --- | --- |");
            } else {
                push(&mut md, "| family | tasks | Success (%) |");
                push(&mut md, "| --- | --- | --- |");
            }
            for (f, by_k) in &self.per_family {
                if let Some(r) = by_k.get(kmax) {
                    let n = self.family_tasks.get(f).copied().unwrap_or(0);
                    let mut line = format!("| {f} | {n} | {:.2} +- {:.2} |", r.mean, r.std);
                    if let Some(st) = pfs.and_then(|m| m.get(f)).and_then(|m| m.get(kmax)) {
                        line.push_str(&format!(" {:.2} +- {:.2} |", st.mean, st.std));
                    }
                    push(&mut md, &line);
                }
            }
            push(&mut md, "");
            if s.strict {
                push(
                    &mut md,
                    "Why the best candidate (highest robustness) of each task and seed fails, pairs counted once per reason:",
                );
                push(&mut md, "");
                push(&mut md, "| reason | pairs |");
                push(&mut md, "| --- | --- |");
                for (why, n) in &self.reasons {
                    push(&mut md, &format!("| {why} | {n} |"));
                }
                if let (Some(c), Some(w)) = (self.wall_crossings, self.wall_contacts) {
                    push(
                        &mut md,
                        &format!("| (generated path crosses a wall cell) | {c} |"),
                    );
                    push(&mut md, &format!("| (execution touches a wall) | {w} |"));
                }
                push(&mut md, "");
            }
            let (anchor, at) = match s.domain {
                vtla::episode::Domain::Panda => (3.26, 1024),
                vtla::episode::Domain::Antmaze => (8.14, 256),
            };
            push(
                &mut md,
                &format!(
                    "Runtime per task and seed at K = {kmax}: {:.2} s ({:.2} s sampling + {:.3} s scoring; scoring is {:.2}% of the task's runtime{}) on {machine}. The paper reports {anchor} s per task at K = {at} on an RTX 3090 (generation plus robustness).{}",
                    self.sampling_s + self.scoring_s,
                    self.sampling_s,
                    self.scoring_s,
                    100.0 * self.scoring_share,
                    if self.scoring_share < 0.05 {
                        ", under the 5% goal"
                    } else {
                        ", above the 5% goal"
                    },
                    if s.strict {
                        format!(
                            " The strict verdict adds {:.3} s ({:.1} candidates checked on average).",
                            self.strict_s, self.strict_checked
                        )
                    } else {
                        String::new()
                    }
                ),
            );
        }
        if !self.strict_failures.is_empty() {
            let causes: Vec<String> = self
                .strict_failures
                .iter()
                .map(|(c, n)| format!("{c} {n}"))
                .collect();
            push(&mut md, "");
            push(
                &mut md,
                &format!(
                    "Strict-verdict failures of formula-satisfying candidates (before the first strict pass), by cause: {}.",
                    causes.join(", ")
                ),
            );
        }
        push(&mut md, "");
        push(&mut md, "![Success@K](success.png)");
        md
    }
}

fn domain_name(s: &Summary) -> &'static str {
    match s.spec.domain {
        vtla::episode::Domain::Panda => "Panda",
        vtla::episode::Domain::Antmaze => "AntMaze",
    }
}
