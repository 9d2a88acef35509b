//! The normal-form model: the [`NormalForm`] trait a plant model implements and its linearization at the
//! origin ([`NormalFormLinearization`]).

use nalgebra::{SMatrix, SVector};

/// The linearization (7)-(8) of a normal form at the origin: `x' = A x + B(0) u`, `B(0) = [b0, 0, ..]^T`.
///
/// The state is ordered `x = [xi, eta_1, eta_2^T]^T` (6b): `xi = y` the redefined output, `eta_1` the one
/// unstable internal mode, `eta_2` the stable ones. Block names follow (8a):
/// `A = [[a0, s1, S2], [p1, q1, 0], [P2, 0, Q2]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalFormLinearization<const N: usize> {
    /// A = Df_x(0), (8a).
    pub a: SMatrix<f64, N, N>,
    /// b0 = b(0), the input gain of the output equation.
    pub b0: f64,
}

impl<const N: usize> NormalFormLinearization<N> {
    /// a0 = `A[0][0]`.
    pub fn a0(&self) -> f64 {
        self.a[(0, 0)]
    }
    /// s1 = `A[0][1]`.
    pub fn s1(&self) -> f64 {
        self.a[(0, 1)]
    }
    /// p1 = `A[1][0]`.
    pub fn p1(&self) -> f64 {
        self.a[(1, 0)]
    }
    /// q1 = `A[1][1]`, the unstable zero-dynamics eigenvalue.
    pub fn q1(&self) -> f64 {
        self.a[(1, 1)]
    }
}

/// A plant model in the normal form (6), built from the nominal parameters sigma_hat.
pub trait NormalForm<const N: usize> {
    /// x = xTz(sigma_hat, z) (5c).
    fn to_normal(&self, z: &SVector<f64, N>) -> SVector<f64, N>;

    /// z = xTz^{-1}(sigma_hat, x).
    #[allow(clippy::wrong_self_convention)] // the inverse of `to_normal`; `self` is the model, not the source
    fn from_normal(&self, x: &SVector<f64, N>) -> SVector<f64, N>;

    /// The redefined output y = h(z) (4a); equals `to_normal(z)[0]`.
    fn output(&self, z: &SVector<f64, N>) -> f64 {
        self.to_normal(z)[0]
    }

    /// The redefined desired output (4b) from the desired physical output, its first and second derivative.
    fn desired_output(&self, position: f64, velocity: f64) -> f64;

    /// Derivative of [`NormalForm::desired_output`] in time.
    fn desired_output_rate(&self, velocity: f64, acceleration: f64) -> f64;

    /// The nominal normal-form vector field `f_x(x) + g_x(x) u` (6), no disturbance or friction.
    fn vector_field(&self, x: &SVector<f64, N>, u: f64) -> SVector<f64, N>;

    /// Its linearization at the origin (7)-(8), in closed form.
    fn linearization(&self) -> NormalFormLinearization<N>;
}
