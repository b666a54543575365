//! [`PandaScorer`]: the one judge of a Panda joint trajectory, shared by the
//! generator's verification (`vtla_datagen::panda::PandaSolver::verify`) and
//! by evaluation. Two separate verdicts:
//!
//! - **robustness** ([`PandaScorer::robustness`]): exact STL robustness of the
//!   task formula from forward kinematics and the reference predicates
//!   (docs/reference.md section 2): goal `ap_type 0` = [`PandaGoal`] on the flange
//!   (link8) and the link8 -> link7 axis, obstacle `ap_type 1` =
//!   [`panda_obstacle`] on the flange. The predicates come from the task's
//!   [`ApTable`] (name -> kind and object), so the scorer needs nothing but
//!   what an episode stores;
//! - **motion** ([`PandaScorer::check_motion`]), the generator's own
//!   verification: the start `q_0` is the task's (within
//!   [`MOTION_TOLERANCE`]), the states integrate the controls
//!   (`q_{t+1} = q_t + u_t dt` at [`PANDA_DT`], within [`MOTION_TOLERANCE`]), controls
//!   `|u| <= 1` rad/s ([`PANDA_MAX_CONTROL`], the task's bound, so no state
//!   moves faster; the URDF's velocity limits are looser), joint position
//!   limits, and the swept collision check of the arm's real collision
//!   geometry (the convex hulls of franka_ros' collision meshes) against the
//!   scene's obstacle spheres, the table and itself, with
//!   [`VERIFY_CLEARANCE`] to spare at the resolution of [`VERIFY_SWEEP`].
//!   It returns the clearance or the first [`MotionViolation`], whose
//!   [`MotionReason`] is a key; [`PandaScorer::motion_reasons`] lists every
//!   failing check.
//!
//! A trajectory is 65 states `q_0..q_64` and 64 controls `u_0..u_63`.
//! [`PandaScorer::project`] turns a raw sample into one that passes every
//! check but the swept one by construction ([`super::project_panda`]).
//! [`PandaScorer::score`] runs both verdicts on a record read from an
//! episode.
//!
//! ```
//! use vtla::eval::{PandaScorer, PANDA_STEPS};
//! use vtla::robot::PANDA_Q0;
//! use vtla::stl::{ApTable, Formula};
//! let scorer = PandaScorer::new()?;
//! // Standing still at q0 in an empty scene: no collision, and `True` holds.
//! let q = vec![PANDA_Q0; PANDA_STEPS + 1];
//! let u = vec![[0.0; 7]; PANDA_STEPS];
//! let clearance = scorer.check_motion(&PANDA_Q0, &q, &u, &[]).expect("q0 is clear");
//! assert!(clearance > 0.0);
//! assert_eq!(scorer.robustness(&Formula::True, &ApTable::new(), &q), f64::INFINITY);
//! # Ok::<(), vtla::robot::RobotError>(())
//! ```

use std::collections::BTreeMap;

use nalgebra::{Point3, Vector3};

use crate::episode::RecordMsg;
use crate::robot::{
    Chain, CollisionModel, CollisionOptions, Hit, HitKind, Obstacle, Pose, Robot, RobotError,
    SweepChecker, SweepOptions, panda_base,
};
use crate::scene::{ObjectRole, SceneObject};
use crate::stl::predicate::{PandaGoal, panda_obstacle};
use crate::stl::{ApTable, ApType, Formula, Monitor};

use super::feasible::{PandaMotion, project_panda};

/// Seconds per control step of a Panda trajectory (docs/reference.md section 3).
pub const PANDA_DT: f64 = 0.05;

/// Controls per Panda trajectory (65 states).
pub const PANDA_STEPS: usize = 64;

/// Largest joint speed a control may ask for (rad/s; `u = tanh(u_raw)`).
pub const PANDA_MAX_CONTROL: f64 = 1.0;

/// Clearance (m) that the motion check demands between the arm's collision
/// geometry and every obstacle, the table and the arm itself, along the whole
/// swept trajectory.
pub const VERIFY_CLEARANCE: f64 = 1e-3;

/// The swept check of [`PandaScorer::check_motion`]: a state at or within
/// [`VERIFY_CLEARANCE`] (plus the 1 mm resolution) of anything is a collision.
pub const VERIFY_SWEEP: SweepOptions = SweepOptions {
    clearance: VERIFY_CLEARANCE,
    tolerance: 1e-3,
    self_collision: true,
};

/// Tolerance of the motion verdict's equalities: the start `q_0` and the
/// integration `q_{t+1} = q_t + u_t dt`, per joint (rad).
pub const MOTION_TOLERANCE: f64 = 1e-6;

/// Why a Panda motion fails the verdict, as a key: the reasons counted in
/// evaluation's `tasks.jsonl`, `summary.json` and `report.md`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum MotionReason {
    /// Not one more state than controls.
    Shape,
    /// `q_0` is not the task's start (beyond [`MOTION_TOLERANCE`]).
    Start,
    /// `q_{t+1} != q_t + u_t dt` (beyond [`MOTION_TOLERANCE`]).
    Consistency,
    /// A control above [`PANDA_MAX_CONTROL`] or not finite.
    Control,
    /// A state outside the joint position limits.
    JointLimit,
    /// The swept arm touches an obstacle or the table.
    Collision,
    /// The swept arm touches itself.
    SelfCollision,
    /// The swept check could not run (forward kinematics rejected a state).
    Kinematics,
}

impl MotionReason {
    /// The reason's key (its serde name), e.g. `joint_limit`.
    pub fn key(self) -> &'static str {
        match self {
            MotionReason::Shape => "shape",
            MotionReason::Start => "start",
            MotionReason::Consistency => "consistency",
            MotionReason::Control => "control",
            MotionReason::JointLimit => "joint_limit",
            MotionReason::Collision => "collision",
            MotionReason::SelfCollision => "self_collision",
            MotionReason::Kinematics => "kinematics",
        }
    }
}

/// Why a Panda motion fails [`PandaScorer::check_motion`]: the first
/// violation found, in the order the checks run (shape, start, consistency,
/// controls, joint limits, collisions).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MotionViolation {
    /// The states are not one more than the controls.
    #[error("{states} states for {controls} controls (want one more state than controls)")]
    Shape {
        /// Number of states given.
        states: usize,
        /// Number of controls given.
        controls: usize,
    },
    /// `q_0` differs from the task's start by more than [`MOTION_TOLERANCE`].
    #[error("q_0 of joint {joint} is {value}, the start is {start}")]
    Start {
        /// Joint index (0-based).
        joint: usize,
        /// `q_0` of that joint.
        value: f64,
        /// The start of that joint.
        start: f64,
    },
    /// `q_{t+1}` differs from `q_t + u_t dt` by more than [`MOTION_TOLERANCE`].
    #[error("q_{{{}}} of joint {joint} is {error} rad from q_{step} + u_{step} dt", step + 1)]
    Consistency {
        /// Control index `t`.
        step: usize,
        /// Joint index (0-based).
        joint: usize,
        /// `q_{t+1} - (q_t + u_t dt)` (NaN when a value is not finite).
        error: f64,
    },
    /// A joint position limit ([`Chain::check_limits`]).
    #[error(transparent)]
    Limits(RobotError),
    /// A control above [`PANDA_MAX_CONTROL`] (or not finite).
    #[error("control {step} of joint {joint} is {value} rad/s (limit 1 rad/s)")]
    Control {
        /// Control index.
        step: usize,
        /// Joint index (0-based).
        joint: usize,
        /// The control value.
        value: f64,
    },
    /// The swept check found a contact (or a distance within the clearance).
    #[error("{:?} at step {}", .0.kind, .0.step)]
    Collision(Hit),
    /// The swept check could not run (forward kinematics rejected a state).
    #[error("swept collision check failed")]
    Sweep(#[source] RobotError),
}

impl MotionViolation {
    /// A short label: `limits` (shape, start, consistency, limits, controls)
    /// or `collision`.
    pub fn kind(&self) -> &'static str {
        match self {
            MotionViolation::Shape { .. }
            | MotionViolation::Start { .. }
            | MotionViolation::Consistency { .. }
            | MotionViolation::Limits(_)
            | MotionViolation::Control { .. } => "limits",
            MotionViolation::Collision(_) | MotionViolation::Sweep(_) => "collision",
        }
    }

    /// The violation's [`MotionReason`].
    pub fn reason(&self) -> MotionReason {
        match self {
            MotionViolation::Shape { .. } => MotionReason::Shape,
            MotionViolation::Start { .. } => MotionReason::Start,
            MotionViolation::Consistency { .. } => MotionReason::Consistency,
            MotionViolation::Limits(_) => MotionReason::JointLimit,
            MotionViolation::Control { .. } => MotionReason::Control,
            MotionViolation::Collision(Hit {
                kind: HitKind::SelfCollision { .. },
                ..
            }) => MotionReason::SelfCollision,
            MotionViolation::Collision(_) => MotionReason::Collision,
            MotionViolation::Sweep(_) => MotionReason::Kinematics,
        }
    }
}

/// Both verdicts of [`PandaScorer::score`].
#[derive(Debug)]
pub struct PandaScore {
    /// Exact robustness of the formula at t = 0 (success is `> 0`).
    pub robustness: f64,
    /// The clearance (m) of the swept trajectory, or the first violation.
    pub motion: Result<f64, MotionViolation>,
}

impl PandaScore {
    /// Whether the trajectory satisfies the task and moves legally.
    pub fn success(&self) -> bool {
        self.robustness > 0.0 && self.motion.is_ok()
    }
}

/// The obstacles a Panda trajectory must not touch: the spheres of the
/// scene's obstacle objects (centre, radius `size`) and the table
/// ([`Obstacle::panda_table`]), last.
pub fn panda_obstacles(objects: &[SceneObject]) -> Vec<Obstacle> {
    let mut obs: Vec<Obstacle> = objects
        .iter()
        .filter(|o| o.role == ObjectRole::Obstacle)
        .map(|o| Obstacle::sphere(Point3::from(o.centre), o.size))
        .collect();
    obs.push(Obstacle::panda_table());
    obs
}

/// FK + predicates + exact STL robustness, and the motion check, for the Panda.
#[derive(Debug, Clone)]
pub struct PandaScorer {
    chain: Chain,
    collision: CollisionModel,
    base: Pose,
    link7: usize,
    link8: usize,
}

impl PandaScorer {
    /// The scorer of the embedded Panda URDF and its collision hulls.
    pub fn new() -> Result<PandaScorer, RobotError> {
        let robot = Robot::panda()?;
        let chain = robot.panda_arm_chain()?;
        let collision = CollisionModel::new(&robot, &chain, &CollisionOptions::panda())?;
        Ok(PandaScorer {
            link7: chain.link_index("panda_link7")?,
            link8: chain.link_index("panda_link8")?,
            base: panda_base(),
            chain,
            collision,
        })
    }

    /// The arm's kinematic chain (root frame at [`panda_base`]).
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The projection ([`project_panda`]) of the raw next states `raw` from
    /// `start` within the arm's joint limits: states and controls that pass
    /// every check of [`Self::check_motion`] but the swept one.
    pub fn project(&self, start: &[f64; 7], raw: &[[f64; 7]]) -> PandaMotion {
        project_panda(start, raw, self.chain.limits())
    }

    /// The arm's collision geometry.
    pub fn collision(&self) -> &CollisionModel {
        &self.collision
    }

    /// Per-step predicate values `h(q_t)` of every predicate in `aps`.
    /// A predicate without an object (or a configuration FK rejects) reads
    /// `-inf` at that step.
    pub fn signals(&self, aps: &ApTable, q: &[[f64; 7]]) -> BTreeMap<String, Vec<f64>> {
        let mut frames = vec![Pose::identity(); self.chain.num_links()];
        let mut cols: BTreeMap<String, Vec<f64>> = aps
            .keys()
            .map(|k| (k.clone(), Vec::with_capacity(q.len())))
            .collect();
        for qt in q {
            let ok = self.chain.fk_into(qt, &mut frames).is_ok();
            let flange = (self.base * frames[self.link8]).translation.vector;
            let link7 = (self.base * frames[self.link7]).translation.vector;
            for (name, ap) in aps {
                let h = match (&ap.object, ok) {
                    (Some(o), true) => {
                        let c = Vector3::from(o.centre);
                        match ap.ap_type {
                            ApType::Obstacle => panda_obstacle(&flange, &c, o.size).0,
                            ApType::Reach => PandaGoal {
                                centre: c,
                                half_size: o.size,
                            }
                            .value(&flange, &link7),
                        }
                    }
                    _ => f64::NEG_INFINITY,
                };
                if let Some(col) = cols.get_mut(name) {
                    col.push(h);
                }
            }
        }
        cols
    }

    /// Exact robustness at t = 0 of `formula` on the states `q` (success is
    /// `> 0`); `-inf` when the formula names a predicate `aps` lacks.
    pub fn robustness(&self, formula: &Formula, aps: &ApTable, q: &[[f64; 7]]) -> f64 {
        let monitor = Monitor::<f64>::new(formula);
        match monitor.trace_from_columns(&self.signals(aps, q)) {
            Ok(trace) => monitor.robustness(&trace),
            Err(_) => f64::NEG_INFINITY,
        }
    }

    /// The motion verdict of states `q` (65 for a full trajectory) and
    /// controls `u` (one fewer) from the task's start `start` among the scene
    /// `objects` (only obstacles matter, see [`panda_obstacles`]), the checks
    /// the generator's demonstrations pass, in this order: `q_0 = start` and
    /// `q_{t+1} = q_t + u_t dt` ([`PANDA_DT`]) within [`MOTION_TOLERANCE`],
    /// `|u| <= 1` rad/s ([`PANDA_MAX_CONTROL`], the task's bound, tighter than
    /// the URDF's velocity limits), the joint position limits, then the swept
    /// collision check ([`VERIFY_SWEEP`]). `Ok` carries the smallest distance
    /// of the arm to the obstacles, the table and itself over the swept
    /// trajectory (m); `Err` the first violation.
    pub fn check_motion(
        &self,
        start: &[f64; 7],
        q: &[[f64; 7]],
        u: &[[f64; 7]],
        objects: &[SceneObject],
    ) -> Result<f64, MotionViolation> {
        self.check_motion_among(start, q, u, &panda_obstacles(objects))
    }

    /// [`Self::check_motion`] against explicit `obstacles`.
    pub fn check_motion_among(
        &self,
        start: &[f64; 7],
        q: &[[f64; 7]],
        u: &[[f64; 7]],
        obstacles: &[Obstacle],
    ) -> Result<f64, MotionViolation> {
        self.kinematic_violations(start, q, u, true)
            .into_iter()
            .next()
            .map_or(Ok(()), Err)?;
        self.sweep(q, obstacles)
    }

    /// Every reason (sorted, once each) for which [`Self::check_motion`]
    /// rejects the motion: unlike it, all the checks run (the swept check
    /// too, unless the shape is wrong). Empty when the motion passes.
    pub fn motion_reasons(
        &self,
        start: &[f64; 7],
        q: &[[f64; 7]],
        u: &[[f64; 7]],
        objects: &[SceneObject],
    ) -> Vec<MotionReason> {
        let mut reasons: Vec<MotionReason> = self
            .kinematic_violations(start, q, u, false)
            .iter()
            .map(MotionViolation::reason)
            .collect();
        if !reasons.contains(&MotionReason::Shape)
            && let Err(v) = self.sweep(q, &panda_obstacles(objects))
        {
            reasons.push(v.reason());
        }
        reasons.sort_unstable();
        reasons.dedup();
        reasons
    }

    /// The checks before the swept one, in [`Self::check_motion`]'s order:
    /// the first violation of each (only the first of all with `first`).
    fn kinematic_violations(
        &self,
        start: &[f64; 7],
        q: &[[f64; 7]],
        u: &[[f64; 7]],
        first: bool,
    ) -> Vec<MotionViolation> {
        let mut out = Vec::new();
        if q.len() != u.len() + 1 {
            out.push(MotionViolation::Shape {
                states: q.len(),
                controls: u.len(),
            });
            return out;
        }
        let close = |a: f64, b: f64| (a - b).abs() <= MOTION_TOLERANCE;
        if let Some(joint) = (0..7).find(|&j| !close(q[0][j], start[j])) {
            out.push(MotionViolation::Start {
                joint,
                value: q[0][joint],
                start: start[joint],
            });
            if first {
                return out;
            }
        }
        let consistency = u.iter().enumerate().find_map(|(step, ut)| {
            (0..7).find_map(|joint| {
                let error = q[step + 1][joint] - (q[step][joint] + ut[joint] * PANDA_DT);
                (error.is_nan() || error.abs() > MOTION_TOLERANCE)
                    .then_some(MotionViolation::Consistency { step, joint, error })
            })
        });
        if let Some(v) = consistency {
            out.push(v);
            if first {
                return out;
            }
        }
        let control = u.iter().enumerate().find_map(|(step, ut)| {
            ut.iter()
                .position(|v| v.is_nan() || v.abs() > PANDA_MAX_CONTROL)
                .map(|joint| MotionViolation::Control {
                    step,
                    joint,
                    value: ut[joint],
                })
        });
        if let Some(v) = control {
            out.push(v);
            if first {
                return out;
            }
        }
        if let Some(e) = q.iter().find_map(|qt| self.chain.check_limits(qt).err()) {
            out.push(MotionViolation::Limits(e));
        }
        out
    }

    /// The swept collision check ([`VERIFY_SWEEP`]) of the states `q`.
    fn sweep(&self, q: &[[f64; 7]], obstacles: &[Obstacle]) -> Result<f64, MotionViolation> {
        let sweep = SweepChecker::new(&self.chain, &self.collision, VERIFY_SWEEP);
        let report = sweep.check(q, obstacles).map_err(MotionViolation::Sweep)?;
        match report.first_hit {
            Some(hit) => Err(MotionViolation::Collision(hit)),
            None => Ok(report.min_distance),
        }
    }

    /// Both verdicts of states `q` and controls `u` on the task of an episode
    /// record (its formula, predicate table and scene objects), e.g.
    /// `scorer.score(&episode.record, &q, &u)`.
    /// The start is `q[0]` itself (an episode stores no other); use
    /// [`Self::check_motion`] to hold a candidate to the task's start.
    pub fn score(&self, record: &RecordMsg, q: &[[f64; 7]], u: &[[f64; 7]]) -> PandaScore {
        let start = q.first().copied().unwrap_or([f64::NAN; 7]);
        PandaScore {
            robustness: self.robustness(&record.formula_json, &record.aps, q),
            motion: self.check_motion(&start, q, u, &record.objects),
        }
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::FRAC_PI_2;

    use nalgebra::{Matrix4, Vector4};

    use super::*;
    use crate::robot::PANDA_Q0;
    use crate::scene::Shape;
    use crate::stl::ApInfo;

    /// Flange (link8) and link7 origins in the world, from Franka's published
    /// modified-DH table (Craig convention: `Rot_x(alpha) Trans_x(a)
    /// Rot_z(q) Trans_z(d)` per joint, then the flange 0.107 m along z7) and
    /// the base at (0, 0, 0.6): independent of the URDF and of [`Chain`].
    fn dh_flange_link7(q: &[f64; 7]) -> (Vector3<f64>, Vector3<f64>) {
        let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
        let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
        let alpha = [
            0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2,
        ];
        let mut t = Matrix4::new_translation(&Vector3::new(0.0, 0.0, 0.6));
        for i in 0..7 {
            let (sa, ca) = alpha[i].sin_cos();
            let (sq, cq) = q[i].sin_cos();
            #[rustfmt::skip]
            let step = Matrix4::new(
                cq, -sq, 0.0, a[i],
                sq * ca, cq * ca, -sa, -sa * d[i],
                sq * sa, cq * sa, ca, ca * d[i],
                0.0, 0.0, 0.0, 1.0,
            );
            t *= step;
        }
        let link7 = (t * Vector4::new(0.0, 0.0, 0.0, 1.0)).xyz();
        let flange = (t * Vector4::new(0.0, 0.0, 0.107, 1.0)).xyz();
        (flange, link7)
    }

    fn object(id: u32, role: ObjectRole, centre: Vector3<f64>, size: f64) -> SceneObject {
        SceneObject {
            id,
            role,
            shape: if role == ObjectRole::Obstacle {
                Shape::Sphere
            } else {
                Shape::Cube
            },
            centre: centre.into(),
            size,
        }
    }

    fn aps(objects: &[(&str, ApType, &SceneObject)]) -> ApTable {
        objects
            .iter()
            .map(|(name, ap_type, o)| {
                (
                    (*name).to_owned(),
                    ApInfo {
                        ap_type: *ap_type,
                        object: Some((*o).clone()),
                    },
                )
            })
            .collect()
    }

    /// A configuration with every joint moved, inside the limits.
    const Q_BENT: [f64; 7] = [0.3, -0.4, 0.2, -2.2, 0.1, 1.9, 0.5];

    #[test]
    fn fk_flange_matches_the_dh_table() {
        let scorer = PandaScorer::new().unwrap();
        // q = 0 by hand: straight up, a4 and a5 cancel, a7 = 0.088 along x,
        // the flange hangs 0.107 below link 7: (0.088, 0, 0.6 + 0.333 + 0.316
        // + 0.384 - 0.107) = (0.088, 0, 1.526).
        let (f0, l0) = dh_flange_link7(&[0.0; 7]);
        assert!((f0 - Vector3::new(0.088, 0.0, 1.526)).norm() < 1e-12);
        assert!((l0 - Vector3::new(0.088, 0.0, 1.633)).norm() < 1e-12);
        let mut frames = vec![Pose::identity(); scorer.chain.num_links()];
        for q in [[0.0; 7], PANDA_Q0, Q_BENT] {
            scorer.chain.fk_into(&q, &mut frames).unwrap();
            let flange = (scorer.base * frames[scorer.link8]).translation.vector;
            let link7 = (scorer.base * frames[scorer.link7]).translation.vector;
            let (f, l) = dh_flange_link7(&q);
            assert!((flange - f).norm() < 1e-9, "{q:?}: {flange} vs {f}");
            assert!((link7 - l).norm() < 1e-9, "{q:?}: {link7} vs {l}");
        }
    }

    #[test]
    fn goal_box_around_the_flange_gives_the_closed_form_robustness() {
        let scorer = PandaScorer::new().unwrap();
        let (flange, link7) = dh_flange_link7(&Q_BENT);
        let a = 0.04;
        // The reach ball's centre (0.1 above the cube centre) 0.02 m from the
        // flange along x: R = (a^2 - 0.02^2) / a = (0.0016 - 0.0004) / 0.04 = 0.03.
        let cube = object(
            1,
            ObjectRole::Target,
            flange - Vector3::new(0.02, 0.0, 0.1),
            a,
        );
        let down = (link7 - flange).normalize().z - 0.9;
        let expected = 0.03f64.min(down);
        let table = aps(&[("goal_O1", ApType::Reach, &cube)]);
        // Held for all 65 states: F[0,64] and G[0,64] both read min(R, V).
        let q = vec![Q_BENT; PANDA_STEPS + 1];
        for f in [
            Formula::eventually(0, 64, Formula::pred("goal_O1")),
            Formula::always(0, 64, Formula::pred("goal_O1")),
        ] {
            let rho = scorer.robustness(&f, &table, &q);
            assert!((rho - expected).abs() < 1e-9, "{f}: {rho} vs {expected}");
        }
        // An obstacle sphere of radius 0.05 centred 0.2 m above the flange:
        // G !obs reads -(3 r^2 - 0.2^2) / (sqrt3 r) = (0.04 - 0.0075) / (0.05 sqrt3).
        let sphere = object(2, ObjectRole::Obstacle, flange + Vector3::z() * 0.2, 0.05);
        let table = aps(&[
            ("goal_O1", ApType::Reach, &cube),
            ("obs_O2", ApType::Obstacle, &sphere),
        ]);
        let avoid = Formula::always(0, 64, Formula::not(Formula::pred("obs_O2")));
        let rho = scorer.robustness(&avoid, &table, &q);
        let closed = (0.04 - 0.0075) / (0.05 * 3f64.sqrt());
        assert!((rho - closed).abs() < 1e-9, "{rho} vs {closed}");
        // A predicate the table lacks: -inf.
        let missing = Formula::eventually(0, 64, Formula::pred("goal_O9"));
        assert_eq!(scorer.robustness(&missing, &table, &q), f64::NEG_INFINITY);
    }

    #[test]
    fn motion_check_rejects_limits_and_fast_controls() {
        let scorer = PandaScorer::new().unwrap();
        let still = vec![[0.0; 7]; PANDA_STEPS];
        // Joint 4 at 0 rad: outside its range [-3.0718, -0.0698].
        let mut q = vec![PANDA_Q0; PANDA_STEPS + 1];
        q[10][3] = 0.0;
        let err = scorer.check_motion(&PANDA_Q0, &q, &still, &[]).unwrap_err();
        assert!(
            matches!(
                &err,
                MotionViolation::Consistency {
                    step: 9,
                    joint: 3,
                    ..
                }
            ),
            "{err}"
        );
        let mut q = vec![PANDA_Q0; PANDA_STEPS + 1];
        for s in &mut q {
            s[3] = 0.0;
        }
        let err = scorer.check_motion(&q[0], &q, &still, &[]).unwrap_err();
        assert_eq!(err.reason(), MotionReason::JointLimit);
        assert!(
            matches!(&err, MotionViolation::Limits(RobotError::JointLimit { joint, .. }) if joint == "panda_joint4"),
            "{err}"
        );
        // 1.5 rad/s on joint 1 for one step: within its 2.175 rad/s velocity
        // limit, over the 1 rad/s control bound.
        let mut u = still.clone();
        u[5][0] = 1.5;
        let mut q = vec![PANDA_Q0; PANDA_STEPS + 1];
        for s in q.iter_mut().skip(6) {
            s[0] += 1.5 * PANDA_DT;
        }
        let err = scorer.check_motion(&PANDA_Q0, &q, &u, &[]).unwrap_err();
        assert!(
            matches!(err, MotionViolation::Control { step: 5, joint: 0, value } if value == 1.5),
            "{err}"
        );
        assert_eq!(err.kind(), "limits");
        assert_eq!(
            scorer.motion_reasons(&PANDA_Q0, &q, &u, &[]),
            vec![MotionReason::Control]
        );
        // The same jump of the states in one step without a control: the
        // states do not integrate the controls.
        let mut q = vec![PANDA_Q0; PANDA_STEPS + 1];
        for s in q.iter_mut().skip(6) {
            s[0] += 0.15;
        }
        let err = scorer.check_motion(&PANDA_Q0, &q, &still, &[]).unwrap_err();
        assert!(
            matches!(err, MotionViolation::Consistency { step: 5, joint: 0, error } if (error - 0.15).abs() < 1e-12),
            "{err}"
        );
        // Starting 1e-5 rad off the task's start.
        let mut start = PANDA_Q0;
        start[6] += 1e-5;
        let q = vec![PANDA_Q0; PANDA_STEPS + 1];
        let err = scorer.check_motion(&start, &q, &still, &[]).unwrap_err();
        assert!(
            matches!(err, MotionViolation::Start { joint: 6, .. }),
            "{err}"
        );
        // 65 states need 64 controls.
        assert!(matches!(
            scorer.check_motion(&PANDA_Q0, &q, &still[1..], &[]),
            Err(MotionViolation::Shape {
                states: 65,
                controls: 63
            })
        ));
    }

    #[test]
    fn motion_check_rejects_a_sphere_on_the_flange_and_passes_a_far_one() {
        let scorer = PandaScorer::new().unwrap();
        // Joint 1 turns at 0.5 rad/s for the whole trajectory (1.6 rad in all).
        let u = vec![[0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]; PANDA_STEPS];
        let mut q = vec![PANDA_Q0];
        for ut in &u {
            let last = q[q.len() - 1];
            q.push(std::array::from_fn(|k| last[k] + ut[k] * PANDA_DT));
        }
        // A sphere of radius 5 cm around the flange at step 40: the arm sweeps
        // through it.
        let (flange40, _) = dh_flange_link7(&q[40]);
        let on_path = object(3, ObjectRole::Obstacle, flange40, 0.05);
        let err = scorer
            .check_motion(&PANDA_Q0, &q, &u, &[on_path])
            .unwrap_err();
        let MotionViolation::Collision(hit) = err else {
            panic!("{err}")
        };
        assert!(matches!(hit.kind, HitKind::Obstacle { obstacle: 0, .. }));
        assert!(hit.step <= 40);
        // A target (not an obstacle) at the same place is no obstacle.
        let target = object(4, ObjectRole::Target, flange40, 0.05);
        let clear = scorer.check_motion(&PANDA_Q0, &q, &u, &[target]).unwrap();
        // A sphere of radius 0.1 centred 2 m behind the base and 1.5 m up.
        // Upper bound: the flange point lies on the arm's geometry, so the
        // clearance is at most the flange's distance to the sphere's surface.
        // Lower bound: no point of the arm is farther than the sum of the
        // link offsets (0.316 + 0.384 + 2 x 0.0825 + 0.088 + 0.107 = 1.06 m)
        // plus 0.15 m of hull from the shoulder (0, 0, 0.933), so the sphere
        // is at least 2.08 - 1.21 - 0.1 > 0.7 m away: farther than the table
        // and the arm itself, and the clearance is theirs alone.
        let far_c = Vector3::new(-2.0, 0.0, 1.5);
        let far = object(5, ObjectRole::Obstacle, far_c, 0.1);
        let with_far = scorer.check_motion(&PANDA_Q0, &q, &u, &[far]).unwrap();
        let (f0, _) = dh_flange_link7(&q[0]);
        let shoulder = Vector3::new(0.0, 0.0, 0.933);
        assert!((far_c - shoulder).norm() - 1.21 - 0.1 > 0.7);
        assert!(clear < 0.7, "{clear}");
        assert!(with_far > VERIFY_CLEARANCE);
        assert!(with_far <= (f0 - far_c).norm() - 0.1);
        assert_eq!(with_far, clear);
    }
}
