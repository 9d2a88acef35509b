//! A setup as a complete, commented TOML file (`nmp-ilc config`, and the config.toml of every run).

use nmp_ilc::{CartPoleParameters, KeyValue, LawSpec, PlantSpec};

use super::schema::shape_names;
use super::setup::{PlantSetup, Setup};

/// The experiment as a complete, commented TOML file (`nmp-ilc config`, and `config.toml` of a run).
pub fn to_toml(setup: &Setup, title: &str) -> String {
    let (plant_model, c0_line) = match &setup.plant {
        PlantSetup::CartPole { plant, model } => (
            cart_pole_toml(plant, model),
            format!(
                "c0 = {:?}                        # output redefinition y = c0 x_c + x_c' (4) [1/s]; must differ from sqrt(g/l)",
                setup.controller.c0
            ),
        ),
        PlantSetup::Equations(eq) => (
            crate::equations::to_toml(eq),
            match &eq.output_poles {
                Some(p) if p.len() == 1 => format!(
                    "output_poles = {}   # roots of y's polynomial (r - 1 of them)",
                    crate::equations::poles_toml(&p[0])
                ),
                Some(p) => format!(
                    "output_poles = {}   # per output, the roots of y_i's polynomial (r_i - 1 of them)",
                    crate::equations::pole_lists_toml(p, &eq.plant.resolved_output_names())
                ),
                None => {
                    format!("c0 = {:?}                        # r - 1 output poles at -c0 [1/s]", setup.controller.c0)
                }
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
rho = {rho:?}                       # closed-loop pole of the learning map {learning_map} (15), (23) [1/s]
{kl_line}
wait_periods = {nk}                 # n_k: periods waited before the recorded one (Algorithm 1)
law = "{law}"                  # {law_names}
initial_feedforward = "{init}"       # v^0: "zero" | "model-inverse" (v_d of the nominal model, eq. (18))
{law_keys}
[reference]
shape = "{shape}"                # {shape_names}
period_s = {t:?}                  # T [s]
peak_to_peak_m = {a:?}
transition_s = {tau:?}              # rise/fall time [s], at most T/2; not used by "sine"
{reference_outputs}
[simulation]
step_s = {h:?}                  # control (sample) period [s]; T must be a whole number of periods
substeps = {ss}                    # RK4 steps per control period (u held over the period): integration step step_s / substeps
iterations = {it}
max_angle_rad = {ma:?}              # the run stops when |excursion| (|theta| for the cart-pole) exceeds this
{stop}{robustness}{rig}"#,
        rig = crate::rig::to_toml(&setup.rig, &setup.state_names()),
        stop = match setup.simulation.stop_below_m {
            Some(t) =>
                format!("stop_below_m = {t:?}               # stop a case, converged, once ||x_e||_T is below this\n"),
            None => "# stop_below_m = 1e-4             # stop a case, converged, once ||x_e||_T is below this\n".into(),
        },
        rho = setup.controller.rho,
        learning_map = if setup.channels() > 1 { "(sI + rho)^-1 D" } else { "b0/(s + rho)" },
        kl_line = if setup.keys.contains_key("learning_rate") {
            format!(
                "# learning_gain = {:?}          # (learning_rate below is given instead)",
                setup.controller.learning_gain
            )
        } else {
            format!(
                "learning_gain = {:?}             # k_l of v <- v + k_l psi (24); negative",
                setup.controller.learning_gain
            )
        },
        reference_outputs = reference_outputs_toml(setup),
        nk = setup.controller.wait_periods,
        law = setup.law,
        law_names = LawSpec::ALL_NAMES.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(" | "),
        shape_names = shape_names(" | "),
        init = setup.initial.name(),
        law_keys = law_keys_toml(setup),
        shape = setup.reference.shape.name(),
        t = setup.reference.period_s,
        a = setup.reference.peak_to_peak_m,
        tau = setup.reference.transition_s,
        h = setup.simulation.step_s,
        ss = setup.simulation.substeps,
        it = setup.simulation.iterations,
        ma = setup.simulation.max_angle_rad,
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

/// `[plant]` and `[model]` of the cart-pole, as TOML.
fn cart_pole_toml(p: &PlantSpec, model: &CartPoleParameters) -> String {
    let z = p.initial_state;
    format!(
        r#"[plant]                          # the true plant, eq. (2)
cart_mass_kg = {mc:?}
pendulum_mass_kg = {mp:?}
gravity_m_s2 = {g:?}
pendulum_length_m = {l:?}
initial_state = [{z0:?}, {z1:?}, {z2:?}, {z3:?}]   # x_c [m], x_c' [m/s], theta [rad], theta' [rad/s]
disturbance_amplitude_n = {da:?}              # d(t) = A sin(2 pi f t), added to the force on the cart
disturbance_frequency_hz = {df:?}
coulomb_friction_n = {fc:?}                   # F_fr(v) = F_c sgn(v) + b v, opposing the motion
viscous_friction_n_s_per_m = {fv:?}
coulomb_smoothing_m_s = {fs:?}                # 0: exact sgn; > 0: tanh(v / eps), smooth, integrated as it is
friction_model = "{fm}"          # exact sgn as: "switched" (stick/slip, switches located) | "sampled" (sgn at the RK4 stages)

[model]                          # nominal parameters used by the controller; a missing key takes the plant's value
cart_mass_kg = {nmc:?}
pendulum_mass_kg = {nmp:?}
gravity_m_s2 = {ng:?}
pendulum_length_m = {nl:?}

"#,
        mc = p.parameters.cart_mass_kg,
        mp = p.parameters.pendulum_mass_kg,
        g = p.parameters.gravity_m_s2,
        l = p.parameters.pendulum_length_m,
        z0 = z[0],
        z1 = z[1],
        z2 = z[2],
        z3 = z[3],
        da = p.disturbance_amplitude_n,
        df = p.disturbance_frequency_hz,
        fc = p.coulomb_friction_n,
        fv = p.viscous_friction_n_s_per_m,
        fs = p.coulomb_smoothing_m_s,
        fm = p.friction_model.name(),
        nmc = model.cart_mass_kg,
        nmp = model.pendulum_mass_kg,
        ng = model.gravity_m_s2,
        nl = model.pendulum_length_m,
    )
}

/// `[reference] delay_s` and the `[reference.outputs.NAME]` tables of an equations setup (empty if none).
fn reference_outputs_toml(setup: &Setup) -> String {
    let Some(eq) = setup.equations() else { return String::new() };
    let mut out = String::new();
    if eq.reference_delay_s.abs() > 0.0 {
        out.push_str(&format!(
            "delay_s = {:?}                   # every output's reference is r(t - delay_s) [s]\n",
            eq.reference_delay_s
        ));
    }
    for (name, o) in &eq.reference_outputs {
        out.push_str(&format!("\n[reference.outputs.{name}]          # what differs for output {name}\n"));
        if let Some(shape) = o.shape {
            out.push_str(&format!("shape = {:?}\n", shape.name()));
        }
        if let Some(a) = o.peak_to_peak {
            out.push_str(&format!("peak_to_peak = {a:?}\n"));
        }
        if let Some(t) = o.transition_s {
            out.push_str(&format!("transition_s = {t:?}\n"));
        }
        if let Some(d) = o.delay_s {
            out.push_str(&format!(
                "delay_s = {d:?}                   # this output's reference is r(t - delay_s) [s]\n"
            ));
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
        let Some(key) = description.keys.iter().find(|k| k.name == name) else { continue };
        if name == "learning_gain" {
            continue; // written with the controller's keys
        }
        let unit = if key.unit.is_empty() { String::new() } else { format!(" [{}]", key.unit) };
        let comment = format!("{}{unit}; {}; default {}", key.doc, key.range, key.default);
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
