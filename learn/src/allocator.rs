//! [`tune_for_tensors`]: glibc's allocator set up for libtorch's large,
//! short-lived tensors, once at the start of every learning binary.
//!
//! glibc serves an allocation at or above its mmap threshold with a fresh
//! `mmap` and returns it to the kernel on `free`, so a training step whose
//! activations are a few MiB each faults in (and zeroes) new pages for
//! every one of them, every step; the threshold adapts upwards only after
//! such frees, and the trim threshold hands the top of the heap back too.
//! Raising the mmap threshold to 32 MiB (the most glibc's dynamic
//! threshold reaches on 64-bit) and the trim threshold to 1 GiB keeps freed tensors in the heap for the next
//! step. Measured with `tools/bench-train --preset paper --rounds 2` (2
//! threads, this 2-core machine): the step went from 1.016 to 0.900 of
//! PyTorch's (which runs with glibc's defaults; forward + loss 453 vs 543
//! ms, backward 1178 vs 1273 ms), peak RSS 1779 vs 1977 MiB. Numerics are
//! untouched. Elsewhere than glibc it
//! does nothing.

/// Allocations at or above this size are mmapped (32 MiB: glibc's
/// `DEFAULT_MMAP_THRESHOLD_MAX` on 64-bit, the most its dynamic threshold
/// reaches by itself).
pub const MMAP_THRESHOLD: i32 = 32 << 20;

/// Free memory kept at the top of the heap before glibc trims it (1 GiB).
pub const TRIM_THRESHOLD: i32 = 1 << 30;

/// Sets the thresholds (module docs); returns whether glibc took both.
/// Call it first in `main`, before libtorch allocates.
pub fn tune_for_tensors() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only sets allocator parameters; called before
        // other threads allocate, and valid for any value (it returns 0 for
        // one it refuses).
        #[allow(unsafe_code)]
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    /// glibc accepts both settings (`mallopt` returns 1). Their effect on
    /// speed is measured by `tools/bench-train`, not here.
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[test]
    fn glibc_takes_the_thresholds() {
        assert!(super::tune_for_tensors());
    }
}
