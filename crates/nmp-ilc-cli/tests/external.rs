//! The external-plant protocol end to end: `run --plant-command` / `--plant-connect` against Python plants
//! (python3 on the PATH), the reproduction of the simulated run, every failure of a plant (exit 4), bad flags
//! and config keys (exit 2).

use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::text;

/// The repository root (the plants' paths are relative to it).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// `nmp-ilc ARGS` with the repository root as cwd.
fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nmp-ilc")).args(args).current_dir(root()).output().expect("the binary runs")
}

/// A Python plant script in `dir`.
fn script(dir: &Path, name: &str, body: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p.to_string_lossy().into_owned()
}

/// iterations.csv as rows of numbers, with its header.
fn iterations(dir: &Path) -> (String, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(dir.join("iterations.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect()).collect();
    (header, rows)
}

fn assert_same_iterations(a: &Path, b: &Path) {
    let ((ha, ra), (hb, rb)) = (iterations(a), iterations(b));
    assert_eq!(ha, hb);
    assert_eq!(ra.len(), rb.len());
    for (x, y) in ra.iter().zip(&rb) {
        for (p, q) in x.iter().zip(y) {
            assert!((p - q).abs() <= 1e-9 * p.abs().max(q.abs()).max(1e-300), "{p} vs {q} in {x:?} / {y:?}");
        }
    }
}

const CART_POLE: &str = "python3 examples/plants/cart_pole.py";

#[test]
fn the_python_cart_pole_reproduces_the_simulated_run() {
    let tmp = tempfile::tempdir().unwrap();
    let (sim, ext) = (tmp.path().join("sim"), tmp.path().join("ext"));
    let o = run(&["run", "--iterations", "3", "--out", sim.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&["run", "--iterations", "3", "--plant-command", CART_POLE, "--out", ext.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let log = text(&o);
    assert!(log.contains("plant: external, python3 examples/plants/cart_pole.py"), "{log}");
    assert!(log.contains("k =   2") && log.contains("us per sample"), "{log}");
    assert_same_iterations(&sim, &ext);
    let config = std::fs::read_to_string(ext.join("config.toml")).unwrap();
    assert!(config.contains("model = \"external\"") && config.contains("command = [\"python3\""), "{config}");
}

#[test]
fn the_contract_check_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("one");
    let o = run(&["run", "--iterations", "1", "--plant-command", CART_POLE, "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let plant = script(
        tmp.path(),
        "zero.py",
        "import sys; sys.stdin.readline(); print(\"0 0 zero 0\", flush=True); sys.stdin.readline()\n",
    );
    let start = Instant::now();
    let o = run(&[
        "run",
        "--iterations",
        "1",
        "--plant-command",
        &format!("python3 {plant}"),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    assert!(start.elapsed() < Duration::from_secs(60));
    let log = text(&o);
    assert!(log.contains("sample 0") && log.contains("\"0 0 zero 0\"") && log.contains("not a number"), "{log}");
}

/// A plant that answers `good` correct lines (the state at rest), then `last` (or exits when None).
fn failing_plant(dir: &Path, good: usize, last: Option<&str>) -> String {
    let tail = match last {
        Some(line) => format!("sys.stdin.readline(); print({line:?}, flush=True); sys.stdin.readline()\n"),
        None => "sys.stdin.readline(); sys.exit(3)\n".to_string(),
    };
    let body = format!(
        "import sys\nsys.stdin.readline(); print('0 0 0 0', flush=True)\nfor _ in range({good}):\n    \
         sys.stdin.readline(); print('0 0 0 0', flush=True)\n{tail}"
    );
    format!("python3 {}", script(dir, "plant.py", &body))
}

/// Runs one iteration against `command`; checks exit 4, that the results are written, and returns the log.
fn fails_with_4(command: &str, extra: &[&str]) -> String {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let mut args = vec!["run", "--iterations", "1", "--plant-command", command, "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = run(&args);
    let log = text(&o);
    assert_eq!(o.status.code(), Some(4), "{log}");
    assert!(log.contains("plant failed: iteration 0: the plant failed at sample"), "{log}");
    assert!(out.join("iterations.csv").exists() && out.join("summary.json").exists(), "results written: {log}");
    log
}

#[test]
fn garbage_wrong_count_nan_inf_and_an_early_exit_stop_with_exit_4() {
    let tmp = tempfile::tempdir().unwrap();
    let log = fails_with_4(&failing_plant(tmp.path(), 4, Some("0 0 garbage 0")), &[]);
    assert!(
        log.contains("sample 5") && log.contains("line 6 \"0 0 garbage 0\"") && log.contains("not a number"),
        "{log}"
    );
    let log = fails_with_4(&failing_plant(tmp.path(), 2, Some("0 0 0")), &[]);
    assert!(log.contains("sample 3") && log.contains("\"0 0 0\": 3 values, expected 4"), "{log}");
    let log = fails_with_4(&failing_plant(tmp.path(), 2, Some("0 0 0 0 0")), &[]);
    assert!(log.contains("5 values, expected 4"), "{log}");
    let log = fails_with_4(&failing_plant(tmp.path(), 1, Some("0 nan 0 0")), &[]);
    assert!(log.contains("sample 2") && log.contains("\"nan\", is not finite"), "{log}");
    let log = fails_with_4(&failing_plant(tmp.path(), 1, Some("0 0 inf 0")), &[]);
    assert!(log.contains("\"inf\", is not finite"), "{log}");
    let log = fails_with_4(&failing_plant(tmp.path(), 3, None), &[]);
    assert!(log.contains("sample 4") && log.contains("end of file") && log.contains("exited with status 3"), "{log}");
}

#[test]
fn a_plant_that_streams_without_reading_or_answers_twice_is_refused_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    // Streams measurements without reading its input: refused at the first sample, in bounded memory and time.
    let flood = script(
        tmp.path(),
        "flood.py",
        "import sys\nsys.stdin.readline()\nwhile True:\n    print('0 0 0 0', flush=True)\n",
    );
    let start = Instant::now();
    let log = fails_with_4(&format!("python3 {flood}"), &["--plant-timeout-s", "5"]);
    assert!(start.elapsed() < Duration::from_secs(20), "{:?}", start.elapsed());
    assert!(log.contains("before it was sent the input of sample"), "{log}");
    // Answers one input twice: out of step, refused.
    let twice = script(
        tmp.path(),
        "twice.py",
        "import sys\nsys.stdin.readline()\nprint('0 0 0 0', flush=True)\nfor i, line in enumerate(sys.stdin):\n    \
         print('0 0 0 0', flush=True)\n    if i == 3:\n        print('0 0 0 0', flush=True)\n",
    );
    let log = fails_with_4(&format!("python3 {twice}"), &[]);
    assert!(log.contains("before it was sent the input of sample"), "{log}");
}

/// A plant exactly one line ahead (its initial state sent twice), or one that answers `bye`, is caught at
/// `bye` whatever the timing: exit 4 after the results are written.
#[test]
fn a_plant_one_line_ahead_is_caught_at_bye() {
    let tmp = tempfile::tempdir().unwrap();
    let ahead = script(
        tmp.path(),
        "ahead.py",
        "import sys\nsys.stdin.readline()\nprint('0 0 0 0', flush=True)\nprint('0 0 0 0', flush=True)\n\
         for line in sys.stdin:\n    if line.startswith('bye'):\n        sys.exit(0)\n    print('0 0 0 0', flush=True)\n",
    );
    let answers_bye = script(
        tmp.path(),
        "answers_bye.py",
        "import sys\nsys.stdin.readline()\nprint('0 0 0 0', flush=True)\nfor line in sys.stdin:\n    \
         print('0 0 0 0', flush=True)\n    if line.startswith('bye'):\n        print('0 0 0 0', flush=True)\n        \
         sys.exit(0)\n",
    );
    // One line ahead: refused at some sample if its extra line is already waiting when an input goes out, else
    // at bye; exit 4 either way.
    let go = |plant: &str| {
        let out = tmp.path().join("out");
        let command = format!("python3 {plant}");
        let o = run(&["run", "--iterations", "1", "--plant-command", &command, "--out", out.to_str().unwrap()]);
        let log = text(&o);
        assert_eq!(o.status.code(), Some(4), "{log}");
        assert!(out.join("iterations.csv").exists(), "{log}");
        log
    };
    for _ in 0..3 {
        let log = go(&ahead);
        assert!(log.contains("1 more line than asked") || log.contains("before it was sent the input"), "{log}");
    }
    // Lines after bye (before it exits 0): always caught at bye.
    let log = go(&answers_bye);
    assert!(log.contains("after the run (results written)") && log.contains("2 more lines than asked"), "{log}");
}

#[test]
fn a_plant_that_never_answers_times_out_and_is_killed() {
    let tmp = tempfile::tempdir().unwrap();
    let pid_file = tmp.path().join("pid");
    let body = format!(
        "import os, sys, time\nopen({:?}, 'w').write(str(os.getpid()))\nsys.stdin.readline(); \
         print('0 0 0 0', flush=True)\nsys.stdin.readline()\ntime.sleep(60)\n",
        pid_file.to_str().unwrap()
    );
    let plant = format!("python3 {}", script(tmp.path(), "mute.py", &body));
    let start = Instant::now();
    let log = fails_with_4(&plant, &["--plant-timeout-s", "1"]);
    assert!(start.elapsed() < Duration::from_secs(20), "{:?}", start.elapsed());
    assert!(log.contains("sample 1") && log.contains("no answer within 1 s"), "{log}");
    let pid = std::fs::read_to_string(&pid_file).unwrap();
    assert!(!Path::new(&format!("/proc/{pid}")).exists(), "the plant {pid} was killed and reaped");
}

#[test]
fn a_plant_over_tcp_on_the_loopback_reproduces_the_simulated_run() {
    // A listener that relays each connection to the Python cart-pole.
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let server = std::thread::spawn(move || {
        let (stream, _) = listener.accept().unwrap();
        let mut child = Command::new("python3")
            .arg("examples/plants/cart_pole.py")
            .current_dir(root())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let (mut stdin, stdout) = (child.stdin.take().unwrap(), child.stdout.take().unwrap());
        let mut to_tool = stream.try_clone().unwrap();
        let up = std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let line = line.unwrap();
                to_tool.write_all(format!("{line}\n").as_bytes()).unwrap();
            }
            to_tool.shutdown(std::net::Shutdown::Write).unwrap();
        });
        for line in BufReader::new(stream).lines() {
            let Ok(line) = line else { break };
            if stdin.write_all(format!("{line}\n").as_bytes()).and_then(|()| stdin.flush()).is_err() {
                break;
            }
        }
        drop(stdin);
        up.join().unwrap();
        child.wait().unwrap()
    });
    let tmp = tempfile::tempdir().unwrap();
    let (sim, ext) = (tmp.path().join("sim"), tmp.path().join("tcp"));
    let o = run(&["run", "--iterations", "2", "--out", sim.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&["run", "--iterations", "2", "--plant-connect", &addr, "--out", ext.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains(&format!("plant: external, tcp {addr}")), "{}", text(&o));
    assert!(server.join().unwrap().success(), "the plant exits 0 after bye");
    assert_same_iterations(&sim, &ext);
}

#[test]
fn plant_model_external_in_a_config() {
    let tmp = tempfile::tempdir().unwrap();
    let config = script(
        tmp.path(),
        "ext.toml",
        "[plant]\nmodel = \"external\"\ncommand = [\"python3\", \"examples/plants/cart_pole.py\"]\ntimeout_s = 5.0\n\
         [simulation]\niterations = 2\n",
    );
    let (sim, ext) = (tmp.path().join("sim"), tmp.path().join("ext"));
    let o = run(&["run", "--iterations", "2", "--out", sim.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let o = run(&["run", "--config", &config, "--out", ext.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("(timeout 5 s)"), "{}", text(&o));
    assert_same_iterations(&sim, &ext);
    // The written config runs again.
    let again = tmp.path().join("again");
    let o = run(&["run", "--config", ext.join("config.toml").to_str().unwrap(), "--out", again.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert_same_iterations(&sim, &again);
    // [model] is the nominal model: a wrong nominal mass changes the run.
    let config = script(
        tmp.path(),
        "nominal.toml",
        "[plant]\nmodel = \"external\"\ncommand = [\"python3\", \"examples/plants/cart_pole.py\"]\n[model]\n\
         cart_mass_kg = 1.5\n",
    );
    let other = tmp.path().join("nominal");
    let o = run(&["run", "--iterations", "2", "--config", &config, "--out", other.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert_ne!(iterations(&other).1, iterations(&sim).1);
    let written = std::fs::read_to_string(other.join("config.toml")).unwrap();
    assert!(written.contains("cart_mass_kg = 1.5"), "{written}");
}

#[test]
fn bad_external_keys_are_named_with_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    for (body, expected) in [
        (
            "[plant]\nmodel = \"external\"\ncommand = [\"x\"]\ncart_mass_kg = 1.0\n",
            "[plant] cart_mass_kg is not a key of model = \"external\"",
        ),
        ("[plant]\nmodel = \"external\"\n", "needs command"),
        ("[plant]\nmodel = \"external\"\ncommand = []\n", "[plant] command: the command is empty"),
        (
            "[plant]\nmodel = \"external\"\ncommand = [\"x\"]\nconnect = \"h:1\"\n",
            "[plant] command and [plant] connect are both given",
        ),
        ("[plant]\nmodel = \"external\"\ncommand = [\"x\"]\ntimeout_s = -1.0\n", "[plant] timeout_s = -1"),
        ("[plant]\nmodel = \"external\"\nconnect = \"nohost\"\n", "[plant] connect = \"nohost\""),
        ("[plant]\ncommand = [\"x\"]\n", "[plant] command is a key of model = \"external\""),
        ("[plant]\nmodel = \"extern\"\n", "\"external\""),
    ] {
        let config = script(tmp.path(), "bad.toml", body);
        let o = run(&["run", "--config", &config, "--out", tmp.path().join("o").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{body}: {}", text(&o));
        assert!(text(&o).contains(expected), "{body}: {}", text(&o));
    }
}

#[test]
fn bad_flags_exit_2_with_a_message() {
    for (args, expected) in [
        (vec!["--plant-command", CART_POLE, "--plant-timeout-s", "0"], "invalid --plant-timeout-s 0"),
        (vec!["--plant-command", CART_POLE, "--plant-timeout-s", "-1"], "invalid --plant-timeout-s -1"),
        (vec!["--plant-command", CART_POLE, "--plant-timeout-s", "NaN"], "invalid --plant-timeout-s NaN"),
        (vec!["--plant-command", CART_POLE, "--plant-timeout-s", "1e300"], "must be in [1e-6, 1e6] s"),
        (vec!["--plant-command", CART_POLE, "--plant-timeout-s", "1e-12"], "invalid --plant-timeout-s 1e-12"),
        (vec!["--plant-connect", "127.0.0.1:99999"], "a port in 0 ..= 65535"),
        (vec!["--plant-command", CART_POLE, "--plant-connect", "127.0.0.1:1"], "cannot be used with"),
        (vec!["--plant-command", "'python3"], "invalid --plant-command"),
        (vec!["--plant-command", ""], "the command is empty"),
        (vec!["--plant-connect", "localhost"], "must be HOST:PORT"),
        (vec!["--plant-timeout-s", "5"], "needs an external plant"),
    ] {
        let mut all = vec!["run", "--iterations", "1"];
        all.extend(args.iter());
        let o = run(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(expected), "{args:?}: {}", text(&o));
    }
    // The book quotes the timeout message as the program prints it (its line break aside).
    let readme = std::fs::read_to_string(root().join("docs/book/src/external-plants.md")).unwrap().replace('\n', " ");
    assert!(
        readme.contains("`invalid --plant-timeout-s 0: must be in [1e-6, 1e6] s`"),
        "the book quotes another message"
    );
}

#[test]
fn a_plant_that_cannot_start_or_connect_exits_4() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let o = run(&["run", "--plant-command", "/nonexistent/plant", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    assert!(text(&o).contains("cannot start the plant command \"/nonexistent/plant\""), "{}", text(&o));
    // A port with nobody listening: bind one, then close it.
    let port = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let o = run(&["run", "--plant-connect", &format!("127.0.0.1:{port}"), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(4), "{}", text(&o));
    assert!(text(&o).contains("cannot connect"), "{}", text(&o));
}

/// A plant that reports the cart position as `value` from sample 5 on and says on stderr if it ever receives
/// a non-finite input.
fn wild_plant(dir: &Path, value: &str) -> String {
    let body = format!(
        "import sys\nn = int(sys.stdin.readline().split()[3])\nprint(' '.join(['0.0'] * n), flush=True)\ns = 0\n\
         for line in sys.stdin:\n    if line.startswith('bye'): sys.exit(0)\n    s += 1\n    \
         if 'nan' in line.lower() or 'inf' in line.lower(): sys.stderr.write('plant got %r\\n' % line)\n    \
         z = ['0.0'] * n\n    if s >= 5: z[0] = '{value}'\n    print(' '.join(z), flush=True)\n"
    );
    format!("python3 {}", script(dir, &format!("wild_{value}.py"), &body))
}

#[test]
fn a_huge_measurement_stops_with_exit_3_and_the_plant_never_gets_a_non_finite_input() {
    let tmp = tempfile::tempdir().unwrap();
    for (value, reason, message) in [
        (
            "1e308",
            "left-design-region",
            "the measurement is too large for the controller (its largest entry is z[0] = 1e308)",
        ),
        ("1e160", "diverged", "error_rms = inf at iteration 0 is not finite"),
    ] {
        let out = tmp.path().join(value);
        let plant = wild_plant(tmp.path(), value);
        let o = run(&["run", "--iterations", "2", "--plant-command", &plant, "--out", out.to_str().unwrap()]);
        let log = text(&o);
        assert_eq!(o.status.code(), Some(3), "{log}");
        assert!(log.contains(message) && !log.contains("plant got"), "{log}");
        let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
        assert!(summary.contains(&format!("\"stop_reason\": \"{reason}\"")), "{summary}");
        assert!(summary.contains("\"diverged\": true"), "{summary}");
    }
}

/// Protocol 2: the tool says `hello 2`, the plant answers `hello 2 [capability ...]` before its first
/// measurement; the run is the protocol-1 run, through the flag and through `[plant] protocol = 2` (written
/// back into config.toml); unknown capability words are accepted.
#[test]
fn protocol_2_runs_as_protocol_1_with_the_plants_capabilities() {
    let tmp = tempfile::tempdir().unwrap();
    let (one, two, cfg_run) = (tmp.path().join("one"), tmp.path().join("two"), tmp.path().join("cfg"));
    let o = run(&["run", "--iterations", "2", "--plant-command", CART_POLE, "--out", one.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let args = ["run", "--iterations", "2", "--plant-command", CART_POLE, "--plant-protocol", "2", "--out"];
    let o = run(&[&args[..], &[two.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", text(&o));
    assert_same_iterations(&one, &two);
    let written = std::fs::read_to_string(two.join("config.toml")).unwrap();
    assert!(written.contains("protocol = 2"), "{written}");
    // A plant of the future: capability words the tool does not know yet.
    let future = script(
        tmp.path(),
        "future.py",
        &format!(
            "import subprocess, sys\n\
             p = subprocess.Popen([sys.executable, {:?}], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)\n\
             hello = sys.stdin.readline()\n\
             p.stdin.write(hello); p.stdin.flush(); assert p.stdout.readline().split() == ['hello', '2']\n\
             print('hello 2 outputs reset some-future_word', flush=True)\n\
             for line in iter(p.stdout.readline, ''):\n\
             \x20   print(line, end='', flush=True)\n\
             \x20   l = sys.stdin.readline()\n\
             \x20   p.stdin.write(l); p.stdin.flush()\n\
             \x20   if l.strip() == 'bye':\n\
             \x20       break\n\
             p.wait()\n",
            root().join("examples/plants/cart_pole.py").to_str().unwrap()
        ),
    );
    let cfg = script(
        tmp.path(),
        "ext.toml",
        &format!("[plant]\nmodel = \"external\"\ncommand = [\"python3\", {future:?}]\nprotocol = 2\n"),
    );
    let o = run(&["run", "--config", &cfg, "--iterations", "2", "--out", cfg_run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert_same_iterations(&one, &cfg_run);
}

/// A protocol-2 run against a plant that answers `hello 2` with a measurement (a protocol-1 plant), or lists
/// a capability that is not a word, stops before the run (exit 4) saying what a protocol-2 plant answers;
/// a protocol other than 1 and 2 is bad input (exit 2) naming the flag or the key.
#[test]
fn protocol_2_refuses_a_plant_that_does_not_answer_hello_2() {
    let tmp = tempfile::tempdir().unwrap();
    let old = script(
        tmp.path(),
        "old.py",
        "import sys\nsys.stdin.readline()\nprint('0 0 0 0', flush=True)\nfor l in sys.stdin:\n    print('0 0 0 0', flush=True)\n",
    );
    let bad = script(
        tmp.path(),
        "bad.py",
        "import sys\nsys.stdin.readline()\nprint('hello 2 out$puts', flush=True)\nsys.stdin.readline()\n",
    );
    for (plant, needle) in [(&old, "answers 'hello 2 [capability ...]'"), (&bad, "\"out$puts\" is not a word")] {
        let out = tmp.path().join("out");
        let cmd = format!("python3 {plant}");
        let o = run(&[
            "run",
            "--iterations",
            "1",
            "--plant-command",
            &cmd,
            "--plant-protocol",
            "2",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(4), "{}", text(&o));
        assert!(text(&o).contains(needle), "{}", text(&o));
        assert!(!out.join("iterations.csv").exists(), "nothing was run");
    }
    let o = run(&["run", "--plant-command", CART_POLE, "--plant-protocol", "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--plant-protocol 3"), "{}", text(&o));
    let cfg = script(tmp.path(), "p.toml", "[plant]\nmodel = \"external\"\ncommand = [\"python3\"]\nprotocol = -1\n");
    let o = run(&["run", "--config", &cfg]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("[plant] protocol = -1"), "{}", text(&o));
}
