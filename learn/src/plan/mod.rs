//! Planning in a user's own scene (`vtla-plan`): a checked scene file
//! ([`vtla_datagen::scene_file::Scene`]) and a trained run in, the best
//! verified, executable plans out.
//!
//! Stages ([`plan`], each timed in [`StageTimes`]):
//! 1. `render`: the scene written by the dataset's own episode writer
//!    ([`vtla_datagen::scene_file::write_scene_episode`], the run's palette
//!    and image size) and read back, so the model sees exactly what a
//!    datagen record of this scene would show it (views, graph, tokens,
//!    start state);
//! 2. `sample`: `K` candidates ([`crate::Generator::sample_input`], nested
//!    prefixes, one seed);
//! 3. `score`: each made executable ([`MakeExecutable`], the seam where a
//!    projection of the raw sample plugs in; today [`AsSampled`]) and scored
//!    with the exact scorer ([`crate::eval::TaskScorer::robustness`]);
//! 4. `strict`: the strict verdict of every formula-satisfying candidate
//!    ([`crate::eval::TaskScorer::strict_verdict`]: Panda motion limits and
//!    real-hull swept collisions, AntMaze execution in the rapier ant), with
//!    the reason of each failure;
//! 5. ranking: executable candidates first, then by robustness (ties by
//!    sampling order).
//!
//! [`write_outputs`] writes `plan.mcap` (the dataset's episode format, the
//! top plans as demonstrations 0..N-1) with an `index.json` (so the
//! directory opens as a one-record dataset), `plan.json` (deterministic:
//! same inputs and seed, same bytes) and `plan.timing.json` (the wall-clock
//! seconds per stage, apart because they are not deterministic).

mod output;
mod pipeline;

pub use output::{PLAN_JSON, PLAN_MCAP, PLAN_TIMING, PlanSummary, write_outputs, write_timing};
pub use pipeline::{
    AsSampled, Candidate, MakeExecutable, PlanOptions, Planned, StageTimes, Verdict, plan,
};
