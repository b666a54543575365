//! The evaluation output store: an output directory `OUT` holding
//! `eval.json` ([`EvalSpec`], everything that determines the results,
//! written once; a rerun with another spec is refused) and `tasks.jsonl`
//! (one [`TaskResult`] per (task, seed), appended and flushed by
//! [`ResultsLog`] as each finishes; [`read_results`] drops a torn last
//! line, so a rerun skips the finished pairs). A committed report keeps the
//! compressed copy `tasks.jsonl.gz` instead, read when `tasks.jsonl` is
//! absent.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use vtla::episode::Domain;

use super::intervention::Intervention;
use super::task_set::{SetSizes, TaskKey, TaskSet};
use crate::error::{LearnError, Result, io};

/// `OUT/eval.json`.
pub const SPEC_FILE: &str = "eval.json";
/// `OUT/tasks.jsonl`.
pub const RESULTS_FILE: &str = "tasks.jsonl";
/// `OUT/tasks.jsonl.gz`, the compressed copy beside a committed report.
pub const RESULTS_GZ_FILE: &str = "tasks.jsonl.gz";

/// Version of the files this module writes.
/// 2: Panda candidates are projected unless `raw` ([`EvalSpec::raw`]), and
/// the strict verdict records reasons.
pub const EVAL_FORMAT: u32 = 2;

/// Everything that determines an evaluation's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalSpec {
    /// File format version.
    pub format: u32,
    /// Domain.
    pub domain: Domain,
    /// Model kind of the run.
    pub model: String,
    /// Run directory (as given; not compared on resume).
    pub run: String,
    /// Checkpoint file name and its optimiser step.
    pub checkpoint: String,
    /// Step of that checkpoint.
    pub checkpoint_step: u64,
    /// Dataset directory (as given; not compared on resume).
    pub data: String,
    /// Dataset id.
    pub dataset: String,
    /// Task set.
    pub set: TaskSet,
    /// Its sizes.
    pub sizes: SetSizes,
    /// Candidate budgets, ascending.
    pub ks: Vec<usize>,
    /// Sampling seeds.
    pub seeds: Vec<u64>,
    /// Euler steps.
    pub steps: i64,
    /// Candidates integrated per batch (the noise of chunk `j` is keyed by
    /// `j`, so results depend on it; default: the run's `sample_batch`).
    pub sample_batch: i64,
    /// Intervention.
    pub intervention: Intervention,
    /// Whether the strict verdict is computed.
    pub strict: bool,
    /// Panda: candidates scored as generated, without the projection onto
    /// executable motions (the paper's protocol; `--raw`).
    #[serde(default)]
    pub raw: bool,
    /// Git revision of the evaluating build (not compared on resume).
    pub git_revision: String,
}

impl EvalSpec {
    /// A short label for figures and tables: the run directory's name (or
    /// the model kind) and the intervention, e.g. `panda-vtla (dual)`, with
    /// `, raw` for a Panda evaluation scored as generated (`--raw`).
    pub fn label(&self) -> String {
        let name = Path::new(&self.run)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| !n.is_empty())
            .unwrap_or_else(|| self.model.clone());
        let raw = if self.raw { ", raw" } else { "" };
        format!("{name} ({}{raw})", self.intervention.label(self.domain))
    }

    /// The fields a resumed evaluation must share.
    fn identity(&self) -> EvalSpec {
        EvalSpec {
            run: String::new(),
            data: String::new(),
            git_revision: String::new(),
            ..self.clone()
        }
    }
}

/// The result of one (task, seed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskResult {
    /// Task key.
    pub key: TaskKey,
    /// Formula family code.
    pub family: u32,
    /// Sampling seed.
    pub seed: u64,
    /// Candidate budgets.
    pub ks: Vec<usize>,
    /// Success@k per budget.
    pub success: Vec<bool>,
    /// Index of the first candidate with robustness > 0.
    pub first_success: Option<usize>,
    /// Strict success@k per budget (when computed).
    pub strict_success: Option<Vec<bool>>,
    /// Index of the first candidate passing the strict verdict.
    pub first_strict: Option<usize>,
    /// Why the formula-satisfying candidates before the first strict pass
    /// (all of them when none passes) failed the strict verdict: cause
    /// ([`super::TaskScorer::strict_failure`]) -> count.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub strict_failures: BTreeMap<String, u32>,
    /// Candidates the strict verdict ran on (those with robustness > 0, in
    /// candidate order, up to the first pass).
    #[serde(default)]
    pub strict_checked: usize,
    /// Why the best candidate (`best_index`) fails, as keys: `formula`
    /// (robustness not positive) and, with the strict verdict, its reasons
    /// ([`super::Verdict::reasons`]). Empty when it passes.
    #[serde(default)]
    pub best_reasons: Vec<String>,
    /// AntMaze, strict: whether the best candidate's generated path crosses
    /// a wall cell.
    #[serde(default)]
    pub best_wall_crossing: Option<bool>,
    /// AntMaze, strict: control steps with a wall contact when the best
    /// candidate is executed.
    #[serde(default)]
    pub best_wall_contact_steps: Option<usize>,
    /// Best robustness over all candidates (`None` = -inf).
    pub best_robustness: Option<f64>,
    /// Index of the best candidate.
    pub best_index: usize,
    /// Seconds spent sampling the candidates.
    pub sampling_s: f64,
    /// Seconds spent scoring them (formula robustness).
    pub scoring_s: f64,
    /// Seconds spent on the strict verdict.
    pub strict_s: f64,
    /// Whether the intervention changed this task's input.
    pub intervened: bool,
    /// The best candidate, `[T][D]` in the dataset's units.
    pub best_trajectory: Vec<Vec<f32>>,
}

pub(super) fn bad_out(out: &Path, reason: String) -> LearnError {
    LearnError::Evaluation {
        path: out.to_owned(),
        reason,
    }
}

/// `OUT/tasks.jsonl.gz`, the compressed copy a committed report keeps
/// beside its `eval.json` (read only; every line must parse), or no result
/// when it is absent too.
fn read_compressed_results(out: &Path) -> Result<Vec<TaskResult>> {
    use std::io::Read as _;
    let path = out.join(RESULTS_GZ_FILE);
    let file = match std::fs::File::open(&path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(&path)(e)),
    };
    let mut text = String::new();
    flate2::read::GzDecoder::new(file)
        .read_to_string(&mut text)
        .map_err(io(&path))?;
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l)
                .map_err(|e| bad_out(out, format!("tasks.jsonl.gz line {}: {e}", i + 1)))
        })
        .collect()
}

/// Reads `OUT/tasks.jsonl` (or its compressed copy `tasks.jsonl.gz`),
/// truncating a torn last line of the former; a corrupt earlier
/// line is an error naming its line.
pub fn read_results(out: &Path) -> Result<Vec<TaskResult>> {
    let path = out.join(RESULTS_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return read_compressed_results(out);
        }
        Err(e) => return Err(io(&path)(e)),
    };
    let mut results = Vec::new();
    let mut good = 0usize;
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    for (i, line) in lines.iter().enumerate() {
        let parsed = serde_json::from_str::<TaskResult>(line.trim_end());
        let last = i + 1 == lines.len();
        match parsed {
            Ok(r) if line.ends_with('\n') => {
                results.push(r);
                good += line.len();
            }
            // A last line cut short by an interruption (no newline, or not
            // JSON yet): drop it; the pair is evaluated again.
            _ if last => {
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .open(&path)
                    .map_err(io(&path))?;
                f.set_len(good as u64).map_err(io(&path))?;
                tracing::warn!("{}: dropped a torn last line", path.display());
            }
            Err(e) => {
                return Err(bad_out(out, format!("tasks.jsonl line {}: {e}", i + 1)));
            }
            // Only the last line can lack its newline.
            Ok(_) => {
                return Err(bad_out(
                    out,
                    format!("tasks.jsonl line {}: no newline", i + 1),
                ));
            }
        }
    }
    Ok(results)
}

/// Reads `OUT/eval.json`.
pub fn read_spec(out: &Path) -> Result<EvalSpec> {
    let path = out.join(SPEC_FILE);
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    serde_json::from_str(&text).map_err(|e| bad_out(out, format!("eval.json: {e}")))
}

/// Creates `out` and writes `eval.json`, or checks that the one there was
/// written by an evaluation with the same identity ([`EvalSpec`] less the
/// paths and the build).
pub fn prepare(out: &Path, spec: &EvalSpec) -> Result<()> {
    std::fs::create_dir_all(out).map_err(io(out))?;
    let spec_path = out.join(SPEC_FILE);
    if spec_path.exists() {
        let old = read_spec(out)?;
        if old.identity() != spec.identity() {
            let a = serde_json::to_value(old.identity()).unwrap_or_default();
            let b = serde_json::to_value(spec.identity()).unwrap_or_default();
            let diff: Vec<String> = a
                .as_object()
                .into_iter()
                .flatten()
                .filter(|(k, v)| b.get(k.as_str()) != Some(v))
                .map(|(k, v)| {
                    format!(
                        "{k}: {v} -> {}",
                        b.get(k.as_str()).cloned().unwrap_or_default()
                    )
                })
                .collect();
            return Err(bad_out(
                out,
                format!(
                    "made by another evaluation ({}); use a new --out",
                    diff.join(", ")
                ),
            ));
        }
    } else {
        crate::tensor_io::write_atomic(
            &spec_path,
            serde_json::to_string_pretty(spec)
                .unwrap_or_default()
                .as_bytes(),
        )?;
    }
    Ok(())
}

/// The append-only handle on `OUT/tasks.jsonl`.
#[derive(Debug)]
pub struct ResultsLog {
    out: PathBuf,
    path: PathBuf,
    file: File,
}

impl ResultsLog {
    /// Opens (creating) `OUT/tasks.jsonl` for appending.
    pub fn open(out: &Path) -> Result<ResultsLog> {
        let path = out.join(RESULTS_FILE);
        let file = crate::tensor_io::open_append(&path)?;
        Ok(ResultsLog {
            out: out.to_owned(),
            path,
            file,
        })
    }

    /// Appends one result as a line and syncs it to disk (an interruption
    /// loses at most the pair in progress).
    pub fn append(&mut self, r: &TaskResult) -> Result<()> {
        let mut line = serde_json::to_string(r).map_err(|e| bad_out(&self.out, e.to_string()))?;
        line.push('\n');
        self.file
            .write_all(line.as_bytes())
            .map_err(io(&self.path))?;
        self.file.sync_data().map_err(io(&self.path))
    }
}

#[cfg(test)]
#[path = "store_tests.rs"]
mod tests;
