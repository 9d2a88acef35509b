//! Issue 17's plant-neutral names against the folders written before them (`tests/data/names-before-17/`,
//! by the commit in its COMMIT): a config.toml with the old key names repeats its run, a sweep folder with the
//! old column names resumes and merges, and today's outputs carry the new names and the plant's units.

use std::path::{Path, PathBuf};

mod common;
use common::{run, text};
use nmp_ilc_config::names::{RENAMED_COLUMNS, current_header, current_name};

fn before(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/names-before-17").join(name)
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn p(d: &Path) -> &str {
    d.to_str().unwrap()
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&read(p)).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A CSV's header through the rename table, and its rows as text.
fn renamed_csv(text: &str) -> (Vec<String>, Vec<String>) {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    (current_header(&header), lines.map(str::to_string).collect())
}

/// No old name is left in a header (nor in summary.json's keys).
fn assert_no_old_name(what: &str, names: &[String]) {
    for name in names {
        assert!(RENAMED_COLUMNS.iter().all(|(old, _)| old != name), "{what}: the old name {name}");
        assert!(!name.starts_with("xe_rms_"), "{what}: the old per-output name {name}");
    }
}

/// The config.toml that the old version wrote (`peak_to_peak_m`, `max_angle_rad`) repeats its run: the same
/// iterations.csv (every value the same text, the columns renamed) and summary.json (keys renamed), and the
/// same run as the config with the new names.
#[test]
fn a_config_toml_with_the_old_key_names_repeats_its_run() {
    let tmp = tempfile::tempdir().unwrap();
    let old_config = read(&before("run/config.toml"));
    assert!(old_config.contains("\npeak_to_peak_m = ") && old_config.contains("\nmax_angle_rad = "));
    let new_config = old_config
        .replace("\npeak_to_peak_m = ", "\npeak_to_peak = ")
        .replace("\nmax_angle_rad = ", "\nmax_excursion = ");
    let mut outs = Vec::new();
    for (name, body) in [("old", &old_config), ("new", &new_config)] {
        // Named as the run was (summary.json's `preset` is the config file's name).
        std::fs::create_dir(tmp.path().join(name)).unwrap();
        let file = tmp.path().join(name).join("paper.toml");
        std::fs::write(&file, body).unwrap();
        let out = tmp.path().join(name).join("out");
        let o = run(&["run", "--config", p(&file), "--out", p(&out)]);
        assert!(o.status.success(), "{name}: {}", text(&o));
        outs.push(out);
    }
    let (was_header, was_rows) = renamed_csv(&read(&before("run/iterations.csv")));
    let iterations = read(&outs[0].join("iterations.csv"));
    let (now_header, now_rows) = renamed_csv(&iterations);
    assert_no_old_name("iterations.csv", &now_header);
    assert_eq!(now_header, was_header, "the old columns under their new names");
    assert_eq!(now_rows, was_rows, "the same values");
    assert_eq!(iterations, read(&outs[1].join("iterations.csv")), "old and new key names: the same run");

    let (was, now) = (json(&before("run/summary.json")), json(&outs[0].join("summary.json")));
    let keys: Vec<String> = now.as_object().unwrap().keys().cloned().collect();
    assert_no_old_name("summary.json", &keys);
    for (key, value) in was.as_object().unwrap() {
        if key == "compute_s" {
            continue;
        }
        assert_eq!(now.get(current_name(key).as_ref()), Some(value), "summary.json {key}");
    }
    // The run's own config.toml (written with today's names) repeats it too.
    let written = read(&outs[0].join("config.toml"));
    assert!(written.contains("\npeak_to_peak = ") && written.contains("\nmax_excursion = "), "{written}");
    assert!(!written.contains("peak_to_peak_m =") && !written.contains("max_angle_rad ="), "{written}");
    let again = tmp.path().join("again");
    let o = run(&["run", "--config", p(&outs[0].join("config.toml")), "--out", p(&again)]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(read(&again.join("iterations.csv")), iterations);
}

/// `nmp-ilc config` prints the plant-neutral keys (not their old names) for the cart-pole and an equations
/// plant.
#[test]
fn the_printed_config_uses_the_plant_neutral_keys() {
    for preset in ["paper", "furuta", "quadruple-tank"] {
        let o = run(&["config", "--preset", preset]);
        assert!(o.status.success(), "{preset}: {}", text(&o));
        let printed = String::from_utf8_lossy(&o.stdout);
        let key = |name: &str| printed.lines().any(|l| l.starts_with(&format!("{name} = ")));
        assert!(key("peak_to_peak") && key("max_excursion"), "{preset}: {printed}");
        assert!(!key("peak_to_peak_m") && !key("max_angle_rad"), "{preset}: {printed}");
    }
}

/// summary.json's `units`: the cart-pole's m, m/s, rad, N; an equations plant's declared output and input
/// units (none for what it does not declare).
#[test]
fn summary_json_names_the_plants_units() {
    let tmp = tempfile::tempdir().unwrap();
    for (preset, units) in [
        ("paper", serde_json::json!({"error": "m", "redefined_error": "m/s", "excursion": "rad", "input": "N"})),
        ("furuta", serde_json::json!({"error": "rad", "input": "V"})),
        ("quadruple-tank", serde_json::json!({"error": "cm", "input": "V"})),
        ("pvtol", serde_json::json!({})),
    ] {
        let out = tmp.path().join(preset);
        let o = run(&["run", "--preset", preset, "--iterations", "1", "--out", p(&out)]);
        assert!(o.status.success(), "{preset}: {}", text(&o));
        let summary = json(&out.join("summary.json"));
        assert_eq!(summary["units"], units, "{preset}");
        if preset == "quadruple-tank" {
            let (header, _) = renamed_csv(&read(&out.join("iterations.csv")));
            assert!(header.contains(&"error_rms_h1".to_string()) && header.contains(&"error_rms_h2".to_string()));
        }
    }
}

/// The two shards the old version wrote (`sweep --preset paper --samples 6 --seed 3 --shard I/2`).
const SWEEP: [&str; 9] = ["sweep", "--preset", "paper", "--samples", "6", "--seed", "3", "--threads", "1"];

fn sweep_shard(shard: &str, out: &Path) {
    let o = run(&[&SWEEP[..], &["--shard", shard, "--out", p(out)]].concat());
    assert!(o.status.success(), "{}", text(&o));
}

fn copy_folder(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for name in ["sweep.json", "samples.csv", ".nmp-ilc-manifest"] {
        std::fs::copy(from.join(name), to.join(name)).unwrap();
    }
}

/// `sweep --resume` continues a folder with the old column names (`final_xe_rms_m`, ...) and the old
/// config_toml in its sweep.json: the rows kept, the rest run, the result that of an uninterrupted run.
#[test]
fn sweep_resumes_a_folder_with_the_old_column_names() {
    let tmp = tempfile::tempdir().unwrap();
    let old = tmp.path().join("old");
    copy_folder(&before("sweep-s1"), &old);
    let samples = read(&old.join("samples.csv"));
    assert!(samples.starts_with("sample,") && samples.contains(",final_xe_rms_m,min_xe_rms_m,"), "{samples}");
    // Interrupted after its first sample.
    let kept: Vec<&str> = samples.lines().take(2).collect();
    std::fs::write(old.join("samples.csv"), format!("{}\n", kept.join("\n"))).unwrap();
    let o = run(&[&SWEEP[..], &["--shard", "1/2", "--resume", p(&old)]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let fresh = tmp.path().join("fresh");
    sweep_shard("1/2", &fresh);
    let resumed = read(&old.join("samples.csv"));
    assert_eq!(resumed, read(&fresh.join("samples.csv")), "resumed = uninterrupted, under the new names");
    assert!(resumed.lines().nth(1) == Some(kept[1]), "the kept row as it was");
    let (header, _) = renamed_csv(&resumed);
    assert_no_old_name(
        "samples.csv",
        &resumed.lines().next().unwrap().split(',').map(str::to_string).collect::<Vec<_>>(),
    );
    assert!(header.contains(&"final_error_rms".to_string()));
    // sweep.json now as today's version writes it.
    assert_eq!(read(&old.join("sweep.json")), read(&fresh.join("sweep.json")));
    // Another campaign in the old folder is still refused.
    let o =
        run(&["sweep", "--preset", "paper", "--samples", "6", "--seed", "4", "--shard", "1/2", "--resume", p(&old)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("other settings"), "{}", text(&o));
}

/// `merge` reads the old version's shard folders, alone and with a shard of today's: the merged samples are
/// those of today's shards, under the new names.
#[test]
fn merge_reads_folders_with_the_old_column_names() {
    let tmp = tempfile::tempdir().unwrap();
    let d = |n: &str| tmp.path().join(n);
    sweep_shard("1/2", &d("s1"));
    sweep_shard("2/2", &d("s2"));
    let o = run(&["merge", p(&d("s1")), p(&d("s2")), "--out", p(&d("today"))]);
    assert!(o.status.success(), "{}", text(&o));
    let today = read(&d("today").join("samples.csv"));
    for (name, dirs) in [
        ("old", [before("sweep-s1"), before("sweep-s2")]),
        ("mixed", [before("sweep-s1"), d("s2")]),
        ("mixed-other-way", [d("s1"), before("sweep-s2")]),
    ] {
        let out = d(name);
        let o = run(&["merge", p(&dirs[0]), p(&dirs[1]), "--out", p(&out)]);
        assert!(o.status.success(), "{name}: {}", text(&o));
        assert_eq!(read(&out.join("samples.csv")), today, "{name}");
        let summary = json(&out.join("sweep-summary.json"));
        assert!(summary["final_error_rms_p50"].is_number(), "{name}: {summary}");
        assert!(summary.get("final_xe_rms_m_p50").is_none(), "{name}: {summary}");
    }
    // A shard of another campaign is still refused, naming the difference.
    sweep_shard_seed("2/2", "4", &d("other"));
    let o = run(&["merge", p(&before("sweep-s1")), p(&d("other")), "--out", p(&d("refused"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("seed"), "{}", text(&o));
}

fn sweep_shard_seed(shard: &str, seed: &str, out: &Path) {
    let o = run(&[
        "sweep",
        "--preset",
        "paper",
        "--samples",
        "6",
        "--seed",
        seed,
        "--threads",
        "1",
        "--shard",
        shard,
        "--out",
        p(out),
    ]);
    assert!(o.status.success(), "{}", text(&o));
}
