//! STL robustness benchmarks: `Monitor::robustness_batch` on 1024 traces x 64
//! steps of the 11-node formula with a nested Until that `tools/bench-stl`
//! compares with rtamt and stljax, in f64 and f32, plus the single-trace
//! `robustness_trace`.
//!
//! ```text
//! cargo bench --bench stl
//! ```
//! Traces are generated deterministically (sinusoids plus a SplitMix64 random
//! walk), so runs compare.

#![allow(clippy::expect_used, missing_docs)]

use std::collections::BTreeMap;
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use vtla::stl::{Formula, Monitor, Real, Trace};

/// Same formula as `tools/bench-stl` (11 nodes, nested Until).
const FORMULA: &str = "G[0,63] !obs & ((!inB U[0,20] inA) U[5,40] F[0,10] inC)";
const TRACES: usize = 1024;
const STEPS: usize = 64;

/// SplitMix64: a tiny deterministic generator, uniform in [0, 1).
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn traces<T: Real>(m: &Monitor<T>, seed: u64) -> Vec<Trace<T>> {
    let mut rng = SplitMix(seed);
    (0..TRACES)
        .map(|_| {
            let columns: BTreeMap<String, Vec<T>> = m
                .predicates()
                .iter()
                .map(|name| {
                    let (amp, period) = (rng.range(0.3, 1.0), rng.range(8.0, 60.0));
                    let (phase, offset) =
                        (rng.range(0.0, std::f64::consts::TAU), rng.range(-0.7, 0.3));
                    let mut walk = 0.0;
                    let signal = (0..STEPS)
                        .map(|t| {
                            walk += rng.range(-0.08, 0.08);
                            let x = amp * (std::f64::consts::TAU * t as f64 / period + phase).sin()
                                + offset
                                + walk;
                            T::of(x)
                        })
                        .collect();
                    (name.clone(), signal)
                })
                .collect();
            m.trace_from_columns(&columns).expect("generated trace")
        })
        .collect()
}

fn bench_batch<T: Real>(c: &mut Criterion, precision: &str) {
    let formula: Formula = FORMULA.parse().expect("benchmark formula");
    let m = Monitor::<T>::new(&formula);
    let trs = traces(&m, 20_261_213);
    let mut group = c.benchmark_group("stl");
    group.throughput(Throughput::Elements(TRACES as u64));
    group.bench_function(
        format!("robustness_batch/{precision}/1024x64/nested_until_11"),
        |b| b.iter(|| black_box(m.robustness_batch(black_box(&trs)))),
    );
    group.finish();
}

fn bench_single(c: &mut Criterion) {
    let formula: Formula = FORMULA.parse().expect("benchmark formula");
    let m = Monitor::<f64>::new(&formula);
    let trs = traces(&m, 7);
    c.bench_function("stl/robustness_trace/f64/64/nested_until_11", |b| {
        b.iter(|| black_box(m.robustness_trace(black_box(&trs[0]))))
    });
}

fn benches(c: &mut Criterion) {
    bench_batch::<f64>(c, "f64");
    bench_batch::<f32>(c, "f32");
    bench_single(c);
}

criterion_group!(stl, benches);
criterion_main!(stl);
