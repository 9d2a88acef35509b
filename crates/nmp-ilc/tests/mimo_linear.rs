//! The square (m-input, m-output) closed-form design of issue 10 against second methods: D and the zeros
//! (Rosenbrock determinant), K (the closed-loop characteristic polynomial), the inner factor A(s), the loop
//! identity psi / v = D / (s + rho), the vector inversion per harmonic, and the rejections; on the linearized
//! planar VTOL and quadruple tank and on random square plants with known zeros (m = 2, 3).

use nmp_ilc::{DesignError, InputError};
use std::f64::consts::PI;

use nalgebra::DMatrix;
use nmp_ilc::{Contraction, Error, LinearDesign, SampledMap, SquareDesignSpec, relative_degrees};
use num_complex::Complex64;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn cx(re: f64, im: f64) -> Complex64 {
    Complex64::new(re, im)
}

fn complex(m: &DMatrix<f64>) -> DMatrix<Complex64> {
    m.map(|v| cx(v, 0.0))
}

/// `sI - A` in complex arithmetic.
fn resolvent_lhs(a: &DMatrix<f64>, s: Complex64) -> DMatrix<Complex64> {
    let mut m = a.map(|v| cx(-v, 0.0));
    for i in 0..a.nrows() {
        m[(i, i)] += s;
    }
    m
}

/// `C (sI - A)^-1 B`.
fn transfer(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, s: Complex64) -> DMatrix<Complex64> {
    let sol = resolvent_lhs(a, s).lu().solve(&complex(b)).expect("s is not a pole");
    complex(c) * sol
}

/// `det [[sI - A, -B], [C, 0]]`, the Rosenbrock system matrix: a polynomial whose roots are the zeros.
fn rosenbrock_det(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, s: Complex64) -> Complex64 {
    let (n, m) = (a.nrows(), b.ncols());
    let mut r = DMatrix::<Complex64>::zeros(n + m, n + m);
    r.view_mut((0, 0), (n, n)).copy_from(&resolvent_lhs(a, s));
    r.view_mut((0, n), (n, m)).copy_from(&complex(&(-b)));
    r.view_mut((n, 0), (m, n)).copy_from(&complex(c));
    r.lu().determinant()
}

fn product(roots: &[Complex64], s: Complex64) -> Complex64 {
    roots.iter().fold(cx(1.0, 0.0), |acc, &r| acc * (s - r))
}

/// Test points off the axes, of the size of the plants' frequencies.
const POINTS: [Complex64; 5] = [
    Complex64::new(0.37, 1.9),
    Complex64::new(-1.3, 0.6),
    Complex64::new(2.2, -0.8),
    Complex64::new(-0.4, -2.7),
    Complex64::new(0.05, 0.3),
];

/// `f(s) / g(s)` is the same constant at every test point (to `tol` relative): f and g have the same roots
/// with multiplicities, when both are polynomials of the same degree.
fn assert_same_polynomial(
    f: impl Fn(Complex64) -> Complex64,
    g: impl Fn(Complex64) -> Complex64,
    tol: f64,
    what: &str,
) {
    let ratios: Vec<Complex64> = POINTS.iter().map(|&s| f(s) / g(s)).collect();
    for r in &ratios {
        let rel = (r - ratios[0]).norm() / ratios[0].norm();
        assert!(rel < tol, "{what}: ratios {ratios:?} differ by {rel:e}");
    }
}

/// Checks every identity of the design; returns the largest relative error of `psi / v = D / (s + rho)`.
fn check_design(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    d: &LinearDesign,
    zeros_of_p: &[Complex64],
) -> f64 {
    let m = b.ncols();
    assert_eq!(d.outputs(), m);
    assert_eq!(d.gains().shape(), (m, a.nrows()));
    assert_eq!(d.x().shape(), (m, d.qu().nrows()));
    assert_eq!(d.m().shape(), (m, m));
    // D = C_y B, row i = C_p,i A^(r_i - 1) B (a second computation).
    let rs = d.relative_degrees().to_vec();
    let mut d_direct = DMatrix::zeros(m, m);
    for (i, &r) in rs.iter().enumerate() {
        let mut row = c.rows(i, 1).into_owned();
        for _ in 1..r {
            row = &row * a;
        }
        d_direct.rows_mut(i, 1).copy_from(&(&row * b));
    }
    let scale = d_direct.norm();
    assert!((d.decoupling() - &d_direct).norm() <= 1e-10 * scale, "D {} vs {}", d.decoupling(), d_direct);
    // Zeros of (A, B, C_y) = zeros of p ∪ output poles: the Rosenbrock determinant of (A, B, C_y) has the roots
    // d.zeros(), and that of (A, B, C_p) has the roots zeros_of_p.
    assert_eq!(d.zeros().len(), a.nrows() - m);
    assert_same_polynomial(
        |s| rosenbrock_det(a, b, d.c_y(), s),
        |s| product(d.zeros(), s),
        1e-7,
        "zeros of (A, B, C_y)",
    );
    assert_same_polynomial(|s| rosenbrock_det(a, b, c, s), |s| product(zeros_of_p, s), 1e-7, "zeros of (A, B, C_p)");
    let output_poles: usize = rs.iter().map(|r| r - 1).sum();
    assert_eq!(zeros_of_p.len() + output_poles, d.zeros().len());
    // K: det(sI - A - B K) = Π (s - predicted pole), predicted = {-rho x m} ∪ {-conj q_i} ∪ {stable zeros}.
    let predicted = d.closed_loop_poles();
    assert!(predicted.iter().filter(|p| (p.re + d.rho()).abs() < 1e-12 && p.im == 0.0).count() >= m);
    let a_cl = a + b * d.gains();
    assert!((&a_cl - d.closed_loop()).norm() <= 1e-12 * a_cl.norm());
    assert_same_polynomial(|s| resolvent_lhs(&a_cl, s).lu().determinant(), |s| product(&predicted, s), 1e-7, "poles");
    let ratio = resolvent_lhs(&a_cl, POINTS[0]).lu().determinant() / product(&predicted, POINTS[0]);
    assert!((ratio - 1.0).norm() < 1e-7, "monic characteristic polynomials differ: {ratio}");
    // The issue's form of the law, u = D^-1 [ (M - A11) xi + (N - A12_u) eta_u - A12_s eta_s ] + v, with
    // eta = V_u eta_u + V_s eta_s ([V_u, V_s] = [W_u; W_s]^-1), A12_u = A12 V_u, A12_s = A12 V_s, is K z.
    let nf = d.normal_form();
    let split = nf.split();
    let (k, nd) = (split.unstable_dimension(), nf.q().nrows());
    let mut w = DMatrix::zeros(nd, nd);
    w.view_mut((0, 0), (k, nd)).copy_from(split.w_u());
    w.view_mut((k, 0), (nd - k, nd)).copy_from(split.w_s());
    let v = w.try_inverse().expect("W_u, W_s span complementary subspaces");
    let a12_u = nf.a12() * v.columns(0, k);
    let a12_s = nf.a12() * v.columns(k, nd - k);
    let law = (d.m() - nf.a11()) * nf.c_y() + (d.n() - a12_u) * split.w_u() * nf.l() - a12_s * split.w_s() * nf.l();
    let k_issue = nf.decoupling_inverse() * law;
    assert!((&k_issue - d.gains()).norm() <= 1e-9 * d.gains().norm(), "{k_issue} vs {}", d.gains());
    // L B = 0 and T = [C_y; L] inverted by [B D^-1, Π L^T].
    assert!((nf.l() * b).norm() <= 1e-12 * b.norm());
    // A(s) inner, A(s)^-1 = I + X (sI - Qu)^-1 P, and the loop: A^-1 C_y (sI - A_cl)^-1 B = D / (s + rho).
    let id = DMatrix::<Complex64>::identity(m, m);
    let mut worst = 0.0f64;
    for i in 0..61 {
        let w = 10f64.powf(-3.0 + 6.0 * i as f64 / 60.0);
        let s = cx(0.0, w);
        let all_pass = d.all_pass_matrix(s).unwrap();
        let gram = all_pass.adjoint() * &all_pass;
        assert!((&gram - &id).norm() < 1e-9, "A(jw)^H A(jw) != I at w = {w}: {gram}");
        let psi_over_v = d.inverse_all_pass_matrix(s).unwrap() * transfer(&a_cl, b, d.c_y(), s);
        let want = d.learning_map_matrix(w);
        let err = (&psi_over_v - &want).norm() / want.norm();
        worst = worst.max(err);
        // The loop's e_y / v is A(s) D / (s + rho).
        let e_over_v = transfer(&a_cl, b, d.c_y(), s);
        assert!((&e_over_v - all_pass * &want).norm() <= 1e-8 * want.norm());
    }
    assert!(worst < 1e-8, "psi / v != D / (s + rho): {worst:e}");
    worst
}

/// The vector inversion against a per-harmonic evaluation: a multi-harmonic periodic e_y (m channels) is
/// inverted in the time domain and compared with `Re Σ_h D(z_h) Y_h z_h^i` (exact for the sampled inversion),
/// and with the continuous `A(j w_h)^-1 Y_h` (to O(h^2)).
fn check_inversion(d: &LinearDesign, period_s: f64, samples: usize, seed: u64) {
    let m = d.outputs();
    let h = period_s / samples as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let harmonics = [0usize, 1, 2, 5];
    let amplitudes: Vec<Vec<Complex64>> = harmonics
        .iter()
        .map(|&k| {
            (0..m)
                .map(|_| cx(rng.random_range(-1.0..1.0), if k == 0 { 0.0 } else { rng.random_range(-1.0..1.0) }))
                .collect()
        })
        .collect();
    let mut e_y = vec![0.0; samples * m];
    for (idx, &k) in harmonics.iter().enumerate() {
        for i in 0..samples {
            let z = Complex64::from_polar(1.0, 2.0 * PI * (k * i) as f64 / samples as f64);
            for o in 0..m {
                e_y[i * m + o] += (amplitudes[idx][o] * z).re;
            }
        }
    }
    let mut inv = d.inversion();
    assert_eq!(inv.outputs(), m);
    let mut eps = vec![0.0; samples * inv.components()];
    let mut psi = vec![0.0; samples * m];
    inv.invert(&e_y, h, &mut eps, &mut psi).unwrap();
    let mut exact = vec![0.0; samples * m];
    let mut continuous = vec![0.0; samples * m];
    for (idx, &k) in harmonics.iter().enumerate() {
        let z = Complex64::from_polar(1.0, 2.0 * PI * k as f64 / samples as f64);
        let y = DMatrix::from_column_slice(m, 1, &amplitudes[idx]);
        let discrete = inv.discrete_response(z, h).unwrap() * &y;
        let w = 2.0 * PI * k as f64 / period_s;
        let cont = d.inverse_all_pass_matrix(cx(0.0, w)).unwrap() * &y;
        for i in 0..samples {
            let zi = Complex64::from_polar(1.0, 2.0 * PI * (k * i) as f64 / samples as f64);
            for o in 0..m {
                exact[i * m + o] += (discrete[o] * zi).re;
                continuous[i * m + o] += (cont[o] * zi).re;
            }
        }
    }
    let peak = exact.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let err = psi.iter().zip(&exact).fold(0.0f64, |s, (a, b)| s.max((a - b).abs()));
    assert!(err < 1e-10 * peak.max(1.0), "inversion vs D(z): {err:e} (peak {peak})");
    let err = psi.iter().zip(&continuous).fold(0.0f64, |s, (a, b)| s.max((a - b).abs()));
    assert!(err < 1e-3 * peak.max(1.0), "inversion vs A(jw)^-1: {err:e} (peak {peak})");
    // psi = e_y + X eps, sample-major.
    let k = inv.components();
    for i in (0..samples).step_by(17) {
        for o in 0..m {
            let mut v = e_y[i * m + o];
            for j in 0..k {
                v += d.x()[(o, j)] * eps[i * k + j];
            }
            assert!((v - psi[i * m + o]).abs() < 1e-12 * peak.max(1.0));
        }
    }
}

// --- The planar VTOL (Hauser, Sastry and Meyer 1992), normalised, g = 1, about hover ---

/// z = [x, x', y, y', theta, theta'], u = [u1 - 1, u2] about hover (u1 = 1, u2 = 0, theta = 0), p = [x, y]:
/// `x'' = -u1 sin th + eps u2 cos th -> -th + eps u2`, `y'' = u1 cos th + eps u2 sin th - 1 -> u1 - 1`,
/// `th'' = u2`.
fn pvtol(eps: f64) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut a = DMatrix::zeros(6, 6);
    a[(0, 1)] = 1.0;
    a[(1, 4)] = -1.0;
    a[(2, 3)] = 1.0;
    a[(4, 5)] = 1.0;
    let mut b = DMatrix::zeros(6, 2);
    b[(1, 1)] = eps;
    b[(3, 0)] = 1.0;
    b[(5, 1)] = 1.0;
    let mut c = DMatrix::zeros(2, 6);
    c[(0, 0)] = 1.0;
    c[(1, 2)] = 1.0;
    (a, b, c)
}

/// The nonlinear PVTOL vector field, for a finite-difference check of the linearization.
fn pvtol_field(z: &[f64; 6], u: [f64; 2], eps: f64) -> [f64; 6] {
    let th = z[4];
    [z[1], -u[0] * th.sin() + eps * u[1] * th.cos(), z[3], u[0] * th.cos() + eps * u[1] * th.sin() - 1.0, z[5], u[1]]
}

#[test]
fn pvtol_linearization_matches_finite_differences() {
    let eps = 0.1;
    let (a, b, _) = pvtol(eps);
    let h = 1e-6;
    let u0 = [1.0, 0.0];
    assert!(pvtol_field(&[0.0; 6], u0, eps).iter().all(|v| v.abs() < 1e-15), "hover is an equilibrium");
    for j in 0..6 {
        let (mut zp, mut zm) = ([0.0; 6], [0.0; 6]);
        zp[j] = h;
        zm[j] = -h;
        let (fp, fm) = (pvtol_field(&zp, u0, eps), pvtol_field(&zm, u0, eps));
        for i in 0..6 {
            assert!(((fp[i] - fm[i]) / (2.0 * h) - a[(i, j)]).abs() < 1e-8);
        }
    }
    for j in 0..2 {
        let (mut up, mut um) = (u0, u0);
        up[j] += h;
        um[j] -= h;
        let (fp, fm) = (pvtol_field(&[0.0; 6], up, eps), pvtol_field(&[0.0; 6], um, eps));
        for i in 0..6 {
            assert!(((fp[i] - fm[i]) / (2.0 * h) - b[(i, j)]).abs() < 1e-8);
        }
    }
}

#[test]
fn pvtol_design() {
    let eps = 0.1;
    let (a, b, c) = pvtol(eps);
    assert_eq!(relative_degrees(&a, &b, &c).unwrap(), vec![2, 2]);
    let spec = SquareDesignSpec::repeated_output_pole(&[2, 2], 2.0, 5.0);
    let d = LinearDesign::square(&a, &b, &c, &spec).unwrap();
    // y_i = p_i' + 2 p_i: D = [[0, eps], [1, 0]].
    let want = DMatrix::from_row_slice(2, 2, &[0.0, eps, 1.0, 0.0]);
    assert!((d.decoupling() - &want).norm() < 1e-14);
    assert_eq!(d.output_coefficient_lists(), &[vec![2.0], vec![2.0]]);
    // x = 0 forces th = eps th'': zeros ±1/sqrt(eps) = ±3.162.
    let q = 1.0 / eps.sqrt();
    assert!((q - 3.162).abs() < 5e-4);
    let zeros_of_p = [cx(-q, 0.0), cx(q, 0.0)];
    assert_eq!(d.unstable_zeros().len(), 1);
    assert!((d.unstable_zeros()[0].re - q).abs() < 1e-10);
    let worst = check_design(&a, &b, &c, &d, &zeros_of_p);
    println!("pvtol: D = {}, zeros {:?}, K = {}, psi/v error {worst:e}", d.decoupling(), d.zeros(), d.gains());
    // Closed loop: {-5, -5} ∪ {-3.162 (mirrored)} ∪ {-3.162 (stable zero)} ∪ {-2, -2} (output poles).
    let poles = d.closed_loop_poles();
    assert_eq!(poles.len(), 6);
    check_inversion(&d, 10.0, 2000, 1);
    // The sampled map per harmonic: an m x m matrix, D / (j w + rho) to O(h).
    let h = 1e-3;
    let map = d.sampled_map(h).unwrap();
    assert!(map.is_stable());
    assert_eq!(map.outputs(), 2);
    let samples = 10_000;
    for k in [0usize, 1, 3, 20] {
        let w = 2.0 * PI * k as f64 / (samples as f64 * h);
        let got = map.at_harmonic_matrix(samples, k).unwrap();
        let want = d.learning_map_matrix(w);
        // The hold delays by h / 2: a relative error of about w h / 2.
        let err = (&got - &want).norm() / want.norm();
        assert!(err < 1e-3 + w * h, "harmonic {k}: relative error {err:e}");
        let g = map.plant_matrix_at_harmonic(samples, k).unwrap();
        let direct = map.plant_matrix_at(Complex64::from_polar(1.0, w * h)).unwrap();
        assert!((&g - &direct).norm() < 1e-12 * g.norm());
    }
    assert!(matches!(map.at_harmonic(samples, 1), Err(Error::Input(InputError::DimensionMismatch { .. }))));
    assert!(matches!(map.plant_at(cx(1.0, 0.0)), Err(Error::Input(InputError::DimensionMismatch { .. }))));
    assert!(matches!(d.inverse_all_pass(cx(0.0, 1.0)), Err(Error::Input(InputError::DimensionMismatch { .. }))));
    // The per-harmonic error update of v <- v + kappa D^-1 psi: about (1 + kappa / (j w + rho)) I.
    let kappa = -4.0;
    for k in [0usize, 1, 5] {
        let w = 2.0 * PI * k as f64 / (samples as f64 * h);
        let e = map.error_update_at_harmonic(samples, k, kappa, d.decoupling_inverse()).unwrap();
        let c = Contraction::of(&e).unwrap();
        let want = (cx(1.0, 0.0) + kappa / cx(d.rho(), w)).norm();
        assert!((c.spectral_radius - want).abs() < 1e-2 * want, "harmonic {k}: {c:?} vs {want}");
        assert!(c.largest_singular_value >= c.spectral_radius * (1.0 - 1e-12));
        assert!((c.largest_singular_value - want).abs() < 1e-2 * want, "harmonic {k}: {c:?} vs {want}");
    }
    assert!(map.error_update_at_harmonic(samples, 1, kappa, &DMatrix::identity(1, 1)).is_err());
    // A Jordan-like update: spectral radius 0.5, 2-norm above 1.
    let jordan = DMatrix::from_row_slice(2, 2, &[cx(0.5, 0.0), cx(2.0, 0.0), cx(0.0, 0.0), cx(0.5, 0.0)]);
    let c = Contraction::of(&jordan).unwrap();
    assert!((c.spectral_radius - 0.5).abs() < 1e-12 && c.largest_singular_value > 2.0);
    // The same map from the public constructor.
    let again = SampledMap::with_sampled_feedback(&a, &b, d.gains(), d.c_y(), &d.inversion(), h).unwrap();
    assert_eq!(again.at_harmonic_matrix(samples, 3).unwrap(), map.at_harmonic_matrix(samples, 3).unwrap());
}

// --- The quadruple tank (Johansson 2000), non-minimum-phase operating point P+ ---

struct Tank {
    area: [f64; 4],
    outlet: [f64; 4],
    k: [f64; 2],
    gamma: [f64; 2],
    g: f64,
    pumps: [f64; 2],
}

// k1 = 3.14 cm^3/(V s) is Johansson's pump constant, not pi.
#[allow(clippy::approx_constant)]
const P_PLUS: Tank = Tank {
    area: [28.0, 32.0, 28.0, 32.0],
    outlet: [0.071, 0.057, 0.071, 0.057],
    k: [3.14, 3.29],
    gamma: [0.43, 0.34],
    g: 981.0,
    pumps: [3.15, 3.15],
};

impl Tank {
    /// `A_i h_i' = -a_i sqrt(2 g h_i) + inflows`: tank 1 from tank 3 and pump 1 (gamma1), tank 2 from tank 4
    /// and pump 2 (gamma2), tank 3 from pump 2 (1 - gamma2), tank 4 from pump 1 (1 - gamma1).
    fn field(&self, h: &[f64; 4], v: [f64; 2]) -> [f64; 4] {
        let q = |i: usize| self.outlet[i] * (2.0 * self.g * h[i]).sqrt();
        let (k, gm) = (self.k, self.gamma);
        [
            (-q(0) + q(2) + gm[0] * k[0] * v[0]) / self.area[0],
            (-q(1) + q(3) + gm[1] * k[1] * v[1]) / self.area[1],
            (-q(2) + (1.0 - gm[1]) * k[1] * v[1]) / self.area[2],
            (-q(3) + (1.0 - gm[0]) * k[0] * v[0]) / self.area[3],
        ]
    }

    /// The equilibrium levels at the pump voltages: outflow = inflow, `h_i = (flow_i / a_i)^2 / (2 g)`.
    fn equilibrium(&self) -> [f64; 4] {
        let (k, gm, v) = (self.k, self.gamma, self.pumps);
        let f3 = (1.0 - gm[1]) * k[1] * v[1];
        let f4 = (1.0 - gm[0]) * k[0] * v[0];
        let flows = [gm[0] * k[0] * v[0] + f3, gm[1] * k[1] * v[1] + f4, f3, f4];
        let mut h = [0.0; 4];
        for i in 0..4 {
            h[i] = (flows[i] / self.outlet[i]).powi(2) / (2.0 * self.g);
        }
        h
    }

    /// The time constants `T_i = (A_i / a_i) sqrt(2 h_i / g)`.
    fn time_constants(&self, h: &[f64; 4]) -> [f64; 4] {
        let mut t = [0.0; 4];
        for i in 0..4 {
            t[i] = self.area[i] / self.outlet[i] * (2.0 * h[i] / self.g).sqrt();
        }
        t
    }

    /// The linearization about `h`: `-1/T_i` on the diagonal, `A_j / (A_i T_j)` from the tank above.
    fn linearization(&self, h: &[f64; 4]) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let t = self.time_constants(h);
        let (ar, k, gm) = (self.area, self.k, self.gamma);
        let mut a = DMatrix::zeros(4, 4);
        for i in 0..4 {
            a[(i, i)] = -1.0 / t[i];
        }
        a[(0, 2)] = ar[2] / (ar[0] * t[2]);
        a[(1, 3)] = ar[3] / (ar[1] * t[3]);
        let b = DMatrix::from_row_slice(
            4,
            2,
            &[
                gm[0] * k[0] / ar[0],
                0.0,
                0.0,
                gm[1] * k[1] / ar[1],
                0.0,
                (1.0 - gm[1]) * k[1] / ar[2],
                (1.0 - gm[0]) * k[0] / ar[3],
                0.0,
            ],
        );
        let c = DMatrix::from_row_slice(2, 4, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        (a, b, c)
    }

    /// Johansson's zeros: `det G(s) = 0` iff `gamma1 gamma2 (1 + s T3)(1 + s T4) = (1 - gamma1)(1 - gamma2)`.
    fn published_zero_equation(&self, h: &[f64; 4]) -> [f64; 2] {
        let t = self.time_constants(h);
        let eta = (1.0 - self.gamma[0]) * (1.0 - self.gamma[1]) / (self.gamma[0] * self.gamma[1]);
        let (qa, qb, qc) = (t[2] * t[3], t[2] + t[3], 1.0 - eta);
        let disc = (qb * qb - 4.0 * qa * qc).sqrt();
        [(-qb - disc) / (2.0 * qa), (-qb + disc) / (2.0 * qa)]
    }
}

#[test]
fn quadruple_tank_equilibrium_linearization_and_zeros() {
    let tank = P_PLUS;
    let h = tank.equilibrium();
    // The issue's levels 12.44, 13.17, 4.73, 4.99 cm; the vector field vanishes there.
    for (got, want) in h.iter().zip([12.44, 13.17, 4.73, 4.99]) {
        assert!((got - want).abs() < 5e-3, "level {got} vs {want}");
    }
    assert!(tank.field(&h, tank.pumps).iter().all(|v| v.abs() < 1e-15));
    // Johansson's published 12.6, 13.0, 4.8, 4.9 are not an equilibrium (rates of order 1e-3 cm/s).
    let published = tank.field(&[12.6, 13.0, 4.8, 4.9], tank.pumps);
    assert!(published.iter().any(|v| v.abs() > 1e-3), "{published:?}");
    // Linearization against central differences of the vector field.
    let (a, b, c) = tank.linearization(&h);
    let step = 1e-6;
    for j in 0..4 {
        let (mut hp, mut hm) = (h, h);
        hp[j] += step;
        hm[j] -= step;
        let (fp, fm) = (tank.field(&hp, tank.pumps), tank.field(&hm, tank.pumps));
        for i in 0..4 {
            assert!(((fp[i] - fm[i]) / (2.0 * step) - a[(i, j)]).abs() < 1e-8);
        }
    }
    for j in 0..2 {
        let (mut vp, mut vm) = (tank.pumps, tank.pumps);
        vp[j] += step;
        vm[j] -= step;
        let (fp, fm) = (tank.field(&h, vp), tank.field(&h, vm));
        for i in 0..4 {
            assert!(((fp[i] - fm[i]) / (2.0 * step) - b[(i, j)]).abs() < 1e-8);
        }
    }
    assert_eq!(relative_degrees(&a, &b, &c).unwrap(), vec![1, 1]);
    let spec = SquareDesignSpec::repeated_output_pole(&[1, 1], 1.0, 0.1);
    let d = LinearDesign::square(&a, &b, &c, &spec).unwrap();
    // D = diag(gamma1 k1 / A1, gamma2 k2 / A2) = diag(0.0482, 0.0350).
    let dm = d.decoupling();
    assert!((dm[(0, 0)] - 0.43 * P_PLUS.k[0] / 28.0).abs() < 1e-15 && (dm[(1, 1)] - 0.34 * 3.29 / 32.0).abs() < 1e-15);
    assert!((dm[(0, 0)] - 0.0482).abs() < 5e-5 && (dm[(1, 1)] - 0.0350).abs() < 5e-5);
    assert!(dm[(0, 1)] == 0.0 && dm[(1, 0)] == 0.0);
    // Zeros +0.0128 and -0.0562 rad/s, and Johansson's closed form.
    let zeros = d.zeros().to_vec();
    assert_eq!(zeros.len(), 2);
    let closed_form = tank.published_zero_equation(&h);
    for (z, w) in zeros.iter().zip(closed_form) {
        assert!(z.im == 0.0 && (z.re - w).abs() < 1e-12, "{z} vs {w}");
    }
    assert!((zeros[1].re - 0.0128).abs() < 5e-5 && (zeros[0].re + 0.0562).abs() < 5e-5, "{zeros:?}");
    println!(
        "quadruple tank P+: levels {h:?}, T = {:?}, D = {dm}, zeros {zeros:?}, K = {}, slowest pole {} 1/s ({} s)",
        tank.time_constants(&h),
        d.gains(),
        d.slowest_pole_rate(),
        1.0 / d.slowest_pole_rate()
    );
    // The mirrored zero -0.0128 is the slowest closed-loop pole (78 s).
    assert!((d.slowest_pole_rate() - zeros[1].re).abs() < 1e-12);
    assert!((1.0 / d.slowest_pole_rate() - 78.0).abs() < 0.5);
    check_design(&a, &b, &c, &d, &zeros);
    check_inversion(&d, 400.0, 4000, 2);
}

#[test]
fn quadruple_tank_with_gamma1_reduced_moves_the_zero() {
    let mut tank = P_PLUS;
    tank.gamma[0] *= 0.8;
    // At the same pump voltages the levels move; the zero with them.
    let h = tank.equilibrium();
    let (a, b, c) = tank.linearization(&h);
    let d = LinearDesign::square(&a, &b, &c, &SquareDesignSpec::repeated_output_pole(&[1, 1], 1.0, 0.1)).unwrap();
    let zero = d.unstable_zeros()[0].re;
    let at_nominal_levels = {
        let (a, b, c) = tank.linearization(&P_PLUS.equilibrium());
        let d = LinearDesign::square(&a, &b, &c, &SquareDesignSpec::repeated_output_pole(&[1, 1], 1.0, 0.1)).unwrap();
        d.unstable_zeros()[0].re
    };
    println!("gamma1 x 0.8: levels {h:?}, unstable zero {zero} (at the nominal levels: {at_nominal_levels})");
    assert!((zero - tank.published_zero_equation(&h)[1]).abs() < 1e-12);
    assert!((zero - 0.0181).abs() < 5e-4, "unstable zero {zero}");
}

#[test]
fn quadruple_tank_with_gamma1_zero_is_rejected() {
    let mut tank = P_PLUS;
    tank.gamma[0] = 0.0;
    let h = tank.equilibrium();
    let (a, b, c) = tank.linearization(&h);
    // h1 now has relative degree 2 (pump 1 reaches it through no path at all; pump 2 through tank 3).
    let rs = relative_degrees(&a, &b, &c).unwrap();
    assert_eq!(rs, vec![2, 1]);
    let e = LinearDesign::square(&a, &b, &c, &SquareDesignSpec::repeated_output_pole(&rs, 1.0, 0.1)).unwrap_err();
    let Error::Design(DesignError::SingularDecoupling { size, entries, condition, .. }) = &e else { panic!("{e}") };
    assert_eq!(*size, 2);
    assert!(entries[0] == 0.0 && entries[2] == 0.0, "{entries:?}");
    assert!(condition.is_infinite() || *condition > 1e10);
    let message = e.to_string();
    assert!(message.contains("D = C_y B") && message.contains("condition number"), "{message}");
    println!("{message}");
}

#[test]
fn shapes_and_pole_lists_are_checked() {
    let (a, b, c) = pvtol(0.1);
    let e = LinearDesign::square(
        &a,
        &b,
        &c.rows(0, 1).into_owned(),
        &SquareDesignSpec::repeated_output_pole(&[2], 2.0, 5.0),
    )
    .unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::NonSquarePlant { inputs: 2, outputs: 1 })), "{e}");
    let e = LinearDesign::square(&a, &b, &c, &SquareDesignSpec::repeated_output_pole(&[2], 2.0, 5.0)).unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::OutputPoleLists { outputs: 2, lists: 1 })), "{e}");
    let e = LinearDesign::square(&a, &b, &c, &SquareDesignSpec::repeated_output_pole(&[2, 1], 2.0, 5.0)).unwrap_err();
    assert!(
        matches!(e, Error::Design(DesignError::OutputPoleCount { relative_degree: 2, expected: 1, got: 0 })),
        "{e}"
    );
    let e = LinearDesign::square(&a, &b, &c, &SquareDesignSpec::repeated_output_pole(&[2, 2], 2.0, 0.0)).unwrap_err();
    assert!(matches!(e, Error::Input(InputError::InvalidParameter { name: "rho", .. })), "{e}");
    // More inputs than states.
    let e = LinearDesign::square(
        &DMatrix::zeros(1, 1),
        &DMatrix::from_element(1, 2, 1.0),
        &DMatrix::from_element(2, 1, 1.0),
        &SquareDesignSpec::repeated_output_pole(&[1, 1], 2.0, 5.0),
    )
    .unwrap_err();
    assert!(matches!(e, Error::Input(InputError::DimensionMismatch { .. })), "{e}");
    // The single-input entry point keeps its error for two columns of B.
    let e = LinearDesign::new(&a, &b, &c, &nmp_ilc::DesignSpec { output_poles: vec![], rho: 5.0 }).unwrap_err();
    assert!(matches!(e, Error::Design(DesignError::UnsupportedInputCount { inputs: 2 })), "{e}");
    // A rank-one D built on purpose: track x twice, D = [[0, eps], [0, eps]].
    let mut c2 = c.clone();
    c2[(1, 2)] = 0.0;
    c2[(1, 0)] = 1.0;
    let e = LinearDesign::square(&a, &b, &c2, &SquareDesignSpec::repeated_output_pole(&[2, 2], 2.0, 5.0)).unwrap_err();
    let Error::Design(DesignError::SingularDecoupling { size: 2, entries, condition, .. }) = &e else { panic!("{e}") };
    assert_eq!(entries, &vec![0.0, 0.1, 0.0, 0.1]);
    assert!(condition.is_infinite(), "{e}");
}

// --- Random square plants with known zeros ---

/// A random square plant with relative degrees `rs` and the zeros `zeros` (a complex zero given once with
/// Im > 0 adds its conjugate; equal consecutive real zeros form a Jordan block), built in a normal form
/// (one integrator chain per output, the last row random, D random and well conditioned; the zero
/// dynamics `Q0` with the chosen eigenvalues, driven by the chains) and hidden by a random similarity.
fn random_square_plant(
    rs: &[usize],
    zeros: &[Complex64],
    seed: u64,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, Vec<Complex64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let m = rs.len();
    let mut all_zeros = Vec::new();
    for z in zeros {
        all_zeros.push(*z);
        if z.im != 0.0 {
            all_zeros.push(z.conj());
        }
    }
    let nz = all_zeros.len();
    let chain: usize = rs.iter().sum();
    let n = chain + nz;
    // Q0: a real block form with the zeros as eigenvalues, then a similarity.
    let mut j = DMatrix::zeros(nz, nz);
    let mut i = 0;
    let mut previous: Option<f64> = None;
    for z in zeros {
        if z.im == 0.0 {
            j[(i, i)] = z.re;
            if previous == Some(z.re) {
                j[(i - 1, i)] = 1.0;
            }
            previous = Some(z.re);
            i += 1;
        } else {
            j[(i, i)] = z.re;
            j[(i + 1, i + 1)] = z.re;
            j[(i, i + 1)] = z.im;
            j[(i + 1, i)] = -z.im;
            previous = None;
            i += 2;
        }
    }
    let s = DMatrix::from_fn(nz, nz, |r, c| if r == c { 1.0 } else { 0.0 } + 0.3 * rng.random_range(-1.0..1.0));
    let q0 = &s * j * s.clone().try_inverse().unwrap();
    let d = DMatrix::from_fn(m, m, |r, c| if r == c { 1.0 } else { 0.0 } + 0.4 * rng.random_range(-1.0..1.0));
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, m);
    let mut c = DMatrix::zeros(m, n);
    let mut offset = 0;
    for (o, &r) in rs.iter().enumerate() {
        c[(o, offset)] = 1.0;
        for k in 0..r - 1 {
            a[(offset + k, offset + k + 1)] = 1.0;
        }
        let last = offset + r - 1;
        for col in 0..n {
            a[(last, col)] = rng.random_range(-1.0..1.0);
        }
        b.rows_mut(last, 1).copy_from(&d.rows(o, 1));
        offset += r;
    }
    a.view_mut((chain, chain), (nz, nz)).copy_from(&q0);
    for r in chain..n {
        for col in 0..chain {
            a[(r, col)] = rng.random_range(-1.0..1.0);
        }
    }
    let t = DMatrix::from_fn(n, n, |r, c| if r == c { 1.0 } else { 0.0 } + 0.3 * rng.random_range(-1.0..1.0));
    let t_inv = t.clone().try_inverse().unwrap();
    (&t * a * &t_inv, &t * b, c * t_inv, all_zeros)
}

fn check_random(rs: &[usize], zeros: &[Complex64], seed: u64, c0: f64, rho: f64) {
    let (a, b, c, all_zeros) = random_square_plant(rs, zeros, seed);
    assert_eq!(relative_degrees(&a, &b, &c).unwrap(), rs);
    let d = match LinearDesign::square(&a, &b, &c, &SquareDesignSpec::repeated_output_pole(rs, c0, rho)) {
        Ok(d) => d,
        Err(e) => panic!("rs {rs:?} zeros {zeros:?} seed {seed} c0 {c0} rho {rho}: {e}"),
    };
    let unstable = all_zeros.iter().filter(|z| z.re > 0.0).count();
    assert_eq!(d.unstable_zeros().len(), unstable);
    // Unstable zeros against the chosen ones (repeated ones to sqrt(eps)-level accuracy).
    let repeated = zeros.windows(2).any(|w| w[0] == w[1]);
    let tol = if repeated { 1e-5 } else { 1e-8 };
    for z in all_zeros.iter().filter(|z| z.re > 0.0) {
        let nearest = d.unstable_zeros().iter().map(|q| (q - z).norm()).fold(f64::INFINITY, f64::min);
        assert!(nearest < tol * (1.0 + z.norm()), "zero {z} not found in {:?}", d.unstable_zeros());
    }
    check_design(&a, &b, &c, &d, &all_zeros);
    check_inversion(&d, 8.0, 1600, seed);
}

#[test]
fn random_plants_with_one_and_two_unstable_zeros() {
    let cases: Vec<(Vec<usize>, Vec<Complex64>)> = vec![
        (vec![1, 1], vec![cx(0.8, 0.0), cx(-1.5, 0.0)]),
        (vec![2, 1], vec![cx(1.2, 0.0), cx(0.6, 0.0), cx(-2.0, 0.0)]),
        (vec![1, 2], vec![cx(0.7, 1.1), cx(-0.9, 0.0)]),
        (vec![2, 2], vec![cx(1.0, 0.0), cx(1.0, 0.0), cx(-1.0, 0.0)]),
        (vec![1, 1, 1], vec![cx(1.5, 0.0), cx(-0.5, 0.0)]),
        (vec![1, 2, 1], vec![cx(0.4, 0.9), cx(-2.5, 0.0), cx(-0.7, 0.0)]),
        (vec![2, 1, 2], vec![cx(0.9, 0.0), cx(0.9, 0.0), cx(-1.2, 0.0)]),
        (vec![1, 1, 1], vec![cx(2.0, 0.0), cx(0.5, 0.0)]),
    ];
    for (seed, (rs, zeros)) in cases.iter().enumerate() {
        check_random(rs, zeros, seed as u64 + 10, 3.0, 4.0);
    }
}

#[test]
fn three_outputs_with_the_same_output_poles() {
    // Q then has -c0 three times (derogatory): nalgebra's Schur iteration stalled here before the retry.
    let zeros = [cx(1.8582736923404293, 0.0), cx(-1.3632977086193194, 0.0), cx(-1.7632977086193193, 0.0)];
    for seed in [8607, 7531, 7523, 7521] {
        for i in 0..9 {
            check_random(&[2, 2, 2], &zeros, seed, 1.0 + 0.5 * i as f64, 1.0 + i as f64);
        }
    }
}

#[test]
fn repeated_output_poles_with_a_complex_unstable_pair() {
    // The failing input of `random_square_plants_m2_m3`: Q has -c0 three times (derogatory), and nalgebra's
    // `complex_eigenvalues` returned two of them with an imaginary part of NaN (a 2 x 2 block of the Schur
    // form with a discriminant at rounding level, positive after the rescaling of T).
    let zeros = [cx(0.6174840704441368, 1.6790246519991587), cx(-2.220678366836849, 0.0), cx(-2.6206783668368487, 0.0)];
    check_random(&[2, 2, 2], &zeros, 839, 1.2215420185244474, 1.0);
    let (a, b, c, _) = random_square_plant(&[2, 2, 2], &zeros, 839);
    let spec = SquareDesignSpec::repeated_output_pole(&[2, 2, 2], 1.2215420185244474, 1.0);
    let d = LinearDesign::square(&a, &b, &c, &spec).unwrap();
    assert!(d.zeros().iter().all(|z| z.re.is_finite() && z.im.is_finite()), "{:?}", d.zeros());
    let output_poles = d.zeros().iter().filter(|z| (z.re + 1.2215420185244474).abs() < 1e-5).count();
    assert_eq!(output_poles, 3, "{:?}", d.zeros());
    assert!(d.closed_loop_poles().iter().all(|p| p.re.is_finite() && p.im.is_finite()));
}

fn zero_set() -> impl Strategy<Value = Vec<Complex64>> {
    let real = (0.3..2.5f64).prop_map(|q| vec![cx(q, 0.0)]);
    let pair = (0.3..2.0f64, 0.3..2.0f64).prop_map(|(re, im)| vec![cx(re, im)]);
    let two_real = (0.3..2.5f64, 0.3..2.5f64).prop_map(|(p, q)| vec![cx(p, 0.0), cx(q + 0.2, 0.0)]);
    let repeated = (0.3..2.5f64).prop_map(|q| vec![cx(q, 0.0), cx(q, 0.0)]);
    (prop_oneof![real, pair, two_real, repeated], 0usize..3, -3.0..-0.3f64).prop_map(|(mut z, stable, s)| {
        for i in 0..stable {
            z.push(cx(s - 0.4 * i as f64, 0.0));
        }
        z
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn random_square_plants_m2_m3(
        rs in prop_oneof![proptest::collection::vec(1usize..3, 2), proptest::collection::vec(1usize..3, 3)],
        zeros in zero_set(),
        seed in 0u64..10_000,
        c0 in 1.0..5.0f64,
        rho in 1.0..10.0f64,
    ) {
        check_random(&rs, &zeros, seed, c0, rho);
    }
}
