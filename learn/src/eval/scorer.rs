//! [`TaskScorer`]: scores candidate trajectories of one task with the core
//! library's scorers (the same code datagen verifies demonstrations with).
//!
//! Candidate layouts are the model's (see `data::cache`):
//! - Panda `[64, 14]`, row `t` = `[q_{t+1}, u_t]`. [`TaskScorer::prepare`]
//!   turns a raw sample into the scored candidate: by default the projection
//!   [`vtla::eval::project_panda`] from the task's start `q_0` (rate limit
//!   `|u| <= 1` rad/s, joint limits, controls recomputed from the states), so
//!   every candidate is executable by construction apart from collisions;
//!   with `raw` (the paper's protocol, `vtla-eval success --raw`) the
//!   sample as generated, `q_0` followed by the 64 generated states.
//! - AntMaze `[512, 10]`, row `t` = `[x_t, y_t, a_t]`: the scored path is the
//!   512 generated `(x, y)`.
//!
//! [`TaskScorer::robustness`] is the paper's success criterion (exact
//! robustness at t = 0 > 0). [`TaskScorer::strict`] is the executable
//! verdict reported beside it, with the reasons of a failure (see its docs).

use vtla::episode::{Domain, Episode};
use vtla::eval::{PandaScorer, antmaze_robustness};
use vtla::stl::{ApTable, Formula};
use vtla_sim::antmaze::{
    Execution, FollowerParams, GaitParams, TrackParams, track_path, wall_crossing,
};

use crate::data::layout::{ANTMAZE, PANDA};
use crate::error::{LearnError, Result};

/// Scores candidates of one domain.
#[derive(Debug)]
pub struct TaskScorer {
    domain: Domain,
    panda: Option<PandaScorer>,
    maze: vtla_sim::antmaze::Maze,
    raw: bool,
    track: TrackParams,
    follower: FollowerParams,
    gait: GaitParams,
}

/// The strict verdict of one candidate ([`TaskScorer::strict`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Verdict {
    /// Whether the candidate is executable (Panda) / executed successfully
    /// (AntMaze).
    pub pass: bool,
    /// Why not, as keys (sorted; empty when it passes). Panda: the
    /// [`vtla::eval::MotionReason`] keys. AntMaze: `fall` (the ant was not
    /// upright at some step), `executed_formula` (the formula's robustness
    /// on the executed torso path is not positive), `no_start` (the
    /// episode has no standing start state).
    pub reasons: Vec<String>,
    /// AntMaze: whether the generated path crosses a wall cell
    /// ([`wall_crossing`]; counted, not a failure by itself).
    pub wall_crossing: Option<bool>,
    /// AntMaze: control steps of the execution with a wall contact.
    pub wall_contact_steps: Option<usize>,
    /// Panda, when it passes: the motion's smallest clearance to the table,
    /// the obstacles and the arm itself (m, [`PandaScorer::check_motion`]).
    pub clearance: Option<f64>,
    /// AntMaze: the formula's robustness on the executed torso path.
    pub executed_robustness: Option<f64>,
    /// AntMaze: the closed-loop execution (observations, actions, torso
    /// path) the verdict judged; `vtla-plan` keeps it as the plan.
    pub execution: Option<Execution>,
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
            raw: false,
            track: TrackParams::default(),
            follower: FollowerParams::default(),
            gait: GaitParams::default(),
        })
    }

    /// With `raw`, Panda candidates are scored as generated (no projection;
    /// the paper's protocol).
    pub fn with_raw(mut self, raw: bool) -> TaskScorer {
        self.raw = raw;
        self
    }

    /// The task's start `q_0` (the first 7 numbers of the ego state).
    fn panda_start(ego: &[f32]) -> [f64; 7] {
        let mut q0 = [0.0; 7];
        for (a, b) in q0.iter_mut().zip(ego) {
            *a = *b as f64;
        }
        q0
    }

    /// The scored candidate of a raw sample `rows` (`[T * D]` values, the
    /// model's layout) in `f64`: Panda projected from the task's start
    /// unless `raw` (module docs), AntMaze unchanged.
    pub fn prepare(&self, task: &ScoredTask<'_>, rows: &[f32]) -> Vec<f64> {
        let mut out: Vec<f64> = rows.iter().map(|&v| v as f64).collect();
        if let (Domain::Panda, Some(p), false) = (self.domain, &self.panda, self.raw) {
            let raw: Vec<[f64; 7]> = PANDA.rows(&out).map(|r| PANDA.state_array(r)).collect();
            let m = p.project(&Self::panda_start(task.ego), &raw);
            for (t, r) in out.chunks_exact_mut(PANDA.channels).enumerate() {
                r[PANDA.state.clone()].copy_from_slice(&m.q[t + 1]);
                r[PANDA.control.clone()].copy_from_slice(&m.u[t]);
            }
        }
        out
    }

    /// The joint path `q_0 ..= q_64` of a Panda candidate (rows in the
    /// [`PANDA`] layout): the task's start `q_0` (from `ego`) and the
    /// generated states.
    pub fn panda_states(ego: &[f32], rows: &[f64]) -> Vec<[f64; 7]> {
        let mut q = Vec::with_capacity(rows.len() / PANDA.channels + 1);
        q.push(Self::panda_start(ego));
        q.extend(PANDA.rows(rows).map(|r| PANDA.state_array(r)));
        q
    }

    /// The controls `u_0 .. u_63` of a Panda candidate ([`PANDA`] rows).
    pub fn panda_controls(rows: &[f64]) -> Vec<[f64; 7]> {
        PANDA.rows(rows).map(|r| PANDA.control_array(r)).collect()
    }

    /// The xy path of an AntMaze candidate ([`ANTMAZE`] rows).
    pub fn antmaze_path(rows: &[f64]) -> Vec<[f64; 2]> {
        ANTMAZE.rows(rows).map(|r| ANTMAZE.state_array(r)).collect()
    }

    /// Exact robustness at t = 0 of one candidate (`rows`: its `[T * D]`
    /// values, from [`Self::prepare`]); NaN is reported as `-inf`.
    pub fn robustness(&self, task: &ScoredTask<'_>, rows: &[f64]) -> f64 {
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

    /// The strict verdict, beyond the paper, of a candidate (`rows` from
    /// [`Self::prepare`]); evaluation asks it only of candidates whose
    /// formula robustness is > 0:
    /// - Panda, *executable*: the motion verdict datagen's demonstrations
    ///   pass ([`PandaScorer::check_motion`] from the task's start `q_0`:
    ///   start, `q_{t+1} = q_t + u_t dt`, `|u| <= 1` rad/s, joint limits,
    ///   the swept arm's real hulls clear of the table, the obstacles and
    ///   itself by 1 mm), with every failing check as a reason
    ///   ([`PandaScorer::motion_reasons`]).
    /// - AntMaze, *executed*: the candidate's xy path, anchored at the real
    ///   start, is tracked closed loop for 512 steps by the rapier ant with
    ///   the time-indexed tracker ([`track_path`]); it passes when the ant
    ///   stays upright and the formula's robustness on the executed torso
    ///   path is > 0. Wall contacts of the execution and whether the
    ///   generated path crosses a wall cell ([`wall_crossing`]) are recorded.
    pub fn strict(&self, task: &ScoredTask<'_>, rows: &[f64]) -> Verdict {
        match (self.domain, &self.panda) {
            (Domain::Panda, Some(p)) => {
                let q = Self::panda_states(task.ego, rows);
                let u = Self::panda_controls(rows);
                let reasons: Vec<String> = p
                    .motion_reasons(&q[0], &q, &u, &task.episode.record.objects)
                    .iter()
                    .map(|r| r.key().to_owned())
                    .collect();
                let clearance = if reasons.is_empty() {
                    p.check_motion(&q[0], &q, &u, &task.episode.record.objects)
                        .ok()
                } else {
                    None
                };
                Verdict {
                    pass: reasons.is_empty(),
                    reasons,
                    clearance,
                    ..Verdict::default()
                }
            }
            (Domain::Antmaze, _) => self.antmaze_executed(task, &Self::antmaze_path(rows)),
            (Domain::Panda, None) => Verdict {
                reasons: vec!["no_scorer".into()],
                ..Verdict::default()
            },
        }
    }

    /// AntMaze: the xy `path` executed closed loop from the episode's start
    /// state (its first demonstration's observation 0), see [`Self::strict`].
    pub fn antmaze_executed(&self, task: &ScoredTask<'_>, path: &[[f64; 2]]) -> Verdict {
        let crossing = Some(wall_crossing(&self.maze, path).is_some());
        let start = task
            .episode
            .demos
            .first()
            .and_then(|d| d.observations().ok())
            .and_then(|o| o.first().copied());
        let run = start.and_then(|s| {
            track_path(
                &self.maze,
                &s,
                path,
                &self.track,
                &self.follower,
                &self.gait,
            )
            .ok()
        });
        let Some(run) = run else {
            return Verdict {
                pass: false,
                reasons: vec!["no_start".into()],
                wall_crossing: crossing,
                ..Verdict::default()
            };
        };
        let mut reasons = Vec::new();
        if !run.execution.upright() {
            reasons.push("fall".to_owned());
        }
        let rho = antmaze_robustness(task.formula, task.aps, &run.execution.xy);
        if rho.is_nan() || rho <= 0.0 {
            reasons.push("executed_formula".to_owned());
        }
        reasons.sort();
        Verdict {
            pass: reasons.is_empty(),
            reasons,
            wall_crossing: crossing,
            wall_contact_steps: Some(run.wall_contact_steps),
            executed_robustness: Some(rho),
            execution: Some(run.execution),
            ..Verdict::default()
        }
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
