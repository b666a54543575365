//! [`SceneFile::check`]: every rule of a scene file, before any work, and the
//! checked [`Scene`] it gives.
//!
//! Rules, in the order they are checked (the first broken one is reported):
//! domain keys (`objects` / `q0` are Panda's, `regions` / `start_cell` /
//! `start` AntMaze's), then per object: identity `O0`..`O10`, no duplicate,
//! role and shape, size and place in the generator's ranges
//! ([`SceneConfig`]: cube half-sizes, obstacle radii, placement rectangles
//! inset by the size, cubes resting on the table, spheres between resting
//! and the highest float), the generator's gap and arm rules
//! ([`object_gap`], [`clears_arm`]); AntMaze regions on free cells, one per
//! cell, the start cell free and the start within the generator's start
//! noise of its centre; then the task: syntax, every predicate known
//! (`goal_O<id>` on a target, `obs_O<id>` on an obstacle, AntMaze `O<id>`),
//! and no interval bound past the model's horizon.

use std::path::Path;

use vtla::episode::Domain;
use vtla::robot::{PANDA_Q0, PANDA_TABLE_Z, Robot};
use vtla::scene::{MAX_OBJECTS, ObjectRole, SceneObject, Shape};
use vtla::stl::{ApTable, Formula, TaskGraph};

use super::error::{Result, SceneFileError};
use super::file::{SceneFile, role_name};
use crate::antmaze::calibrate::{LAST_STEP, antmaze_aps};
use crate::antmaze::generate::START_NOISE;
use crate::antmaze::tasks::REGION_RADIUS;
use crate::antmaze::{Cell, Maze};
use crate::panda::{SceneConfig, Skeleton, clears_arm, object_gap, panda_aps};

/// Heights are compared with this tolerance (m): a cube "rests on the table"
/// when its centre is `PANDA_TABLE_Z + a` to within it.
const Z_TOLERANCE: f64 = 1e-9;

/// The ranges a scene is held to.
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// The Panda generator's scene config (default: the dataset default).
    pub scene: SceneConfig,
    /// The largest interval bound a task may use: the last step of the
    /// model's trajectory (default: Panda 64, AntMaze 511).
    pub horizon: u64,
}

impl Limits {
    /// The dataset defaults of `domain`.
    pub fn of(domain: Domain) -> Limits {
        Limits {
            scene: SceneConfig::default(),
            horizon: match domain {
                Domain::Panda => crate::panda::STEPS as u64,
                Domain::Antmaze => u64::from(LAST_STEP),
            },
        }
    }
}

/// A checked scene and task: what the planner needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Domain.
    pub domain: Domain,
    /// The objects, in file order (Panda cubes and spheres, AntMaze discs).
    pub objects: Vec<SceneObject>,
    /// The task.
    pub formula: Formula,
    /// Predicate table of every object (as the dataset stores it).
    pub aps: ApTable,
    /// The coordinate-free task graph.
    pub graph: TaskGraph,
    /// Panda start joint angles (the dataset's when the file has none).
    pub q0: [f64; 7],
    /// AntMaze start cell.
    pub start_cell: Option<Cell>,
    /// AntMaze start torso position (the start cell's centre when the file has none).
    pub start_xy: Option<[f64; 2]>,
}

/// Builds [`SceneFileError::Value`] for `path`.
struct Refuse<'a> {
    path: &'a Path,
}

impl Refuse<'_> {
    fn at(
        &self,
        at: impl Into<String>,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) -> SceneFileError {
        SceneFileError::Value {
            path: self.path.to_owned(),
            at: at.into(),
            value: value.into(),
            allowed: allowed.into(),
        }
    }

    fn key(
        &self,
        key: &str,
        value: impl Into<String>,
        allowed: impl Into<String>,
    ) -> SceneFileError {
        self.at(format!("key {key}"), value, allowed)
    }
}

/// A computed bound for a message: at most 6 decimals, trailing zeros cut
/// (`0.05 + 0.04` reads `0.09`, not `0.09000000000000001`).
fn num(v: f64) -> String {
    let t = format!("{v:.6}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".to_owned()
    } else {
        t.to_owned()
    }
}

fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    format!("[{}]", items.join(", "))
}

/// `O<k>` with `k` in `0..MAX_OBJECTS`.
fn identity(text: &str) -> Option<u32> {
    let k = text.strip_prefix('O')?;
    if k.is_empty() || !k.bytes().all(|b| b.is_ascii_digit()) || (k.len() > 1 && k.starts_with('0'))
    {
        return None;
    }
    k.parse::<u32>()
        .ok()
        .filter(|&k| (k as usize) < MAX_OBJECTS)
}

impl SceneFile {
    /// Checks every rule (module docs) and builds the [`Scene`]. `task`
    /// overrides the file's task (errors in it then name `--task`).
    pub fn check(&self, path: &Path, task: Option<&str>, limits: &Limits) -> Result<Scene> {
        let r = Refuse { path };
        let (objects, q0, start_cell, start_xy) = match self.domain {
            Domain::Panda => {
                for (key, present) in [
                    ("regions", !self.regions.is_empty()),
                    ("start_cell", self.start_cell.is_some()),
                    ("start", self.start.is_some()),
                ] {
                    if present {
                        return Err(r.key(
                            key,
                            "present",
                            "no such key in a panda scene (it is an antmaze key)",
                        ));
                    }
                }
                let q0 = self.check_q0(&r)?;
                (self.panda_objects(&r, &limits.scene, &q0)?, q0, None, None)
            }
            Domain::Antmaze => {
                for (key, present) in [
                    ("objects", !self.objects.is_empty()),
                    ("q0", self.q0.is_some()),
                ] {
                    if present {
                        return Err(r.key(
                            key,
                            "present",
                            "no such key in an antmaze scene (it is a panda key)",
                        ));
                    }
                }
                let maze = Maze::large();
                let objects = self.regions(&r, &maze)?;
                let (cell, xy) = self.start(&r, &maze)?;
                (objects, PANDA_Q0, Some(cell), Some(xy))
            }
        };
        let aps = match self.domain {
            Domain::Panda => panda_aps(&objects),
            Domain::Antmaze => antmaze_aps(&objects),
        };
        let (task_path, text) = match (task, &self.task) {
            (Some(t), _) => (Path::new("--task"), t),
            (None, Some(t)) => (path, t.as_str()),
            (None, None) => {
                return Err(r.key(
                    "task",
                    "missing",
                    "a task in the file (task = \"...\") or on the command line (--task)",
                ));
            }
        };
        let formula = check_task(task_path, text, self.domain, &objects, &aps, limits.horizon)?;
        let graph = TaskGraph::new(&formula, &aps)
            .map_err(|e| Refuse { path: task_path }.at("task", text, e.to_string()))?;
        Ok(Scene {
            domain: self.domain,
            objects,
            formula,
            aps,
            graph,
            q0,
            start_cell,
            start_xy,
        })
    }

    fn check_q0(&self, r: &Refuse<'_>) -> Result<[f64; 7]> {
        let Some(q) = &self.q0 else {
            return Ok(PANDA_Q0);
        };
        let q0: [f64; 7] = q
            .as_slice()
            .try_into()
            .map_err(|_| r.key("q0", list(q), "7 joint angles (rad)"))?;
        let robot = Robot::panda().map_err(|e| {
            r.key(
                "q0",
                list(q),
                format!("(the Panda model does not load: {e})"),
            )
        })?;
        let chain = robot.panda_arm_chain().map_err(|e| {
            r.key(
                "q0",
                list(q),
                format!("(the Panda model does not load: {e})"),
            )
        })?;
        for (j, (v, l)) in q0.iter().zip(chain.limits()).enumerate() {
            if !(*v >= l.lower && *v <= l.upper) {
                return Err(r.key(
                    &format!("q0[{j}]"),
                    v.to_string(),
                    format!(
                        "joint {} within its limits [{}, {}] rad",
                        j + 1,
                        l.lower,
                        l.upper
                    ),
                ));
            }
        }
        Ok(q0)
    }

    fn panda_objects(
        &self,
        r: &Refuse<'_>,
        cfg: &SceneConfig,
        q0: &[f64; 7],
    ) -> Result<Vec<SceneObject>> {
        if self.objects.is_empty() || self.objects.len() > MAX_OBJECTS {
            return Err(r.key(
                "objects",
                format!("{} objects", self.objects.len()),
                format!("1 to {MAX_OBJECTS} [[objects]] tables"),
            ));
        }
        let skeleton = Skeleton::panda_at(q0).map_err(|e| {
            r.key(
                "q0",
                list(q0),
                format!("(the Panda model does not load: {e})"),
            )
        })?;
        let mut out: Vec<SceneObject> = Vec::with_capacity(self.objects.len());
        for (i, e) in self.objects.iter().enumerate() {
            let k = |f: &str| format!("objects[{i}].{f}");
            let id = new_identity(r, "objects", i, &e.id, &out)?;
            let (role, shape) = match e.role.as_str() {
                "target" => (ObjectRole::Target, Shape::Cube),
                "obstacle" => (ObjectRole::Obstacle, Shape::Sphere),
                other => return Err(r.key(&k("role"), format!("{other:?}"), "target or obstacle")),
            };
            let want = super::file::shape_name(shape);
            if e.shape != want {
                return Err(r.key(
                    &k("shape"),
                    format!("{:?}", e.shape),
                    format!("{want} (Panda {}s are {want}s)", e.role),
                ));
            }
            let (sizes, xr, yr) = match role {
                ObjectRole::Obstacle => (cfg.obstacle_radius, cfg.obstacle_x, cfg.obstacle_y),
                // Targets: the widest of the generator's target rectangles
                // (the one of targets under an OR node).
                _ => (cfg.cube_half_size, cfg.or_target_x, cfg.or_target_y),
            };
            let s = e.size;
            if !(s >= sizes[0] && s <= sizes[1]) {
                return Err(r.key(
                    &k("size"),
                    s.to_string(),
                    format!(
                        "a number in [{}, {}] m (the dataset's {} sizes)",
                        sizes[0], sizes[1], e.role
                    ),
                ));
            }
            let c: [f64; 3] = e
                .centre
                .as_slice()
                .try_into()
                .map_err(|_| r.key(&k("centre"), list(&e.centre), "[x, y, z] (m)"))?;
            for (axis, v, range) in [("x", c[0], xr), ("y", c[1], yr)] {
                let (lo, hi) = (range[0] + s, range[1] - s);
                if !(v >= lo && v <= hi) {
                    return Err(r.key(
                        &k("centre"),
                        list(&c),
                        format!(
                            "{axis} in [{}, {}] (on the table: the dataset's {} range [{}, {}] inset by the size)",
                            num(lo),
                            num(hi),
                            e.role,
                            range[0],
                            range[1]
                        ),
                    ));
                }
            }
            let rest = PANDA_TABLE_Z + s;
            let (zlo, zhi, what) = match role {
                ObjectRole::Obstacle => (
                    rest,
                    rest + cfg.float_height[1],
                    "from resting on the table to the dataset's highest float",
                ),
                _ => (rest, rest, "resting on the table (table top + half-size)"),
            };
            if !(c[2] >= zlo - Z_TOLERANCE && c[2] <= zhi + Z_TOLERANCE) {
                return Err(r.key(
                    &k("centre"),
                    list(&c),
                    format!("z in [{}, {}] ({what})", num(zlo), num(zhi)),
                ));
            }
            let obj = SceneObject {
                id,
                role,
                shape,
                centre: c,
                size: s,
            };
            if !clears_arm(&skeleton, &obj, cfg.skeleton_clearance) {
                return Err(r.key(
                    &k("centre"),
                    list(&c),
                    format!(
                        "a centre at least {} + sqrt(3) x size m from the arm at q0 (the generator's arm rule; this one is {:.4} m short)",
                        cfg.skeleton_clearance,
                        cfg.skeleton_clearance - crate::panda::arm_margin(&skeleton, &obj)
                    ),
                ));
            }
            if let Some((j, o)) = out
                .iter()
                .enumerate()
                .find(|(_, o)| object_gap(o, &obj) < cfg.min_gap)
            {
                return Err(r.key(
                    &k("centre"),
                    list(&c),
                    format!(
                        "a gap |c1 - c2| - sqrt(3)(s1 + s2) >= {} m to every other object (the generator's rule); the gap to objects[{j}] ({}) is {:.4} m",
                        cfg.min_gap,
                        o.label(),
                        object_gap(o, &obj)
                    ),
                ));
            }
            out.push(obj);
        }
        Ok(out)
    }

    fn regions(&self, r: &Refuse<'_>, maze: &Maze) -> Result<Vec<SceneObject>> {
        if self.regions.is_empty() || self.regions.len() > MAX_OBJECTS {
            return Err(r.key(
                "regions",
                format!("{} regions", self.regions.len()),
                format!("1 to {MAX_OBJECTS} [[regions]] tables"),
            ));
        }
        let mut out: Vec<SceneObject> = Vec::with_capacity(self.regions.len());
        let mut cells: Vec<Cell> = Vec::new();
        for (i, e) in self.regions.iter().enumerate() {
            let k = |f: &str| format!("regions[{i}].{f}");
            let id = new_identity(r, "regions", i, &e.id, &out)?;
            let role = match e.role.as_deref().unwrap_or("target") {
                "target" => ObjectRole::Target,
                "key" => ObjectRole::Key,
                "door" => ObjectRole::Door,
                other => {
                    return Err(r.key(&k("role"), format!("{other:?}"), "target, key or door"));
                }
            };
            let cell = free_cell(r, maze, &k("cell"), &e.cell)?;
            if let Some(j) = cells.iter().position(|&c| c == cell) {
                return Err(r.key(
                    &k("cell"),
                    format!("{:?}", e.cell),
                    format!("a cell no other region uses (regions[{j}] is there)"),
                ));
            }
            cells.push(cell);
            let [x, y] = maze.cell_centre(cell);
            out.push(SceneObject {
                id,
                role,
                shape: Shape::Disc,
                centre: [x, y, 0.0],
                size: REGION_RADIUS,
            });
        }
        Ok(out)
    }

    fn start(&self, r: &Refuse<'_>, maze: &Maze) -> Result<(Cell, [f64; 2])> {
        let Some(cell) = &self.start_cell else {
            return Err(r.key(
                "start_cell",
                "missing",
                "the start cell [row, col] of the ant",
            ));
        };
        let cell = free_cell(r, maze, "start_cell", cell)?;
        let centre = maze.cell_centre(cell);
        let Some(start) = &self.start else {
            return Ok((cell, centre));
        };
        let xy: [f64; 2] = start
            .as_slice()
            .try_into()
            .map_err(|_| r.key("start", list(start), "[x, y] (m)"))?;
        for (axis, v, c) in [("x", xy[0], centre[0]), ("y", xy[1], centre[1])] {
            let (lo, hi) = (c - START_NOISE, c + START_NOISE);
            if !(v >= lo && v <= hi) {
                return Err(r.key(
                    "start",
                    list(&xy),
                    format!(
                        "{axis} in [{}, {}] (within the dataset's start noise of {START_NOISE} m of the start cell's centre)",
                        num(lo),
                        num(hi)
                    ),
                ));
            }
        }
        Ok((cell, xy))
    }
}

/// The identity of entry `i` of `table` (`O0`..`O10`, not used by the
/// entries `placed` before it).
fn new_identity(
    r: &Refuse<'_>,
    table: &str,
    i: usize,
    text: &str,
    placed: &[SceneObject],
) -> Result<u32> {
    let key = format!("{table}[{i}].id");
    let id = identity(text).ok_or_else(|| {
        r.key(
            &key,
            format!("{text:?}"),
            format!("an identity O0 .. O{}", MAX_OBJECTS - 1),
        )
    })?;
    if let Some(j) = placed.iter().position(|o| o.id == id) {
        return Err(r.key(
            &key,
            text,
            format!("an identity not used before ({table}[{j}] is {text})"),
        ));
    }
    Ok(id)
}

/// A `[row, col]` that names a free cell of `maze`.
fn free_cell(r: &Refuse<'_>, maze: &Maze, key: &str, v: &[i64]) -> Result<Cell> {
    let allowed = || {
        format!(
            "[row, col] of a free cell of the {} x {} maze (assets/antmaze/large.txt, 0 = free)",
            maze.rows(),
            maze.cols()
        )
    };
    let &[row, col] = v else {
        return Err(r.key(key, format!("{v:?}"), allowed()));
    };
    let (Ok(row), Ok(col)) = (usize::try_from(row), usize::try_from(col)) else {
        return Err(r.key(key, format!("{v:?}"), allowed()));
    };
    if !maze.is_free((row, col)) {
        let what = if row < maze.rows() && col < maze.cols() {
            "a wall"
        } else {
            "outside the maze"
        };
        return Err(r.key(key, format!("{v:?} ({what})"), allowed()));
    }
    Ok((row, col))
}

/// Identifier tokens of `text` with their 1-based column (in characters).
fn identifiers(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut cur: Option<(usize, String)> = None;
    for (col, ch) in text.chars().enumerate() {
        if ch.is_ascii_alphanumeric() || ch == '_' {
            cur.get_or_insert_with(|| (col + 1, String::new()))
                .1
                .push(ch);
        } else if let Some(t) = cur.take() {
            out.push(t);
        }
    }
    out.extend(cur);
    out
}

/// The largest interval bound `b` of any `F`, `G` or `U` in `f` (0 without
/// one): how far past its own step a window reaches. Nested windows add up
/// in [`Formula::horizon`] and are clipped at the trace end (as datagen's
/// own sequential tasks are); a single window past the trajectory is not.
fn max_bound(f: &Formula) -> u32 {
    let own = match f {
        Formula::Eventually { interval, .. }
        | Formula::Always { interval, .. }
        | Formula::Until { interval, .. } => interval.b(),
        _ => 0,
    };
    f.children().into_iter().map(max_bound).fold(own, u32::max)
}

/// Parses the task and checks each predicate against the scene.
fn check_task(
    path: &Path,
    text: &str,
    domain: Domain,
    objects: &[SceneObject],
    aps: &ApTable,
    horizon: u64,
) -> Result<Formula> {
    let formula: Formula = text.parse().map_err(|source| SceneFileError::TaskSyntax {
        path: path.to_owned(),
        source,
    })?;
    let r = Refuse { path };
    let column = |name: &str| {
        identifiers(text)
            .into_iter()
            .find(|(_, t)| t == name)
            .map_or(1, |(c, _)| c)
    };
    let known: Vec<String> = aps.keys().cloned().collect();
    for name in formula.predicates() {
        if aps.contains_key(&name) {
            continue;
        }
        let at = format!("task, column {}", column(&name));
        let (prefix, allowed) = match domain {
            Domain::Panda => {
                if let Some(rest) = name.strip_prefix("goal_") {
                    ("goal_", rest)
                } else if let Some(rest) = name.strip_prefix("obs_") {
                    ("obs_", rest)
                } else {
                    return Err(r.at(
                        at,
                        format!("predicate {name}"),
                        format!(
                            "goal_O<id> of a target or obs_O<id> of an obstacle; this scene has {}",
                            known.join(", ")
                        ),
                    ));
                }
            }
            Domain::Antmaze => ("", name.as_str()),
        };
        let Some(id) = identity(allowed) else {
            return Err(r.at(
                at,
                format!("predicate {name}"),
                format!("a predicate of this scene: {}", known.join(", ")),
            ));
        };
        let Some(o) = objects.iter().find(|o| o.id == id) else {
            let ids: Vec<String> = objects.iter().map(SceneObject::label).collect();
            return Err(r.at(
                at,
                format!("predicate {name}: no object O{id}"),
                format!("an object of this scene: {}", ids.join(", ")),
            ));
        };
        // Known identity, wrong kind of predicate for its role and shape.
        let want = match o.role {
            ObjectRole::Obstacle => format!("obs_{}", o.label()),
            _ => format!("goal_{}", o.label()),
        };
        return Err(r.at(
            at,
            format!(
                "predicate {name} on {} ({} {})",
                o.label(),
                role_name(o.role),
                super::file::shape_name(o.shape)
            ),
            format!(
                "{want}: {prefix}O<id> needs {}",
                if prefix == "goal_" {
                    "a target (cube)"
                } else {
                    "an obstacle (sphere)"
                }
            ),
        ));
    }
    let bound = max_bound(&formula);
    if u64::from(bound) > horizon {
        return Err(r.at(
            "task",
            format!("an interval up to step {bound} ({text})"),
            format!("interval bounds of at most {horizon} steps (the model's trajectory)"),
        ));
    }
    Ok(formula)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identities_are_o0_to_o10_only() {
        assert_eq!(identity("O0"), Some(0));
        assert_eq!(identity("O10"), Some(10));
        for bad in ["O11", "O", "o3", "O03", "O-1", "3", "O3a"] {
            assert_eq!(identity(bad), None, "{bad}");
        }
    }

    #[test]
    fn identifier_columns_are_one_based_characters() {
        let ids = identifiers("F[10,40] goal_O3 & G[0,64] !obs_O5");
        let names: Vec<(usize, &str)> = ids.iter().map(|(c, t)| (*c, t.as_str())).collect();
        assert!(names.contains(&(10, "goal_O3")), "{names:?}");
        assert!(names.contains(&(29, "obs_O5")), "{names:?}");
    }
}
