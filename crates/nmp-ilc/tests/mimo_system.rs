//! Square multi-input plants through the general path: the PVTOL and the quadruple tank in the equations
//! format (the equations of the CLI presets `pvtol` and `quadruple-tank`), their linearizations against
//! the closed forms, the decoupling matrix D(z), the square controller and its checks.
#![allow(clippy::approx_constant)] // k1 = 3.14 cm^3/(V s) is Johansson's pump constant, not pi

use approx::assert_relative_eq;
use nalgebra::DMatrix;
use nmp_ilc::{DesignError, RunError};
use nmp_ilc::{
    EquationsForm, EquationsPlant, EquationsSpec, Error, GeneralController, LinearDesign, OutputDerivatives, Result,
    Scalar, SmoothPlant, SquareDesignSpec, Workspace, linearize,
};
use num_complex::Complex64;

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// PVTOL (Hauser, Sastry, Meyer), g = 1, epsilon = 0.1; the preset `pvtol`'s equations.
fn pvtol() -> EquationsSpec {
    EquationsSpec {
        form: EquationsForm::MassMatrix {
            coordinates: strings(&["x", "y", "theta"]),
            velocities: strings(&["x_dot", "y_dot", "theta_dot"]),
            mass_matrix: vec![strings(&["1", "0", "0"]), strings(&["0", "1", "0"]), strings(&["0", "0", "1"])],
            forces: strings(&[
                "-thrust*sin(theta) + epsilon*moment*cos(theta)",
                "thrust*cos(theta) + epsilon*moment*sin(theta) - 1",
                "moment",
            ]),
        },
        parameters: vec![("epsilon".into(), 0.1)],
        disturbance: None,
        inputs: strings(&["thrust", "moment"]),
        outputs: strings(&["x", "y"]),
        output_names: Vec::new(),
        excursion: strings(&["theta"]),
    }
}

/// The quadruple tank (Johansson 2000) at P+; the preset `quadruple-tank`'s equations.
fn quadruple_tank() -> EquationsSpec {
    let p = [
        ("A1", 28.0),
        ("A2", 32.0),
        ("A3", 28.0),
        ("A4", 32.0),
        ("a1", 0.071),
        ("a2", 0.057),
        ("a3", 0.071),
        ("a4", 0.057),
        ("k1", 3.14),
        ("k2", 3.29),
        ("gamma1", 0.43),
        ("gamma2", 0.34),
        ("g", 981.0),
    ];
    EquationsSpec {
        form: EquationsForm::FirstOrder {
            states: strings(&["h1", "h2", "h3", "h4"]),
            derivatives: strings(&[
                "-a1/A1*sqrt(2*g*h1) + a3/A1*sqrt(2*g*h3) + gamma1*k1/A1*v1",
                "-a2/A2*sqrt(2*g*h2) + a4/A2*sqrt(2*g*h4) + gamma2*k2/A2*v2",
                "-a3/A3*sqrt(2*g*h3) + (1 - gamma2)*k2/A3*v2",
                "-a4/A4*sqrt(2*g*h4) + (1 - gamma1)*k1/A4*v1",
            ]),
        },
        parameters: p.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        disturbance: None,
        inputs: strings(&["v1", "v2"]),
        outputs: strings(&["h1", "h2"]),
        output_names: Vec::new(),
        excursion: strings(&["h1 - 10", "h2 - 10", "h3 - 10", "h4 - 10"]),
    }
}

/// The preset's levels at 3.15 V on both pumps.
const TANK_LEVELS: [f64; 4] = [12.441864220183483, 13.166812925360238, 4.730260670665678, 4.986334403669725];
const TANK_INPUT: [f64; 2] = [3.15, 3.15];
const HOVER: [f64; 6] = [0.0; 6];
const HOVER_INPUT: [f64; 2] = [1.0, 0.0];

fn rates<P: SmoothPlant>(p: &P, z: &[f64], u: &[f64]) -> Vec<f64> {
    let mut dz = vec![0.0; z.len()];
    p.vector_field(0.0, z, u, &mut dz, &mut Workspace::default()).unwrap();
    dz
}

#[test]
fn jacobians_equal_central_differences_on_two_input_plants() {
    for (spec, z0, u0) in [
        (pvtol(), vec![0.1, -0.2, 0.25, 0.3, -0.1, 0.2], vec![1.2, 0.3]),
        (quadruple_tank(), TANK_LEVELS.to_vec(), vec![3.0, 3.4]),
    ] {
        let plant = EquationsPlant::new(&spec, "plant", true).unwrap();
        let lin = nmp_ilc::linearize_at(&plant, &z0, &u0, 0.0, false).unwrap();
        let (n, m) = (z0.len(), u0.len());
        assert_eq!((lin.b.nrows(), lin.b.ncols(), lin.c_p.nrows(), lin.c_p.ncols()), (n, m, m, n));
        let h = 1e-6;
        let mut ws = Workspace::default();
        for j in 0..n {
            let (mut zp, mut zm) = (z0.clone(), z0.clone());
            zp[j] += h;
            zm[j] -= h;
            let (fp, fm) = (rates(&plant, &zp, &u0), rates(&plant, &zm, &u0));
            for i in 0..n {
                assert_relative_eq!(lin.a[(i, j)], (fp[i] - fm[i]) / (2.0 * h), epsilon = 1e-7, max_relative = 1e-6);
            }
            for o in 0..m {
                let fd = (plant.tracked_output(o, &zp, &mut ws) - plant.tracked_output(o, &zm, &mut ws)) / (2.0 * h);
                assert_relative_eq!(lin.c_p[(o, j)], fd, epsilon = 1e-7);
            }
        }
        for j in 0..m {
            let (mut up, mut um) = (u0.clone(), u0.clone());
            up[j] += h;
            um[j] -= h;
            let (fp, fm) = (rates(&plant, &z0, &up), rates(&plant, &z0, &um));
            for i in 0..n {
                assert_relative_eq!(lin.b[(i, j)], (fp[i] - fm[i]) / (2.0 * h), epsilon = 1e-7, max_relative = 1e-6);
            }
        }
    }
}

#[test]
fn the_pvtol_equations_linearize_to_the_linear_module_numbers() {
    let plant = EquationsPlant::new(&pvtol(), "plant", true).unwrap();
    assert_eq!(plant.input_names(), ["thrust", "moment"]);
    assert_eq!(plant.output_names(), ["x", "y"]);
    let lin = linearize(&plant, &HOVER, &HOVER_INPUT).unwrap();
    // z = [x, y, theta, x', y', theta']: x'' = -theta + eps u2, y'' = u1, theta'' = u2 (deviations).
    let mut a = DMatrix::zeros(6, 6);
    a[(0, 3)] = 1.0;
    a[(1, 4)] = 1.0;
    a[(2, 5)] = 1.0;
    a[(3, 2)] = -1.0;
    let mut b = DMatrix::zeros(6, 2);
    b[(3, 1)] = 0.1;
    b[(4, 0)] = 1.0;
    b[(5, 1)] = 1.0;
    assert_relative_eq!(lin.a, a, epsilon = 1e-14);
    assert_relative_eq!(lin.b, b, epsilon = 1e-14);
    let spec = SquareDesignSpec::repeated_output_pole(&[2, 2], 2.0, 5.0);
    let design = LinearDesign::square(&lin.a, &lin.b, &lin.c_p, &spec).unwrap();
    assert_eq!(design.relative_degrees(), &[2, 2]);
    assert_relative_eq!(design.decoupling(), &DMatrix::from_row_slice(2, 2, &[0.0, 0.1, 1.0, 0.0]), epsilon = 1e-14);
    let zu = design.unstable_zeros();
    assert_eq!(zu.len(), 1);
    assert_relative_eq!(zu[0].re, 1.0 / 0.1f64.sqrt(), max_relative = 1e-9);
}

#[test]
fn the_quadruple_tank_equilibrium_holds_and_linearizes_to_johansson_p_plus() {
    let plant = EquationsPlant::new(&quadruple_tank(), "plant", true).unwrap();
    let f = rates(&plant, &TANK_LEVELS, &TANK_INPUT);
    for (i, r) in f.iter().enumerate() {
        // Relative to the size of the terms (the outflow of tank i).
        assert!(r.abs() <= 1e-8 * 0.1, "rate of h{} = {r:e}", i + 1);
    }
    let lin = linearize(&plant, &TANK_LEVELS, &TANK_INPUT).unwrap();
    let spec = SquareDesignSpec::repeated_output_pole(&[1, 1], 1.0, 0.05);
    let design = LinearDesign::square(&lin.a, &lin.b, &lin.c_p, &spec).unwrap();
    assert_eq!(design.relative_degrees(), &[1, 1]);
    let d = design.decoupling();
    assert_relative_eq!(d[(0, 0)], 0.43 * 3.14 / 28.0, max_relative = 1e-12);
    assert_relative_eq!(d[(1, 1)], 0.34 * 3.29 / 32.0, max_relative = 1e-12);
    assert!((d[(0, 0)] - 0.048221).abs() < 1e-6 && (d[(1, 1)] - 0.034956).abs() < 1e-6);
    assert!(d[(0, 1)].abs() + d[(1, 0)].abs() < 1e-15);
    let mut zeros: Vec<f64> = design.zeros().iter().map(|z| z.re).collect();
    zeros.sort_by(f64::total_cmp);
    assert_eq!(zeros.len(), 2);
    assert!((zeros[0] + 0.056247).abs() < 2e-6 && (zeros[1] - 0.012759).abs() < 2e-6, "{zeros:?}");
}

#[test]
fn the_decoupling_matrix_at_the_equilibrium_is_the_designs() {
    for (spec, z, u, degrees) in [
        (pvtol(), HOVER.to_vec(), HOVER_INPUT.to_vec(), vec![2, 2]),
        (quadruple_tank(), TANK_LEVELS.to_vec(), TANK_INPUT.to_vec(), vec![1, 1]),
    ] {
        let plant = EquationsPlant::new(&spec, "model", false).unwrap();
        let lin = linearize(&plant, &z, &u).unwrap();
        let design =
            LinearDesign::square(&lin.a, &lin.b, &lin.c_p, &SquareDesignSpec::repeated_output_pole(&degrees, 2.0, 5.0))
                .unwrap();
        let mut d = [0.0; 4];
        OutputDerivatives::default().decoupling(&plant, 0.0, &z, &u, &degrees, &mut d).unwrap();
        let want = design.decoupling();
        for i in 0..2 {
            for j in 0..2 {
                assert_relative_eq!(d[i * 2 + j], want[(i, j)], epsilon = 1e-8 * want.amax());
            }
        }
    }
}

#[test]
fn output_derivatives_of_all_outputs_come_from_one_flow() {
    // PVTOL: p = [x, y]; x'' = -u1 sin(theta) + eps u2 cos(theta), y'' = u1 cos(theta) + eps u2 sin(theta) - 1.
    let plant = EquationsPlant::new(&pvtol(), "model", false).unwrap();
    let (z, u) = ([0.1, -0.2, 0.25, 0.3, -0.1, 0.2], [1.2, 0.3]);
    let mut d = OutputDerivatives::default();
    let out = d.at(&plant, 0.0, &z, &u, 2).unwrap().to_vec();
    let th = z[2];
    let want =
        [0.1, 0.3, -u[0] * th.sin() + 0.1 * u[1] * th.cos(), -0.2, -0.1, u[0] * th.cos() + 0.1 * u[1] * th.sin() - 1.0];
    for (g, w) in out.iter().zip(&want) {
        assert_relative_eq!(g, w, epsilon = 1e-14);
    }
}

#[test]
fn the_pvtol_controller_is_the_linear_design_and_its_outputs_are_c_y_to_first_order() {
    let model = EquationsPlant::new(&pvtol(), "model", false).unwrap();
    let poles = vec![vec![Complex64::new(-2.0, 0.0)], vec![Complex64::new(-3.0, 0.0)]];
    let mut c = GeneralController::square(model.clone(), HOVER.to_vec(), HOVER_INPUT.to_vec(), &poles, 5.0).unwrap();
    assert_eq!((c.inputs(), c.outputs()), (2, 2));
    assert_eq!(c.relative_degrees(), &[2, 2]);
    assert_relative_eq!(c.output_coefficients(1)[0], 3.0, epsilon = 1e-12);
    assert_relative_eq!(c.output_coefficients(1)[1], 1.0);
    assert_relative_eq!(c.equilibrium_input()[0], 1.0);
    let lin = linearize(&model, &HOVER, &HOVER_INPUT).unwrap();
    let spec = SquareDesignSpec { output_poles: poles.clone(), rho: 5.0 };
    let design = LinearDesign::square(&lin.a, &lin.b, &lin.c_p, &spec).unwrap();
    assert_relative_eq!(c.gains(), design.gains(), epsilon = 1e-12);
    for i in 0..2 {
        for j in 0..6 {
            assert_eq!(c.gain()[i * 6 + j].to_bits(), design.gains()[(i, j)].to_bits());
        }
    }
    // u = u_eq + K (z - z_eq) + v.
    let z = [0.01, -0.02, 0.03, 0.0, 0.01, -0.01];
    let v = [0.1, -0.2];
    let mut u = [0.0; 2];
    c.control(&z, &v, &mut u);
    let zv = DMatrix::from_column_slice(6, 1, &z);
    let ku = design.gains() * &zv;
    assert_relative_eq!(u[0], 1.0 + 0.1 + ku[0], epsilon = 1e-14);
    assert_relative_eq!(u[1], -0.2 + ku[1], epsilon = 1e-14);
    // y(z) = C_y (z - z_eq) + O(|z - z_eq|^2).
    for scale in [1e-2, 1e-3] {
        let dz: Vec<f64> = [0.3, -0.5, 0.7, 0.2, -0.4, 0.6].iter().map(|x| x * scale).collect();
        let mut y = [0.0; 2];
        c.redefined_outputs(&dz, &mut y).unwrap();
        let lin_y = design.c_y() * DMatrix::from_column_slice(6, 1, &dz);
        for i in 0..2 {
            assert!((y[i] - lin_y[i]).abs() <= 10.0 * scale * scale, "y{i} at {scale}: {} vs {}", y[i], lin_y[i]);
        }
    }
    // desired_output: y_d,i = a_i0 p_d + p_d'.
    assert_relative_eq!(c.desired_output(1, &[0.5, 0.25]), 3.0 * 0.5 + 0.25);
    // det D(theta) = -eps sin^2 - eps cos^2 = -eps: D(theta) rotates with theta but never loses rank.
    for th in [0.0, 0.29, -1.0, 1.5] {
        c.check_decoupling(0.0, &[0.0, 0.0, th, 0.0, 0.0, 0.0], &HOVER_INPUT).unwrap();
        let d = c.decoupling_at(&[0.0, 0.0, th, 0.0, 0.0, 0.0], &HOVER_INPUT).unwrap().to_vec();
        assert_relative_eq!(d[0], -th.sin(), epsilon = 1e-9);
        assert_relative_eq!(d[1], 0.1 * th.cos(), epsilon = 1e-9);
        assert_relative_eq!(d[0] * d[3] - d[1] * d[2], -0.1, epsilon = 1e-9);
    }
}

/// `p1' = u1 + q u2`, `p2' = u2 + q u1`, `q' = u1 - q`: det D(z) = 1 - q^2 changes sign at |q| = 1.
#[derive(Clone, Debug)]
struct Coupled;

impl SmoothPlant for Coupled {
    fn state_dim(&self) -> usize {
        3
    }
    fn state_names(&self) -> Vec<String> {
        strings(&["p1", "p2", "q"])
    }
    fn input_dim(&self) -> usize {
        2
    }
    fn output_dim(&self) -> usize {
        2
    }
    fn vector_field<S: Scalar>(&self, _t: f64, z: &[S], u: &[S], dz: &mut [S], _ws: &mut Workspace<S>) -> Result<()> {
        dz[0] = u[0] + z[2] * u[1];
        dz[1] = u[1] + z[2] * u[0];
        dz[2] = u[0] - z[2];
        Ok(())
    }
    fn tracked_output<S: Scalar>(&self, index: usize, z: &[S], _ws: &mut Workspace<S>) -> S {
        z[index]
    }
}

#[test]
fn check_decoupling_flags_where_det_d_changes_sign() {
    assert_eq!(Coupled.input_names(), ["u1", "u2"]);
    assert_eq!(Coupled.output_names(), ["y1", "y2"]);
    let mut c = GeneralController::square(Coupled, vec![0.0; 3], vec![0.0; 2], &[vec![], vec![]], 5.0).unwrap();
    c.check_decoupling(0.0, &[0.0, 0.0, 0.5], &[0.0, 0.0]).unwrap();
    c.check_decoupling(0.0, &[0.0, 0.0, -0.99], &[0.0, 0.0]).unwrap();
    let err = c.check_decoupling(1.25, &[0.0, 0.0, 1.5], &[0.0, 0.0]).unwrap_err();
    match &err {
        Error::Run(RunError::DecouplingLost { t_s, determinant, nominal }) => {
            assert_relative_eq!(*t_s, 1.25);
            assert_relative_eq!(*determinant, 1.0 - 1.5 * 1.5, epsilon = 1e-9);
            assert_relative_eq!(*nominal, 1.0, epsilon = 1e-12);
        }
        other => panic!("{other}"),
    }
    assert!(err.to_string().contains("det D(z)"), "{err}");
    // At |q| = 1 exactly, D(z) is singular.
    assert!(matches!(
        c.check_decoupling(0.0, &[0.0, 0.0, 1.0], &[0.0, 0.0]),
        Err(Error::Run(RunError::DecouplingLost { .. }))
    ));
}

#[test]
fn non_square_plants_and_bad_inputs_are_rejected() {
    let mut spec = pvtol();
    spec.outputs.pop();
    let err = EquationsPlant::new(&spec, "plant", true).unwrap_err().to_string();
    assert!(err.contains("plant.outputs") && err.contains("as many"), "{err}");
    let mut spec = pvtol();
    spec.inputs = strings(&["thrust", "thrust"]);
    let err = EquationsPlant::new(&spec, "model", false).unwrap_err().to_string();
    assert!(err.contains("model.inputs") && err.contains("twice"), "{err}");
    for bad in ["x", "t", "epsilon", "2u"] {
        let mut spec = pvtol();
        spec.inputs[1] = bad.into();
        let err = EquationsPlant::new(&spec, "plant", true).unwrap_err().to_string();
        assert!(err.contains("plant.inputs") || err.contains("plant.coordinates"), "{bad}: {err}");
    }
    let mut spec = pvtol();
    spec.output_names = strings(&["a", "a"]);
    let err = EquationsPlant::new(&spec, "plant", true).unwrap_err().to_string();
    assert!(err.contains("plant.output_names"), "{err}");
    let mut spec = pvtol();
    spec.outputs = strings(&["x", "x + y"]);
    assert_eq!(spec.resolved_output_names(), ["x", "y2"]);

    // A trait plant with 2 inputs and 1 output: the design refuses it.
    #[derive(Clone, Debug)]
    struct Wide;
    impl SmoothPlant for Wide {
        fn state_dim(&self) -> usize {
            2
        }
        fn state_names(&self) -> Vec<String> {
            strings(&["a", "b"])
        }
        fn input_dim(&self) -> usize {
            2
        }
        fn vector_field<S: Scalar>(&self, _: f64, z: &[S], u: &[S], dz: &mut [S], _: &mut Workspace<S>) -> Result<()> {
            dz[0] = z[1] + u[0];
            dz[1] = u[1];
            Ok(())
        }
        fn tracked_output<S: Scalar>(&self, _: usize, z: &[S], _: &mut Workspace<S>) -> S {
            z[0]
        }
    }
    let err = GeneralController::square(Wide, vec![0.0; 2], vec![0.0; 2], &[vec![]], 5.0).unwrap_err();
    assert!(matches!(err, Error::Design(DesignError::NonSquarePlant { inputs: 2, outputs: 1 })), "{err}");
    let err = GeneralController::square(Wide, vec![0.0; 2], vec![0.0, f64::NAN], &[vec![]], 5.0).unwrap_err();
    assert!(err.to_string().contains("equilibrium_input"), "{err}");
    let err = linearize(&Wide, &[0.0; 2], &[0.0]).unwrap_err();
    assert!(err.to_string().contains("equilibrium_input"), "{err}");
    // Not an equilibrium off hover.
    let plant = EquationsPlant::new(&pvtol(), "plant", true).unwrap();
    assert!(matches!(linearize(&plant, &HOVER, &[0.9, 0.0]), Err(Error::Design(DesignError::NotAnEquilibrium { .. }))));
}
