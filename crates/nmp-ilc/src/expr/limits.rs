//! The limits a program is compiled within.

/// The longest source text of one output, in characters.
pub const MAX_SOURCE_CHARS: usize = 10_000;
/// The deepest nesting of parentheses, unary signs and exponents.
pub const MAX_DEPTH: usize = 200;
/// The most instructions one program's tape may hold (before dead-code removal).
pub const MAX_TAPE_LEN: usize = 1 << 20;
