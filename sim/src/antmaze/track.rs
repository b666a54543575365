//! [`track_path`]: a candidate's xy path executed closed loop by the rapier
//! ant with a *time-indexed* tracker, and [`wall_crossing`], whether a path
//! passes through a wall cell. Evaluation's executed verdict.
//!
//! The path is the model's 512 xy samples, sample `t` the torso position
//! the plan wants at control step `t` (the episode's `xy` alignment). It is
//! anchored at the real start: sample 0 is replaced by the start state's
//! torso xy (the generated `xy_0` is the model's guess of it).
//!
//! **Where the ant goes**: the plan's route through the maze, [`CellRoute`]:
//! the cells the path enters in order, joined by shortest 4-connected routes
//! where it jumps a corner or a wall. The datagen follower ([`Follower`],
//! with the dataset's [`FollowerParams`]: braking before turns, corner
//! cutting, a stop at the last point) drives the ant through their centres
//! and stops at the path's end point, exactly as datagen's demonstrations
//! follow their planned cells (without the jitter). Steering at the path's
//! own samples instead makes an ant that lags cut the corners the plan goes
//! round and meet the walls.
//!
//! **When**: the plan's timing. At control step `t` the ant's progress
//! along the route (the arc length of the waypoints up to the one it heads
//! for, less its distance to it) is compared with that of the plan's sample
//! `k = min(t + lead, n - 1)` ([`TrackParams::lead`]); an ant ahead of it
//! slows down, linearly to a stand at [`TrackParams::slow_down`] ahead, until
//! the plan moves on. A plan that waits in a region makes the ant wait there;
//! a plan faster than the ant can walk leaves it behind.
//!
//! Calibration, measured (`antmaze_track`, seed 21, records 0..128, one
//! demonstration each): the stored demonstrations' own paths executed this
//! way pass 99 of 121 (82 %; 48 of the 59 of records 0..64, 11 of the 13 of
//! records 0..16), short of the 95 % goal. Of the 11 failures of records
//! 0..64, 5 miss by less than 0.4 (executed robustness, metres; the
//! demonstrations' own margins are 0.1 to 1), with no wall contact: the
//! tracker's waypoints are the cell centres without the demonstration's
//! jitter. The other 6 miss by 4 to 136, 5 of them after wall contacts (an
//! ant slowed against a wall after a corner). Executed
//! success is therefore a lower bound. (Before, steering at the path sample
//! `lead` steps ahead: 8 of 13.)
//!
//! [`Tracked`] carries the executed [`Execution`] (512 actions, 513
//! observations, the torso path of observations `0..512`, the first fall)
//! and the control steps with a wall contact ([`super::Ant::touched_wall`]),
//! from the generator's own loop ([`Rollout::run_with`]). The simulation is
//! a fresh single-threaded rapier world, so executing a path twice gives
//! identical output.

use super::ant::OBS_DIM;
use super::error::Result;
use super::execute::{Execution, standing_ant};
use super::follower::{Follower, FollowerParams};
use super::gait::GaitParams;
use super::maze::{CELL_SIZE, Cell, Maze};
use super::rollout::{HORIZON, Rollout};

/// The time-indexed tracker's settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackParams {
    /// How many control steps ahead of the current one the plan's point
    /// the ant is timed against lies (default: 20, 1 s).
    pub lead: usize,
    /// How far (m, along the route) ahead of that point the ant may get
    /// before it stands; its speed falls linearly from the follower's to 0
    /// over this distance (0: stand as soon as it is ahead) (default: 4.0,
    /// one cell).
    pub slow_down: f64,
}

impl Default for TrackParams {
    fn default() -> Self {
        TrackParams {
            lead: 20,
            slow_down: 4.0,
        }
    }
}

/// A path executed by [`track_path`].
#[derive(Clone, Debug, PartialEq)]
pub struct Tracked {
    /// The executed rollout: [`HORIZON`] actions, torso path `xy`, falls.
    pub execution: Execution,
    /// Control steps in which a part of the ant touched a wall.
    pub wall_contact_steps: usize,
}

/// Executes the xy `path` (anchored at `start`'s torso xy, module docs) for
/// [`HORIZON`] control steps from the standing ant `start` (an episode's
/// observation 0; refused unless it is a standing ant, as
/// [`super::execute_actions`] does) with the follower `follower` and the
/// gait `gait` (the dataset's settings). An empty path holds the start.
pub fn track_path(
    maze: &Maze,
    start: &[f64; OBS_DIM],
    path: &[[f64; 2]],
    params: &TrackParams,
    follower: &FollowerParams,
    gait: &GaitParams,
) -> Result<Tracked> {
    standing_ant(maze, start)?;
    let mut anchored: Vec<[f64; 2]> = path.to_vec();
    match anchored.first_mut() {
        Some(p0) => *p0 = [start[0], start[1]],
        None => anchored.push([start[0], start[1]]),
    }
    let last = anchored.len() - 1;
    let route = CellRoute::of(maze, &anchored);
    let mut follower = Follower::new(follower.clone(), route.waypoints.clone());
    let arc = route.arc_lengths(anchored[0]);
    let progress = |j: usize, p: [f64; 2]| {
        let j = j.min(arc.len().saturating_sub(1));
        let w = route.waypoints[j];
        arc[j] - (p[0] - w[0]).hypot(p[1] - w[1])
    };
    let steer = |t: usize, obs: &[f64; OBS_DIM]| {
        let xy = [obs[0], obs[1]];
        let (heading, speed) = follower.command(xy, [obs[15], obs[16]]);
        let k = (t + params.lead).min(last);
        let plan = progress(route.reached_by(k), anchored[k]);
        // Ahead of the plan by `ahead` metres: slow down, to a stand at
        // `slow_down` ahead, until the plan moves on.
        let ahead = progress(follower.current(), xy) - plan;
        let scale = if params.slow_down > 0.0 {
            (1.0 - ahead / params.slow_down).clamp(0.0, 1.0)
        } else if ahead > 0.0 {
            0.0
        } else {
            1.0
        };
        (heading, speed * scale)
    };
    let r = Rollout::run_with(
        maze,
        [start[0], start[1]],
        anchored[last],
        steer,
        gait,
        HORIZON,
        false,
    );
    Ok(Tracked {
        execution: Execution::new(r.observations, r.actions),
        wall_contact_steps: r.wall_contact_steps,
    })
}

/// How far (m) inside a cell, past its border, the path must go before it
/// counts as having entered the cell: the torso sways a few centimetres a
/// stride, and a path along a border must not read as a zigzag of cells.
pub const ENTRY_DEPTH: f64 = 0.25;

/// The cells a path goes through, as the follower's waypoints: the centres
/// of the cells after the first, the path's own end point for the last, each
/// with the first path sample inside its cell.
#[derive(Clone, Debug, PartialEq)]
pub struct CellRoute {
    /// Waypoints: route cells `1..` (their centres; the last one is the
    /// path's end point when the path ends in that cell).
    pub waypoints: Vec<[f64; 2]>,
    /// The first path sample in each waypoint's cell (non-decreasing).
    pub enters: Vec<usize>,
}

impl CellRoute {
    /// The route of `path` through `maze`: the free cells its samples enter
    /// (at least [`ENTRY_DEPTH`] past the border), in order, consecutive
    /// repeats merged, with the cells of a shortest 4-connected route
    /// inserted between two that do not share a side (a path that crosses
    /// a wall or cuts a corner diagonally is routed round it). Samples
    /// outside the map or in wall cells are skipped. The first cell is
    /// `path[0]`'s; a path that never leaves it gives the path's end as the
    /// only waypoint (none for an empty path).
    pub fn of(maze: &Maze, path: &[[f64; 2]]) -> CellRoute {
        let free_cell = |p: [f64; 2]| maze.world_to_cell(p).filter(|&c| maze.is_free(c));
        let mut cells: Vec<(Cell, usize)> = Vec::new();
        if let Some(mut current) = path.first().and_then(|&p| free_cell(p)) {
            let inner = 0.5 * CELL_SIZE - ENTRY_DEPTH;
            for (i, &p) in path.iter().enumerate() {
                let Some(cell) = free_cell(p).filter(|&c| c != current) else {
                    continue;
                };
                let centre = maze.cell_centre(cell);
                if (p[0] - centre[0]).abs().max((p[1] - centre[1]).abs()) > inner {
                    continue; // on the border: not entered yet
                }
                if !maze.neighbours(current).any(|n| n == cell) {
                    // Not side by side: the cells of a shortest route between.
                    let between = maze.shortest_route(current, cell).unwrap_or_default();
                    let inserted = between.len().saturating_sub(2);
                    cells.extend(between.iter().skip(1).take(inserted).map(|&c| (c, i)));
                }
                cells.push((cell, i));
                current = cell;
            }
        }
        let mut route = CellRoute {
            waypoints: cells.iter().map(|&(c, _)| maze.cell_centre(c)).collect(),
            enters: cells.iter().map(|&(_, i)| i).collect(),
        };
        let Some(&end) = path.last() else {
            return route;
        };
        match (cells.last(), route.waypoints.last_mut()) {
            (Some(&(cell, _)), Some(w)) if free_cell(end) == Some(cell) => *w = end,
            (None, _) => {
                route.waypoints.push(end);
                route.enters.push(0);
            }
            _ => {}
        }
        route
    }

    /// The length along the waypoints from `start` to each waypoint (m).
    pub fn arc_lengths(&self, start: [f64; 2]) -> Vec<f64> {
        let mut from = start;
        let mut s = 0.0;
        self.waypoints
            .iter()
            .map(|&w| {
                s += (w[0] - from[0]).hypot(w[1] - from[1]);
                from = w;
                s
            })
            .collect()
    }

    /// How many waypoints' cells the path has entered by sample `k`: the
    /// path is then in route cell `reached_by(k)` (0: still in its first
    /// cell), the cell of waypoint `reached_by(k) - 1`.
    pub fn reached_by(&self, k: usize) -> usize {
        self.enters.partition_point(|&e| e <= k)
    }
}

/// The first segment `path[i] -> path[i + 1]` that touches a wall cell of
/// `maze` (its closed 4 m square) or leaves the map, as `i`; a single
/// point in a wall cell reads as segment 0. `None`: the path stays in free
/// cells. A segment is tested against each wall square by clipping it to
/// the square's x and y slabs (Liang-Barsky).
pub fn wall_crossing(maze: &Maze, path: &[[f64; 2]]) -> Option<usize> {
    let half = 0.5 * CELL_SIZE;
    let walls: Vec<[f64; 2]> = maze
        .wall_cells()
        .into_iter()
        .map(|c| maze.cell_centre(c))
        .collect();
    let outside = |p: [f64; 2]| maze.world_to_cell(p).is_none() || p.iter().any(|v| !v.is_finite());
    let hits = |a: [f64; 2], b: [f64; 2]| {
        outside(a)
            || outside(b)
            || walls.iter().any(|c| {
                segment_meets_box(a, b, [c[0] - half, c[1] - half], [c[0] + half, c[1] + half])
            })
    };
    match path {
        [] => None,
        [p] => hits(*p, *p).then_some(0),
        _ => path.windows(2).position(|w| hits(w[0], w[1])),
    }
}

/// Whether the segment `a -> b` meets the closed box `[lo, hi]`.
fn segment_meets_box(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> bool {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let d = b[k] - a[k];
        if d == 0.0 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return false;
            }
        } else {
            let (mut ta, mut tb) = ((lo[k] - a[k]) / d, (hi[k] - a[k]) / d);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-made paths in the large maze (`assets/antmaze/large.txt`: row 0
    /// is wall, row 1 reads `100001000001`; cell `(row, col)` is the square
    /// of side 4 round `(4(col + 0.5) - 24, 18 - 4(row + 0.5))`, so row 0
    /// spans y in [14, 18] and column 5 x in [-4, 0]).
    #[test]
    fn wall_crossing_on_hand_made_paths() {
        let maze = Maze::large();
        let (c11, c14, c17) = ([-18.0, 12.0], [-6.0, 12.0], [6.0, 12.0]);
        // Along row 1 through the free cells (1, 1)..(1, 4).
        assert_eq!(wall_crossing(&maze, &[c11, [-12.0, 12.5], c14]), None);
        // (1, 4) -> (1, 7) passes the wall cell (1, 5).
        assert_eq!(wall_crossing(&maze, &[c11, c14, c17]), Some(1));
        // Straight up from (1, 1) into row 0; touching its edge y = 14
        // counts (closed squares), 1 cm short of it does not.
        assert_eq!(
            wall_crossing(&maze, &[c11, c14, c11, [-18.0, 15.0]]),
            Some(2)
        );
        assert_eq!(wall_crossing(&maze, &[c11, [-18.0, 14.0]]), Some(0));
        assert_eq!(wall_crossing(&maze, &[c11, [-18.0, 13.99]]), None);
        // Left of the map (x < -24), a single free point, an empty path, NaN.
        assert_eq!(wall_crossing(&maze, &[[-30.0, 12.0]]), Some(0));
        assert_eq!(wall_crossing(&maze, &[c11]), None);
        assert_eq!(wall_crossing(&maze, &[]), None);
        assert_eq!(wall_crossing(&maze, &[c11, [f64::NAN, 0.0]]), Some(0));
    }

    /// Hand-made routes in the large maze (cell `(r, c)` centred at
    /// `(4 c - 22, 16 - 4 r)`; rows 1..3 read `100001000001`,
    /// `101101010101`, `100000010001`).
    #[test]
    fn cell_routes_of_hand_made_paths() {
        let maze = Maze::large();
        // Along row 1 from (1, 1) to (1, 4) a metre a sample, then down to
        // (3, 4), ending off-centre. A cell counts once the path is 0.25 m
        // past its border: x >= -15.75 for (1, 2) (sample 3), -11.75 for
        // (1, 3) (7), -7.75 for (1, 4) (11); y <= 9.75 for (2, 4) (15) and
        // 5.75 for (3, 4) (19).
        let mut path: Vec<[f64; 2]> = (0..=12).map(|i| [-18.0 + i as f64, 12.0]).collect();
        path.extend((1..=8).map(|i| [-6.0, 12.0 - i as f64]));
        path.push([-5.5, 4.2]);
        let r = CellRoute::of(&maze, &path);
        assert_eq!(
            r.waypoints,
            vec![
                [-14.0, 12.0],
                [-10.0, 12.0],
                [-6.0, 12.0],
                [-6.0, 8.0],
                [-5.5, 4.2]
            ]
        );
        assert_eq!(r.enters, vec![3, 7, 11, 15, 19]);
        assert_eq!(
            [0, 2, 3, 14, 15, 500].map(|k| r.reached_by(k)),
            [0, 0, 1, 3, 4, 5]
        );
        let arc = r.arc_lengths([-18.0, 12.0]);
        let want = [4.0, 8.0, 12.0, 16.0, 16.0 + 3.8f64.hypot(0.5)];
        assert!(
            arc.iter().zip(want).all(|(a, w)| (a - w).abs() < 1e-12),
            "{arc:?}"
        );

        // Straight through the wall cell (1, 5) from (1, 4) to (1, 6): the
        // wall samples are skipped and the only way round, down column 4,
        // along row 3 and up column 6, is inserted, entered with (1, 6).
        let through: Vec<[f64; 2]> = (0..=8).map(|i| [-6.0 + i as f64, 12.0]).collect();
        let r = CellRoute::of(&maze, &through);
        let centres: Vec<[f64; 2]> = [(2, 4), (3, 4), (3, 5), (3, 6)]
            .iter()
            .map(|&c| maze.cell_centre(c))
            .collect();
        assert_eq!(r.waypoints[..4], centres[..]);
        assert_eq!(r.waypoints[4], maze.cell_centre((2, 6)));
        assert_eq!(r.waypoints[5], [2.0, 12.0]); // the end, the centre of (1, 6)
        assert_eq!(r.enters, vec![7; 6]); // x = 1, 1 m inside (1, 6) (x = 0 is on its border)

        // Wobbling across the border y = 10 of (1, 1) and (2, 1) is not a
        // zigzag of cells; (2, 1) counts at y = 9.0, (3, 1) at 5.5.
        let wobble = [
            [-18.0, 12.0],
            [-18.0, 10.1],
            [-18.0, 9.9],
            [-18.0, 10.1],
            [-18.0, 9.9],
            [-18.0, 9.0],
            [-18.0, 6.0],
            [-18.0, 5.5],
            [-18.0, 4.0],
        ];
        let r = CellRoute::of(&maze, &wobble);
        assert_eq!(r.waypoints, vec![[-18.0, 8.0], [-18.0, 4.0]]);
        assert_eq!(r.enters, vec![5, 7]);

        // A path that stays in its cell: its end is the one waypoint.
        let r = CellRoute::of(&maze, &[[-18.0, 12.0], [-17.5, 12.5]]);
        assert_eq!((r.waypoints, r.enters), (vec![[-17.5, 12.5]], vec![0]));
        assert_eq!(CellRoute::of(&maze, &[]).waypoints, Vec::<[f64; 2]>::new());
    }

    /// Slab clipping by hand: the unit box [0, 1]^2.
    #[test]
    fn segments_against_a_box() {
        let (lo, hi) = ([0.0, 0.0], [1.0, 1.0]);
        assert!(segment_meets_box([-1.0, 0.5], [2.0, 0.5], lo, hi));
        assert!(!segment_meets_box([-1.0, 1.5], [2.0, 1.5], lo, hi));
        // The diagonal x + y = 2.1 misses the corner (1, 1); x + y = 2 touches it.
        assert!(!segment_meets_box([2.1, 0.0], [0.0, 2.1], lo, hi));
        assert!(segment_meets_box([2.0, 0.0], [0.0, 2.0], lo, hi));
        // Ends before the box.
        assert!(!segment_meets_box([-2.0, 0.5], [-0.1, 0.5], lo, hi));
        // Inside entirely.
        assert!(segment_meets_box([0.2, 0.2], [0.3, 0.4], lo, hi));
    }
}
