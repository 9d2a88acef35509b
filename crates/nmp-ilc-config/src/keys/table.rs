//! The table itself: the tables ([`TABLES`]), every key ([`KEYS`], from the tables' lists in `plant` and
//! `sections`) and the look-ups.

use nmp_ilc::LawSpec;

use super::kind::{ConfigKey, ConfigTable, law_key_comment};
use super::{plant, sections};

/// The tables, in the order of a config file (a nested table after its parent).
pub const TABLES: [ConfigTable; 9] = [
    ConfigTable {
        name: "plant",
        doc: "the true plant: the cart-pole of eq. (2), a plant in the equations format, or an external process",
    },
    ConfigTable {
        name: "plant.coulomb_friction",
        doc: "`[plant] coulomb_friction = { coordinate = \"x\", level = 0.5 }`: exact Coulomb friction on one \
              coordinate of an equations plant in the mass-matrix form",
    },
    ConfigTable {
        name: "model",
        doc: "the controller's nominal model (no disturbance, no t); a missing key takes the plant's value",
    },
    ConfigTable {
        name: "controller",
        doc: "the feedback design (4), (15), the learning law (24) or another, and its start; the law keys are \
              described per law (`LawSpec::DESCRIPTIONS`)",
    },
    ConfigTable { name: "reference", doc: "the T-periodic reference of the tracked outputs" },
    ConfigTable {
        name: "reference.outputs.NAME",
        doc: "what differs for the tracked output NAME of an equations plant (the period is common)",
    },
    ConfigTable { name: "simulation", doc: "the sampling, the integration, the design region and the run's length" },
    ConfigTable { name: "robustness", doc: "the uncertain parameters of `robustness` and `compare --corners`" },
    ConfigTable {
        name: "rig",
        doc: "what a real rig does to the signals, applied in simulation between the plant and the controller; \
              all off by default (the ideal plant)",
    },
];

const KEY_COUNT: usize = plant::PLANT.len()
    + plant::COULOMB_FRICTION.len()
    + plant::MODEL.len()
    + sections::CONTROLLER.len()
    + sections::REFERENCE.len()
    + sections::REFERENCE_OUTPUT.len()
    + sections::SIMULATION.len()
    + sections::ROBUSTNESS.len()
    + sections::RIG.len();

/// Every key of every table, table by table in the order of [`TABLES`].
pub const KEYS: &[ConfigKey] = &concat::<KEY_COUNT>(&[
    plant::PLANT,
    plant::COULOMB_FRICTION,
    plant::MODEL,
    sections::CONTROLLER,
    sections::REFERENCE,
    sections::REFERENCE_OUTPUT,
    sections::SIMULATION,
    sections::ROBUSTNESS,
    sections::RIG,
]);

/// The tables' lists as one array (`N` is the sum of their lengths).
const fn concat<const N: usize>(parts: &[&[ConfigKey]]) -> [ConfigKey; N] {
    let mut out = [ConfigKey::law(""); N];
    let (mut i, mut part) = (0, 0);
    while part < parts.len() {
        let mut j = 0;
        while j < parts[part].len() {
            out[i] = parts[part][j];
            i += 1;
            j += 1;
        }
        part += 1;
    }
    assert!(i == N, "KEY_COUNT is the sum of the tables' lengths");
    out
}

/// The key `name` of `table`: a table of [`TABLES`], or a nested table as a file names it
/// (`reference.outputs.y` is `reference.outputs.NAME`).
pub fn key(table: &str, name: &str) -> Option<&'static ConfigKey> {
    KEYS.iter().find(|k| k.name == name && names_table(k.table, table))
}

/// The keys of `table` (as for [`key`]), in the table's order.
pub fn keys_of(table: &str) -> impl Iterator<Item = &'static ConfigKey> + '_ {
    KEYS.iter().filter(move |k| names_table(k.table, table))
}

/// Whether `table` is the table `pattern` of [`TABLES`] (its `NAME` standing for any one name).
fn names_table(pattern: &str, table: &str) -> bool {
    match pattern.strip_suffix("NAME") {
        Some(prefix) => table.strip_prefix(prefix).is_some_and(|name| !name.is_empty() && !name.contains('.')),
        None => pattern == table,
    }
}

/// The one-line comment of `[table] name` for the commented config output ([`ConfigKey::comment`]); empty
/// for a key that is not in the table.
pub fn comment(table: &str, name: &str) -> String {
    key(table, name).map(ConfigKey::comment).unwrap_or_default()
}

/// `name = value` followed by the key's [`comment`] (from column 33, at least one space after the value): a
/// line of the commented config output. Without a comment (an unknown key), the line alone.
pub fn commented_line(table: &str, name: &str, value: &str) -> String {
    let line = format!("{name} = {value}");
    match comment(table, name) {
        c if c.is_empty() => line,
        c => format!("{line}{}# {c}", " ".repeat(32usize.saturating_sub(line.len()).max(1))),
    }
}

/// The comment of the law key `name` for the law `law` (`doc [unit]; range; default default`, from
/// [`LawSpec::DESCRIPTIONS`]); `None` if the law does not take the key.
pub fn law_comment(law: &str, name: &str) -> Option<String> {
    let description = LawSpec::describe(law)?;
    description.keys.iter().find(|k| k.name == name).map(law_key_comment)
}
