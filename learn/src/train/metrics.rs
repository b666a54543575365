//! `RUN/metrics.jsonl`: one [`MetricsRecord`] a line, a [`StepMetrics`]
//! after every optimiser step and an [`EvalMetrics`] after every validation
//! pass; written by the trainer ([`MetricsLog`]) and read back by the loss
//! plots ([`read_records`], `crate::plot::Curves`).

use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Deserializer, Serialize};

use crate::error::{LearnError, Result, io};

/// File name of the metrics log in a run directory.
pub const METRICS_FILE: &str = "metrics.jsonl";

/// One `metrics.jsonl` line per step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepMetrics {
    /// Steps done (1-based).
    pub step: u64,
    /// Stage name.
    pub stage: String,
    /// Flow-matching loss.
    pub flow_loss: f64,
    /// Grounding loss (0 when not used).
    pub ground_loss: f64,
    /// Learning rate used.
    pub lr: f64,
}

/// One `metrics.jsonl` line per evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalMetrics {
    /// Steps done.
    pub step: u64,
    /// Validation flow loss (fixed noise and batches); NaN (written `null`)
    /// without validation demonstrations.
    #[serde(deserialize_with = "null_as_nan")]
    pub val_flow_loss: f64,
    /// Object-region hit@5 of the final-layer attention on validation
    /// records (`null` for the oracle model or without object nodes).
    pub val_hit5: Option<f64>,
}

/// One line of `metrics.jsonl`: the two shapes are told apart by their
/// fields (a step line has `stage` and `flow_loss`, a validation line
/// `val_flow_loss`), so a line is written exactly as its struct.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MetricsRecord {
    /// After an optimiser step.
    Step(StepMetrics),
    /// After a validation pass.
    Validation(EvalMetrics),
}

impl MetricsRecord {
    /// Steps done when the line was written.
    pub fn step(&self) -> u64 {
        match self {
            MetricsRecord::Step(m) => m.step,
            MetricsRecord::Validation(e) => e.step,
        }
    }
}

/// serde_json writes a NaN `f64` as `null`; this reads it back as NaN.
fn null_as_nan<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The records of a `metrics.jsonl` file; a line that is not a record is an
/// error naming it.
pub fn read_records(path: &Path) -> Result<Vec<MetricsRecord>> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    text.lines()
        .enumerate()
        .map(|(i, line)| {
            serde_json::from_str(line).map_err(|e| LearnError::Run {
                path: path.to_owned(),
                reason: format!("line {}: {e}", i + 1),
            })
        })
        .collect()
}

/// The trainer's append-only handle on `RUN/metrics.jsonl`.
#[derive(Debug)]
pub struct MetricsLog {
    path: PathBuf,
    file: File,
}

impl MetricsLog {
    /// Opens (creating) the log of run directory `run` for appending.
    pub fn open(run: &Path) -> Result<MetricsLog> {
        let path = run.join(METRICS_FILE);
        let file = crate::tensor_io::open_append(&path)?;
        Ok(MetricsLog { path, file })
    }

    /// Appends the line of an optimiser step.
    pub fn step(&mut self, m: &StepMetrics) -> Result<()> {
        self.append(m)
    }

    /// Appends the line of a validation pass.
    pub fn validation(&mut self, e: &EvalMetrics) -> Result<()> {
        self.append(e)
    }

    /// One JSON line (a [`MetricsRecord`] variant's struct, written as the
    /// untagged record is).
    fn append<T: Serialize>(&mut self, line: &T) -> Result<()> {
        let line = serde_json::to_string(line).unwrap_or_default();
        writeln!(self.file, "{line}").map_err(io(&self.path))
    }

    /// Flushes what was appended.
    pub fn flush(&mut self) -> Result<()> {
        self.file.flush().map_err(io(&self.path))
    }
}

/// Keeps the lines of `RUN/metrics.jsonl` written at steps `<= step` (after
/// a resume from the checkpoint of `step`), verbatim; a missing file is left
/// missing, lines that are not records are dropped.
pub fn truncate(run: &Path, step: u64) -> Result<()> {
    let path = run.join(METRICS_FILE);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| {
            serde_json::from_str::<MetricsRecord>(l)
                .ok()
                .is_some_and(|r| r.step() <= step)
        })
        .collect();
    let mut body = kept.join("\n");
    if !body.is_empty() {
        body.push('\n');
    }
    std::fs::write(&path, body).map_err(io(&path))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-written lines in the shapes the trainer writes parse into their
    /// variants and serialise back to the same text.
    #[test]
    fn records_round_trip_against_hand_written_lines() {
        let step = r#"{"step":3,"stage":"main","flow_loss":1.25,"ground_loss":0.0,"lr":0.001}"#;
        let val = r#"{"step":4,"val_flow_loss":0.5,"val_hit5":null}"#;
        let r: MetricsRecord = serde_json::from_str(step).unwrap();
        assert_eq!(
            r,
            MetricsRecord::Step(StepMetrics {
                step: 3,
                stage: "main".into(),
                flow_loss: 1.25,
                ground_loss: 0.0,
                lr: 0.001,
            })
        );
        assert_eq!(serde_json::to_string(&r).unwrap(), step);
        let e: MetricsRecord = serde_json::from_str(val).unwrap();
        assert_eq!(
            e,
            MetricsRecord::Validation(EvalMetrics {
                step: 4,
                val_flow_loss: 0.5,
                val_hit5: None,
            })
        );
        assert_eq!(serde_json::to_string(&e).unwrap(), val);
        assert_eq!((r.step(), e.step()), (3, 4));
    }

    /// A validation pass without validation demonstrations writes `null`
    /// for its loss; it reads back as NaN and is written as `null` again.
    #[test]
    fn a_null_validation_loss_reads_as_nan() {
        let line = r#"{"step":2,"val_flow_loss":null,"val_hit5":0.75}"#;
        let MetricsRecord::Validation(e) = serde_json::from_str(line).unwrap() else {
            panic!("not a validation line");
        };
        assert!(e.val_flow_loss.is_nan());
        assert_eq!(e.val_hit5, Some(0.75));
        let back = serde_json::to_string(&MetricsRecord::Validation(e)).unwrap();
        assert_eq!(back, line);
    }

    /// After a resume at step 2 the lines of later steps are gone and the
    /// kept lines are unchanged, byte for byte.
    #[test]
    fn truncate_keeps_earlier_lines_verbatim() {
        let dir = tempfile::tempdir().unwrap();
        let lines = [
            r#"{"step":1,"stage":"main","flow_loss":2.0,"ground_loss":0.0,"lr":0.5}"#,
            r#"{"step":2,"stage":"main","flow_loss":1.0,"ground_loss":0.0,"lr":0.25}"#,
            r#"{"step":2,"val_flow_loss":1.5,"val_hit5":null}"#,
            r#"{"step":3,"stage":"adapt","flow_loss":0.5,"ground_loss":0.1,"lr":0.125}"#,
        ];
        std::fs::write(dir.path().join(METRICS_FILE), lines.join("\n") + "\n").unwrap();
        truncate(dir.path(), 2).unwrap();
        let text = std::fs::read_to_string(dir.path().join(METRICS_FILE)).unwrap();
        assert_eq!(text, lines[..3].join("\n") + "\n");
        assert_eq!(
            read_records(&dir.path().join(METRICS_FILE)).unwrap().len(),
            3
        );
    }
}
