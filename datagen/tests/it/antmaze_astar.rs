//! A* on hand-made maps: exact paths, move-order and banned-first-move modes,
//! blocked cells, unreachable goals, and noisy modes against BFS distances.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vtla_datagen::antmaze::Maze;
use vtla_datagen::antmaze::astar::{Move, SearchMode, plan};

fn rng() -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(5)
}

/// A 3 x 3 free square around a pillar: two shortest routes from the top-left to
/// the bottom-right corner, 4 moves each.
const RING: &str = "11111\n10001\n10101\n10001\n11111\n";

#[test]
fn corridor_path_is_the_straight_line() {
    let m = Maze::parse("11111\n10001\n11111\n").unwrap();
    let p = plan(&m, (1, 1), (1, 3), &[], &SearchMode::default(), &mut rng()).unwrap();
    assert_eq!(p, vec![(1, 1), (1, 2), (1, 3)]);
    let same = plan(&m, (1, 2), (1, 2), &[], &SearchMode::default(), &mut rng()).unwrap();
    assert_eq!(same, vec![(1, 2)]);
}

#[test]
fn move_order_chooses_between_equal_routes() {
    let m = Maze::parse(RING).unwrap();
    let right_first = SearchMode {
        order: [Move::Right, Move::Down, Move::Up, Move::Left],
        ..SearchMode::default()
    };
    let down_first = SearchMode {
        order: [Move::Down, Move::Right, Move::Up, Move::Left],
        ..SearchMode::default()
    };
    let a = plan(&m, (1, 1), (3, 3), &[], &right_first, &mut rng()).unwrap();
    let b = plan(&m, (1, 1), (3, 3), &[], &down_first, &mut rng()).unwrap();
    assert_eq!(a, vec![(1, 1), (1, 2), (1, 3), (2, 3), (3, 3)]);
    assert_eq!(b, vec![(1, 1), (2, 1), (3, 1), (3, 2), (3, 3)]);
}

#[test]
fn banned_first_move_forces_the_other_route() {
    let m = Maze::parse(RING).unwrap();
    let mode = SearchMode {
        banned_first: Some(Move::Right),
        order: [Move::Right, Move::Down, Move::Up, Move::Left],
        ..SearchMode::default()
    };
    let p = plan(&m, (1, 1), (3, 3), &[], &mode, &mut rng()).unwrap();
    assert_eq!(p[1], (2, 1));
    assert_eq!(p.len(), 5);
    // in a dead-end corridor the only first move is banned: fall back to it
    let c = Maze::parse("11111\n10001\n11111\n").unwrap();
    let mode = SearchMode {
        banned_first: Some(Move::Right),
        ..SearchMode::default()
    };
    assert_eq!(
        plan(&c, (1, 1), (1, 3), &[], &mode, &mut rng())
            .unwrap()
            .len(),
        3
    );
}

#[test]
fn blocked_and_unreachable_goals_give_none() {
    let c = Maze::parse("11111\n10001\n11111\n").unwrap();
    assert_eq!(
        plan(
            &c,
            (1, 1),
            (1, 3),
            &[(1, 2)],
            &SearchMode::default(),
            &mut rng()
        ),
        None
    );
    let split = Maze::parse("11111\n10101\n11111\n").unwrap();
    assert_eq!(
        plan(
            &split,
            (1, 1),
            (1, 3),
            &[],
            &SearchMode::default(),
            &mut rng()
        ),
        None
    );
    // wall or out-of-map ends
    assert_eq!(
        plan(
            &split,
            (1, 1),
            (1, 2),
            &[],
            &SearchMode::default(),
            &mut rng()
        ),
        None
    );
    assert_eq!(
        plan(
            &split,
            (1, 1),
            (7, 7),
            &[],
            &SearchMode::default(),
            &mut rng()
        ),
        None
    );
    // a blocked cell with a detour: ring minus the top route
    let m = Maze::parse(RING).unwrap();
    let p = plan(
        &m,
        (1, 1),
        (3, 3),
        &[(1, 2)],
        &SearchMode::default(),
        &mut rng(),
    )
    .unwrap();
    assert!(!p.contains(&(1, 2)));
    assert_eq!(p.len(), 5);
}

#[test]
fn paths_on_the_large_maze_are_valid_and_shortest_without_noise() {
    let m = Maze::large();
    let free = m.free_cells();
    let mut r = ChaCha8Rng::seed_from_u64(11);
    for (i, &s) in free.iter().enumerate().step_by(7) {
        let g = free[(i * 31 + 5) % free.len()];
        let bfs = m.distances(s)[g.0 * m.cols() + g.1].unwrap();
        for k in 0..6 {
            let mut mode = SearchMode::sample(&mut r);
            if k == 0 {
                mode.heuristic_noise = 0.0;
            }
            let p = plan(&m, s, g, &[], &mode, &mut r).unwrap();
            assert_eq!((p[0], *p.last().unwrap()), (s, g));
            for w in p.windows(2) {
                assert!(
                    Move::between(w[0], w[1]).is_some(),
                    "not 4-connected: {w:?}"
                );
                assert!(m.is_free(w[1]));
            }
            let moves = p.len() as u32 - 1;
            if mode.heuristic_noise == 0.0 && mode.banned_first.is_none() {
                assert_eq!(moves, bfs, "{s:?} -> {g:?}");
            } else {
                assert!(moves >= bfs);
            }
        }
    }
}

#[test]
fn sampled_modes_find_both_sides_of_a_loop() {
    // The large maze has 46 free cells and 48 edges: 3 independent loops. The
    // cells (1,1)..(1,4), (2,1), (2,4), (3,1)..(3,4) form one; (1,1) -> (3,4)
    // has two shortest routes, one along each side.
    let m = Maze::large();
    let mut r = ChaCha8Rng::seed_from_u64(2);
    let mut distinct = std::collections::BTreeSet::new();
    for _ in 0..20 {
        let mode = SearchMode::sample(&mut r);
        distinct.insert(plan(&m, (1, 1), (3, 4), &[], &mode, &mut r).unwrap());
    }
    assert!(distinct.contains(&vec![(1, 1), (1, 2), (1, 3), (1, 4), (2, 4), (3, 4)]));
    assert!(distinct.contains(&vec![(1, 1), (2, 1), (3, 1), (3, 2), (3, 3), (3, 4)]));
}
