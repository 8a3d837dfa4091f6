//! Keeps freed heap memory in the process for reuse during training.
//!
//! A training step allocates and frees activations and gradients of many megabytes. glibc's
//! malloc serves blocks above its mmap threshold (128 KiB, raised on the fly up to 32 MiB)
//! with fresh `mmap` pages and unmaps them on free, so every step pays page faults and the
//! kernel's zeroing of the same memory again; `perf` put about 12 % of a CPU training step in
//! the kernel that way. Serving every block from the heap and never trimming it makes freed
//! memory reusable at once: measured with `sarnet bench train` (batch 32, N 1024, 2 cores),
//! 6.1 → 8.7 samples/s. The process keeps its peak heap until it exits.

/// Raises glibc's mmap and trim thresholds (1 GiB and `i32::MAX`) unless the environment
/// already sets malloc tunables (`GLIBC_TUNABLES`, `MALLOC_MMAP_THRESHOLD_`,
/// `MALLOC_TRIM_THRESHOLD_`). Returns whether it changed them; does nothing on other C
/// libraries. Call it early, before the work starts.
pub fn keep_freed_memory() -> bool {
    let user_set = ["GLIBC_TUNABLES", "MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_"]
        .iter()
        .any(|name| std::env::var_os(name).is_some());
    !user_set && raise_thresholds()
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn raise_thresholds() -> bool {
    // SAFETY: mallopt only changes malloc's tuning parameters; it is safe to call at any time.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 30) == 1
            && libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX) == 1
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn raise_thresholds() -> bool {
    false
}
