//! [`SceneFile`]: the TOML document of a scene and its task, as written.
//!
//! The types hold what the file says, unchecked (roles and shapes as text,
//! cells as signed integers), so that [`SceneFile::check`] can name a bad
//! value and what is allowed instead of a deserialiser's type error.

use std::path::Path;

use serde::{Deserialize, Serialize};
use vtla::episode::{Domain, Episode};
use vtla::robot::PANDA_Q0;
use vtla::scene::{ObjectRole, SceneObject, Shape};

use super::error::{Result, SceneFileError};
use crate::antmaze::Maze;

/// A scene file (`docs/scene-file.md`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// `panda` or `antmaze`.
    pub domain: Domain,
    /// The task in the project's STL syntax (`--task` overrides it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<String>,
    /// Panda: the start joint angles (rad, 7 values; default: the dataset's
    /// `[0, 0, 0, -2, 0, 1.867502, 0]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q0: Option<Vec<f64>>,
    /// AntMaze: the start cell `[row, col]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_cell: Option<Vec<i64>>,
    /// AntMaze: the start torso position `[x, y]` (m; default: the start
    /// cell's centre).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<Vec<f64>>,
    /// Panda: the objects on the table.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub objects: Vec<ObjectEntry>,
    /// AntMaze: the regions (discs of radius 1 m at maze-cell centres).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub regions: Vec<RegionEntry>,
}

/// One Panda object (`[[objects]]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectEntry {
    /// Identity `O0` .. `O10`.
    pub id: String,
    /// `target` or `obstacle`.
    pub role: String,
    /// `cube` (targets) or `sphere` (obstacles).
    pub shape: String,
    /// Centre `[x, y, z]` (m, world frame).
    pub centre: Vec<f64>,
    /// Cube half-size or sphere radius (m).
    pub size: f64,
}

/// One AntMaze region (`[[regions]]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionEntry {
    /// Identity `O0` .. `O10`.
    pub id: String,
    /// Maze cell `[row, col]` of the disc's centre.
    pub cell: Vec<i64>,
    /// `target` (default), `key` or `door`: how the generator's families use
    /// the region (the predicate `O<id>` is a reach whatever the role).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub role: Option<String>,
}

/// The name of a role, as the episode format writes it.
pub(crate) fn role_name(r: ObjectRole) -> &'static str {
    match r {
        ObjectRole::Target => "target",
        ObjectRole::Obstacle => "obstacle",
        ObjectRole::Key => "key",
        ObjectRole::Door => "door",
    }
}

/// The name of a shape, as the episode format writes it.
pub(crate) fn shape_name(s: Shape) -> &'static str {
    match s {
        Shape::Cube => "cube",
        Shape::Sphere => "sphere",
        Shape::Disc => "disc",
    }
}

impl SceneFile {
    /// Reads and parses `path` (no rule checked yet: see [`SceneFile::check`]).
    pub fn load(path: &Path) -> Result<SceneFile> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneFileError::Io {
            path: path.to_owned(),
            source,
        })?;
        SceneFile::parse(path, &text)
    }

    /// Parses `text` (named `path` in errors).
    pub fn parse(path: &Path, text: &str) -> Result<SceneFile> {
        toml::from_str(text).map_err(|e| SceneFileError::Toml {
            path: path.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        })
    }

    /// The TOML text of the file (floats written so they read back bit-exact).
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| SceneFileError::Toml {
            path: "scene".into(),
            message: e.to_string(),
        })
    }

    /// The scene and task of a stored record, as a scene file: Panda objects
    /// with their stored geometry (`q0` only when it is not the dataset's);
    /// AntMaze regions by cell, the start cell and the start torso position
    /// of demonstration 0.
    pub fn from_episode(ep: &Episode) -> Result<SceneFile> {
        let rec = &ep.record;
        let err = |reason: String| SceneFileError::Export {
            record: rec.index,
            reason,
        };
        let mut file = SceneFile {
            domain: rec.domain,
            task: Some(rec.formula.clone()),
            q0: None,
            start_cell: None,
            start: None,
            objects: Vec::new(),
            regions: Vec::new(),
        };
        let demo = ep
            .demos
            .first()
            .ok_or_else(|| err("no demonstration".into()))?;
        match rec.domain {
            Domain::Panda => {
                let q = demo.q().map_err(|e| err(e.to_string()))?;
                let q0 = q.first().ok_or_else(|| err("empty q".into()))?;
                if q0
                    .iter()
                    .zip(&PANDA_Q0)
                    .any(|(a, b)| a.to_bits() != b.to_bits())
                {
                    file.q0 = Some(q0.to_vec());
                }
                file.objects = rec
                    .objects
                    .iter()
                    .map(|o| ObjectEntry {
                        id: o.label(),
                        role: role_name(o.role).into(),
                        shape: shape_name(o.shape).into(),
                        centre: o.centre.to_vec(),
                        size: o.size,
                    })
                    .collect();
            }
            Domain::Antmaze => {
                let maze = Maze::large();
                let start_cell = rec
                    .extra
                    .get("start_cell")
                    .and_then(|v| serde_json::from_value::<[i64; 2]>(v.clone()).ok())
                    .ok_or_else(|| err("no start_cell in the record's extra".into()))?;
                file.start_cell = Some(start_cell.to_vec());
                let obs = demo.observations().map_err(|e| err(e.to_string()))?;
                let o0 = obs
                    .first()
                    .ok_or_else(|| err("empty observations".into()))?;
                file.start = Some(vec![o0[0], o0[1]]);
                file.regions = rec
                    .objects
                    .iter()
                    .map(|o| region_of(&maze, o).map_err(&err))
                    .collect::<Result<_>>()?;
            }
        }
        Ok(file)
    }
}

/// The region entry of a stored AntMaze disc: it must sit exactly on a cell
/// centre (the generator places every disc there).
fn region_of(maze: &Maze, o: &SceneObject) -> std::result::Result<RegionEntry, String> {
    let xy = [o.centre[0], o.centre[1]];
    let cell = maze
        .world_to_cell(xy)
        .ok_or_else(|| format!("{} at {xy:?} is outside the maze", o.label()))?;
    if maze.cell_centre(cell) != xy {
        return Err(format!(
            "{} at {xy:?} is not at the centre of cell {cell:?}",
            o.label()
        ));
    }
    Ok(RegionEntry {
        id: o.label(),
        cell: vec![cell.0 as i64, cell.1 as i64],
        role: (o.role != ObjectRole::Target).then(|| role_name(o.role).to_owned()),
    })
}
