//! [`Episode`]: one record read back, with its parts ([`Demonstration`],
//! [`Array`], [`EpisodeImage`]), as [`super::EpisodeReader`] decodes them
//! from the file's messages.

use std::collections::BTreeMap;
use std::path::PathBuf;

use super::format::{DemoMsg, RecordMsg};
use super::{EpisodeError, Result};
use crate::camera::CameraCalibration;
use crate::stl::TaskGraph;

/// One demonstration of a record, decoded.
#[derive(Clone, Debug, PartialEq)]
pub struct Demonstration {
    /// Demonstration number within the record.
    pub demo: u32,
    /// Exact robustness at t = 0.
    pub robustness: f64,
    /// Named arrays (see [`DemoMsg::arrays`]).
    pub arrays: BTreeMap<String, Array>,
    /// Named scalars (see [`DemoMsg::scalars`]).
    pub scalars: BTreeMap<String, f64>,
    /// AntMaze cell route.
    pub route: Vec<[usize; 2]>,
}

/// A dense `f64` array, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    /// Dimensions.
    pub shape: Vec<usize>,
    /// Values.
    pub data: Vec<f64>,
}

impl Array {
    /// Rows of a 2-D array with `N` columns.
    pub fn rows<const N: usize>(&self) -> Option<Vec<[f64; N]>> {
        if self.shape.len() != 2 || self.shape[1] != N {
            return None;
        }
        Some(
            self.data
                .chunks_exact(N)
                .map(|c| {
                    let mut r = [0.0; N];
                    r.copy_from_slice(c);
                    r
                })
                .collect(),
        )
    }
}

impl Demonstration {
    pub(super) fn from_msg(m: DemoMsg) -> Result<Demonstration> {
        let mut arrays = BTreeMap::new();
        for (name, a) in &m.arrays {
            arrays.insert(
                name.clone(),
                Array {
                    shape: a.shape.clone(),
                    data: a.values(name)?,
                },
            );
        }
        Ok(Demonstration {
            demo: m.demo,
            robustness: m.robustness,
            arrays,
            scalars: m.scalars,
            route: m.route,
        })
    }

    fn rows<const N: usize>(&self, name: &str) -> Result<Vec<[f64; N]>> {
        let a = self.arrays.get(name).ok_or_else(|| EpisodeError::Array {
            name: name.to_owned(),
            reason: "missing".into(),
        })?;
        a.rows::<N>().ok_or_else(|| EpisodeError::Array {
            name: name.to_owned(),
            reason: format!("shape {:?}, expected [_, {N}]", a.shape),
        })
    }

    /// Panda: the 65 joint configurations.
    pub fn q(&self) -> Result<Vec<[f64; 7]>> {
        self.rows("q")
    }

    /// Panda: the 64 joint velocities.
    pub fn u(&self) -> Result<Vec<[f64; 7]>> {
        self.rows("u")
    }

    /// AntMaze: the 513 observations.
    pub fn observations(&self) -> Result<Vec<[f64; 29]>> {
        self.rows("observations")
    }

    /// AntMaze: the 512 actions.
    pub fn actions(&self) -> Result<Vec<[f64; 8]>> {
        self.rows("actions")
    }
}

/// One image of a record (`foxglove.CompressedImage`, PNG).
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeImage {
    /// Topic it was read from.
    pub topic: String,
    /// View name.
    pub view: String,
    /// Palette name (`unique`, `legacy`; `none` for the AntMaze map).
    pub palette: String,
    /// Frame id of the message.
    pub frame_id: String,
    /// Format (`png`).
    pub format: String,
    /// Encoded bytes.
    pub png: Vec<u8>,
}

impl EpisodeImage {
    /// Decodes the PNG into RGB pixels.
    pub fn decode(&self, record: u64) -> Result<image::RgbImage> {
        image::load_from_memory_with_format(&self.png, image::ImageFormat::Png)
            .map(|i| i.to_rgb8())
            .map_err(|e| EpisodeError::Image {
                topic: self.topic.clone(),
                record,
                reason: e.to_string(),
            })
    }
}

/// One record read back: task, graph, images, calibrations, token indices
/// and demonstrations.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// The file it came from.
    pub file: PathBuf,
    /// The record message: task text and JSON, family, formula id, split,
    /// objects, predicates, graph, views with calibrations, token indices.
    pub record: RecordMsg,
    /// Demonstrations, by number.
    pub demos: Vec<Demonstration>,
    /// Images in topic order.
    pub images: Vec<EpisodeImage>,
    /// Calibrations decoded from the `foxglove.CameraCalibration` messages, by view.
    pub calibrations: BTreeMap<String, CameraCalibration>,
    /// Per-step exact robustness of demonstration 0.
    pub robustness: Vec<f64>,
}

impl Episode {
    /// Record index.
    pub fn index(&self) -> u64 {
        self.record.index
    }

    /// The image of `view` in `palette`, if present.
    pub fn image(&self, view: &str, palette: &str) -> Option<&EpisodeImage> {
        self.images
            .iter()
            .find(|i| i.view == view && i.palette == palette)
    }

    /// Rebuilds the task graph from the formula and the predicate table.
    pub fn graph(&self) -> crate::stl::Result<TaskGraph> {
        TaskGraph::new(&self.record.formula_json, &self.record.aps)
    }
}
