//! Matrix helpers of the linear design: shape and finiteness checks, eigenvalues (real Schur form), the
//! matrix exponential, the monic polynomial of a set of roots.

use nalgebra::{DMatrix, Schur};
use num_complex::Complex64;

use crate::error::{DesignError, InputError};
use crate::error::{Error, Result};

/// Zeros and eigenvalues with `|Re| <` this [1/s] count as on the imaginary axis.
pub const IMAGINARY_AXIS_MARGIN: f64 = 1e-6;

/// Checks the shape of `m` and that every entry is finite.
pub(crate) fn check_matrix(what: &'static str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<()> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(Error::Input(InputError::DimensionMismatch {
            what,
            rows: m.nrows(),
            cols: m.ncols(),
            expected_rows: rows,
            expected_cols: cols,
        }));
    }
    check_finite(what, m)
}

/// Checks every entry of `m` is finite.
pub(crate) fn check_finite(what: &'static str, m: &DMatrix<f64>) -> Result<()> {
    for col in 0..m.ncols() {
        for row in 0..m.nrows() {
            let value = m[(row, col)];
            if !value.is_finite() {
                return Err(Error::Input(InputError::NonFiniteEntry { what, row, col, value }));
            }
        }
    }
    Ok(())
}

/// Sorts complex numbers by real, then imaginary part.
pub(crate) fn sort_complex(values: &mut [Complex64]) {
    values.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
}

/// The eigenvalues of a square matrix from a real Schur form (QR iteration capped at 200 n sweeps), sorted.
///
/// nalgebra's Francis iteration deflates only below `eps (|t_nn| + |t_mm|)` with eps = machine epsilon,
/// and can stall on a derogatory repeated eigenvalue (e.g. zero dynamics of three outputs with output
/// poles at the same -c0), whose subdiagonal stays at rounding level. It is then retried with the
/// deflation tolerances 1e-14 and 1e-12 on orthogonally similar matrices (fixed Householder reflections,
/// same eigenvalues); a deflation at tolerance tau moves the eigenvalues by about tau ||m||. The 2 x 2 blocks of
/// the Schur form are solved here, a real pair for a discriminant >= 0 (nalgebra's
/// `Schur::complex_eigenvalues` gives NaN imaginary parts for such a block). `what` names the matrix in errors.
///
/// # Errors
/// [`Error::DimensionMismatch`](crate::InputError::DimensionMismatch) unless square; [`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry); [`Error::NotConverged`](crate::DesignError::NotConverged) if the
/// QR iteration does not converge.
///
/// # Example
/// ```
/// use nmp_ilc::linear::eigenvalues;
/// // A double eigenvalue -3.73 with a rounding-level coupling: a real pair, never NaN.
/// let m = nalgebra::DMatrix::from_row_slice(2, 2, &[-3.73, 1.0, -1e-33, -3.73]);
/// let eig = eigenvalues("example", &m)?;
/// assert!(eig.iter().all(|l| (l.re + 3.73).abs() < 1e-12 && l.im.is_finite()));
/// # Ok::<(), nmp_ilc::Error>(())
/// ```
pub fn eigenvalues(what: &'static str, m: &DMatrix<f64>) -> Result<Vec<Complex64>> {
    let n = m.nrows();
    if m.ncols() != n {
        return Err(Error::Input(InputError::DimensionMismatch {
            what,
            rows: n,
            cols: m.ncols(),
            expected_rows: n,
            expected_cols: n,
        }));
    }
    check_finite(what, m)?;
    if n == 0 {
        return Ok(Vec::new()); // nalgebra's Schur does not handle 0 x 0
    }
    let iterations = 200 * n.max(1);
    let mut schur = Schur::try_new(m.clone(), f64::EPSILON, iterations);
    for (attempt, tolerance) in [(1usize, 1e-14), (2, 1e-12)] {
        if schur.is_some() {
            break;
        }
        // H = I - 2 v v^T / (v^T v), v_i = 1 + (i + attempt)^0.5 (no zero entry): H m H has the same spectrum.
        let v = DMatrix::from_fn(n, 1, |i, _| 1.0 + ((i + attempt) as f64).sqrt());
        let h = DMatrix::<f64>::identity(n, n) - &v * v.transpose() * (2.0 / v.norm_squared());
        schur = Schur::try_new(&h * m * &h, tolerance, 2 * iterations);
    }
    let schur = schur.ok_or(Error::Design(DesignError::NotConverged {
        what,
        iterations,
        residual: f64::NAN,
        tolerance: f64::EPSILON,
    }))?;
    // Not `schur.complex_eigenvalues()`: it takes `sqrt(-discriminant)` of every 2 x 2 block, assuming the
    // discriminant negative. The iteration decides that on the matrix scaled by its largest entry and then
    // scales T back; for a block with a discriminant at rounding level (a derogatory repeated real
    // eigenvalue, e.g. -c0 of three outputs) the discriminant of the rescaled block can come out positive,
    // and the imaginary parts NaN.
    let (_, t) = schur.unpack();
    let mut values = quasi_triangular_eigenvalues(&t);
    if let Some(v) = values.iter().find(|v| !(v.re.is_finite() && v.im.is_finite())) {
        return Err(Error::Input(InputError::NonFiniteEntry {
            what,
            row: 0,
            col: 0,
            value: if v.re.is_finite() { v.im } else { v.re },
        }));
    }
    sort_complex(&mut values);
    Ok(values)
}

/// The eigenvalues of a real quasi-triangular (real Schur) matrix: the 1 x 1 diagonal entries, and per 2 x 2
/// block (nonzero subdiagonal entry) `(a + d) / 2 ± sqrt(((a - d) / 2)^2 + b c)`, a real pair if that
/// discriminant is >= 0 (a block left by rounding at a double real eigenvalue), else a conjugate pair. The
/// block is scaled by its largest entry first, so nothing overflows.
fn quasi_triangular_eigenvalues(t: &DMatrix<f64>) -> Vec<Complex64> {
    let n = t.nrows();
    let mut values = Vec::with_capacity(n);
    let mut i = 0;
    while i < n {
        if i + 1 == n || t[(i + 1, i)] == 0.0 {
            values.push(Complex64::new(t[(i, i)], 0.0));
            i += 1;
            continue;
        }
        let (a, b, c, d) = (t[(i, i)], t[(i, i + 1)], t[(i + 1, i)], t[(i + 1, i + 1)]);
        let half_trace = 0.5 * a + 0.5 * d;
        let p = 0.5 * a - 0.5 * d;
        let scale = p.abs().max(b.abs()).max(c.abs()); // > 0, as c != 0
        let (ps, bs, cs) = (p / scale, b / scale, c / scale);
        let discriminant = ps * ps + bs * cs;
        let root = scale * discriminant.abs().sqrt();
        if discriminant >= 0.0 {
            values.push(Complex64::new(half_trace + root, 0.0));
            values.push(Complex64::new(half_trace - root, 0.0));
        } else {
            values.push(Complex64::new(half_trace, root));
            values.push(Complex64::new(half_trace, -root));
        }
        i += 2;
    }
    values
}

/// The 1-norm (largest absolute column sum).
pub(crate) fn norm1(m: &DMatrix<f64>) -> f64 {
    m.column_iter().map(|c| c.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// The matrix exponential `e^A` by scaling and squaring with the degree-13 Padé approximant
/// (Higham 2005): `A / 2^s` with `||A / 2^s||_1 <= 5.37`, `R = (V - U)^-1 (V + U)`, squared s times.
///
/// # Errors
/// [`Error::NonFiniteEntry`](crate::InputError::NonFiniteEntry) for a non-finite entry, [`Error::InvalidParameter`](crate::InputError::InvalidParameter) if `||A||_1 > 1e200`,
/// [`Error::SingularMatrix`](crate::DesignError::SingularMatrix) if the Padé denominator is singular (not for finite A).
pub(crate) fn expm(a: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    const B: [f64; 14] = [
        64_764_752_532_480_000.0,
        32_382_376_266_240_000.0,
        7_771_770_303_897_600.0,
        1_187_353_796_428_800.0,
        129_060_195_264_000.0,
        10_559_470_521_600.0,
        670_442_572_800.0,
        33_522_128_640.0,
        1_323_241_920.0,
        40_840_800.0,
        960_960.0,
        16_380.0,
        182.0,
        1.0,
    ];
    const THETA_13: f64 = 5.371_920_351_148_152;
    let n = a.nrows();
    if a.ncols() != n {
        return Err(Error::Input(InputError::DimensionMismatch {
            what: "exponent",
            rows: n,
            cols: a.ncols(),
            expected_rows: n,
            expected_cols: n,
        }));
    }
    check_finite("exponent", a)?;
    if n == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    let norm = norm1(a);
    if norm > 1e200 {
        return Err(Error::Input(InputError::InvalidParameter {
            name: "matrix exponent 1-norm",
            value: norm,
            requirement: "must be <= 1e200",
        }));
    }
    // s <= log2(1e200 / 5.37) < 665: a bounded number of squarings.
    let s = if norm > THETA_13 { (norm / THETA_13).log2().ceil().max(0.0) as i32 } else { 0 };
    let a = a * 2f64.powi(-s);
    let id = DMatrix::<f64>::identity(n, n);
    let a2 = &a * &a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let u_inner = &a6 * (&a6 * B[13] + &a4 * B[11] + &a2 * B[9]) + &a6 * B[7] + &a4 * B[5] + &a2 * B[3] + &id * B[1];
    let u = &a * u_inner;
    let v = &a6 * (&a6 * B[12] + &a4 * B[10] + &a2 * B[8]) + &a6 * B[6] + &a4 * B[4] + &a2 * B[2] + &id * B[0];
    let mut r = (&v - &u)
        .lu()
        .solve(&(&v + &u))
        .ok_or(Error::Design(DesignError::SingularMatrix { what: "the Padé denominator of expm" }))?;
    for _ in 0..s {
        r = &r * &r;
    }
    check_finite("matrix exponential", &r)?;
    Ok(r)
}

/// Real coefficients `[c_0, .., c_(d-1)]` of the monic polynomial `s^d + c_(d-1) s^(d-1) + .. + c_0` with the
/// given roots (conjugate-closed up to rounding; the imaginary parts of the product are dropped).
pub(crate) fn monic_from_roots(roots: &[Complex64]) -> Vec<f64> {
    let mut c = vec![Complex64::new(1.0, 0.0)];
    for &root in roots {
        let mut next = vec![Complex64::new(0.0, 0.0); c.len() + 1];
        for (i, &ci) in c.iter().enumerate() {
            next[i + 1] += ci;
            next[i] -= root * ci;
        }
        c = next;
    }
    c.pop();
    c.into_iter().map(|v| v.re).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn expm_matches_closed_forms() {
        // Rotation generator: e^{[[0, w], [-w, 0]]} = [[cos w, sin w], [-sin w, cos w]].
        for w in [1e-3, 0.7, 3.0, 40.0] {
            let a = DMatrix::from_row_slice(2, 2, &[0.0, w, -w, 0.0]);
            let e = expm(&a).unwrap();
            let want = DMatrix::from_row_slice(2, 2, &[w.cos(), w.sin(), -w.sin(), w.cos()]);
            assert_relative_eq!(e, want, epsilon = 1e-13 * w.max(1.0));
        }
        // Jordan block: e^{[[l, 1], [0, l]]} = e^l [[1, 1], [0, 1]].
        let a = DMatrix::from_row_slice(2, 2, &[-2.0, 1.0, 0.0, -2.0]);
        let e = expm(&a).unwrap();
        let l = (-2.0f64).exp();
        assert_relative_eq!(e, DMatrix::from_row_slice(2, 2, &[l, l, 0.0, l]), epsilon = 1e-15);
        assert!(expm(&DMatrix::from_row_slice(1, 1, &[f64::NAN])).is_err());
        assert!(expm(&DMatrix::zeros(1, 2)).is_err());
    }

    #[test]
    fn a_schur_block_with_a_positive_rounding_level_discriminant_gives_a_real_pair() {
        // The 2 x 2 block nalgebra 0.35 left in the real Schur form of the zero dynamics of the random plant
        // of `random_square_plants_m2_m3` (rs [2, 2, 2], seed 839, c0 1.2215420185244474): a double
        // eigenvalue -c0, discriminant ((a - d) / 2)^2 + b c = +3.8e-33, where `complex_eigenvalues`
        // returned the imaginary parts NaN.
        let (a, b, c, d) = (-1.2215420185244479, 9.784427484740348e-16, -6.133953824407759e-16, -1.2215420185244494);
        assert!(0.25 * (a - d) * (a - d) + b * c > 0.0);
        let mut t = DMatrix::zeros(4, 4);
        t[(0, 0)] = 3.0;
        t[(0, 1)] = 0.5;
        t[(1, 1)] = a;
        t[(1, 2)] = b;
        t[(2, 1)] = c;
        t[(2, 2)] = d;
        t[(2, 3)] = 0.25;
        t[(3, 3)] = -0.5;
        let values = quasi_triangular_eigenvalues(&t);
        assert_eq!(values.len(), 4);
        assert!(values.iter().all(|v| v.re.is_finite() && v.im == 0.0), "{values:?}");
        assert_eq!(values[0], Complex64::new(3.0, 0.0));
        assert_eq!(values[3], Complex64::new(-0.5, 0.0));
        for v in &values[1..3] {
            assert!((v.re + 1.2215420185244486).abs() < 1e-15, "{v}");
        }
        // A genuine complex block: [[1, 3], [-3, 1]] gives 1 ± 3i; one of real eigenvalues: [[2, 1], [1, 2]].
        let t = DMatrix::from_row_slice(2, 2, &[1.0, 3.0, -3.0, 1.0]);
        assert_eq!(quasi_triangular_eigenvalues(&t), vec![Complex64::new(1.0, 3.0), Complex64::new(1.0, -3.0)]);
        let t = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
        assert_eq!(quasi_triangular_eigenvalues(&t), vec![Complex64::new(3.0, 0.0), Complex64::new(1.0, 0.0)]);
        // Huge entries do not overflow.
        let t = DMatrix::from_row_slice(2, 2, &[1e300, 3e300, -3e300, 1e300]);
        let v = quasi_triangular_eigenvalues(&t);
        assert_relative_eq!(v[0].re, 1e300, max_relative = 1e-15);
        assert_relative_eq!(v[0].im, 3e300, max_relative = 1e-15);
    }

    #[test]
    fn eigenvalues_of_the_zero_dynamics_that_gave_nan() {
        // Q (7 x 7, column-major) of that plant: eigenvalues 0.617 ± 1.679i, -2.221, -2.621 and -c0 three times
        // (derogatory); nalgebra's `complex_eigenvalues` gave two of the -c0 with Im NaN.
        #[rustfmt::skip]
        let q = DMatrix::from_column_slice(7, 7, &[
            -1.0830514022412652, -0.7804330833678593, -0.21880780902124722, 0.3810288311306741, 0.6711610628008279,
            -1.3244581894110738, -1.2079506147323356, 0.6464911429976133, -0.22925141020820142, -0.3210309790754277,
            -0.19263270990687828, -0.6295666078784017, -1.85035735280815, 1.3626353445293302, 0.0820812131674998,
            0.19779846732066683, -1.2899146380594242, -1.0665631956108068, -0.4290861837327529, -0.9931777233444239,
            1.0869922737910191, -0.026112202283034517, -0.31755503086812736, 0.0078842026193917, -0.7270575225259313,
            0.3226351401817131, 0.2121117308269688, -1.0698687280320913, -0.06819428361797844, 0.06282632087796838,
            0.08490793266918684, -1.7036111492021895, -1.8984083448842957, -0.6246614962432872, 0.2527382310824714,
            -0.8064150709858935, -1.301717592156225, 0.2589592866805953, -2.455544191813284, 0.09642840347667343,
            -1.3138404395024086, 0.746423718991145, 0.6426868812653841, 1.1928609330471014, -0.20346886721049862,
            -0.08833441514527007, -0.8536747177563135, -1.1663540575572535, -0.7294908909372444,
        ]);
        let values = eigenvalues("Q", &q).unwrap();
        assert_eq!(values.len(), 7);
        assert!(values.iter().all(|v| v.re.is_finite() && v.im.is_finite()), "{values:?}");
        let want = [
            Complex64::new(-2.6206783668368487, 0.0),
            Complex64::new(-2.220678366836849, 0.0),
            Complex64::new(-1.2215420185244474, 0.0),
            Complex64::new(-1.2215420185244474, 0.0),
            Complex64::new(-1.2215420185244474, 0.0),
            Complex64::new(0.6174840704441368, -1.6790246519991587),
            Complex64::new(0.6174840704441368, 1.6790246519991587),
        ];
        for (v, w) in values.iter().zip(want) {
            assert!((v - w).norm() < 1e-5, "{values:?}");
        }
        // The product of the eigenvalues is det Q.
        let product = values.iter().fold(Complex64::new(1.0, 0.0), |acc, v| acc * v);
        assert!((product.re - q.determinant()).abs() < 1e-10 && product.im.abs() < 1e-10, "{product}");
    }

    #[test]
    fn monic_polynomial_of_conjugate_roots() {
        let c = monic_from_roots(&[Complex64::new(-1.0, 2.0), Complex64::new(-1.0, -2.0), Complex64::new(-3.0, 0.0)]);
        // (s^2 + 2 s + 5)(s + 3) = s^3 + 5 s^2 + 11 s + 15.
        assert_relative_eq!(c.as_slice(), [15.0, 11.0, 5.0].as_slice(), epsilon = 1e-14);
    }
}
