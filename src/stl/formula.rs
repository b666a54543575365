//! [`Formula`]: the STL abstract syntax tree and its serde JSON form.

use serde::{Deserialize, Serialize};

use super::error::StlError;

/// A closed interval `[a, b]` of integer time steps, `a <= b`.
///
/// In JSON it is the two-element array `[a, b]`; an array with `a > b` is rejected
/// when it is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "[u32; 2]", into = "[u32; 2]")]
pub struct Interval {
    a: u32,
    b: u32,
}

impl Interval {
    /// The interval `[a, b]`; fails when `a > b`.
    pub fn new(a: u32, b: u32) -> Result<Self, StlError> {
        if a > b {
            return Err(StlError::EmptyInterval { a, b });
        }
        Ok(Interval { a, b })
    }

    /// Lower bound (first step offset of the window).
    pub fn a(self) -> u32 {
        self.a
    }

    /// Upper bound (last step offset of the window).
    pub fn b(self) -> u32 {
        self.b
    }
}

impl TryFrom<[u32; 2]> for Interval {
    type Error = StlError;
    fn try_from([a, b]: [u32; 2]) -> Result<Self, StlError> {
        Interval::new(a, b)
    }
}

impl From<Interval> for [u32; 2] {
    fn from(i: Interval) -> [u32; 2] {
        [i.a, i.b]
    }
}

/// A Signal Temporal Logic formula over named predicates.
///
/// The grammar is the paper's: `true`, `false`, predicate `mu` (holds when its
/// signal `h(t) > 0`), `!phi`, n-ary `&` and `|` (at least two arguments),
/// `F[a,b] phi`, `G[a,b] phi` and `phi U[a,b] psi` with integer step bounds.
///
/// # JSON form
/// Internally tagged by `"op"`:
/// ```json
/// {"op": "and", "args": [
///   {"op": "F", "interval": [0, 50], "arg": {"op": "pred", "name": "inA"}},
///   {"op": "U", "interval": [5, 40],
///    "left": {"op": "not", "arg": {"op": "pred", "name": "inB"}},
///    "right": {"op": "true"}}
/// ]}
/// ```
/// Ops: `true`, `false`, `pred` (`name`), `not` (`arg`), `and`/`or` (`args`, two
/// or more), `F`/`G` (`interval`, `arg`), `U` (`interval`, `left`, `right`).
/// [`Formula::from_json`] also checks predicate names and argument counts.
///
/// # Text form
/// See [`crate::stl`] for the grammar; `text.parse::<Formula>()` reads it and
/// `Display` writes the canonical text, which parses back to the same tree.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "op")]
pub enum Formula {
    /// Always satisfied; robustness `+inf`.
    #[serde(rename = "true")]
    True,
    /// Never satisfied; robustness `-inf`.
    #[serde(rename = "false")]
    False,
    /// Atomic predicate: robustness is the predicate's signal value.
    #[serde(rename = "pred")]
    Pred {
        /// Identifier `[A-Za-z_][A-Za-z0-9_]*`, not a keyword.
        name: String,
    },
    /// Negation.
    #[serde(rename = "not")]
    Not {
        /// The negated formula.
        arg: Box<Formula>,
    },
    /// Conjunction: minimum of the arguments.
    #[serde(rename = "and")]
    And {
        /// Two or more conjuncts.
        args: Vec<Formula>,
    },
    /// Disjunction: maximum of the arguments.
    #[serde(rename = "or")]
    Or {
        /// Two or more disjuncts.
        args: Vec<Formula>,
    },
    /// Eventually: maximum over the window `[t+a, t+b]`.
    #[serde(rename = "F")]
    Eventually {
        /// Window offsets.
        interval: Interval,
        /// Sub-formula.
        arg: Box<Formula>,
    },
    /// Always: minimum over the window `[t+a, t+b]`.
    #[serde(rename = "G")]
    Always {
        /// Window offsets.
        interval: Interval,
        /// Sub-formula.
        arg: Box<Formula>,
    },
    /// Until: `max_{t' in [t+a,t+b]} min(right(t'), min_{t'' in [t,t']} left(t''))`.
    #[serde(rename = "U")]
    Until {
        /// Window offsets.
        interval: Interval,
        /// Must hold from `t` up to and including `t'`.
        left: Box<Formula>,
        /// Must hold at some `t'` in the window.
        right: Box<Formula>,
    },
}

/// Words that cannot be predicate names.
pub const KEYWORDS: [&str; 5] = ["F", "G", "U", "true", "false"];

/// Whether `name` is a valid predicate identifier.
pub fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    let Some(first) = chars.next() else {
        return false;
    };
    (first.is_ascii_alphabetic() || first == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !KEYWORDS.contains(&name)
}

impl Formula {
    /// Predicate `name` (not checked; [`Formula::validate`] checks it).
    pub fn pred(name: impl Into<String>) -> Formula {
        Formula::Pred { name: name.into() }
    }

    /// `!arg`.
    #[allow(clippy::should_implement_trait)]
    pub fn not(arg: Formula) -> Formula {
        Formula::Not { arg: Box::new(arg) }
    }

    /// Conjunction of `args`; one argument is returned as itself and none gives `true`.
    pub fn and(mut args: Vec<Formula>) -> Formula {
        match args.len() {
            0 => Formula::True,
            1 => args.remove(0),
            _ => Formula::And { args },
        }
    }

    /// Disjunction of `args`; one argument is returned as itself and none gives `false`.
    pub fn or(mut args: Vec<Formula>) -> Formula {
        match args.len() {
            0 => Formula::False,
            1 => args.remove(0),
            _ => Formula::Or { args },
        }
    }

    /// `F[a,b] arg`. Panics if `a > b` (a programming error; use [`Interval::new`]
    /// to handle user input).
    pub fn eventually(a: u32, b: u32, arg: Formula) -> Formula {
        Formula::Eventually {
            interval: interval_or_panic(a, b),
            arg: Box::new(arg),
        }
    }

    /// `G[a,b] arg`. Panics if `a > b`.
    pub fn always(a: u32, b: u32, arg: Formula) -> Formula {
        Formula::Always {
            interval: interval_or_panic(a, b),
            arg: Box::new(arg),
        }
    }

    /// `left U[a,b] right`. Panics if `a > b`.
    pub fn until(a: u32, b: u32, left: Formula, right: Formula) -> Formula {
        Formula::Until {
            interval: interval_or_panic(a, b),
            left: Box::new(left),
            right: Box::new(right),
        }
    }

    /// Reads the JSON form and validates it.
    pub fn from_json(text: &str) -> Result<Formula, StlError> {
        let f: Formula = serde_json::from_str(text).map_err(|e| StlError::Json(e.to_string()))?;
        f.validate()?;
        Ok(f)
    }

    /// The JSON form (compact).
    pub fn to_json(&self) -> String {
        // Serialising this enum cannot fail: all keys are strings, no maps.
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Checks what serde cannot: predicate names are identifiers and n-ary nodes
    /// have at least two arguments.
    pub fn validate(&self) -> Result<(), StlError> {
        match self {
            Formula::True | Formula::False => Ok(()),
            Formula::Pred { name } => {
                if is_identifier(name) {
                    Ok(())
                } else {
                    Err(StlError::BadPredicateName(name.clone()))
                }
            }
            Formula::Not { arg }
            | Formula::Eventually { arg, .. }
            | Formula::Always { arg, .. } => arg.validate(),
            Formula::And { args } | Formula::Or { args } => {
                if args.len() < 2 {
                    return Err(StlError::TooFewArguments {
                        op: if matches!(self, Formula::And { .. }) {
                            "and"
                        } else {
                            "or"
                        },
                        got: args.len(),
                    });
                }
                args.iter().try_for_each(Formula::validate)
            }
            Formula::Until { left, right, .. } => {
                left.validate()?;
                right.validate()
            }
        }
    }

    /// The direct sub-formulas, in order (Until: left then right).
    pub fn children(&self) -> Vec<&Formula> {
        match self {
            Formula::True | Formula::False | Formula::Pred { .. } => Vec::new(),
            Formula::Not { arg }
            | Formula::Eventually { arg, .. }
            | Formula::Always { arg, .. } => {
                vec![arg]
            }
            Formula::And { args } | Formula::Or { args } => args.iter().collect(),
            Formula::Until { left, right, .. } => vec![left, right],
        }
    }

    /// The number of nodes of the tree.
    pub fn size(&self) -> usize {
        1 + self.children().iter().map(|c| c.size()).sum::<usize>()
    }

    /// Sorted, deduplicated predicate names.
    pub fn predicates(&self) -> Vec<String> {
        fn walk<'a>(f: &'a Formula, out: &mut Vec<&'a str>) {
            if let Formula::Pred { name } = f {
                out.push(name);
            }
            for c in f.children() {
                walk(c, out);
            }
        }
        let mut names = Vec::new();
        walk(self, &mut names);
        names.sort_unstable();
        names.dedup();
        names.into_iter().map(str::to_owned).collect()
    }

    /// A copy with every predicate renamed by `rename` (structure unchanged).
    pub fn map_predicates(&self, rename: &impl Fn(&str) -> String) -> Formula {
        self.substitute(&|name| Formula::Pred { name: rename(name) })
    }

    /// A copy with every predicate replaced by the formula `by` gives for its
    /// name (the structure above the predicates is unchanged).
    pub fn substitute(&self, by: &impl Fn(&str) -> Formula) -> Formula {
        let boxed = |f: &Formula| Box::new(f.substitute(by));
        match self {
            Formula::True => Formula::True,
            Formula::False => Formula::False,
            Formula::Pred { name } => by(name),
            Formula::Not { arg } => Formula::Not { arg: boxed(arg) },
            Formula::And { args } => Formula::And {
                args: args.iter().map(|a| a.substitute(by)).collect(),
            },
            Formula::Or { args } => Formula::Or {
                args: args.iter().map(|a| a.substitute(by)).collect(),
            },
            Formula::Eventually { interval, arg } => Formula::Eventually {
                interval: *interval,
                arg: boxed(arg),
            },
            Formula::Always { interval, arg } => Formula::Always {
                interval: *interval,
                arg: boxed(arg),
            },
            Formula::Until {
                interval,
                left,
                right,
            } => Formula::Until {
                interval: *interval,
                left: boxed(left),
                right: boxed(right),
            },
        }
    }

    /// Whether every trace that satisfies the formula (at `t = 0`) has
    /// predicate `pred` true at some step: the formula with `pred` false at
    /// every step is false under three-valued logic, every other predicate
    /// unknown. Sound, not complete (`true` is a proof, `false` may miss a
    /// requirement): a sub-formula false at every step stays false under `F`
    /// and `U` (either side), and under `G` when the window starts at the
    /// step itself (`G[0,b]`, never empty); one true at every step stays true
    /// under `G` only (an `F` window may be empty at the trace's end). E.g.
    /// `F[0,9] p`, `G[0,5] p`, `p U[0,9] q`, `(F[0,9] p | F[0,9] q) & F[0,9] p`
    /// require `p`; `F[0,9] p | F[0,9] q`, `!p U[0,9] q` do not; `G[1,5] p` is
    /// not counted (its window is empty at the trace's last step).
    pub fn requires(&self, pred: &str) -> bool {
        self.requires_one_of(&[pred])
    }

    /// Whether every trace that satisfies the formula has one of `preds`
    /// true at some step: [`Self::requires`] with all of them false at every
    /// step at once (`(F p | F q) & F r` requires one of `p, q`, and neither
    /// alone).
    pub fn requires_one_of(&self, preds: &[&str]) -> bool {
        self.without(preds) == Some(false)
    }

    /// Three-valued value of the formula with `preds` false everywhere:
    /// `Some(v)` when it is `v` at every step, `None` when unknown.
    fn without(&self, preds: &[&str]) -> Option<bool> {
        match self {
            Formula::True => Some(true),
            Formula::False => Some(false),
            Formula::Pred { name } => preds.contains(&name.as_str()).then_some(false),
            Formula::Not { arg } => arg.without(preds).map(|v| !v),
            Formula::And { args } => Self::absorbing(args, preds, false),
            Formula::Or { args } => Self::absorbing(args, preds, true),
            // The max over a window of a false constant, or over an empty one
            // (-inf), is false; a true one is true only where the window is
            // not empty: unknown.
            Formula::Eventually { arg, .. } => arg.without(preds).filter(|v| !v),
            // The min over a window of a true constant (or an empty window) is
            // true; of a false one, false when the window holds `t` itself.
            Formula::Always { interval, arg } => match arg.without(preds) {
                Some(true) => Some(true),
                Some(false) if interval.a() == 0 => Some(false),
                _ => None,
            },
            // Both sides hold at `t'`, and the left one from `t` on.
            Formula::Until { left, right, .. } => {
                let never = |f: &Formula| f.without(preds) == Some(false);
                (never(left) || never(right)).then_some(false)
            }
        }
    }

    /// Three-valued AND (`dominant = false`) or OR (`true`) of `args`
    /// under [`Self::without`]: `dominant` if any argument is, the other value
    /// if all are, else unknown.
    fn absorbing(args: &[Formula], preds: &[&str], dominant: bool) -> Option<bool> {
        let vals: Vec<Option<bool>> = args.iter().map(|a| a.without(preds)).collect();
        if vals.contains(&Some(dominant)) {
            Some(dominant)
        } else if vals.iter().all(|v| *v == Some(!dominant)) {
            Some(!dominant)
        } else {
            None
        }
    }

    /// The time horizon: the number of steps after `t = 0` the formula can look
    /// at (sum of upper bounds along the deepest path). A trace of
    /// `horizon() + 1` samples has no clipped windows at `t = 0`.
    pub fn horizon(&self) -> u64 {
        match self {
            Formula::True | Formula::False | Formula::Pred { .. } => 0,
            Formula::Not { arg } => arg.horizon(),
            Formula::And { args } | Formula::Or { args } => {
                args.iter().map(Formula::horizon).max().unwrap_or(0)
            }
            Formula::Eventually { interval, arg } | Formula::Always { interval, arg } => {
                u64::from(interval.b()) + arg.horizon()
            }
            Formula::Until {
                interval,
                left,
                right,
            } => u64::from(interval.b()) + left.horizon().max(right.horizon()),
        }
    }
}

fn interval_or_panic(a: u32, b: u32) -> Interval {
    match Interval::new(a, b) {
        Ok(i) => i,
        Err(_) => panic!("STL interval [{a},{b}] has a > b"),
    }
}
