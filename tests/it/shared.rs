//! The one place tests find `../shared` (also included by `datagen`'s tests).

use std::path::{Path, PathBuf};

/// `../shared/reference/example-robot-data` beside the workspace at
/// `workspace_root`, or `None` (with a note) when it is missing and CI is
/// unset; panics when it is missing under `CI=true`, so CI never skips it.
pub fn example_robot_data(workspace_root: &Path) -> Option<PathBuf> {
    let d = workspace_root.join("../shared/reference/example-robot-data");
    if d.is_dir() {
        return Some(d);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but {} is missing", d.display());
    }
    eprintln!("note: {} missing; skipping", d.display());
    None
}
