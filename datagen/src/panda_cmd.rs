//! `datagen --domain panda`: Panda records with verified demonstrations.
//!
//! Writes `DIR/records.jsonl` (one solved record per line: formula, objects,
//! demonstrations) and `DIR/summary.json`, under temporary names renamed on
//! success; existing outputs are never overwritten. MCAP episodes replace the
//! JSON lines in a later version.

use std::fs;
use std::io::{BufWriter, Write};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use vtla_datagen::panda::{self, PandaConfig};

use crate::antmaze_cmd::{GenerateArgs, create_tmp};

/// Runs Panda generation.
pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    let Some(out) = args.out else {
        bail!("--out DIR is required for dataset generation");
    };
    if args.records == 0 {
        bail!("--records must be at least 1");
    }
    if args.jobs == Some(0) {
        bail!("--jobs must be at least 1");
    }
    let mut cfg = PandaConfig::default();
    cfg.solver.keep = args.demos_per_record.max(1);
    fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let (records_file, records_tmp, records_path) = create_tmp(&out, "records.jsonl")?;
    let (summary_file, summary_tmp, summary_path) = create_tmp(&out, "summary.json")?;

    let pb = ProgressBar::new(args.records);
    pb.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} records, {per_sec}, solved {msg} [{elapsed} < {eta}]",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let solved = AtomicU64::new(0);
    let done = AtomicU64::new(0);
    let progress = |ok: bool| {
        let s = solved.fetch_add(u64::from(ok), Ordering::Relaxed) + u64::from(ok);
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        pb.set_message(format!("{:.0}%", 100.0 * s as f64 / d as f64));
        pb.inc(1);
    };
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(j) = args.jobs {
        pool = pool.num_threads(j);
    }
    let pool = pool.build().context("starting the worker pool")?;
    let (outcomes, summary) =
        pool.install(|| panda::generate(&cfg, args.seed, args.records, &progress))?;
    pb.finish_and_clear();

    let mut w = BufWriter::new(records_file);
    for r in outcomes.iter().filter_map(|o| o.record.as_ref()) {
        serde_json::to_writer(&mut w, r).with_context(|| format!("writing {}", records_tmp.display()))?;
        w.write_all(b"\n")?;
    }
    w.flush().with_context(|| format!("writing {}", records_tmp.display()))?;
    serde_json::to_writer_pretty(BufWriter::new(summary_file), &summary)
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
