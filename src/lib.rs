//! `vtla`: the core library of the Vision-TL-Action toolchain.
//!
//! - [`stl`]: Signal Temporal Logic formulas ([`stl::Formula`]), their text
//!   syntax, exact and smooth robustness ([`stl::Monitor`],
//!   [`stl::SmoothMonitor`]), geometric predicates and the coordinate-free task
//!   graph ([`stl::TaskGraph`]) that the model consumes.
//!
//! - [`scene`]: identified scene objects ([`scene::SceneObject`]) shared by
//!   samplers, task graphs and renderers.
//!
//! Data flows from `datagen` (which samples tasks and proves demonstrations
//! satisfy them with this engine) to `vtla-train` and `vtla-eval` (which score
//! generated trajectories with the same engine).

pub mod scene;
pub mod stl;
