//! Panda scenes and task families: well-formed formulas over existing objects,
//! the reference distributions and rejection rules, determinism.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeSet;

use nalgebra::Vector3;
use vtla::scene::{ObjectRole, Shape};
use vtla::stl::{Formula, NodeType};
use vtla_datagen::panda::{
    Family, PandaScene, PandaSolver, PandaTask, SceneConfig, Skeleton, sample_record_task,
};
use vtla_datagen::seed::record_rng;

fn tasks(family: Option<Family>, n: u64) -> Vec<PandaTask> {
    let cfg = SceneConfig::default();
    let skeleton = Skeleton::panda_q0().unwrap();
    (0..n)
        .map(|i| PandaTask::sample(&mut record_rng(11, i), &cfg, &skeleton, family).unwrap())
        .collect()
}

/// Strips the obstacle conjuncts `G[0,64] !obs_*`.
fn task_part(t: &PandaTask) -> Formula {
    let n_obs = t.scene.obstacles().count();
    if n_obs == 0 {
        return t.formula.clone();
    }
    let Formula::And { args } = &t.formula else {
        panic!("obstacles are conjoined")
    };
    for g in &args[1..] {
        assert!(g.to_string().starts_with("G[0,64] !obs_O"), "{g}");
    }
    assert_eq!(args.len(), n_obs + 1);
    args[0].clone()
}

#[test]
fn every_family_is_well_formed_over_existing_objects() {
    for family in Family::ALL {
        for t in tasks(Some(family), 60) {
            t.formula.validate().unwrap();
            let text = t.text();
            assert_eq!(text.parse::<Formula>().unwrap(), t.formula, "{text}");
            let aps = t.aps();
            for p in t.formula.predicates() {
                assert!(aps.contains_key(&p), "{p} has no object in {text}");
            }
            let g = t.graph().unwrap();
            assert!(
                g.nodes
                    .iter()
                    .filter(|n| n.kind == NodeType::Pred)
                    .all(|n| n.object.is_some())
            );
            // Every target is used by the formula, every obstacle is avoided.
            let used: BTreeSet<String> = t.formula.predicates().into_iter().collect();
            assert_eq!(used.len(), t.scene.objects.len(), "{text}");
            assert_eq!(t.formula_id().len(), 16);
        }
    }
}

fn windows_of(f: &Formula, out: &mut Vec<(NodeKind, u32, u32)>) {
    let kind = match f {
        Formula::Eventually { .. } => Some(NodeKind::F),
        Formula::Always { .. } => Some(NodeKind::G),
        Formula::Until { .. } => Some(NodeKind::U),
        _ => None,
    };
    if let (
        Some(k),
        Formula::Eventually { interval, .. }
        | Formula::Always { interval, .. }
        | Formula::Until { interval, .. },
    ) = (kind, f)
    {
        out.push((k, interval.a(), interval.b()));
    }
    for c in f.children() {
        windows_of(c, out);
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum NodeKind {
    F,
    G,
    U,
}

#[test]
fn family_shapes_follow_the_reference() {
    for t in tasks(Some(Family::ReachStay), 100) {
        let f = task_part(&t);
        let Formula::Eventually { interval, arg } = &f else {
            panic!("{f}")
        };
        assert!(
            (32..=62).contains(&interval.a()) && interval.b() > interval.a() && interval.b() <= 63
        );
        match arg.as_ref() {
            Formula::Pred { .. } => {}
            Formula::Always { interval, arg } => {
                assert_eq!(interval.a(), 0);
                assert!((3..=9).contains(&interval.b()));
                assert!(matches!(arg.as_ref(), Formula::Pred { .. }));
            }
            other => panic!("{other}"),
        }
        assert_eq!(t.scene.targets().count(), 1);
    }
    for t in tasks(Some(Family::Sequential), 100) {
        let f = task_part(&t);
        let mut w = Vec::new();
        windows_of(&f, &mut w);
        assert!((2..=3).contains(&w.len()), "{f}");
        assert!(
            w.iter()
                .all(|&(k, a, b)| k == NodeKind::F && a <= 7 && (56..=63).contains(&b))
        );
        assert_eq!(t.scene.targets().count(), w.len());
    }
    let mut patterns = BTreeSet::new();
    for t in tasks(Some(Family::Until), 200) {
        let f = task_part(&t);
        let Formula::And { args } = &f else {
            panic!("{f}")
        };
        let shape: Vec<&str> = args
            .iter()
            .map(|a| match a {
                Formula::Until { interval, left, .. } => {
                    assert_eq!((interval.a(), interval.b()), (0, 64));
                    assert!(matches!(left.as_ref(), Formula::Not { .. }));
                    "U"
                }
                Formula::Eventually { interval, .. } => {
                    assert_eq!((interval.a(), interval.b()), (0, 64));
                    "F"
                }
                other => panic!("{other}"),
            })
            .collect();
        patterns.insert(shape.join(""));
    }
    // A,B|A ; A,B|B,C|A ; A,B|A,C|A ; B,A|C,A|B|C ; A,B|C,D|A|C
    let want: BTreeSet<String> = ["UF", "UUF", "UUFF"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(patterns, want);
    let mut max_targets = 0;
    for t in tasks(Some(Family::AndOr), 300) {
        let f = task_part(&t);
        assert!(matches!(f, Formula::And { .. } | Formula::Or { .. }));
        max_targets = max_targets.max(t.scene.targets().count());
        let mut w = Vec::new();
        windows_of(&f, &mut w);
        assert!(w.iter().all(|&(k, a, b)| match k {
            NodeKind::F => b > a && b <= 63,
            NodeKind::G => a == 0 && (3..=9).contains(&b),
            NodeKind::U => false,
        }));
    }
    assert!((5..=8).contains(&max_targets), "{max_targets}");
}

#[test]
fn scenes_obey_placement_rules() {
    let cfg = SceneConfig::default();
    let skeleton = Skeleton::panda_q0().unwrap();
    let sqrt3 = 3f64.sqrt();
    let mut counts = [0usize; 7];
    let n = 1500;
    for t in tasks(None, n) {
        let objs = &t.scene.objects;
        let ids: BTreeSet<u32> = objs.iter().map(|o| o.id).collect();
        assert_eq!(ids.len(), objs.len());
        assert!(ids.iter().all(|&i| i < 11));
        for (i, a) in objs.iter().enumerate() {
            let ca = Vector3::from(a.centre);
            assert!(skeleton.distance(&ca) >= 0.3 + sqrt3 * a.size - 1e-12);
            for b in &objs[i + 1..] {
                let gap = (ca - Vector3::from(b.centre)).norm() - sqrt3 * (a.size + b.size);
                assert!(gap >= 0.01 - 1e-12, "gap {gap}");
            }
            match a.role {
                ObjectRole::Target => {
                    assert_eq!(a.shape, Shape::Cube);
                    assert!((0.03..=0.05).contains(&a.size));
                    assert!((a.centre[2] - (0.62 + a.size)).abs() < 1e-12);
                    assert!(a.centre[0] >= 0.05 + a.size && a.centre[0] <= 0.85 - a.size);
                    assert!(a.centre[1].abs() <= 0.70 - a.size);
                }
                ObjectRole::Obstacle => {
                    assert_eq!(a.shape, Shape::Sphere);
                    assert!((0.05..=0.10).contains(&a.size));
                    let z = a.centre[2] - 0.62 - a.size;
                    assert!((-1e-12..=0.5).contains(&z), "{z}");
                    assert!(a.centre[0] >= 0.05 + a.size && a.centre[0] <= 0.85 - a.size);
                    assert!(a.centre[1].abs() <= 0.70 - a.size);
                }
                _ => panic!("unexpected role"),
            }
        }
        let n_obs = t.scene.obstacles().count();
        if t.scene.targets().count() + 6 <= 11 {
            counts[n_obs] += 1;
        }
    }
    let total: usize = counts.iter().sum();
    for (k, p) in cfg.obstacle_count_probs.iter().enumerate() {
        let freq = counts[k] as f64 / total as f64;
        // 1500 draws: the binomial std is at most 0.013; allow 4 sigma.
        assert!((freq - p).abs() < 0.052, "count {k}: {freq} vs {p}");
    }
}

#[test]
fn q0_skeleton_matches_reference_flange() {
    let s = Skeleton::panda_q0().unwrap();
    // docs/reference.md section 3: link8 at (0.5391, 0, 1.0465) at q0 with the base at (0, 0, 0.6).
    let link8 = s.points[9 - 1];
    assert!(
        (link8 - Vector3::new(0.5391, 0.0, 1.0465)).norm() < 1e-3,
        "{link8}"
    );
    assert_eq!(s.points[0], Vector3::new(0.0, 0.0, 0.6));
    assert!((s.distance(&Vector3::new(0.0, 0.5, 0.8)) - 0.5).abs() < 1e-12);
}

#[test]
fn tasks_are_reproducible_from_seed_and_index() {
    let a = tasks(None, 20);
    let b = tasks(None, 20);
    assert_eq!(a, b);
    let families: BTreeSet<Family> = a.iter().map(|t| t.family).collect();
    assert!(families.len() >= 3);
    assert_ne!(a[0], a[1]);
}

/// The formula with every object identity replaced by `O#`: the template's
/// shape and windows, whatever identities the scene drew.
fn anonymous(f: &Formula) -> String {
    let mut out = String::new();
    let mut digits = false;
    for ch in f.to_string().chars() {
        if digits && ch.is_ascii_digit() {
            continue;
        }
        digits = ch == 'O';
        out.push(if digits { '#' } else { ch });
    }
    out
}

#[test]
fn a_task_check_redraws_the_placement_and_keeps_template_and_obstacle_count() {
    let cfg = SceneConfig::default();
    let skeleton = Skeleton::panda_q0().unwrap();
    // Taking every task draws what the sampler drew before the check
    // existed: these texts were printed by that sampler (commit b239341).
    let before = [
        "F[38,45] G[0,8] goal_O4 & G[0,64] !obs_O1 & G[0,64] !obs_O5 & G[0,64] !obs_O2 & G[0,64] !obs_O0 & G[0,64] !obs_O8",
        "!goal_O7 U[0,64] goal_O10 & !goal_O10 U[0,64] goal_O4 & F[0,64] goal_O7",
        "(F[11,20] goal_O2 & F[26,57] goal_O4 | F[4,62] goal_O9 & F[61,62] goal_O10) & (F[21,45] G[0,3] goal_O0 | F[36,38] goal_O6)",
        "F[56,63] G[0,7] goal_O1 & G[0,64] !obs_O8 & G[0,64] !obs_O5 & G[0,64] !obs_O9 & G[0,64] !obs_O7 & G[0,64] !obs_O0",
    ];
    for (i, text) in before.iter().enumerate() {
        let all =
            PandaTask::sample_checked(&mut record_rng(5, i as u64), &cfg, &skeleton, None, |_| {
                true
            })
            .unwrap();
        assert_eq!((all.task.text().as_str(), all.rejected_scenes), (*text, 0));
    }
    for i in 0..30 {
        let plain = PandaTask::sample(&mut record_rng(5, i), &cfg, &skeleton, None).unwrap();

        // Rejecting the first three placed scenes: the fourth is taken, with
        // the same family, formula shape and obstacle count, and other places.
        let seen = std::cell::Cell::new(0u32);
        let checked =
            PandaTask::sample_checked(&mut record_rng(5, i), &cfg, &skeleton, None, |_| {
                seen.set(seen.get() + 1);
                seen.get() > 3
            })
            .unwrap();
        assert_eq!((checked.rejected_scenes, seen.get()), (3, 4));
        let t = &checked.task;
        assert_eq!(t.family, plain.family);
        assert_eq!(
            anonymous(&t.formula),
            anonymous(&plain.formula),
            "record {i}"
        );
        assert_eq!(t.scene.obstacles().count(), plain.scene.obstacles().count());
        assert_ne!(t.scene, plain.scene);
    }
    // A check that rejects everything ends in an error that says so.
    let err = PandaTask::sample_checked(&mut record_rng(5, 0), &cfg, &skeleton, None, |_| false)
        .unwrap_err();
    assert!(err.to_string().contains("failed the task check"), "{err}");
}

/// Record 1715 of seed 2718 draws, under the reference rules, an until task
/// that requires a cube (O1) under a floating sphere (O9) whose every goal
/// posture puts the arm into the sphere (an independent sampler,
/// `examples/panda_reach_static.rs 2718 1715 2400`, finds none of 1,867 goal
/// postures collision-free; 1,948 of 2,162 and 1,986 of 2,080 for the other
/// two targets). The pipeline's sampler redraws that
/// scene unless
/// `reject_unreachable_tasks` is off, and then draws exactly the reference task.
#[test]
fn record_tasks_redraw_unreachable_tasks_unless_told_not_to() {
    let solver = PandaSolver::new().unwrap();
    let skeleton = Skeleton::panda_q0().unwrap();
    let reference = SceneConfig {
        reject_unreachable_tasks: false,
        ..SceneConfig::default()
    };
    let plain =
        PandaTask::sample(&mut record_rng(2718, 1715), &reference, &skeleton, None).unwrap();
    assert_eq!(
        plain.text(),
        "(!goal_O1 U[0,64] goal_O2 & !goal_O2 U[0,64] goal_O7 & F[0,64] goal_O1) & G[0,64] !obs_O9"
    );
    assert_eq!(plain.family, Family::Until);
    assert!(plain.formula.requires("goal_O1"), "{}", plain.text());
    assert_eq!(solver.unreachable_requirement(&plain), Some(vec![1]));
    let off =
        sample_record_task(&solver, &skeleton, &reference, &mut record_rng(2718, 1715)).unwrap();
    assert_eq!((&off.task, off.rejected_scenes), (&plain, 0));

    let on = sample_record_task(
        &solver,
        &skeleton,
        &SceneConfig::default(),
        &mut record_rng(2718, 1715),
    )
    .unwrap();
    assert!(on.rejected_scenes >= 1);
    assert_eq!(solver.unreachable_requirement(&on.task), None);
    assert_eq!(anonymous(&on.task.formula), anonymous(&plain.formula));
}

/// Two-sample Kolmogorov-Smirnov statistic `sup |F_a - F_b|`.
fn ks_statistic(mut a: Vec<f64>, mut b: Vec<f64>) -> f64 {
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    let (mut i, mut j, mut d) = (0, 0, 0f64);
    while i < a.len() && j < b.len() {
        let x = a[i].min(b[j]);
        while i < a.len() && a[i] <= x {
            i += 1;
        }
        while j < b.len() && b[j] <= x {
            j += 1;
        }
        d = d.max((i as f64 / a.len() as f64 - j as f64 / b.len() as f64).abs());
    }
    d
}

/// A lone obstacle drawn by the scene sampler is distributed as the
/// reference's rejection sampler (written out here from the reference text)
/// draws it: r ~ U(0.05, 0.10), on the table or floating at
/// z ~ U(0.62 + r, 1.12 + r) with p = 0.5, x ~ U(0.05 + r, 0.85 - r),
/// y ~ U(-0.70 + r, 0.70 - r), redrawn until it is 0.3 + sqrt(3) r from the
/// arm skeleton at q0. Two-sample KS tests on x, y, z and r at alpha = 0.001;
/// obstacles drawn inside the targets' rectangle ([0.25 + r, 0.65 - r] x
/// [-0.5 + r, 0.5 - r]) fail the x and y tests by far.
#[test]
fn a_lone_obstacle_follows_the_reference_rejection_sampler() {
    use rand::{Rng, SeedableRng};
    let cfg = SceneConfig::default();
    let skeleton = Skeleton::panda_q0().unwrap();
    let n = 4000;
    let mut ours: [Vec<f64>; 4] = Default::default();
    for i in 0..n {
        let scene = PandaScene::sample(&mut record_rng(31, i), &cfg, &skeleton, &[], 1).unwrap();
        let o = &scene.objects[0];
        for (k, v) in [o.centre[0], o.centre[1], o.centre[2], o.size]
            .into_iter()
            .enumerate()
        {
            ours[k].push(v);
        }
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(77);
    let mut reference: [Vec<f64>; 4] = Default::default();
    while reference[0].len() < n as usize {
        let r = rng.random_range(0.05..0.10);
        let z = if rng.random_bool(0.5) {
            rng.random_range(0.62 + r..1.12 + r)
        } else {
            0.62 + r
        };
        let x = rng.random_range(0.05 + r..0.85 - r);
        let y = rng.random_range(-0.70 + r..0.70 - r);
        if skeleton.distance(&Vector3::new(x, y, z)) >= 0.3 + 3f64.sqrt() * r {
            for (k, v) in [x, y, z, r].into_iter().enumerate() {
                reference[k].push(v);
            }
        }
    }
    // c(0.001) = 1.949 for the two-sample KS test.
    let critical = 1.949 * (2.0 / n as f64).sqrt();
    for (k, name) in ["x", "y", "z", "r"].iter().enumerate() {
        let d = ks_statistic(ours[k].clone(), reference[k].clone());
        assert!(d < critical, "{name}: KS {d:.4} >= {critical:.4}");
    }
    // Outside the targets' rectangle: more than a tenth of the centres lie at |y| > 0.5.
    let wide = ours[1].iter().filter(|y| y.abs() > 0.5).count() as f64 / n as f64;
    assert!(wide > 0.1, "{wide}");
}

/// Objects are placed one at a time, each redrawn until it fits (up to
/// `max_attempts` draws), and never restarted: the targets of a scene are
/// the same whatever number of obstacles follows them, and the first `k`
/// obstacles are the same whether `k` or more are asked for. Whole-scene
/// restarts, which redraw the earlier objects when a later one does not
/// fit, break both in crowded scenes.
#[test]
fn objects_are_redrawn_one_at_a_time_without_scene_restarts() {
    let cfg = SceneConfig::default();
    let skeleton = Skeleton::panda_q0().unwrap();
    let under_or = [false; 4];
    let mut compared = 0;
    for i in 0..1500 {
        let Ok(bare) = PandaScene::sample(&mut record_rng(41, i), &cfg, &skeleton, &under_or, 0)
        else {
            continue;
        };
        let three =
            PandaScene::sample(&mut record_rng(41, i), &cfg, &skeleton, &under_or, 3).unwrap();
        let six =
            PandaScene::sample(&mut record_rng(41, i), &cfg, &skeleton, &under_or, 6).unwrap();
        assert_eq!(three.objects[..4], bare.objects[..], "record {i}");
        assert_eq!(six.objects[..7], three.objects[..], "record {i}");
        // On the whole table six obstacles always find a place.
        assert_eq!(six.obstacles().count(), 6, "record {i}");
        compared += 1;
    }
    assert!(compared > 1400, "{compared}");
}

/// An obstacle that finds no place ends the obstacles (the scene keeps the
/// targets and the obstacles placed before it) instead of failing the
/// scene; a target that finds none fails it, naming the target.
#[test]
fn an_obstacle_without_a_place_ends_the_obstacles_and_a_target_fails_the_scene() {
    let skeleton = Skeleton::panda_q0().unwrap();
    // Spheres too big for any place 0.3 + sqrt(3) r from the arm.
    let cfg = SceneConfig {
        obstacle_radius: [0.4, 0.4],
        max_attempts: 50,
        ..SceneConfig::default()
    };
    let scene = PandaScene::sample(&mut record_rng(1, 0), &cfg, &skeleton, &[false; 2], 3).unwrap();
    assert_eq!((scene.targets().count(), scene.obstacles().count()), (2, 0));
    let cfg = SceneConfig {
        // At the arm's base column, which no cube clears by 0.3 m.
        target_x: [0.0, 0.2],
        target_y: [-0.1, 0.1],
        max_attempts: 50,
        ..SceneConfig::default()
    };
    let err = PandaScene::sample(&mut record_rng(1, 0), &cfg, &skeleton, &[false], 0).unwrap_err();
    assert!(err.to_string().contains("target 0 of 1"), "{err}");
}

/// The obstacle count follows the reference probabilities
/// [.2, .15, .15, .15, .15, .1, .1]: it is drawn once per record and never
/// redrawn because a scene did not fit. Tasks with at most 5 targets (so
/// the cap at 11 identities never binds); 200,000 records (about 196,000
/// such tasks): a chi-square test (6 degrees of freedom, alpha = 0.001:
/// 22.46) and six obstacles in 10% +- 0.3% (4.4 binomial sigma) of the
/// tasks. The sample is large enough to fail the earlier sampler, which
/// redrew the count with the scene: on the same records it gave chi-square
/// 43.9 and six obstacles in 9.57% (this one: 5.4 and 9.95%); at 60,000
/// records it passed both checks.
#[test]
fn obstacle_counts_follow_the_reference_probabilities() {
    let cfg = SceneConfig::default();
    let skeleton = Skeleton::panda_q0().unwrap();
    let p = [0.2, 0.15, 0.15, 0.15, 0.15, 0.1, 0.1];
    let mut counts = [0u64; 7];
    for i in 0..200_000 {
        let t = PandaTask::sample(&mut record_rng(2718, i), &cfg, &skeleton, None).unwrap();
        if t.scene.targets().count() <= 5 {
            counts[t.scene.obstacles().count()] += 1;
        }
    }
    let total: u64 = counts.iter().sum();
    assert!(total > 190_000, "{total}");
    let chi2: f64 = counts
        .iter()
        .zip(p)
        .map(|(&c, p)| {
            let e = p * total as f64;
            (c as f64 - e).powi(2) / e
        })
        .sum();
    assert!(chi2 < 22.46, "chi2 {chi2}, counts {counts:?}");
    let six = counts[6] as f64 / total as f64;
    assert!((six - 0.1).abs() < 0.003, "six obstacles in {six}");
}

/// The lazy unreachable-task check that generation runs
/// (`requires_unreachable`) answers as the exhaustive one
/// (`unreachable_requirement`, every target's access examined) on sampled
/// reference tasks, among them record 1715 of seed 2718, which needs a target
/// no posture reaches without contact.
#[test]
fn the_lazy_unreachable_check_agrees_with_the_exhaustive_one() {
    let solver = PandaSolver::new().unwrap();
    let skeleton = Skeleton::panda_q0().unwrap();
    let reference = SceneConfig {
        reject_unreachable_tasks: false,
        ..SceneConfig::default()
    };
    let mut unreachable = 0;
    for i in (0..240).chain([1715]) {
        let task =
            PandaTask::sample(&mut record_rng(2718, i), &reference, &skeleton, None).unwrap();
        let exhaustive = solver.unreachable_requirement(&task).is_some();
        assert_eq!(
            solver.requires_unreachable(&task),
            exhaustive,
            "record {i}: {}",
            task.text()
        );
        unreachable += u32::from(exhaustive);
    }
    assert!(unreachable >= 1);
}
