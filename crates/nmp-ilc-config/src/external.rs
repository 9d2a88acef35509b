//! The external-plant protocol: a plant in another process (a simulator, a rig driver), spoken to one line
//! per message over its stdin/stdout (`--plant-command`) or over TCP (`--plant-connect`).
//!
//! ```text
//! tool  -> plant   hello 1 <control_period_s> <state_dim> <name_1> ... <name_n>
//! plant -> tool    <z_1> ... <z_n>          the measurement at t = 0 (the plant's own initial state)
//!   or, with [plant] protocol = 2:
//! tool  -> plant   hello 2 <control_period_s> <state_dim> <name_1> ... <name_n>
//! plant -> tool    hello 2 <capability> ...  the words of what the plant can do more (none defined yet)
//! plant -> tool    <z_1> ... <z_n>          the measurement at t = 0
//!   then, every control period:
//! tool  -> plant   <u>                      held for one control period
//! plant -> tool    <z_1> ... <z_n>          the measurement one control period later
//!   at the end:
//! tool  -> plant   bye                      the plant exits with status 0
//! ```
//!
//! Protocol 2 grows by capabilities, not versions: the issues to come define words (`outputs`, `reset`, ...)
//! that a plant lists in its `hello 2` answer and a command that needs one refuses a plant without it. Words
//! the tool does not know are kept and ignored ([`ExternalPlant::capabilities`]). Protocol 1 (the default)
//! is unchanged.
//!
//! Every line is flushed at once; numbers are written with Rust's `{}` for f64 (they round-trip). A line
//! with the wrong number of values, a value that is not a finite number, end of file, a plant that exits,
//! or no answer within the timeout is an [`Error::PlantFailed`](nmp_ilc::PlantError::PlantFailed) naming the sample and the offending line. A
//! plant out of step (lines sent unasked) is refused before an input if its line is already waiting, and at
//! `bye` in any case: every line it sends from then until it closes its output is counted as one too many.
//! A child process is killed and reaped when the plant is dropped before [`ExternalPlant::finish`].

use nmp_ilc::PlantError;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, TryRecvError, sync_channel};
use std::time::{Duration, Instant};

use nmp_ilc::{Error, Result, SampledPlant};

pub use crate::error::ExternalPlantError;

/// The protocol versions the tool speaks (`[plant] protocol`; 1 by default).
pub const PROTOCOL_VERSIONS: [u32; 2] = [1, 2];

/// The protocol a plant is spoken to without `[plant] protocol`.
pub const DEFAULT_PROTOCOL: u32 = 1;

/// The most capability words a `hello 2` answer may list.
pub const MAX_CAPABILITIES: usize = 64;

/// The default answer timeout \[s\] (`--plant-timeout-s`).
pub const DEFAULT_TIMEOUT_S: f64 = 10.0;

/// The longest timeout accepted \[s\].
pub const MAX_TIMEOUT_S: f64 = 1e6;

/// The longest line read from a plant \[bytes\]; a longer one is a protocol error.
pub const MAX_LINE_BYTES: u64 = 1 << 16;

/// Where the external plant is: a command to start, or an address to connect to.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantSource {
    /// The program and its arguments (started with the plant's stdin/stdout piped, stderr inherited).
    Command(Vec<String>),
    /// `HOST:PORT` of a plant that listens on TCP.
    Connect(String),
}

/// An external plant as configured (`[plant] model = "external"` or the `run` flags).
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalSpec {
    /// Where the plant is.
    pub source: PlantSource,
    /// The answer timeout \[s\].
    pub timeout_s: f64,
    /// The protocol version of `hello` (one of [`PROTOCOL_VERSIONS`]).
    pub protocol: u32,
}

impl ExternalSpec {
    /// Checks the protocol is one of [`PROTOCOL_VERSIONS`], the command is not empty, the address has a port
    /// and the timeout is in \[1e-6, 1e6\] s (at most [`MAX_TIMEOUT_S`]); `keys` (or flags: command, connect,
    /// timeout, protocol) name the values in the messages.
    ///
    /// # Errors
    /// The [`ExternalPlantError`] naming the key and the value.
    pub fn validate(&self, keys: [&str; 4]) -> std::result::Result<(), ExternalPlantError> {
        let [command_key, connect_key, timeout_key, protocol_key] = keys.map(str::to_string);
        if !PROTOCOL_VERSIONS.contains(&self.protocol) {
            return Err(ExternalPlantError::InvalidProtocol { key: protocol_key, protocol: self.protocol });
        }
        match &self.source {
            PlantSource::Command(argv) if argv.is_empty() || argv[0].is_empty() => {
                return Err(ExternalPlantError::EmptyCommand { key: command_key });
            }
            PlantSource::Connect(addr)
                if addr.rsplit_once(':').is_none_or(|(host, port)| host.is_empty() || port.parse::<u16>().is_err()) =>
            {
                return Err(ExternalPlantError::InvalidAddress { key: connect_key, address: addr.clone() });
            }
            _ => {}
        }
        let t = self.timeout_s;
        // At least a microsecond: below, the answer timeout is no timeout at all.
        if !(t.is_finite() && (1e-6..=MAX_TIMEOUT_S).contains(&t)) {
            return Err(ExternalPlantError::InvalidTimeout { key: timeout_key, timeout_s: t });
        }
        Ok(())
    }

    /// The plant as words for messages (`python3 plant.py`, `127.0.0.1:5000`).
    pub fn describe(&self) -> String {
        match &self.source {
            PlantSource::Command(argv) => {
                shlex::try_join(argv.iter().map(String::as_str)).unwrap_or_else(|_| argv.join(" "))
            }
            PlantSource::Connect(addr) => format!("tcp {addr}"),
        }
    }

    /// Starts (or connects to) the plant and exchanges `hello`.
    ///
    /// # Errors
    /// [`ExternalPlantError::NotStarted`] with the library's [`Error::PlantFailed`](nmp_ilc::PlantError::PlantFailed)
    /// at sample 0.
    pub fn open(
        &self,
        control_period_s: f64,
        names: &[String],
    ) -> std::result::Result<ExternalPlant, ExternalPlantError> {
        let timeout = Duration::try_from_secs_f64(self.timeout_s).ok().filter(|t| !t.is_zero()).ok_or_else(|| {
            ExternalPlantError::NotStarted(failed(
                0,
                format!("invalid plant timeout {} s: must be finite and > 0", self.timeout_s),
            ))
        })?;
        match &self.source {
            PlantSource::Command(argv) => ExternalPlant::spawn(argv, control_period_s, names, timeout, self.protocol),
            PlantSource::Connect(addr) => ExternalPlant::connect(addr, control_period_s, names, timeout, self.protocol),
        }
        .map_err(ExternalPlantError::NotStarted)
    }
}

/// What the reader thread passes on.
enum Incoming {
    /// One line, without its line ending.
    Line(String),
    /// End of file.
    Eof,
    /// A read error, or a line longer than [`MAX_LINE_BYTES`].
    Failed(String),
}

/// How the plant is reached.
enum Link {
    /// A child process (killed and reaped on drop unless it exited).
    Child(Child),
    /// A TCP connection.
    Tcp(TcpStream),
}

/// A plant in another process, behind the line protocol of this module: a [`SampledPlant`].
pub struct ExternalPlant {
    link: Link,
    writer: Box<dyn Write + Send>,
    lines: Receiver<Incoming>,
    measurement: Vec<f64>,
    timeout: Duration,
    control_period_s: f64,
    out: String,
    lines_read: u64,
    done: bool,
    /// The capability words of a protocol-2 plant's `hello 2` answer.
    capabilities: Vec<String>,
    /// Lines of the handshake before the first measurement (1 for protocol 2).
    handshake_lines: u64,
}

impl std::fmt::Debug for ExternalPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExternalPlant")
            .field("state_dim", &self.measurement.len())
            .field("timeout", &self.timeout)
            .field("lines_read", &self.lines_read)
            .finish_non_exhaustive()
    }
}

/// What `hello` announces: the control period, the state's names, the answer timeout, the protocol.
struct Hello<'a> {
    control_period_s: f64,
    names: &'a [String],
    timeout: Duration,
    protocol: u32,
}

/// A plant failure at `sample`.
fn failed(sample: u64, message: impl Into<String>) -> Error {
    Error::Plant(PlantError::PlantFailed { sample, message: message.into() })
}

/// Reads lines of at most [`MAX_LINE_BYTES`] and passes them on until end of file or an error. The channel
/// holds two lines: a plant that floods its output blocks on its own pipe instead of filling the tool's memory
/// (and is caught by [`ExternalPlant::hold`], which refuses a line that comes before its input was sent).
fn spawn_reader<R: Read + Send + 'static>(source: R) -> Receiver<Incoming> {
    let (tx, rx) = sync_channel(2);
    std::thread::spawn(move || {
        let mut reader = BufReader::new(source);
        loop {
            let mut line = String::new();
            let message = match reader.by_ref().take(MAX_LINE_BYTES).read_line(&mut line) {
                Ok(0) => Incoming::Eof,
                Ok(_) if !line.ends_with('\n') && line.len() as u64 >= MAX_LINE_BYTES => {
                    Incoming::Failed(format!("a line longer than {MAX_LINE_BYTES} bytes"))
                }
                Ok(_) => {
                    let trimmed = line.trim_end_matches(['\n', '\r']).len();
                    line.truncate(trimmed);
                    Incoming::Line(line)
                }
                Err(e) => Incoming::Failed(format!("cannot read from the plant: {e}")),
            };
            let last = !matches!(message, Incoming::Line(_));
            if tx.send(message).is_err() || last {
                break;
            }
        }
    });
    rx
}

/// A line for messages: quoted, at most 200 characters.
fn shown(line: &str) -> String {
    if line.chars().count() > 200 {
        format!("{:?}...", line.chars().take(200).collect::<String>())
    } else {
        format!("{line:?}")
    }
}

impl ExternalPlant {
    /// Starts `argv` (program and arguments) with its stdin and stdout piped (its stderr reaches the user),
    /// sends `hello` and reads its initial measurement.
    ///
    /// # Errors
    /// [`Error::PlantFailed`](nmp_ilc::PlantError::PlantFailed) at sample 0: the program cannot be started, or its first answer is not a
    /// measurement of `names.len()` finite values within `timeout`.
    pub fn spawn(
        argv: &[String],
        control_period_s: f64,
        names: &[String],
        timeout: Duration,
        protocol: u32,
    ) -> Result<Self> {
        let program = argv.first().ok_or_else(|| failed(0, "the plant command is empty"))?;
        let mut child = Command::new(program)
            .args(&argv[1..])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| failed(0, format!("cannot start the plant command {program:?}: {e}")))?;
        let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
            let _ = child.kill();
            let _ = child.wait();
            return Err(failed(0, "the plant's stdin/stdout could not be piped"));
        };
        let lines = spawn_reader(stdout);
        Self::handshake(
            Link::Child(child),
            Box::new(stdin),
            lines,
            Hello { control_period_s, names, timeout, protocol },
        )
    }

    /// Connects to a plant listening at `addr` (`HOST:PORT`), sends `hello` and reads its initial
    /// measurement.
    ///
    /// # Errors
    /// [`Error::PlantFailed`](nmp_ilc::PlantError::PlantFailed) at sample 0: the address does not resolve, no connection within `timeout`, or
    /// the first answer is not a measurement.
    pub fn connect(
        addr: &str,
        control_period_s: f64,
        names: &[String],
        timeout: Duration,
        protocol: u32,
    ) -> Result<Self> {
        let addrs: Vec<_> = addr
            .to_socket_addrs()
            .map_err(|e| failed(0, format!("invalid plant address {addr:?} (HOST:PORT): {e}")))?
            .collect();
        let mut last = format!("{addr:?} resolves to no address");
        let mut stream = None;
        for a in addrs {
            match TcpStream::connect_timeout(&a, timeout) {
                Ok(s) => {
                    stream = Some(s);
                    break;
                }
                Err(e) => last = format!("cannot connect to the plant at {a}: {e}"),
            }
        }
        let stream = stream.ok_or_else(|| failed(0, last))?;
        let io = |e: std::io::Error| failed(0, format!("cannot set up the connection to {addr}: {e}"));
        stream.set_nodelay(true).map_err(io)?;
        // A plant that stops reading cannot block the tool's writes for longer than the timeout.
        stream.set_write_timeout(Some(timeout)).map_err(io)?;
        let reader = stream.try_clone().map_err(io)?;
        let writer = stream.try_clone().map_err(io)?;
        let lines = spawn_reader(reader);
        Self::handshake(
            Link::Tcp(stream),
            Box::new(writer),
            lines,
            Hello { control_period_s, names, timeout, protocol },
        )
    }

    fn handshake(
        link: Link,
        writer: Box<dyn Write + Send>,
        lines: Receiver<Incoming>,
        hello: Hello<'_>,
    ) -> Result<Self> {
        let Hello { control_period_s, names, timeout, protocol } = hello;
        let mut plant = Self {
            link,
            writer,
            lines,
            measurement: vec![0.0; names.len()],
            timeout,
            control_period_s,
            out: String::with_capacity(64),
            lines_read: 0,
            done: false,
            capabilities: Vec::new(),
            handshake_lines: 0,
        };
        let hello = format!("hello {protocol} {control_period_s} {} {}", names.len(), names.join(" "));
        plant.send(0, &hello)?;
        if protocol >= 2 {
            let line = plant.next_line(0, "its hello 2 answer")?;
            plant.handshake_lines = 1;
            let mut words = line.split_whitespace();
            if (words.next(), words.next()) != (Some("hello"), Some("2")) {
                return Err(failed(
                    0,
                    format!(
                        "line 1 {}: a protocol-2 plant answers 'hello 2 [capability ...]' before its first \
                         measurement ([plant] protocol = 2; a plant of protocol 1 needs protocol = 1)",
                        shown(&line)
                    ),
                ));
            }
            let words: Vec<&str> = words.collect();
            let bad = |w: &&str| !w.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
            if let Some(word) = words.iter().find(|w| bad(w)) {
                return Err(failed(0, format!("line 1 {}: capability {word:?} is not a word", shown(&line))));
            }
            if words.len() > MAX_CAPABILITIES {
                return Err(failed(
                    0,
                    format!("line 1 lists {} capabilities: at most {MAX_CAPABILITIES}", words.len()),
                ));
            }
            plant.capabilities = words.into_iter().map(str::to_string).collect();
        }
        plant.receive(0)?;
        Ok(plant)
    }

    /// The capability words a protocol-2 plant listed in its `hello 2` answer (none for protocol 1).
    pub fn capabilities(&self) -> &[String] {
        &self.capabilities
    }

    /// Measurements read from the plant so far (its lines after the handshake), the initial one included.
    pub fn measurements_read(&self) -> u64 {
        self.lines_read - self.handshake_lines
    }

    /// Lines read from the plant so far.
    pub fn lines_read(&self) -> u64 {
        self.lines_read
    }

    /// Writes one line and flushes it.
    fn send(&mut self, sample: u64, line: &str) -> Result<()> {
        self.out.clear();
        self.out.push_str(line);
        self.out.push('\n');
        self.flush_out(sample)
    }

    /// Writes the line in `self.out` (with its newline) and flushes it.
    fn flush_out(&mut self, sample: u64) -> Result<()> {
        let result = self.writer.write_all(self.out.as_bytes()).and_then(|()| self.writer.flush());
        if let Err(e) = result {
            let exit = self.exit_note();
            let line = self.out.trim_end().to_string();
            return Err(failed(sample, format!("cannot send {line:?} to the plant: {e}{exit}")));
        }
        Ok(())
    }

    /// Reads the measurement of `sample` into `self.measurement`.
    /// The plant's next line (counted in `lines_read`), `what` naming the line awaited in the errors.
    fn next_line(&mut self, sample: u64, what: &str) -> Result<String> {
        let line = match self.lines.recv_timeout(self.timeout) {
            Ok(Incoming::Line(line)) => line,
            Ok(Incoming::Eof) | Err(RecvTimeoutError::Disconnected) => {
                let exit = self.exit_note();
                return Err(failed(sample, format!("end of file from the plant instead of {what}{exit}")));
            }
            Ok(Incoming::Failed(why)) => {
                return Err(failed(sample, format!("{why} instead of {what}")));
            }
            Err(RecvTimeoutError::Timeout) => {
                return Err(failed(
                    sample,
                    format!("no answer within {} s (--plant-timeout-s) for {what}", self.timeout.as_secs_f64()),
                ));
            }
        };
        self.lines_read += 1;
        Ok(line)
    }

    fn receive(&mut self, sample: u64) -> Result<()> {
        let t = sample as f64 * self.control_period_s;
        let line = self.next_line(sample, &format!("the measurement at t = {t} s"))?;
        let n = self.measurement.len();
        let mut count = 0;
        for (i, word) in line.split_whitespace().enumerate() {
            count = i + 1;
            if i >= n {
                continue;
            }
            match word.parse::<f64>() {
                Ok(v) if v.is_finite() => self.measurement[i] = v,
                Ok(_) => {
                    return Err(failed(
                        sample,
                        format!(
                            "line {} {}: value {count} of {n}, {word:?}, is not finite",
                            self.lines_read,
                            shown(&line)
                        ),
                    ));
                }
                Err(_) => {
                    return Err(failed(
                        sample,
                        format!(
                            "line {} {}: value {count} of {n}, {word:?}, is not a number",
                            self.lines_read,
                            shown(&line)
                        ),
                    ));
                }
            }
        }
        if count != n {
            return Err(failed(
                sample,
                format!("line {} {}: {count} values, expected {n} (the state)", self.lines_read, shown(&line)),
            ));
        }
        Ok(())
    }

    /// `; the plant exited with status S` when a child has exited (waiting briefly for it), else empty.
    fn exit_note(&mut self) -> String {
        let Link::Child(child) = &mut self.link else { return String::new() };
        let until = Instant::now() + Duration::from_millis(500);
        loop {
            match child.try_wait() {
                Ok(Some(status)) => {
                    self.done = true;
                    return format!("; the plant exited with {}", describe_status(status));
                }
                Ok(None) if Instant::now() < until => std::thread::sleep(Duration::from_millis(5)),
                _ => return String::new(),
            }
        }
    }

    /// Ends the protocol: sends `bye` and waits (up to the timeout) for the plant to exit (a child) or close
    /// the connection (TCP). A child that does not exit in time is killed.
    ///
    /// # Errors
    /// [`Error::PlantFailed`](nmp_ilc::PlantError::PlantFailed) at `sample` if `bye` cannot be sent, the plant sends any line after the last
    /// measurement asked for (until it closes its output), the child exits with a status other than 0, or it
    /// does not exit (close the connection) within the timeout.
    pub fn finish(mut self, sample: u64) -> Result<()> {
        self.send(sample, "bye")?;
        self.writer = Box::new(std::io::sink()); // closes the child's stdin
        if let Link::Tcp(stream) = &self.link {
            let _ = stream.shutdown(std::net::Shutdown::Write);
        }
        let deadline = Instant::now() + self.timeout;
        let timeout_s = self.timeout.as_secs_f64();
        // Every line the plant sends until it closes its output (at exit, for a child) is one it was not
        // asked for: a plant ahead of the protocol, caught here however its lines were timed.
        let mut extra = 0u64;
        let mut eof = false;
        let mut exited: Option<(ExitStatus, Instant)> = None;
        loop {
            let now = Instant::now();
            if !eof {
                match self.lines.recv_timeout(Duration::from_millis(2).min(deadline.saturating_duration_since(now))) {
                    Ok(Incoming::Line(_)) => extra += 1,
                    Ok(_) | Err(RecvTimeoutError::Disconnected) => eof = true,
                    Err(RecvTimeoutError::Timeout) => {}
                }
            }
            if let Link::Child(child) = &mut self.link
                && exited.is_none()
            {
                match child.try_wait() {
                    Ok(Some(status)) => {
                        self.done = true;
                        exited = Some((status, Instant::now()));
                    }
                    Ok(None) => {}
                    Err(e) => return Err(failed(sample, format!("cannot wait for the plant: {e}"))),
                }
            }
            let finished = match (&self.link, exited) {
                // A child's output ends when it exits (a process it started may keep the pipe open: then
                // its lines are awaited 100 ms more).
                (Link::Child(_), Some((_, at))) => eof || at.elapsed() >= Duration::from_millis(100),
                (Link::Child(_), None) => false,
                (Link::Tcp(_), _) => eof,
            };
            if finished {
                break;
            }
            if Instant::now() >= deadline {
                return Err(failed(
                    sample,
                    match self.link {
                        Link::Child(_) => format!("the plant did not exit within {timeout_s} s after bye (killed)"),
                        Link::Tcp(_) => {
                            format!("the plant did not close the connection within {timeout_s} s after bye")
                        }
                    },
                ));
            }
            if eof {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        if extra > 0 {
            return Err(failed(
                sample,
                format!(
                    "the plant answered {extra} more line{} than asked ({} inputs and bye were sent): it was out of \
                     step, so its measurements were not those of the inputs sent",
                    if extra == 1 { "" } else { "s" },
                    sample
                ),
            ));
        }
        match exited {
            Some((status, _)) if !status.success() => {
                Err(failed(sample, format!("after bye, the plant exited with {}", describe_status(status))))
            }
            _ => Ok(()),
        }
    }
}

/// `status 3` or `signal 9`.
fn describe_status(status: ExitStatus) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(signal) = status.signal() {
            return format!("signal {signal}");
        }
    }
    match status.code() {
        Some(code) => format!("status {code}"),
        None => status.to_string(),
    }
}

impl SampledPlant for ExternalPlant {
    fn state_dim(&self) -> usize {
        self.measurement.len()
    }

    fn measurement(&self) -> &[f64] {
        &self.measurement
    }

    fn hold(&mut self, sample: u64, u: &[f64]) -> Result<()> {
        use std::fmt::Write as _;
        // One answer per input: a line already waiting was sent unasked (a plant out of step, or one that
        // streams without reading its input).
        match self.lines.try_recv() {
            Ok(Incoming::Line(line)) => {
                return Err(failed(
                    sample,
                    format!(
                        "the plant sent {} before it was sent the input of sample {sample} (one line per input)",
                        shown(&line)
                    ),
                ));
            }
            Ok(Incoming::Failed(why)) => return Err(failed(sample, why)),
            Ok(Incoming::Eof) => {
                let exit = self.exit_note();
                return Err(failed(sample, format!("end of file from the plant{exit}")));
            }
            Err(TryRecvError::Empty | TryRecvError::Disconnected) => {}
        }
        // One line per input vector: the m inputs separated by spaces (one number for one input).
        self.out.clear();
        for (j, value) in u.iter().enumerate() {
            let _ = write!(self.out, "{}{value}", if j == 0 { "" } else { " " });
        }
        self.out.push('\n');
        self.flush_out(sample)?;
        self.receive(sample + 1)
    }
}

impl Drop for ExternalPlant {
    fn drop(&mut self) {
        match &mut self.link {
            Link::Child(child) => {
                if !self.done {
                    let _ = child.kill();
                }
                let _ = child.wait();
            }
            Link::Tcp(stream) => {
                let _ = stream.shutdown(std::net::Shutdown::Both);
            }
        }
    }
}
