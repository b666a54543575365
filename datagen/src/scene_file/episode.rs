//! [`write_scene_episode`]: a checked [`Scene`] written as a one-record
//! episode file by the dataset's own episode writers, so its views, token
//! indices, graph, `/scene`, `/robot` and `/tf` are exactly what datagen
//! writes for a record (a planner's `plan.mcap`, and the input a model reads).

use std::path::{Path, PathBuf};

use vtla::episode::Domain;
use vtla::palette::Palette;

use super::check::Scene;
use crate::antmaze::{Ant, AntRecord, Maze};
use crate::episode::{AntEpisodes, EpisodeWriteError, EpisodeWriter, PandaEpisodes, Result};
use crate::panda::PandaRecord;

/// Family name of a scene file's record: its task is the user's, of no
/// dataset family.
pub const USER_FAMILY: &str = "user";
/// Family code of a scene file's record (the code `summary.json` keeps for
/// records without a family).
pub const USER_FAMILY_CODE: u32 = 255;

/// The demonstrations a scene episode carries.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneDemos {
    /// Panda demonstrations (65 states, 64 controls).
    Panda(Vec<crate::panda::Demonstration>),
    /// AntMaze demonstrations (513 observations, 512 actions).
    Antmaze(Vec<crate::antmaze::Demonstration>),
}

impl SceneDemos {
    /// One demonstration that stays at the scene's start state: Panda `q0`
    /// held with zero controls, AntMaze the standing ant at the start
    /// position with zero actions. It carries the start state (the model's
    /// `ego` input) where a model reads a record's first demonstration.
    pub fn start_state(scene: &Scene) -> SceneDemos {
        match scene.domain {
            Domain::Panda => SceneDemos::Panda(vec![crate::panda::Demonstration {
                q: vec![scene.q0; crate::panda::STEPS + 1],
                u: vec![[0.0; 7]; crate::panda::STEPS],
                robustness: 0.0,
                clearance: 0.0,
            }]),
            Domain::Antmaze => {
                let maze = Maze::large();
                let xy = scene.start_xy.unwrap_or([0.0, 0.0]);
                let obs = Ant::new(Some(&maze), xy).observation();
                let steps = crate::antmaze::HORIZON;
                let cell = scene.start_cell.unwrap_or((0, 0));
                SceneDemos::Antmaze(vec![crate::antmaze::Demonstration {
                    observations: vec![obs; steps + 1],
                    actions: vec![[0.0; crate::antmaze::ACT_DIM]; steps],
                    xy: vec![xy; steps],
                    route: vec![[cell.0, cell.1]],
                    robustness: 0.0,
                    final_distance: 0.0,
                }])
            }
        }
    }
}

/// Writes `scene` as record 0 (family [`USER_FAMILY`]) of the new episode
/// file `path` (never replacing one): views in `palettes` at `resolution`
/// pixels, `demos` as its demonstrations (demonstration 0 drives `/tf` and
/// the robustness trace). AntMaze: the record's `goal_cell` is its start
/// cell (a user's task names no goal cell).
pub fn write_scene_episode(
    path: &Path,
    scene: &Scene,
    palettes: &[Palette],
    resolution: u32,
    seed: u64,
    demos: SceneDemos,
) -> Result<PathBuf> {
    let mut w = EpisodeWriter::builder(scene.domain).create(path)?;
    match demos {
        SceneDemos::Panda(demos) => {
            if scene.domain != Domain::Panda {
                return Err(EpisodeWriteError::Config(
                    "Panda demonstrations for an AntMaze scene".into(),
                ));
            }
            let mut episodes = PandaEpisodes::new(resolution, palettes.to_vec())?;
            episodes.write_robot(&mut w, 0)?;
            // `family` / `family_code` are not written: write_labelled takes the label.
            let rec = PandaRecord {
                index: 0,
                family: crate::panda::Family::ReachStay,
                family_code: 0,
                formula: scene.formula.to_string(),
                formula_json: scene.formula.clone(),
                formula_id: vtla::episode::formula_id(&scene.formula.to_string()),
                objects: scene.objects.clone(),
                demos,
            };
            episodes.write_labelled(&mut w, &rec, seed, USER_FAMILY, USER_FAMILY_CODE)?;
        }
        SceneDemos::Antmaze(demos) => {
            let (Domain::Antmaze, Some(cell)) = (scene.domain, scene.start_cell) else {
                return Err(EpisodeWriteError::Config(
                    "AntMaze demonstrations for a scene without a start cell".into(),
                ));
            };
            let mut episodes = AntEpisodes::new(resolution, palettes.to_vec())?;
            episodes.write_robot(&mut w, 0)?;
            // `family` / `family_code` are not written: write_labelled takes the label.
            let rec = AntRecord {
                index: 0,
                seed,
                family: crate::antmaze::Family::Reach,
                family_code: 0,
                formula: scene.formula.to_string(),
                objects: scene.objects.clone(),
                start_cell: [cell.0, cell.1],
                goal_cell: [cell.0, cell.1],
                demos,
            };
            episodes.write_labelled(&mut w, &rec, USER_FAMILY, USER_FAMILY_CODE)?;
        }
    }
    w.add_record(0);
    w.finish()
}
