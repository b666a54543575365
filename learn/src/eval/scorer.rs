//! [`TaskScorer`]: scores candidate trajectories of one task with the core
//! library's scorers (the same code datagen verifies demonstrations with).
//!
//! Candidate layouts are the model's (see `data::cache`):
//! - Panda `[64, 14]`, row `t` = `[q_{t+1}, u_t]`: the scored joint path is
//!   `q_0` (the task's initial state) followed by the 64 generated states.
//! - AntMaze `[512, 10]`, row `t` = `[x_t, y_t, a_t]`: the scored path is the
//!   512 generated `(x, y)`.
//!
//! [`TaskScorer::robustness`] is the paper's success criterion (exact
//! robustness at t = 0 > 0). [`TaskScorer::strict`] is the stricter verdict
//! reported beside it (see its docs).

use vtla::episode::{Domain, Episode};
use vtla::eval::{PandaScorer, antmaze_robustness};
use vtla::stl::{ApTable, Formula};

use crate::error::{LearnError, Result};

/// Scores candidates of one domain.
#[derive(Debug)]
pub struct TaskScorer {
    domain: Domain,
    panda: Option<PandaScorer>,
    maze: vtla_sim::antmaze::Maze,
}

/// One task as the scorer needs it.
#[derive(Debug)]
pub struct ScoredTask<'a> {
    /// The task's formula (as stored, never an intervened copy).
    pub formula: &'a Formula,
    /// Its predicate table.
    pub aps: &'a ApTable,
    /// The initial ego state (Panda `q_0`; AntMaze the 29-d observation).
    pub ego: &'a [f32],
    /// The episode (scene objects, start state).
    pub episode: &'a Episode,
}

impl TaskScorer {
    /// The scorer of `domain`.
    pub fn new(domain: Domain) -> Result<TaskScorer> {
        let panda = match domain {
            Domain::Panda => Some(PandaScorer::new().map_err(|e| LearnError::Dataset {
                path: "<embedded Panda URDF>".into(),
                reason: e.to_string(),
            })?),
            Domain::Antmaze => None,
        };
        Ok(TaskScorer {
            domain,
            panda,
            maze: vtla_sim::antmaze::Maze::large(),
        })
    }

    /// The joint path `q_0 ..= q_64` of a Panda candidate (`rows` of 14).
    pub fn panda_states(ego: &[f32], rows: &[f32]) -> Vec<[f64; 7]> {
        let mut q = Vec::with_capacity(rows.len() / 14 + 1);
        let mut q0 = [0.0; 7];
        for (a, b) in q0.iter_mut().zip(ego) {
            *a = *b as f64;
        }
        q.push(q0);
        for r in rows.chunks_exact(14) {
            let mut qt = [0.0; 7];
            for (a, b) in qt.iter_mut().zip(r) {
                *a = *b as f64;
            }
            q.push(qt);
        }
        q
    }

    /// The xy path of an AntMaze candidate (`rows` of 10).
    pub fn antmaze_path(rows: &[f32]) -> Vec<[f64; 2]> {
        rows.chunks_exact(10)
            .map(|r| [r[0] as f64, r[1] as f64])
            .collect()
    }

    /// Exact robustness at t = 0 of one candidate (`rows`: its `[T * D]`
    /// values); NaN is reported as `-inf`.
    pub fn robustness(&self, task: &ScoredTask<'_>, rows: &[f32]) -> f64 {
        let rho = match (self.domain, &self.panda) {
            (Domain::Panda, Some(p)) => {
                p.robustness(task.formula, task.aps, &Self::panda_states(task.ego, rows))
            }
            (Domain::Antmaze, _) => {
                antmaze_robustness(task.formula, task.aps, &Self::antmaze_path(rows))
            }
            (Domain::Panda, None) => f64::NEG_INFINITY,
        };
        if rho.is_nan() { f64::NEG_INFINITY } else { rho }
    }

    /// The strict verdict, beyond the paper, of a candidate whose formula
    /// robustness is > 0:
    /// - Panda: the joint path also keeps the joint position and velocity
    ///   limits, every control is within 1 rad/s, and the swept arm clears
    ///   the table and obstacles ([`PandaScorer::check_motion`], the check
    ///   datagen's demonstrations pass).
    /// - AntMaze: the candidate's 512 actions, executed open loop in the
    ///   rapier ant from the task's start state
    ///   ([`vtla_sim::antmaze::execute_actions`]), keep the torso upright
    ///   and the executed path satisfies the formula.
    ///
    /// Open-loop execution is chaotic: measured on a stored demonstration,
    /// rounding its f64 actions to f32 (the model's precision) moves the
    /// executed end point by about 10 m, so this verdict is far stricter
    /// than the paper's path score and reads as "would these actions work
    /// unchanged", not as a tracking result.
    pub fn strict(&self, task: &ScoredTask<'_>, rows: &[f32]) -> bool {
        self.strict_failure(task, rows).is_none()
    }

    /// Why [`Self::strict`] fails, or `None` when it passes: Panda the
    /// generator's motion verdict's reason ([`vtla::eval::MotionReason::key`]:
    /// `consistency`, `control`, `joint_limit`, `collision`, ...); AntMaze `fell` (the torso
    /// left upright), `formula` (the executed path misses the formula) or
    /// `no_start` (the episode has no start state).
    pub fn strict_failure(&self, task: &ScoredTask<'_>, rows: &[f32]) -> Option<&'static str> {
        match (self.domain, &self.panda) {
            (Domain::Panda, Some(p)) => {
                let q = Self::panda_states(task.ego, rows);
                let u: Vec<[f64; 7]> = rows
                    .chunks_exact(14)
                    .map(|r| std::array::from_fn(|j| r[7 + j] as f64))
                    .collect();
                // The model's rows start after q_0 = ego, so the start holds
                // by construction; every other check is the generator's.
                p.check_motion(&q[0], &q, &u, &task.episode.record.objects)
                    .err()
                    .map(|e| e.reason().key())
            }
            (Domain::Antmaze, _) => {
                let actions: Vec<[f64; 8]> = rows
                    .chunks_exact(10)
                    .map(|r| std::array::from_fn(|j| r[2 + j] as f64))
                    .collect();
                self.antmaze_failure(task, &actions)
            }
            (Domain::Panda, None) => Some("no_scorer"),
        }
    }

    /// AntMaze: why `actions` executed open loop fail (see
    /// [`Self::strict_failure`]), or `None`.
    pub fn antmaze_failure(
        &self,
        task: &ScoredTask<'_>,
        actions: &[[f64; 8]],
    ) -> Option<&'static str> {
        let Some(start) = task
            .episode
            .demos
            .first()
            .and_then(|d| d.observations().ok())
            .and_then(|o| o.first().copied())
        else {
            return Some("no_start");
        };
        match vtla_sim::antmaze::execute_actions(&self.maze, &start, actions) {
            Ok(run) if !run.upright() => Some("fell"),
            Ok(run) if antmaze_robustness(task.formula, task.aps, &run.xy) > 0.0 => None,
            Ok(_) => Some("formula"),
            Err(_) => Some("execution"),
        }
    }

    /// AntMaze: `actions` executed open loop in the rapier ant from the
    /// episode's start state (its first demonstration's observation 0) stay
    /// upright and satisfy the formula.
    pub fn antmaze_executed(&self, task: &ScoredTask<'_>, actions: &[[f64; 8]]) -> bool {
        self.antmaze_failure(task, actions).is_none()
    }
}

impl<'a> ScoredTask<'a> {
    /// The task of episode `ep` (its stored formula and predicate table) from
    /// the initial state `ego`.
    pub fn new(ep: &'a Episode, ego: &'a [f32]) -> ScoredTask<'a> {
        ScoredTask {
            formula: &ep.record.formula_json,
            aps: &ep.record.aps,
            ego,
            episode: ep,
        }
    }
}
