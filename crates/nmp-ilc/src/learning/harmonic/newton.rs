//! `harmonic-newton`: v^(k+1) = v^k + gamma H_est^-1 Psi per harmonic, H_est estimated from the iterations
//! themselves (a regularized secant estimator with forgetting, a step bound and backtracking).

use crate::error::InputError;
use num_complex::Complex64;

use super::{Band, check_band, gamma_checked, mat_vec, max_harmonic_checked, solve, vec_norm};
use crate::error::{Error, Result, positive};
use crate::learning::interface::{IterationData, LearningContext, LearningLaw};
use crate::learning::map::HarmonicMap;

/// Parameters of [`HarmonicNewtonLaw`] (config keys `gamma`, `max_harmonic`, `regularization`,
/// `forgetting`, `max_step_ratio`, `backtracking`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicNewtonSettings {
    /// `gamma`: step in (0, 1] on the estimated map (default 1: a full Newton step).
    pub gamma: f64,
    /// `max_harmonic`: highest harmonic learned, >= 1 and below N/2 (default 200).
    pub max_harmonic: usize,
    /// `regularization`: ridge weight toward the nominal map, relative to the mean excitation per harmonic
    /// (finite, > 0; default 1e-3). Larger keeps the estimate nearer nominal.
    pub regularization: f64,
    /// `forgetting`: weight lambda of the previous data per iteration, in (0, 1] (default 0.2: the newest pair dominates,
    /// as in a secant method, because the first, largest steps are also the most nonlinear; 1: no forgetting).
    pub forgetting: f64,
    /// `max_step_ratio`: largest per-harmonic step relative to the nominal step, finite and >= 1 (default 3:
    /// enough for true maps down to a third of nominal, |H_true / H| >= 0.4 at the +-30 % corners); bounds
    /// `|H_hat|` from below by `|H| / max_step_ratio`.
    pub max_step_ratio: f64,
    /// `backtracking`: when an iteration ends with a larger in-band `||psi||_T` than the best so far, the
    /// next step starts again from the best iterate and every later step is shortened by this factor, in
    /// (0, 1] (default 0.5; 1 disables the safeguard: every step starts from the last iterate).
    pub backtracking: f64,
}

impl Default for HarmonicNewtonSettings {
    fn default() -> Self {
        Self {
            gamma: 1.0,
            max_harmonic: 200,
            regularization: 1e-3,
            forgetting: 0.2,
            max_step_ratio: 3.0,
            backtracking: 0.5,
        }
    }
}

/// The estimator, the last spectra and the best iterate of [`HarmonicNewtonLaw`].
///
/// Per harmonic k: `energy` holds R_k (m x m; m = 1: E_k in its real part), `cross` S_k (m x m),
/// `estimate` H_hat_k (m x m), row-major; the spectra hold m values per harmonic.
#[derive(Debug, Clone)]
struct Estimator {
    band: Band,
    feedforward: Vec<Complex64>,
    previous_feedforward: Vec<Complex64>,
    previous_psi: Vec<Complex64>,
    has_previous: bool,
    energy: Vec<Complex64>,
    cross: Vec<Complex64>,
    estimate: Vec<Complex64>,
    data_points: usize,
    best_norm: f64,
    best_feedforward: Vec<f64>,
    best_psi: Vec<Complex64>,
    rejections: usize,
    trust: f64,
    /// Scratch: dV, dPsi (m each), a nominal step (m), two m x m matrices.
    dv: Vec<Complex64>,
    dpsi: Vec<Complex64>,
    nominal_step: Vec<Complex64>,
    work: Vec<Complex64>,
    work2: Vec<Complex64>,
}

impl Estimator {
    fn new(band: Band, samples: usize) -> Self {
        let m = band.channels;
        let vectors = band.psi.len();
        let matrices = band.nominal.len();
        let zero = vec![Complex64::default(); vectors];
        Self {
            estimate: band.nominal.clone(),
            band,
            feedforward: zero.clone(),
            previous_feedforward: zero.clone(),
            previous_psi: zero.clone(),
            has_previous: false,
            energy: vec![Complex64::default(); matrices],
            cross: vec![Complex64::default(); matrices],
            data_points: 0,
            best_norm: f64::INFINITY,
            best_feedforward: vec![0.0; samples * m],
            best_psi: zero,
            rejections: 0,
            trust: 1.0,
            dv: vec![Complex64::default(); m],
            dpsi: vec![Complex64::default(); m],
            nominal_step: vec![Complex64::default(); m],
            work: vec![Complex64::default(); m * m],
            work2: vec![Complex64::default(); m * m],
        }
    }

    /// Adds the pair (dV, dPsi) between the previous and this iteration and re-estimates `H_hat`.
    fn learn(&mut self, s: &HarmonicNewtonSettings) {
        let m = self.band.channels;
        let mm = m * m;
        let harmonics = self.energy.len() / mm;
        for k in 0..harmonics {
            for j in 0..m {
                self.dv[j] = self.feedforward[k * m + j] - self.previous_feedforward[k * m + j];
                self.dpsi[j] = self.band.psi[k * m + j] - self.previous_psi[k * m + j];
            }
            for r in 0..m {
                for c in 0..m {
                    let i = k * mm + r * m + c;
                    let outer = if r == c {
                        Complex64::new(self.dv[r].norm_sqr(), 0.0)
                    } else {
                        self.dv[r] * self.dv[c].conj()
                    };
                    self.energy[i] = s.forgetting * self.energy[i] + outer;
                    self.cross[i] = s.forgetting * self.cross[i] + self.dv[c].conj() * self.dpsi[r];
                }
            }
        }
        self.data_points += 1;
        // mu = regularization * mean_k trace(R_k) / m (m = 1: the mean energy).
        let mean = (0..harmonics)
            .map(|k| (0..m).map(|j| self.energy[k * mm + j * m + j].re).sum::<f64>() / m as f64)
            .sum::<f64>()
            / harmonics as f64;
        let mu = s.regularization * mean;
        for k in 0..harmonics {
            let block = k * mm..(k + 1) * mm;
            if m == 1 {
                let nominal = self.band.nominal[k];
                let den = self.energy[k].re + mu;
                let mut h = if den > 0.0 { (self.cross[k] + nominal * mu) / den } else { nominal };
                if !h.is_finite() {
                    h = nominal;
                }
                // The step bound ||H_hat^-1 Psi|| <= max_step_ratio ||H^-1 Psi|| is, for m = 1, this floor.
                let floor = nominal.norm() / s.max_step_ratio;
                let size = h.norm();
                if size < floor {
                    h = if size > 0.0 { h * (floor / size) } else { nominal };
                }
                self.estimate[k] = h;
                continue;
            }
            // H_hat = (S + mu H)(R + mu I)^-1: solve (R + mu I)^T X^T = (S + mu H)^T row by row.
            let (a, rhs) = (&mut self.work, &mut self.work2);
            for r in 0..m {
                for c in 0..m {
                    let mut v = self.energy[k * mm + c * m + r];
                    if r == c {
                        v += mu;
                    }
                    a[r * m + c] = v;
                }
            }
            let mut ok = true;
            for r in 0..m {
                // Row r of H_hat: x^T (R + mu I) = n^T, i.e. (R + mu I)^T x = n.
                for c in 0..m {
                    self.dv[c] = self.cross[k * mm + r * m + c] + self.band.nominal[k * mm + r * m + c] * mu;
                }
                if !solve(a, &self.dv, 1.0, rhs, &mut self.dpsi) {
                    ok = false;
                    break;
                }
                self.estimate[k * mm + r * m..k * mm + (r + 1) * m].copy_from_slice(&self.dpsi);
            }
            // A non-finite or singular estimate falls back to nominal.
            let estimate = &self.estimate[block.clone()];
            if ok && estimate.iter().all(|x| x.is_finite()) {
                a.copy_from_slice(estimate);
                ok = estimate_invertible(a, &mut self.work2, &mut self.dv, &mut self.dpsi);
            }
            if !ok {
                self.estimate[block.clone()].copy_from_slice(&self.band.nominal[block]);
            }
        }
    }

    /// `step_k = -scale H_hat_k^-1 Psi_k`, bounded by `max_step_ratio ||H_k^-1 Psi_k||` (m > 1; m = 1 divides
    /// by the floored estimate).
    fn step(&mut self, scale: f64, max_step_ratio: f64) {
        let m = self.band.channels;
        if m == 1 {
            for k in 0..self.band.step.len() {
                self.band.step[k] = -scale * self.best_psi[k] / self.estimate[k];
            }
            return;
        }
        let mm = m * m;
        for k in 0..self.band.step.len() / m {
            let psi = &self.best_psi[k * m..(k + 1) * m];
            mat_vec(&self.band.nominal_inverse[k * mm..(k + 1) * mm], psi, -scale, &mut self.nominal_step);
            let step = &mut self.band.step[k * m..(k + 1) * m];
            if solve(&self.estimate[k * mm..(k + 1) * mm], psi, -scale, &mut self.work, step) {
                let (size, bound) = (vec_norm(step), max_step_ratio * vec_norm(&self.nominal_step));
                if size > bound {
                    let f = bound / size;
                    step.iter_mut().for_each(|x| *x *= f);
                }
            } else {
                step.copy_from_slice(&self.nominal_step);
            }
        }
    }
}

/// Whether the m x m `a` is invertible (a solve of `a y = e_1 + .. + e_m` succeeds); `lu`, `x`, `y` scratch.
fn estimate_invertible(a: &[Complex64], lu: &mut [Complex64], x: &mut [Complex64], y: &mut [Complex64]) -> bool {
    x.fill(Complex64::new(1.0, 0.0));
    solve(a, x, 1.0, lu, y)
}

/// After this many consecutive rejected steps the current iterate is accepted as the new base: the plant
/// did not come back to its best result (it is not repeatable, e.g. stick-slip), so that result is stale.
const REBASE_AFTER_REJECTIONS: usize = 3;

/// `||Psi||_T` over the harmonics `0 ..= K` and the m channels (`bins[k m + j]`; Parseval:
/// `sum_j |Psi_{j,0}|^2 + 2 sum_{k>=1} |Psi_{j,k}|^2`).
fn band_norm(bins: &[Complex64], m: usize) -> f64 {
    bins.chunks_exact(m)
        .enumerate()
        .map(|(k, b)| {
            let e = b.iter().map(|x| x.norm_sqr()).sum::<f64>();
            if k == 0 { e } else { 2.0 * e }
        })
        .sum::<f64>()
        .sqrt()
}

/// `harmonic-newton`: a data-driven Newton (secant) step per harmonic on an estimate of the TRUE learning
/// map, `V^{k+1}_m = V^k_m - gamma Psi^k_m / H_hat^k_m`, `m = 0 ..= max_harmonic`.
///
/// Estimate: between iterations k-1 and k the law sees `dV_m = V^k_m - V^{k-1}_m` (the change of the
/// applied feedforward) and `dPsi_m = Psi^k_m - Psi^{k-1}_m`; linearized, `dPsi_m = H_true,m dV_m`. Per
/// harmonic, `H_hat_m` minimizes the ridge-regularized, exponentially forgotten least squares
///
/// `sum_j lambda^{k-j} |dPsi_m^j - H dV_m^j|^2 + mu |H - H_m|^2`, i.e.
/// `H_hat_m = (S_m + mu H_m) / (E_m + mu)`, `E_m = sum lambda^{k-j} |dV_m^j|^2`,
/// `S_m = sum lambda^{k-j} conj(dV_m^j) dPsi_m^j` (updated recursively),
///
/// with `H_m` the nominal map and `mu = regularization * mean_m E_m`: where a harmonic carried little of the
/// excitation the estimate stays near nominal, where it carried much it follows the data.
///
/// Safeguards:
/// - iteration 0 has no data and steps on the nominal map (as `harmonic-inverse`);
/// - `|H_hat_m| >= |H_m| / max_step_ratio`: no harmonic steps more than `max_step_ratio` nominal steps, and
///   an estimate near zero or non-finite cannot blow the step up (a non-finite one falls back to nominal);
/// - backtracking on the in-band `||psi||_T`: an iteration that ends worse than the best so far is
///   rejected, the next step starts again from the best iterate (on the estimate updated with the
///   rejected step's data) and the step factor `gamma * backtracking^r` shrinks for good (`r` rejections
///   in all, not counting a failed first step, which was a probe on the nominal map); after 3 rejections
///   in a row the current iterate becomes the new base, because the plant
///   evidently does not return to its best result (not repeatable, e.g. stick-slip).
///
/// Convergence: per harmonic `Phi^{k+1}_m = (1 - gamma H_true,m / H_hat_m) Phi^k_m`. A secant estimate
/// from one pair is exact for a linear map, so after the first (nominal) step the factor is
/// `1 - gamma` up to the cross-coupling of harmonics by the nonlinearity and the estimation error,
/// whatever the model error: it survives the errors that break (24) and `harmonic-inverse` (a rotation of
/// the true map beyond 60 degrees). A harmonic that does not contract gets a larger step, hence more
/// excitation, hence a better estimate. It needs what every law here needs, and more strictly: a unique
/// steady state for each v (Theorem 1) that depends smoothly on v. Exact Coulomb friction breaks both
/// (stick-slip: the same v settles to different periodic responses depending on the history), and then
/// no law converges; the safeguards keep the iterates bounded.
///
/// Square plants (m channels): per harmonic dV, dPsi are m-vectors and the estimate is m x m, from the
/// forgotten sums `S_m = lambda S_m + dPsi_m dV_m^H`, `R_m = lambda R_m + dV_m dV_m^H` (m x m, in unit of
/// psi x unit of v and (unit of v)^2):
///
/// `H_hat_m = (S_m + mu H_m)(R_m + mu I)^-1`, `mu = regularization * mean_m trace(R_m) / m`
///
/// (m = 1: the formula above). One pair determines H_hat only along dV; the ridge keeps the nominal map in
/// the other directions until the iterations have excited them. The step bound is
/// `||H_hat_m^-1 Psi_m|| <= max_step_ratio ||H_m^-1 Psi_m||` (Euclidean, the step scaled down otherwise;
/// for m = 1 it is the floor on `|H_hat_m|`); a non-finite or singular estimate falls back to nominal;
/// the backtracking norm is `||psi||_T` over all channels, `sqrt(sum_j ||psi_j||_T^2)`. Convergence per
/// harmonic: the eigenvalues of `I - gamma H_hat_m^-1 H_true,m` inside the unit circle.
///
/// Config: `law = "harmonic-newton"`, keys `gamma` (default 1), `max_harmonic` (default 200),
/// `regularization` (default 1e-3), `forgetting` (default 0.2), `max_step_ratio` (default 3),
/// `backtracking` (default 0.5), `nominal_map` (`"continuous"`, default, or `"sampled"`).
#[derive(Debug, Clone)]
pub struct HarmonicNewtonLaw {
    settings: HarmonicNewtonSettings,
    map: Option<HarmonicMap>,
    estimator: Option<Estimator>,
}

impl HarmonicNewtonLaw {
    /// The law with the continuous nominal map (23) `b0 / (j w + rho)` of the loop it runs in as prior.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) naming the key (`gamma`, `max_harmonic`, `regularization`, `forgetting`,
    /// `max_step_ratio`, `backtracking`) of a bad parameter.
    ///
    /// # Example
    /// ```
    /// use nmp_ilc::{HarmonicNewtonLaw, HarmonicNewtonSettings};
    /// let law = HarmonicNewtonLaw::new(HarmonicNewtonSettings::default())?;
    /// assert_eq!(law.settings().max_step_ratio, 3.0);
    /// let bad = HarmonicNewtonSettings { regularization: f64::NAN, ..HarmonicNewtonSettings::default() };
    /// assert!(HarmonicNewtonLaw::new(bad).unwrap_err().to_string().contains("regularization"));
    /// # Ok::<(), nmp_ilc::Error>(())
    /// ```
    pub fn new(settings: HarmonicNewtonSettings) -> Result<Self> {
        Self::checked(settings, None)
    }

    /// The law with a given nominal map as prior.
    ///
    /// # Errors
    /// As [`HarmonicNewtonLaw::new`].
    pub fn with_map(settings: HarmonicNewtonSettings, map: HarmonicMap) -> Result<Self> {
        Self::checked(settings, Some(map))
    }

    fn checked(settings: HarmonicNewtonSettings, map: Option<HarmonicMap>) -> Result<Self> {
        gamma_checked(settings.gamma)?;
        max_harmonic_checked(settings.max_harmonic)?;
        positive("regularization", settings.regularization)?;
        let f = settings.forgetting;
        if !(f.is_finite() && f > 0.0 && f <= 1.0) {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "forgetting",
                value: f,
                requirement: "must be in (0, 1]",
            }));
        }
        let r = settings.max_step_ratio;
        if !(r.is_finite() && r >= 1.0) {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "max_step_ratio",
                value: r,
                requirement: "must be finite and >= 1",
            }));
        }
        let b = settings.backtracking;
        if !(b.is_finite() && b > 0.0 && b <= 1.0) {
            return Err(Error::Input(InputError::InvalidParameter {
                name: "backtracking",
                value: b,
                requirement: "must be in (0, 1]",
            }));
        }
        Ok(Self { settings, map, estimator: None })
    }

    /// The parameters.
    pub fn settings(&self) -> &HarmonicNewtonSettings {
        &self.settings
    }

    /// The current estimate `H_hat_m`, `m = 0 ..= max_harmonic` (empty before `initialize`): one value per
    /// harmonic for m = 1, m x m row-major per harmonic for m channels (`[k m^2 + r m + c]`).
    pub fn estimate(&self) -> &[Complex64] {
        self.estimator.as_ref().map_or(&[], |e| &e.estimate)
    }

    /// The nominal map `H_m` the estimate is regularized toward (empty before `initialize`; layout as
    /// [`HarmonicNewtonLaw::estimate`]).
    pub fn nominal(&self) -> &[Complex64] {
        self.estimator.as_ref().map_or(&[], |e| &e.band.nominal)
    }

    /// How many (dV, dPsi) pairs the estimate has seen.
    pub fn data_points(&self) -> usize {
        self.estimator.as_ref().map_or(0, |e| e.data_points)
    }

    fn estimator(&mut self, context: &LearningContext) -> Result<&mut Estimator> {
        let estimator = match self.estimator.take() {
            Some(e) if e.band.fits(context) => e,
            _ => Estimator::new(Band::new(context, self.settings.max_harmonic, self.map.as_ref())?, context.samples),
        };
        Ok(self.estimator.insert(estimator))
    }
}

impl LearningLaw for HarmonicNewtonLaw {
    fn name(&self) -> &'static str {
        "harmonic-newton"
    }

    fn initialize(&mut self, context: &LearningContext, feedforward: &mut [f64]) -> Result<()> {
        self.estimator = None;
        self.estimator(context)?;
        feedforward.fill(0.0);
        Ok(())
    }

    fn update(&mut self, context: &LearningContext, data: &IterationData<'_>, feedforward: &mut [f64]) -> Result<()> {
        check_band(context, data, feedforward)?;
        let s = self.settings;
        let est = self.estimator(context)?;
        let m = est.band.channels;
        est.band.spectrum.analyze_channels(data.psi, m, &mut est.band.psi);
        est.band.spectrum.analyze_channels(data.feedforward, m, &mut est.feedforward);
        if est.has_previous {
            est.learn(&s);
        }
        let norm = band_norm(&est.band.psi, m);
        let accept = s.backtracking >= 1.0 || norm <= est.best_norm || est.rejections >= REBASE_AFTER_REJECTIONS;
        if accept {
            // Step from here (the first iteration, an improvement, or a plant that did not return to its best).
            est.best_norm = norm;
            est.best_feedforward.copy_from_slice(data.feedforward);
            est.best_psi.copy_from_slice(&est.band.psi);
            est.rejections = 0;
        } else {
            // The last step made psi grow: step again from the best iterate, shorter from now on, on the
            // updated estimate.
            est.rejections += 1;
            if est.data_points > 1 {
                // Not after the first step: that one was a probe on the nominal map, not on the estimate.
                est.trust *= s.backtracking;
            }
        }
        let scale = s.gamma * est.trust;
        feedforward.copy_from_slice(&est.best_feedforward);
        est.step(scale, s.max_step_ratio);
        est.band.spectrum.add_synthesis_channels(&est.band.step, m, feedforward);
        std::mem::swap(&mut est.previous_feedforward, &mut est.feedforward);
        est.previous_psi.copy_from_slice(&est.band.psi);
        est.has_previous = true;
        Ok(())
    }
}
