//! `vtla-eval`: the evaluation protocol of the Vision-TL-Action paper
//! (Success@K with nested candidate prefixes, paired comparisons,
//! interventions, the grounding audit, figures) and exact STL robustness of
//! signal files. The protocol lives in `vtla_learn::eval`; this is its CLI.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args as ClapArgs, Parser, Subcommand};
use vtla::episode::Dataset;
use vtla::eval::RobustnessArgs;
use vtla_learn::cli::{self, Progress as Bar};
use vtla_learn::eval::{self, Intervention, Progress, SetSizes, SuccessOptions, Summary, TaskSet};
use vtla_learn::{DeviceChoice, Policy};

/// Evaluate trained Vision-TL-Action runs and score trajectories against STL tasks.
///
/// The protocol (docs/reference.md section 6): fixed task sets (`tasks`), Success@K
/// from one candidate sequence per task and seed with nested prefixes
/// (`success`), paired effects with task-bootstrap intervals (`compare`),
/// interventions without retraining (`success --intervention`), the
/// grounding audit of the attention (`grounding`) and combined figures
/// (`report`).
///
/// Examples:
///   vtla-eval tasks --data data/panda --set holdout
///   vtla-eval success --run runs/panda --data data/panda --tasks holdout --out eval/panda
///   vtla-eval success --run runs/panda --data data/panda --tasks holdout --intervention zero-images --out eval/panda-zero
///   vtla-eval compare eval/panda eval/panda-zero
///   vtla-eval grounding --run runs/panda --baseline runs/panda-fusion --data data/panda --tasks holdout --out eval/ground
///   vtla-eval report --out docs/results/panda eval/panda eval/panda-fusion eval/panda-oracle
#[derive(Debug, Parser)]
// `term_width = 0`: help is not re-wrapped, so the examples stay one pasteable line each.
#[command(name = "vtla-eval", version, verbatim_doc_comment, term_width = 0)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, ClapArgs)]
struct SetArgs {
    /// Task set: holdout, tune or all (Panda); antmaze64 or all (AntMaze).
    #[arg(long = "tasks", visible_alias = "set", value_enum)]
    set: TaskSet,
    /// Formulas per set (default: 128 Panda, 64 AntMaze). Smaller values serve
    /// small datasets; the value is recorded with the results.
    #[arg(long)]
    set_size: Option<usize>,
    /// Start of `holdout` in the validation list (default 128).
    #[arg(long)]
    set_offset: Option<usize>,
}

impl SetArgs {
    fn sizes(&self) -> SetSizes {
        let mut s = SetSizes::default();
        if let Some(n) = self.set_size {
            s.panda = n;
            s.antmaze = n;
        }
        if let Some(o) = self.set_offset {
            s.holdout_offset = o;
        }
        s
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// List the tasks of a fixed task set (one JSON line per task).
    ///
    /// Sets are chosen from the dataset's index alone: the validation split's
    /// records in record order, the first record of each new formula; Panda
    /// holdout from position 128, tune from 0 skipping holdout's formulas,
    /// AntMaze antmaze64 from 0.
    Tasks {
        /// Dataset directory.
        #[arg(long)]
        data: PathBuf,
        #[command(flatten)]
        set: SetArgs,
    },
    /// Success@K of a trained run on a task set, written to OUT (resumes).
    ///
    /// OUT receives eval.json (the resolved evaluation), tasks.jsonl (one line
    /// per task and seed: success per prefix, best robustness, runtimes, best
    /// trajectory), summary.json (mean and sample std over seeds per K and
    /// family) and report.md with success.png. Rerunning the same command
    /// skips finished tasks; another evaluation in the same OUT is refused.
    Success(SuccessArgs),
    /// Paired effect A - B per K: seeds averaged within a task, tasks
    /// bootstrapped 20,000 times (95% interval), two-sided sign-flip p.
    /// Aborts when the two evaluations' task keys differ.
    Compare {
        /// Evaluation directory A (of `vtla-eval success`).
        a: PathBuf,
        /// Evaluation directory B.
        b: PathBuf,
        /// Pair the strict verdict's success (executable / executed
        /// Success@K) instead of formula success; both need `success --strict`.
        #[arg(long)]
        strict: bool,
        /// Also write the comparison as JSON here.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Grounding audit of a vtla or fusion run over a task set: dominance,
    /// top-5 hit, ID-swap shift, Q/K retrieval, localisation error, JS
    /// separation, for both fusion layers and every head; with --baseline,
    /// task-paired differences. Writes grounding.jsonl, grounding.json,
    /// report.md and the attention figures of one task.
    Grounding(GroundingArgs),
    /// One report over several evaluation directories: Success@K curves with
    /// seed bands, per-family bars and the paired comparison of the first
    /// against each other.
    Report {
        /// Output directory (report.md, success.png, families.png).
        #[arg(long)]
        out: PathBuf,
        /// Report title.
        #[arg(long, default_value = "Success@K")]
        title: String,
        /// Evaluation directories (the first is compared with each other).
        #[arg(required = true)]
        evals: Vec<PathBuf>,
    },
    Robustness(RobustnessArgs),
}

#[derive(Debug, ClapArgs)]
struct SuccessArgs {
    /// Run directory (its latest checkpoint) or a checkpoint file.
    #[arg(long)]
    run: PathBuf,
    /// Dataset directory.
    #[arg(long)]
    data: PathBuf,
    #[command(flatten)]
    set: SetArgs,
    /// Candidate budgets (default: 1,16,64,128,256,512,1024 Panda; 1,16,64,128,256 AntMaze).
    #[arg(long, value_delimiter = ',')]
    k: Option<Vec<usize>>,
    /// Sampling seeds.
    #[arg(long, value_delimiter = ',', default_values_t = eval::DEFAULT_SEEDS)]
    seeds: Vec<u64>,
    /// Euler steps N_s (default: the run's sample_steps, 100 in both presets).
    #[arg(long)]
    steps: Option<i64>,
    /// Candidates integrated per batch (default: the run's sample_batch);
    /// part of the result's identity, since chunk j's noise is keyed by j.
    #[arg(long)]
    sample_batch: Option<i64>,
    /// Device: cpu, cuda, or auto.
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceChoice,
    /// libtorch CPU threads (default: libtorch's choice). On a busy machine 1
    /// avoids OpenMP threads spinning against other processes.
    #[arg(long)]
    threads: Option<i32>,
    /// Intervention on the model input: dual, custom-only, birds-eye-only,
    /// map-only, targets-only, zero-images, id-swap, colour-perm, id-perm,
    /// joint-perm, branches-K.
    #[arg(long, default_value = "dual", value_parser = parse_intervention)]
    intervention: String,
    /// Also report the strict verdict beside formula Success@K, with the
    /// reasons of failures: Panda executable Success@K (start, q/u
    /// consistency, |u| <= 1 rad/s, joint limits, the swept real hulls 1 mm
    /// clear); AntMaze executed Success@K (the candidate's xy path tracked
    /// closed loop by the rapier ant, the formula on the executed path, no
    /// fall).
    #[arg(long)]
    strict: bool,
    /// Panda: score the samples as generated (the paper's protocol) instead
    /// of projecting them onto executable motions first (rate limit |u| <= 1
    /// rad/s, joint limits, controls recomputed from the states).
    #[arg(long)]
    raw: bool,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, ClapArgs)]
struct GroundingArgs {
    /// Run directory (vtla or fusion model).
    #[arg(long)]
    run: PathBuf,
    /// A second run to pair with (e.g. the fusion baseline).
    #[arg(long)]
    baseline: Option<PathBuf>,
    /// Dataset directory.
    #[arg(long)]
    data: PathBuf,
    #[command(flatten)]
    set: SetArgs,
    /// Record whose attention figures are drawn (default: the set's first task).
    #[arg(long)]
    show_record: Option<u64>,
    /// Device.
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceChoice,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

fn bar(total: u64, done: u64, msg: &str) -> Bar {
    let mut pb = Bar::new(
        total,
        msg,
        "{msg} {bar:30} {pos}/{len} [{elapsed_precise}<{eta_precise}]",
    );
    pb.set_position(done);
    pb.set_message(msg.to_owned());
    pb
}

/// The machine, for runtime lines: CPU model and cores, or the CUDA device.
fn machine(device: tch::Device) -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match device {
        tch::Device::Cuda(i) => format!("CUDA device {i} ({cpu} host)"),
        _ => format!("{cpu}, {cores} cores, CPU only"),
    }
}

fn tasks(data: &Path, set: &SetArgs) -> Result<()> {
    let ds = Dataset::open(data).with_context(|| format!("opening dataset {}", data.display()))?;
    let id = vtla_learn::train::dataset_id(data)?;
    let tasks = eval::select(&ds, &id, set.set, set.sizes())?;
    let mut text = String::new();
    for t in &tasks {
        let line = serde_json::json!({
            "key": t.key.to_string(),
            "dataset": t.key.dataset,
            "record": t.key.record,
            "formula_id": t.key.formula_id,
            "family": eval::family_name(t.family),
        });
        text.push_str(&line.to_string());
        text.push('\n');
    }
    use std::io::Write as _;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        // A closed pipe (`| head`) is the reader's choice, not an error.
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            return Err(e).context("writing to standard output");
        }
        _ => {}
    }
    eprintln!("{} tasks ({})", tasks.len(), set.set.name());
    Ok(())
}

fn success(a: &SuccessArgs) -> Result<()> {
    if let Some(t) = a.threads {
        if t < 1 {
            return Err(cli::Refusal::new(format!("--threads {t}: must be >= 1")));
        }
        tch::set_num_threads(t);
    }
    let domain = Dataset::open(&a.data)
        .with_context(|| format!("opening dataset {}", a.data.display()))?
        .index()
        .domain;
    let intervention =
        Intervention::parse_for(&a.intervention, domain).map_err(cli::Refusal::new)?;
    let device = cli::resolve_device(a.device)?;
    let opts = SuccessOptions {
        run: a.run.clone(),
        data: a.data.clone(),
        out: a.out.clone(),
        set: a.set.set,
        sizes: a.set.sizes(),
        ks: a.k.clone(),
        seeds: a.seeds.clone(),
        steps: a.steps,
        sample_batch: a.sample_batch,
        device,
        intervention,
        strict: a.strict,
        raw: a.raw,
    };
    let mut pb: Option<Bar> = None;
    let mut views = vtla_sim::render::EpisodeViews::new();
    let renderer: Option<&mut dyn eval::ViewRenderer> = matches!(
        intervention,
        Intervention::ColourPerm | Intervention::JointPerm
    )
    .then_some(&mut views as &mut dyn eval::ViewRenderer);
    let (spec, results) = eval::run_success(&opts, renderer, &mut |p| match p {
        Progress::Start { done, total } => {
            pb = Some(bar(total as u64, done as u64, "tasks x seeds"));
        }
        Progress::Finished(r) => {
            if let Some(pb) = &mut pb {
                pb.inc(1);
                pb.set_message(format!(
                    "record {} seed {}: {}",
                    r.key.record,
                    r.seed,
                    if r.first_success.is_some() {
                        "solved"
                    } else {
                        "not solved"
                    }
                ));
            }
        }
    })
    .with_context(|| format!("evaluating {} into {}", a.run.display(), a.out.display()))?;
    if let Some(pb) = pb {
        pb.finish();
    }
    let summary = Summary::new(&spec, &results);
    summary.write(&a.out, &machine(device))?;
    for (k, r) in &summary.success {
        match summary.strict.as_ref().and_then(|m| m.get(k)) {
            Some(st) => eprintln!(
                "Success@{k}: {:.2} +- {:.2} % (strict {:.2} +- {:.2} %)",
                r.mean, r.std, st.mean, st.std
            ),
            None => eprintln!("Success@{k}: {:.2} +- {:.2} %", r.mean, r.std),
        }
    }
    eprintln!("wrote {}", a.out.join("report.md").display());
    Ok(())
}

fn compare(a: &Path, b: &Path, strict: bool, out: Option<&Path>) -> Result<()> {
    let c = eval::compare(a, b, strict)?;
    print!("{}", c.markdown());
    if let Some(out) = out {
        let text = serde_json::to_string_pretty(&c)?;
        std::fs::write(out, text).with_context(|| format!("writing {}", out.display()))?;
    }
    Ok(())
}

fn grounding(a: &GroundingArgs) -> Result<()> {
    let device = cli::resolve_device(a.device)?;
    let (g, _) =
        Policy::load(&a.run, device).with_context(|| format!("loading {}", a.run.display()))?;
    let base = a
        .baseline
        .as_ref()
        .map(|b| Policy::load(b, device).with_context(|| format!("loading {}", b.display())))
        .transpose()?;
    let ds =
        Dataset::open(&a.data).with_context(|| format!("opening dataset {}", a.data.display()))?;
    let id = vtla_learn::train::dataset_id(&a.data)?;
    let tasks = eval::select(&ds, &id, a.set.set, a.set.sizes())?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let mut pb = bar(tasks.len() as u64, 0, "auditing");
    let (mut main, mut other) = (Vec::new(), Vec::new());
    for t in &tasks {
        let ep = ds.record(t.key.record)?;
        main.push(eval::audit_task(&g, &ep, t)?);
        if let Some((bg, _)) = &base {
            other.push(eval::audit_task(bg, &ep, t)?);
        }
        pb.inc(1);
    }
    pb.finish();
    let summary = eval::GroundingReport {
        run: &a.run,
        baseline: a.baseline.as_deref(),
        data: &a.data,
        set: a.set.set,
        tasks: &main,
        baseline_tasks: base.as_ref().map(|_| other.as_slice()),
    }
    .write(&a.out, &g, &ds, a.show_record)?;
    for m in summary.iter().filter(|m| !m.metric.contains(".head")) {
        eprintln!(
            "{}: {:.3} [{:.3}, {:.3}]",
            m.metric, m.value.mean, m.value.lo, m.value.hi
        );
    }
    eprintln!("wrote {}", a.out.join("report.md").display());
    Ok(())
}

fn report(out: &Path, title: &str, evals: &[PathBuf]) -> Result<()> {
    eval::RunsReport::load(title, evals)?.write(out)?;
    eprintln!("wrote {}", out.join("report.md").display());
    Ok(())
}

fn run(args: Args) -> Result<()> {
    match args.command {
        Command::Tasks { data, set } => tasks(&data, &set),
        Command::Success(a) => success(&a),
        Command::Compare { a, b, strict, out } => compare(&a, &b, strict, out.as_deref()),
        Command::Grounding(a) => grounding(&a),
        Command::Report { out, title, evals } => report(&out, &title, &evals),
        Command::Robustness(a) => {
            println!("{}", a.run().map_err(cli::Refusal::new)?);
            Ok(())
        }
    }
}

/// Checks the name at parse time (the domain check comes with the dataset).
fn parse_intervention(s: &str) -> std::result::Result<String, String> {
    s.parse::<Intervention>().map(|_| s.to_owned())
}

fn main() -> ExitCode {
    vtla_learn::allocator::tune_for_tensors(); // before libtorch allocates
    vtla_learn::init_logging("warn");
    cli::exit_status(run(Args::parse()))
}
