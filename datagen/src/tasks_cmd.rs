//! `datagen tasks --domain panda|antmaze --records N [--seed S] [--config F]
//! [--out FILE.jsonl] [--jobs J]`: the sampled scene and task of every record,
//! one JSON object a line in index order ([`vtla_datagen::task_list::TaskLine`]),
//! without solving, simulating or rendering.
//!
//! The records, seed and `[panda.scene]` come from `--config` (a
//! dataset.toml-style file) and the flags, as for generation, so the same
//! flags list exactly the tasks `datagen` would try to solve. Output goes to
//! stdout, or to `--out` (written to a temporary name and renamed when
//! complete; an existing file is not overwritten).

use std::io::{BufWriter, Write};
use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::Args;
use rayon::prelude::*;
use vtla::episode::Domain as EpisodeDomain;
use vtla_datagen::antmaze::Maze;
use vtla_datagen::panda::{PandaSolver, Skeleton};
use vtla_datagen::task_list::{TaskLine, antmaze_line, panda_line};

use crate::generate_cmd::{Domain, load_config};

/// Records sampled in parallel before they are written.
const CHUNK: u64 = 4096;

/// Arguments of `datagen tasks`.
#[derive(Debug, Args)]
pub struct TasksArgs {
    /// Domain to list (or `domain` in --config).
    #[arg(long, value_enum)]
    pub domain: Option<Domain>,
    /// Number of records (default: 100, or `records` in --config).
    #[arg(long)]
    pub records: Option<u64>,
    /// Dataset seed (default: 0, or `seed` in --config).
    #[arg(long)]
    pub seed: Option<u64>,
    /// A dataset.toml-style file (flags override it).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Write the JSON lines to this new file instead of stdout.
    #[arg(long, value_name = "FILE.jsonl")]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores). Does not change a byte of the output.
    #[arg(long)]
    pub jobs: Option<usize>,
}

/// Runs `datagen tasks`.
pub fn run(args: TasksArgs) -> anyhow::Result<()> {
    let mut cfg = load_config(args.config.as_deref(), args.domain)?;
    if let Some(r) = args.records {
        cfg.records = r;
    }
    if let Some(s) = args.seed {
        cfg.seed = s;
    }
    if args.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    cfg.validate().context("checking the configuration")?;
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(j) = args.jobs {
        pool = pool.num_threads(j);
    }
    let pool = pool.build().context("starting the worker pool")?;

    let line: Box<dyn Fn(u64) -> TaskLine + Sync> = match cfg.domain {
        EpisodeDomain::Panda => {
            let solver = PandaSolver::new().context("loading the Panda model")?;
            let skeleton = Skeleton::panda_q0().context("loading the Panda model")?;
            let scene = cfg.panda.scene.clone();
            let seed = cfg.seed;
            Box::new(move |i| panda_line(&solver, &skeleton, &scene, seed, i))
        }
        EpisodeDomain::Antmaze => {
            let maze = Maze::large();
            let seed = cfg.seed;
            Box::new(move |i| antmaze_line(&maze, seed, i))
        }
    };

    let write_all = |w: &mut dyn Write| -> anyhow::Result<()> {
        let mut start = 0;
        while start < cfg.records {
            let end = (start + CHUNK).min(cfg.records);
            let lines: Vec<String> = pool.install(|| {
                (start..end)
                    .into_par_iter()
                    .map(|i| serde_json::to_string(&line(i)))
                    .collect::<Result<_, _>>()
            })?;
            for l in lines {
                writeln!(w, "{l}")?;
            }
            start = end;
        }
        w.flush()?;
        Ok(())
    };

    match &args.out {
        None => {
            let stdout = std::io::stdout();
            write_all(&mut BufWriter::new(stdout.lock())).context("writing to stdout")?;
        }
        Some(path) => {
            if path.exists() {
                bail!("{} exists; not overwriting it", path.display());
            }
            let file_name = path
                .file_name()
                .with_context(|| format!("--out needs a file name: {}", path.display()))?;
            let mut tmp_name = std::ffi::OsString::from(".");
            tmp_name.push(file_name);
            tmp_name.push(".tmp");
            let tmp = path.with_file_name(tmp_name);
            let file = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&tmp)
                .with_context(|| format!("creating {}", tmp.display()))?;
            let mut w = BufWriter::new(file);
            if let Err(e) = write_all(&mut w) {
                drop(w);
                // Best effort: the error being reported is the write's.
                let _ = std::fs::remove_file(&tmp);
                return Err(e.context(format!("writing {}", tmp.display())));
            }
            drop(w);
            std::fs::rename(&tmp, path)
                .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
            tracing::info!(records = cfg.records, "wrote {}", path.display());
        }
    }
    Ok(())
}
