//! Files a config refers to (`[controller] initial_feedforward = { file = .. }`, the first such key): paths
//! relative to the config file's folder, written absolute into the output's config.toml, kept with their
//! SHA-256 in sweep.json so that `--resume` and `merge` refuse a changed file; bad files are exit 2 naming the
//! file, row and column, with nothing written.

mod common;

use common::{run, text, write};
use std::path::{Path, PathBuf};

fn p(d: &Path) -> &str {
    d.to_str().unwrap()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A fresh folder for one test.
fn folder(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("nmp-ilc-files-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Column `name` of a CSV file, as numbers.
fn column(path: &Path, name: &str) -> Vec<f64> {
    let text = read(path);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let j = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    lines.map(|l| l.split(',').nth(j).unwrap().parse().unwrap()).collect()
}

/// A run of the paper's preset for 3 iterations whose traces.csv (v^0 .. v^2) is copied to `dir/prev.csv`.
fn previous_run(dir: &Path) -> PathBuf {
    let out = dir.join("first");
    let o = run(&["run", "--preset", "paper", "--iterations", "3", "--out", p(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    let prev = dir.join("configs").join("prev.csv");
    std::fs::create_dir_all(prev.parent().unwrap()).unwrap();
    std::fs::copy(out.join("traces.csv"), &prev).unwrap();
    out
}

/// A run started from a previous run's traces.csv applies its last feedforward as v^0, the file found beside
/// the config whatever the working folder; the written config.toml names it absolute and repeats the run
/// from another folder.
#[test]
fn a_run_starts_from_a_feedforward_file_beside_its_config() {
    let dir = folder("start");
    let first = previous_run(&dir);
    let config =
        write(&dir.join("configs"), "from-file.toml", "[controller]\ninitial_feedforward = { file = \"prev.csv\" }\n");
    let out = dir.join("second");
    let o = common::bin()
        .current_dir(std::env::temp_dir())
        .args(["run", "--config", &config, "--iterations", "2", "--out", p(&out)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("from the feedforward in"), "{}", text(&o));
    // v^0 of this run is v^2 of the first, sample for sample.
    let applied = |dir: &Path, k: &str| -> Vec<f64> {
        let (it, v) = (column(&dir.join("traces.csv"), "iteration"), column(&dir.join("traces.csv"), "v"));
        it.iter().zip(v).filter(|(i, _)| i.to_string() == k).map(|(_, v)| v).collect()
    };
    assert_eq!(applied(&out, "0"), applied(&first, "2"));
    let rms = |dir: &Path| column(&dir.join("iterations.csv"), "feedforward_rms");
    assert_eq!(rms(&out)[0].to_bits(), rms(&first)[2].to_bits());
    let written = read(&out.join("config.toml"));
    let absolute = dir.join("configs").join("prev.csv");
    assert!(written.contains(&format!("initial_feedforward = {{ file = \"{}\" }}", absolute.display())), "{written}");
    let again = dir.join("again");
    let o = common::bin()
        .current_dir("/")
        .args(["run", "--config", p(&out.join("config.toml")), "--out", p(&again)])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(read(&again.join("iterations.csv")), read(&out.join("iterations.csv")));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// sweep.json keeps the file's SHA-256; after the file changes, `--resume` and `merge` are exit 2 naming the
/// file and both digests, and an unchanged file resumes.
#[test]
fn a_campaign_refuses_a_file_that_has_changed() {
    let dir = folder("sweep");
    previous_run(&dir);
    let body = "[controller]\ninitial_feedforward = { file = \"prev.csv\" }\n[simulation]\niterations = 2\n";
    let config = write(&dir.join("configs"), "sweep.toml", body);
    let sweep = |shard: &str, out: &Path, resume: bool| {
        let flag = if resume { "--resume" } else { "--out" };
        let args = ["sweep", "--config", &config, "--samples", "2", "--seed", "1", "--threads", "1", "--shard"];
        run(&[&args[..], &[shard, flag, p(out)]].concat())
    };
    let (a, b) = (dir.join("a"), dir.join("b"));
    for (shard, out) in [("1/2", &a), ("2/2", &b)] {
        let o = sweep(shard, out, false);
        assert!(o.status.success(), "{}", text(&o));
    }
    let record: serde_json::Value = serde_json::from_str(&read(&a.join("sweep.json"))).unwrap();
    let files = record["files"].as_array().expect("files in sweep.json");
    assert_eq!(files.len(), 1, "{record}");
    assert_eq!(files[0]["key"], "[controller] initial_feedforward");
    let sha = files[0]["sha256"].as_str().unwrap();
    assert!(sha.len() == 64 && sha.chars().all(|c| c.is_ascii_hexdigit()), "{sha}");
    assert!(Path::new(files[0]["path"].as_str().unwrap()).is_absolute());
    // Unchanged: resume and merge work.
    let o = sweep("1/2", &a, true);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&["merge", p(&a), p(&b), "--out", p(&dir.join("m"))]);
    assert!(o.status.success(), "{}", text(&o));
    // Changed (still a valid feedforward file: its last column, eps_1, scaled by 10): refused.
    let prev = dir.join("configs").join("prev.csv");
    let changed: String = read(&prev)
        .lines()
        .enumerate()
        .map(|(i, l)| if i == 0 { format!("{l}\n") } else { format!("{l}0\n") })
        .collect();
    std::fs::write(&prev, changed).unwrap();
    let o = sweep("1/2", &a, true);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let msg = text(&o);
    assert!(msg.contains("has changed since the campaign started") && msg.contains(sha), "{msg}");
    assert!(msg.contains(p(&prev)), "{msg}");
    let o = run(&["merge", p(&a), p(&b), "--out", p(&dir.join("m2"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("has changed"), "{}", text(&o));
    assert!(!dir.join("m2").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A bad feedforward file is exit 2 naming the file (and its row and column), and nothing is written.
#[test]
fn bad_feedforward_files_name_the_file_row_and_column() {
    let dir = folder("bad");
    let header = "t_s,v\n";
    let period: String = (0..2000).map(|k| format!("{:?},0.5\n", k as f64 * 1e-3)).collect();
    let with_nan = period.replacen("0.5\n", "NaN\n", 3).replacen("NaN\n", "0.5\n", 2);
    let cases: [(&str, String, &[&str]); 6] = [
        ("empty", String::new(), &["no header"]),
        ("short", format!("{header}0,1\n"), &["has 1 rows", "2000 samples"]),
        ("nan", format!("{header}{with_nan}"), &["row 4, column v", "not a finite number"]),
        ("columns", "t_s,w\n0,1\n".into(), &["no column v"]),
        ("grid", format!("{header}{}", period.replacen("0.001,", "0.002,", 1)), &["row 3, column t_s"]),
        ("missing", "-".into(), &["cannot read data file"]),
    ];
    for (name, body, wanted) in cases {
        let file = if name == "missing" {
            dir.join("absent.csv")
        } else {
            PathBuf::from(write(&dir, &format!("{name}.csv"), &body))
        };
        let config = write(
            &dir,
            &format!("{name}.toml"),
            &format!("[controller]\ninitial_feedforward = {{ file = \"{}\" }}\n", file.display()),
        );
        let out = dir.join(format!("out-{name}"));
        let o = run(&["run", "--config", &config, "--out", p(&out)]);
        let msg = text(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {msg}");
        assert!(msg.contains("initial_feedforward") && msg.contains(&file.display().to_string()), "{name}: {msg}");
        for w in wanted {
            assert!(msg.contains(w), "{name}: {w:?} in {msg}");
        }
        assert!(!out.exists(), "{name}: nothing written");
    }
    for (value, wanted) in
        [("{ path = \"v.csv\" }", "unknown field `path`"), ("{ file = \"\" }", "empty"), ("3", "a name, or a table")]
    {
        let config = write(&dir, "value.toml", &format!("[controller]\ninitial_feedforward = {value}\n"));
        let o = run(&["run", "--config", &config, "--out", p(&dir.join("out-value"))]);
        assert_eq!(o.status.code(), Some(2), "{value}: {}", text(&o));
        assert!(text(&o).contains(wanted), "{value}: {}", text(&o));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
