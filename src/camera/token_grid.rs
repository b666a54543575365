//! [`TokenGrid`]: the `h x w` visual-token grid of a view.

use super::{CameraError, ImageProjection, Result};

/// The `rows x cols` (`h x w`) feature grid a backbone produces for one view;
/// the paper uses 4 x 4, 8 x 8 and 16 x 16. Each token covers an equal
/// rectangle of the image; tokens are numbered row-major from the top-left
/// (`p = row * cols + col`, the paper's `Flat_hw`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TokenGrid {
    rows: u32,
    cols: u32,
}

impl TokenGrid {
    /// A `rows x cols` grid.
    pub fn new(rows: u32, cols: u32) -> Result<Self> {
        if rows == 0 || cols == 0 {
            return Err(CameraError::EmptyGrid { rows, cols });
        }
        Ok(Self { rows, cols })
    }

    /// A square `n x n` grid.
    pub fn square(n: u32) -> Result<Self> {
        Self::new(n, n)
    }

    /// Rows `h`.
    pub fn rows(&self) -> u32 {
        self.rows
    }

    /// Columns `w`.
    pub fn cols(&self) -> u32 {
        self.cols
    }

    /// Tokens per view, `h * w`.
    pub fn len(&self) -> usize {
        self.rows as usize * self.cols as usize
    }

    /// Always false (a grid has at least one token); present for symmetry with `len`.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Token index of pixel coordinates `uv` (module convention) in an image
    /// of `(width, height)`, or `None` outside the image.
    pub fn token_of_pixel(&self, uv: [f64; 2], (width, height): (u32, u32)) -> Option<usize> {
        // Continuous image coordinates: the image spans [0, width) x [0, height).
        let x = uv[0] + 0.5;
        let y = uv[1] + 0.5;
        if !(x >= 0.0 && y >= 0.0 && x < f64::from(width) && y < f64::from(height)) {
            return None;
        }
        let col = ((x * f64::from(self.cols) / f64::from(width)).floor() as u32).min(self.cols - 1);
        let row =
            ((y * f64::from(self.rows) / f64::from(height)).floor() as u32).min(self.rows - 1);
        Some(row as usize * self.cols as usize + col as usize)
    }

    /// Token indices of `world` over several views, view-major
    /// (`j = c * h * w + p` for view `c`): one entry per view in which the
    /// point lands inside the image. This is the set `R_k` of the grounding
    /// loss for an object centre.
    pub fn view_major_indices(
        &self,
        views: &[&dyn ImageProjection],
        world: [f64; 3],
    ) -> Vec<usize> {
        views
            .iter()
            .enumerate()
            .filter_map(|(c, view)| view.token_index(world, *self).map(|p| c * self.len() + p))
            .collect()
    }
}
