//! [`MazeRaster`]: the two AntMaze 64 x 64 semantic rasters, map (walls) and
//! targets (each region disc filled with its object's colour), drawn on the
//! CPU by exact point sampling.
//!
//! Each pixel takes the class of the world point at its centre
//! ([`RasterFrame::pixel_centre`]): a wall if that point lies in a wall cell,
//! an object's colour if it lies within the object's radius of its centre
//! (`||xy - c|| <= r`, the region of the predicate `h = r^2 - ||xy - c||^2 >= 0`).
//! Where regions overlap the higher id wins (objects are drawn in ascending
//! id order). No anti-aliasing: every pixel is exactly one class.

use image::{Rgb, RgbImage};
use vtla::camera::{ImageProjection, RasterFrame};
use vtla::palette::{Palette, scene_colours};
use vtla::scene::SceneObject;

use super::Result;
use crate::antmaze::Maze;

/// Default raster side (pixels).
pub const RASTER_SIZE: u32 = 64;

/// Geometry of the maze in the world: square cells of `cell` metres, with
/// cell `(row, col)` centred at `x = cell (col + 0.5) - x_half`,
/// `y = y_half - cell (row + 0.5)` (AntMaze: cell 4, x_half 24, y_half 18).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MazeLayout {
    /// Cell side (m) (default: 4).
    pub cell: f64,
}

impl Default for MazeLayout {
    fn default() -> Self {
        Self { cell: 4.0 }
    }
}

/// The AntMaze raster renderer: a maze, its world layout and the raster frame.
#[derive(Clone, Debug)]
pub struct MazeRaster {
    grid: Maze,
    layout: MazeLayout,
    frame: RasterFrame,
}

impl MazeRaster {
    /// Rasters of `grid` at `size x size` pixels (default 64), the frame
    /// spanning the whole grid.
    pub fn new(grid: Maze, layout: MazeLayout, size: u32) -> Result<Self> {
        let x_half = layout.cell * grid.cols() as f64 / 2.0;
        let y_half = layout.cell * grid.rows() as f64 / 2.0;
        let frame = RasterFrame::new([-x_half, x_half], [-y_half, y_half], size, size)?;
        Ok(Self {
            grid,
            layout,
            frame,
        })
    }

    /// The raster frame (world <-> pixel, token indices).
    pub fn frame(&self) -> &RasterFrame {
        &self.frame
    }

    /// The maze grid.
    pub fn grid(&self) -> &Maze {
        &self.grid
    }

    /// Cell `(row, col)` containing world `(x, y)`, or `None` outside the maze.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let x_half = self.layout.cell * self.grid.cols() as f64 / 2.0;
        let y_half = self.layout.cell * self.grid.rows() as f64 / 2.0;
        let col = ((x + x_half) / self.layout.cell).floor();
        let row = ((y_half - y) / self.layout.cell).floor();
        if col < 0.0 || row < 0.0 {
            return None;
        }
        let (row, col) = (row as usize, col as usize);
        (row < self.grid.rows() && col < self.grid.cols()).then_some((row, col))
    }

    /// World centre of cell `(row, col)`.
    pub fn cell_centre(&self, row: usize, col: usize) -> [f64; 2] {
        let x_half = self.layout.cell * self.grid.cols() as f64 / 2.0;
        let y_half = self.layout.cell * self.grid.rows() as f64 / 2.0;
        [
            self.layout.cell * (col as f64 + 0.5) - x_half,
            y_half - self.layout.cell * (row as f64 + 0.5),
        ]
    }

    /// The map raster: walls [`scene_colours::MAZE_WALL`], free cells
    /// [`scene_colours::MAZE_FREE`].
    pub fn map(&self) -> RgbImage {
        let (w, h) = self.frame.image_size();
        RgbImage::from_fn(w, h, |col, row| {
            let [x, y] = self.frame.pixel_centre(col, row);
            let wall = self
                .cell_of(x, y)
                .is_none_or(|(r, c)| self.grid.is_wall(r, c));
            Rgb(if wall {
                scene_colours::MAZE_WALL
            } else {
                scene_colours::MAZE_FREE
            })
        })
    }

    /// The targets raster: every object's disc (radius `size`, default 1 m)
    /// in its palette colour on [`scene_colours::TARGETS_BACKGROUND`].
    pub fn targets(&self, objects: &[SceneObject], palette: Palette) -> RgbImage {
        let (w, h) = self.frame.image_size();
        let mut img = RgbImage::from_pixel(w, h, Rgb(scene_colours::TARGETS_BACKGROUND));
        let mut order: Vec<&SceneObject> = objects.iter().collect();
        order.sort_by_key(|o| o.id);
        let [sx, sy] = self.frame.pixel_size();
        for o in order {
            let colour = Rgb(palette.antmaze_colour(o.id));
            let r = o.size;
            // Only visit the pixels of the disc's bounding box.
            let Some([u, v]) = self.frame.project(o.centre) else {
                continue;
            };
            let (du, dv) = (r / sx + 1.0, r / sy + 1.0);
            let c0 = (u - du).floor().max(0.0) as u32;
            let c1 = ((u + du).ceil().max(0.0) as u32).min(w.saturating_sub(1));
            let r0 = (v - dv).floor().max(0.0) as u32;
            let r1 = ((v + dv).ceil().max(0.0) as u32).min(h.saturating_sub(1));
            for row in r0..=r1 {
                for col in c0..=c1 {
                    let [x, y] = self.frame.pixel_centre(col, row);
                    let (dx, dy) = (x - o.centre[0], y - o.centre[1]);
                    if dx * dx + dy * dy <= r * r {
                        img.put_pixel(col, row, colour);
                    }
                }
            }
        }
        img
    }
}
