//! Recursive-descent parser that emits straight into the tape builder (no intermediate tree, so no deep
//! recursion over long sums; nesting is bounded by [`MAX_DEPTH`]).
//!
//! ```text
//! expr    := term (('+' | '-') term)*
//! term    := unary (('*' | '/') unary)*
//! unary   := ('-' | '+') unary | power
//! power   := primary ('^' unary)?          (right-associative, binds tighter than unary minus)
//! primary := number | name | name '(' expr (',' expr)* ')' | '(' expr ')'
//! ```

use std::collections::HashMap;

use super::error::Fail;
use super::lexer::{Tok, Token};
use super::limits::MAX_DEPTH;
use super::tape::{BinOp, Builder, Func, Val, function_names};

/// What a name stands for.
#[derive(Clone, Copy, Debug)]
pub(super) enum Binding {
    /// Variable `j`.
    Var(u32),
    /// A constant (parameter or `pi`).
    Const(f64),
}

/// The names in scope, and how to list them in messages.
#[derive(Debug)]
pub(super) struct Scope {
    pub(super) bindings: HashMap<String, Binding>,
    pub(super) known: String,
}

pub(super) struct Parser<'a> {
    tokens: &'a [Token],
    pos: usize,
    depth: usize,
    builder: &'a mut Builder,
    scope: &'a Scope,
}

impl<'a> Parser<'a> {
    pub(super) fn new(tokens: &'a [Token], builder: &'a mut Builder, scope: &'a Scope) -> Self {
        Parser { tokens, pos: 0, depth: 0, builder, scope }
    }

    /// Parses the whole input.
    pub(super) fn parse(mut self) -> Result<Val, Fail> {
        let v = self.expr()?;
        let t = self.peek();
        match t.tok {
            Tok::End => Ok(v),
            Tok::RParen => Err(Fail::at("unbalanced parenthesis: unmatched ')'", t.col)),
            ref other => Err(Fail::at(format!("trailing input: unexpected {}", other.describe()), t.col)),
        }
    }

    fn peek(&self) -> &'a Token {
        // The token list always ends with End, and the parser never advances past it.
        let tokens: &'a [Token] = self.tokens;
        &tokens[self.pos.min(tokens.len().saturating_sub(1))]
    }

    fn advance(&mut self) -> &'a Token {
        let t = self.peek();
        if t.tok != Tok::End {
            self.pos += 1;
        }
        t
    }

    fn expr(&mut self) -> Result<Val, Fail> {
        let mut left = self.term()?;
        loop {
            let op = match self.peek().tok {
                Tok::Plus => BinOp::Add,
                Tok::Minus => BinOp::Sub,
                _ => return Ok(left),
            };
            self.advance();
            let right = self.term()?;
            left = self.builder.binary(op, left, right)?;
        }
    }

    fn term(&mut self) -> Result<Val, Fail> {
        let mut left = self.unary()?;
        loop {
            let op = match self.peek().tok {
                Tok::Star => BinOp::Mul,
                Tok::Slash => BinOp::Div,
                _ => return Ok(left),
            };
            self.advance();
            let right = self.unary()?;
            left = self.builder.binary(op, left, right)?;
        }
    }

    fn unary(&mut self) -> Result<Val, Fail> {
        if self.depth >= MAX_DEPTH {
            return Err(Fail::at(format!("the expression is nested deeper than {MAX_DEPTH} levels"), self.peek().col));
        }
        self.depth += 1;
        let result = match self.peek().tok {
            Tok::Minus => {
                self.advance();
                self.unary().and_then(|v| self.builder.neg(v))
            }
            Tok::Plus => {
                self.advance();
                self.unary()
            }
            _ => self.power(),
        };
        self.depth -= 1;
        result
    }

    fn power(&mut self) -> Result<Val, Fail> {
        let base = self.primary()?;
        if self.peek().tok == Tok::Caret {
            self.advance();
            let exponent = self.unary()?;
            self.builder.pow(base, exponent)
        } else {
            Ok(base)
        }
    }

    fn primary(&mut self) -> Result<Val, Fail> {
        let t = self.advance();
        match &t.tok {
            Tok::Num(x) => Ok(Val::Const(*x)),
            Tok::Ident(name) if self.peek().tok == Tok::LParen => self.call(name, t.col),
            Tok::Ident(name) => match self.scope.bindings.get(name.as_str()) {
                Some(Binding::Var(j)) => self.builder.var(*j),
                Some(Binding::Const(c)) => Ok(Val::Const(*c)),
                None if Func::by_name(name).is_some() => {
                    Err(Fail::at(format!("function \"{name}\" without arguments"), t.col)
                        .with_note(format!("write {name}(...)")))
                }
                None => Err(Fail::at(format!("unknown name \"{name}\""), t.col)
                    .with_note(format!("known: {}", self.scope.known))),
            },
            Tok::LParen => {
                let v = self.expr()?;
                let close = self.advance();
                match close.tok {
                    Tok::RParen => Ok(v),
                    Tok::End => Err(Fail::at("unbalanced parenthesis: unclosed '('", t.col)),
                    ref other => Err(Fail::at(format!("unexpected {}", other.describe()), close.col)
                        .with_note(format!("expected ')' to close the '(' at column {}", t.col))),
                }
            }
            Tok::End => Err(Fail::at("missing operand", t.col).with_note("end of input".into())),
            other => Err(Fail::at(format!("missing operand before {}", other.describe()), t.col)),
        }
    }

    /// `name(args)`, the name at column `col`; the current token is '('.
    fn call(&mut self, name: &str, col: usize) -> Result<Val, Fail> {
        let Some(func) = Func::by_name(name) else {
            let what = match self.scope.bindings.get(name) {
                Some(_) => format!("\"{name}\" is not a function"),
                None => format!("unknown function \"{name}\""),
            };
            return Err(Fail::at(what, col).with_note(format!("functions: {}", function_names())));
        };
        let open = self.advance();
        let mut args = Vec::with_capacity(2);
        if self.peek().tok != Tok::RParen {
            loop {
                args.push(self.expr()?);
                if self.peek().tok == Tok::Comma {
                    self.advance();
                } else {
                    break;
                }
            }
        }
        let close = self.advance();
        match close.tok {
            Tok::RParen => {}
            Tok::End => {
                return Err(Fail::at(format!("unbalanced parenthesis: unclosed '(' of {name}"), open.col));
            }
            ref other => {
                return Err(Fail::at(format!("unexpected {} in the arguments of {name}", other.describe()), close.col)
                    .with_note("expected ',' or ')'".into()));
            }
        }
        let arity = func.arity();
        if args.len() != arity {
            let plural = if arity == 1 { "argument" } else { "arguments" };
            return Err(Fail::at(format!("wrong number of arguments to {name}"), col)
                .with_note(format!("it takes {arity} {plural}, got {}", args.len())));
        }
        match (func, args.as_slice()) {
            (Func::One(f), &[a]) => self.builder.call1(f, a),
            (Func::Two(f), &[a, b]) => self.builder.call2(f, a, b),
            _ => Err(Fail::at(format!("wrong number of arguments to {name}"), col)),
        }
    }
}
