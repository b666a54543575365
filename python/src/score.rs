//! `vtla.score`: the scorers of `vtla::eval` on a record's task —
//! [`PyPandaScorer`] (exact robustness from FK and the predicate table, and
//! the motion verdict) and the AntMaze robustness of a torso xy path.

use std::sync::Arc;

use numpy::IntoPyArray;
use numpy::ndarray::{ArrayD, Axis};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use vtla::episode::{Domain, RecordMsg};
use vtla::eval::{PandaScorer, antmaze_robustness, antmaze_signals};

use crate::signals::array_f64;

/// The task of an episode record as the scorers read it: domain, formula,
/// predicate table and scene objects (``Record.task``).
#[pyclass(frozen, module = "vtla.score", name = "Task")]
pub(crate) struct PyTask {
    record: Arc<RecordMsg>,
}

impl PyTask {
    pub(crate) fn of_record(record: &RecordMsg) -> PyTask {
        PyTask {
            record: Arc::new(record.clone()),
        }
    }
}

#[pymethods]
impl PyTask {
    /// A task from a record message as JSON text (``Record.message``
    /// written back with ``json.dumps``).
    #[staticmethod]
    fn from_message_json(text: &str) -> PyResult<PyTask> {
        let record: RecordMsg = serde_json::from_str(text)
            .map_err(|e| PyValueError::new_err(format!("not a record message: {e}")))?;
        Ok(PyTask {
            record: Arc::new(record),
        })
    }

    /// ``panda`` or ``antmaze``.
    #[getter]
    fn domain(&self) -> &'static str {
        self.record.domain.name()
    }

    /// The canonical formula text.
    #[getter]
    fn formula(&self) -> String {
        self.record.formula.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "Task(domain={:?}, record={}, formula={:?})",
            self.record.domain.name(),
            self.record.index,
            self.record.formula
        )
    }
}

/// The `Task` of `task_or_record`: a `Task`, or anything with a `task`
/// attribute holding one (a `vtla.episodes.Record`).
fn task_of<'py>(obj: &Bound<'py, PyAny>, want: Domain) -> PyResult<Arc<RecordMsg>> {
    let task = match obj.cast::<PyTask>() {
        Ok(t) => t.clone(),
        Err(_) => obj
            .getattr("task")
            .ok()
            .and_then(|t| t.cast_into::<PyTask>().ok())
            .ok_or_else(|| {
                PyTypeError::new_err("expected a vtla.episodes.Record or a vtla.score.Task")
            })?,
    };
    let record = task.get().record.clone();
    if record.domain != want {
        return Err(PyValueError::new_err(format!(
            "record {} is a {} task; this scorer scores {} tasks",
            record.index,
            record.domain.name(),
            want.name()
        )));
    }
    Ok(record)
}

/// Rows of width `N` from a 2-D array, or `K` such trajectories from a 3-D
/// one (`batch` true).
fn trajectories<const N: usize>(
    a: &ArrayD<f64>,
    what: &str,
) -> PyResult<(bool, Vec<Vec<[f64; N]>>)> {
    fn rows<const N: usize>(m: numpy::ndarray::ArrayViewD<'_, f64>) -> Vec<[f64; N]> {
        m.outer_iter()
            .map(|r| {
                let mut row = [0.0; N];
                for (dst, src) in row.iter_mut().zip(r.iter()) {
                    *dst = *src;
                }
                row
            })
            .collect()
    }
    let shape = a.shape();
    match shape.len() {
        2 if shape[1] == N && shape[0] > 0 => Ok((false, vec![rows::<N>(a.view())])),
        3 if shape[2] == N && shape[1] > 0 => {
            Ok((true, a.axis_iter(Axis(0)).map(rows::<N>).collect()))
        }
        _ => Err(PyValueError::new_err(format!(
            "{what} has shape {shape:?}; want (T, {N}) or (K, T, {N})"
        ))),
    }
}

fn per_trajectory<'py>(py: Python<'py>, batch: bool, v: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    if batch {
        Ok(v.into_pyarray(py).into_any())
    } else {
        Ok(v.first()
            .copied()
            .unwrap_or(f64::NAN)
            .into_pyobject(py)?
            .into_any())
    }
}

/// The motion verdict of a Panda trajectory (``PandaScorer.check_motion``):
/// joint position and velocity limits at ``dt = 0.05`` s, controls
/// ``|u| <= 1`` rad/s, and the swept collision check of the arm's collision
/// hulls against the scene's obstacle spheres, the table and itself with
/// 1 mm clearance. True in a boolean context when the motion is legal.
#[pyclass(frozen, module = "vtla.score", name = "MotionVerdict")]
pub(crate) struct PyMotionVerdict {
    /// Whether the motion is legal.
    #[pyo3(get)]
    ok: bool,
    /// Smallest distance (m) of the swept arm to obstacles, table and
    /// itself when legal, else None.
    #[pyo3(get)]
    clearance: Option<f64>,
    /// ``limits`` (shape, joint limits, controls) or ``collision`` when
    /// illegal, else None.
    #[pyo3(get)]
    kind: Option<&'static str>,
    /// The violation, in words, when illegal.
    #[pyo3(get)]
    message: Option<String>,
}

#[pymethods]
impl PyMotionVerdict {
    fn __bool__(&self) -> bool {
        self.ok
    }

    fn __repr__(&self) -> String {
        match (&self.clearance, &self.message) {
            (Some(c), _) => format!("MotionVerdict(ok=True, clearance={c})"),
            (None, m) => format!(
                "MotionVerdict(ok=False, kind={:?}, message={:?})",
                self.kind.unwrap_or(""),
                m.as_deref().unwrap_or("")
            ),
        }
    }
}

/// The Panda scorer of ``vtla::eval`` (the one datagen verifies with and
/// ``vtla-eval`` scores with): the embedded Panda URDF, its forward
/// kinematics and the convex hulls of franka_ros' collision meshes.
///
/// A trajectory is 65 joint configurations ``q`` ``(65, 7)`` and 64
/// controls ``u`` ``(64, 7)`` (rad/s, ``q[t+1] = q[t] + u[t] * 0.05``).
/// Robustness is the exact STL robustness at ``t = 0`` of the record's
/// formula on the predicates of its table (goal cubes on the flange and the
/// flange -> link7 axis, obstacle spheres on the flange); success needs
/// ``robustness > 0`` and, strictly, a legal motion.
#[pyclass(frozen, subclass, module = "vtla.score", name = "PandaScorer")]
pub(crate) struct PyPandaScorer {
    inner: PandaScorer,
}

#[pymethods]
impl PyPandaScorer {
    #[new]
    fn new() -> PyResult<PyPandaScorer> {
        PandaScorer::new()
            .map(|inner| PyPandaScorer { inner })
            .map_err(|e| PyRuntimeError::new_err(format!("cannot build the Panda model: {e}")))
    }

    /// Exact robustness at ``t = 0`` of the record's task on joint states
    /// ``q``: ``(T, 7)`` gives a float, ``(K, T, 7)`` an array ``(K,)``
    /// (scored in parallel with the GIL released). ``-inf`` when a state is
    /// rejected by forward kinematics.
    fn robustness<'py>(
        &self,
        py: Python<'py>,
        record: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let rec = task_of(record, Domain::Panda)?;
        let (batch, qs) = trajectories::<7>(&array_f64(q, "q")?, "q")?;
        let scorer = &self.inner;
        let v: Vec<f64> = py.detach(|| {
            qs.par_iter()
                .map(|q| scorer.robustness(&rec.formula_json, &rec.aps, q))
                .collect()
        });
        per_trajectory(py, batch, v)
    }

    /// Per-step predicate values of every predicate of the record's table on
    /// joint states ``q`` ``(T, 7)``: a dict ``name -> (T,)`` (feed it to
    /// ``vtla.stl.Formula`` for smooth robustness and gradients).
    fn signals<'py>(
        &self,
        py: Python<'py>,
        record: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let rec = task_of(record, Domain::Panda)?;
        let (batch, qs) = trajectories::<7>(&array_f64(q, "q")?, "q")?;
        if batch {
            return Err(PyValueError::new_err("signals takes one trajectory (T, 7)"));
        }
        let cols = self.inner.signals(&rec.aps, &qs[0]);
        let d = PyDict::new(py);
        for (k, v) in cols {
            d.set_item(k, v.into_pyarray(py))?;
        }
        Ok(d)
    }

    /// The motion verdict of states ``q`` ``(T+1, 7)`` and controls ``u``
    /// ``(T, 7)`` among the record's obstacles (see ``MotionVerdict``): the
    /// generator's own checks, in order: ``q_{t+1} = q_t + u_t dt``
    /// (dt 0.05 s, 1e-6), ``|u| <= 1`` rad/s, joint limits, swept collisions
    /// at 1 mm (the start is ``q[0]``).
    fn check_motion(
        &self,
        py: Python<'_>,
        record: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        u: &Bound<'_, PyAny>,
    ) -> PyResult<PyMotionVerdict> {
        let rec = task_of(record, Domain::Panda)?;
        let (bq, qs) = trajectories::<7>(&array_f64(q, "q")?, "q")?;
        let (bu, us) = trajectories::<7>(&array_f64(u, "u")?, "u")?;
        if bq || bu {
            return Err(PyValueError::new_err(
                "check_motion takes one trajectory: q (T+1, 7), u (T, 7)",
            ));
        }
        let scorer = &self.inner;
        // The generator's verdict starts at the task's start, `q[0]` here.
        let Some(start) = qs[0].first().copied() else {
            return Err(PyValueError::new_err(
                "check_motion needs q with at least one state",
            ));
        };
        let verdict = py.detach(|| scorer.check_motion(&start, &qs[0], &us[0], &rec.objects));
        Ok(match verdict {
            Ok(c) => PyMotionVerdict {
                ok: true,
                clearance: Some(c),
                kind: None,
                message: None,
            },
            Err(v) => PyMotionVerdict {
                ok: false,
                clearance: None,
                kind: Some(v.kind()),
                message: Some(v.to_string()),
            },
        })
    }
}

/// Exact robustness at ``t = 0`` of an AntMaze record's task on torso
/// positions ``xy``: ``(T, 2)`` gives a float, ``(K, T, 2)`` an array
/// ``(K,)`` (in parallel, GIL released). Each predicate with an object is
/// the region disc ``1 - |xy - c|^2`` (radius 1 m) around its centre; the
/// stored trace is the 512 torso positions of a demonstration's ``xy``.
#[pyfunction]
fn antmaze_robustness_of<'py>(
    py: Python<'py>,
    record: &Bound<'py, PyAny>,
    xy: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let rec = task_of(record, Domain::Antmaze)?;
    let (batch, paths) = trajectories::<2>(&array_f64(xy, "xy")?, "xy")?;
    let v: Vec<f64> = py.detach(|| {
        paths
            .par_iter()
            .map(|p| antmaze_robustness(&rec.formula_json, &rec.aps, p))
            .collect()
    });
    per_trajectory(py, batch, v)
}

/// Per-step region-disc values of every predicate of an AntMaze record's
/// table on ``xy`` ``(T, 2)``: a dict ``name -> (T,)``.
#[pyfunction]
fn antmaze_signals_of<'py>(
    py: Python<'py>,
    record: &Bound<'py, PyAny>,
    xy: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let rec = task_of(record, Domain::Antmaze)?;
    let (batch, paths) = trajectories::<2>(&array_f64(xy, "xy")?, "xy")?;
    if batch {
        return Err(PyValueError::new_err(
            "antmaze_signals takes one path (T, 2)",
        ));
    }
    let d = PyDict::new(py);
    for (k, v) in antmaze_signals(&rec.aps, &paths[0]) {
        d.set_item(k, v.into_pyarray(py))?;
    }
    Ok(d)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyTask>()?;
    m.add_class::<PyMotionVerdict>()?;
    m.add_class::<PyPandaScorer>()?;
    m.add_function(wrap_pyfunction!(antmaze_robustness_of, m)?)?;
    m.add_function(wrap_pyfunction!(antmaze_signals_of, m)?)?;
    Ok(())
}
