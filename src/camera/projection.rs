//! [`ImageProjection`]: world point -> pixel, shared by all view models.

use super::TokenGrid;

/// A view that maps world points (metres) to pixel coordinates.
///
/// Pixel coordinates follow the module's convention: integer values are pixel
/// centres, `u` right, `v` down.
pub trait ImageProjection {
    /// Image size `(width, height)` in pixels.
    fn image_size(&self) -> (u32, u32);

    /// Projects a world point to `(u, v)`; `None` when it cannot be imaged
    /// (behind a pinhole camera). Points outside the image still project.
    fn project(&self, world: [f64; 3]) -> Option<[f64; 2]>;

    /// The pixel `(column, row)` that contains the projection of `world`, or
    /// `None` when it falls outside the image.
    fn pixel(&self, world: [f64; 3]) -> Option<(u32, u32)> {
        let [u, v] = self.project(world)?;
        let (w, h) = self.image_size();
        let col = (u + 0.5).floor();
        let row = (v + 0.5).floor();
        if col >= 0.0 && row >= 0.0 && col < f64::from(w) && row < f64::from(h) {
            Some((col as u32, row as u32))
        } else {
            None
        }
    }

    /// The row-major visual-token index on `grid` whose cell contains the
    /// projection of `world`, or `None` when it falls outside the image.
    fn token_index(&self, world: [f64; 3], grid: TokenGrid) -> Option<usize> {
        let uv = self.project(world)?;
        grid.token_of_pixel(uv, self.image_size())
    }
}
