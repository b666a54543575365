//! The per-file index sidecars ([`FileIndex`], [`FileTiming`]), their file
//! names, and [`build_index`]: every planned file checked and merged into
//! `index.json` and `summary.json`.

use std::path::Path;

use serde::{Deserialize, Serialize};
use vtla::episode::INDEX_FILE;
use vtla::episode::format::{DatasetIndex, Domain, FORMAT_VERSION, IndexEntry};

use super::check::check_episode_file;
use super::config::*;
use super::error::{EpisodeWriteError, Result, io};
use super::writer::write_file;
use crate::antmaze::{self};
use crate::panda::{self};
use crate::summary::{RecordTally, RolloutCounts, Summary};

/// File name of episode file `k`.
pub fn file_name(k: u64) -> String {
    format!("episodes-{k:05}.mcap")
}

pub(super) fn sidecar_name(k: u64) -> String {
    format!("episodes-{k:05}.json")
}

pub(super) fn timing_name(k: u64) -> String {
    format!("episodes-{k:05}.timing.json")
}

/// One record's tally in a sidecar.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TallyEntry {
    /// Record index.
    pub index: u64,
    /// Family code (255 when the scene could not be sampled).
    pub family: u8,
    /// Verified demonstrations.
    pub demos: u64,
    /// Failure reason.
    pub failure: Option<String>,
    /// Scenes redrawn by the Panda unreachable-task rule before this record's.
    #[serde(default)]
    pub rejected_scenes: u64,
    /// The record's AntMaze rollouts (all zero for Panda).
    #[serde(default)]
    pub rollouts: RolloutCounts,
}

/// `episodes-NNNNN.json`: the index entries and tallies of one file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileIndex {
    /// Format version.
    pub format_version: u32,
    /// Domain.
    pub domain: Domain,
    /// MCAP file name.
    pub file: String,
    /// Records of the file (solved or not).
    pub records: [u64; 2],
    /// Solved records.
    pub entries: Vec<IndexEntry>,
    /// Every record's outcome.
    pub tallies: Vec<TallyEntry>,
}

/// `episodes-NNNNN.timing.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FileTiming {
    /// Records in the file.
    pub records: u64,
    /// Wall-clock seconds generating (scenes, solver/rollouts), all threads together.
    pub generate_s: f64,
    /// Seconds rendering and encoding images.
    pub render_s: f64,
    /// Seconds building and writing messages.
    pub write_s: f64,
    /// Seconds each record took on its worker thread (sampling and solving),
    /// in record order.
    #[serde(default)]
    pub record_s: Vec<f64>,
}

pub(super) fn json_bytes<T: Serialize>(v: &T) -> Result<Vec<u8>> {
    let mut b = serde_json::to_vec_pretty(v).map_err(|e| EpisodeWriteError::Encode {
        topic: "json file".into(),
        reason: e.to_string(),
    })?;
    b.push(b'\n');
    Ok(b)
}

pub(super) fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T> {
    let bytes = std::fs::read(path).map_err(io(path))?;
    serde_json::from_slice(&bytes)
        .map_err(|e| EpisodeWriteError::Config(format!("{}: {e}", path.display())))
}

pub(super) fn read_sidecar(dir: &Path, k: u64) -> Result<FileIndex> {
    read_json(&dir.join(sidecar_name(k)))
}

/// `datagen index DIR`: checks that every planned file exists and is intact
/// ([`check_episode_file`]) and merges the sidecars into `index.json` and `summary.json` (both replaced atomically).
pub fn build_index(dir: &Path) -> Result<Summary> {
    let cfg = read_config(dir)?;
    let files: Vec<u64> = (0..cfg.files()).collect();
    let missing: Vec<String> = files
        .iter()
        .filter(|&&k| !dir.join(file_name(k)).exists() || !dir.join(sidecar_name(k)).exists())
        .map(|&k| file_name(k))
        .collect();
    if let Some(first) = missing.first() {
        return Err(EpisodeWriteError::Incomplete {
            dir: dir.to_owned(),
            missing: missing.len(),
            files: files.len(),
            first: first.clone(),
        });
    }
    for &k in &files {
        check_episode_file(&dir.join(file_name(k)))?;
    }
    let mut entries = Vec::new();
    let mut tallies = Vec::new();
    let mut seconds = 0.0;
    let mut record_s = Vec::new();
    for &k in &files {
        let side = read_sidecar(dir, k)?;
        entries.extend(side.entries);
        tallies.extend(side.tallies);
        if let Ok(t) = read_json::<FileTiming>(&dir.join(timing_name(k))) {
            seconds += t.generate_s + t.render_s + t.write_s;
            record_s.extend(t.record_s);
        }
    }
    let index = DatasetIndex {
        format_version: FORMAT_VERSION,
        domain: cfg.domain,
        records: cfg.records,
        records_per_file: cfg.records_per_file,
        files: files.iter().map(|&k| file_name(k)).collect(),
        entries,
    };
    write_file(&dir.join(INDEX_FILE), &json_bytes(&index)?, true)?;
    let summary = Summary::new(
        tallies.into_iter().map(|t| RecordTally {
            family: t.family,
            demos: t.demos,
            failure: t.failure,
            rejected_scenes: t.rejected_scenes,
            rollouts: t.rollouts,
        }),
        &match cfg.domain {
            Domain::Panda => panda::Family::ALL.map(panda::Family::name),
            Domain::Antmaze => antmaze::Family::ALL.map(antmaze::Family::name),
        },
        seconds,
    )
    .with_record_seconds(record_s);
    write_file(&dir.join("summary.json"), &json_bytes(&summary)?, true)?;
    tracing::info!(
        records = summary.records,
        solved = summary.solved,
        "wrote {}",
        dir.join(INDEX_FILE).display()
    );
    Ok(summary)
}
