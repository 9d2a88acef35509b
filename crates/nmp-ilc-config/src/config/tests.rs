//! The config's unit tests: presets round-trip, every law key has its field, resolution rules.

use nmp_ilc::{FrictionModel, KeyKind, LawSpec, ReferenceShape};

use super::schema::Given;
use super::*;

#[test]
fn preset_round_trips_through_toml() {
    let e = preset("paper").unwrap();
    let text = to_toml(&e, "paper");
    let back = ConfigFile::parse(&text, "x").unwrap().apply(&e).unwrap();
    assert_eq!(back, e);
    for law in LawSpec::ALL_NAMES {
        let mut other = e.clone();
        other.law = law;
        let text = to_toml(&other, law);
        let back = ConfigFile::parse(&text, "x").unwrap().apply(&e).unwrap();
        assert_eq!(back.spec().unwrap(), other.spec().unwrap(), "{text}");
    }
}

#[test]
fn unknown_keys_and_bad_values_are_named() {
    let err = ConfigFile::parse("[plant]\nno_such_key = 1\n", "f.toml").unwrap_err().to_string();
    assert!(err.contains("no_such_key"), "{err}");
    let err = ConfigFile::parse("[plant]\ncart_mass_kg = \"heavy\"\n", "f.toml").unwrap_err().to_string();
    assert!(err.contains("cart_mass_kg"), "{err}");
    let cfg = ConfigFile::parse("[plant]\ncart_mass_kg = -1.0\n", "f.toml").unwrap();
    let err = validate(&cfg.apply(&preset("paper").unwrap()).unwrap()).unwrap_err().to_string();
    assert!(err.contains("[plant] cart_mass_kg = -1"), "{err}");
    let cfg = ConfigFile::parse("[reference]\nperiod_s = 0.0\n", "f.toml").unwrap();
    let err = validate(&cfg.apply(&preset("paper").unwrap()).unwrap()).unwrap_err().to_string();
    assert!(err.contains("period_s = 0"), "{err}");
}

#[test]
fn numbers_in_messages_are_short_at_any_magnitude() {
    for (v, text) in [(4.123456, "4.12"), (1043.4, "1043"), (-27.5634, "-27.6"), (2.76e-11, "2.76e-11")] {
        assert_eq!(approx(v), text);
    }
    assert_eq!(approx(7.256894e11), "7.26e11");
    assert_eq!(approx(0.5), "0.5");
    assert_eq!(approx(-1e300), "-1e300");
    let warnings_of = |name: &str, body: &str| {
        let s = ConfigFile::parse(body, "f.toml").unwrap().apply(&preset(name).unwrap()).unwrap();
        warnings(&s).join("\n")
    };
    let w = warnings_of("paper", "[controller]\nlearning_gain = -1e300\n");
    assert!(w.contains("learning_gain = -1e300 is outside (-27.6, 0)"), "{w}");
    let w = warnings_of("cart-pole-equations", "[plant]\noutput = \"1e12*x\"\n");
    assert!(w.contains("(-2.76e-11, 0)") && w.contains("b0 = 7.26e11"), "{w}");
    assert!(!w.contains("0.0000"), "{w}");
}

#[test]
fn every_reference_shape_is_listed_in_errors_and_the_printed_config() {
    let err = ConfigFile::parse("[reference]\nshape = \"square\"\n", "f.toml")
        .and_then(|c| c.apply(&preset("paper").unwrap()))
        .unwrap_err();
    let err = err.message();
    let toml = to_toml(&preset("paper").unwrap(), "paper");
    let shape_line = toml.lines().find(|l| l.starts_with("shape = ")).unwrap();
    let comment = shape_line.split_once('#').unwrap().1;
    for shape in ReferenceShape::ALL {
        assert!(err.contains(&format!("\"{}\"", shape.name())), "{err}");
        assert!(comment.contains(&format!("\"{}\"", shape.name())), "{shape_line}");
    }
    assert!(err.contains("\"smooth\""), "{err}");
}

#[test]
fn law_keys_are_checked_and_misplaced_ones_rejected() {
    let base = preset("paper").unwrap();
    let parse = |t: &str| ConfigFile::parse(t, "f").unwrap().apply(&base);
    let err = parse("[controller]\ngamma = 0.5\n").unwrap_err().to_string();
    assert!(err.contains("gamma") && err.contains("paper"), "{err}");
    let err = parse("[controller]\nlaw = \"fastest\"\n").unwrap_err().to_string();
    assert!(err.contains("fastest"), "{err}");
    let s = parse("[controller]\nlaw = \"harmonic-inverse\"\ngamma = 1.5\n").unwrap();
    let err = validate(&s).unwrap_err().to_string();
    assert!(err.contains("gamma = 1.5"), "{err}");
    let err = parse("[controller]\nlaw = \"harmonic-newton\"\nmax_harmonic = -3\n").unwrap_err().to_string();
    assert!(err.contains("max_harmonic = -3"), "{err}");
    let s = parse("[controller]\nlaw = \"harmonic-newton\"\nforgetting = 0.5\n").unwrap();
    assert!(validate(&s).is_ok());
}

#[test]
#[allow(clippy::float_cmp)] // exact values, parsed from the text
fn friction_model_and_substeps_are_parsed_validated_and_round_trip() {
    let base = preset("paper-fig9").unwrap();
    assert_eq!(base.cart_pole().unwrap().plant.friction_model, FrictionModel::Switched);
    assert_eq!(base.simulation.substeps, 1);
    let parse = |t: &str| ConfigFile::parse(t, "f").unwrap().apply(&base);
    let s = parse("[plant]\nfriction_model = \"sampled\"\n[simulation]\nsubsteps = 8\n").unwrap();
    assert_eq!(s.cart_pole().unwrap().plant.friction_model, FrictionModel::Sampled);
    assert_eq!(s.simulation.substeps, 8);
    assert!(validate(&s).is_ok());
    let text = to_toml(&s, "x");
    assert!(text.contains("friction_model = \"sampled\"") && text.contains("substeps = 8"), "{text}");
    assert_eq!(ConfigFile::parse(&text, "x").unwrap().apply(&preset("paper").unwrap()).unwrap(), s);
    let err = parse("[plant]\nfriction_model = \"exact\"\n").unwrap_err().to_string();
    assert!(err.contains("[plant] friction_model = \"exact\"") && err.contains("\"switched\""), "{err}");
    for bad in ["0", "-2", "1001"] {
        let err = parse(&format!("[simulation]\nsubsteps = {bad}\n")).unwrap_err().to_string();
        assert!(err.contains(&format!("[simulation] substeps = {bad}")), "{err}");
    }
    let err = ConfigFile::parse("[simulation]\nsubsteps = 1.5\n", "f").unwrap_err().to_string();
    assert!(err.contains("substeps"), "{err}");
}

#[test]
fn every_described_law_key_has_its_config_field_of_its_kind() {
    // A file giving every key: each must be found by law_key, with the kind its description says.
    let text = "[controller]\ngamma = 0.5\nmax_harmonic = 7\nregularization = 0.1\nforgetting = 0.5\n\
                    max_step_ratio = 2.0\nbacktracking = 0.5\nnominal_map = \"sampled\"\nweight = 0.01\n\
                    order = 2\ncutoff_hz = 1.5\nperturbation_scale = 0.2\nlearning_rate = -5.0\n";
    let file = ConfigFile::parse(text, "f").unwrap();
    for key in LawSpec::all_keys().into_iter().filter(|k| k.name != "learning_gain") {
        let given = file.controller.law_key(key.name).unwrap_or_else(|| panic!("{} has no field", key.name));
        let ok = matches!(
            (key.kind, given),
            (KeyKind::Real, Given::Real(_)) | (KeyKind::Count, Given::Count(_)) | (KeyKind::Choice(_), Given::Text(_))
        );
        assert!(ok, "{}: {given:?}", key.name);
    }
}

#[test]
#[allow(clippy::float_cmp)] // exact values, parsed from the text
fn standard_law_keys_are_parsed_validated_and_round_trip() {
    let base = preset("paper").unwrap();
    let parse = |t: &str| ConfigFile::parse(t, "f").unwrap().apply(&base);
    let s = parse("[controller]\nlaw = \"q-filtered\"\norder = 2\ncutoff_hz = 1.5\n").unwrap();
    let spec = s.spec().unwrap();
    assert!(
        matches!(spec, LawSpec::QFiltered { settings, .. } if settings.order == 2 && settings.cutoff_hz == Some(1.5) && settings.gamma.is_none()),
        "{spec:?}"
    );
    assert!(validate(&s).is_ok());
    let text = to_toml(&s, "x");
    assert!(text.contains("order = 2") && text.contains("cutoff_hz = 1.5") && text.contains("# gamma = ..."), "{text}");
    assert_eq!(ConfigFile::parse(&text, "x").unwrap().apply(&base).unwrap().spec().unwrap(), spec);
    // Ranges from the library, named.
    for (t, key) in [
        ("law = \"norm-optimal\"\nweight = -1.0", "weight = -1"),
        ("law = \"q-filtered\"\norder = 40", "order = 40"),
        ("law = \"model-free\"\nperturbation_scale = 0.0", "perturbation_scale = 0"),
        ("law = \"gradient\"\ngamma = -2.0", "gamma = -2"),
    ] {
        let err = parse(&format!("[controller]\n{t}\n")).and_then(|s| validate(&s)).unwrap_err().to_string();
        assert!(err.contains(key), "{t}: {err}");
    }
    // A key of another law is misplaced; gamma belongs to the configured law only.
    let err = parse("[controller]\nlaw = \"gradient\"\nweight = 0.1\n").unwrap_err().to_string();
    assert!(err.contains("weight") && err.contains("gradient"), "{err}");
    let s = parse("[controller]\nlaw = \"gradient\"\ngamma = 50.0\n").unwrap();
    assert!(
        matches!(s.spec_of("gradient").unwrap(), LawSpec::Gradient { settings, .. } if settings.gamma == Some(50.0))
    );
    assert!(matches!(s.spec_of("model-free").unwrap(), LawSpec::ModelFree { settings } if settings.gamma.is_none()));
    assert!(
        matches!(s.spec_of("harmonic-inverse").unwrap(), LawSpec::HarmonicInverse { settings, .. } if settings.gamma == 1.0)
    );
}

#[test]
#[allow(clippy::float_cmp)] // exact values, parsed from the text
fn missing_model_keys_take_the_plant_value() {
    let cfg = ConfigFile::parse("[plant]\npendulum_length_m = 0.5\n[model]\ncart_mass_kg = 2.0\n", "f").unwrap();
    let e = cfg.apply(&preset("paper").unwrap()).unwrap().cart_pole().unwrap();
    assert_eq!(e.model.pendulum_length_m, 0.5);
    assert_eq!(e.model.cart_mass_kg, 2.0);
}

/// The commented config output takes its comments from the key table: in every preset's output, each line
/// `key = value  # comment` of a table key carries that key's comment (the plant-specific lines, such as the
/// initial state's names and units, add to it or replace it).
#[test]
fn the_config_output_comments_come_from_the_key_table() {
    let mut checked = 0;
    for name in PRESETS {
        let setup = preset(name).unwrap();
        let text = to_toml(&setup, name);
        let mut table = String::new();
        for line in text.lines() {
            let line = line.strip_prefix("# ").unwrap_or(line);
            if let Some(t) = line.strip_prefix('[').and_then(|l| l.split(']').next()) {
                table = t.to_string();
                continue;
            }
            let (Some((key, _)), Some((_, comment))) = (line.split_once(" = "), line.split_once("# ")) else {
                continue;
            };
            let key = key.trim();
            // A law key: as the configured law describes it.
            let from_table = match crate::keys::key(&table, key) {
                Some(k) if k.kind == crate::keys::ValueKind::Law => {
                    crate::keys::law_comment(setup.law, key).unwrap_or_default()
                }
                _ => crate::keys::comment(&table, key),
            };
            // The initial state names the plant's states; learning_gain is a note where learning_rate is given.
            let replaced =
                key == "initial_state" || (key == "learning_gain" && setup.keys.contains_key("learning_rate"));
            if from_table.is_empty() || replaced {
                continue;
            }
            assert!(comment.starts_with(&from_table), "{name}: [{table}] {key}: {comment:?} vs {from_table:?}");
            checked += 1;
        }
    }
    assert!(checked > 20 * PRESETS.len(), "{checked} lines checked");
}

/// `body` over the preset `base`, loaded and validated: the error's text (`ConfigError::message`, with its context).
fn load_error(base: &str, body: &str) -> String {
    let base = preset(base).unwrap();
    load(body, "f.toml", &base).unwrap_err().message()
}

#[test]
fn library_errors_name_the_table_of_their_key() {
    // The library's fields by the key table: transition_s is [reference]'s, step_s [simulation]'s, rho
    // [controller]'s; a field of two tables (cart_mass_kg: [plant], [model]) takes the caller's section.
    assert_eq!(crate::messages::field_key("transition_s"), Some(("reference", "transition_s")));
    assert_eq!(crate::messages::field_key("step_s"), Some(("simulation", "step_s")));
    assert_eq!(crate::messages::field_key("iterations"), Some(("simulation", "iterations")));
    assert_eq!(crate::messages::field_key("rho"), Some(("controller", "rho")));
    assert_eq!(crate::messages::field_key("spread"), Some(("robustness", "spread")));
    assert_eq!(crate::messages::field_key("coulomb_friction level"), Some(("plant.coulomb_friction", "level")));
    assert_eq!(crate::messages::field_key("cart_mass_kg"), None);
    assert_eq!(crate::messages::field_key("b0"), None);
    // A sine has no transition, but an output's s-curve takes the common transition_s: it is [reference]'s.
    let err = load_error(
        "furuta",
        "[reference]\nshape = \"sine\"\ntransition_s = 0.0\n[reference.outputs.theta]\nshape = \"s-curve\"\n",
    );
    assert!(
        err.contains(
            "invalid [reference] transition_s = 0 (the transition of [reference.outputs.theta] shape = \"s-curve\")"
        ),
        "{err}"
    );
    assert!(!err.contains("[controller]"), "{err}");
}

#[test]
fn each_output_transition_is_checked_against_the_step_and_the_period() {
    let err = load_error("furuta", "[simulation]\nstep_s = 0.001\n[reference.outputs.theta]\ntransition_s = 0.0001\n");
    assert!(err.contains("[reference.outputs.theta] transition_s = 0.0001 is shorter than one step"), "{err}");
    assert!(err.contains("[simulation] step_s = 0.001"), "{err}");
    let err = load_error("furuta", "[reference.outputs.theta]\ntransition_s = 1.5\n");
    assert!(err.contains("[reference.outputs.theta] transition_s = 1.5 must be at most half of [reference] period_s"));
    // The same as the common value, which is checked likewise.
    let err = load_error("furuta", "[simulation]\nstep_s = 0.001\n[reference]\ntransition_s = 0.0001\n");
    assert!(err.contains("[reference] transition_s = 0.0001 is shorter than one step"), "{err}");
    // Fewer than 10 steps: a warning for the output's value, as for the common one.
    let base = preset("furuta").unwrap();
    let s =
        load("[simulation]\nstep_s = 0.001\n[reference.outputs.theta]\ntransition_s = 0.005\n", "f", &base).unwrap();
    let w = warnings(&s).join("\n");
    assert!(w.contains("[reference.outputs.theta] transition_s = 0.005 s spans fewer than 10 steps of 0.001 s"), "{w}");
    let s = load("[simulation]\nstep_s = 0.001\n[reference]\ntransition_s = 0.005\n", "f", &base).unwrap();
    let w = warnings(&s).join("\n");
    assert!(w.contains("[reference] transition_s = 0.005 s spans fewer than 10 steps"), "{w}");
    for name in PRESETS {
        let w = warnings(&preset(name).unwrap());
        assert!(w.iter().all(|w| !w.contains("transition_s")), "{name}: {w:?}");
    }
}

#[test]
fn robustness_is_checked_at_load() {
    let err = load_error("furuta", "[robustness]\nspread = 5.0\n");
    assert!(err.contains("invalid [robustness] spread = 5: must be in (0, 1)"), "{err}");
    let err = load_error("paper", "[robustness]\nspread = 0.0\n");
    assert!(err.contains("invalid [robustness] spread = 0"), "{err}");
    let err = load_error("furuta", "[robustness]\nparameters = [\"nope\"]\n");
    assert!(err.contains("invalid [robustness] parameters = [\"nope\"]: \"nope\" is not a parameter"), "{err}");
    assert!(err.contains("m_r") && err.contains("L_p"), "the plant's parameters are listed: {err}");
    let err = load_error("paper", "[robustness]\nparameters = [\"l\", \"m_c\", \"l\"]\n");
    assert!(err.contains("invalid [robustness] parameters = [\"l\", \"m_c\", \"l\"]: \"l\" is named twice"), "{err}");
    // What a campaign can use still loads: no names (the nominal case alone), g, the cart-pole's A.
    for body in ["[robustness]\nparameters = []\n", "[robustness]\nparameters = [\"A\", \"l\"]\nspread = 0.99\n"] {
        load(body, "f", &preset("paper").unwrap()).unwrap();
    }
    load("[robustness]\nparameters = [\"g\"]\n", "f", &preset("furuta").unwrap()).unwrap();
    // A preset's names do not follow a plant the file replaces: the new plant's defaults.
    let new_plant = "[plant]\nmodel = \"equations\"\nstates = [\"x\", \"v\"]\nderivatives = [\"v\", \"k*x + u\"]\n\
                     parameters = { k = 1.0 }\noutput = \"x - v\"\ninitial_state = [0.0, 0.0]\n";
    let s = load(new_plant, "f", &preset("furuta").unwrap()).unwrap();
    assert_eq!(s.robustness.parameters, None);
    assert_eq!(s.robust_parameters(), ["k"]);
    // ... and every config a run writes loads again.
    for name in PRESETS {
        let s = preset(name).unwrap();
        validate(&s).unwrap_or_else(|e| panic!("{name}: {}", e.message()));
        load(&to_toml(&s, name), "config.toml", &preset("paper").unwrap())
            .unwrap_or_else(|e| panic!("{name}: {}", e.message()));
    }
}

#[test]
fn a_model_key_of_another_plant_is_named() {
    let err = load_error("paper", "[model]\nstates = [\"a\"]\n");
    assert!(err.contains("[model] states is a key of model = \"equations\" (this plant is the cart-pole"), "{err}");
    assert!(err.contains("cart_mass_kg, pendulum_mass_kg, gravity_m_s2, pendulum_length_m"), "{err}");
    let err = load_error("paper", "[model]\nparameters = { k = 1.0 }\ninputs = [\"u\"]\n");
    assert!(err.contains("[model] parameters, inputs are keys of model = \"equations\""), "{err}");
}

#[test]
fn a_number_or_list_of_the_wrong_type_says_what_it_takes() {
    for (value, what) in [("\"x\"", "string \"x\""), ("true", "boolean"), ("{ a = 1 }", "map")] {
        let err = ConfigFile::parse(&format!("[plant]\nequilibrium_input = {value}\n"), "f.toml").unwrap_err();
        let err = err.to_string();
        assert!(err.contains("[plant] equilibrium_input"), "{err}");
        assert!(err.contains(what) && err.contains("a number, or a list of numbers, one per input"), "{err}");
        assert!(!err.contains("untagged"), "{err}");
    }
    let err = ConfigFile::parse("[plant]\nequilibrium_input = [1.0, \"x\"]\n", "f.toml").unwrap_err().to_string();
    assert!(err.contains("[plant] equilibrium_input") && err.contains("string \"x\""), "{err}");
    assert!(err.contains("a number, or a list of numbers, one per input (a number in the list)"), "{err}");
    for (value, parsed) in [("2", NumberOrList::One(2.0)), ("-0.5", NumberOrList::One(-0.5))] {
        let file = ConfigFile::parse(&format!("[plant]\nequilibrium_input = {value}\n"), "f").unwrap();
        assert_eq!(file.plant.equilibrium_input, Some(parsed));
    }
    let file = ConfigFile::parse("[plant]\nequilibrium_input = [1, 0.5]\n", "f").unwrap();
    assert_eq!(file.plant.equilibrium_input, Some(NumberOrList::Many(vec![1.0, 0.5])));
}
