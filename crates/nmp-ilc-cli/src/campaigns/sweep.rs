//! `nmp-ilc sweep`: a Monte Carlo campaign over the true plant's uncertain parameters, in parallel (a pool of
//! workers taking the next index) and in shards, checkpointed to samples.csv and resumable, with its progress.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nmp_ilc::NoObserver;
use nmp_ilc::campaign::{Distribution, Outcome, SweepSpec};

use super::cases::{CampaignOptions, campaign_cases};
use super::checkpoint::{Reorder, SamplesFile, Window};
use super::draws::SweepDraws;
use super::resume::{Campaign, Resumed, resume};
use super::samples::{SampleRow, SweepRecord, sample_row, write_sweep_record};
use super::shards::resolve_shard;
use crate::commands::Source;
use crate::output;
use nmp_ilc_config::Failure;

/// `nmp-ilc sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub source: Source,
    #[command(flatten)]
    pub options: CampaignOptions,
    /// Number of samples in the whole campaign (all shards).
    #[arg(long)]
    pub samples: Option<u64>,
    /// Distribution of the ratios: `uniform` on [1-s, 1+s], or `normal` (sd s/2, truncated to [1-s, 1+s]).
    #[arg(long, default_value = "uniform")]
    pub distribution: String,
    /// Seed: sample i depends only on (seed, i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Run only shard I of N (1-based): the samples i with i mod N = I - 1. `auto/N` reads I from the
    /// scheduler: SLURM_ARRAY_TASK_ID (a Slurm array of N tasks from 0 or 1), PARALLEL_SEQ (GNU parallel,
    /// 1-based), JOB_COMPLETION_INDEX (Kubernetes indexed jobs, 0-based) or NMP_ILC_SHARD_INDEX (1-based
    /// unless --shard-base; HTCondor: $(Process) with --shard-base 0).
    #[arg(long, value_name = "I/N|auto/N")]
    pub shard: Option<String>,
    /// With --shard auto/N: the variable's value for shard 1 (0 or 1); needed for a Slurm array that is not
    /// the whole campaign (a resubmitted subset), so that a task id always means the same shard.
    #[arg(long, value_name = "B")]
    pub shard_base: Option<u64>,
    /// With --shard auto/N: the variable that numbers the shards, when several are set (GNU parallel inside
    /// a Slurm task), or one nmp-ilc does not know (with --shard-base).
    #[arg(long, value_name = "NAME")]
    pub shard_from: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "K")]
    pub threads: Option<usize>,
    /// Also draw the disturbance amplitude around the config's value (the cart-pole).
    #[arg(long)]
    pub vary_disturbance: bool,
    /// Also draw the Coulomb and viscous friction coefficients around the config's values (the cart-pole).
    #[arg(long)]
    pub vary_friction: bool,
    /// The true plant's parameters to draw, comma-separated (an equations plant; default its
    /// `[robustness] parameters`).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub vary: Option<Vec<String>>,
    /// Output folder (default `results/<name>-sweep`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue an interrupted sweep in DIR: skip the samples already in DIR/samples.csv.
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    pub resume: Option<PathBuf>,
}

/// Most worker threads a sweep starts.
const MAX_THREADS: usize = 512;
/// The most samples a sweep takes (`--samples`): 1e9, already years of computing at ~100 samples/s.
pub const MAX_SAMPLES: u64 = 1_000_000_000;

/// How a sweep checkpoints, and what it tells a caller in-process (tests, tools); the command uses the
/// default: a checkpoint every 2 s, nobody told.
pub struct SweepControl<'a> {
    /// The time between checkpoints (`Duration::ZERO`: after every sample).
    pub checkpoint_every: Duration,
    /// Called after each checkpoint with the path of samples.csv.
    pub on_checkpoint: Option<&'a mut dyn FnMut(&Path)>,
}

impl Default for SweepControl<'_> {
    fn default() -> Self {
        Self { checkpoint_every: Duration::from_secs(2), on_checkpoint: None }
    }
}

/// What a sweep wrote into samples.csv.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepStats {
    /// The bytes this command wrote into samples.csv: its header, a rewrite of an older version's file on
    /// --resume, the rows appended.
    pub bytes_written: u64,
    /// The length of samples.csv at the end.
    pub file_bytes: u64,
    /// The checkpoints made (before the last one at the end).
    pub checkpoints: u64,
    /// The most rows that waited at once in the reorder buffer for an earlier sample.
    pub most_waiting: usize,
}

pub fn sweep(args: &SweepArgs) -> Result<(), Failure> {
    sweep_with(args, &mut SweepControl::default()).map(|_| ())
}

/// [`sweep`], checkpointing as `control` says; what it wrote.
pub fn sweep_with(args: &SweepArgs, control: &mut SweepControl<'_>) -> Result<SweepStats, Failure> {
    let bad = |e: anyhow::Error| Failure::BadInput(e);
    let (setup, name) = args.source.resolve()?;
    let setup = args.options.with_stop_below(setup)?;
    args.options.check()?;
    let mut base = setup.clone();
    let growth_factor = args.options.growth_factor_for(&setup);
    base.simulation.divergence_factor = Some(growth_factor);
    let draws =
        SweepDraws::new(base.clone(), args.vary.as_deref(), args.vary_disturbance, args.vary_friction).map_err(bad)?;
    let samples = args.samples.ok_or_else(|| bad(anyhow::anyhow!("--samples N is required")))?;
    if samples == 0 {
        return Err(bad(anyhow::anyhow!("invalid --samples 0: need at least one sample")));
    }
    if samples > MAX_SAMPLES {
        return Err(bad(anyhow::anyhow!(
            "invalid --samples {samples}: at most {MAX_SAMPLES} (1e9) samples per campaign"
        )));
    }
    let distribution = Distribution::from_name(&args.distribution).ok_or_else(|| {
        bad(anyhow::anyhow!("invalid --distribution {:?}: must be uniform or normal", args.distribution))
    })?;
    let env = |name: &str| std::env::var_os(name).map(|v| v.to_string_lossy().into_owned());
    let shard = resolve_shard(args.shard.as_deref(), args.shard_base, args.shard_from.as_deref(), &env).map_err(bad)?;
    let (shard_index, shard_count) = (shard.index, shard.count);
    if let Some(k) = args.threads
        && !(1..=MAX_THREADS).contains(&k)
    {
        return Err(bad(anyhow::anyhow!("invalid --threads {k}: must be between 1 and {MAX_THREADS}")));
    }
    let spec = SweepSpec { spread: args.options.spread_for(&setup), distribution, seed: args.seed };
    let record = SweepRecord {
        name: name.clone(),
        samples,
        spread: spec.spread,
        distribution: distribution.name().into(),
        seed: spec.seed,
        vary_disturbance: args.vary_disturbance,
        vary_friction: args.vary_friction,
        vary: draws.vary(),
        growth_factor,
        shard_index,
        shard_count,
        config_toml: nmp_ilc_config::config::to_toml(&base, &name),
        files: base.files.clone(),
    };
    let header_owned = draws.header();
    let header: Vec<&str> = header_owned.iter().map(String::as_str).collect();
    // The draws can only land in the box [1 - s, 1 + s] of every ratio: check its corners now, so that no
    // sample fails as bad input once the campaign has started.
    let mut corners = base.clone();
    corners.robustness.parameters = Some(draws.names());
    campaign_cases(&corners, spec.spread, true, growth_factor)?;
    let threads = args.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start worker threads")
        .map_err(Failure::Other)?;
    let out = args
        .resume
        .clone()
        .unwrap_or_else(|| args.out.clone().unwrap_or_else(|| Path::new("results").join(format!("{name}-sweep"))));
    if let Some(dir) = &args.resume
        && !dir.join("sweep.json").is_file()
    {
        return Err(bad(anyhow::anyhow!("--resume {}: no sweep.json there (not a sweep folder?)", dir.display())));
    }
    // The shard's samples, i = shard_index - 1 + j * shard_count (j its position in the shard), counted and
    // visited without listing them all.
    let first = shard_index - 1;
    let shard_total = if first < samples { (samples - 1 - first) / shard_count + 1 } else { 0 };
    // Everything is checked: lock the folder for the whole campaign.
    let folder = output::OutputDir::lock(&out)?;
    let samples_csv = out.join("samples.csv");
    let resumed = if let Some(dir) = &args.resume {
        let text = std::fs::read_to_string(dir.join("sweep.json"))
            .with_context(|| format!("--resume {}: cannot read sweep.json", dir.display()))
            .map_err(bad)?;
        let previous: SweepRecord = serde_json::from_str(&text)
            .with_context(|| format!("--resume {}: unreadable sweep.json", dir.display()))
            .map_err(bad)?;
        previous.check_files().with_context(|| format!("--resume {}", dir.display())).map_err(bad)?;
        if !previous.same_as(&record) {
            return Err(bad(anyhow::anyhow!(
                "--resume {}: that sweep was started with other settings (seed, spread, samples, shard, flags or config); \
                 give the same arguments as the interrupted run",
                dir.display()
            )));
        }
        let campaign = Campaign { spec: &spec, draws: &draws, samples, shard: (shard_index, shard_count) };
        let resumed = resume(dir, &header, &campaign)?;
        write_sweep_record(&out, &record)?;
        resumed
    } else {
        // A new campaign: the earlier files go now, and its settings and an empty samples.csv are written
        // before the first sample, so the folder never pairs one campaign's settings with another's samples.
        folder.remove_previous()?;
        write_sweep_record(&out, &record)?;
        Resumed { file: SamplesFile::create(&samples_csv, &header)?, pending: BTreeMap::new() }
    };
    let already = resumed.done();
    let Resumed { mut file, pending } = resumed;
    // Positions 0..next are in samples.csv; `pending` holds rows of an older version's file further on.
    let next = file.tally().count();
    let skip: std::collections::BTreeSet<u64> = pending.keys().copied().collect();
    let mut reorder = Reorder::new(next, pending);
    let window = Window::new(next, REORDER_ROWS_PER_THREAD * threads as u64);
    let to_run = shard_total - already;
    output::finish_on_interrupt();
    let from = shard.source.as_ref().map_or_else(String::new, |s| format!(" from {s}"));
    say!(
        "nmp-ilc sweep: {name}, {} samples ({} in shard {shard_index}/{shard_count}{from}, {} to run), spread +-{:.0} % {}, seed {}, {threads} threads -> {}",
        samples,
        shard_total,
        to_run,
        100.0 * spec.spread,
        distribution.name(),
        spec.seed,
        out.display()
    );
    let progress = Progress::new(to_run);
    let start = Instant::now();
    // Workers send each finished sample to this thread, which appends the rows to samples.csv in index order
    // and checkpoints it every few seconds (no barrier between samples, so both cores stay busy). A failed
    // checkpoint stops the workers at once.
    let stop = AtomicBool::new(false);
    let mut failure: Option<Failure> = None;
    let (mut checkpoints, mut most_waiting) = (0u64, 0usize);
    let checkpoint_failed = |e: anyhow::Error| {
        Failure::Other(e.context(format!(
            "checkpoint failed: the sweep stopped; {}/samples.csv keeps the samples of the last checkpoint, \
             continue with --resume {} once the folder is writable",
            out.display(),
            out.display()
        )))
    };
    let (tx, rx) = std::sync::mpsc::channel::<(u64, Result<SampleRow, Failure>)>();
    std::thread::scope(|scope| {
        let (spec, draws, stop, pool, window, skip) = (&spec, &draws, &stop, &pool, &window, &skip);
        scope.spawn(move || {
            let halted = || output::interrupted() || stop.load(Ordering::SeqCst);
            for_each_index(pool, shard_total - next, &halted, |k| {
                let j = next + k;
                if skip.contains(&j) || !window.enter(j, &halted) {
                    return;
                }
                let i = first + j * shard_count;
                let row = draws.sample(spec, i).map_err(Failure::BadInput).and_then(|(fields, plotted, case)| {
                    let report = case.run(&mut NoObserver).map_err(Failure::from)?;
                    Ok(sample_row(fields, i, plotted, &Outcome::from(&report)))
                });
                let _ = tx.send((j, row));
            });
            drop(tx);
        });
        let mut last_checkpoint = Instant::now();
        for (j, message) in rx {
            match message {
                Ok(row) => {
                    reorder.insert(j, row);
                    most_waiting = most_waiting.max(reorder.waiting());
                    progress.tick();
                    let mut append = || -> anyhow::Result<()> {
                        while let Some(row) = reorder.pop_ready() {
                            file.push(&row)?;
                        }
                        window.advance(reorder.next());
                        if last_checkpoint.elapsed() >= control.checkpoint_every {
                            file.checkpoint()?;
                            checkpoints += 1;
                            if let Some(f) = control.on_checkpoint.as_mut() {
                                f(&samples_csv);
                            }
                            last_checkpoint = Instant::now();
                        }
                        Ok(())
                    };
                    if let Err(e) = append() {
                        stop.store(true, Ordering::SeqCst);
                        window.wake();
                        failure = Some(checkpoint_failed(e));
                        break;
                    }
                }
                Err(f) => {
                    stop.store(true, Ordering::SeqCst);
                    window.wake();
                    failure.get_or_insert(f);
                }
            }
        }
    });
    progress.finish();
    if let Some(f) = failure {
        // The rows appended so far are kept (a failed checkpoint fails again here, harmlessly).
        let _ = file.checkpoint();
        return Err(f);
    }
    let wall_s = start.elapsed().as_secs_f64();
    let file_bytes = file.length();
    let (tally, bytes_written) = file.finish().map_err(checkpoint_failed)?;
    let s = tally
        .write_outputs(&out, shard_total, &draws.scatter_columns(), &draws.labels(), &draws.error_unit())
        .map_err(Failure::Other)?;
    let ran = tally.count();
    if ran == shard_total {
        folder.finish()?;
    }
    let unit = nmp_ilc_config::config::after_number(&setup.output_unit());
    say!(
        "---\n{} samples: {:.1} % below 1e-3{unit}, {:.1} % below 1e-4{unit}, {:.1} % diverged; median final error {}",
        s.count,
        100.0 * s.fraction_below_1e3,
        100.0 * s.fraction_below_1e4,
        100.0 * s.fraction_diverged,
        s.final_error_rms_p50.map_or("n/a".into(), |v| format!("{v:.3e}{unit}"))
    );
    say!(
        "wall time {wall_s:.2} s ({:.1} samples/s); results in {}",
        ran.saturating_sub(already) as f64 / wall_s.max(1e-9),
        out.display()
    );
    if ran < shard_total {
        let mut cmd: Vec<String> = std::env::args().collect();
        if let Some(pos) = cmd.iter().position(|a| a == "--out") {
            cmd.drain(pos..(pos + 2).min(cmd.len()));
        }
        if !cmd.iter().any(|a| a == "--resume") {
            cmd.push("--resume".into());
            cmd.push(out.display().to_string());
        }
        say!(
            "interrupted: {ran} of {shard_total} samples are in {}/samples.csv; resume with:\n  {}",
            out.display(),
            cmd.join(" ")
        );
        return Err(Failure::Interrupted);
    }
    Ok(SweepStats { bytes_written, file_bytes, checkpoints, most_waiting })
}

/// The reorder buffer's capacity per worker thread: rows finished ahead of an earlier sample still running.
const REORDER_ROWS_PER_THREAD: u64 = 32;

/// Calls `f(j)` for j = 0, 1, ..., total - 1 on the pool's threads, each taking the next index from a shared
/// counter, until `halted()` says stop. Once it does, every worker ends after its current `f`: the indices
/// left are never visited, so the time to stop does not depend on how many remain (a parallel iterator over
/// `0..total` would still hand every remaining index to a closure that returns at once).
fn for_each_index(pool: &rayon::ThreadPool, total: u64, halted: &(dyn Fn() -> bool + Sync), f: impl Fn(u64) + Sync) {
    let next = std::sync::atomic::AtomicU64::new(0);
    let (next, f) = (&next, &f);
    pool.scope(|s| {
        for _ in 0..pool.current_num_threads() {
            s.spawn(move |_| {
                while !halted() {
                    let j = next.fetch_add(1, Ordering::SeqCst);
                    if j >= total {
                        break;
                    }
                    f(j);
                }
            });
        }
    });
}

/// A progress bar on a terminal, plain periodic lines otherwise.
struct Progress {
    bar: Option<ProgressBar>,
    total: u64,
    count: AtomicUsize,
    last_line: Mutex<Instant>,
    start: Instant,
}

impl Progress {
    fn new(total: u64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(total);
            if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} samples  {per_sec}  ETA {eta}") {
                b.set_style(style);
            }
            b
        });
        Self { bar, total, count: AtomicUsize::new(0), last_line: Mutex::new(Instant::now()), start: Instant::now() }
    }

    fn tick(&self) {
        let n = self.count.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some(b) = &self.bar {
            b.inc(1);
            return;
        }
        if let Ok(mut last) = self.last_line.lock()
            && (last.elapsed() >= Duration::from_secs(5) || n as u64 == self.total)
        {
            *last = Instant::now();
            let el = self.start.elapsed().as_secs_f64();
            let rate = n as f64 / el.max(1e-9);
            let eta = (self.total as f64 - n as f64) / rate.max(1e-9);
            eprintln!("  {n}/{} samples  {rate:.1}/s  ETA {eta:.0} s", self.total);
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A halt ends the workers at once, however many indices are left (2^64 - 1 here: visiting them would
    /// never end).
    #[test]
    fn a_halt_stops_the_indices_without_visiting_the_rest() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let visited = std::sync::atomic::AtomicU64::new(0);
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::scope(|s| {
            s.spawn(|| {
                let halted = || visited.load(Ordering::SeqCst) >= 3;
                for_each_index(&pool, u64::MAX, &halted, |_| {
                    visited.fetch_add(1, Ordering::SeqCst);
                });
                tx.send(()).unwrap();
            });
            let ended = rx.recv_timeout(Duration::from_secs(20));
            if ended.is_err() {
                eprintln!("the workers did not stop; aborting");
                std::process::abort();
            }
        });
        assert!((3..=4).contains(&visited.load(Ordering::SeqCst)));
        let all = std::sync::atomic::AtomicU64::new(0);
        for_each_index(&pool, 1000, &|| false, |j| {
            all.fetch_add(j + 1, Ordering::SeqCst);
        });
        assert_eq!(all.into_inner(), 1000 * 1001 / 2, "each index once");
    }
}
