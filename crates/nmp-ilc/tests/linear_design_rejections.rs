//! The closed-form linear design's rejections: zeros on the imaginary axis, an undefined relative degree,
//! uncontrollable pairs, bad output poles, non-finite and misshapen arguments (each an error naming the
//! numbers, never a panic).

use approx::assert_relative_eq;
use nalgebra::DMatrix;
use nmp_ilc::{DesignError, InputError};
use nmp_ilc::{DesignSpec, Error, LinearDesign};
use num_complex::Complex64;

#[path = "common/cart_pole_linear.rs"]
mod cart_pole_linear;
use cart_pole_linear::cart_pole_linearization;

fn cx(re: f64, im: f64) -> Complex64 {
    Complex64::new(re, im)
}

// ---------------------------------------------------------------------------------------------------------
// Rejections.

fn spec(poles: &[Complex64]) -> DesignSpec {
    DesignSpec { output_poles: poles.to_vec(), rho: 10.0 }
}

/// Controllable canonical form of num(s)/den(s) (ascending coefficients, den monic of degree n).
fn canonical(num: &[f64], den: &[f64]) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = den.len();
    let mut a = DMatrix::zeros(n, n);
    for i in 0..n - 1 {
        a[(i, i + 1)] = 1.0;
    }
    for j in 0..n {
        a[(n - 1, j)] = -den[j];
    }
    let mut b = DMatrix::zeros(n, 1);
    b[(n - 1, 0)] = 1.0;
    let mut c = DMatrix::zeros(1, n);
    for (j, v) in num.iter().enumerate() {
        c[(0, j)] = *v;
    }
    (a, b, c)
}

#[test]
fn zeros_on_the_imaginary_axis_are_rejected() {
    // (s^2 + 1) / (s^3 + 2 s^2 + 3 s + 1): zeros +-j.
    let (a, b, c) = canonical(&[1.0, 0.0, 1.0], &[1.0, 3.0, 2.0]);
    let e = LinearDesign::new(&a, &b, &c, &spec(&[])).unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::ZeroNearImaginaryAxis { .. })), "{e}");
    assert!(e.to_string().contains("too close to the imaginary axis"), "{e}");
    // (s - 1e-7) / (s^2 + s + 1): a zero at 1e-7.
    let (a, b, c) = canonical(&[-1e-7, 1.0], &[1.0, 1.0]);
    let e = LinearDesign::new(&a, &b, &c, &spec(&[])).unwrap_err();
    match e {
        Error::Design(DesignError::ZeroNearImaginaryAxis { re, .. }) => {
            assert_relative_eq!(re, 1e-7, max_relative = 1e-6)
        }
        other => panic!("{other}"),
    }
}

#[test]
fn undefined_relative_degree_is_rejected() {
    let a = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 3.0]);
    let b = DMatrix::from_row_slice(3, 1, &[1.0, 0.0, 0.0]);
    let c = DMatrix::from_row_slice(1, 3, &[0.0, 1.0, 1.0]);
    let e = LinearDesign::new(&a, &b, &c, &spec(&[])).unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::UndefinedRelativeDegree { states: 3, .. })), "{e}");
    assert!(e.to_string().contains("undefined relative degree"), "{e}");
    assert!(matches!(
        nmp_ilc::relative_degree(&a, &b, &c),
        Err(Error::Design(DesignError::UndefinedRelativeDegree { .. }))
    ));
}

#[test]
fn uncontrollable_pairs_are_rejected() {
    let a = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, -3.0]);
    let b = DMatrix::from_row_slice(3, 1, &[1.0, 1.0, 0.0]);
    let c = DMatrix::from_row_slice(1, 3, &[1.0, 1.0, 1.0]);
    let e = LinearDesign::new(&a, &b, &c, &spec(&[])).unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::Uncontrollable { controllable: 2, states: 3, .. })), "{e}");
    assert!(e.to_string().contains("dimension 2 of 3"), "{e}");
}

#[test]
fn bad_output_poles_are_rejected() {
    let (a, b, c) = cart_pole_linearization();
    let e = LinearDesign::new(&a, &b, &c, &spec(&[cx(1.0, 0.0)])).unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::OutputPoleNotStable { .. })), "{e}");
    let e = LinearDesign::new(&a, &b, &c, &spec(&[cx(0.0, 0.0)])).unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::OutputPoleNotStable { .. })), "{e}");
    let e = LinearDesign::new(&a, &b, &c, &spec(&[cx(f64::NAN, 0.0)])).unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::OutputPoleNotStable { .. })), "{e}");
    let e = LinearDesign::new(&a, &b, &c, &spec(&[])).unwrap_err();
    assert!(
        matches!(e, Error::Design(DesignError::OutputPoleCount { relative_degree: 2, expected: 1, got: 0 })),
        "{e}"
    );
    // r = 3: two poles, one complex without its conjugate.
    let (a, b, c) = canonical(&[1.0, -1.0], &[1.0, 2.0, 3.0, 1.0]);
    let e = LinearDesign::new(&a, &b, &c, &spec(&[cx(-1.0, 1.0), cx(-2.0, 0.0)])).unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::OutputPolesNotConjugate { .. })), "{e}");
    assert!(LinearDesign::new(&a, &b, &c, &spec(&[cx(-1.0, 1.0), cx(-1.0, -1.0)])).is_ok());
    assert!(LinearDesign::new(&a, &b, &c, &DesignSpec::repeated_output_pole(3, 4.0, 10.0)).is_ok());
}

#[test]
fn non_finite_and_misshapen_arguments_are_rejected() {
    let (a, b, c) = cart_pole_linearization();
    let mut bad = a.clone();
    bad[(2, 1)] = f64::NAN;
    let e = LinearDesign::new(&bad, &b, &c, &spec(&[cx(-10.0, 0.0)])).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::NonFiniteEntry { what: "A", row: 2, col: 1, .. })), "{e}");
    let mut bad = b.clone();
    bad[(0, 0)] = f64::INFINITY;
    let e = LinearDesign::new(&a, &bad, &c, &spec(&[cx(-10.0, 0.0)])).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::NonFiniteEntry { what: "B", .. })), "{e}");
    let e = LinearDesign::new(&a, &DMatrix::zeros(3, 1), &c, &spec(&[cx(-10.0, 0.0)])).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::DimensionMismatch { what: "B", rows: 3, .. })), "{e}");
    let e = LinearDesign::new(&a, &DMatrix::zeros(4, 2), &c, &spec(&[cx(-10.0, 0.0)])).unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::UnsupportedInputCount { inputs: 2 })), "{e}");
    let e = LinearDesign::new(&a, &b, &DMatrix::zeros(1, 3), &spec(&[cx(-10.0, 0.0)])).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::DimensionMismatch { what: "C_p", .. })), "{e}");
    let e = LinearDesign::new(&DMatrix::zeros(4, 3), &b, &c, &spec(&[cx(-10.0, 0.0)])).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::DimensionMismatch { what: "A", .. })), "{e}");
    let e = LinearDesign::new(&a, &b, &c, &DesignSpec { output_poles: vec![cx(-10.0, 0.0)], rho: 0.0 }).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::InvalidParameter { name: "rho", .. })), "{e}");
    let e =
        LinearDesign::new(&DMatrix::zeros(0, 0), &DMatrix::zeros(0, 1), &DMatrix::zeros(1, 0), &spec(&[])).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::DimensionMismatch { .. })), "{e}");
}
