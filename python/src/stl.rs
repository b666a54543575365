//! `vtla.stl`: [`PyFormula`] (`Formula`), `parse` and `FormulaError`.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use vtla::stl::{Formula, Monitor, SmoothMonitor, SmoothWorkspace, StlError, Trace};

use crate::signals::Signals;

create_exception!(
    vtla.stl,
    FormulaError,
    PyValueError,
    "A formula text (or JSON) that does not parse. The message shows the line\nwith a caret; `line` and `column` (1-based) say where, for text input."
);

/// `FormulaError` from an engine error; parse errors carry `line` and `column`.
pub(crate) fn formula_error(py: Python<'_>, e: &StlError) -> PyErr {
    let err = FormulaError::new_err(e.to_string());
    if let StlError::Parse(p) = e {
        let v = err.value(py);
        // Setting attributes on a fresh exception instance cannot fail in practice;
        // if it did, the message still names line and column.
        let _ = v.setattr("line", p.line);
        let _ = v.setattr("column", p.column);
    }
    err
}

/// An STL formula, parsed once; evaluate it on many signals.
///
/// Syntax (``vtla.stl.parse``): ``F[a,b] phi``, ``G[a,b] phi``,
/// ``phi U[a,b] psi`` with integer step bounds ``a <= b``, ``!``, ``&``,
/// ``|``, parentheses, ``true``, ``false`` and predicate names
/// ``[A-Za-z_][A-Za-z0-9_]*``. Unary operators bind tightest, then ``U``,
/// then ``&``, then ``|``.
///
/// Conventions (those of the Rust engine, ``vtla::stl::Monitor``):
///
/// - time is the sample index ``t = 0 .. T-1`` (discrete steps);
/// - a predicate's robustness is its signal value ``h(t)``; ``!`` negates,
///   ``&``/``|`` take min/max;
/// - ``F[a,b]``/``G[a,b]`` take max/min over the window ``[t+a, t+b]``
///   clipped at the last sample ``T-1``; a window that is empty after
///   clipping is ``-inf`` for ``F`` and ``U`` and ``+inf`` for ``G``;
/// - ``phi U[a,b] psi`` is ``max over t' in [t+a, t+b] of min(psi(t'),
///   min over t'' in [t, t'] of phi(t''))``: the left side *includes* ``t'``
///   (stljax's convention; rtamt stops before ``t'``);
/// - ``true`` is ``+inf``, ``false`` is ``-inf``; a trace satisfies the
///   formula when its robustness at ``t = 0`` is ``> 0``.
///
/// Signals are a mapping ``name -> array`` of shape ``(T,)`` (one trace) or
/// ``(N, T)`` (a batch of ``N`` traces), anything numpy turns into float64;
/// infinities are allowed, NaN is an error, names the formula does not
/// read are ignored. Batches are evaluated in parallel (rayon, all cores,
/// ``RAYON_NUM_THREADS`` to limit) with the GIL released.
#[pyclass(frozen, module = "vtla.stl", name = "Formula")]
pub(crate) struct PyFormula {
    formula: Formula,
    monitor: Monitor<f64>,
}

impl PyFormula {
    fn of(formula: Formula) -> PyFormula {
        PyFormula {
            monitor: Monitor::new(&formula),
            formula,
        }
    }
}

#[pymethods]
impl PyFormula {
    /// Parses ``text`` (same as ``vtla.stl.parse(text)``).
    #[new]
    fn new(py: Python<'_>, text: &str) -> PyResult<PyFormula> {
        parse_text(py, text)
    }

    /// A formula from its JSON form (``Formula.to_json``, the ``formula_json``
    /// of an episode record).
    #[staticmethod]
    fn from_json(py: Python<'_>, text: &str) -> PyResult<PyFormula> {
        Formula::from_json(text)
            .map(PyFormula::of)
            .map_err(|e| formula_error(py, &e))
    }

    /// The JSON form (``{"op": ...}``), as stored in episode records.
    fn to_json(&self) -> String {
        self.formula.to_json()
    }

    /// The predicate names the formula reads, sorted.
    #[getter]
    fn predicates(&self) -> Vec<String> {
        self.monitor.predicates().to_vec()
    }

    /// The canonical text (``parse(str(f)) == f``).
    fn __str__(&self) -> String {
        self.formula.to_string()
    }

    fn __repr__(&self) -> String {
        format!("Formula({:?})", self.formula.to_string())
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyFormula>()
            .is_ok_and(|o| o.get().formula == self.formula)
    }

    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        self.formula.to_json().hash(&mut h);
        h.finish()
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let cls = slf.get_type().into_any();
        Ok((cls, (slf.get().formula.to_string(),)))
    }

    /// Exact robustness of ``signals`` (see the class docs for the
    /// conventions).
    ///
    /// Returns the robustness at ``t = 0``: a float for ``(T,)`` signals, an
    /// array ``(N,)`` for ``(N, T)``; with ``all_times=True`` the robustness
    /// at every step, ``(T,)`` or ``(N, T)``. Raises ``ValueError`` when a
    /// predicate is missing, shapes differ or a value is NaN.
    #[pyo3(signature = (signals, all_times = false))]
    fn robustness<'py>(
        &self,
        py: Python<'py>,
        signals: &Bound<'py, PyAny>,
        all_times: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let sig = Signals::extract(signals)?;
        let traces = sig.traces(self.monitor.predicates())?;
        let monitor = &self.monitor;
        if all_times {
            let rows = py.detach(|| monitor.robustness_trace_batch(&traces));
            sig.per_step(py, rows)
        } else {
            let values = py.detach(|| monitor.robustness_batch(&traces));
            sig.per_row(py, values)
        }
    }

    /// Smooth robustness at ``t = 0`` with temperature ``tau > 0`` and its
    /// exact gradient.
    ///
    /// Every max becomes ``log(sum(exp(tau * x))) / tau`` and every min its
    /// dual, over the same sets as the exact semantics; it tends to the exact
    /// robustness as ``tau`` grows (the reference uses 500 for Panda, 5000
    /// for AntMaze). Returns ``(value, gradients)``: ``value`` a float
    /// (``(T,)`` signals) or ``(N,)`` array, ``gradients`` a dict with, for
    /// every key of ``signals``, ``d value / d signal`` in the signal's shape
    /// (zeros for signals the formula does not read, and wherever an
    /// infinity decides the value).
    #[pyo3(signature = (signals, tau))]
    fn smooth_robustness<'py>(
        &self,
        py: Python<'py>,
        signals: &Bound<'py, PyAny>,
        tau: f64,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        if !(tau > 0.0 && tau.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "tau must be a positive finite temperature, got {tau}"
            )));
        }
        let sig = Signals::extract(signals)?;
        let monitor = SmoothMonitor::<f64>::new(&self.formula, tau);
        let names = monitor.predicates().to_vec();
        let traces = sig.traces(&names)?;
        let (t, n_pred) = (sig.steps, names.len());
        let out: Vec<(f64, Trace<f64>)> = py.detach(|| {
            traces
                .par_iter()
                .map_init(SmoothWorkspace::default, |ws, trace| {
                    let mut grad = Trace::zeros(n_pred, t);
                    let rho = monitor.gradient(ws, trace, &mut grad);
                    (rho, grad)
                })
                .collect()
        });
        let values: Vec<f64> = out.iter().map(|(r, _)| *r).collect();
        let grads = sig.dict_like(py, |key| {
            let p = names.iter().position(|n| n == key)?;
            Some(
                out.iter()
                    .flat_map(|(_, g)| g.column(p).iter().copied())
                    .collect(),
            )
        })?;
        Ok((sig.per_row(py, values)?, grads))
    }
}

fn parse_text(py: Python<'_>, text: &str) -> PyResult<PyFormula> {
    text.parse::<Formula>()
        .map(PyFormula::of)
        .map_err(|e| formula_error(py, &StlError::Parse(e)))
}

/// Parses an STL formula from its text syntax (see ``Formula``).
///
/// Raises ``FormulaError`` (a ``ValueError``) whose message shows the line
/// with a caret under the offending spot and whose ``line`` / ``column``
/// attributes (1-based) say where, e.g. ``parse("F[0,5 inA")`` fails at
/// column 7.
#[pyfunction]
fn parse(py: Python<'_>, text: &str) -> PyResult<PyFormula> {
    parse_text(py, text)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFormula>()?;
    m.add_function(wrap_pyfunction!(parse, m)?)?;
    m.add("FormulaError", m.py().get_type::<FormulaError>())?;
    Ok(())
}
