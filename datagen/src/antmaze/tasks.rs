//! [`TaskPlan`]: sampling of the four AntMaze task families and their routes.
//!
//! A plan fixes everything that comes before the rollout: the start cell, the
//! objects (regions of radius 1 m at free-cell centres, [`REGION_RADIUS`]),
//! the logical structure of the formula ([`Structure`]) and the cell route the
//! ant follows (A* segments under random [`SearchMode`]s through the cells it
//! must visit). The time intervals are *not* part of a plan: they are
//! calibrated from the executed rollout ([`super::calibrate`]).
//!
//! Families (REFERENCE section 4; choices where it is silent are documented here):
//! - 0 reach: `F[ta,tb] Reach(g)`, with p = 0.5 a stay `F[ta,tb] G[0,td] Reach(g)`.
//! - 1 and/or: root `&` or `|` (p = 0.5) with child patterns `r,r`, `r,r,r` or
//!   `(opposite r,r), r`; each leaf `F[ta,tb]` (maybe stay) `Reach`. The ant
//!   visits a witness set: every child of an `&`, one random child of an `|`.
//! - 2 sequential: 2-4 goals, `F[a1,b1](X1 & F[a2,b2](X2 & ... F[ak,bk] Xk))`,
//!   visited in order `X1, ..., Xk`.
//! - 3 key-door: `& of (!Reach(door_i) U[0,511] Reach(key_i))` for 1-2 doors on the
//!   route (entered after their key) and 0-3 doors off the route (never entered;
//!   their keys lie on the route), plus `F[ta,tb] Reach(goal)`.
//!
//! Routes are limited to [`MAX_ROUTE_MOVES`] cell moves, which the gait covers
//! well within the 512-step horizon (about 1 m/s, 4 m per move).

use rand::Rng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use vtla::scene::{MAX_OBJECTS, ObjectRole, SceneObject, Shape};

use super::astar::{SearchMode, plan};
use super::maze::{Cell, Maze};

/// Radius of every AntMaze region (m).
pub const REGION_RADIUS: f64 = vtla::eval::ANTMAZE_REGION_RADIUS;

/// Longest route (cell moves) a plan may have.
pub const MAX_ROUTE_MOVES: usize = 5;

/// Sampling attempts before a plan is given up.
const MAX_TRIES: usize = 200;

/// The four task families.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// 0: reach (+ stay).
    Reach,
    /// 1: and/or over free cells.
    AndOr,
    /// 2: sequential 2-4 goals.
    Sequential,
    /// 3: key-door (Until) plus a final goal.
    KeyDoor,
}

impl Family {
    /// All families in code order.
    pub const ALL: [Family; 4] = [
        Family::Reach,
        Family::AndOr,
        Family::Sequential,
        Family::KeyDoor,
    ];

    /// The name (as serialized): `reach`, `and_or`, `sequential`, `key_door`.
    pub fn name(self) -> &'static str {
        match self {
            Family::Reach => "reach",
            Family::AndOr => "and_or",
            Family::Sequential => "sequential",
            Family::KeyDoor => "key_door",
        }
    }

    /// Numeric code 0..4.
    pub fn code(self) -> u32 {
        match self {
            Family::Reach => 0,
            Family::AndOr => 1,
            Family::Sequential => 2,
            Family::KeyDoor => 3,
        }
    }
}

/// An and/or tree over reach leaves (indices into the plan's objects).
#[derive(Clone, Debug, PartialEq)]
pub enum Node {
    /// `F[ta,tb] (maybe G[0,td]) Reach(object)`; `stay` asks for a stay.
    Leaf {
        /// Object index.
        object: usize,
        /// Whether the leaf is a stay.
        stay: bool,
    },
    /// Conjunction.
    And(Vec<Node>),
    /// Disjunction.
    Or(Vec<Node>),
}

/// The logical structure of a task, without time intervals.
#[derive(Clone, Debug, PartialEq)]
pub enum Structure {
    /// Family 0.
    Reach {
        /// Goal object index.
        goal: usize,
        /// Whether to add a stay.
        stay: bool,
    },
    /// Family 1.
    AndOr {
        /// The tree.
        root: Node,
        /// Leaves the route visits, in route order.
        witnesses: Vec<usize>,
    },
    /// Family 2: goal object indices in visiting order.
    Sequential {
        /// Goals.
        goals: Vec<usize>,
    },
    /// Family 3.
    KeyDoor {
        /// `(key, door)` object index pairs.
        pairs: Vec<(usize, usize)>,
        /// Goal object index.
        goal: usize,
    },
}

/// A sampled task before its rollout.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskPlan {
    /// Family.
    pub family: Family,
    /// Start cell.
    pub start: Cell,
    /// Objects (regions).
    pub objects: Vec<SceneObject>,
    /// Cell of each object.
    pub object_cells: Vec<Cell>,
    /// Formula structure.
    pub structure: Structure,
    /// Cells that the route must visit, in order (goal last).
    pub visits: Vec<Cell>,
    /// The full cell route from the start to the final goal.
    pub route: Vec<Cell>,
}

impl TaskPlan {
    /// The final goal cell.
    pub fn goal(&self) -> Cell {
        self.route.last().copied().unwrap_or(self.start)
    }

    /// World xy of the final goal's centre.
    pub fn objects_goal_xy(&self) -> [f64; 2] {
        let g = self.goal();
        self.object_cells
            .iter()
            .position(|&c| c == g)
            .map(|i| [self.objects[i].centre[0], self.objects[i].centre[1]])
            .unwrap_or([f64::NAN; 2])
    }

    /// A new route through the same visits with freshly drawn A* modes.
    pub fn reroute(&self, maze: &Maze, rng: &mut impl Rng) -> Option<Vec<Cell>> {
        let r = route_through(maze, self.start, &self.visits, &[], rng)?;
        (r.len().saturating_sub(1) <= MAX_ROUTE_MOVES + 2).then_some(r)
    }

    /// Samples a plan of `family`; `None` when no valid plan was found in
    /// 200 attempts (does not happen on the large maze).
    pub fn sample(maze: &Maze, family: Family, rng: &mut impl Rng) -> Option<TaskPlan> {
        (0..MAX_TRIES).find_map(|_| try_sample(maze, family, rng))
    }
}

/// Route through `visits` from `start`; `None` when a segment is unreachable.
/// `blocked_until[i]` lists cells that segment `i` (towards `visits[i]`) must avoid.
fn route_through(
    maze: &Maze,
    start: Cell,
    visits: &[Cell],
    blocked_until: &[Vec<Cell>],
    rng: &mut impl Rng,
) -> Option<Vec<Cell>> {
    let mut route = vec![start];
    let mut cur = start;
    for (i, &v) in visits.iter().enumerate() {
        let mode = SearchMode::sample(rng);
        let blocked = blocked_until.get(i).map(Vec::as_slice).unwrap_or(&[]);
        let seg = plan(maze, cur, v, blocked, &mode, rng)?;
        route.extend_from_slice(&seg[1..]);
        cur = v;
    }
    Some(route)
}

fn pick_distinct(
    cells: &[Cell],
    n: usize,
    exclude: &[Cell],
    rng: &mut impl Rng,
) -> Option<Vec<Cell>> {
    let mut pool: Vec<Cell> = cells
        .iter()
        .copied()
        .filter(|c| !exclude.contains(c))
        .collect();
    if pool.len() < n {
        return None;
    }
    pool.shuffle(rng);
    pool.truncate(n);
    Some(pool)
}

/// Cells within `moves` 4-connected moves of `from` (excluding `from`).
fn near(maze: &Maze, from: Cell, moves: u32) -> Vec<Cell> {
    let d = super::astar::distances(maze, from);
    maze.free_cells()
        .into_iter()
        .filter(|&c| matches!(d[c.0 * maze.cols() + c.1], Some(k) if k >= 1 && k <= moves))
        .collect()
}

fn make_objects(
    roles: &[ObjectRole],
    cells: &[Cell],
    maze: &Maze,
    rng: &mut impl Rng,
) -> Vec<SceneObject> {
    let mut ids: Vec<u32> = (0..MAX_OBJECTS as u32).collect();
    ids.shuffle(rng);
    roles
        .iter()
        .zip(cells)
        .zip(ids)
        .map(|((&role, &cell), id)| {
            let [x, y] = maze.cell_centre(cell);
            SceneObject {
                id,
                role,
                shape: Shape::Disc,
                centre: [x, y, 0.0],
                size: REGION_RADIUS,
            }
        })
        .collect()
}

fn try_sample(maze: &Maze, family: Family, rng: &mut impl Rng) -> Option<TaskPlan> {
    let free = maze.free_cells();
    let start = free[rng.random_range(0..free.len())];
    let budget = MAX_ROUTE_MOVES;
    let moves = |route: &[Cell]| route.len().saturating_sub(1);
    match family {
        Family::Reach => {
            let cand = near(maze, start, budget as u32);
            let goal = *cand.get(rng.random_range(0..cand.len().max(1)))?;
            let route = route_through(maze, start, &[goal], &[], rng)?;
            (moves(&route) <= budget).then(|| TaskPlan {
                family,
                start,
                objects: make_objects(&[ObjectRole::Target], &[goal], maze, rng),
                object_cells: vec![goal],
                structure: Structure::Reach {
                    goal: 0,
                    stay: rng.random_bool(0.5),
                },
                visits: vec![goal],
                route,
            })
        }
        Family::AndOr => {
            let root_and = rng.random_bool(0.5);
            let pattern = rng.random_range(0..3);
            // leaves are numbered in creation order; the tree refers to them by index
            let mut n_leaves = 0;
            let mut leaf = |rng: &mut dyn rand::RngCore| {
                n_leaves += 1;
                Node::Leaf {
                    object: n_leaves - 1,
                    stay: rng.random_bool(0.5),
                }
            };
            let children = match pattern {
                0 => vec![leaf(rng), leaf(rng)],
                1 => vec![leaf(rng), leaf(rng), leaf(rng)],
                _ => {
                    let inner = vec![leaf(rng), leaf(rng)];
                    let inner = if root_and {
                        Node::Or(inner)
                    } else {
                        Node::And(inner)
                    };
                    vec![inner, leaf(rng)]
                }
            };
            let root = if root_and {
                Node::And(children)
            } else {
                Node::Or(children)
            };
            let mut witnesses = Vec::new();
            collect_witnesses(&root, rng, &mut witnesses);
            witnesses.shuffle(rng);
            // witness cells: a chain of nearby cells; other leaves anywhere else
            let mut cells = vec![Cell::default(); n_leaves];
            let mut used = vec![start];
            let mut cur = start;
            for &w in &witnesses {
                let cand: Vec<Cell> = near(maze, cur, 2)
                    .into_iter()
                    .filter(|c| !used.contains(c))
                    .collect();
                let c = *cand.get(rng.random_range(0..cand.len().max(1)))?;
                cells[w] = c;
                used.push(c);
                cur = c;
            }
            let visits: Vec<Cell> = witnesses.iter().map(|&w| cells[w]).collect();
            let route = route_through(maze, start, &visits, &[], rng)?;
            if moves(&route) > budget {
                return None;
            }
            let others: Vec<usize> = (0..n_leaves).filter(|i| !witnesses.contains(i)).collect();
            let mut exclude = route.clone();
            exclude.extend(&used);
            let other_cells = pick_distinct(&free, others.len(), &exclude, rng)?;
            for (&o, c) in others.iter().zip(other_cells) {
                cells[o] = c;
            }
            let roles = vec![ObjectRole::Target; n_leaves];
            Some(TaskPlan {
                family,
                start,
                objects: make_objects(&roles, &cells, maze, rng),
                object_cells: cells,
                structure: Structure::AndOr { root, witnesses },
                visits,
                route,
            })
        }
        Family::Sequential => {
            let k = rng.random_range(2..=4);
            let mut cells = Vec::with_capacity(k);
            let mut cur = start;
            let mut used = vec![start];
            for _ in 0..k {
                let cand: Vec<Cell> = near(maze, cur, 2)
                    .into_iter()
                    .filter(|c| !used.contains(c))
                    .collect();
                let c = *cand.get(rng.random_range(0..cand.len().max(1)))?;
                cells.push(c);
                used.push(c);
                cur = c;
            }
            let route = route_through(maze, start, &cells, &[], rng)?;
            if moves(&route) > budget {
                return None;
            }
            Some(TaskPlan {
                family,
                start,
                objects: make_objects(&vec![ObjectRole::Target; k], &cells, maze, rng),
                object_cells: cells.clone(),
                structure: Structure::Sequential {
                    goals: (0..k).collect(),
                },
                visits: cells,
                route,
            })
        }
        Family::KeyDoor => {
            let n_on = rng.random_range(1..=2);
            let n_off = rng.random_range(0..=3);
            // keys then goal, each near the previous; doors: route cells entered after their key
            let mut keys = Vec::with_capacity(n_on);
            let mut cur = start;
            let mut used = vec![start];
            for _ in 0..n_on {
                let cand: Vec<Cell> = near(maze, cur, 2)
                    .into_iter()
                    .filter(|c| !used.contains(c))
                    .collect();
                let c = *cand.get(rng.random_range(0..cand.len().max(1)))?;
                keys.push(c);
                used.push(c);
                cur = c;
            }
            let cand: Vec<Cell> = near(maze, cur, 3)
                .into_iter()
                .filter(|c| !used.contains(c))
                .collect();
            let goal = *cand.get(rng.random_range(0..cand.len().max(1)))?;
            let mut visits = keys.clone();
            visits.push(goal);
            let route = route_through(maze, start, &visits, &[], rng)?;
            if moves(&route) > budget {
                return None;
            }
            let first = |c: Cell| route.iter().position(|&r| r == c);
            let key_pos: Vec<usize> = keys.iter().filter_map(|&k| first(k)).collect();
            // door i: a route cell first entered after key i, not a key, goal or start
            let mut doors: Vec<Cell> = Vec::new();
            for &kp in &key_pos {
                let cand: Vec<Cell> = route
                    .iter()
                    .copied()
                    .filter(|&c| {
                        first(c).is_some_and(|p| p > kp)
                            && c != goal
                            && !keys.contains(&c)
                            && c != start
                            && !doors.contains(&c)
                    })
                    .collect();
                doors.push(*cand.get(rng.random_range(0..cand.len().max(1)))?);
            }
            // off-route doors; their keys are other route cells
            let mut exclude = route.clone();
            exclude.extend(&doors);
            let off_doors = pick_distinct(&free, n_off, &exclude, rng).unwrap_or_default();
            let mut key_pool: Vec<Cell> = route
                .iter()
                .copied()
                .filter(|c| !keys.contains(c) && !doors.contains(c) && *c != goal)
                .collect();
            key_pool.sort();
            key_pool.dedup();
            key_pool.shuffle(rng);
            let n_off = n_off.min(off_doors.len()).min(key_pool.len());
            let mut roles = Vec::new();
            let mut cells = Vec::new();
            let mut pairs = Vec::new();
            for i in 0..n_on {
                pairs.push((cells.len(), cells.len() + 1));
                roles.extend([ObjectRole::Key, ObjectRole::Door]);
                cells.extend([keys[i], doors[i]]);
            }
            for i in 0..n_off {
                pairs.push((cells.len(), cells.len() + 1));
                roles.extend([ObjectRole::Key, ObjectRole::Door]);
                cells.extend([key_pool[i], off_doors[i]]);
            }
            let goal_idx = cells.len();
            roles.push(ObjectRole::Target);
            cells.push(goal);
            Some(TaskPlan {
                family,
                start,
                objects: make_objects(&roles, &cells, maze, rng),
                object_cells: cells,
                structure: Structure::KeyDoor {
                    pairs,
                    goal: goal_idx,
                },
                visits,
                route,
            })
        }
    }
}

fn collect_witnesses(node: &Node, rng: &mut impl Rng, out: &mut Vec<usize>) {
    match node {
        Node::Leaf { object, .. } => out.push(*object),
        Node::And(children) => {
            for c in children {
                collect_witnesses(c, rng, out);
            }
        }
        Node::Or(children) => {
            let i = rng.random_range(0..children.len());
            collect_witnesses(&children[i], rng, out);
        }
    }
}
