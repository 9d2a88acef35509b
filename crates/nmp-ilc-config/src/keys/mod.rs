//! The configuration key table (issue 16 §2): every key of every table a config file accepts, with its
//! value's kind, unit, default, range, the plants it applies to and its doc ([`KEYS`]), like the law
//! descriptions ([`nmp_ilc::LawSpec::DESCRIPTIONS`]), which it references for the law keys rather than
//! repeating them. The one-line comments of the commented `config` output ([`comment`], [`law_comment`]) and
//! the docs' reference `docs/book/src/configuration-reference.md` ([`reference_markdown`]) come from it; unit tests check it
//! against the serde schema both ways (every field has an entry, every entry is a field) and the kinds
//! against [`crate::config::ConfigFile::parse`].
//!
//! The defaults are the `paper` preset's for the cart-pole keys (a preset may give others: the commented
//! `nmp-ilc config --preset NAME` shows its values); the ranges are those the resolution and validation check.
//!
//! This module is the facade; its submodules are layered without import cycles (`scripts/module-graph`):
//! `kind` (the types) <- `plant`, `sections` (the tables' lists) <- `table` ([`KEYS`], the look-ups) <-
//! `markdown` (the reference). The key table needs only `nmp_ilc`; its tests read the schema.

mod kind;
mod markdown;
mod plant;
mod sections;
mod table;
#[cfg(test)]
mod tests;

pub use kind::{
    ANY, CART_POLE, CART_POLE_MODEL, ConfigKey, ConfigTable, EQUATIONS, EQUATIONS_MODEL, EXTERNAL, PlantKind,
    SIMULATED, ValueKind,
};
pub use markdown::{REFERENCE_PATH, reference_markdown};
pub use table::{KEYS, TABLES, comment, commented_line, key, keys_of, law_comment};
