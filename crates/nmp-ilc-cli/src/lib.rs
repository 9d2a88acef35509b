//! The `nmp-ilc` tool's layer over the configuration crate: the subcommands and the output folder (CSV,
//! JSON, figures). The documented, stable API is the `nmp_ilc` library; the config format, presets, runs and
//! report types are `nmp_ilc_config`'s, shared with the Python bindings.
#![forbid(unsafe_code)]
#![allow(missing_docs)]

/// Prints a line to standard output, as `println!` does, except that a closed or failing stdout (`nmp-ilc run |
/// head -1`) ends the printing, never the command: its results are still computed and written.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::say_line(format_args!($($arg)*))
    };
}

/// Prints text to standard output without a newline, as `print!` does, ignoring a closed stdout ([`say!`]).
#[macro_export]
macro_rules! say_text {
    ($($arg:tt)*) => {
        $crate::say_str(format_args!($($arg)*))
    };
}

/// The line of [`say!`]; a write error (a closed pipe) is ignored.
pub fn say_line(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{args}");
}

/// The text of [`say_text!`], flushed; a write error is ignored.
pub fn say_str(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = write!(out, "{args}").and_then(|()| out.flush());
}

pub mod analyze;
pub mod campaigns;
pub mod commands;
pub mod compare;
pub mod output;

pub use nmp_ilc_config::Failure;
