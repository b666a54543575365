//! Evaluation: scoring trajectories against STL tasks.
//!
//! - [`SignalsFile`]: the JSON file of predicate signals read by
//!   `vtla-eval robustness` (`{"traces": [{"<predicate>": [h(0), ...]}, ...]}`),
//!   and [`robustness_json`] that writes results with infinities as strings.
//!
//! Success@K, bootstrap intervals and interventions arrive with the trainer.

mod signals;

pub use signals::{SignalsError, SignalsFile, robustness_json};
