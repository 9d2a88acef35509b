//! The paper's cart-pole as one plant of the general path (issue 16): the general design, controller,
//! inversion and learning loop on `CartPoleModel` (the nominal cart-pole with the feedback coordinates
//! `xTz` of (5)) held against the paper's closed forms (5)-(8), (15), (21) and against the frozen results of
//! the paper's own path.

use approx::assert_relative_eq;
use nalgebra::{DMatrix, Vector4};
use nmp_ilc::*;
use num_complex::Complex64;

const C0: f64 = 10.0;
const RHO: f64 = 10.0;

fn general(sigma: CartPoleParameters) -> GeneralController<CartPoleModel> {
    let model = CartPoleModel::new(sigma, C0).unwrap();
    GeneralController::new(model, vec![0.0; 4], 0.0, &[Complex64::new(-C0, 0.0)], RHO).unwrap()
}

fn paper_design(sigma: CartPoleParameters) -> (CartPoleNormalForm, StateFeedback<4>) {
    let nf = CartPoleNormalForm::new(sigma, C0).unwrap();
    let k = StateFeedback::new(&nf.linearization(), RHO).unwrap();
    (nf, k)
}

/// DxTz(0) as a dynamic matrix (the similarity between z and x of (5)).
fn dxtz(nf: &CartPoleNormalForm) -> DMatrix<f64> {
    let j = nf.jacobian(&Vector4::zeros());
    DMatrix::from_fn(4, 4, |i, k| j[(i, k)])
}

fn relative(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

/// Parameters around the paper's (the masses and the length at +-30 %).
fn sigmas() -> Vec<CartPoleParameters> {
    let mut out = vec![CartPoleParameters::PAPER];
    for (mc, mp, l) in [(0.7, 1.3, 0.7), (1.3, 0.7, 1.3), (1.3, 1.3, 0.7), (0.7, 0.7, 1.3)] {
        let p = CartPoleParameters::PAPER;
        out.push(CartPoleParameters {
            cart_mass_kg: p.cart_mass_kg * mc,
            pendulum_mass_kg: p.pendulum_mass_kg * mp,
            pendulum_length_m: p.pendulum_length_m * l,
            ..p
        });
    }
    out
}

/// (15) from the general path: K_phi = K_z DxTz(0)^-1 equals the paper's K to 1e-10 in norm, and the
/// general design's K_z is (15) composed with DxTz(0).
#[test]
fn the_feedback_in_the_papers_coordinates_is_the_papers_k() {
    for sigma in sigmas() {
        let c = general(sigma);
        let (nf, k) = paper_design(sigma);
        let k15 = DMatrix::from_row_slice(1, 4, k.gain().as_slice());
        let k_phi = DMatrix::from_row_slice(1, 4, c.gain());
        let d = relative(&k_phi, &k15);
        assert!(d <= 1e-10, "{sigma:?}: ||K_phi - K_(15)|| / ||K_(15)|| = {d:e}\n{k_phi}\n{k15}");
        let k_z = c.gains();
        let composed = &k15 * dxtz(&nf);
        assert!(relative(k_z, &composed) <= 1e-10, "{sigma:?}: K_z = {k_z}, K_(15) DxTz(0) = {composed}");
    }
}

/// (8): the general linearization after the similarity DxTz(0) is the paper's A = Df_x(0) (the errata's
/// corrected entries), B maps to b = [b0, 0, 0, 0], and the closed loop A + b K of (16) is the general
/// A_z + B K_z in x coordinates; its eigenvalues are {-rho, -q1, -q1, -c0}.
#[test]
fn the_general_linearization_is_the_papers_normal_form() {
    for sigma in sigmas() {
        let c = general(sigma);
        let (nf, k) = paper_design(sigma);
        let t = dxtz(&nf);
        let t_inv = t.clone().try_inverse().unwrap();
        let lin = c.linearization();
        let a_x = &t * &lin.a * &t_inv;
        let paper = nf.linearization();
        let a_paper = DMatrix::from_fn(4, 4, |i, j| paper.a[(i, j)]);
        assert!(relative(&a_x, &a_paper) <= 1e-10, "{sigma:?}:\n{a_x}\n{a_paper}");
        let b_x = &t * &lin.b;
        assert_relative_eq!(b_x[0], paper.b0, max_relative = 1e-12);
        assert!(b_x.rows(1, 3).norm() <= 1e-12 * paper.b0.abs(), "{b_x}");
        let closed = &t * c.design().closed_loop() * &t_inv;
        let a_c = DMatrix::from_fn(4, 4, |i, j| k.closed_loop()[(i, j)]);
        assert!(relative(&closed, &a_c) <= 1e-10, "{sigma:?}:\n{closed}\n{a_c}");
        // The double eigenvalues -rho = -c0 and -q1 are defective-sensitive (an O(sqrt(eps)) split): the
        // spectra agree to 1e-6, the matrices above to 1e-10.
        let mut general_poles: Vec<f64> = c.design().closed_loop_poles().iter().map(|p| p.re).collect();
        let mut paper_poles: Vec<f64> = k.closed_loop_eigenvalues().unwrap().iter().map(|p| p.re).collect();
        general_poles.sort_by(f64::total_cmp);
        paper_poles.sort_by(f64::total_cmp);
        let q1 = sigma.q1();
        for (g, (p, want)) in general_poles.iter().zip(paper_poles.iter().zip([-RHO, -C0, -q1, -q1])) {
            assert!((g - p).abs() <= 1e-6 * want.abs(), "{sigma:?}: {general_poles:?} vs {paper_poles:?}");
            assert!((g - want).abs() <= 1e-6 * want.abs(), "{sigma:?}: {general_poles:?}");
        }
        assert_relative_eq!(c.design().b0(), k.b0(), max_relative = 1e-12);
    }
}

/// (21): the general vector inversion of the cart-pole equals the paper's scalar one, psi to 1e-12, on a
/// smooth and on a rough periodic e_y.
#[test]
fn the_general_inversion_is_the_papers_21() {
    let h = 1e-3;
    let n = 2000;
    let smooth: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 * h * std::f64::consts::PI;
            0.3 * t.sin() - 0.1 * (3.0 * t).cos() + 0.02 * (17.0 * t).sin()
        })
        .collect();
    let mut state = 12345u64;
    let rough: Vec<f64> = (0..n)
        .map(|_| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect();
    for sigma in sigmas() {
        let c = general(sigma);
        let (_, k) = paper_design(sigma);
        let mut vector = c.design().inversion();
        vector.prepare(h).unwrap();
        let scalar = k.inversion();
        for e_y in [&smooth, &rough] {
            let (mut eps, mut psi_general) = (vec![0.0; n * vector.components()], vec![0.0; n]);
            vector.invert(e_y, h, &mut eps, &mut psi_general).unwrap();
            let (mut e, mut psi_paper) = (vec![0.0; n], vec![0.0; n]);
            scalar.invert(e_y, h, &mut e, &mut psi_paper).unwrap();
            let norm = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>().sqrt();
            let diff: Vec<f64> = psi_general.iter().zip(&psi_paper).map(|(a, b)| a - b).collect();
            let d = norm(&diff) / norm(&psi_paper);
            assert!(d <= 1e-12, "{sigma:?}: ||psi_general - psi_(21)|| / ||psi_(21)|| = {d:e}");
        }
    }
}

/// Runs the paper law on `plant` with the nominal model in the paper's coordinates on the general path and
/// holds every column of every iteration to the frozen iterations.csv of `preset` (the paper's own path; its columns
/// under their names before issue 17, or today's) within
/// `tolerance` relative; returns the largest relative difference.
fn reproduces_frozen(plant: CartPole, preset: &str, tolerance: f64) -> f64 {
    let sigma = CartPoleParameters::PAPER;
    let model = CartPoleModel::new(sigma, C0).unwrap();
    let experiment = GeneralExperiment::paper_with(plant, model, vec![0.13, -0.13, -0.1, 0.2]);
    let report = experiment.run_with_law(&LawSpec::default(), InitialFeedforward::Zero, &mut NoObserver).unwrap();
    assert!(report.stop.is_none(), "{preset}: {:?}", report.stop);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../nmp-ilc-cli/tests/data/frozen/run/{preset}-iterations.csv"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), report.iterations.len(), "{preset}");
    let mut worst: f64 = 0.0;
    for (row, m) in rows.iter().zip(&report.iterations) {
        for (name, &frozen) in header.iter().zip(row) {
            let now = match *name {
                "iteration" => m.iteration as f64,
                "xe_rms_m" | "error_rms" => m.error_rms,
                "ye_rms" | "redefined_error_rms" => m.redefined_error_rms,
                "xe_max_m" | "error_max" => m.error_max,
                "theta_max_rad" | "excursion_max" => m.excursion_max,
                "u_max_n" | "input_max" => m.input_max,
                "v_rms_n" | "feedforward_rms" => m.feedforward_rms,
                "psi_rms" => m.psi_rms,
                "saturated_fraction" => m.saturated_fraction,
                other => panic!("unexpected column {other}"),
            };
            let d = (now - frozen).abs() / frozen.abs().max(now.abs()).max(f64::MIN_POSITIVE);
            assert!(
                d <= tolerance,
                "{preset} iteration {} {name}: frozen {frozen:e}, general path {now:e} ({d:e})",
                m.iteration
            );
            worst = worst.max(d);
        }
    }
    eprintln!("{preset} on the general path: largest relative difference {worst:e}");
    worst
}

/// The whole paper experiment on the general path (the true cart-pole of eq. (2), the nominal model in the
/// paper's coordinates, the general controller, the vector inversion and the paper law) reproduces the
/// frozen iterations.csv of the paper's own path to 1e-9 relative in every column at every iteration.
#[test]
fn the_paper_experiment_on_the_general_path_reproduces_the_frozen_run() {
    let plant = CartPole::new(CartPoleParameters::PAPER, InputDisturbance::NONE, Friction::NONE).unwrap();
    reproduces_frozen(plant, "paper", 1e-9);
}

/// Fig. 9 on the general path: the true plant under d(t) = 0.5 sin(2 pi t) and F_fr = 0.5 sgn(x_c') +
/// 0.05 x_c', the Coulomb term integrated as the switched system by the plant's event hook
/// ([`SmoothPlant::switched_step`]; the vector field's sgn at the RK4 stages would be the `sampled` mode),
/// reproduces the frozen runs of `paper-fig9` and `paper-fig9-viscous`.
#[test]
fn fig9_on_the_general_path_reproduces_the_frozen_runs() {
    let sigma = CartPoleParameters::PAPER;
    let disturbance = InputDisturbance::sine(0.5, 1.0).unwrap();
    let coulomb = CartPole::new(sigma, disturbance, Friction::new(0.5, 0.05, 0.0).unwrap()).unwrap();
    reproduces_frozen(coulomb, "paper-fig9", 1e-9);
    let viscous = CartPole::new(sigma, disturbance, Friction::new(0.0, 0.05, 0.0).unwrap()).unwrap();
    reproduces_frozen(viscous, "paper-fig9-viscous", 1e-9);
}

proptest::proptest! {
    /// The model's feedback coordinates are xTz of (5): bit for bit the closed form's `to_normal` on f64, and
    /// their exact Jacobian (by jets, as the controller takes it) the closed form's analytic DxTz(z), over
    /// random states and parameters.
    #[test]
    fn the_feedback_coordinates_are_xtz_and_their_jacobian_its_closed_form(
        z in proptest::array::uniform4(-1.0f64..1.0),
        mc in 0.5f64..3.0, mp in 0.01f64..0.5, l in 0.1f64..1.0, c0 in 1.0f64..30.0,
    ) {
        let sigma = CartPoleParameters { cart_mass_kg: mc, pendulum_mass_kg: mp, pendulum_length_m: l, gravity_m_s2: 9.81 };
        proptest::prop_assume!((c0 - sigma.q1()).abs() > 0.1);
        let model = CartPoleModel::new(sigma, c0).unwrap();
        let nf = model.normal_form();
        let mut phi = [0.0; 4];
        model.feedback_coordinates(&z, &[0.0; 4], &mut phi);
        let x = nf.to_normal(&Vector4::from(z));
        for i in 0..4 {
            proptest::prop_assert!(phi[i].to_bits() == x[i].to_bits(), "phi {:?} vs xTz {:?}", phi, x);
        }
        let analytic = nf.jacobian(&Vector4::from(z));
        for j in 0..4 {
            let mut jz: Vec<Jet> = z.iter().map(|&v| Jet::constant(v)).collect();
            jz[j] = Jet::variable(z[j], 1);
            let mut out = vec![Jet::constant(0.0); 4];
            model.feedback_coordinates(&jz, &[0.0; 4], &mut out);
            for i in 0..4 {
                let (got, want) = (out[i].coefficient(1), analytic[(i, j)]);
                proptest::prop_assert!((got - want).abs() <= 1e-12 * analytic.norm(), "d phi_{i}/dz_{j}: {got} vs {want}");
            }
        }
    }
}
