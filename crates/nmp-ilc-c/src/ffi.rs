//! The functions of `nmp_ilc.h`.

use std::ffi::c_char;

use nmp_ilc_config::config::{self, Setup};
use nmp_ilc_config::files::InputKind;

use crate::handle::{self, Fail, Info, Outcome, copy_message, handle, without_handle};
use crate::{NMP_ILC_ABI_VERSION, NmpIlcController, NmpIlcMetrics, NmpIlcOptions, NmpIlcStatus, NmpIlcStopReason};

/// The interface version of the library loaded, [`NMP_ILC_ABI_VERSION`] of its build: compare it with the
/// header's `NMP_ILC_ABI_VERSION` before anything else.
#[unsafe(no_mangle)]
pub extern "C" fn nmp_ilc_abi_version() -> u32 {
    NMP_ILC_ABI_VERSION
}

/// The default options (synchronous updates), with `size` set to this version's `sizeof(NmpIlcOptions)`.
#[unsafe(no_mangle)]
pub extern "C" fn nmp_ilc_default_options() -> NmpIlcOptions {
    NmpIlcOptions { size: std::mem::size_of::<NmpIlcOptions>() as u32, real_time: 0 }
}

/// Builds the controller of the preset `name` (`paper`, `paper-fig9`, `furuta`, `pvtol`, ...: the presets of
/// `nmp-ilc run --help`) into `*out`. `options` may be NULL (the defaults).
///
/// Returns [`NmpIlcStatus::BadInput`] for a NULL `name` or `out`, an unknown preset, or options refused (the
/// message through `nmp_ilc_last_error(NULL, ..)`); `*out` is set to NULL on every failure.
///
/// # Safety
/// `name` is NULL or a NUL-terminated string; `options` is NULL or points to an `NmpIlcOptions` whose `size`
/// bytes are readable; `out` is NULL or valid for writing a pointer.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_from_preset(
    name: *const c_char,
    options: *const NmpIlcOptions,
    out: *mut *mut NmpIlcController,
) -> NmpIlcStatus {
    let make = || {
        // SAFETY: the caller guarantees `name` is NULL or NUL-terminated.
        let name = unsafe { c_text(name, "name", 256) }?;
        let setup = config::preset(name).map_err(config_fail)?;
        config::validate(&setup).map_err(config_fail)?;
        // SAFETY: the caller guarantees `options` is NULL or readable for its `size` bytes.
        let options = unsafe { read_options(options) }?;
        build(setup, options)
    };
    // SAFETY: the caller guarantees `out` is NULL or writable.
    unsafe { create(out, make) }
}

/// Builds the controller of a TOML config (the text of a config file, at most 1 MiB) over the preset `preset`
/// (NULL: `paper`), as `nmp-ilc run --config` reads it, into `*out`. The config's `[plant]` is the nominal
/// model of the design; the true plant is the caller's (as with `nmp-ilc run --plant-command`): an `external`
/// plant is refused, and of `[rig]` only the input limits apply (the delay, quantization, noise and rate
/// estimate are the caller's rig's own). File paths in the config are relative to the working folder.
///
/// Returns [`NmpIlcStatus::BadInput`] for a NULL argument, text that is not UTF-8 or over 1 MiB, a config
/// refused (the message names the key, through `nmp_ilc_last_error(NULL, ..)`); `*out` is NULL on every
/// failure.
///
/// # Safety
/// `toml` and `preset` are NULL or NUL-terminated strings; `options` and `out` as for
/// [`nmp_ilc_from_preset`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_from_toml(
    toml: *const c_char,
    preset: *const c_char,
    options: *const NmpIlcOptions,
    out: *mut *mut NmpIlcController,
) -> NmpIlcStatus {
    let make = || {
        let cap = InputKind::Config.max_bytes() as usize;
        // SAFETY: the caller guarantees `toml` is NULL or NUL-terminated.
        let text = unsafe { c_text(toml, "toml", cap) }?;
        let preset = if preset.is_null() {
            "paper"
        } else {
            // SAFETY: the caller guarantees `preset` is NULL or NUL-terminated (not NULL here).
            unsafe { c_text(preset, "preset", 256) }?
        };
        let base = config::preset(preset).map_err(config_fail)?;
        let setup = config::load(text, "<toml>", &base).map_err(config_fail)?;
        // SAFETY: the caller guarantees `options` is NULL or readable for its `size` bytes.
        let options = unsafe { read_options(options) }?;
        build(setup, options)
    };
    // SAFETY: the caller guarantees `out` is NULL or writable.
    unsafe { create(out, make) }
}

/// Frees a controller (joining the real-time worker). NULL is a no-op ([`NmpIlcStatus::Ok`]).
/// [`NmpIlcStatus::InUse`] if another thread is in a call on it now: nothing is freed.
///
/// # Safety
/// `h` is NULL or a handle from `nmp_ilc_from_*` not yet freed; no other thread uses it after this returns
/// [`NmpIlcStatus::Ok`] (not even `nmp_ilc_request_stop`).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_free(h: *mut NmpIlcController) -> NmpIlcStatus {
    if h.is_null() {
        return NmpIlcStatus::Ok;
    }
    // SAFETY: the caller guarantees `h` is a live handle; only a shared reference is made here.
    if !unsafe { &*h }.take_for_free() {
        return NmpIlcStatus::InUse;
    }
    // SAFETY: `h` came from `Box::into_raw` in `create` and is freed once: the busy flag, taken for good
    // above, keeps every other call out, and the caller promises no later use.
    let boxed = unsafe { Box::from_raw(h) };
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || drop(boxed))) {
        Ok(()) => NmpIlcStatus::Ok,
        Err(payload) => {
            handle::set_thread_message(&handle::panic_message(payload.as_ref()));
            NmpIlcStatus::Panic
        }
    }
}

/// Copies the message of the handle's last failure (for a NULL `h`: of this thread's last call that failed
/// without a handle, e.g. a creation) into `buf`, NUL-terminated, cut to `len` bytes (at a UTF-8 character
/// boundary); returns the bytes the whole message needs with its NUL (1 for no message). `buf` may be NULL
/// with `len` 0 to ask for the size. While another thread uses the handle, the message is that it is in use.
/// A stop for an error (see [`nmp_ilc_stop_reason`]) is kept as the message too.
///
/// # Safety
/// `h` is NULL or a live handle; `buf` is NULL or valid for writing `len` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_last_error(h: *const NmpIlcController, buf: *mut c_char, len: usize) -> usize {
    let copy = |message: &str| {
        // SAFETY: the caller guarantees `buf` is NULL or valid for `len` bytes.
        unsafe { copy_message(message, buf, len) }
    };
    if h.is_null() {
        return handle::with_thread_message(copy);
    }
    // SAFETY: the caller guarantees `h` is a live handle (not NULL here).
    let h = unsafe { &*h };
    h.with_message(copy)
}

/// The control period h \[s\] (the sample time of the caller's loop: `[simulation] step_s`).
///
/// # Safety
/// `h` is NULL or a live handle; `out` is NULL or valid for writing.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_control_period(h: *const NmpIlcController, out: *mut f64) -> NmpIlcStatus {
    // SAFETY: the caller's guarantees.
    unsafe { get(h, out, |i| i.control_period_s) }
}

/// The samples per period N of the reference.
///
/// # Safety
/// As [`nmp_ilc_control_period`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_samples_per_period(h: *const NmpIlcController, out: *mut usize) -> NmpIlcStatus {
    // SAFETY: the caller's guarantees.
    unsafe { get(h, out, |i| i.samples_per_period) }
}

/// The size n of the measurement [`nmp_ilc_step`] takes (the nominal model's state).
///
/// # Safety
/// As [`nmp_ilc_control_period`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_state_dim(h: *const NmpIlcController, out: *mut usize) -> NmpIlcStatus {
    // SAFETY: the caller's guarantees.
    unsafe { get(h, out, |i| i.state_dim) }
}

/// The number m of inputs [`nmp_ilc_step`] returns (1 for a single-input plant).
///
/// # Safety
/// As [`nmp_ilc_control_period`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_input_dim(h: *const NmpIlcController, out: *mut usize) -> NmpIlcStatus {
    // SAFETY: the caller's guarantees.
    unsafe { get(h, out, |i| i.input_dim) }
}

/// Whether the controller runs its updates on a worker thread (real-time mode).
///
/// # Safety
/// As [`nmp_ilc_control_period`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_is_real_time(h: *const NmpIlcController, out: *mut bool) -> NmpIlcStatus {
    // SAFETY: the caller's guarantees.
    unsafe { get(h, out, |i| i.real_time) }
}

/// Copies the name of state `index` (< state dimension, in the order of the measurement) into `buf` as
/// [`nmp_ilc_last_error`] copies, and the bytes it needs with its NUL into `*needed` (if not NULL).
/// [`NmpIlcStatus::BadInput`] for an index out of range.
///
/// # Safety
/// `h` is NULL or a live handle; `buf` is NULL or valid for writing `len` bytes; `needed` is NULL or valid for
/// writing.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_state_name(
    h: *const NmpIlcController,
    index: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> NmpIlcStatus {
    // SAFETY: the caller's guarantees.
    unsafe { name(h, index, buf, len, needed, "state", |i| &i.state_names) }
}

/// The name of input `index` (< input dimension), as [`nmp_ilc_state_name`].
///
/// # Safety
/// As [`nmp_ilc_state_name`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_input_name(
    h: *const NmpIlcController,
    index: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> NmpIlcStatus {
    // SAFETY: the caller's guarantees.
    unsafe { name(h, index, buf, len, needed, "input", |i| &i.input_names) }
}

/// One control period: `measurement` (`n` = state dimension values) is the state measured now; writes the
/// input to hold until the next call into `input` (`m` = input dimension values). Never allocates on success.
/// In synchronous mode the step that closes the recorded period runs the inversion and the law's update.
///
/// - [`NmpIlcStatus::BadInput`]: a NULL or misaligned pointer, or `n` or `m` not the dimensions; nothing
///   changes and nothing is written.
/// - [`NmpIlcStatus::Diverged`]: the measurement left the design region or the input would not be finite;
///   learning stops, `input` holds the last finite input (zero before the first).
/// - [`NmpIlcStatus::Panic`]: a panic in this step (the handle is unusable), or the real-time worker's panic
///   met by this step (learning has stopped, `input` holds this step's input, the handle goes on).
///
/// After learning stops (budget, convergence, a stop), steps go on applying the last feedforward with
/// [`NmpIlcStatus::Ok`]: check [`nmp_ilc_is_learning`].
///
/// # Safety
/// `h` is NULL or a live handle; `measurement` is NULL or valid for reading `n` doubles; `input` is NULL or
/// valid for writing `m` doubles (the two may overlap).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_step(
    h: *mut NmpIlcController,
    measurement: *const f64,
    n: usize,
    input: *mut f64,
    m: usize,
) -> NmpIlcStatus {
    // SAFETY: the caller guarantees `h` is NULL or live.
    let h = match unsafe { handle(h) } {
        Ok(h) => h,
        Err(status) => return status,
    };
    h.with(|inner, info| {
        if measurement.is_null() || input.is_null() {
            return Err(Fail::bad("nmp_ilc_step: measurement and input must not be NULL"));
        }
        if !measurement.is_aligned() || !input.is_aligned() {
            return Err(Fail::bad("nmp_ilc_step: measurement and input must be aligned for double"));
        }
        if n != info.state_dim || m != info.input_dim {
            return Err(Fail::bad(format!(
                "nmp_ilc_step: the measurement has n = {n} values and the input m = {m}; the controller takes \
                 {} and gives {}",
                info.state_dim, info.input_dim
            )));
        }
        // SAFETY: not NULL, aligned, and the caller guarantees `n` readable doubles; the slice is not used
        // after `step` returns, before `input` is written.
        let z = unsafe { std::slice::from_raw_parts(measurement, n) };
        inner.step(z, |u| {
            // SAFETY: not NULL, aligned, valid for `m` doubles (the caller's guarantee), and `u` has m values
            // (the controller's channels, checked above); `u` is the controller's own buffer, not the caller's.
            unsafe { std::ptr::copy_nonoverlapping(u.as_ptr(), input, m.min(u.len())) }
        })
    })
}

/// The learning iterations completed so far.
///
/// # Safety
/// As [`nmp_ilc_control_period`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_iteration(h: *const NmpIlcController, out: *mut usize) -> NmpIlcStatus {
    // SAFETY: the caller's guarantees.
    unsafe { read(h, out, |inner| inner.controller.iteration()) }
}

/// The samples stepped so far.
///
/// # Safety
/// As [`nmp_ilc_control_period`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_samples_done(h: *const NmpIlcController, out: *mut u64) -> NmpIlcStatus {
    // SAFETY: the caller's guarantees.
    unsafe { read(h, out, |inner| inner.controller.samples_done()) }
}

/// Whether learning goes on (after it stops, steps go on applying the last feedforward).
///
/// # Safety
/// As [`nmp_ilc_control_period`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_is_learning(h: *const NmpIlcController, out: *mut bool) -> NmpIlcStatus {
    // SAFETY: the caller's guarantees.
    unsafe { read(h, out, |inner| inner.controller.is_learning()) }
}

/// Why learning stopped ([`NmpIlcStopReason::None`] while it goes on) into `*reason`, and into `*outcome`
/// (if not NULL) the status the stop maps to, as `nmp-ilc run`'s exit code does: [`NmpIlcStatus::Ok`] for
/// none, the budget and convergence, [`NmpIlcStatus::Diverged`] for leaving the design region, divergence and
/// a failed law, [`NmpIlcStatus::PlantFailed`], [`NmpIlcStatus::Interrupted`] for a requested stop,
/// [`NmpIlcStatus::Panic`] for the real-time worker's panic. A stop for an error keeps its message
/// (`nmp_ilc_last_error`).
///
/// # Safety
/// `h` is NULL or a live handle; `reason` is NULL or valid for writing; `outcome` is NULL or valid for writing.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_stop_reason(
    h: *const NmpIlcController,
    reason: *mut NmpIlcStopReason,
    outcome: *mut NmpIlcStatus,
) -> NmpIlcStatus {
    // SAFETY: the caller guarantees `h` is NULL or live.
    let h = match unsafe { handle(h) } {
        Ok(h) => h,
        Err(status) => return status,
    };
    h.with(|inner, _| {
        let (kind, status) = inner.stop_reason();
        // SAFETY: the caller guarantees `reason` is NULL or valid for writing.
        unsafe { put(reason, kind, "reason") }?;
        if !outcome.is_null() {
            // SAFETY: the caller guarantees `outcome` is NULL or valid for writing (not NULL here).
            unsafe { put(outcome, status, "outcome") }?;
        }
        Ok(())
    })
}

/// The name of a stop reason as summary.json writes it (`budget`, `converged`, `left-design-region`,
/// `plant-failed`, `diverged`, `law-failed`, `requested`; `none` for [`NmpIlcStopReason::None`], `unknown`
/// for a value that is none of them): a static NUL-terminated string, never NULL.
#[unsafe(no_mangle)]
pub extern "C" fn nmp_ilc_stop_reason_name(reason: u32) -> *const c_char {
    let name: &'static std::ffi::CStr = match reason {
        0 => c"none",
        1 => c"budget",
        2 => c"converged",
        3 => c"left-design-region",
        4 => c"plant-failed",
        5 => c"diverged",
        6 => c"law-failed",
        7 => c"requested",
        _ => c"unknown",
    };
    name.as_ptr()
}

/// The name of a status (`ok`, `error`, `bad-input`, `diverged`, `plant-failed`, `in-use`, `panic`,
/// `interrupted`; `unknown` for another value): a static NUL-terminated string, never NULL.
#[unsafe(no_mangle)]
pub extern "C" fn nmp_ilc_status_name(status: u32) -> *const c_char {
    let name: &'static std::ffi::CStr = match status {
        0 => c"ok",
        1 => c"error",
        2 => c"bad-input",
        3 => c"diverged",
        4 => c"plant-failed",
        5 => c"in-use",
        6 => c"panic",
        130 => c"interrupted",
        _ => c"unknown",
    };
    name.as_ptr()
}

/// The metrics of the last completed iteration into `*out`, whose `size` the caller sets to
/// `sizeof(NmpIlcMetrics)` (at least 4): the fields that fit in `size` bytes are written and `size` is set to
/// the bytes written. [`NmpIlcStatus::BadInput`] before the first iteration completes, or for a NULL `out` or
/// a `size` below 4 (nothing written).
///
/// # Safety
/// `h` is NULL or a live handle; `out` is NULL or valid for reading and writing `out->size` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_last_metrics(h: *const NmpIlcController, out: *mut NmpIlcMetrics) -> NmpIlcStatus {
    // SAFETY: the caller guarantees `h` is NULL or live.
    let h = match unsafe { handle(h) } {
        Ok(h) => h,
        Err(status) => return status,
    };
    h.with(|inner, _| {
        if out.is_null() || !out.is_aligned() {
            return Err(Fail::bad("nmp_ilc_last_metrics: out must be a valid NmpIlcMetrics pointer"));
        }
        // SAFETY: `out` is not NULL and aligned, and `size` (a u32) is its first field, which the caller
        // guarantees readable.
        let size = unsafe { out.cast::<u32>().read() } as usize;
        if size < 4 {
            return Err(Fail::bad(format!(
                "nmp_ilc_last_metrics: out->size = {size}; set it to sizeof(NmpIlcMetrics) = {}",
                std::mem::size_of::<NmpIlcMetrics>()
            )));
        }
        let Some(mut metrics) = inner.last_metrics() else {
            return Err(Fail::bad("nmp_ilc_last_metrics: no iteration has completed yet"));
        };
        let written = size.min(std::mem::size_of::<NmpIlcMetrics>());
        metrics.size = written as u32;
        // SAFETY: `metrics` is a local struct without padding (u32, u32, then 8-byte fields); `written` is at
        // most its size and at most `out->size`, the bytes the caller guarantees writable.
        unsafe {
            std::ptr::copy_nonoverlapping((&raw const metrics).cast::<u8>(), out.cast::<u8>(), written);
        }
        Ok(())
    })
}

/// Asks learning to stop: the next step forwards the request, and learning stops at the iteration's next
/// boundary ([`NmpIlcStopReason::Requested`]); steps go on applying the feedforward. Safe from any thread,
/// also while another thread is in [`nmp_ilc_step`] (it sets a flag of its own, never waits).
///
/// # Safety
/// `h` is NULL or a live handle (not freed before this returns).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn nmp_ilc_request_stop(h: *const NmpIlcController) -> NmpIlcStatus {
    // SAFETY: the caller guarantees `h` is NULL or live.
    match unsafe { handle(h) } {
        Ok(h) => {
            h.request_stop();
            NmpIlcStatus::Ok
        }
        Err(status) => status,
    }
}

/// Runs a creation: `*out` is the new handle on success, NULL on a failure (whose message is this thread's).
///
/// # Safety
/// `out` is NULL or valid for writing a pointer.
unsafe fn create(
    out: *mut *mut NmpIlcController,
    f: impl FnOnce() -> Result<Box<NmpIlcController>, Fail>,
) -> NmpIlcStatus {
    if out.is_null() || !out.is_aligned() {
        handle::set_thread_message("the pointer for the new controller (out) must not be NULL");
        return NmpIlcStatus::BadInput;
    }
    // SAFETY: `out` is not NULL, aligned, and the caller guarantees it writable.
    unsafe { out.write(std::ptr::null_mut()) };
    without_handle(|| {
        let handle = f()?;
        // SAFETY: as above; the box's pointer is taken back by `nmp_ilc_free` only.
        unsafe { out.write(Box::into_raw(handle)) };
        Ok(())
    })
}

/// The controller of `setup` with `options`: refuses an external plant, keeps of the rig only the input limits.
fn build(mut setup: Setup, options: NmpIlcOptions) -> Result<Box<NmpIlcController>, Fail> {
    if let Some(external) = &setup.external {
        return Err(Fail::bad(format!(
            "[plant] model = \"external\" ({}): the C interface's true plant is the caller's own loop; give the \
             config the nominal model as its [plant] (as `nmp-ilc run --plant-command` takes it)",
            external.describe()
        )));
    }
    if setup.rig.affects_plant() {
        // As `run --plant-command`: the plant's own delay, quantization, noise and rate estimate are the rig's.
        setup.rig = nmp_ilc::rig::RigEffects {
            input_limit: setup.rig.input_limit,
            input_limits: setup.rig.input_limits.clone(),
            ..Default::default()
        };
    }
    let mut controller = setup.learning_controller().map_err(config_fail)?;
    let real_time = options.real_time != 0;
    if real_time {
        controller = controller.real_time().map_err(|e| Fail {
            status: match e {
                nmp_ilc::Error::Input(nmp_ilc::InputError::InvalidParameter { name: "wait_periods", .. }) => {
                    NmpIlcStatus::BadInput
                }
                _ => NmpIlcStatus::Error,
            },
            message: e.to_string(),
        })?;
    }
    let info = Info {
        control_period_s: controller.control_period_s(),
        samples_per_period: controller.samples_per_period(),
        state_dim: controller.state_dim(),
        input_dim: controller.channels(),
        state_names: setup.state_names(),
        input_names: nmp_ilc_config::report::plant_labels(&setup).input_names,
        real_time,
    };
    Ok(NmpIlcController::new(controller, info))
}

/// A configuration error as a status and message, by the front ends' exit codes.
fn config_fail(e: nmp_ilc_config::ConfigError) -> Fail {
    let failure = nmp_ilc_config::Failure::from(e);
    let status = match failure.exit_code() {
        2 => NmpIlcStatus::BadInput,
        3 => NmpIlcStatus::Diverged,
        4 => NmpIlcStatus::PlantFailed,
        130 => NmpIlcStatus::Interrupted,
        _ => NmpIlcStatus::Error,
    };
    Fail { status, message: failure.to_string() }
}

/// The UTF-8 text of a NUL-terminated string of at most `cap` bytes (its NUL looked for within `cap + 1`).
///
/// # Safety
/// `p` is NULL or a NUL-terminated string.
unsafe fn c_text<'a>(p: *const c_char, what: &str, cap: usize) -> Result<&'a str, Fail> {
    if p.is_null() {
        return Err(Fail::bad(format!("{what} must not be NULL")));
    }
    let mut n = 0;
    // SAFETY: the string is NUL-terminated, and the loop stops at its NUL: every byte read is in it.
    while unsafe { *p.add(n) } != 0 {
        n += 1;
        if n > cap {
            return Err(Fail::bad(format!("{what} is over its cap of {cap} bytes")));
        }
    }
    // SAFETY: the `n` bytes before the NUL were read above; the caller keeps them alive during the call.
    let bytes = unsafe { std::slice::from_raw_parts(p.cast::<u8>(), n) };
    std::str::from_utf8(bytes).map_err(|e| Fail::bad(format!("{what} is not UTF-8 (at byte {})", e.valid_up_to())))
}

/// Reads the caller's options: its `size` bytes over the defaults.
///
/// # Safety
/// `p` is NULL or points to an `NmpIlcOptions` readable for its `size` bytes.
unsafe fn read_options(p: *const NmpIlcOptions) -> Result<NmpIlcOptions, Fail> {
    let mut options = nmp_ilc_default_options();
    if p.is_null() {
        return Ok(options);
    }
    if !p.is_aligned() {
        return Err(Fail::bad("options must be aligned"));
    }
    // SAFETY: not NULL, aligned; `size`, a u32, is the first field, readable by the caller's guarantee.
    let size = unsafe { p.cast::<u32>().read() } as usize;
    if size < 4 {
        return Err(Fail::bad(format!(
            "options->size = {size}; set it to sizeof(NmpIlcOptions) = {} (nmp_ilc_default_options does)",
            std::mem::size_of::<NmpIlcOptions>()
        )));
    }
    let n = size.min(std::mem::size_of::<NmpIlcOptions>());
    // SAFETY: `n` bytes are readable (at most the caller's `size`) and fit in `options`, a local struct of u32
    // fields, for which any bytes are valid.
    unsafe { std::ptr::copy_nonoverlapping(p.cast::<u8>(), (&raw mut options).cast::<u8>(), n) };
    options.size = std::mem::size_of::<NmpIlcOptions>() as u32;
    Ok(options)
}

/// Writes `value` to `out`: bad input for NULL or misaligned.
///
/// # Safety
/// `out` is NULL or valid for writing a `T`.
unsafe fn put<T>(out: *mut T, value: T, what: &str) -> Outcome {
    if out.is_null() || !out.is_aligned() {
        return Err(Fail::bad(format!("{what} must be a valid, aligned pointer")));
    }
    // SAFETY: not NULL, aligned, and writable by the caller's guarantee.
    unsafe { out.write(value) };
    Ok(())
}

/// A getter of what never changes: no busy flag on success (any thread, any time).
///
/// # Safety
/// `h` is NULL or a live handle; `out` is NULL or valid for writing.
unsafe fn get<T>(h: *const NmpIlcController, out: *mut T, f: impl FnOnce(&Info) -> T) -> NmpIlcStatus {
    // SAFETY: the caller guarantees `h` is NULL or live.
    let h = match unsafe { handle(h) } {
        Ok(h) => h,
        Err(status) => return status,
    };
    // SAFETY: the caller guarantees `out` is NULL or writable.
    match unsafe { put(out, f(&h.info), "out") } {
        Ok(()) => NmpIlcStatus::Ok,
        // The message is kept in the handle (if no other thread is in a call on it).
        Err(fail) => match h.with(|_, _| Err(fail)) {
            NmpIlcStatus::InUse => NmpIlcStatus::BadInput,
            status => status,
        },
    }
}

/// A getter of the controller's state (behind the busy flag).
///
/// # Safety
/// `h` is NULL or a live handle; `out` is NULL or valid for writing.
unsafe fn read<T>(h: *const NmpIlcController, out: *mut T, f: impl FnOnce(&handle::Inner) -> T) -> NmpIlcStatus {
    // SAFETY: the caller guarantees `h` is NULL or live.
    let h = match unsafe { handle(h) } {
        Ok(h) => h,
        Err(status) => return status,
    };
    h.with(|inner, _| {
        // SAFETY: the caller guarantees `out` is NULL or writable.
        unsafe { put(out, f(inner), "out") }
    })
}

/// Copies name `index` of `names(info)` (see [`nmp_ilc_state_name`]).
///
/// # Safety
/// `h` is NULL or a live handle; `buf` NULL or valid for `len` bytes; `needed` NULL or writable.
unsafe fn name(
    h: *const NmpIlcController,
    index: usize,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
    what: &str,
    names: impl FnOnce(&Info) -> &Vec<String>,
) -> NmpIlcStatus {
    // SAFETY: the caller guarantees `h` is NULL or live.
    let h = match unsafe { handle(h) } {
        Ok(h) => h,
        Err(status) => return status,
    };
    let names = names(&h.info);
    let Some(name) = names.get(index) else {
        let n = names.len();
        return h.with(|_, _| Err(Fail::bad(format!("{what} index {index} out of range: there are {n}"))));
    };
    // SAFETY: the caller guarantees `buf` is NULL or valid for `len` bytes.
    let size = unsafe { copy_message(name, buf, len) };
    if !needed.is_null() {
        // SAFETY: the caller guarantees `needed` is NULL or writable (not NULL here).
        if let Err(fail) = unsafe { put(needed, size, "needed") } {
            return h.with(|_, _| Err(fail));
        }
    }
    NmpIlcStatus::Ok
}
