//! What a verified demonstration must also satisfy to be kept: clearance
//! from everything ([`VERIFY_SWEEP`], the motion verdict of the core scorer
//! [`vtla::eval::PandaScorer::check_motion`] that `PandaSolver::verify`
//! calls) and distinctness from the record's other demonstrations
//! ([`Demonstration::differs_from`], used by `PandaSolver::solve`).

pub use vtla::eval::{VERIFY_CLEARANCE, VERIFY_SWEEP};

use super::solver::Demonstration;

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
