//! Training: [`train`] runs the stages of a [`crate::config::RunConfig`]
//! over a [`crate::data::EpisodeTensors`], with [`Adam`] and atomic
//! [`checkpoint`]s in the run directory, and resumes where it stopped.
//!
//! Principal types: [`TrainOptions`] -> [`train`] -> [`TrainSummary`]
//! (`trainer.rs`, the loop), with progress [`Event`]s; the run directory's
//! [`RunFile`] / [`RunMeta`] (`run_dir.rs`: `config.toml`, the lock,
//! resuming from the newest readable checkpoint); the schedule
//! (`schedule.rs`: [`stage_steps`], [`stage_at`], [`cosine_lr`], batch rows);
//! one optimiser step and the validation pass (`step.rs`: [`evaluate`]); the
//! typed `metrics.jsonl` lines [`MetricsRecord`] = [`StepMetrics`] |
//! [`EvalMetrics`] (`metrics.rs`, shared with `crate::plot`).

mod adam;
pub mod checkpoint;
pub mod metrics;
mod run_dir;
mod schedule;
mod step;
mod trainer;

pub use adam::{Adam, AdamState};
pub use metrics::{EvalMetrics, MetricsRecord, StepMetrics};
pub use run_dir::{LOCK_FILE, RunFile, RunMeta, dataset_id};
pub use schedule::{cosine_lr, stage_at, stage_breakdown, stage_steps};
pub use step::evaluate;
pub use trainer::{Event, TrainOptions, TrainSummary, cache_spec, train, train_with_cache};
