//! [`Maze`]: the AntMaze occupancy map, cell/world conversion and wall colliders.
//!
//! Frame (docs/reference.md section 4): the map has `rows x cols` cells of
//! [`CELL_SIZE`] = 4 m; the centre of cell `(row, col)` is
//! `x = 4 (col + 0.5) - 2 cols`, `y = 2 rows - 4 (row + 0.5)` (for the 9 x 12
//! large maze: `x = 4(col+0.5) - 24`, `y = 18 - 4(row+0.5)`), z up, the floor at
//! z = 0. Row 0 is the top (largest y) of the printed map, column 0 its left
//! (smallest x).

use super::error::{AntMazeError, Result};

/// Edge length of one maze cell in metres.
pub const CELL_SIZE: f64 = 4.0;

/// Height of the wall blocks in metres (D4RL: `maze_height` 0.5 x scaling 4 = 2 m).
pub const WALL_HEIGHT: f64 = 2.0;

/// The text of the 9 x 12 "large" AntMaze map (`1` = wall, `0` = free).
pub const LARGE_MAZE_TEXT: &str = include_str!("../../../assets/antmaze/large.txt");

/// A grid cell, `(row, col)`.
pub type Cell = (usize, usize);

/// A fixed-wall maze: a grid of wall / free cells.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Maze {
    rows: usize,
    cols: usize,
    walls: Vec<bool>,
}

impl Maze {
    /// Parses a map of `0`/`1` characters, one row per line (blank lines and
    /// surrounding whitespace ignored). All rows must have the same length.
    pub fn parse(text: &str) -> Result<Self> {
        let mut walls = Vec::new();
        let mut cols = None;
        let mut rows = 0;
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            let mut n = 0;
            for ch in line.chars() {
                match ch {
                    '0' => walls.push(false),
                    '1' => walls.push(true),
                    other => {
                        return Err(AntMazeError::MazeParse {
                            line: i + 1,
                            message: format!("unexpected character {other:?} (want 0 or 1)"),
                        });
                    }
                }
                n += 1;
            }
            match cols {
                None => cols = Some(n),
                Some(c) if c != n => {
                    return Err(AntMazeError::MazeParse {
                        line: i + 1,
                        message: format!("row has {n} cells, earlier rows have {c}"),
                    });
                }
                Some(_) => {}
            }
            rows += 1;
        }
        let cols = cols.ok_or(AntMazeError::MazeParse {
            line: 0,
            message: "empty map".into(),
        })?;
        Ok(Maze { rows, cols, walls })
    }

    /// The 9 x 12 large maze of the paper (`assets/antmaze/large.txt`).
    pub fn large() -> Self {
        #[allow(clippy::expect_used)]
        Maze::parse(LARGE_MAZE_TEXT).expect("the bundled large maze parses")
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Whether cell `(row, col)` is a wall; outside the map counts as wall.
    pub fn is_wall(&self, row: usize, col: usize) -> bool {
        !self.is_free((row, col))
    }

    /// Whether `cell` is inside the map and free.
    pub fn is_free(&self, (r, c): Cell) -> bool {
        r < self.rows && c < self.cols && !self.walls[r * self.cols + c]
    }

    /// All free cells in row-major order.
    pub fn free_cells(&self) -> Vec<Cell> {
        (0..self.rows)
            .flat_map(|r| (0..self.cols).map(move |c| (r, c)))
            .filter(|&cell| self.is_free(cell))
            .collect()
    }

    /// All wall cells in row-major order.
    pub fn wall_cells(&self) -> Vec<Cell> {
        (0..self.rows)
            .flat_map(|r| (0..self.cols).map(move |c| (r, c)))
            .filter(|&(r, c)| self.walls[r * self.cols + c])
            .collect()
    }

    /// World-frame centre `[x, y]` of a cell (metres).
    pub fn cell_centre(&self, (r, c): Cell) -> [f64; 2] {
        let half_w = 0.5 * CELL_SIZE * self.cols as f64;
        let half_h = 0.5 * CELL_SIZE * self.rows as f64;
        [
            CELL_SIZE * (c as f64 + 0.5) - half_w,
            half_h - CELL_SIZE * (r as f64 + 0.5),
        ]
    }

    /// The cell containing world point `xy`, or `None` outside the map.
    pub fn world_to_cell(&self, xy: [f64; 2]) -> Option<Cell> {
        let half_w = 0.5 * CELL_SIZE * self.cols as f64;
        let half_h = 0.5 * CELL_SIZE * self.rows as f64;
        let c = ((xy[0] + half_w) / CELL_SIZE).floor();
        let r = ((half_h - xy[1]) / CELL_SIZE).floor();
        if c < 0.0 || r < 0.0 || c >= self.cols as f64 || r >= self.rows as f64 {
            return None;
        }
        Some((r as usize, c as usize))
    }

    /// Wall blocks as axis-aligned boxes `(centre [x, y, z], half extents [hx, hy, hz])`.
    ///
    /// Horizontal runs of wall cells in a row are merged into one box, so the
    /// broad phase sees few large colliders instead of one per cell.
    pub fn wall_boxes(&self) -> Vec<([f64; 3], [f64; 3])> {
        let mut out = Vec::new();
        for r in 0..self.rows {
            let mut c = 0;
            while c < self.cols {
                if !self.walls[r * self.cols + c] {
                    c += 1;
                    continue;
                }
                let start = c;
                while c < self.cols && self.walls[r * self.cols + c] {
                    c += 1;
                }
                let a = self.cell_centre((r, start));
                let b = self.cell_centre((r, c - 1));
                out.push((
                    [0.5 * (a[0] + b[0]), a[1], 0.5 * WALL_HEIGHT],
                    [
                        0.5 * (b[0] - a[0]) + 0.5 * CELL_SIZE,
                        0.5 * CELL_SIZE,
                        0.5 * WALL_HEIGHT,
                    ],
                ));
            }
        }
        out
    }

    /// Breadth-first distances (in moves) from `start` to every cell, indexed
    /// `row * cols + col`; `None` where unreachable (and everywhere when
    /// `start` is not free).
    pub fn distances(&self, start: Cell) -> Vec<Option<u32>> {
        let idx = |(r, c): Cell| r * self.cols + c;
        let mut dist = vec![None; self.rows * self.cols];
        if !self.is_free(start) {
            return dist;
        }
        let mut queue = std::collections::VecDeque::from([start]);
        dist[idx(start)] = Some(0);
        while let Some(cell) = queue.pop_front() {
            let d = dist[idx(cell)].unwrap_or(0);
            for nb in self.neighbours(cell) {
                if dist[idx(nb)].is_none() {
                    dist[idx(nb)] = Some(d + 1);
                    queue.push_back(nb);
                }
            }
        }
        dist
    }

    /// A shortest 4-connected route of free cells from `from` to `to`, both
    /// included (the first neighbour in [`Maze::neighbours`] order that is
    /// one move closer, at every step); `None` when `to` is unreachable.
    pub fn shortest_route(&self, from: Cell, to: Cell) -> Option<Vec<Cell>> {
        let dist = self.distances(to);
        let at = |(r, c): Cell| dist[r * self.cols + c];
        let mut d = at(from)?;
        let mut route = vec![from];
        let mut cell = from;
        while d > 0 {
            cell = self.neighbours(cell).find(|&n| at(n) == Some(d - 1))?;
            route.push(cell);
            d -= 1;
        }
        Some(route)
    }

    /// The 4-connected free neighbours of `cell`, in the order up, down, left, right
    /// (row - 1, row + 1, col - 1, col + 1).
    pub fn neighbours(&self, (r, c): Cell) -> impl Iterator<Item = Cell> + '_ {
        let cand = [
            r.checked_sub(1).map(|r| (r, c)),
            Some((r + 1, c)),
            c.checked_sub(1).map(|c| (r, c)),
            Some((r, c + 1)),
        ];
        cand.into_iter().flatten().filter(|&n| self.is_free(n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Breadth-first routes by hand on the large maze (rows 1..3:
    /// `100001000001`, `101101010101`, `100000010001`): from (1, 4) to
    /// (1, 6) round the wall (1, 5), down column 4, along row 3 and up
    /// column 6 (the only 6-move route); a wall target is unreachable.
    #[test]
    fn shortest_routes_by_hand() {
        let m = Maze::large();
        assert_eq!(
            m.shortest_route((1, 4), (1, 6)),
            Some(vec![(1, 4), (2, 4), (3, 4), (3, 5), (3, 6), (2, 6), (1, 6)])
        );
        assert_eq!(m.distances((1, 4))[m.cols() + 6], Some(6));
        assert_eq!(m.shortest_route((1, 1), (1, 1)), Some(vec![(1, 1)]));
        assert_eq!(m.shortest_route((1, 1), (1, 5)), None);
    }

    #[test]
    fn large_maze_frame_matches_reference() {
        let m = Maze::large();
        assert_eq!((m.rows(), m.cols()), (9, 12));
        // x = 4(col+0.5) - 24, y = 18 - 4(row+0.5)
        assert_eq!(m.cell_centre((1, 1)), [-18.0, 12.0]);
        assert_eq!(m.cell_centre((7, 10)), [18.0, -12.0]);
        assert_eq!(m.world_to_cell([-18.0, 12.0]), Some((1, 1)));
        assert_eq!(m.world_to_cell([-19.9, 13.9]), Some((1, 1)));
        assert_eq!(m.world_to_cell([24.1, 0.0]), None);
        assert!(m.is_free((1, 1)));
        assert!(!m.is_free((0, 0)));
        assert!(!m.is_free((1, 5)));
        // 108 cells, count of zeros in the map text
        let zeros = LARGE_MAZE_TEXT.chars().filter(|&c| c == '0').count();
        assert_eq!(m.free_cells().len(), zeros);
    }

    #[test]
    fn wall_boxes_cover_exactly_the_wall_cells() {
        let m = Maze::large();
        let boxes = m.wall_boxes();
        for r in 0..m.rows() {
            for c in 0..m.cols() {
                let [x, y] = m.cell_centre((r, c));
                let inside = boxes
                    .iter()
                    .any(|(ctr, h)| (x - ctr[0]).abs() < h[0] && (y - ctr[1]).abs() < h[1]);
                assert_eq!(inside, !m.is_free((r, c)), "cell ({r},{c})");
            }
        }
        // top row is one run of 12 walls: one box of half-width 24
        assert!(boxes.iter().any(|(_, h)| (h[0] - 24.0).abs() < 1e-12));
    }

    #[test]
    fn parse_rejects_ragged_rows() {
        assert!(Maze::parse("111\n10\n").is_err());
        assert!(Maze::parse("1x1\n").is_err());
        assert!(Maze::parse("\n").is_err());
    }
}
