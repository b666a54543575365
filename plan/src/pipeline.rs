//! [`plan`]: render, sample, make executable, score, strict verdict, rank.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;
use vtla::episode::{Episode, EpisodeReader};
use vtla::palette::Palette;
use vtla_datagen::scene_file::{Scene, SceneDemos, write_scene_episode};
use vtla_learn::Policy;
use vtla_learn::eval::{Intervention, ScoredTask, TaskScorer, Verdict, model_input};

use crate::error::Result;

/// What to plan.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanOptions {
    /// Candidates sampled.
    pub k: usize,
    /// Sampling seed.
    pub seed: u64,
    /// Euler steps of the flow.
    pub steps: i64,
    /// Panda: score the samples as generated, without the projection onto
    /// executable motions (the paper's protocol; few will pass).
    pub raw: bool,
}

/// Wall-clock seconds per stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StageTimes {
    /// Views and model input.
    pub render_s: f64,
    /// Sampling.
    pub sample_s: f64,
    /// Making executable and exact scoring.
    pub score_s: f64,
    /// Strict verdicts.
    pub strict_s: f64,
    /// Writing the outputs (set by the caller).
    pub write_s: f64,
}

/// What became of one candidate.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Formula satisfied and the strict verdict passed.
    Executable,
    /// Exact robustness <= 0: not checked further.
    FormulaNotSatisfied,
    /// Formula satisfied, the strict verdict failed for these reasons
    /// ([`Verdict::reasons`]).
    Failed(Vec<String>),
}

impl Outcome {
    /// The failure keys: `formula_not_satisfied` or the strict reasons;
    /// empty when executable.
    pub fn reasons(&self) -> Vec<&str> {
        match self {
            Outcome::Executable => Vec::new(),
            Outcome::FormulaNotSatisfied => vec!["formula_not_satisfied"],
            Outcome::Failed(r) => r.iter().map(String::as_str).collect(),
        }
    }
}

/// One sampled candidate, after the executable step.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// Position in sampling order.
    pub index: usize,
    /// Its executable rows in the model's layout (`[T * D]`,
    /// [`TaskScorer::prepare`]).
    pub rows: Vec<f64>,
    /// Exact robustness at t = 0 (`-inf` for NaN).
    pub robustness: f64,
    /// What became of it.
    pub outcome: Outcome,
    /// The strict verdict (formula-satisfying candidates only).
    pub verdict: Option<Verdict>,
}

/// Everything [`plan`] found.
#[derive(Debug)]
pub struct Planned {
    /// The scene as the model saw it (one record; views in the run's palette).
    pub episode: Episode,
    /// The start state (`ego`) the candidates start from.
    pub ego: Vec<f32>,
    /// Every candidate, in sampling order.
    pub candidates: Vec<Candidate>,
    /// Candidate indices best first: executable ones, then by robustness,
    /// ties by sampling order.
    pub ranking: Vec<usize>,
    /// Seconds per stage.
    pub times: StageTimes,
}

impl Planned {
    /// Candidates with robustness > 0.
    pub fn formula_satisfying(&self) -> usize {
        self.candidates
            .iter()
            .filter(|c| c.robustness > 0.0)
            .count()
    }

    /// Candidates that passed the strict verdict.
    pub fn executable(&self) -> usize {
        self.candidates
            .iter()
            .filter(|c| c.outcome == Outcome::Executable)
            .count()
    }

    /// The highest robustness of any candidate.
    pub fn best_robustness(&self) -> f64 {
        self.candidates
            .iter()
            .map(|c| c.robustness)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Candidates per failure reason (a candidate counts once per reason).
    pub fn failures(&self) -> BTreeMap<String, usize> {
        let mut out = BTreeMap::new();
        for c in &self.candidates {
            for r in c.outcome.reasons() {
                *out.entry(r.to_owned()).or_insert(0) += 1;
            }
        }
        out
    }
}

/// The palette a run's images are in (its `data.palette`).
pub fn run_palette(g: &Policy) -> Palette {
    g.config.data.palette
}

/// Renders the scene for the model: written by the dataset's episode
/// writer into `scratch` (a fresh directory) and read back.
fn scene_episode(g: &Policy, scene: &Scene, seed: u64, scratch: &Path) -> Result<Episode> {
    let path = scratch.join("scene.mcap");
    write_scene_episode(
        &path,
        scene,
        &[run_palette(g)],
        g.config.data.image_size,
        seed,
        SceneDemos::start_state(scene),
    )?;
    Ok(EpisodeReader::open(&path)?.episode(0)?)
}

/// Plans `scene` with the run `g`: the stages of the crate docs.
/// `progress(done, k)` is called after each sampling chunk; `scratch` is a
/// directory for the scene's episode file (not an output).
pub fn plan(
    g: &Policy,
    scene: &Scene,
    opts: &PlanOptions,
    scratch: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Planned> {
    let mut times = StageTimes::default();
    let t = Instant::now();
    let episode = scene_episode(g, scene, opts.seed, scratch)?;
    let (input, ego, _) = model_input(g, &episode, Intervention::Dual, opts.seed, None)?;
    let ego = Vec::<f32>::try_from(&ego)?;
    times.render_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let k = opts.k.max(1);
    let x = g.sample_input_with_progress(&input, k as i64, opts.seed, opts.steps, &mut |done| {
        progress(done as usize, k);
    });
    let (_, steps, dim) = x.size3()?;
    let flat = Vec::<f32>::try_from(&x.flatten(0, -1))?;
    let per = (steps * dim) as usize;
    times.sample_s = t.elapsed().as_secs_f64();

    let scorer = TaskScorer::new(scene.domain)?.with_raw(opts.raw);
    let task = ScoredTask::new(&episode, &ego);
    let t = Instant::now();
    let scored: Vec<(Vec<f64>, f64)> = flat
        .par_chunks(per)
        .map(|raw| {
            let rows = scorer.prepare(&task, raw);
            let rho = scorer.robustness(&task, &rows);
            (rows, rho)
        })
        .collect();
    times.score_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let candidates: Vec<Candidate> = scored
        .into_par_iter()
        .enumerate()
        .map(|(index, (rows, robustness))| {
            let verdict = (robustness > 0.0).then(|| scorer.strict(&task, &rows));
            let outcome = match &verdict {
                None => Outcome::FormulaNotSatisfied,
                Some(v) if v.pass => Outcome::Executable,
                Some(v) => Outcome::Failed(v.reasons.clone()),
            };
            Candidate {
                index,
                rows,
                robustness,
                outcome,
                verdict,
            }
        })
        .collect();
    times.strict_s = t.elapsed().as_secs_f64();

    let mut ranking: Vec<usize> = (0..candidates.len()).collect();
    ranking.sort_by(|&a, &b| {
        let (ca, cb) = (&candidates[a], &candidates[b]);
        let ea = ca.outcome == Outcome::Executable;
        let eb = cb.outcome == Outcome::Executable;
        eb.cmp(&ea)
            .then(cb.robustness.total_cmp(&ca.robustness))
            .then(a.cmp(&b))
    });
    Ok(Planned {
        episode,
        ego,
        candidates,
        ranking,
        times,
    })
}
