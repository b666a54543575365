//! The Vision-TL-Action model and its baselines on libtorch.
//!
//! Principal types:
//! - [`FlowModel`]: a [`Conditioner`] (the condition `c` from task graph,
//!   images and initial state) plus a [`TemporalUnet`] velocity field,
//!   trained by flow matching ([`FlowModel::flow_loss`]) and sampled by Euler
//!   integration ([`FlowModel::sample`]).
//! - [`parameter_counts`]: trainable values per part (`vtla-train --dry-run`).
//! - [`Conditioner`] with [`GraphEncoder`] / [`OracleGraphEncoder`],
//!   [`VisualEncoder`] and [`Fusion`]; [`grounding_loss`] and [`hit_at_k`].
//!
//! Data comes in as [`ConditionInput`] batches (built by `crate::data` from
//! datagen episodes) and normalised trajectories `[B, T, D]`; the output is
//! the velocity, losses, and sampled normalised trajectories.

mod conditioner;
mod flow;
mod fusion;
mod graph_encoder;
mod grounding;
mod params;
mod unet;
mod visual_encoder;

pub use conditioner::{Condition, ConditionInput, Conditioner};
pub use flow::{FlowLosses, FlowModel};
pub use fusion::{Fused, Fusion, MultiHeadAttention};
pub use graph_encoder::{
    Gcn, GraphEncoder, NodeEmbedding, OracleGraphEncoder, masked_mean, normalised_adjacency,
};
pub use grounding::{EPS, grounding_loss, hit_at_k};
pub use params::parameter_counts;
pub use unet::{LinearAttention, ResidualTemporalBlock, TemporalUnet, sinusoidal};
pub use visual_encoder::VisualEncoder;
