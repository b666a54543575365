//! [`SignalsFile`]: predicate signals of many traces, as JSON; and
//! [`RobustnessArgs::run`], the `robustness` command of the `vtla` and
//! `vtla-eval` binaries (formula text + signals file -> JSON line).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde_json::Value;

use crate::stl::{Formula, Monitor, ParseError, SmoothMonitor, SmoothWorkspace, StlError};

/// Errors reading a signals file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SignalsError {
    /// Not JSON of the documented shape (serde's message has line and column).
    #[error(
        "not a signals file ({0}); expected {{\"traces\": [{{\"<predicate>\": [h0, h1, ...]}}, ...]}}"
    )]
    Json(#[from] serde_json::Error),
    /// A value that is neither a number nor "inf"/"-inf".
    #[error(
        "trace {trace}, predicate `{name}`, step {step}: {value} is not a number (use a JSON number, \"inf\" or \"-inf\")"
    )]
    BadValue {
        /// Trace index.
        trace: usize,
        /// Predicate name.
        name: String,
        /// Step.
        step: usize,
        /// The value as written.
        value: String,
    },
    /// No traces.
    #[error("the file has no traces")]
    NoTraces,
    /// A trace without signals.
    #[error("trace {0} has no predicate signals")]
    EmptyTrace(usize),
    /// Signals of one trace, or traces, of different lengths.
    #[error(
        "trace {trace}, predicate `{name}` has {got} steps but trace 0, predicate `{first}` has {expected}; every signal of every trace must have the same number of steps"
    )]
    Length {
        /// Trace index.
        trace: usize,
        /// Predicate name.
        name: String,
        /// Its length.
        got: usize,
        /// Reference predicate (trace 0).
        first: String,
        /// Reference length.
        expected: usize,
    },
    /// A predicate the formula needs is missing from a trace.
    #[error("trace {trace} has no signal for predicate `{name}` (it has: {available})")]
    UnknownPredicate {
        /// Trace index.
        trace: usize,
        /// Missing predicate.
        name: String,
        /// What the trace has.
        available: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    traces: Vec<BTreeMap<String, Vec<Value>>>,
}

/// Predicate signals of several traces: `traces[i][name][t] = h_name(t)`.
///
/// All signals of all traces have the same length (checked on reading).
#[derive(Clone, Debug, PartialEq)]
pub struct SignalsFile {
    /// One map of predicate signals per trace.
    pub traces: Vec<BTreeMap<String, Vec<f64>>>,
}

impl SignalsFile {
    /// Parses and checks the JSON text.
    pub fn from_json(text: &str) -> Result<SignalsFile, SignalsError> {
        let raw: Raw = serde_json::from_str(text)?;
        if raw.traces.is_empty() {
            return Err(SignalsError::NoTraces);
        }
        let mut reference: Option<(String, usize)> = None;
        let mut traces = Vec::with_capacity(raw.traces.len());
        for (i, trace) in raw.traces.into_iter().enumerate() {
            if trace.is_empty() {
                return Err(SignalsError::EmptyTrace(i));
            }
            let mut out = BTreeMap::new();
            for (name, values) in trace {
                let (first, expected) = reference
                    .get_or_insert_with(|| (name.clone(), values.len()))
                    .clone();
                if values.len() != expected || expected == 0 {
                    return Err(SignalsError::Length {
                        trace: i,
                        name,
                        got: values.len(),
                        first,
                        expected,
                    });
                }
                let col = values
                    .iter()
                    .enumerate()
                    .map(|(step, v)| {
                        number(v).ok_or_else(|| SignalsError::BadValue {
                            trace: i,
                            name: name.clone(),
                            step,
                            value: v.to_string(),
                        })
                    })
                    .collect::<Result<Vec<f64>, _>>()?;
                out.insert(name, col);
            }
            traces.push(out);
        }
        Ok(SignalsFile { traces })
    }

    /// Checks that every trace has every predicate in `names`.
    pub fn check_predicates(&self, names: &[String]) -> Result<(), SignalsError> {
        for (i, trace) in self.traces.iter().enumerate() {
            if let Some(name) = names.iter().find(|n| !trace.contains_key(*n)) {
                return Err(SignalsError::UnknownPredicate {
                    trace: i,
                    name: name.clone(),
                    available: trace.keys().cloned().collect::<Vec<_>>().join(", "),
                });
            }
        }
        Ok(())
    }
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) if s == "inf" || s == "+inf" => Some(f64::INFINITY),
        Value::String(s) if s == "-inf" => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

fn value_of(x: f64) -> Value {
    if x == f64::INFINITY {
        Value::from("inf")
    } else if x == f64::NEG_INFINITY {
        Value::from("-inf")
    } else {
        Value::from(x)
    }
}

/// `{"robustness": [...]}` from one value per trace (`per_trace[i].len() == 1`
/// and `all_times == false`) or one array per trace; infinities become the
/// strings `"inf"` / `"-inf"`.
pub fn robustness_json(per_trace: &[Vec<f64>], all_times: bool) -> String {
    let rows: Vec<Value> = per_trace
        .iter()
        .map(|r| {
            if all_times {
                Value::Array(r.iter().map(|&x| value_of(x)).collect())
            } else {
                value_of(r.first().copied().unwrap_or(f64::NAN))
            }
        })
        .collect();
    serde_json::json!({ "robustness": rows }).to_string()
}

/// Robustness of each trace of a signals file under one formula.
///
/// Prints `{"robustness": [rho_0, ...]}`: the exact robustness at t = 0 of
/// each trace (with --all-times, one array per trace). A trace satisfies
/// the formula when its value is > 0. Infinities are written "inf"/"-inf".
///
/// Example (the same in `vtla` and `vtla-eval`):
///   vtla robustness --formula '(F[0,50] inA & G[0,63] !inO)' --signals sig.json
#[derive(Clone, Debug, clap::Args)]
#[command(verbatim_doc_comment)]
pub struct RobustnessArgs {
    /// The formula, e.g. `(!inB U[5,40] (inA | inC))`: F[a,b], G[a,b], U[a,b]
    /// (integer steps), `!`, `&`, `|`, parentheses, true, false, predicate names.
    #[arg(long)]
    pub formula: String,
    /// JSON file `{"traces": [{"<predicate>": [h(0), h(1), ...], ...}, ...]}`
    /// with one value per step (numbers, or "inf"/"-inf"); all signals of all
    /// traces the same length.
    #[arg(long, value_name = "FILE.json")]
    pub signals: PathBuf,
    /// Print the robustness at every step instead of only t = 0.
    #[arg(long)]
    pub all_times: bool,
    /// Print the smooth (log-sum-exp) robustness with this temperature
    /// instead of the exact one (the reference uses 500 for Panda, 5000 for
    /// AntMaze).
    #[arg(long, value_name = "TAU")]
    pub smooth: Option<f64>,
}

/// Why the `robustness` command failed ([`RobustnessArgs::run`]); the
/// messages name the flag or the file, the sources say what is wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RobustnessError {
    /// `--formula` does not parse.
    #[error("invalid --formula")]
    Formula(#[source] ParseError),
    /// The signals file cannot be read.
    #[error("cannot read signals file {}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The signals file is not of the documented shape.
    #[error("invalid signals file {}", .path.display())]
    Signals {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        #[source]
        source: SignalsError,
    },
    /// A trace lacks a predicate the formula reads.
    #[error("signals file {} does not fit the formula", .path.display())]
    Fit {
        /// The file.
        path: PathBuf,
        /// The missing predicate.
        #[source]
        source: SignalsError,
    },
    /// A trace the monitor rejects (e.g. a NaN).
    #[error("signals file {}", .path.display())]
    Trace {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        #[source]
        source: StlError,
    },
    /// `--smooth` is not a positive finite temperature.
    #[error("--smooth needs a positive temperature, got {0}")]
    Temperature(f64),
}

impl RobustnessArgs {
    /// Runs the command: parses the formula, reads and checks the signals
    /// file, and returns the JSON line to print ([`robustness_json`]).
    pub fn run(&self) -> Result<String, RobustnessError> {
        let formula: Formula = self.formula.parse().map_err(RobustnessError::Formula)?;
        let path = &self.signals;
        let text = std::fs::read_to_string(path).map_err(|source| RobustnessError::Read {
            path: path.clone(),
            source,
        })?;
        let file = SignalsFile::from_json(&text).map_err(|source| RobustnessError::Signals {
            path: path.clone(),
            source,
        })?;
        file.check_predicates(&formula.predicates())
            .map_err(|source| RobustnessError::Fit {
                path: path.clone(),
                source,
            })?;
        let results = signals_robustness(&formula, &file, self.all_times, self.smooth, path)?;
        Ok(robustness_json(&results, self.all_times))
    }
}

/// Exact (or smooth, `smooth = Some(tau)`) robustness of every trace of
/// `file`: one value (t = 0) or one per step (`all_times`) per trace.
fn signals_robustness(
    formula: &Formula,
    file: &SignalsFile,
    all_times: bool,
    smooth: Option<f64>,
    path: &Path,
) -> Result<Vec<Vec<f64>>, RobustnessError> {
    let bad_trace = |source| RobustnessError::Trace {
        path: path.to_owned(),
        source,
    };
    match smooth {
        None => {
            let monitor = Monitor::<f64>::new(formula);
            let traces = file
                .traces
                .iter()
                .map(|t| monitor.trace_from_columns(t))
                .collect::<Result<Vec<_>, _>>()
                .map_err(bad_trace)?;
            Ok(if all_times {
                monitor.robustness_trace_batch(&traces)
            } else {
                monitor
                    .robustness_batch(&traces)
                    .into_iter()
                    .map(|r| vec![r])
                    .collect()
            })
        }
        Some(tau) => {
            if !(tau > 0.0 && tau.is_finite()) {
                return Err(RobustnessError::Temperature(tau));
            }
            let monitor = SmoothMonitor::<f64>::new(formula, tau);
            let mut ws = SmoothWorkspace::default();
            file.traces
                .iter()
                .map(|t| {
                    let trace = monitor.trace_from_columns(t).map_err(bad_trace)?;
                    Ok(if all_times {
                        monitor.robustness_trace(&trace)
                    } else {
                        vec![monitor.robustness(&mut ws, &trace)]
                    })
                })
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_numbers_and_infinities() {
        let f = SignalsFile::from_json(
            r#"{"traces": [{"a": [1, -2.5, "inf"]}, {"a": [0, "-inf", 3]}]}"#,
        )
        .unwrap();
        assert_eq!(f.traces[0]["a"], vec![1.0, -2.5, f64::INFINITY]);
        assert_eq!(f.traces[1]["a"], vec![0.0, f64::NEG_INFINITY, 3.0]);
    }

    #[test]
    fn rejects_bad_shapes() {
        let e = SignalsFile::from_json(r#"{"traces": [{"a": [1, 2]}, {"a": [1]}]}"#).unwrap_err();
        assert!(e.to_string().contains("trace 1"), "{e}");
        let e = SignalsFile::from_json(r#"{"traces": [{"a": [1, "x"]}]}"#).unwrap_err();
        assert!(e.to_string().contains("step 1"), "{e}");
        let e = SignalsFile::from_json("{\"traces\": [\n{\"a\": [1,]}]}").unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        assert!(SignalsFile::from_json(r#"{"traces": []}"#).is_err());
        assert!(SignalsFile::from_json(r#"{"trace": []}"#).is_err());
    }

    #[test]
    fn writes_infinities_as_strings() {
        let s = robustness_json(&[vec![f64::INFINITY], vec![-0.5]], false);
        assert_eq!(s, r#"{"robustness":["inf",-0.5]}"#);
        let s = robustness_json(&[vec![1.0, f64::NEG_INFINITY]], true);
        assert_eq!(s, r#"{"robustness":[[1.0,"-inf"]]}"#);
    }
}
