//! The schedule of a run: each stage's length ([`stage_steps`]), the stage
//! and local step of a global step ([`stage_at`]), the per-stage cosine
//! learning rate ([`cosine_lr`]) and the demonstration rows of each step
//! ([`batch_rows`]: per-epoch permutations, so a resumed run draws the same
//! batches).

use rand::SeedableRng;
use rand::seq::SliceRandom;

use crate::config::RunConfig;
use crate::policy::mix;

/// `main 30 + adapt 4`: each stage's name and length, as the run prints it
/// before training (`--steps` sets the main stage; the others keep theirs).
pub fn stage_breakdown(cfg: &RunConfig, lens: &[u64]) -> String {
    cfg.train
        .stages
        .iter()
        .zip(lens)
        .map(|(s, n)| format!("{} {n}", s.name))
        .collect::<Vec<_>>()
        .join(" + ")
}

/// Steps of each stage for `n_train` training demonstrations.
pub fn stage_steps(cfg: &RunConfig, n_train: usize) -> Vec<u64> {
    let per_epoch = (n_train as f64 / cfg.train.batch_size as f64).max(1.0);
    cfg.train
        .stages
        .iter()
        .map(|s| {
            s.steps
                .unwrap_or_else(|| (s.epochs.unwrap_or(1.0) * per_epoch).ceil().max(1.0) as u64)
        })
        .collect()
}

/// The stage index and the step within it (both 0-based) of global step
/// `step` (0-based) for stage lengths `lens`; steps past the end belong to
/// the last stage.
pub fn stage_at(lens: &[u64], step: u64) -> (usize, u64) {
    let (mut si, mut local) = (0usize, step);
    while si + 1 < lens.len() && local >= lens[si] {
        local -= lens[si];
        si += 1;
    }
    (si, local)
}

/// Cosine schedule from `hi` to `lo` over `n` steps, at step `k` (0-based).
pub fn cosine_lr(hi: f64, lo: f64, k: u64, n: u64) -> f64 {
    let x = if n <= 1 {
        0.0
    } else {
        k as f64 / (n - 1) as f64
    };
    lo + 0.5 * (hi - lo) * (1.0 + (std::f64::consts::PI * x).cos())
}

/// Demonstration rows of global step `step` (0-based): positions
/// `[step * b, (step + 1) * b)` of the concatenation of per-epoch
/// permutations of `demos`. `perm` caches the permutation of the last epoch
/// used (any value, `None` included, gives the same rows).
pub(super) fn batch_rows(
    demos: &[i64],
    b: usize,
    seed: u64,
    step: u64,
    perm: &mut Option<(u64, Vec<i64>)>,
) -> Vec<i64> {
    let n = demos.len() as u64;
    let mut out = Vec::with_capacity(b);
    for pos in step * b as u64..(step + 1) * b as u64 {
        let epoch = pos / n;
        if perm.as_ref().is_none_or(|(e, _)| *e != epoch) {
            let mut p = demos.to_vec();
            p.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(mix(
                seed, epoch,
            )));
            *perm = Some((epoch, p));
        }
        if let Some((_, p)) = perm.as_ref() {
            out.push(p[(pos % n) as usize]);
        }
    }
    out
}

#[cfg(test)]
#[path = "schedule_tests.rs"]
mod tests;
