//! Development probe: solve N Panda records (in parallel) and print the solve
//! rate per family and the median solve time.
//! `cargo run --release -p vtla-datagen --example panda_solve -- N [SEED]`
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use rayon::prelude::*;
use vtla_datagen::panda::{PandaSolver, PandaTask, SceneConfig, Skeleton, SolverConfig};
use vtla_datagen::seed::record_rng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    let solver = PandaSolver::new().unwrap();
    let skeleton = Skeleton::panda_q0().unwrap();
    let cfg = SolverConfig::default();
    let only: Option<u64> = std::env::var("RECORD").ok().and_then(|s| s.parse().ok());
    let results: Vec<(usize, bool, f64, String)> = (0..n)
        .into_par_iter()
        .filter(|i| only.is_none_or(|o| o == *i))
        .map(|i| {
            let mut rng = record_rng(seed, i);
            let task =
                PandaTask::sample(&mut rng, &SceneConfig::default(), &skeleton, None).unwrap();
            let t0 = Instant::now();
            let rep = solver.solve(&task, &cfg, &mut rng);
            let line = format!(
                "{i:3} demos {} iters {:4} {:?} {}",
                rep.demos.len(),
                rep.iterations,
                rep.rejections,
                task.text()
            );
            (
                task.family.code() as usize,
                !rep.demos.is_empty(),
                t0.elapsed().as_secs_f64(),
                line,
            )
        })
        .collect();
    let mut fam = [[0u32; 2]; 4];
    let mut times = Vec::new();
    for (f, ok, dt, line) in &results {
        fam[*f][0] += 1;
        fam[*f][1] += u32::from(*ok);
        times.push(*dt);
        if !ok && std::env::var_os("VERBOSE").is_some() {
            println!("{line}");
        }
    }
    times.sort_by(f64::total_cmp);
    let solved: u32 = fam.iter().map(|f| f[1]).sum();
    println!(
        "solved {solved}/{n}; per family [records, solved]: {fam:?}; median {:.2}s",
        times[times.len() / 2]
    );
}
