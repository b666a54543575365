//! The Panda tabletop domain: scene sampling ([`PandaScene`], [`SceneConfig`])
//! and STL task sampling ([`PandaTask`], [`Family`]) following docs/reference.md
//! section 3.
//!
//! Data flow: `(seed, record)` -> [`crate::seed::record_rng`] -> task skeleton
//! (family, formula shape, how many targets and which sit under OR nodes) ->
//! scene objects placed with rejection -> formula with object identities
//! (redrawn while it needs a target the arm cannot reach without contact,
//! [`PandaSolver::unreachable_requirement`]) ->
//! [`vtla::stl::TaskGraph`] for the model and predicate geometry for the
//! expert solver and the evaluation.

mod acceptance;
mod generate;
mod scene;
mod solver;
mod tasks;
#[cfg(test)]
mod test_objects;

pub use acceptance::{MIN_DEMO_DIFFERENCE, VERIFY_CLEARANCE, VERIFY_SWEEP};
pub use generate::{
    Failure, PandaConfig, PandaOutcome, PandaRecord, generate_record, sample_record_task,
};
pub use scene::{
    PandaScene, SceneConfig, SceneError, Skeleton, arm_margin, clears_arm, object_gap,
};
pub use solver::{
    DT, Demonstration, GoalAccess, PandaSolver, Rejection, STEPS, SolveReport, SolverConfig,
};
pub use tasks::{
    CheckedTask, Family, PandaTask, TaskError, goal_predicate, obstacle_predicate, panda_aps,
};
