//! Training: [`train`] runs the stages of a [`crate::config::RunConfig`]
//! over a [`crate::data::EpisodeTensors`], with [`Adam`] and atomic
//! [`checkpoint`]s in the run directory, and resumes where it stopped.

mod adam;
pub mod checkpoint;
mod trainer;

pub use adam::{Adam, AdamState};
pub use trainer::{
    EvalMetrics, Event, RunFile, RunMeta, StepMetrics, TrainOptions, TrainSummary, cache_spec,
    cosine_lr, dataset_id, evaluate, stage_steps, train, train_with_cache,
};
