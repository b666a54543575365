//! [`track_path`]: a candidate's xy path executed closed loop by the rapier
//! ant with a *time-indexed* tracker, and [`wall_crossing`], whether a path
//! passes through a wall cell. Evaluation's executed verdict.
//!
//! The path is the model's 512 xy samples, sample `t` the torso position
//! the plan wants at control step `t` (the episode's `xy` alignment). It is
//! anchored at the real start: sample 0 is replaced by the start state's
//! torso xy (the generated `xy_0` is the model's guess of it). At control
//! step `t` the datagen follower ([`Follower`], with the dataset's
//! [`FollowerParams`]: braking before turns, corner cutting, a stop at the
//! last point) is given the path from the sample [`TrackParams::lead`] steps
//! ahead, `k = min(t + lead, n - 1)`, on: the points of `path[k..]` that
//! [`thin_path`] keeps [`FOLLOW_SPACING`] apart. It steers at `path[k]`, so
//! the tracker follows the plan's timing, not only its shape: a plan that
//! waits in a region makes the ant wait there (the follower stops at its
//! last point), and a plan that is too fast for the ant leaves it behind.
//! (The follower's command does not depend on its state with the default
//! `velocity_gain` 0, so a fresh one each step is the follower itself.)
//!
//! Limitation, measured: the stored demonstrations' own paths, executed this
//! way, do not yet reach the 95 % calibration goal (8 of 13 at lead 10; 4 of
//! 13 at lead 0 and 5, 7 of 13 at lead 20, seed 21 records 0..16 of
//! `antmaze_track`): an ant that lags steers straight at a point round a
//! corner and meets the wall. Executed success is therefore a lower bound.
//! (The follower's command does not depend on its state with the default
//! `velocity_gain` 0, so a fresh one each step is the follower itself.)
//!
//! [`Tracked`] carries the executed [`Execution`] (512 actions, 513
//! observations, the torso path of observations `0..512`, the first fall)
//! and the control steps with a wall contact ([`super::Ant::touched_wall`]),
//! from the generator's own loop ([`Rollout::run_with`]). The simulation is
//! a fresh single-threaded rapier world, so executing a path twice gives
//! identical output.

use super::ant::OBS_DIM;
use super::error::Result;
use super::execute::{Execution, FOLLOW_SPACING, standing_ant, thin_path};
use super::follower::{Follower, FollowerParams};
use super::gait::GaitParams;
use super::maze::{CELL_SIZE, Maze};
use super::rollout::{HORIZON, Rollout};

/// The time-indexed tracker's settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackParams {
    /// How many control steps ahead of the current one the chased path
    /// point lies (default: 10, 0.5 s).
    pub lead: usize,
}

impl Default for TrackParams {
    fn default() -> Self {
        TrackParams { lead: 10 }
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
    let steer = |t: usize, obs: &[f64; OBS_DIM]| {
        let k = (t + params.lead).min(last);
        let ahead = thin_path(&anchored[k..], FOLLOW_SPACING);
        Follower::new(follower.clone(), ahead).command([obs[0], obs[1]], [obs[15], obs[16]])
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
