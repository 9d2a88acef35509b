//! The closed-form design of Kim (2022) for any controllable square linearization `z' = A z + B u`,
//! `p = C_p z` (m inputs, m tracked outputs; m = 1 the single-input plant, by the same code), at run-time size
//! (nalgebra `DMatrix`).
//!
//! The steps, each in its module:
//! - [`relative_degrees`], [`LinearNormalForm`]: per output `p_i` its relative degree `r_i` and output
//!   redefinition `y_i = p_i^(r_i-1) + a_i,(r_i-2) p_i^(r_i-2) + .. + a_i,0 p_i` (row i of `C_y` is
//!   `Σ_k a_i,k C_p,i A^k`), the decoupling matrix `D = C_y B` (m x m, must be invertible; `b0` for m = 1),
//!   the normal form `xi = C_y z` (m states), `eta = L z` (`L B = 0`),
//!   `xi' = A11 xi + A12 eta + D u`, zero dynamics `eta' = A21 xi + Q eta`, and the split of `Q` into
//!   unstable and stable left invariant subspaces by the matrix sign function ([`ZeroDynamicsSplit`]:
//!   `eta_u' = P xi + Qu eta_u`);
//! - [`LinearDesign`]: `Qu Y + Y Qu^T = P P^T`, `X = P^T Y^-1`, `M = -rho I - X P`, `N = -X (rho I + Qu)`,
//!   the state feedback `u = K z + v`, `K = D^-1 (M C_y + N U - C_y A)`, giving `xi' = M xi + N eta_u + D v`
//!   and `e_y = A(s) (sI + rho)^-1 D v` with the inner `A(s)`, `A(s)^-1 = I + X (sI - Qu)^-1 P`;
//! - [`VectorStableInversion`]: `psi = e_y + X eps`, eps the bounded periodic solution of
//!   `eps' = Qu eps + P e_y`, integrated backwards in time with exact matrix-exponential steps, so that
//!   `psi = (sI + rho)^-1 D v` on every channel (samples stored sample-major, m values per sample);
//! - [`SampledMap`]: the zero-order-hold learning map `D(z) C_y (zI - Phi)^-1 Gamma` of a linear loop, an
//!   m x m complex matrix per harmonic.
//!
//! Matrices are `DMatrix<f64>` throughout: B n x m, C_p and C_y m x n, K m x n, D m x m, P k x m, X m x k
//! (k unstable zeros). The single-input entry points ([`LinearDesign::new`], [`relative_degree`],
//! [`LinearNormalForm::new`], the scalar accessors `b0()`, `learning_map`, `inverse_all_pass`,
//! [`SampledMap::at_harmonic`]) are the m = 1 case of the square ones ([`LinearDesign::square`],
//! [`relative_degrees`], [`LinearNormalForm::square`], `decoupling()`, `learning_map_matrix`,
//! `inverse_all_pass_matrix`, [`SampledMap::at_harmonic_matrix`]).
//!
//! # Example
//! ```
//! use nalgebra::DMatrix;
//! use nmp_ilc::{DesignSpec, LinearDesign};
//! // p/u = (1 - s) / ((s + 1)(s + 2)): one unstable zero at +1, relative degree 1.
//! let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -3.0]);
//! let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
//! let c = DMatrix::from_row_slice(1, 2, &[1.0, -1.0]);
//! let design = LinearDesign::new(&a, &b, &c, &DesignSpec { output_poles: vec![], rho: 5.0 })?;
//! assert_eq!(design.relative_degree(), 1);
//! assert!((design.unstable_zeros()[0].re - 1.0).abs() < 1e-12);
//! // Closed-loop poles {-rho, -1}: the mirrored zero.
//! assert!((design.slowest_pole_rate() - 1.0).abs() < 1e-12);
//! # Ok::<(), nmp_ilc::Error>(())
//! ```

mod design;
mod inversion;
mod matrix;
mod normal_form;
mod sampled;

pub use design::{DesignSpec, LinearDesign, RATE_RANGE, SquareDesignSpec};
pub use inversion::VectorStableInversion;
pub use matrix::{IMAGINARY_AXIS_MARGIN, eigenvalues};
pub use normal_form::{
    CONTROLLABILITY_TOLERANCE, DECOUPLING_CONDITION_LIMIT, LinearNormalForm, MAX_SIGN_ITERATIONS,
    RELATIVE_DEGREE_TOLERANCE, ZeroDynamicsSplit, relative_degree, relative_degrees,
};
pub use sampled::{Contraction, SampledMap};
