//! A counting global allocator for tests and benchmarks that prove code allocation-free: it
//! forwards to the system allocator and counts, per thread, every allocation, so tests running
//! in parallel threads of one binary do not see each other's.
//!
//! ```
//! use frictiond_alloc_counter::{thread_allocations, CountingAllocator};
//!
//! #[global_allocator]
//! static GLOBAL: CountingAllocator = CountingAllocator;
//!
//! fn main() {
//!     let before = thread_allocations();
//!     let v = std::hint::black_box(vec![1u8]);
//!     assert_eq!(thread_allocations(), before + 1);
//!     drop(v);
//! }
//! ```

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // try_with: the thread-local may already be gone while a thread is torn down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

/// The system allocator, counting per thread.
pub struct CountingAllocator;

// SAFETY: every call is forwarded to the system allocator; counting touches only a
// const-initialised thread-local, which does not allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Allocations made by the calling thread so far (when [`CountingAllocator`] is the global
/// allocator).
pub fn thread_allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}
