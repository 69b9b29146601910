//! A counting global allocator: the proof that a loop allocates nothing.
//!
//! Install it in a binary or test with
//! `#[global_allocator] static ALLOC: CountingAllocator = CountingAllocator;`, then
//! compare [`thread_allocations`] before and after the code under audit. Counts are
//! per thread, so parallel tests and non-real-time threads do not disturb the
//! audit of the loop thread. Frees are counted too ([`thread_frees`]): a tick
//! that allocates and frees again shows in both. When the allocator is not
//! installed the counters stay at zero — [`is_installed`] tells.

use core::alloc::{GlobalAlloc, Layout};
use core::cell::Cell;
use core::sync::atomic::{AtomicU64, Ordering};
use std::alloc::System;

static TOTAL_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    // const-initialised and without Drop: accessing it never allocates or
    // registers a destructor, so the allocator may use it.
    static THREAD_ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    static THREAD_FREES: Cell<u64> = const { Cell::new(0) };
}

/// The system allocator with allocation counters (allocations and reallocations
/// count as allocations; frees on their own counter).
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

#[inline]
fn count() {
    TOTAL_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    let _ = THREAD_ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every method forwards to `System` unchanged; counting has no effect on
// the memory handed out.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        let _ = THREAD_FREES.try_with(|c| c.set(c.get() + 1));
        // SAFETY: forwarded with the caller's guarantees.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Allocations made by the calling thread since it started.
pub fn thread_allocations() -> u64 {
    THREAD_ALLOCATIONS.try_with(Cell::get).unwrap_or(0)
}

/// Frees made by the calling thread since it started.
pub fn thread_frees() -> u64 {
    THREAD_FREES.try_with(Cell::get).unwrap_or(0)
}

/// Allocations made by all threads since the process started.
pub fn total_allocations() -> u64 {
    TOTAL_ALLOCATIONS.load(Ordering::Relaxed)
}

/// Whether [`CountingAllocator`] is the global allocator of this process (it
/// allocates once to find out).
pub fn is_installed() -> bool {
    let before = thread_allocations();
    let probe = std::hint::black_box(Box::new(0u8));
    drop(probe);
    thread_allocations() > before
}
