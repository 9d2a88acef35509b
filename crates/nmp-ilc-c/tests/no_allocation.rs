#![allow(unsafe_code)] // the counting allocator, and the C interface called as C calls it
//! `nmp_ilc_step` does not allocate on its success path: a counting allocator (counting this thread's
//! allocations only, so the real-time worker's are apart) sees none over two iterations of `paper` in both
//! modes, period boundaries included, and the iterations-, stop- and metrics-getters allocate nothing either.
//! A failing step allocates (its message), which the counter sees: the count is live.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ptr::null_mut;

use nmp_ilc::SampledPlant;
use nmp_ilc_c::*;

struct Counting;

thread_local! {
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded to the system allocator unchanged; the count is a thread-local `Cell`
// with a const initializer (no allocation, no lazy registration) that the allocator only increments.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        // SAFETY: the caller's layout, passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        // SAFETY: as `dealloc`, with the caller's new size.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn allocations() -> u64 {
    COUNT.with(Cell::get)
}

/// The allocations of this thread over the steps of `paper` against its simulated plant (built before
/// counting), with the getters a loop calls, until two iterations have completed and one more period ran.
fn steps(real_time: bool) -> (u64, usize) {
    let options = NmpIlcOptions { real_time: real_time as u32, ..nmp_ilc_default_options() };
    let mut h = null_mut();
    // SAFETY: a NUL-terminated name, options and out valid.
    assert_eq!(unsafe { nmp_ilc_from_preset(c"paper".as_ptr(), &options, &mut h) }, NmpIlcStatus::Ok);
    let mut plant = nmp_ilc::CartPoleExperiment::paper().simulated_plant().unwrap();
    let mut z = [0.0; 4];
    let mut metrics = nmp_ilc_default_metrics();
    let (mut k, mut on) = (0usize, false);
    let mut reason = NmpIlcStopReason::None;
    let before = allocations();
    let mut end = u64::MAX;
    let mut sample = 0;
    while sample < end {
        assert!(sample < 10_000_000, "two iterations in 10^7 samples");
        z.copy_from_slice(plant.measurement());
        let mut u = 0.0;
        // SAFETY: live handle; `z`, `u`, and the getters' outputs valid.
        unsafe {
            assert_eq!(nmp_ilc_step(h, z.as_ptr(), 4, &mut u, 1), NmpIlcStatus::Ok);
            assert_eq!(nmp_ilc_iteration(h, &mut k), NmpIlcStatus::Ok);
            assert_eq!(nmp_ilc_is_learning(h, &mut on), NmpIlcStatus::Ok);
            assert_eq!(nmp_ilc_stop_reason(h, &mut reason, null_mut()), NmpIlcStatus::Ok);
            if k > 0 {
                assert_eq!(nmp_ilc_last_metrics(h, &mut metrics), NmpIlcStatus::Ok);
            }
        }
        // The plant's integration is not the step's: counted apart.
        let during = allocations();
        plant.hold(sample, &[u]).unwrap();
        COUNT.with(|c| c.set(during));
        if k >= 2 && end == u64::MAX {
            end = sample + 2000;
        }
        sample += 1;
    }
    let counted = allocations() - before;
    // A failing step stores its message: the counter sees it.
    let mut u = 0.0;
    let wrong = [0.0; 3];
    let at = allocations();
    // SAFETY: live handle, `wrong` of 3 values.
    assert_eq!(unsafe { nmp_ilc_step(h, wrong.as_ptr(), 3, &mut u, 1) }, NmpIlcStatus::BadInput);
    assert!(allocations() > at, "the counter counts");
    // SAFETY: live handle, freed once.
    assert_eq!(unsafe { nmp_ilc_free(h) }, NmpIlcStatus::Ok);
    (counted, k)
}

fn nmp_ilc_default_metrics() -> NmpIlcMetrics {
    NmpIlcMetrics {
        size: std::mem::size_of::<NmpIlcMetrics>() as u32,
        channels: 0,
        iteration: 0,
        error_rms: 0.0,
        redefined_error_rms: 0.0,
        error_max: 0.0,
        excursion_max: 0.0,
        input_max: 0.0,
        feedforward_rms: 0.0,
        psi_rms: 0.0,
        saturated_fraction: 0.0,
        error_rms_outputs: [0.0; NMP_ILC_MAX_CHANNELS],
    }
}

#[test]
fn a_step_never_allocates_in_either_mode() {
    // Two iterations of 3 periods (n_k = 2 wait periods, then the recorded one) of 2000 samples, and one
    // more period: period boundaries with and without the update, and (real time) the hand-over.
    let (sync, k) = steps(false);
    assert_eq!((sync, k), (0, 2), "synchronous: allocations in the stepping thread");
    let (real_time, k) = steps(true);
    assert_eq!((real_time, k), (0, 2), "real time: allocations in the stepping thread");
}
