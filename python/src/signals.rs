//! [`Signals`]: predicate signals from Python, a mapping
//! `name -> array of shape (T,) or (N, T)`, copied into flat columns and
//! then into one [`Trace`] per row for the monitors.

use numpy::ndarray::{Array2, ArrayD};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyMapping};
use vtla::stl::Trace;

/// Signals of one trace (`batch == None`, arrays `(T,)`) or of `N` traces
/// (`batch == Some(N)`, arrays `(N, T)`).
pub(crate) struct Signals {
    /// Every key of the mapping, in its order, with its values row-major.
    pub columns: Vec<(String, Vec<f64>)>,
    /// `None` for 1-D signals, `Some(N)` for 2-D.
    pub batch: Option<usize>,
    /// `T`, samples per signal.
    pub steps: usize,
}

impl Signals {
    /// Reads a mapping of names to array-likes (anything `numpy.asarray`
    /// turns into float64). All arrays must have one shape, `(T,)` or
    /// `(N, T)` with `T >= 1`.
    pub fn extract(obj: &Bound<'_, PyAny>) -> PyResult<Signals> {
        let mapping = obj.cast::<PyMapping>().map_err(|_| {
            PyTypeError::new_err(
                "signals must be a mapping of predicate names to arrays (e.g. a dict of numpy arrays)",
            )
        })?;
        let mut columns = Vec::new();
        let mut shape: Option<(String, Vec<usize>)> = None;
        for item in mapping.items()?.iter() {
            let (key, value): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
            let name: String = key
                .extract()
                .map_err(|_| PyTypeError::new_err("signal names must be str"))?;
            let arr: PyArrayLikeDyn<'_, f64, AllowTypeChange> = value.extract().map_err(|e| {
                PyTypeError::new_err(format!("signal `{name}` is not an array of numbers: {e}"))
            })?;
            let dims = arr.shape().to_vec();
            if dims.is_empty() || dims.len() > 2 || dims[dims.len() - 1] == 0 {
                return Err(PyValueError::new_err(format!(
                    "signal `{name}` has shape {dims:?}; want (T,) or (N, T) with T >= 1"
                )));
            }
            match &shape {
                Some((first, s)) if *s != dims => {
                    return Err(PyValueError::new_err(format!(
                        "signal `{name}` has shape {dims:?} but `{first}` has {s:?}; all signals must have the same shape"
                    )));
                }
                Some(_) => {}
                None => shape = Some((name.clone(), dims.clone())),
            }
            // Row-major order whatever the memory layout (numpy's own
            // `as_slice` also accepts Fortran order; ndarray's does not).
            let view = arr.as_array();
            let values = match view.as_slice() {
                Some(s) => s.to_vec(),
                None => view.iter().copied().collect(),
            };
            columns.push((name, values));
        }
        let (batch, steps) = match shape.map(|(_, s)| s) {
            None => (None, 1),
            Some(s) if s.len() == 1 => (None, s[0]),
            Some(s) => (Some(s[0]), s[1]),
        };
        Ok(Signals {
            columns,
            batch,
            steps,
        })
    }

    /// Number of traces (1 for 1-D signals).
    pub fn rows(&self) -> usize {
        self.batch.unwrap_or(1)
    }

    /// One trace per row holding the signals of `names` (a monitor's
    /// predicates, in its order). Errors: a name without a signal, a NaN.
    pub fn traces(&self, names: &[String]) -> PyResult<Vec<Trace<f64>>> {
        let cols = names
            .iter()
            .map(|n| {
                self.columns
                    .iter()
                    .find(|(k, _)| k == n)
                    .map(|(_, v)| v.as_slice())
                    .ok_or_else(|| {
                        let have: Vec<&str> = self.columns.iter().map(|(k, _)| k.as_str()).collect();
                        PyValueError::new_err(format!(
                            "the formula reads predicate `{n}`, which the signals lack (they have: {})",
                            have.join(", ")
                        ))
                    })
            })
            .collect::<PyResult<Vec<&[f64]>>>()?;
        let t = self.steps;
        (0..self.rows())
            .map(|i| {
                let mut values = Vec::with_capacity(names.len() * t);
                for (name, col) in names.iter().zip(&cols) {
                    let row = &col[i * t..(i + 1) * t];
                    if let Some(step) = row.iter().position(|v| v.is_nan()) {
                        return Err(PyValueError::new_err(match self.batch {
                            Some(_) => format!("signal `{name}` is NaN at row {i}, step {step}"),
                            None => format!("signal `{name}` is NaN at step {step}"),
                        }));
                    }
                    values.extend_from_slice(row);
                }
                Trace::new(t, values).map_err(|e| PyValueError::new_err(e.to_string()))
            })
            .collect()
    }

    /// One value per row: a float for 1-D signals, an `(N,)` array otherwise.
    pub fn per_row<'py>(&self, py: Python<'py>, values: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
        match self.batch {
            None => Ok(values
                .first()
                .copied()
                .unwrap_or(f64::NAN)
                .into_pyobject(py)?
                .into_any()),
            Some(_) => Ok(values.into_pyarray(py).into_any()),
        }
    }

    /// One row of `T` values per trace: `(T,)` for 1-D signals, `(N, T)`
    /// otherwise.
    pub fn per_step<'py>(
        &self,
        py: Python<'py>,
        rows: Vec<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<f64> = rows.into_iter().flatten().collect();
        self.shaped(py, flat)
    }

    /// Flat row-major values in the signals' own shape.
    pub fn shaped<'py>(&self, py: Python<'py>, flat: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
        match self.batch {
            None => Ok(flat.into_pyarray(py).into_any()),
            Some(n) => {
                let a = Array2::from_shape_vec((n, self.steps), flat)
                    .map_err(|e| PyValueError::new_err(e.to_string()))?;
                Ok(a.into_pyarray(py).into_any())
            }
        }
    }

    /// A dict with one array per signal key, in the signals' shape, from
    /// flat values by key (`None`: zeros).
    pub fn dict_like<'py>(
        &self,
        py: Python<'py>,
        mut by_key: impl FnMut(&str) -> Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let len = self.rows() * self.steps;
        for (k, _) in &self.columns {
            let flat = by_key(k).unwrap_or_else(|| vec![0.0; len]);
            d.set_item(k, self.shaped(py, flat)?)?;
        }
        Ok(d)
    }
}

/// Copies a float64 array-like of any shape (helper for the scorers).
pub(crate) fn array_f64(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<ArrayD<f64>> {
    let arr: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj
        .extract()
        .map_err(|e| PyTypeError::new_err(format!("{what} is not an array of numbers: {e}")))?;
    Ok(arr.as_array().to_owned())
}
