//! Unit tests of the law specs.
use super::*;

#[test]
fn the_descriptions_are_the_one_list_of_laws_and_keys() {
    assert_eq!(LawSpec::ALL_NAMES.len(), LawSpec::DESCRIPTIONS.len());
    for d in &LawSpec::DESCRIPTIONS {
        let spec = LawSpec::from_name(d.name).expect("every described law has a spec");
        assert_eq!(spec.name(), d.name);
        assert_eq!(spec.description(), d);
        let names: Vec<&str> = d.keys.iter().map(|k| k.name).collect();
        assert_eq!(LawSpec::keys_of(d.name).unwrap(), names.as_slice(), "{}", d.name);
        let values: Vec<&str> = spec.key_values().iter().map(|(k, _)| *k).collect();
        assert_eq!(values, names, "{}", d.name);
        assert!(spec.validate().is_ok(), "{}: defaults valid", d.name);
        // Defaults round-trip through from_keys.
        let given = spec.key_values();
        let back = LawSpec::from_keys(d.name, &|k| given.iter().find(|(n, _)| *n == k).and_then(|(_, v)| *v));
        assert_eq!(back.unwrap(), spec, "{}", d.name);
    }
    assert!(LawSpec::from_keys("fastest", &|_| None).is_err());
    let e = LawSpec::from_keys("norm-optimal", &|k| (k == "weight").then_some(KeyValue::Choice("x"))).unwrap_err();
    assert!(e.to_string().contains("weight"), "{e}");
    let keys: Vec<&str> = LawSpec::all_keys().iter().map(|k| k.name).collect();
    for k in ["gamma", "weight", "order", "cutoff_hz", "perturbation_scale", "nominal_map", "learning_gain"] {
        assert!(keys.contains(&k), "{k}");
    }
}
