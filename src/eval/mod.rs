//! Evaluation: the scorers that decide whether a trajectory succeeds, shared
//! by the generator's verification (`vtla-datagen`) and by evaluation.
//!
//! - [`PandaScorer`]: exact robustness of a Panda joint trajectory from FK
//!   and the task's predicate table (what an episode stores), and the
//!   separate motion verdict ([`PandaScorer::check_motion`]: start `q_0`,
//!   `q_{t+1} = q_t + u_t dt`, `|u| <= 1`, joint limits, swept collisions
//!   with [`VERIFY_CLEARANCE`]) that returns the clearance or a
//!   [`MotionViolation`] (its key: [`MotionReason`]); [`PandaScorer::score`]
//!   runs both on an episode record.
//! - [`project_panda`] (`feasible.rs`): a raw Panda sample made executable
//!   by construction (rate limit, joint limits, controls from the states).
//! - [`antmaze_robustness`]: exact robustness of an AntMaze torso xy path
//!   (region discs, [`antmaze_signals`]). Executing candidate actions in the
//!   simulated ant lives with the ant, in `vtla_sim::antmaze::execute`.
//! - [`SignalsFile`]: the JSON file of predicate signals read by
//!   `vtla-eval robustness` (`{"traces": [{"<predicate>": [h(0), ...]}, ...]}`),
//!   and [`robustness_json`] that writes results with infinities as strings;
//!   [`RobustnessArgs`]: the `robustness` command of the `vtla` and
//!   `vtla-eval` binaries, flags and all ([`RobustnessArgs::run`]).
//!
//! Success@K, bootstrap intervals and interventions arrive with the evaluation tool.

mod antmaze;
mod feasible;
mod panda;
mod signals;

pub use antmaze::{ANTMAZE_REGION_RADIUS, antmaze_robustness, antmaze_signals};
pub use feasible::{PandaMotion, project_panda};
pub use panda::{
    MOTION_TOLERANCE, MotionReason, MotionViolation, PANDA_DT, PANDA_MAX_CONTROL, PANDA_STEPS,
    PandaScore, PandaScorer, VERIFY_CLEARANCE, VERIFY_SWEEP, panda_obstacles,
};
pub use signals::{RobustnessArgs, RobustnessError, SignalsError, SignalsFile, robustness_json};
