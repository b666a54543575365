//! [`PandaScene`]: targets (cubes) and obstacles (spheres) on the table,
//! sampled with the reference distributions and rejection rules.

use nalgebra::Vector3;
use rand::Rng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use vtla::robot::PANDA_TABLE_Z;
use vtla::scene::{MAX_OBJECTS, ObjectRole, SceneObject, Shape};

/// Scene sampling failures.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// More objects than identities.
    #[error("{targets} targets + {obstacles} obstacles exceed the {MAX_OBJECTS} object identities")]
    TooManyObjects {
        /// Targets asked for.
        targets: usize,
        /// Obstacles asked for.
        obstacles: usize,
    },
    /// A target found no place among the objects placed before it.
    #[error("target {target} of {targets} found no valid place in {attempts} draws")]
    NoPlacement {
        /// Index of the target that did not fit (0-based, slot order).
        target: usize,
        /// Targets to place.
        targets: usize,
        /// Draws made for that target.
        attempts: usize,
    },
}

/// Distributions of the Panda scenes (docs/reference.md section 3). Lengths in metres;
/// the table top is at [`PANDA_TABLE_Z`] (not configurable: the collision
/// table, the solver and the renderer use it too).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneConfig {
    /// Cube half-size range `a ~ U(lo, hi)` (default: [0.03, 0.05]).
    pub cube_half_size: [f64; 2],
    /// Target centre x range before the `a` inset (default: [0.25, 0.65]).
    pub target_x: [f64; 2],
    /// Target centre y range before the `a` inset (default: [-0.5, 0.5]).
    pub target_y: [f64; 2],
    /// x range for targets that are children of OR nodes: the whole table with
    /// a 0.05 m margin (default: [0.05, 0.85]).
    pub or_target_x: [f64; 2],
    /// y range for targets under OR nodes (default: [-0.70, 0.70]).
    pub or_target_y: [f64; 2],
    /// Obstacle centre x range before the `r` inset: the whole table with a
    /// 0.05 m margin, as the reference places them (default: [0.05, 0.85]).
    pub obstacle_x: [f64; 2],
    /// Obstacle centre y range before the `r` inset (default: [-0.70, 0.70]).
    pub obstacle_y: [f64; 2],
    /// Obstacle radius range (default: [0.05, 0.10]).
    pub obstacle_radius: [f64; 2],
    /// Probabilities of 0, 1, ... obstacles (default: [.2, .15, .15, .15, .15, .1, .1]).
    pub obstacle_count_probs: Vec<f64>,
    /// Probability that an obstacle floats instead of resting on the table
    /// ("half on the table, half floating"; default: 0.5).
    pub float_probability: f64,
    /// A floating sphere's centre is at `PANDA_TABLE_Z + r + U(lo, hi)` (default: [0.0, 0.5]).
    pub float_height: [f64; 2],
    /// Minimum gap `||c1 - c2|| - sqrt(3)(s1 + s2)` between objects (default: 0.01).
    pub min_gap: f64,
    /// Minimum distance from the arm skeleton at q0, plus `sqrt(3) s` (default: 0.3).
    pub skeleton_clearance: f64,
    /// Draws per object (TeLoGraF's `n_max_tries`): each object is redrawn
    /// until it passes the rejection rules against the arm and the objects
    /// placed before it, up to this many times (default: 1000). A target
    /// that does not fit fails the scene; an obstacle that does not fit ends
    /// the obstacles (the scene keeps those placed, as the reference does;
    /// on the default table this does not happen in practice).
    pub max_attempts: usize,
    /// Redraw the scene of an *unreachable* task (default: true): one whose
    /// formula cannot be satisfied without the goal of a target that the arm
    /// cannot hold without contact, either out of reach (targets under OR
    /// nodes may lie anywhere on the table; the rule fires only when every
    /// branch needs such a target) or blocked: reached gripper-down with the
    /// obstacles ignored, but touching an obstacle, the table or itself in
    /// every goal posture found (in practice a cube under a floating
    /// sphere, where the wrist would have to be inside the sphere). Not a
    /// reference rule: the reference keeps such tasks, its skeleton of points
    /// does not see the contact, and with the real arm geometry about 3% of
    /// its records are then unsolvable. The redraw keeps the family and the
    /// obstacle count, and nearly always the formula shape
    /// (`PandaTask::sample_checked`). `false` gives the reference
    /// distribution. See `PandaSolver::unreachable_requirement`.
    pub reject_unreachable_tasks: bool,
}

impl Default for SceneConfig {
    fn default() -> Self {
        SceneConfig {
            cube_half_size: [0.03, 0.05],
            target_x: [0.25, 0.65],
            target_y: [-0.5, 0.5],
            or_target_x: [0.05, 0.85],
            or_target_y: [-0.70, 0.70],
            obstacle_x: [0.05, 0.85],
            obstacle_y: [-0.70, 0.70],
            obstacle_radius: [0.05, 0.10],
            obstacle_count_probs: vec![0.2, 0.15, 0.15, 0.15, 0.15, 0.1, 0.1],
            float_probability: 0.5,
            float_height: [0.0, 0.5],
            min_gap: 0.01,
            skeleton_clearance: 0.3,
            max_attempts: 1000,
            reject_unreachable_tasks: true,
        }
    }
}

impl SceneConfig {
    /// Draws the obstacle count from [`SceneConfig::obstacle_count_probs`].
    pub fn sample_obstacle_count<R: Rng + ?Sized>(&self, rng: &mut R) -> usize {
        let total: f64 = self.obstacle_count_probs.iter().sum();
        let mut u = rng.random_range(0.0..total.max(f64::MIN_POSITIVE));
        for (k, p) in self.obstacle_count_probs.iter().enumerate() {
            if u < *p {
                return k;
            }
            u -= p;
        }
        self.obstacle_count_probs.len().saturating_sub(1)
    }
}

/// The arm at its start pose as a polyline through its joint origins (world
/// frame), for the placement clearance rule.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    /// Polyline vertices, base to flange.
    pub points: Vec<Vector3<f64>>,
}

impl Skeleton {
    /// The Panda at [`vtla::robot::PANDA_Q0`]: the world-frame origins of
    /// `panda_link0` .. `panda_link8` and `panda_hand` (base at
    /// [`vtla::robot::PANDA_BASE_XYZ`]), from the embedded URDF's FK.
    pub fn panda_q0() -> Result<Skeleton, vtla::robot::RobotError> {
        Skeleton::panda_at(&vtla::robot::PANDA_Q0)
    }

    /// The Panda skeleton at joint angles `q` (the same points as
    /// [`Skeleton::panda_q0`]).
    pub fn panda_at(q: &[f64; 7]) -> Result<Skeleton, vtla::robot::RobotError> {
        use vtla::robot::{Robot, panda_base};
        let robot = Robot::panda()?;
        let chain = robot.panda_arm_chain()?;
        let frames = chain.fk(q)?;
        let base = panda_base();
        let mut points = Vec::new();
        for name in (0..=8)
            .map(|i| format!("panda_link{i}"))
            .chain(["panda_hand".to_owned()])
        {
            let i = chain.link_index(&name)?;
            points.push((base * frames[i]).translation.vector);
        }
        Ok(Skeleton { points })
    }

    /// Distance from `p` to the nearest polyline segment.
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        match self.points.as_slice() {
            [] => f64::INFINITY,
            [only] => (p - only).norm(),
            pts => pts
                .windows(2)
                .map(|w| {
                    let (a, b) = (w[0], w[1]);
                    let ab = b - a;
                    let len2 = ab.norm_squared();
                    let s = if len2 == 0.0 {
                        0.0
                    } else {
                        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
                    };
                    (p - (a + s * ab)).norm()
                })
                .fold(f64::INFINITY, f64::min),
        }
    }
}

/// One tabletop scene: targets first (in the task's slot order), then obstacles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PandaScene {
    /// All objects, with distinct identities.
    pub objects: Vec<SceneObject>,
}

impl PandaScene {
    /// Samples `under_or.len()` targets (`under_or[k]`: target `k` is a child of
    /// an OR node and may use the whole table) and `n_obstacles` obstacles,
    /// in that order, each redrawn up to [`SceneConfig::max_attempts`] times
    /// until it passes the rejection rules. Fails only when a target does not
    /// fit; an obstacle that does not fit ends the obstacles (the scene has
    /// fewer than `n_obstacles`, as in the reference). Identities are a uniformly random choice of distinct ids in `0..11`, so an
    /// id says nothing about an object's role or place.
    pub fn sample<R: Rng + ?Sized>(
        rng: &mut R,
        cfg: &SceneConfig,
        skeleton: &Skeleton,
        under_or: &[bool],
        n_obstacles: usize,
    ) -> Result<PandaScene, SceneError> {
        let n = under_or.len() + n_obstacles;
        if n > MAX_OBJECTS {
            return Err(SceneError::TooManyObjects {
                targets: under_or.len(),
                obstacles: n_obstacles,
            });
        }
        let mut ids: Vec<u32> = (0..MAX_OBJECTS as u32).collect();
        ids.shuffle(rng);
        let tries = cfg.max_attempts.max(1);
        let mut objects: Vec<SceneObject> = Vec::with_capacity(n);
        // Objects are placed one at a time, each redrawn until it fits among
        // the ones already placed (TeLoGraF's procedure): an object's draw
        // never depends on the objects that come after it.
        for (k, &under) in under_or.iter().enumerate() {
            let drawn = (0..tries)
                .map(|_| sample_target(rng, cfg, ids[k], under))
                .find(|obj| fits(cfg, skeleton, &objects, obj));
            let Some(obj) = drawn else {
                return Err(SceneError::NoPlacement {
                    target: k,
                    targets: under_or.len(),
                    attempts: tries,
                });
            };
            objects.push(obj);
        }
        for (placed, &id) in ids[under_or.len()..n].iter().enumerate() {
            let drawn = (0..tries)
                .map(|_| sample_obstacle(rng, cfg, id))
                .find(|obj| fits(cfg, skeleton, &objects, obj));
            let Some(obj) = drawn else {
                tracing::debug!(
                    placed,
                    asked = n_obstacles,
                    "an obstacle found no place; the scene keeps fewer"
                );
                break;
            };
            objects.push(obj);
        }
        Ok(PandaScene { objects })
    }

    /// The targets, in slot order.
    pub fn targets(&self) -> impl Iterator<Item = &SceneObject> {
        self.objects.iter().filter(|o| o.role == ObjectRole::Target)
    }

    /// The obstacles.
    pub fn obstacles(&self) -> impl Iterator<Item = &SceneObject> {
        self.objects
            .iter()
            .filter(|o| o.role == ObjectRole::Obstacle)
    }
}

/// The rejection rules: `obj` keeps `skeleton_clearance + sqrt(3) s` from the
/// arm skeleton ([`clears_arm`]) and a gap of `min_gap` from every object in
/// `placed` ([`object_gap`] >= `min_gap`).
fn fits(cfg: &SceneConfig, skeleton: &Skeleton, placed: &[SceneObject], obj: &SceneObject) -> bool {
    clears_arm(skeleton, obj, cfg.skeleton_clearance)
        && placed.iter().all(|o| object_gap(o, obj) >= cfg.min_gap)
}

/// The generator's arm rule: `obj`'s centre is at least `clearance + sqrt(3) s`
/// from the arm skeleton ([`SceneConfig::skeleton_clearance`]).
pub fn clears_arm(skeleton: &Skeleton, obj: &SceneObject, clearance: f64) -> bool {
    skeleton.distance(&Vector3::from(obj.centre)) >= clearance + 3f64.sqrt() * obj.size
}

/// The generator's gap between two objects: `||c1 - c2|| - sqrt(3)(s1 + s2)`
/// (each object's bounding sphere of radius `sqrt(3) s`). Placement needs it
/// to be at least [`SceneConfig::min_gap`]; scene files are held to the same rule.
pub fn object_gap(a: &SceneObject, b: &SceneObject) -> f64 {
    (Vector3::from(a.centre) - Vector3::from(b.centre)).norm() - 3f64.sqrt() * (a.size + b.size)
}

/// The margin between an object and the arm, for messages: the distance from
/// its centre to the arm skeleton minus `sqrt(3) s` ([`clears_arm`] asks for
/// at least [`SceneConfig::skeleton_clearance`]).
pub fn arm_margin(skeleton: &Skeleton, obj: &SceneObject) -> f64 {
    skeleton.distance(&Vector3::from(obj.centre)) - 3f64.sqrt() * obj.size
}

fn sample_target<R: Rng + ?Sized>(
    rng: &mut R,
    cfg: &SceneConfig,
    id: u32,
    under_or: bool,
) -> SceneObject {
    let a = rng.random_range(cfg.cube_half_size[0]..=cfg.cube_half_size[1]);
    let (xr, yr) = if under_or {
        (cfg.or_target_x, cfg.or_target_y)
    } else {
        (cfg.target_x, cfg.target_y)
    };
    SceneObject {
        id,
        role: ObjectRole::Target,
        shape: Shape::Cube,
        centre: [
            uniform(rng, xr[0] + a, xr[1] - a),
            uniform(rng, yr[0] + a, yr[1] - a),
            PANDA_TABLE_Z + a,
        ],
        size: a,
    }
}

fn sample_obstacle<R: Rng + ?Sized>(rng: &mut R, cfg: &SceneConfig, id: u32) -> SceneObject {
    let r = rng.random_range(cfg.obstacle_radius[0]..=cfg.obstacle_radius[1]);
    let lift = if rng.random_bool(cfg.float_probability.clamp(0.0, 1.0)) {
        uniform(rng, cfg.float_height[0], cfg.float_height[1])
    } else {
        0.0
    };
    SceneObject {
        id,
        role: ObjectRole::Obstacle,
        shape: Shape::Sphere,
        centre: [
            uniform(rng, cfg.obstacle_x[0] + r, cfg.obstacle_x[1] - r),
            uniform(rng, cfg.obstacle_y[0] + r, cfg.obstacle_y[1] - r),
            PANDA_TABLE_Z + r + lift,
        ],
        size: r,
    }
}

fn uniform<R: Rng + ?Sized>(rng: &mut R, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}
