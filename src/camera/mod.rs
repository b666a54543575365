//! Camera models and the object-centre -> visual-token mapping used by the
//! renderer (`vtla_sim::render`) and by the grounding loss of the trainer.
//!
//! Principal types:
//! - [`PinholeCamera`]: an ideal (distortion-free) pinhole camera with
//!   intrinsics `K` and a world pose; [`PinholeCamera::calibration`] exports
//!   Foxglove's `CameraCalibration` fields ([`CameraCalibration`]).
//! - [`PandaView`]: the two Panda views, "custom" and "bird's-eye", with their
//!   documented framing.
//! - [`RasterFrame`]: the orthographic top-down frame of the AntMaze
//!   64 x 64 semantic rasters.
//! - [`ImageProjection`]: world point -> pixel, implemented by both, and
//!   [`TokenGrid`]: pixel -> visual-token index on an `h x w` feature grid.
//!
//! Data flow: scene object centre (world, metres) -> [`ImageProjection::project`]
//! -> pixel `(u, v)` -> [`TokenGrid::token_of_pixel`] -> token index `p`
//! (row-major, the paper's `Flat_hw` order) -> [`TokenGrid::view_major_indices`]
//! -> `j = c * h * w + p` over the views `c` of a record.
//!
//! Pixel convention (OpenCV / ROS `CameraInfo`, and so Foxglove): integer
//! coordinates are pixel *centres*; pixel `(i, j)` (column, row) covers
//! `[i - 0.5, i + 0.5) x [j - 0.5, j + 0.5)`; `u` grows right, `v` grows down.
//! Camera optical frame: `x` right, `y` down, `z` forward.
//!
//! ```
//! use vtla::camera::{ImageProjection, PandaView, TokenGrid};
//! let cam = PandaView::BirdsEye.camera(128, 128).unwrap();
//! // The bird's-eye camera looks straight down at the table centre.
//! let uv = cam.project([0.45, 0.0, 0.62]).unwrap();
//! assert!((uv[0] - 63.5).abs() < 1e-9 && (uv[1] - 63.5).abs() < 1e-9);
//! let grid = TokenGrid::square(16).unwrap();
//! assert_eq!(cam.token_index([0.45, 0.0, 0.62], grid), Some(8 * 16 + 8));
//! ```

mod error;
mod panda_view;
mod pinhole;
mod projection;
mod raster_frame;
mod token_grid;

pub use error::{CameraError, Result};
pub use panda_view::PandaView;
pub use pinhole::{CameraCalibration, PinholeCamera};
pub use projection::ImageProjection;
pub use raster_frame::RasterFrame;
pub use token_grid::TokenGrid;
