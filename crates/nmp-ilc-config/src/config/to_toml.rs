//! A setup as a complete, commented TOML file (`nmp-ilc config`, and the config.toml of every run).

use nmp_ilc::{CartPoleParameters, KeyValue, PlantSpec};

use super::setup::{PlantSetup, Setup};
use crate::keys::commented_line;

/// The experiment as a complete, commented TOML file (`nmp-ilc config`, and `config.toml` of a run).
pub fn to_toml(setup: &Setup, title: &str) -> String {
    let (plant_model, c0_line) = match &setup.plant {
        PlantSetup::CartPole { plant, model } => {
            (cart_pole_toml(plant, model), commented_line("controller", "c0", &format!("{:?}", setup.controller.c0)))
        }
        PlantSetup::Equations(eq) => (
            crate::equations::to_toml(eq),
            match &eq.output_poles {
                Some(p) if p.len() == 1 => {
                    commented_line("controller", "output_poles", &crate::equations::poles_toml(&p[0]))
                }
                Some(p) => commented_line(
                    "controller",
                    "output_poles",
                    &crate::equations::pole_lists_toml(p, &eq.plant.resolved_output_names()),
                ),
                None => commented_line("controller", "c0", &format!("{:?}", setup.controller.c0)),
            },
        ),
    };
    let plant_model = match &setup.external {
        None => plant_model,
        Some(spec) => external_toml(spec, setup.equations().is_some(), &plant_model),
    };
    let robustness = match (&setup.robustness.parameters, setup.robustness.spread) {
        (None, None) => String::new(),
        (params, spread) => {
            let mut t =
                "\n[robustness]                     # uncertain parameters of robustness and compare --corners\n"
                    .to_string();
            if let Some(p) = params {
                t.push_str(&format!(
                    "parameters = [{}]\n",
                    p.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ")
                ));
            }
            if let Some(s) = spread {
                t.push_str(&format!("spread = {s:?}\n"));
            }
            t
        }
    };
    format!(
        r#"# nmp-ilc configuration: {title}
# Every key is optional (the preset's value when missing); unknown keys are an error.
# Run it with: nmp-ilc run --config FILE.toml

{plant_model}
[controller]
{c0_line}
{rho}
{kl_line}
{nk}
{law}
{init}
{law_keys}
[reference]
{shape}
{t}
{a}
{tau}
{reference_outputs}
[simulation]
{h}
{ss}
{it}
{ma}
{growth}
{stop}{robustness}{rig}"#,
        growth = commented_line(
            "simulation",
            "growth_factor",
            &format!("{:?}", setup.simulation.divergence_factor.unwrap_or(super::DEFAULT_GROWTH_FACTOR))
        ),
        rig = crate::rig::to_toml(&setup.rig, &setup.state_names()),
        stop = match setup.simulation.stop_below_m {
            Some(t) => format!("{}\n", commented_line("simulation", "stop_below_m", &format!("{t:?}"))),
            // Unset (no tolerance): a placeholder value, commented out.
            None => format!("# {}\n", commented_line("simulation", "stop_below_m", "1e-4")),
        },
        rho = commented_line("controller", "rho", &format!("{:?}", setup.controller.rho)),
        kl_line = if setup.keys.contains_key("learning_rate") {
            format!(
                "# learning_gain = {:?}          # (learning_rate below is given instead)",
                setup.controller.learning_gain
            )
        } else {
            commented_line("controller", "learning_gain", &format!("{:?}", setup.controller.learning_gain))
        },
        reference_outputs = reference_outputs_toml(setup),
        nk = commented_line("controller", "wait_periods", &setup.controller.wait_periods.to_string()),
        law = commented_line("controller", "law", &format!("{:?}", setup.law)),
        init = match setup.file(super::INITIAL_FEEDFORWARD_KEY) {
            // The file by its absolute path: the written config repeats the run from any folder.
            Some(file) => commented_line(
                "controller",
                "initial_feedforward",
                &format!("{{ file = {} }}", toml_string(&file.path.display().to_string())),
            ),
            None => commented_line("controller", "initial_feedforward", &format!("{:?}", setup.initial.name())),
        },
        law_keys = law_keys_toml(setup),
        shape = commented_line("reference", "shape", &format!("{:?}", setup.reference.shape.name())),
        t = commented_line("reference", "period_s", &format!("{:?}", setup.reference.period_s)),
        a = commented_line("reference", "peak_to_peak", &format!("{:?}", setup.reference.peak_to_peak_m)),
        tau = commented_line("reference", "transition_s", &format!("{:?}", setup.reference.transition_s)),
        h = commented_line("simulation", "step_s", &format!("{:?}", setup.simulation.step_s)),
        ss = commented_line("simulation", "substeps", &setup.simulation.substeps.to_string()),
        it = commented_line("simulation", "iterations", &setup.simulation.iterations.to_string()),
        ma = commented_line("simulation", "max_excursion", &format!("{:?}", setup.simulation.max_angle_rad)),
    )
}

/// `[plant]` of an external plant and the nominal model, as TOML: `[plant] model = "external"` and the
/// cart-pole's `[model]`; an equations model cannot be written in `[model]` alone, so its sections are kept
/// (they simulate the nominal model) and the external plant is a comment.
fn external_toml(spec: &crate::external::ExternalSpec, equations: bool, plant_model: &str) -> String {
    let (key, value) = match &spec.source {
        crate::external::PlantSource::Command(argv) => {
            ("command", format!("[{}]", argv.iter().map(|a| toml_string(a)).collect::<Vec<_>>().join(", ")))
        }
        crate::external::PlantSource::Connect(addr) => ("connect", toml_string(addr)),
    };
    if equations {
        return format!(
            "# The true plant was external: [plant] model = \"external\", {key} = {value}, timeout_s = {:?}, protocol = {}.\n\
             # The sections below are its nominal model (as a simulated plant); run them with --plant-command or\n\
             # --plant-connect to use an external plant again.\n{plant_model}",
            spec.timeout_s, spec.protocol
        );
    }
    let model = plant_model.find("[model]").map_or("", |i| &plant_model[i..]);
    format!(
        "[plant]                          # an external process (the external-plant protocol)\n\
         model = \"external\"\n{key} = {value}\ntimeout_s = {:?}                  # seconds to wait for each answer\n\
         protocol = {}                     # hello 1, or hello 2 (the plant answers with its capabilities)\n\n{model}",
        spec.timeout_s, spec.protocol
    )
}

/// `text` as a TOML string (quoted and escaped).
fn toml_string(text: &str) -> String {
    toml::Value::String(text.to_string()).to_string()
}

/// `[plant]` and `[model]` of the cart-pole, as TOML (the comments from the key table; the initial state's
/// names the cart-pole's states and units).
fn cart_pole_toml(p: &PlantSpec, model: &CartPoleParameters) -> String {
    let z = p.initial_state;
    let line = |table: &str, key: &str, value: f64| commented_line(table, key, &format!("{value:?}"));
    let parameters = |table: &str, s: &CartPoleParameters| {
        [
            line(table, "cart_mass_kg", s.cart_mass_kg),
            line(table, "pendulum_mass_kg", s.pendulum_mass_kg),
            line(table, "gravity_m_s2", s.gravity_m_s2),
            line(table, "pendulum_length_m", s.pendulum_length_m),
        ]
        .join("\n")
    };
    format!(
        r#"[plant]                          # the true plant, eq. (2)
{plant_parameters}
initial_state = [{z0:?}, {z1:?}, {z2:?}, {z3:?}]   # x_c [m], x_c' [m/s], theta [rad], theta' [rad/s]
{da}
{df}
{fc}
{fv}
{fs}
{fm}

[model]                          # nominal parameters used by the controller; a missing key takes the plant's value
{model_parameters}

"#,
        plant_parameters = parameters("plant", &p.parameters),
        z0 = z[0],
        z1 = z[1],
        z2 = z[2],
        z3 = z[3],
        da = line("plant", "disturbance_amplitude_n", p.disturbance_amplitude_n),
        df = line("plant", "disturbance_frequency_hz", p.disturbance_frequency_hz),
        fc = line("plant", "coulomb_friction_n", p.coulomb_friction_n),
        fv = line("plant", "viscous_friction_n_s_per_m", p.viscous_friction_n_s_per_m),
        fs = line("plant", "coulomb_smoothing_m_s", p.coulomb_smoothing_m_s),
        fm = commented_line("plant", "friction_model", &format!("{:?}", p.friction_model.name())),
        model_parameters = parameters("model", model),
    )
}

/// `[reference] delay_s` and the `[reference.outputs.NAME]` tables of an equations setup (empty if none).
fn reference_outputs_toml(setup: &Setup) -> String {
    let Some(eq) = setup.equations() else { return String::new() };
    let mut out = String::new();
    if eq.reference_delay_s.abs() > 0.0 {
        out.push_str(&format!("{}\n", commented_line("reference", "delay_s", &format!("{:?}", eq.reference_delay_s))));
    }
    for (name, o) in &eq.reference_outputs {
        let table = format!("reference.outputs.{name}");
        out.push_str(&format!("\n[{table}]          # what differs for output {name}\n"));
        let mut line = |key: &str, value: String| out.push_str(&format!("{}\n", commented_line(&table, key, &value)));
        if let Some(shape) = o.shape {
            line("shape", format!("{:?}", shape.name()));
        }
        if let Some(a) = o.peak_to_peak {
            line("peak_to_peak", format!("{a:?}"));
        }
        if let Some(t) = o.transition_s {
            line("transition_s", format!("{t:?}"));
        }
        if let Some(d) = o.delay_s {
            line("delay_s", format!("{d:?}"));
        }
    }
    out
}

/// The keys of the configured law with their values, as TOML lines commented from the law's description
/// (a default computed when the law is built is written as a comment).
fn law_keys_toml(setup: &Setup) -> String {
    let mut out = String::new();
    let Ok(spec) = setup.spec() else { return out };
    let description = spec.description();
    for (name, value) in spec.key_values() {
        if !description.keys.iter().any(|k| k.name == name) {
            continue;
        }
        if name == "learning_gain" {
            continue; // written with the controller's keys
        }
        let comment = crate::keys::law_comment(setup.law, name).unwrap_or_default();
        let (prefix, text) = match value {
            Some(KeyValue::Real(x)) => ("", format!("{x:?}")),
            Some(KeyValue::Count(n)) => ("", n.to_string()),
            Some(KeyValue::Choice(c)) => ("", format!("{c:?}")),
            None => ("# ", "...".to_string()),
        };
        let line = format!("{prefix}{name} = {text}");
        out.push_str(&format!("{line}{}# {comment}\n", " ".repeat(32usize.saturating_sub(line.len()).max(1))));
    }
    out
}
