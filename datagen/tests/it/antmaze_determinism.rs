//! The generator's output is byte-identical across thread counts.

use vtla_datagen::antmaze::{GenerateConfig, generate, write_jsonl};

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
    let (outcomes, mut summary) = pool.install(|| generate(&cfg, &|| {}));
    let mut bytes = Vec::new();
    write_jsonl(
        &mut bytes,
        outcomes.iter().filter_map(|o| o.record.as_ref()),
    )
    .unwrap();
    summary.seconds_per_record = 0.0;
    summary.median_record_seconds = 0.0;
    (bytes, serde_json::to_string(&summary).unwrap())
}

#[test]
fn one_and_two_threads_give_identical_records_and_summary() {
    let (a, sa) = run(1);
    let (b, sb) = run(2);
    assert!(!a.is_empty());
    assert_eq!(sa, sb);
    assert!(a == b, "records differ between 1 and 2 threads");
}
