//! `vtla-plan`: a user's own scene and STL task in (`docs/scene-file.md`),
//! the best verified, executable plan out.
//!
//! Plans with `vtla_plan::plan`; `vtla-plan scene` writes a stored record's
//! scene and task as a scene file (`vtla_datagen::scene_file`), the starting
//! point a user edits; `vtla-plan check` holds a scene file (and a `--task`)
//! to every rule. This binary parses arguments and reports; its exit status
//! follows `vtla::exit` (0 a plan, 1 no candidate passed or the work failed,
//! 2 the input was refused).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use vtla::episode::{Dataset, Domain};
use vtla::exit::Refusal;
use vtla_datagen::scene_file::{Limits, SceneFile, SceneFileError};
use vtla_learn::cli::Progress;
use vtla_learn::{DeviceChoice, Policy};
use vtla_plan::{Outcome, PLAN_JSON, PLAN_MCAP, PLAN_TIMING, PlanError, PlanOptions};

/// Plan in your own scene: a scene file and an STL task in, the best
/// verified, executable plan out (docs/scene-file.md).
///
/// `vtla-plan --run RUN --scene SCENE.toml --out DIR` samples K
/// candidates with the trained run, makes each executable (Panda: projected
/// onto the start, q_{t+1} = q_t + u_t dt, |u| <= 1 rad/s and the joint
/// limits; --raw scores them as generated), scores them with the exact
/// scorer, applies the strict verdict (Panda: the generator's own motion
/// verification with swept real-hull collisions; AntMaze: the path tracked
/// closed loop by the rapier ant) and writes the best into DIR: plan.mcap
/// (opens in Foxglove with the shipped layout, like a datagen record),
/// plan.json and plan.timing.json. Exit status 0: a plan; 1: no candidate
/// passed (the best robustness and the counts per reason are printed;
/// --fallback keeps the best formula-satisfying one, marked unverified);
/// 2: invalid input (nothing is written into DIR).
///
/// Examples:
///   vtla-plan --run runs/panda-small --scene assets/scenes/panda.toml --out plan-panda
///   vtla-plan --run runs/panda-small --scene my.toml --task "F[5,30] goal_O3" --out p --k 256 --top 3
///   vtla-plan scene --data data/panda --record 3 --out my-scene.toml
///   vtla-plan check --scene assets/scenes/antmaze.toml --task "F[100,500] O2"
#[derive(Debug, Parser)]
#[command(
    name = "vtla-plan",
    version,
    verbatim_doc_comment,
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    plan: PlanArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Write a stored record's scene and task as a scene file.
    Scene(SceneArgs),
    /// Check a scene file (and a task) against every rule; exit 2 when one is broken.
    Check(CheckArgs),
}

#[derive(Debug, Args)]
struct PlanArgs {
    /// Run directory (its latest checkpoint) or a checkpoint file.
    #[arg(long)]
    run: Option<PathBuf>,
    /// Scene file.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Task text (overrides the scene file's `task`).
    #[arg(long)]
    task: Option<String>,
    /// Output directory (created; must not hold a plan yet).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Candidates to sample.
    #[arg(long, default_value_t = 64)]
    k: usize,
    /// Sampling seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Device.
    #[arg(long, value_enum, default_value = "auto")]
    device: DeviceChoice,
    /// Euler steps of the flow (default: the run's sample_steps).
    #[arg(long)]
    steps: Option<i64>,
    /// Plans to keep, best first (demonstrations 0..N-1 of plan.mcap).
    #[arg(long, default_value_t = 1)]
    top: usize,
    /// When no candidate passes the strict verdict, keep the best
    /// formula-satisfying ones, marked unverified.
    #[arg(long)]
    fallback: bool,
    /// Panda: score the samples as generated (the paper's protocol) instead
    /// of projecting them onto executable motions first.
    #[arg(long)]
    raw: bool,
}

#[derive(Debug, Args)]
struct SceneArgs {
    /// Dataset directory (with index.json).
    #[arg(long)]
    data: PathBuf,
    /// Record index in the dataset.
    #[arg(long)]
    record: u64,
    /// Scene file to write (never overwritten).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, Args)]
struct CheckArgs {
    /// Scene file.
    #[arg(long)]
    scene: PathBuf,
    /// Task text in the project's STL syntax (overrides the file's `task`).
    #[arg(long)]
    task: Option<String>,
}

fn main() -> ExitCode {
    vtla_learn::allocator::tune_for_tensors(); // before libtorch allocates
    vtla_learn::init_logging("warn");
    vtla::exit::exit_status(run(Cli::parse()), |e| {
        vtla_learn::cli::is_refusal(e)
            || e.chain().any(|c| {
                c.is::<SceneFileError>()
                    || c.is::<vtla::episode::EpisodeError>()
                    || c.downcast_ref::<PlanError>()
                        .is_some_and(PlanError::is_refusal)
            })
    })
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Scene(a)) => scene(&a),
        Some(Command::Check(a)) => check(&a),
        None => plan(&cli.plan),
    }
}

fn plan(a: &PlanArgs) -> Result<()> {
    let (Some(run), Some(scene_path), Some(out)) = (&a.run, &a.scene, &a.out) else {
        return Err(Refusal::new(
            "--run, --scene and --out are required (see --help)",
        ));
    };
    if a.k < 1 || a.top < 1 {
        return Err(Refusal::new(format!(
            "--k {} and --top {}: both must be >= 1",
            a.k, a.top
        )));
    }
    // Everything that can refuse the input, before any work or any write.
    let file = SceneFile::load(scene_path)?;
    for name in [PLAN_MCAP, PLAN_JSON, PLAN_TIMING, "index.json"] {
        if out.join(name).exists() {
            return Err(Refusal::new(format!(
                "{}: already holds {name} (never replaced; choose another --out)",
                out.display()
            )));
        }
    }
    let device = vtla_learn::cli::resolve_device(a.device)?;
    let (g, ck) =
        Policy::load(run, device).with_context(|| format!("loading the run {}", run.display()))?;
    if g.config.domain != file.domain {
        return Err(Refusal::new(format!(
            "{}: the run {} was trained on {}, the scene is {} (key domain)",
            scene_path.display(),
            run.display(),
            g.config.domain.name(),
            file.domain.name()
        )));
    }
    let (t, _) = g.model.shape();
    let horizon = match file.domain {
        Domain::Panda => t as u64,
        Domain::Antmaze => (t as u64).saturating_sub(1),
    };
    let limits = Limits {
        horizon,
        ..Limits::of(file.domain)
    };
    let scene = file.check(scene_path, a.task.as_deref(), &limits)?;
    let opts = PlanOptions {
        k: a.k,
        seed: a.seed,
        steps: a.steps.unwrap_or(g.config.train.sample_steps),
        raw: a.raw,
    };
    let scratch = tempfile::tempdir().context("creating a scratch directory")?;
    let mut bar = Progress::new(
        a.k as u64,
        "sampling",
        "sampling {bar:30} {pos}/{len} candidates, eta {eta}",
    );
    let planned = vtla_plan::plan(&g, &scene, &opts, scratch.path(), &mut |done, _| {
        bar.set_position(done as u64)
    });
    bar.finish();
    let mut planned = planned?;
    let executable: Vec<usize> = planned
        .ranking
        .iter()
        .copied()
        .filter(|&i| planned.candidates[i].outcome == Outcome::Executable)
        .collect();
    let kept: Vec<usize> = if !executable.is_empty() {
        executable.into_iter().take(a.top).collect()
    } else if a.fallback {
        planned
            .ranking
            .iter()
            .copied()
            .filter(|&i| planned.candidates[i].robustness > 0.0)
            .take(a.top)
            .collect()
    } else {
        Vec::new()
    };
    if kept.is_empty() {
        print_table(&planned);
        let best = planned.best_robustness();
        let reasons: Vec<String> = planned
            .failures()
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        eprintln!(
            "no candidate passed{}: best robustness {best:.4}; per reason: {}",
            if a.fallback {
                " and none satisfies the formula"
            } else {
                " (--fallback keeps the best formula-satisfying one)"
            },
            reasons.join(", ")
        );
        bail!("no candidate passed");
    }
    let t = std::time::Instant::now();
    let run_text = run.display().to_string();
    let mut times = planned.times;
    vtla_plan::write_outputs(
        out,
        &g,
        &scene,
        &planned,
        &kept,
        (&run_text, ck.step, &ck.dataset_id, &opts),
    )?;
    times.write_s = t.elapsed().as_secs_f64();
    vtla_plan::write_timing(out, &times)?;
    planned.times = times;
    print_table(&planned);
    let verified = planned.candidates[kept[0]].outcome == Outcome::Executable;
    println!(
        "wrote {} plan(s){} to {}",
        kept.len(),
        if verified {
            ""
        } else {
            " (UNVERIFIED: kept by --fallback)"
        },
        out.display()
    );
    Ok(())
}

/// The short table at the end of a plan.
fn print_table(p: &vtla_plan::Planned) {
    let t = &p.times;
    let best = p.best_robustness();
    println!("| candidates | formula-satisfying | executable | best robustness |");
    println!("| --- | --- | --- | --- |");
    println!(
        "| {} | {} | {} | {best:.4} |",
        p.candidates.len(),
        p.formula_satisfying(),
        p.executable()
    );
    println!(
        "seconds: render {:.2}, sample {:.2}, score {:.2}, strict {:.2}, write {:.2}",
        t.render_s, t.sample_s, t.score_s, t.strict_s, t.write_s
    );
}

fn scene(a: &SceneArgs) -> Result<()> {
    let ds = Dataset::open(&a.data)
        .with_context(|| format!("opening the dataset {}", a.data.display()))?;
    let ep = ds
        .record(a.record)
        .with_context(|| format!("reading record {} of {}", a.record, a.data.display()))?;
    let file = SceneFile::from_episode(&ep)?;
    let text = format!(
        "# Record {} of a vtla {} dataset as a scene file (docs/scene-file.md).\n{}",
        a.record,
        ep.record.domain.name(),
        file.to_toml()?
    );
    if a.out.exists() {
        return Err(Refusal::new(format!(
            "{}: already exists (an existing file is never replaced)",
            a.out.display()
        )));
    }
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&a.out)
        .with_context(|| format!("creating {}", a.out.display()))?;
    std::io::Write::write_all(&mut f, text.as_bytes())
        .with_context(|| format!("writing {}", a.out.display()))?;
    println!(
        "wrote record {} ({}) to {}",
        a.record,
        ep.record.formula,
        a.out.display()
    );
    Ok(())
}

fn check(a: &CheckArgs) -> Result<()> {
    let file = SceneFile::load(&a.scene)?;
    let scene = file.check(&a.scene, a.task.as_deref(), &Limits::of(file.domain))?;
    if scene.objects.is_empty() {
        return Err(Refusal::new(format!("{}: no objects", a.scene.display())));
    }
    let ids: Vec<String> = scene.objects.iter().map(|o| o.label()).collect();
    println!(
        "ok: {} scene, objects {}, task {} ({} graph nodes, horizon {} steps)",
        scene.domain.name(),
        ids.join(" "),
        scene.formula,
        scene.graph.nodes.len(),
        scene.formula.horizon()
    );
    Ok(())
}
