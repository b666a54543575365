//! Forward kinematics + Jacobian benchmarks of the Panda arm chain
//! (`vtla::robot::Chain`), compared with pinocchio by `tools/bench-fk`.
//!
//! ```text
//! cargo bench --bench fk                 # criterion
//! VTLA_FK_PLAIN=1 cargo bench --bench fk # plain timing lines (used by tools/bench-fk)
//! ```
//!
//! One "FK+Jacobian" = all 11 link frames of the 7-dof arm chain
//! ([`Chain::fk_into`], allocation-free) plus the 6x7 geometric Jacobian of
//! `panda_link8` ([`Chain::frame_jacobian`]): the work of pinocchio's
//! `forwardKinematics` + `updateFramePlacements` + `computeJointJacobians` +
//! `getFrameJacobian`. Configurations are a fixed deterministic sweep.
//! Also timed: [`Chain::fk_batch`] over 1024 configurations with rayon and on
//! one thread (its serial path), and one arm vs sphere distance query.

#![allow(clippy::expect_used, clippy::unwrap_used, missing_docs)]

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, Throughput};
use nalgebra::Point3;
use vtla::robot::{Chain, CollisionModel, CollisionOptions, Obstacle, Pose, Robot};

const BATCH: usize = 1024;

fn configs(chain: &Chain, n: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|i| {
            chain
                .limits()
                .iter()
                .enumerate()
                .map(|(k, l)| {
                    let t = ((i * 7 + k * 13) % 97) as f64 / 97.0;
                    l.lower + t * (l.upper - l.lower)
                })
                .collect()
        })
        .collect()
}

fn fk_jac(chain: &Chain, q: &[f64], frames: &mut [Pose], link8: usize) -> f64 {
    chain.fk_into(q, frames).unwrap();
    let j = chain.frame_jacobian(frames, link8);
    j[(0, 0)]
}

fn plain() {
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let link8 = chain.link_index("panda_link8").unwrap();
    let qs = configs(&chain, BATCH);
    let mut frames = vec![Pose::identity(); chain.num_links()];
    // Best of 5 rounds of `reps` calls (the machine may be shared).
    let time = |reps: usize, f: &mut dyn FnMut()| {
        f();
        (0..5)
            .map(|_| {
                let t = Instant::now();
                for _ in 0..reps {
                    f();
                }
                t.elapsed().as_secs_f64() / reps as f64
            })
            .fold(f64::INFINITY, f64::min)
    };
    let mut acc = 0.0;
    let fk = time(40, &mut || {
        for q in &qs {
            chain.fk_into(q, &mut frames).unwrap();
            acc += frames[link8].translation.x;
        }
    }) / BATCH as f64;
    let fkj = time(40, &mut || {
        for q in &qs {
            acc += fk_jac(&chain, q, &mut frames, link8);
        }
    }) / BATCH as f64;
    let batch_time = |acc: &mut f64| {
        time(10, &mut || {
            let r = chain.fk_batch(&qs).unwrap();
            *acc += r.get(0).unwrap()[link8].translation.x;
        }) / BATCH as f64
    };
    let batch = batch_time(&mut acc);
    // The same batch on one thread: the serial path of `fk_batch`.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let batch_serial = one.install(|| batch_time(&mut acc));
    // For comparison: one rayon task and one allocation per configuration
    // (what `fk_batch` did before it batched by chunks).
    let per_config = time(10, &mut || {
        use rayon::prelude::*;
        let r: Vec<Vec<Pose>> = qs.par_iter().map(|q| chain.fk(q).unwrap()).collect();
        acc += r[0][link8].translation.x;
    }) / BATCH as f64;
    black_box(acc);
    println!("vtla fk_ns {:.1}", fk * 1e9);
    println!("vtla fk_jacobian_ns {:.1}", fkj * 1e9);
    println!(
        "vtla fk_batch_rayon_ns_per_config {:.1} threads {}",
        batch * 1e9,
        rayon::current_num_threads()
    );
    println!(
        "vtla fk_batch_serial_ns_per_config {:.1} threads 1",
        batch_serial * 1e9
    );
    println!(
        "vtla fk_par_iter_per_config_ns_per_config {:.1} threads {}",
        per_config * 1e9,
        rayon::current_num_threads()
    );
}

fn criterion_benches(c: &mut Criterion) {
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let link8 = chain.link_index("panda_link8").unwrap();
    let qs = configs(&chain, BATCH);
    let mut frames = vec![Pose::identity(); chain.num_links()];
    let mut g = c.benchmark_group("fk");
    g.throughput(Throughput::Elements(BATCH as u64));
    g.bench_function("fk_1024", |b| {
        b.iter(|| {
            for q in &qs {
                chain.fk_into(black_box(q), &mut frames).unwrap();
            }
        })
    });
    g.bench_function("fk_jacobian_1024", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for q in &qs {
                acc += fk_jac(&chain, black_box(q), &mut frames, link8);
            }
            acc
        })
    });
    g.bench_function("fk_batch_rayon_1024", |b| {
        b.iter(|| chain.fk_batch(black_box(&qs)).unwrap())
    });
    g.finish();
    let model = CollisionModel::new(&robot, &chain, &CollisionOptions::panda()).unwrap();
    let ball = Obstacle::sphere(Point3::new(0.5, 0.1, 0.9), 0.07);
    let f = chain.fk(&qs[3]).unwrap();
    c.bench_function("collision/arm_vs_sphere", |b| {
        b.iter(|| model.distance(black_box(&f), &ball).unwrap())
    });
    c.bench_function("collision/self", |b| {
        b.iter(|| model.self_distance(black_box(&f)))
    });
}

fn main() {
    if std::env::var_os("VTLA_FK_PLAIN").is_some() {
        plain();
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    criterion_benches(&mut c);
    c.final_summary();
}
