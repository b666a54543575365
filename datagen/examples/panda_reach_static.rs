//! Development probe: can each target of a Panda record be reached by a
//! *static* posture that touches nothing? Evidence for records the solver
//! leaves unsolved, independent of the solver's own posture search: it
//! samples gripper-down IK solutions (a random flange point in the reach
//! ball, a random hand axis inside the gripper-down cone, IK seeds near `q0`
//! or anywhere in the joint limits), counts those whose goal value is
//! positive and whose held posture the swept check finds clear of the
//! obstacles, the table and the arm itself, and then refines the ten best by
//! finite-difference ascent on min(reach, 0.3 down, clearance - 1 mm).
//! A refined score <= 0 for a target the formula requires says that no
//! collision-free goal posture was found (evidence, not a proof).
//! The record's task is drawn under the reference rules alone (as
//! `REFERENCE_SCENES=1` in `panda_solve`), without the unreachable-task rule.
//! `cargo run --release -p vtla-datagen --example panda_reach_static -- SEED RECORD [SAMPLES]`
#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use vtla::robot::{
    CollisionModel, CollisionOptions, IkOptions, IkSolver, IkTarget, Obstacle, OrientationGoal,
    PANDA_Q0, Pose, Robot, SweepChecker, SweepOptions, panda_base,
};
use vtla::scene::ObjectRole;
use vtla::stl::predicate::PandaGoal;
use vtla_datagen::panda::{PandaTask, SceneConfig, Skeleton};
use vtla_datagen::seed::record_rng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args[1].parse().unwrap();
    let record: u64 = args[2].parse().unwrap();
    let samples: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let skeleton = Skeleton::panda_q0().unwrap();
    let mut rng = record_rng(seed, record);
    let task = PandaTask::sample(&mut rng, &SceneConfig::default(), &skeleton, None).unwrap();
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let model = CollisionModel::new(&robot, &chain, &CollisionOptions::panda()).unwrap();
    let sweep = SweepChecker::new(&chain, &model, SweepOptions::default());
    let (l7, l8) = (
        chain.link_index("panda_link7").unwrap(),
        chain.link_index("panda_link8").unwrap(),
    );
    let base = panda_base();
    let inv = base.inverse();
    let mut obstacles: Vec<Obstacle> = task
        .scene
        .obstacles()
        .map(|o| Obstacle::sphere(Point3::from(o.centre), o.size))
        .collect();
    obstacles.push(Obstacle::panda_table());
    let ik = IkSolver::new(&chain, IkOptions::default());
    let lo: Vec<f64> = chain.limits().iter().map(|l| l.lower).collect();
    let hi: Vec<f64> = chain.limits().iter().map(|l| l.upper).collect();
    let mut r = rand::rngs::StdRng::seed_from_u64(7);
    println!("{}", task.text());
    let mut frames = vec![Pose::identity(); chain.num_links()];
    for o in task
        .scene
        .objects
        .iter()
        .filter(|o| o.role != ObjectRole::Obstacle)
    {
        let goal = PandaGoal {
            centre: Vector3::from(o.centre),
            half_size: o.size,
        };
        let (mut ok, mut reached, mut best_clear) = (0, 0, f64::NEG_INFINITY);
        let score = |q: &[f64], frames: &mut Vec<Pose>| -> f64 {
            if (0..7).any(|k| q[k] < lo[k] || q[k] > hi[k]) {
                return -1.0;
            }
            chain.fk_into(q, frames).unwrap();
            let f8 = (base * frames[l8]).translation.vector;
            let f7 = (base * frames[l7]).translation.vector;
            let reach = goal.reach(&f8).value;
            let down = PandaGoal::down(&f8, &f7).value;
            let d = sweep
                .check(&[q.to_vec(), q.to_vec()], &obstacles)
                .unwrap()
                .min_distance;
            reach.min(0.3 * down).min(d - 1e-3)
        };
        let mut pool: Vec<(f64, Vec<f64>)> = Vec::new();
        for _ in 0..samples {
            // Flange point inside the reach ball, hand axis in the cone.
            let p = loop {
                let d = Vector3::new(
                    r.random_range(-1.0..1.0),
                    r.random_range(-1.0..1.0),
                    r.random_range(-1.0..1.0),
                );
                if d.norm() < 0.9 {
                    break goal.centre + Vector3::z() * PandaGoal::HEIGHT_OFFSET + d * o.size;
                }
            };
            let tilt: f64 = r.random_range(0.0..0.44);
            let az: f64 = r.random_range(0.0..std::f64::consts::TAU);
            let axis = Vector3::new(tilt.sin() * az.cos(), tilt.sin() * az.sin(), -tilt.cos());
            let start: Vec<f64> = (0..7)
                .map(|k| {
                    if r.random_bool(0.5) {
                        PANDA_Q0[k] + r.random_range(-0.8..0.8)
                    } else {
                        r.random_range(lo[k]..hi[k])
                    }
                })
                .collect();
            let target = IkTarget {
                link: l8,
                tool_point: Point3::origin(),
                position: inv * Point3::from(p),
                orientation: OrientationGoal::Axis {
                    tool: Vector3::z(),
                    root: inv.rotation * axis,
                },
            };
            let Ok(sol) = ik.solve(&target, &start) else {
                continue;
            };
            if (0..7).any(|k| sol.q[k] < lo[k] || sol.q[k] > hi[k]) {
                continue;
            }
            chain.fk_into(&sol.q, &mut frames).unwrap();
            let f8 = (base * frames[l8]).translation.vector;
            let f7 = (base * frames[l7]).translation.vector;
            if goal.value(&f8, &f7) <= 0.0 {
                continue;
            }
            pool.push((score(&sol.q, &mut frames), sol.q.clone()));
            reached += 1;
            let rep = sweep
                .check(&[sol.q.clone(), sol.q.clone()], &obstacles)
                .unwrap();
            best_clear = best_clear.max(rep.min_distance);
            if rep.first_hit.is_none() {
                ok += 1;
            }
        }
        pool.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut refined = f64::NEG_INFINITY;
        for (s0, q0) in pool.iter().take(10) {
            let (mut q, mut sc) = (q0.clone(), *s0);
            let mut step = 0.02;
            for _ in 0..300 {
                let mut g = [0.0; 7];
                for k in 0..6 {
                    let mut qp = q.clone();
                    qp[k] += 1e-5;
                    g[k] = (score(&qp, &mut frames) - sc) / 1e-5;
                }
                let n = g.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-12);
                let qn: Vec<f64> = (0..7).map(|k| q[k] + step * g[k] / n).collect();
                let sn = score(&qn, &mut frames);
                if sn > sc {
                    q = qn;
                    sc = sn;
                    step *= 1.2;
                } else {
                    step *= 0.5;
                }
                if step < 1e-6 {
                    break;
                }
            }
            refined = refined.max(sc);
        }
        println!("O{}: refined best score {refined:+.4}", o.id);
        println!(
            "O{}: {reached} goal postures, {ok} collision-free, best clearance {best_clear:+.4}",
            o.id
        );
    }
}
