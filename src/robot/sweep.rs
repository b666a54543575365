//! [`SweepChecker`]: collision checks over a whole trajectory, continuous
//! between states (conservative advancement), so nothing tunnels through an
//! obstacle between two steps.

use super::chain::Chain;
use super::collision::CollisionModel;
use super::error::Result;
use super::math::Real;
use super::obstacle::Obstacle;

/// Options of [`SweepChecker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepOptions {
    /// A state counts as colliding when a distance is at or below this (m)
    /// (default: 0.0).
    pub clearance: Real,
    /// Resolution (m): the check reports a hit when a distance is within
    /// `clearance + tolerance`, which bounds the number of evaluations
    /// (default: 1e-3).
    pub tolerance: Real,
    /// Also check self-collision (default: true).
    pub self_collision: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            clearance: 0.0,
            tolerance: 1e-3,
            self_collision: true,
        }
    }
}

/// What a trajectory hit.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum HitKind {
    /// Obstacle index `obstacle`, touched by `link`.
    Obstacle {
        /// Index into the obstacle slice.
        obstacle: usize,
        /// The link.
        link: usize,
    },
    /// Two links of the arm.
    SelfCollision {
        /// First link.
        a: usize,
        /// Second link.
        b: usize,
    },
}

/// The first contact along a trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// The segment starts at state `step` (ends at `step + 1`).
    pub step: usize,
    /// Fraction of the segment, in [0, 1], at which the contact was found.
    pub s: Real,
    /// What was touched.
    pub kind: HitKind,
    /// The distance found there (<= clearance + tolerance).
    pub distance: Real,
}

/// Result of [`SweepChecker::check`].
#[derive(Debug, Clone, PartialEq)]
pub struct SweepReport {
    /// The first contact, if any.
    pub first_hit: Option<Hit>,
    /// Smallest distance seen at the evaluated configurations (obstacles and self).
    pub min_distance: Real,
    /// Number of configurations evaluated.
    pub evaluations: usize,
}

/// Checks trajectories of `chain` against static obstacles.
///
/// Between two states the configuration is taken to move linearly in joint
/// space (as `q_{t+1} = q_t + u_t dt` does). Every point of the arm then moves
/// at most `M = sum_k |dq_k| lever_k` per unit of the segment parameter `s`
/// ([`Chain::lever_bound`]), so no contact can occur before `s + (d - clearance) / M`
/// when the distance at `s` is `d` (`2 M` for self-collision, both links
/// moving). The checker advances by that amount until the segment ends or a
/// distance falls within `clearance + tolerance`.
#[derive(Debug, Clone)]
pub struct SweepChecker<'a> {
    chain: &'a Chain,
    model: &'a CollisionModel,
    lever: Vec<Real>,
    options: SweepOptions,
}

impl<'a> SweepChecker<'a> {
    /// A checker for `chain` with collision geometry `model` (of the same robot).
    pub fn new(chain: &'a Chain, model: &'a CollisionModel, options: SweepOptions) -> Self {
        let lever = (0..chain.dof())
            .map(|k| chain.lever_bound(k, model.link_radius()))
            .collect();
        Self {
            chain,
            model,
            lever,
            options,
        }
    }

    /// Distance and what it is to, at one configuration.
    fn evaluate(
        &self,
        q: &[Real],
        obstacles: &[Obstacle],
    ) -> Result<(Real, Real, Option<HitKind>, Option<HitKind>)> {
        let frames = self.chain.fk(q)?;
        let mut d_obs = Real::INFINITY;
        let mut what_obs = None;
        for (i, o) in obstacles.iter().enumerate() {
            if let Ok(p) = self.model.distance(&frames, o)
                && p.distance < d_obs
            {
                d_obs = p.distance;
                what_obs = Some(HitKind::Obstacle {
                    obstacle: i,
                    link: p.link,
                });
            }
        }
        let (mut d_self, mut what_self) = (Real::INFINITY, None);
        if self.options.self_collision
            && let Some(p) = self.model.self_distance(&frames)
        {
            d_self = p.distance;
            what_self = Some(HitKind::SelfCollision {
                a: p.links.0,
                b: p.links.1,
            });
        }
        Ok((d_obs, d_self, what_obs, what_self))
    }

    /// Checks the states `qs` and the motion between consecutive ones.
    pub fn check<Q: AsRef<[Real]>>(&self, qs: &[Q], obstacles: &[Obstacle]) -> Result<SweepReport> {
        let limit = self.options.clearance + self.options.tolerance;
        let mut report = SweepReport {
            first_hit: None,
            min_distance: Real::INFINITY,
            evaluations: 0,
        };
        let dof = self.chain.dof();
        let mut q = vec![0.0; dof];
        let segments = qs.len().saturating_sub(1).max(usize::from(!qs.is_empty()));
        for step in 0..segments {
            let a = qs[step].as_ref();
            let b = if step + 1 < qs.len() {
                qs[step + 1].as_ref()
            } else {
                a
            };
            let m: Real = (0..dof).map(|k| (b[k] - a[k]).abs() * self.lever[k]).sum();
            let mut s: Real = 0.0;
            loop {
                for k in 0..dof {
                    q[k] = a[k] + s * (b[k] - a[k]);
                }
                let (d_obs, d_self, what_obs, what_self) = self.evaluate(&q, obstacles)?;
                report.evaluations += 1;
                report.min_distance = report.min_distance.min(d_obs).min(d_self);
                let hit = if d_obs <= limit {
                    what_obs.map(|k| (k, d_obs))
                } else if d_self <= limit {
                    what_self.map(|k| (k, d_self))
                } else {
                    None
                };
                if let Some((kind, distance)) = hit {
                    report.first_hit = Some(Hit {
                        step,
                        s,
                        kind,
                        distance,
                    });
                    return Ok(report);
                }
                if s >= 1.0 || m == 0.0 {
                    break;
                }
                let free = ((d_obs - self.options.clearance) / m)
                    .min((d_self - self.options.clearance) / (2.0 * m));
                s = (s + free.max(self.options.tolerance / (2.0 * m))).min(1.0);
            }
        }
        Ok(report)
    }
}
