//! Robot models: URDF import, `f64` kinematics, parry collision geometry,
//! swept trajectory checks, IK and a rapier multibody.
//!
//! Principal types and data flow:
//!
//! ```text
//!  URDF file ──urdf-rs──> Robot (links + Geometry + Material, joints + limits)
//!  (PackageMap resolves     │   ├─> Chain          fk / fk_batch / point_jacobian / frame_jacobian
//!   package:// meshes)      │   ├─> CollisionModel  distance / penetration / gradients (parry3d-f64)
//!                           │   │     └─> SweepChecker  continuous checks over a trajectory
//!                           │   ├─> IkSolver        damped least squares, "gripper down"
//!                           │   └─> RapierArm       rapier3d-f64 multibody (reduced coordinates)
//!                           └─> renderer / MCAP writer: Link::visuals (primitives, meshes, colours)
//!                                                   + link frames from Chain::fk
//! ```
//!
//! - [`Robot`] ([`Robot::from_urdf_file`], [`Robot::panda`]): links root-first
//!   with [`Visual`] / [`Collision`] [`Geometry`] (box, cylinder, capsule, sphere,
//!   triangle [`MeshData`] with per-part colours) and [`Joint`]s with
//!   [`JointLimits`] and [`Mimic`] relations.
//! - [`Chain`]: compiled kinematic tree. `fk(q)` returns one [`Pose`] per link
//!   (indexed like [`Robot::links`]) in the **URDF root frame**; the Panda scene
//!   puts the root at [`panda_base`] = (0, 0, 0.6), so world = `panda_base() * frame`.
//!   [`Chain::point_jacobian`] is the analytic 3 x dof Jacobian of any point on
//!   any link; [`Chain::frame_jacobian`] the 6 x dof geometric one (pinocchio's
//!   `LOCAL_WORLD_ALIGNED`).
//! - [`CollisionModel`]: convex parts per link (primitives, or the convex hull
//!   of each mesh part); queries against [`Obstacle`]s (spheres, cuboids, the
//!   table top) and between links, returning signed distances ([`Proximity`],
//!   negative = penetration depth) with witness points and normals, and
//!   `distance_gradient` (= n . J(witness)) for optimisers.
//! - [`SweepChecker`]: a whole trajectory, continuous between states by
//!   conservative advancement, so a step of 0.05 s cannot tunnel through an obstacle.
//! - [`IkSolver`]: damped least squares to a position plus
//!   [`OrientationGoal::gripper_down`], within joint limits (warm starts).
//! - [`RapierArm`]: the same tree as a rapier3d-f64 multibody in reduced
//!   coordinates, with joint limits and mimic couplings; `set_q`,
//!   `link_poses`, rapier's multibody IK (`solve_ik`); `bodies` and
//!   `multibody_joints` are public for simulation with a rapier pipeline.
//!
//! # API note for the expert solver, renderer and episode writer
//!
//! Build once: `let robot = Robot::panda()?; let chain = robot.panda_arm_chain()?;`
//! (7 arm joints, fingers held closed) and
//! `let model = CollisionModel::new(&robot, &chain, &CollisionOptions::panda())?;`.
//! Per candidate and step: `chain.fk_into(&q, &mut frames)` (allocation-free),
//! `chain.point_jacobian_into(&frames, link, &p_root, &mut cols)`,
//! `model.distance(&frames, &obstacle)` + `model.distance_gradient(..)`,
//! `model.self_distance(&frames)`; per trajectory
//! `SweepChecker::new(&chain, &model, SweepOptions::default()).check(&qs, &obstacles)`
//! and `chain.check_trajectory(&qs, 0.05)` (position and velocity limits).
//! Many configurations: `chain.fk_batch(&qs)` (one flat [`FkBatch`]; rayon
//! over chunks of [`FK_BATCH_CHUNK`] configurations, serial below two chunks). Renderer / MCAP: iterate
//! `robot.links[i].visuals` (origin in the link frame, [`Geometry`], colour via
//! [`Visual::colour_of`]) and place them at `panda_base() * frames[i]`.
//!
//! ```
//! use vtla::robot::{PANDA_Q0, Robot, panda_base};
//! let robot = Robot::panda()?;
//! let chain = robot.panda_arm_chain()?;
//! let frames = chain.fk(&PANDA_Q0)?;
//! let flange = panda_base() * frames[chain.link_index("panda_link8")?];
//! assert!((flange.translation.x - 0.5391).abs() < 1e-4);
//! # Ok::<(), vtla::robot::RobotError>(())
//! ```
//!
//! # Decisions where the issue is silent
//!
//! - `q` order: movable, non-mimic joints depth-first from the root in document
//!   order ([`Robot::active_joints`]); [`Robot::sub_chain`] picks a subset and
//!   holds the other joints at 0 (mimic followers of a held leader sit at
//!   their offset). Chain methods require exactly `dof` values; the CLI pads.
//! - Links are stored depth-first from the root (parents first), joints in the
//!   same order; a link's frame is its parent joint's frame (URDF convention).
//! - Continuous joints have infinite position limits; a velocity or effort
//!   limit of 0 or absent means unlimited.
//! - Self-collision pairs: never links joined by a fixed joint or by one
//!   movable joint (after merging fixed-joint groups), nor pairs touching at the
//!   reference configuration (MoveIt's "default" pairs; the Panda uses q0 with
//!   fingers closed, which disables the touching finger pair).
//! - Arm vs obstacles skips `obstacle_exempt_links`; the Panda scene exempts
//!   `panda_link0`, which stands on (2 cm into) the table top at z = 0.62.
//! - Swept checks assume joint-space linear motion between states; the motion
//!   bound uses path lengths of joint offsets plus each link's bounding radius,
//!   valid in every configuration. A hit is reported within `tolerance`.
//! - `assets/panda/panda.urdf` has primitive geometry fitted to franka_ros'
//!   collision meshes (`tools/panda_urdf.py`), visual = collision with colours.
//!   It uses `<capsule>`, which urdf-rs reads and urdfdom does not.
//! - Collada visuals are read with `mesh-loader` (openrr, maintained), which
//!   applies node transforms and `<unit>`; if one fails to parse, the link's
//!   collision geometry is drawn instead and a warning is logged once.
//!
//! # Limitations (URDF importer)
//!
//! - Joint types `floating`, `planar` and `spherical` are rejected with an error.
//! - Ignored (tolerated) elements: `<inertial>` (rapier bodies get default mass
//!   properties), `<dynamics>`, `<safety_controller>`, `<calibration>`,
//!   `<transmission>`, `<gazebo>` and any other unknown tag or attribute.
//! - Textures are recorded by file name but not loaded; colours come from
//!   `<material>` (inline or by reference) and from mesh files.
//! - Mesh formats: `.stl` (stl_io), `.obj` with `.mtl` diffuse colours (tobj),
//!   `.dae` (mesh-loader; first material per geometry). Others are an error.
//! - No xacro: expand xacro files first.
//! - Collision meshes are used as the convex hull of each mesh part; concave
//!   parts are therefore over-approximated.

mod chain;
mod collision;
mod error;
mod geometry;
mod ik;
mod math;
mod mesh;
mod model;
mod obstacle;
mod package;
mod panda;
mod rapier_arm;
mod sweep;
mod urdf;

pub use chain::{Chain, FK_BATCH_CHUNK, FkBatch};
pub use collision::{CollisionModel, CollisionOptions, Proximity, SelfProximity};
pub use error::{Result, RobotError};
pub use geometry::{Collision, Geometry, Material, MeshData, MeshPart, Rgba, Visual};
pub use ik::{IkOptions, IkSolution, IkSolver, IkTarget, OrientationGoal};
pub use math::{Point3, Pose, Real, Vec3, pose_from_xyz_rpy, pose_to_row_major};
pub use mesh::{MeshFormat, read_mesh};
pub use model::{Joint, JointKind, JointLimits, Link, Mimic, Robot};
pub use obstacle::Obstacle;
pub use package::PackageMap;
pub use panda::{
    PANDA_ARM_JOINTS, PANDA_BASE_XYZ, PANDA_COLLISION_HULLS, PANDA_Q0, PANDA_TABLE_Z, PANDA_URDF,
    panda_base,
};
pub use rapier_arm::RapierArm;
pub use sweep::{Hit, HitKind, SweepChecker, SweepOptions, SweepReport};
