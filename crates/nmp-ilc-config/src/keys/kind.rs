//! The key table's types: the plants a key applies to ([`PlantKind`]), a value's kind ([`ValueKind`]), one
//! key ([`ConfigKey`]) and one table ([`ConfigTable`]).

use nmp_ilc::{LawKey, LawSpec};

/// The kinds of plant a key applies to (the names are `[plant] model`'s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlantKind {
    /// `"cart-pole"`: the hand-written cart-pole, eq. (2).
    CartPole,
    /// `"equations"`: a plant in the equations format.
    Equations,
    /// `"external"`: a plant in another process (the external-plant protocol).
    External,
}

impl PlantKind {
    /// All kinds, in the order of `[plant] model`'s names.
    pub const ALL: [Self; 3] = [Self::CartPole, Self::Equations, Self::External];

    /// The `[plant] model` name.
    pub fn name(self) -> &'static str {
        match self {
            Self::CartPole => "cart-pole",
            Self::Equations => "equations",
            Self::External => "external",
        }
    }
}

/// Every plant.
pub const ANY: &[PlantKind] = &PlantKind::ALL;
/// The cart-pole only.
pub const CART_POLE: &[PlantKind] = &[PlantKind::CartPole];
/// Equations plants only.
pub const EQUATIONS: &[PlantKind] = &[PlantKind::Equations];
/// External plants only.
pub const EXTERNAL: &[PlantKind] = &[PlantKind::External];
/// The simulated plants (cart-pole and equations).
pub const SIMULATED: &[PlantKind] = &[PlantKind::CartPole, PlantKind::Equations];
/// The cart-pole, and an external plant whose nominal model (`[model]`, over the preset's) is the cart-pole.
pub const CART_POLE_MODEL: &[PlantKind] = &[PlantKind::CartPole, PlantKind::External];
/// Equations plants, and an external plant whose nominal model is in the equations format.
pub const EQUATIONS_MODEL: &[PlantKind] = &[PlantKind::Equations, PlantKind::External];

/// What a key's value is, as TOML.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// A number (an integer is taken as a real).
    Real,
    /// A whole number.
    Integer,
    /// A string.
    Text,
    /// One of the names (a string).
    Choice(&'static [&'static str]),
    /// One of the names, or a file: `{ file = "path" }` (a path relative to the config file's folder).
    ChoiceOrFile(&'static [&'static str]),
    /// A list of numbers.
    Reals,
    /// A list of strings.
    Texts,
    /// A list of lists of strings (a matrix of expressions, by rows).
    TextRows,
    /// A table of name = number.
    RealTable,
    /// A number, or a list of numbers.
    RealOrReals,
    /// Output poles: a list of numbers or `[re, im]` pairs; for several outputs a table of such lists by
    /// output name.
    Poles,
    /// An (inline) table whose keys are the entries of the named table (e.g. `plant.coulomb_friction`).
    Table(&'static str),
    /// A table of tables by name, each with the keys of the named table (e.g. `reference.outputs.NAME`).
    Tables(&'static str),
    /// A law key: its kind, unit, default, range and doc, per law, are in [`LawSpec::DESCRIPTIONS`].
    Law,
}

impl ValueKind {
    /// The kind as the reference writes it.
    pub fn describe(&self) -> String {
        match self {
            Self::Real => "real".into(),
            Self::Integer => "integer".into(),
            Self::Text => "string".into(),
            Self::Choice(names) => {
                format!("one of {}", names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", "))
            }
            Self::ChoiceOrFile(names) => format!(
                "one of {}, or {{ file = \"path\" }}",
                names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", ")
            ),
            Self::Reals => "list of reals".into(),
            Self::Texts => "list of strings".into(),
            Self::TextRows => "list of lists of strings".into(),
            Self::RealTable => "table of name = real".into(),
            Self::RealOrReals => "real or list of reals".into(),
            Self::Poles => "list of reals or [re, im] pairs; or a table of such lists by output name".into(),
            Self::Table(table) => format!("table (keys: [{table}])"),
            Self::Tables(table) => format!("table of tables by name (keys: [{table}])"),
            Self::Law => "law key".into(),
        }
    }
}

/// One key of a config table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigKey {
    /// The table: `plant`, ..., or a nested table (`plant.coulomb_friction`, `reference.outputs.NAME`).
    pub table: &'static str,
    /// The key.
    pub name: &'static str,
    /// What its value is.
    pub kind: ValueKind,
    /// Its unit (`""` for a pure number or a name).
    pub unit: &'static str,
    /// Its value when missing (the `paper` preset's for the cart-pole keys), as text.
    pub default: &'static str,
    /// The accepted values, as text (what resolution and validation check).
    pub range: &'static str,
    /// The plants it applies to.
    pub applies_to: &'static [PlantKind],
    /// What it does, with the paper's equation numbers where they apply.
    pub doc: &'static str,
    /// The key this one is another name of (giving both is an error).
    pub alias_of: Option<&'static str>,
}

/// What every law key says in its fields besides the name, kind and doc.
const SEE_LAWS: &str = "per law";

impl ConfigKey {
    /// A key, not an alias (a row of the table: every field but `alias_of`, hence the arguments).
    #[allow(clippy::too_many_arguments)]
    pub(crate) const fn new(
        table: &'static str,
        name: &'static str,
        kind: ValueKind,
        unit: &'static str,
        default: &'static str,
        range: &'static str,
        applies_to: &'static [PlantKind],
        doc: &'static str,
    ) -> Self {
        Self { table, name, kind, unit, default, range, applies_to, doc, alias_of: None }
    }

    /// A law key of `[controller]`: everything but its name comes from [`LawSpec::DESCRIPTIONS`].
    pub(crate) const fn law(name: &'static str) -> Self {
        Self::new("controller", name, ValueKind::Law, SEE_LAWS, SEE_LAWS, SEE_LAWS, ANY, "see the law keys")
    }

    /// This key as another name of `of`.
    pub(crate) const fn alias(self, of: &'static str) -> Self {
        Self { alias_of: Some(of), ..self }
    }

    /// The laws taking this key and their descriptions of it, in [`LawSpec::DESCRIPTIONS`]' order (empty
    /// for a key that is not a law key).
    pub fn law_keys(&self) -> Vec<(&'static str, &'static LawKey)> {
        if self.kind != ValueKind::Law {
            return Vec::new();
        }
        LawSpec::DESCRIPTIONS
            .iter()
            .flat_map(|d| d.keys.iter().filter(|k| k.name == self.name).map(move |k| (d.name, k)))
            .collect()
    }

    /// The one-line comment of the key in the commented config output: its doc with its unit in brackets
    /// (an alias says so), and a choice's names where the doc does not list them; for a law key the laws' description when they all describe it alike, else the
    /// laws taking it.
    pub fn comment(&self) -> String {
        if self.kind == ValueKind::Law {
            let laws = self.law_keys();
            let names = laws.iter().map(|(law, _)| *law).collect::<Vec<_>>().join(", ");
            return match laws.first() {
                Some((_, first)) if laws.iter().all(|(_, k)| k == first) => {
                    let of = if laws.len() == 1 { "law" } else { "laws" };
                    format!("{} ({of} {names})", law_key_comment(first))
                }
                _ => format!("a key of the laws {names}: see their descriptions"),
            };
        }
        let doc = match self.alias_of {
            Some(of) => with_unit(&format!("{} (alias of {of})", self.doc), self.unit),
            None => with_unit(self.doc, self.unit),
        };
        match self.kind {
            // The names to choose from, unless the doc lists them already.
            ValueKind::Choice(names) if !names.iter().all(|n| self.doc.contains(&format!("\"{n}\""))) => {
                format!("{doc}: {}", names.iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(" | "))
            }
            _ => doc,
        }
    }

    /// The plants it applies to, as text (`any` for every plant).
    pub fn applies_to_text(&self) -> String {
        if PlantKind::ALL.iter().all(|p| self.applies_to.contains(p)) {
            return "any".into();
        }
        self.applies_to.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")
    }
}

/// `doc [unit]` (`doc` alone without a unit).
fn with_unit(doc: &str, unit: &str) -> String {
    if unit.is_empty() { doc.to_string() } else { format!("{doc} [{unit}]") }
}

/// A law key's comment, as the commented config output writes it: `doc [unit]; range; default default`.
pub(super) fn law_key_comment(key: &LawKey) -> String {
    format!("{}; {}; default {}", with_unit(key.doc, key.unit), key.range, key.default)
}

/// A table of the config file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigTable {
    /// Its name in [`ConfigKey::table`] (`plant`, a nested `plant.coulomb_friction`, `reference.outputs.NAME`).
    pub name: &'static str,
    /// What it holds.
    pub doc: &'static str,
}
