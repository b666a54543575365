//! Goal postures that clear the obstacles: [`PandaSolver::clear_postures`]
//! searches for them when every IK posture of a target touches something.
//!
//! IK knows no obstacles. Under a floating sphere the postures it finds from
//! `q0` put the wrist or link 7 into the sphere, while another wrist posture,
//! a hand tilted inside the gripper-down cone, a flange point elsewhere in the
//! reach ball, or another hand rotation (joint 7 turns the hand, which is
//! wider than it is deep) may clear it by a few millimetres. The search
//! samples many such goal postures, scores each by the smallest of its
//! reach term, its gripper-down term and its clearance, and refines the best
//! by gradient ascent on that minimum. The postures it returns are static
//! goal configurations for the warm start; the trajectory still has to get
//! there and away, which the optimiser and the swept check decide.

// Index loops over the seven joints read clearer than zips.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vtla::robot::{IkOptions, IkSolver, IkTarget, Obstacle, OrientationGoal, Pose};
use vtla::scene::{ObjectRole, SceneObject};
use vtla::stl::predicate::PandaGoal;

use super::warm_start::CLEAR;
use super::{DOF, PandaSolver};
use crate::panda::tasks::{PandaTask, goal_predicate};

/// Weight of the gripper-down term (unitless) against the reach term and
/// the clearance (both in metres) in a posture's score.
const DOWN_WEIGHT: f64 = 0.3;
/// Clearance terms count up to this distance (m); a posture whose score
/// reaches it is clear enough and is not refined further.
const ENOUGH: f64 = 0.01;
/// Goal postures sampled per obstructed target.
const SAMPLES: usize = 600;
/// Best samples refined per obstructed target.
const REFINED: usize = 16;
/// Largest hand tilt sampled (rad); the gripper-down term allows ~0.45.
const MAX_TILT: f64 = 0.42;
/// Half-width of the perturbation of `q0` that seeds half of the IK solves
/// (rad); the other half start anywhere within the joint limits.
const SEED_JITTER: f64 = 0.8;

/// How the arm can hold a target's goal, from [`PandaSolver::goal_access`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GoalAccess {
    /// A goal posture that touches nothing is known.
    Clear,
    /// Gripper-down IK reaches the goal, but every goal posture found touches
    /// an obstacle, the table or the arm itself (in practice: a cube right
    /// under a floating sphere).
    Blocked,
    /// Gripper-down IK does not reach the goal (targets under OR nodes may
    /// lie anywhere on the table, much of it out of reach).
    OutOfReach,
}

/// What the gripper-down IK postures alone say about a target's goal
/// ([`PandaSolver::first_access`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FirstAccess {
    /// One of them touches nothing.
    Clear,
    /// There are none.
    OutOfReach,
    /// There are some, and every one touches something.
    Touching,
}

/// A term of a posture's score with its gradient in joint space.
type Term = (f64, [f64; DOF]);

/// Seed of a target's own search generator: the bits of its centre.
fn search_key(o: &SceneObject) -> u64 {
    o.centre
        .iter()
        .fold(0u64, |h, c| h.rotate_left(21) ^ c.to_bits())
}

/// Target `o`'s goal and the generator of its posture search.
fn search_of(o: &SceneObject) -> (PandaGoal, ChaCha8Rng) {
    let goal = PandaGoal {
        centre: Vector3::from(o.centre),
        half_size: o.size,
    };
    (goal, ChaCha8Rng::seed_from_u64(search_key(o)))
}

impl PandaSolver {
    /// Static clearance of posture `q` (m): distance of the arm to the
    /// obstacles and the table, and between its own links.
    pub(super) fn posture_clearance(&self, q: &[f64; DOF], obstacles: &[Obstacle]) -> f64 {
        let Ok(frames) = self.chain.fk(q) else {
            return f64::NEG_INFINITY;
        };
        let own = self
            .collision
            .self_distance(&frames)
            .map_or(f64::INFINITY, |p| p.distance);
        obstacles
            .iter()
            .map(|o| {
                self.collision
                    .distance(&frames, o)
                    .map_or(f64::NEG_INFINITY, |p| p.distance)
            })
            .fold(own, f64::min)
    }

    /// Whether and how the arm can hold target `o`'s goal (the scene is
    /// `objects`): [`GoalAccess::OutOfReach`] when gripper-down IK finds no
    /// posture (IK itself ignores the obstacles; as for the warm start, a hand
    /// tilted away from an obstacle above is tried first), else
    /// [`GoalAccess::Blocked`] when every posture it finds, and every posture
    /// of the wider search of `clear_postures`, touches an obstacle,
    /// the table or the arm itself, else [`GoalAccess::Clear`]. Obstacles
    /// are [`GoalAccess::Clear`] (not goals). Deterministic: every draw comes
    /// from generators keyed by the target's position, so the answer is a
    /// function of the scene alone.
    pub fn goal_access(&self, o: &SceneObject, objects: &[SceneObject]) -> GoalAccess {
        let obstacles = vtla::eval::panda_obstacles(objects);
        match self.first_access(o, objects, &obstacles) {
            FirstAccess::Clear => GoalAccess::Clear,
            FirstAccess::OutOfReach => GoalAccess::OutOfReach,
            FirstAccess::Touching => self.searched_access(o, &obstacles),
        }
    }

    /// The cheap first half of [`Self::goal_access`]: the gripper-down IK
    /// postures of `o` one at a time, stopping at the first that touches
    /// nothing. Its answer is [`Self::goal_access`]'s whenever that is not
    /// [`GoalAccess::Blocked`].
    fn first_access(
        &self,
        o: &SceneObject,
        objects: &[SceneObject],
        obstacles: &[Obstacle],
    ) -> FirstAccess {
        if o.role == ObjectRole::Obstacle {
            return FirstAccess::Clear;
        }
        let seeds = self.ik_seeds(&mut ChaCha8Rng::seed_from_u64(search_key(o)));
        let mut clear = false;
        let found = self.target_postures_until(o, objects, 0.0, &seeds, |q| {
            clear = self.posture_clearance(q, obstacles) > CLEAR;
            clear
        });
        if clear {
            FirstAccess::Clear
        } else if found.is_empty() {
            FirstAccess::OutOfReach
        } else {
            FirstAccess::Touching
        }
    }

    /// The second half of [`Self::goal_access`], for a target whose IK
    /// postures all touch something: clear when the wider search finds a
    /// goal posture that touches nothing.
    fn searched_access(&self, o: &SceneObject, obstacles: &[Obstacle]) -> GoalAccess {
        let (goal, mut rng) = search_of(o);
        if self.clear_posture_exists(&goal, obstacles, &mut rng) {
            GoalAccess::Clear
        } else {
            GoalAccess::Blocked
        }
    }

    /// The targets of `task` whose goals the arm cannot hold without
    /// contact ([`Self::goal_access`] not clear), when the formula needs one
    /// of them ([`Formula::requires_one_of`](vtla::stl::Formula::requires_one_of):
    /// no satisfying trace avoids all their goals); `None` when it does not.
    /// `Some` marks a task that no trajectory of the real arm satisfies, up
    /// to the reach of the IK and posture searches. Generation asks only
    /// whether it is `Some`: [`Self::requires_unreachable`] answers that for
    /// less.
    pub fn unreachable_requirement(&self, task: &PandaTask) -> Option<Vec<u32>> {
        let objects = &task.scene.objects;
        let lost: Vec<(u32, String)> = task
            .scene
            .targets()
            .filter(|o| self.goal_access(o, objects) != GoalAccess::Clear)
            .map(|o| (o.id, goal_predicate(o.id)))
            .collect();
        let names: Vec<&str> = lost.iter().map(|(_, n)| n.as_str()).collect();
        (!lost.is_empty() && task.formula.requires_one_of(&names))
            .then(|| lost.iter().map(|(id, _)| *id).collect())
    }

    /// Whether [`Self::unreachable_requirement`] is `Some`, computed lazily:
    /// targets are examined one at a time, the cheap IK check
    /// (`first_access`) of every target before the wide posture
    /// search of any, and the answer is returned as soon as it is decided.
    /// `requires_one_of` is monotone (a formula that needs one of a set needs
    /// one of every superset), so the answer is decided once the targets
    /// known lost already are required (`true`), or once even the lost ones
    /// together with every target still undecided are not (`false`). The
    /// answer is that of the exhaustive check, target by target (each
    /// target's access is a function of the scene alone); a test compares
    /// the two on sampled tasks.
    pub fn requires_unreachable(&self, task: &PandaTask) -> bool {
        let objects = &task.scene.objects;
        let obstacles = vtla::eval::panda_obstacles(objects);
        let targets: Vec<(&SceneObject, String)> = task
            .scene
            .targets()
            .map(|o| (o, goal_predicate(o.id)))
            .collect();
        // Per target: `Some(true)` lost, `Some(false)` clear, `None` undecided.
        let mut lost: Vec<Option<bool>> = vec![None; targets.len()];
        let decided = |lost: &[Option<bool>]| {
            let names = |keep: fn(Option<bool>) -> bool| -> Vec<&str> {
                targets
                    .iter()
                    .zip(lost)
                    .filter(|(_, l)| keep(**l))
                    .map(|((_, n), _)| n.as_str())
                    .collect()
            };
            if task.formula.requires_one_of(&names(|l| l == Some(true))) {
                Some(true)
            } else if !task.formula.requires_one_of(&names(|l| l != Some(false))) {
                Some(false)
            } else {
                None
            }
        };
        if let Some(answer) = decided(&lost) {
            return answer;
        }
        let mut touching = Vec::new();
        for (i, (o, _)) in targets.iter().enumerate() {
            match self.first_access(o, objects, &obstacles) {
                FirstAccess::Clear => lost[i] = Some(false),
                FirstAccess::OutOfReach => lost[i] = Some(true),
                FirstAccess::Touching => {
                    touching.push(i);
                    continue;
                }
            }
            if let Some(answer) = decided(&lost) {
                return answer;
            }
        }
        for i in touching {
            lost[i] = Some(self.searched_access(targets[i].0, &obstacles) != GoalAccess::Clear);
            if let Some(answer) = decided(&lost) {
                return answer;
            }
        }
        decided(&lost).unwrap_or(false)
    }

    /// [`Self::clear_postures`] of target `o`'s goal, drawn from a generator
    /// of its own keyed by the target's position (itself drawn from the
    /// record's generator): the search leaves the record's later draws (the
    /// warm-start plans) as they would be without it.
    pub(super) fn clear_postures_of(
        &self,
        o: &SceneObject,
        obstacles: &[Obstacle],
    ) -> Vec<[f64; DOF]> {
        let (goal, mut rng) = search_of(o);
        self.clear_postures(&goal, obstacles, &mut rng)
    }

    /// The `SAMPLES` scored goal postures of the search (IK solutions within
    /// the joint limits, in draw order), or `None` as soon as `stop` returns
    /// `true` for a score.
    fn sample_postures<R: Rng + ?Sized>(
        &self,
        goal: &PandaGoal,
        obstacles: &[Obstacle],
        rng: &mut R,
        mut stop: impl FnMut(f64) -> bool,
    ) -> Option<Vec<(f64, [f64; DOF])>> {
        let ik = IkSolver::new(&self.chain, IkOptions::default());
        let inv = self.base.inverse();
        let limits = self.chain.limits();
        let mut frames = vec![Pose::identity(); self.chain.num_links()];
        let centre = goal.centre + Vector3::z() * PandaGoal::HEIGHT_OFFSET;
        let mut pool: Vec<(f64, [f64; DOF])> = Vec::new();
        for _ in 0..SAMPLES {
            // A flange point in the inner 80% of the reach ball (rejection
            // sampling of the unit ball), a hand axis inside the cone.
            let offset = loop {
                let d = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
                if d.norm() < 1.0 {
                    break d * (0.8 * goal.half_size);
                }
            };
            let tilt = rng.random_range(0.0..MAX_TILT);
            let azimuth = rng.random_range(0.0..std::f64::consts::TAU);
            let axis = Vector3::new(
                tilt.sin() * azimuth.cos(),
                tilt.sin() * azimuth.sin(),
                -tilt.cos(),
            );
            let near_q0 = rng.random_bool(0.5);
            let seed: [f64; DOF] = std::array::from_fn(|k| {
                if near_q0 {
                    self.q0[k] + rng.random_range(-SEED_JITTER..SEED_JITTER)
                } else {
                    rng.random_range(limits[k].lower..limits[k].upper)
                }
            });
            let target = IkTarget {
                link: self.link8,
                tool_point: Point3::origin(),
                position: inv * Point3::from(centre + offset),
                orientation: OrientationGoal::Axis {
                    tool: Vector3::z(),
                    root: inv.rotation * axis,
                },
            };
            let Ok(sol) = ik.solve(&target, &seed) else {
                continue;
            };
            let q: [f64; DOF] = std::array::from_fn(|k| sol.q[k]);
            if (0..DOF).any(|k| q[k] < limits[k].lower || q[k] > limits[k].upper) {
                continue;
            }
            let score = Self::score(&self.posture_terms(&q, goal, obstacles, &mut frames));
            if stop(score) {
                return None;
            }
            pool.push((score, q));
        }
        Some(pool)
    }

    /// Goal postures of `goal` that touch nothing, nearest to `q0` first (at
    /// most `REFINED`; empty when the search finds none).
    pub(super) fn clear_postures<R: Rng + ?Sized>(
        &self,
        goal: &PandaGoal,
        obstacles: &[Obstacle],
        rng: &mut R,
    ) -> Vec<[f64; DOF]> {
        let Some(mut pool) = self.sample_postures(goal, obstacles, rng, |_| false) else {
            return Vec::new();
        };
        pool.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut out: Vec<(f64, [f64; DOF])> = pool
            .into_iter()
            .take(REFINED)
            .map(|(_, mut q)| (self.settle(&mut q, goal, obstacles), q))
            .filter(|(score, _)| *score > 0.0)
            .collect();
        // Nearest to `q0` first (by the joint that moves furthest, which sets
        // the travel time).
        let travel = |q: &[f64; DOF]| {
            (0..DOF)
                .map(|k| (q[k] - self.q0[k]).abs())
                .fold(0.0, f64::max)
        };
        out.sort_by(|a, b| travel(&a.1).total_cmp(&travel(&b.1)));
        out.into_iter().map(|(_, q)| q).collect()
    }

    /// Whether [`Self::clear_postures`] (same arguments) is not empty,
    /// without the whole search when it need not run: a refinement step is
    /// kept only when the score rises, so a sampled posture that already
    /// scores above zero is either among the refined ones (and stays above
    /// zero) or is beaten by all of them; either way the search finds a clear
    /// posture. Refinement stops at the first refined posture that clears.
    pub(super) fn clear_posture_exists<R: Rng + ?Sized>(
        &self,
        goal: &PandaGoal,
        obstacles: &[Obstacle],
        rng: &mut R,
    ) -> bool {
        let Some(mut pool) = self.sample_postures(goal, obstacles, rng, |score| score > 0.0) else {
            return true;
        };
        pool.sort_by(|a, b| b.0.total_cmp(&a.0));
        pool.into_iter()
            .take(REFINED)
            .any(|(_, mut q)| self.settle(&mut q, goal, obstacles) > 0.0)
    }

    /// Refines goal posture `q` in place by gradient ascent on a soft
    /// minimum of its score terms (a step is kept only when the hard minimum
    /// improves) and returns its final score (`> 0`: it keeps the goal and
    /// touches nothing).
    fn settle(&self, q: &mut [f64; DOF], goal: &PandaGoal, obstacles: &[Obstacle]) -> f64 {
        const ITERATIONS: usize = 120;
        // Soft-minimum sharpness (1/m).
        const BETA: f64 = 500.0;
        let limits = self.chain.limits();
        let mut frames = vec![Pose::identity(); self.chain.num_links()];
        let mut current = self.posture_terms(q, goal, obstacles, &mut frames);
        let mut score = Self::score(&current);
        let mut step = 0.02;
        for _ in 0..ITERATIONS {
            if score >= ENOUGH || step < 1e-5 {
                break;
            }
            let weights: Vec<f64> = current
                .iter()
                .map(|t| (-BETA * (t.0 - score)).exp())
                .collect();
            let total: f64 = weights.iter().sum();
            let mut g = [0.0; DOF];
            for (w, t) in weights.iter().zip(&current) {
                for k in 0..DOF {
                    g[k] += w / total * t.1[k];
                }
            }
            let norm = g.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm < 1e-12 {
                break;
            }
            let trial: [f64; DOF] = std::array::from_fn(|k| {
                (q[k] + step * g[k] / norm).clamp(limits[k].lower, limits[k].upper)
            });
            let next = self.posture_terms(&trial, goal, obstacles, &mut frames);
            let s = Self::score(&next);
            if s > score {
                (*q, current, score) = (trial, next, s);
                step *= 1.3;
            } else {
                step *= 0.5;
            }
        }
        score
    }

    /// The hard minimum of a posture's terms, capped at `2 ENOUGH`.
    fn score(terms: &[Term]) -> f64 {
        terms.iter().map(|t| t.0).fold(2.0 * ENOUGH, f64::min)
    }

    /// Score terms of posture `q` with their gradients: the reach and
    /// gripper-down terms of `goal` and every link distance to
    /// an obstacle, the table or another link that is below `2 ENOUGH`.
    fn posture_terms(
        &self,
        q: &[f64; DOF],
        goal: &PandaGoal,
        obstacles: &[Obstacle],
        frames: &mut [Pose],
    ) -> Vec<Term> {
        let mut out = Vec::new();
        if self.chain.fk_into(q, frames).is_err() {
            return vec![(f64::NEG_INFINITY, [0.0; DOF])];
        }
        let flange = (self.base * frames[self.link8]).translation.vector;
        let link7 = (self.base * frames[self.link7]).translation.vector;
        let mut cols = vec![Vector3::zeros(); DOF];
        let mut cols7 = vec![Vector3::zeros(); DOF];
        self.goal_jacobians(frames, &mut cols, &mut cols7);
        for (term, w) in [
            (goal.reach(&flange), 1.0),
            (PandaGoal::down(&flange, &link7), DOWN_WEIGHT),
        ] {
            let g = self.joint_gradient(&cols, &cols7, &term.d_flange, &term.d_link7);
            out.push((w * term.value, g.map(|x| w * x)));
        }
        for obstacle in obstacles {
            for prox in self
                .collision
                .link_distances_below(frames, obstacle, 2.0 * ENOUGH)
            {
                let g = self.collision.distance_gradient(&self.chain, frames, &prox);
                out.push((prox.distance, std::array::from_fn(|k| g[k])));
            }
        }
        for prox in self.collision.self_contacts(frames, 2.0 * ENOUGH) {
            let g = self
                .collision
                .self_distance_gradient(&self.chain, frames, &prox);
            out.push((prox.distance, std::array::from_fn(|k| g[k])));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use vtla::robot::{SweepChecker, SweepOptions};

    use super::*;
    use crate::panda::test_objects::{cube, sphere};
    use crate::panda::{Family, PandaScene};

    /// The gripper-down IK solution from `q0` with the flange at `point`.
    fn gripper_down_ik(solver: &PandaSolver, point: Vector3<f64>) -> vtla::robot::IkSolution {
        let target = IkTarget {
            link: solver.link8,
            tool_point: Point3::origin(),
            position: solver.base.inverse() * Point3::from(point),
            orientation: OrientationGoal::gripper_down(),
        };
        IkSolver::new(&solver.chain, IkOptions::default())
            .solve(&target, &solver.q0)
            .unwrap()
    }

    /// A cube under a floating sphere (the geometry of record 4 of seed 1):
    /// the gripper-down IK posture from `q0` puts the arm into the sphere,
    /// and every posture the search returns is checked on its own: the
    /// goal predicate holds on its forward kinematics, and the swept check of
    /// the held posture finds no contact with the sphere, the table or itself.
    #[test]
    fn clear_postures_keep_the_goal_and_touch_nothing() {
        let solver = PandaSolver::new().unwrap();
        let goal = PandaGoal {
            centre: Vector3::new(0.500, -0.437, 0.653),
            half_size: 0.033,
        };
        let obstacles = vec![
            Obstacle::sphere(Point3::new(0.511, -0.397, 0.893), 0.066),
            Obstacle::panda_table(),
        ];
        let chain = &solver.chain;
        let sweep = SweepChecker::new(chain, &solver.collision, SweepOptions::default());
        let point = goal.centre + Vector3::z() * PandaGoal::HEIGHT_OFFSET;
        let ik = gripper_down_ik(&solver, point);
        assert!(ik.position_error < 1e-3);
        let plain = sweep
            .check(&[ik.q.clone(), ik.q.clone()], &obstacles)
            .unwrap();
        assert!(
            plain.first_hit.is_some(),
            "the test needs an obstructed goal"
        );

        let found = solver.clear_postures(&goal, &obstacles, &mut ChaCha8Rng::seed_from_u64(2));
        assert!(!found.is_empty());
        let limits = chain.limits();
        for q in &found {
            assert!((0..DOF).all(|k| q[k] >= limits[k].lower && q[k] <= limits[k].upper));
            let frames = chain.fk(q).unwrap();
            let at = |l: usize| (solver.base * frames[l]).translation.vector;
            assert!(goal.value(&at(solver.link8), &at(solver.link7)) > 0.0);
            let report = sweep.check(&[q.to_vec(), q.to_vec()], &obstacles).unwrap();
            assert!(report.first_hit.is_none(), "{:?}", report.first_hit);
            assert!(report.min_distance > 0.0);
        }
    }

    /// A target is blocked exactly when it is within reach and every goal
    /// posture touches something, and out of reach when no posture reaches
    /// it, by closed-form geometry:
    /// - cube `a = 0.03` on the table at `c`, goal point `p = c + 0.1 z`; a
    ///   sphere of radius 0.06 centred at `p + 0.05 z`. Any goal posture has
    ///   its flange within `a` of `p` and `u` (flange -> link 7) with
    ///   `u_z >= 0.9`, so the point `P = flange + 0.05 u`, on the axis of
    ///   link 7's collision cylinder (which runs from the flange 0.055 m up
    ///   that axis), is within `a + 0.05 |u - z| <= 0.03 + 0.05 sqrt(0.2) =
    ///   0.0524 < 0.06` of the centre: inside the sphere, always a contact;
    /// - the same cube with no obstacle is reached by an IK posture that the
    ///   swept check finds clear (checked here): not blocked;
    /// - a cube at (0.85, 0.70) is 1.12 m from the shoulder (joint 2 at
    ///   z = 0.933), farther than the arm's longest reach from there,
    ///   `|(0.316, 0.0825)| + |(0.384, 0.0825)| + 0.088 + 0.107 = 0.914` m:
    ///   out of reach, whatever is above it.
    #[test]
    fn goal_access_is_blocked_when_reachable_but_every_goal_posture_touches() {
        let solver = PandaSolver::new().unwrap();
        let c = [0.5, 0.0, 0.65];
        let p = [c[0], c[1], c[2] + PandaGoal::HEIGHT_OFFSET];
        let near = cube(2, c, 0.03);
        let lid = sphere(5, [p[0], p[1], p[2] + 0.05], 0.06);
        let access = |o: &SceneObject, objects: &[SceneObject]| solver.goal_access(o, objects);
        assert_eq!(
            access(&near, &[near.clone(), lid.clone()]),
            GoalAccess::Blocked
        );
        assert_eq!(
            access(&lid, &[near.clone(), lid.clone()]),
            GoalAccess::Clear
        );

        // Free: an independent IK posture reaches the goal and touches nothing.
        assert_eq!(
            access(&near, std::slice::from_ref(&near)),
            GoalAccess::Clear
        );
        let ik = gripper_down_ik(&solver, Vector3::from(p));
        let sweep = SweepChecker::new(&solver.chain, &solver.collision, SweepOptions::default());
        let report = sweep
            .check(&[ik.q.clone(), ik.q.clone()], &[Obstacle::panda_table()])
            .unwrap();
        assert!(ik.position_error < 1e-3 && report.first_hit.is_none());

        // Out of reach, with or without a lid.
        let far = cube(1, [0.85, 0.70, 0.65], 0.03);
        let lid_far = sphere(5, [0.85, 0.70, 0.80], 0.06);
        assert_eq!(
            access(&far, std::slice::from_ref(&far)),
            GoalAccess::OutOfReach
        );
        assert_eq!(
            access(&far, &[far.clone(), lid_far]),
            GoalAccess::OutOfReach
        );

        // A task is unreachable when it needs such targets: a blocked one,
        // or one of them when every OR branch holds one; not when a branch
        // with a clear target remains.
        let free = cube(3, [0.45, -0.3, 0.65], 0.03);
        let scene = PandaScene {
            objects: vec![near, far, free, lid],
        };
        let task = |text: &str| PandaTask {
            family: Family::AndOr,
            formula: text.parse().unwrap(),
            scene: scene.clone(),
        };
        // The lazy check says the same as the exhaustive one.
        let needs = |text: &str| {
            let t = task(text);
            let lost = solver.unreachable_requirement(&t);
            assert_eq!(solver.requires_unreachable(&t), lost.is_some(), "{text}");
            lost
        };
        assert_eq!(
            needs("F[0,64] goal_O2 & F[0,64] goal_O3 & G[0,64] !obs_O5"),
            Some(vec![2, 1])
        );
        assert_eq!(
            needs("(F[0,64] goal_O2 | F[0,64] goal_O1) & G[0,64] !obs_O5"),
            Some(vec![2, 1])
        );
        assert_eq!(
            needs("(F[0,64] goal_O2 | F[0,64] goal_O3) & G[0,64] !obs_O5"),
            None
        );
        assert_eq!(needs("F[0,64] goal_O3 & G[0,64] !obs_O5"), None);
    }
}
