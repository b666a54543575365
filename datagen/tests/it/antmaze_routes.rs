//! AntMaze plans at the reference's scale: route limits per family, the
//! Panda family-1 and/or patterns up to depth 2, the key-door random walk,
//! and the +-1 m start noise. The limits are docs/reference.md section 4's numbers
//! (grid cells on the path, start included), written here independently of
//! the generator's constants.

use std::collections::BTreeSet;

use vtla_datagen::antmaze::generate::start_position;
use vtla_datagen::antmaze::tasks::Node;
use vtla_datagen::antmaze::{Cell, Family, Maze, Structure, TaskPlan};
use vtla_datagen::seed::record_rng;

fn plans(family: Family, n: u64) -> Vec<TaskPlan> {
    let maze = Maze::large();
    (0..n)
        .map(|i| TaskPlan::sample(&maze, family, &mut record_rng(5, i)).expect("a plan"))
        .collect()
}

/// Every consecutive pair of route cells is a free 4-neighbour pair.
fn assert_connected(maze: &Maze, route: &[Cell]) {
    for w in route.windows(2) {
        assert!(maze.is_free(w[0]) && maze.is_free(w[1]));
        assert_eq!(
            w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1),
            1,
            "{route:?}"
        );
    }
}

/// Route cells per family at most (reference: family 0 fewer than 13,
/// family 1 at most 15, family 2 at most 12); the routes also reach near
/// the limit, so the distribution extends to the reference's scale.
#[test]
fn route_lengths_per_family_match_the_reference() {
    let maze = Maze::large();
    for (family, max_cells) in [
        (Family::Reach, 12),
        (Family::AndOr, 15),
        (Family::Sequential, 12),
    ] {
        let ps = plans(family, 300);
        let longest = ps.iter().map(|p| p.route.len()).max().unwrap();
        for p in &ps {
            assert!(
                p.route.len() <= max_cells,
                "{family:?}: {} cells",
                p.route.len()
            );
            assert_eq!(p.route[0], p.start);
            assert_connected(&maze, &p.route);
            // the visits come in order along the route
            let mut at = 0;
            for v in &p.visits {
                at += p.route[at..].iter().position(|c| c == v).expect("visited");
            }
        }
        assert!(
            longest >= max_cells - 1,
            "{family:?}: longest route {longest} cells of {max_cells}"
        );
        let mean = ps.iter().map(|p| p.route.len() - 1).sum::<usize>() as f64 / ps.len() as f64;
        assert!(mean > 5.0, "{family:?}: mean {mean} moves");
    }
}

/// Family 3: the goal is the end of a 4..10-step random walk: its shortest
/// distance from the start is at most 10 moves and has the walk's parity
/// (the grid is bipartite), so never 0 (a walk back to the start is
/// redrawn); keys come before their doors on the route, off-route doors are
/// never on it.
#[test]
fn key_door_goal_is_a_random_walk_end_and_doors_follow_keys() {
    let maze = Maze::large();
    let mut dists = BTreeSet::new();
    for p in plans(Family::KeyDoor, 300) {
        let d = maze.distances(p.start);
        let g = p.goal();
        let k = d[g.0 * maze.cols() + g.1].unwrap();
        assert!((1..=10).contains(&k), "goal {k} moves away");
        dists.insert(k);
        assert_connected(&maze, &p.route);
        let Structure::KeyDoor { pairs, goal } = &p.structure else {
            panic!()
        };
        assert_eq!(p.object_cells[*goal], g);
        let first = |c: Cell| p.route.iter().position(|&r| r == c);
        let on_route = pairs
            .iter()
            .filter(|&&(_, door)| first(p.object_cells[door]).is_some())
            .count();
        assert!((1..=2).contains(&on_route), "{on_route} doors on the route");
        for &(key, door) in pairs {
            let (kc, dc) = (p.object_cells[key], p.object_cells[door]);
            let k_at = first(kc).expect("every key is on the route");
            if let Some(d_at) = first(dc) {
                assert!(d_at > k_at, "door before its key: {:?}", p.route);
            }
        }
    }
    // walks of 4..10 steps reach every distance 1..=10
    assert!(dists.len() >= 9, "{dists:?}");
}

/// The child patterns allowed at `depth` under an operator of type `is_and`
/// (docs/reference.md section 3, family 1): `r` a leaf, `_` a child of the opposite type.
fn allowed(depth: usize, is_and: bool) -> &'static [&'static str] {
    match (depth, is_and) {
        (0, _) => &["r,r", "r,r,r", "_,r", "_,_"],
        (1, true) => &["r,r"],
        (1, false) => &["r,r", "_,r", "_,_"],
        _ => &["r,r"],
    }
}

fn check_tree(node: &Node, depth: usize, max_depth: &mut usize) {
    let (children, is_and) = match node {
        Node::And(c) => (c, true),
        Node::Or(c) => (c, false),
        Node::Leaf { .. } => panic!("a leaf as an operator"),
    };
    *max_depth = (*max_depth).max(depth);
    let pattern: Vec<&str> = children
        .iter()
        .map(|c| match c {
            Node::Leaf { .. } => "r",
            Node::And(_) | Node::Or(_) => "_",
        })
        .collect();
    let pattern = pattern.join(",");
    assert!(
        allowed(depth, is_and).contains(&pattern.as_str()),
        "depth {depth} {} pattern {pattern}",
        if is_and { "and" } else { "or" }
    );
    for c in children {
        match (c, is_and) {
            (Node::And(_), true) | (Node::Or(_), false) => panic!("child of the same type"),
            (Node::Leaf { .. }, _) => {}
            _ => check_tree(c, depth + 1, max_depth),
        }
    }
}

/// Whether the leaves in `visited` satisfy the tree as a boolean formula.
fn holds(node: &Node, visited: &[usize]) -> bool {
    match node {
        Node::Leaf { object, .. } => visited.contains(object),
        Node::And(c) => c.iter().all(|n| holds(n, visited)),
        Node::Or(c) => c.iter().any(|n| holds(n, visited)),
    }
}

#[test]
fn and_or_trees_follow_the_panda_patterns_up_to_depth_2() {
    let mut depths = BTreeSet::new();
    let mut witness_counts = BTreeSet::new();
    for p in plans(Family::AndOr, 400) {
        let Structure::AndOr { root, witnesses } = &p.structure else {
            panic!()
        };
        let mut max_depth = 0;
        check_tree(root, 0, &mut max_depth);
        depths.insert(max_depth);
        assert_eq!(root.depth(), Some(max_depth));
        assert!(root.leaves() <= 8 && root.leaves() == p.objects.len());
        // the visited leaves satisfy the tree; their cells are the visits in order
        assert!(holds(root, witnesses));
        let cells: Vec<Cell> = witnesses.iter().map(|&w| p.object_cells[w]).collect();
        assert_eq!(cells, p.visits);
        witness_counts.insert(witnesses.len());
        // leaves on distinct cells; the others off the route
        let distinct: BTreeSet<Cell> = p.object_cells.iter().copied().collect();
        assert_eq!(distinct.len(), p.object_cells.len());
        for (i, c) in p.object_cells.iter().enumerate() {
            if !witnesses.contains(&i) {
                assert!(!p.route.contains(c), "unvisited leaf {i} on the route");
            }
        }
    }
    assert_eq!(depths, BTreeSet::from([0, 1, 2]), "tree depths seen");
    // an AND over two ORs over two ANDs visits four leaves
    assert_eq!(witness_counts.last(), Some(&4), "{witness_counts:?}");
}

#[test]
fn sequential_plans_have_two_to_four_goals() {
    let mut seen = BTreeSet::new();
    for p in plans(Family::Sequential, 200) {
        let Structure::Sequential { goals } = &p.structure else {
            panic!()
        };
        seen.insert(goals.len());
        assert_eq!(goals.len(), p.visits.len());
    }
    assert_eq!(seen, BTreeSet::from([2, 3, 4]));
}

/// Starts are the cell centre plus U(-1, 1) m in x and y: all within 1 m,
/// and the draws fill the square (some beyond 0.9 m on each side).
#[test]
fn start_noise_is_uniform_within_one_metre() {
    let maze = Maze::large();
    let cell = (3, 2);
    let [cx, cy] = maze.cell_centre(cell);
    let mut rng = record_rng(7, 0);
    let (mut lo, mut hi) = ([0.0f64; 2], [0.0f64; 2]);
    let n = 2000;
    let mut mean = [0.0; 2];
    for _ in 0..n {
        let [x, y] = start_position(&maze, cell, &mut rng);
        let d = [x - cx, y - cy];
        for k in 0..2 {
            assert!(d[k].abs() <= 1.0, "{d:?}");
            lo[k] = lo[k].min(d[k]);
            hi[k] = hi[k].max(d[k]);
            mean[k] += d[k] / n as f64;
        }
    }
    for k in 0..2 {
        assert!(lo[k] < -0.9 && hi[k] > 0.9, "{lo:?} {hi:?}");
        // the mean of U(-1, 1) has standard deviation 1 / sqrt(3 n) = 0.013
        assert!(mean[k].abs() < 0.05, "{mean:?}");
    }
}
