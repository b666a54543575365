//! [`DemoScene`]: a small deterministic scene generator for the renderer's
//! tests and benches.
//!
//! It stands in for the real samplers (`vtla_datagen::panda::PandaTask::sample`,
//! `vtla_datagen::antmaze::TaskPlan::sample`, which `datagen render` uses) so that
//! render tests and benches do not change when the samplers do. It follows
//! docs/reference.md section 3 placement roughly (cube half-sizes U(0.03, 0.05)
//! resting on the table in the target region, 0..6 spheres of radius
//! U(0.05, 0.10) with the reference count weights, half on the table and half
//! floating, pairwise-gap rejection) but skips the arm-skeleton clearance
//! test. AntMaze: 2..5 region discs (radius 1 m) at distinct free cell
//! centres. Ids are `0..n`, targets first.
//!
//! Each record's RNG is `ChaCha8Rng::seed_from_u64(mix(seed, record))`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vtla::robot::PANDA_TABLE_Z;
use vtla::scene::{ObjectRole, SceneObject, Shape};

use crate::antmaze::Maze;

/// Mixes a dataset seed and a record index into one RNG seed (splitmix64 of
/// `seed ^ splitmix64(record)`).
pub fn mix(seed: u64, record: u64) -> u64 {
    splitmix64(seed ^ splitmix64(record.wrapping_add(0x9E37_79B9_7F4A_7C15)))
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Objects of one placeholder record.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoScene {
    /// The objects, ids `0..n`.
    pub objects: Vec<SceneObject>,
}

/// Obstacle count weights for 0..=6 spheres (docs/reference.md section 3).
const OBSTACLE_WEIGHTS: [f64; 7] = [0.2, 0.15, 0.15, 0.15, 0.15, 0.1, 0.1];

impl DemoScene {
    /// A Panda record: 1..=3 target cubes and 0..=6 obstacle spheres.
    pub fn panda(seed: u64, record: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(mix(seed, record));
        let n_targets = rng.random_range(1..=3usize);
        let mut u: f64 = rng.random();
        let mut n_obstacles = OBSTACLE_WEIGHTS.len() - 1;
        for (k, w) in OBSTACLE_WEIGHTS.iter().enumerate() {
            if u < *w {
                n_obstacles = k;
                break;
            }
            u -= w;
        }
        let mut objects: Vec<SceneObject> = Vec::new();
        let mut tries = 0;
        while objects.len() < n_targets + n_obstacles && tries < 10_000 {
            tries += 1;
            let id = objects.len() as u32;
            let candidate = if objects.len() < n_targets {
                let a = rng.random_range(0.03..0.05);
                let x = rng.random_range(0.25 + a..0.65 - a);
                let y = rng.random_range(-0.5 + a..0.5 - a);
                SceneObject {
                    id,
                    role: ObjectRole::Target,
                    shape: Shape::Cube,
                    centre: [x, y, PANDA_TABLE_Z + a],
                    size: a,
                }
            } else {
                let r = rng.random_range(0.05..0.10);
                let x = rng.random_range(0.25 + r..0.65 - r);
                let y = rng.random_range(-0.5 + r..0.5 - r);
                let on_table = (objects.len() - n_targets).is_multiple_of(2);
                let z = if on_table {
                    PANDA_TABLE_Z + r
                } else {
                    rng.random_range(PANDA_TABLE_Z + r..PANDA_TABLE_Z + 0.5 + r)
                };
                SceneObject {
                    id,
                    role: ObjectRole::Obstacle,
                    shape: Shape::Sphere,
                    centre: [x, y, z],
                    size: r,
                }
            };
            let clear = objects.iter().all(|o| {
                let d = dist(o.centre, candidate.centre);
                d - 3f64.sqrt() * (o.size + candidate.size) >= 0.01
            });
            if clear {
                objects.push(candidate);
            }
        }
        Self { objects }
    }

    /// An AntMaze record on `grid`: 2..=5 discs of radius 1 m at distinct free
    /// cells (roles: targets, or a key-door pair and a target when >= 3).
    pub fn antmaze(grid: &Maze, seed: u64, record: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(mix(seed, record));
        let mut free: Vec<(usize, usize)> = (0..grid.rows())
            .flat_map(|r| (0..grid.cols()).map(move |c| (r, c)))
            .filter(|&(r, c)| !grid.is_wall(r, c))
            .collect();
        let n = rng.random_range(2..=5usize).min(free.len());
        let key_door = n >= 3 && rng.random_bool(0.5);
        let mut objects = Vec::with_capacity(n);
        for id in 0..n {
            let k = rng.random_range(0..free.len());
            let (row, col) = free.swap_remove(k);
            let x = 4.0 * (col as f64 + 0.5) - 24.0;
            let y = 18.0 - 4.0 * (row as f64 + 0.5);
            let role = match (key_door, id) {
                (true, 0) => ObjectRole::Key,
                (true, 1) => ObjectRole::Door,
                _ => ObjectRole::Target,
            };
            objects.push(SceneObject {
                id: id as u32,
                role,
                shape: Shape::Disc,
                centre: [x, y, 0.0],
                size: 1.0,
            });
        }
        Self { objects }
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demo_scenes_are_deterministic_and_follow_the_placement_rules() {
        for record in 0..20 {
            let a = DemoScene::panda(7, record);
            assert_eq!(a, DemoScene::panda(7, record));
            for o in &a.objects {
                match o.shape {
                    Shape::Cube => {
                        assert!((0.03..0.05).contains(&o.size));
                        assert!((o.centre[2] - 0.62 - o.size).abs() < 1e-12);
                    }
                    Shape::Sphere => assert!((0.05..0.10).contains(&o.size)),
                    Shape::Disc => unreachable!(),
                }
            }
            for (i, p) in a.objects.iter().enumerate() {
                assert_eq!(p.id as usize, i);
                for q in &a.objects[i + 1..] {
                    assert!(dist(p.centre, q.centre) - 3f64.sqrt() * (p.size + q.size) >= 0.01);
                }
            }
        }
        let grid = Maze::large();
        let s = DemoScene::antmaze(&grid, 1, 2);
        assert!(s.objects.len() >= 2);
        assert_ne!(DemoScene::panda(1, 0), DemoScene::panda(1, 1));
    }
}
