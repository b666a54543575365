//! [`IkSolver`]: damped-least-squares inverse kinematics on a [`Chain`] to a
//! position plus an orientation goal (e.g. "gripper down"), within joint limits.

use nalgebra::{DMatrix, DVector, UnitQuaternion};

use super::chain::Chain;
use super::error::{Result, RobotError};
use super::math::{Point3, Real, Vec3};

/// What the orientation of the tool link should be.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum OrientationGoal {
    /// Position only.
    Free,
    /// A tool-frame axis should point along a root-frame direction; rotation
    /// about it is free. "Gripper down" is `Axis { tool: z, root: -z }`.
    Axis {
        /// Unit axis in the tool link frame.
        tool: Vec3,
        /// Unit direction in the root frame.
        root: Vec3,
    },
    /// The full orientation of the tool link, in the root frame.
    Full(UnitQuaternion<Real>),
}

impl OrientationGoal {
    /// Tool z axis pointing straight down (root -z).
    pub fn gripper_down() -> Self {
        Self::Axis {
            tool: Vec3::z(),
            root: -Vec3::z(),
        }
    }
}

/// An IK goal for one link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkTarget {
    /// The tool link (chain link index).
    pub link: usize,
    /// The tool point in the tool link frame (e.g. the finger centre).
    pub tool_point: Point3,
    /// Where the tool point should be, in the root frame.
    pub position: Point3,
    /// Orientation goal.
    pub orientation: OrientationGoal,
}

/// Options of [`IkSolver`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Maximum iterations (default: 300).
    pub max_iters: usize,
    /// Damping lambda of `J^T (J J^T + lambda^2 I)^-1` (default: 0.05).
    pub damping: Real,
    /// Converged when the position error is below this, m (default: 1e-5).
    pub position_tolerance: Real,
    /// ... and the orientation error below this, rad (default: 1e-4).
    pub orientation_tolerance: Real,
    /// Largest joint change per iteration, rad or m (default: 0.3).
    pub max_step: Real,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            max_iters: 300,
            damping: 0.05,
            position_tolerance: 1e-5,
            orientation_tolerance: 1e-4,
            max_step: 0.3,
        }
    }
}

/// The result of an IK solve (also when it did not converge: the best found).
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint values, within limits.
    pub q: Vec<Real>,
    /// Remaining position error (m).
    pub position_error: Real,
    /// Remaining orientation error (rad; 0 for [`OrientationGoal::Free`]).
    pub orientation_error: Real,
    /// Iterations used.
    pub iterations: usize,
    /// Whether both tolerances were met.
    pub converged: bool,
}

/// Damped least squares with joint limits (clamping after each step).
#[derive(Debug, Clone)]
pub struct IkSolver<'a> {
    chain: &'a Chain,
    options: IkOptions,
}

impl<'a> IkSolver<'a> {
    /// A solver for `chain`.
    pub fn new(chain: &'a Chain, options: IkOptions) -> Self {
        Self { chain, options }
    }

    /// Residual (position 3 + orientation 0 or 3) and its Jacobian at `q`.
    fn residual(
        &self,
        target: &IkTarget,
        q: &[Real],
    ) -> Result<(DVector<Real>, DMatrix<Real>, Real, Real)> {
        let frames = self.chain.fk(q)?;
        let f = &frames[target.link];
        let p = f * target.tool_point;
        let ep = target.position - p;
        let jp = self.chain.point_jacobian(&frames, target.link, &p);
        let n = self.chain.dof();
        let eo: Option<Vec3> = match target.orientation {
            OrientationGoal::Free => None,
            OrientationGoal::Axis { tool, root } => {
                let cur = f.rotation * tool.normalize();
                let want = root.normalize();
                // Rotation vector taking `cur` onto `want`.
                let c = cur.cross(&want);
                let s = c.norm();
                let angle = s.atan2(cur.dot(&want));
                Some(if s > 1e-12 {
                    c * (angle / s)
                } else if angle > 1.0 {
                    cur.cross(&Vec3::x())
                        .try_normalize(1e-6)
                        .unwrap_or(Vec3::y())
                        * angle
                } else {
                    Vec3::zeros()
                })
            }
            OrientationGoal::Full(want) => Some((want * f.rotation.inverse()).scaled_axis()),
        };
        let rows = if eo.is_some() { 6 } else { 3 };
        let mut e = DVector::zeros(rows);
        let mut j = DMatrix::zeros(rows, n);
        e.rows_mut(0, 3).copy_from(&ep);
        j.view_mut((0, 0), (3, n)).copy_from(&jp);
        let mut oerr = 0.0;
        if let Some(eo) = eo {
            let fj = self.chain.frame_jacobian(&frames, target.link);
            e.rows_mut(3, 3).copy_from(&eo);
            j.view_mut((3, 0), (3, n)).copy_from(&fj.rows(3, 3));
            oerr = eo.norm();
        }
        Ok((e, j, ep.norm(), oerr))
    }

    /// Solves from the start configuration `q_start` (clamped into the limits).
    pub fn solve(&self, target: &IkTarget, q_start: &[Real]) -> Result<IkSolution> {
        if target.link >= self.chain.num_links() {
            return Err(RobotError::UnknownLink(format!(
                "link index {}",
                target.link
            )));
        }
        let mut q = q_start.to_vec();
        if q.len() != self.chain.dof() {
            return Err(RobotError::DofMismatch {
                expected: self.chain.dof(),
                got: q.len(),
            });
        }
        self.chain.clamp(&mut q);
        let o = &self.options;
        let lambda2 = o.damping * o.damping;
        let mut iterations = 0;
        let (mut e, mut j, mut perr, mut oerr) = self.residual(target, &q)?;
        while iterations < o.max_iters
            && !(perr < o.position_tolerance && oerr < o.orientation_tolerance)
        {
            iterations += 1;
            let jjt = &j * j.transpose() + DMatrix::identity(e.len(), e.len()) * lambda2;
            let Some(chol) = jjt.cholesky() else { break };
            let mut dq = j.transpose() * chol.solve(&e);
            let m = dq.amax();
            if m > o.max_step {
                dq *= o.max_step / m;
            }
            for (v, d) in q.iter_mut().zip(dq.iter()) {
                *v += d;
            }
            self.chain.clamp(&mut q);
            (e, j, perr, oerr) = self.residual(target, &q)?;
        }
        let converged = perr < o.position_tolerance && oerr < o.orientation_tolerance;
        tracing::debug!(iterations, perr, oerr, converged, "IK solve");
        Ok(IkSolution {
            q,
            position_error: perr,
            orientation_error: oerr,
            iterations,
            converged,
        })
    }
}
