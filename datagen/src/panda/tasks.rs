//! [`PandaTask`]: one record's STL task: family, formula, scene and predicate table.
//!
//! Formula families (docs/reference.md section 3; intervals are integer steps of a
//! 64-step horizon, trajectories have 65 states):
//! - 0 reach/stay: `F[ta,tb] goal`, `ta in [32,62]`, `tb in [ta+1,63]`; with
//!   p = 0.5 the leaf is a stay `F[ta,tb] G[0,td] goal`, `td in [3,9]`.
//! - 1 and/or: root AND or OR (p = 0.5); child patterns by depth and type
//!   (depth 0 any of `reach,reach` / `reach,reach,reach` / `_,reach` / `_,_`;
//!   depth 1 under AND `reach,reach`, under OR `reach,reach` / `_,reach` / `_,_`;
//!   depth 2 `reach,reach`; `_` = a child of the opposite type); leaves
//!   `F[ta,tb]` (stay with p = 0.5) with `ta in [0,62]`, `tb in [ta+1,63]`.
//!   Targets that are direct children of an OR may lie anywhere on the table.
//! - 2 sequential: 2 or 3 goals, `F[a,b](X_k & F[a,b](X_{k-1} & ... F[a,b] X_1))`,
//!   each `F` with its own `a in [0,7]`, `b in [56,63]`.
//! - 3 until: one of `A,B|A`, `A,B|B,C|A`, `A,B|A,C|A`, `B,A|C,A|B|C`,
//!   `A,B|C,D|A|C`, where `X,Y` is `!X U[0,64] Y` and a single letter is
//!   `F[0,64]` (stay with p = 0.5) `X`, all under one AND.
//!
//! Obstacles are conjoined as `G[0,64] !obs`. Predicates are named
//! `goal_O<id>` (target cubes, `ap_type` reach) and `obs_O<id>` (obstacle
//! spheres). Choices where the reference is silent: families are drawn
//! uniformly; letters of a pattern and leaves are distinct targets; when
//! targets + obstacles would exceed the 11 identities the obstacle count is
//! capped at `11 - targets`; a draw whose targets cannot be placed (an object
//! is redrawn up to `max_attempts` times, `SceneConfig`) gets a new template
//! of the same family and keeps its obstacle count (the reference drops such
//! a record). The obstacle count is drawn once per record: an obstacle that
//! finds no place ends the obstacles, as in the reference.

use std::collections::BTreeMap;

use rand::Rng;
use rand::seq::IndexedRandom;
use serde::{Deserialize, Serialize};
use vtla::scene::{MAX_OBJECTS, ObjectRole, SceneObject};
use vtla::stl::{ApInfo, ApTable, ApType, Formula, TaskGraph};

use super::scene::{PandaScene, SceneConfig, SceneError, Skeleton};

/// Templates drawn per record before giving up on placing its targets.
const TEMPLATE_TRIES: usize = 10;
/// Placements drawn per template while a task check rejects them.
const CHECK_TRIES: usize = 100;

/// Horizon in steps (trajectories have `HORIZON + 1` states).
pub const HORIZON: u32 = 64;

/// Task sampling failures.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TaskError {
    /// The scene could not be placed.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// Internal: the graph could not be built (a predicate without geometry).
    #[error(transparent)]
    Stl(#[from] vtla::stl::StlError),
    /// Every task whose scene fitted on the table failed the check of
    /// [`PandaTask::sample_checked`].
    #[error(
        "all {scenes} placed scenes failed the task check (in datagen: a task that needs an unreachable target, see `panda.scene.reject_unreachable_tasks`)"
    )]
    Rejected {
        /// Scenes placed and rejected.
        scenes: u32,
    },
}

/// A task from [`PandaTask::sample_checked`] and the number of placed
/// scenes whose tasks the check rejected before it.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedTask {
    /// The task.
    pub task: PandaTask,
    /// Scenes that fitted the reference rules but failed the check.
    pub rejected_scenes: u32,
}

/// The four formula families.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// 0: reach (or stay) one target in a window.
    ReachStay,
    /// 1: and/or trees of reaches.
    AndOr,
    /// 2: nested sequence of 2-3 reaches.
    Sequential,
    /// 3: until patterns (avoid X until Y).
    Until,
}

impl Family {
    /// All families, by code.
    pub const ALL: [Family; 4] = [
        Family::ReachStay,
        Family::AndOr,
        Family::Sequential,
        Family::Until,
    ];

    /// The numeric code 0..3 used in summaries and splits.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The name (as serialized): `reach_stay`, `and_or`, `sequential`, `until`.
    pub fn name(self) -> &'static str {
        match self {
            Family::ReachStay => "reach_stay",
            Family::AndOr => "and_or",
            Family::Sequential => "sequential",
            Family::Until => "until",
        }
    }
}

/// Predicate name of target `id`.
pub fn goal_predicate(id: u32) -> String {
    format!("goal_O{id}")
}

/// Predicate name of obstacle `id`.
pub fn obstacle_predicate(id: u32) -> String {
    format!("obs_O{id}")
}

/// Predicate table of Panda objects: `goal_O<id>` (reach) for targets,
/// `obs_O<id>` (obstacle) for obstacles.
pub fn panda_aps(objects: &[SceneObject]) -> ApTable {
    objects
        .iter()
        .map(|o| {
            let (name, ap_type) = match o.role {
                ObjectRole::Obstacle => (obstacle_predicate(o.id), ApType::Obstacle),
                _ => (goal_predicate(o.id), ApType::Reach),
            };
            (
                name,
                ApInfo {
                    ap_type,
                    object: Some(o.clone()),
                },
            )
        })
        .collect()
}

/// One record's task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PandaTask {
    /// Formula family.
    pub family: Family,
    /// The formula (task conjoined with the obstacles' always-avoid).
    pub formula: Formula,
    /// The scene the formula refers to.
    pub scene: PandaScene,
}

/// Formula skeleton whose leaves are target slots `k` (named `slotK`).
struct Template {
    formula: Formula,
    under_or: Vec<bool>,
}

impl Template {
    /// The task of this template over `scene`: slot `k` becomes the goal of
    /// the scene's `k`-th target, and every obstacle is avoided throughout.
    fn task(&self, family: Family, scene: PandaScene) -> PandaTask {
        let target_ids: Vec<u32> = scene.targets().map(|o| o.id).collect();
        let task = self.formula.map_predicates(&|name| {
            let k: usize = name.trim_start_matches("slot").parse().unwrap_or(0);
            goal_predicate(target_ids[k])
        });
        let mut conjuncts = vec![task];
        conjuncts.extend(scene.obstacles().map(|o| {
            Formula::always(
                0,
                HORIZON,
                Formula::not(Formula::pred(obstacle_predicate(o.id))),
            )
        }));
        PandaTask {
            family,
            formula: Formula::and(conjuncts),
            scene,
        }
    }

    fn slot(&mut self, under_or: bool) -> Formula {
        self.under_or.push(under_or);
        Formula::pred(format!("slot{}", self.under_or.len() - 1))
    }

    fn leaf<R: Rng + ?Sized>(&mut self, rng: &mut R, ta: (u32, u32), under_or: bool) -> Formula {
        let a = rng.random_range(ta.0..=ta.1);
        let b = rng.random_range(a + 1..=HORIZON - 1);
        let goal = self.slot(under_or);
        Formula::eventually(a, b, maybe_stay(rng, goal))
    }
}

fn maybe_stay<R: Rng + ?Sized>(rng: &mut R, goal: Formula) -> Formula {
    if rng.random_bool(0.5) {
        Formula::always(0, rng.random_range(3..=9), goal)
    } else {
        goal
    }
}

fn and_or<R: Rng + ?Sized>(rng: &mut R, tpl: &mut Template, depth: u32, is_and: bool) -> Formula {
    let patterns: &[&str] = match (depth, is_and) {
        (0, _) => &["reach,reach", "reach,reach,reach", "_,reach", "_,_"],
        (1, true) => &["reach,reach"],
        (1, false) => &["reach,reach", "_,reach", "_,_"],
        _ => &["reach,reach"],
    };
    let pattern = patterns.choose(rng).copied().unwrap_or("reach,reach");
    let args = pattern
        .split(',')
        .map(|item| {
            if item == "_" {
                and_or(rng, tpl, depth + 1, !is_and)
            } else {
                tpl.leaf(rng, (0, HORIZON - 2), !is_and)
            }
        })
        .collect();
    if is_and {
        Formula::And { args }
    } else {
        Formula::Or { args }
    }
}

const UNTIL_PATTERNS: [&str; 5] = [
    "A,B|A",
    "A,B|B,C|A",
    "A,B|A,C|A",
    "B,A|C,A|B|C",
    "A,B|C,D|A|C",
];

fn template<R: Rng + ?Sized>(rng: &mut R, family: Family) -> Template {
    let mut tpl = Template {
        formula: Formula::True,
        under_or: Vec::new(),
    };
    tpl.formula = match family {
        Family::ReachStay => tpl.leaf(rng, (32, HORIZON - 2), false),
        Family::AndOr => {
            let is_and = rng.random_bool(0.5);
            and_or(rng, &mut tpl, 0, is_and)
        }
        Family::Sequential => {
            let k = rng.random_range(2..=3);
            let mut inner: Option<Formula> = None;
            for _ in 0..k {
                let goal = tpl.slot(false);
                let body = match inner.take() {
                    None => goal,
                    Some(rest) => Formula::and(vec![goal, rest]),
                };
                let a = rng.random_range(0..=7);
                let b = rng.random_range(56..=63);
                inner = Some(Formula::eventually(a, b, body));
            }
            inner.unwrap_or(Formula::True)
        }
        Family::Until => {
            let pattern = UNTIL_PATTERNS
                .choose(rng)
                .copied()
                .unwrap_or(UNTIL_PATTERNS[0]);
            let mut letters: BTreeMap<char, Formula> = BTreeMap::new();
            let mut letter = |c: char, tpl: &mut Template| {
                letters.entry(c).or_insert_with(|| tpl.slot(false)).clone()
            };
            let args = pattern
                .split('|')
                .map(|item| {
                    let cs: Vec<char> = item.chars().filter(|c| c.is_ascii_uppercase()).collect();
                    match cs.as_slice() {
                        [x, y] => {
                            let (x, y) = (letter(*x, &mut tpl), letter(*y, &mut tpl));
                            Formula::until(0, HORIZON, Formula::not(x), y)
                        }
                        _ => {
                            let x = letter(cs.first().copied().unwrap_or('A'), &mut tpl);
                            Formula::eventually(0, HORIZON, maybe_stay(rng, x))
                        }
                    }
                })
                .collect();
            Formula::and(args)
        }
    };
    tpl
}

impl PandaTask {
    /// Samples a task of `family` (uniform over the four when `None`) under
    /// the reference rules only.
    pub fn sample<R: Rng + ?Sized>(
        rng: &mut R,
        cfg: &SceneConfig,
        skeleton: &Skeleton,
        family: Option<Family>,
    ) -> Result<PandaTask, TaskError> {
        Self::sample_checked(rng, cfg, skeleton, family, |_| true).map(|c| c.task)
    }

    /// Samples a task of `family` that also passes `accept` (the datagen
    /// pipeline passes the unreachable-task rule, [`super::sample_record_task`]).
    /// The obstacle count is drawn once, after the first template. A rejected
    /// task is redrawn with the same template and obstacle count (up to
    /// `CHECK_TRIES` placements, then with a new template of the same
    /// family, like a draw whose targets do not fit), so the check shifts
    /// the family and obstacle-count distributions not at all and the
    /// formula-shape distribution little. With an `accept` that takes every
    /// task this draws exactly what [`Self::sample`] draws.
    pub fn sample_checked<R: Rng + ?Sized>(
        rng: &mut R,
        cfg: &SceneConfig,
        skeleton: &Skeleton,
        family: Option<Family>,
        accept: impl Fn(&PandaTask) -> bool,
    ) -> Result<CheckedTask, TaskError> {
        let family = family.unwrap_or_else(|| Family::ALL[rng.random_range(0..4)]);
        let mut last_err = None;
        let mut rejected_scenes = 0u32;
        let mut drawn_count = None;
        for _ in 0..TEMPLATE_TRIES {
            let tpl = template(rng, family);
            let count = *drawn_count.get_or_insert_with(|| cfg.sample_obstacle_count(rng));
            let n_obstacles = count.min(MAX_OBJECTS.saturating_sub(tpl.under_or.len()));
            for _ in 0..CHECK_TRIES {
                match PandaScene::sample(rng, cfg, skeleton, &tpl.under_or, n_obstacles) {
                    Ok(scene) => {
                        let task = tpl.task(family, scene);
                        if accept(&task) {
                            return Ok(CheckedTask {
                                task,
                                rejected_scenes,
                            });
                        }
                        rejected_scenes += 1;
                    }
                    Err(e) => {
                        last_err = Some(e);
                        break;
                    }
                }
            }
        }
        if rejected_scenes > 0 {
            return Err(TaskError::Rejected {
                scenes: rejected_scenes,
            });
        }
        Err(TaskError::Scene(last_err.unwrap_or(
            SceneError::NoPlacement {
                target: 0,
                targets: 0,
                attempts: 0,
            },
        )))
    }

    /// Canonical formula text.
    pub fn text(&self) -> String {
        self.formula.to_string()
    }

    /// Stable formula id: the first 16 hex digits of SHA-256 of the canonical
    /// text (the dataset is split by this id).
    pub fn formula_id(&self) -> String {
        vtla::episode::formula_id(&self.text())
    }

    /// What each predicate refers to.
    pub fn aps(&self) -> ApTable {
        panda_aps(&self.scene.objects)
    }

    /// The task graph the model reads.
    pub fn graph(&self) -> Result<TaskGraph, TaskError> {
        Ok(TaskGraph::new(&self.formula, &self.aps())?)
    }
}
