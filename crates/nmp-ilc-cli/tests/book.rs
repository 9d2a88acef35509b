//! The book's shell examples run, at reduced sizes, with the built binary (issue 17).
//!
//! For every chapter `docs/book/src/*.md`, in the chapter's order:
//! - a ```` ```toml ```` block whose first line is `# file: NAME` is written as `NAME` into the chapter's
//!   temporary folder, so that the examples after it can pass it to `--config`;
//! - a ```` ```sh ```` block whose first line that is not a comment starts with `nmp-ilc ` is run line by line
//!   (a line ending in `\` goes on on the next; blank and comment lines are skipped) by `sh -c` in that folder,
//!   with the directory of the built `nmp-ilc` first on `PATH` and the repository's `examples/` and `docs/`
//!   linked into the folder (so `python3 examples/plants/cart_pole.py` and `--config docs/book/src/data/...`
//!   work). Blocks that do not start with `nmp-ilc ` (`pip install`, `cargo ...`), ```` ```bash ```` blocks (a
//!   Slurm script) and ```` ```text ````/```` ```console ```` blocks (printed output) are not run.
//!
//! The README's examples (its tour of the commands) run the same way.
//!
//! Each line must exit 0, or N where the line ends in the comment `# exit N`.
//!
//! Reduced sizes, on the lines that start with `nmp-ilc ` (what the book shows is the full size):
//! - `run`: `--iterations N` becomes `--iterations min(N, 2)`, and `--iterations 2` is added where none is given;
//! - `robustness`, `sweep`, `compare`, `analyze` (which have no `--iterations`): their `--config FILE` is replaced
//!   by a copy of FILE with `[simulation] iterations = 2`, or `--config` of a file holding only that is added;
//! - `--samples N` becomes `--samples min(N, 3)`.

use std::path::{Path, PathBuf};
use std::process::Command;

const ITERATIONS: usize = 2;
const SAMPLES: usize = 3;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// One step of a chapter: a file to write, or a shell line to run with its expected exit code.
#[derive(Debug)]
enum Step {
    File { name: String, text: String },
    Line { line: String, exit: i32 },
}

/// The steps of a chapter's Markdown text (see the module doc).
fn steps(markdown: &str) -> Vec<Step> {
    let mut steps = Vec::new();
    let mut lines = markdown.lines();
    while let Some(line) = lines.next() {
        let Some(info) = line.strip_prefix("```") else { continue };
        let info = info.trim().to_string();
        let mut block = Vec::new();
        for l in lines.by_ref() {
            if l.starts_with("```") {
                break;
            }
            block.push(l.to_string());
        }
        match info.as_str() {
            "toml" => {
                if let Some(name) = block.first().and_then(|l| l.strip_prefix("# file: ")) {
                    steps.push(Step::File { name: name.trim().to_string(), text: block[1..].join("\n") + "\n" });
                }
            }
            "sh" => {
                let commands = joined(&block);
                if commands.first().is_some_and(|c| c.starts_with("nmp-ilc ")) {
                    for line in commands {
                        let exit = expected_exit(&line);
                        steps.push(Step::Line { line, exit });
                    }
                }
            }
            _ => {}
        }
    }
    steps
}

/// The block's command lines: continuations joined, blank and comment lines dropped.
fn joined(block: &[String]) -> Vec<String> {
    let mut commands = Vec::new();
    let mut current = String::new();
    for l in block {
        let t = l.trim();
        if current.is_empty() && (t.is_empty() || t.starts_with('#')) {
            continue;
        }
        match t.strip_suffix('\\') {
            Some(head) => {
                current.push_str(head);
                current.push(' ');
            }
            None => {
                current.push_str(t);
                commands.push(std::mem::take(&mut current));
            }
        }
    }
    if !current.is_empty() {
        commands.push(current);
    }
    commands
}

/// N of a trailing `# exit N`, else 0.
fn expected_exit(line: &str) -> i32 {
    line.rsplit_once("# exit ").and_then(|(_, n)| n.trim().parse().ok()).unwrap_or(0)
}

/// The value after ` FLAG ` in `line`: its byte range.
fn argument(line: &str, flag: &str) -> Option<(usize, usize)> {
    let pattern = format!(" {flag} ");
    let start = line.find(&pattern)? + pattern.len();
    let end = line[start..].find(char::is_whitespace).map_or(line.len(), |e| start + e);
    Some((start, end))
}

/// `line` with the value of `flag` replaced by `f(value)`, if the flag is there.
fn replace_argument(line: &str, flag: &str, f: impl FnOnce(&str) -> String) -> Option<String> {
    let (start, end) = argument(line, flag)?;
    Some(format!("{}{}{}", &line[..start], f(&line[start..end]), &line[end..]))
}

/// `text` (a TOML config) with `[simulation] iterations = ITERATIONS`.
fn with_few_iterations(text: &str) -> String {
    let setting = format!("iterations = {ITERATIONS}");
    let mut out = Vec::new();
    let mut in_simulation = false;
    let mut done = false;
    for l in text.lines() {
        let t = l.trim();
        if t.starts_with('[') {
            if in_simulation && !done {
                out.push(setting.clone());
                done = true;
            }
            in_simulation = t.starts_with("[simulation]");
        } else if in_simulation && t.starts_with("iterations") && t[10..].trim_start().starts_with('=') {
            if !done {
                out.push(setting.clone());
                done = true;
            }
            continue;
        }
        out.push(l.to_string());
    }
    if in_simulation && !done {
        out.push(setting.clone());
        done = true;
    }
    if !done {
        out.push(format!("[simulation]\n{setting}"));
    }
    out.join("\n") + "\n"
}

/// The line at reduced size (see the module doc); `dir` receives the reduced config files, one per config file
/// (so that the commands of one campaign, e.g. the shards of a sweep, keep one config name).
fn reduced(line: &str, dir: &Path) -> String {
    let Some(rest) = line.strip_prefix("nmp-ilc ") else { return line.to_string() };
    let command = rest.split_whitespace().next().unwrap_or("");
    let mut line = line.to_string();
    let few = |n: &str, most: usize| n.parse::<usize>().map_or(n.into(), |n: usize| n.min(most).to_string());
    if let Some(l) = replace_argument(&line, "--samples", |n| few(n, SAMPLES)) {
        line = l;
    }
    match command {
        "run" => match replace_argument(&line, "--iterations", |n| few(n, ITERATIONS)) {
            Some(l) => line = l,
            None => line = line.replacen("nmp-ilc run", &format!("nmp-ilc run --iterations {ITERATIONS}"), 1),
        },
        "robustness" | "sweep" | "compare" | "analyze" => {
            match replace_argument(&line, "--config", |file| {
                let text = std::fs::read_to_string(dir.join(file))
                    .unwrap_or_else(|e| panic!("{file}, given to --config in the book: {e}"));
                let stem = Path::new(file).file_stem().unwrap().to_string_lossy();
                let name = format!("{stem}-reduced.toml");
                std::fs::write(dir.join(&name), with_few_iterations(&text)).unwrap();
                name
            }) {
                Some(l) => line = l,
                None => {
                    std::fs::write(dir.join("book-reduced.toml"), with_few_iterations("")).unwrap();
                    line = line.replacen(
                        &format!("nmp-ilc {command}"),
                        &format!("nmp-ilc {command} --config book-reduced.toml"),
                        1,
                    );
                }
            }
        }
        _ => {}
    }
    line
}

/// The README, then the chapters of the book in file-name order.
fn chapters() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("docs/book/src"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    files.sort();
    files.insert(0, root().join("README.md"));
    files
}

#[test]
fn the_reduction_rules() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(reduced("nmp-ilc run --preset furuta", dir.path()), "nmp-ilc run --iterations 2 --preset furuta");
    assert_eq!(reduced("nmp-ilc run --iterations 17 --out a", dir.path()), "nmp-ilc run --iterations 2 --out a");
    assert_eq!(
        reduced("nmp-ilc sweep --samples 200 --out m", dir.path()),
        "nmp-ilc sweep --config book-reduced.toml --samples 3 --out m"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("book-reduced.toml")).unwrap(),
        "[simulation]\niterations = 2\n"
    );
    std::fs::write(dir.path().join("eps.toml"), "[plant]\nx = 1\n").unwrap();
    assert_eq!(reduced("nmp-ilc compare --config eps.toml", dir.path()), "nmp-ilc compare --config eps-reduced.toml");
    assert_eq!(with_few_iterations("[plant]\nx = 1\n[simulation]\niterations = 30\nsubsteps = 8\n").lines().count(), 5);
    assert!(with_few_iterations("[simulation]\nsubsteps = 8\n").contains("substeps = 8\niterations = 2"));
    assert_eq!(expected_exit("nmp-ilc run --config bad.toml   # exit 2"), 2);
    let s = steps("```toml\n# file: a.toml\n[simulation]\n```\n```sh\n# c\nnmp-ilc run \\\n  --out x\necho hi\n```\n");
    assert_eq!(s.len(), 3, "{s:?}");
    assert!(matches!(&s[1], Step::Line { line, exit: 0 } if line == "nmp-ilc run  --out x"));
}

#[test]
fn the_books_shell_examples_run() {
    let binary = PathBuf::from(env!("CARGO_BIN_EXE_nmp-ilc"));
    let path = format!("{}:{}", binary.parent().unwrap().display(), std::env::var("PATH").unwrap_or_default());
    let mut ran = 0;
    for chapter in chapters() {
        let steps = steps(&std::fs::read_to_string(&chapter).unwrap());
        if steps.is_empty() {
            continue;
        }
        let dir = tempfile::tempdir().unwrap();
        std::os::unix::fs::symlink(root().join("examples"), dir.path().join("examples")).unwrap();
        std::os::unix::fs::symlink(root().join("docs"), dir.path().join("docs")).unwrap();
        for step in steps {
            match step {
                Step::File { name, text } => std::fs::write(dir.path().join(name), text).unwrap(),
                Step::Line { line, exit } => {
                    let run = reduced(&line, dir.path());
                    let started = std::time::Instant::now();
                    let o = Command::new("sh")
                        .arg("-c")
                        .arg(&run)
                        .current_dir(dir.path())
                        .env("PATH", &path)
                        .output()
                        .unwrap();
                    let name = chapter.file_name().unwrap().to_string_lossy();
                    eprintln!("{name}: {run} -> {:?} in {:.1} s", o.status.code(), started.elapsed().as_secs_f64());
                    assert_eq!(
                        o.status.code(),
                        Some(exit),
                        "{name}: `{run}` (the book's `{line}`)\nstdout:\n{}\nstderr:\n{}",
                        String::from_utf8_lossy(&o.stdout),
                        String::from_utf8_lossy(&o.stderr)
                    );
                    ran += 1;
                }
            }
        }
    }
    assert!(ran >= 10, "only {ran} shell lines found in the book");
}
