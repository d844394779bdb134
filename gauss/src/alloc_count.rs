//! Counting the allocations of a piece of code (feature `alloc-count`), for
//! the tests that a hot loop allocates nothing: a test binary installs
//! [`CountingAllocator`] as its global allocator and wraps the loop in
//! [`allocations`]. Only the calling thread's allocations count, so the
//! test harness's other threads cannot make such a test fail.
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

/// The system allocator, counting the allocations of the threads inside
/// [`allocations`]. Install with
/// `#[global_allocator] static A: CountingAllocator = CountingAllocator;`.
pub struct CountingAllocator;

// SAFETY: every call is forwarded unchanged to `System`; the thread-locals
// are const-initialised `Cell`s, which neither allocate nor need a destructor.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.try_with(Cell::get).unwrap_or(false) {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
        System.alloc(layout)
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

/// Runs `f` and returns its result with the number of allocations the
/// calling thread made meanwhile (0 unless [`CountingAllocator`] is the
/// global allocator).
pub fn allocations<R>(f: impl FnOnce() -> R) -> (R, usize) {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, COUNT.with(Cell::get))
}
