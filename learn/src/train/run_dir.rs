//! The run directory: `config.toml` ([`RunFile`]: the resolved config plus
//! its provenance [`RunMeta`]), the lock a trainer holds on it
//! ([`LOCK_FILE`]), `checkpoints/` and `metrics.jsonl` (`super::metrics`).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::checkpoint::{self, Checkpoint};
use crate::config::RunConfig;
use crate::error::{LearnError, Result, io};

/// `RUN/config.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunFile {
    /// Provenance.
    pub run: RunMeta,
    /// The resolved configuration.
    #[serde(flatten)]
    pub config: RunConfig,
}

/// Provenance of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunMeta {
    /// First 16 hex digits of SHA-256 of the dataset's `index.json`.
    pub dataset_id: String,
    /// The dataset directory as given.
    pub data: String,
    /// Git revision of the build.
    pub git_revision: String,
    /// Training demonstrations / records.
    pub train_demos: usize,
    /// Validation demonstrations.
    pub val_demos: usize,
}

/// Name of the lock file in a run directory.
pub const LOCK_FILE: &str = "lock";

/// First 16 hex digits of SHA-256 of `DIR/index.json`.
pub fn dataset_id(dir: &Path) -> Result<String> {
    let p = dir.join(vtla::episode::INDEX_FILE);
    let bytes = std::fs::read(&p).map_err(|source| LearnError::Io { path: p, source })?;
    Ok(Sha256::digest(&bytes)
        .iter()
        .take(8)
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// `RUN/checkpoints`.
pub(super) fn checkpoint_dir(out: &Path) -> PathBuf {
    out.join("checkpoints")
}

/// Writes `config.toml`, or checks that an existing one matches.
pub(super) fn prepare(out: &Path, file: &RunFile) -> Result<()> {
    std::fs::create_dir_all(checkpoint_dir(out)).map_err(io(out))?;
    let path = out.join("config.toml");
    let text = toml::to_string(file).map_err(|e| LearnError::Run {
        path: out.to_owned(),
        reason: e.to_string(),
    })?;
    if path.exists() {
        let old = std::fs::read_to_string(&path).map_err(io(&path))?;
        let old: RunFile = toml::from_str(&old).map_err(|e| LearnError::Run {
            path: path.clone(),
            reason: format!("unreadable config.toml: {e}"),
        })?;
        if old.config != file.config || old.run.dataset_id != file.run.dataset_id {
            let a = toml::to_string(&old.config).unwrap_or_default();
            let b = toml::to_string(&file.config).unwrap_or_default();
            let diff: Vec<String> = b
                .lines()
                .filter(|l| !a.lines().any(|x| x == *l))
                .map(|l| format!("  now {l}"))
                .take(8)
                .collect();
            return Err(LearnError::Run {
                path: out.to_owned(),
                reason: format!(
                    "was made with another config or dataset (dataset {} vs {}); use a new --out or the same command\n{}",
                    old.run.dataset_id,
                    file.run.dataset_id,
                    diff.join("\n")
                ),
            });
        }
        return Ok(());
    }
    crate::tensor_io::write_atomic(&path, text.as_bytes())
}

/// The newest readable checkpoint of run directory `out` and its path, if
/// any; a file cut short (a kill during a write on a filesystem without
/// atomic rename, a full disk) is skipped for the one before it.
pub(super) fn latest_checkpoint(out: &Path) -> Option<(PathBuf, Checkpoint)> {
    for (_, path) in checkpoint::all(&checkpoint_dir(out)) {
        match checkpoint::load(&path) {
            Ok(ck) => return Some((path, ck)),
            Err(e) => tracing::warn!("{e}; resuming from the checkpoint before it"),
        }
    }
    None
}

/// Takes the run's lock (an OS file lock on `RUN/lock`, released when the
/// returned file is dropped or the process dies), or refuses when another
/// trainer holds it.
pub(super) fn lock(out: &Path) -> Result<std::fs::File> {
    let path = out.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(io(&path))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(LearnError::Run {
            path: out.to_owned(),
            reason: format!(
                "another trainer is using this run (it holds the lock on {}); wait for it to \
                 finish or use another --out",
                path.display()
            ),
        }),
        Err(std::fs::TryLockError::Error(source)) => Err(LearnError::Io { path, source }),
    }
}
