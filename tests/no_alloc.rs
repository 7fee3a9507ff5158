//! DDP and iLQR iterations allocate nothing after the first: the workspace is
//! preallocated. A counting global allocator proves it.

use spacetime::presets::preset;
use spacetime::solver::pd::pd_guess;
use spacetime::solver::{method, Settings, SolverKind};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;
thread_local! {
    // Per thread, so that the test harness's own threads do not count.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

fn count() {
    // try_with: the thread-local may be gone while a thread shuts down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        count();
        System.realloc(ptr, layout, size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn ddp_and_ilqr_iterations_do_not_allocate() {
    for task in ["seed", "seed_limited", "chain5"] {
        let ocp = preset(task).unwrap().discretise().unwrap();
        let guess = pd_guess(&ocp, ocp.pd);
        for kind in [SolverKind::Ddp, SolverKind::Ilqr] {
            let mut m = method(kind, &ocp, &Settings::default());
            m.start(&ocp, &guess, None).unwrap();
            m.compute_direction(&ocp).unwrap();
            m.try_step(&ocp).unwrap();
            let before = allocations();
            let mut iterations = 0;
            for _ in 0..30 {
                if m.converged(&ocp) {
                    break;
                }
                m.compute_direction(&ocp).unwrap();
                m.try_step(&ocp).unwrap();
                let _ = m.measures();
                iterations += 1;
            }
            let after = allocations();
            assert!(iterations > 0, "{task}/{kind:?} converged at once");
            assert_eq!(
                after - before,
                0,
                "{task}/{kind:?}: {} allocations in {iterations} iterations",
                after - before
            );
        }
    }
}
