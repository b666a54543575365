//! [`GroundingReport`]: the outputs of `vtla-eval grounding` (docs/reference.md
//! section 6): `grounding.jsonl` (per task, and `grounding-baseline.jsonl`
//! for the baseline), `grounding.json` (task means with intervals, the
//! paired effects against the baseline), `report.md` and the attention
//! figures of one task (`attention-matrix.png`, `attention-heatmap.png`).
//! The per-task values come from [`super::audit_task`].

use std::path::Path;

use vtla::episode::Dataset;

use super::grounding::{MetricSummary, TaskGrounding, attention_maps, paired, summarise};
use super::task_set::TaskSet;
use crate::Policy;
use crate::error::{LearnError, Result};

/// The audited tasks of one run (and its baseline) and where they came from.
#[derive(Clone, Copy, Debug)]
pub struct GroundingReport<'a> {
    /// The audited run, as given.
    pub run: &'a Path,
    /// The baseline run, as given.
    pub baseline: Option<&'a Path>,
    /// The dataset.
    pub data: &'a Path,
    /// The task set.
    pub set: TaskSet,
    /// The run's per-task values.
    pub tasks: &'a [TaskGrounding],
    /// The baseline's, task for task.
    pub baseline_tasks: Option<&'a [TaskGrounding]>,
}

/// A serialisation error of an output in `out` as [`LearnError::Evaluation`].
fn json(out: &Path) -> impl Fn(serde_json::Error) -> LearnError + '_ {
    move |e| LearnError::Evaluation {
        path: out.to_owned(),
        reason: e.to_string(),
    }
}

/// Writes `text` to `path` whole (temporary file, renamed).
fn write(path: &Path, text: &str) -> Result<()> {
    crate::tensor_io::write_atomic(path, text.as_bytes())
}

impl GroundingReport<'_> {
    /// Writes every output into `out` (an existing directory); the figures
    /// show the task of record `show_record` (default: the first with an
    /// AP node and an id swap). `g` is the audited run's model, `ds` the
    /// dataset. Returns the task means.
    pub fn write(
        &self,
        out: &Path,
        g: &Policy,
        ds: &Dataset,
        show_record: Option<u64>,
    ) -> Result<Vec<MetricSummary>> {
        let (main, other) = (self.tasks, self.baseline_tasks);
        let jsonl = |tasks: &[TaskGrounding]| -> Result<String> {
            let mut lines = String::new();
            for t in tasks {
                lines.push_str(&serde_json::to_string(t).map_err(json(out))?);
                lines.push('\n');
            }
            Ok(lines)
        };
        write(&out.join("grounding.jsonl"), &jsonl(main)?)?;
        if let Some(other) = other {
            // The baseline's per-task values, so the paired rows can be re-derived.
            write(&out.join("grounding-baseline.jsonl"), &jsonl(other)?)?;
        }
        let summary = summarise(main);
        let paired = other.map(|o| paired(main, o));
        let doc = serde_json::json!({
            "run": self.run.display().to_string(),
            "model": g.config.model.kind.name(),
            "baseline": self.baseline.as_ref().map(|b| b.display().to_string()),
            "tasks": main.len(),
            "metrics": summary,
            "paired_vs_baseline": paired,
        });
        write(
            &out.join("grounding.json"),
            &serde_json::to_string_pretty(&doc).map_err(json(out))?,
        )?;
        // Figures of one task.
        let shown = show_record
            .and_then(|r| main.iter().find(|t| t.task.key.record == r))
            .or_else(|| main.iter().find(|t| t.nodes > 0 && t.swap.is_some()))
            .or(main.first());
        let mut md = format!(
            "# Grounding audit: {model}\n\nRun `{run}`, dataset `{data}`, {n} tasks ({set}). Task means with 95% task-bootstrap intervals; p = two-sided sign-flip test of a zero mean (20,000 flips), given only where 0 is the no-effect value: the ID-swap shift here, every metric in the paired table (the effect against the baseline); dominance, top-5 hit and the other absolute metrics have chance levels above 0 and are tested against the baseline only. `layerL` = fusion layer L (the last is the one the grounding loss trains), head-averaged unless a head is named.\n\n| metric | tasks | mean | 95% interval | p (vs 0) |\n| --- | --- | --- | --- | --- |\n",
            model = g.config.model.kind.name(),
            run = self.run.display(),
            data = self.data.display(),
            n = main.len(),
            set = self.set.name()
        );
        for m in &summary {
            md.push_str(&format!(
                "| {} | {} | {:.3} | [{:.3}, {:.3}] | {} |\n",
                m.metric,
                m.tasks,
                m.value.mean,
                m.value.lo,
                m.value.hi,
                if m.p_zero.is_nan() {
                    "-".to_owned()
                } else {
                    format!("{:.4}", m.p_zero)
                }
            ));
        }
        if let (Some(p), Some(b)) = (&paired, &self.baseline) {
            md.push_str(&format!(
                "\nTask-paired differences against `{}`:\n\n| metric | tasks | difference | 95% interval | p |\n| --- | --- | --- | --- | --- |\n",
                b.display()
            ));
            for m in p {
                md.push_str(&format!(
                    "| {} | {} | {:+.3} | [{:.3}, {:.3}] | {:.4} |\n",
                    m.metric, m.tasks, m.value.mean, m.value.lo, m.value.hi, m.p_zero
                ));
            }
        }
        if let Some(t) = shown {
            let ep = ds.record(t.task.key.record)?;
            let rows: Vec<String> = t
                .ap_nodes
                .iter()
                .map(|(n, o)| format!("node {n} (O{o})"))
                .collect();
            let cols: Vec<String> = t.objects.iter().map(|o| format!("O{o}")).collect();
            let mark = |swapped: bool| -> Vec<usize> {
                t.ap_nodes
                    .iter()
                    .map(|&(_, o)| {
                        let o = match (swapped, t.swap) {
                            (true, Some((x, y))) if o == x => y,
                            (true, Some((x, y))) if o == y => x,
                            _ => o,
                        };
                        t.objects.iter().position(|&c| c == o).unwrap_or(usize::MAX)
                    })
                    .collect()
            };
            let swap_title = t
                .swap
                .map(|(x, y)| format!("graph ids O{x} <-> O{y} swapped"))
                .unwrap_or_else(|| "no swap (one object)".into());
            crate::plot::attention_matrices(
                &[
                    ("original graph".into(), t.matrix.clone(), mark(false)),
                    (swap_title, t.matrix_swapped.clone(), mark(true)),
                ],
                &rows,
                &cols,
                &out.join("attention-matrix.png"),
            )?;
            let images: Vec<image::RgbImage> = ep
                .record
                .views
                .iter()
                .map(|v| {
                    let img = crate::data::view_image(&ep, &v.name, g.config.data.palette)
                        .map_err(|reason| LearnError::Dataset {
                            path: self.data.to_owned(),
                            reason,
                        })?;
                    Ok(img.decode(ep.index())?)
                })
                .collect::<Result<_>>()?;
            let maps = attention_maps(g, &ep)?;
            let rows: Vec<(String, Vec<Vec<f64>>)> = maps
                .into_iter()
                .take(6)
                .map(|(n, o, m)| (format!("node {n} -> O{o}"), m))
                .collect();
            crate::plot::attention_heatmaps(
                &images,
                &rows,
                g.config.model.grid as usize,
                &out.join("attention-heatmap.png"),
            )?;
            md.push_str(&format!(
                "\nRecord {} (formula `{}`): AP-to-object attention mass (final layer, head average) before and after the graph-only id swap, outlined cells = the object the graph names; and the attention of each AP node over both views.\n\n![matrices](attention-matrix.png)\n\n![heatmaps](attention-heatmap.png)\n",
                t.task.key.record, ep.record.formula
            ));
        }
        write(&out.join("report.md"), &md)?;
        Ok(summary)
    }
}
