//! The coupled FSW step keeps its buffers between steps: after the first steps it allocates
//! nothing while the sizes of its systems hold (the MPS step's own test,
//! `mps-solvers/tests/allocations.rs`, covers the stages below this one).
//!
//! A counting global allocator for this test binary that counts only on the threads of the
//! test's own rayon pool, so that the other tests of the binary, running beside it, do not
//! disturb the count. Rayon's work-stealing deques grow their own buffers when a burst of tasks
//! first fills them, at moments that depend on the scheduling, so the test bounds the total
//! instead of demanding zero in every step.

use crate::config::SceneConfig;
use crate::plan_view_simulation;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Counts allocations and reallocations made on threads that set [`COUNTING`].
struct Counting;

static EVENTS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted (the test pool's threads).
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        EVENTS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_coupled_step_allocates_nothing_once_its_buffers_are_sized() {
    // The plan view (2-D, heat on, the paper's tool) at a coarse spacing.
    let text = include_str!("../../../scenes/plan_view.toml")
        .replace("spacing_mm = 0.25", "spacing_mm = 0.5");
    let scene = SceneConfig::parse(&text, "plan_view.toml")
        .and_then(|c| c.validate("plan_view.toml"))
        .expect("a valid scene");
    let mut sim = plan_view_simulation(&scene).expect("a simulation");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .start_handler(|_| COUNTING.with(|c| c.set(true)))
        .build()
        .expect("a thread pool");
    let (warm_up, steps) = (10, 30);
    let counts: Vec<usize> = pool.install(|| {
        for _ in 0..warm_up {
            sim.step().expect("a stable step");
        }
        (0..steps)
            .map(|_| {
                let before = EVENTS.load(Ordering::SeqCst);
                sim.step().expect("a stable step");
                EVENTS.load(Ordering::SeqCst) - before
            })
            .collect()
    });
    let total: usize = counts.iter().sum();
    let quiet = counts.iter().filter(|&&c| c == 0).count();
    eprintln!("allocation events per coupled step: {counts:?}");
    assert!(quiet >= steps - 3, "steps that allocate: {counts:?}");
    assert!(total <= 8, "allocation events: {counts:?}");
}
