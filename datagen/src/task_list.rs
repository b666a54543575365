//! [`TaskLine`]: the sampled scene and task of one record, as `datagen tasks`
//! lists them (one JSON object per line), drawn exactly as generation draws
//! them, without solving, simulating or rendering.
//!
//! Generation writes only the records it solves, so an audit of the task
//! distributions built on a dataset sees the solver's preferences too; this
//! listing has every record.
//!
//! - Panda ([`panda_line`]): [`record_rng`]`(seed, i)` ->
//!   [`panda::sample_record_task`], the call [`panda::generate_record`] makes
//!   before it solves, so the scene, the formula and the number of scenes the
//!   unreachable-task rule redrew are those of record `i` of a dataset with
//!   the same seed and `[panda.scene]`, solved or not.
//! - AntMaze ([`antmaze_line`]): [`record_rng`]`(seed, i)` ->
//!   [`antmaze::TaskPlan::sample`] with family `i mod 4`, as
//!   [`antmaze::generate_record`] draws it: the objects, start cell, route
//!   and the formula's structure. The time windows of an AntMaze formula are
//!   calibrated from the executed rollout ([`antmaze::calibrate`]) and are
//!   not known without simulating it: [`TaskLine::structure`] writes them as
//!   `*` and the formula fields are `null`.
//!
//! ```
//! use vtla_datagen::task_list::antmaze_line;
//! let line = antmaze_line(&vtla_datagen::antmaze::Maze::large(), 0, 3);
//! assert_eq!((line.index, line.family_code), (3, 3));
//! assert!(line.formula.is_none() && line.structure.is_some());
//! ```

use serde::{Deserialize, Serialize};
use vtla::episode::Domain;
use vtla::scene::SceneObject;
use vtla::stl::Formula;

use crate::antmaze::{self, Maze, Structure, TaskPlan, tasks::Node};
use crate::episode::serde_name;
use crate::panda::{self, PandaSolver, SceneConfig, Skeleton};
use crate::seed::record_rng;

/// One record's sampled task (a line of `datagen tasks`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskLine {
    /// Record index.
    pub index: u64,
    /// Domain.
    pub domain: Domain,
    /// Family name (`reach_stay`, `and_or`, `sequential`, `until`; AntMaze:
    /// `reach`, `and_or`, `sequential`, `key_door`); `null` when no task could
    /// be drawn.
    pub family: Option<String>,
    /// Family code 0..3 (255 when no task could be drawn).
    pub family_code: u8,
    /// Scene objects: id, role, shape, centre, size (Panda: targets in slot
    /// order, then obstacles).
    pub objects: Vec<SceneObject>,
    /// Canonical formula text (Panda; `null` for AntMaze).
    pub formula: Option<String>,
    /// The formula's JSON form (Panda; `null` for AntMaze).
    pub formula_json: Option<Formula>,
    /// Stable formula id, the dataset's split key (Panda; `null` for AntMaze).
    pub formula_id: Option<String>,
    /// AntMaze: the formula with its calibrated windows written `*`
    /// (`null` for Panda).
    pub structure: Option<String>,
    /// AntMaze: start cell `[row, col]` (`null` for Panda).
    pub start_cell: Option<[usize; 2]>,
    /// AntMaze: the planned cell route, start to goal (`null` for Panda).
    pub route: Option<Vec<[usize; 2]>>,
    /// Whether a rule beyond the reference's redrew the record's scene
    /// (Panda: the unreachable-task rule, `panda.scene.reject_unreachable_tasks`;
    /// always `false` for AntMaze).
    pub redrawn: bool,
    /// Scenes that rule redrew (as counted in `summary.json`).
    pub rejected_scenes: u32,
    /// Why no task could be drawn (the failure key of `summary.json`), else `null`.
    pub failure: Option<String>,
}

impl TaskLine {
    fn empty(index: u64, domain: Domain) -> TaskLine {
        TaskLine {
            index,
            domain,
            family: None,
            family_code: u8::MAX,
            objects: Vec::new(),
            formula: None,
            formula_json: None,
            formula_id: None,
            structure: None,
            start_cell: None,
            route: None,
            redrawn: false,
            rejected_scenes: 0,
            failure: None,
        }
    }
}

/// The sampled task of Panda record `index` of a dataset with `seed` and
/// scene config `cfg`.
pub fn panda_line(
    solver: &PandaSolver,
    skeleton: &Skeleton,
    cfg: &SceneConfig,
    seed: u64,
    index: u64,
) -> TaskLine {
    let mut line = TaskLine::empty(index, Domain::Panda);
    match panda::sample_record_task(solver, skeleton, cfg, &mut record_rng(seed, index)) {
        Ok(checked) => {
            let task = checked.task;
            line.family = Some(serde_name(&task.family));
            line.family_code = task.family.code();
            line.formula = Some(task.text());
            line.formula_id = Some(task.formula_id());
            line.formula_json = Some(task.formula);
            line.objects = task.scene.objects;
            line.redrawn = checked.rejected_scenes > 0;
            line.rejected_scenes = checked.rejected_scenes;
        }
        Err(e) => {
            let (failure, scenes) = panda::Failure::of_task(&e);
            line.failure = Some(failure.key());
            line.redrawn = scenes > 0;
            line.rejected_scenes = scenes;
        }
    }
    line
}

/// The sampled plan of AntMaze record `index` of a dataset with `seed`.
pub fn antmaze_line(maze: &Maze, seed: u64, index: u64) -> TaskLine {
    let mut line = TaskLine::empty(index, Domain::Antmaze);
    let family = antmaze::Family::ALL[(index % 4) as usize];
    line.family = Some(serde_name(&family));
    line.family_code = family.code();
    match TaskPlan::sample(maze, family, &mut record_rng(seed, index)) {
        Some(plan) => {
            line.structure = Some(structure_text(&plan));
            line.start_cell = Some([plan.start.0, plan.start.1]);
            line.route = Some(plan.route.iter().map(|&(r, c)| [r, c]).collect());
            line.objects = plan.objects;
        }
        None => line.failure = Some("no_plan".to_owned()),
    }
    line
}

/// The AntMaze formula that calibration builds from `plan`, with `*` for
/// each window calibrated from the rollout (a requested stay, `G[*]`, is
/// dropped by calibration when the visit is shorter than 3 steps).
fn structure_text(plan: &TaskPlan) -> String {
    let name = |o: usize| {
        plan.objects
            .get(o)
            .map_or_else(|| format!("?{o}"), antmaze::calibrate::predicate_name)
    };
    let reach = |o: usize, stay: bool| {
        if stay {
            format!("F[*] G[*] {}", name(o))
        } else {
            format!("F[*] {}", name(o))
        }
    };
    fn tree(node: &Node, reach: &dyn Fn(usize, bool) -> String) -> String {
        let join = |c: &[Node], op: &str| {
            let parts: Vec<String> = c.iter().map(|n| tree(n, reach)).collect();
            format!("({})", parts.join(op))
        };
        match node {
            Node::Leaf { object, stay } => reach(*object, *stay),
            Node::And(c) => join(c, " & "),
            Node::Or(c) => join(c, " | "),
        }
    }
    match &plan.structure {
        Structure::Reach { goal, stay } => reach(*goal, *stay),
        Structure::AndOr { root, .. } => tree(root, &reach),
        Structure::Sequential { goals } => {
            let mut inner: Option<String> = None;
            for &g in goals.iter().rev() {
                inner = Some(match inner.take() {
                    None => format!("F[*] {}", name(g)),
                    Some(rest) => format!("F[*] ({} & {rest})", name(g)),
                });
            }
            inner.unwrap_or_default()
        }
        Structure::KeyDoor { pairs, goal } => {
            let mut parts: Vec<String> = pairs
                .iter()
                .map(|&(k, d)| {
                    format!(
                        "!{} U[0,{}] {}",
                        name(d),
                        antmaze::calibrate::LAST_STEP,
                        name(k)
                    )
                })
                .collect();
            parts.push(reach(*goal, false));
            parts.join(" & ")
        }
    }
}
