//! [`Robot`]: a loaded robot description: links (with geometry) and joints
//! (with limits) forming a tree, stored root-first.

use std::path::PathBuf;

use super::chain::Chain;
use super::error::{Result, RobotError};
use super::geometry::{Collision, Visual};
use super::math::{Pose, Real, Vec3};

/// Joint types the model represents.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum JointKind {
    /// Rotation about `axis`, limited.
    Revolute,
    /// Rotation about `axis`, unlimited.
    Continuous,
    /// Translation along `axis`, limited.
    Prismatic,
    /// Rigid.
    Fixed,
}

impl JointKind {
    /// Whether the joint has a degree of freedom.
    pub fn is_movable(self) -> bool {
        !matches!(self, JointKind::Fixed)
    }

    /// URDF name of the type.
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Fixed => "fixed",
        }
    }
}

/// Position, velocity and effort limits of a joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad or m; `-inf` for continuous joints).
    pub lower: Real,
    /// Upper position limit (`+inf` for continuous joints).
    pub upper: Real,
    /// Velocity limit (rad/s or m/s; `+inf` when the URDF gives none or 0).
    pub velocity: Real,
    /// Effort limit (N m or N; `+inf` when the URDF gives none or 0).
    pub effort: Real,
}

/// `q_joint = multiplier * q_leader + offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mimic {
    /// Index (in [`Robot::joints`]) of the joint followed; never itself a mimic joint.
    pub leader: usize,
    /// Multiplier (default: 1).
    pub multiplier: Real,
    /// Offset (default: 0).
    pub offset: Real,
}

/// A joint between two links. The child link frame is `parent frame * origin *
/// motion(q)`, with the motion about/along `axis` in the child frame.
#[derive(Debug, Clone)]
pub struct Joint {
    /// Name.
    pub name: String,
    /// Type.
    pub kind: JointKind,
    /// Parent link index.
    pub parent: usize,
    /// Child link index.
    pub child: usize,
    /// Pose of the joint frame (= child frame at q = 0) in the parent frame.
    pub origin: Pose,
    /// Unit axis in the joint frame.
    pub axis: Vec3,
    /// Limits (movable joints).
    pub limits: JointLimits,
    /// Mimic relation, if any.
    pub mimic: Option<Mimic>,
}

/// A rigid link with its geometry.
#[derive(Debug, Clone)]
pub struct Link {
    /// Name.
    pub name: String,
    /// Index (in [`Robot::joints`]) of the joint whose child this is; `None` for the root.
    pub parent_joint: Option<usize>,
    /// Visual elements.
    pub visuals: Vec<Visual>,
    /// Collision elements.
    pub collisions: Vec<Collision>,
}

/// A robot: links and joints of a kinematic tree.
///
/// Invariants: `links[0]` is the root; every link's parent comes before it;
/// `joints` are in the same (depth-first, document) order as their child links.
#[derive(Debug, Clone)]
pub struct Robot {
    /// Robot name.
    pub name: String,
    /// Links, root first.
    pub links: Vec<Link>,
    /// Joints, in depth-first order from the root.
    pub joints: Vec<Joint>,
    /// The URDF file it was loaded from, if any.
    pub source: Option<PathBuf>,
}

impl Robot {
    /// Index of the link called `name`.
    pub fn link_index(&self, name: &str) -> Result<usize> {
        self.links
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| RobotError::UnknownLink(name.to_owned()))
    }

    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Result<usize> {
        self.joints
            .iter()
            .position(|j| j.name == name)
            .ok_or_else(|| RobotError::UnknownJoint(name.to_owned()))
    }

    /// Movable, non-mimic joints in chain order from the root: the default
    /// degrees of freedom.
    pub fn active_joints(&self) -> Vec<usize> {
        (0..self.joints.len())
            .filter(|&j| self.joints[j].kind.is_movable() && self.joints[j].mimic.is_none())
            .collect()
    }

    /// The kinematic chain over all [`active_joints`](Self::active_joints).
    pub fn chain(&self) -> Chain {
        Chain::new(self, &self.active_joints())
    }

    /// A chain whose degrees of freedom are the named joints (in the order
    /// given); every other movable joint is held at 0 (mimic joints follow their
    /// leader, so at `offset` when the leader is held).
    pub fn sub_chain(&self, joints: &[&str]) -> Result<Chain> {
        let idx = joints
            .iter()
            .map(|n| {
                let j = self.joint_index(n)?;
                if self.joints[j].kind.is_movable() && self.joints[j].mimic.is_none() {
                    Ok(j)
                } else {
                    Err(RobotError::UnknownJoint(format!(
                        "{n} (not an active joint)"
                    )))
                }
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Chain::new(self, &idx))
    }

    /// Multi-line human-readable summary: links, joints, limits, geometry per link.
    pub fn summary(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "robot '{}': {} links, {} joints, {} degrees of freedom",
            self.name,
            self.links.len(),
            self.joints.len(),
            self.active_joints().len()
        );
        let _ = writeln!(s, "joints:");
        for j in &self.joints {
            let _ = write!(
                s,
                "  {} ({}) {} -> {}",
                j.name,
                j.kind.as_str(),
                self.links[j.parent].name,
                self.links[j.child].name
            );
            if j.kind.is_movable() {
                let l = &j.limits;
                let _ = write!(
                    s,
                    " axis [{:.3} {:.3} {:.3}] limits [{}, {}] velocity {}",
                    j.axis.x, j.axis.y, j.axis.z, l.lower, l.upper, l.velocity
                );
            }
            if let Some(m) = &j.mimic {
                let _ = write!(
                    s,
                    " mimic {} x{} {:+}",
                    self.joints[m.leader].name, m.multiplier, m.offset
                );
            }
            let _ = writeln!(s);
        }
        let _ = writeln!(s, "links:");
        for l in &self.links {
            let _ = writeln!(
                s,
                "  {}: {} visual, {} collision",
                l.name,
                l.visuals.len(),
                l.collisions.len()
            );
            for v in &l.visuals {
                let colour = v
                    .material
                    .as_ref()
                    .and_then(|m| m.colour)
                    .map(|c| format!(" rgba {c:?}"))
                    .unwrap_or_default();
                let _ = writeln!(s, "    visual {}{}", v.geometry.describe(), colour);
            }
            for c in &l.collisions {
                let _ = writeln!(s, "    collision {}", c.geometry.describe());
            }
        }
        s
    }
}
