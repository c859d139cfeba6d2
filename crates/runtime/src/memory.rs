//! Heap memory a node has freed, given back to the operating system.
//!
//! glibc's allocator keeps freed memory inside its heaps (and one arena per thread that
//! allocated); pages between live allocations stay resident. A long-lived node that does
//! the same work task after task then shows a resident size that creeps up with no leak
//! behind it, which is what a soak or a monitor sees. Nodes call [`release_free_memory`]
//! when a task has ended, when no control loop is waiting on the allocator.

/// Returns free heap pages of every arena to the OS (glibc's `malloc_trim(0)`); whether
/// any memory was released. Elsewhere it does nothing.
pub fn release_free_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[allow(unsafe_code)]
    // SAFETY: malloc_trim takes a padding size and has no preconditions; it locks each
    // arena itself.
    unsafe {
        libc::malloc_trim(0) == 1
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn freed_heap_pages_leave_the_resident_set() {
        fn rss_kb() -> u64 {
            std::fs::read_to_string("/proc/self/status")
                .unwrap()
                .lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.split_whitespace().next()?.parse().ok())
                .unwrap()
        }
        // Many small blocks (below the mmap threshold, so inside the heap), every other
        // one kept: the freed ones cannot be returned by shrinking the heap's top.
        let blocks: Vec<Vec<u8>> = (0..40_000).map(|i| vec![i as u8; 1000]).collect();
        let kept: Vec<Vec<u8>> = blocks
            .into_iter()
            .enumerate()
            .filter_map(|(i, b)| (i % 64 == 0).then_some(b))
            .collect();
        let before = rss_kb();
        assert!(release_free_memory(), "something was free to release");
        let after = rss_kb();
        assert!(
            after + 10_000 < before,
            "about 38 MB freed: {before} kB → {after} kB"
        );
        assert_eq!(kept.len(), 625);
    }
}
