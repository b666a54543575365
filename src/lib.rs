//! `vtla`: the core library of the Vision-TL-Action toolchain.
//!
//! - [`stl`]: Signal Temporal Logic formulas ([`stl::Formula`]), their text
//!   syntax, exact and smooth robustness ([`stl::Monitor`],
//!   [`stl::SmoothMonitor`]), geometric predicates and the coordinate-free task
//!   graph ([`stl::TaskGraph`]) that the model consumes.
//!
//! - [`camera`]: pinhole and raster view models, Foxglove camera
//!   calibration, and object centre -> visual-token indices
//!   ([`camera::PinholeCamera`], [`camera::PandaView`], [`camera::TokenGrid`]).
//!
//! - [`palette`]: identity palettes (`legacy`, `unique`) and every scene
//!   colour, documented in one place ([`palette::Palette`]).
//!
//! - [`robot`]: robot models from URDF ([`robot::Robot`], [`robot::Robot::panda`]),
//!   `f64` forward kinematics and Jacobians ([`robot::Chain`]), parry collision
//!   queries and swept trajectory checks ([`robot::CollisionModel`]), IK and a
//!   rapier multibody ([`robot::RapierArm`]).
//!
//! - [`episode`]: MCAP episode files and datasets written by `datagen`
//!   ([`episode::Dataset`], [`episode::EpisodeReader`], [`episode::Episode`]).
//!
//! - [`eval`]: the success checks shared by the generator and evaluation
//!   ([`eval::PandaScorer`]: exact robustness and the motion verdict of a
//!   Panda trajectory; [`eval::antmaze_robustness`]), and the signals files
//!   and robustness output of `vtla-eval` ([`eval::SignalsFile`]).
//!
//! - [`exit`]: the exit status rule of every binary ([`exit::exit_status`],
//!   [`exit::Refusal`]).
//!
//! - [`scene`]: identified scene objects ([`scene::SceneObject`]) shared by
//!   samplers, task graphs and renderers.
//!
//! Data flows from `datagen` (which samples tasks and proves demonstrations
//! satisfy them with this engine) to `vtla-train` and `vtla-eval` (which score
//! generated trajectories with the same engine).

pub mod camera;
pub mod episode;
pub mod eval;
pub mod exit;
pub mod palette;
pub mod robot;
pub mod scene;
pub mod stl;
