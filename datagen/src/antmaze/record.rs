//! [`AntRecord`]: one AntMaze dataset record and its verified
//! [`Demonstration`]s, as generation makes them; the episode writer
//! (`crate::episode::AntEpisodes`) turns them into MCAP messages.

use serde::{Deserialize, Serialize};
use vtla::scene::SceneObject;

use super::ant::{ACT_DIM, OBS_DIM};
use super::tasks::Family;

/// One verified demonstration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Demonstration {
    /// 513 observations (29 numbers, layout in [`super::ant`]).
    pub observations: Vec<[f64; OBS_DIM]>,
    /// 512 actions (MuJoCo actuator order).
    pub actions: Vec<[f64; ACT_DIM]>,
    /// Torso xy of the 512 scored samples (observations 0..512).
    pub xy: Vec<[f64; 2]>,
    /// The planned cell route `[row, col]` the follower tracked.
    pub route: Vec<[usize; 2]>,
    /// Exact robustness of the record's formula on `xy` (> 0).
    pub robustness: f64,
    /// Final distance of the torso to the goal centre (m, < 0.35).
    pub final_distance: f64,
}

/// One AntMaze record: a task and its verified demonstrations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AntRecord {
    /// Record index in the dataset.
    pub index: u64,
    /// Dataset seed.
    pub seed: u64,
    /// Task family.
    pub family: Family,
    /// Family code 0..3.
    pub family_code: u8,
    /// The formula in canonical text form; predicates are object labels `O<id>`.
    pub formula: String,
    /// The regions: id, role (target / key / door), disc centre and radius.
    pub objects: Vec<SceneObject>,
    /// Start cell `[row, col]`.
    pub start_cell: [usize; 2],
    /// Final goal cell `[row, col]`.
    pub goal_cell: [usize; 2],
    /// Verified demonstrations (at least one).
    pub demos: Vec<Demonstration>,
}
