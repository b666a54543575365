//! Per-record random number generators: the determinism contract of datagen.
//!
//! Every random choice of record `i` of a dataset with seed `s` is drawn from
//! [`record_rng`]`(s, i)`: ChaCha8 keyed by `s`, on stream `i`. Records are
//! therefore independent of each other, of the thread that makes them and of
//! the order they are made in, and `--jobs 1` and `--jobs N` give identical
//! output.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The RNG of record `index` of a dataset generated with `seed`.
pub fn record_rng(seed: u64, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    rng
}

#[cfg(test)]
mod tests {
    use rand::Rng;

    use super::*;

    #[test]
    fn streams_are_distinct_and_reproducible() {
        let a: Vec<u64> = (0..4).map(|i| record_rng(7, i).random()).collect();
        let b: Vec<u64> = (0..4).map(|i| record_rng(7, i).random()).collect();
        assert_eq!(a, b);
        let mut sorted = a.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 4);
        assert_ne!(record_rng(8, 0).random::<u64>(), a[0]);
    }
}
