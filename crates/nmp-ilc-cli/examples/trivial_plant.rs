//! A trivial external plant in Rust, for measuring the round trip of the external-plant protocol: it
//! answers `hello` and every input with the same state (all zeros, upright at rest) and exits on `bye`.
//!
//! Over the pipe: `nmp-ilc run --plant-command target/release/examples/trivial_plant`.
//! Over TCP: `trivial_plant --listen 127.0.0.1:5000 &` then `nmp-ilc run --plant-connect 127.0.0.1:5000`.

use std::io::{BufRead, BufReader, Read, Write};

/// Serves one session of the protocol on `input`/`output`.
fn serve(input: impl Read, mut output: impl Write) -> std::io::Result<()> {
    let mut lines = BufReader::new(input).lines();
    let Some(hello) = lines.next().transpose()? else { return Ok(()) };
    let n: usize = hello.split_whitespace().nth(3).and_then(|w| w.parse().ok()).unwrap_or(0);
    let state = format!("{}\n", vec!["0"; n].join(" "));
    output.write_all(state.as_bytes())?;
    output.flush()?;
    for line in lines {
        if line?.starts_with("bye") {
            break;
        }
        output.write_all(state.as_bytes())?;
        output.flush()?;
    }
    Ok(())
}

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str) {
        Some("--listen") => {
            let addr = args.get(2).map_or("127.0.0.1:5000", String::as_str);
            let listener = std::net::TcpListener::bind(addr)?;
            let (stream, _) = listener.accept()?;
            stream.set_nodelay(true)?;
            serve(stream.try_clone()?, stream)
        }
        _ => serve(std::io::stdin().lock(), std::io::stdout().lock()),
    }
}
