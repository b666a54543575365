//! Headless rendering of the model's visual inputs.
//!
//! Principal types:
//! - [`Renderer`]: one wgpu device and Lambert pipeline, created once and
//!   reused; renders [`DrawItem`]s from [`vtla::camera::PinholeCamera`]s into
//!   offscreen textures and reads them back as `image::RgbImage`s.
//! - [`PandaRenderer`]: the two Panda views ([`vtla::camera::PandaView`]) of a
//!   [`TableScene`] (table, cubes, spheres) with the robot at its start pose,
//!   drawn from the URDF visuals by [`RobotDrawer`].
//! - [`MazeRaster`]: the two AntMaze 64 x 64 semantic rasters (map, targets),
//!   drawn on the CPU.
//! - [`EpisodeViews`]: the views of a stored episode drawn again, with the
//!   same functions the episode writer uses ([`episode_panda_renderer`],
//!   [`panda_record_views`], [`episode_maze_raster`]), in any palette and
//!   with object ids relabelled (colour-permutation interventions).
//! - [`ContactSheet`]: views side by side for people; [`encode_png`].
//! - [`DemoScene`]: a fixed scene generator for tests and benches (the
//!   `datagen render` command uses the real samplers).
//!
//! Data flow: scene objects + palette ([`vtla::palette`]) -> draw items ->
//! [`Renderer::render_views`] (one submission for all views) -> texture ->
//! buffer (rows padded to 256 bytes) -> `RgbImage` -> PNG.
//!
//! Camera model, token indices and colours live in the core crate
//! ([`vtla::camera`], [`vtla::palette`]) because the trainer needs them too.
//!
//! Adapter: Vulkan first (Mesa's lavapipe, Debian package
//! `mesa-vulkan-drivers`, on machines without a GPU), GL as fallback; logged
//! at INFO. No MSAA by default ([`RendererConfig::sample_count`], 4 optional):
//! each pixel shows one surface, so identity colours never blend at edges.
//! Lavapipe output is byte-identical across runs on one machine; golden
//! images are compared with a tolerance across machines.
//!
//! Limitations: opaque Lambert shading only (no shadows, textures or
//! transparency); URDF textures are ignored; the AntMaze rasters are point
//! sampled (a 1 m disc covers ~7 pixels of 0.75 x 0.56 m).
//!
//! ```
//! use vtla::camera::{ImageProjection, TokenGrid};
//! use vtla::palette::{Palette, UNIQUE};
//! use vtla::scene::{ObjectRole, SceneObject, Shape};
//! use vtla_sim::antmaze::Maze;
//! use vtla_sim::render::{MazeLayout, MazeRaster};
//!
//! let raster = MazeRaster::new(Maze::large(), MazeLayout::default(), 64)?;
//! // O7 on the free cell (row 1, col 1), centre (-18, 12).
//! let o7 = SceneObject {
//!     id: 7,
//!     role: ObjectRole::Target,
//!     shape: Shape::Disc,
//!     centre: [-18.0, 12.0, 0.0],
//!     size: 1.0,
//! };
//! let targets = raster.targets(std::slice::from_ref(&o7), Palette::Unique);
//! let (col, row) = raster.frame().pixel(o7.centre).unwrap();
//! assert_eq!(targets.get_pixel(col, row).0, UNIQUE[7]);
//! let token = raster.frame().token_index(o7.centre, TokenGrid::square(16)?);
//! assert_eq!(token, Some(2 * 16 + 2));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod contact_sheet;
mod demo;
mod draw;
mod episode_views;
mod error;
mod mesh;
mod panda_renderer;
mod raster;
mod renderer;
mod robot_drawer;
mod table_scene;

pub use contact_sheet::{
    ContactSheet, LABEL_SCALE, LINE_HEIGHT, Mark, SHEET_GAP, draw_text, encode_png, write_png,
};
pub use demo::{DemoScene, mix};
pub use draw::{Detail, DrawItem, Geometry, translation};
pub use episode_views::{
    EpisodeViews, episode_maze_raster, episode_panda_renderer, panda_record_views, raster_rect,
    relabel_objects,
};
pub use error::{RenderError, Result};
pub use mesh::TriMesh;
pub use panda_renderer::{PandaRenderConfig, PandaRenderer};
pub use raster::{MazeLayout, MazeRaster, RASTER_SIZE};
pub use renderer::{MAX_VIEWS, MeshId, Renderer, RendererConfig, clip_from_world};
pub use robot_drawer::RobotDrawer;
pub use table_scene::{TABLE_TOP_Z, TABLE_X, TABLE_Y, TableScene, object_item};
