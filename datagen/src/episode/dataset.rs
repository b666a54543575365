//! [`DatasetConfig`] and the dataset driver: plan files, pick a shard,
//! resume complete files, generate the rest, write sidecars, merge the index.
//!
//! Layout of a dataset directory `DIR`:
//! - `dataset.toml`: the resolved [`DatasetConfig`] (a rerun with another
//!   configuration is refused with [`EpisodeWriteError::ConfigMismatch`]);
//! - `episodes-NNNNN.mcap`: records `[N * records_per_file, (N + 1) * records_per_file)`;
//!   file `N` belongs to shard `N mod count`;
//! - `episodes-NNNNN.json`: the file's [`FileIndex`] (written before the MCAP
//!   file is published; a file is complete iff its `.mcap` exists);
//! - `episodes-NNNNN.timing.json`: wall-clock seconds of the file (the only
//!   non-deterministic files besides `summary.json`);
//! - a rerun keeps each existing `.mcap` that [`check_episode_file`] finds
//!   intact and makes a damaged one again (the same bytes as a clean run);
//! - `index.json` ([`vtla::episode::DatasetIndex`]) and `summary.json`,
//!   rebuilt (atomically replaced) whenever every file is complete.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use vtla::episode::INDEX_FILE;
use vtla::episode::format::{DatasetIndex, Domain, FORMAT_VERSION, IndexEntry, split_of};
use vtla::palette::Palette;

use super::antmaze::{AntEpisodes, formula_id};
use super::check::check_episode_file;
use super::error::{EpisodeWriteError, Result, io};
use super::panda::{PandaEpisodes, StageTimes, serde_name};
use super::writer::{EpisodeWriter, write_file};
use crate::antmaze::{self, FollowerParams, GaitParams, GenerateConfig, Maze};
use crate::panda::{self, PandaConfig, PandaSolver, Skeleton};
use crate::summary::{RecordTally, RolloutCounts, Summary};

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

/// File name of episode file `k`.
pub fn file_name(k: u64) -> String {
    format!("episodes-{k:05}.mcap")
}

fn sidecar_name(k: u64) -> String {
    format!("episodes-{k:05}.json")
}

fn timing_name(k: u64) -> String {
    format!("episodes-{k:05}.timing.json")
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

/// Progress events for the binary's bar.
#[derive(Clone, Copy, Debug)]
pub enum Progress {
    /// Complete files were kept: `records` records, `solved` with demonstrations.
    Resumed {
        /// Records kept.
        records: u64,
        /// Of which solved.
        solved: u64,
    },
    /// One record generated.
    Record {
        /// It has a demonstration.
        solved: bool,
    },
}

/// What [`generate`] did.
#[derive(Clone, Debug, Default)]
pub struct RunReport {
    /// Files written by this run.
    pub files_written: u64,
    /// Files kept from an earlier run.
    pub files_resumed: u64,
    /// Timing totals of the files written.
    pub timing: FileTiming,
    /// Whether every file exists (then `index.json` and `summary.json` were written).
    pub complete: bool,
    /// The summary, when complete.
    pub summary: Option<Summary>,
}

/// Checks or writes `dir/dataset.toml`.
fn check_config(dir: &Path, cfg: &DatasetConfig) -> Result<()> {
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

fn failure_name<T: Serialize>(f: &T) -> String {
    serde_name(f)
}

/// Generates (this shard of) the dataset of `cfg` into `dir`, in rayon's
/// current pool, keeping files that already exist.
pub fn generate(
    dir: &Path,
    cfg: &DatasetConfig,
    shard: Shard,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<RunReport> {
    cfg.validate()?;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    check_config(dir, cfg)?;
    let mut report = RunReport::default();
    let palettes = cfg.palette.palettes();
    let mut panda_state: Option<(PandaSolver, Skeleton, PandaEpisodes)> = None;
    let mut ant_state: Option<(Maze, AntEpisodes)> = None;
    for k in (0..cfg.files()).filter(|k| k % shard.count == shard.index) {
        let path = dir.join(file_name(k));
        let range = cfg.file_records(k);
        if path.exists()
            && let Err(e) = check_episode_file(&path)
        {
            // Regenerated from scratch: the same bytes as a clean run.
            tracing::warn!(file = %file_name(k), error = %e, "damaged episode file; making it again");
            for p in [
                path.clone(),
                dir.join(sidecar_name(k)),
                dir.join(timing_name(k)),
            ] {
                if p.exists() {
                    std::fs::remove_file(&p).map_err(io(&p))?;
                }
            }
        }
        if path.exists() {
            let side = read_sidecar(dir, k)?;
            progress(Progress::Resumed {
                records: range.end - range.start,
                solved: side.entries.len() as u64,
            });
            report.files_resumed += 1;
            tracing::info!(file = %file_name(k), "kept complete file");
            continue;
        }
        let mut tallies = Vec::new();
        let mut entries = Vec::new();
        let mut timing = FileTiming {
            records: range.end - range.start,
            ..FileTiming::default()
        };
        let mut w = EpisodeWriter::builder(cfg.domain).create(&path)?;
        let file = FileRecords {
            k,
            window_ns: cfg.domain.window_ns(),
            tallies: &mut tallies,
            entries: &mut entries,
            timing: &mut timing,
        };
        match cfg.domain {
            Domain::Panda => {
                if panda_state.is_none() {
                    panda_state = Some((
                        PandaSolver::new()?,
                        Skeleton::panda_q0()?,
                        PandaEpisodes::new(cfg.resolution(), palettes.clone())?,
                    ));
                }
                let Some((solver, skeleton, episodes)) = panda_state.as_mut() else {
                    continue;
                };
                let (solver, skeleton): (&PandaSolver, &Skeleton) = (solver, skeleton);
                let outcomes = generate_timed(range.clone(), file.timing, progress, |i| {
                    let o = panda::generate_record(solver, skeleton, &cfg.panda, cfg.seed, i);
                    let solved = o.record.is_some();
                    (o, solved)
                });
                file.write(
                    &mut w,
                    &outcomes,
                    |o| TallyEntry {
                        index: o.index,
                        family: o.family.map_or(u8::MAX, panda::Family::code),
                        demos: o.record.as_ref().map_or(0, |r| r.demos.len() as u64),
                        failure: o.failure.clone(),
                        rejected_scenes: u64::from(o.rejected_scenes),
                        rollouts: RolloutCounts::default(),
                    },
                    |o| o.record.as_ref(),
                    |r| Written {
                        index: r.index,
                        formula_id: r.formula_id.clone(),
                        family: u32::from(r.family_code),
                        demos: r.demos.len() as u32,
                    },
                    |w, r, robot_ns| {
                        if let Some(ns) = robot_ns {
                            episodes.write_robot(w, ns)?;
                        }
                        episodes.write_record(w, r, cfg.seed)
                    },
                )?;
            }
            Domain::Antmaze => {
                if ant_state.is_none() {
                    ant_state = Some((
                        Maze::large(),
                        AntEpisodes::new(cfg.resolution(), palettes.clone())?,
                    ));
                }
                let Some((maze, episodes)) = ant_state.as_mut() else {
                    continue;
                };
                let gcfg = GenerateConfig {
                    seed: cfg.seed,
                    records: cfg.records,
                    demos_per_record: cfg.antmaze.demos_per_record,
                    rollouts_per_record: cfg.antmaze.rollouts_per_record,
                    gait: cfg.antmaze.gait.clone(),
                    follower: cfg.antmaze.follower.clone(),
                };
                let maze: &Maze = maze;
                let outcomes = generate_timed(range.clone(), file.timing, progress, |i| {
                    let o = antmaze::generate_record(maze, &gcfg, i);
                    let solved = o.record.is_some();
                    (o, solved)
                });
                file.write(
                    &mut w,
                    &outcomes,
                    |o| TallyEntry {
                        index: o.index,
                        family: o.family.code() as u8,
                        demos: o.record.as_ref().map_or(0, |r| r.demos.len() as u64),
                        failure: o.failure.as_ref().map(failure_name),
                        rejected_scenes: 0,
                        rollouts: o.rollouts,
                    },
                    |o| o.record.as_ref(),
                    |r| Written {
                        index: r.index,
                        formula_id: formula_id(&r.formula),
                        family: r.family_code,
                        demos: r.demos.len() as u32,
                    },
                    |w, r, robot_ns| {
                        if let Some(ns) = robot_ns {
                            episodes.write_robot(w, ns)?;
                        }
                        episodes.write_record(w, r)
                    },
                )?;
            }
        }
        let side = FileIndex {
            format_version: FORMAT_VERSION,
            domain: cfg.domain,
            file: file_name(k),
            records: [range.start, range.end],
            entries,
            tallies,
        };
        let side_path = dir.join(sidecar_name(k));
        write_file(&side_path, &json_bytes(&side)?, true)?;
        let t_fin = Instant::now();
        w.finish()?;
        timing.write_s += t_fin.elapsed().as_secs_f64();
        let tp = dir.join(timing_name(k));
        write_file(&tp, &json_bytes(&timing)?, true)?;
        tracing::info!(file = %file_name(k), records = timing.records, generate_s = timing.generate_s, render_s = timing.render_s, write_s = timing.write_s, "wrote episode file");
        report.files_written += 1;
        report.timing.records += timing.records;
        report.timing.generate_s += timing.generate_s;
        report.timing.render_s += timing.render_s;
        report.timing.write_s += timing.write_s;
    }
    let complete = (0..cfg.files()).all(|k| dir.join(file_name(k)).exists());
    report.complete = complete;
    if complete {
        report.summary = Some(build_index(dir)?);
    }
    Ok(report)
}

/// Generates the records of `range` in rayon's current pool (outcomes in
/// index order whatever the thread count), timing each on its worker thread
/// into `timing`. `make` returns the outcome and whether it is solved.
fn generate_timed<O: Send>(
    range: std::ops::Range<u64>,
    timing: &mut FileTiming,
    progress: &(dyn Fn(Progress) + Sync),
    make: impl Fn(u64) -> (O, bool) + Sync,
) -> Vec<O> {
    let t_gen = Instant::now();
    let timed: Vec<(O, f64)> = range
        .into_par_iter()
        .map(|i| {
            let t = Instant::now();
            let (o, solved) = make(i);
            progress(Progress::Record { solved });
            (o, t.elapsed().as_secs_f64())
        })
        .collect();
    timing.generate_s = t_gen.elapsed().as_secs_f64();
    let (outcomes, seconds): (Vec<O>, Vec<f64>) = timed.into_iter().unzip();
    timing.record_s = seconds;
    outcomes
}

/// What the index needs of one written record.
struct Written {
    index: u64,
    formula_id: String,
    family: u32,
    demos: u32,
}

/// The per-file accumulators the writing loop fills.
struct FileRecords<'a> {
    k: u64,
    window_ns: u64,
    tallies: &'a mut Vec<TallyEntry>,
    entries: &'a mut Vec<IndexEntry>,
    timing: &'a mut FileTiming,
}

impl FileRecords<'_> {
    /// Writes the solved `outcomes` (those with a `record`) into `w` in index
    /// order and records every outcome's tally and every written record's
    /// index entry. `write_record` gets the start time for the robot geometry
    /// with the first written record (`None` after it).
    fn write<O, R>(
        self,
        w: &mut EpisodeWriter,
        outcomes: &[O],
        tally: impl Fn(&O) -> TallyEntry,
        record: impl Fn(&O) -> Option<&R>,
        written: impl Fn(&R) -> Written,
        mut write_record: impl FnMut(&mut EpisodeWriter, &R, Option<u64>) -> Result<StageTimes>,
    ) -> Result<()> {
        let mut robot_pending = true;
        for o in outcomes {
            self.tallies.push(tally(o));
            let Some(rec) = record(o) else {
                continue;
            };
            let r = written(rec);
            let start_ns = r.index * self.window_ns;
            let robot_ns = std::mem::take(&mut robot_pending).then_some(start_ns);
            let t = write_record(w, rec, robot_ns)?;
            self.timing.render_s += t.render.as_secs_f64();
            self.timing.write_s += t.write.as_secs_f64();
            self.entries.push(IndexEntry {
                record: r.index,
                file: file_name(self.k),
                start_ns,
                end_ns: start_ns + self.window_ns,
                split: split_of(&r.formula_id).to_owned(),
                formula_id: r.formula_id,
                family: r.family,
                demos: r.demos,
            });
        }
        Ok(())
    }
}

fn json_bytes<T: Serialize>(v: &T) -> Result<Vec<u8>> {
    let mut b = serde_json::to_vec_pretty(v).map_err(|e| EpisodeWriteError::Encode {
        topic: "json file".into(),
        reason: e.to_string(),
    })?;
    b.push(b'\n');
    Ok(b)
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T> {
    let bytes = std::fs::read(path).map_err(io(path))?;
    serde_json::from_slice(&bytes)
        .map_err(|e| EpisodeWriteError::Config(format!("{}: {e}", path.display())))
}

fn read_sidecar(dir: &Path, k: u64) -> Result<FileIndex> {
    read_json(&dir.join(sidecar_name(k)))
}

/// Reads `dir/dataset.toml`.
pub fn read_config(dir: &Path) -> Result<DatasetConfig> {
    let path = dir.join("dataset.toml");
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    toml::from_str(&text).map_err(|e| EpisodeWriteError::Config(format!("{}: {e}", path.display())))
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

/// The episode files of a dataset directory.
pub fn episode_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let cfg = read_config(dir)?;
    Ok((0..cfg.files()).map(|k| dir.join(file_name(k))).collect())
}
