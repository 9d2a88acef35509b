//! Runs that stop themselves and gains that fit the plant, on a new user's plant of their own (x1' = x2,
//! x2' = -x1 - 2 x2 + u, output x1 - x2: a zero at +1, b0 = -1): no gain inherited from the paper preset
//! (the default learning_rate = -rho), a gain of the wrong sign or far beyond the contraction bound refused,
//! `run` stopping a growing error (exit 3) like the campaigns.

mod common;

use common::{run, text, write};
use std::path::{Path, PathBuf};

const PLANT: &str = "[plant]\nmodel = \"equations\"\nstates = [\"x1\", \"x2\"]\nderivatives = [\"x2\", \"-x1 - 2*x2 + u\"]\n\
                     output = \"x1 - x2\"\ninitial_state = [0.0, 0.0]\n[simulation]\niterations = 20\n";

fn folder(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("nmp-ilc-gains-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn p(d: &Path) -> &str {
    d.to_str().unwrap()
}

fn errors(out: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(out.join("iterations.csv")).unwrap();
    text.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// The plant alone: learning_rate = -rho (stated), the error falls; the written config names the gain.
#[test]
fn a_plant_of_ones_own_takes_the_default_rate_and_converges() {
    let dir = folder("default");
    let config = write(&dir, "mine.toml", PLANT);
    let out = dir.join("out");
    let o = run(&["run", "--config", &config, "--out", p(&out)]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("gain: learning_rate = -10 1/s, the default -rho"), "{}", text(&o));
    let e = errors(&out);
    assert_eq!(e.len(), 20);
    assert!(e[19] < 1e-2 * e[0], "{e:?}");
    assert_eq!(summary(&out)["stop_reason"], "budget");
    let written = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(written.contains("learning_rate = -10.0"), "{written}");
    // The presets keep their own gains: the paper's k_l = -8 for the cart-pole from its equations.
    let o = run(&["config", "--preset", "cart-pole-equations"]);
    assert!(text(&o).contains("learning_gain = -8.0"), "{}", text(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The paper's k_l = -8 has the wrong sign here (b0 = -1): refused, naming the key and the sign; in compare
/// too. Ten times beyond the bound -2 rho / b0 = 20: refused; within that: warned, and the run stops itself.
#[test]
fn gains_that_make_the_nominal_loop_grow_are_refused_or_stopped() {
    let dir = folder("refused");
    let with = |name: &str, extra: &str| write(&dir, name, &format!("{PLANT}[controller]\n{extra}\n"));
    let wrong = with("wrong.toml", "learning_gain = -8.0");
    for args in
        [vec!["run", "--config", &wrong], vec!["compare", "--config", &wrong, "--laws", "harmonic-inverse,paper"]]
    {
        let out = dir.join("never");
        let o = run(&[&args[..], &["--out", p(&out)]].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        let msg = text(&o);
        assert!(msg.contains("[controller] learning_gain = -8") && msg.contains("b0 = -1 (positive)"), "{msg}");
        assert!(!out.exists());
    }
    let far = with("far.toml", "learning_gain = 300.0");
    let o = run(&["run", "--config", &far, "--out", p(&dir.join("never"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("more than 10 x beyond the interval"), "{}", text(&o));
    let rate = with("rate.toml", "learning_rate = 5.0");
    let o = run(&["run", "--config", &rate, "--out", p(&dir.join("never"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("learning_rate = 5") && text(&o).contains("a negative kappa"), "{}", text(&o));
    // Four times the bound: warned, and the run stops itself once the error is 100 x its best (exit 3), keeping
    // what it had; a smaller --growth-factor stops it sooner.
    let over = with("over.toml", "learning_gain = 80.0");
    let out = dir.join("over");
    let o = run(&["run", "--config", &over, "--out", p(&out)]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(text(&o).contains("warning: [controller] learning_gain = 80 is outside"), "{}", text(&o));
    let s = summary(&out);
    assert_eq!((s["stop_reason"].as_str(), s["diverged"].as_bool()), (Some("diverged"), Some(true)), "{s}");
    let stopped = errors(&out);
    assert!(stopped.len() < 20 && *stopped.last().unwrap() > 100.0 * stopped[0], "{stopped:?}");
    let sooner = dir.join("sooner");
    let o = run(&["run", "--config", &over, "--growth-factor", "10", "--out", p(&sooner)]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(errors(&sooner).len() < stopped.len());
    let o = run(&["run", "--config", &over, "--growth-factor", "1", "--out", p(&dir.join("never"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("invalid --growth-factor 1: must be finite and > 1"), "{}", text(&o));
    let key = write(&dir, "key.toml", &format!("{PLANT}growth_factor = 0.5\n"));
    let o = run(&["run", "--config", &key, "--out", p(&dir.join("never"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("[simulation] growth_factor"), "{}", text(&o));
    std::fs::remove_dir_all(&dir).unwrap();
}
