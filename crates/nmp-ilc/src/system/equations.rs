//! Plants from text: `M(q) q'' = F(q, q', u)` (+ a disturbance in the true plant) or `z' = f(z, u)`, with
//! m named inputs `u` and m tracked outputs `p = h(q)` (or `h(z)`), each
//! entry an expression compiled once into one shared tape ([`Program`]) and evaluated without parsing or
//! allocation per step.

use super::smooth_plant::{SmoothPlant, Workspace};
use crate::error::{EquationsError, RunError};
use crate::error::{Error, Result};
use crate::expr::Program;
use crate::scalar::{Jet, Scalar};

/// Most states an equations plant may have.
pub const MAX_STATES: usize = 64;

/// The structure of a plant's equations.
#[derive(Debug, Clone, PartialEq)]
pub enum EquationsForm {
    /// `M(q) q'' = F(q, q', u)`, state `[q, q']` (u: the inputs by name).
    MassMatrix {
        /// Generalized coordinates q (`coordinates`).
        coordinates: Vec<String>,
        /// Their rates q' (`velocities`).
        velocities: Vec<String>,
        /// M(q), row by row (`mass_matrix`).
        mass_matrix: Vec<Vec<String>>,
        /// F(q, q', u) (`forces`).
        forces: Vec<String>,
    },
    /// `z' = f(z, u)` (`states`, `derivatives`).
    FirstOrder {
        /// State names.
        states: Vec<String>,
        /// Their derivatives.
        derivatives: Vec<String>,
    },
}

/// A plant written in the equations format, unchecked (text and parameter values).
#[derive(Debug, Clone, PartialEq)]
pub struct EquationsSpec {
    /// The equations.
    pub form: EquationsForm,
    /// Named parameters and their values.
    pub parameters: Vec<(String, f64)>,
    /// Added to the forces (or derivatives) in the TRUE plant only; may use `t`.
    pub disturbance: Option<Vec<String>>,
    /// The input names, in order (`["u"]` for one input); distinct, none a state, `t`, `pi` or a parameter.
    pub inputs: Vec<String>,
    /// The tracked outputs, as many as inputs: expressions of the coordinates (or of the states in the
    /// first-order form).
    pub outputs: Vec<String>,
    /// Names of the tracked outputs; empty: resolved by [`EquationsSpec::resolved_output_names`].
    pub output_names: Vec<String>,
    /// Quantities whose magnitude bounds the design region.
    pub excursion: Vec<String>,
}

impl EquationsSpec {
    /// Eq. (2) in the equations format (`M(q) q'' = F`, q = [x, theta]; the state is [x, theta, x', theta'],
    /// not the hand-written path's [x_c, x_c', theta, theta']), with `sigma`'s values, no disturbance, output x,
    /// excursion theta: the general path's oracle (the preset `cart-pole-equations`).
    pub fn cart_pole(sigma: &crate::plant::CartPoleParameters) -> Self {
        let s = |v: &str| v.to_string();
        Self {
            form: EquationsForm::MassMatrix {
                coordinates: vec![s("x"), s("theta")],
                velocities: vec![s("x_dot"), s("theta_dot")],
                mass_matrix: vec![
                    vec![s("m_c + m_p"), s("m_p*l*cos(theta)")],
                    vec![s("m_p*l*cos(theta)"), s("m_p*l^2")],
                ],
                forces: vec![s("u + m_p*l*theta_dot^2*sin(theta)"), s("m_p*g*l*sin(theta)")],
            },
            parameters: vec![
                (s("m_c"), sigma.cart_mass_kg),
                (s("m_p"), sigma.pendulum_mass_kg),
                (s("l"), sigma.pendulum_length_m),
                (s("g"), sigma.gravity_m_s2),
            ],
            disturbance: None,
            inputs: vec![s("u")],
            outputs: vec![s("x")],
            output_names: Vec::new(),
            excursion: vec![s("theta")],
        }
    }

    /// The output names: `output_names` if given, else per output the expression itself where it is a plain
    /// name (e.g. `x`), else `y1`, `y2`, .. by position (`p` for a single output that is not a plain name).
    pub fn resolved_output_names(&self) -> Vec<String> {
        if !self.output_names.is_empty() {
            return self.output_names.clone();
        }
        let m = self.outputs.len();
        self.outputs
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let o = o.trim();
                if is_name(o) {
                    o.to_string()
                } else if m == 1 {
                    "p".to_string()
                } else {
                    format!("y{}", i + 1)
                }
            })
            .collect()
    }

    /// The state names, coordinates then velocities (or the first-order states).
    pub fn state_names(&self) -> Vec<String> {
        match &self.form {
            EquationsForm::MassMatrix { coordinates, velocities, .. } => {
                coordinates.iter().chain(velocities).cloned().collect()
            }
            EquationsForm::FirstOrder { states, .. } => states.clone(),
        }
    }

    /// The value of parameter `name`.
    pub fn parameter(&self, name: &str) -> Option<f64> {
        self.parameters.iter().find(|(n, _)| n == name).map(|p| p.1)
    }

    /// These equations with parameter `name` set to `value`.
    ///
    /// # Errors
    /// [`Error::InvalidEquations`](crate::EquationsError::InvalidEquations) if there is no such parameter.
    pub fn with_parameter(&self, name: &str, value: f64) -> Result<Self> {
        let mut spec = self.clone();
        match spec.parameters.iter_mut().find(|(n, _)| n == name) {
            Some(p) => p.1 = value,
            None => {
                return Err(Error::Equations(EquationsError::InvalidEquations {
                    key: "parameters".into(),
                    message: format!(
                        "no parameter {name:?} (the plant's parameters: {})",
                        spec.parameters.iter().map(|p| p.0.as_str()).collect::<Vec<_>>().join(", ")
                    ),
                }));
            }
        }
        Ok(spec)
    }
}

/// A compiled equations plant.
#[derive(Debug, Clone)]
pub struct EquationsPlant {
    names: Vec<String>,
    inputs: Vec<String>,
    output_names: Vec<String>,
    coordinates: Option<usize>,
    rate_pairs: Vec<(usize, usize)>,
    dynamics: Program,
    has_disturbance: bool,
    output: Program,
    excursion: Option<Program>,
    excursion_name: String,
    /// Per output of `dynamics`: its key as the config writes it (`[plant] forces[1]`) and its text.
    entries: Vec<(String, String)>,
    /// The same for the excursions.
    excursion_entries: Vec<(String, String)>,
    /// Coulomb friction on one coordinate ([`EquationsPlant::with_coulomb_friction`]).
    pub(super) coulomb: Option<CoordinateCoulomb>,
}

/// Coulomb friction on one coordinate of an [`EquationsPlant`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct CoordinateCoulomb {
    /// Index of the coordinate (its velocity is state `nq + coordinate`).
    pub coordinate: usize,
    /// `F_c` (> 0), in the coordinate's force unit.
    pub level: f64,
    /// The switched system (else sgn at the RK4 stages).
    pub switched: bool,
}

/// `plant.forces[1]` as the config writes it: `[plant] forces[1]`.
fn config_key(key: &str) -> String {
    match key.split_once('.') {
        Some((section, rest)) => format!("[{section}] {rest}"),
        None => key.to_string(),
    }
}

/// A plain name: a letter or `_`, then letters, digits or `_`.
fn is_name(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn invalid(key: String, message: impl Into<String>) -> Error {
    Error::Equations(EquationsError::InvalidEquations { key, message: message.into() })
}

impl EquationsPlant {
    /// Compiles `spec`; `section` (`"plant"` or `"model"`) prefixes the keys in messages. The true plant
    /// (`true_plant = true`) includes the disturbance and may use `t`; the model may not use `t` anywhere.
    ///
    /// # Errors
    /// [`Error::Expression`](crate::EquationsError::Expression) for a syntax error or an unknown name (with the key and the column);
    /// [`Error::InvalidEquations`](crate::EquationsError::InvalidEquations) for wrong sizes, a reserved or repeated state name, bad or colliding input
    /// names (`inputs`), as many outputs as inputs not given (`outputs`), repeated output names
    /// (`output_names`), or `t` in the model.
    pub fn new(spec: &EquationsSpec, section: &str, true_plant: bool) -> Result<Self> {
        let names = spec.state_names();
        let n = names.len();
        // The key that lists the states: coordinates (mass-matrix form) or states (first-order form).
        let names_key = match spec.form {
            EquationsForm::MassMatrix { .. } => "coordinates",
            EquationsForm::FirstOrder { .. } => "states",
        };
        if n == 0 || n > MAX_STATES {
            return Err(invalid(format!("{section}.{names_key}"), format!("{n} states: must be 1 ..= {MAX_STATES}")));
        }
        for reserved in spec.inputs.iter().map(String::as_str).chain(["t", "pi"]) {
            if names.iter().any(|s| s == reserved) {
                return Err(invalid(format!("{section}.{names_key}"), format!("{reserved:?} is reserved")));
            }
        }
        let m = spec.inputs.len();
        if m == 0 || m > MAX_STATES {
            return Err(invalid(format!("{section}.inputs"), format!("{m} inputs: must be 1 ..= {MAX_STATES}")));
        }
        for (i, name) in spec.inputs.iter().enumerate() {
            if !is_name(name) || name == "t" || name == "pi" {
                return Err(invalid(
                    format!("{section}.inputs"),
                    format!("{name:?} is not a valid input name (a letter or _, then letters, digits, _; not t or pi)"),
                ));
            }
            if spec.inputs[..i].contains(name) {
                return Err(invalid(format!("{section}.inputs"), format!("{name:?} is given twice")));
            }
            if spec.parameters.iter().any(|(p, _)| p == name) {
                return Err(invalid(format!("{section}.inputs"), format!("{name:?} is also a parameter")));
            }
        }
        if spec.outputs.len() != m {
            return Err(invalid(
                format!("{section}.outputs"),
                format!(
                    "has {} tracked outputs, the plant has {m} inputs ({}): a square plant needs as many of each",
                    spec.outputs.len(),
                    spec.inputs.join(", ")
                ),
            ));
        }
        let output_names = spec.resolved_output_names();
        if output_names.len() != m {
            return Err(invalid(
                format!("{section}.output_names"),
                format!("has {} names for {m} outputs", output_names.len()),
            ));
        }
        for (i, name) in output_names.iter().enumerate() {
            if output_names[..i].contains(name) {
                return Err(invalid(
                    format!("{section}.output_names"),
                    format!("{name:?} names two outputs: the names must be distinct"),
                ));
            }
        }
        let mut variables = names.clone();
        variables.extend(spec.inputs.iter().cloned());
        variables.push("t".into());
        let mut outputs: Vec<(String, String)> = Vec::new();
        let (coordinates, rows) = match &spec.form {
            EquationsForm::MassMatrix { coordinates, velocities, mass_matrix, forces } => {
                let nq = coordinates.len();
                if velocities.len() != nq {
                    return Err(invalid(
                        format!("{section}.velocities"),
                        format!("has {} names, coordinates has {nq}", velocities.len()),
                    ));
                }
                if mass_matrix.len() != nq {
                    return Err(invalid(
                        format!("{section}.mass_matrix"),
                        format!("has {} rows, must have {nq} (one per coordinate)", mass_matrix.len()),
                    ));
                }
                for (i, row) in mass_matrix.iter().enumerate() {
                    if row.len() != nq {
                        return Err(invalid(
                            format!("{section}.mass_matrix[{i}]"),
                            format!("has {} columns, must have {nq}", row.len()),
                        ));
                    }
                    for (j, text) in row.iter().enumerate() {
                        outputs.push((format!("{section}.mass_matrix[{i}][{j}]"), text.clone()));
                    }
                }
                if forces.len() != nq {
                    return Err(invalid(
                        format!("{section}.forces"),
                        format!("has {} entries, must have {nq} (one per coordinate)", forces.len()),
                    ));
                }
                outputs.extend(forces.iter().enumerate().map(|(i, f)| (format!("{section}.forces[{i}]"), f.clone())));
                (Some(nq), nq)
            }
            EquationsForm::FirstOrder { states, derivatives } => {
                if derivatives.len() != states.len() {
                    return Err(invalid(
                        format!("{section}.derivatives"),
                        format!("has {} entries, states has {}", derivatives.len(), states.len()),
                    ));
                }
                outputs.extend(
                    derivatives.iter().enumerate().map(|(i, f)| (format!("{section}.derivatives[{i}]"), f.clone())),
                );
                (None, n)
            }
        };
        let has_disturbance = true_plant && spec.disturbance.is_some();
        if let (true, Some(d)) = (has_disturbance, &spec.disturbance) {
            if d.len() != rows {
                return Err(invalid(
                    format!("{section}.disturbance"),
                    format!("has {} entries, must have {rows} (one per equation)", d.len()),
                ));
            }
            outputs.extend(d.iter().enumerate().map(|(i, f)| (format!("{section}.disturbance[{i}]"), f.clone())));
        }
        // A bad name list is the config's coordinates/states or parameters key.
        let names_key = match spec.form {
            EquationsForm::MassMatrix { .. } => "coordinates",
            EquationsForm::FirstOrder { .. } => "states",
        };
        let keyed = |mut e: crate::expr::ExprError| {
            match e.key.as_str() {
                "variables" => e.key = format!("{section}.{names_key}"),
                "parameters" => e.key = format!("{section}.parameters"),
                _ => {}
            }
            Error::Equations(EquationsError::Expression(e))
        };
        let dynamics = Program::compile(&outputs, &variables, &spec.parameters).map_err(keyed)?;
        if let Some(nq) = coordinates {
            for (i, (key, text)) in outputs.iter().enumerate().take(nq * nq) {
                if let Some(j) = (0..m).find(|&j| dynamics.depends_on(i, n + j)) {
                    return Err(invalid(
                        key.clone(),
                        format!(
                            "{text:?}: the mass_matrix must not depend on the input {} (M(q) q'' = F(q, q', u): put \
                             the input in the forces)",
                            spec.inputs[j]
                        ),
                    ));
                }
            }
        }
        if !true_plant {
            let t = variables.len() - 1;
            if let Some(i) = (0..outputs.len()).find(|&i| dynamics.depends_on(i, t)) {
                return Err(invalid(
                    outputs[i].0.clone(),
                    "uses t: the model (the controller's side) cannot depend on time; put time-varying terms in \
                     [plant] disturbance",
                ));
            }
        }
        // The output: of the coordinates only (mass-matrix form), or of the states.
        let output_variables: Vec<String> = match coordinates {
            Some(nq) => names[..nq].to_vec(),
            None => names.clone(),
        };
        // One output's key is `output` (as the config writes it), several are `outputs[i]`.
        let output_texts: Vec<(String, String)> = if m == 1 {
            vec![(format!("{section}.output"), spec.outputs[0].clone())]
        } else {
            spec.outputs.iter().enumerate().map(|(i, o)| (format!("{section}.outputs[{i}]"), o.clone())).collect()
        };
        let output = Program::compile(&output_texts, &output_variables, &spec.parameters)?;
        let excursion = if spec.excursion.is_empty() {
            None
        } else {
            let ex: Vec<(String, String)> = spec
                .excursion
                .iter()
                .enumerate()
                .map(|(i, e)| (format!("{section}.excursion[{i}]"), e.clone()))
                .collect();
            Some(Program::compile(&ex, &names, &spec.parameters)?)
        };
        let excursion_entries = spec
            .excursion
            .iter()
            .enumerate()
            .map(|(i, e)| (format!("[{section}] excursion[{i}]"), e.clone()))
            .collect();
        let entries = outputs.into_iter().map(|(k, t)| (config_key(&k), t)).collect();
        let excursion_name = match spec.excursion.as_slice() {
            [] => "excursion".to_string(),
            [one] => one.clone(),
            many => format!("max of {}", many.join(", ")),
        };
        let rate_pairs = coordinates.map_or(Vec::new(), |nq| (0..nq).map(|i| (i, nq + i)).collect());
        Ok(Self {
            names,
            inputs: spec.inputs.clone(),
            output_names,
            coordinates,
            rate_pairs,
            dynamics,
            has_disturbance,
            output,
            excursion,
            excursion_name,
            entries,
            coulomb: None,
            excursion_entries,
        })
    }

    /// Checks every entry of the equations (mass matrix, forces or derivatives, disturbance) is finite at
    /// `(t_s, z, u)`, and with `jacobian` also its derivative in every state and input.
    ///
    /// # Errors
    /// [`Error::NonFiniteEquation`](crate::EquationsError::NonFiniteEquation) naming the first entry that is not, and `at` (e.g. `the equilibrium`);
    /// [`Error::InvalidEquations`](crate::EquationsError::InvalidEquations) for `z` or `u` of the wrong length.
    pub fn check_finite(&self, t_s: f64, z: &[f64], u: &[f64], jacobian: bool, at: &str) -> Result<()> {
        let (n, m) = (self.names.len(), self.inputs.len());
        self.check_point(z, u)?;
        let mut vars: Vec<Jet> = z.iter().chain(u).chain([&t_s]).map(|&v| Jet::constant(v)).collect();
        let (mut scratch, mut out) = (Vec::new(), vec![Jet::constant(0.0); self.dynamics.outputs()]);
        self.dynamics.eval(&vars, &mut scratch, &mut out);
        if let Some(i) = out.iter().position(|v| !v.value().is_finite()) {
            return Err(self.non_finite(i, "value".into(), out[i].value(), at));
        }
        for j in (0..n + m).filter(|_| jacobian) {
            vars[j] = Jet::variable(vars[j].value(), 1);
            self.dynamics.eval(&vars, &mut scratch, &mut out);
            vars[j] = Jet::constant(vars[j].value());
            if let Some(i) = out.iter().position(|v| !v.coefficient(1).is_finite()) {
                let name = if j < n { &self.names[j] } else { &self.inputs[j - n] };
                return Err(self.non_finite(i, format!("derivative in {name} (Jacobian)"), out[i].coefficient(1), at));
            }
        }
        Ok(())
    }

    /// Checks every excursion is finite at `z`.
    ///
    /// # Errors
    /// [`Error::NonFiniteEquation`](crate::EquationsError::NonFiniteEquation) naming the first excursion that is not, and `at`.
    pub fn check_excursion(&self, z: &[f64], at: &str) -> Result<()> {
        let Some(ex) = &self.excursion else { return Ok(()) };
        self.check_point(z, &vec![0.0; self.inputs.len()])?;
        let (mut scratch, mut out) = (Vec::new(), vec![0.0; ex.outputs()]);
        ex.eval(z, &mut scratch, &mut out);
        match out.iter().position(|v| !v.is_finite()) {
            Some(i) => {
                let (key, text) = self.excursion_entries[i].clone();
                Err(Error::Equations(EquationsError::NonFiniteEquation {
                    key,
                    text,
                    quantity: "value".into(),
                    value: out[i],
                    at: at.into(),
                }))
            }
            None => Ok(()),
        }
    }

    /// The first entry of the equations that is not affine in the inputs at `(z, u)` (a nonzero Taylor
    /// coefficient of order 2 ..= 4 along an input, or along all inputs at once), as `(key, text)`.
    pub fn non_affine_entry(&self, z: &[f64], u: &[f64]) -> Option<(String, String)> {
        let (n, m) = (self.names.len(), self.inputs.len());
        self.check_point(z, u).ok()?;
        let base: Vec<Jet> = z.iter().chain(u).chain([&0.0]).map(|&v| Jet::constant(v)).collect();
        let (mut scratch, mut out) = (Vec::new(), vec![Jet::constant(0.0); self.dynamics.outputs()]);
        let directions: Vec<Vec<usize>> = (0..m).map(|j| vec![j]).chain((m > 1).then(|| (0..m).collect())).collect();
        for direction in directions {
            let mut vars = base.clone();
            for &j in &direction {
                vars[n + j] = Jet::variable(u[j], 4);
            }
            self.dynamics.eval(&vars, &mut scratch, &mut out);
            for (i, v) in out.iter().enumerate() {
                let size = v.coefficients().iter().fold(0.0f64, |a, c| a.max(c.abs()));
                if (2..=4).any(|k| v.coefficient(k).abs() > 1e-12 * size.max(f64::MIN_POSITIVE)) {
                    return Some(self.entries[i].clone());
                }
            }
        }
        None
    }

    fn check_point(&self, z: &[f64], u: &[f64]) -> Result<()> {
        let (n, m) = (self.names.len(), self.inputs.len());
        if z.len() != n || u.len() != m {
            return Err(invalid(
                "state".into(),
                format!("{} states and {} inputs given, the plant has {n} and {m}", z.len(), u.len()),
            ));
        }
        Ok(())
    }

    fn non_finite(&self, i: usize, quantity: String, value: f64, at: &str) -> Error {
        let (key, text) = self.entries[i].clone();
        Error::Equations(EquationsError::NonFiniteEquation { key, text, quantity, value, at: at.into() })
    }

    /// Evaluates the equations at `(t_s, z, u)` into `ws.values`: the mass matrix (row-major) then the forces
    /// and the disturbance's forces (mass-matrix form), or the derivatives then the disturbance's terms.
    ///
    /// # Errors
    /// [`Error::NonFiniteState`](crate::RunError::NonFiniteState) for a non-finite state; an error naming the first non-finite entry.
    pub(super) fn evaluate<S: Scalar>(&self, t_s: f64, z: &[S], u: &[S], ws: &mut Workspace<S>) -> Result<()> {
        let (n, m) = (self.names.len(), self.inputs.len());
        if !z[..n].iter().all(|v| v.value().is_finite()) {
            return Err(Error::Run(RunError::NonFiniteState { t_s }));
        }
        if ws.variables.len() != n + m + 1 {
            ws.variables.resize(n + m + 1, S::constant(0.0));
        }
        for (v, &x) in ws.variables.iter_mut().zip(&z[..n]) {
            *v = x;
        }
        for (v, &x) in ws.variables[n..n + m].iter_mut().zip(u) {
            *v = x;
        }
        ws.variables[n + m] = S::constant(t_s);
        if ws.values.len() != self.dynamics.outputs() {
            ws.values.resize(self.dynamics.outputs(), S::constant(0.0));
        }
        self.dynamics.eval(&ws.variables, &mut ws.tape, &mut ws.values);
        if let Some(i) = ws.values.iter().position(|v| !v.value().is_finite()) {
            let at = if t_s.is_nan() { "the design point".to_string() } else { format!("t = {t_s:.3} s") };
            return Err(self.non_finite(i, "value".into(), ws.values[i].value(), &at));
        }
        Ok(())
    }

    /// The number of coordinates (mass-matrix form), None for the first-order form.
    pub(super) fn coordinate_count(&self) -> Option<usize> {
        self.coordinates
    }

    /// Whether the equations have a disturbance (added to the forces).
    pub(super) fn has_disturbance(&self) -> bool {
        self.has_disturbance
    }

    /// The state names.
    pub(super) fn names(&self) -> &[String] {
        &self.names
    }

    /// The number of equations (coordinates, or states in the first-order form).
    fn rows(&self) -> usize {
        self.coordinates.unwrap_or(self.names.len())
    }
}

/// Solves `M x = rhs` in place by Gaussian elimination with partial pivoting (pivots chosen by value); the
/// solution replaces `rhs`. `M` is `n x n`, row-major.
pub(super) fn solve_in_place<S: Scalar>(m: &mut [S], rhs: &mut [S], n: usize, t_s: f64) -> Result<()> {
    let scale = m.iter().fold(0.0f64, |a, v| a.max(v.value().abs()));
    if n == 2 {
        // Cramer's rule; the determinant's size against the entries' decides singularity as the pivots would.
        let det = m[0] * m[3] - m[1] * m[2];
        let d = det.value().abs();
        if !(d > 1e-13 * scale * scale && d.is_finite()) {
            return Err(Error::Equations(EquationsError::SingularMassMatrix {
                t_s,
                pivot: d / scale.max(f64::MIN_POSITIVE),
                scale,
            }));
        }
        let (r0, r1) = (rhs[0], rhs[1]);
        rhs[0] = (r0 * m[3] - m[1] * r1) / det;
        rhs[1] = (m[0] * r1 - m[2] * r0) / det;
        return Ok(());
    }
    for col in 0..n {
        let (mut best, mut best_abs) = (col, -1.0);
        for row in col..n {
            let a = m[row * n + col].value().abs();
            if a > best_abs {
                best = row;
                best_abs = a;
            }
        }
        if !(best_abs > 1e-13 * scale && best_abs.is_finite()) {
            return Err(Error::Equations(EquationsError::SingularMassMatrix { t_s, pivot: best_abs.max(0.0), scale }));
        }
        if best != col {
            for j in 0..n {
                m.swap(col * n + j, best * n + j);
            }
            rhs.swap(col, best);
        }
        let pivot = m[col * n + col];
        for row in col + 1..n {
            let factor = m[row * n + col] / pivot;
            for j in col..n {
                let sub = factor * m[col * n + j];
                m[row * n + j] -= sub;
            }
            let sub = factor * rhs[col];
            rhs[row] -= sub;
        }
    }
    for col in (0..n).rev() {
        let mut acc = rhs[col];
        for j in col + 1..n {
            acc -= m[col * n + j] * rhs[j];
        }
        rhs[col] = acc / m[col * n + col];
    }
    Ok(())
}

impl SmoothPlant for EquationsPlant {
    fn state_dim(&self) -> usize {
        self.names.len()
    }

    fn state_names(&self) -> Vec<String> {
        self.names.clone()
    }

    fn input_dim(&self) -> usize {
        self.inputs.len()
    }

    fn output_dim(&self) -> usize {
        self.output_names.len()
    }

    fn input_names(&self) -> Vec<String> {
        self.inputs.clone()
    }

    fn output_names(&self) -> Vec<String> {
        self.output_names.clone()
    }

    fn vector_field<S: Scalar>(&self, t_s: f64, z: &[S], u: &[S], dz: &mut [S], ws: &mut Workspace<S>) -> Result<()> {
        self.evaluate(t_s, z, u, ws)?;
        let n = self.names.len();
        let rows = self.rows();
        match self.coordinates {
            Some(nq) => {
                let (m, rest) = ws.values.split_at_mut(nq * nq);
                if self.has_disturbance {
                    for i in 0..nq {
                        let d = rest[nq + i];
                        rest[i] += d;
                    }
                }
                if let Some(c) = self.coulomb {
                    // sgn at the stages: the smooth vector field (the design's, `friction_model = "sampled"`).
                    rest[c.coordinate] -= S::constant(c.level) * z[nq + c.coordinate].sign();
                }
                solve_in_place(m, &mut rest[..nq], nq, t_s)?;
                dz[..nq].copy_from_slice(&z[nq..n]);
                dz[nq..n].copy_from_slice(&rest[..nq]);
            }
            None => {
                for (i, d) in dz.iter_mut().enumerate().take(rows) {
                    *d = ws.values[i];
                    if self.has_disturbance {
                        *d += ws.values[rows + i];
                    }
                }
            }
        }
        Ok(())
    }

    /// Exact Coulomb friction on a coordinate ([`EquationsPlant::with_coulomb_friction`] with
    /// `FrictionModel::Switched`): the switched system.
    fn switched_step(
        &self,
        t_s: f64,
        z: &mut [f64],
        u: &[f64],
        step_s: f64,
        contact: &mut crate::plant::CoulombState,
        workspace: &mut Workspace<f64>,
    ) -> bool {
        self.coulomb_step(t_s, z, u, step_s, contact, workspace)
    }

    fn tracked_output<S: Scalar>(&self, index: usize, z: &[S], ws: &mut Workspace<S>) -> S {
        let (k, m) = (self.output.variables(), self.output_names.len());
        ws.values.resize(m, S::constant(0.0));
        self.output.eval(&z[..k], &mut ws.tape, &mut ws.values[..m]);
        ws.values.get(index).copied().unwrap_or(S::constant(f64::NAN))
    }

    fn excursion(&self, z: &[f64], ws: &mut Workspace<f64>) -> f64 {
        let Some(ex) = &self.excursion else { return 0.0 };
        ws.values.resize(ex.outputs(), 0.0);
        ex.eval(z, &mut ws.tape, &mut ws.values);
        ws.values.iter().fold(0.0f64, |m, v| if m.is_nan() || v.is_nan() { f64::NAN } else { m.max(v.abs()) })
    }

    fn excursion_name(&self) -> String {
        self.excursion_name.clone()
    }

    fn rate_pairs(&self) -> &[(usize, usize)] {
        &self.rate_pairs
    }

    fn non_finite_entry(&self, t_s: f64, z: &[f64], u: &[f64]) -> Option<Error> {
        self.check_finite(t_s, z, u, true, "the linearization point").err()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::CartPoleParameters;
    use approx::assert_relative_eq;

    pub(crate) fn cart_pole_spec() -> EquationsSpec {
        let disturbance = Some(vec!["0.5*sin(2*pi*t) - 0.05*x_dot".to_string(), "0".to_string()]);
        EquationsSpec { disturbance, ..EquationsSpec::cart_pole(&CartPoleParameters::PAPER) }
    }

    #[test]
    fn cart_pole_equations_equal_eq2() {
        let plant = EquationsPlant::new(&cart_pole_spec(), "model", false).unwrap();
        let sigma = CartPoleParameters::PAPER;
        let mut ws = Workspace::default();
        for z in [[0.1, 0.3, -0.2, 0.4], [0.0, -0.5, 0.3, 1.0]] {
            let mut dz = [0.0; 4];
            plant.vector_field(0.0, &z, &[1.3], &mut dz, &mut ws).unwrap();
            // eq. (2) on [x, x', theta, theta'].
            let want = sigma.vector_field(&nalgebra::Vector4::new(z[0], z[2], z[1], z[3]), 1.3);
            assert_relative_eq!(dz[2], want[1], max_relative = 1e-13);
            assert_relative_eq!(dz[3], want[3], max_relative = 1e-13);
            assert_relative_eq!(dz[0], z[2]);
        }
        assert_relative_eq!(plant.excursion(&[0.0, -0.3, 0.0, 0.0], &mut Workspace::default()), 0.3);
    }

    #[test]
    fn the_disturbance_enters_the_true_plant_only_and_t_is_refused_in_the_model() {
        let spec = cart_pole_spec();
        let truth = EquationsPlant::new(&spec, "plant", true).unwrap();
        let model = EquationsPlant::new(&spec, "model", false).unwrap();
        let mut ws = Workspace::default();
        let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
        truth.vector_field(0.25, &[0.0; 4], &[0.0], &mut a, &mut ws).unwrap();
        model.vector_field(0.25, &[0.0; 4], &[0.0], &mut b, &mut ws).unwrap();
        assert_relative_eq!(a[2], 0.5 / 1.378, max_relative = 1e-12);
        assert_relative_eq!(b[2], 0.0);
        let mut bad = spec.clone();
        if let EquationsForm::MassMatrix { forces, .. } = &mut bad.form {
            forces[0] = "u + sin(t)".into();
        }
        let err = EquationsPlant::new(&bad, "model", false).unwrap_err().to_string();
        assert!(err.contains("model.forces[0]") && err.contains("uses t"), "{err}");
    }

    #[test]
    fn malformed_equations_are_named() {
        let mut spec = cart_pole_spec();
        if let EquationsForm::MassMatrix { mass_matrix, .. } = &mut spec.form {
            mass_matrix[1].pop();
        }
        let err = EquationsPlant::new(&spec, "plant", true).unwrap_err().to_string();
        assert!(err.contains("plant.mass_matrix[1]") && err.contains("columns"), "{err}");
        let mut spec = cart_pole_spec();
        if let EquationsForm::MassMatrix { mass_matrix, .. } = &mut spec.form {
            mass_matrix[0][0] = "m_c + m_q".into();
        }
        let err = EquationsPlant::new(&spec, "plant", true).unwrap_err().to_string();
        assert!(err.contains("m_q") && err.contains("plant.mass_matrix[0][0]"), "{err}");
        let mut spec = cart_pole_spec();
        spec.outputs = vec!["x_dot".into()];
        let err = EquationsPlant::new(&spec, "plant", true).unwrap_err().to_string();
        assert!(err.contains("plant.output"), "{err}");
    }

    #[test]
    fn non_finite_entries_are_named_not_a_singular_mass_matrix() {
        // A NaN disturbance: the forces at t, not the mass matrix.
        let spec = EquationsSpec { disturbance: Some(vec!["0/0".into(), "0".into()]), ..cart_pole_spec() };
        let plant = EquationsPlant::new(&spec, "plant", true).unwrap();
        let mut dz = [0.0; 4];
        let err = plant.vector_field(0.5, &[0.0; 4], &[0.0], &mut dz, &mut Workspace::default()).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, Error::Equations(EquationsError::NonFiniteEquation { .. })), "{err}");
        assert!(text.contains("[plant] disturbance[0] = \"0/0\"") && text.contains("t = 0.500 s"), "{text}");
        let err = plant.check_finite(0.0, &[0.0; 4], &[0.0], false, "the initial state").unwrap_err().to_string();
        assert!(err.contains("disturbance[0]") && err.contains("the initial state"), "{err}");
        // A non-finite state is reported as such.
        let model = EquationsPlant::new(&cart_pole_spec(), "model", false).unwrap();
        let err = model.vector_field(1.0, &[0.0, f64::NAN, 0.0, 0.0], &[0.0], &mut dz, &mut Workspace::default());
        assert!(matches!(err, Err(Error::Run(RunError::NonFiniteState { .. }))), "{err:?}");
        // Forces that overflow: named with their value.
        let err = model.vector_field(1.0, &[0.0; 4], &[f64::INFINITY], &mut dz, &mut Workspace::default()).unwrap_err();
        assert!(err.to_string().contains("[model] forces[0]") && err.to_string().contains("inf"), "{err}");
    }

    #[test]
    fn the_linearization_names_the_entry_whose_value_or_derivative_is_not_finite() {
        for (force, quantity) in [("u + sqrt(x^2)", "derivative in x (Jacobian) is NaN"), ("u + x/x", "value is NaN")] {
            let mut spec = cart_pole_spec();
            if let EquationsForm::MassMatrix { forces, .. } = &mut spec.form {
                forces[0] = force.into();
            }
            let model = EquationsPlant::new(&spec, "model", false).unwrap();
            let err = crate::system::linearize(&model, &[0.0; 4], &[0.0]).unwrap_err().to_string();
            assert!(err.contains(&format!("[model] forces[0] = {force:?}")) && err.contains(quantity), "{err}");
            // Away from 0 both are finite.
            model.check_finite(0.0, &[0.1, 0.0, 0.0, 0.0], &[0.0], true, "z").unwrap();
        }
    }

    #[test]
    fn the_input_in_the_mass_matrix_is_refused() {
        let mut spec = cart_pole_spec();
        if let EquationsForm::MassMatrix { mass_matrix, .. } = &mut spec.form {
            mass_matrix[0][0] = "m_c + m_p + 0.1*u^2".into();
        }
        let err = EquationsPlant::new(&spec, "plant", true).unwrap_err().to_string();
        assert!(err.contains("plant.mass_matrix[0][0]") && err.contains("must not depend on the input u"), "{err}");
    }

    #[test]
    fn a_nan_excursion_is_not_dropped_and_is_named() {
        let spec = EquationsSpec { excursion: vec!["sqrt(theta)".into(), "x".into()], ..cart_pole_spec() };
        let plant = EquationsPlant::new(&spec, "plant", true).unwrap();
        let mut ws = Workspace::default();
        assert!(plant.excursion(&[0.5, -0.1, 0.0, 0.0], &mut ws).is_nan());
        assert_relative_eq!(plant.excursion(&[0.5, 0.04, 0.0, 0.0], &mut ws), 0.5);
        let err = plant.check_excursion(&[0.5, -0.1, 0.0, 0.0], "the initial state").unwrap_err().to_string();
        assert!(err.contains("[plant] excursion[0] = \"sqrt(theta)\"") && err.contains("the initial state"), "{err}");
        plant.check_excursion(&[0.5, 0.0, 0.0, 0.0], "the equilibrium").unwrap();
    }

    #[test]
    fn entries_not_affine_in_the_inputs_are_found() {
        for (force, affine) in [("10*sin(0.1*u)", false), ("u + 0.5*u^3", false), ("u*cos(theta) + x^2", true)] {
            let mut spec = cart_pole_spec();
            if let EquationsForm::MassMatrix { forces, .. } = &mut spec.form {
                forces[0] = force.into();
            }
            let plant = EquationsPlant::new(&spec, "plant", true).unwrap();
            let found = plant.non_affine_entry(&[0.0; 4], &[0.0]);
            assert_eq!(found.is_none(), affine, "{force}: {found:?}");
            if let Some((key, text)) = found {
                assert_eq!((key.as_str(), text.as_str()), ("[plant] forces[0]", force));
            }
        }
    }

    #[test]
    fn a_singular_mass_matrix_is_an_error_not_a_nan() {
        let mut spec = cart_pole_spec();
        if let EquationsForm::MassMatrix { mass_matrix, .. } = &mut spec.form {
            mass_matrix[0][0] = "m_p".into();
        }
        let plant = EquationsPlant::new(&spec, "model", false).unwrap();
        let mut dz = [0.0; 4];
        let err = plant.vector_field(0.5, &[0.0; 4], &[0.0], &mut dz, &mut Workspace::default()).unwrap_err();
        assert!(matches!(err, Error::Equations(EquationsError::SingularMassMatrix { .. })), "{err}");
    }
}
