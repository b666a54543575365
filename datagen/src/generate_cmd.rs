//! `datagen --domain panda|antmaze --records N --out DIR ...` and `datagen index DIR`.
//!
//! Stage 1: clap [`GenerateArgs`] (raw flags, optional `--config FILE.toml`);
//! stage 2: [`GenerateArgs::resolve`] -> a validated [`DatasetConfig`] (file
//! values, then flags) -> [`vtla_datagen::episode::generate`], with an
//! indicatif bar (records/s, solve rate, ETA), and at the end the summary
//! table ([`vtla_datagen::summary::Summary::table`]). Output layout, resume and
//! sharding: `docs/episode-format.md`.

use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use vtla::episode::Domain as EpisodeDomain;
use vtla::exit::Refusal;
use vtla_datagen::episode::{self, DatasetConfig, PaletteChoice, Progress, Shard};

/// How often a run whose stderr is not a terminal logs a progress line.
const PROGRESS_EVERY: Duration = Duration::from_secs(5);

/// A record rate with the decimals it needs: `12 records/s`, `3.4 records/s`,
/// `0.52 records/s`, `0.0061 records/s` (two significant digits below 10).
fn format_rate(per_sec: f64) -> String {
    let decimals = if !per_sec.is_finite() || per_sec <= 0.0 || per_sec >= 10.0 {
        0
    } else {
        // Digits after the point that keep two significant ones.
        (1.0 - per_sec.log10().floor()).max(1.0) as usize
    };
    format!("{per_sec:.decimals$} records/s")
}

/// A domain on the command line (`generate` and `render`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Domain {
    /// Franka Panda tabletop ("custom" and bird's-eye camera views).
    Panda,
    /// MuJoCo-style ant in the large maze (map and targets rasters).
    Antmaze,
}

/// Palettes to render.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PaletteArg {
    /// One colour per identity.
    Unique,
    /// Class colours (Panda) / id mod 6 (AntMaze).
    Legacy,
    /// Both.
    Both,
}

/// Dataset generation options (top-level flags of `datagen`).
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// Domain to generate (or `domain` in --config).
    #[arg(long, value_enum)]
    pub domain: Option<Domain>,
    /// Number of records (default: 100).
    #[arg(long)]
    pub records: Option<u64>,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Dataset seed (default: 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores). Does not change a byte of the output.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Make only the files `k` with `k mod N == I` (cluster array jobs); merge with `datagen index DIR`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
    /// Palettes to render (default: unique).
    #[arg(long, value_enum)]
    pub palette: Option<PaletteArg>,
    /// Image side in pixels, 8..=4096 (default: 128 Panda, 64 AntMaze).
    #[arg(long, value_parser = clap::value_parser!(u32).range(8..=4096))]
    pub resolution: Option<u32>,
    /// Records per MCAP file (default: 256).
    #[arg(long)]
    pub records_per_file: Option<u64>,
    /// Demonstrations to keep per record (Panda solver `keep`, AntMaze rollouts).
    #[arg(long)]
    pub demos_per_record: Option<usize>,
    /// A dataset.toml-style file with defaults (flags override it).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
}

/// Arguments of `datagen index`.
#[derive(Debug, Args)]
pub struct IndexArgs {
    /// Dataset directory whose shards are all complete.
    pub dir: PathBuf,
}

/// The configuration of a `--config FILE.toml` (or the defaults) with
/// `--domain` applied; an error when neither names a domain.
pub fn load_config(
    config: Option<&std::path::Path>,
    domain: Option<Domain>,
) -> anyhow::Result<DatasetConfig> {
    let mut cfg = match config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            toml::from_str::<DatasetConfig>(&text)
                .with_context(|| format!("parsing {}", p.display()))?
        }
        None => DatasetConfig::default(),
    };
    match (domain, config) {
        (Some(Domain::Panda), _) => cfg.domain = EpisodeDomain::Panda,
        (Some(Domain::Antmaze), _) => cfg.domain = EpisodeDomain::Antmaze,
        (None, None) => {
            bail!("no --domain given and no --config naming one (try --domain panda, or --help)")
        }
        (None, Some(_)) => {}
    }
    Ok(cfg)
}

impl GenerateArgs {
    /// Resolves file values and flags into a validated configuration.
    fn resolve(&self) -> anyhow::Result<(DatasetConfig, PathBuf)> {
        let mut cfg = load_config(self.config.as_deref(), self.domain)?;
        let Some(out) = self.out.clone() else {
            bail!("--out DIR is required for dataset generation");
        };
        if let Some(r) = self.records {
            cfg.records = r;
        }
        if let Some(s) = self.seed {
            cfg.seed = s;
        }
        if let Some(p) = self.palette {
            cfg.palette = match p {
                PaletteArg::Unique => PaletteChoice::Unique,
                PaletteArg::Legacy => PaletteChoice::Legacy,
                PaletteArg::Both => PaletteChoice::Both,
            };
        }
        if let Some(r) = self.resolution {
            cfg.resolution = r;
        }
        if let Some(r) = self.records_per_file {
            cfg.records_per_file = r;
        }
        if let Some(d) = self.demos_per_record {
            cfg.panda.solver.keep = d;
            cfg.antmaze.demos_per_record = d;
        }
        cfg.resolution = cfg.resolution();
        if self.jobs == Some(0) {
            bail!("--jobs must be at least 1");
        }
        cfg.validate().context("checking the configuration")?;
        Ok((cfg, out))
    }
}

/// Runs dataset generation.
pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    // Everything checked before generation is the input's fault (exit 2).
    let (cfg, out) = args.resolve().map_err(Refusal::new)?;
    episode::prepare(&out, &cfg)
        .with_context(|| format!("preparing {}", out.display()))
        .map_err(Refusal::new)?;
    let shard = args.shard.unwrap_or_default();
    let total: u64 = (0..cfg.files())
        .filter(|k| k % shard.count == shard.index)
        .map(|k| {
            let r = cfg.file_records(k);
            r.end - r.start
        })
        .sum();
    // On a terminal: a bar. Otherwise (log file, pipe, batch job) the bar is
    // hidden, so a line is logged every PROGRESS_EVERY instead.
    let terminal = std::io::stderr().is_terminal();
    let pb = if terminal {
        ProgressBar::new(total)
    } else {
        ProgressBar::hidden()
    };
    pb.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} records, {msg} [{elapsed} < {eta}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let solved = AtomicU64::new(0);
    let done = AtomicU64::new(0);
    let started = Instant::now();
    let last_line = Mutex::new(Instant::now());
    let progress = |p: Progress| {
        let (n, s) = match p {
            Progress::Resumed { records, solved } => {
                pb.reset_eta();
                (records, solved)
            }
            Progress::Record { solved } => (1, u64::from(solved)),
        };
        let s = solved.fetch_add(s, Ordering::Relaxed) + s;
        let d = done.fetch_add(n, Ordering::Relaxed) + n;
        let status = format!(
            "{}, solved {:.0}%",
            format_rate(pb.per_sec()),
            100.0 * s as f64 / d.max(1) as f64
        );
        pb.inc(n);
        if terminal {
            pb.set_message(status);
        } else if let Ok(mut last) = last_line.lock()
            && (last.elapsed() >= PROGRESS_EVERY || d == total)
        {
            *last = Instant::now();
            tracing::info!(
                "{d}/{total} records, {status}, {:.0} s elapsed",
                started.elapsed().as_secs_f64()
            );
        }
    };
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(j) = args.jobs {
        pool = pool.num_threads(j);
    }
    let pool = pool.build().context("starting the worker pool")?;
    let t0 = Instant::now();
    let report = pool
        .install(|| episode::generate(&out, &cfg, shard, &progress))
        .with_context(|| format!("generating the dataset in {}", out.display()))?;
    pb.finish_and_clear();
    let t = &report.timing;
    let busy = t.generate_s + t.render_s + t.write_s;
    tracing::info!(
        files_written = report.files_written,
        files_kept = report.files_resumed,
        seconds = t0.elapsed().as_secs_f64(),
        render_share = if busy > 0.0 { t.render_s / busy } else { 0.0 },
        write_share = if busy > 0.0 { t.write_s / busy } else { 0.0 },
        "done"
    );
    if let Some(s) = &report.summary {
        eprintln!("{}", s.table(t0.elapsed().as_secs_f64()));
    }
    match report.summary {
        Some(s) => tracing::info!(
            records = s.records,
            solved = s.solved,
            demos = s.demos,
            "dataset complete: {}",
            out.join("index.json").display()
        ),
        None => tracing::info!(
            "shard done; run `datagen index {}` once every shard has finished",
            out.display()
        ),
    }
    Ok(())
}

/// Runs `datagen index DIR`.
pub fn run_index(args: IndexArgs) -> anyhow::Result<()> {
    let s = episode::build_index(&args.dir)
        .with_context(|| format!("building the index of {}", args.dir.display()))?;
    tracing::info!(
        records = s.records,
        solved = s.solved,
        "wrote {}",
        args.dir.join("index.json").display()
    );
    eprintln!("{}", s.table(s.seconds_per_record * s.records as f64));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::format_rate;

    #[test]
    fn regress_rate_has_sensible_decimals() {
        assert_eq!(format_rate(123.456), "123 records/s");
        assert_eq!(format_rate(12.34), "12 records/s");
        assert_eq!(format_rate(3.4567), "3.5 records/s");
        assert_eq!(format_rate(0.5234), "0.52 records/s");
        assert_eq!(format_rate(0.061234), "0.061 records/s");
        assert_eq!(format_rate(0.0), "0 records/s");
    }
}
