//! The tape: instructions, and the builder that hash-conses and folds them.

use std::collections::HashMap;

use super::error::Fail;
use super::limits::MAX_TAPE_LEN;
use crate::scalar::Scalar;

/// A function of one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum Func1 {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Ln,
    Log10,
    Sqrt,
    Abs,
    Sign,
}

/// A function of two arguments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum Func2 {
    Atan2,
    Min,
    Max,
}

/// Every function of the language with its name.
pub(super) const FUNC1: [(&str, Func1); 15] = [
    ("sin", Func1::Sin),
    ("cos", Func1::Cos),
    ("tan", Func1::Tan),
    ("asin", Func1::Asin),
    ("acos", Func1::Acos),
    ("atan", Func1::Atan),
    ("sinh", Func1::Sinh),
    ("cosh", Func1::Cosh),
    ("tanh", Func1::Tanh),
    ("exp", Func1::Exp),
    ("ln", Func1::Ln),
    ("log10", Func1::Log10),
    ("sqrt", Func1::Sqrt),
    ("abs", Func1::Abs),
    ("sign", Func1::Sign),
];

/// Every function of two arguments with its name.
pub(super) const FUNC2: [(&str, Func2); 3] = [("atan2", Func2::Atan2), ("min", Func2::Min), ("max", Func2::Max)];

/// A function by name, with its arity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Func {
    One(Func1),
    Two(Func2),
}

impl Func {
    pub(super) fn by_name(name: &str) -> Option<Func> {
        FUNC1
            .iter()
            .find(|(n, _)| *n == name)
            .map(|&(_, f)| Func::One(f))
            .or_else(|| FUNC2.iter().find(|(n, _)| *n == name).map(|&(_, f)| Func::Two(f)))
    }

    pub(super) fn arity(self) -> usize {
        match self {
            Func::One(_) => 1,
            Func::Two(_) => 2,
        }
    }
}

/// All function names, comma separated, for messages.
pub(super) fn function_names() -> String {
    let names: Vec<&str> = FUNC1.iter().map(|(n, _)| *n).chain(FUNC2.iter().map(|(n, _)| *n)).collect();
    names.join(", ")
}

impl Func1 {
    /// Applies the function.
    pub(super) fn apply<S: Scalar>(self, x: S) -> S {
        match self {
            Func1::Sin => x.sin(),
            Func1::Cos => x.cos(),
            Func1::Tan => x.tan(),
            Func1::Asin => x.asin(),
            Func1::Acos => x.acos(),
            Func1::Atan => x.atan(),
            Func1::Sinh => x.sinh(),
            Func1::Cosh => x.cosh(),
            Func1::Tanh => x.tanh(),
            Func1::Exp => x.exp(),
            Func1::Ln => x.ln(),
            Func1::Log10 => x.log10(),
            Func1::Sqrt => x.sqrt(),
            Func1::Abs => x.abs(),
            Func1::Sign => x.sign(),
        }
    }
}

impl Func2 {
    /// Applies the function.
    pub(super) fn apply<S: Scalar>(self, a: S, b: S) -> S {
        match self {
            Func2::Atan2 => a.atan2(b),
            Func2::Min => a.min(b),
            Func2::Max => a.max(b),
        }
    }
}

/// One tape instruction; operands are earlier slots.
#[derive(Clone, Copy, Debug)]
pub(super) enum Instr {
    Const(f64),
    Var(u32),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    Neg(u32),
    Powi(u32, i32),
    Powf(u32, u32),
    Call1(Func1, u32),
    Call2(Func2, u32, u32),
}

/// Hash-consing key: the instruction with constants compared by bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Key {
    Const(u64),
    Var(u32),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    Neg(u32),
    Powi(u32, i32),
    Powf(u32, u32),
    Call1(Func1, u32),
    Call2(Func2, u32, u32),
}

impl Instr {
    fn key(self) -> Key {
        match self {
            Instr::Const(c) => Key::Const(c.to_bits()),
            Instr::Var(j) => Key::Var(j),
            Instr::Add(a, b) => Key::Add(a, b),
            Instr::Sub(a, b) => Key::Sub(a, b),
            Instr::Mul(a, b) => Key::Mul(a, b),
            Instr::Div(a, b) => Key::Div(a, b),
            Instr::Neg(a) => Key::Neg(a),
            Instr::Powi(a, n) => Key::Powi(a, n),
            Instr::Powf(a, b) => Key::Powf(a, b),
            Instr::Call1(f, a) => Key::Call1(f, a),
            Instr::Call2(f, a, b) => Key::Call2(f, a, b),
        }
    }

    /// The operand slots (up to two).
    pub(super) fn operands(self) -> [Option<u32>; 2] {
        match self {
            Instr::Const(_) | Instr::Var(_) => [None, None],
            Instr::Neg(a) | Instr::Powi(a, _) | Instr::Call1(_, a) => [Some(a), None],
            Instr::Add(a, b)
            | Instr::Sub(a, b)
            | Instr::Mul(a, b)
            | Instr::Div(a, b)
            | Instr::Powf(a, b)
            | Instr::Call2(_, a, b) => [Some(a), Some(b)],
        }
    }

    /// The same instruction with operands renamed by `map`.
    pub(super) fn remap(self, map: impl Fn(u32) -> u32) -> Instr {
        match self {
            Instr::Const(_) | Instr::Var(_) => self,
            Instr::Add(a, b) => Instr::Add(map(a), map(b)),
            Instr::Sub(a, b) => Instr::Sub(map(a), map(b)),
            Instr::Mul(a, b) => Instr::Mul(map(a), map(b)),
            Instr::Div(a, b) => Instr::Div(map(a), map(b)),
            Instr::Neg(a) => Instr::Neg(map(a)),
            Instr::Powi(a, n) => Instr::Powi(map(a), n),
            Instr::Powf(a, b) => Instr::Powf(map(a), map(b)),
            Instr::Call1(f, a) => Instr::Call1(f, map(a)),
            Instr::Call2(f, a, b) => Instr::Call2(f, map(a), map(b)),
        }
    }
}

/// A value during compilation: a compile-time constant (not yet on the tape) or a tape slot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Val {
    Const(f64),
    Slot(u32),
}

/// A binary arithmetic operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
}

/// The largest `|n|` for which `x^n` becomes an integer power.
const MAX_POWI: f64 = 64.0;

/// Builds a tape with hash-consing (one slot per distinct instruction) and constant folding.
#[derive(Debug, Default)]
pub(super) struct Builder {
    pub(super) tape: Vec<Instr>,
    index: HashMap<Key, u32>,
}

impl Builder {
    /// The slot of `instr`, emitted unless an identical instruction already is.
    fn push(&mut self, instr: Instr) -> Result<u32, Fail> {
        let key = instr.key();
        if let Some(&slot) = self.index.get(&key) {
            return Ok(slot);
        }
        if self.tape.len() >= MAX_TAPE_LEN {
            return Err(Fail::new(format!("the program is too large (more than {MAX_TAPE_LEN} instructions)")));
        }
        let slot = self.tape.len() as u32;
        self.tape.push(instr);
        self.index.insert(key, slot);
        Ok(slot)
    }

    /// A tape slot holding `v`.
    pub(super) fn slot(&mut self, v: Val) -> Result<u32, Fail> {
        match v {
            Val::Const(c) => self.push(Instr::Const(c)),
            Val::Slot(s) => Ok(s),
        }
    }

    /// Variable `j`.
    pub(super) fn var(&mut self, j: u32) -> Result<Val, Fail> {
        self.push(Instr::Var(j)).map(Val::Slot)
    }

    /// `-a`.
    pub(super) fn neg(&mut self, a: Val) -> Result<Val, Fail> {
        match a {
            Val::Const(c) => Ok(Val::Const(-c)),
            Val::Slot(s) => match self.tape.get(s as usize) {
                Some(&Instr::Neg(inner)) => Ok(Val::Slot(inner)),
                _ => self.push(Instr::Neg(s)).map(Val::Slot),
            },
        }
    }

    /// `a op b`.
    pub(super) fn binary(&mut self, op: BinOp, a: Val, b: Val) -> Result<Val, Fail> {
        let is = |v: Val, c: f64| matches!(v, Val::Const(x) if x.to_bits() == c.to_bits());
        match (op, a, b) {
            (_, Val::Const(x), Val::Const(y)) => {
                return Ok(Val::Const(match op {
                    BinOp::Add => x + y,
                    BinOp::Sub => x - y,
                    BinOp::Mul => x * y,
                    BinOp::Div => x / y,
                }));
            }
            (BinOp::Add | BinOp::Sub, v, zero) if is(zero, 0.0) => return Ok(v),
            (BinOp::Add, zero, v) if is(zero, 0.0) => return Ok(v),
            (BinOp::Mul | BinOp::Div, v, one) if is(one, 1.0) => return Ok(v),
            (BinOp::Mul, one, v) if is(one, 1.0) => return Ok(v),
            (BinOp::Mul, minus_one, v) | (BinOp::Mul, v, minus_one) if is(minus_one, -1.0) => return self.neg(v),
            _ => {}
        }
        let (a, b) = (self.slot(a)?, self.slot(b)?);
        // Addition and multiplication commute: one order for hash-consing.
        let (lo, hi) = (a.min(b), a.max(b));
        let instr = match op {
            BinOp::Add => Instr::Add(lo, hi),
            BinOp::Mul => Instr::Mul(lo, hi),
            BinOp::Sub => Instr::Sub(a, b),
            BinOp::Div => Instr::Div(a, b),
        };
        self.push(instr).map(Val::Slot)
    }

    /// `a ^ b`: an integer constant exponent (|n| <= 64) gives an integer power, 0.5 a square root.
    pub(super) fn pow(&mut self, a: Val, b: Val) -> Result<Val, Fail> {
        if let Val::Const(e) = b {
            if e.fract() == 0.0 && e.abs() <= MAX_POWI {
                let n = e as i32;
                return match (a, n) {
                    (Val::Const(x), _) => Ok(Val::Const(x.powi(n))),
                    (_, 0) => Ok(Val::Const(1.0)),
                    (v, 1) => Ok(v),
                    (Val::Slot(s), _) => self.push(Instr::Powi(s, n)).map(Val::Slot),
                };
            }
            if e.to_bits() == 0.5f64.to_bits() {
                return self.call1(Func1::Sqrt, a);
            }
        }
        if let (Val::Const(x), Val::Const(y)) = (a, b) {
            return Ok(Val::Const(x.powf(y)));
        }
        let (a, b) = (self.slot(a)?, self.slot(b)?);
        self.push(Instr::Powf(a, b)).map(Val::Slot)
    }

    /// `f(a)`.
    pub(super) fn call1(&mut self, f: Func1, a: Val) -> Result<Val, Fail> {
        match a {
            Val::Const(x) => Ok(Val::Const(f.apply(x))),
            Val::Slot(s) => self.push(Instr::Call1(f, s)).map(Val::Slot),
        }
    }

    /// `f(a, b)`.
    pub(super) fn call2(&mut self, f: Func2, a: Val, b: Val) -> Result<Val, Fail> {
        if let (Val::Const(x), Val::Const(y)) = (a, b) {
            return Ok(Val::Const(f.apply(x, y)));
        }
        let (a, b) = (self.slot(a)?, self.slot(b)?);
        self.push(Instr::Call2(f, a, b)).map(Val::Slot)
    }
}

/// Removes the instructions no output reaches and renumbers the rest; `outputs` are renumbered in place.
pub(super) fn eliminate_dead_code(tape: Vec<Instr>, outputs: &mut [u32]) -> Vec<Instr> {
    let mut live = vec![false; tape.len()];
    for &o in outputs.iter() {
        if let Some(l) = live.get_mut(o as usize) {
            *l = true;
        }
    }
    // Operands come before their users: one backward sweep marks everything reachable.
    for i in (0..tape.len()).rev() {
        if live[i] {
            for s in tape[i].operands().into_iter().flatten() {
                if let Some(l) = live.get_mut(s as usize) {
                    *l = true;
                }
            }
        }
    }
    let mut new_index = vec![0u32; tape.len()];
    let mut kept = Vec::with_capacity(tape.len());
    for (i, instr) in tape.into_iter().enumerate() {
        if live[i] {
            new_index[i] = kept.len() as u32;
            kept.push(instr.remap(|s| new_index.get(s as usize).copied().unwrap_or(0)));
        }
    }
    for o in outputs.iter_mut() {
        *o = new_index.get(*o as usize).copied().unwrap_or(0);
    }
    kept
}
