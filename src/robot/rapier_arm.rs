//! [`RapierArm`]: the robot as a rapier3d-f64 multibody in reduced
//! coordinates (one rigid body per link, one multibody joint per URDF joint),
//! for simulation and rapier's multibody IK.

use rapier3d_f64::dynamics::{
    GenericJointBuilder, InverseKinematicsOption, JointAxesMask, JointAxis, MultibodyDofCoupling,
    MultibodyJointHandle, MultibodyJointSet, RigidBodyBuilder, RigidBodyHandle, RigidBodySet,
};
use rapier3d_f64::math as rm;

use super::chain::Chain;
use super::error::{Result, RobotError};
use super::math::{Pose, Real, to_parry, to_parry_vec};
use super::model::{JointKind, Robot};

/// A robot as a rapier multibody.
///
/// The root link is a fixed body at `base`; each other link a dynamic body
/// joined to its parent by a multibody joint whose frames put the URDF axis on
/// rapier's x axis. Chain degrees of freedom become revolute or prismatic
/// joints with the URDF position limits; mimic joints of a degree of freedom
/// become free joints tied to their leader by a rapier
/// `MultibodyDofCoupling` (`q = multiplier q_leader + offset`); every other
/// joint (fixed, or movable but held by the chain) becomes a fixed joint at its
/// held value, so rapier and [`Chain`] agree on link poses for every `q`.
#[derive(Debug)]
pub struct RapierArm {
    /// Rigid bodies, one per link (indexed by `link_bodies`).
    pub bodies: RigidBodySet,
    /// The multibody joints.
    pub multibody_joints: MultibodyJointSet,
    /// Body of each link, in [`Robot::links`] order.
    pub link_bodies: Vec<RigidBodyHandle>,
    dof_joints: Vec<MultibodyJointHandle>,
    /// Mimic followers: (joint, leader dof, multiplier, offset, current coordinate).
    followers: Vec<(MultibodyJointHandle, usize, Real, Real, Real)>,
    q: Vec<Real>,
    base: Pose,
}

fn from_rapier_pose(p: &rm::Pose) -> Pose {
    let t = p.translation;
    let r = p.rotation;
    Pose::from_parts(
        nalgebra::Translation3::new(t.x, t.y, t.z),
        nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

impl RapierArm {
    /// Builds the multibody of `robot` whose free joints are `chain`'s degrees
    /// of freedom, with the root at `base` (world).
    pub fn new(robot: &Robot, chain: &Chain, base: &Pose) -> Result<Self> {
        let mut bodies = RigidBodySet::new();
        let mut joints = MultibodyJointSet::new();
        let mut link_bodies = Vec::with_capacity(robot.links.len());
        let mut dof_joints = vec![None; chain.dof()];
        let mut followers = Vec::new();
        let mut follower_kinds = Vec::new();
        let held = chain.fk(&vec![0.0; chain.dof()])?;
        for (i, link) in robot.links.iter().enumerate() {
            let pose = *base * held[i];
            let builder = if i == 0 {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            };
            let h = bodies.insert(builder.pose(to_parry(&pose)).build());
            link_bodies.push(h);
            let Some(ji) = link.parent_joint else {
                continue;
            };
            let j = &robot.joints[ji];
            let own_dof = chain.dof_names().iter().position(|n| *n == j.name);
            let leader = j.mimic.and_then(|m| {
                chain
                    .dof_names()
                    .iter()
                    .position(|n| *n == robot.joints[m.leader].name)
                    .map(|d| (d, m))
            });
            let dof = own_dof.or(leader.map(|(d, _)| d));
            let axis = to_parry_vec(&j.axis);
            let align = rm::Rotation::from_rotation_arc(rm::Vector::X, axis);
            let (mask, frame1, frame2) = match (dof, j.kind) {
                (Some(_), JointKind::Revolute | JointKind::Continuous) => (
                    JointAxesMask::LOCKED_REVOLUTE_AXES,
                    to_parry(&j.origin) * rm::Pose::from_rotation(align),
                    rm::Pose::from_rotation(align),
                ),
                (Some(_), JointKind::Prismatic) => (
                    JointAxesMask::LOCKED_PRISMATIC_AXES,
                    to_parry(&j.origin) * rm::Pose::from_rotation(align),
                    rm::Pose::from_rotation(align),
                ),
                // Held at its q = 0 pose relative to the parent.
                _ => {
                    let rel = held[j.parent].inverse() * held[i];
                    (
                        JointAxesMask::LOCKED_FIXED_AXES,
                        to_parry(&rel),
                        rm::Pose::IDENTITY,
                    )
                }
            };
            let mut b = GenericJointBuilder::new(mask)
                .local_frame1(frame1)
                .local_frame2(frame2);
            if let Some(d) = own_dof {
                let l = chain.limits()[d];
                let axis = if j.kind == JointKind::Prismatic {
                    JointAxis::LinX
                } else {
                    JointAxis::AngX
                };
                if l.lower.is_finite() && l.upper.is_finite() {
                    b = b.limits(axis, [l.lower, l.upper]);
                }
            }
            let handle = joints
                .insert(link_bodies[j.parent], h, b.build(), true)
                .ok_or_else(|| {
                    RobotError::Unsupported(format!("rapier rejected joint '{}'", j.name))
                })?;
            if let Some(d) = own_dof {
                dof_joints[d] = Some(handle);
            } else if let Some((d, m)) = leader {
                followers.push((handle, d, m.multiplier, m.offset, 0.0));
                follower_kinds.push((robot.joints[m.leader].kind, j.kind));
            }
        }
        let dof_joints = dof_joints
            .into_iter()
            .enumerate()
            .map(|(d, h)| h.ok_or_else(|| RobotError::UnknownJoint(chain.dof_names()[d].clone())))
            .collect::<Result<Vec<_>>>()?;
        // Mimic couplings: spatial axis 0 (LinX) for prismatic, 3 (AngX) for revolute.
        for (f, kinds) in followers.iter().zip(&follower_kinds) {
            let axis_of = |kind: JointKind| if kind == JointKind::Prismatic { 0 } else { 3 };
            let (Some((_, link1)), Some((_, link2))) =
                (joints.get(dof_joints[f.1]), joints.get(f.0))
            else {
                continue;
            };
            let coupling = MultibodyDofCoupling {
                link1,
                dof1: 0,
                axis1: axis_of(kinds.0),
                link2,
                dof2: 0,
                axis2: axis_of(kinds.1),
                coeff: f.2,
                offset: f.3,
            };
            if let Some((mb, _)) = joints.get_mut(f.0) {
                mb.add_dof_coupling(coupling);
            }
        }
        let mut arm = Self {
            bodies,
            multibody_joints: joints,
            link_bodies,
            dof_joints,
            followers,
            q: vec![0.0; chain.dof()],
            base: *base,
        };
        arm.set_q(&vec![0.0; chain.dof()])?;
        Ok(arm)
    }

    /// Index of each chain degree of freedom in the multibody's generalized coordinates.
    fn dof_index(&self) -> Result<Vec<usize>> {
        self.offsets(&self.dof_joints)
    }

    fn offsets(&self, handles: &[MultibodyJointHandle]) -> Result<Vec<usize>> {
        let mut out = Vec::with_capacity(handles.len());
        for &h in handles {
            let (mb, link_id) = self
                .multibody_joints
                .get(h)
                .ok_or_else(|| RobotError::Unsupported("multibody joint vanished".to_owned()))?;
            let offset: usize = mb.links().take(link_id).map(|l| l.joint().ndofs()).sum();
            out.push(offset);
        }
        Ok(out)
    }

    /// The current configuration.
    pub fn q(&self) -> &[Real] {
        &self.q
    }

    /// Sets the joint coordinates to `q` and updates every body's pose.
    pub fn set_q(&mut self, q: &[Real]) -> Result<()> {
        if q.len() != self.q.len() {
            return Err(RobotError::DofMismatch {
                expected: self.q.len(),
                got: q.len(),
            });
        }
        let idx = self.dof_index()?;
        let fidx = self.offsets(
            self.followers
                .iter()
                .map(|f| f.0)
                .collect::<Vec<_>>()
                .as_slice(),
        )?;
        let Some(&first) = self.dof_joints.first() else {
            return Ok(());
        };
        let (mb, _) = self
            .multibody_joints
            .get_mut(first)
            .ok_or_else(|| RobotError::Unsupported("multibody joint vanished".to_owned()))?;
        let mut disp = vec![0.0; mb.ndofs()];
        for (k, &i) in idx.iter().enumerate() {
            disp[i] = q[k] - self.q[k];
        }
        for (f, &i) in self.followers.iter_mut().zip(&fidx) {
            let want = f.2 * q[f.1] + f.3;
            disp[i] = want - f.4;
            f.4 = want;
        }
        mb.apply_displacements(&disp);
        mb.forward_kinematics(&self.bodies, true);
        mb.update_rigid_bodies(&mut self.bodies, false);
        self.q.copy_from_slice(q);
        Ok(())
    }

    /// Link poses in the root frame (as [`Chain::fk`]), read back from rapier.
    pub fn link_poses(&self) -> Vec<Pose> {
        let inv = self.base.inverse();
        self.link_bodies
            .iter()
            .map(|&h| {
                self.bodies
                    .get(h)
                    .map(|b| inv * from_rapier_pose(b.position()))
                    .unwrap_or_else(Pose::identity)
            })
            .collect()
    }

    /// rapier's multibody IK (damped least squares on the body Jacobian) for
    /// `link` to reach `target` (root frame), starting from the current `q`;
    /// applies the result and returns the new `q`.
    pub fn solve_ik(
        &mut self,
        link: usize,
        target: &Pose,
        options: &InverseKinematicsOption,
    ) -> Result<Vec<Real>> {
        let body = *self
            .link_bodies
            .get(link)
            .ok_or_else(|| RobotError::UnknownLink(format!("link index {link}")))?;
        let idx = self.dof_index()?;
        let Some(&first) = self.dof_joints.first() else {
            return Ok(Vec::new());
        };
        let (mb, _) = self
            .multibody_joints
            .get(first)
            .ok_or_else(|| RobotError::Unsupported("multibody joint vanished".to_owned()))?;
        let link_id = mb
            .links()
            .position(|l| l.rigid_body_handle() == body)
            .ok_or_else(|| {
                RobotError::UnknownLink(format!("link index {link} is not in the multibody"))
            })?;
        let mut disp = rm::DVector::zeros(mb.ndofs());
        let movers: Vec<RigidBodyHandle> = self
            .dof_joints
            .iter()
            .filter_map(|&h| {
                self.multibody_joints
                    .get(h)
                    .and_then(|(m, l)| m.link(l))
                    .map(|l| l.rigid_body_handle())
            })
            .collect();
        mb.inverse_kinematics(
            &self.bodies,
            link_id,
            options,
            &to_parry(&(self.base * target)),
            |l| movers.contains(&l.rigid_body_handle()),
            &mut disp,
        );
        let mut q = self.q.clone();
        for (k, &i) in idx.iter().enumerate() {
            q[k] += disp[i];
        }
        self.set_q(&q)?;
        Ok(q)
    }

    /// World pose of the root.
    pub fn base(&self) -> &Pose {
        &self.base
    }
}
