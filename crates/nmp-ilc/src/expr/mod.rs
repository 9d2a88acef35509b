//! A small expression language for plants written as text, compiled to a flat tape and evaluated over any
//! [`Scalar`] (`f64`, or [`crate::Jet`] for Taylor coefficients).
//!
//! ```text
//! u + m_p*l*theta_dot^2*sin(theta)
//! ```
//!
//! - numbers `1`, `2.5`, `1e-3`, `.5`; names `[A-Za-z_][A-Za-z0-9_]*`; the constant `pi`;
//! - `+ - * / ^`, unary `-` and `+`, parentheses; `^` is right-associative and binds tighter than unary minus
//!   (`-x^2 = -(x^2)`, `2^3^2 = 512`, `2^-1 = 0.5`);
//! - functions `sin cos tan asin acos atan sinh cosh tanh exp ln log10 sqrt abs sign` (one argument) and
//!   `atan2 min max` (two);
//! - whitespace is ignored.
//!
//! [`Program::compile`] turns a set of outputs into one tape: identical subexpressions are emitted once across
//! all outputs, constant subexpressions (numbers, parameters, `pi`) are computed at compile time, `x^n` with an
//! integer constant `|n| <= 64` becomes an integer power (exact for negative bases, also on jets) and `x^0.5` a
//! square root. [`Program::eval`] is one allocation-free pass over the tape.
//!
//! ```
//! use nmp_ilc::{Jet, Program, Scalar};
//! let outputs = [("force".to_string(), "u + m*l*w^2*sin(theta)".to_string())];
//! let variables = ["theta", "w", "u"].map(String::from);
//! let program = Program::compile(&outputs, &variables, &[("m".into(), 0.2), ("l".into(), 0.5)])?;
//! let mut scratch = Vec::new();
//! let mut out = [0.0];
//! program.eval(&[0.3, 2.0, 1.0], &mut scratch, &mut out);
//! assert!((out[0] - (1.0 + 0.2 * 0.5 * 4.0 * 0.3f64.sin())).abs() < 1e-15);
//! // The same tape on jets: d(force)/d(theta) at theta = 0.3.
//! let mut scratch = Vec::new();
//! let mut out = [Jet::constant(0.0)];
//! program.eval(&[Jet::variable(0.3, 1), Jet::constant(2.0), Jet::constant(1.0)], &mut scratch, &mut out);
//! assert!((out[0].coefficient(1) - 0.4 * 0.3f64.cos()).abs() < 1e-15);
//! # Ok::<(), nmp_ilc::ExprError>(())
//! ```

mod error;
mod lexer;
mod limits;
mod parser;
mod tape;

pub use error::ExprError;
pub use limits::{MAX_DEPTH, MAX_SOURCE_CHARS, MAX_TAPE_LEN};

use std::collections::HashMap;

use crate::scalar::Scalar;
use error::Fail;
use parser::{Binding, Parser, Scope};
use tape::{Builder, Func, Instr};

/// One compiled set of expressions sharing one tape (common subexpressions shared across all outputs).
///
/// `Clone`, `Send` and `Sync`: compile once, evaluate from any thread with a scratch buffer per thread.
#[derive(Clone, Debug)]
pub struct Program {
    tape: Vec<Instr>,
    outputs: Vec<u32>,
    variables: Vec<String>,
    /// For each output, the sorted indices of the variables it reaches.
    dependencies: Vec<Vec<u32>>,
}

impl Program {
    /// Compiles `outputs` — (key for messages, e.g. `"plant.forces[1]"`, source text) — over `variables`, the
    /// names bound at evaluation in this order (e.g. `["x", "theta", "x_dot", "theta_dot", "u", "t"]`), with
    /// `parameters` folded in as constants.
    ///
    /// # Errors
    /// Syntax errors and unknown names (with the output's key and the column), empty text, text longer than
    /// [`MAX_SOURCE_CHARS`], nesting deeper than [`MAX_DEPTH`], a tape longer than [`MAX_TAPE_LEN`]; a
    /// variable or parameter name that is not a valid name, is given twice, or is a function name or `pi`; a
    /// non-finite parameter value.
    pub fn compile(
        outputs: &[(String, String)],
        variables: &[String],
        parameters: &[(String, f64)],
    ) -> Result<Program, ExprError> {
        let scope = Self::scope(variables, parameters)?;
        let mut builder = Builder::default();
        let mut slots = Vec::with_capacity(outputs.len());
        for (key, text) in outputs {
            let slot = Self::compile_one(text, &scope, &mut builder).map_err(|f| f.keyed(key))?;
            slots.push(slot);
        }
        let tape = tape::eliminate_dead_code(builder.tape, &mut slots);
        let dependencies = Self::dependencies(&tape, &slots);
        Ok(Program { tape, outputs: slots, variables: variables.to_vec(), dependencies })
    }

    /// Checks the names and binds them.
    fn scope(variables: &[String], parameters: &[(String, f64)]) -> Result<Scope, ExprError> {
        let mut bindings = HashMap::new();
        let names = variables
            .iter()
            .map(|v| ("variables", v, None))
            .chain(parameters.iter().map(|(p, x)| ("parameters", p, Some(*x))));
        for (index, (key, name, value)) in names.enumerate() {
            let fail = |message: String| ExprError { key: key.to_string(), message, position: None };
            let kind = if value.is_some() { "parameter" } else { "variable" };
            if !lexer::is_name(name) {
                return Err(fail(format!(
                    "{kind} name {name:?} is not a valid name (letters, digits and '_', not starting with a digit)"
                )));
            }
            if name == "pi" || Func::by_name(name).is_some() {
                let what = if name == "pi" { "the constant pi" } else { "a function" };
                return Err(fail(format!("{kind} name \"{name}\" is reserved ({what})")));
            }
            let binding = match value {
                None => Binding::Var(u32::try_from(index).map_err(|_| fail("too many variables".into()))?),
                Some(x) if x.is_finite() => Binding::Const(x),
                Some(x) => return Err(fail(format!("parameter \"{name}\" = {x} is not finite"))),
            };
            if bindings.insert(name.clone(), binding).is_some() {
                return Err(fail(format!("name \"{name}\" is given twice among the variables and parameters")));
            }
        }
        bindings.insert("pi".to_string(), Binding::Const(std::f64::consts::PI));
        let known: Vec<&str> = variables
            .iter()
            .map(String::as_str)
            .chain(parameters.iter().map(|(p, _)| p.as_str()))
            .chain(std::iter::once("pi"))
            .collect();
        Ok(Scope { bindings, known: known.join(", ") })
    }

    /// Compiles one text into `builder`; returns its slot.
    fn compile_one(text: &str, scope: &Scope, builder: &mut Builder) -> Result<u32, Fail> {
        if text.chars().take(MAX_SOURCE_CHARS + 1).count() > MAX_SOURCE_CHARS {
            return Err(Fail::new(format!("the expression is longer than {MAX_SOURCE_CHARS} characters")));
        }
        if text.trim().is_empty() {
            return Err(Fail::new("empty expression"));
        }
        let chars: Vec<char> = text.chars().collect();
        let tokens = lexer::tokenize(&chars)?;
        let value = Parser::new(&tokens, builder, scope).parse()?;
        builder.slot(value)
    }

    /// The variables each output reaches: a depth-first walk per output (each walk visits at most the nodes
    /// its own text produced).
    fn dependencies(tape: &[Instr], outputs: &[u32]) -> Vec<Vec<u32>> {
        let mut stamp = vec![u32::MAX; tape.len()];
        let mut stack = Vec::new();
        let mut all = Vec::with_capacity(outputs.len());
        for (o, &root) in outputs.iter().enumerate() {
            let mark = o as u32;
            let mut vars = Vec::new();
            stack.clear();
            stack.push(root);
            while let Some(s) = stack.pop() {
                let Some(seen) = stamp.get_mut(s as usize) else { continue };
                if *seen == mark {
                    continue;
                }
                *seen = mark;
                match tape[s as usize] {
                    Instr::Var(j) => vars.push(j),
                    instr => stack.extend(instr.operands().into_iter().flatten()),
                }
            }
            vars.sort_unstable();
            vars.dedup();
            all.push(vars);
        }
        all
    }

    /// The number of outputs.
    pub fn outputs(&self) -> usize {
        self.outputs.len()
    }

    /// The number of variables (the length `eval` expects for its `variables`).
    pub fn variables(&self) -> usize {
        self.variables.len()
    }

    /// The variable names, in evaluation order.
    pub fn variable_names(&self) -> &[String] {
        &self.variables
    }

    /// Whether output `output` depends on variable `variable` (structurally, after constant folding);
    /// `false` for indices out of range.
    pub fn depends_on(&self, output: usize, variable: usize) -> bool {
        self.dependencies
            .get(output)
            .is_some_and(|vars| u32::try_from(variable).is_ok_and(|v| vars.binary_search(&v).is_ok()))
    }

    /// The scratch size `eval` needs.
    pub fn scratch_len(&self) -> usize {
        self.tape.len()
    }

    /// The number of instructions on the tape (after sharing, folding and dead-code removal).
    pub fn tape_len(&self) -> usize {
        self.tape.len()
    }

    /// Evaluates all outputs into `out`.
    ///
    /// `scratch` is resized to [`Program::scratch_len`] only if it is shorter, so a buffer that is already big
    /// enough makes this allocation free. Variables missing from a too-short `variables` read as NaN; only
    /// `min(out.len(), outputs())` outputs are written.
    pub fn eval<S: Scalar>(&self, variables: &[S], scratch: &mut Vec<S>, out: &mut [S]) {
        if scratch.len() < self.tape.len() {
            scratch.resize(self.tape.len(), S::constant(0.0));
        }
        for (i, instr) in self.tape.iter().enumerate() {
            let r = |s: u32| scratch[s as usize];
            let v = match *instr {
                Instr::Const(c) => S::constant(c),
                Instr::Var(j) => variables.get(j as usize).copied().unwrap_or_else(|| S::constant(f64::NAN)),
                Instr::Add(a, b) => r(a) + r(b),
                Instr::Sub(a, b) => r(a) - r(b),
                Instr::Mul(a, b) => r(a) * r(b),
                Instr::Div(a, b) => r(a) / r(b),
                Instr::Neg(a) => -r(a),
                Instr::Powi(a, n) => r(a).powi(n),
                Instr::Powf(a, b) => r(a).powf(r(b)),
                Instr::Call1(f, a) => f.apply(r(a)),
                Instr::Call2(f, a, b) => f.apply(r(a), r(b)),
            };
            scratch[i] = v;
        }
        for (o, &slot) in out.iter_mut().zip(&self.outputs) {
            *o = scratch[slot as usize];
        }
    }
}

#[cfg(test)]
mod tests;
