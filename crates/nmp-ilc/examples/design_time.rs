//! Times the pieces of a general run (development aid).
use nmp_ilc::*;
use num_complex::Complex64;
fn main() {
    let sigma = CartPoleParameters::PAPER;
    let t = std::time::Instant::now();
    for _ in 0..100 {
        let _ = GeneralController::new(sigma, vec![0.0; 4], 0.0, &[Complex64::new(-10.0, 0.0)], 10.0).unwrap();
    }
    println!("controller: {:?} each", t.elapsed() / 100);
    let c = GeneralController::new(sigma, vec![0.0; 4], 0.0, &[Complex64::new(-10.0, 0.0)], 10.0).unwrap();
    let t = std::time::Instant::now();
    for _ in 0..100 {
        let mut inv = c.design().inversion();
        inv.prepare(1e-3).unwrap();
    }
    println!("inversion prepare: {:?} each", t.elapsed() / 100);
    let lin = c.linearization();
    let d = c.design();
    let t = std::time::Instant::now();
    for _ in 0..100 {
        let _ = SampledMap::with_sampled_feedback(&lin.a, &lin.b, d.gain(), d.c_y(), &d.inversion(), 1e-3).unwrap();
    }
    println!("sampled map: {:?} each", t.elapsed() / 100);
    let s = |v: &str| v.to_string();
    let spec = EquationsSpec {
        form: EquationsForm::MassMatrix {
            coordinates: vec![s("x"), s("theta")],
            velocities: vec![s("x_dot"), s("theta_dot")],
            mass_matrix: vec![vec![s("m_c + m_p"), s("m_p*l*cos(theta)")], vec![s("m_p*l*cos(theta)"), s("m_p*l^2")]],
            forces: vec![s("u + m_p*l*theta_dot^2*sin(theta)"), s("m_p*g*l*sin(theta)")],
        },
        parameters: vec![(s("m_c"), 1.378), (s("m_p"), 0.051), (s("l"), 0.352), (s("g"), 9.81)],
        disturbance: None,
        output: s("x"),
        excursion: vec![s("theta")],
    };
    let eq = EquationsPlant::new(&spec, "plant", true).unwrap();
    let mut ws = Workspace::default();
    let mut dz = [0.0; 4];
    let mut z = [0.1, 0.2, 0.3, 0.4];
    let n = 1_000_000;
    let t = std::time::Instant::now();
    for i in 0..n {
        z[1] = (i as f64) * 1e-7;
        eq.vector_field(0.0, &z, 0.5, &mut dz, &mut ws).unwrap();
        z[0] += dz[2] * 1e-9;
    }
    println!("equations f: {:?} each ({})", t.elapsed() / n, z[0]);
    let t = std::time::Instant::now();
    for i in 0..n {
        z[1] = (i as f64) * 1e-7;
        SmoothPlant::vector_field(&sigma, 0.0, &z, 0.5, &mut dz, &mut ws).unwrap();
        z[0] += dz[1] * 1e-9;
    }
    println!("rust f: {:?} each ({})", t.elapsed() / n, z[0]);
    let mut d = OutputDerivatives::default();
    let t = std::time::Instant::now();
    for i in 0..n {
        z[1] = (i as f64) * 1e-7;
        let y = d.at(&eq, 0.0, &z, 0.0, 1).unwrap()[1];
        z[0] += y * 1e-9;
    }
    println!("equations y (order 1): {:?} each ({})", t.elapsed() / n, z[0]);
    let t = std::time::Instant::now();
    for i in 0..n / 10 {
        z[1] = (i as f64) * 1e-7;
        let g = d.input_gain(&eq, 0.0, &z, 0.0, 2).unwrap();
        z[0] += g * 1e-9;
    }
    println!("equations input gain: {:?} each ({})", t.elapsed() / (n / 10), z[0]);
}

#[allow(dead_code)]
fn unused() {}
