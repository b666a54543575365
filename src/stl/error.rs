//! [`StlError`]: everything that can go wrong building or evaluating formulas.

use super::parse::ParseError;

/// Errors of the STL engine.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StlError {
    /// Text that is not a formula.
    #[error(transparent)]
    Parse(#[from] ParseError),
    /// JSON that is not a formula.
    #[error("invalid formula JSON: {0}")]
    Json(String),
    /// An interval with `a > b`.
    #[error("interval [{a},{b}] is empty: the lower bound exceeds the upper bound")]
    EmptyInterval {
        /// Lower bound.
        a: u32,
        /// Upper bound.
        b: u32,
    },
    /// A predicate name that is not an identifier or is a keyword.
    #[error(
        "`{0}` is not a predicate name (want [A-Za-z_][A-Za-z0-9_]*, not F, G, U, true, false)"
    )]
    BadPredicateName(String),
    /// An `and`/`or` with fewer than two arguments.
    #[error("`{op}` needs at least two arguments, got {got}")]
    TooFewArguments {
        /// `and` or `or`.
        op: &'static str,
        /// Number of arguments found.
        got: usize,
    },
    /// The formula uses a predicate the signals do not provide.
    #[error(
        "the formula uses predicate `{name}`, which the signals do not provide (they have: {available})"
    )]
    UnknownPredicate {
        /// Missing predicate.
        name: String,
        /// Comma-separated names that were provided.
        available: String,
    },
    /// Predicate signals of different lengths within one trace.
    #[error(
        "predicate `{name}` has {got} samples but `{first}` has {expected}; all signals of a trace must have the same length"
    )]
    LengthMismatch {
        /// Offending predicate.
        name: String,
        /// Its length.
        got: usize,
        /// The first predicate's name.
        first: String,
        /// The first predicate's length.
        expected: usize,
    },
    /// Predicate-major values whose count is not a multiple of the trace length.
    #[error("{values} values do not split into signals of {len} samples each")]
    BadTraceShape {
        /// Number of values given.
        values: usize,
        /// Samples per signal.
        len: usize,
    },
    /// A trace with no samples.
    #[error("a trace needs at least one sample")]
    EmptyTrace,
    /// A `NaN` in a predicate signal.
    #[error("predicate `{name}` is NaN at step {step}")]
    NotANumber {
        /// Predicate.
        name: String,
        /// Step index.
        step: usize,
    },
    /// No node to add redundant branches under.
    #[error("the formula has no and/or node with an F or G child to duplicate")]
    NoRedundantBranchSite,
}

/// Result alias of the STL engine.
pub type Result<T, E = StlError> = std::result::Result<T, E>;
