//! [`TrajectoryLayout`]: the row layout of a domain's trajectories, the one
//! place it is written down. A trajectory is `horizon` rows of `channels`
//! values, row-major (`[T * D]` flat, `[T, D]` as a tensor):
//! - Panda, 64 rows of 14: row `t` = `[q_{t+1} (7), u_t (7)]`, the joint
//!   state reached by applying the control `u_t` for one step; `q_0` is the
//!   condition (the 7-d `ego`), so an episode's 65 states are `q_0` followed
//!   by the 64 rows' `q`.
//! - AntMaze, 512 rows of 10: row `t` = `[x_t, y_t, a_t (8)]`, the torso
//!   position and the action (the episodes' `xy` and `actions` rows); `ego`
//!   is the 29-d observation at step 0.

use std::ops::Range;
use std::slice::ChunksExact;

use vtla::episode::Domain;

/// The trajectory layout of one domain.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TrajectoryLayout {
    /// Rows `T` per trajectory.
    pub horizon: usize,
    /// Values `D` per row.
    pub channels: usize,
    /// Width of the initial state the model is conditioned on.
    pub ego: usize,
    /// The state channels of a row: Panda `q_{t+1}`, AntMaze `[x_t, y_t]`.
    pub state: Range<usize>,
    /// The control channels of a row: Panda `u_t`, AntMaze `a_t`.
    pub control: Range<usize>,
    /// The layout in words, as `vtla-train sample` prints it.
    pub description: &'static str,
}

/// Panda: `[q_{t+1} (7), u_t (7)]` x 64, `ego` = `q_0`.
pub static PANDA: TrajectoryLayout = TrajectoryLayout {
    horizon: 64,
    channels: 14,
    ego: 7,
    state: 0..7,
    control: 7..14,
    description: "row t = [q_{t+1} (7), u_t (7)]; q_0 = ego",
};

/// AntMaze: `[x_t, y_t, a_t (8)]` x 512, `ego` = the 29-d observation.
pub static ANTMAZE: TrajectoryLayout = TrajectoryLayout {
    horizon: 512,
    channels: 10,
    ego: 29,
    state: 0..2,
    control: 2..10,
    description: "row t = [x_t, y_t, a_t (8)]",
};

impl TrajectoryLayout {
    /// The layout of `domain`.
    pub fn of(domain: Domain) -> &'static TrajectoryLayout {
        match domain {
            Domain::Panda => &PANDA,
            Domain::Antmaze => &ANTMAZE,
        }
    }

    /// `(horizon, channels, ego width)` as tensor dimensions.
    pub fn shape(&self) -> (i64, i64, i64) {
        (self.horizon as i64, self.channels as i64, self.ego as i64)
    }

    /// Values in one trajectory, `horizon * channels`.
    pub fn len(&self) -> usize {
        self.horizon * self.channels
    }

    /// Whether a trajectory has no value (never, for the two domains).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Values of the state part of a row.
    pub fn state_width(&self) -> usize {
        self.state.len()
    }

    /// Values of the control part of a row.
    pub fn control_width(&self) -> usize {
        self.control.len()
    }

    /// The rows of flat trajectory values (a trailing partial row is left
    /// out).
    pub fn rows<'a, T>(&self, flat: &'a [T]) -> ChunksExact<'a, T> {
        flat.chunks_exact(self.channels)
    }

    /// The state part of a row.
    pub fn state_of<'a, T>(&self, row: &'a [T]) -> &'a [T] {
        &row[self.state.clone()]
    }

    /// The control part of a row.
    pub fn control_of<'a, T>(&self, row: &'a [T]) -> &'a [T] {
        &row[self.control.clone()]
    }

    /// The state part of a row as an array of `N` values (`N` = the state
    /// width; missing values are 0).
    pub fn state_array<const N: usize>(&self, row: &[f64]) -> [f64; N] {
        let s = self.state_of(row);
        std::array::from_fn(|j| s.get(j).copied().unwrap_or(0.0))
    }

    /// The control part of a row as an array of `N` values.
    pub fn control_array<const N: usize>(&self, row: &[f64]) -> [f64; N] {
        let c = self.control_of(row);
        std::array::from_fn(|j| c.get(j).copied().unwrap_or(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each layout's parts tile its row, in the order the docs give, and
    /// slice a hand-made row where the docs say.
    #[test]
    fn parts_tile_the_row() {
        for l in [&PANDA, &ANTMAZE] {
            assert_eq!(l.state.start, 0);
            assert_eq!(l.state.end, l.control.start);
            assert_eq!(l.control.end, l.channels);
        }
        assert_eq!(TrajectoryLayout::of(Domain::Panda).shape(), (64, 14, 7));
        assert_eq!(TrajectoryLayout::of(Domain::Antmaze).shape(), (512, 10, 29));
        let row: Vec<f64> = (0..14).map(f64::from).collect();
        assert_eq!(PANDA.state_of(&row), &row[..7]);
        assert_eq!(
            PANDA.control_array::<7>(&row),
            [7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0]
        );
        let ant: Vec<f64> = (0..20).map(f64::from).collect();
        let rows: Vec<&[f64]> = ANTMAZE.rows(&ant).collect();
        assert_eq!(rows.len(), 2);
        assert_eq!(ANTMAZE.state_array::<2>(rows[1]), [10.0, 11.0]);
        assert_eq!(ANTMAZE.control_of(rows[0]).len(), 8);
    }
}
