//! Integration tests of `vtla-sim`: the rapier ant and the renderer.
//!
//! One test binary (one module a file), so the heavy dependencies link once.
//! Run one module with e.g. `cargo test -p vtla-sim --test it render_projection`.
//! The renderer's golden images and the `datagen render` command are tested in
//! `vtla-datagen` (`datagen/tests/it/render_images.rs`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod antmaze_follower;
mod antmaze_observation;
mod render_projection;
