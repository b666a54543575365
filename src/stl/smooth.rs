//! [`SmoothMonitor`]: smooth robustness and its exact reverse-mode gradient with
//! respect to every predicate value, for trajectory optimisation.

use std::collections::BTreeMap;
use std::marker::PhantomData;

use super::error::Result;
use super::formula::Formula;
use super::program::{Node, Program};
use super::real::Real;
use super::trace::Trace;

/// Smooth robustness with temperature `tau`: every max becomes
/// `smax(x) = log(sum exp(tau x)) / tau` and every min `smin(x) = -smax(-x)`,
/// over the same sets as the exact semantics ([`super::Monitor`]): And/Or over
/// the arguments, F/G over the clipped window, and Until as
/// `smax_{t'} smin({psi(t')} ∪ {phi(t'') : t <= t'' <= t'})` (log-sum-exp is
/// associative, so this equals the nested form `smin(psi(t'), smin(phi[t..t']))`).
/// As `tau -> inf` it tends to the exact robustness; for finite `tau`,
/// `smax >= max` and `smin <= min` (by at most `ln(n)/tau`).
///
/// Reference temperatures: 500 (Panda), 5000 (AntMaze).
///
/// Gradients are exact derivatives of the smooth value (not finite
/// differences); they are zero with respect to values that do not influence
/// the result and wherever an infinity (`true`, `false`, empty window) decides it.
/// Only the time steps that the value at `t = 0` depends on are evaluated.
///
/// ```
/// use std::collections::BTreeMap;
/// use vtla::stl::{Formula, SmoothMonitor, SmoothWorkspace, Trace};
/// let f: Formula = "F[0,1] a".parse().unwrap();
/// let m = SmoothMonitor::<f64>::new(&f, 10.0);
/// let cols = BTreeMap::from([("a".to_string(), vec![0.0, 0.0])]);
/// let trace = m.trace_from_columns(&cols).unwrap();
/// let mut grad = Trace::zeros(1, 2);
/// let rho = m.gradient(&mut SmoothWorkspace::default(), &trace, &mut grad);
/// assert!((rho - 2f64.ln() / 10.0).abs() < 1e-12);
/// assert!((grad.column(0)[0] - 0.5).abs() < 1e-12);
/// ```
#[derive(Clone, Debug)]
pub struct SmoothMonitor<T> {
    program: Program,
    tau: T,
    _real: PhantomData<fn() -> T>,
}

/// Scratch buffers of [`SmoothMonitor`] (reuse one per thread).
#[derive(Debug, Default)]
pub struct SmoothWorkspace<T> {
    values: Vec<Vec<T>>,
    adjoints: Vec<Vec<T>>,
    ranges: Vec<Option<(usize, usize)>>,
    tmp: Vec<T>,
    tmp2: Vec<T>,
}

impl<T: Real> SmoothMonitor<T> {
    /// Compiles `formula` with temperature `tau > 0`.
    pub fn new(formula: &Formula, tau: T) -> Self {
        SmoothMonitor {
            program: Program::compile(formula),
            tau,
            _real: PhantomData,
        }
    }

    /// The temperature.
    pub fn tau(&self) -> T {
        self.tau
    }

    /// Predicate names, sorted: the signal order of a [`Trace`] for this monitor.
    pub fn predicates(&self) -> &[String] {
        &self.program.predicates
    }

    /// Builds a trace from named columns.
    pub fn trace_from_columns(&self, columns: &BTreeMap<String, Vec<T>>) -> Result<Trace<T>> {
        Trace::from_columns(&self.program.predicates, columns)
    }

    /// Smooth robustness at `t = 0`.
    pub fn robustness(&self, ws: &mut SmoothWorkspace<T>, trace: &Trace<T>) -> T {
        self.forward(ws, trace, 0);
        ws.values[self.program.root()][0]
    }

    /// Smooth robustness at every step.
    pub fn robustness_trace(&self, trace: &Trace<T>) -> Vec<T> {
        let mut ws = SmoothWorkspace::default();
        self.forward(&mut ws, trace, trace.len() - 1);
        ws.values[self.program.root()].clone()
    }

    /// Smooth robustness at `t = 0` and its gradient: `grad` (same shape as
    /// `trace`) is overwritten with `d rho(0) / d h_p(t)`.
    ///
    /// # Panics
    /// If `grad` and `trace` differ in shape, or `trace` has too few signals.
    pub fn gradient(
        &self,
        ws: &mut SmoothWorkspace<T>,
        trace: &Trace<T>,
        grad: &mut Trace<T>,
    ) -> T {
        assert_eq!(
            grad.values().len(),
            trace.values().len(),
            "gradient buffer shape"
        );
        self.forward(ws, trace, 0);
        let root = self.program.root();
        let rho = ws.values[root][0];
        let n = trace.len();
        ws.adjoints.resize_with(self.program.nodes.len(), Vec::new);
        for adj in &mut ws.adjoints {
            adj.clear();
            adj.resize(n, T::zero());
        }
        grad.values_mut().fill(T::zero());
        ws.adjoints[root][0] = T::one();
        let tau = self.tau;
        for i in (0..self.program.nodes.len()).rev() {
            let Some((lo, hi)) = ws.ranges[i] else {
                continue;
            };
            // Take this node's adjoint out so children can be updated in place.
            let adj = std::mem::take(&mut ws.adjoints[i]);
            let out = &ws.values[i];
            match &self.program.nodes[i] {
                Node::Const(_) => {}
                Node::Pred(p) => {
                    let g = grad.column_mut(*p);
                    for t in lo..=hi {
                        g[t] = g[t] + adj[t];
                    }
                }
                Node::Not(c) => {
                    let ac = &mut ws.adjoints[*c];
                    for t in lo..=hi {
                        ac[t] = ac[t] - adj[t];
                    }
                }
                Node::And(args) | Node::Or(args) => {
                    let sign = if matches!(self.program.nodes[i], Node::Or(_)) {
                        tau
                    } else {
                        -tau
                    };
                    for &c in args {
                        for t in lo..=hi {
                            let w = weight(sign * (ws.values[c][t] - out[t]));
                            ws.adjoints[c][t] = ws.adjoints[c][t] + adj[t] * w;
                        }
                    }
                }
                Node::Eventually { a, b, arg } | Node::Always { a, b, arg } => {
                    let sign = if matches!(self.program.nodes[i], Node::Eventually { .. }) {
                        tau
                    } else {
                        -tau
                    };
                    for t in lo..=hi {
                        let (s0, s1) = (t + a, (t + b).min(n - 1));
                        if adj[t] == T::zero() || s0 >= n {
                            continue;
                        }
                        for s in s0..=s1 {
                            let w = weight(sign * (ws.values[*arg][s] - out[t]));
                            ws.adjoints[*arg][s] = ws.adjoints[*arg][s] + adj[t] * w;
                        }
                    }
                }
                Node::Until { a, b, left, right } => {
                    for t in lo..=hi {
                        if adj[t] == T::zero() || t + a >= n || !out[t].is_finite() {
                            continue;
                        }
                        let hi_t = (t + b).min(n - 1);
                        until_backward(
                            &ws.values[*left],
                            &ws.values[*right],
                            t,
                            t + a,
                            hi_t,
                            out[t],
                            adj[t],
                            tau,
                            &mut ws.tmp,
                            &mut ws.tmp2,
                            &mut ws.adjoints,
                            (*left, *right),
                        );
                    }
                }
            }
            ws.adjoints[i] = adj;
        }
        rho
    }

    /// Computes node values over the steps that the root's values at
    /// `0..=root_hi` depend on.
    fn forward(&self, ws: &mut SmoothWorkspace<T>, trace: &Trace<T>, root_hi: usize) {
        let n = trace.len();
        let nodes = &self.program.nodes;
        let tau = self.tau;
        self.program.needed_ranges(n, root_hi, &mut ws.ranges);
        ws.values.resize_with(nodes.len(), Vec::new);
        for (i, node) in nodes.iter().enumerate() {
            let (done, rest) = ws.values.split_at_mut(i);
            let out = &mut rest[0];
            out.clear();
            out.resize(n, T::nan());
            let Some((lo, hi)) = ws.ranges[i] else {
                continue;
            };
            match node {
                Node::Const(v) => {
                    out[lo..=hi].fill(if *v { T::infinity() } else { T::neg_infinity() })
                }
                Node::Pred(p) => out[lo..=hi].copy_from_slice(&trace.column(*p)[lo..=hi]),
                Node::Not(c) => {
                    for t in lo..=hi {
                        out[t] = -done[*c][t];
                    }
                }
                Node::And(args) | Node::Or(args) => {
                    let sign = if matches!(node, Node::Or(_)) {
                        T::one()
                    } else {
                        -T::one()
                    };
                    for t in lo..=hi {
                        ws.tmp.clear();
                        ws.tmp.extend(args.iter().map(|&c| done[c][t]));
                        out[t] = soft_extreme(&ws.tmp, sign * tau);
                    }
                }
                Node::Eventually { a, b, arg } | Node::Always { a, b, arg } => {
                    let sign = if matches!(node, Node::Eventually { .. }) {
                        tau
                    } else {
                        -tau
                    };
                    let empty = if sign > T::zero() {
                        T::neg_infinity()
                    } else {
                        T::infinity()
                    };
                    for t in lo..=hi {
                        let s0 = t + a;
                        out[t] = if s0 >= n {
                            empty
                        } else {
                            soft_extreme(&done[*arg][s0..=(t + b).min(n - 1)], sign)
                        };
                    }
                }
                Node::Until { a, b, left, right } => {
                    for (t, o) in out.iter_mut().enumerate().take(hi + 1).skip(lo) {
                        *o = if t + a >= n {
                            T::neg_infinity()
                        } else {
                            until_forward(
                                &done[*left],
                                &done[*right],
                                t,
                                t + a,
                                (t + b).min(n - 1),
                                tau,
                                &mut ws.tmp,
                            )
                        };
                    }
                }
            }
        }
    }
}

/// `exp(x)`, with `NaN` (from `inf - inf`) read as 0: infinities pass no gradient.
#[inline]
fn weight<T: Real>(x: T) -> T {
    if x.is_nan() { T::zero() } else { x.exp() }
}

/// `log(sum exp(k x_i)) / k`: smooth max for `k > 0`, smooth min for `k < 0`.
/// Empty input gives `-inf` (max) or `+inf` (min).
fn soft_extreme<T: Real>(x: &[T], k: T) -> T {
    let take_max = k > T::zero();
    let mut m = if take_max {
        T::neg_infinity()
    } else {
        T::infinity()
    };
    for &v in x {
        if (take_max && v > m) || (!take_max && v < m) {
            m = v;
        }
    }
    if !m.is_finite() {
        return m;
    }
    let sum = x
        .iter()
        .fold(T::zero(), |acc, &v| acc + (k * (v - m)).exp());
    m + sum.ln() / k
}

/// Pairwise smooth min.
#[inline]
fn soft_min2<T: Real>(x: T, y: T, tau: T) -> T {
    let m = if y < x { y } else { x };
    if !m.is_finite() {
        return m;
    }
    m - ((-tau * (x - m)).exp() + (-tau * (y - m)).exp()).ln() / tau
}

/// Log-sum-exp of two log-domain values.
#[inline]
fn log_add<T: Real>(x: T, y: T) -> T {
    let m = if y > x { y } else { x };
    if m == T::neg_infinity() || m == T::infinity() {
        return m;
    }
    m + ((x - m).exp() + (y - m).exp()).ln()
}

/// `v(t') = smin(psi(t'), phi[t..=t'])` for `t'` in `lo..=hi`, into `v` (indexed
/// from `lo`).
fn until_inner<T: Real>(
    phi: &[T],
    psi: &[T],
    t: usize,
    lo: usize,
    hi: usize,
    tau: T,
    v: &mut Vec<T>,
) {
    v.clear();
    let mut m = T::infinity(); // running smooth min of phi[t..=t']
    for tp in t..=hi {
        m = soft_min2(m, phi[tp], tau);
        if tp >= lo {
            v.push(soft_min2(psi[tp], m, tau));
        }
    }
}

fn until_forward<T: Real>(
    phi: &[T],
    psi: &[T],
    t: usize,
    lo: usize,
    hi: usize,
    tau: T,
    v: &mut Vec<T>,
) -> T {
    until_inner(phi, psi, t, lo, hi, tau, v);
    soft_extreme(v, tau)
}

/// Adds `adj * d out(t) / d phi, psi` into the children's adjoints.
///
/// With `w(t') = exp(tau (v(t') - out))`, `dv(t')/dpsi(t') = exp(-tau (psi(t') - v(t')))`
/// and `dv(t')/dphi(t'') = exp(-tau (phi(t'') - v(t')))` for `t'' <= t'`; the sum
/// over `t' >= t''` is a suffix log-sum-exp, so the cost is O(hi - t).
#[allow(clippy::too_many_arguments)]
fn until_backward<T: Real>(
    phi: &[T],
    psi: &[T],
    t: usize,
    lo: usize,
    hi: usize,
    out: T,
    adj: T,
    tau: T,
    v: &mut Vec<T>,
    suffix: &mut Vec<T>,
    adjoints: &mut [Vec<T>],
    (left, right): (usize, usize),
) {
    until_inner(phi, psi, t, lo, hi, tau, v);
    // suffix[k] = log sum_{t' >= lo + k} exp(tau (2 v(t') - out)).
    suffix.clear();
    suffix.resize(v.len(), T::neg_infinity());
    let mut acc = T::neg_infinity();
    for k in (0..v.len()).rev() {
        let vk = v[k];
        let w = weight(tau * (vk - out));
        let tp = lo + k;
        adjoints[right][tp] = adjoints[right][tp] + adj * w * weight(-tau * (psi[tp] - vk));
        acc = log_add(acc, tau * (vk - out) + tau * vk);
        suffix[k] = acc;
    }
    for tpp in t..=hi {
        let k = tpp.saturating_sub(lo);
        let g = weight(suffix[k] - tau * phi[tpp]);
        adjoints[left][tpp] = adjoints[left][tpp] + adj * g;
    }
}
