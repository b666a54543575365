//! Warm starts: [`PandaSolver`] draws a *plan* from the formula (which targets
//! to reach and when) and interpolates joint-space moves between gripper-down
//! IK postures of the targets (or the clear postures of [`super::posture`]),
//! sending a hop round an obstacle's zone through a via point.

// Index loops over the seven joints and the 65 states read clearer than zips.
#![allow(clippy::needless_range_loop)]

use std::collections::BTreeMap;

use nalgebra::{Point3, Vector3};
use rand::Rng;
use vtla::eval::panda_obstacles;
use vtla::robot::{IkOptions, IkSolver, IkTarget, Obstacle, OrientationGoal, Pose};
use vtla::scene::{ObjectRole, SceneObject};
use vtla::stl::Formula;
use vtla::stl::predicate::{PandaGoal, panda_obstacle};

use super::*;
use crate::panda::tasks::{PandaTask, goal_predicate};

/// How far above a target the optional via point of a hop is (m).
const VIA_LIFT: f64 = 0.15;

/// IK solutions per scene object, at the reach-ball centre and above it;
/// the first of each list is the one found from `q0`; for a target all of
/// whose IK postures touch something, the clear postures of
/// [`PandaSolver::clear_postures`] come next.
pub(super) struct Waypoints {
    at: Vec<Vec<[f64; DOF]>>,
    above: Vec<Vec<[f64; DOF]>>,
}

/// A goal posture closer than this to anything (m) counts as touching it
/// (the swept check's resolution is 1 mm).
pub(super) const CLEAR: f64 = 2e-3;

/// IK seeds per waypoint: `q0` and this many minus one perturbations.
const IK_VARIANTS: usize = 4;

/// Half-width of the uniform perturbation of the IK seeds (rad).
const IK_SEED_JITTER: f64 = 0.6;

/// One planned visit of a target.
#[derive(Clone, Copy, Debug)]
struct Visit {
    /// Index into the scene's objects.
    target: usize,
    /// The drawn absolute step (orders the visits).
    step: usize,
    /// Steps to stay once there.
    stay: usize,
    /// The visit whose arrival the window is relative to (`None`: step 0).
    anchor: Option<usize>,
    /// The window `[a, b]` relative to the anchor (`(0, 0)`: at the anchor).
    window: (usize, usize),
    /// The drawn offset within the window.
    offset: usize,
}

/// `(X, Y)` target indices of every `!X U[a,b] Y` with goal predicates X, Y.
fn until_pairs(f: &Formula, targets: &BTreeMap<String, usize>) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    if let Formula::Until { left, right, .. } = f
        && let (Formula::Not { arg }, Formula::Pred { name: y }) = (left.as_ref(), right.as_ref())
        && let (Formula::Pred { name: x }, Some(&yi)) = (arg.as_ref(), targets.get(y))
        && let Some(&xi) = targets.get(x)
    {
        out.push((xi, yi));
    }
    for c in f.children() {
        out.extend(until_pairs(c, targets));
    }
    out
}

impl PandaSolver {
    /// Draws a plan from the formula: one [`Visit`] per goal to reach, with
    /// a step drawn in every F/U window (biased early, so later visits have
    /// time), one branch of every OR, and the stay of a G around a goal. A
    /// window nested under a goal (`F[a,b](X & F[c,d] Y)`) is relative to the
    /// visit of that goal (`anchor`).
    fn plan<R: Rng + ?Sized>(
        f: &Formula,
        t0: usize,
        anchor: Option<usize>,
        targets: &BTreeMap<String, usize>,
        rng: &mut R,
        out: &mut Vec<Visit>,
    ) {
        match f {
            Formula::Pred { name } => {
                if let Some(&k) = targets.get(name) {
                    out.push(Visit {
                        target: k,
                        step: t0,
                        stay: 0,
                        anchor,
                        window: (0, 0),
                        offset: 0,
                    });
                }
            }
            Formula::Always { interval, arg } => {
                let start = out.len();
                Self::plan(arg, t0, anchor, targets, rng, out);
                for visit in &mut out[start..] {
                    visit.stay += interval.b() as usize;
                }
            }
            Formula::Eventually { interval, arg }
            | Formula::Until {
                interval,
                right: arg,
                ..
            } => {
                let (a, b) = (interval.a() as usize, interval.b() as usize);
                let u: f64 = rng.random();
                let offset = a + ((b.min(STEPS) - a.min(STEPS)) as f64 * u * u).round() as usize;
                let start = out.len();
                Self::plan(arg, (t0 + offset).min(STEPS), anchor, targets, rng, out);
                // The visits this window creates directly (not nested deeper) take its timing.
                for visit in &mut out[start..] {
                    if visit.anchor == anchor && visit.window == (0, 0) {
                        visit.window = (a, b);
                        visit.offset = offset;
                    }
                }
            }
            Formula::And { args } => {
                // Goals first: they anchor the windows of their sibling F's.
                let start = out.len();
                for a in args
                    .iter()
                    .filter(|a| !matches!(a, Formula::Eventually { .. } | Formula::Until { .. }))
                {
                    Self::plan(a, t0, anchor, targets, rng, out);
                }
                let inner = if out.len() > start {
                    Some(start)
                } else {
                    anchor
                };
                for a in args
                    .iter()
                    .filter(|a| matches!(a, Formula::Eventually { .. } | Formula::Until { .. }))
                {
                    Self::plan(a, t0, inner, targets, rng, out);
                }
            }
            Formula::Or { args } => {
                let pick = rng.random_range(0..args.len());
                Self::plan(&args[pick], t0, anchor, targets, rng, out);
            }
            Formula::Not { .. } | Formula::True | Formula::False => {}
        }
    }

    /// A warm-start control sequence for one random plan (raw, pre-tanh):
    /// visits in order of their drawn steps, each reached at its drawn offset
    /// from its anchor's arrival, or as soon as the joint speed allows, and
    /// held for its stay.
    pub(super) fn warm_start<R: Rng + ?Sized>(
        &self,
        task: &PandaTask,
        waypoints: &Waypoints,
        speed: f64,
        rng: &mut R,
    ) -> Vec<f64> {
        let targets: BTreeMap<String, usize> = task
            .scene
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.role != ObjectRole::Obstacle)
            .map(|(i, o)| (goal_predicate(o.id), i))
            .collect();
        let obstacle_zones: Vec<(Vector3<f64>, f64)> = task
            .scene
            .obstacles()
            .map(|o| (Vector3::from(o.centre), o.size))
            .collect();
        let mut visits = Vec::new();
        Self::plan(&task.formula, 0, None, &targets, rng, &mut visits);
        // `!X U Y`: every visit of X comes after the first visit of Y.
        // Repeated to a fixed point for chains (`!X U Y & !Y U Z`).
        let pairs = until_pairs(&task.formula, &targets);
        for _ in 0..=pairs.len() {
            let mut changed = false;
            for &(x, y) in &pairs {
                let y_step = visits
                    .iter()
                    .filter(|v| v.target == y)
                    .map(|v| v.step)
                    .min();
                if let Some(ys) = y_step {
                    for v in visits.iter_mut().filter(|v| v.target == x && v.step <= ys) {
                        v.step = ys + 1;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let mut order: Vec<usize> = (0..visits.len()).collect();
        order.sort_by_key(|&i| (visits[i].step, i));
        // Schedule: (joint target, arrive step, leave step), in visit order.
        let mut arrival = vec![0usize; visits.len()];
        let mut schedule = Vec::new();
        let (mut t_cur, mut q_cur) = (0usize, self.q0);
        let travel = |a: &[f64; DOF], b: &[f64; DOF]| {
            let far = (0..DOF).map(|k| (b[k] - a[k]).abs()).fold(0.0, f64::max);
            (far / (speed * DT)).ceil() as usize
        };
        for &i in &order {
            let v = visits[i];
            // Half of the visits use the posture found from q0, the others
            // one of the alternatives.
            let pick = |list: &Vec<[f64; DOF]>, rng: &mut R| match list.len() {
                0 => None,
                1 => Some(list[0]),
                _ if rng.random_bool(0.5) => Some(list[0]),
                n => Some(list[rng.random_range(1..n)]),
            };
            let Some(qk) = pick(&waypoints.at[v.target], rng) else {
                continue;
            };
            // Half of the hops come down onto the target from above it, which
            // clears obstacles on the table between two targets.
            let mut via = if rng.random_bool(0.5) {
                pick(&waypoints.above[v.target], rng)
            } else {
                None
            };
            // A straight joint-space hop whose flange path crosses an
            // obstacle's predicate zone goes round it instead.
            if via.is_none() {
                via = self.detour(&q_cur, &qk, &obstacle_zones);
            }
            let mut ready = t_cur + travel(&q_cur, &qk);
            if let Some(qv) = via {
                let at_via = (t_cur + travel(&q_cur, &qv)).min(STEPS);
                schedule.push((qv, at_via, at_via));
                ready = at_via + travel(&qv, &qk);
            }
            let base = v.anchor.map_or(0, |a| arrival[a]);
            let arrive = ready.max(base + v.offset).min(STEPS);
            arrival[i] = arrive;
            let leave = (arrive + v.stay).min(STEPS);
            schedule.push((qk, arrive, leave));
            (t_cur, q_cur) = (leave, qk);
        }
        let mut q = self.q0;
        let mut raw = Vec::with_capacity(STEPS * DOF);
        let mut next = 0;
        for t in 0..STEPS {
            while next < schedule.len() && t >= schedule[next].2 && schedule[next].2 > 0 {
                next += 1;
            }
            let (target, arrive) = schedule.get(next).map_or((q, t), |s| (s.0, s.1));
            let steps_left = arrive.saturating_sub(t).max(1) as f64;
            for k in 0..DOF {
                let u = ((target[k] - q[k]) / (steps_left * DT)).clamp(-speed, speed);
                q[k] += u * DT;
                raw.push(u.atanh());
            }
        }
        raw
    }

    /// A via configuration that takes the flange round the obstacle zone
    /// which the straight joint-space move `from -> to` crosses deepest, or
    /// `None` when the move stays clear (or no gripper-down IK reaches the
    /// detour point). The detour point lies `DETOUR_CLEARANCE` outside the
    /// zone (`sqrt(3) r` around the centre), on the side of the crossing,
    /// tilted upwards so it never dives towards the table.
    fn detour(
        &self,
        from: &[f64; DOF],
        to: &[f64; DOF],
        zones: &[(Vector3<f64>, f64)],
    ) -> Option<[f64; DOF]> {
        const SAMPLES: usize = 12;
        const DETOUR_CLEARANCE: f64 = 0.04;
        if zones.is_empty() {
            return None;
        }
        let mut frames = vec![Pose::identity(); self.chain.num_links()];
        // Deepest crossing: (zone value, flange, obstacle, configuration).
        let mut worst: Option<(f64, Vector3<f64>, usize, [f64; DOF])> = None;
        for i in 1..SAMPLES {
            let s = i as f64 / SAMPLES as f64;
            let q: [f64; DOF] = std::array::from_fn(|k| from[k] + s * (to[k] - from[k]));
            self.chain.fk_into(&q, &mut frames).ok()?;
            let flange = (self.base * frames[self.link8]).translation.vector;
            for (j, (c, r)) in zones.iter().enumerate() {
                let h = panda_obstacle(&flange, c, *r).0;
                if h > 0.0 && worst.is_none_or(|w| h > w.0) {
                    worst = Some((h, flange, j, q));
                }
            }
        }
        let (_, flange, j, seed) = worst?;
        let (c, r) = zones[j];
        let mut dir = flange - c;
        dir.z = dir.z.max(0.5 * dir.norm());
        let dir = dir.try_normalize(1e-9).unwrap_or_else(Vector3::z);
        let point = c + dir * (3f64.sqrt() * r + DETOUR_CLEARANCE);
        let ik = IkSolver::new(&self.chain, IkOptions::default());
        let target = IkTarget {
            link: self.link8,
            tool_point: Point3::origin(),
            position: self.base.inverse() * Point3::from(point),
            orientation: OrientationGoal::gripper_down(),
        };
        let sol = ik.solve(&target, &seed).ok()?;
        (sol.position_error < 0.02).then(|| std::array::from_fn(|k| sol.q[k]))
    }

    /// Gripper-down IK solutions of the flange at each target's reach-ball
    /// centre and `VIA_LIFT` above it: the one found from `q0`, then up to
    /// `IK_VARIANTS - 1` more from random perturbations of `q0` (other elbow
    /// and wrist postures, which some obstacles above a target require).
    pub(super) fn waypoints<R: Rng + ?Sized>(&self, task: &PandaTask, rng: &mut R) -> Waypoints {
        let seeds = self.ik_seeds(rng);
        let objects = &task.scene.objects;
        let mut at = self.ik_waypoints(objects, 0.0, &seeds);
        // A target whose every IK posture touches something gets the
        // postures of a wider search that clear it, right after the one
        // found from `q0`.
        let obstacles = panda_obstacles(objects);
        for (o, postures) in objects.iter().zip(at.iter_mut()) {
            if o.role == ObjectRole::Obstacle || self.any_clear(postures, &obstacles) {
                continue;
            }
            let found = self.clear_postures_of(o, &obstacles);
            let at = 1.min(postures.len());
            postures.splice(at..at, found);
        }
        Waypoints {
            at,
            above: self.ik_waypoints(objects, VIA_LIFT, &seeds),
        }
    }

    /// IK seeds: `q0`, then `IK_VARIANTS - 1` perturbations of it (joint 7
    /// kept, see [`Self::target_postures`]).
    pub(super) fn ik_seeds<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<[f64; DOF]> {
        (0..IK_VARIANTS)
            .map(|i| {
                std::array::from_fn(|k| {
                    let jitter = if i == 0 || k == DOF - 1 {
                        0.0
                    } else {
                        rng.random_range(-IK_SEED_JITTER..IK_SEED_JITTER)
                    };
                    self.q0[k] + jitter
                })
            })
            .collect()
    }

    /// Whether one of `postures` is farther than `CLEAR` from every obstacle,
    /// the table and itself.
    pub(super) fn any_clear(&self, postures: &[[f64; DOF]], obstacles: &[Obstacle]) -> bool {
        postures
            .iter()
            .any(|q| self.posture_clearance(q, obstacles) > CLEAR)
    }

    /// [`Self::target_postures`] of every scene object (empty for obstacles).
    fn ik_waypoints(
        &self,
        objects: &[SceneObject],
        lift: f64,
        seeds: &[[f64; DOF]],
    ) -> Vec<Vec<[f64; DOF]>> {
        objects
            .iter()
            .map(|o| self.target_postures(o, objects, lift, seeds))
            .collect()
    }

    /// Distinct gripper-down IK solutions (one per seed at most) of the
    /// flange `lift` metres above target `o`'s reach-ball centre (empty for
    /// obstacles and unreachable points); `objects` is the scene, whose
    /// obstacles decide whether a tilted hand comes first.
    pub(super) fn target_postures(
        &self,
        o: &SceneObject,
        objects: &[SceneObject],
        lift: f64,
        seeds: &[[f64; DOF]],
    ) -> Vec<[f64; DOF]> {
        self.target_postures_until(o, objects, lift, seeds, |_| false)
    }

    /// [`Self::target_postures`] in their order, stopping after the first
    /// for which `stop` returns `true` (the postures up to and including it).
    pub(super) fn target_postures_until(
        &self,
        o: &SceneObject,
        objects: &[SceneObject],
        lift: f64,
        seeds: &[[f64; DOF]],
        mut stop: impl FnMut(&[f64; DOF]) -> bool,
    ) -> Vec<[f64; DOF]> {
        let ik = IkSolver::new(&self.chain, IkOptions::default());
        let inv = self.base.inverse();
        let mut found: Vec<[f64; DOF]> = Vec::new();
        if o.role == ObjectRole::Obstacle {
            return found;
        }
        let goal = Vector3::new(
            o.centre[0],
            o.centre[1],
            o.centre[2] + PandaGoal::HEIGHT_OFFSET + lift,
        );
        // Under an obstacle the tilted posture comes first: it is
        // the one the warm start prefers.
        let mut goals = vec![(goal, -Vector3::z())];
        if lift == 0.0
            && let Some(tilted) = Self::tilted_goal(&goal, o.size, objects)
        {
            goals.insert(0, tilted);
        }
        for (point, axis) in goals {
            let target = IkTarget {
                link: self.link8,
                tool_point: Point3::origin(),
                position: inv * Point3::from(point),
                orientation: OrientationGoal::Axis {
                    tool: Vector3::z(),
                    root: inv.rotation * axis,
                },
            };
            for seed in seeds {
                let Ok(sol) = ik.solve(&target, seed) else {
                    continue;
                };
                if sol.position_error >= 0.5 * o.size {
                    continue;
                }
                // Joint 7 turns the hand about the flange axis, which
                // moves neither the flange nor the link7 -> link8
                // direction: the goal does not depend on it, so the
                // warm start leaves it at q0's.
                let q: [f64; DOF] =
                    std::array::from_fn(|k| if k == DOF - 1 { self.q0[k] } else { sol.q[k] });
                let distinct = found
                    .iter()
                    .all(|f| (0..DOF).any(|k| (f[k] - q[k]).abs() > 0.1));
                if distinct {
                    found.push(q);
                    if stop(&q) {
                        return found;
                    }
                }
            }
        }
        found
    }

    /// For a goal point with an obstacle sphere above it (within reach of
    /// link 7, 0.107 m above the flange): a flange point inside the reach
    /// ball but shifted away from the obstacle, and a hand axis tilted
    /// `TILT` towards it, which swings link 7 and the wrist away from the
    /// sphere while the gripper still counts as down (`u_z >= 0.9`).
    fn tilted_goal(
        goal: &Vector3<f64>,
        half_size: f64,
        objects: &[SceneObject],
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        const TILT: f64 = 0.35; // rad, about 20 degrees (the limit is ~25.8)
        const REACH: f64 = 0.25; // how far up an obstacle counts as above, m
        let blocker = objects
            .iter()
            .filter(|b| b.role == ObjectRole::Obstacle)
            .map(|b| (Vector3::from(b.centre), b.size))
            .filter(|(c, r)| {
                let h = (c.xy() - goal.xy()).norm();
                c.z > goal.z && c.z - r < goal.z + REACH && h < r + 0.12
            })
            .min_by(|a, b| (a.0 - goal).norm().total_cmp(&(b.0 - goal).norm()))?;
        let (c, _) = blocker;
        // Horizontal unit vector from the goal towards the obstacle (any
        // direction, here towards the robot base, when it is straight above).
        let towards = Vector3::new(c.x - goal.x, c.y - goal.y, 0.0)
            .try_normalize(1e-3)
            .unwrap_or_else(|| Vector3::new(-goal.x, -goal.y, 0.0).normalize());
        let point = goal - towards * (0.5 * half_size) - Vector3::z() * (0.3 * half_size);
        let axis = -Vector3::z() * TILT.cos() + towards * TILT.sin();
        Some((point, axis))
    }
}

#[cfg(test)]
mod tests {

    use super::*;

    /// The tilted posture under an obstacle: the flange point is inside the
    /// reach ball, the hand still counts as down, and link 7 (0.107 m up the
    /// hand axis) is farther from the obstacle than with the hand straight down.
    #[test]
    fn tilted_goal_keeps_the_goal_and_clears_the_obstacle() {
        use crate::panda::test_objects::{cube, sphere};
        let cube = cube(3, [0.45, 0.2, 0.66], 0.04);
        let sphere = sphere(5, [0.47, 0.19, 0.9], 0.06);
        let goal = PandaGoal {
            centre: Vector3::from(cube.centre),
            half_size: cube.size,
        };
        let point = Vector3::new(0.45, 0.2, 0.76);
        let objects = vec![cube, sphere];
        let (flange, axis) = PandaSolver::tilted_goal(&point, 0.04, &objects).unwrap();
        let link7 = flange - 0.107 * axis;
        assert!(goal.reach(&flange).value > 0.0);
        assert!(PandaGoal::down(&flange, &link7).value > 0.0);
        let c: Vector3<f64> = Vector3::from(objects[1].centre);
        let straight: Vector3<f64> = point + 0.107 * Vector3::z();
        assert!((link7 - c).norm() > (straight - c).norm() + 0.03);
        // Nothing above: no tilted posture.
        assert!(PandaSolver::tilted_goal(&point, 0.04, &objects[..1]).is_none());
    }
}
