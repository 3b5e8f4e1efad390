//! A global allocator that counts, for the tests that prove the 1 kHz code allocates nothing
//! (rt-controller's tick, the signal path, the heave source, the FMUs). A test binary installs it
//! with
//!
//! ```ignore
//! #[global_allocator]
//! static A: ahc_alloc_count::Counting = ahc_alloc_count::Counting;
//! ```
//!
//! and reads the counts around the code it checks: all threads' ([`allocations`], [`frees`],
//! [`sizes`]) or the calling thread's alone ([`on_this_thread`], which the test harness's own
//! threads cannot disturb).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// The system allocator, counting.
pub struct Counting;

static ALLOCS: AtomicU64 = AtomicU64::new(0);
static FREES: AtomicU64 = AtomicU64::new(0);
/// Sizes allocated (`alloc` only): a bitmask of size / 8 for sizes under 504 B, bit 63 above.
static SIZES: AtomicU64 = AtomicU64::new(0);

thread_local! {
    /// The calling thread's allocations (a `const` cell: reading it allocates nothing).
    static MINE: Cell<u64> = const { Cell::new(0) };
}

fn counted() {
    ALLOCS.fetch_add(1, Relaxed);
    let _ = MINE.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call is passed to `System` unchanged; the counting touches atomics and a
// `const` thread-local only, neither of which allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        counted();
        SIZES.fetch_or(1 << (l.size() / 8).min(63), Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        FREES.fetch_add(1, Relaxed);
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        counted();
        unsafe { System.realloc(p, l, n) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        counted();
        unsafe { System.alloc_zeroed(l) }
    }
}

/// Allocations (and reallocations) so far, all threads.
pub fn allocations() -> u64 {
    ALLOCS.load(Relaxed)
}

/// Blocks freed so far, all threads.
pub fn frees() -> u64 {
    FREES.load(Relaxed)
}

/// The sizes `alloc` was asked for since the last [`reset_sizes`], a bitmask of size / 8 (bit 63:
/// 504 B and more): one bit set, one size.
pub fn sizes() -> u64 {
    SIZES.load(Relaxed)
}

pub fn reset_sizes() {
    SIZES.store(0, Relaxed);
}

/// Allocations (and reallocations) the calling thread has made so far.
pub fn on_this_thread() -> u64 {
    MINE.try_with(Cell::get).unwrap_or(0)
}
