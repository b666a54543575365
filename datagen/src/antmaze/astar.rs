//! [`SearchMode`] and [`plan`]: 4-connected grid A* with the reference "modes"
//! that give diverse paths between the same cells.
//!
//! A mode changes the search, not the cost model: every move costs 1, and the
//! heuristic is the Manhattan distance plus an optional per-cell noise term in
//! `[0, heuristic_noise)` (inadmissible, so noisy modes may return longer
//! paths). Ties on `f` are broken by `g` (deeper first) and then by insertion
//! order, so the expansion order of the four moves ([`SearchMode::order`])
//! decides between equally good paths.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rand::Rng;

use super::maze::{Cell, Maze};

/// One of the four grid moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Move {
    /// row - 1 (+y in the world).
    Up,
    /// row + 1 (-y).
    Down,
    /// col - 1 (-x).
    Left,
    /// col + 1 (+x).
    Right,
}

impl Move {
    /// All four moves in the default order.
    pub const ALL: [Move; 4] = [Move::Up, Move::Down, Move::Left, Move::Right];

    /// The cell reached from `(r, c)` by this move, if it stays in non-negative indices.
    pub fn apply(self, (r, c): Cell) -> Option<Cell> {
        match self {
            Move::Up => r.checked_sub(1).map(|r| (r, c)),
            Move::Down => Some((r + 1, c)),
            Move::Left => c.checked_sub(1).map(|c| (r, c)),
            Move::Right => Some((r, c + 1)),
        }
    }

    /// The move from `a` to the 4-neighbour `b`, if they are neighbours.
    pub fn between(a: Cell, b: Cell) -> Option<Move> {
        Move::ALL.into_iter().find(|m| m.apply(a) == Some(b))
    }
}

/// How one A* search is varied.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchMode {
    /// A move the path may not start with (default: none). Falls back to an
    /// unconstrained search when it makes the goal unreachable.
    pub banned_first: Option<Move>,
    /// Expansion order of the four moves (default: up, down, left, right).
    pub order: [Move; 4],
    /// Upper bound of the per-cell heuristic noise (default: 0.0).
    pub heuristic_noise: f64,
}

impl Default for SearchMode {
    fn default() -> Self {
        SearchMode {
            banned_first: None,
            order: Move::ALL,
            heuristic_noise: 0.0,
        }
    }
}

impl SearchMode {
    /// A random mode: banned first move with p = 0.3, a random move order,
    /// heuristic noise 0 or U(0, 3) with p = 0.5 each.
    pub fn sample(rng: &mut impl Rng) -> Self {
        let mut order = Move::ALL;
        for i in (1..4).rev() {
            let j = rng.random_range(0..=i);
            order.swap(i, j);
        }
        let banned_first = if rng.random_bool(0.3) {
            Some(Move::ALL[rng.random_range(0..4)])
        } else {
            None
        };
        let heuristic_noise = if rng.random_bool(0.5) {
            rng.random_range(0.0..3.0)
        } else {
            0.0
        };
        SearchMode {
            banned_first,
            order,
            heuristic_noise,
        }
    }
}

#[derive(PartialEq)]
struct Open {
    f: f64,
    g: u32,
    seq: u32,
    cell: Cell,
}
impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, o: &Self) -> Ordering {
        // BinaryHeap is a max-heap: smallest f first, then largest g, then earliest seq.
        o.f.total_cmp(&self.f)
            .then(self.g.cmp(&o.g))
            .then(o.seq.cmp(&self.seq))
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Shortest 4-connected path from `start` to `goal` under `mode`, both ends
/// included, avoiding walls and the cells in `blocked`.
///
/// `rng` draws the heuristic noise (nothing is drawn when the noise is 0).
/// Returns `None` when `goal` is unreachable (or an end is not free).
pub fn plan(
    maze: &Maze,
    start: Cell,
    goal: Cell,
    blocked: &[Cell],
    mode: &SearchMode,
    rng: &mut impl Rng,
) -> Option<Vec<Cell>> {
    let free = |c: Cell| maze.is_free(c) && !blocked.contains(&c);
    if !free(start) || !free(goal) {
        return None;
    }
    let n = maze.rows() * maze.cols();
    let idx = |(r, c): Cell| r * maze.cols() + c;
    let noise: Vec<f64> = if mode.heuristic_noise > 0.0 {
        (0..n)
            .map(|_| rng.random_range(0.0..mode.heuristic_noise))
            .collect()
    } else {
        vec![0.0; n]
    };
    let h = |c: Cell| (c.0.abs_diff(goal.0) + c.1.abs_diff(goal.1)) as f64 + noise[idx(c)];
    let search = |banned: Option<Move>| -> Option<Vec<Cell>> {
        let mut g_best = vec![u32::MAX; n];
        let mut parent: Vec<Option<Cell>> = vec![None; n];
        let mut closed = vec![false; n];
        let mut heap = BinaryHeap::new();
        let mut seq = 0u32;
        g_best[idx(start)] = 0;
        heap.push(Open {
            f: h(start),
            g: 0,
            seq,
            cell: start,
        });
        while let Some(Open { g, cell, .. }) = heap.pop() {
            if closed[idx(cell)] {
                continue;
            }
            closed[idx(cell)] = true;
            if cell == goal {
                let mut path = vec![goal];
                let mut cur = goal;
                while let Some(p) = parent[idx(cur)] {
                    path.push(p);
                    cur = p;
                }
                path.reverse();
                return Some(path);
            }
            for m in mode.order {
                if cell == start && Some(m) == banned {
                    continue;
                }
                let Some(next) = m.apply(cell) else { continue };
                if !free(next) || closed[idx(next)] {
                    continue;
                }
                let ng = g + 1;
                if ng < g_best[idx(next)] {
                    g_best[idx(next)] = ng;
                    parent[idx(next)] = Some(cell);
                    seq += 1;
                    heap.push(Open {
                        f: ng as f64 + h(next),
                        g: ng,
                        seq,
                        cell: next,
                    });
                }
            }
        }
        None
    };
    search(mode.banned_first).or_else(|| {
        if mode.banned_first.is_some() {
            search(None)
        } else {
            None
        }
    })
}

/// A route of exactly `moves` cell moves between two random free cells (the
/// shortest-path distance; A* with the default mode gives the cells): a
/// start drawn until some cell lies that far from it, then a goal among those
/// cells. `None` after `tries` starts without one. For the speed
/// measurements of `examples/antmaze_walk.rs` and the routes of
/// `examples/antmaze_tune_gait.rs`.
pub fn random_route<R: Rng>(
    maze: &Maze,
    moves: u32,
    tries: usize,
    rng: &mut R,
) -> Option<Vec<Cell>> {
    let free = maze.free_cells();
    for _ in 0..tries {
        let a = free[rng.random_range(0..free.len())];
        let d = maze.distances(a);
        let far: Vec<Cell> = free
            .iter()
            .copied()
            .filter(|c| d[c.0 * maze.cols() + c.1] == Some(moves))
            .collect();
        if far.is_empty() {
            continue;
        }
        let b = far[rng.random_range(0..far.len())];
        if let Some(route) = plan(maze, a, b, &[], &SearchMode::default(), rng) {
            return Some(route);
        }
    }
    None
}
