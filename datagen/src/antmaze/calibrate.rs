//! [`Visits`] and [`calibrate`]: time intervals from an executed rollout.
//!
//! The scored trace is the torso xy of observations `0..512` (512 samples, one
//! per action step, the `[x, y]` part of the model's `512 x [x, y, 8 actions]`
//! trajectory), so every interval lies in `[0, 511]` ([`LAST_STEP`]).
//! Region `o` is *inside* at step `t` when `1 - ||xy_t - c_o||^2 > 0`.
//!
//! Calibration, as the reference does it, from entry and exit times: for a
//! reach `F[ta,tb] Reach(o)` whose witness enters `o` at `e`, `ta` is drawn from
//! `[e - s, e]` and `tb` from `[e, e + s]` (clipped to the horizon, `tb > ta`),
//! with slack `s` = [`SLACK`]. A stay `F[ta,tb] G[0,td] Reach(o)` draws
//! `td` from `[3, min(40, x - e)]` where `x` is the exit (last inside step of that
//! visit); with `x - e < 3` the leaf becomes a plain reach. Sequential goals
//! nest: goal `k` is calibrated on the delay `e_k - e_{k-1}`. Unvisited leaves
//! (non-witness children of an `|`) get a random interval. Every calibrated
//! formula is then checked with the core scorer
//! [`vtla::eval::antmaze_robustness`] (the one evaluation uses) on the
//! predicate table [`antmaze_aps`]; the generator drops rollouts that fail.

use rand::Rng;
use vtla::scene::SceneObject;
use vtla::stl::{ApInfo, ApTable, ApType, Formula, predicate};

use super::tasks::{Node, Structure, TaskPlan};

/// Last step index of the scored trace (512 samples).
pub const LAST_STEP: u32 = 511;

/// Largest slack (steps) between an entry time and an interval bound.
pub const SLACK: u32 = 60;

/// Entry/exit times of every object region along a trace.
#[derive(Clone, Debug)]
pub struct Visits {
    inside: Vec<Vec<bool>>,
}

impl Visits {
    /// Inside flags of every object at every step of `xy`.
    pub fn new(objects: &[SceneObject], xy: &[[f64; 2]]) -> Self {
        let inside = objects
            .iter()
            .map(|o| {
                xy.iter()
                    .map(|&p| predicate::disc(p, [o.centre[0], o.centre[1]], o.size) > 0.0)
                    .collect()
            })
            .collect();
        Visits { inside }
    }

    /// First step `>= from` at which object `o` is inside.
    pub fn entry(&self, o: usize, from: usize) -> Option<usize> {
        self.inside
            .get(o)?
            .iter()
            .skip(from)
            .position(|&b| b)
            .map(|i| i + from)
    }

    /// Last step of the visit of `o` that contains step `t` (`t` must be inside).
    pub fn exit(&self, o: usize, t: usize) -> usize {
        let col = &self.inside[o];
        let mut x = t;
        while x + 1 < col.len() && col[x + 1] {
            x += 1;
        }
        x
    }
}

/// The predicate name of an object: its label `O<id>`.
pub fn predicate_name(o: &SceneObject) -> String {
    o.label()
}

/// The predicate table of AntMaze regions: `O<id>` ([`predicate_name`]) ->
/// a reach of that object, whatever its role (the formula's `U` and `!` make
/// keys and doors out of reaches). The episode writer stores this table;
/// [`vtla::eval::antmaze_robustness`] scores a path against it.
pub fn antmaze_aps(objects: &[SceneObject]) -> ApTable {
    objects
        .iter()
        .map(|o| {
            (
                predicate_name(o),
                ApInfo {
                    ap_type: ApType::Reach,
                    object: Some(o.clone()),
                },
            )
        })
        .collect()
}

fn window(e: usize, rng: &mut impl Rng) -> (u32, u32) {
    let e = (e as u32).min(LAST_STEP);
    let ta = rng.random_range(e.saturating_sub(SLACK)..=e);
    let mut tb = rng.random_range(e..=(e + SLACK).min(LAST_STEP));
    if tb == ta {
        tb = (ta + 1).min(LAST_STEP);
    }
    let ta = ta.min(tb.saturating_sub(1));
    (ta, tb)
}

fn reach(
    plan: &TaskPlan,
    v: &Visits,
    o: usize,
    from: usize,
    stay: bool,
    base: usize,
    rng: &mut impl Rng,
) -> Option<(Formula, usize)> {
    let p = Formula::pred(predicate_name(&plan.objects[o]));
    let e = v.entry(o, from)?;
    let (ta, tb) = window(e - base, rng);
    let x = v.exit(o, e);
    let f = if stay && x - e >= 3 {
        let td = rng.random_range(3..=(x - e).min(40)) as u32;
        Formula::eventually(ta, tb, Formula::always(0, td, p))
    } else {
        Formula::eventually(ta, tb, p)
    };
    Some((f, e))
}

fn random_reach(plan: &TaskPlan, o: usize, stay: bool, rng: &mut impl Rng) -> Formula {
    let p = Formula::pred(predicate_name(&plan.objects[o]));
    let ta = rng.random_range(0..LAST_STEP - 20);
    let tb = rng.random_range(ta + 1..=LAST_STEP);
    if stay {
        Formula::eventually(ta, tb, Formula::always(0, rng.random_range(3..=9), p))
    } else {
        Formula::eventually(ta, tb, p)
    }
}

fn tree(
    plan: &TaskPlan,
    v: &Visits,
    node: &Node,
    witnesses: &[usize],
    rng: &mut impl Rng,
) -> Option<Formula> {
    Some(match node {
        Node::Leaf { object, stay } => {
            if witnesses.contains(object) {
                reach(plan, v, *object, 0, *stay, 0, rng)?.0
            } else {
                random_reach(plan, *object, *stay, rng)
            }
        }
        Node::And(c) => Formula::and(
            c.iter()
                .map(|n| tree(plan, v, n, witnesses, rng))
                .collect::<Option<_>>()?,
        ),
        Node::Or(c) => Formula::or(
            c.iter()
                .map(|n| tree(plan, v, n, witnesses, rng))
                .collect::<Option<_>>()?,
        ),
    })
}

/// The calibrated formula of `plan` for the executed trace `xy` (512 samples),
/// or `None` when the trace misses a region the structure needs.
pub fn calibrate(plan: &TaskPlan, xy: &[[f64; 2]], rng: &mut impl Rng) -> Option<Formula> {
    let v = Visits::new(&plan.objects, xy);
    match &plan.structure {
        Structure::Reach { goal, stay } => Some(reach(plan, &v, *goal, 0, *stay, 0, rng)?.0),
        Structure::AndOr { root, witnesses } => tree(plan, &v, root, witnesses, rng),
        Structure::Sequential { goals } => {
            // entries in order, each after the previous one
            let mut entries = Vec::with_capacity(goals.len());
            let mut from = 0;
            for &g in goals {
                let e = v.entry(g, from)?;
                entries.push(e);
                from = e;
            }
            // build from the innermost goal outwards
            let mut inner: Option<Formula> = None;
            for k in (0..goals.len()).rev() {
                let base = if k == 0 { 0 } else { entries[k - 1] };
                let p = Formula::pred(predicate_name(&plan.objects[goals[k]]));
                let (ta, tb) = window(entries[k] - base, rng);
                let body = match inner.take() {
                    None => p,
                    Some(f) => Formula::and(vec![p, f]),
                };
                inner = Some(Formula::eventually(ta, tb, body));
            }
            inner
        }
        Structure::KeyDoor { pairs, goal } => {
            let mut args: Vec<Formula> = pairs
                .iter()
                .map(|&(k, d)| {
                    Formula::until(
                        0,
                        LAST_STEP,
                        Formula::not(Formula::pred(predicate_name(&plan.objects[d]))),
                        Formula::pred(predicate_name(&plan.objects[k])),
                    )
                })
                .collect();
            args.push(reach(plan, &v, *goal, 0, false, 0, rng)?.0);
            Some(Formula::and(args))
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use vtla::scene::{ObjectRole, Shape};

    use super::super::tasks::REGION_RADIUS;
    use super::*;

    /// The core scorer on the regions `objects`.
    fn robustness(f: &Formula, objects: &[SceneObject], xy: &[[f64; 2]]) -> f64 {
        vtla::eval::antmaze_robustness(f, &antmaze_aps(objects), xy)
    }

    fn disc(id: u32, x: f64, y: f64) -> SceneObject {
        SceneObject {
            id,
            role: ObjectRole::Target,
            shape: Shape::Disc,
            centre: [x, y, 0.0],
            size: REGION_RADIUS,
        }
    }

    fn plan(objects: Vec<SceneObject>, structure: Structure) -> TaskPlan {
        TaskPlan {
            family: super::super::tasks::Family::Reach,
            start: (0, 0),
            object_cells: vec![(0, 0); objects.len()],
            objects,
            structure,
            visits: vec![],
            route: vec![],
            blocked: vec![],
        }
    }

    /// x_t = -5 + 0.02 t, stopping at `stop`: inside the unit disc at the origin
    /// from t = 201 (x = -0.98).
    fn line(stop: f64) -> Vec<[f64; 2]> {
        (0..512)
            .map(|t| [(-5.0 + 0.02 * t as f64).min(stop), 0.0])
            .collect()
    }

    #[test]
    fn visits_find_entry_and_exit() {
        let v = Visits::new(&[disc(0, 0.0, 0.0)], &line(10.0));
        assert_eq!(v.entry(0, 0), Some(201));
        assert_eq!(v.exit(0, 201), 299); // x = 0.98 at t = 299, 1.0 at t = 300
        assert_eq!(v.entry(0, 300), None);
    }

    #[test]
    fn reach_window_contains_the_entry_and_is_satisfied() {
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let p = plan(
                vec![disc(4, 0.0, 0.0)],
                Structure::Reach {
                    goal: 0,
                    stay: false,
                },
            );
            let xy = line(10.0);
            let f = calibrate(&p, &xy, &mut rng).unwrap();
            let Formula::Eventually { interval, .. } = &f else {
                panic!("{f}")
            };
            assert!(
                interval.a() <= 201 && 201 <= interval.b() && interval.b() <= LAST_STEP,
                "{f}"
            );
            assert!(interval.b() - interval.a() <= 2 * SLACK);
            assert!(robustness(&f, &p.objects, &xy) > 0.0);
        }
    }

    #[test]
    fn stay_duration_fits_inside_the_visit() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let p = plan(
            vec![disc(2, 0.0, 0.0)],
            Structure::Reach {
                goal: 0,
                stay: true,
            },
        );
        let xy = line(0.0);
        let f = calibrate(&p, &xy, &mut rng).unwrap();
        assert!(f.to_string().contains("G[0,"), "{f}");
        assert!(robustness(&f, &p.objects, &xy) > 0.0);
        // a pass-through of 99 steps can hold any td <= 40 too; one of 2 steps cannot
        let short: Vec<[f64; 2]> = (0..512).map(|t| [-5.0 + 0.99 * t as f64, 0.0]).collect();
        let f = calibrate(&p, &short, &mut rng).unwrap();
        assert!(!f.to_string().contains('G'), "{f}");
    }

    #[test]
    fn sequential_goals_nest_on_delays() {
        // A at x = 0 (entry t = 201), B at x = 4 (entry t = 401)
        let objects = vec![disc(0, 0.0, 0.0), disc(1, 4.0, 0.0)];
        let p = plan(objects, Structure::Sequential { goals: vec![0, 1] });
        let xy = line(4.0);
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let f = calibrate(&p, &xy, &mut rng).unwrap();
            let Formula::Eventually {
                interval: outer,
                arg,
            } = &f
            else {
                panic!("{f}")
            };
            let Formula::And { args } = arg.as_ref() else {
                panic!("{f}")
            };
            let Formula::Eventually {
                interval: inner, ..
            } = &args[1]
            else {
                panic!("{f}")
            };
            assert!(outer.a() <= 201 && 201 <= outer.b());
            assert!(inner.a() <= 200 && 200 <= inner.b(), "{f}");
            assert!(robustness(&f, &p.objects, &xy) > 0.0, "{f}");
            // the reversed order is not satisfied
            let rev = plan(
                p.objects.clone(),
                Structure::Sequential { goals: vec![1, 0] },
            );
            assert!(calibrate(&rev, &xy, &mut rng).is_none());
        }
    }
}
