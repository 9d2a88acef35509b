#![allow(unsafe_code)] // the counting global allocator of the memory test; the crates themselves forbid unsafe code
//! A sweep's memory does not grow with its samples: 10,000 more samples add less than 1 MB at the peak
//! (the sweep keeps counts, 8 bytes per final error and the first scatter points, not the rows), measured by
//! a counting global allocator around in-process sweeps. The only test of this binary: the allocator counts
//! every thread's allocations.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use clap::Parser;
use nmp_ilc_cli::campaigns::{SweepArgs, SweepControl, sweep_with};

/// The system allocator, counting the bytes live and their peak.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(by: usize) {
    let now = LIVE.fetch_add(by, Ordering::SeqCst) + by;
    PEAK.fetch_max(now, Ordering::SeqCst);
}

// SAFETY: every method forwards to `System` with the caller's arguments unchanged, so `System`'s guarantees
// hold; the counters are atomics and never affect the memory returned.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as the caller's contract for `GlobalAlloc::alloc`.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as the caller's contract for `GlobalAlloc::alloc_zeroed`.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by this allocator (that is, by `System`) with `layout`.
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::SeqCst);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as the caller's contract for `GlobalAlloc::realloc`.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            LIVE.fetch_sub(layout.size(), Ordering::SeqCst);
            grew(new_size);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    sweep: SweepArgs,
}

/// The peak of the bytes allocated above those live before, over one sweep of `samples` samples.
fn peak_of_sweep(dir: &Path, cfg: &Path, samples: u64) -> usize {
    let out = dir.join(format!("s{samples}"));
    let n = samples.to_string();
    let argv = ["sweep", "--config", cfg.to_str().unwrap(), "--samples", &n, "--seed", "1", "--threads", "2"];
    let args = Cli::try_parse_from(argv.iter().copied().chain(["--out", out.to_str().unwrap()])).unwrap().sweep;
    let before = LIVE.load(Ordering::SeqCst);
    PEAK.store(before, Ordering::SeqCst);
    sweep_with(&args, &mut SweepControl::default()).unwrap();
    let peak = PEAK.load(Ordering::SeqCst) - before;
    let csv = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    assert_eq!(csv.lines().count() as u64, samples + 1);
    eprintln!("{samples} samples: peak {peak} bytes above the start, samples.csv {} bytes", csv.len());
    peak
}

#[test]
fn ten_thousand_more_samples_add_less_than_a_megabyte() {
    let tmp = tempfile::tempdir().unwrap();
    // A cheap campaign (the paper's plant, 2 iterations at 10 ms steps: a fraction of a millisecond a sample).
    let cfg = tmp.path().join("cheap.toml");
    std::fs::write(&cfg, "[simulation]\niterations = 2\nstep_s = 0.01\n[controller]\nwait_periods = 1\n").unwrap();
    peak_of_sweep(tmp.path(), &cfg, 100); // the process's one-time allocations (presets, thread-locals)
    let small = peak_of_sweep(tmp.path(), &cfg, 1000);
    let large = peak_of_sweep(tmp.path(), &cfg, 11_000);
    let added = large.saturating_sub(small);
    eprintln!("10,000 more samples: {added} bytes more at the peak");
    assert!(added < 1 << 20, "10,000 more samples took {added} bytes more ({small} -> {large})");
}
