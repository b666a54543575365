//! Development probe: solve N Panda records (in parallel) and print the solve
//! rate per family and the median solve time.
//! `cargo run --release -p vtla-datagen --example panda_solve -- N [SEED]`
//!
//! Environment: `VERBOSE=1` prints every unsolved record with what its
//! closest candidate lacked (per top-level conjunct); `RECORD=i` solves only
//! record `i` and also prints its scene and each target's best goal value;
//! `RECORDS=i,j,..` solves only those; `EACH_TARGET=1` (with `RECORD`) also
//! tries to reach each target alone (any time, obstacles kept); `CFG='restarts = 30'` overrides
//! solver options (TOML, the `[panda.solver]` keys of a dataset config);
//! `REFERENCE_SCENES=1` samples without the unreachable-task rule.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use vtla_datagen::panda::{
    PandaSolver, PandaTask, SceneConfig, Skeleton, SolverConfig, sample_record_task,
};
use vtla_datagen::seed::record_rng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let solver = PandaSolver::new().unwrap();
    let skeleton = Skeleton::panda_q0().unwrap();
    // CFG="restarts = 30" overrides solver options (TOML).
    let cfg: SolverConfig = toml::from_str(&std::env::var("CFG").unwrap_or_default()).unwrap();
    let records: Option<Vec<u64>> = std::env::var("RECORDS")
        .ok()
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect());
    let only: Option<u64> = std::env::var("RECORD").ok().and_then(|s| s.parse().ok());
    let rejected = AtomicUsize::new(0);
    let scene_cfg = SceneConfig {
        reject_unreachable_tasks: std::env::var_os("REFERENCE_SCENES").is_none(),
        ..SceneConfig::default()
    };
    let results: Vec<(usize, bool, f64, String)> = (0..n)
        .into_par_iter()
        .filter(|i| only.is_none_or(|o| o == *i))
        .filter(|i| records.as_ref().is_none_or(|r| r.contains(i)))
        .map(|i| {
            let mut rng = record_rng(seed, i);
            let checked = sample_record_task(&solver, &skeleton, &scene_cfg, &mut rng).unwrap();
            rejected.fetch_add(checked.rejected_scenes as usize, Ordering::Relaxed);
            let task = checked.task;
            let t0 = Instant::now();
            let rep = solver.solve(&task, &cfg, &mut rng);
            let mut line = format!(
                "{i:3} demos {} iters {:4} {:?} {}",
                rep.demos.len(),
                rep.iterations,
                rep.rejections,
                task.text()
            );
            if only.is_some() && std::env::var_os("EACH_TARGET").is_some() {
                // Can each target be reached at all (any time, obstacles kept)?
                use vtla::stl::Formula;
                let avoid: Vec<Formula> = task
                    .scene
                    .obstacles()
                    .map(|o| {
                        Formula::always(
                            0,
                            64,
                            Formula::not(Formula::pred(vtla_datagen::panda::obstacle_predicate(
                                o.id,
                            ))),
                        )
                    })
                    .collect();
                for o in task
                    .scene
                    .objects
                    .iter()
                    .filter(|o| o.role != vtla::scene::ObjectRole::Obstacle)
                {
                    let mut parts = vec![Formula::eventually(
                        0,
                        64,
                        Formula::pred(vtla_datagen::panda::goal_predicate(o.id)),
                    )];
                    parts.extend(avoid.iter().cloned());
                    let single = PandaTask {
                        formula: Formula::and(parts),
                        ..task.clone()
                    };
                    let rep = solver.solve(&single, &cfg, &mut rng.clone());
                    line += &format!("\n    reach O{} alone: {} demos", o.id, rep.demos.len());
                }
            }
            if only.is_some() {
                // Scene: each target's reach point against every obstacle zone.
                for o in &task.scene.objects {
                    line += &format!(
                        "\n    {:?} O{} c {:.3?} size {:.3}",
                        o.role, o.id, o.centre, o.size
                    );
                    if o.role != vtla::scene::ObjectRole::Obstacle {
                        let p = nalgebra::Vector3::new(o.centre[0], o.centre[1], o.centre[2] + 0.1);
                        for b in task.scene.obstacles() {
                            let h = vtla::stl::predicate::panda_obstacle(
                                &p,
                                &nalgebra::Vector3::from(b.centre),
                                b.size,
                            )
                            .0;
                            if h > -0.1 {
                                line += &format!(" | zone O{} {h:+.3}", b.id);
                            }
                        }
                    }
                }
            }
            if let Some(u) = &rep.closest {
                let (rows, verdict) = solver.explain(&task, u);
                if only.is_some() {
                    let robot = vtla::robot::Robot::panda().unwrap();
                    let chain = robot.panda_arm_chain().unwrap();
                    let base = vtla::robot::panda_base();
                    let (l7, l8) = (
                        chain.link_index("panda_link7").unwrap(),
                        chain.link_index("panda_link8").unwrap(),
                    );
                    let q = solver.rollout(u);
                    for o in task
                        .scene
                        .objects
                        .iter()
                        .filter(|o| o.role != vtla::scene::ObjectRole::Obstacle)
                    {
                        let g = vtla::stl::predicate::PandaGoal {
                            centre: nalgebra::Vector3::from(o.centre),
                            half_size: o.size,
                        };
                        let mut best = (f64::NEG_INFINITY, 0, 0.0, 0.0);
                        for (t, qt) in q.iter().enumerate() {
                            let f = chain.fk(qt).unwrap();
                            let p8 = (base * f[l8]).translation.vector;
                            let p7 = (base * f[l7]).translation.vector;
                            let (r, d) = (
                                g.reach(&p8).value,
                                vtla::stl::predicate::PandaGoal::down(&p8, &p7).value,
                            );
                            if r.min(d) > best.0 {
                                best = (r.min(d), t, r, d);
                            }
                        }
                        line += &format!(
                            "\n    O{}: best goal {:+.4} at t={} (reach {:+.4}, down {:+.4})",
                            o.id, best.0, best.1, best.2, best.3
                        );
                    }
                }
                line += &format!("\n    closest: {verdict}");
                for (text, rho) in rows {
                    line += &format!("\n    {rho:+.4}  {text}");
                }
            }
            (
                task.family.code() as usize,
                !rep.demos.is_empty(),
                t0.elapsed().as_secs_f64(),
                line,
            )
        })
        .collect();
    let mut fam = [[0u32; 2]; 4];
    let mut times = Vec::new();
    for (f, ok, dt, line) in &results {
        fam[*f][0] += 1;
        fam[*f][1] += u32::from(*ok);
        times.push(*dt);
        if !ok && std::env::var_os("VERBOSE").is_some() {
            println!("{line}");
        }
    }
    times.sort_by(f64::total_cmp);
    let solved: u32 = fam.iter().map(|f| f[1]).sum();
    println!(
        "solved {solved}/{n}; per family [records, solved]: {fam:?}; median {:.2}s; \
         {} scenes redrawn by the unreachable-task rule",
        times[times.len() / 2],
        rejected.load(Ordering::Relaxed)
    );
}
