//! The global allocator of frictiond: proves the loop allocation-free and keeps it so.
//!
//! iceoryx2 0.10 creates one small reference-counted block per loaned sample (an `Rc` inside
//! `SampleMutUninit`). On the loop thread such small blocks come from a pool reserved before the
//! loop starts (locked by mlockall, a lock-free single-consumer free list, O(1)), so the loop
//! never calls the system allocator. What still reaches the system allocator on the loop thread
//! is counted: `allocations` (0 by design) and, apart, `port_allocations` for iceoryx2's
//! connection updates when a port appears after the start (inside [`port_update`]).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, UnsafeCell};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// The system allocator, counting, with the loop thread's small-block pool.
pub struct LoopAllocator;

/// Largest block the pool serves [bytes].
const BLOCK: usize = 256;
/// Blocks in the pool: far more than the few in flight per cycle.
const BLOCKS: usize = 4096;

#[repr(C, align(64))]
struct Pool(UnsafeCell<[[u8; BLOCK]; BLOCKS]>);

// SAFETY: a block is owned by exactly one user at a time: the free list hands it out once and
// takes it back once.
unsafe impl Sync for Pool {}

static POOL: Pool = Pool(UnsafeCell::new([[0; BLOCK]; BLOCKS]));
/// Head of the free list: block index + 1, 0 when empty. Only the loop thread pops; any thread
/// may push (free), so a popped block cannot come back between load and CAS: no ABA.
static FREE_HEAD: AtomicUsize = AtomicUsize::new(0);

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
static PORT_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

const OFF: u8 = 0;
const LOOP: u8 = 1;
const PORT_UPDATE: u8 = 2;

thread_local! {
    static SCOPE: Cell<u8> = const { Cell::new(OFF) };
}

fn pool_base() -> usize {
    POOL.0.get() as usize
}

fn block_ptr(i: usize) -> *mut u8 {
    (pool_base() + i * BLOCK) as *mut u8
}

fn in_pool(p: *mut u8) -> Option<usize> {
    let off = (p as usize).wrapping_sub(pool_base());
    (off < BLOCK * BLOCKS).then_some(off / BLOCK)
}

/// The next-index link lives in the free block itself.
fn link(i: usize) -> *mut usize {
    block_ptr(i).cast()
}

fn push(i: usize) {
    let mut head = FREE_HEAD.load(Ordering::Relaxed);
    loop {
        // SAFETY: block i is free and ours until the CAS publishes it.
        unsafe { link(i).write(head) };
        match FREE_HEAD.compare_exchange_weak(head, i + 1, Ordering::Release, Ordering::Relaxed) {
            Ok(_) => return,
            Err(h) => head = h,
        }
    }
}

fn pop() -> Option<usize> {
    let mut head = FREE_HEAD.load(Ordering::Acquire);
    loop {
        let i = head.checked_sub(1)?;
        // SAFETY: i is on the free list, so its link is initialised and only we pop.
        let next = unsafe { link(i).read() };
        match FREE_HEAD.compare_exchange_weak(head, next, Ordering::Acquire, Ordering::Acquire) {
            Ok(_) => return Some(i),
            Err(h) => head = h,
        }
    }
}

fn fits(layout: Layout) -> bool {
    layout.size() <= BLOCK && layout.align() <= 64
}

/// Counts an allocation that reaches the system allocator from the loop thread.
fn count_system(scope: u8) {
    match scope {
        LOOP => ALLOCATIONS.fetch_add(1, Ordering::Relaxed),
        PORT_UPDATE => PORT_ALLOCATIONS.fetch_add(1, Ordering::Relaxed),
        _ => 0,
    };
}

// SAFETY: pool blocks are 64-byte aligned, BLOCK bytes long, and handed out once until freed;
// everything else is forwarded to the system allocator. Counting touches only atomics and a
// const-initialised thread-local, neither of which allocates.
unsafe impl GlobalAlloc for LoopAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let scope = SCOPE.with(Cell::get);
        if scope == LOOP && fits(layout) {
            if let Some(i) = pop() {
                return block_ptr(i);
            }
        }
        count_system(scope);
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { self.alloc(layout) };
        if in_pool(p).is_some() {
            unsafe { p.write_bytes(0, layout.size()) };
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        match in_pool(ptr) {
            Some(i) => push(i),
            None => unsafe { System.dealloc(ptr, layout) },
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if in_pool(ptr).is_none() {
            count_system(SCOPE.with(Cell::get));
            return unsafe { System.realloc(ptr, layout, new_size) };
        }
        if new_size <= BLOCK {
            return ptr;
        }
        // SAFETY: the caller guarantees new_size and align form a valid layout.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        let p = unsafe { self.alloc(new_layout) };
        if !p.is_null() {
            unsafe { core::ptr::copy_nonoverlapping(ptr, p, layout.size()) };
            unsafe { self.dealloc(ptr, layout) };
        }
        p
    }
}

/// Fills the pool's free list once (touching every page, which mlockall(MCL_FUTURE) locks), and from then on
/// serves and counts the calling thread's allocations.
pub fn start_loop_thread() {
    if FREE_HEAD.load(Ordering::Relaxed) == 0 {
        for i in (0..BLOCKS).rev() {
            push(i);
        }
    }
    SCOPE.with(|s| s.set(LOOP));
}

/// Runs `f` (an iceoryx2 connection update) with its allocations counted apart.
pub fn port_update<R>(f: impl FnOnce() -> R) -> R {
    let before = SCOPE.with(|s| s.replace(PORT_UPDATE));
    let r = f();
    SCOPE.with(|s| s.set(before));
    r
}

/// [`port_update`] as the connect scope of the daemon's ports
/// ([`frictiond_ipc::controller::ConnectScope`]).
pub fn connect_scope(f: &mut dyn FnMut()) {
    port_update(f)
}

/// (allocations, port allocations) that reached the system allocator so far.
pub fn counts() -> (u64, u64) {
    (
        ALLOCATIONS.load(Ordering::Relaxed),
        PORT_ALLOCATIONS.load(Ordering::Relaxed),
    )
}
