//! [`Monitor`]: exact quantitative robustness of a formula over traces.

use std::collections::BTreeMap;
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
    deque: Vec<usize>,
    tmp: [Vec<T>; 3],
    ranges: Vec<Option<(usize, usize)>>,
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
        self.evaluate_range(&mut Workspace::default(), trace, 0)[0]
    }

    /// Robustness at every step `0..T`.
    pub fn robustness_trace(&self, trace: &Trace<T>) -> Vec<T> {
        self.evaluate(&mut Workspace::default(), trace).to_vec()
    }

    /// Robustness at `t = 0` of many traces, in parallel (rayon), in input order.
    pub fn robustness_batch(&self, traces: &[Trace<T>]) -> Vec<T> {
        traces
            .par_iter()
            .map_init(Workspace::default, |ws, trace| {
                self.evaluate_range(ws, trace, 0)[0]
            })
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
        self.evaluate_range(ws, trace, n - 1)
    }

    /// Evaluates the root at steps `0..=root_hi` (clipped to the trace), each
    /// node only at the steps those depend on; returns the root's signal,
    /// valid at `0..=root_hi`.
    pub fn evaluate_range<'w>(
        &self,
        ws: &'w mut Workspace<T>,
        trace: &Trace<T>,
        root_hi: usize,
    ) -> &'w [T] {
        let n = trace.len();
        let nodes = &self.program.nodes;
        self.program.needed_ranges(n, root_hi, &mut ws.ranges);
        ws.bufs.resize_with(nodes.len(), Vec::new);
        for tmp in &mut ws.tmp {
            tmp.resize(n, T::zero());
        }
        for (i, node) in nodes.iter().enumerate() {
            let (done, rest) = ws.bufs.split_at_mut(i);
            let out = &mut rest[0];
            out.resize(n, T::zero());
            let Some((lo, hi)) = ws.ranges[i] else {
                continue;
            };
            let range = lo..=hi;
            match node {
                Node::Const(v) => {
                    out[range].fill(if *v { T::infinity() } else { T::neg_infinity() })
                }
                Node::Pred(p) => out[range.clone()].copy_from_slice(&trace.column(*p)[range]),
                Node::Not(c) => {
                    for (o, &x) in out[range.clone()].iter_mut().zip(&done[*c][range]) {
                        *o = -x;
                    }
                }
                Node::And(args) | Node::Or(args) => {
                    let is_and = matches!(node, Node::And(_));
                    out[range.clone()].copy_from_slice(&done[args[0]][range.clone()]);
                    for &c in &args[1..] {
                        for (o, &x) in out[range.clone()].iter_mut().zip(&done[c][range.clone()]) {
                            *o = if is_and { min(*o, x) } else { max(*o, x) };
                        }
                    }
                }
                Node::Eventually { a, b, arg } => {
                    window_extreme(&done[*arg], *a, *b, (lo, hi), out, &mut ws.deque, true)
                }
                Node::Always { a, b, arg } => {
                    window_extreme(&done[*arg], *a, *b, (lo, hi), out, &mut ws.deque, false)
                }
                Node::Until { a, b, left, right } => until(
                    &done[*left],
                    &done[*right],
                    (*a, *b),
                    (lo, hi),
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

/// `out[t] = max` (or `min`) of `x` over `[t+a, min(t+b, n-1)]` for `t` in
/// `lo..=hi`; empty windows give `-inf` (max) or `+inf` (min). Reads `x` only
/// on `[lo+a, min(hi+b, n-1)]`. Monotone deque, O(hi - lo + b - a).
fn window_extreme<T: Real>(
    x: &[T],
    a: usize,
    b: usize,
    (lo, hi): (usize, usize),
    out: &mut [T],
    deque: &mut Vec<usize>,
    take_max: bool,
) {
    let n = x.len();
    let empty = if take_max {
        T::neg_infinity()
    } else {
        T::infinity()
    };
    // A monotone queue of indices in a plain buffer: every index is pushed
    // once, so `n` slots without wrap-around suffice; live entries are
    // `queue[front..back]`, highest index first.
    if deque.len() < n {
        deque.resize(n, 0);
    }
    let queue = deque.as_mut_slice();
    let (mut front, mut back) = (0usize, 0usize);
    // Walk t downwards from the first t whose window start (t + a) is the
    // highest index any window of the range reads: each step one index
    // (t + a) enters at the low end and indices above t + b leave.
    let last = hi.saturating_add(b).min(n - 1);
    let top = last.saturating_sub(a).max(hi);
    for t in (lo..=top).rev() {
        let start = t.saturating_add(a);
        if start < n && start <= last {
            let xs = x[start];
            while back > front {
                let j = queue[back - 1];
                let dominated = if take_max { xs >= x[j] } else { xs <= x[j] };
                if !dominated {
                    break;
                }
                back -= 1;
            }
            queue[back] = start;
            back += 1;
        }
        if t > hi {
            continue;
        }
        let end = t.saturating_add(b).min(n - 1);
        while back > front && queue[front] > end {
            front += 1;
        }
        out[t] = if start >= n || back == front {
            empty
        } else {
            x[queue[front]]
        };
    }
}

/// Inclusive bounded Until for `t` in `lo..=hi`, in O(hi - lo + b):
/// `U[a,b](phi,psi)(t) = min(G[0,a] phi (t), U(phi,psi)(t+a), F[0,b-a] psi (t+a))`
/// where `U` without bounds runs to the end of what is read, `min(hi+b, n-1)`
/// (`U(s) = min(phi(s), max(psi(s), U(s+1)))`; stopping anywhere at or after
/// `s + b - a` gives the same minimum with `F[0,b-a]`). Empty windows give `-inf`.
fn until<T: Real>(
    phi: &[T],
    psi: &[T],
    (a, b): (usize, usize),
    (lo, hi): (usize, usize),
    out: &mut [T],
    deque: &mut Vec<usize>,
    tmp: &mut [Vec<T>; 3],
) {
    let n = phi.len();
    let [unbounded, g, f] = tmp;
    let last = hi.saturating_add(b).min(n - 1);
    let first = lo.saturating_add(a);
    if first <= last {
        unbounded[last] = min(phi[last], psi[last]);
        for s in (first..last).rev() {
            unbounded[s] = min(phi[s], max(psi[s], unbounded[s + 1]));
        }
        if a > 0 {
            window_extreme(phi, 0, a, (lo, hi), g, deque, false);
        } else {
            // G[0,0] phi is phi itself.
            g[lo..=hi].copy_from_slice(&phi[lo..=hi]);
        }
        window_extreme(
            psi,
            0,
            b - a,
            (first, hi.saturating_add(a).min(n - 1)),
            f,
            deque,
            true,
        );
    }
    for t in lo..=hi {
        let s = t.saturating_add(a);
        out[t] = if s >= n {
            T::neg_infinity()
        } else {
            min(g[t], min(unbounded[s], f[s]))
        };
    }
}
