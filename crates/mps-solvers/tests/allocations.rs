//! The semi-implicit step keeps every buffer it needs between steps: after its first step it
//! allocates nothing while the sizes of its systems hold, and otherwise only grows a buffer
//! (with a quarter of headroom) when a system gets larger than any before. Before the buffers
//! were kept, the dam-break step below made about 37 allocations every step.
//!
//! What the counts may still hold: rayon's work-stealing deques grow their own buffers when a
//! burst of tasks first fills them, at moments that depend on the scheduling, so a test cannot
//! demand an exact zero in every step; it bounds the total instead.
//!
//! A counting global allocator that counts only on the threads of the pool running the steps
//! (a thread-local flag set by the pool's start handler): the test harness reporting a finished
//! test, or the other test building its particles, allocate on their own threads at the same
//! moments and made the counts flaky (about 4 runs in 10 failed on the 2-core machine) while
//! every count was global. The tests also run one after the other (a lock).

use mps_solvers::{
    ImplicitViscosity, Particles, SemiImplicitStep, StepConfig, StepReport, TimeStepControl,
};
use nalgebra::Vector2;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Counts fresh allocations and reallocations (growth) separately, on counted threads only.
struct Counting;

static FRESH: AtomicUsize = AtomicUsize::new(0);
static GROWN: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations count (a const initialiser without destructor: reading
    /// it allocates nothing, as the allocator requires).
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

fn count(counter: &AtomicUsize) {
    if COUNTED.try_with(Cell::get).unwrap_or(false) {
        counter.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(&FRESH);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count(&FRESH);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count(&GROWN);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Fresh allocations and reallocations of each of `steps` steps, inside a two-thread pool (so
/// that the parallel paths run, whatever the machine; its threads are the counted ones), after
/// `warm_up` uncounted steps.
fn count_steps(
    p: &mut Particles<2>,
    warm_up: usize,
    steps: usize,
) -> (Vec<(usize, usize)>, Vec<StepReport>) {
    let _guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let l0 = 0.025;
    let config = StepConfig::new(
        l0,
        1000.0,
        Vector2::new(0.0, -9.81),
        TimeStepControl::Fixed(1e-3),
    );
    let mut step = SemiImplicitStep::builder(config)
        .viscous(ImplicitViscosity::uniform(p.len(), 1.0e-3))
        .build()
        .expect("a valid step");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .start_handler(|_| COUNTED.with(|c| c.set(true)))
        .build()
        .expect("a thread pool");
    let mut counts = Vec::with_capacity(steps);
    let mut reports = Vec::with_capacity(steps);
    pool.install(|| {
        for _ in 0..warm_up {
            step.step(p).expect("a stable step");
        }
        for _ in 0..steps {
            let (f0, g0) = (FRESH.load(Ordering::SeqCst), GROWN.load(Ordering::SeqCst));
            let report = step.step(p).expect("a stable step");
            let (f1, g1) = (FRESH.load(Ordering::SeqCst), GROWN.load(Ordering::SeqCst));
            counts.push((f1 - f0, g1 - g0));
            reports.push(report);
        }
    });
    (counts, reports)
}

#[test]
fn a_step_at_rest_reuses_its_buffers() {
    // Fluid filling the tank's width at rest: the systems keep their sizes.
    let mut p = Particles::<2>::tank(0.025, [20, 14], [20, 10], 2, 2).expect("a tank");
    let (counts, reports) = count_steps(&mut p, 1, 20);
    let rebuilds: Vec<usize> = reports.iter().map(|r| r.rebuilds).collect();
    let quiet = counts.iter().filter(|&&c| c == (0, 0)).count();
    let events: usize = counts.iter().map(|c| c.0 + c.1).sum();
    assert!(
        quiet >= 18 && events <= 4,
        "(fresh allocations, reallocations) per step: {counts:?}, Verlet rebuilds {rebuilds:?}"
    );
}

#[test]
fn a_collapsing_column_only_grows_buffers() {
    // The dam break: the pattern changes every step and the Verlet list is rebuilt; buffers
    // grow (amortised doubling) while the systems get larger, nothing else is allocated.
    let mut p = Particles::<2>::tank(0.025, [20, 12], [6, 10], 2, 2).expect("a tank");
    let (counts, reports) = count_steps(&mut p, 3, 40);
    let rebuilds: usize = reports.iter().map(|r| r.rebuilds).sum();
    assert!(rebuilds >= 1, "the window must include a Verlet rebuild");
    let fresh: usize = counts.iter().map(|c| c.0).sum();
    let grown: usize = counts.iter().map(|c| c.1).sum();
    // The counter is live: the spreading column grows some buffer in the window.
    assert!(grown > 0, "no growth counted: {counts:?}");
    // Growth with headroom: each buffer grows a few times at most while the column spreads.
    assert!(
        fresh <= 4 && grown <= 40,
        "(fresh allocations, reallocations) per step: {counts:?}"
    );
}
