//! The plant-neutral names of the results (issue 17) and the cart-pole names they had before: the one
//! rename table that every reader of a folder written by an older version goes through (`sweep --resume`,
//! `merge`, the tests that hold today's outputs to the frozen ones). The values never changed, only the names.
//!
//! The config keys renamed at the same time stay accepted under their old names as aliases (the key table,
//! [`crate::keys`]): `[reference] peak_to_peak_m` is `peak_to_peak`, `[simulation] max_angle_rad` is
//! `max_excursion`.

use std::borrow::Cow;

/// Old column (of iterations.csv, samples.csv, the campaign tables) or summary key -> its name since issue 17.
pub const RENAMED_COLUMNS: &[(&str, &str)] = &[
    ("xe_rms_m", "error_rms"),
    ("ye_rms", "redefined_error_rms"),
    ("xe_max_m", "error_max"),
    ("theta_max_rad", "excursion_max"),
    ("u_max_n", "input_max"),
    ("v_rms_n", "feedforward_rms"),
    ("final_xe_rms_m", "final_error_rms"),
    ("final_ye_rms", "final_redefined_error_rms"),
    ("min_xe_rms_m", "min_error_rms"),
    ("predicted_final_xe_rms_m", "predicted_final_error_rms"),
    ("final_xe_rms_m_p5", "final_error_rms_p5"),
    ("final_xe_rms_m_p50", "final_error_rms_p50"),
    ("final_xe_rms_m_p95", "final_error_rms_p95"),
];

/// Old prefix -> new prefix of the columns named after an output: a square plant's `xe_rms_<name>` is
/// `error_rms_<name>` (after [`RENAMED_COLUMNS`], which holds `xe_rms_m` itself).
pub const RENAMED_PREFIXES: &[(&str, &str)] = &[("xe_rms_", "error_rms_")];

/// Old config key -> its name, by table (the old names stay accepted as aliases).
pub const RENAMED_KEYS: &[(&str, &str, &str)] =
    &[("reference", "peak_to_peak_m", "peak_to_peak"), ("simulation", "max_angle_rad", "max_excursion")];

/// Today's name of the column or summary key `name`: its rename when it has an old name, else itself.
///
/// ```
/// use nmp_ilc_config::names::current_name;
/// assert_eq!(current_name("xe_rms_m"), "error_rms");
/// assert_eq!(current_name("xe_rms_h1"), "error_rms_h1");
/// assert_eq!(current_name("error_rms"), "error_rms");
/// assert_eq!(current_name("psi_rms"), "psi_rms");
/// ```
pub fn current_name(name: &str) -> Cow<'_, str> {
    if let Some((_, new)) = RENAMED_COLUMNS.iter().find(|(old, _)| *old == name) {
        return Cow::Borrowed(new);
    }
    for (old, new) in RENAMED_PREFIXES {
        if let Some(rest) = name.strip_prefix(old)
            && !rest.is_empty()
        {
            return Cow::Owned(format!("{new}{rest}"));
        }
    }
    Cow::Borrowed(name)
}

/// A header with every column under today's name ([`current_name`]).
pub fn current_header<S: AsRef<str>>(header: &[S]) -> Vec<String> {
    header.iter().map(|h| current_name(h.as_ref()).into_owned()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_old_name_maps_to_a_new_one_and_no_new_name_is_renamed() {
        for (old, new) in RENAMED_COLUMNS {
            assert_eq!(current_name(old), *new);
            assert_eq!(current_name(new), *new, "{new} is itself an old name");
            assert_ne!(old, new);
        }
        let new: Vec<&str> = RENAMED_COLUMNS.iter().map(|(_, n)| *n).collect();
        let mut unique = new.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), new.len(), "two old names map to one new name");
    }

    #[test]
    fn a_square_plants_per_output_columns_are_renamed_by_prefix() {
        assert_eq!(
            current_header(&["iteration", "xe_rms_m", "xe_rms_x", "xe_rms_y", "u_max_n"]),
            ["iteration", "error_rms", "error_rms_x", "error_rms_y", "input_max"]
        );
        // The prefix alone is no column.
        assert_eq!(current_name("xe_rms_"), "xe_rms_");
    }

    #[test]
    fn the_renamed_keys_are_aliases_in_the_key_table() {
        for (table, old, new) in RENAMED_KEYS {
            let alias = crate::keys::key(table, old).unwrap_or_else(|| panic!("[{table}] {old} is in the key table"));
            assert_eq!(alias.alias_of, Some(*new), "[{table}] {old} is an alias of {new}");
            let key = crate::keys::key(table, new).unwrap_or_else(|| panic!("[{table}] {new} is in the key table"));
            assert_eq!(key.alias_of, None, "[{table}] {new} is the key");
        }
    }
}
