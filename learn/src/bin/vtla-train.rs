//! `vtla-train`: trains a Vision-TL-Action model (or a baseline) from
//! datagen episodes, and samples candidate trajectories from a trained run.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use vtla::episode::Dataset;
use vtla_learn::cli::{self, Progress};
use vtla_learn::config::{ModelKind, Preset, RunConfig};
use vtla_learn::data::layout::PANDA;
use vtla_learn::data::{EpisodeTensors, TrajectoryLayout};
use vtla_learn::train::{self, Event, TrainOptions, cache_spec};
use vtla_learn::{DeviceChoice, Policy};

/// Train Vision-TL-Action models and their baselines from datagen episodes.
///
/// `vtla-train --data DIR --out RUN` trains the paper's model with the
/// paper's defaults (`--preset small` for a 2-core CPU). RUN receives
/// `config.toml` (everything resolved), `checkpoints/` (safetensors, loadable
/// with `safetensors.torch.load_file`) and `metrics.jsonl`. Rerunning the same
/// command resumes from the last checkpoint; a RUN made with another config
/// is refused.
///
/// Examples:
///   vtla-train --data data/panda --out runs/panda-small --preset small
///   vtla-train --data data/panda --out runs/oracle --model oracle --steps 2000
///   vtla-train sample --run runs/panda-small --data data/panda --record 3 --k 16
#[derive(Debug, Parser)]
#[command(
    name = "vtla-train",
    version,
    verbatim_doc_comment,
    term_width = 0,
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    train: TrainArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Write K candidate trajectories of one record as JSON.
    Sample(SampleArgs),
    /// Plot the loss curves of one or more runs (metrics.jsonl) as a PNG.
    Plot(PlotArgs),
}

#[derive(Debug, Args)]
struct PlotArgs {
    /// Run directories (one line each; label = the directory name).
    #[arg(long = "run", required = true)]
    runs: Vec<PathBuf>,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    /// Figure title.
    #[arg(long, default_value = "training loss")]
    title: String,
}

#[derive(Debug, Args)]
struct TrainArgs {
    /// Dataset directory (datagen output with index.json).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Run directory to create or resume.
    #[arg(long)]
    out: Option<PathBuf>,
    /// TOML file overriding any config field (see the crate docs of vtla_learn::config).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Starting preset: paper (the defaults, for a GPU) or small (2-core CPU).
    #[arg(long, value_enum, default_value = "paper")]
    preset: Preset,
    /// Model: vtla (the paper's), oracle (exact geometry, no images) or fusion.
    #[arg(long, value_enum, default_value = "vtla")]
    model: ModelKind,
    /// Length of the main stage in optimiser steps; the later stages keep
    /// theirs (the run prints the breakdown first, e.g. `main 30 + adapt 4`).
    #[arg(long, conflicts_with = "epochs")]
    steps: Option<u64>,
    /// Length of the main stage in epochs.
    #[arg(long)]
    epochs: Option<f64>,
    /// Device: cpu, cuda, or auto (CUDA when libtorch finds a GPU).
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceChoice,
    /// Seed of every random draw.
    #[arg(long)]
    seed: Option<u64>,
    /// Print the resolved config's parameter counts per part as JSON and exit
    /// (nothing is trained or written).
    #[arg(long)]
    dry_run: bool,
    /// Stop after this many steps in total (with a checkpoint), as if interrupted.
    #[arg(long, hide = true)]
    stop_after: Option<u64>,
}

#[derive(Debug, Args)]
struct SampleArgs {
    /// Run directory (its latest checkpoint) or a checkpoint file.
    #[arg(long)]
    run: PathBuf,
    /// Dataset directory holding the record.
    #[arg(long)]
    data: PathBuf,
    /// Record index.
    #[arg(long)]
    record: u64,
    /// Number of candidates.
    #[arg(long, default_value_t = 16)]
    k: i64,
    /// Sampling seed.
    #[arg(long, default_value_t = 1007)]
    seed: u64,
    /// Euler steps (default: the run's sample_steps).
    #[arg(long)]
    steps: Option<i64>,
    /// Device.
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceChoice,
    /// Panda: write the samples as generated instead of projected onto
    /// executable motions (rate limit |u| <= 1 rad/s, joint limits, controls
    /// recomputed from the states; `vtla::eval::project_panda`).
    #[arg(long)]
    raw: bool,
    /// Output JSON file (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn main() -> ExitCode {
    vtla_learn::allocator::tune_for_tensors(); // before libtorch allocates
    vtla_learn::init_logging("info");
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Sample(a)) => sample(&a),
        Some(Command::Plot(a)) => plot(&a),
        None => run_train(&cli.train),
    };
    cli::exit_status(result)
}

fn resolve(a: &TrainArgs, data: &Path) -> Result<RunConfig> {
    let ds = Dataset::open(data).with_context(|| format!("opening dataset {}", data.display()))?;
    let mut cfg = RunConfig::preset(a.preset, ds.index().domain, a.model);
    if let Some(path) = &a.config {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        cfg = cfg.merge_toml(&text, &path.display().to_string())?;
    }
    cfg.model.kind = a.model;
    if let Some(s) = a.seed {
        cfg.train.seed = s;
    }
    if let Some(main) = cfg.train.stages.first_mut() {
        if let Some(s) = a.steps {
            main.steps = Some(s);
            main.epochs = None;
        }
        if let Some(e) = a.epochs {
            main.epochs = Some(e);
            main.steps = None;
        }
    }
    cfg.validate("command line")?;
    Ok(cfg)
}

fn run_train(a: &TrainArgs) -> Result<()> {
    if a.dry_run {
        let Some(data) = &a.data else {
            return Err(cli::Refusal::new(
                "--dry-run needs --data DIR (its domain picks the shapes)",
            ));
        };
        let config = resolve(a, data)?;
        let doc = serde_json::json!({
            "preset": config.preset,
            "domain": config.domain,
            "model": config.model.kind.name(),
            "parameters": vtla_learn::model::parameter_counts(&config.model),
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    let (Some(data), Some(out)) = (&a.data, &a.out) else {
        return Err(cli::Refusal::new(
            "--data DIR and --out RUN are required (see --help)",
        ));
    };
    let config = resolve(a, data)?;
    let device = cli::resolve_device(a.device)?;
    tracing::info!(
        "training {} ({:?} preset) on {} with {device:?} into {}",
        config.model.kind.name(),
        config.preset,
        data.display(),
        out.display()
    );
    let opts = TrainOptions {
        data: data.clone(),
        out: out.clone(),
        config: config.clone(),
        device,
        stop_after: a.stop_after,
    };
    let mut decode: Option<Progress> = None;
    let mut steps: Option<Progress> = None;
    let mut cpu_check = (device == tch::Device::Cpu && config.preset == Preset::Paper)
        .then(|| (std::time::Instant::now(), 0u64, 0u64));
    let summary = train::train(&opts, &mut |ev| match ev {
        Event::Decoding(done, total) => {
            let pb = decode.get_or_insert_with(|| {
                Progress::new(
                    total as u64,
                    "decoding episodes",
                    "decoding episodes {bar:30} {pos}/{len} [{elapsed_precise}<{eta_precise}]",
                )
            });
            pb.set_position(done as u64);
        }
        Event::Start { step, total } => {
            if let Some(pb) = decode.take() {
                pb.finish();
            }
            let mut pb = Progress::new(
                total,
                "training steps",
                "{msg} {bar:30} {pos}/{len} steps [{elapsed_precise}<{eta_precise}]",
            );
            pb.set_position(step);
            steps = Some(pb);
            if let Some(c) = &mut cpu_check {
                *c = (std::time::Instant::now(), step, total);
            }
        }
        Event::Step(m) => {
            if let Some((start, first, total)) = cpu_check.take() {
                let secs = start.elapsed().as_secs_f64() / (m.step - first).max(1) as f64;
                let line = paper_on_cpu_warning(secs, total.saturating_sub(m.step));
                match &steps {
                    Some(pb) => pb.suspend(|| tracing::warn!("{line}")),
                    None => tracing::warn!("{line}"),
                }
            }
            if let Some(pb) = &mut steps {
                pb.set_position(m.step);
                pb.set_message(format!(
                    "{} flow {:.4} ground {:.3} lr {:.1e}",
                    m.stage, m.flow_loss, m.ground_loss, m.lr
                ));
            }
        }
        Event::Eval(e) => {
            let hit = e
                .val_hit5
                .map(|h| format!(", hit@5 {h:.3}"))
                .unwrap_or_default();
            let line = format!("step {}: val flow {:.4}{hit}", e.step, e.val_flow_loss);
            match &steps {
                Some(pb) => pb.println(&line),
                None => eprintln!("{line}"),
            }
        }
    })?;
    if let Some(pb) = steps {
        pb.finish();
    }
    if summary.last_flow_loss.is_nan() {
        // Nothing was trained by this invocation (a finished run, or --stop-after 0).
        eprintln!(
            "{} of {} steps, nothing left to train, checkpoint {}",
            summary.step,
            summary.total,
            summary.checkpoint.display()
        );
    } else {
        eprintln!(
            "{} of {} steps, last flow loss {:.4}, checkpoint {}",
            summary.step,
            summary.total,
            summary.last_flow_loss,
            summary.checkpoint.display()
        );
    }
    Ok(())
}

/// The warning of a `paper` run on the CPU, from the measured time a step.
fn paper_on_cpu_warning(secs_per_step: f64, steps_left: u64) -> String {
    let hours = secs_per_step * steps_left as f64 / 3600.0;
    format!(
        "the paper preset on the CPU: {secs_per_step:.1} s a step, about {hours:.0} h for the \
         {steps_left} steps left; it is sized for a GPU (--device cuda), and --preset small \
         trains on a CPU"
    )
}

fn sample(a: &SampleArgs) -> Result<()> {
    let device = cli::resolve_device(a.device)?;
    let (g, _) =
        Policy::load(&a.run, device).with_context(|| format!("loading {}", a.run.display()))?;
    let cache = EpisodeTensors::open(&a.data, &cache_spec(&g.config), &|_, _| {})
        .with_context(|| format!("reading {}", a.data.display()))?;
    let row = cache.row_of(a.record).with_context(|| {
        format!(
            "record {} is not in {} (unsolved or out of range)",
            a.record,
            a.data.display()
        )
    })?;
    if a.k < 1 {
        return Err(cli::Refusal::new(format!("--k {}: must be >= 1", a.k)));
    }
    let demo = Vec::<i64>::try_from(&cache.demo_record)?
        .iter()
        .position(|&r| r == row)
        .context("record has no demonstration")?;
    let ego = cache.ego.get(demo as i64);
    let steps = a.steps.unwrap_or(g.config.train.sample_steps);
    let x = g.sample(&cache, row, &ego, a.k, a.seed, steps); // [K, T, D]
    let (k, t, d) = x.size3()?;
    let flat = Vec::<f32>::try_from(&x.flatten(0, -1))?;
    let ego_v = Vec::<f32>::try_from(&ego)?;
    let projector = match (g.config.domain, a.raw) {
        (vtla::episode::Domain::Panda, false) => {
            Some(vtla::eval::PandaScorer::new().context("loading the Panda model")?)
        }
        _ => None,
    };
    let candidates: Vec<Vec<Vec<f64>>> = flat
        .chunks(t as usize * d as usize)
        .map(|c| {
            let mut rows: Vec<Vec<f64>> = c
                .chunks(d as usize)
                .map(|r| r.iter().map(|&v| v as f64).collect())
                .collect();
            if let Some(p) = &projector {
                let start: [f64; 7] =
                    std::array::from_fn(|j| ego_v.get(j).map_or(0.0, |&v| f64::from(v)));
                let raw: Vec<[f64; 7]> = rows.iter().map(|r| PANDA.state_array(r)).collect();
                let m = p.project(&start, &raw);
                for (t, r) in rows.iter_mut().enumerate() {
                    *r = m.q[t + 1].iter().chain(&m.u[t]).copied().collect();
                }
            }
            rows
        })
        .collect();
    let words = TrajectoryLayout::of(g.config.domain).description;
    let layout = match (g.config.domain, a.raw) {
        (vtla::episode::Domain::Panda, false) => {
            format!("{words}; projected: q_{{t+1}} = q_t + u_t dt, |u| <= 1, joint limits")
        }
        (vtla::episode::Domain::Panda, true) => format!("{words}; raw"),
        (vtla::episode::Domain::Antmaze, _) => words.to_owned(),
    };
    let doc = serde_json::json!({
        "record": a.record,
        "model": g.config.model.kind.name(),
        "seed": a.seed,
        "steps": steps,
        "k": k,
        "layout": layout,
        "ego": ego_v,
        "candidates": candidates,
    });
    let text = serde_json::to_string(&doc)?;
    match &a.out {
        Some(p) => std::fs::write(p, text).with_context(|| format!("writing {}", p.display()))?,
        None => println!("{text}"),
    }
    Ok(())
}

fn plot(a: &PlotArgs) -> Result<()> {
    let mut runs = Vec::new();
    for r in &a.runs {
        let label = r
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        runs.push((label, vtla_learn::plot::Curves::read(r)?));
    }
    vtla_learn::plot::loss_curves(&runs, &a.title, &a.out)?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}
