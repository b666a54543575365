//! What a verified demonstration must also satisfy to be kept: clearance
//! from everything ([`VERIFY_SWEEP`], used by `PandaSolver::verify`) and
//! distinctness from the record's other demonstrations
//! ([`Demonstration::differs_from`], used by `PandaSolver::solve`).

use vtla::robot::SweepOptions;

use super::solver::Demonstration;

/// Clearance (m) that verification demands between the arm's collision
/// geometry (the convex hulls of franka_ros' collision meshes) and every
/// obstacle, the table and the arm itself, along the whole swept trajectory.
pub const VERIFY_CLEARANCE: f64 = 1e-3;

/// The swept check of verification: a state at or within
/// [`VERIFY_CLEARANCE`] (plus the 1 mm resolution) of anything is a collision.
pub const VERIFY_SWEEP: SweepOptions = SweepOptions {
    clearance: VERIFY_CLEARANCE,
    tolerance: 1e-3,
    self_collision: true,
};

/// Kept demonstrations of a record differ by at least this much (rad): the
/// largest joint difference between them over the 65 states.
pub const MIN_DEMO_DIFFERENCE: f64 = 0.05;

impl Demonstration {
    /// The largest absolute joint difference (rad) between the states of
    /// `self` and `other` (`inf` when their lengths differ).
    pub fn max_joint_difference(&self, other: &Demonstration) -> f64 {
        if self.q.len() != other.q.len() {
            return f64::INFINITY;
        }
        self.q
            .iter()
            .zip(&other.q)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
            .fold(0.0, f64::max)
    }

    /// Whether `other` differs from `self` by at least [`MIN_DEMO_DIFFERENCE`].
    pub fn differs_from(&self, other: &Demonstration) -> bool {
        self.max_joint_difference(other) >= MIN_DEMO_DIFFERENCE
    }
}
