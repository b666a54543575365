//! [`TaskSet`]: the fixed evaluation task sets of the protocol (docs/reference.md
//! section 6), chosen from a dataset's index alone, so every run and every
//! machine evaluates the same tasks.
//!
//! Candidates are the validation split's records (split by formula id, so no
//! validation formula is ever trained on) in record order; a set keeps the
//! first record of each formula it has not seen:
//! - Panda `holdout`: from position 128 (`offset`) of that list, 128 formulas.
//! - Panda `tune`: from position 0, 128 formulas not in `holdout` (disjoint by
//!   construction: zero formula-id overlap with each other and with training).
//! - AntMaze `antmaze64`: from position 0, 64 formulas.
//! - `all`: `holdout` then `tune` (Panda), `antmaze64` (AntMaze).
//!
//! Each [`Task`] has a stable [`TaskKey`] (dataset id, record, formula id),
//! which paired comparisons match on.

use std::collections::BTreeSet;
use std::fmt;

use serde::{Deserialize, Serialize};
use vtla::episode::{Dataset, Domain, IndexEntry};

/// Stable identity of a task.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct TaskKey {
    /// Dataset id (first 16 hex digits of SHA-256 of its `index.json`).
    pub dataset: String,
    /// Record index.
    pub record: u64,
    /// Formula id.
    pub formula_id: String,
}

impl fmt::Display for TaskKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}/{}", self.dataset, self.record, self.formula_id)
    }
}

/// One evaluation task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Task {
    /// Its key.
    pub key: TaskKey,
    /// Formula family code (0 reach/stay, 1 and/or, 2 sequential, 3 until).
    pub family: u32,
}

/// The named sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum TaskSet {
    /// Panda: 128 formulas from validation position 128.
    Holdout,
    /// Panda: 128 formulas disjoint from `holdout`.
    Tune,
    /// AntMaze: 64 formulas from validation position 0.
    Antmaze64,
    /// `holdout` + `tune` (Panda) or `antmaze64` (AntMaze).
    All,
}

impl TaskSet {
    /// Stable name.
    pub fn name(self) -> &'static str {
        match self {
            TaskSet::Holdout => "holdout",
            TaskSet::Tune => "tune",
            TaskSet::Antmaze64 => "antmaze64",
            TaskSet::All => "all",
        }
    }
}

/// Offsets and sizes of the sets; the defaults are the protocol's. Smaller
/// values serve small datasets (tests, quick looks) and are recorded with
/// every result.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetSizes {
    /// Start of `holdout` in the validation list.
    pub holdout_offset: usize,
    /// Formulas per Panda set.
    pub panda: usize,
    /// Formulas of `antmaze64`.
    pub antmaze: usize,
}

impl Default for SetSizes {
    fn default() -> SetSizes {
        SetSizes {
            holdout_offset: 128,
            panda: 128,
            antmaze: 64,
        }
    }
}

/// Why a set cannot be formed.
#[derive(Debug, thiserror::Error)]
pub enum TaskSetError {
    /// The set does not exist for the dataset's domain.
    #[error("task set {set} is not defined for {domain:?} datasets (use {hint})")]
    WrongDomain {
        /// Requested set.
        set: &'static str,
        /// Dataset domain.
        domain: Domain,
        /// Sets that exist.
        hint: &'static str,
    },
    /// Too few distinct validation formulas.
    #[error(
        "task set {set} needs {want} distinct validation formulas from position {offset}, the dataset has {have}; generate more records or pass --set-size/--set-offset"
    )]
    TooFew {
        /// Requested set.
        set: &'static str,
        /// Formulas needed.
        want: usize,
        /// Formulas available.
        have: usize,
        /// Start position.
        offset: usize,
    },
}

/// First record of each formula not in `skip`, from position `offset` of
/// `val`, up to `want`.
fn distinct<'a>(
    val: &[&'a IndexEntry],
    offset: usize,
    want: usize,
    skip: &BTreeSet<String>,
) -> Vec<&'a IndexEntry> {
    let mut seen = skip.clone();
    val.iter()
        .skip(offset)
        .filter(|e| seen.insert(e.formula_id.clone()))
        .take(want)
        .copied()
        .collect()
}

/// The tasks of `set` in dataset `ds` (id `dataset_id`), in set order.
pub fn select(
    ds: &Dataset,
    dataset_id: &str,
    set: TaskSet,
    sizes: SetSizes,
) -> Result<Vec<Task>, TaskSetError> {
    let domain = ds.index().domain;
    let mut val: Vec<&IndexEntry> = ds.split(vtla::episode::Split::Val).collect();
    val.sort_by_key(|e| e.record);
    let task = |e: &IndexEntry| Task {
        key: TaskKey {
            dataset: dataset_id.to_owned(),
            record: e.record,
            formula_id: e.formula_id.clone(),
        },
        family: e.family,
    };
    let take = |name: &'static str, offset: usize, want: usize, skip: &BTreeSet<String>| {
        let got = distinct(&val, offset, want, skip);
        if got.len() < want {
            return Err(TaskSetError::TooFew {
                set: name,
                want,
                have: got.len(),
                offset,
            });
        }
        Ok(got)
    };
    let none = BTreeSet::new();
    let entries: Vec<&IndexEntry> = match (domain, set) {
        (Domain::Panda, TaskSet::Antmaze64) => {
            return Err(TaskSetError::WrongDomain {
                set: set.name(),
                domain,
                hint: "holdout, tune or all",
            });
        }
        (Domain::Antmaze, TaskSet::Holdout | TaskSet::Tune) => {
            return Err(TaskSetError::WrongDomain {
                set: set.name(),
                domain,
                hint: "antmaze64 or all",
            });
        }
        (Domain::Antmaze, _) => take("antmaze64", 0, sizes.antmaze, &none)?,
        (Domain::Panda, _) => {
            let holdout = take("holdout", sizes.holdout_offset, sizes.panda, &none)?;
            let used: BTreeSet<String> = holdout.iter().map(|e| e.formula_id.clone()).collect();
            match set {
                TaskSet::Holdout => holdout,
                TaskSet::Tune => take("tune", 0, sizes.panda, &used)?,
                _ => {
                    let tune = take("tune", 0, sizes.panda, &used)?;
                    holdout.into_iter().chain(tune).collect()
                }
            }
        }
    };
    Ok(entries.into_iter().map(task).collect())
}
