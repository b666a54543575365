//! [`DatasetConfig`] (`dataset.toml`: domain, records, seed, files, palette,
//! resolution and the per-domain settings, with the [`GENERATOR_REVISION`]),
//! [`Shard`] (which files a run makes) and the check that a rerun uses the
//! same configuration as the directory it resumes.

use std::path::Path;

use serde::{Deserialize, Serialize};
use vtla::episode::format::{Domain, FORMAT_VERSION};
use vtla::palette::Palette;

use super::error::{EpisodeWriteError, Result, io};
use super::writer::write_file;
use crate::antmaze::{FollowerParams, GaitParams, GenerateConfig};
use crate::panda::PandaConfig;

/// Which palettes are rendered.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PaletteChoice {
    /// One colour per identity (default).
    #[default]
    Unique,
    /// Class colours (Panda) / id mod 6 (AntMaze).
    Legacy,
    /// Both (images on two topics per view).
    Both,
}

impl PaletteChoice {
    /// The palettes, the first one drawn in the 3D scene.
    pub fn palettes(self) -> Vec<Palette> {
        match self {
            PaletteChoice::Unique => vec![Palette::Unique],
            PaletteChoice::Legacy => vec![Palette::Legacy],
            PaletteChoice::Both => vec![Palette::Unique, Palette::Legacy],
        }
    }
}

/// AntMaze settings of a dataset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AntSettings {
    /// Verified demonstrations wanted per record (default: 2).
    pub demos_per_record: usize,
    /// Most rollouts run for one record (default: 4).
    pub rollouts_per_record: usize,
    /// The ant's gait pattern generator (`[antmaze.gait]`).
    pub gait: GaitParams,
    /// The waypoint follower (`[antmaze.follower]`).
    pub follower: FollowerParams,
}

impl Default for AntSettings {
    fn default() -> Self {
        AntSettings {
            demos_per_record: 2,
            rollouts_per_record: 4,
            gait: GaitParams::default(),
            follower: FollowerParams::default(),
        }
    }
}

/// Revision of the generators (scene and task samplers, expert solvers,
/// renderers): bumped by every change that makes datagen write different
/// records for the same config, so that resuming a dataset made by another
/// revision is refused instead of mixing the two. Revision 2: the Panda
/// solver's clear-posture search for obstructed targets. Revision 3: the
/// Panda unreachable-task scene rule (`panda.scene.reject_unreachable_tasks`).
/// Revision 4: everything below, in one step from revision 3:
/// - episode format 2 (viewer-safe JSON schemas, finite plotted robustness
///   with an `inf` flag, Panda demonstrations store `ee` and `hand_axis`);
/// - the Panda collision geometry is the convex hulls of franka_ros'
///   collision meshes, verification keeps 1 mm of clearance, a record keeps
///   only demonstrations that differ by `MIN_DEMO_DIFFERENCE`, and `table_z`
///   is no longer a setting;
/// - Panda obstacles over the whole table, every object redrawn on its own
///   (no scene restarts), the obstacle count never redrawn;
/// - the Panda solver retires stalled candidates and gives up on a record
///   whose best robustness stops rising (`panda.solver.stall_checks`, `patience`).
///
/// Revision 5: AntMaze at the reference's scale: a faster gait (CMA-ES
/// tuned, standing gains), a follower that brakes before turns and holds at
/// the goal, the reference's route limits and depth-2 and/or trees, the
/// key-door goal at the end of a random walk, start noise +-1 m, falls and
/// stuck rollouts rejected, two demonstrations per record and up to four
/// rollouts (`antmaze.rollouts_per_record`).
pub const GENERATOR_REVISION: u32 = 5;

/// The resolved configuration of a dataset (`dataset.toml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatasetConfig {
    /// Episode format version (default: the current one).
    pub format_version: u32,
    /// Generator revision (default: the current [`GENERATOR_REVISION`]).
    pub generator_revision: u32,
    /// Domain (default: panda).
    pub domain: Domain,
    /// Records (default: 100).
    pub records: u64,
    /// Dataset seed (default: 0).
    pub seed: u64,
    /// Records per MCAP file (default: 256).
    pub records_per_file: u64,
    /// Palettes (default: unique).
    pub palette: PaletteChoice,
    /// Image side in pixels; 0 = the domain's default (128 Panda views, 64
    /// AntMaze rasters) (default: 0; the CLI writes the resolved value).
    pub resolution: u32,
    /// Panda scene and solver settings.
    pub panda: PandaConfig,
    /// AntMaze settings.
    pub antmaze: AntSettings,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        DatasetConfig {
            format_version: FORMAT_VERSION,
            generator_revision: GENERATOR_REVISION,
            domain: Domain::Panda,
            records: 100,
            seed: 0,
            records_per_file: 256,
            palette: PaletteChoice::Unique,
            resolution: 0,
            panda: PandaConfig::default(),
            antmaze: AntSettings::default(),
        }
    }
}

impl DatasetConfig {
    /// The AntMaze generator's settings of this dataset (`[antmaze]`, seed,
    /// records).
    pub fn antmaze_generate_config(&self) -> GenerateConfig {
        GenerateConfig {
            seed: self.seed,
            records: self.records,
            demos_per_record: self.antmaze.demos_per_record,
            rollouts_per_record: self.antmaze.rollouts_per_record,
            gait: self.antmaze.gait.clone(),
            follower: self.antmaze.follower.clone(),
        }
    }

    /// Checks the versions and the range of every number (the first value
    /// out of range is an [`EpisodeWriteError::ConfigValue`] naming its key).
    pub fn validate(&self) -> Result<()> {
        let bad = |m: &str| Err(EpisodeWriteError::Config(m.to_owned()));
        if self.format_version != FORMAT_VERSION {
            return bad("format_version must be the current episode format version");
        }
        if self.generator_revision != GENERATOR_REVISION {
            return bad(
                "generator_revision must be the current one (a dataset made by another datagen revision cannot be extended)",
            );
        }
        super::config_check::check_numbers(self)
    }

    /// The image side in pixels, the domain's default when `resolution` is 0.
    pub fn resolution(&self) -> u32 {
        match (self.resolution, self.domain) {
            (0, Domain::Panda) => 128,
            (0, Domain::Antmaze) => 64,
            (r, _) => r,
        }
    }

    /// Number of files.
    pub fn files(&self) -> u64 {
        self.records.div_ceil(self.records_per_file)
    }

    /// Records of file `k`.
    pub fn file_records(&self, k: u64) -> std::ops::Range<u64> {
        let a = k * self.records_per_file;
        a..(a + self.records_per_file).min(self.records)
    }

    /// The TOML text written to `dataset.toml`.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| EpisodeWriteError::Config(e.to_string()))
    }
}

/// `--shard I/N`: this process makes files `k` with `k mod N == I`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// `I`, `0..N`.
    pub index: u64,
    /// `N`, at least 1.
    pub count: u64,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| format!("expected I/N, got {s:?}"))?;
        let index: u64 = i
            .trim()
            .parse()
            .map_err(|e| format!("shard index {i:?}: {e}"))?;
        let count: u64 = n
            .trim()
            .parse()
            .map_err(|e| format!("shard count {n:?}: {e}"))?;
        if count == 0 || index >= count {
            return Err(format!("shard {index}/{count}: need 0 <= I < N"));
        }
        Ok(Shard { index, count })
    }
}

/// Checks or writes `dir/dataset.toml`.
pub(super) fn check_config(dir: &Path, cfg: &DatasetConfig) -> Result<()> {
    let path = dir.join("dataset.toml");
    let text = cfg.to_toml()?;
    if path.exists() {
        let old = std::fs::read_to_string(&path).map_err(io(&path))?;
        if old != text {
            let diff = old
                .lines()
                .zip(text.lines())
                .find(|(a, b)| a != b)
                .map(|(a, b)| format!("existing `{a}`, requested `{b}`"))
                .unwrap_or_else(|| "different length".into());
            return Err(EpisodeWriteError::ConfigMismatch { path, diff });
        }
        return Ok(());
    }
    match write_file(&path, text.as_bytes(), false) {
        // Another shard wrote it first: it must be identical.
        Err(EpisodeWriteError::Exists(_)) => check_config(dir, cfg),
        r => r,
    }
}

/// Reads `dir/dataset.toml`.
pub fn read_config(dir: &Path) -> Result<DatasetConfig> {
    let path = dir.join("dataset.toml");
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    toml::from_str(&text).map_err(|e| EpisodeWriteError::Config(format!("{}: {e}", path.display())))
}
