//! Why a program did not compile: [`ExprError`], and [`Fail`], the error of the lexer, the parser and the tape
//! before it knows its key.

/// Why a program did not compile.
///
/// Displayed as `key: message`, e.g.
/// `plant.forces[1]: unknown name "m_q" at column 5 (known: x, theta, x_dot, theta_dot, u, t, m_c, m_p, pi)`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct ExprError {
    /// Which text is wrong: the output's key, or `variables` / `parameters` for a bad name list.
    pub key: String,
    /// What is wrong, complete (it includes the column when there is one).
    pub message: String,
    /// The 1-based column (in characters) where the problem is, when it is in the text.
    pub position: Option<usize>,
}

/// An error before it knows its key.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Fail {
    pub(super) message: String,
    pub(super) position: Option<usize>,
    pub(super) note: Option<String>,
}

impl Fail {
    pub(super) fn new(message: impl Into<String>) -> Fail {
        Fail { message: message.into(), position: None, note: None }
    }

    pub(super) fn at(message: impl Into<String>, column: usize) -> Fail {
        Fail { message: message.into(), position: Some(column), note: None }
    }

    pub(super) fn with_note(mut self, note: String) -> Fail {
        self.note = Some(note);
        self
    }

    pub(super) fn keyed(self, key: &str) -> ExprError {
        let mut message = self.message;
        if let Some(col) = self.position {
            message.push_str(&format!(" at column {col}"));
        }
        if let Some(note) = self.note {
            message.push_str(&format!(" ({note})"));
        }
        ExprError { key: key.to_string(), message, position: self.position }
    }
}
