//! The equations format of `[plant] model = "equations"`: parsing the plant and model sections into
//! [`EquationsSetup`] (`parse`), compiling it into the plant, model and experiment (`build`), printing it back
//! as TOML (`to_toml`), and the presets written in it (`presets`: embedded TOML files under
//! `crates/nmp-ilc-config/presets/`). This module re-exports their public items.

mod build;
mod parse;
mod presets;
mod to_toml;

pub use build::{experiment, square_controller, warnings};
pub use parse::{EquationsSetup, MAX_PARAMETER, apply, parse_output_pole_lists, parse_output_poles};
pub use presets::preset_text;
pub use to_toml::{pole_lists_toml, poles_toml, to_toml};

#[cfg(test)]
mod tests {
    use nalgebra::DMatrix;
    use num_complex::Complex64;

    fn apply(text: &str) -> crate::error::Result<crate::config::Setup> {
        let base = crate::config::Setup::paper_law(nmp_ilc::CartPoleExperiment::paper());
        crate::config::ConfigFile::parse(text, "test")?.apply(&base)
    }

    /// The multi-input presets parse, design, and their TOML parses back to the same setup (no run).
    #[test]
    fn the_multi_input_presets_round_trip_and_design() {
        for (name, m) in [("pvtol", 2), ("quadruple-tank", 2)] {
            let setup = crate::config::preset(name).unwrap();
            let eq = setup.equations().unwrap();
            assert_eq!((eq.plant.inputs.len(), eq.equilibrium_input.len()), (m, m), "{name}");
            let c = super::square_controller(eq, &setup.controller).unwrap();
            assert_eq!(c.outputs(), m);
            let text = crate::config::to_toml(&setup, name);
            let again = apply(&text).unwrap_or_else(|e| panic!("{name}: {}\n{text}", e.message()));
            assert_eq!(again.plant, setup.plant, "{name}");
            let g = super::experiment(eq, &setup.controller, &setup.reference, &setup.simulation).unwrap();
            assert_eq!((g.channels(), g.references().unwrap().len()), (m, m), "{name}");
        }
        let pvtol = crate::config::preset("pvtol").unwrap();
        let eq = pvtol.equations().unwrap();
        assert_eq!(eq.output_poles, Some(vec![vec![Complex64::new(-2.0, 0.0)]; 2]));
    }

    #[test]
    fn multi_input_keys_are_checked_by_name() {
        let base = crate::equations::preset_text("pvtol").unwrap();
        let with = |from: &str, to: &str| {
            assert!(base.contains(from), "{from}");
            apply(&base.replace(from, to)).map(|_| ()).unwrap_err().to_string()
        };
        let poles = "output_poles = { x = [-2.0], y = [-2.0] }";
        let e = with(poles, "output_poles = { x = [-2.0], z = [-2.0] }");
        assert!(e.contains("output_poles.z"), "{e}");
        let e = with(poles, "output_poles = { x = [-2.0] }");
        assert!(e.contains("output_poles.y") && e.contains("missing"), "{e}");
        let e = with(poles, "output_poles = [-2.0]");
        assert!(e.contains("table"), "{e}");
        let e = with("equilibrium_input = [1.0, 0.0]", "equilibrium_input = 1.0");
        assert!(e.contains("equilibrium_input") && e.contains("2 values"), "{e}");
        let e = with("equilibrium_input = [1.0, 0.0]", "equilibrium_input = [1.0]");
        assert!(e.contains("equilibrium_input"), "{e}");
        let e = with("outputs = [\"x\", \"y\"]", "outputs = [\"x\"]");
        assert!(e.contains("outputs") && e.contains("as many"), "{e}");
        let e = with("outputs = [\"x\", \"y\"]", "outputs = [\"x\", \"y\"]\noutput = \"x\"");
        assert!(e.contains("output and [plant] outputs"), "{e}");
        let e = with("excursion = [\"theta\"]", "excursion = [\"theta\"]\ninput_unit = \"N\"");
        assert!(e.contains("input_units"), "{e}");
        let e = with("excursion = [\"theta\"]", "excursion = [\"theta\"]\ninput_units = [\"N\"]");
        assert!(e.contains("input_units"), "{e}");
        let e = with("excursion = [\"theta\"]", "excursion = [\"theta\"]\noutput_count = 2");
        assert!(e.contains("output_count"), "{e}");
        // One input: a bare number and the single-input keys as today.
        let one = crate::equations::preset_text("cart-pole-equations").unwrap();
        let s = apply(&format!("{one}equilibrium_input = 0.0\n")).unwrap();
        assert_eq!(s.equations().unwrap().equilibrium_input, vec![0.0]);
    }

    /// furuta-rig.toml repeats furuta.toml's text (after their header comments), then adds the step and the rig.
    #[test]
    fn the_furuta_rig_preset_is_the_furuta_preset_with_its_rig() {
        let body = |name: &str| {
            let text = crate::equations::preset_text(name).unwrap();
            text.lines().skip_while(|l| l.starts_with('#')).collect::<Vec<_>>().join("\n")
        };
        let (furuta, rig) = (body("furuta"), body("furuta-rig"));
        assert!(rig.starts_with(&furuta) && rig.len() > furuta.len(), "furuta-rig.toml must repeat furuta.toml");
    }

    /// On the linearized loop of every preset, v -> psi is b0 / (s + rho): the plant's closed loop
    /// C_y (sI - A_cl)^-1 B times the inversion's 1 + X (sI - Qu)^-1 P, and the factor A(s) is all-pass.
    #[test]
    fn every_preset_has_the_learning_map_b0_over_s_plus_rho() {
        for name in ["cart-pole-equations", "furuta", "double-cart-pole"] {
            let setup = crate::config::preset(name).unwrap();
            let g = setup.one_experiment().unwrap();
            let c = g.controller().unwrap();
            let d = c.design();
            let (a, b) = (d.closed_loop(), &c.linearization().b);
            let n = a.nrows();
            for w in [0.0, 0.3, 1.0, 3.0, 10.0, 42.0, 300.0] {
                let s = Complex64::new(0.0, w);
                let lhs = DMatrix::<Complex64>::identity(n, n) * s - a.map(|v| Complex64::new(v, 0.0));
                let x = lhs.lu().solve(&b.map(|v| Complex64::new(v, 0.0))).unwrap();
                let plant = (d.c_y().map(|v| Complex64::new(v, 0.0)) * x)[(0, 0)];
                let inverse = d.inverse_all_pass(s).unwrap();
                let want = Complex64::new(d.b0(), 0.0) / (s + d.rho());
                let got = plant * inverse;
                assert!((got - want).norm() <= 1e-9 * want.norm(), "{name} at w = {w}: {got} vs {want}");
                assert!((inverse.norm() - 1.0).abs() < 1e-9, "{name}: |A(jw)| = {} at {w}", 1.0 / inverse.norm());
            }
        }
    }
}
