//! Task-level statistics of the protocol (docs/reference.md section 6): the
//! percentile bootstrap of a mean over tasks and the two-sided sign-flip
//! (randomisation) test of a paired mean, both with fixed-seed ChaCha draws so
//! a report is reproducible.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Resamples of the paper's bootstrap and sign-flip tests.
pub const RESAMPLES: usize = 20_000;

/// Seed of every bootstrap and sign-flip stream (fixed: the same inputs give
/// the same interval).
pub const STATS_SEED: u64 = 0x5eed_b007;

/// A mean with its 95% percentile-bootstrap interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Sample mean.
    pub mean: f64,
    /// 2.5% percentile of the bootstrap means.
    pub lo: f64,
    /// 97.5% percentile of the bootstrap means.
    pub hi: f64,
}

/// Mean of `xs` (NaN when empty).
pub fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Sample standard deviation (n - 1); 0 for fewer than two values.
pub fn sample_std(xs: &[f64]) -> f64 {
    if xs.len() < 2 {
        return 0.0;
    }
    let m = mean(xs);
    (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (xs.len() - 1) as f64).sqrt()
}

/// Linear-interpolated percentile `p` in [0, 1] of sorted `xs`.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    let pos = p * (sorted.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos - pos.floor());
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] * (1.0 - f) + sorted[j] * f
}

/// The mean of `xs` and its 95% interval from `resamples` bootstrap
/// resamples of the tasks (with replacement). `None` for no value.
pub fn bootstrap(xs: &[f64], resamples: usize) -> Option<Interval> {
    if xs.is_empty() {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(STATS_SEED);
    let n = xs.len();
    let mut means: Vec<f64> = (0..resamples.max(1))
        .map(|_| (0..n).map(|_| xs[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    Some(Interval {
        mean: mean(xs),
        lo: percentile(&means, 0.025),
        hi: percentile(&means, 0.975),
    })
}

/// Two-sided sign-flip p-value of the paired differences `d` against a zero
/// mean: the share of `flips` random sign assignments whose |mean| reaches
/// the observed |mean|, with the observed assignment counted
/// (`(1 + hits) / (1 + flips)`, never 0). `None` for no value.
pub fn sign_flip_p(d: &[f64], flips: usize) -> Option<f64> {
    if d.is_empty() {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(STATS_SEED ^ 1);
    let observed = mean(d).abs();
    // A relative tolerance keeps ties (e.g. equal |d|) counted as reaching.
    let tol = 1e-12 * observed.max(1e-300);
    let hits = (0..flips)
        .filter(|_| {
            let s: f64 = d
                .iter()
                .map(|&x| if rng.random::<bool>() { x } else { -x })
                .sum();
            (s / d.len() as f64).abs() >= observed - tol
        })
        .count();
    Some((1 + hits) as f64 / (1 + flips) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_std_closed_form() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, sum of squares 32, n - 1 = 7.
        let xs = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&xs), 5.0);
        assert!((sample_std(&xs) - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!(sample_std(&[3.0]), 0.0);
    }

    #[test]
    fn bootstrap_of_a_bernoulli_sample_matches_the_normal_interval() {
        // 400 tasks, half successes: the bootstrap distribution of the mean is
        // Binomial(400, 0.5) / 400, whose 2.5/97.5% points are
        // 0.5 -+ 1.96 * sqrt(0.25 / 400) = 0.5 -+ 0.049 (to the normal
        // approximation, accurate to ~1/400 here).
        let xs: Vec<f64> = (0..400).map(|i| (i % 2) as f64).collect();
        let iv = bootstrap(&xs, RESAMPLES).expect("non-empty");
        assert_eq!(iv.mean, 0.5);
        let half = 1.959964 * (0.25f64 / 400.0).sqrt();
        assert!((iv.lo - (0.5 - half)).abs() < 0.004, "{iv:?}");
        assert!((iv.hi - (0.5 + half)).abs() < 0.004, "{iv:?}");
        // A constant sample has a degenerate interval.
        let c = bootstrap(&[0.25; 10], 100).expect("non-empty");
        assert_eq!((c.lo, c.hi), (0.25, 0.25));
        assert!(bootstrap(&[], 10).is_none());
    }

    #[test]
    fn sign_flip_p_value_of_known_cases() {
        // Ten equal positive differences: only the two all-equal sign vectors
        // (of 2^10) reach |mean| = 1, so p = 2 / 1024 exactly; 20,000 flips
        // estimate it within a few thousandths.
        let p = sign_flip_p(&[1.0; 10], RESAMPLES).expect("non-empty");
        assert!((p - 2.0 / 1024.0).abs() < 0.0015, "p = {p}");
        // Differences symmetric around zero: every assignment reaches the
        // observed mean 0, so p = 1.
        assert_eq!(sign_flip_p(&[1.0, -1.0, 2.0, -2.0], 1000), Some(1.0));
        // One difference: both signs reach |d|, p = 1.
        assert_eq!(sign_flip_p(&[0.3], 500), Some(1.0));
    }
}
