//! Colours of everything that is not an identified object.
//!
//! | item | RGB |
//! |---|---|
//! | Panda background (sky) | (255, 255, 255) |
//! | Panda floor (optional) | (110, 110, 110) |
//! | Panda table | (205, 190, 160) |
//! | Panda robot links without a URDF colour | (235, 235, 235) |
//! | AntMaze map raster: wall / free | (255, 255, 255) / (0, 0, 0) |
//! | AntMaze target raster background | (0, 0, 0) |

use super::Rgb;

/// Panda background where nothing is drawn.
pub const BACKGROUND: Rgb = [255, 255, 255];
/// Panda floor plane at z = 0 (drawn only when the floor is enabled).
pub const FLOOR: Rgb = [110, 110, 110];
/// Panda table.
pub const TABLE: Rgb = [205, 190, 160];
/// Panda robot links whose URDF visual has no colour.
pub const ROBOT: Rgb = [235, 235, 235];
/// AntMaze map raster: wall cells.
pub const MAZE_WALL: Rgb = [255, 255, 255];
/// AntMaze map raster: free cells.
pub const MAZE_FREE: Rgb = [0, 0, 0];
/// AntMaze target raster: pixels outside every region.
pub const TARGETS_BACKGROUND: Rgb = [0, 0, 0];
