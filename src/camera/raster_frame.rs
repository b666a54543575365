//! [`RasterFrame`]: the top-down orthographic frame of a semantic raster.

use super::{CameraError, ImageProjection, Result};

/// Maps the world rectangle `[x_min, x_max] x [y_min, y_max]` onto a
/// `width x height` raster seen from above: `+x` to the right, `+y` up (so
/// `v` grows as `y` falls). The rectangle fills the raster exactly, so the
/// scale may differ between axes (AntMaze: 48 m x 36 m onto 64 x 64 pixels,
/// 0.75 m per column and 0.5625 m per row).
///
/// `u = (x - x_min) / (x_max - x_min) * width - 0.5`,
/// `v = (y_max - y) / (y_max - y_min) * height - 0.5` (pixel centres at integers).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RasterFrame {
    x_min: f64,
    x_max: f64,
    y_min: f64,
    y_max: f64,
    width: u32,
    height: u32,
}

impl RasterFrame {
    /// A frame over the given world rectangle (metres) and raster size (pixels).
    pub fn new(x_range: [f64; 2], y_range: [f64; 2], width: u32, height: u32) -> Result<Self> {
        let [x_min, x_max] = x_range;
        let [y_min, y_max] = y_range;
        if width == 0 || height == 0 {
            return Err(CameraError::EmptyImage { width, height });
        }
        if !(x_min < x_max && y_min < y_max) {
            return Err(CameraError::EmptyFrame {
                x_min,
                x_max,
                y_min,
                y_max,
            });
        }
        Ok(Self {
            x_min,
            x_max,
            y_min,
            y_max,
            width,
            height,
        })
    }

    /// The AntMaze "large" map frame: 12 x 9 cells of 4 m, x in [-24, 24],
    /// y in [-18, 18] (cell `(row, col)` centre at `x = 4 (col + 0.5) - 24`,
    /// `y = 18 - 4 (row + 0.5)`), onto `width x height` pixels (default 64 x 64).
    pub fn antmaze(width: u32, height: u32) -> Result<Self> {
        Self::new([-24.0, 24.0], [-18.0, 18.0], width, height)
    }

    /// World `(x, y)` of the centre of pixel `(col, row)`.
    pub fn pixel_centre(&self, col: u32, row: u32) -> [f64; 2] {
        let sx = (self.x_max - self.x_min) / f64::from(self.width);
        let sy = (self.y_max - self.y_min) / f64::from(self.height);
        [
            self.x_min + (f64::from(col) + 0.5) * sx,
            self.y_max - (f64::from(row) + 0.5) * sy,
        ]
    }

    /// Metres per pixel along `x` and `y`.
    pub fn pixel_size(&self) -> [f64; 2] {
        [
            (self.x_max - self.x_min) / f64::from(self.width),
            (self.y_max - self.y_min) / f64::from(self.height),
        ]
    }
}

impl ImageProjection for RasterFrame {
    fn image_size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn project(&self, world: [f64; 3]) -> Option<[f64; 2]> {
        let u = (world[0] - self.x_min) / (self.x_max - self.x_min) * f64::from(self.width) - 0.5;
        let v = (self.y_max - world[1]) / (self.y_max - self.y_min) * f64::from(self.height) - 0.5;
        Some([u, v])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::TokenGrid;

    #[test]
    fn antmaze_cell_centres_map_to_their_tokens() {
        let f = RasterFrame::antmaze(64, 64).unwrap();
        // Cell (row 1, col 1): x = -18, y = 12.
        let uv = f.project([-18.0, 12.0, 0.0]).unwrap();
        assert!((uv[0] - (6.0 / 48.0 * 64.0 - 0.5)).abs() < 1e-12);
        assert!((uv[1] - (6.0 / 36.0 * 64.0 - 0.5)).abs() < 1e-12);
        // 16 x 16 tokens: 3 m x 2.25 m each -> column 2, row 2.
        let g = TokenGrid::square(16).unwrap();
        assert_eq!(f.token_index([-18.0, 12.0, 0.0], g), Some(2 * 16 + 2));
        // Outside the maze: no token.
        assert_eq!(f.token_index([30.0, 0.0, 0.0], g), None);
        let c = f.pixel_centre(0, 0);
        assert!((c[0] + 24.0 - 0.375).abs() < 1e-12 && (c[1] - 18.0 + 0.28125).abs() < 1e-12);
    }
}
