//! Training data: datagen episodes decoded once into tensors.
//!
//! Principal types:
//! - [`EpisodeTensors`] ([`CacheSpec`]): every record's graph, images, token
//!   sets and demonstrations as dense CPU tensors, cached beside the dataset.
//! - [`Normaliser`]: min-max scaling of trajectories to `[-s, s]`.
//! - [`Batch`]: the model inputs of a set of demonstrations on a device.
//! - [`TrajectoryLayout`]: the row layout of each domain's trajectories.
//!
//! Data flow: `Dataset` (vtla::episode) -> [`EpisodeTensors`] -> [`Batch`] ->
//! `crate::model`.

mod batch;
mod cache;
pub mod layout;
mod normaliser;

pub use batch::{Batch, condition_input, grounding_targets, plan_traj, row_input};
pub use cache::{CacheSpec, DemoArrays, EpisodeTensors, demo_arrays, view_image, view_images};
pub use layout::TrajectoryLayout;
pub use normaliser::Normaliser;
