//! [`Ant`]: the MuJoCo "Ant" quadruped as a rapier3d multibody in the maze.
//!
//! # Model
//! Geometry, masses and joint ranges follow gymnasium's `ant.xml` (the model of
//! D4RL AntMaze): a torso sphere of radius 0.25 m carrying four "aux" capsules
//! (0 -> 0.2 (sx, sy, 0)); per leg a hip link (capsule 0 -> 0.2 (sx, sy, 0))
//! hinged about +z at the end of its aux capsule with range +-30 deg, and an
//! ankle link (capsule 0 -> 0.4 (sx, sy, 0)) hinged about `(-1, 1, 0)` (legs 1, 3)
//! or `(1, 1, 0)` (legs 2, 4) with range 30..70 deg (legs 1, 4) or -70..-30 deg
//! (legs 2, 3). All capsules have radius 0.08 m; density 5 kg/m^3 everywhere
//! (total mass 0.91 kg); friction 1; joint damping 1 N m s/rad and armature
//! 1 kg m^2 on the eight hinges; eight motors with gear 150 and controls in
//! [-1, 1]. Legs: 1 = front left (+x, +y), 2 = back left (-x, +y), 3 = back right
//! (-x, -y), 4 = front right (+x, -y) (`(sx, sy)` = the signs of the leg's direction).
//!
//! # Joints: reduced coordinates
//! The legs are **multibody joints** (rapier's reduced-coordinate articulation
//! with a free root), not impulse joints: reduced coordinates cannot drift or
//! separate under the 150 N m motor torques acting on 40-70 g links, joint
//! limits are exact, and rapier's multibodies support MuJoCo's per-DoF
//! `damping` and `armature`, which this model depends on (the armature is what
//! lets gear-150 motors move light legs stably at a 0.01 s step).
//!
//! # Actuation
//! Motor `i` applies the torque `150 a_i` about its hinge axis as a pair of
//! equal and opposite torques on the child and parent links, which is exactly a
//! generalised force on that joint's DoF. Torques are held for the five 0.01 s
//! substeps of one 0.05 s control step. The action vector uses MuJoCo's
//! actuator order [`ACTUATOR_ORDER`]: hip_4, ankle_4, hip_1, ankle_1, hip_2,
//! ankle_2, hip_3, ankle_3.
//!
//! # Observation (29 numbers, [`OBS_DIM`])
//! | index | content |
//! |---|---|
//! | 0, 1 | torso x, y (world, m) |
//! | 2 | torso z |
//! | 3..7 | torso quaternion (w, x, y, z), world from torso |
//! | 7..15 | joint angles (rad), MuJoCo qpos order hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3, hip_4, ankle_4 |
//! | 15..18 | torso linear velocity (world frame, m/s) |
//! | 18..21 | torso angular velocity (torso frame, rad/s; MuJoCo free-joint convention) |
//! | 21..29 | joint velocities (rad/s), same order as the angles |
//!
//! # Limitations
//! MuJoCo's soft contacts (`margin` 0.01, solref/solimp) and RK4 integrator are
//! not reproduced; rapier's default contact model and its semi-implicit
//! integrator are used. Only the sliding friction (1) of `friction="1 0.5 0.5"`
//! exists in rapier (no torsional or rolling friction). Gear 150 is gymnasium's
//! `ant.xml`; D4RL's AntMaze copy of the model uses gear 30 instead. Physics runs
//! in `f64` (`rapier3d-f64`, the rapier build pinned in the workspace). Ant parts do not collide with each other
//! (`conaffinity` 0 in `ant.xml`); they collide with the floor and the walls.
//!
//! # Wall contact
//! [`Ant::touched_wall`] says whether any part of the ant had an active
//! contact with a maze wall at the end of any physics substep of the last
//! control step (rapier's narrow phase, contact points within its default
//! prediction distance that the solver uses); the rollout counts these steps.

use rapier3d_f64::prelude::*;

use super::maze::Maze;

/// Observation size.
pub const OBS_DIM: usize = 29;
/// Action size (number of motors).
pub const ACT_DIM: usize = 8;
/// Physics step (s).
pub const PHYSICS_DT: f64 = 0.01;
/// Physics substeps per control step.
pub const SUBSTEPS: usize = 5;
/// Control step (s).
pub const CONTROL_DT: f64 = PHYSICS_DT * SUBSTEPS as f64;
/// Motor gear: torque (N m) per unit of action.
pub const GEAR: f64 = 150.0;
/// Torso sphere radius (m).
pub const TORSO_RADIUS: f64 = 0.25;
/// Leg capsule radius (m).
pub const LEG_RADIUS: f64 = 0.08;
/// Geometry density (kg/m^3), as `ant.xml`.
pub const DENSITY: f64 = 5.0;
/// Hinge damping (N m s/rad).
pub const JOINT_DAMPING: f64 = 1.0;
/// Hinge armature (kg m^2).
pub const JOINT_ARMATURE: f64 = 1.0;
/// Hip range (rad): +-30 deg.
pub const HIP_RANGE: f64 = 30.0 * std::f64::consts::PI / 180.0;
/// Ankle range magnitude (rad): 30..70 deg.
pub const ANKLE_RANGE: [f64; 2] = [
    30.0 * std::f64::consts::PI / 180.0,
    70.0 * std::f64::consts::PI / 180.0,
];
/// Initial torso height (m): feet just on the floor with ankles at +-1 rad.
pub const INITIAL_Z: f64 = 0.57;
/// Initial |ankle| angle (rad), as the rllab/D4RL `init_qpos`.
pub const INITIAL_ANKLE: f64 = 1.0;

/// Leg direction signs `(sx, sy)` for legs 1..4.
pub const LEG_SIGNS: [[f64; 2]; 4] = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]];
/// Sign of the ankle angle of legs 1..4 (range 30..70 deg or -70..-30 deg).
pub const ANKLE_SIGN: [f64; 4] = [1.0, -1.0, -1.0, 1.0];

/// For action index `i`, the joint index (qpos order) it drives.
pub const ACTUATOR_ORDER: [usize; ACT_DIM] = [6, 7, 0, 1, 2, 3, 4, 5];

/// Lowest torso height (m) of an upright ant: 5 cm above the height at which
/// the torso sphere ([`TORSO_RADIUS`]) lies on the floor. The ant stands at
/// 0.57 m.
pub const MIN_TORSO_Z: f64 = TORSO_RADIUS + 0.05;

/// Whether observation `obs` is an upright ant: torso above [`MIN_TORSO_Z`]
/// and the torso's up axis pointing above the horizontal: `up_z = 1 -
/// 2 (x^2 + y^2)` of the quaternion at indices 3..7 is positive (a flipped
/// ant has it negative).
pub fn upright(obs: &[f64; OBS_DIM]) -> bool {
    let (x, y) = (obs[4], obs[5]);
    let up_z = 1.0 - 2.0 * (x * x + y * y);
    obs[2] > MIN_TORSO_Z && up_z > 0.0
}

/// Torso xy of each observation in `observations`. The episode alignment
/// (observation `t` is the state before action `t`) takes observations
/// `0..n` for `n` actions: [`super::Rollout::xy`] and
/// [`super::Execution::xy`] both do.
pub fn torso_xy(observations: &[[f64; OBS_DIM]]) -> Vec<[f64; 2]> {
    observations.iter().map(|o| [o[0], o[1]]).collect()
}

/// The simulated ant and its world (floor + optional maze walls).
pub struct Ant {
    world: PhysicsWorld,
    torso: RigidBodyHandle,
    /// Parent and child body of joint j (qpos order).
    joint_bodies: [(RigidBodyHandle, RigidBodyHandle); ACT_DIM],
    /// Hinge axis in the parent's frame.
    joint_axes: [Vector; ACT_DIM],
    joints: [MultibodyJointHandle; ACT_DIM],
    /// The maze's wall colliders.
    walls: Vec<ColliderHandle>,
    /// Whether the last control step touched a wall.
    touched_wall: bool,
    time_steps: usize,
}

impl std::fmt::Debug for Ant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ant")
            .field("time_steps", &self.time_steps)
            .finish_non_exhaustive()
    }
}

fn v3(x: f64, y: f64, z: f64) -> Vector {
    Vector::new(x, y, z)
}

impl Ant {
    /// An ant standing at `xy` (torso z = [`INITIAL_Z`], identity orientation,
    /// hips 0, ankles +-[`INITIAL_ANKLE`]) on a floor, with `maze`'s walls when given.
    pub fn new(maze: Option<&Maze>, xy: [f64; 2]) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = v3(0.0, 0.0, -9.81);
        world.integration_parameters.dt = PHYSICS_DT;

        // Floor: a thick fixed box with its top at z = 0.
        let floor = world.insert_body(RigidBodyBuilder::fixed().translation(v3(0.0, 0.0, -0.5)));
        world.insert_collider(
            ColliderBuilder::cuboid(100.0, 100.0, 0.5).friction(1.0),
            Some(floor),
        );
        let mut walls = Vec::new();
        if let Some(maze) = maze {
            for (c, h) in maze.wall_boxes() {
                let b =
                    world.insert_body(RigidBodyBuilder::fixed().translation(v3(c[0], c[1], c[2])));
                walls.push(world.insert_collider(
                    ColliderBuilder::cuboid(h[0], h[1], h[2]).friction(1.0),
                    Some(b),
                ));
            }
        }

        let origin = v3(xy[0], xy[1], INITIAL_Z);
        let free_body = |at: Vector| RigidBodyBuilder::dynamic().translation(at).can_sleep(false);
        let leg_capsule = |to: Vector| {
            ColliderBuilder::capsule_from_endpoints(Vector::ZERO, to, LEG_RADIUS)
                .density(DENSITY)
                .friction(1.0)
        };
        let torso = world.insert_body(free_body(origin));
        world.insert_collider(
            ColliderBuilder::ball(TORSO_RADIUS)
                .density(DENSITY)
                .friction(1.0),
            Some(torso),
        );
        let mut joint_bodies = [(torso, torso); ACT_DIM];
        let mut joint_axes = [Vector::ZERO; ACT_DIM];
        let mut joints = Vec::with_capacity(ACT_DIM);
        for (leg, [sx, sy]) in LEG_SIGNS.into_iter().enumerate() {
            let d = v3(0.2 * sx, 0.2 * sy, 0.0);
            // aux capsule: part of the torso body
            world.insert_collider(leg_capsule(d), Some(torso));
            let hip = world.insert_body(free_body(origin + d));
            world.insert_collider(leg_capsule(d), Some(hip));
            let ankle = world.insert_body(free_body(origin + 2.0 * d));
            world.insert_collider(leg_capsule(2.0 * d), Some(ankle));
            let hip_axis = v3(0.0, 0.0, 1.0);
            // legs 1, 3: (-1, 1, 0); legs 2, 4: (1, 1, 0)
            let ankle_axis = if leg % 2 == 0 {
                v3(-1.0, 1.0, 0.0).normalize()
            } else {
                v3(1.0, 1.0, 0.0).normalize()
            };
            let s = ANKLE_SIGN[leg];
            let ankle_limits = if s > 0.0 {
                [ANKLE_RANGE[0], ANKLE_RANGE[1]]
            } else {
                [-ANKLE_RANGE[1], -ANKLE_RANGE[0]]
            };
            let hip_joint = RevoluteJointBuilder::new(hip_axis)
                .local_anchor1(d)
                .local_anchor2(Vector::ZERO)
                .limits([-HIP_RANGE, HIP_RANGE])
                .contacts_enabled(false);
            let ankle_joint = RevoluteJointBuilder::new(ankle_axis)
                .local_anchor1(d)
                .local_anchor2(Vector::ZERO)
                .limits(ankle_limits)
                .contacts_enabled(false);
            #[allow(clippy::expect_used)]
            let hj = world
                .insert_multibody_joint(torso, hip, hip_joint)
                .expect("a tree joint between fresh bodies is accepted");
            #[allow(clippy::expect_used)]
            let aj = world
                .insert_multibody_joint(hip, ankle, ankle_joint)
                .expect("a tree joint between fresh bodies is accepted");
            joints.push(hj);
            joints.push(aj);
            joint_bodies[2 * leg] = (torso, hip);
            joint_bodies[2 * leg + 1] = (hip, ankle);
            joint_axes[2 * leg] = hip_axis;
            joint_axes[2 * leg + 1] = ankle_axis;
        }
        let mut joints_arr = [joints[0]; ACT_DIM];
        joints_arr.copy_from_slice(&joints);

        let mut ant = Ant {
            world,
            torso,
            joint_bodies,
            joint_axes,
            joints: joints_arr,
            walls,
            touched_wall: false,
            time_steps: 0,
        };
        ant.configure_multibody(origin);
        ant
    }

    /// Damping/armature per DoF, the root pose and the initial ankle angles.
    ///
    /// A new multibody's free root joint starts at the identity pose, so the
    /// root translation is applied as a displacement of its first three DoFs.
    fn configure_multibody(&mut self, origin: Vector) {
        let mut assembly = [0usize; ACT_DIM];
        for (j, handle) in self.joints.iter().enumerate() {
            if let Some((mb, link_id)) = self.world.multibody_joints.get(*handle)
                && let Some(link) = mb.link(link_id)
            {
                assembly[j] = link.assembly_id();
            }
        }
        let Some((mb, _)) = self.world.multibody_joints.get_mut(self.joints[0]) else {
            return;
        };
        let ndofs = mb.ndofs();
        let mut damping = vec![0.0; ndofs];
        let mut armature = vec![0.0; ndofs];
        let mut disp = vec![0.0; ndofs];
        disp[0] = origin.x;
        disp[1] = origin.y;
        disp[2] = origin.z;
        for j in 0..ACT_DIM {
            damping[assembly[j]] = JOINT_DAMPING;
            armature[assembly[j]] = JOINT_ARMATURE;
            if j % 2 == 1 {
                disp[assembly[j]] = ANKLE_SIGN[j / 2] * INITIAL_ANKLE;
            }
        }
        mb.damping_mut().copy_from_slice(&damping);
        mb.armature_mut().copy_from_slice(&armature);
        mb.apply_displacements(&disp);
        mb.forward_kinematics(&self.world.bodies, false);
        mb.update_rigid_bodies(&mut self.world.bodies, false);
    }

    /// Number of control steps taken.
    pub fn time_steps(&self) -> usize {
        self.time_steps
    }

    /// Applies `action` (clamped to [-1, 1], [`ACTUATOR_ORDER`]) for one control
    /// step of [`SUBSTEPS`] physics steps.
    pub fn step(&mut self, action: &[f64; ACT_DIM]) {
        let mut torque = [0.0; ACT_DIM];
        for (i, &a) in action.iter().enumerate() {
            let a = if a.is_finite() {
                a.clamp(-1.0, 1.0)
            } else {
                0.0
            };
            torque[ACTUATOR_ORDER[i]] = GEAR * a;
        }
        self.touched_wall = false;
        for _ in 0..SUBSTEPS {
            self.apply_torques(&torque);
            self.world.step();
            self.touched_wall |= self.wall_contact();
        }
        self.time_steps += 1;
    }

    /// Whether some ant part is in active contact with a wall now (only the
    /// ant is dynamic, so every pair a wall has involves the ant).
    pub fn wall_contact(&self) -> bool {
        self.walls.iter().any(|&w| {
            self.world
                .contact_pairs_with(w)
                .any(|p| p.has_any_active_contact())
        })
    }

    /// Whether the last [`Ant::step`] touched a wall in any of its substeps.
    pub fn touched_wall(&self) -> bool {
        self.touched_wall
    }

    fn apply_torques(&mut self, torque: &[f64; ACT_DIM]) {
        for rb in [self.torso]
            .into_iter()
            .chain(self.joint_bodies.iter().map(|p| p.1))
        {
            if let Some(b) = self.world.bodies.get_mut(rb) {
                b.reset_torques(false);
            }
        }
        for (j, &tau) in torque.iter().enumerate() {
            let (parent, child) = self.joint_bodies[j];
            let Some(prot) = self.world.bodies.get(parent).map(|b| *b.rotation()) else {
                continue;
            };
            let axis = prot * self.joint_axes[j];
            if let Some(b) = self.world.bodies.get_mut(child) {
                b.add_torque(axis * tau, false);
            }
            if let Some(b) = self.world.bodies.get_mut(parent) {
                b.add_torque(-axis * tau, false);
            }
        }
    }

    /// Joint angles (rad) in qpos order.
    pub fn joint_angles(&self) -> [f64; ACT_DIM] {
        let mut q = [0.0; ACT_DIM];
        for (j, h) in self.joints.iter().enumerate() {
            if let Some((mb, link_id)) = self.world.multibody_joints.get(*h)
                && let Some(link) = mb.link(link_id)
            {
                q[j] = link.joint().coords()[3];
            }
        }
        q
    }

    /// Joint velocities (rad/s) in qpos order.
    pub fn joint_velocities(&self) -> [f64; ACT_DIM] {
        let mut qd = [0.0; ACT_DIM];
        for (j, h) in self.joints.iter().enumerate() {
            if let Some((mb, link_id)) = self.world.multibody_joints.get(*h)
                && let Some(link) = mb.link(link_id)
            {
                qd[j] = mb.joint_velocity(link)[0];
            }
        }
        qd
    }

    /// Torso position (world, m).
    pub fn torso_position(&self) -> [f64; 3] {
        self.world
            .bodies
            .get(self.torso)
            .map(|b| {
                let t = b.translation();
                [t.x, t.y, t.z]
            })
            .unwrap_or([f64::NAN; 3])
    }

    /// Torso yaw (rad): the heading of the torso's +x axis in the xy plane.
    pub fn yaw(&self) -> f64 {
        self.world
            .bodies
            .get(self.torso)
            .map(|b| {
                let x = *b.rotation() * Vector::X;
                x.y.atan2(x.x)
            })
            .unwrap_or(0.0)
    }

    /// The 29-number observation (layout in the module docs).
    pub fn observation(&self) -> [f64; OBS_DIM] {
        let mut o = [0.0; OBS_DIM];
        if let Some(b) = self.world.bodies.get(self.torso) {
            let t = b.translation();
            let r = *b.rotation();
            let v = b.linvel();
            let w = r.inverse() * b.angvel();
            o[0] = t.x;
            o[1] = t.y;
            o[2] = t.z;
            o[3] = r.w;
            o[4] = r.x;
            o[5] = r.y;
            o[6] = r.z;
            o[15] = v.x;
            o[16] = v.y;
            o[17] = v.z;
            o[18] = w.x;
            o[19] = w.y;
            o[20] = w.z;
        }
        o[7..15].copy_from_slice(&self.joint_angles());
        o[21..29].copy_from_slice(&self.joint_velocities());
        o
    }

    /// World positions of the four foot tips (end of each ankle capsule's axis), legs 1..4.
    pub fn foot_positions(&self) -> [[f64; 3]; 4] {
        let mut out = [[f64::NAN; 3]; 4];
        for (leg, [sx, sy]) in LEG_SIGNS.into_iter().enumerate() {
            if let Some(b) = self.world.bodies.get(self.joint_bodies[2 * leg + 1].1) {
                let p = b.position().transform_point(v3(0.4 * sx, 0.4 * sy, 0.0));
                out[leg] = [p.x, p.y, p.z];
            }
        }
        out
    }

    /// Total mass of the ant (kg).
    pub fn mass(&self) -> f64 {
        [self.torso]
            .into_iter()
            .chain(self.joint_bodies.iter().map(|p| p.1))
            .filter_map(|h| self.world.bodies.get(h))
            .map(|b| b.mass())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Identity quaternion at 0.57 m: upright; upside down (180 degrees
    /// about x: w = 0, x = 1): up_z = -1; lying at 0.26 m: too low.
    #[test]
    fn upright_reads_height_and_up_axis() {
        let mut o = [0.0; OBS_DIM];
        o[2] = 0.57;
        o[3] = 1.0;
        assert!(upright(&o));
        let mut flipped = o;
        flipped[3] = 0.0;
        flipped[4] = 1.0;
        assert!(!upright(&flipped));
        // 60 degrees about y: up_z = cos 60 = 0.5, still upright.
        let mut tilted = o;
        tilted[3] = 30f64.to_radians().cos();
        tilted[5] = 30f64.to_radians().sin();
        assert!(upright(&tilted));
        let mut low = o;
        low[2] = 0.26;
        assert!(!upright(&low));
    }
}
