//! The generator's output is byte-identical across thread counts.

use rayon::prelude::*;
use vtla_datagen::antmaze::{GenerateConfig, Maze, generate_record, summarize};

#[allow(clippy::unwrap_used)]
fn run(threads: usize) -> (Vec<u8>, String) {
    let cfg = GenerateConfig {
        seed: 9,
        records: 4,
        ..GenerateConfig::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let maze = Maze::large();
    let outcomes: Vec<_> = pool.install(|| {
        (0..cfg.records)
            .into_par_iter()
            .map(|i| generate_record(&maze, &cfg, i))
            .collect()
    });
    let records: Vec<_> = outcomes.iter().filter_map(|o| o.record.as_ref()).collect();
    let bytes = serde_json::to_vec(&records).unwrap();
    let mut summary = summarize(&outcomes, 0.0);
    summary.seconds_per_record = 0.0;
    summary.median_record_seconds = 0.0;
    (bytes, serde_json::to_string(&summary).unwrap())
}

#[test]
fn one_and_two_threads_give_identical_records_and_summary() {
    let (a, sa) = run(1);
    let (b, sb) = run(2);
    assert!(a.len() > 2, "no record solved");
    assert_eq!(sa, sb);
    assert!(a == b, "records differ between 1 and 2 threads");
}
