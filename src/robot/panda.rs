//! The Franka Panda of the Panda domain: [`Robot::panda`] and its constants
//! (docs/reference.md section 3).

use std::collections::BTreeMap;

use super::chain::Chain;
use super::error::{Result, RobotError};
use super::geometry::{Collision, Geometry, MeshData, MeshPart};
use super::math::{Pose, Real};
use super::model::Robot;
use super::package::PackageMap;

/// The committed URDF (`assets/panda/panda.urdf`, written by `tools/panda_urdf.py`).
pub const PANDA_URDF: &str = include_str!("../../assets/panda/panda.urdf");

/// The Panda's collision geometry (`assets/panda/collision_hulls.json`, written
/// by `tools/panda_collision_hulls.py`): per link, in the link frame, the
/// vertices of franka_ros' collision meshes and the corners of its finger
/// boxes; [`Robot::panda`] makes each link's convex hull of them its one
/// collision element.
pub const PANDA_COLLISION_HULLS: &str = include_str!("../../assets/panda/collision_hulls.json");

#[derive(serde::Deserialize)]
struct HullPoints {
    links: BTreeMap<String, Vec<[Real; 3]>>,
}

/// The seven arm joints, in `q` order.
pub const PANDA_ARM_JOINTS: [&str; 7] = [
    "panda_joint1",
    "panda_joint2",
    "panda_joint3",
    "panda_joint4",
    "panda_joint5",
    "panda_joint6",
    "panda_joint7",
];

/// Start configuration of every Panda record.
pub const PANDA_Q0: [Real; 7] = [0.0, 0.0, 0.0, -2.0, 0.0, 1.867502, 0.0];

/// Height of the Panda table top (m, world frame; docs/reference.md section 3): the one
/// value the collision table ([`Obstacle::panda_table`](super::Obstacle::panda_table)),
/// the scene sampler, the solver and the renderer use.
pub const PANDA_TABLE_Z: Real = 0.62;

/// Where the scene places the robot base (root frame origin), in world coordinates.
pub const PANDA_BASE_XYZ: [Real; 3] = [0.0, 0.0, 0.6];

/// The world pose of the robot root frame ([`PANDA_BASE_XYZ`], no rotation).
pub fn panda_base() -> Pose {
    Pose::translation(PANDA_BASE_XYZ[0], PANDA_BASE_XYZ[1], PANDA_BASE_XYZ[2])
}

impl Robot {
    /// The Panda from the embedded `assets/panda/panda.urdf` (kinematics and
    /// primitive visuals) with the convex hulls of
    /// [`PANDA_COLLISION_HULLS`] as the collision geometry of every link
    /// that has any (the URDF's primitive collision elements are replaced);
    /// nothing is read from disk.
    pub fn panda() -> Result<Robot> {
        let mut r =
            Robot::from_urdf_str(PANDA_URDF, std::path::Path::new("."), &PackageMap::new())?;
        r.source = Some(std::path::PathBuf::from("assets/panda/panda.urdf"));
        let source = std::path::PathBuf::from("assets/panda/collision_hulls.json");
        let hulls: HullPoints =
            serde_json::from_str(PANDA_COLLISION_HULLS).map_err(|e| RobotError::Parse {
                path: source.clone(),
                message: e.to_string(),
            })?;
        for (name, vertices) in hulls.links {
            let i = r.link_index(&name)?;
            r.links[i].collisions = vec![Collision {
                origin: Pose::identity(),
                geometry: Geometry::Mesh(std::sync::Arc::new(MeshData {
                    source: source.clone(),
                    parts: vec![MeshPart {
                        vertices,
                        triangles: Vec::new(),
                        colour: None,
                    }],
                })),
            }];
        }
        Ok(r)
    }

    /// The 7-dof arm chain of a Panda (fingers held closed at 0).
    pub fn panda_arm_chain(&self) -> Result<Chain> {
        self.sub_chain(&PANDA_ARM_JOINTS)
    }
}

impl super::collision::CollisionOptions {
    /// Options for the Panda scene: base at [`PANDA_BASE_XYZ`], self-collision
    /// filter at [`PANDA_Q0`] (fingers closed), `panda_link0` exempt from
    /// obstacle checks (it stands on the table).
    pub fn panda() -> Self {
        Self {
            base: panda_base(),
            reference_q: Some(PANDA_Q0.to_vec()),
            obstacle_exempt_links: vec!["panda_link0".to_owned()],
            ..Self::default()
        }
    }
}
