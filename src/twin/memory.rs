//! The node's memory policy: freed buffers stay with the process.
//!
//! Every window the node diagnoses allocates a few buffers of megabytes (the window's samples,
//! its angle-domain signals, the spectrum's input) and frees them when the diagnosis is done.
//! glibc's `malloc` serves allocations above its mmap threshold with fresh pages from the
//! kernel and gives them back on `free`, and trims the heap's free top likewise, so each
//! window faulted in about 7 MB of zeroed pages again: about 1 800 page faults and 17 % of a
//! one-channel window's time here (`cargo bench --bench window`, 34 ms → 28 ms without them).
//! With the mmap threshold at its 32 MiB maximum and the trim threshold at 1 GiB the heap
//! keeps those pages and reuses them; resident memory then stays at the steady state's high
//! water mark instead of going up and down every window (`mallopt(3)`, "M_MMAP_THRESHOLD",
//! "M_TRIM_THRESHOLD"). Other C libraries are left as they are.

/// Buffers up to this size come from the heap, not from `mmap` (glibc's largest allowed
/// value on 64-bit targets, `HEAP_MAX_SIZE / 2`).
pub const MMAP_THRESHOLD_BYTES: usize = 32 << 20;

/// Free memory at the heap's top up to this size is kept, not trimmed.
pub const TRIM_THRESHOLD_BYTES: usize = 1 << 30;

/// Sets the process's allocator to keep freed buffers (module docs). Call it once, before
/// the work starts; the result says whether the C library took both settings (false where it
/// is not glibc).
pub fn retain_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only changes malloc's parameters; both values are in its range.
        unsafe {
            let mmap = libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES as libc::c_int);
            let trim = libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES as libc::c_int);
            mmap == 1 && trim == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    /// glibc takes both settings (this crate's CI runs on glibc Linux).
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_takes_the_settings() {
        assert!(super::retain_freed_memory());
    }
}
