//! [`TaskPlan`]: sampling of the four AntMaze task families and their routes.
//!
//! A plan fixes everything that comes before the rollout: the start cell, the
//! objects (regions of radius 1 m at free-cell centres, [`REGION_RADIUS`]),
//! the logical structure of the formula ([`Structure`]) and the cell route the
//! ant follows (A* segments under random [`SearchMode`]s through the cells it
//! must visit). The time intervals are *not* part of a plan: they are
//! calibrated from the executed rollout ([`super::calibrate`]).
//!
//! Families and route limits (docs/reference.md section 4, route lengths in cell
//! moves: a route of `n` cells, start included, has `n - 1` moves; choices
//! where the reference is silent are documented here):
//! - 0 reach: `F[ta,tb] Reach(g)`, with p = 0.5 a stay `F[ta,tb] G[0,td]
//!   Reach(g)`; the route has fewer than 13 cells (at most
//!   [`REACH_MAX_MOVES`] = 11 moves).
//! - 1 and/or: the Panda family-1 patterns: root `&` or `|` (p = 0.5); child
//!   patterns at depth 0 `r,r` / `r,r,r` / `_,r` / `_,_`, at depth 1 under `&`
//!   `r,r`, under `|` `r,r` / `_,r` / `_,_`, at depth 2 `r,r` (`_` a child of
//!   the opposite type, `r` a leaf `F[ta,tb]` (stay with p = 0.5) `Reach`),
//!   so trees are up to 3 levels of operators deep (depth 0..2) with up to 8
//!   leaves. The ant visits a witness set (every child of an `&`, one random
//!   child of an `|`), in the drawn order; the route has at most 15 cells
//!   ([`AND_OR_MAX_MOVES`] = 14 moves). Leaves outside the witness set lie on
//!   distinct free cells off the route.
//! - 2 sequential: 2-4 goals, `F[a1,b1](X1 & F[a2,b2](X2 & ... F[ak,bk] Xk))`,
//!   visited in order `X1, ..., Xk`; the route has at most 12 cells
//!   ([`SEQUENTIAL_MAX_MOVES`] = 11 moves).
//! - 3 key-door: the goal is the end of a random walk of 4-10 steps
//!   ([`KEY_DOOR_WALK`]) from the start (each step to a uniformly drawn free
//!   neighbour; a walk that ends at the start is drawn again); 1-2 keys are
//!   visited on the way (`& of (!Reach(door_i) U[0,511] Reach(key_i))`, door
//!   `i` a route cell first entered after key `i`) plus 0-3 doors off the
//!   route (never entered; their keys lie on the route), plus `F[ta,tb]
//!   Reach(goal)`. The reference puts no limit on the planned path; here the
//!   keys are drawn so that the route through them is at most
//!   [`KEY_DOOR_DETOUR`] = 4 moves longer than the shortest path to the goal
//!   and at most [`KEY_DOOR_MAX_MOVES`] = 14 moves, the longest of any
//!   family (keys in dead ends make the ant turn back, which costs it about
//!   as much time as two moves).
//!
//! Visit cells are drawn one after the other, each uniformly among the free
//! cells whose (breadth-first) distance fits the moves left of the family's
//! limit, keeping one move for every visit still to come; a route that the
//! A* modes make longer than the limit is drawn again.

use rand::Rng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use vtla::scene::{MAX_OBJECTS, ObjectRole, SceneObject, Shape};

use super::astar::{SearchMode, plan};
use super::maze::{Cell, Maze};

/// Radius of every AntMaze region (m).
pub const REGION_RADIUS: f64 = vtla::eval::ANTMAZE_REGION_RADIUS;

/// Longest family-0 route (cell moves): fewer than 13 cells.
pub const REACH_MAX_MOVES: usize = 11;
/// Longest family-1 route (cell moves): at most 15 cells.
pub const AND_OR_MAX_MOVES: usize = 14;
/// Longest family-2 route (cell moves): at most 12 cells.
pub const SEQUENTIAL_MAX_MOVES: usize = 11;
/// Longest family-3 route (cell moves; the reference has no limit).
pub const KEY_DOOR_MAX_MOVES: usize = 14;
/// Largest detour (cell moves) of a family-3 route through its keys over the
/// shortest path from the start to the goal.
pub const KEY_DOOR_DETOUR: usize = 4;
const KEY_DETOUR: usize = KEY_DOOR_DETOUR;

/// Steps of the family-3 random walk whose end is the goal.
pub const KEY_DOOR_WALK: std::ops::RangeInclusive<usize> = 4..=10;

/// Sampling attempts before a plan is given up.
const MAX_TRIES: usize = 500;

/// Fresh A* mode draws tried for a route that differs from the earlier ones.
const REROUTE_TRIES: usize = 12;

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
    pub fn code(self) -> u8 {
        match self {
            Family::Reach => 0,
            Family::AndOr => 1,
            Family::Sequential => 2,
            Family::KeyDoor => 3,
        }
    }

    /// The longest route (cell moves) a plan of this family may have.
    pub fn max_route_moves(self) -> usize {
        match self {
            Family::Reach => REACH_MAX_MOVES,
            Family::AndOr => AND_OR_MAX_MOVES,
            Family::Sequential => SEQUENTIAL_MAX_MOVES,
            Family::KeyDoor => KEY_DOOR_MAX_MOVES,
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

impl Node {
    /// Operator depth of the tree: 0 for a single operator over leaves, 2
    /// for the deepest Panda pattern; `None` for a leaf.
    pub fn depth(&self) -> Option<usize> {
        match self {
            Node::Leaf { .. } => None,
            Node::And(c) | Node::Or(c) => Some(
                c.iter()
                    .filter_map(|n| n.depth())
                    .max()
                    .map_or(0, |d| d + 1),
            ),
        }
    }

    /// Number of leaves.
    pub fn leaves(&self) -> usize {
        match self {
            Node::Leaf { .. } => 1,
            Node::And(c) | Node::Or(c) => c.iter().map(Node::leaves).sum(),
        }
    }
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
    /// Cells each route segment (towards `visits[i]`) must avoid: the doors
    /// whose keys are not visited yet (family 3; empty otherwise).
    pub blocked: Vec<Vec<Cell>>,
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

    /// A new route through the same visits with freshly drawn A* modes,
    /// within the family's limit and avoiding [`TaskPlan::blocked`]: the
    /// first of up to 12 draws that differs from every route in `taken`,
    /// else the last one drawn within the limit (the modes gave no other).
    pub fn reroute(
        &self,
        maze: &Maze,
        taken: &[Vec<Cell>],
        rng: &mut impl Rng,
    ) -> Option<Vec<Cell>> {
        let limit = self.family.max_route_moves();
        let mut fallback = None;
        for _ in 0..REROUTE_TRIES {
            let Some(r) = route_through(maze, self.start, &self.visits, &self.blocked, rng) else {
                continue;
            };
            if r.len().saturating_sub(1) > limit {
                continue;
            }
            if !taken.contains(&r) {
                return Some(r);
            }
            fallback = Some(r);
        }
        fallback
    }

    /// Samples a plan of `family`; `None` when no valid plan was found in
    /// 500 attempts (does not happen on the large maze).
    pub fn sample(maze: &Maze, family: Family, rng: &mut impl Rng) -> Option<TaskPlan> {
        let dist = Distances::new(maze);
        (0..MAX_TRIES).find_map(|_| try_sample(maze, &dist, family, rng))
    }
}

/// All-pairs breadth-first distances (moves) between the cells of a maze.
struct Distances {
    cols: usize,
    cells: usize,
    d: Vec<Option<u32>>,
}

impl Distances {
    fn new(maze: &Maze) -> Self {
        let cells = maze.rows() * maze.cols();
        let mut d = vec![None; cells * cells];
        for c in maze.free_cells() {
            let i = c.0 * maze.cols() + c.1;
            d[i * cells..(i + 1) * cells].copy_from_slice(&maze.distances(c));
        }
        Distances {
            cols: maze.cols(),
            cells,
            d,
        }
    }

    fn get(&self, a: Cell, b: Cell) -> Option<usize> {
        let (i, j) = (a.0 * self.cols + a.1, b.0 * self.cols + b.1);
        self.d[i * self.cells + j].map(|k| k as usize)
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

/// `n` visit cells drawn one after the other from `start`, each uniformly
/// among the unused free cells within the moves left of `budget` (one move
/// kept for every later visit) whose distance on to `end` (when given, the
/// fixed last visit) still fits.
fn chain(
    free: &[Cell],
    dist: &Distances,
    start: Cell,
    n: usize,
    budget: usize,
    end: Option<Cell>,
    rng: &mut impl Rng,
) -> Option<Vec<Cell>> {
    let mut out = Vec::with_capacity(n);
    let mut used = vec![start];
    used.extend(end);
    let (mut cur, mut left) = (start, budget);
    for j in 0..n {
        let later = n - j - 1;
        let cand: Vec<(Cell, usize)> = free
            .iter()
            .filter(|c| !used.contains(c))
            .filter_map(|&c| {
                let k = dist.get(cur, c)?;
                let rest = match end {
                    Some(e) => dist.get(c, e)?,
                    None => 0,
                };
                (k >= 1 && k + rest + later <= left).then_some((c, k))
            })
            .collect();
        let &(c, k) = cand.get(rng.random_range(0..cand.len().max(1)))?;
        out.push(c);
        used.push(c);
        cur = c;
        left -= k;
    }
    Some(out)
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

/// The Panda family-1 pattern tree (see the module docs); leaves are
/// numbered in creation order from `*next`.
fn and_or_tree(rng: &mut impl Rng, depth: u32, is_and: bool, next: &mut usize) -> Node {
    let patterns: &[&str] = match (depth, is_and) {
        (0, _) => &["reach,reach", "reach,reach,reach", "_,reach", "_,_"],
        (1, true) => &["reach,reach"],
        (1, false) => &["reach,reach", "_,reach", "_,_"],
        _ => &["reach,reach"],
    };
    let pattern = patterns[rng.random_range(0..patterns.len())];
    let children = pattern
        .split(',')
        .map(|item| {
            if item == "_" {
                and_or_tree(rng, depth + 1, !is_and, next)
            } else {
                *next += 1;
                Node::Leaf {
                    object: *next - 1,
                    stay: rng.random_bool(0.5),
                }
            }
        })
        .collect();
    if is_and {
        Node::And(children)
    } else {
        Node::Or(children)
    }
}

/// The end of a random walk of `steps` steps from `start`, each to a
/// uniformly drawn free neighbour.
fn random_walk(maze: &Maze, start: Cell, steps: usize, rng: &mut impl Rng) -> Cell {
    let mut cur = start;
    for _ in 0..steps {
        let nb: Vec<Cell> = maze.neighbours(cur).collect();
        if nb.is_empty() {
            break;
        }
        cur = nb[rng.random_range(0..nb.len())];
    }
    cur
}

fn try_sample(
    maze: &Maze,
    dist: &Distances,
    family: Family,
    rng: &mut impl Rng,
) -> Option<TaskPlan> {
    let free = maze.free_cells();
    let start = free[rng.random_range(0..free.len())];
    let budget = family.max_route_moves();
    let moves = |route: &[Cell]| route.len().saturating_sub(1);
    match family {
        Family::Reach => {
            let goal = chain(&free, dist, start, 1, budget, None, rng)?[0];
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
                blocked: Vec::new(),
            })
        }
        Family::AndOr => {
            let mut n_leaves = 0;
            let root_and = rng.random_bool(0.5);
            let root = and_or_tree(rng, 0, root_and, &mut n_leaves);
            let mut witnesses = Vec::new();
            collect_witnesses(&root, rng, &mut witnesses);
            witnesses.shuffle(rng);
            let visits = chain(&free, dist, start, witnesses.len(), budget, None, rng)?;
            let mut cells = vec![Cell::default(); n_leaves];
            for (&w, &c) in witnesses.iter().zip(&visits) {
                cells[w] = c;
            }
            let route = route_through(maze, start, &visits, &[], rng)?;
            if moves(&route) > budget {
                return None;
            }
            let others: Vec<usize> = (0..n_leaves).filter(|i| !witnesses.contains(i)).collect();
            let mut exclude = route.clone();
            exclude.extend(&visits);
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
                blocked: Vec::new(),
            })
        }
        Family::Sequential => {
            let k = rng.random_range(2..=4);
            let cells = chain(&free, dist, start, k, budget, None, rng)?;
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
                blocked: Vec::new(),
            })
        }
        Family::KeyDoor => {
            let steps = rng.random_range(KEY_DOOR_WALK);
            let goal = random_walk(maze, start, steps, rng);
            if goal == start {
                return None;
            }
            let n_on = rng.random_range(1..=2);
            let n_off = rng.random_range(0..=3);
            // keys on the way from the start to the goal: a detour of at most
            // KEY_DETOUR moves over the shortest path, within the budget
            let direct = dist.get(start, goal)?;
            let keys = chain(
                &free,
                dist,
                start,
                n_on,
                budget.min(direct + KEY_DETOUR),
                Some(goal),
                rng,
            )?;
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
            // segment i (towards visits[i]) avoids the off-route doors and
            // the doors of keys i.. (not yet visited)
            let blocked = (0..visits.len())
                .map(|i| {
                    let mut b: Vec<Cell> = off_doors[..n_off].to_vec();
                    b.extend(doors.iter().skip(i));
                    b
                })
                .collect();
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
                blocked,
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
