//! [`Monitor`]: exact quantitative robustness of a formula over traces.

use std::collections::{BTreeMap, VecDeque};
use std::marker::PhantomData;

use rayon::prelude::*;

use super::error::Result;
use super::formula::Formula;
use super::program::{Node, Program};
use super::real::Real;
use super::trace::Trace;

/// Scratch buffers reused across evaluations (one per thread in batches).
#[derive(Debug, Default)]
pub struct Workspace<T> {
    bufs: Vec<Vec<T>>,
    deque: VecDeque<usize>,
    tmp: [Vec<T>; 3],
}

/// Exact (hard) robustness of one formula, the paper's semantics.
///
/// - `rho(mu, t) = h_mu(t)`, `!` negates, `&`/`|` take min/max;
/// - `F[a,b]`/`G[a,b]` take the max/min over the window `[t+a, t+b]`;
/// - `phi U[a,b] psi` is `max_{t' in [t+a,t+b]} min(psi(t'), min_{t'' in [t,t']} phi(t''))`,
///   the left side *including* `t'` (stljax's convention; rtamt stops before `t'`).
///
/// Windows are clipped to the last sample `T-1`. A window that is empty after
/// clipping (`t + a > T-1`) is false for `F` and `U` (`-inf`) and vacuously true
/// for `G` (`+inf`, the dual of `F`: `G phi = !F !phi` holds on every trace).
/// `true` is `+inf` and `false` is `-inf`.
///
/// Cost: O(T) per node whatever the window length (monotone-deque sliding
/// extrema; Until is decomposed as
/// `min(G[0,a] phi (t), (phi U psi)(t+a), F[0,b-a] psi (t+a))`,
/// exact for max/min algebra), so O(T * nodes) per trace.
///
/// ```
/// use std::collections::BTreeMap;
/// use vtla::stl::{Formula, Monitor};
/// let f: Formula = "F[0,2] a".parse().unwrap();
/// let m = Monitor::<f64>::new(&f);
/// let cols = BTreeMap::from([("a".to_string(), vec![-1.0, 0.5, 2.0, 9.0])]);
/// let trace = m.trace_from_columns(&cols).unwrap();
/// assert_eq!(m.robustness(&trace), 2.0);
/// assert_eq!(m.robustness_trace(&trace), vec![2.0, 9.0, 9.0, 9.0]);
/// ```
#[derive(Clone, Debug)]
pub struct Monitor<T> {
    program: Program,
    _real: PhantomData<fn() -> T>,
}

impl<T: Real> Monitor<T> {
    /// Compiles `formula`.
    pub fn new(formula: &Formula) -> Self {
        Monitor {
            program: Program::compile(formula),
            _real: PhantomData,
        }
    }

    /// The predicate names the formula reads, sorted; a [`Trace`] for this
    /// monitor holds their signals in this order.
    pub fn predicates(&self) -> &[String] {
        &self.program.predicates
    }

    /// Builds a trace from named columns (extra columns are ignored).
    pub fn trace_from_columns(&self, columns: &BTreeMap<String, Vec<T>>) -> Result<Trace<T>> {
        Trace::from_columns(&self.program.predicates, columns)
    }

    /// Robustness at `t = 0`.
    ///
    /// # Panics
    /// If `trace` has fewer signals than [`Monitor::predicates`].
    pub fn robustness(&self, trace: &Trace<T>) -> T {
        self.evaluate(&mut Workspace::default(), trace)[0]
    }

    /// Robustness at every step `0..T`.
    pub fn robustness_trace(&self, trace: &Trace<T>) -> Vec<T> {
        self.evaluate(&mut Workspace::default(), trace).to_vec()
    }

    /// Robustness at `t = 0` of many traces, in parallel (rayon), in input order.
    pub fn robustness_batch(&self, traces: &[Trace<T>]) -> Vec<T> {
        traces
            .par_iter()
            .map_init(Workspace::default, |ws, trace| self.evaluate(ws, trace)[0])
            .collect()
    }

    /// Robustness at every step of many traces, in parallel, in input order.
    pub fn robustness_trace_batch(&self, traces: &[Trace<T>]) -> Vec<Vec<T>> {
        traces
            .par_iter()
            .map_init(Workspace::default, |ws, trace| {
                self.evaluate(ws, trace).to_vec()
            })
            .collect()
    }

    /// Evaluates every node at every step using `ws` for scratch; returns the
    /// root's robustness signal (valid until `ws` is used again).
    pub fn evaluate<'w>(&self, ws: &'w mut Workspace<T>, trace: &Trace<T>) -> &'w [T] {
        let n = trace.len();
        let nodes = &self.program.nodes;
        ws.bufs.resize_with(nodes.len(), Vec::new);
        for tmp in &mut ws.tmp {
            tmp.resize(n, T::zero());
        }
        for (i, node) in nodes.iter().enumerate() {
            let (done, rest) = ws.bufs.split_at_mut(i);
            let out = &mut rest[0];
            out.resize(n, T::zero());
            match node {
                Node::Const(v) => out.fill(if *v { T::infinity() } else { T::neg_infinity() }),
                Node::Pred(p) => out.copy_from_slice(trace.column(*p)),
                Node::Not(c) => {
                    for (o, &x) in out.iter_mut().zip(&done[*c]) {
                        *o = -x;
                    }
                }
                Node::And(args) | Node::Or(args) => {
                    let is_and = matches!(node, Node::And(_));
                    out.copy_from_slice(&done[args[0]]);
                    for &c in &args[1..] {
                        for (o, &x) in out.iter_mut().zip(&done[c]) {
                            *o = if is_and { min(*o, x) } else { max(*o, x) };
                        }
                    }
                }
                Node::Eventually { a, b, arg } => {
                    window_extreme(&done[*arg], *a, *b, out, &mut ws.deque, true)
                }
                Node::Always { a, b, arg } => {
                    window_extreme(&done[*arg], *a, *b, out, &mut ws.deque, false)
                }
                Node::Until { a, b, left, right } => until(
                    &done[*left],
                    &done[*right],
                    *a,
                    *b,
                    out,
                    &mut ws.deque,
                    &mut ws.tmp,
                ),
            }
        }
        &ws.bufs[self.program.root()]
    }
}

#[inline]
fn min<T: Real>(x: T, y: T) -> T {
    if y < x { y } else { x }
}

#[inline]
fn max<T: Real>(x: T, y: T) -> T {
    if y > x { y } else { x }
}

/// `out[t] = max` (or `min`) of `x` over `[t+a, min(t+b, n-1)]`; empty windows
/// give `-inf` (max) or `+inf` (min). Monotone deque, O(n).
fn window_extreme<T: Real>(
    x: &[T],
    a: usize,
    b: usize,
    out: &mut [T],
    deque: &mut VecDeque<usize>,
    take_max: bool,
) {
    let n = x.len();
    let empty = if take_max {
        T::neg_infinity()
    } else {
        T::infinity()
    };
    deque.clear();
    // Walk t downwards: the window slides left by one each step, so exactly one
    // index (t + a) enters at the low end and indices above t + b leave.
    for t in (0..n).rev() {
        let lo = t.saturating_add(a);
        if lo >= n {
            out[t] = empty;
            continue;
        }
        let hi = t.saturating_add(b).min(n - 1);
        let xl = x[lo];
        while let Some(&j) = deque.back() {
            let dominated = if take_max { xl >= x[j] } else { xl <= x[j] };
            if !dominated {
                break;
            }
            deque.pop_back();
        }
        deque.push_back(lo);
        while let Some(&j) = deque.front() {
            if j <= hi {
                break;
            }
            deque.pop_front();
        }
        // The deque holds `lo`, so it is not empty.
        out[t] = deque.front().map_or(empty, |&j| x[j]);
    }
}

/// Inclusive bounded Until in O(n):
/// `U[a,b](phi,psi)(t) = min(G[0,a] phi (t), U(phi,psi)(t+a), F[0,b-a] psi (t+a))`
/// where `U` without bounds runs to the end of the trace
/// (`U(t) = min(phi(t), max(psi(t), U(t+1)))`). Empty windows give `-inf`.
fn until<T: Real>(
    phi: &[T],
    psi: &[T],
    a: usize,
    b: usize,
    out: &mut [T],
    deque: &mut VecDeque<usize>,
    tmp: &mut [Vec<T>; 3],
) {
    let n = phi.len();
    let [unbounded, g, f] = tmp;
    unbounded[n - 1] = min(phi[n - 1], psi[n - 1]);
    for s in (0..n - 1).rev() {
        unbounded[s] = min(phi[s], max(psi[s], unbounded[s + 1]));
    }
    window_extreme(phi, 0, a, g, deque, false);
    window_extreme(psi, 0, b - a, f, deque, true);
    for t in 0..n {
        let s = t.saturating_add(a);
        out[t] = if s >= n {
            T::neg_infinity()
        } else {
            min(g[t], min(unbounded[s], f[s]))
        };
    }
}
