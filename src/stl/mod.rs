//! Signal Temporal Logic: formulas, text syntax, exact and smooth robustness,
//! geometric predicates and task graphs.
//!
//! - [`Formula`]: the AST (true, false, predicates, `!`, n-ary `&`/`|`,
//!   `F[a,b]`, `G[a,b]`, `U[a,b]` with integer step bounds) with a serde JSON
//!   form; `text.parse::<Formula>()` reads the text syntax ([`parse`] has the
//!   grammar) and `Display` prints it back canonically.
//! - [`Monitor`]: exact robustness at every step or at `t = 0`, batched over
//!   traces with rayon, in `f32` or `f64` ([`Real`]).
//! - [`SmoothMonitor`]: log-sum-exp robustness and its exact reverse-mode
//!   gradient with respect to every predicate value.
//! - [`predicate`]: the reference's geometric predicates with gradients.
//! - [`TaskGraph`]: BFS syntax graph with coordinate-free and oracle features,
//!   and the interventions (identity swap, [`add_redundant_branches`]).
//!
//! Data flow: samplers build formulas and [`ApTable`]s; predicate values are
//! computed from trajectories into a [`Trace`]; monitors score them (datagen
//! verifies demonstrations, evaluation scores samples); the graph goes to the
//! model.
//!
//! ```
//! use std::collections::BTreeMap;
//! use vtla::stl::{Formula, Monitor};
//! let f: Formula = "(!inB U[0,3] (inA | inC))".parse().unwrap();
//! assert_eq!(f.to_string(), "!inB U[0,3] (inA | inC)");
//! let cols = BTreeMap::from([
//!     ("inA".to_string(), vec![-1.0, -1.0, 2.0, -1.0]),
//!     ("inB".to_string(), vec![-3.0, -0.5, -4.0, 1.0]),
//!     ("inC".to_string(), vec![-2.0, -2.0, -2.0, -2.0]),
//! ]);
//! let m = Monitor::<f64>::new(&f);
//! let trace = m.trace_from_columns(&cols).unwrap();
//! // Reach A at t' = 2 with !inB >= 0.5 on [0, 2]: min(2, 3, 0.5, 4) = 0.5.
//! assert_eq!(m.robustness(&trace), 0.5);
//! ```

mod error;
mod formula;
mod graph;
mod monitor;
pub mod parse;
pub mod predicate;
mod program;
mod real;
mod smooth;
mod trace;

pub use error::{Result, StlError};
pub use formula::{Formula, Interval, KEYWORDS, is_identifier};
pub use graph::{ApInfo, ApTable, ApType, GraphNode, NodeType, TaskGraph, add_redundant_branches};
pub use monitor::{Monitor, Workspace};
pub use parse::ParseError;
pub use real::Real;
pub use smooth::{SmoothMonitor, SmoothWorkspace};
pub use trace::Trace;
