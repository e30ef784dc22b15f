//! Acting allocates nothing: a counting allocator sees no allocation on the acting thread.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use vts_policy::{ActionMapping, Dense, Policy, PolicyFile, PolicyInfo};

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

struct Counting;

#[allow(unsafe_code)]
// SAFETY: every call is forwarded to the system allocator unchanged; the count is a
// thread-local `Cell` of const initialisation, which allocates nothing itself.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: the caller's contract for `alloc`, passed on.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract for `dealloc`, passed on.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: the caller's contract for `realloc`, passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[test]
fn acting_allocates_nothing() {
    let dense = |inputs: usize, outputs: usize| Dense {
        inputs,
        outputs,
        weight: vec![0.01; inputs * outputs],
        bias: vec![0.0; outputs],
    };
    let mut policy = Policy::new(PolicyFile {
        hidden: vec![dense(11, 64), dense(64, 64)],
        mean: dense(64, 3),
        obs_divisor: vec![1.0; 11],
        mapping: ActionMapping::Variable {
            t_min: 0.01,
            t_max: 1.0,
            max_force: 6.0,
        },
        info: PolicyInfo {
            algorithm: "moseac".into(),
            env_step: 0,
            config_toml: String::new(),
            commit: None,
            reward_state: None,
        },
    })
    .unwrap();
    let obs = [0.25f64; 11];
    let before = ALLOCATIONS.with(Cell::get);
    let mut sum = 0.0;
    for _ in 0..100 {
        sum += policy.act_normalised(&obs).unwrap()[0] as f64;
        sum += policy.act_physical(&obs).unwrap()[0];
    }
    let after = ALLOCATIONS.with(Cell::get);
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "allocations while acting");
    // The counter counts: building a vector is seen.
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(ALLOCATIONS.with(Cell::get) > after && v.len() == 16);
}
