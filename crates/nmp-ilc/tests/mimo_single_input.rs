//! Issue 10: m = 1 through the square design path reproduces the single-input design's numbers (recorded from
//! the single-input code before the generalisation, commit e37d6fd) to 1e-12 relative.

use std::f64::consts::PI;

use nalgebra::DMatrix;
use nmp_ilc::{DesignSpec, LinearDesign, SquareDesignSpec};
use num_complex::Complex64;

/// Per plant: K, zeros (re, im), X, Y, A_cl (column-major), [b0, A^-1(1.3j), b0/(2j + rho), slowest rate],
/// C_y, psi (every 23rd sample), eps (every 29th value), [H(3), G(5), spectral radius, D(0.3 + 0.9j)].
#[rustfmt::skip]
const REFERENCE: [[&[f64]; 10]; 3] = [
    [
        &[1.0000000000000023e2, 6.517539514526274e1, 2.0912377448471452e2, 4.7014886296866955e1],
        &[-9.999999999999995e0, 0e0, -4.427188724235752e0, 0e0, 4.427188724235736e0, 0e0],
        &[-2.5714619891007118e1],
        &[1.339053143197593e-2],
        &[0e0, 1.0000000000000023e2, 0e0, -2.0000000000000045e2, 1e0, 6.517539514526274e1, 0e0, -1.3035079029052548e2, 0e0, 2.0814377448471453e2, 0e0, -3.9668754896942903e2, 0e0, 4.7014886296866955e1, 1e0, -9.402977259373391e1],
        &[1e0, -8.412400187881623e-1, -5.406618451391693e-1, 9.615384615384616e-2, -1.9230769230769232e-2, 4.427188724235736e0],
        &[1e1, 1e0, 0e0, 0e0],
        &[-6.720891045559485e-1, -6.860932710755928e-1, -9.895854562622362e-1, -1.0258535666251e0, -3.724784431201782e-1, 4.380141950345684e-1, 7.107858690678139e-1, 6.396437288814432e-1, 8.152979210542519e-1, 1.0858953525922317e0, 7.872878550167137e-1, -5.1730306908464696e-2, -6.47460244809573e-1, -6.765702903848683e-1],
        &[3.780297389874723e-2, 4.83948437249791e-2, 6.855463961310534e-2, 6.7381192261503e-2, 1.3640473288686263e-2, -3.401045254955744e-2, -4.6486637861060325e-2, -6.474777605305107e-2, -7.170975970067095e-2, -2.4708217515559815e-2, 2.891049084659838e-2],
        &[7.201960291951102e-2, -4.433831192260639e-2, 7.041459094264074e-2, 7.597329189598309e-4, 9.562112500458823e-1, 9.944081752504181e-1, -6.101428971759573e-2],
    ],
    [
        &[-5.0450000000000006e2, -5.917500000000009e2, -3.3950000000000074e2, -1.2725000000000011e2, -1.9000000000000007e1],
        &[-5.000000000000012e0, 0e0, -1.9999999999999973e0, 0e0, 1.0000000000000067e0, -2.000000000000006e0, 1.0000000000000067e0, 2.000000000000006e0],
        &[1.7333315403336076e1, -7.141117683618222e1],
        &[2.7833603764535635e-4, 3.308430356863784e-4, 3.308430356863784e-4, 9.285917277278854e-4],
        &[0e0, 0e0, 0e0, 0e0, -5.0000000000000006e2, 1e0, 0e0, 0e0, 0e0, -6.000000000000009e2, 0e0, 1e0, 0e0, 0e0, -3.4500000000000074e2, 0e0, 0e0, 1e0, 0e0, -1.1900000000000011e2, 0e0, 0e0, 0e0, 1e0, -1.9000000000000007e1],
        &[1.5e0, 2.3685235463787246e-1, 9.715456562110176e-1, 1.4423076923076922e-1, -2.8846153846153848e-2, 1.0000000000000067e0],
        &[7.5e1, 2.25e1, 1.5e0, 7.5e0, 1.5e0],
        &[5.164326598756245e-1, 3.0569304070725112e-2, -7.973978500888041e-1, -1.1784008404538038e0, -8.895143260710472e-1, -5.629716468505066e-1, -5.513021196088175e-1, -3.6041486131310274e-1, 3.6897385645435143e-1, 1.0750640795958377e0, 1.0952135648635137e0, 6.948129188544419e-1, 5.346056770825262e-1, 5.238608092332669e-1],
        &[1.2914870474470297e-2, 6.229696096718851e-3, 1.6168430623924923e-2, 2.0991289504440173e-2, 1.5799911933349422e-2, 3.2784668141184345e-2, 8.399418614104951e-3, 2.7001509193134387e-2, -3.4804105807647256e-3, 9.928843203157024e-3, -1.200140943235443e-2, -4.034737176311092e-3, -1.5806036734164766e-2, -1.8236933053831443e-2, -1.62813163447041e-2, -3.173988079679815e-2, -1.0200034139919642e-2, -2.9310770313770784e-2, 1.4898783203072473e-3, -1.2850348490203726e-2, 1.0939254592234935e-2],
        &[1.0955266878342042e-1, -6.704066027266213e-2, 9.85661444191059e-2, -4.299944108214751e-2, 9.900689159708216e-1, 9.980122075498832e-1, -2.7651447702467073e-2],
    ],
    [
        &[-9.000000000000012e0, -1.5500000000000004e1, -6e0],
        &[-4.000000000000002e0, 0e0, 6.999999999999998e-1, 0e0],
        &[-1.1544695751729453e1],
        &[1.0504201680672266e-2],
        &[0e0, 0e0, -8.400000000000013e0, 1e0, 0e0, -1.6900000000000002e1, 0e0, 1e0, -7.7e0],
        &[-2e0, 5.504587155963301e-1, -8.34862385321101e-1, -4.6153846153846156e-1, 3.076923076923077e-1, 6.999999999999998e-1],
        &[5.6e0, -6.6e0, -2e0],
        &[-3.086148391419001e-1, -6.048478073676222e-2, 4.594750412591975e-2, 5.482851924710235e-1, 1.1831622815752951e0, 1.206900173707049e0, 6.129382189320212e-1, 1.353527325757124e-1, 3.4119678450409696e-2, -2.2869479603289206e-1, -8.851742370618223e-1, -1.2981039525961675e0, -9.593295826501531e-1, -3.2993875749912743e-1],
        &[5.2718135863452836e-2, 4.700472280530425e-2, 3.6665317482923974e-2, 8.511635823968973e-3, -3.2537138255617944e-2, -5.2348869272314594e-2, -4.835893862296167e-2, -3.9194289260782035e-2, -1.5056259812011452e-2, 2.6116505738184196e-2, 5.119981421734325e-2],
        &[-1.2190514101438019e-1, 2.6589486469414225e-1, -6.850455942855342e-2, 1.7538704829744478e-1, 9.930195009678445e-1, 9.994065903412759e-1, -9.686784403054175e-3],
    ],
];

fn cx(re: f64, im: f64) -> Complex64 {
    Complex64::new(re, im)
}

fn poly(roots: &[Complex64], lead: f64) -> Vec<f64> {
    let mut c = vec![cx(lead, 0.0)];
    for &r in roots {
        let mut n = vec![cx(0.0, 0.0); c.len() + 1];
        for (i, &v) in c.iter().enumerate() {
            n[i + 1] += v;
            n[i] -= r * v;
        }
        c = n;
    }
    c.iter().map(|v| v.re).collect()
}

/// Controllable canonical form of `lead Π (s - z) / Π (s - p)`.
fn companion(poles: &[Complex64], zeros: &[Complex64], lead: f64) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = poles.len();
    let den = poly(poles, 1.0);
    let num = poly(zeros, lead);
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

type Plant = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, Vec<Complex64>, f64);

/// A cart-pole-like plant (r = 2, zeros ±sqrt(21.56)), a companion plant with zeros 1 ± 2j and -2 (r = 2),
/// and one with zeros 0.7 and -4 (r = 1).
fn plants() -> Vec<Plant> {
    let r = |v: f64| cx(v, 0.0);
    vec![
        (
            DMatrix::from_row_slice(
                4,
                4,
                &[0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -0.98, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 21.56, 0.0],
            ),
            DMatrix::from_row_slice(4, 1, &[0.0, 1.0, 0.0, -2.0]),
            DMatrix::from_row_slice(1, 4, &[1.0, 0.0, 0.0, 0.0]),
            vec![r(-10.0)],
            10.0,
        ),
        {
            let (a, b, c) =
                companion(&[r(-1.0), r(0.5), r(2.0), r(-3.0), r(1.5)], &[cx(1.0, 2.0), cx(1.0, -2.0), r(-2.0)], 1.5);
            (a, b, c, vec![r(-5.0)], 10.0)
        },
        {
            let (a, b, c) = companion(&[cx(-1.0, 1.0), cx(-1.0, -1.0), r(0.3)], &[r(0.7), r(-4.0)], -2.0);
            (a, b, c, vec![], 3.0)
        },
    ]
}

/// The quantities recorded before the square generalisation, in the order of the constants.
fn quantities(d: &LinearDesign) -> Vec<Vec<f64>> {
    let ap = d.inverse_all_pass(cx(0.0, 1.3)).unwrap();
    let lm = d.learning_map(2.0);
    let samples = 300;
    let h = 0.01;
    let e_y: Vec<f64> = (0..samples)
        .map(|k| {
            let t = k as f64 * h;
            (2.0 * PI * t / 3.0).sin() + 0.3 * (6.0 * PI * t / 3.0).cos()
        })
        .collect();
    let mut inv = d.inversion();
    let mut eps = vec![0.0; samples * inv.components()];
    let mut psi = vec![0.0; samples];
    inv.invert(&e_y, h, &mut eps, &mut psi).unwrap();
    let map = d.sampled_map(h).unwrap();
    let h3 = map.at_harmonic(samples, 3).unwrap();
    let g5 = map.plant_at_harmonic(samples, 5).unwrap();
    let dr = inv.discrete_response(cx(0.3, 0.9), h).unwrap()[(0, 0)];
    vec![
        d.gain().as_slice().to_vec(),
        d.zeros().iter().flat_map(|z| [z.re, z.im]).collect(),
        d.x().as_slice().to_vec(),
        d.y().as_slice().to_vec(),
        d.closed_loop().as_slice().to_vec(),
        vec![d.b0(), ap.re, ap.im, lm.re, lm.im, d.slowest_pole_rate()],
        d.c_y().as_slice().to_vec(),
        psi.iter().step_by(23).copied().collect(),
        eps.iter().step_by(29).copied().collect(),
        vec![h3.re, h3.im, g5.re, g5.im, map.spectral_radius(), dr.re, dr.im],
    ]
}

fn assert_close(got: &[f64], want: &[f64], scale: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= 1e-12 * w.abs().max(scale), "{what}[{i}]: {g:e} vs {w:e}");
    }
}

#[test]
fn m_equal_one_through_the_square_path_reproduces_the_single_input_numbers() {
    for (i, (a, b, c, poles, rho)) in plants().into_iter().enumerate() {
        let single = LinearDesign::new(&a, &b, &c, &DesignSpec { output_poles: poles.clone(), rho }).unwrap();
        let square = LinearDesign::square(&a, &b, &c, &SquareDesignSpec { output_poles: vec![poles], rho }).unwrap();
        assert_eq!(single, square, "plant {i}: new and square differ");
        assert_eq!(square.outputs(), 1);
        assert_eq!(square.decoupling()[(0, 0)].to_bits(), square.b0().to_bits());
        assert_eq!(square.gains().shape(), (1, a.nrows()));
        let names = ["K", "zeros", "X", "Y", "A_cl", "maps", "C_y", "psi", "eps", "sampled"];
        for (k, (got, want)) in quantities(&square).iter().zip(REFERENCE[i]).enumerate() {
            // Entries near zero are compared against the size of their vector (cancellation in A_cl, K).
            let scale = want.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            assert_close(got, want, scale, &format!("plant {i} {}", names[k]));
        }
    }
}
