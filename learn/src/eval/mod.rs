//! The evaluation protocol of `vtla-eval` (docs/reference.md section 6).
//!
//! Data flow: a dataset's index -> [`TaskSet`] selection ([`select`]) ->
//! per task and seed, the episode (possibly changed by an [`Intervention`])
//! -> a trained [`crate::Policy`] samples `max K` candidates -> the core
//! scorers ([`TaskScorer`]) -> [`TaskResult`] lines in `OUT/tasks.jsonl` ->
//! [`Summary`] (`summary.json`, `report.md`, figures) and paired
//! [`compare`]isons; [`audit_task`] measures the grounding of the
//! graph-to-vision attention.
//!
//! Principal types: [`TaskSet`], [`TaskKey`], [`Intervention`],
//! [`SuccessOptions`] / [`run_success`], the output store of an evaluation
//! (`store.rs`: [`EvalSpec`] in `eval.json`, [`TaskResult`] lines in
//! `tasks.jsonl`, [`ResultsLog`], [`read_results`]), [`Summary`],
//! [`Comparison`], [`TaskGrounding`]; the reports [`Summary`] (one
//! evaluation), [`RunsReport`] (several side by side) and
//! [`GroundingReport`]; statistics in [`stats`].

mod compare;
pub mod grounding;
mod grounding_report;
pub mod intervention;
mod report;
mod scorer;
pub mod stats;
mod store;
mod success;
mod summary;
mod task_set;

pub use compare::{CompareError, Comparison, PairedEffect, compare, paired};
pub use grounding::{
    AuditLayout, HeadMetrics, LayerMetrics, MetricSummary, NodeMaps, TaskGrounding, attention_maps,
    audit_task, head_metrics, headline, js_divergence, paired as paired_grounding, summarise,
};
pub use grounding_report::GroundingReport;
pub use intervention::{Intervention, ViewRenderer};
pub use report::{ReportEntry, RunsReport};
pub use scorer::{ScoredTask, TaskScorer, Verdict};
pub use store::{
    EVAL_FORMAT, EvalSpec, RESULTS_FILE, RESULTS_GZ_FILE, ResultsLog, SPEC_FILE, TaskResult,
    read_results, read_spec,
};
pub use success::{
    DEFAULT_SEEDS, Progress, SuccessOptions, default_ks, model_input, prefix_success, run_success,
};
pub use summary::{Rate, Summary, family_name, missing_pairs};
pub use task_set::{SetSizes, Task, TaskKey, TaskSet, TaskSetError, select};
