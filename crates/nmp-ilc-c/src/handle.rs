//! The handle behind `NmpIlcController *`: what never changes after creation (dimensions, names), the stop
//! flag any thread may set, and the controller behind a busy flag that one thread at a time takes.

use std::cell::{RefCell, UnsafeCell};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use nmp_ilc::StopReason;
use nmp_ilc_config::config::DynController;

use crate::{NmpIlcMetrics, NmpIlcStatus, NmpIlcStopReason};

/// Why a call failed: its status and the message `nmp_ilc_last_error` gives.
pub(crate) struct Fail {
    pub status: NmpIlcStatus,
    pub message: String,
}

impl Fail {
    /// Bad input (a null pointer, a wrong length, a bad config).
    pub fn bad(message: impl Into<String>) -> Self {
        Self { status: NmpIlcStatus::BadInput, message: message.into() }
    }
}

/// A call's result before it becomes a status.
pub(crate) type Outcome = Result<(), Fail>;

/// What a handle knows from its creation on and never changes: read without the busy flag.
#[derive(Debug)]
pub(crate) struct Info {
    pub control_period_s: f64,
    pub samples_per_period: usize,
    pub state_dim: usize,
    pub input_dim: usize,
    pub state_names: Vec<String>,
    pub input_names: Vec<String>,
    pub real_time: bool,
}

/// What one thread at a time uses: the controller and the last message.
pub(crate) struct Inner {
    pub controller: DynController,
    /// The stop flag (the handle's, shared): forwarded to the controller by the next step.
    stop: Arc<AtomicBool>,
    stop_forwarded: bool,
    /// The last error's message (written only when a call fails).
    pub message: String,
    /// A call panicked here: the controller may be half-updated, every later call is refused.
    poisoned: bool,
}

/// A learning controller (opaque): made by `nmp_ilc_from_preset` or `nmp_ilc_from_toml`, freed by
/// `nmp_ilc_free`. It may move between threads; a call while another thread's call on it runs returns
/// [`NmpIlcStatus::InUse`]; `nmp_ilc_request_stop` is safe from any thread at any time.
pub struct NmpIlcController {
    busy: AtomicBool,
    stop: Arc<AtomicBool>,
    pub(crate) info: Info,
    inner: UnsafeCell<Inner>,
}

/// Holds a handle's busy flag; clears it when dropped (also while unwinding).
struct Busy<'a>(&'a AtomicBool);

impl Drop for Busy<'_> {
    fn drop(&mut self) {
        self.0.store(false, Ordering::Release);
    }
}

thread_local! {
    /// The last message of a call without a handle (a failed creation, a null handle), per thread.
    static THREAD_MESSAGE: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Keeps `message` as this thread's last message (for `nmp_ilc_last_error(NULL, ..)`).
pub(crate) fn set_thread_message(message: &str) {
    THREAD_MESSAGE.with(|m| {
        if let Ok(mut m) = m.try_borrow_mut() {
            m.clear();
            m.push_str(message);
        }
    });
}

/// Copies this thread's last message into `out` (see [`copy_message`]).
pub(crate) fn with_thread_message<T>(f: impl FnOnce(&str) -> T) -> T {
    THREAD_MESSAGE.with(|m| match m.try_borrow() {
        Ok(m) => f(&m),
        Err(_) => f(""),
    })
}

/// The message of a caught panic.
pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_string());
    format!("nmp-ilc panicked: {what} (the controller is unusable; free it)")
}

/// Runs a call that has no handle (creation): its panic and failure kept as this thread's message.
pub(crate) fn without_handle(f: impl FnOnce() -> Outcome) -> NmpIlcStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => NmpIlcStatus::Ok,
        Ok(Err(fail)) => {
            set_thread_message(&fail.message);
            fail.status
        }
        Err(payload) => {
            set_thread_message(&panic_message(payload.as_ref()));
            NmpIlcStatus::Panic
        }
    }
}

/// The message a null handle is refused with.
const NULL_HANDLE: &str = "the controller handle is NULL";

/// The message `nmp_ilc_last_error` gives while another thread uses the handle.
pub(crate) const IN_USE: &str = "the controller is in use by another thread (a handle may move between threads but \
                                 is used by one at a time)";

impl NmpIlcController {
    /// A handle for `controller` (its stop flag allocated apart).
    pub(crate) fn new(controller: DynController, info: Info) -> Box<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let inner = Inner {
            controller,
            stop: Arc::clone(&stop),
            stop_forwarded: false,
            message: String::new(),
            poisoned: false,
        };
        Box::new(Self { busy: AtomicBool::new(false), stop, info, inner: UnsafeCell::new(inner) })
    }

    /// Asks learning to stop: sets the flag, which the next step forwards. Safe from any thread, during a step.
    pub(crate) fn request_stop(&self) {
        self.stop.store(true, Ordering::Release);
    }

    /// Takes the busy flag for good (before the handle is freed): false if another thread holds it.
    pub(crate) fn take_for_free(&self) -> bool {
        self.busy.compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed).is_ok()
    }

    /// Runs `f` on the controller with the busy flag held; a failure's message is kept in the handle, a
    /// panic is caught, kept as the message, and poisons the handle. In use elsewhere: [`NmpIlcStatus::InUse`]
    /// (no message kept: the message belongs to the other thread's call).
    pub(crate) fn with(&self, f: impl FnOnce(&mut Inner, &Info) -> Outcome) -> NmpIlcStatus {
        if self.busy.compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed).is_err() {
            return NmpIlcStatus::InUse;
        }
        let _busy = Busy(&self.busy);
        // SAFETY: the busy flag was false and this thread set it (acquire): no other thread holds a reference
        // into `inner` until `_busy` clears it (release) at the end of this function, and no reference to
        // `inner` outlives it. `nmp_ilc_request_stop` reads only `stop`, outside the cell.
        let inner = unsafe { &mut *self.inner.get() };
        if inner.poisoned {
            return NmpIlcStatus::Panic;
        }
        let info = &self.info;
        match catch_unwind(AssertUnwindSafe(|| f(&mut *inner, info))) {
            Ok(Ok(())) => NmpIlcStatus::Ok,
            Ok(Err(fail)) => {
                inner.message.clear();
                inner.message.push_str(&fail.message);
                fail.status
            }
            Err(payload) => {
                inner.poisoned = true;
                inner.message = panic_message(payload.as_ref());
                NmpIlcStatus::Panic
            }
        }
    }

    /// Gives the last message to `f` (a fixed message while another thread uses the handle).
    pub(crate) fn with_message<T>(&self, f: impl FnOnce(&str) -> T) -> T {
        if self.busy.compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed).is_err() {
            return f(IN_USE);
        }
        let _busy = Busy(&self.busy);
        // SAFETY: as in `with`: the busy flag taken by this thread makes this the only reference into `inner`
        // until `_busy` is dropped, after `f` returns.
        let inner = unsafe { &*self.inner.get() };
        f(&inner.message)
    }
}

impl Inner {
    /// One step: `z` in, the input (or, on an error, the last finite one) out through `write`.
    pub(crate) fn step(&mut self, z: &[f64], write: impl FnOnce(&[f64])) -> Outcome {
        if !self.stop_forwarded && self.stop.load(Ordering::Acquire) {
            self.controller.request_stop();
            self.stop_forwarded = true;
        }
        let was_learning = self.controller.is_learning();
        match self.controller.step(z) {
            Ok(u) => write(u),
            Err(error) => {
                write(self.controller.last_control());
                let status = match &error {
                    nmp_ilc::Error::Input(nmp_ilc::InputError::LengthMismatch { .. }) => NmpIlcStatus::BadInput,
                    nmp_ilc::Error::Plant(_) => NmpIlcStatus::PlantFailed,
                    _ => NmpIlcStatus::Diverged,
                };
                return Err(Fail { status, message: error.to_string() });
            }
        }
        // The real-time worker's panic, met by this step: learning stopped, the input above is still good.
        if was_learning
            && let Some(reason) = self.controller.stop_reason()
            && worker_panicked(reason)
        {
            return Err(Fail { status: NmpIlcStatus::Panic, message: stop_message(reason) });
        }
        Ok(())
    }

    /// Why learning stopped, and the status that stop maps to (the CLI's exit-code vocabulary); a stop for an
    /// error keeps its message.
    pub(crate) fn stop_reason(&mut self) -> (NmpIlcStopReason, NmpIlcStatus) {
        let Some(reason) = self.controller.stop_reason() else {
            return (NmpIlcStopReason::None, NmpIlcStatus::Ok);
        };
        let (kind, status) = match reason {
            StopReason::Converged(_) => (NmpIlcStopReason::Converged, NmpIlcStatus::Ok),
            StopReason::IterationBudget { .. } => (NmpIlcStopReason::Budget, NmpIlcStatus::Ok),
            StopReason::LeftDesignRegion(_) => (NmpIlcStopReason::LeftDesignRegion, NmpIlcStatus::Diverged),
            StopReason::PlantFailed(_) => (NmpIlcStopReason::PlantFailed, NmpIlcStatus::PlantFailed),
            StopReason::Diverged(_) => (NmpIlcStopReason::Diverged, NmpIlcStatus::Diverged),
            StopReason::LawFailed(_) if worker_panicked(reason) => (NmpIlcStopReason::LawFailed, NmpIlcStatus::Panic),
            StopReason::LawFailed(_) => (NmpIlcStopReason::LawFailed, NmpIlcStatus::Diverged),
            StopReason::Requested { .. } => (NmpIlcStopReason::Requested, NmpIlcStatus::Interrupted),
        };
        if reason.error().is_some() {
            self.message = stop_message(reason);
        }
        (kind, status)
    }

    /// The metrics of the last completed iteration, if one has.
    pub(crate) fn last_metrics(&self) -> Option<NmpIlcMetrics> {
        self.controller.core().report().iterations.last().map(NmpIlcMetrics::of)
    }
}

/// Whether `reason` is the real-time worker's panic (the library stops learning as `LawFailed`, naming the
/// worker, when its channel closes).
fn worker_panicked(reason: &StopReason) -> bool {
    matches!(
        reason,
        StopReason::LawFailed(nmp_ilc::Stop {
            error: nmp_ilc::Error::Input(nmp_ilc::InputError::InvalidParameter { name: "update worker", .. }),
            ..
        })
    )
}

/// "iteration k: the error" for a stop for an error, else the stop reason's name.
fn stop_message(reason: &StopReason) -> String {
    match reason.error() {
        Some(stop) => format!("{}: iteration {}: {}", reason.name(), stop.iteration, stop.error),
        None => reason.name().to_string(),
    }
}

/// Copies `message` NUL-terminated into `buf` of `len` bytes (cut at a character boundary when it does not
/// fit; nothing written when `buf` is NULL or `len` is 0) and returns the bytes it needs with the NUL.
///
/// # Safety
/// `buf` is NULL or valid for writes of `len` bytes.
pub(crate) unsafe fn copy_message(message: &str, buf: *mut std::ffi::c_char, len: usize) -> usize {
    let needed = message.len() + 1;
    if !buf.is_null() && len > 0 {
        let mut n = message.len().min(len - 1);
        while !message.is_char_boundary(n) {
            n -= 1;
        }
        // SAFETY: the caller guarantees `buf` is valid for `len` bytes; `n + 1 <= len` are written, and the
        // source is `message`'s own bytes (a Rust string cannot overlap the caller's buffer it was not read
        // from).
        unsafe {
            std::ptr::copy_nonoverlapping(message.as_ptr(), buf.cast::<u8>(), n);
            *buf.add(n) = 0;
        }
    }
    needed
}

/// The handle behind `h`, or a bad-input status (kept as this thread's message) for NULL.
///
/// # Safety
/// `h` is NULL or a handle from `nmp_ilc_from_*` not yet freed.
pub(crate) unsafe fn handle<'a>(h: *const NmpIlcController) -> Result<&'a NmpIlcController, NmpIlcStatus> {
    // SAFETY: the caller guarantees `h` is NULL or a live handle; only shared references are made from it
    // (the mutable state is behind the busy flag's `UnsafeCell`).
    match unsafe { h.as_ref() } {
        Some(h) => Ok(h),
        None => {
            set_thread_message(NULL_HANDLE);
            Err(NmpIlcStatus::BadInput)
        }
    }
}
