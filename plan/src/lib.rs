//! Planning in a user's own scene (`vtla-plan`): a checked scene file
//! ([`vtla_datagen::scene_file::Scene`]) and a trained run
//! ([`vtla_learn::Policy`]) in, the best verified, executable plans out.
//!
//! This crate is the top floor of the workspace: it joins the learning crate
//! (the model, the scorer, the strict verdict) with the generator's scene
//! checks and episode writer, which `vtla-learn` itself never depends on.
//!
//! Stages ([`plan`], each timed in [`StageTimes`]):
//! 1. `render`: the scene written by the dataset's own episode writer
//!    ([`vtla_datagen::scene_file::write_scene_episode`], the run's palette
//!    and image size) and read back, so the model sees exactly what a
//!    datagen record of this scene would show it (views, graph, tokens,
//!    start state);
//! 2. `sample`: `K` candidates ([`vtla_learn::Policy::sample_input`],
//!    nested prefixes, one seed);
//! 3. `score`: each made executable by the scorer
//!    ([`vtla_learn::eval::TaskScorer::prepare`]: Panda projected onto the
//!    start, `q_{t+1} = q_t + u_t dt`, `|u| <= 1` rad/s and the joint limits
//!    unless [`PlanOptions::raw`]) and scored with the exact scorer;
//! 4. `strict`: the strict verdict of every formula-satisfying candidate
//!    ([`vtla_learn::eval::TaskScorer::strict`]: Panda the generator's
//!    motion verification with real-hull swept collisions, AntMaze the path
//!    tracked closed loop by the rapier ant), with its reasons;
//! 5. ranking: passing candidates first, then by robustness (ties by
//!    sampling order).
//!
//! [`write_outputs`] writes `plan.mcap` (the dataset's episode format, the
//! top plans as demonstrations 0..N-1; AntMaze: the executed rollouts) with
//! an `index.json` (so the directory opens as a one-record dataset),
//! `plan.json` (deterministic: same inputs and seed, same bytes) and
//! [`write_timing`] `plan.timing.json` (the wall-clock seconds per stage,
//! apart because they are not deterministic). Errors are [`PlanError`].

mod error;
mod output;
mod pipeline;

pub use error::{PlanError, Result};
pub use output::{PLAN_JSON, PLAN_MCAP, PLAN_TIMING, PlanSummary, write_outputs, write_timing};
pub use pipeline::{Candidate, Outcome, PlanOptions, Planned, StageTimes, plan, run_palette};
