//! [`Summary`]: the `summary.json` of a generated dataset, for every domain.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Per-family counts.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FamilyCounts {
    /// Records of the family.
    pub records: u64,
    /// Records with a verified demonstration.
    pub solved: u64,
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
}

/// `summary.json`: `{"records", "solved", "demos", "per_family": {"0": {"records",
/// "solved"}, ...}, "failures": {reason: count}, "seconds_per_record",
/// "median_record_seconds", "rejected_scenes"}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Records generated.
    pub records: u64,
    /// Records with at least one verified demonstration.
    pub solved: u64,
    /// Verified demonstrations in total.
    pub demos: u64,
    /// Per family code ("0".."3"); every family is listed.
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
}

impl Summary {
    /// Counts `tallies` of a run that took `seconds` of wall-clock time.
    pub fn new(
        tallies: impl IntoIterator<Item = RecordTally>,
        families: u8,
        seconds: f64,
    ) -> Summary {
        let mut per_family: BTreeMap<String, FamilyCounts> = (0..families)
            .map(|f| (f.to_string(), FamilyCounts::default()))
            .collect();
        let (mut records, mut solved, mut demos) = (0, 0, 0);
        let mut failures = BTreeMap::new();
        let mut rejected_scenes = 0;
        for t in tallies {
            records += 1;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        let s = Summary::new(std::iter::empty(), 4, 0.0);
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
