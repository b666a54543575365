//! [`Summary`]: the `summary.json` of a generated dataset, for every domain.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Per-family counts.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FamilyCounts {
    /// The family's name (`reach_stay`, `and_or`, ...; empty for a code
    /// without one, such as 255 for records whose scene could not be drawn).
    #[serde(default)]
    pub name: String,
    /// Records of the family.
    pub records: u64,
    /// Records with a verified demonstration.
    pub solved: u64,
}

/// What happened to the simulated rollouts of AntMaze records (all zero for
/// Panda): every rollout run, kept or not.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct RolloutCounts {
    /// Rollouts run.
    pub run: u64,
    /// Rollouts rejected because the ant fell (torso below 0.3 m or
    /// flipped; `antmaze::execute::upright`).
    pub fell: u64,
    /// Rollouts rejected because the ant got stuck far from the goal.
    pub stuck: u64,
    /// Rollouts rejected because they ended 0.35 m or more from the goal.
    pub missed_goal: u64,
    /// Rollouts in which some part of the ant touched a wall.
    pub with_wall_contact: u64,
    /// Control steps (0.05 s) with a wall contact, over all rollouts.
    pub wall_contact_steps: u64,
}

impl RolloutCounts {
    /// Adds `o` to these counts.
    pub fn add(&mut self, o: &RolloutCounts) {
        self.run += o.run;
        self.fell += o.fell;
        self.stuck += o.stuck;
        self.missed_goal += o.missed_goal;
        self.with_wall_contact += o.with_wall_contact;
        self.wall_contact_steps += o.wall_contact_steps;
    }
}

/// One record's result, as the summary counts it.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordTally {
    /// Family code.
    pub family: u8,
    /// Verified demonstrations kept.
    pub demos: u64,
    /// Why the record has none (`None` when solved).
    pub failure: Option<String>,
    /// Scenes the record's sampler redrew under a rule beyond the
    /// reference's (Panda: the unreachable-task rule; 0 for AntMaze).
    pub rejected_scenes: u64,
    /// The record's AntMaze rollouts (zero for Panda).
    pub rollouts: RolloutCounts,
}

/// `summary.json`: `{"records", "solved", "demos", "per_family": {"0": {"name",
/// "records", "solved"}, ...}, "failures": {reason: count}, "seconds_per_record",
/// "median_record_seconds", "rejected_scenes", "rollouts": {"run", "fell",
/// "stuck", "missed_goal", "with_wall_contact", "wall_contact_steps"}}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Records generated.
    pub records: u64,
    /// Records with at least one verified demonstration.
    pub solved: u64,
    /// Verified demonstrations in total.
    pub demos: u64,
    /// Per family code ("0".."3"), with the family's name; every family is listed.
    pub per_family: BTreeMap<String, FamilyCounts>,
    /// Failure reasons of unsolved records. Panda: `unsolved_robustness`,
    /// `unsolved_collision`, `unsolved_limits` (what the best candidate of
    /// the last round still lacked), `scene_rejected` (every placed scene
    /// broke the unreachable-task rule) or `scene: ...`; AntMaze: the names of
    /// its `Failure` variants.
    pub failures: BTreeMap<String, u64>,
    /// Wall-clock seconds of the whole run per record, all threads together
    /// (non-deterministic, like the next field).
    pub seconds_per_record: f64,
    /// Median over records of the seconds one worker thread (one core) spent
    /// sampling and solving the record, rendering and writing excluded; 0
    /// when not measured.
    #[serde(default)]
    pub median_record_seconds: f64,
    /// Scenes redrawn, over all records, because they broke a rule beyond
    /// the reference's (Panda: a task no trajectory of the real arm satisfies, see
    /// `SceneConfig::reject_unreachable_tasks`; always 0 for AntMaze).
    #[serde(default)]
    pub rejected_scenes: u64,
    /// AntMaze rollouts over all records: run, rejected for a fall, for
    /// getting stuck or for missing the goal, and wall contacts (rollouts
    /// with any, and control steps with one); all zero for Panda.
    #[serde(default)]
    pub rollouts: RolloutCounts,
}

impl Summary {
    /// Counts `tallies` of a run that took `seconds` of wall-clock time;
    /// `families` are the family names by code.
    pub fn new(
        tallies: impl IntoIterator<Item = RecordTally>,
        families: &[&str],
        seconds: f64,
    ) -> Summary {
        let mut per_family: BTreeMap<String, FamilyCounts> = families
            .iter()
            .enumerate()
            .map(|(code, name)| {
                let counts = FamilyCounts {
                    name: (*name).to_owned(),
                    ..FamilyCounts::default()
                };
                (code.to_string(), counts)
            })
            .collect();
        let (mut records, mut solved, mut demos) = (0, 0, 0);
        let mut failures = BTreeMap::new();
        let mut rejected_scenes = 0;
        let mut rollouts = RolloutCounts::default();
        for t in tallies {
            records += 1;
            rollouts.add(&t.rollouts);
            rejected_scenes += t.rejected_scenes;
            demos += t.demos;
            let e = per_family.entry(t.family.to_string()).or_default();
            e.records += 1;
            if t.demos > 0 {
                e.solved += 1;
                solved += 1;
            }
            if let Some(reason) = t.failure {
                *failures.entry(reason).or_insert(0) += 1;
            }
        }
        Summary {
            records,
            solved,
            demos,
            per_family,
            failures,
            seconds_per_record: if records > 0 {
                seconds / records as f64
            } else {
                0.0
            },
            median_record_seconds: 0.0,
            rejected_scenes,
            rollouts,
        }
    }

    /// Sets [`Summary::median_record_seconds`] from per-record timings.
    pub fn with_record_seconds(mut self, mut seconds: Vec<f64>) -> Summary {
        seconds.sort_by(f64::total_cmp);
        let n = seconds.len();
        self.median_record_seconds = match n {
            0 => 0.0,
            _ if n % 2 == 1 => seconds[n / 2],
            _ => 0.5 * (seconds[n / 2 - 1] + seconds[n / 2]),
        };
        self
    }
}

impl Summary {
    /// The short table `datagen` prints at the end of a run: totals, one row
    /// per family (by name), the failure reasons and the time (`seconds` of
    /// wall-clock time, this run's).
    pub fn table(&self, seconds: f64) -> String {
        use std::fmt::Write as _;
        let pct = |n: u64, of: u64| {
            if of == 0 {
                0.0
            } else {
                100.0 * n as f64 / of as f64
            }
        };
        let mut t = String::new();
        let _ = writeln!(
            t,
            "{:<16} {:>8} {:>8} {:>7} {:>7}",
            "family", "records", "solved", "rate", "demos"
        );
        let mut families: Vec<(&String, &FamilyCounts)> = self.per_family.iter().collect();
        families.sort_by_key(|(code, _)| code.parse::<u32>().unwrap_or(u32::MAX));
        for (code, f) in families {
            let name = if f.name.is_empty() {
                code.as_str()
            } else {
                f.name.as_str()
            };
            let _ = writeln!(
                t,
                "{:<16} {:>8} {:>8} {:>6.1}%",
                name,
                f.records,
                f.solved,
                pct(f.solved, f.records)
            );
        }
        let _ = writeln!(
            t,
            "{:<16} {:>8} {:>8} {:>6.1}% {:>7}",
            "all",
            self.records,
            self.solved,
            pct(self.solved, self.records),
            self.demos
        );
        if self.failures.is_empty() {
            let _ = writeln!(t, "failures: none");
        } else {
            let list: Vec<String> = self
                .failures
                .iter()
                .map(|(k, n)| format!("{k} {n}"))
                .collect();
            let _ = writeln!(t, "failures: {}", list.join(", "));
        }
        let r = &self.rollouts;
        if r.run > 0 {
            let _ = writeln!(
                t,
                "rollouts: {} run, {} fell, {} stuck, {} missed the goal, {} touched a wall ({} steps)",
                r.run, r.fell, r.stuck, r.missed_goal, r.with_wall_contact, r.wall_contact_steps
            );
        }
        let per = if self.records > 0 {
            seconds / self.records as f64
        } else {
            0.0
        };
        let _ = write!(t, "time: {seconds:.1} s ({per:.2} s per record)");
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        let s = Summary::new(std::iter::empty(), &["a", "b", "c", "d"], 0.0);
        assert_eq!(
            s.clone()
                .with_record_seconds(vec![3.0, 1.0, 2.0])
                .median_record_seconds,
            2.0
        );
        assert_eq!(
            s.clone()
                .with_record_seconds(vec![4.0, 1.0, 2.0, 3.0])
                .median_record_seconds,
            2.5
        );
        assert_eq!(s.with_record_seconds(Vec::new()).median_record_seconds, 0.0);
    }
}
