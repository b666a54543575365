//! [`TaskGraph`]: the STL syntax graph the model reads, with the paper's
//! coordinate-free node features and TeLoGraF's oracle-state features, plus
//! the graph interventions of the evaluation.
//!
//! Built from a [`Formula`] and an [`ApTable`] that says what each predicate
//! refers to. Nodes are in BFS order from the root (node 0), children in
//! argument order; edges point child -> parent.
//!
//! # Feature layouts
//! Coordinate-free (paper), 7 numbers per node:
//! `[type, t_start, t_end, ap_type, object_id, shape, left]`.
//! Oracle state (TeLoGraF baseline), 8 numbers per node:
//! `[type, t_start, t_end, x, y, z, r, left]`.
//!
//! - `type` ([`NodeType::code`]): pred 0, not 1, and 2, or 3, F 4, G 5, U 6, true 7, false 8.
//! - `t_start`, `t_end`: the interval of F/G/U nodes; `-1` for untimed nodes.
//! - `ap_type` ([`ApType::code`]): reach 0, obstacle 1 on predicate nodes; `-1` elsewhere.
//! - `object_id`: the referenced object's identity (`O<id>`) on predicate nodes
//!   that refer to an object; `-1` elsewhere.
//! - `shape` ([`crate::scene::Shape::code`]): cube 0, sphere 1, disc 2 on object predicates; `-1` elsewhere.
//! - `left`: `+1` for the first (left) argument of an Until, `-1` for every other node.
//! - `x, y, z, r`: the referenced object's centre and size (half-size of cubes,
//!   radius of spheres and discs); `0` on nodes without an object (TeLoGraF pads
//!   non-predicate nodes with zeros).

use std::collections::{BTreeMap, VecDeque};

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::error::{Result, StlError};
use super::formula::Formula;
use crate::scene::SceneObject;

/// Operator type of a graph node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeType {
    /// Atomic predicate.
    Pred,
    /// Negation.
    Not,
    /// Conjunction.
    And,
    /// Disjunction.
    Or,
    /// Eventually.
    Eventually,
    /// Always.
    Always,
    /// Until.
    Until,
    /// Constant true.
    True,
    /// Constant false.
    False,
}

impl NodeType {
    /// Categorical code used as the `type` feature.
    pub fn code(self) -> i32 {
        match self {
            NodeType::Pred => 0,
            NodeType::Not => 1,
            NodeType::And => 2,
            NodeType::Or => 3,
            NodeType::Eventually => 4,
            NodeType::Always => 5,
            NodeType::Until => 6,
            NodeType::True => 7,
            NodeType::False => 8,
        }
    }
}

/// Kind of atomic predicate (TeLoGraF's `ap_type`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ApType {
    /// Reach a region (Panda goal cube, AntMaze disc, key, door).
    Reach,
    /// Be inside an obstacle's margin (always used negated).
    Obstacle,
}

impl ApType {
    /// Categorical code used as the `ap_type` feature.
    pub fn code(self) -> i32 {
        match self {
            ApType::Reach => 0,
            ApType::Obstacle => 1,
        }
    }
}

/// What one predicate refers to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ApInfo {
    /// Predicate kind.
    pub ap_type: ApType,
    /// The object it refers to, if any.
    pub object: Option<SceneObject>,
}

/// Predicate name -> what it refers to.
pub type ApTable = BTreeMap<String, ApInfo>;

/// One node of a [`TaskGraph`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraphNode {
    /// Operator.
    pub kind: NodeType,
    /// `[a, b]` of F/G/U nodes.
    pub interval: Option<[u32; 2]>,
    /// Predicate name of predicate nodes.
    pub predicate: Option<String>,
    /// Predicate kind of predicate nodes.
    pub ap_type: Option<ApType>,
    /// Object referred to by predicate nodes.
    pub object: Option<SceneObject>,
    /// Whether the node is the first argument of an Until.
    pub left: bool,
    /// Parent node (`None` for the root).
    pub parent: Option<usize>,
}

/// The syntax graph of a task formula.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskGraph {
    /// Nodes in BFS order; node 0 is the root.
    pub nodes: Vec<GraphNode>,
}

impl TaskGraph {
    /// Builds the graph of `formula`; every predicate must be in `aps`.
    pub fn new(formula: &Formula, aps: &ApTable) -> Result<TaskGraph> {
        let mut nodes = Vec::with_capacity(formula.size());
        let mut queue: VecDeque<(&Formula, Option<usize>, bool)> = VecDeque::new();
        queue.push_back((formula, None, false));
        while let Some((f, parent, left)) = queue.pop_front() {
            let index = nodes.len();
            let (kind, interval) = match f {
                Formula::True => (NodeType::True, None),
                Formula::False => (NodeType::False, None),
                Formula::Pred { .. } => (NodeType::Pred, None),
                Formula::Not { .. } => (NodeType::Not, None),
                Formula::And { .. } => (NodeType::And, None),
                Formula::Or { .. } => (NodeType::Or, None),
                Formula::Eventually { interval, .. } => (NodeType::Eventually, Some(*interval)),
                Formula::Always { interval, .. } => (NodeType::Always, Some(*interval)),
                Formula::Until { interval, .. } => (NodeType::Until, Some(*interval)),
            };
            let (predicate, ap_type, object) = match f {
                Formula::Pred { name } => {
                    let info = aps.get(name).ok_or_else(|| StlError::UnknownPredicate {
                        name: name.clone(),
                        available: aps.keys().cloned().collect::<Vec<_>>().join(", "),
                    })?;
                    (Some(name.clone()), Some(info.ap_type), info.object.clone())
                }
                _ => (None, None, None),
            };
            nodes.push(GraphNode {
                kind,
                interval: interval.map(Into::into),
                predicate,
                ap_type,
                object,
                left,
                parent,
            });
            let is_until = matches!(f, Formula::Until { .. });
            for (i, child) in f.children().into_iter().enumerate() {
                queue.push_back((child, Some(index), is_until && i == 0));
            }
        }
        Ok(TaskGraph { nodes })
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph has no nodes (never for a built graph).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Edges `[child, parent]`, in child order.
    pub fn edges(&self) -> Vec<[usize; 2]> {
        self.nodes
            .iter()
            .enumerate()
            .filter_map(|(i, n)| n.parent.map(|p| [i, p]))
            .collect()
    }

    /// Coordinate-free features, one row per node (see the module docs).
    pub fn features(&self) -> Vec<[f32; 7]> {
        self.nodes
            .iter()
            .map(|n| {
                let [ts, te] = interval_features(n);
                [
                    n.kind.code() as f32,
                    ts,
                    te,
                    n.ap_type.map_or(-1, ApType::code) as f32,
                    n.object.as_ref().map_or(-1.0, |o| o.id as f32),
                    n.object.as_ref().map_or(-1, |o| o.shape.code()) as f32,
                    if n.left { 1.0 } else { -1.0 },
                ]
            })
            .collect()
    }

    /// Oracle-state features `[type, ts, te, x, y, z, r, left]` (see the module docs).
    pub fn oracle_features(&self) -> Vec<[f32; 8]> {
        self.nodes
            .iter()
            .map(|n| {
                let [ts, te] = interval_features(n);
                let (c, r) = n
                    .object
                    .as_ref()
                    .map_or(([0.0; 3], 0.0), |o| (o.centre, o.size));
                [
                    n.kind.code() as f32,
                    ts,
                    te,
                    c[0] as f32,
                    c[1] as f32,
                    c[2] as f32,
                    r as f32,
                    if n.left { 1.0 } else { -1.0 },
                ]
            })
            .collect()
    }

    /// `(node, object id)` of every object-referenced predicate node, in node
    /// order (the grounding loss averages over these).
    pub fn object_nodes(&self) -> Vec<(usize, u32)> {
        self.nodes
            .iter()
            .enumerate()
            .filter_map(|(i, n)| n.object.as_ref().map(|o| (i, o.id)))
            .collect()
    }

    /// The graph-only identity swap: every node that refers to object `a` now
    /// names `b` and vice versa. Only the identities change; the geometry each
    /// node carries (and so the scene and the true task) stays as it was.
    pub fn swap_object_ids(&self, a: u32, b: u32) -> TaskGraph {
        self.relabel_object_ids(|id| {
            if id == a {
                b
            } else if id == b {
                a
            } else {
                id
            }
        })
    }

    /// Every object-referencing node's identity `k` becomes `map(k)` (a
    /// graph-only relabelling: geometry, and so the true task, unchanged).
    pub fn relabel_object_ids(&self, map: impl Fn(u32) -> u32) -> TaskGraph {
        let mut g = self.clone();
        for o in g.nodes.iter_mut().filter_map(|n| n.object.as_mut()) {
            o.id = map(o.id);
        }
        g
    }
}

fn interval_features(n: &GraphNode) -> [f32; 2] {
    n.interval
        .map_or([-1.0, -1.0], |[a, b]| [a as f32, b as f32])
}

/// Adds `k` semantically redundant branches: each is a copy of an existing F or
/// G child of an And/Or node, appended to that node's arguments (`min(x, y, x) =
/// min(x, y)`, likewise max), so every trajectory keeps its exact robustness
/// and satisfaction. Sites are drawn uniformly among the And/Or nodes' F/G
/// children of the original formula, with replacement, from `rng`.
pub fn add_redundant_branches<R: Rng + ?Sized>(
    formula: &Formula,
    k: usize,
    rng: &mut R,
) -> Result<Formula> {
    // Sites as paths of argument indices from the root to the And/Or node,
    // plus the index of the F/G child to copy.
    fn collect(f: &Formula, path: &mut Vec<usize>, out: &mut Vec<(Vec<usize>, usize)>) {
        if let Formula::And { args } | Formula::Or { args } = f {
            for (i, a) in args.iter().enumerate() {
                if matches!(a, Formula::Eventually { .. } | Formula::Always { .. }) {
                    out.push((path.clone(), i));
                }
            }
        }
        for (i, c) in f.children().into_iter().enumerate() {
            path.push(i);
            collect(c, path, out);
            path.pop();
        }
    }
    fn node_mut<'a>(f: &'a mut Formula, path: &[usize]) -> &'a mut Formula {
        let Some((&first, rest)) = path.split_first() else {
            return f;
        };
        let child: &mut Formula = match f {
            Formula::Not { arg }
            | Formula::Eventually { arg, .. }
            | Formula::Always { arg, .. } => arg,
            Formula::And { args } | Formula::Or { args } => &mut args[first],
            Formula::Until { left, right, .. } => {
                if first == 0 {
                    left
                } else {
                    right
                }
            }
            Formula::True | Formula::False | Formula::Pred { .. } => return f,
        };
        node_mut(child, rest)
    }
    let mut sites = Vec::new();
    collect(formula, &mut Vec::new(), &mut sites);
    if sites.is_empty() {
        return Err(StlError::NoRedundantBranchSite);
    }
    let mut out = formula.clone();
    for _ in 0..k {
        let (path, child) = &sites[rng.random_range(0..sites.len())];
        // Appending keeps earlier argument indices, so the paths stay valid.
        if let Formula::And { args } | Formula::Or { args } = node_mut(&mut out, path) {
            let copy = args[*child].clone();
            args.push(copy);
        }
    }
    Ok(out)
}
