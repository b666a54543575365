//! Unit tests of the schedule: the learning-rate schedule, the stage of a
//! step and the batch rows of a step.

use std::collections::BTreeSet;

use super::{batch_rows, cosine_lr, stage_at};

/// The cosine schedule at its ends, its middle and a quarter (closed forms:
/// `lo + (hi - lo) (1 + cos(pi x)) / 2`, x = k / (n - 1)).
#[test]
fn cosine_schedule_closed_forms() {
    let (hi, lo) = (5e-4, 5e-5);
    assert_eq!(cosine_lr(hi, lo, 0, 11), hi);
    assert!((cosine_lr(hi, lo, 10, 11) - lo).abs() < 1e-18);
    // x = 1/2: cos(pi/2) = 0, the mean.
    assert!((cosine_lr(hi, lo, 5, 11) - (hi + lo) / 2.0).abs() < 1e-18);
    // x = 1/4 (k = 1 of n = 5): cos(pi/4) = sqrt(2)/2.
    let quarter = lo + (hi - lo) * (1.0 + std::f64::consts::FRAC_1_SQRT_2) / 2.0;
    assert!((cosine_lr(hi, lo, 1, 5) - quarter).abs() < 1e-18);
    // A one-step stage runs at the starting rate.
    assert_eq!(cosine_lr(hi, lo, 0, 1), hi);
}

/// Steps cut the concatenation of per-epoch permutations into batches:
/// every epoch (5 consecutive positions) holds each demonstration once, a
/// batch may straddle two epochs, and a step's rows do not depend on the
/// steps computed before it (a resumed run draws the same batches).
#[test]
fn batch_rows_walk_per_epoch_permutations() {
    let demos: Vec<i64> = vec![10, 11, 12, 13, 14];
    let mut perm = None;
    let seq: Vec<i64> = (0..5)
        .flat_map(|step| batch_rows(&demos, 2, 7, step, &mut perm))
        .collect();
    assert_eq!(seq.len(), 10);
    for epoch in seq.chunks(5) {
        let set: BTreeSet<i64> = epoch.iter().copied().collect();
        assert_eq!(set, demos.iter().copied().collect::<BTreeSet<_>>());
    }
    for step in 0..5u64 {
        let fresh = batch_rows(&demos, 2, 7, step, &mut None);
        assert_eq!(fresh, seq[2 * step as usize..2 * step as usize + 2]);
    }
    // Another seed shuffles the epochs differently (same rows, other order).
    let other: Vec<i64> = (0..5)
        .flat_map(|step| batch_rows(&demos, 2, 8, step, &mut None))
        .collect();
    assert_ne!(other, seq);
}

/// Global steps walk the stages in order; the last stage takes any step
/// past the end.
#[test]
fn stage_at_walks_the_stages() {
    let lens = [3, 1, 2];
    let got: Vec<(usize, u64)> = (0..7).map(|s| stage_at(&lens, s)).collect();
    assert_eq!(
        got,
        [(0, 0), (0, 1), (0, 2), (1, 0), (2, 0), (2, 1), (2, 2)]
    );
    assert_eq!(stage_at(&[5], 9), (0, 9));
}
