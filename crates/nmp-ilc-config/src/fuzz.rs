//! The config fuzz harness (issue 9, part 4): configs generated from the config grammar, every key with valid
//! and mutated values (types, lengths, NaN, inf, 0, negatives, 1e+-300), unknown and duplicate keys, broken
//! syntax and non-UTF-8 bytes, loaded and designed in process as `--config` does. Asserted: no panic, no case
//! longer than a bound, every rejection names a key (or the line of a syntax error), every accepted config
//! designs finite gains.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::config::{self, Setup};

/// How many configs `fuzz_configs_load_and_design_or_name_a_key` generates.
const CASES: usize = 100_000;
/// The bound on one case (load and design; a hang fails the test instead of stalling it).
const CASE_BOUND: Duration = Duration::from_secs(10);

/// splitmix64: a small deterministic generator (no dependency, the same cases on every machine).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 <= p
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// What a key takes.
#[derive(Clone, Copy)]
enum Kind {
    Float(&'static [&'static str]),
    Int(&'static [&'static str]),
    Str(&'static [&'static str]),
    Floats(usize),
    Names,
    Exprs,
    Expr,
    Matrix,
    Params,
    Poles,
}

use Kind::*;

const POSITIVE: &[&str] = &["1.0", "0.5", "2.0", "10.0", "0.352", "1.378", "0.051", "9.81", "3"];
const SMALL: &[&str] = &["0.0", "0.1", "0.5", "0.05", "1.0"];
const RATE: &[&str] = &["10.0", "5.0", "20.0", "2.0", "12.5"];
const NAMES: &[&str] = &["\"x\"", "\"theta\"", "\"v\"", "\"a b\"", "\"u\"", "\"t\"", "\"sin\"", "\"\""];
const EXPRS: &[&str] = &[
    "\"x\"",
    "\"u\"",
    "\"v\"",
    "\"x + u\"",
    "\"-x + 2*v + u\"",
    "\"sin(x) + u\"",
    "\"1/0\"",
    "\"sqrt(-1)\"",
    "\"x +\"",
    "\"foo(x)\"",
    "\"u*0\"",
    "\"0\"",
    "\"1\"",
    "\"t\"",
    "\"x^1e308\"",
    "\"exp(1000*x)\"",
    "\"((((x\"",
    "\"\"",
    "\"m_c + m_p\"",
    "\"k*x + u\"",
];

/// The config grammar: every key of every section, with what it takes.
const GRAMMAR: &[(&str, &str, Kind)] = &[
    ("plant", "cart_mass_kg", Float(POSITIVE)),
    ("plant", "pendulum_mass_kg", Float(POSITIVE)),
    ("plant", "gravity_m_s2", Float(POSITIVE)),
    ("plant", "pendulum_length_m", Float(POSITIVE)),
    ("plant", "initial_state", Floats(4)),
    ("plant", "disturbance_amplitude_n", Float(SMALL)),
    ("plant", "disturbance_frequency_hz", Float(POSITIVE)),
    ("plant", "coulomb_friction_n", Float(SMALL)),
    ("plant", "viscous_friction_n_s_per_m", Float(SMALL)),
    ("plant", "coulomb_smoothing_m_s", Float(SMALL)),
    ("plant", "friction_model", Str(&["\"switched\"", "\"sampled\""])),
    ("plant", "model", Str(&["\"cart-pole\"", "\"equations\"", "\"external\""])),
    ("plant", "command", Str(&["[\"python3\", \"plant.py\"]", "[]", "[\"\"]", "\"python3\""])),
    ("plant", "connect", Str(&["\"127.0.0.1:5000\"", "\"nohost\"", "\"\""])),
    ("plant", "timeout_s", Float(POSITIVE)),
    ("plant", "protocol", Int(&["1", "2", "0", "3"])),
    (
        "plant",
        "coulomb_friction",
        Str(&[
            "{ coordinate = \"x\", level = 0.5 }",
            "{ coordinate = \"nope\", level = 0.5 }",
            "{ coordinate = \"x\", level = -1.0 }",
            "{ coordinate = \"x\" }",
        ]),
    ),
    ("plant", "coordinates", Names),
    ("plant", "velocities", Names),
    ("plant", "states", Names),
    ("plant", "derivatives", Exprs),
    ("plant", "parameters", Params),
    ("plant", "mass_matrix", Matrix),
    ("plant", "forces", Exprs),
    ("plant", "disturbance", Exprs),
    ("plant", "output", Expr),
    ("plant", "output_unit", Str(&["\"m\"", "\"\"", "\"rad\""])),
    ("plant", "input_unit", Str(&["\"N\"", "\"V\""])),
    ("plant", "excursion", Exprs),
    ("plant", "equilibrium_state", Floats(2)),
    ("plant", "equilibrium_input", Float(SMALL)),
    ("model", "cart_mass_kg", Float(POSITIVE)),
    ("model", "pendulum_mass_kg", Float(POSITIVE)),
    ("model", "gravity_m_s2", Float(POSITIVE)),
    ("model", "pendulum_length_m", Float(POSITIVE)),
    ("model", "parameters", Params),
    ("model", "coordinates", Names),
    ("model", "velocities", Names),
    ("model", "states", Names),
    ("model", "derivatives", Exprs),
    ("model", "mass_matrix", Matrix),
    ("model", "forces", Exprs),
    ("model", "output", Expr),
    ("controller", "c0", Float(RATE)),
    ("controller", "rho", Float(RATE)),
    ("controller", "learning_gain", Float(&["-8.0", "-1.0", "-0.4355", "-20.0", "-4"])),
    ("controller", "wait_periods", Int(&["2", "0", "1", "5"])),
    (
        "controller",
        "law",
        Str(&[
            "\"none\"",
            "\"naive\"",
            "\"paper\"",
            "\"model-inverse\"",
            "\"harmonic-inverse\"",
            "\"harmonic-newton\"",
            "\"norm-optimal\"",
            "\"gradient\"",
            "\"q-filtered\"",
            "\"model-free\"",
            "\"fastest\"",
        ]),
    ),
    ("controller", "initial_feedforward", Str(&["\"zero\"", "\"inverse\"", "\"model-inverse\""])),
    ("controller", "gamma", Float(&["0.5", "1.0", "0.1"])),
    ("controller", "max_harmonic", Int(&["10", "1", "200", "999"])),
    ("controller", "regularization", Float(SMALL)),
    ("controller", "forgetting", Float(SMALL)),
    ("controller", "max_step_ratio", Float(POSITIVE)),
    ("controller", "backtracking", Float(SMALL)),
    ("controller", "nominal_map", Str(&["\"continuous\"", "\"sampled\"", "\"other\""])),
    ("controller", "weight", Float(SMALL)),
    ("controller", "order", Int(&["4", "1", "8", "0"])),
    ("controller", "cutoff_hz", Float(POSITIVE)),
    ("controller", "perturbation_scale", Float(SMALL)),
    ("controller", "output_poles", Poles),
    ("reference", "shape", Str(&["\"s-curve\"", "\"quintic\"", "\"cubic\"", "\"sine\"", "\"square\""])),
    ("reference", "period_s", Float(&["2.0", "1.0", "0.5", "4"])),
    ("reference", "peak_to_peak_m", Float(SMALL)),
    ("reference", "peak_to_peak", Float(SMALL)),
    ("reference", "transition_s", Float(&["0.5", "0.25", "0.1", "0.01"])),
    ("simulation", "step_s", Float(&["0.001", "0.002", "0.01", "0.005"])),
    ("simulation", "substeps", Int(&["1", "2", "8"])),
    ("simulation", "iterations", Int(&["30", "1", "2"])),
    ("simulation", "max_angle_rad", Float(POSITIVE)),
    ("simulation", "max_excursion", Float(POSITIVE)),
    ("simulation", "stop_below_m", Float(&["1e-3", "1e-4", "0.0"])),
    ("robustness", "parameters", Str(&["[\"m_c\", \"m_p\", \"l\"]", "[\"k\"]", "[]", "[\"l\", \"l\"]"])),
    ("robustness", "spread", Float(&["0.3", "0.1", "0.9"])),
];

/// Values that are wrong for most keys: types, specials, extremes.
const JUNK: &[&str] = &[
    "nan",
    "+inf",
    "-inf",
    "0",
    "0.0",
    "-0.0",
    "-1",
    "-1.5",
    "1e300",
    "-1e300",
    "1e-300",
    "-1e-300",
    "1.7976931348623157e308",
    "5e-324",
    "9223372036854775807",
    "-9223372036854775808",
    "\"x\"",
    "\"\"",
    "true",
    "[]",
    "[1.0]",
    "[1.0, 2.0, 3.0, 4.0, 5.0]",
    "[0.1, 0.2, 0.3, 0.4, \"x\", {a = 1}]",
    "[nan, inf, 0.0, 1.0]",
    "{a = 1}",
    "{}",
    "1979-05-27T07:32:00Z",
    "[[1.0]]",
    "[[\"x\"], [\"y\", \"z\"]]",
    "{ m_c = nan, l = 1e308 }",
    "{ \"\" = 1.0 }",
];

/// A valid-looking value of `kind` (it may still be wrong in context).
fn valid(kind: Kind, r: &mut Rng) -> String {
    match kind {
        Float(v) | Int(v) | Str(v) => r.pick(v).to_string(),
        Floats(n) => {
            let n = if r.chance(0.7) { n } else { r.below(7) };
            list((0..n).map(|_| r.pick(&["0.0", "0.1", "-0.13", "0.2", "1.0"]).to_string()))
        }
        Names => {
            let n = 1 + r.below(3);
            list((0..n).map(|_| r.pick(NAMES).to_string()))
        }
        Exprs => {
            let n = 1 + r.below(3);
            list((0..n).map(|_| r.pick(EXPRS).to_string()))
        }
        Expr => r.pick(EXPRS).to_string(),
        Matrix => {
            let n = 1 + r.below(3);
            list((0..n).map(|_| list((0..n).map(|_| r.pick(EXPRS).to_string()))))
        }
        Params => {
            let n = r.below(4);
            let names = ["m_c", "m_p", "l", "g", "k", "x", "u", "t"];
            let items: Vec<String> = (0..n)
                .map(|_| format!("{} = {}", r.pick(&names), r.pick(&["1.0", "0.5", "9.81", "2", "-1.0"])))
                .collect();
            format!("{{ {} }}", items.join(", "))
        }
        Poles => {
            let n = r.below(4);
            list((0..n).map(|_| r.pick(&["-10.0", "-5", "[-3.0, 4.0]", "[-3.0, -4.0]", "-1e-3"]).to_string()))
        }
    }
}

/// A mutated value of `kind`: junk of any type, or the kind's own shape with bad content.
fn mutated(kind: Kind, r: &mut Rng) -> String {
    match (kind, r.below(4)) {
        (Floats(_), 0) => {
            let n = *r.pick(&[0usize, 1, 3, 5, 1000]);
            list((0..n).map(|_| r.pick(JUNK).to_string()))
        }
        (Names | Exprs, 0) => {
            let n = *r.pick(&[0usize, 1, 65, 1000]);
            list((0..n).map(|i| format!("\"x{i}\"")))
        }
        (Expr | Exprs, 1) => {
            let depth = *r.pick(&[50usize, 199, 201, 5000]);
            let deep = format!("\"{}x{}\"", "(".repeat(depth), ")".repeat(depth));
            if matches!(kind, Exprs) { list([deep]) } else { deep }
        }
        (Expr | Exprs, 2) => {
            let long = format!("\"{}x\"", "x+".repeat(*r.pick(&[100usize, 6000])));
            if matches!(kind, Exprs) { list([long]) } else { long }
        }
        (Params, 0) => {
            let n = *r.pick(&[1usize, 300]);
            format!("{{ {} }}", (0..n).map(|i| format!("p{i} = {}", r.pick(JUNK))).collect::<Vec<_>>().join(", "))
        }
        (Poles, 0) => list((0..1 + r.below(3)).map(|_| r.pick(JUNK).to_string())),
        (Matrix, 0) => list((0..1 + r.below(3)).map(|_| r.pick(JUNK).to_string())),
        _ => r.pick(JUNK).to_string(),
    }
}

fn list(items: impl IntoIterator<Item = String>) -> String {
    format!("[{}]", items.into_iter().collect::<Vec<_>>().join(", "))
}

/// A complete equations plant, as a starting text for the equations keys.
const EQUATIONS_PLANT: &str = "[plant]\nmodel = \"equations\"\nstates = [\"x\", \"v\"]\nderivatives = [\"v\", \"k*x + u\"]\n\
parameters = { k = 1.0 }\noutput = \"x - v\"\ninitial_state = [0.0, 0.0]\n";

const BASES: &[&str] = &["paper", "paper-fig9", "cart-pole-equations", "furuta", "double-cart-pole"];

/// One generated case: the base preset and the config bytes.
fn case(seed: u64) -> (&'static str, Vec<u8>) {
    let mut r = Rng(seed);
    let base = *r.pick(BASES);
    let mut sections: Vec<(&str, Vec<String>)> =
        ["plant", "model", "controller", "reference", "simulation", "robustness"]
            .iter()
            .map(|s| (*s, vec![]))
            .collect();
    let mut prefix = String::new();
    if r.chance(0.15) {
        prefix = EQUATIONS_PLANT.replacen("[plant]\n", "", 1);
    }
    for _ in 0..1 + r.below(4) {
        let (section, key, kind) = *r.pick(GRAMMAR);
        let value = if r.chance(0.7) { valid(kind, &mut r) } else { mutated(kind, &mut r) };
        let s = sections.iter_mut().find(|s| s.0 == section).expect("a section of the grammar");
        s.1.push(format!("{key} = {value}"));
    }
    if r.chance(0.05) {
        let i = r.below(sections.len());
        sections[i].1.push(format!("{} = 1.0", r.pick(&["no_such_key", "cart_mass", "Rho", "c 0"])));
    }
    let mut text = String::new();
    for (name, lines) in &sections {
        if lines.is_empty() && (*name != "plant" || prefix.is_empty()) {
            continue;
        }
        text.push_str(&format!("[{name}]\n"));
        if *name == "plant" {
            text.push_str(&prefix);
        }
        for l in lines {
            text.push_str(l);
            text.push('\n');
        }
    }
    if r.chance(0.03) {
        let extra: &[&str] = &["[nope]\nx = 1\n", "[plant]\ncart_mass_kg = 1.0\n", "top_level = 1\n"];
        let extra = *r.pick(extra);
        text.push_str(extra);
    }
    let mut bytes = text.into_bytes();
    match r.below(40) {
        // A duplicate line (a duplicate key, or a duplicate table header).
        0 | 1 if !bytes.is_empty() => {
            let text = String::from_utf8(bytes).expect("generated as UTF-8");
            let lines: Vec<&str> = text.lines().collect();
            let i = r.below(lines.len());
            let mut out: Vec<&str> = lines.clone();
            out.insert(i, lines[i]);
            bytes = (out.join("\n") + "\n").into_bytes();
        }
        // Broken syntax: truncated, or a stray character.
        2 if !bytes.is_empty() => bytes.truncate(r.below(bytes.len())),
        3 if !bytes.is_empty() => {
            let at = r.below(bytes.len());
            bytes.insert(at, *r.pick(b"[]\"={}\n,#'\\"));
        }
        // Non-UTF-8.
        4 if !bytes.is_empty() => {
            let at = r.below(bytes.len());
            bytes[at] = *r.pick(&[0xff, 0xfe, 0xc3, 0x80]);
        }
        _ => {}
    }
    (base, bytes)
}

/// Every name a message may cite: keys and sections of the grammar and the generated unknown keys.
fn names_a_key(message: &str) -> bool {
    GRAMMAR.iter().any(|(s, k, _)| {
        [format!("[{s}] {k}"), format!("{s}.{k}"), format!("`{k}`"), format!("{k} ="), format!("{k}:")]
            .iter()
            .any(|form| message.contains(form.as_str()))
    }) || ["no_such_key", "cart_mass", "Rho", "c 0", "nope", "top_level", "line ", "UTF-8"]
        .iter()
        .any(|n| message.contains(n))
}

/// Whether `message` holds a run of more than 24 digits (a number printed in full, not in short form).
fn long_number(message: &str) -> bool {
    message.split(|c: char| !c.is_ascii_digit()).any(|run| run.len() > 24)
}

/// Loads and designs one case: `Ok(None)` accepted with finite gains, `Ok(Some(message))` rejected.
fn check(base: &Setup, bytes: &[u8]) -> Result<Option<String>, String> {
    let setup = match config::load_bytes(bytes, "fuzz.toml", base) {
        Ok(s) => s,
        Err(e) => return Ok(Some(e.message())),
    };
    let gains: Vec<f64> = match setup.one_experiment() {
        Ok(g) => {
            let c = g.controller().map_err(|e| format!("accepted, but the controller fails: {e}"))?;
            c.design().gain().iter().copied().collect()
        }
        Err(e) => return Err(format!("accepted, but the plant fails: {}", e.message())),
    };
    if gains.iter().all(|k| k.is_finite()) { Ok(None) } else { Err(format!("accepted with gains {gains:?}")) }
}

/// The case a worker is on and when it started it (None: done).
type Running = Option<(usize, Instant)>;

/// Runs `cases` generated cases on `workers` threads, a watchdog checking that no case exceeds the bound.
fn fuzz(cases: usize, seed0: u64) -> (usize, usize, Duration) {
    let bases: Arc<Vec<(&'static str, Setup)>> =
        Arc::new(BASES.iter().map(|b| (*b, config::preset(b).expect("the presets load"))).collect());
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).clamp(1, 8);
    let next = Arc::new(AtomicUsize::new(0));
    let current: Arc<Mutex<Vec<Running>>> = Arc::new(Mutex::new(vec![None; workers]));
    let failures: Arc<Mutex<Vec<String>>> = Arc::new(Mutex::new(Vec::new()));
    let rejected = Arc::new(AtomicUsize::new(0));
    let start = Instant::now();
    let handles: Vec<_> = (0..workers)
        .map(|w| {
            let (bases, next, current, failures, rejected) =
                (bases.clone(), next.clone(), current.clone(), failures.clone(), rejected.clone());
            std::thread::spawn(move || {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= cases {
                        current.lock().unwrap()[w] = None;
                        return;
                    }
                    current.lock().unwrap()[w] = Some((i, Instant::now()));
                    let (base_name, bytes) = case(seed0 + i as u64);
                    let base = &bases.iter().find(|b| b.0 == base_name).expect("a base").1;
                    let text = String::from_utf8_lossy(&bytes).into_owned();
                    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(base, &bytes))) {
                        Ok(Ok(None)) => {}
                        Ok(Ok(Some(message))) => {
                            rejected.fetch_add(1, Ordering::Relaxed);
                            if !names_a_key(&message) {
                                failures.lock().unwrap().push(format!(
                                    "case {i} (base {base_name}): the rejection names no key: {message}\n{text}"
                                ));
                            }
                            if long_number(&message) {
                                failures.lock().unwrap().push(format!(
                                    "case {i} (base {base_name}): a number not in short form: {message}\n{text}"
                                ));
                            }
                        }
                        Ok(Err(e)) => {
                            failures.lock().unwrap().push(format!("case {i} (base {base_name}): {e}\n{text}"))
                        }
                        Err(_) => {
                            failures.lock().unwrap().push(format!("case {i} (base {base_name}): panicked\n{text}"))
                        }
                    }
                }
            })
        })
        .collect();
    loop {
        std::thread::sleep(Duration::from_millis(50));
        let slow = current.lock().unwrap().iter().flatten().find(|(_, t)| t.elapsed() > CASE_BOUND).copied();
        if let Some((i, _)) = slow {
            let (base, bytes) = case(seed0 + i as u64);
            panic!("case {i} (base {base}) did not finish within {CASE_BOUND:?}:\n{}", String::from_utf8_lossy(&bytes));
        }
        if handles.iter().all(|h| h.is_finished()) {
            break;
        }
    }
    for h in handles {
        h.join().expect("the workers catch panics");
    }
    let failures = failures.lock().unwrap();
    // One example per kind of failure (the message's first 60 characters), each cut short.
    let mut kinds = std::collections::BTreeMap::new();
    for f in failures.iter() {
        let head: String = f.split_once(": ").map_or(f.as_str(), |p| p.1).chars().take(60).collect();
        kinds.entry(head).or_insert_with(|| f.chars().take(700).collect::<String>());
    }
    assert!(
        failures.is_empty(),
        "{} of {cases} cases failed, {} kinds:\n{}",
        failures.len(),
        kinds.len(),
        kinds.values().take(15).cloned().collect::<Vec<_>>().join("\n---\n")
    );
    (cases, rejected.load(Ordering::Relaxed), start.elapsed())
}

#[test]
fn fuzz_configs_load_and_design_or_name_a_key() {
    // The panics the workers catch are reported as failures, not printed one by one.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let result = std::panic::catch_unwind(|| fuzz(CASES, 0x5eed_0000));
    std::panic::set_hook(hook);
    let (cases, rejected, elapsed) = result.unwrap_or_else(|e| {
        let text = e.downcast_ref::<String>().cloned().or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()));
        panic!("{}", text.unwrap_or_default())
    });
    eprintln!("fuzz: {cases} configs, {rejected} rejected, {} accepted, in {elapsed:.2?}", cases - rejected);
    assert!(rejected > cases / 10 && rejected < cases, "a mix of accepted and rejected configs: {rejected}");
}

#[test]
fn generated_cases_cover_every_key_and_every_mutation() {
    let mut seen = vec![false; GRAMMAR.len()];
    let (mut non_utf8, mut duplicates) = (0, 0);
    for i in 0..20_000u64 {
        let (_, bytes) = case(0x5eed_0000 + i);
        let Ok(text) = String::from_utf8(bytes) else {
            non_utf8 += 1;
            continue;
        };
        let mut section = "";
        let mut keys = std::collections::HashSet::new();
        for line in text.lines() {
            if let Some(s) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                section = GRAMMAR.iter().find(|g| g.0 == s).map_or("", |g| g.0);
                continue;
            }
            let key = line.split(" = ").next().unwrap_or("");
            if !keys.insert((section, key)) {
                duplicates += 1;
            }
            if let Some(j) = GRAMMAR.iter().position(|g| g.0 == section && g.1 == key) {
                seen[j] = true;
            }
        }
    }
    let missing: Vec<_> = GRAMMAR.iter().zip(&seen).filter(|(_, s)| !**s).map(|(g, _)| (g.0, g.1)).collect();
    assert!(missing.is_empty(), "keys never generated: {missing:?}");
    assert!(non_utf8 > 100 && duplicates > 100, "non-UTF-8 {non_utf8}, duplicates {duplicates}");
}
