//! [`SignalsFile`]: predicate signals of many traces, as JSON.

use std::collections::BTreeMap;

use serde::Deserialize;
use serde_json::Value;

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
