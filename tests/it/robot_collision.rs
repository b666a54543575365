//! Collision queries with hand-computed cases: a sphere beside link 4, the arm
//! through the table, a folded arm hitting itself, and a one-step jump through
//! a small obstacle that only the swept check catches.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use nalgebra::{Point3, Vector3};
use vtla::robot::{
    Chain, CollisionModel, CollisionOptions, HitKind, Obstacle, PANDA_Q0, Robot, SweepChecker,
    SweepOptions, panda_base,
};

fn panda() -> (Robot, Chain, CollisionModel) {
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let model = CollisionModel::new(&robot, &chain, &CollisionOptions::panda()).unwrap();
    (robot, chain, model)
}

/// The committed URDF as written, with its primitive collision elements
/// (capsules, cylinders, boxes), for the cases computed by hand.
fn panda_primitives() -> (Robot, Chain, CollisionModel) {
    let robot = Robot::from_urdf_str(
        vtla::robot::PANDA_URDF,
        std::path::Path::new("."),
        &vtla::robot::PackageMap::new(),
    )
    .unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let model = CollisionModel::new(&robot, &chain, &CollisionOptions::panda()).unwrap();
    (robot, chain, model)
}

/// The points of `link` in `assets/panda/collision_hulls.json` (link frame).
fn hull_points(link: &str) -> Vec<[f64; 3]> {
    let v: serde_json::Value = serde_json::from_str(vtla::robot::PANDA_COLLISION_HULLS).unwrap();
    serde_json::from_value(v["links"][link].clone()).unwrap()
}

// At q = 0 the arm stands straight up. Root-frame geometry by hand from the
// URDF's primitives: link4's frame is at (0.0825, 0, 0.649) with its z axis along -y
// (Rx(pi/2)), so its elbow capsule (radius 0.055, segment link4 z in [0, 0.056])
// covers root points within 0.055 of the segment (0.0825, [-0.056, 0], 0.649).
// A sphere of radius 0.05 centred at root (0.0825, -0.056 - 0.055 - 0.05 - g, 0.649)
// is therefore at distance g from link 4, along -y; every other link is farther.
const ELBOW: [f64; 3] = [0.0825, -0.056, 0.649];

fn sphere_beside_link4(gap: f64) -> Obstacle {
    let c = panda_base() * Point3::new(ELBOW[0], ELBOW[1] - 0.055 - 0.05 - gap, ELBOW[2]);
    Obstacle::sphere(c, 0.05)
}

#[test]
fn sphere_beside_link4_distance_touch_and_penetration() {
    let (robot, chain, model) = panda_primitives();
    let frames = chain.fk(&[0.0; 7]).unwrap();
    let link4 = robot.link_index("panda_link4").unwrap();
    for gap in [0.015, 0.0, -0.02] {
        let p = model.distance(&frames, &sphere_beside_link4(gap)).unwrap();
        assert_eq!(p.link, link4, "gap {gap}");
        assert!(
            (p.distance - gap).abs() < 1e-6,
            "gap {gap}: got {}",
            p.distance
        );
        assert!(
            (p.normal - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-6,
            "normal {}",
            p.normal
        );
    }
    // Witness on the link at the capsule's end cap (world = root + 0.6 z).
    let p = model
        .distance(&frames, &sphere_beside_link4(0.015))
        .unwrap();
    assert!(
        (p.point_on_link - Point3::new(0.0825, -0.111, 1.249)).norm() < 1e-6,
        "{}",
        p.point_on_link
    );
}

#[test]
fn distance_gradient_matches_finite_differences() {
    let (_, chain, model) = panda();
    let obstacle = Obstacle::sphere(Point3::new(0.45, 0.15, 1.05), 0.07);
    let q = [0.3, 0.2, -0.1, -1.8, 0.2, 1.7, 0.4];
    let frames = chain.fk(&q).unwrap();
    let p = model.distance(&frames, &obstacle).unwrap();
    let g = model.distance_gradient(&chain, &frames, &p);
    let h = 1e-6;
    for k in 0..7 {
        let (mut qp, mut qm) = (q, q);
        qp[k] += h;
        qm[k] -= h;
        let dp = model
            .distance(&chain.fk(&qp).unwrap(), &obstacle)
            .unwrap()
            .distance;
        let dm = model
            .distance(&chain.fk(&qm).unwrap(), &obstacle)
            .unwrap()
            .distance;
        let fd = (dp - dm) / (2.0 * h);
        assert!(
            (fd - g[k]).abs() < 1e-5,
            "dof {k}: fd {fd} analytic {}",
            g[k]
        );
    }
}

#[test]
fn arm_through_the_table() {
    let (robot, chain, model) = panda();
    let table = Obstacle::panda_table();
    // q0: the hand is high (flange at z 1.0465); the lowest non-exempt geometry
    // is the flat bottom of link1's hull, whose frame stands upright at world z
    // 0.6 + 0.333: its lowest point is its lowest mesh vertex, above the table
    // top at 0.62 by 0.933 + min z - 0.62 (0.121 for the primitives' capsule).
    let low = hull_points("panda_link1")
        .iter()
        .map(|v| v[2])
        .fold(f64::INFINITY, f64::min);
    let d0 = model
        .distance(&chain.fk(&PANDA_Q0).unwrap(), &table)
        .unwrap();
    assert_eq!(robot.links[d0.link].name, "panda_link1");
    assert!(
        (d0.distance - (0.933 + low - 0.62)).abs() < 1e-9,
        "{}",
        d0.distance
    );
    let (_, _, primitives) = panda_primitives();
    let d0 = primitives
        .distance(&chain.fk(&PANDA_Q0).unwrap(), &table)
        .unwrap();
    assert!((d0.distance - 0.121).abs() < 1e-6, "{}", d0.distance);
    // q2 = pi/2, q4 = -pi/2 (planar, by hand): shoulder (0, 0.333) in the
    // root x-z plane, upper arm horizontal to link3 at (0.316, 0.333), elbow at
    // (0.316, 0.2505), forearm rotated by q2 - q4 = pi so the wrist (link5/6
    // origin) is at (0.316 + 0.0825, 0.2505 - 0.384) = (0.3985, -0.1335):
    // world z 0.4665, below the slab (0.57..0.62), with x inside [0, 0.9].
    let q = [
        0.0,
        std::f64::consts::FRAC_PI_2,
        0.0,
        -std::f64::consts::FRAC_PI_2,
        0.0,
        0.0,
        0.0,
    ];
    let frames = chain.fk(&q).unwrap();
    let w = panda_base() * frames[robot.link_index("panda_link6").unwrap()];
    assert!((w.translation.vector - Vector3::new(0.3985, 0.0, 0.4665)).norm() < 1e-9);
    let p = model.distance(&frames, &table).unwrap();
    // The forearm passes right through the 5 cm slab: the smallest translation
    // that frees it is at least the slab thickness.
    assert!(p.distance < -0.05, "{p:?}");
    let name = &robot.links[p.link].name;
    assert!(
        [
            "panda_link4",
            "panda_link5",
            "panda_link6",
            "panda_link7",
            "panda_hand"
        ]
        .contains(&name.as_str()),
        "{name}"
    );
    // The base stands in the table and is exempt; without the exemption it touches.
    let strict = CollisionModel::new(
        &robot,
        &chain,
        &CollisionOptions {
            obstacle_exempt_links: vec![],
            ..CollisionOptions::panda()
        },
    )
    .unwrap();
    assert!(
        strict
            .distance(&chain.fk(&PANDA_Q0).unwrap(), &table)
            .unwrap()
            .distance
            < 0.0
    );
}

#[test]
fn folded_arm_hits_itself() {
    let (robot, chain, model) = panda();
    // Adjacent links are never pairs; at q0 the arm is clear of itself.
    let names: Vec<(String, String)> = model
        .self_pairs()
        .iter()
        .map(|&(a, b)| (robot.links[a].name.clone(), robot.links[b].name.clone()))
        .collect();
    assert!(
        !names
            .iter()
            .any(|(a, b)| a == "panda_link3" && b == "panda_link4")
    );
    assert!(
        !names
            .iter()
            .any(|(a, b)| a == "panda_link7" && b == "panda_hand")
    );
    let d0 = model.self_distance(&chain.fk(&PANDA_Q0).unwrap()).unwrap();
    assert!(d0.distance > 0.0, "{d0:?}");
    // Elbow folded to its limit (q4 = -3.0718), shoulder forward (q2 = 0.5)
    // and wrist at q6 = 1: the forearm hangs back down beside the upper arm and
    // the hand reaches the base column. Witness by hand: link1's capsule holds
    // every point within 0.055 m of the segment x = y = 0, z in
    // [0.333 - 0.137, 0.333] (root frame); the hand origin (inside the hand box,
    // whose z runs from -0.01 to 0.066) is at radial distance < 0.01 and z 0.23,
    // so hand and link1 overlap.
    let q = [0.0, 0.5, 0.0, -3.0718, 0.0, 1.0, 0.0];
    let frames = chain.fk(&q).unwrap();
    let (link1, hand) = (
        robot.link_index("panda_link1").unwrap(),
        robot.link_index("panda_hand").unwrap(),
    );
    let h = frames[hand].translation.vector;
    assert!(
        (h.x * h.x + h.y * h.y).sqrt() < 0.01 && (0.196..0.333).contains(&h.z),
        "{h}"
    );
    let worst = model.self_distance(&frames).unwrap();
    assert!(worst.distance < -0.05, "{worst:?}");
    let contacts = model.self_contacts(&frames, 0.0);
    assert!(
        contacts.iter().any(|c| c.links == (link1, hand)),
        "{contacts:?}"
    );
    // And the gradient of that pair's distance agrees with finite differences.
    let pair = contacts.iter().find(|c| c.links == (link1, hand)).unwrap();
    let g = model.self_distance_gradient(&chain, &frames, pair);
    let pair_d = |q: &[f64]| {
        model
            .self_contacts(&chain.fk(q).unwrap(), 1.0)
            .into_iter()
            .find(|c| c.links == (link1, hand))
            .unwrap()
            .distance
    };
    for k in 0..7 {
        let (mut qp, mut qm) = (q, q);
        qp[k] += 1e-6;
        qm[k] -= 1e-6;
        let fd = (pair_d(&qp) - pair_d(&qm)) / 2e-6;
        assert!((fd - g[k]).abs() < 1e-4, "dof {k}: {fd} vs {}", g[k]);
    }
}

#[test]
fn one_step_jump_through_small_obstacle_is_caught() {
    let (robot, chain, model) = panda();
    // Rotating joint 1 by 1 rad in one step swings the hand about the base z axis. A
    // ball of radius 2 cm on the arc of the hand origin, half way, lies inside
    // the hand at s = 0.5 while both end states are clear of it.
    let qa = PANDA_Q0;
    let mut qb = PANDA_Q0;
    qb[0] = 1.0;
    let mut qm = PANDA_Q0;
    qm[0] = 0.5;
    let hand_mid = panda_base() * chain.fk(&qm).unwrap()[robot.link_index("panda_hand").unwrap()];
    let ball = Obstacle::sphere(Point3::from(hand_mid.translation.vector), 0.02);
    for q in [&qa, &qb] {
        assert!(
            model
                .distance(&chain.fk(q).unwrap(), &ball)
                .unwrap()
                .distance
                > 0.05
        );
    }
    let checker = SweepChecker::new(&chain, &model, SweepOptions::default());
    let report = checker
        .check(&[qa, qb], std::slice::from_ref(&ball))
        .unwrap();
    let hit = report
        .first_hit
        .expect("the swept check must catch the jump");
    assert_eq!(hit.step, 0);
    assert!(hit.s > 0.1 && hit.s < 0.5, "{hit:?}");
    assert!(matches!(hit.kind, HitKind::Obstacle { obstacle: 0, .. }));
    // A 65-state trajectory at 0.05 s steps that stays clear is reported clear.
    let traj: Vec<[f64; 7]> = (0..65)
        .map(|t| {
            let mut q = PANDA_Q0;
            q[0] = -0.5 + 0.01 * t as f64; // 0.2 rad/s
            q
        })
        .collect();
    chain.check_trajectory(&traj, 0.05).unwrap();
    let far = Obstacle::sphere(Point3::new(-0.5, 0.5, 1.0), 0.05);
    let clear = checker
        .check(&traj, &[far, Obstacle::panda_table()])
        .unwrap();
    assert!(clear.first_hit.is_none(), "{clear:?}");
    assert!(clear.min_distance > 0.0);
}

#[test]
fn franka_ros_mesh_hulls_collide_like_the_primitives() {
    let Some(erd) =
        super::shared::example_robot_data(std::path::Path::new(env!("CARGO_MANIFEST_DIR")))
    else {
        return;
    };
    let urdf = erd.join("robots/panda_description/urdf/panda.urdf");
    let robot = Robot::from_urdf_file(
        urdf,
        &vtla::robot::PackageMap::new().with("example-robot-data", &erd),
    )
    .unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let model = CollisionModel::new(&robot, &chain, &CollisionOptions::panda()).unwrap();
    for l in [
        "panda_link1",
        "panda_link4",
        "panda_hand",
        "panda_leftfinger",
    ] {
        assert!(model.has_geometry(robot.link_index(l).unwrap()), "{l}");
    }
    let table = Obstacle::panda_table();
    // franka_ros' link1 hull reaches 0.192 below the joint-2 axis as ours does
    // (mesh z min -0.192 at link1 z 0.333): 0.121 above the table top.
    let d0 = model
        .distance(&chain.fk(&PANDA_Q0).unwrap(), &table)
        .unwrap();
    assert!((d0.distance - 0.121).abs() < 2e-3, "{d0:?}");
    assert!(
        model
            .self_distance(&chain.fk(&PANDA_Q0).unwrap())
            .unwrap()
            .distance
            > 0.0
    );
    let down = [
        0.0,
        std::f64::consts::FRAC_PI_2,
        0.0,
        -std::f64::consts::FRAC_PI_2,
        0.0,
        0.0,
        0.0,
    ];
    assert!(
        model
            .distance(&chain.fk(&down).unwrap(), &table)
            .unwrap()
            .distance
            < -0.05
    );
    let folded = [0.0, 0.5, 0.0, -3.0718, 0.0, 1.0, 0.0];
    assert!(
        model
            .self_distance(&chain.fk(&folded).unwrap())
            .unwrap()
            .distance
            < 0.0
    );
}

#[test]
fn pruned_queries_equal_the_exhaustive_minimum() {
    use rand::{Rng, SeedableRng};
    let (_, chain, model) = panda();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let ball = Obstacle::sphere(Point3::new(0.4, -0.2, 1.0), 0.08);
    for _ in 0..30 {
        let q: Vec<f64> = chain
            .limits()
            .iter()
            .map(|l| rng.random_range(l.lower..l.upper))
            .collect();
        let f = chain.fk(&q).unwrap();
        // distance() prunes with bounding spheres; link_distances() checks every part.
        let all = model
            .link_distances(&f, &ball)
            .into_iter()
            .flatten()
            .map(|p| p.distance)
            .fold(f64::INFINITY, f64::min);
        assert!((model.distance(&f, &ball).unwrap().distance - all).abs() < 1e-12);
        // self_distance() stops early; self_contacts(inf) visits every pair.
        let all = model
            .self_contacts(&f, f64::INFINITY)
            .into_iter()
            .map(|p| p.distance)
            .fold(f64::INFINITY, f64::min);
        assert!((model.self_distance(&f).unwrap().distance - all).abs() < 1e-12);
    }
}

/// For each link of franka_ros' Panda (example-robot-data) with collision
/// geometry (meshes; boxes for the fingers): the largest signed distance from
/// our model's geometry of that link (negative inside) over every mesh vertex
/// and box corner and over points spread over each face of their convex hull
/// (parry), with the worst point (link frame).
fn franka_hull_excess(erd: &std::path::Path) -> Vec<(String, usize, f64, [f64; 3])> {
    use parry3d_f64::math::Vector;
    use vtla::robot::Geometry;
    let urdf = erd.join("robots/panda_description/urdf/panda.urdf");
    let reference = Robot::from_urdf_file(
        urdf,
        &vtla::robot::PackageMap::new().with("example-robot-data", erd),
    )
    .unwrap();
    let (robot, _, model) = panda();
    // Same link frames: every joint of ours has franka_ros' origin and axis.
    for j in &robot.joints {
        let r = &reference.joints[reference.joint_index(&j.name).unwrap()];
        let d = (r.origin.translation.vector - j.origin.translation.vector).norm()
            + r.origin.rotation.angle_to(&j.origin.rotation)
            + (r.axis - j.axis).norm();
        assert!(d < 1e-6, "{}: {d}", j.name);
    }
    let mut out = Vec::new();
    for l in &reference.links {
        let mut points: Vec<Point3<f64>> = Vec::new();
        for c in &l.collisions {
            let corners = |h: &[f64; 3]| -> Vec<[f64; 3]> {
                (0..8)
                    .map(|i| {
                        let s = |b: usize| if i & b == 0 { -1.0 } else { 1.0 };
                        [s(1) * h[0], s(2) * h[1], s(4) * h[2]]
                    })
                    .collect()
            };
            let parts: Vec<Vec<[f64; 3]>> = match &c.geometry {
                Geometry::Mesh(m) => m.parts.iter().map(|p| p.vertices.clone()).collect(),
                Geometry::Box { half_extents } => vec![corners(half_extents)],
                g => panic!("{}: unexpected collision geometry {g:?}", l.name),
            };
            for part in &parts {
                let local: Vec<Point3<f64>> =
                    part.iter().map(|v| c.origin * Point3::from(*v)).collect();
                let hull_in: Vec<Vector> =
                    local.iter().map(|p| Vector::new(p.x, p.y, p.z)).collect();
                let (hv, hf) = parry3d_f64::transformation::convex_hull(&hull_in);
                let hp = |i: u32| {
                    let v = hv[i as usize];
                    Point3::new(v.x, v.y, v.z)
                };
                const N: usize = 6;
                for f in &hf {
                    let (a, b, c) = (hp(f[0]), hp(f[1]), hp(f[2]));
                    for i in 0..=N {
                        for j in 0..=(N - i) {
                            let (s, t) = (i as f64 / N as f64, j as f64 / N as f64);
                            points.push(a + (b - a) * s + (c - a) * t);
                        }
                    }
                }
                points.extend(local);
            }
        }
        if points.is_empty() {
            continue;
        }
        let ours = robot.link_index(&l.name).unwrap();
        let (worst, at) = points
            .iter()
            .map(|p| {
                (
                    model.link_point_distance(ours, p).unwrap_or(f64::INFINITY),
                    p,
                )
            })
            .fold((f64::NEG_INFINITY, Point3::origin()), |b, (d, p)| {
                if d > b.0 { (d, *p) } else { b }
            });
        out.push((l.name.clone(), points.len(), worst, [at.x, at.y, at.z]));
    }
    out
}

#[test]
fn collision_model_contains_the_franka_collision_mesh_hulls() {
    let Some(erd) =
        super::shared::example_robot_data(std::path::Path::new(env!("CARGO_MANIFEST_DIR")))
    else {
        return;
    };
    let excess = franka_hull_excess(&erd);
    // Every link of franka_ros' Panda with a collision mesh: link0..link7,
    // the hand and both fingers.
    assert_eq!(excess.len(), 11, "{excess:?}");
    // 1 um of slack: the meshes store f32 vertices, so round-off of ~1e-7 m
    // between our f64 hulls and the reference points is not geometry.
    let outside: Vec<_> = excess.iter().filter(|e| e.2 > 1e-6).collect();
    assert!(
        outside.is_empty(),
        "points of the franka collision hulls outside our collision model (link, points, \
         largest distance outside, where in the link frame): {outside:#?}"
    );
}
