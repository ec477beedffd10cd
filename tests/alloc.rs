//! `Sim::step` allocates nothing per slot, with the ISAC links evaluated
//! through the reduced lower layer (the path training runs millions of
//! times). A counting global allocator sees every allocation of this test
//! binary; the one test here runs alone in it.
#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, manifest_dir};
use dlrc::isac::LowerLayer;
use dlrc::isac::reduced::Reduced;
use dlrc::model::Instance;
use dlrc::sim::{Action, Sim};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn sim_step_does_not_allocate() {
    let loader = DirLoader { root: manifest_dir().to_path_buf() };
    let out = dlrc::compile("scenarios/paper/table3.dlr", &loader, &[]);
    let ir = out.instances.iter().find(|i| i.fleet.uavs == 3).expect("3 UAVs");
    let inst = Instance::from_ir(ir);
    let mut sim = Sim::new(&inst);
    sim.record = false;
    sim.evaluate_links = true;
    let mut lower = Reduced::default();
    // Head for the goal while scheduling device 0 (the uplink path runs).
    let mut actions = vec![Action::HOVER; inst.uavs];
    let step = |sim: &mut Sim, actions: &mut [Action], lower: &mut dyn LowerLayer| {
        for (m, a) in actions.iter_mut().enumerate() {
            *a = sim.towards(m, inst.goal_m);
            a.device = Some(m as u32);
        }
        sim.separate(actions);
        sim.step(actions, lower);
    };
    // Warm up: the reduced solver caches the sensing optimum once.
    for _ in 0..3 {
        step(&mut sim, &mut actions, &mut lower);
    }
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for _ in 0..100 {
        if sim.done() {
            break;
        }
        step(&mut sim, &mut actions, &mut lower);
    }
    let n = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert_eq!(n, 0, "{n} allocations in 100 slots of Sim::step, separate and the link solves");
}
