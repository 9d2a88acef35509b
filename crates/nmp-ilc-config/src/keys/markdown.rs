//! The docs' reference of the config keys (`docs/book/src/configuration-reference.md`), generated from the key table and the law
//! descriptions.

use nmp_ilc::{KeyKind, LawKey, LawSpec};

use super::kind::{ConfigKey, ValueKind};
use super::table::{KEYS, TABLES, keys_of};

/// The path of the generated reference, from the workspace's root.
pub const REFERENCE_PATH: &str = "docs/book/src/configuration-reference.md";

/// The docs' reference of every config key: one section per table, a markdown table key | type | unit |
/// default | range | applies to | doc (aliases noted), then the law keys per law from
/// [`LawSpec::DESCRIPTIONS`] (`docs/book/src/configuration-reference.md` is this text; a unit test keeps the two equal).
pub fn reference_markdown() -> String {
    let mut out = String::from(
        "# Configuration keys\n\n\
         <!-- Generated from nmp_ilc_config::keys (the key table) and nmp_ilc::LawSpec::DESCRIPTIONS: do not edit. \
         Regenerate with `NMP_ILC_BLESS=1 cargo test -p nmp-ilc-config keys`. -->\n\n\
         Every key is optional: a missing key takes the preset's value (`--preset`, default `paper`; the defaults \
         below are the `paper` preset's, and `nmp-ilc config --preset NAME` prints a preset's values with \
         comments). Unknown keys are an error, and so are keys of another plant kind (\"applies to\": the \
         `[plant] model` kinds a key is for) and giving a key together with its alias. The equation numbers are \
         the paper's: (2) the cart-pole, (4) the output y = c0 x_c + x_c', (15) the feedback gain K, (23) the \
         learning map b0/(s + rho), (24) the learning law.\n",
    );
    for table in TABLES {
        out.push_str(&format!("\n## {}\n\n{}.\n\n", heading(table.name), capitalized(table.doc)));
        out.push_str("| key | type | unit | default | range | applies to | doc |\n");
        out.push_str("|---|---|---|---|---|---|---|\n");
        for key in keys_of(table.name) {
            out.push_str(&row(key));
        }
    }
    out.push_str(
        "\n## Law keys\n\nThe keys of `[controller]` that a law takes besides `law` and `initial_feedforward` \
         (from `nmp_ilc::LawSpec::DESCRIPTIONS`); a key the chosen law does not take is an error \
         (`learning_gain` excepted: every setup has one). A key's meaning, unit and default can differ between \
         laws (`gamma`).\n",
    );
    for law in &LawSpec::DESCRIPTIONS {
        out.push_str(&format!(
            "\n### `law = \"{}\"`\n\nUpdate: {}. Convergence: {}.\n",
            law.name,
            cell(law.update),
            cell(law.convergence)
        ));
        if law.keys.is_empty() {
            out.push_str("\nNo keys.\n");
            continue;
        }
        out.push_str("\n| key | type | unit | default | range | doc |\n|---|---|---|---|---|---|\n");
        for key in law.keys {
            out.push_str(&format!(
                "| `{}` | {} | {} | {} | {} | {} |\n",
                key.name,
                law_kind(key),
                cell(key.unit),
                cell(key.default),
                cell(key.range),
                cell(key.doc)
            ));
        }
    }
    out
}

/// A table's section heading: `[plant]`, `[reference.outputs.NAME]`, or an inline table as
/// `[plant] coulomb_friction = { coordinate, level }`.
fn heading(table: &str) -> String {
    let inline = KEYS.iter().find(|k| matches!(k.kind, ValueKind::Table(t) if t == table));
    match inline {
        Some(parent) => {
            let fields: Vec<&str> = keys_of(table).map(|k| k.name).collect();
            format!("`[{}] {} = {{ {} }}`", parent.table, parent.name, fields.join(", "))
        }
        None => format!("`[{table}]`"),
    }
}

/// One key's row.
fn row(key: &ConfigKey) -> String {
    if key.kind == ValueKind::Law {
        let laws: Vec<String> = key.law_keys().iter().map(|(law, _)| format!("`{law}`")).collect();
        let of = if laws.len() == 1 { "the law" } else { "the laws" };
        return format!(
            "| `{}` | law key | per law | per law | per law | {} | a key of {of} {}: see [Law keys](#law-keys) |\n",
            key.name,
            key.applies_to_text(),
            laws.join(", ")
        );
    }
    let doc = match key.alias_of {
        Some(of) => format!("{} (alias of `{of}`: give one)", cell(key.doc)),
        None => cell(key.doc),
    };
    format!(
        "| `{}` | {} | {} | {} | {} | {} | {} |\n",
        key.name,
        cell(&key.kind.describe()),
        cell(key.unit),
        cell(key.default),
        cell(key.range),
        key.applies_to_text(),
        doc
    )
}

/// A law key's kind, as the reference writes it.
fn law_kind(key: &LawKey) -> String {
    let kind = match key.kind {
        KeyKind::Real => ValueKind::Real,
        KeyKind::Count => ValueKind::Integer,
        KeyKind::Choice(names) => ValueKind::Choice(names),
    };
    cell(&kind.describe())
}

/// `text` with its first letter in upper case.
fn capitalized(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map(|c| c.to_uppercase().chain(chars).collect()).unwrap_or_default()
}

/// `text` for a table cell: `|` escaped, empty as `-`.
fn cell(text: &str) -> String {
    if text.is_empty() { "-".to_string() } else { text.replace('|', "\\|") }
}
