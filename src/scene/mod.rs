//! Scene objects shared by both domains: [`SceneObject`] with its identity
//! (`O0`..`O10`), [`ObjectRole`] and [`Shape`].
//!
//! Samplers in `datagen` create them; the STL task graph reads their ids (and,
//! for the oracle-state baseline, their geometry); the renderer draws them.

mod object;

pub use object::{MAX_OBJECTS, ObjectRole, SceneObject, Shape};
