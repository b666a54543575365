//! Generated records: shapes, object roles per family, and the calibrated
//! formulas satisfied by their rollouts, checked with an independent brute-force
//! evaluator of the paper's exact semantics.

use vtla::scene::ObjectRole;
use vtla::stl::Formula;
use vtla_datagen::antmaze::calibrate::LAST_STEP;
use vtla_datagen::antmaze::{GenerateConfig, Maze, generate_record};

/// Direct recursive evaluation of rho(phi, t) with windows clipped to the trace.
fn rho(f: &Formula, sig: &dyn Fn(&str, usize) -> f64, t: usize, n: usize) -> f64 {
    let win = |a: u32, b: u32| {
        let lo = t + a as usize;
        let hi = (t + b as usize).min(n - 1);
        (lo, hi)
    };
    match f {
        Formula::True => f64::INFINITY,
        Formula::False => f64::NEG_INFINITY,
        Formula::Pred { name } => sig(name, t),
        Formula::Not { arg } => -rho(arg, sig, t, n),
        Formula::And { args } => args
            .iter()
            .map(|a| rho(a, sig, t, n))
            .fold(f64::INFINITY, f64::min),
        Formula::Or { args } => args
            .iter()
            .map(|a| rho(a, sig, t, n))
            .fold(f64::NEG_INFINITY, f64::max),
        Formula::Eventually { interval, arg } => {
            let (lo, hi) = win(interval.a(), interval.b());
            (lo..=hi)
                .filter(|&k| k < n)
                .map(|k| rho(arg, sig, k, n))
                .fold(f64::NEG_INFINITY, f64::max)
        }
        Formula::Always { interval, arg } => {
            let (lo, hi) = win(interval.a(), interval.b());
            (lo..=hi)
                .filter(|&k| k < n)
                .map(|k| rho(arg, sig, k, n))
                .fold(f64::INFINITY, f64::min)
        }
        Formula::Until {
            interval,
            left,
            right,
        } => {
            let (lo, hi) = win(interval.a(), interval.b());
            let mut best = f64::NEG_INFINITY;
            for k in (lo..=hi).filter(|&k| k < n) {
                let l = (t..=k)
                    .map(|j| rho(left, sig, j, n))
                    .fold(f64::INFINITY, f64::min);
                best = best.max(rho(right, sig, k, n).min(l));
            }
            best
        }
    }
}

#[test]
fn records_are_verified_and_well_formed() {
    let maze = Maze::large();
    let cfg = GenerateConfig {
        seed: 3,
        records: 8,
        ..GenerateConfig::default()
    };
    let mut solved = 0;
    for i in 0..cfg.records {
        let out = generate_record(&maze, &cfg, i);
        let Some(rec) = out.record else { continue };
        solved += 1;
        assert_eq!(rec.family_code, (i % 4) as u8);
        let f: Formula = rec.formula.parse().unwrap();
        assert_eq!(f.to_string(), rec.formula);
        let labels: Vec<String> = rec.objects.iter().map(|o| o.label()).collect();
        for p in f.predicates() {
            assert!(labels.contains(&p), "predicate {p} is not an object");
        }
        assert!(f.horizon() <= 2 * LAST_STEP as u64 + 1);
        let roles: Vec<ObjectRole> = rec.objects.iter().map(|o| o.role).collect();
        match rec.family_code {
            3 => {
                let keys = roles.iter().filter(|r| **r == ObjectRole::Key).count();
                let doors = roles.iter().filter(|r| **r == ObjectRole::Door).count();
                assert!(keys >= 1 && keys == doors && keys <= 5);
                assert_eq!(
                    roles.iter().filter(|r| **r == ObjectRole::Target).count(),
                    1
                );
            }
            _ => assert!(roles.iter().all(|r| *r == ObjectRole::Target)),
        }
        let mut ids: Vec<u32> = rec.objects.iter().map(|o| o.id).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), rec.objects.len());
        for d in &rec.demos {
            assert_eq!(d.observations.len(), 513);
            assert_eq!(d.actions.len(), 512);
            assert_eq!(d.xy.len(), 512);
            assert!(d.actions.iter().flatten().all(|a| a.abs() <= 1.0));
            for (t, p) in d.xy.iter().enumerate() {
                assert_eq!(*p, [d.observations[t][0], d.observations[t][1]]);
            }
            assert!(d.final_distance < 0.35);
            let sig = |name: &str, t: usize| {
                let o = rec.objects.iter().find(|o| o.label() == name).unwrap();
                let dx = d.xy[t][0] - o.centre[0];
                let dy = d.xy[t][1] - o.centre[1];
                1.0 - dx * dx - dy * dy
            };
            let r = rho(&f, &sig, 0, d.xy.len());
            assert!(r > 0.0, "record {i}: {} has rho {r}", rec.formula);
            assert!(
                (r - d.robustness).abs() < 1e-9,
                "engine {} vs direct {r}",
                d.robustness
            );
        }
    }
    assert!(solved >= 6, "only {solved}/8 records solved");
}
