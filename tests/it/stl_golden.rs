//! STL robustness against third-party monitors: stljax and rtamt (golden file
//! `tests/data/stl/golden.json`, written by `tools/stl_golden.py`, whose
//! docstring spells out both libraries' window and padding rules).
//!
//! Expected values come only from that file:
//! - stljax (inclusive Until, like ours) wherever the file marks its end-of-trace
//!   convention as equal to ours (`stljax_none_ok` / `stljax_last_ok`), with
//!   stljax's `+-1e9` read as `+-inf` for `padding=None`;
//! - rtamt (same end-of-trace rule as ours, exclusive Until) raw on formulas
//!   without Until, and on the inclusive rewriting `l U (l & r)` for formulas
//!   with Until; where our value differs from raw rtamt it must be an Until
//!   formula and the difference must vanish under the rewriting;
//! - hand-derived values for two tiny traces that separate the two Untils.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde_json::Value;
use vtla::stl::{Formula, Monitor, Trace};

/// stljax's LARGE_NUMBER: `|v| >= BIG` stands for an infinity.
const BIG: f64 = 1e9;
const TOL64: f64 = 1e-9;
const REL32: f64 = 1e-5;

fn golden() -> Value {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/stl/golden.json");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("read {}: {e}", p.display()));
    let v: Value = serde_json::from_str(&text).expect("golden.json is JSON");
    assert_eq!(v["schema"], "vtla-stl-golden/1");
    assert_eq!(
        v["scale"].as_f64(),
        Some(1e-3),
        "values are stored as k / 1000"
    );
    v
}

/// A golden value: an integer k meaning exactly k / 1000 (the file's `scale`;
/// division, not multiplication, rebuilds the double the libraries saw), the
/// strings "inf" / "-inf", or stljax's sentinels "1e9" / "-1e9".
fn num(v: &Value) -> f64 {
    match v {
        Value::Number(n) => n.as_i64().expect("integer value") as f64 / 1000.0,
        Value::String(s) => match s.as_str() {
            "inf" => f64::INFINITY,
            "-inf" => f64::NEG_INFINITY,
            "1e9" => BIG,
            "-1e9" => -BIG,
            _ => panic!("not a golden value: {s:?}"),
        },
        other => panic!("not a golden value: {other}"),
    }
}

fn nums(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(num).collect()
}

fn mask(v: &Value) -> Vec<bool> {
    v.as_str()
        .expect("mask string")
        .bytes()
        .map(|c| c == b'1')
        .collect()
}

/// stljax `padding=None` uses +-1e9 for +-inf.
fn from_big(v: f64) -> f64 {
    if v >= BIG {
        f64::INFINITY
    } else if v <= -BIG {
        f64::NEG_INFINITY
    } else {
        v
    }
}

fn agree(ours: f64, expected: f64, tol: f64) -> bool {
    if expected.is_infinite() || ours.is_infinite() {
        ours == expected
    } else {
        (ours - expected).abs() <= tol
    }
}

fn agree32(ours: f32, expected: f64) -> bool {
    agree(f64::from(ours), expected, REL32 * expected.abs().max(1.0))
}

/// One golden formula with its parsed form and per-trace results.
struct Case<'a> {
    name: &'a str,
    text: &'a str,
    formula: Formula,
    has_until: bool,
    results: &'a [Value],
}

fn cases(g: &Value) -> Vec<Case<'_>> {
    let formulas = g["formulas"].as_array().expect("formulas");
    assert!(formulas.len() >= 12, "expected >= 12 golden formulas");
    formulas
        .iter()
        .map(|f| {
            let text = f["text"].as_str().expect("text");
            let formula: Formula = text
                .parse()
                .unwrap_or_else(|e| panic!("golden formula {text:?}:\n{e}"));
            Case {
                name: f["name"].as_str().expect("name"),
                text,
                formula,
                has_until: f["has_until"].as_bool().expect("has_until"),
                results: f["results"].as_array().expect("results"),
            }
        })
        .collect()
}

/// Trace columns by trace id, all predicates.
fn trace_columns(g: &Value) -> Vec<BTreeMap<String, Vec<f64>>> {
    g["traces"]
        .as_array()
        .expect("traces")
        .iter()
        .enumerate()
        .map(|(i, tr)| {
            assert_eq!(tr["id"].as_u64(), Some(i as u64));
            let cols: BTreeMap<String, Vec<f64>> = tr["signals"]
                .as_object()
                .expect("signals")
                .iter()
                .map(|(k, v)| (k.clone(), nums(v)))
                .collect();
            let t = tr["T"].as_u64().expect("T") as usize;
            assert!(cols.values().all(|c| c.len() == t));
            cols
        })
        .collect()
}

/// Only the columns this monitor reads.
fn columns_for<T: Copy>(
    names: &[String],
    all: &BTreeMap<String, Vec<T>>,
) -> BTreeMap<String, Vec<T>> {
    names.iter().map(|n| (n.clone(), all[n].clone())).collect()
}

fn trace64(m: &Monitor<f64>, all: &BTreeMap<String, Vec<f64>>) -> Trace<f64> {
    m.trace_from_columns(&columns_for(m.predicates(), all))
        .expect("golden trace")
}

fn trace32(m: &Monitor<f32>, all: &BTreeMap<String, Vec<f64>>) -> Trace<f32> {
    let all32: BTreeMap<String, Vec<f32>> = all
        .iter()
        .map(|(k, v)| (k.clone(), v.iter().map(|&x| x as f32).collect()))
        .collect();
    m.trace_from_columns(&columns_for(m.predicates(), &all32))
        .expect("golden trace")
}

fn trace_id(r: &Value) -> usize {
    r["trace"].as_u64().expect("trace id") as usize
}

/// stljax's value at each t where its convention equals ours (converted), else None.
fn stljax_expected(r: &Value) -> Vec<Option<f64>> {
    let (none, none_ok) = (nums(&r["stljax_none"]), mask(&r["stljax_none_ok"]));
    let last_ok = mask(&r["stljax_last_ok"]);
    let mut last = none.clone();
    let changes = &r["stljax_last_changes"];
    let (ts, vs) = (
        changes["t"].as_array().expect("t"),
        changes["v"].as_array().expect("v"),
    );
    assert_eq!(ts.len(), vs.len());
    for (t, v) in ts.iter().zip(vs) {
        last[t.as_u64().expect("t") as usize] = num(v);
    }
    (0..none.len())
        .map(|t| {
            if none_ok[t] {
                Some(from_big(none[t]))
            } else if last_ok[t] {
                Some(last[t])
            } else {
                None
            }
        })
        .collect()
}

/// rtamt's value converted to our (inclusive-Until) semantics: exact at every t.
fn rtamt_expected(case: &Case<'_>, r: &Value) -> Vec<f64> {
    if case.has_until {
        nums(&r["rtamt_inclusive"])
    } else {
        nums(&r["rtamt"])
    }
}

#[test]
fn golden_f64_matches_stljax_where_conventions_agree() {
    let g = golden();
    let traces = trace_columns(&g);
    let (mut compared, mut total) = (0usize, 0usize);
    let mut failures = Vec::new();
    for case in cases(&g) {
        let m = Monitor::<f64>::new(&case.formula);
        for r in case.results {
            let id = trace_id(r);
            let ours = m.robustness_trace(&trace64(&m, &traces[id]));
            let expected = stljax_expected(r);
            assert_eq!(
                ours.len(),
                expected.len(),
                "{}: trace {id} length",
                case.name
            );
            total += ours.len();
            for (t, (&o, e)) in ours.iter().zip(&expected).enumerate() {
                if let Some(e) = *e {
                    compared += 1;
                    if !agree(o, e, TOL64) {
                        failures.push(format!(
                            "{} `{}` trace {id} t={t}: ours {o}, stljax {e}",
                            case.name, case.text
                        ));
                    }
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} disagreements with stljax, first ones:\n{}",
        failures.len(),
        failures[..failures.len().min(20)].join("\n")
    );
    // The comparable share is fixed by the golden file (about 91%); guard against a file
    // that silently compares nothing.
    assert!(
        compared * 4 > total * 3,
        "only {compared} of {total} points comparable with stljax"
    );
}

#[test]
fn golden_f64_matches_rtamt_with_inclusive_until_rewriting() {
    let g = golden();
    let traces = trace_columns(&g);
    let mut failures = Vec::new();
    for case in cases(&g) {
        let m = Monitor::<f64>::new(&case.formula);
        for r in case.results {
            let id = trace_id(r);
            let ours = m.robustness_trace(&trace64(&m, &traces[id]));
            let expected = rtamt_expected(&case, r);
            assert_eq!(ours.len(), expected.len());
            for (t, (&o, &e)) in ours.iter().zip(&expected).enumerate() {
                if !agree(o, e, TOL64) {
                    let which = if case.has_until {
                        "rtamt on l U (l & r)"
                    } else {
                        "rtamt"
                    };
                    failures.push(format!(
                        "{} `{}` trace {id} t={t}: ours {o}, {which} {e}",
                        case.name, case.text
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} disagreements with rtamt, first ones:\n{}",
        failures.len(),
        failures[..failures.len().min(20)].join("\n")
    );
}

/// Our Until is inclusive, rtamt's exclusive: every difference from raw rtamt must
/// sit in an Until formula and be exactly what the inclusive rewriting removes.
#[test]
fn golden_differs_from_raw_rtamt_only_at_inclusive_until() {
    let g = golden();
    let traces = trace_columns(&g);
    let mut differing_formulas = 0;
    for case in cases(&g) {
        let m = Monitor::<f64>::new(&case.formula);
        let mut n_diff = 0usize;
        for r in case.results {
            let id = trace_id(r);
            let ours = m.robustness_trace(&trace64(&m, &traces[id]));
            let raw = nums(&r["rtamt"]);
            let incl = rtamt_expected(&case, r);
            // Where stljax (inclusive, like us) differs from raw rtamt, we must differ too.
            let sj = stljax_expected(r);
            let labelled: Vec<bool> = sj
                .iter()
                .zip(&raw)
                .map(|(s, &rt)| s.is_some_and(|s| !agree(s, rt, TOL64)))
                .collect();
            assert_eq!(
                labelled.iter().filter(|&&l| l).count() as u64,
                r["n_differs"].as_u64().expect("n_differs")
            );
            for t in 0..ours.len() {
                let differs = !agree(ours[t], raw[t], TOL64);
                if differs {
                    n_diff += 1;
                    assert!(
                        case.has_until,
                        "{} trace {id} t={t}: differs from rtamt without any Until",
                        case.name
                    );
                    assert!(
                        agree(ours[t], incl[t], TOL64),
                        "{} trace {id} t={t}: differs from rtamt ({}) and from its inclusive rewriting ({})",
                        case.name,
                        raw[t],
                        incl[t]
                    );
                }
                if labelled[t] {
                    assert!(
                        differs,
                        "{} trace {id} t={t}: labelled inclusive/exclusive, but ours == rtamt",
                        case.name
                    );
                }
            }
        }
        if n_diff > 0 {
            differing_formulas += 1;
        }
    }
    assert!(
        differing_formulas >= 3,
        "the golden set should exercise the Until difference"
    );
    let labelled = g["formulas"]
        .as_array()
        .expect("formulas")
        .iter()
        .filter(|f| {
            f["labels"]
                .as_array()
                .is_some_and(|l| l.iter().any(|x| x == "until_inclusive_vs_exclusive"))
        })
        .count();
    assert!(
        labelled >= 3,
        "formulas labelled until_inclusive_vs_exclusive: {labelled}"
    );
}

#[test]
fn golden_hand_traces_separate_inclusive_from_exclusive_until() {
    let g = golden();
    let hand = g["hand"].as_array().expect("hand");
    assert!(!hand.is_empty());
    for h in hand {
        let text = h["text"].as_str().expect("text");
        let f: Formula = text.parse().expect("hand formula");
        let m = Monitor::<f64>::new(&f);
        let cols: BTreeMap<String, Vec<f64>> = h["signals"]
            .as_object()
            .expect("signals")
            .iter()
            .map(|(k, v)| (k.clone(), nums(v)))
            .collect();
        let ours = m.robustness_trace(&trace64(&m, &cols));
        let incl = nums(&h["expected_inclusive"]);
        let excl = nums(&h["expected_exclusive"]);
        assert_eq!(ours.len(), incl.len(), "{text}");
        for t in 0..ours.len() {
            assert!(
                agree(ours[t], incl[t], 0.0),
                "`{text}` t={t}: ours {}, inclusive {}",
                ours[t],
                incl[t]
            );
        }
        assert!(
            ours.iter().zip(&excl).any(|(&o, &e)| !agree(o, e, 0.0)),
            "`{text}`: equals the exclusive Until"
        );
    }
}

#[test]
fn golden_f32_agrees_within_1e5_relative() {
    let g = golden();
    let traces = trace_columns(&g);
    let mut failures = Vec::new();
    for case in cases(&g) {
        let m = Monitor::<f32>::new(&case.formula);
        for r in case.results {
            let id = trace_id(r);
            let ours = m.robustness_trace(&trace32(&m, &traces[id]));
            let rt = rtamt_expected(&case, r);
            let sj = stljax_expected(r);
            for t in 0..ours.len() {
                if !agree32(ours[t], rt[t]) {
                    failures.push(format!(
                        "{} trace {id} t={t}: f32 {}, rtamt {}",
                        case.name, ours[t], rt[t]
                    ));
                }
                if let Some(e) = sj[t]
                    && !agree32(ours[t], e)
                {
                    failures.push(format!(
                        "{} trace {id} t={t}: f32 {}, stljax {e}",
                        case.name, ours[t]
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} f32 disagreements, first ones:\n{}",
        failures.len(),
        failures[..failures.len().min(20)].join("\n")
    );
}

/// `robustness` (t = 0) and `robustness_batch` give the golden value at t = 0.
#[test]
fn golden_robustness_at_zero_and_batch() {
    let g = golden();
    let traces = trace_columns(&g);
    for case in cases(&g) {
        let m = Monitor::<f64>::new(&case.formula);
        let trs: Vec<Trace<f64>> = case
            .results
            .iter()
            .map(|r| trace64(&m, &traces[trace_id(r)]))
            .collect();
        let batch = m.robustness_batch(&trs);
        assert_eq!(batch.len(), trs.len());
        for ((r, tr), &b) in case.results.iter().zip(&trs).zip(&batch) {
            let e = rtamt_expected(&case, r)[0];
            let single = m.robustness(tr);
            assert!(
                agree(single, e, TOL64),
                "{}: robustness {single}, golden {e}",
                case.name
            );
            assert!(
                agree(b, e, TOL64),
                "{}: robustness_batch {b}, golden {e}",
                case.name
            );
        }
    }
}
