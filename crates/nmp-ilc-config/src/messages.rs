//! Numbers and units in messages, and library errors named after the config's keys: the bottom layer of the
//! crate (it depends only on the key table, `crate::keys`, and the errors, `crate::error`), re-exported as `config::{short, approx,
//! after_number, bracketed}`.

use nmp_ilc::InputError;

use crate::error::ConfigError;

/// The library's fields whose config key the key table cannot tell by name alone (another name, or a name
/// that several tables have): `(field, table, key)`. Every other field is the key of its name in the one
/// table of [`crate::keys::KEYS`] that has it.
const FIELD_KEYS: &[(&str, &str, &str)] =
    &[("coulomb_friction level", "plant.coulomb_friction", "level"), ("parameters", "robustness", "parameters")];

/// The `(table, key)` of the library's field `field` ([`FIELD_KEYS`], else the key of that name in the one
/// table of the key table that has it, a nested `NAME` table aside: `transition_s` is `[reference]`'s);
/// `None` when no table or several have it (`cart_mass_kg`: `[plant]` and `[model]`).
pub(crate) fn field_key(field: &str) -> Option<(&'static str, &'static str)> {
    if let Some((_, table, key)) = FIELD_KEYS.iter().find(|(f, _, _)| *f == field) {
        return Some((table, key));
    }
    let mut tables = crate::keys::KEYS.iter().filter(|k| k.name == field && !k.table.ends_with(".NAME"));
    let first = tables.next()?;
    if tables.any(|k| k.table != first.table) { None } else { Some((first.table, first.name)) }
}

/// A library error named after the config: an invalid parameter as `invalid [table] key = value:
/// requirement`, the table and key from [`field_key`] (`section` when the field does not tell: a parameter
/// of `[plant]` or `[model]`), anything else prefixed with `[section]`.
pub(crate) fn name_error(section: &str, err: nmp_ilc::Error) -> ConfigError {
    match err {
        nmp_ilc::Error::Input(InputError::InvalidParameter { name, value, requirement }) => {
            let (table, key) = field_key(name).unwrap_or((section, name));
            ConfigError::invalid(table, key, short(value), requirement)
        }
        other => ConfigError::in_table(section, other),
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
