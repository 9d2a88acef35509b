//! The C interface called as C calls it (raw pointers, status codes), with the paper's simulated plant as
//! the caller's: every `unsafe` block of the crate is reached here (bad pointers refused, buffers cut, sizes
//! versioned, a panic in a step and in the real-time worker, concurrent use, a stop from another thread).

use std::ffi::{CStr, c_char};
use std::ptr::{null, null_mut};

use nmp_ilc::{LearningLaw, SampledController, SampledPlant};
use nmp_ilc_config::config::DynController;

use crate::handle::Info;
use crate::*;

type Handle = *mut NmpIlcController;

/// The controller of a preset (the test fails if it cannot be built).
fn preset(name: &str, real_time: bool) -> Handle {
    let name = std::ffi::CString::new(name).unwrap();
    let options = NmpIlcOptions { real_time: real_time as u32, ..nmp_ilc_default_options() };
    let mut h = null_mut();
    // SAFETY: a NUL-terminated name, options and out valid for the call.
    let status = unsafe { nmp_ilc_from_preset(name.as_ptr(), &options, &mut h) };
    assert_eq!(status, NmpIlcStatus::Ok, "{}", message(null()));
    assert!(!h.is_null());
    h
}

/// The last message of `h` (of this thread for NULL), asked for in two calls: its size, then the text.
fn message(h: *const NmpIlcController) -> String {
    // SAFETY: `h` is NULL or live; NULL buffer of length 0.
    let needed = unsafe { nmp_ilc_last_error(h, null_mut(), 0) };
    let mut buf = vec![0x55 as c_char; needed];
    // SAFETY: `buf` has `needed` bytes.
    let again = unsafe { nmp_ilc_last_error(h, buf.as_mut_ptr(), buf.len()) };
    assert_eq!(again, needed);
    // SAFETY: `nmp_ilc_last_error` NUL-terminated it within `needed` bytes.
    let text = unsafe { CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap().to_string();
    assert_eq!(text.len() + 1, needed);
    text
}

/// Steps `h` with `z`; returns the status and the input.
fn step(h: Handle, z: &[f64]) -> (NmpIlcStatus, f64) {
    let mut u = f64::NAN;
    // SAFETY: `z` and `u` valid for their lengths.
    let status = unsafe { nmp_ilc_step(h, z.as_ptr(), z.len(), &mut u, 1) };
    (status, u)
}

fn iteration(h: Handle) -> usize {
    let mut k = usize::MAX;
    // SAFETY: live handle, `k` writable.
    assert_eq!(unsafe { nmp_ilc_iteration(h, &mut k) }, NmpIlcStatus::Ok);
    k
}

fn learning(h: Handle) -> bool {
    let mut on = false;
    // SAFETY: live handle, `on` writable.
    assert_eq!(unsafe { nmp_ilc_is_learning(h, &mut on) }, NmpIlcStatus::Ok);
    on
}

fn stop_reason(h: Handle) -> (NmpIlcStopReason, NmpIlcStatus) {
    let (mut reason, mut outcome) = (NmpIlcStopReason::Budget, NmpIlcStatus::Error);
    // SAFETY: live handle, both writable.
    assert_eq!(unsafe { nmp_ilc_stop_reason(h, &mut reason, &mut outcome) }, NmpIlcStatus::Ok);
    (reason, outcome)
}

fn free(h: Handle) {
    // SAFETY: a live handle, freed once.
    assert_eq!(unsafe { nmp_ilc_free(h) }, NmpIlcStatus::Ok);
}

fn name_of(p: *const c_char) -> &'static str {
    // SAFETY: the name functions return static NUL-terminated strings.
    unsafe { CStr::from_ptr(p) }.to_str().unwrap()
}

/// Steps `h` against the paper's simulated plant for `samples` samples (or until `until` says stop), returning
/// the statuses that were not Ok with the sample they came at.
fn drive(h: Handle, samples: u64, mut until: impl FnMut(NmpIlcStatus) -> bool) -> Vec<(u64, NmpIlcStatus)> {
    let mut plant = nmp_ilc::CartPoleExperiment::paper().simulated_plant().unwrap();
    let mut failures = Vec::new();
    for sample in 0..samples {
        let (status, u) = step(h, plant.measurement());
        if status != NmpIlcStatus::Ok {
            failures.push((sample, status));
        }
        plant.hold(sample, &[u]).unwrap();
        if until(status) {
            break;
        }
        if sample % 2000 == 1999 {
            std::thread::yield_now();
        }
    }
    failures
}

#[test]
fn the_version_and_the_names_of_statuses_and_stop_reasons() {
    assert_eq!(nmp_ilc_abi_version(), NMP_ILC_ABI_VERSION);
    let o = nmp_ilc_default_options();
    assert_eq!((o.size as usize, o.real_time), (std::mem::size_of::<NmpIlcOptions>(), 0));
    // The stop reasons' names are the library's (summary.json's).
    let library = [
        (NmpIlcStopReason::Budget, nmp_ilc::StopReason::IterationBudget { iterations: 1 }.name()),
        (NmpIlcStopReason::Requested, nmp_ilc::StopReason::Requested { iterations: 1 }.name()),
    ];
    for (reason, name) in library {
        assert_eq!(name_of(nmp_ilc_stop_reason_name(reason as u32)), name);
    }
    let names: Vec<_> = (0..9).map(|r| name_of(nmp_ilc_stop_reason_name(r))).collect();
    assert_eq!(
        names,
        [
            "none",
            "budget",
            "converged",
            "left-design-region",
            "plant-failed",
            "diverged",
            "law-failed",
            "requested",
            "unknown"
        ]
    );
    assert_eq!(name_of(nmp_ilc_status_name(NmpIlcStatus::InUse as u32)), "in-use");
    assert_eq!(name_of(nmp_ilc_status_name(NmpIlcStatus::Interrupted as u32)), "interrupted");
    assert_eq!(name_of(nmp_ilc_status_name(7)), "unknown");
}

#[test]
fn null_pointers_are_bad_input_and_free_is_null_safe() {
    // SAFETY: NULL is what these calls test; every other pointer is valid for the call.
    unsafe {
        assert_eq!(nmp_ilc_free(null_mut()), NmpIlcStatus::Ok);
        let mut out = null_mut();
        assert_eq!(nmp_ilc_from_preset(null(), null(), &mut out), NmpIlcStatus::BadInput);
        assert!(out.is_null());
        assert_eq!(message(null()), "name must not be NULL");
        assert_eq!(nmp_ilc_from_preset(c"paper".as_ptr(), null(), null_mut()), NmpIlcStatus::BadInput);
        assert!(message(null()).contains("(out) must not be NULL"));
        assert_eq!(nmp_ilc_from_toml(null(), null(), null(), &mut out), NmpIlcStatus::BadInput);
        assert_eq!(message(null()), "toml must not be NULL");
        let z = [0.0; 4];
        let mut u = 0.0;
        assert_eq!(nmp_ilc_step(null_mut(), z.as_ptr(), 4, &mut u, 1), NmpIlcStatus::BadInput);
        assert_eq!(message(null()), "the controller handle is NULL");
        let mut h_ = 0.0;
        assert_eq!(nmp_ilc_control_period(null(), &mut h_), NmpIlcStatus::BadInput);
        assert_eq!(nmp_ilc_request_stop(null()), NmpIlcStatus::BadInput);
        assert_eq!(nmp_ilc_last_metrics(null(), null_mut()), NmpIlcStatus::BadInput);

        let h = preset("paper", false);
        assert_eq!(nmp_ilc_step(h, null(), 4, &mut u, 1), NmpIlcStatus::BadInput);
        assert!(message(h).contains("must not be NULL"));
        assert_eq!(nmp_ilc_step(h, z.as_ptr(), 4, null_mut(), 1), NmpIlcStatus::BadInput);
        assert_eq!(nmp_ilc_control_period(h, null_mut()), NmpIlcStatus::BadInput);
        assert_eq!(message(h), "out must be a valid, aligned pointer");
        assert_eq!(nmp_ilc_iteration(h, null_mut()), NmpIlcStatus::BadInput);
        assert_eq!(nmp_ilc_stop_reason(h, null_mut(), null_mut()), NmpIlcStatus::BadInput);
        assert_eq!(nmp_ilc_last_metrics(h, null_mut()), NmpIlcStatus::BadInput);
        // A misaligned measurement is refused, not read.
        let bytes = [0u8; 40];
        let misaligned = bytes.as_ptr().add(1 + bytes.as_ptr().align_offset(8)).cast::<f64>();
        assert_eq!(nmp_ilc_step(h, misaligned, 4, &mut u, 1), NmpIlcStatus::BadInput);
        assert!(message(h).contains("aligned"));
        let mut samples = 1;
        assert_eq!(nmp_ilc_samples_done(h, &mut samples), NmpIlcStatus::Ok);
        assert_eq!(samples, 0, "a refused step changes nothing");
        free(h);
    }
}

#[test]
fn a_bad_config_is_bad_input_naming_the_key_and_out_stays_null() {
    let mut out = 0x10 as Handle;
    // SAFETY: NUL-terminated strings, `out` writable.
    let status = unsafe { nmp_ilc_from_preset(c"no-such-preset".as_ptr(), null(), &mut out) };
    assert_eq!(status, NmpIlcStatus::BadInput);
    assert!(out.is_null());
    assert!(message(null()).contains("no-such-preset"), "{}", message(null()));

    // SAFETY: as above.
    let status = unsafe { nmp_ilc_from_toml(c"[simulation]\niterations = 0\n".as_ptr(), null(), null(), &mut out) };
    assert_eq!(status, NmpIlcStatus::BadInput);
    assert!(message(null()).contains("iterations"), "{}", message(null()));

    // Real time needs a wait period: refused naming wait_periods.
    let options = NmpIlcOptions { real_time: 1, ..nmp_ilc_default_options() };
    // SAFETY: as above.
    let status = unsafe { nmp_ilc_from_toml(c"[controller]\nwait_periods = 0\n".as_ptr(), null(), &options, &mut out) };
    assert_eq!(status, NmpIlcStatus::BadInput, "{}", message(null()));
    assert!(message(null()).contains("wait_periods"), "{}", message(null()));

    // Not UTF-8, and over the 1 MiB cap (its NUL looked for no further than the cap).
    // SAFETY: as above.
    let status = unsafe { nmp_ilc_from_toml(c"a = \"\xff\"".as_ptr(), null(), null(), &mut out) };
    assert_eq!(status, NmpIlcStatus::BadInput);
    assert_eq!(message(null()), "toml is not UTF-8 (at byte 5)");
    let mut big = vec![b'#'; (1 << 20) + 1];
    big.push(0);
    // SAFETY: `big` is NUL-terminated.
    let status = unsafe { nmp_ilc_from_toml(big.as_ptr().cast(), null(), null(), &mut out) };
    assert_eq!(status, NmpIlcStatus::BadInput);
    assert_eq!(message(null()), "toml is over its cap of 1048576 bytes");

    // Options: a size below the size field's is refused; a smaller (older) size leaves the later fields at
    // their defaults, whatever the bytes past it hold.
    let bad = NmpIlcOptions { size: 0, real_time: 0 };
    // SAFETY: as above.
    let status = unsafe { nmp_ilc_from_preset(c"paper".as_ptr(), &bad, &mut out) };
    assert_eq!(status, NmpIlcStatus::BadInput);
    assert!(message(null()).contains("options->size = 0"));
    let old = NmpIlcOptions { size: 4, real_time: 1 };
    // SAFETY: as above.
    let status = unsafe { nmp_ilc_from_preset(c"paper".as_ptr(), &old, &mut out) };
    assert_eq!(status, NmpIlcStatus::Ok);
    let mut real_time = true;
    // SAFETY: live handle.
    assert_eq!(unsafe { nmp_ilc_is_real_time(out, &mut real_time) }, NmpIlcStatus::Ok);
    assert!(!real_time, "real_time lies past size = 4");
    free(out);
}

#[test]
fn an_external_plant_is_refused_and_a_rig_keeps_only_its_input_limit() {
    let mut out = null_mut();
    let toml = c"[plant]\nmodel = \"external\"\ncommand = [\"python3\", \"plant.py\"]\n";
    // SAFETY: NUL-terminated strings, `out` writable.
    let status = unsafe { nmp_ilc_from_toml(toml.as_ptr(), null(), null(), &mut out) };
    assert_eq!(status, NmpIlcStatus::BadInput, "{}", message(null()));
    assert!(message(null()).starts_with("[plant] model = \"external\""), "{}", message(null()));
    assert!(out.is_null());
    // The ip02 rig (delay, quantization, differenced rates): the controller is built without its plant-side
    // effects, as `run --plant-command` builds it.
    let h = preset("ip02", false);
    let mut n = 0;
    // SAFETY: live handle.
    assert_eq!(unsafe { nmp_ilc_state_dim(h, &mut n) }, NmpIlcStatus::Ok);
    assert_eq!(n, 4);
    free(h);
}

#[test]
fn dimensions_and_names_are_copied_with_the_length_they_need() {
    let h = preset("pvtol", false);
    let (mut n, mut m, mut samples, mut period) = (0, 0, 0, 0.0);
    // SAFETY: live handle, outputs writable.
    unsafe {
        assert_eq!(nmp_ilc_state_dim(h, &mut n), NmpIlcStatus::Ok);
        assert_eq!(nmp_ilc_input_dim(h, &mut m), NmpIlcStatus::Ok);
        assert_eq!(nmp_ilc_samples_per_period(h, &mut samples), NmpIlcStatus::Ok);
        assert_eq!(nmp_ilc_control_period(h, &mut period), NmpIlcStatus::Ok);
    }
    let setup = nmp_ilc_config::config::preset("pvtol").unwrap();
    assert_eq!((n, m), (setup.state_names().len(), 2));
    let (want_samples, want_period) = (setup.reference.period_s / setup.simulation.step_s, setup.simulation.step_s);
    assert_eq!(samples, want_samples.round() as usize);
    assert!((period - want_period).abs() <= 1e-15 * want_period);
    let names =
        |f: unsafe extern "C" fn(*const NmpIlcController, usize, *mut c_char, usize, *mut usize) -> NmpIlcStatus,
         count: usize| {
            (0..count)
                .map(|i| {
                    let mut needed = 0;
                    // SAFETY: live handle, NULL buffer of length 0, `needed` writable.
                    assert_eq!(unsafe { f(h, i, null_mut(), 0, &mut needed) }, NmpIlcStatus::Ok);
                    let mut buf = vec![1 as c_char; needed];
                    // SAFETY: `buf` has `needed` bytes.
                    assert_eq!(unsafe { f(h, i, buf.as_mut_ptr(), needed, null_mut()) }, NmpIlcStatus::Ok);
                    // SAFETY: NUL-terminated within `needed`.
                    unsafe { CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap().to_string()
                })
                .collect::<Vec<_>>()
        };
    assert_eq!(names(nmp_ilc_state_name, n), setup.state_names());
    assert_eq!(names(nmp_ilc_input_name, m), nmp_ilc_config::report::plant_labels(&setup).input_names);
    // A buffer too small: cut, NUL-terminated, the length needed returned.
    let mut buf = [1 as c_char; 3];
    let mut needed = 0;
    let first = &setup.state_names()[0];
    // SAFETY: `buf` has 3 bytes.
    assert_eq!(unsafe { nmp_ilc_state_name(h, 0, buf.as_mut_ptr(), 3, &mut needed) }, NmpIlcStatus::Ok);
    assert_eq!(needed, first.len() + 1);
    // SAFETY: NUL-terminated within 3 bytes.
    assert_eq!(unsafe { CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap(), &first[..2.min(first.len())]);
    // Out of range: bad input naming the count.
    // SAFETY: as above.
    assert_eq!(unsafe { nmp_ilc_input_name(h, 2, buf.as_mut_ptr(), 3, &mut needed) }, NmpIlcStatus::BadInput);
    assert_eq!(message(h), "input index 2 out of range: there are 2");
    // The message cut at a character boundary: "é" (2 bytes) does not fit in 2 bytes with its NUL.
    let mut two = [1 as c_char; 2];
    // SAFETY: `two` has 2 bytes.
    assert_eq!(unsafe { crate::handle::copy_message("é", two.as_mut_ptr(), 2) }, 3);
    assert_eq!(two[0], 0);
    free(h);
}

#[test]
fn a_wrong_length_is_bad_input_and_changes_nothing() {
    let h = preset("paper", false);
    let z = [0.0; 5];
    let mut u = [7.0; 2];
    // SAFETY: `z` has 5 values, `u` 2.
    assert_eq!(unsafe { nmp_ilc_step(h, z.as_ptr(), 5, u.as_mut_ptr(), 1) }, NmpIlcStatus::BadInput);
    assert_eq!(
        message(h),
        "nmp_ilc_step: the measurement has n = 5 values and the input m = 1; the controller takes 4 and gives 1"
    );
    // SAFETY: as above.
    assert_eq!(unsafe { nmp_ilc_step(h, z.as_ptr(), 4, u.as_mut_ptr(), 2) }, NmpIlcStatus::BadInput);
    assert_eq!(u.map(f64::to_bits), [7f64.to_bits(); 2], "nothing written");
    let mut samples = 1;
    // SAFETY: live handle.
    assert_eq!(unsafe { nmp_ilc_samples_done(h, &mut samples) }, NmpIlcStatus::Ok);
    assert_eq!(samples, 0);
    free(h);
}

#[test]
fn metrics_follow_the_callers_size_and_match_the_library() {
    let h = preset("paper", false);
    let mut metrics = NmpIlcMetrics { size: std::mem::size_of::<NmpIlcMetrics>() as u32, ..zero_metrics() };
    // SAFETY: live handle, `metrics` of its size.
    assert_eq!(unsafe { nmp_ilc_last_metrics(h, &mut metrics) }, NmpIlcStatus::BadInput);
    assert_eq!(message(h), "nmp_ilc_last_metrics: no iteration has completed yet");
    // Two iterations (n_k = 2 wait periods + 1 recorded each), synchronously.
    drive(h, 2 * 3 * 2000, |_| false);
    assert_eq!(iteration(h), 2);
    // SAFETY: as above.
    assert_eq!(unsafe { nmp_ilc_last_metrics(h, &mut metrics) }, NmpIlcStatus::Ok);
    // The library's own run of two iterations.
    let mut setup = nmp_ilc_config::config::preset("paper").unwrap();
    setup.simulation.iterations = 2;
    let report = setup.run(&mut nmp_ilc::NoObserver).unwrap();
    assert_eq!(metrics, NmpIlcMetrics::of(&report.iterations[1]));
    assert_eq!((metrics.iteration, metrics.channels), (1, 1));
    // An older, smaller struct: only its bytes are written, `size` says how many.
    let mut old = NmpIlcMetrics { size: 24, ..zero_metrics() };
    old.psi_rms = -1.0;
    // SAFETY: `old` is larger than the 24 bytes written.
    assert_eq!(unsafe { nmp_ilc_last_metrics(h, &mut old) }, NmpIlcStatus::Ok);
    assert_eq!((old.size, old.iteration, old.error_rms), (24, 1, metrics.error_rms));
    assert_eq!(old.redefined_error_rms.to_bits(), 0f64.to_bits(), "past the 24 bytes: untouched");
    assert_eq!(old.psi_rms.to_bits(), (-1f64).to_bits());
    let mut tiny = NmpIlcMetrics { size: 3, ..zero_metrics() };
    // SAFETY: as above.
    assert_eq!(unsafe { nmp_ilc_last_metrics(h, &mut tiny) }, NmpIlcStatus::BadInput);
    assert!(message(h).contains("out->size = 3"));
    free(h);
}

fn zero_metrics() -> NmpIlcMetrics {
    NmpIlcMetrics {
        size: 0,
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
fn a_measurement_out_of_range_is_diverged_with_the_last_finite_input() {
    let h = preset("paper", false);
    let z = [0.13, -0.13, -0.1, 0.2];
    let (status, u0) = step(h, &z);
    assert_eq!(status, NmpIlcStatus::Ok);
    assert!(u0.is_finite() && u0 != 0.0);
    let (status, u) = step(h, &[1e308, 0.0, 0.0, 0.0]);
    assert_eq!(status, NmpIlcStatus::Diverged, "{}", message(h));
    assert_eq!(u.to_bits(), u0.to_bits(), "the last finite input to hold");
    assert!(!learning(h));
    assert_eq!(stop_reason(h), (NmpIlcStopReason::LeftDesignRegion, NmpIlcStatus::Diverged));
    assert!(message(h).starts_with("left-design-region: iteration 0: "), "{}", message(h));
    free(h);
}

#[test]
fn a_second_call_while_one_runs_is_in_use_from_any_thread_and_request_stop_is_not() {
    let h = preset("paper", false);
    let z = [0.13, -0.13, -0.1, 0.2];
    let address = h as usize;
    // SAFETY: `h` is live for the whole test.
    let handle = unsafe { &*h };
    // Hold the handle as a call does, and call again meanwhile: the same thread, then another.
    let status = handle.with(|_, _| {
        assert_eq!(step(h, &z).0, NmpIlcStatus::InUse);
        assert_eq!(message(h), crate::handle::IN_USE);
        std::thread::scope(|s| {
            s.spawn(|| {
                let h = address as Handle;
                assert_eq!(step(h, &z).0, NmpIlcStatus::InUse);
                let mut k = 0;
                // SAFETY: live handle.
                assert_eq!(unsafe { nmp_ilc_iteration(h, &mut k) }, NmpIlcStatus::InUse);
                // What never changes, and the stop, from any thread while the handle is in use.
                let mut n = 0;
                // SAFETY: live handle.
                assert_eq!(unsafe { nmp_ilc_state_dim(h, &mut n) }, NmpIlcStatus::Ok);
                assert_eq!(n, 4);
                // SAFETY: live handle.
                assert_eq!(unsafe { nmp_ilc_request_stop(h) }, NmpIlcStatus::Ok);
                // SAFETY: live handle, in use: not freed.
                assert_eq!(unsafe { nmp_ilc_free(h) }, NmpIlcStatus::InUse);
            });
        });
        Ok(())
    });
    assert_eq!(status, NmpIlcStatus::Ok);
    // The handle is free again; the stop asked for meanwhile ends learning at the iteration's boundary: the
    // iteration running (n_k = 2 wait periods and the recorded one) completes, no other starts.
    assert!(learning(h));
    drive(h, 3 * 2000 - 1, |_| false);
    assert!(learning(h));
    drive(h, 1, |_| false);
    assert!(!learning(h));
    assert_eq!(stop_reason(h), (NmpIlcStopReason::Requested, NmpIlcStatus::Interrupted));
    assert_eq!(iteration(h), 1);
    // Steps go on applying v after the stop.
    assert_eq!(step(h, &z).0, NmpIlcStatus::Ok);
    free(h);
}

#[test]
fn the_paper_run_through_the_interface_is_the_librarys() {
    let h = preset("paper", false);
    let mut metrics = Vec::new();
    let mut plant = nmp_ilc::CartPoleExperiment::paper().simulated_plant().unwrap();
    let mut sample = 0;
    while learning(h) {
        let (status, u) = step(h, plant.measurement());
        assert_eq!(status, NmpIlcStatus::Ok);
        plant.hold(sample, &[u]).unwrap();
        sample += 1;
        if iteration(h) > metrics.len() {
            let mut m = NmpIlcMetrics { size: std::mem::size_of::<NmpIlcMetrics>() as u32, ..zero_metrics() };
            // SAFETY: live handle, `m` of its size.
            assert_eq!(unsafe { nmp_ilc_last_metrics(h, &mut m) }, NmpIlcStatus::Ok);
            metrics.push(m);
        }
    }
    assert_eq!(stop_reason(h), (NmpIlcStopReason::Budget, NmpIlcStatus::Ok));
    let report = nmp_ilc_config::config::preset("paper").unwrap().run(&mut nmp_ilc::NoObserver).unwrap();
    let want: Vec<_> = report.iterations.iter().map(NmpIlcMetrics::of).collect();
    assert_eq!(metrics, want, "bit for bit");
    free(h);
}

/// The paper's controller side, inversion and loop settings, with `law`; the controller side panics at
/// sample `panic_at`.
fn paper_controller(law: Box<dyn LearningLaw + Send>, panic_at: Option<u64>) -> DynController {
    let g = nmp_ilc::CartPoleExperiment::paper().general().unwrap();
    let feedback = g.sampled_controller().unwrap();
    let design = feedback.controller().design();
    let mut inversion = design.inversion();
    inversion.prepare(feedback.step_s()).unwrap();
    let map = (design.b0(), design.rho());
    let side: Box<dyn SampledController + Send> =
        Box::new(PanicAt { inner: feedback, at: panic_at.unwrap_or(u64::MAX) });
    let inversion: Box<dyn nmp_ilc::StableInversion + Send> = Box::new(inversion);
    nmp_ilc::LearningController::new(side, law, inversion, map, g.loop_settings()).unwrap()
}

/// A handle for `controller` (as `build` makes one).
fn handle_of(controller: DynController, real_time: bool) -> Handle {
    let info = Info {
        control_period_s: controller.control_period_s(),
        samples_per_period: controller.samples_per_period(),
        state_dim: controller.state_dim(),
        input_dim: controller.channels(),
        state_names: vec![],
        input_names: vec![],
        real_time,
    };
    Box::into_raw(NmpIlcController::new(controller, info))
}

struct PanicAt<C> {
    inner: C,
    at: u64,
}

impl<C: SampledController> SampledController for PanicAt<C> {
    fn samples_per_period(&self) -> usize {
        self.inner.samples_per_period()
    }
    fn step_s(&self) -> f64 {
        self.inner.step_s()
    }
    fn state_dim(&self) -> usize {
        self.inner.state_dim()
    }
    fn evaluate(&mut self, sample: u64, z: &[f64], v: &[f64], out: &mut nmp_ilc::Sample) -> nmp_ilc::Result<()> {
        assert!(sample != self.at, "a deliberate panic at sample {sample}");
        self.inner.evaluate(sample, z, v, out)
    }
}

/// A law whose update panics (on the real-time worker's thread, in real-time mode).
struct PanickingLaw;

impl LearningLaw for PanickingLaw {
    fn name(&self) -> &'static str {
        "panicking"
    }
    fn update(
        &mut self,
        _: &nmp_ilc::LearningContext,
        _: &nmp_ilc::IterationData<'_>,
        _: &mut [f64],
    ) -> nmp_ilc::Result<()> {
        panic!("a deliberate panic in the law's update")
    }
}

#[test]
fn a_panic_in_a_step_is_returned_and_the_handle_refuses_every_call_after() {
    let law = Box::new(nmp_ilc::PaperLaw::new(-8.0).unwrap());
    let h = handle_of(paper_controller(law, Some(5)), false);
    let failures = drive(h, 10, |_| false);
    // The panic at sample 5, then every step refused with the same status.
    assert_eq!(failures, (5..10).map(|s| (s, NmpIlcStatus::Panic)).collect::<Vec<_>>());
    assert_eq!(message(h), "nmp-ilc panicked: a deliberate panic at sample 5 (the controller is unusable; free it)");
    let mut k = 0;
    // SAFETY: live handle.
    assert_eq!(unsafe { nmp_ilc_iteration(h, &mut k) }, NmpIlcStatus::Panic);
    free(h);
}

#[test]
fn the_real_time_workers_panic_comes_back_from_the_next_step() {
    let controller = paper_controller(Box::new(PanickingLaw), None).real_time().unwrap();
    let h = handle_of(controller, true);
    // Until the step that meets the worker's end (a bound far beyond any machine's scheduling delay).
    let failures = drive(h, 10_000_000, |status| status == NmpIlcStatus::Panic);
    assert_eq!(failures.len(), 1, "{failures:?}");
    let (sample, status) = failures[0];
    assert_eq!(status, NmpIlcStatus::Panic);
    // Iteration 0 is recorded in the third period (n_k = 2): its update goes to the worker at its end.
    assert!(sample >= 3 * 2000, "met at sample {sample}");
    assert!(message(h).contains("update worker"), "{}", message(h));
    // Learning has stopped as a failed law; the handle goes on.
    assert!(!learning(h));
    assert_eq!(stop_reason(h), (NmpIlcStopReason::LawFailed, NmpIlcStatus::Panic));
    assert!(drive(h, 100, |_| false).is_empty(), "steps go on after the worker's panic");
    free(h);
}

#[test]
fn every_preset_builds_with_a_name_for_each_state_and_input() {
    for &name in nmp_ilc_config::config::PRESETS {
        let h = preset(name, false);
        let (mut n, mut m) = (0, 0);
        // SAFETY: live handle, outputs writable.
        unsafe {
            assert_eq!(nmp_ilc_state_dim(h, &mut n), NmpIlcStatus::Ok);
            assert_eq!(nmp_ilc_input_dim(h, &mut m), NmpIlcStatus::Ok);
        }
        // SAFETY: a live handle, so its info is readable.
        let info = unsafe { &(*h).info };
        assert_eq!((info.state_names.len(), info.input_names.len()), (n, m), "{name}");
        assert!(info.state_names.iter().chain(&info.input_names).all(|s| !s.is_empty()), "{name}");
        free(h);
    }
}
