//! Evaluation: scoring trajectories against STL tasks.
//!
//! - [`SignalsFile`]: the JSON file of predicate signals read by
//!   `vtla-eval robustness` (`{"traces": [{"<predicate>": [h(0), ...]}, ...]}`),
//!   and [`robustness_json`] that writes results with infinities as strings.
//!
//! - [`PandaScorer`]: exact robustness of a Panda joint trajectory from FK
//!   and the task's predicate table (what an episode stores).
//!
//! Success@K, bootstrap intervals and interventions arrive with the evaluation tool.

mod panda;
mod signals;

pub use panda::{ANTMAZE_REGION_RADIUS, PandaScorer, antmaze_robustness};
pub use signals::{SignalsError, SignalsFile, robustness_json};
