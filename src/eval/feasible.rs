//! [`project_panda`]: the projection of a raw Panda sample onto the
//! trajectories the motion verdict accepts apart from collisions, so that a
//! generated plan is executable by construction (start, controls, joint
//! limits and the integration `q_{t+1} = q_t + u_t dt` hold exactly).
//!
//! Per step `t = 0..T`, from the projected state `q_t` (`q_0` = the task's
//! start) and the raw next state `r_{t+1}`, joint by joint:
//!
//! 1. if `r_{t+1}` is finite, within `PANDA_MAX_CONTROL dt` of `q_t` and
//!    within the joint's limits, it is kept as it is (so a feasible
//!    trajectory comes back unchanged, bit for bit in `q`);
//! 2. otherwise the step is rate-limited: `u = clamp((r_{t+1} - q_t) / dt,
//!    -1, 1)` (a non-finite `r` holds the joint: `u = 0`), further clamped so
//!    that `q_t + u dt` stays within the limits, and `q_{t+1} = q_t + u dt`
//!    (clamped into the limits once more against rounding);
//! 3. the control is recomputed from the projected states, `u_t = clamp((q_{t+1}
//!    - q_t) / dt, -1, 1)`: it differs from `(q_{t+1} - q_t) / dt` by rounding
//!    only (far below the verdict's [`super::MOTION_TOLERANCE`]).
//!
//! The raw controls of a sample are not used: the states carry the plan, and
//! the controls are whatever moves the arm from one projected state to the
//! next. Collisions are not projected away; the verdict still checks them.

use crate::robot::JointLimits;

use super::panda::{PANDA_DT, PANDA_MAX_CONTROL};

/// A Panda motion: `T + 1` states and `T` controls.
#[derive(Clone, Debug, PartialEq)]
pub struct PandaMotion {
    /// States `q_0 ..= q_T` (rad).
    pub q: Vec<[f64; 7]>,
    /// Controls `u_0 .. u_{T-1}` (rad/s).
    pub u: Vec<[f64; 7]>,
}

/// Projects the raw next states `raw` (`r_1 ..= r_T`, e.g. the `q` channels
/// of a generated sample) from the start `start` onto the executable
/// motions (module docs). `limits` are the seven joints' position limits
/// (`Chain::limits` of the arm); `start` is expected within them (the task's
/// start is) and is not moved.
pub fn project_panda(start: &[f64; 7], raw: &[[f64; 7]], limits: &[JointLimits]) -> PandaMotion {
    let step = PANDA_MAX_CONTROL * PANDA_DT;
    let mut q = Vec::with_capacity(raw.len() + 1);
    let mut u = Vec::with_capacity(raw.len());
    let mut last = *start;
    q.push(last);
    for r in raw {
        let mut next = [0.0; 7];
        let mut ut = [0.0; 7];
        for j in 0..7 {
            let (lo, hi) = limits
                .get(j)
                .map_or((f64::NEG_INFINITY, f64::INFINITY), |l| (l.lower, l.upper));
            let a = last[j];
            let b = r[j];
            next[j] = if b.is_finite() && (b - a).abs() <= step + 1e-12 && (lo..=hi).contains(&b) {
                b
            } else {
                let v = if b.is_finite() {
                    ((b - a) / PANDA_DT).clamp(-PANDA_MAX_CONTROL, PANDA_MAX_CONTROL)
                } else {
                    0.0
                };
                // Within the limits: the largest speed towards each bound.
                let v = v.clamp(
                    ((lo - a) / PANDA_DT).min(0.0),
                    ((hi - a) / PANDA_DT).max(0.0),
                );
                (a + v * PANDA_DT).clamp(lo, hi)
            };
            ut[j] = ((next[j] - a) / PANDA_DT).clamp(-PANDA_MAX_CONTROL, PANDA_MAX_CONTROL);
        }
        q.push(next);
        u.push(ut);
        last = next;
    }
    PandaMotion { q, u }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Vec<JointLimits> {
        (0..7)
            .map(|_| JointLimits {
                lower: -1.0,
                upper: 1.0,
                velocity: 2.0,
                effort: 1.0,
            })
            .collect()
    }

    /// By hand: from 0, a raw jump to 0.3 becomes one step of 0.05 at 1
    /// rad/s; a NaN holds; a raw point beyond the upper limit 1 from 0.98
    /// stops at the limit with u = 0.02 / 0.05 = 0.4.
    #[test]
    fn a_jump_is_rate_limited_a_nan_holds_and_a_limit_stops() {
        let l = limits();
        let mut start = [0.0; 7];
        start[2] = 0.98;
        let mut r = [0.0; 7];
        r[0] = 0.3;
        r[1] = f64::NAN;
        r[2] = 5.0;
        let m = project_panda(&start, &[r], &l);
        assert_eq!(m.q[0], start);
        assert!((m.q[1][0] - 0.05).abs() < 1e-15);
        assert!((m.u[0][0] - 1.0).abs() < 1e-12);
        assert_eq!(m.q[1][1], 0.0);
        assert_eq!(m.u[0][1], 0.0);
        assert_eq!(m.q[1][2], 1.0);
        assert!((m.u[0][2] - 0.4).abs() < 1e-12);
    }
}
