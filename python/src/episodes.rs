//! `vtla.episodes`: [`PyDataset`] (`_Dataset`, wrapped by the Python class
//! `vtla.episodes.Dataset`) and `EpisodeError`.
//!
//! A record crosses to Python as a dict of parts (the record message as
//! JSON text, demonstrations with numpy arrays, decoded `H x W x 3` views,
//! calibrations, per-step robustness, the task handle for the scorers);
//! `python/vtla/episodes.py` turns it into the documented classes.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::IntoPyArray;
use numpy::ndarray::{Array3, ArrayD, IxDyn};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyIndexError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use vtla::episode::{Dataset, Episode, EpisodeError as CoreError};

use crate::score::PyTask;

create_exception!(
    vtla.episodes,
    EpisodeError,
    PyException,
    "A dataset or episode file that cannot be read: a CRC mismatch, a\ntruncated or malformed file, a bad index. The message names the file\nand the byte offset; the attributes `path` and `offset` hold them\n(`offset` is None for errors that concern no position)."
);

/// `EpisodeError` with `path` and `offset` attributes from a core error.
pub(crate) fn episode_error(py: Python<'_>, e: &CoreError) -> PyErr {
    let (path, offset) = match e {
        CoreError::Io { path, .. } | CoreError::Index { path, .. } => (Some(path), None),
        CoreError::Truncated { path, offset, .. }
        | CoreError::Malformed { path, offset, .. }
        | CoreError::Message { path, offset, .. } => (Some(path), Some(*offset)),
        CoreError::Version { path, .. } | CoreError::MissingRecord { path, .. } => {
            (Some(path), None)
        }
        _ => (None, None),
    };
    let mut text = e.to_string();
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        text.push_str(&format!(": {s}"));
        source = s.source();
    }
    let err = EpisodeError::new_err(text);
    let v = err.value(py);
    // Attribute writes on a fresh exception instance do not fail in practice;
    // the message carries the same facts.
    let _ = v.setattr("path", path.map(|p| p.display().to_string()));
    let _ = v.setattr("offset", offset);
    err
}

/// The episode reader of the core crate on one dataset directory.
///
/// Opening reads ``index.json``; each episode file is opened once, on first
/// use. Reading a record checks the CRC of every chunk it decompresses.
#[pyclass(frozen, module = "vtla.episodes", name = "_Dataset")]
pub(crate) struct PyDataset {
    inner: Arc<Dataset>,
    dir: PathBuf,
}

/// A record read and its images decoded, off the GIL.
struct Loaded {
    episode: Episode,
    /// `(topic, view, palette, pixels H x W x 3)`.
    images: Vec<(String, String, String, Array3<u8>)>,
}

fn load(ds: &Dataset, k: usize) -> Result<Loaded, CoreError> {
    let episode = ds.get(k)?;
    let images = episode
        .images
        .iter()
        .map(|im| {
            let rgb = im.decode(episode.index())?;
            let (w, h) = rgb.dimensions();
            let pixels = Array3::from_shape_vec((h as usize, w as usize, 3), rgb.into_raw())
                .map_err(|e| CoreError::Image {
                    topic: im.topic.clone(),
                    record: episode.index(),
                    reason: e.to_string(),
                })?;
            Ok((
                im.topic.clone(),
                im.view.clone(),
                im.palette.clone(),
                pixels,
            ))
        })
        .collect::<Result<_, CoreError>>()?;
    Ok(Loaded { episode, images })
}

fn json_err(e: serde_json::Error) -> PyErr {
    PyValueError::new_err(e.to_string())
}

impl PyDataset {
    fn parts<'py>(&self, py: Python<'py>, loaded: Loaded) -> PyResult<Bound<'py, PyDict>> {
        let Loaded { episode, images } = loaded;
        let d = PyDict::new(py);
        d.set_item("file", episode.file.display().to_string())?;
        d.set_item(
            "message",
            serde_json::to_string(&episode.record).map_err(json_err)?,
        )?;
        let demos = PyList::empty(py);
        for demo in &episode.demos {
            let dd = PyDict::new(py);
            dd.set_item("demo", demo.demo)?;
            dd.set_item("robustness", demo.robustness)?;
            dd.set_item("scalars", demo.scalars.clone())?;
            dd.set_item("route", demo.route.clone())?;
            let arrays = PyDict::new(py);
            for (name, a) in &demo.arrays {
                let arr = ArrayD::from_shape_vec(IxDyn(&a.shape), a.data.clone())
                    .map_err(|e| PyValueError::new_err(format!("array {name}: {e}")))?;
                arrays.set_item(name, arr.into_pyarray(py))?;
            }
            dd.set_item("arrays", arrays)?;
            demos.append(dd)?;
        }
        d.set_item("demos", demos)?;
        let imgs = PyList::empty(py);
        for (topic, view, palette, pixels) in images {
            imgs.append((topic, view, palette, pixels.into_pyarray(py)))?;
        }
        d.set_item("images", imgs)?;
        let cal = PyDict::new(py);
        for (view, c) in &episode.calibrations {
            cal.set_item(view, serde_json::to_string(c).map_err(json_err)?)?;
        }
        d.set_item("calibrations", cal)?;
        d.set_item("robustness", episode.robustness.clone().into_pyarray(py))?;
        d.set_item("task", PyTask::of_record(&episode.record))?;
        Ok(d)
    }
}

#[pymethods]
impl PyDataset {
    #[new]
    fn new(py: Python<'_>, dir: PathBuf) -> PyResult<PyDataset> {
        let ds = py
            .detach(|| Dataset::open(&dir))
            .map_err(|e| episode_error(py, &e))?;
        Ok(PyDataset {
            inner: Arc::new(ds),
            dir,
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// The dataset directory.
    #[getter]
    fn dir(&self) -> String {
        self.dir.display().to_string()
    }

    /// ``index.json`` as JSON text.
    fn index_json(&self) -> PyResult<String> {
        serde_json::to_string(self.inner.index()).map_err(json_err)
    }

    /// The parts of entry ``k`` (``0 <= k < len``).
    fn get<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyDict>> {
        if k >= self.inner.len() {
            return Err(PyIndexError::new_err(format!(
                "entry {k} out of range: the dataset has {} records",
                self.inner.len()
            )));
        }
        let ds = &self.inner;
        let loaded = py
            .detach(|| load(ds, k))
            .map_err(|e| episode_error(py, &e))?;
        self.parts(py, loaded)
    }

    /// The parts of the record with index ``record`` (its number in the
    /// dataset, which differs from the entry position in a sharded dataset).
    fn get_record<'py>(&self, py: Python<'py>, record: u64) -> PyResult<Bound<'py, PyDict>> {
        let k = self
            .inner
            .entries()
            .iter()
            .position(|e| e.record == record)
            .ok_or_else(|| {
                PyIndexError::new_err(format!("record {record} is not in {}", self.dir.display()))
            })?;
        self.get(py, k)
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyDataset>()?;
    m.add("EpisodeError", m.py().get_type::<EpisodeError>())?;
    Ok(())
}
