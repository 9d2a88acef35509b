//! The vector periodic stable inversion: `psi = e_y + X eps`, eps the bounded T-periodic solution of the
//! anti-stable `eps' = Qu eps + P e_y`, computed backwards in time (the stable direction of Qu).

use crate::error::{DesignError, InputError};
use nalgebra::DMatrix;
use num_complex::Complex64;

use super::matrix::{IMAGINARY_AXIS_MARGIN, check_matrix, eigenvalues, expm};
use crate::error::{Error, Result, positive};

/// The periodic stable inversion `psi = e_y + X eps`, `eps' = Qu eps + P e_y`, all eigenvalues of Qu with
/// Re > 0 (k = `components()` of them; k = 0 gives psi = e_y), for m = `outputs()` channels: e_y and psi are
/// m-vectors per sample, eps a k-vector, Qu k x k, P k x m, X m x k. Its transfer matrix is
/// `A(s)^-1 = I + X (sI - Qu)^-1 P`, so on the designed loop (`e_y = A(s) D (sI + rho)^-1 v`) every channel
/// sees `psi = (sI + rho)^-1 D v`.
///
/// Layout: sample-major. For N samples, `e_y[i m + o]` and `psi[i m + o]` are output o at sample i, and
/// `eps[i k + j]` is component j at sample i; for m = 1 these are plain time series.
///
/// Samples `e_y[i] = e_y(i h)` of one period (N samples) are taken as piecewise linear, periodically closed
/// (sample N = sample 0). Backwards over one step, with `F = e^(-Qu h)`,
/// `eps_i = F eps_(i+1) + G0 y_i + G1 y_(i+1)`, `G0 = -(F2 / h) P`, `G1 = -(F1 - F2 / h) P`, where
/// `F1 = ∫_0^h e^(-Qu s) ds`, `F2 = ∫_0^h e^(-Qu s) (h - s) ds` are read off the exponential of the
/// augmented matrix `[[-Qu, I, 0], [0, 0, I], [0, 0, 0]] h`. The periodic start is
/// `eps_0 = (I - F^N)^-1 Σ_i F^i c_i` (`c_i = G0 y_i + G1 y_(i+1)`), and one backward sweep gives the rest:
/// no step ever multiplies by `e^(+Qu h)`, so the result is accurate also for `q T = 40`.
///
/// The step matrices for the last step h are cached: `invert` allocates only when h changes (call
/// [`VectorStableInversion::prepare`] once to keep the periodic call free of allocation); it takes
/// `&mut self` for the cache and its scratch buffers.
#[derive(Debug, Clone, PartialEq)]
pub struct VectorStableInversion {
    qu: DMatrix<f64>,
    p: DMatrix<f64>,
    x: DMatrix<f64>,
    cache: Option<StepCache>,
}

/// What depends only on h, and the scratch buffers of one inversion.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct StepCache {
    pub(crate) step_s: f64,
    pub(crate) f: DMatrix<f64>,
    pub(crate) g0: DMatrix<f64>,
    pub(crate) g1: DMatrix<f64>,
    power: DMatrix<f64>,
    scratch: DMatrix<f64>,
    system: DMatrix<f64>,
    acc: Vec<f64>,
    tmp: Vec<f64>,
}

impl VectorStableInversion {
    /// The inversion for `Qu` (k x k, every eigenvalue Re > 1e-6), `P` (k x m), `X` (m x k).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch)/[`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry) for bad matrices, [`Error::NotAntiStable`](crate::DesignError::NotAntiStable) for
    /// an eigenvalue of Qu with `Re <= 1e-6`.
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use nmp_ilc::VectorStableInversion;
    /// // eps' = 2 eps + e_y: a constant e_y = 1 has the periodic solution eps = -1/2; psi = e_y + 4 eps = -1.
    /// let mut inv = VectorStableInversion::new(
    ///     DMatrix::from_element(1, 1, 2.0), DMatrix::from_element(1, 1, 1.0), DMatrix::from_element(1, 1, 4.0))?;
    /// let (mut eps, mut psi) = (vec![0.0; 50], vec![0.0; 50]);
    /// inv.invert(&vec![1.0; 50], 0.01, &mut eps, &mut psi)?;
    /// assert!(eps.iter().all(|e| (e + 0.5).abs() < 1e-13) && psi.iter().all(|p| (p + 1.0).abs() < 1e-12));
    /// # Ok::<(), nmp_ilc::Error>(())
    /// ```
    pub fn new(qu: DMatrix<f64>, p: DMatrix<f64>, x: DMatrix<f64>) -> Result<Self> {
        let k = qu.nrows();
        check_matrix("Qu", &qu, k, k)?;
        let m = x.nrows().max(1);
        check_matrix("P", &p, k, m)?;
        check_matrix("X", &x, m, k)?;
        if let Some(q) = eigenvalues("eigenvalues of Qu", &qu)?.iter().find(|q| q.re <= IMAGINARY_AXIS_MARGIN) {
            return Err(Error::Design(DesignError::NotAntiStable {
                re: q.re,
                im: q.im,
                margin: IMAGINARY_AXIS_MARGIN,
            }));
        }
        Ok(Self::from_parts(qu, p, x))
    }

    pub(crate) fn from_parts(qu: DMatrix<f64>, p: DMatrix<f64>, x: DMatrix<f64>) -> Self {
        Self { qu, p, x, cache: None }
    }

    /// k, the number of unstable modes (length of eps per sample).
    pub fn components(&self) -> usize {
        self.qu.nrows()
    }

    /// m, the number of outputs (1 today).
    pub fn outputs(&self) -> usize {
        self.x.nrows()
    }

    /// Qu.
    pub fn qu(&self) -> &DMatrix<f64> {
        &self.qu
    }

    /// P.
    pub fn p(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// X.
    pub fn x(&self) -> &DMatrix<f64> {
        &self.x
    }

    /// Computes and caches the step matrices F, G0, G1 for step h (allocates; a no-op if h is cached).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) if `step_s` is not > 0 and finite, or `||Qu|| h` is absurdly large.
    pub fn prepare(&mut self, step_s: f64) -> Result<()> {
        positive("step_s", step_s)?;
        if self.cache.as_ref().is_some_and(|c| c.step_s.to_bits() == step_s.to_bits()) {
            return Ok(());
        }
        self.cache = Some(self.step_matrices(step_s)?);
        Ok(())
    }

    pub(crate) fn step_matrices(&self, step_s: f64) -> Result<StepCache> {
        let k = self.components();
        let mut aug = DMatrix::zeros(3 * k, 3 * k);
        aug.view_mut((0, 0), (k, k)).copy_from(&(-&self.qu * step_s));
        for i in 0..k {
            aug[(i, k + i)] = step_s;
            aug[(k + i, 2 * k + i)] = step_s;
        }
        let e = expm(&aug)?;
        let f = e.view((0, 0), (k, k)).into_owned();
        let f1 = e.view((0, k), (k, k)).into_owned();
        let f2 = e.view((0, 2 * k), (k, k)).into_owned() / step_s;
        let g0 = -(&f2 * &self.p);
        let g1 = -((f1 - f2) * &self.p);
        Ok(StepCache {
            step_s,
            f,
            g0,
            g1,
            power: DMatrix::zeros(k, k),
            scratch: DMatrix::zeros(k, k),
            system: DMatrix::zeros(k, k),
            acc: vec![0.0; k],
            tmp: vec![0.0; k],
        })
    }

    /// `D(z) = I + X (I - z F)^-1 (G0 + G1 z)` (m x m): the exact response of the sampled inversion to
    /// `e_y[i] = Y z^i` with `z^N = 1` is `psi[i] = D(z) Y z^i`.
    ///
    /// # Errors
    /// As [`VectorStableInversion::prepare`]; [`Error::SingularMatrix`](crate::DesignError::SingularMatrix) if `I - z F` is singular.
    pub fn discrete_response(&self, z: Complex64, step_s: f64) -> Result<DMatrix<Complex64>> {
        positive("step_s", step_s)?;
        let owned;
        let cache = match &self.cache {
            Some(c) if c.step_s.to_bits() == step_s.to_bits() => c,
            _ => {
                owned = self.step_matrices(step_s)?;
                &owned
            }
        };
        let k = self.components();
        let m = self.outputs();
        let c = |v: &f64| Complex64::new(*v, 0.0);
        let mut lhs = cache.f.map(|v| -z * v);
        for i in 0..k {
            lhs[(i, i)] += 1.0;
        }
        let rhs = cache.g0.map(|v| c(&v)) + cache.g1.map(|v| z * v);
        let mut d = DMatrix::<Complex64>::identity(m, m);
        if k > 0 {
            let sol = lhs.lu().solve(&rhs).ok_or(Error::Design(DesignError::SingularMatrix { what: "I - z F" }))?;
            d += self.x.map(|v| c(&v)) * sol;
        }
        Ok(d)
    }

    /// The periodic solution `eps` (N k values, sample-major: `eps_out[i k + j]` is component j at sample i)
    /// and `psi = e_y + X eps` (N m values) for one period `e_y` (N m values, sample-major) at step h.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`](crate::InputError::InvalidParameter) for a bad `step_s`; [`Error::LengthMismatch`](crate::InputError::LengthMismatch) if the buffers disagree;
    /// [`Error::SingularMatrix`](crate::DesignError::SingularMatrix) if `I - F^N` is singular (not for anti-stable Qu).
    pub fn invert(&mut self, e_y: &[f64], step_s: f64, eps_out: &mut [f64], psi_out: &mut [f64]) -> Result<()> {
        let (k, m) = (self.components(), self.outputs());
        if !e_y.len().is_multiple_of(m) {
            return Err(Error::Input(InputError::LengthMismatch {
                what: "e_y (a multiple of the outputs)",
                expected: e_y.len() / m * m,
                got: e_y.len(),
            }));
        }
        let samples = e_y.len() / m;
        if psi_out.len() != e_y.len() {
            return Err(Error::Input(InputError::LengthMismatch {
                what: "psi buffer",
                expected: e_y.len(),
                got: psi_out.len(),
            }));
        }
        if eps_out.len() != samples * k {
            return Err(Error::Input(InputError::LengthMismatch {
                what: "eps buffer",
                expected: samples * k,
                got: eps_out.len(),
            }));
        }
        self.prepare(step_s)?;
        if samples == 0 {
            return Ok(());
        }
        let x = &self.x;
        let Some(cache) = self.cache.as_mut() else {
            return Err(Error::Design(DesignError::SingularMatrix { what: "the inversion's step cache" }));
        };
        if k > 0 {
            cache.periodic_solution(e_y, m, samples, eps_out)?;
        }
        if (k, m) == (1, 1) {
            // One zero, one output: the same sums, psi_i = e_y,i + x eps_i, without the index arithmetic.
            let x = x[(0, 0)];
            for ((psi, &e), &eps) in psi_out.iter_mut().zip(e_y).zip(eps_out.iter()) {
                *psi = e + x * eps;
            }
            return Ok(());
        }
        for i in 0..samples {
            for o in 0..m {
                let mut v = e_y[i * m + o];
                for j in 0..k {
                    v += x[(o, j)] * eps_out[i * k + j];
                }
                psi_out[i * m + o] = v;
            }
        }
        Ok(())
    }
}

impl StepCache {
    /// Two backward sweeps (see [`VectorStableInversion`]), no allocation.
    fn periodic_solution(&mut self, e_y: &[f64], m: usize, samples: usize, eps_out: &mut [f64]) -> Result<()> {
        if self.f.nrows() == 1 && m == 1 {
            return self.scalar_periodic_solution(e_y, samples, eps_out);
        }
        self.matrix_periodic_solution(e_y, m, samples, eps_out)
    }

    /// [`StepCache::periodic_solution`] in matrices (any k, m).
    fn matrix_periodic_solution(&mut self, e_y: &[f64], m: usize, samples: usize, eps_out: &mut [f64]) -> Result<()> {
        let k = self.f.nrows();
        // Sweep 1 from eps_N = 0: acc = Σ_i F^i c_i.
        self.acc.iter_mut().for_each(|v| *v = 0.0);
        for i in (0..samples).rev() {
            self.backward_step(e_y, m, samples, i);
        }
        // power = F^N by repeated squaring; system = I - F^N.
        self.power.fill_with_identity();
        self.system.copy_from(&self.f); // running square F^(2^j)
        let mut remaining = samples;
        while remaining > 0 {
            if remaining & 1 == 1 {
                self.power.mul_to(&self.system, &mut self.scratch);
                self.power.copy_from(&self.scratch);
            }
            remaining >>= 1;
            if remaining > 0 {
                self.system.mul_to(&self.system, &mut self.scratch);
                self.system.copy_from(&self.scratch);
            }
        }
        for c in 0..k {
            for r in 0..k {
                let id = if r == c { 1.0 } else { 0.0 };
                self.system[(r, c)] = id - self.power[(r, c)];
            }
        }
        // eps_0 = (I - F^N)^-1 acc, Gaussian elimination with partial pivoting in place.
        solve_in_place(&mut self.system, &mut self.acc)?;
        // Sweep 2 from eps_N = eps_0.
        for i in (0..samples).rev() {
            self.backward_step(e_y, m, samples, i);
            eps_out[i * k..(i + 1) * k].copy_from_slice(&self.acc);
        }
        Ok(())
    }

    /// [`StepCache::periodic_solution`] for one unstable zero and one output (the paper's case): the same
    /// sweeps in scalars, `eps_0 = acc / (1 - F^N)`, the operations in the same order.
    fn scalar_periodic_solution(&mut self, e_y: &[f64], samples: usize, eps_out: &mut [f64]) -> Result<()> {
        let (f, g0, g1) = (self.f[(0, 0)], self.g0[(0, 0)], self.g1[(0, 0)]);
        let sweep = |mut acc: f64, eps_out: &mut [f64], record: bool| {
            let mut next = e_y[0];
            for i in (0..samples).rev() {
                let here = e_y[i];
                acc = 0.0 + f * acc + (g0 * here + g1 * next);
                next = here;
                if record {
                    eps_out[i] = acc;
                }
            }
            acc
        };
        let acc = sweep(0.0, eps_out, false);
        let mut power = 1.0;
        let (mut square, mut remaining) = (f, samples);
        while remaining > 0 {
            if remaining & 1 == 1 {
                power *= square;
            }
            remaining >>= 1;
            if remaining > 0 {
                square *= square;
            }
        }
        let system = 1.0 - power;
        // The 1 x 1 case of `solve_in_place`'s pivot test.
        if system.is_nan() || system == 0.0 {
            return Err(Error::Design(DesignError::SingularMatrix { what: "I - F^N" }));
        }
        sweep(acc / system, eps_out, true);
        self.acc[0] = eps_out[0];
        Ok(())
    }

    /// `acc <- F acc + G0 y_i + G1 y_(i+1)`.
    #[inline]
    fn backward_step(&mut self, e_y: &[f64], m: usize, samples: usize, i: usize) {
        let k = self.f.nrows();
        let next = if i + 1 == samples { 0 } else { i + 1 };
        for r in 0..k {
            let mut v = 0.0;
            for c in 0..k {
                v += self.f[(r, c)] * self.acc[c];
            }
            for o in 0..m {
                v += self.g0[(r, o)] * e_y[i * m + o] + self.g1[(r, o)] * e_y[next * m + o];
            }
            self.tmp[r] = v;
        }
        self.acc.copy_from_slice(&self.tmp);
    }
}

/// Solves `a x = b` in place (b becomes x) by Gaussian elimination with partial pivoting.
fn solve_in_place(a: &mut DMatrix<f64>, b: &mut [f64]) -> Result<()> {
    let k = a.nrows();
    let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    for col in 0..k {
        let (pivot_row, pivot) = (col..k)
            .map(|r| (r, a[(r, col)].abs()))
            .fold((col, -1.0), |best, cur| if cur.1 > best.1 { cur } else { best });
        if pivot.is_nan() || pivot <= 1e-14 * scale {
            return Err(Error::Design(DesignError::SingularMatrix { what: "I - F^N" }));
        }
        if pivot_row != col {
            a.swap_rows(col, pivot_row);
            b.swap(col, pivot_row);
        }
        for r in col + 1..k {
            let factor = a[(r, col)] / a[(col, col)];
            if factor != 0.0 {
                for c in col..k {
                    let v = a[(col, c)];
                    a[(r, c)] -= factor * v;
                }
                b[r] -= factor * b[col];
            }
        }
    }
    for col in (0..k).rev() {
        let mut v = b[col];
        for c in col + 1..k {
            v -= a[(col, c)] * b[c];
        }
        b[col] = v / a[(col, col)];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scalar sweeps of one zero and one output are the matrix sweeps' arithmetic: equal bit for bit.
    #[test]
    fn the_scalar_periodic_solution_is_the_matrix_one() {
        let mut inversion = VectorStableInversion::new(
            DMatrix::from_element(1, 1, 3.3),
            DMatrix::from_element(1, 1, -0.7),
            DMatrix::from_element(1, 1, 1.9),
        )
        .unwrap();
        inversion.prepare(1e-3).unwrap();
        let e_y: Vec<f64> = (0..997).map(|i| (0.013 * i as f64).sin() + 0.1 * (0.31 * i as f64).cos()).collect();
        let cache = inversion.cache.as_mut().unwrap();
        let (mut scalar, mut matrix) = (vec![0.0; e_y.len()], vec![0.0; e_y.len()]);
        cache.periodic_solution(&e_y, 1, e_y.len(), &mut scalar).unwrap();
        cache.matrix_periodic_solution(&e_y, 1, e_y.len(), &mut matrix).unwrap();
        assert!(scalar.iter().zip(&matrix).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(scalar.iter().any(|&v| v != 0.0));
    }
}
