//! Numbers and units in messages, and library errors named after the config's keys: the bottom layer of the
//! crate (it depends on nothing else of it), re-exported as `config::{short, approx, after_number, bracketed}`.

use nmp_ilc::InputError;
pub(crate) fn name_error(section: &str, err: nmp_ilc::Error) -> anyhow::Error {
    match err {
        nmp_ilc::Error::Input(InputError::InvalidParameter { name, value, requirement }) => {
            anyhow::anyhow!("invalid [{section}] {name} = {}: {requirement}", short(value))
        }
        other => anyhow::anyhow!("[{section}]: {other}"),
    }
}

/// A number in short form for messages (`1e308`, not 309 digits).
pub fn short(v: f64) -> String {
    nmp_ilc::short_number(v)
}

/// A measured (not written) number in short form for messages: 3 significant digits at any magnitude
/// (`4.12`, `1.04e3`... `1.23e-7`), never 300 digits nor `0.0000` for a tiny value.
pub fn approx(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() {
        format!("{v}")
    } else if (1e-3..1e4).contains(&a) {
        let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
        let text = format!("{v:.decimals$}");
        if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.').to_string() } else { text }
    } else {
        let text = format!("{v:.2e}");
        match text.split_once('e') {
            Some((m, e)) if m.contains('.') => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
            _ => text,
        }
    }
}

/// ` unit` after a number in messages, or nothing for no unit (never a placeholder).
pub fn after_number(unit: &str) -> String {
    if unit.is_empty() { String::new() } else { format!(" {unit}") }
}

/// ` [unit]` after a label (an axis, a column), or nothing for no unit.
pub fn bracketed(unit: &str) -> String {
    if unit.is_empty() { String::new() } else { format!(" [{unit}]") }
}
