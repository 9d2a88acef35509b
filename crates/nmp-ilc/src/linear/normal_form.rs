//! Relative degree, controllability, output redefinition, the linear normal form and the split of its zero
//! dynamics into unstable and stable parts (matrix sign function).

use crate::error::{DesignError, InputError};
use nalgebra::{DMatrix, SVD};
use num_complex::Complex64;

use super::matrix::{IMAGINARY_AXIS_MARGIN, check_finite, check_matrix, eigenvalues, monic_from_roots, norm1};
use crate::error::{Error, Result};

/// Relative tolerance of the relative-degree test: `|C_p A^(k-1) B| > 1e-10 ||C_p|| ||A^(k-1) B||`.
pub const RELATIVE_DEGREE_TOLERANCE: f64 = 1e-10;

/// Relative tolerance of the staircase controllability test (new directions below `1e-10 ||A||_F` are zero).
pub const CONTROLLABILITY_TOLERANCE: f64 = 1e-10;

/// Most Newton iterations of the matrix sign function.
pub const MAX_SIGN_ITERATIONS: usize = 100;

/// Checks `A` (n x n, n >= 1), `B` (n x 1) and `C_p` (1 x n): shapes and finite entries (the single-input
/// entry points; [`Error::UnsupportedInputCount`](crate::DesignError::UnsupportedInputCount) for more columns of B).
pub(crate) fn check_plant(a: &DMatrix<f64>, b: &DMatrix<f64>, c_p: &DMatrix<f64>) -> Result<usize> {
    let n = check_state_matrix(a)?;
    if b.ncols() != 1 && b.nrows() == n {
        return Err(Error::Design(DesignError::UnsupportedInputCount { inputs: b.ncols() }));
    }
    check_matrix("B", b, n, 1)?;
    check_matrix("C_p", c_p, 1, n)?;
    Ok(n)
}

/// Checks a square plant: `A` (n x n, n >= 1), `B` (n x m, m >= 1), `C_p` (m x n), finite entries; returns
/// (n, m). [`Error::NonSquarePlant`](crate::DesignError::NonSquarePlant) if C_p has not as many rows as B has columns,
/// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch) if m > n.
pub(crate) fn check_square_plant(a: &DMatrix<f64>, b: &DMatrix<f64>, c_p: &DMatrix<f64>) -> Result<(usize, usize)> {
    let n = check_state_matrix(a)?;
    let m = b.ncols().max(1);
    check_matrix("B", b, n, m)?;
    if c_p.nrows() != m && c_p.ncols() == n {
        return Err(Error::Design(DesignError::NonSquarePlant { inputs: m, outputs: c_p.nrows() }));
    }
    check_matrix("C_p", c_p, m, n)?;
    if m > n {
        // D = C_y B would have rank <= n < m; rejected here so that L ((n-m) x n) is never formed.
        return Err(Error::Input(InputError::DimensionMismatch {
            what: "B (more inputs than states)",
            rows: n,
            cols: m,
            expected_rows: n,
            expected_cols: n,
        }));
    }
    Ok((n, m))
}

fn check_state_matrix(a: &DMatrix<f64>) -> Result<usize> {
    let n = a.nrows();
    if n == 0 {
        return Err(Error::Input(InputError::DimensionMismatch {
            what: "A",
            rows: 0,
            cols: a.ncols(),
            expected_rows: 1,
            expected_cols: 1,
        }));
    }
    check_matrix("A", a, n, n)?;
    Ok(n)
}

/// The relative degree r of `p = C_p z` for `z' = A z + B u`: the first `k >= 1` with
/// `|C_p A^(k-1) B| > 1e-10 ||C_p|| ||A^(k-1) B||` (2-norms): the Markov parameter against the size of the
/// operands of its last inner product, which bounds the rounding error. The bound
/// `||C_p|| ||A||^(k-1) ||B||` would call legitimate plants with one large entry of A "undefined" (a
/// companion form with `||A|| = 1e4` and r = 6 gives a ratio 1e-20). `A^(k-1) B` is normalised at every
/// step, so nothing overflows.
///
/// # Errors
/// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch), [`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry), [`Error::UnsupportedInputCount`](crate::DesignError::UnsupportedInputCount) for bad
/// arguments; [`Error::UndefinedRelativeDegree`](crate::DesignError::UndefinedRelativeDegree) if no `k <= n` qualifies.
///
/// # Example
/// ```
/// use nalgebra::DMatrix;
/// // A double integrator with p = position: r = 2.
/// let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
/// let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
/// let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
/// assert_eq!(nmp_ilc::relative_degree(&a, &b, &c)?, 2);
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
pub fn relative_degree(a: &DMatrix<f64>, b: &DMatrix<f64>, c_p: &DMatrix<f64>) -> Result<usize> {
    let n = check_plant(a, b, c_p)?;
    output_relative_degree(a, b, c_p, n)
}

/// The relative degrees `r_i` of the tracked outputs `p_i = C_p,i z` (row i of C_p) of `z' = A z + B u`
/// (B n x m, any m >= 1, C_p with any number of rows): for each row, the first `k >= 1` with
/// `||C_p,i A^(k-1) B|| > 1e-10 ||C_p,i|| ||A^(k-1) B||` (2-norm of the row, Frobenius norm of the
/// n x m block), as [`relative_degree`] does for one input and one output (the same numbers for m = 1).
///
/// # Errors
/// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch), [`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry) for bad arguments;
/// [`Error::UndefinedRelativeDegree`](crate::DesignError::UndefinedRelativeDegree) if some output has no `k <= n` that qualifies.
///
/// # Example
/// ```
/// use nalgebra::DMatrix;
/// // Two double integrators and a first-order lag, position outputs: r = (2, 1).
/// let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]);
/// let b = DMatrix::from_row_slice(3, 2, &[0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
/// let c = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
/// assert_eq!(nmp_ilc::relative_degrees(&a, &b, &c)?, vec![2, 1]);
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
pub fn relative_degrees(a: &DMatrix<f64>, b: &DMatrix<f64>, c_p: &DMatrix<f64>) -> Result<Vec<usize>> {
    let n = check_state_matrix(a)?;
    check_matrix("B", b, n, b.ncols().max(1))?;
    check_matrix("C_p", c_p, c_p.nrows().max(1), n)?;
    (0..c_p.nrows()).map(|i| output_relative_degree(a, b, &c_p.rows(i, 1).into_owned(), n)).collect()
}

/// The relative degree of one output row `c` (1 x n) of `z' = A z + B u` (see [`relative_degrees`]).
fn output_relative_degree(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, n: usize) -> Result<usize> {
    let undefined =
        Error::Design(DesignError::UndefinedRelativeDegree { states: n, tolerance: RELATIVE_DEGREE_TOLERANCE });
    let norm_c = c.norm();
    if norm_c == 0.0 {
        return Err(undefined);
    }
    let mut w = b.clone(); // A^(k-1) B, normalised
    for k in 1..=n {
        let norm_w = w.norm();
        if norm_w.is_nan() || norm_w <= 0.0 {
            return Err(undefined);
        }
        w /= norm_w;
        let value = (c * &w).norm() / norm_c;
        if value > RELATIVE_DEGREE_TOLERANCE {
            return Ok(k);
        }
        w = a * w;
    }
    Err(undefined)
}

/// Dimension of the controllable subspace of (A, B) by the orthogonal staircase (block Arnoldi) reduction:
/// `V_1` an orthonormal basis of range B, then repeatedly the part of `A V_j` orthogonal to all previous
/// blocks (twice Gram-Schmidt), its rank decided by an SVD with threshold `1e-10 ||A||_F` (`1e-10 ||B||_F`
/// for B). At most n blocks.
pub(crate) fn controllable_dimension(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<usize> {
    let n = a.nrows();
    let mut basis: Vec<DMatrix<f64>> = Vec::new(); // n x 1 columns, orthonormal
    let mut block = b.clone();
    let mut threshold = CONTROLLABILITY_TOLERANCE * b.norm();
    for _ in 0..=n {
        for _ in 0..2 {
            for q in &basis {
                let proj = q * (q.transpose() * &block);
                block -= proj;
            }
        }
        if block.ncols() == 0 || basis.len() == n {
            break;
        }
        let svd = SVD::try_new(block.clone(), true, false, f64::EPSILON, 200 * n.max(block.ncols())).ok_or(
            Error::Design(DesignError::NotConverged {
                what: "staircase SVD",
                iterations: 200 * n,
                residual: f64::NAN,
                tolerance: 0.0,
            }),
        )?;
        let u = svd.u.as_ref().ok_or(Error::Design(DesignError::SingularMatrix { what: "staircase SVD" }))?;
        let mut new = Vec::new();
        for (i, &sigma) in svd.singular_values.iter().enumerate() {
            if sigma > threshold && basis.len() + new.len() < n {
                new.push(u.column(i).into_owned());
            }
        }
        if new.is_empty() {
            break;
        }
        let new_block = DMatrix::from_columns(&new);
        block = a * &new_block;
        for col in new {
            basis.push(DMatrix::from_column_slice(n, 1, col.as_slice()));
        }
        threshold = CONTROLLABILITY_TOLERANCE * a.norm();
    }
    Ok(basis.len())
}

/// Real coefficients `a_0 .. a_(r-2)` of the monic output polynomial with the given roots.
///
/// # Errors
/// [`Error::OutputPoleNotStable`](crate::DesignError::OutputPoleNotStable) for a non-finite pole or `Re >= 0`; [`Error::OutputPolesNotConjugate`](crate::DesignError::OutputPolesNotConjugate) if a
/// complex pole has no conjugate partner (within `1e-9 (1 + |pole|)`).
pub(crate) fn output_polynomial(poles: &[Complex64]) -> Result<Vec<f64>> {
    for p in poles {
        if !(p.re.is_finite() && p.im.is_finite()) || p.re >= 0.0 {
            return Err(Error::Design(DesignError::OutputPoleNotStable { re: p.re, im: p.im }));
        }
    }
    let mut used = vec![false; poles.len()];
    for (i, p) in poles.iter().enumerate() {
        if p.im == 0.0 || used[i] {
            continue;
        }
        let partner =
            (0..poles.len()).find(|&j| j != i && !used[j] && (poles[j] - p.conj()).norm() <= 1e-9 * (1.0 + p.norm()));
        match partner {
            Some(j) => {
                used[i] = true;
                used[j] = true;
            }
            None => return Err(Error::Design(DesignError::OutputPolesNotConjugate { re: p.re, im: p.im })),
        }
    }
    Ok(monic_from_roots(poles))
}

/// Largest condition number of the row-scaled decoupling matrix D (each row divided by its 2-norm, as the
/// outputs' units are arbitrary) accepted by [`LinearNormalForm::square`].
pub const DECOUPLING_CONDITION_LIMIT: f64 = 1e10;

/// The linear normal form of a square plant `z' = A z + B u` (B n x m) for the redefined outputs
/// `y = C_y z` (m of them, each of relative degree 1); m = 1 is the single-input case.
///
/// Per tracked output `p_i = C_p,i z` of relative degree `r_i`, the redefined output is
/// `y_i = p_i^(r_i-1) + a_i,(r_i-2) p_i^(r_i-2) + .. + a_i,0 p_i` (its `r_i - 1` output poles), i.e. row i of
/// `C_y` is `Σ_k a_i,k C_p,i A^k` (`a_i,(r_i-1) = 1`), and row i of the decoupling matrix `D = C_y B` (m x m)
/// is `C_p,i A^(r_i-1) B`. D must be invertible (for m = 1, `D = b0`).
///
/// `L` ((n-m) x n) has orthonormal rows spanning the left null space of B (`L B = 0`), from a Householder QR
/// of `[B, I]`; `T = [C_y; L]`, `T^-1 = [B D^-1, Π L^T]` with the oblique projector `Π = I - B D^-1 C_y`
/// (`C_y B D^-1 = I`, `C_y Π = 0`, `L B = 0`, `L Π L^T = L L^T = I`). In `xi = C_y z` (m states),
/// `eta = L z` (n - m states), `z = B D^-1 xi + Π L^T eta`, so
/// `xi' = A11 xi + A12 eta + D u`, `eta' = A21 xi + Q eta` with `A11 = C_y A B D^-1`, `A12 = C_y A Π L^T`,
/// `A21 = L A B D^-1`, `Q = L A Π L^T`. The eigenvalues of Q are the transmission zeros of (A, B, C_y): the
/// zeros of (A, B, C_p) (`n - Σ r_i` of them, as D is invertible) and every output's output poles.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearNormalForm {
    relative_degrees: Vec<usize>,
    output_coefficients: Vec<Vec<f64>>,
    c_y: DMatrix<f64>,
    decoupling: DMatrix<f64>,
    decoupling_inverse: DMatrix<f64>,
    decoupling_condition: f64,
    l: DMatrix<f64>,
    a11: DMatrix<f64>,
    a12: DMatrix<f64>,
    a21: DMatrix<f64>,
    q: DMatrix<f64>,
    zeros: Vec<Complex64>,
    split: ZeroDynamicsSplit,
}

impl LinearNormalForm {
    /// The normal form of a single-input plant (A, B n x 1, C_p 1 x n) with the output poles (r - 1 of them)
    /// of the redefined output: [`LinearNormalForm::square`] with m = 1.
    ///
    /// # Errors
    /// Bad shapes or entries ([`Error::UnsupportedInputCount`](crate::DesignError::UnsupportedInputCount) for more than one column of B),
    /// [`Error::UndefinedRelativeDegree`](crate::DesignError::UndefinedRelativeDegree), [`Error::Uncontrollable`](crate::DesignError::Uncontrollable), [`Error::OutputPoleCount`](crate::DesignError::OutputPoleCount),
    /// [`Error::OutputPoleNotStable`](crate::DesignError::OutputPoleNotStable), [`Error::OutputPolesNotConjugate`](crate::DesignError::OutputPolesNotConjugate), [`Error::ZeroNearImaginaryAxis`](crate::DesignError::ZeroNearImaginaryAxis),
    /// and the split's errors ([`ZeroDynamicsSplit::new`]).
    pub fn new(a: &DMatrix<f64>, b: &DMatrix<f64>, c_p: &DMatrix<f64>, output_poles: &[Complex64]) -> Result<Self> {
        check_plant(a, b, c_p)?;
        Self::square(a, b, c_p, &[output_poles.to_vec()])
    }

    /// The normal form of a square plant: A (n x n), B (n x m), C_p (m x n), and for each tracked output i
    /// the `r_i - 1` output poles of its redefined output (`output_poles[i]`).
    ///
    /// # Errors
    /// Bad shapes or entries, [`Error::NonSquarePlant`](crate::DesignError::NonSquarePlant), [`Error::UndefinedRelativeDegree`](crate::DesignError::UndefinedRelativeDegree),
    /// [`Error::Uncontrollable`](crate::DesignError::Uncontrollable), [`Error::OutputPoleLists`](crate::DesignError::OutputPoleLists), [`Error::OutputPoleCount`](crate::DesignError::OutputPoleCount),
    /// [`Error::OutputPoleNotStable`](crate::DesignError::OutputPoleNotStable), [`Error::OutputPolesNotConjugate`](crate::DesignError::OutputPolesNotConjugate), [`Error::SingularDecoupling`](crate::DesignError::SingularDecoupling) if
    /// the row-scaled D has a condition number above [`DECOUPLING_CONDITION_LIMIT`],
    /// [`Error::ZeroNearImaginaryAxis`](crate::DesignError::ZeroNearImaginaryAxis), and the split's errors ([`ZeroDynamicsSplit::new`]).
    pub fn square(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        c_p: &DMatrix<f64>,
        output_poles: &[Vec<Complex64>],
    ) -> Result<Self> {
        let (n, m) = check_square_plant(a, b, c_p)?;
        let relative_degrees = relative_degrees(a, b, c_p)?;
        let controllable = controllable_dimension(a, b)?;
        if controllable < n {
            return Err(Error::Design(DesignError::Uncontrollable {
                controllable,
                states: n,
                tolerance: CONTROLLABILITY_TOLERANCE,
            }));
        }
        if output_poles.len() != m {
            return Err(Error::Design(DesignError::OutputPoleLists { outputs: m, lists: output_poles.len() }));
        }
        let mut output_coefficients = Vec::with_capacity(m);
        let mut c_y = DMatrix::zeros(m, n);
        for (i, (&r, poles)) in relative_degrees.iter().zip(output_poles).enumerate() {
            if poles.len() != r - 1 {
                return Err(Error::Design(DesignError::OutputPoleCount {
                    relative_degree: r,
                    expected: r - 1,
                    got: poles.len(),
                }));
            }
            let coefficients = output_polynomial(poles)?;
            // Row i of C_y = Σ_k a_i,k C_p,i A^k, a_i,(r_i-1) = 1.
            let mut row = c_p.rows(i, 1).into_owned();
            let mut c_row = DMatrix::zeros(1, n);
            for k in 0..r {
                let coefficient = coefficients.get(k).copied().unwrap_or(1.0);
                c_row += &row * coefficient;
                row = &row * a;
            }
            c_y.rows_mut(i, 1).copy_from(&c_row);
            output_coefficients.push(coefficients);
        }
        let decoupling = &c_y * b;
        let (decoupling_inverse, decoupling_condition) = invert_decoupling(&decoupling)?;
        // L: the last n - m columns of the full Q of [B, I] (Q^T B is upper triangular, B has rank m).
        let mut stacked = DMatrix::zeros(n, n + m);
        stacked.view_mut((0, 0), (n, m)).copy_from(b);
        stacked.view_mut((0, m), (n, n)).fill_with_identity();
        let q_full = stacked.qr().q();
        let l = q_full.columns(m, n - m).transpose();
        let b_d_inv = b * &decoupling_inverse;
        let pi = DMatrix::identity(n, n) - &b_d_inv * &c_y;
        let t_eta = &pi * l.transpose();
        let ab = a * &b_d_inv;
        let a11 = &c_y * &ab;
        let a12 = &c_y * a * &t_eta;
        let a21 = &l * &ab;
        let q = &l * a * &t_eta;
        check_finite("Q", &q)?;
        let zeros = eigenvalues("eigenvalues of Q", &q)?;
        if let Some(z) = zeros.iter().find(|z| z.re.abs() < IMAGINARY_AXIS_MARGIN) {
            return Err(Error::Design(DesignError::ZeroNearImaginaryAxis {
                re: z.re,
                im: z.im,
                margin: IMAGINARY_AXIS_MARGIN,
            }));
        }
        let unstable = zeros.iter().filter(|z| z.re > 0.0).count();
        let split = ZeroDynamicsSplit::new(&q, &a21, unstable)?;
        Ok(Self {
            relative_degrees,
            output_coefficients,
            c_y,
            decoupling,
            decoupling_inverse,
            decoupling_condition,
            l,
            a11,
            a12,
            a21,
            q,
            zeros,
            split,
        })
    }

    /// m, the number of inputs and of tracked outputs.
    pub fn outputs(&self) -> usize {
        self.relative_degrees.len()
    }

    /// The relative degree r of p (for m > 1: of the first output, see
    /// [`LinearNormalForm::relative_degrees`]).
    pub fn relative_degree(&self) -> usize {
        self.relative_degrees[0]
    }

    /// The relative degrees `r_i`, one per tracked output.
    pub fn relative_degrees(&self) -> &[usize] {
        &self.relative_degrees
    }

    /// `a_0 .. a_(r-2)` of `y = p^(r-1) + a_(r-2) p^(r-2) + .. + a_0 p` (for m > 1: of the first output, see
    /// [`LinearNormalForm::output_coefficient_lists`]).
    pub fn output_coefficients(&self) -> &[f64] {
        &self.output_coefficients[0]
    }

    /// Per output i, `a_i,0 .. a_i,(r_i-2)` of `y_i = p_i^(r_i-1) + .. + a_i,0 p_i`.
    pub fn output_coefficient_lists(&self) -> &[Vec<f64>] {
        &self.output_coefficients
    }

    /// `C_y` (m x n), row i `Σ_k a_i,k C_p,i A^k`.
    pub fn c_y(&self) -> &DMatrix<f64> {
        &self.c_y
    }

    /// `b0 = C_y B = C_p A^(r-1) B` (may be negative); for m > 1 the entry (0, 0) of
    /// [`LinearNormalForm::decoupling`].
    pub fn b0(&self) -> f64 {
        self.decoupling[(0, 0)]
    }

    /// The decoupling matrix `D = C_y B` (m x m, invertible), row i `C_p,i A^(r_i-1) B`.
    pub fn decoupling(&self) -> &DMatrix<f64> {
        &self.decoupling
    }

    /// `D^-1` (m x m).
    pub fn decoupling_inverse(&self) -> &DMatrix<f64> {
        &self.decoupling_inverse
    }

    /// The 2-norm condition number of D (largest over smallest singular value; 1 for m = 1).
    pub fn decoupling_condition(&self) -> f64 {
        self.decoupling_condition
    }

    /// L ((n-m) x n), orthonormal rows, `L B = 0`.
    pub fn l(&self) -> &DMatrix<f64> {
        &self.l
    }

    /// `A11 = C_y A B D^-1` (m x m).
    pub fn a11(&self) -> &DMatrix<f64> {
        &self.a11
    }

    /// `A12 = C_y A Π L^T` (m x (n-m)).
    pub fn a12(&self) -> &DMatrix<f64> {
        &self.a12
    }

    /// `A21 = L A B D^-1` ((n-m) x m).
    pub fn a21(&self) -> &DMatrix<f64> {
        &self.a21
    }

    /// `Q = L A Π L^T` ((n-m) x (n-m)), the zero dynamics.
    pub fn q(&self) -> &DMatrix<f64> {
        &self.q
    }

    /// The transmission zeros of (A, B, C_y) = eig(Q), sorted by real then imaginary part.
    pub fn zeros(&self) -> &[Complex64] {
        &self.zeros
    }

    /// The split of the zero dynamics.
    pub fn split(&self) -> &ZeroDynamicsSplit {
        &self.split
    }
}

/// `D^-1` and the 2-norm condition number of D, after checking the condition number of the row-scaled D
/// against [`DECOUPLING_CONDITION_LIMIT`].
fn invert_decoupling(d: &DMatrix<f64>) -> Result<(DMatrix<f64>, f64)> {
    let m = d.nrows();
    let singular_values = |x: &DMatrix<f64>| -> Result<(f64, f64)> {
        let svd = SVD::try_new(x.clone(), false, false, f64::EPSILON, 200 * m).ok_or(Error::Design(
            DesignError::NotConverged {
                what: "SVD of the decoupling matrix",
                iterations: 200 * m,
                residual: f64::NAN,
                tolerance: f64::EPSILON,
            },
        ))?;
        let sv = &svd.singular_values;
        Ok((sv.max(), sv.min()))
    };
    let (hi, lo) = singular_values(d)?;
    let condition = if lo > 0.0 { hi / lo } else { f64::INFINITY };
    let mut scaled = d.clone();
    for mut row in scaled.row_iter_mut() {
        let norm = row.norm();
        if norm > 0.0 {
            row /= norm;
        }
    }
    let (hi_s, lo_s) = singular_values(&scaled)?;
    let scaled_condition = if lo_s > 0.0 { hi_s / lo_s } else { f64::INFINITY };
    let singular = Error::Design(DesignError::SingularDecoupling {
        size: m,
        entries: d.transpose().as_slice().to_vec(),
        condition,
        scaled_condition,
        limit: DECOUPLING_CONDITION_LIMIT,
    });
    if scaled_condition.is_nan() || scaled_condition > DECOUPLING_CONDITION_LIMIT {
        return Err(singular);
    }
    let inverse = d.clone().lu().try_inverse().ok_or(singular)?;
    check_finite("D^-1", &inverse)?;
    Ok((inverse, condition))
}

/// The zero dynamics `eta' = A21 xi + Q eta` split into the unstable and stable left invariant subspaces of Q:
/// `eta_u = W_u eta`, `eta_s = W_s eta` with `W_u Q = Qu W_u`, `W_s Q = Qs W_s` (orthonormal rows), so
/// `eta_u' = P xi + Qu eta_u` and `eta_s' = Ps xi + Qs eta_s`, neither driven by the other.
///
/// Construction: the matrix sign function `S = sign(Q)` by the Newton iteration `S <- (mu S + (mu S)^-1) / 2`
/// with determinant scaling `mu = |det S|^(-1/d)` (dropped once the relative change is below 1e-2; at most
/// [`MAX_SIGN_ITERATIONS`]); the spectral projectors `(I ± S) / 2` have the left invariant subspaces as row
/// spaces, whose orthonormal bases are the leading right singular vectors. No eigenvectors are used, so
/// repeated, close and complex zeros are handled alike.
#[derive(Debug, Clone, PartialEq)]
pub struct ZeroDynamicsSplit {
    w_u: DMatrix<f64>,
    w_s: DMatrix<f64>,
    qu: DMatrix<f64>,
    qs: DMatrix<f64>,
    p: DMatrix<f64>,
    ps: DMatrix<f64>,
}

impl ZeroDynamicsSplit {
    /// Splits `eta' = A21 xi + Q eta` (Q d x d, A21 d x m), `unstable` the number of eigenvalues of Q with
    /// Re > 0 (cross-checked against `(d + trace S) / 2`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch)/[`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry) for bad arguments; [`Error::NotConverged`](crate::DesignError::NotConverged) if the
    /// Newton iteration does not reach `||S^2 - I||_1 <= 1e-8 ||S||_1^2`; [`Error::SingularMatrix`](crate::DesignError::SingularMatrix) if an
    /// iterate is singular (an eigenvalue at 0); [`Error::SplitMismatch`](crate::DesignError::SplitMismatch) if the subspace dimensions disagree.
    pub fn new(q: &DMatrix<f64>, a21: &DMatrix<f64>, unstable: usize) -> Result<Self> {
        let d = q.nrows();
        check_matrix("Q", q, d, d)?;
        check_matrix("A21", a21, d, a21.ncols())?;
        if unstable > d {
            return Err(Error::Design(DesignError::SplitMismatch { eigenvalues: unstable, sign_function: f64::NAN }));
        }
        let s = sign_function(q)?;
        let trace_dim = (d as f64 + s.trace()) / 2.0;
        if (trace_dim - unstable as f64).abs() > 0.1 {
            return Err(Error::Design(DesignError::SplitMismatch { eigenvalues: unstable, sign_function: trace_dim }));
        }
        let id = DMatrix::<f64>::identity(d, d);
        let w_u = row_space(&((&id + &s) * 0.5), unstable, trace_dim)?;
        let w_s = row_space(&((&id - &s) * 0.5), d - unstable, trace_dim)?;
        let qu = &w_u * q * w_u.transpose();
        let qs = &w_s * q * w_s.transpose();
        let p = &w_u * a21;
        let ps = &w_s * a21;
        Ok(Self { w_u, w_s, qu, qs, p, ps })
    }

    /// k, the number of unstable zeros.
    pub fn unstable_dimension(&self) -> usize {
        self.qu.nrows()
    }

    /// `W_u` (k x d): orthonormal rows spanning the left unstable invariant subspace of Q.
    pub fn w_u(&self) -> &DMatrix<f64> {
        &self.w_u
    }

    /// `W_s` ((d-k) x d): orthonormal rows spanning the left stable invariant subspace of Q.
    pub fn w_s(&self) -> &DMatrix<f64> {
        &self.w_s
    }

    /// `Qu = W_u Q W_u^T` (all eigenvalues Re > 0).
    pub fn qu(&self) -> &DMatrix<f64> {
        &self.qu
    }

    /// `Qs = W_s Q W_s^T` (all eigenvalues Re < 0).
    pub fn qs(&self) -> &DMatrix<f64> {
        &self.qs
    }

    /// `P = W_u A21` (k x m).
    pub fn p(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// `Ps = W_s A21`.
    pub fn ps(&self) -> &DMatrix<f64> {
        &self.ps
    }
}

/// `sign(Q)` by the scaled Newton iteration (see [`ZeroDynamicsSplit`]).
fn sign_function(q: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let d = q.nrows();
    if d == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    let singular =
        Error::Design(DesignError::SingularMatrix { what: "a sign-function iterate (Q has an eigenvalue at 0)" });
    let mut s = q.clone();
    let mut scaling = true;
    let mut converged_once = false;
    let mut change = f64::INFINITY;
    for _ in 0..MAX_SIGN_ITERATIONS {
        let lu = s.clone().lu();
        let u = lu.u();
        let log_det: f64 = (0..d).map(|i| u[(i, i)].abs().ln()).sum();
        let inverse = lu.try_inverse().ok_or(singular.clone())?;
        let mu = if scaling && log_det.is_finite() { (-log_det / d as f64).exp() } else { 1.0 };
        let next = (&s * mu + inverse / mu) * 0.5;
        check_finite("sign-function iterate", &next)?;
        change = norm1(&(&next - &s)) / norm1(&next).max(f64::MIN_POSITIVE);
        s = next;
        if change < 1e-2 {
            scaling = false;
        }
        if change <= 1e-12 {
            if converged_once {
                break;
            }
            converged_once = true; // one more step: quadratic convergence reaches rounding level
        }
    }
    let residual = norm1(&(&s * &s - DMatrix::identity(d, d))) / norm1(&s).powi(2);
    if residual.is_nan() || residual > 1e-8 {
        return Err(Error::Design(DesignError::NotConverged {
            what: "matrix sign function of Q",
            iterations: MAX_SIGN_ITERATIONS,
            residual: residual.max(change),
            tolerance: 1e-8,
        }));
    }
    Ok(s)
}

/// Orthonormal rows spanning the row space of the projector `proj` of rank `rank` (leading right singular
/// vectors; the nonzero singular values of a projector are >= 1, the others at rounding level).
fn row_space(proj: &DMatrix<f64>, rank: usize, trace_dim: f64) -> Result<DMatrix<f64>> {
    let d = proj.nrows();
    if rank == 0 {
        return Ok(DMatrix::zeros(0, d));
    }
    let svd = SVD::try_new(proj.clone(), false, true, f64::EPSILON, 200 * d).ok_or(Error::Design(
        DesignError::NotConverged {
            what: "SVD of a spectral projector",
            iterations: 200 * d,
            residual: f64::NAN,
            tolerance: f64::EPSILON,
        },
    ))?;
    let sv = &svd.singular_values;
    let gap_ok = sv[rank - 1] >= 0.5 && (rank == d || sv[rank] <= 1e-6 * sv[0]);
    if !gap_ok {
        return Err(Error::Design(DesignError::SplitMismatch { eigenvalues: rank, sign_function: trace_dim }));
    }
    let v_t =
        svd.v_t.as_ref().ok_or(Error::Design(DesignError::SingularMatrix { what: "SVD of a spectral projector" }))?;
    Ok(v_t.rows(0, rank).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn sign_function_of_a_jordan_block_and_a_complex_pair() {
        // Q = blockdiag([[2, 1], [0, 2]], [[1, 3], [-3, 1]], -4): sign = blockdiag(I, I, -1).
        let mut q = DMatrix::zeros(5, 5);
        q[(0, 0)] = 2.0;
        q[(0, 1)] = 1.0;
        q[(1, 1)] = 2.0;
        q[(2, 2)] = 1.0;
        q[(2, 3)] = 3.0;
        q[(3, 2)] = -3.0;
        q[(3, 3)] = 1.0;
        q[(4, 4)] = -4.0;
        // A similarity mixes the blocks.
        let t = DMatrix::from_fn(5, 5, |i, j| if i == j { 2.0 } else { 0.3 * ((i * 5 + j) as f64).sin() });
        let q = &t * q * t.clone().try_inverse().unwrap();
        let s = sign_function(&q).unwrap();
        let mut want = DMatrix::identity(5, 5);
        want[(4, 4)] = -1.0;
        let want = &t * want * t.clone().try_inverse().unwrap();
        assert_relative_eq!(s, want, epsilon = 1e-12);
        let split = ZeroDynamicsSplit::new(&q, &DMatrix::from_element(5, 1, 1.0), 4).unwrap();
        assert_relative_eq!(split.w_u() * &q, split.qu() * split.w_u(), epsilon = 1e-12);
        assert_relative_eq!(split.w_s() * &q, split.qs() * split.w_s(), epsilon = 1e-12);
    }

    #[test]
    fn staircase_finds_an_uncontrollable_mode() {
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 3.0]);
        let b = DMatrix::from_row_slice(3, 1, &[1.0, 1.0, 0.0]);
        assert_eq!(controllable_dimension(&a, &b).unwrap(), 2);
        let b = DMatrix::from_row_slice(3, 1, &[1.0, 1.0, 1.0]);
        assert_eq!(controllable_dimension(&a, &b).unwrap(), 3);
    }

    #[test]
    fn output_polynomial_checks_the_poles() {
        assert!(output_polynomial(&[Complex64::new(-1.0, 1.0)]).is_err());
        assert!(output_polynomial(&[Complex64::new(1.0, 0.0)]).is_err());
        let c = output_polynomial(&[Complex64::new(-1.0, 1.0), Complex64::new(-1.0, -1.0)]).unwrap();
        assert_relative_eq!(c.as_slice(), [2.0, 2.0].as_slice(), epsilon = 1e-15);
    }
}
