//! The allocator's part in bounded memory.
//!
//! glibc's malloc serves a block of at least its mmap threshold from a mapping of
//! its own, returned to the system when freed. But the threshold is dynamic: each
//! freed mapped block raises it to that block's size (up to 32 MiB on 64-bit), so
//! after one 20 MB sample every later buffer of up to that size is carved from a
//! heap arena, and a freed one stays in the process's RSS. That is how a node
//! kept 150-240 MB after a few oversized samples. [`release_large_buffers`] fixes
//! the threshold, which turns the dynamic raise off: buffers of
//! [`MMAP_THRESHOLD`] bytes and more (reassembled DDS samples, decoded point
//! clouds) always go back to the system when dropped.

/// Blocks of this many bytes and more get a mapping of their own (glibc's
/// initial default).
pub const MMAP_THRESHOLD: usize = 128 * 1024;

/// Fixes glibc's mmap threshold at [`MMAP_THRESHOLD`]. Returns false where that
/// is not glibc (nothing to do) or the call failed.
pub fn release_large_buffers() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only sets an allocator parameter; it is safe to call
        // at any time, from any thread.
        unsafe { libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD as libc::c_int) == 1 }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn threshold_is_set() {
        assert!(release_large_buffers());
        // Idempotent.
        assert!(release_large_buffers());
    }
}
