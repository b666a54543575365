//! `vtla-datagen`: the dataset generator.
//!
//! Turns a seed and a record count into episodes: scene sampling, STL task
//! sampling, expert trajectories, rendering and MCAP writing live here as
//! submodules (filled in by later work). The `datagen` binary in `main.rs` is a
//! thin command-line front end over this library.
