//! [`RunsReport`]: several finished evaluations side by side
//! (`vtla-eval report`): Success@K curves and per-family bars, the
//! Success@K table, the strict table (Panda executable / AntMaze executed
//! Success@K) with the reasons the best candidates fail, and the paired
//! comparisons of the first evaluation against each other one, on formula
//! success and, where both have it, on the strict verdict.

use std::path::{Path, PathBuf};

use super::compare::{Comparison, compare};
use super::store::{read_results, read_spec};
use super::summary::{Summary, missing_pairs};
use crate::error::{LearnError, Result};

/// One evaluation of a [`RunsReport`].
#[derive(Clone, Debug)]
pub struct ReportEntry {
    /// The evaluation directory.
    pub dir: PathBuf,
    /// Its aggregate.
    pub summary: Summary,
}

/// Finished evaluations, read and checked, with the first one's paired
/// comparisons against the others.
#[derive(Clone, Debug)]
pub struct RunsReport {
    /// Heading of the report.
    pub title: String,
    /// The evaluations, in the order given.
    pub entries: Vec<ReportEntry>,
    /// Per other evaluation: the paired comparison on formula success and,
    /// when both evaluations ran the strict verdict, on it.
    pub comparisons: Vec<(Comparison, Option<Comparison>)>,
}

impl RunsReport {
    /// Reads the evaluation directories `evals` (at least one). Refused
    /// ([`LearnError::Evaluation`]) when one has no finished task or misses
    /// a (task, seed) pair of its spec.
    pub fn load(title: &str, evals: &[PathBuf]) -> Result<RunsReport> {
        let refuse = |dir: &Path, reason: String| LearnError::Evaluation {
            path: dir.to_owned(),
            reason,
        };
        let Some(first) = evals.first() else {
            return Err(refuse(
                Path::new("."),
                "no evaluation directory given".into(),
            ));
        };
        let mut entries = Vec::new();
        for e in evals {
            let spec = read_spec(e)?;
            let results = read_results(e)?;
            if results.is_empty() {
                return Err(refuse(e, "has no finished task".into()));
            }
            let missing = missing_pairs(&spec, &results);
            if let Some((key, seed)) = missing.first() {
                return Err(refuse(
                    e,
                    format!(
                        "is incomplete: {} (task, seed) pairs missing, first record {} seed {seed}; \
                         finish it by rerunning its `vtla-eval success` command",
                        missing.len(),
                        key.record
                    ),
                ));
            }
            entries.push(ReportEntry {
                dir: e.clone(),
                summary: Summary::new(&spec, &results),
            });
        }
        let strict_first = entries[0].summary.spec.strict;
        let mut comparisons = Vec::new();
        for (other, entry) in evals.iter().zip(&entries).skip(1) {
            let formula = compare(first, other, false)?;
            let strict = (strict_first && entry.summary.spec.strict)
                .then(|| compare(first, other, true))
                .transpose()?;
            comparisons.push((formula, strict));
        }
        Ok(RunsReport {
            title: title.to_owned(),
            entries,
            comparisons,
        })
    }

    /// The report text (`report.md`; the figures are `success.png` and
    /// `families.png` beside it).
    pub fn markdown(&self) -> String {
        let mut md = format!("# {}\n\n", self.title);
        let header = |md: &mut String| {
            md.push_str("| K |");
            for e in &self.entries {
                md.push_str(&format!(
                    " {} [{}] |",
                    e.summary.spec.label(),
                    e.summary.spec.model
                ));
            }
            md.push_str("\n| --- |");
            for _ in &self.entries {
                md.push_str(" --- |");
            }
            md.push('\n');
        };
        let ks: Vec<usize> = self.entries[0].summary.spec.ks.clone();
        md.push_str(if self.entries[0].summary.spec.domain == vtla::episode::Domain::Panda {
            "Success@K (%), formula robustness > 0 (the paper's measure; of the candidates projected onto executable motions, or as generated where the label says `raw`), mean +- sample std over seeds:\n\n"
        } else {
            "Success@K (%), formula robustness > 0 of the generated path as the paper scores it, mean +- sample std over seeds:\n\n"
        });
        header(&mut md);
        for k in &ks {
            md.push_str(&format!("| {k} |"));
            for e in &self.entries {
                match e.summary.success.get(k) {
                    Some(r) => md.push_str(&format!(" {:.2} +- {:.2} |", r.mean, r.std)),
                    None => md.push_str(" - |"),
                }
            }
            md.push('\n');
        }
        if self.entries.iter().any(|e| e.summary.strict.is_some()) {
            let name = match self.entries[0].summary.spec.domain {
                vtla::episode::Domain::Panda => {
                    "Executable Success@K (%): formula and the generator's motion verdict (start, q/u consistency, |u| <= 1 rad/s, joint limits, swept real hulls 1 mm clear)"
                }
                vtla::episode::Domain::Antmaze => {
                    "Executed Success@K (%): the path tracked closed loop by the rapier ant, the formula on the executed torso path, no fall"
                }
            };
            md.push_str(&format!("\n{name}, mean +- sample std over seeds:\n\n"));
            header(&mut md);
            for k in &ks {
                md.push_str(&format!("| {k} |"));
                for e in &self.entries {
                    match e.summary.strict.as_ref().and_then(|m| m.get(k)) {
                        Some(r) => md.push_str(&format!(" {:.2} +- {:.2} |", r.mean, r.std)),
                        None => md.push_str(" - |"),
                    }
                }
                md.push('\n');
            }
            md.push_str(&self.reasons_table());
        }
        md.push_str("\n![Success@K](success.png)\n\n![per family](families.png)\n");
        for ((formula, strict), other) in self.comparisons.iter().zip(self.entries.iter().skip(1)) {
            md.push_str(&format!(
                "\n## {} vs {}\n\n{}",
                self.entries[0].dir.display(),
                other.dir.display(),
                formula.markdown()
            ));
            if let Some(s) = strict {
                md.push_str(&format!("\nOn the strict verdict:\n\n{}", s.markdown()));
            }
        }
        for e in &self.entries {
            let s = &e.summary;
            md.push_str(&format!(
                "\n`{}`: {:.2} s sampling + {:.3} s scoring per task and seed (scoring {:.2}% of the runtime){}.\n",
                e.dir.display(),
                s.sampling_s,
                s.scoring_s,
                100.0 * s.scoring_share,
                if s.spec.strict {
                    format!(
                        ", + {:.3} s strict verdict ({:.1} candidates checked on average)",
                        s.strict_s, s.strict_checked
                    )
                } else {
                    String::new()
                }
            ));
        }
        md
    }

    /// Why the best candidate (highest robustness) of each task and seed
    /// fails, per evaluation: (task, seed) pairs counted once per reason.
    fn reasons_table(&self) -> String {
        let mut reasons: std::collections::BTreeSet<&str> = std::collections::BTreeSet::new();
        for e in &self.entries {
            reasons.extend(e.summary.reasons.keys().map(String::as_str));
        }
        if reasons.is_empty() {
            return String::new();
        }
        let mut md = String::from(
            "\nWhy the best candidate (highest robustness) of each task and seed fails, (task, seed) pairs counted once per reason (`formula`: no candidate satisfies it; the others are the strict verdict's):\n\n| reason |",
        );
        for e in &self.entries {
            md.push_str(&format!(" {} |", e.summary.spec.label()));
        }
        md.push_str("\n| --- |");
        for _ in &self.entries {
            md.push_str(" --- |");
        }
        md.push('\n');
        for r in reasons {
            md.push_str(&format!("| {r} |"));
            for e in &self.entries {
                let n = e.summary.reasons.get(r).copied().unwrap_or(0);
                md.push_str(&format!(" {n} |"));
            }
            md.push('\n');
        }
        md
    }

    /// Writes `report.md`, `success.png` and `families.png` into `out`
    /// (created if missing).
    pub fn write(&self, out: &Path) -> Result<()> {
        std::fs::create_dir_all(out).map_err(crate::error::io(out))?;
        let curves: Vec<_> = self
            .entries
            .iter()
            .map(|e| (e.summary.spec.label(), e.summary.curve()))
            .collect();
        crate::plot::success_curves(&curves, &self.title, &out.join("success.png"))?;
        let bars: Vec<_> = self
            .entries
            .iter()
            .map(|e| {
                let s = &e.summary;
                let kmax = s.spec.ks.last().copied().unwrap_or(1);
                let by_family = s
                    .per_family
                    .iter()
                    .filter_map(|(f, by_k)| by_k.get(&kmax).map(|r| (f.clone(), r.mean)))
                    .collect::<Vec<_>>();
                (s.spec.label(), by_family)
            })
            .collect();
        crate::plot::family_bars(
            &bars,
            &format!("{}: per family at max K", self.title),
            &out.join("families.png"),
        )?;
        crate::tensor_io::write_atomic(&out.join("report.md"), self.markdown().as_bytes())
    }
}
