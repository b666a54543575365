//! [`Program`]: a formula compiled to a flat list of nodes (children before
//! parents) with predicates bound to signal indices. Both monitors run it.

use super::formula::Formula;

/// One compiled node; operands are indices of earlier nodes.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Node {
    /// `true` (`+inf`) or `false` (`-inf`).
    Const(bool),
    /// Signal of predicate `p`.
    Pred(usize),
    /// Negation.
    Not(usize),
    /// Minimum of the operands.
    And(Vec<usize>),
    /// Maximum of the operands.
    Or(Vec<usize>),
    /// Windowed maximum.
    Eventually { a: usize, b: usize, arg: usize },
    /// Windowed minimum.
    Always { a: usize, b: usize, arg: usize },
    /// Until, inclusive of `t'` on the left side.
    Until {
        a: usize,
        b: usize,
        left: usize,
        right: usize,
    },
}

/// A compiled formula. The root is the last node.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Program {
    pub(crate) nodes: Vec<Node>,
    pub(crate) predicates: Vec<String>,
}

impl Program {
    pub(crate) fn compile(formula: &Formula) -> Program {
        let predicates = formula.predicates();
        let mut program = Program {
            nodes: Vec::with_capacity(formula.size()),
            predicates,
        };
        program.push(formula);
        program
    }

    pub(crate) fn root(&self) -> usize {
        self.nodes.len() - 1
    }

    /// The steps of each node that the root's values at `0..=root_hi` depend
    /// on, for a trace of `n` samples (`None`: none). Windows are clipped at the
    /// trace end; each node has one parent, so one range per node suffices.
    pub(crate) fn needed_ranges(
        &self,
        n: usize,
        root_hi: usize,
        out: &mut Vec<Option<(usize, usize)>>,
    ) {
        out.clear();
        out.resize(self.nodes.len(), None);
        out[self.root()] = Some((0, root_hi.min(n - 1)));
        for i in (0..self.nodes.len()).rev() {
            let Some((lo, hi)) = out[i] else { continue };
            let shifted = |a: usize, b: usize| {
                let l = lo.saturating_add(a);
                (l < n).then(|| (l, hi.saturating_add(b).min(n - 1)))
            };
            match &self.nodes[i] {
                Node::Const(_) | Node::Pred(_) => {}
                Node::Not(c) => out[*c] = Some((lo, hi)),
                Node::And(args) | Node::Or(args) => {
                    for &c in args {
                        out[c] = Some((lo, hi));
                    }
                }
                Node::Eventually { a, b, arg } | Node::Always { a, b, arg } => {
                    out[*arg] = shifted(*a, *b)
                }
                Node::Until { a, b, left, right } => {
                    out[*left] = shifted(0, *b);
                    out[*right] = shifted(*a, *b);
                }
            }
        }
    }

    fn push(&mut self, f: &Formula) -> usize {
        let node = match f {
            Formula::True => Node::Const(true),
            Formula::False => Node::Const(false),
            Formula::Pred { name } => {
                // `predicates` is sorted and holds every name of the formula.
                let p = self.predicates.binary_search(name).unwrap_or_default();
                Node::Pred(p)
            }
            Formula::Not { arg } => Node::Not(self.push(arg)),
            Formula::And { args } => Node::And(args.iter().map(|a| self.push(a)).collect()),
            Formula::Or { args } => Node::Or(args.iter().map(|a| self.push(a)).collect()),
            Formula::Eventually { interval, arg } => Node::Eventually {
                a: interval.a() as usize,
                b: interval.b() as usize,
                arg: self.push(arg),
            },
            Formula::Always { interval, arg } => Node::Always {
                a: interval.a() as usize,
                b: interval.b() as usize,
                arg: self.push(arg),
            },
            Formula::Until {
                interval,
                left,
                right,
            } => {
                let left = self.push(left);
                let right = self.push(right);
                Node::Until {
                    a: interval.a() as usize,
                    b: interval.b() as usize,
                    left,
                    right,
                }
            }
        };
        self.nodes.push(node);
        self.nodes.len() - 1
    }
}
