//! Keeps freed heap memory in the process for reuse during training.
//!
//! A training step allocates and frees activations and gradients of many megabytes. glibc's
//! malloc serves blocks above its mmap threshold (128 KiB, raised on the fly up to 32 MiB)
//! with fresh `mmap` pages and unmaps them on free, so every step pays page faults and the
//! kernel's zeroing of the same memory again; `perf` put about 12 % of a CPU training step in
//! the kernel that way. Serving every block from the heap and never trimming it makes freed
//! memory reusable at once: measured with `sarnet bench train` (batch 32, N 1024, 2 cores),
//! 6.1 → 8.7 samples/s. The process keeps its peak heap until it exits.
//!
//! Training also runs its micro-batches on one thread per core (`step.rs`), and glibc gives
//! each thread its own arena, made of heaps of at most 64 MiB: a step's activations of tens
//! of megabytes keep asking such arenas for fresh heaps, with page faults and, between the
//! threads, TLB shootdowns (`perf`: about 10 % of a step in the kernel). Commands that train
//! keep every thread on the main arena, which grows as one heap: `sarnet bench train`
//! (batch 32, N 1024, 2 cores) 11.3 → 14.6 samples/s. Other commands keep the per-thread
//! arenas, which a dataset build's many small allocations prefer (about 3 %).

/// The mmap threshold set here (bytes): every block is served from the heap.
const MMAP_THRESHOLD: i32 = 1 << 30;
/// The trim threshold set here (bytes): the heap is never given back.
const TRIM_THRESHOLD: i32 = i32::MAX;

/// The environment that gives a child process the malloc settings [`keep_freed_memory`]
/// gives this one (glibc reads `MALLOC_*_` at start): the PyTorch benchmarks run with it, so
/// that both frameworks are timed on the same allocator settings. Empty where the user's
/// environment sets malloc tunables (the child then inherits them, as this process keeps
/// them).
pub fn malloc_env(one_arena: bool) -> Vec<(&'static str, String)> {
    if user_set() {
        return Vec::new();
    }
    let mut env = vec![
        ("MALLOC_MMAP_THRESHOLD_", MMAP_THRESHOLD.to_string()),
        ("MALLOC_TRIM_THRESHOLD_", TRIM_THRESHOLD.to_string()),
    ];
    if one_arena {
        env.push(("MALLOC_ARENA_MAX", "1".to_string()));
    }
    env
}

/// Whether the environment sets glibc's malloc tunables itself.
fn user_set() -> bool {
    ["GLIBC_TUNABLES", "MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_ARENA_MAX"]
        .iter()
        .any(|name| std::env::var_os(name).is_some())
}

/// Raises glibc's mmap and trim thresholds (1 GiB and `i32::MAX`) and, with `one_arena`
/// (commands that train), limits malloc to its main arena, unless the environment already
/// sets malloc tunables (`GLIBC_TUNABLES`, `MALLOC_MMAP_THRESHOLD_`, `MALLOC_TRIM_THRESHOLD_`,
/// `MALLOC_ARENA_MAX`). Returns whether it changed them; does nothing on other C libraries.
/// Call it first, before any thread starts.
pub fn keep_freed_memory(one_arena: bool) -> bool {
    !user_set() && tune_malloc(one_arena)
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn tune_malloc(one_arena: bool) -> bool {
    // SAFETY: mallopt only changes malloc's tuning parameters; it is safe to call at any time.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
            && libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1
            && (!one_arena || libc::mallopt(libc::M_ARENA_MAX, 1) == 1)
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn tune_malloc(_one_arena: bool) -> bool {
    false
}
