//! `datagen --domain D --records N --out DIR`: dataset generation front end.
//!
//! [`GenerateArgs`] are shared by both domains; `--domain panda` is handed to
//! `panda_cmd`. For AntMaze, writes `DIR/summary.json` and `DIR/records.jsonl` (AntMaze; one JSON record
//! per line). Files are written under temporary names (`create_new`) and
//! renamed on success; existing outputs are never overwritten.

use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use vtla_datagen::antmaze::{self, GenerateConfig};

/// Which domain to generate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Domain {
    /// Franka Panda tabletop.
    Panda,
    /// MuJoCo-style ant in the large maze.
    Antmaze,
}

/// Dataset generation options (top-level flags of `datagen`).
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// Domain to generate.
    #[arg(long, value_enum)]
    pub domain: Option<Domain>,
    /// Number of records.
    #[arg(long, default_value_t = 100)]
    pub records: u64,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Dataset seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Rollouts per record; each verified one is kept as a demonstration.
    #[arg(long, default_value_t = 1)]
    pub demos_per_record: usize,
}

/// Validated generation settings.
struct GenerateJob {
    cfg: GenerateConfig,
    out: PathBuf,
    jobs: Option<usize>,
}

impl GenerateArgs {
    fn validate(self) -> anyhow::Result<GenerateJob> {
        match self.domain {
            None => bail!("no subcommand and no --domain given (try --domain antmaze, or --help)"),
            Some(Domain::Panda) => {
                bail!(
                    "--domain panda is not implemented yet (the Panda expert solver is a later issue)"
                )
            }
            Some(Domain::Antmaze) => {}
        }
        let Some(out) = self.out else {
            bail!("--out DIR is required for dataset generation");
        };
        if self.records == 0 {
            bail!("--records must be at least 1");
        }
        if self.demos_per_record == 0 {
            bail!("--demos-per-record must be at least 1");
        }
        if self.jobs == Some(0) {
            bail!("--jobs must be at least 1");
        }
        Ok(GenerateJob {
            cfg: GenerateConfig {
                seed: self.seed,
                records: self.records,
                demos_per_record: self.demos_per_record,
                ..GenerateConfig::default()
            },
            out,
            jobs: self.jobs,
        })
    }
}

/// Creates `dir/.name.tmp` (`create_new`) for an output to be renamed to
/// `dir/name`; fails if `dir/name` exists.
pub(crate) fn create_tmp(dir: &Path, name: &str) -> anyhow::Result<(File, PathBuf, PathBuf)> {
    let fin = dir.join(name);
    if fin.exists() {
        bail!("refusing to overwrite existing output {}", fin.display());
    }
    let tmp = dir.join(format!(".{name}.tmp"));
    let f = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .with_context(|| format!("creating {}", tmp.display()))?;
    Ok((f, tmp, fin))
}

/// Runs dataset generation.
pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    if args.domain == Some(Domain::Panda) {
        return crate::panda_cmd::run(args);
    }
    let job = args.validate()?;
    fs::create_dir_all(&job.out).with_context(|| format!("creating {}", job.out.display()))?;
    let (records_file, records_tmp, records_path) = create_tmp(&job.out, "records.jsonl")?;
    let (summary_file, summary_tmp, summary_path) = create_tmp(&job.out, "summary.json")?;

    let pb = ProgressBar::new(job.cfg.records);
    pb.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} records [{elapsed} < {eta}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(j) = job.jobs {
        pool = pool.num_threads(j);
    }
    let pool = pool.build().context("starting the worker pool")?;
    let (outcomes, summary) = pool.install(|| antmaze::generate(&job.cfg, &|| pb.inc(1)));
    pb.finish_and_clear();

    antmaze::write_jsonl(
        BufWriter::new(records_file),
        outcomes.iter().filter_map(|o| o.record.as_ref()),
    )
    .with_context(|| format!("writing {}", records_tmp.display()))?;
    let mut w = BufWriter::new(summary_file);
    serde_json::to_writer_pretty(&mut w, &summary)
        .with_context(|| format!("writing {}", summary_tmp.display()))?;
    w.write_all(b"\n")
        .and_then(|()| w.flush())
        .with_context(|| format!("writing {}", summary_tmp.display()))?;
    fs::rename(&records_tmp, &records_path)
        .with_context(|| format!("renaming to {}", records_path.display()))?;
    fs::rename(&summary_tmp, &summary_path)
        .with_context(|| format!("renaming to {}", summary_path.display()))?;
    tracing::info!(
        solved = summary.solved,
        records = summary.records,
        seconds_per_record = summary.seconds_per_record,
        "wrote {}",
        summary_path.display()
    );
    Ok(())
}
