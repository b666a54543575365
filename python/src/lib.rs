//! `vtla._vtla`: the extension module behind the Python package `vtla`
//! (pyo3 + numpy, built by maturin; `python/pyproject.toml`).
//!
//! The public Python modules re-export what is defined here:
//! - `vtla.stl` (`src/stl.rs`): `parse` -> `Formula`; exact robustness
//!   (`Formula.robustness`) and smooth robustness with gradients
//!   (`Formula.smooth_robustness`) of signals given as numpy arrays of shape
//!   `(T,)` or `(N, T)`, batched over `N` on rayon with the GIL released;
//! - `vtla.episodes` (`src/episodes.rs`): the episode reader `vtla::episode::Dataset`,
//!   records as Python objects with numpy arrays (the Python side,
//!   `python/vtla/episodes.py`, builds the record classes);
//! - `vtla.score` (`src/score.rs`): the core scorers of `vtla::eval` (Panda
//!   robustness and motion verdict, AntMaze robustness) on a record's task.
//!
//! `src/signals.rs` turns a mapping of predicate names to arrays into traces.
//! Links the core crate only: no libtorch, no wgpu.

use pyo3::prelude::*;

mod episodes;
mod score;
mod signals;
mod stl;

/// The extension module; `vtla.stl`, `vtla.episodes` and `vtla.score`
/// re-export its names.
#[pymodule]
fn _vtla(m: &Bound<'_, PyModule>) -> PyResult<()> {
    stl::register(m)?;
    episodes::register(m)?;
    score::register(m)?;
    Ok(())
}
