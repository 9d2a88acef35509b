//! An [`EquationsSetup`] printed back as TOML: its `[plant]` and `[model]` sections and the output poles of
//! `[controller]`.

use nmp_ilc::EquationsForm;
use num_complex::Complex64;

use super::parse::EquationsSetup;
use crate::keys::commented_line;

fn toml_strings(v: &[String]) -> String {
    format!("[{}]", v.iter().map(|s| format!("{s:?}")).collect::<Vec<_>>().join(", "))
}

fn toml_numbers(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "))
}

fn toml_parameters(p: &[(String, f64)]) -> String {
    format!("{{ {} }}", p.iter().map(|(k, v)| format!("{k} = {v:?}")).collect::<Vec<_>>().join(", "))
}

/// The equations of `form` as the lines of `table` (`plant` or `model`), commented from the key table.
fn toml_form(form: &EquationsForm, table: &str) -> String {
    match form {
        EquationsForm::MassMatrix { coordinates, velocities, mass_matrix, forces } => format!(
            "{}\n{}\n{}\n{}\n",
            commented_line(table, "coordinates", &toml_strings(coordinates)),
            commented_line(table, "velocities", &toml_strings(velocities)),
            commented_line(
                table,
                "mass_matrix",
                &format!("[{}]", mass_matrix.iter().map(|r| toml_strings(r)).collect::<Vec<_>>().join(", "))
            ),
            commented_line(table, "forces", &toml_strings(forces)),
        ),
        EquationsForm::FirstOrder { states, derivatives } => format!(
            "{}\n{}\n",
            commented_line(table, "states", &toml_strings(states)),
            commented_line(table, "derivatives", &toml_strings(derivatives))
        ),
    }
}

/// `[plant]` and `[model]` of an equations setup, as TOML.
pub fn to_toml(eq: &EquationsSetup) -> String {
    let p = &eq.plant;
    let mut out = String::from(
        "[plant]                          # the true plant, in the equations format\nmodel = \"equations\"\n",
    );
    out.push_str(&toml_form(&p.form, "plant"));
    out.push_str(&format!("parameters = {}\n", toml_parameters(&p.parameters)));
    if let Some(d) = &p.disturbance {
        out.push_str(&format!("{}\n", commented_line("plant", "disturbance", &toml_strings(d))));
    }
    let multi = p.inputs.len() > 1 || p.outputs.len() > 1;
    if multi || p.inputs != ["u"] {
        out.push_str(&format!("inputs = {}\n", toml_strings(&p.inputs)));
    }
    if let [one] = p.outputs.as_slice()
        && !multi
    {
        out.push_str(&format!("{}\n", commented_line("plant", "output", &format!("{one:?}"))));
    } else {
        out.push_str(&format!("{}\n", commented_line("plant", "outputs", &toml_strings(&p.outputs))));
    }
    if !p.output_names.is_empty() {
        out.push_str(&format!("output_names = {}\n", toml_strings(&p.output_names)));
    }
    if !eq.output_units.is_empty() {
        out.push_str(&format!("output_units = {}\n", toml_strings(&eq.output_units)));
    } else if !eq.output_unit.is_empty() {
        out.push_str(&format!("output_unit = {:?}\n", eq.output_unit));
    }
    if !eq.input_units.is_empty() {
        out.push_str(&format!("input_units = {}\n", toml_strings(&eq.input_units)));
    } else if !eq.input_unit.is_empty() {
        out.push_str(&format!("input_unit = {:?}\n", eq.input_unit));
    }
    out.push_str(&format!("{}\n", commented_line("plant", "excursion", &toml_strings(&p.excursion))));
    out.push_str(&format!("initial_state = {}   # {}\n", toml_numbers(&eq.initial_state), p.state_names().join(", ")));
    if let Some(z) = &eq.equilibrium_state {
        out.push_str(&format!("equilibrium_state = {}\n", toml_numbers(z)));
    }
    match eq.equilibrium_input.as_slice() {
        [one] if !multi => out.push_str(&format!("equilibrium_input = {one:?}\n")),
        many => out.push_str(&format!("equilibrium_input = {}\n", toml_numbers(many))),
    }
    if let Some((coordinate, level)) = &eq.coulomb_friction {
        out.push_str(&format!(
            "coulomb_friction = {{ coordinate = {coordinate:?}, level = {level:?} }}   # level sgn(q') on the coordinate, \
             exact\nfriction_model = \"{}\"          # \"switched\" (stick/slip located) | \"sampled\" (sgn at the RK4 stages)\n",
            eq.friction_model.name()
        ));
    }
    out.push_str("\n[model]                          # the controller's nominal model (no disturbance, no t)\n");
    if eq.model_has_own_equations {
        out.push_str(&toml_form(&eq.model.form, "model"));
        match eq.model.outputs.as_slice() {
            [one] if !multi => out.push_str(&format!("output = {one:?}\n")),
            many => out.push_str(&format!("outputs = {}\n", toml_strings(many))),
        }
    }
    let overrides: Vec<(String, f64)> = eq
        .model
        .parameters
        .iter()
        .filter(|(k, v)| eq.model_has_own_equations || p.parameter(k).is_none_or(|pv| pv.to_bits() != v.to_bits()))
        .cloned()
        .collect();
    out.push_str(&format!("{}\n", commented_line("model", "parameters", &toml_parameters(&overrides))));
    out
}

/// The output poles as TOML (`[controller] output_poles`).
pub fn poles_toml(poles: &[Complex64]) -> String {
    let items: Vec<String> = poles
        .iter()
        .map(|p| if p.im == 0.0 { format!("{:?}", p.re) } else { format!("[{:?}, {:?}]", p.re, p.im) })
        .collect();
    format!("[{}]", items.join(", "))
}

/// Per-output pole lists as a TOML table by output name (`[controller] output_poles` for several outputs).
pub fn pole_lists_toml(lists: &[Vec<Complex64>], names: &[String]) -> String {
    let items: Vec<String> = names.iter().zip(lists).map(|(n, p)| format!("{n} = {}", poles_toml(p))).collect();
    format!("{{ {} }}", items.join(", "))
}
