//! Panda expert solver: written demonstrations re-verify from their stored
//! numbers with an independent check, impossible tasks are reported, and the
//! output does not depend on the thread count.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;

use nalgebra::Vector3;
use rayon::prelude::*;
use vtla::robot::{PANDA_Q0, Robot, panda_base};
use vtla::scene::{ObjectRole, SceneObject, Shape};
use vtla::stl::predicate::{PandaGoal, panda_obstacle};
use vtla::stl::{Formula, Monitor};
use vtla_datagen::panda::{
    self, DT, Family, PandaConfig, PandaRecord, PandaScene, PandaSolver, PandaTask, STEPS, Skeleton,
};
use vtla_datagen::seed::record_rng;

fn run(jobs: usize, records: u64) -> Vec<PandaRecord> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .unwrap();
    let solver = PandaSolver::new().unwrap();
    let skeleton = Skeleton::panda_q0().unwrap();
    let cfg = PandaConfig::default();
    let outcomes: Vec<_> = pool.install(|| {
        (0..records)
            .into_par_iter()
            .map(|i| panda::generate_record(&solver, &skeleton, &cfg, 5, i))
            .collect()
    });
    outcomes.into_iter().filter_map(|o| o.record).collect()
}

/// Exact robustness recomputed from the stored joint values: FK of the
/// embedded Panda, the reference predicates, the exact monitor.
fn independent_robustness(r: &PandaRecord, q: &[[f64; 7]]) -> f64 {
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let (i7, i8) = (
        chain.link_index("panda_link7").unwrap(),
        chain.link_index("panda_link8").unwrap(),
    );
    let mut cols: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for qt in q {
        let frames = chain.fk(qt).unwrap();
        let flange = (panda_base() * frames[i8]).translation.vector;
        let link7 = (panda_base() * frames[i7]).translation.vector;
        for o in &r.objects {
            let c = Vector3::from(o.centre);
            let (name, h) = match o.role {
                ObjectRole::Obstacle => (
                    format!("obs_O{}", o.id),
                    panda_obstacle(&flange, &c, o.size).0,
                ),
                _ => (
                    format!("goal_O{}", o.id),
                    PandaGoal {
                        centre: c,
                        half_size: o.size,
                    }
                    .value(&flange, &link7),
                ),
            };
            cols.entry(name).or_default().push(h);
        }
    }
    let f: Formula = r.formula.parse().unwrap();
    assert_eq!(f, r.formula_json);
    let m = Monitor::<f64>::new(&f);
    m.robustness(&m.trace_from_columns(&cols).unwrap())
}

#[test]
fn written_demonstrations_reverify_and_threads_do_not_matter() {
    let one = run(1, 8);
    let two = run(2, 8);
    assert_eq!(
        serde_json::to_string(&one).unwrap(),
        serde_json::to_string(&two).unwrap(),
        "--jobs 1 and --jobs 2 differ"
    );
    assert!(one.len() >= 4, "only {} of 8 records solved", one.len());
    let solver = PandaSolver::new().unwrap();
    for r in &one {
        assert!(!r.demos.is_empty() && r.demos.len() <= 2);
        for d in &r.demos {
            assert_eq!(d.q.len(), STEPS + 1);
            assert_eq!(d.u.len(), STEPS);
            assert_eq!(d.q[0], PANDA_Q0);
            // Joint limits as published (docs/reference.md section 3).
            let lower = [
                -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
            ];
            let upper = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];
            for q in &d.q {
                for k in 0..7 {
                    assert!(q[k] >= lower[k] && q[k] <= upper[k], "joint {k}: {}", q[k]);
                }
            }
            for t in 0..STEPS {
                for k in 0..7 {
                    assert!(d.u[t][k].abs() <= 1.0);
                    assert!((d.q[t + 1][k] - (d.q[t][k] + d.u[t][k] * DT)).abs() < 1e-12);
                }
            }
            let rho = independent_robustness(r, &d.q);
            assert!(rho > 0.0, "record {} demo robustness {rho}", r.index);
            assert!((rho - d.robustness).abs() < 1e-9);
            assert!(d.clearance >= panda::VERIFY_CLEARANCE, "{}", d.clearance);
            // And the solver's own full check (limits, swept collisions) agrees.
            let task = PandaTask {
                family: r.family,
                formula: r.formula_json.clone(),
                scene: PandaScene {
                    objects: r.objects.clone(),
                },
            };
            solver.verify(&task, &d.u).unwrap();
        }
    }
}

/// Reach a cube 0.5 m away within one step (0.05 s at <= 1 rad/s): impossible.
fn impossible_task() -> PandaTask {
    let cube = SceneObject {
        id: 3,
        role: ObjectRole::Target,
        shape: Shape::Cube,
        centre: [0.45, 0.45, 0.66],
        size: 0.04,
    };
    PandaTask {
        family: Family::ReachStay,
        formula: "F[0,1] goal_O3".parse().unwrap(),
        scene: PandaScene {
            objects: vec![cube],
        },
    }
}

#[test]
fn impossible_task_has_no_demonstration() {
    let task = impossible_task();
    let solver = PandaSolver::new().unwrap();
    let cfg = vtla_datagen::panda::SolverConfig {
        iterations: 20,
        restarts: 0,
        ..Default::default()
    };
    let report = solver.solve(&task, &cfg, &mut record_rng(0, 0));
    assert!(report.demos.is_empty());
    assert!(report.rejections.contains_key("robustness"));
}

/// Verification keeps 1 mm between the arm's collision geometry and anything
/// else: a ball 1.5 mm from the arm at rest is a collision (1 mm clearance
/// plus the 1 mm resolution of the swept check), one 2.5 mm away is not.
#[test]
fn verification_demands_a_millimetre_of_clearance() {
    use vtla::robot::{CollisionModel, CollisionOptions, Obstacle, SweepChecker};
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let model = CollisionModel::new(&robot, &chain, &CollisionOptions::panda()).unwrap();
    let frames = chain.fk(&PANDA_Q0).unwrap();
    let probe = Obstacle::sphere(nalgebra::Point3::new(0.35, 0.3, 1.25), 0.05);
    let p = model.distance(&frames, &probe).unwrap();
    assert!(p.distance > 0.05, "{p:?}");
    let sweep = SweepChecker::new(&chain, &model, panda::VERIFY_SWEEP);
    for (gap, hit) in [(0.0015, true), (0.0025, false)] {
        // Straight out from the witness point (against `normal`, which points
        // from the obstacle to the link) the closest point stays put.
        let ball = Obstacle::sphere(p.point_on_link - p.normal * (0.05 + gap), 0.05);
        let d = model.distance(&frames, &ball).unwrap().distance;
        assert!((d - gap).abs() < 1e-6, "gap {gap}: distance {d}");
        let r = sweep.check(&[PANDA_Q0, PANDA_Q0], &[ball]).unwrap();
        assert_eq!(r.first_hit.is_some(), hit, "gap {gap}: {r:?}");
    }
}

/// The records of seed 777 (default configuration) that stored the same
/// trajectory twice (demo 0 = demo 1) keep only demonstrations that differ:
/// every pair by at least `MIN_DEMO_DIFFERENCE` (0.05 rad) in some joint at
/// some step.
#[test]
fn a_record_keeps_only_demonstrations_that_differ() {
    const { assert!(panda::MIN_DEMO_DIFFERENCE >= 0.05) };
    let solver = PandaSolver::new().unwrap();
    let skeleton = panda::Skeleton::panda_q0().unwrap();
    let mut demos = 0;
    for index in [3, 33, 95, 118, 142] {
        let o = panda::generate_record(&solver, &skeleton, &PandaConfig::default(), 777, index);
        let Some(r) = o.record else { continue };
        demos += r.demos.len();
        for (a, da) in r.demos.iter().enumerate() {
            for db in &r.demos[a + 1..] {
                let mut diff: f64 = 0.0;
                for (qa, qb) in da.q.iter().zip(&db.q) {
                    for k in 0..7 {
                        diff = diff.max((qa[k] - qb[k]).abs());
                    }
                }
                assert!(
                    diff >= panda::MIN_DEMO_DIFFERENCE,
                    "record {index}: two demonstrations differ by {diff} rad"
                );
            }
        }
    }
    assert!(demos >= 5, "only {demos} demonstrations in 5 records");
}

/// The same impossible task with a budget of 6 rounds of 100 iterations:
/// the solve gives up once `patience` rounds raise the best robustness by
/// less than `patience_gain`, instead of running every round to the end;
/// with the stall and patience rules off, the whole budget is spent.
#[test]
fn impossible_task_gives_up_before_the_budget() {
    let task = impossible_task();
    let solver = PandaSolver::new().unwrap();
    let cfg = vtla_datagen::panda::SolverConfig {
        candidates: 4,
        iterations: 100,
        restarts: 5,
        stall_checks: 3,
        patience: 1,
        ..Default::default()
    };
    let report = solver.solve(&task, &cfg, &mut record_rng(0, 0));
    assert!(report.demos.is_empty());
    let budget = (cfg.restarts + 1) * cfg.iterations;
    assert!(report.rounds < cfg.restarts + 1, "{} rounds", report.rounds);
    assert!(
        report.iterations < budget,
        "{} of {budget} iterations",
        report.iterations
    );
    // Without the two rules, the whole budget is spent.
    let full = vtla_datagen::panda::SolverConfig {
        stall_checks: 0,
        patience: 0,
        ..cfg
    };
    let report = solver.solve(&task, &full, &mut record_rng(0, 0));
    assert_eq!(report.rounds, cfg.restarts + 1);
    assert_eq!(report.iterations, budget);
}
