//! The dataset driver, [`generate`]: plan the files, pick a shard, resume
//! complete files, generate the rest in parallel, write each file with its
//! sidecars, and merge the index when every file exists.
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

use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use vtla::episode::format::{Domain, FORMAT_VERSION, IndexEntry, split_of};

use super::antmaze::AntEpisodes;
use super::check::check_episode_file;
use super::config::*;
use super::error::{Result, io};
use super::index::*;
use super::panda::{PandaEpisodes, StageTimes};
use super::writer::{EpisodeWriter, write_file};
use crate::antmaze::{self, Maze};
use crate::panda::{self, PandaSolver, Skeleton};
use crate::summary::{RolloutCounts, Summary};
use vtla::episode::formula_id;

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

/// The checks [`generate`] makes before any work: `cfg`'s ranges, the
/// directory `dir` (made when missing) and its `dataset.toml` (written, or
/// compared with `cfg` when resuming). Idempotent; the `datagen` binary calls
/// it first so that a refusal is told apart from a failure during generation.
pub fn prepare(dir: &Path, cfg: &DatasetConfig) -> Result<()> {
    cfg.validate()?;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    check_config(dir, cfg)
}

/// Generates (this shard of) the dataset of `cfg` into `dir`, in rayon's
/// current pool, keeping files that already exist.
pub fn generate(
    dir: &Path,
    cfg: &DatasetConfig,
    shard: Shard,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<RunReport> {
    prepare(dir, cfg)?;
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
                        failure: o.failure.as_ref().map(panda::Failure::key),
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
                let gcfg = cfg.antmaze_generate_config();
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
                        family: o.family.code(),
                        demos: o.record.as_ref().map_or(0, |r| r.demos.len() as u64),
                        failure: o.failure.map(antmaze::Failure::key),
                        rejected_scenes: 0,
                        rollouts: o.rollouts,
                    },
                    |o| o.record.as_ref(),
                    |r| Written {
                        index: r.index,
                        formula_id: formula_id(&r.formula),
                        family: u32::from(r.family_code),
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
