//! The key table against the serde schema (both ways), the parser (each kind), the resolution (the plants a
//! key applies to), the `paper` preset (the defaults) and `docs/book/src/configuration-reference.md` (the reference).

use std::collections::BTreeMap;
use std::fmt;

use nmp_ilc::{KeyKind, LawSpec, ReferenceShape};
use serde::de::{DeserializeOwned, Visitor};

use super::*;
use crate::config::schema::{
    ConfigFile, ControllerSection, CoulombFrictionSection, ModelSection, OutputReferenceSection, PlantSection,
    ReferenceSection, RigSection, RobustnessSection, SimulationSection,
};
use crate::config::{Setup, preset};

/// The field names serde knows for the struct `T`, without a value: its derived `Deserialize` calls
/// `deserialize_struct(name, FIELDS, visitor)` with every field's name (not the `#[serde(alias)]` names), so
/// a deserializer that records `FIELDS` and stops with an error reads them. This is serde_aux's
/// `serde_introspect` trick, written here rather than taken as a dependency for one test.
fn fields<T: DeserializeOwned>() -> &'static [&'static str] {
    struct Recorder<'a>(&'a mut Option<&'static [&'static str]>);

    #[derive(Debug)]
    struct Stop;

    impl fmt::Display for Stop {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("introspection stops at the struct")
        }
    }

    impl std::error::Error for Stop {}

    impl serde::de::Error for Stop {
        fn custom<M: fmt::Display>(_: M) -> Self {
            Stop
        }
    }

    impl<'de> serde::Deserializer<'de> for Recorder<'_> {
        type Error = Stop;

        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
            Err(Stop)
        }

        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _name: &'static str,
            fields: &'static [&'static str],
            _visitor: V,
        ) -> Result<V::Value, Stop> {
            *self.0 = Some(fields);
            Err(Stop)
        }

        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit
            unit_struct newtype_struct seq tuple tuple_struct map enum identifier ignored_any
        }
    }

    let mut out = None;
    let _ = T::deserialize(Recorder(&mut out));
    out.expect("a struct deserialized with deserialize_struct")
}

/// Every table of [`TABLES`] and its section's serde field names.
fn schema() -> Vec<(&'static str, &'static [&'static str])> {
    vec![
        ("plant", fields::<PlantSection>()),
        ("plant.coulomb_friction", fields::<CoulombFrictionSection>()),
        ("model", fields::<ModelSection>()),
        ("controller", fields::<ControllerSection>()),
        ("reference", fields::<ReferenceSection>()),
        ("reference.outputs.NAME", fields::<OutputReferenceSection>()),
        ("simulation", fields::<SimulationSection>()),
        ("robustness", fields::<RobustnessSection>()),
        ("rig", fields::<RigSection>()),
    ]
}

#[test]
fn the_introspection_reads_a_structs_fields() {
    assert_eq!(fields::<CoulombFrictionSection>(), ["coordinate", "level"]);
    assert_eq!(fields::<RobustnessSection>(), ["parameters", "spread"]);
}

#[test]
fn every_schema_field_has_an_entry_and_every_entry_is_a_field() {
    let tables: Vec<&str> = TABLES.iter().map(|t| t.name).collect();
    let schema = schema();
    assert_eq!(schema.iter().map(|s| s.0).collect::<Vec<_>>(), tables, "one schema struct per table");
    let top: Vec<&str> = tables.iter().copied().filter(|t| !t.contains('.')).collect();
    assert_eq!(fields::<ConfigFile>(), top, "the file's tables");
    for (table, names) in &schema {
        for name in names.iter() {
            assert!(key(table, name).is_some(), "[{table}] {name} is a schema field without a table entry");
        }
        for k in keys_of(table) {
            let alias = k.alias_of.is_some();
            assert!(names.contains(&k.name) || alias, "[{table}] {} is in the table but not a schema field", k.name);
            if let Some(of) = k.alias_of {
                assert!(names.contains(&of), "[{table}] {}: its alias target {of} is not a field", k.name);
            }
        }
        let entries: Vec<&str> = keys_of(table).map(|k| k.name).collect();
        let mut unique = entries.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), entries.len(), "[{table}]: a key listed twice");
    }
    assert!(KEYS.iter().all(|k| tables.contains(&k.table)), "every entry's table is in TABLES");
    // The nested tables are those their parents' kinds name.
    for k in KEYS {
        if let ValueKind::Table(t) | ValueKind::Tables(t) = k.kind {
            assert!(keys_of(t).next().is_some(), "[{}] {}: the nested table {t} has no keys", k.table, k.name);
            assert!(t.starts_with(&format!("{}.{}", k.table, k.name)), "{t} is nested in [{}] {}", k.table, k.name);
        }
    }
}

/// The base setup of each plant kind (external: over a cart-pole and over an equations model).
fn bases() -> Vec<(PlantKind, &'static str)> {
    vec![
        (PlantKind::CartPole, "paper"),
        (PlantKind::Equations, "furuta"),
        (PlantKind::External, "paper"),
        (PlantKind::External, "furuta"),
    ]
}

/// A config giving `[table] name = value` (a nested table's key inside its parent's table).
fn toml_with(table: &str, name: &str, value: &str, extra_plant: &str) -> String {
    let (header, line) = match table {
        "plant.coulomb_friction" => ("plant".to_string(), format!("coulomb_friction = {{ {name} = {value} }}")),
        "reference.outputs.NAME" => ("reference.outputs.theta".to_string(), format!("{name} = {value}")),
        t => (t.to_string(), format!("{name} = {value}")),
    };
    let mut sections: BTreeMap<String, Vec<String>> = BTreeMap::new();
    if !extra_plant.is_empty() {
        sections.entry("plant".into()).or_default().push(extra_plant.to_string());
    }
    sections.entry(header).or_default().push(line);
    sections.iter().map(|(t, lines)| format!("[{t}]\n{}\n", lines.join("\n"))).collect()
}

/// The kind of a law key (its first description's).
fn law_kind(name: &str) -> ValueKind {
    let k = LawSpec::all_keys().into_iter().find(|k| k.name == name).expect("a law key");
    match k.kind {
        KeyKind::Real => ValueKind::Real,
        KeyKind::Count => ValueKind::Integer,
        KeyKind::Choice(names) => ValueKind::Choice(names),
    }
}

/// Values of `kind` the parser takes.
fn examples(kind: ValueKind, name: &str) -> Vec<String> {
    match kind {
        ValueKind::Real => vec!["0.5".into(), "2".into()],
        ValueKind::Integer => vec!["2".into()],
        ValueKind::Text => vec!["\"x\"".into()],
        ValueKind::Choice(names) => names.iter().map(|n| format!("{n:?}")).collect(),
        // A file parses whatever it names (it is read when the config is applied).
        ValueKind::ChoiceOrFile(names) => {
            names.iter().map(|n| format!("{n:?}")).chain(["{ file = \"v.csv\" }".to_string()]).collect()
        }
        ValueKind::Reals => vec!["[0.0, 1.5]".into(), "[]".into()],
        ValueKind::Texts => vec!["[\"x\", \"y\"]".into()],
        ValueKind::TextRows => vec!["[[\"1\", \"0\"], [\"0\", \"1\"]]".into()],
        ValueKind::RealTable => vec!["{ a = 1.0, b = 2 }".into()],
        ValueKind::RealOrReals => vec!["1.0".into(), "[1.0, 0.0]".into()],
        ValueKind::Poles => vec!["[-2.0, [-3.0, 4.0], [-3.0, -4.0]]".into(), "{ x = [-2.0], y = [-2.0] }".into()],
        ValueKind::Table(_) => vec!["{ coordinate = \"alpha\", level = 0.5 }".into()],
        ValueKind::Tables(_) => vec!["{ theta = { delay_s = 1.0 } }".into()],
        ValueKind::Law => examples(law_kind(name), name),
    }
}

/// A value of another kind than `kind` (None: every TOML value parses).
fn wrong(kind: ValueKind, name: &str) -> &'static str {
    match kind {
        ValueKind::Real | ValueKind::RealOrReals => "\"x\"",
        ValueKind::Integer => "1.5",
        ValueKind::Text | ValueKind::Choice(_) | ValueKind::ChoiceOrFile(_) => "1.0",
        ValueKind::Table(_) | ValueKind::Tables(_) => "1.0",
        ValueKind::Reals | ValueKind::Texts | ValueKind::TextRows => "1.0",
        ValueKind::RealTable => "[1.0]",
        ValueKind::Poles => "\"x\"",
        ValueKind::Law => wrong(law_kind(name), name),
    }
}

/// The fields the schema types as `toml::Value` (any TOML value parses; resolution checks the shape).
const VALUE_TYPED: [&str; 2] = ["output_poles", "input_limit"];

#[test]
fn every_key_parses_with_a_value_of_its_kind_and_not_with_another() {
    for k in KEYS {
        for value in examples(k.kind, k.name) {
            let text = toml_with(k.table, k.name, &value, "");
            match ConfigFile::parse(&text, "test") {
                Ok(_) => {}
                // A nested table's example gives one of its keys: the others are missing, not unknown.
                Err(e) if k.table.contains('.') && e.to_string().contains("missing field") => {}
                Err(e) => panic!("[{}] {} = {value}: {}\n{text}", k.table, k.name, e.message()),
            }
        }
        let text = toml_with(k.table, k.name, wrong(k.kind, k.name), "");
        match ConfigFile::parse(&text, "test") {
            Ok(file) => {
                assert!(VALUE_TYPED.contains(&k.name), "[{}] {}: a wrong kind parses\n{text}", k.table, k.name);
                // Their shape is checked when the file is applied, naming the key.
                let base = preset(if k.name == "output_poles" { "pvtol" } else { "paper" }).unwrap();
                let e = file.apply(&base).map(|_| ()).unwrap_err().to_string();
                assert!(e.contains(k.name), "[{}] {}: {e}", k.table, k.name);
            }
            Err(e) => {
                let e = e.to_string();
                assert!(e.contains("invalid type") || e.contains("did not match"), "[{}] {}: {e}", k.table, k.name);
                assert!(e.contains(k.name) || k.table.contains('.'), "the error names the key: {e}");
            }
        }
    }
    // An unknown key is refused (the check above is not vacuous).
    let e = ConfigFile::parse("[plant]\nno_such_key = 1.0\n", "test").unwrap_err().to_string();
    assert!(e.contains("unknown field"), "{e}");
}

fn apply(text: &str, base: &str) -> crate::error::Result<Setup> {
    ConfigFile::parse(text, "test")?.apply(&preset(base)?)
}

#[test]
fn an_alias_is_its_keys_other_name_and_not_both() {
    for k in KEYS.iter().filter(|k| k.alias_of.is_some()) {
        let of = k.alias_of.unwrap();
        let base = if k.table == "reference.outputs.NAME" { "furuta" } else { "paper" };
        let by_alias = apply(&toml_with(k.table, k.name, "0.25", ""), base).unwrap();
        let by_name = apply(&toml_with(k.table, of, "0.25", ""), base).unwrap();
        assert_eq!(by_alias, by_name, "[{}] {} as {of}", k.table, k.name);
        assert_ne!(by_alias, preset(base).unwrap(), "[{}] {} changes the setup", k.table, k.name);
        let both = format!("{}{of} = 0.25\n", toml_with(k.table, k.name, "0.25", ""));
        let e = apply(&both, base).unwrap_err().to_string();
        // The resolution's message, or serde's for a #[serde(alias)].
        let refused = e.contains("alias") || e.contains("duplicate field");
        assert!(refused, "[{}] {} and {of} both given: {e}", k.table, k.name);
    }
}

/// Whether a message refuses a key for the plant kind.
fn refuses_for_kind(message: &str) -> bool {
    ["is a key of", "are keys of", "is not a key of", "is for equations plants", "are for equations plants"]
        .iter()
        .any(|m| message.contains(m))
}

/// In `[plant]`, `[model]`, `[controller]` and `[reference]` a key of another plant kind is refused (in
/// `[simulation]`, `[robustness]` and `[rig]` it is ignored).
#[test]
fn a_key_is_refused_for_the_plants_it_does_not_apply_to() {
    for k in KEYS.iter().filter(|k| ["plant", "model", "controller", "reference"].contains(&k.table)) {
        if k.kind == ValueKind::Law || k.name == "model" {
            continue;
        }
        let value = &examples(k.kind, k.name)[0];
        for (kind, base) in bases() {
            let extra = match kind {
                PlantKind::External if k.name == "command" => "model = \"external\"",
                PlantKind::External => "model = \"external\"\ncommand = [\"plant\"]",
                _ => "",
            };
            let result = apply(&toml_with(k.table, k.name, value, extra), base);
            let message = result.as_ref().err().map(|e| e.message()).unwrap_or_default();
            if k.applies_to.contains(&kind) {
                // An external plant takes the model keys of its nominal model's kind only (the base's).
                let external = kind == PlantKind::External;
                assert!(external || !refuses_for_kind(&message), "[{}] {} on {base}: {message}", k.table, k.name);
            } else {
                assert!(refuses_for_kind(&message), "[{}] {} is accepted on {base} ({kind:?})", k.table, k.name);
                let named = message.contains(k.name) || (k.table == "model" && message.contains("[model]"));
                assert!(named, "[{}] {}: {message}", k.table, k.name);
            }
        }
    }
}

#[test]
fn the_choices_and_law_keys_are_the_librarys() {
    let shapes: Vec<&str> = ReferenceShape::ALL.iter().map(|s| s.name()).collect();
    assert_eq!(sections::SHAPE_NAMES.to_vec(), shapes);
    let kinds: Vec<&str> = PlantKind::ALL.iter().map(|p| p.name()).collect();
    assert_eq!(key("plant", "model").unwrap().kind, ValueKind::Choice(&["cart-pole", "equations", "external"]));
    assert_eq!(kinds, ["cart-pole", "equations", "external"]);
    let law_keys: Vec<&str> = keys_of("controller").filter(|k| k.kind == ValueKind::Law).map(|k| k.name).collect();
    let mut described: Vec<&str> = LawSpec::all_keys().iter().map(|k| k.name).collect();
    let mut listed = law_keys.clone();
    described.sort_unstable();
    listed.sort_unstable();
    assert_eq!(listed, described, "the law keys of [controller] are LawSpec::DESCRIPTIONS'");
    for name in law_keys {
        assert!(!key("controller", name).unwrap().law_keys().is_empty(), "{name}");
    }
    assert!(key("controller", "c0").unwrap().law_keys().is_empty());
}

/// The unit a key's name ends with, longest suffix first.
const SUFFIX_UNITS: [(&str, &str); 9] = [
    ("_n_s_per_m", "N s/m"),
    ("_m_s2", "m/s^2"),
    ("_m_s", "m/s"),
    ("_kg", "kg"),
    ("_hz", "Hz"),
    ("_rad", "rad"),
    ("_n", "N"),
    ("_m", "m"),
    ("_s", "s"),
];

#[test]
fn every_entry_is_filled_in_and_its_unit_is_its_names() {
    for k in KEYS.iter().filter(|k| k.kind != ValueKind::Law) {
        let what = format!("[{}] {}", k.table, k.name);
        for (field, text) in [("doc", k.doc), ("default", k.default), ("range", k.range)] {
            assert!(!text.trim().is_empty(), "{what}: empty {field}");
        }
        assert!(!k.applies_to.is_empty(), "{what}: applies to nothing");
        assert!(!k.comment().contains('\n'), "{what}: the comment is one line");
        if let Some((_, unit)) = SUFFIX_UNITS.iter().find(|(suffix, _)| k.name.ends_with(suffix)) {
            let ok = k.unit == *unit
                || k.unit.starts_with(&format!("{unit} "))
                || k.unit.contains(&format!("({unit} for the cart-pole)"))
                // The cart-pole's names (peak_to_peak_m) where the unit is an equations plant's.
                || (!k.applies_to.contains(&PlantKind::CartPole) && k.unit.starts_with("the "));
            assert!(ok, "{what}: unit {:?}, the name says {unit}", k.unit);
        }
    }
}

/// The defaults that start with a plain value (before a ` (` or `; ` note) are the `paper` preset's, as its
/// commented TOML writes them; a law key's is its description's.
#[test]
fn the_plain_defaults_are_the_paper_presets() {
    let paper: toml::Table = toml::from_str(&crate::config::to_toml(&preset("paper").unwrap(), "paper")).unwrap();
    let mut compared = 0;
    for k in KEYS.iter().filter(|k| !k.table.contains('.')) {
        let Some(value) = paper.get(k.table).and_then(|t| t.get(k.name)) else { continue };
        let text = match k.law_keys().first() {
            Some((_, law_key)) => law_key.default,
            None => k.default,
        };
        let plain = text.split(" (").next().and_then(|t| t.split("; ").next()).unwrap_or(text);
        let default: Option<toml::Value> =
            toml::from_str::<toml::Table>(&format!("v = {plain}")).ok().and_then(|t| t.get("v").cloned());
        let Some(default) = default else { continue };
        let as_number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
        match (as_number(&default), as_number(value)) {
            (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-12 * b.abs(), "[{}] {}: {a} vs {b}", k.table, k.name),
            _ => assert_eq!(&default, value, "[{}] {}", k.table, k.name),
        }
        compared += 1;
    }
    assert!(compared >= 20, "only {compared} defaults compared");
    // The defaults outside the paper's TOML.
    assert_eq!(key("plant", "timeout_s").unwrap().default, crate::external::DEFAULT_TIMEOUT_S.to_string());
    assert_eq!(key("plant", "protocol").unwrap().default, crate::external::DEFAULT_PROTOCOL.to_string());
    let rig = nmp_ilc::rig::RigEffects::default();
    assert_eq!(key("rig", "seed").unwrap().default, rig.seed.to_string());
    assert_eq!(key("rig", "delay_samples").unwrap().default, rig.delay_samples.to_string());
    assert!(key("rig", "velocity_estimate").unwrap().default.contains(rig.velocity_estimate.name()));
}

#[test]
fn comments_are_the_doc_with_its_unit() {
    let c0 = comment("controller", "c0");
    assert!(c0.contains("y = c0 x_c + x_c' (4)") && c0.ends_with("[1/s]"), "{c0}");
    assert_eq!(comment("reference", "period_s"), "T, the period the learning repeats over [s]");
    let law = comment("controller", "law");
    assert!(
        law.starts_with(key("controller", "law").unwrap().doc) && law.contains("| \"harmonic-inverse\" |"),
        "{law}"
    );
    // A choice whose doc lists its names already is not repeated.
    let init = comment("controller", "initial_feedforward");
    assert_eq!(init.matches("\"model-inverse\"").count(), 1, "{init}");
    let rate = comment("controller", "learning_rate");
    assert!(rate.starts_with("kappa") && rate.contains("[1/s]") && rate.ends_with("(laws naive, paper)"), "{rate}");
    let gamma = comment("controller", "gamma");
    assert!(gamma.contains("harmonic-inverse") && gamma.contains("model-free"), "{gamma}");
    assert_eq!(comment("plant", "no_such_key"), "");
    assert_eq!(key("reference.outputs.y", "delay_s"), key("reference.outputs.NAME", "delay_s"));
    assert!(key("reference.outputs.y", "delay_s").is_some() && key("reference.outputs.", "delay_s").is_none());
    assert!(key("reference.outputs.a.b", "delay_s").is_none() && key("reference", "level").is_none());
    let alias = comment("simulation", "max_angle_rad");
    assert_eq!(
        alias,
        "the limit on the plant's excursion under its name before issue 17 (alias of max_excursion) [the \
         excursion's unit (rad for the cart-pole)]"
    );
    let law = law_comment("gradient", "gamma").unwrap();
    assert!(law.contains("[(unit of v / unit of e_y)^2]") && law.contains("default 1 / max |G|^2"), "{law}");
    assert_eq!(law_comment("paper", "gamma"), None);
    assert!(comment("controller", "weight").ends_with("(law norm-optimal)"));
    // The commented config output writes a law key's comment as law_comment does.
    let paper = crate::config::to_toml(&preset("paper").unwrap(), "paper");
    let rate = law_comment("paper", "learning_rate").unwrap();
    assert!(paper.lines().any(|l| l.starts_with("# learning_rate = ") && l.ends_with(&format!("# {rate}"))), "{paper}");
}

/// `docs/book/src/configuration-reference.md` is [`reference_markdown`]; `NMP_ILC_BLESS=1` writes it.
#[test]
fn the_docs_reference_is_generated_from_the_table() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(REFERENCE_PATH);
    let text = reference_markdown();
    if std::env::var("NMP_ILC_BLESS").is_ok_and(|v| v == "1") {
        std::fs::write(&path, &text).unwrap();
        return;
    }
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        on_disk == text,
        "{REFERENCE_PATH} is not the key table's reference: regenerate it with \
         `NMP_ILC_BLESS=1 cargo test -p nmp-ilc-config keys` and commit it"
    );
    for table in TABLES {
        assert!(text.contains(&format!("{}.", &table.doc[1..])), "{}", table.name);
    }
    for law in LawSpec::ALL_NAMES {
        assert!(text.contains(&format!("### `law = \"{law}\"`")), "{law}");
    }
}
