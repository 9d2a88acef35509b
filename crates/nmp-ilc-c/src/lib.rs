//! # nmp-ilc-c
//!
//! The C interface of nmp-ilc: the step API ([`nmp_ilc::LearningController`]) of a config or preset, built
//! through the configuration crate as `nmp-ilc run --plant-command` builds it (the config's `[plant]` is the
//! nominal model; the true plant is the caller's), behind an opaque handle. The header is
//! `include/nmp_ilc.h`, generated from this crate by cbindgen (`tests/header.rs` fails when it is stale;
//! `NMP_ILC_BLESS=1` rewrites it). The book's chapter "The C interface" has the build, the status codes, the
//! threading rules and the examples in `examples/c/`.
//!
//! - Every function that can fail returns an [`NmpIlcStatus`]; `nmp_ilc_last_error` copies the message of a
//!   handle's last failure (of this thread's last failure without a handle, for a NULL handle), so the
//!   success path of [`nmp_ilc_step`] never allocates: a message is stored only on an error.
//! - Panics are caught and returned as [`NmpIlcStatus::Panic`]; the handle is unusable after one (free it).
//!   A panic of the real-time mode's worker comes back from the next step. Allocation failure and a panic
//!   while panicking still abort the process.
//! - A handle may move between threads but is used by one at a time: a call while another thread's call runs
//!   returns [`NmpIlcStatus::InUse`] (an atomic flag, never a wait). [`nmp_ilc_request_stop`] and the
//!   getters of what never changes (period, dimensions, names) are safe from any thread at any time.
//! - The API is versioned: [`NMP_ILC_ABI_VERSION`], [`nmp_ilc_abi_version`], and structs that carry their
//!   size ([`NmpIlcOptions`], [`NmpIlcMetrics`]) so that fields can be added at their ends.
#![deny(clippy::undocumented_unsafe_blocks)]
// The one crate of the workspace with `unsafe`: each block says why it is sound.
#![allow(unsafe_code)]

mod ffi;
mod handle;
#[cfg(test)]
mod tests;

pub use ffi::*;
pub use handle::NmpIlcController;

/// The version of this interface: bumped when a function or struct changes incompatibly. Adding a function,
/// or a field at the end of a struct that carries its size, does not bump it.
pub const NMP_ILC_ABI_VERSION: u32 = 1;

/// The most inputs (tracked outputs) a plant has: the length of [`NmpIlcMetrics::error_rms_outputs`].
pub const NMP_ILC_MAX_CHANNELS: usize = 8;

const _: () = assert!(NMP_ILC_MAX_CHANNELS == nmp_ilc::MAX_CHANNELS);

/// What a call did. The values of the failures follow `nmp-ilc`'s exit codes where there is one (2 bad
/// input, 3 diverged, 4 plant failed, 130 interrupted).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NmpIlcStatus {
    /// Success.
    Ok = 0,
    /// Anything else (e.g. the real-time worker could not be started).
    Error = 1,
    /// Bad input: a NULL pointer, a length that does not match, a config or preset refused (naming the key).
    /// Bad input changes nothing.
    BadInput = 2,
    /// The measurement left the design region, or the input or an iteration's metrics became non-finite, or
    /// the learning law failed: learning has stopped (the controller goes on applying the last feedforward).
    Diverged = 3,
    /// The plant side failed.
    PlantFailed = 4,
    /// Another thread is using the handle now; nothing was done (call again, from one thread at a time).
    InUse = 5,
    /// A panic was caught (a bug): the message says where. After a panic in a call the handle refuses every
    /// call but `nmp_ilc_last_error` and `nmp_ilc_free`; after the real-time worker's panic (from the next
    /// step) learning has stopped and the controller goes on.
    Panic = 6,
    /// Learning was stopped on request (`nmp_ilc_request_stop`): the outcome of `nmp_ilc_stop_reason`.
    Interrupted = 130,
}

/// Why learning stopped ([`nmp_ilc_stop_reason`]); `nmp_ilc_stop_reason_name` gives the names of
/// `nmp-ilc`'s summary.json.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NmpIlcStopReason {
    /// Learning goes on.
    None = 0,
    /// Every iteration of the budget ran (`budget`).
    Budget = 1,
    /// ‖x_e‖_T fell below `stop_below` (`converged`).
    Converged = 2,
    /// The measurement left the design region or the input became non-finite (`left-design-region`).
    LeftDesignRegion = 3,
    /// The plant side failed (`plant-failed`).
    PlantFailed = 4,
    /// ‖x_e‖_T grew past the divergence factor, or a metric became non-finite (`diverged`).
    Diverged = 5,
    /// The inversion or the learning law failed, or the real-time worker panicked (`law-failed`).
    LawFailed = 6,
    /// Stopped by `nmp_ilc_request_stop` (`requested`).
    Requested = 7,
}

/// How a controller is built; [`nmp_ilc_default_options`] gives the defaults with `size` set. A caller built
/// against an older header passes a smaller `size`: the fields past it take their defaults.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NmpIlcOptions {
    /// `sizeof(NmpIlcOptions)` of the caller's header.
    pub size: u32,
    /// Nonzero: the inversion and the law run on a worker thread (real-time mode; needs `wait_periods >=
    /// 1`), so that every step is bounded. 0 (the default): the update runs in the step that closes the
    /// recorded period.
    pub real_time: u32,
}

/// The metrics of one completed iteration (a row of `nmp-ilc run`'s iterations.csv). Set `size` to
/// `sizeof(NmpIlcMetrics)` before [`nmp_ilc_last_metrics`]; it fills the fields that fit and sets `size` to
/// the bytes it wrote.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmpIlcMetrics {
    /// The size of the struct (see above).
    pub size: u32,
    /// m: the tracked outputs (inputs).
    pub channels: u32,
    /// The iteration k (0 is the state feedback alone).
    pub iteration: u64,
    /// ‖x_e‖_T: RMS of the tracking error of the tracked outputs, in the output's unit (`error_rms`).
    pub error_rms: f64,
    /// ‖e_y‖_T: RMS of the redefined output's error (`redefined_error_rms`).
    pub redefined_error_rms: f64,
    /// max |x_e| over the outputs (`error_max`).
    pub error_max: f64,
    /// The largest |excursion| of the plant, e.g. the cart-pole's |theta| (`excursion_max`).
    pub excursion_max: f64,
    /// max |u_j| (`input_max`).
    pub input_max: f64,
    /// ‖v^k‖_T, the feedforward (`feedforward_rms`).
    pub feedforward_rms: f64,
    /// ‖psi^k‖_T (`psi_rms`).
    pub psi_rms: f64,
    /// The fraction of samples where the demanded input exceeded the input limit (`saturated_fraction`).
    pub saturated_fraction: f64,
    /// ‖x_e,j‖_T of each tracked output j < `channels` (the rest 0).
    pub error_rms_outputs: [f64; NMP_ILC_MAX_CHANNELS],
}

impl NmpIlcMetrics {
    /// The C struct of the library's metrics.
    fn of(m: &nmp_ilc::IterationMetrics) -> Self {
        Self {
            size: std::mem::size_of::<Self>() as u32,
            channels: m.channels as u32,
            iteration: m.iteration as u64,
            error_rms: m.error_rms,
            redefined_error_rms: m.redefined_error_rms,
            error_max: m.error_max,
            excursion_max: m.excursion_max,
            input_max: m.input_max,
            feedforward_rms: m.feedforward_rms,
            psi_rms: m.psi_rms,
            saturated_fraction: m.saturated_fraction,
            error_rms_outputs: m.error_rms_outputs,
        }
    }
}
