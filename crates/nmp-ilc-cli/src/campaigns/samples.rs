//! The records of a sweep: `sweep.json` (what identifies a campaign, for --resume and merge), and the rows of
//! `samples.csv` as written, read back one at a time and checked against a re-draw.

use std::io::Read;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use nmp_ilc::campaign::{Distribution, Outcome, SweepSpec};
use serde::{Deserialize, Serialize};

use super::cases::{finite, opt};
use super::draws::{ScatterColumn, SweepDraws};
use crate::output;

/// What identifies a campaign, stored as `sweep.json` beside `samples.csv` (for --resume and merge).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRecord {
    pub name: String,
    pub samples: u64,
    pub spread: f64,
    pub distribution: String,
    pub seed: u64,
    pub vary_disturbance: bool,
    pub vary_friction: bool,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vary: Vec<String>,
    pub growth_factor: f64,
    pub shard_index: u64,
    pub shard_count: u64,
    pub config_toml: String,
    /// The files the config refers to, with their SHA-256: `--resume` and `merge` refuse a file that has
    /// changed since (absent: none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub files: Vec<nmp_ilc_config::files::InputFile>,
}

impl SweepRecord {
    /// Checks that every file the campaign was started with still has its bytes (`--resume`, `merge`).
    ///
    /// # Errors
    /// The first changed file, naming its key, path and both digests.
    pub(super) fn check_files(&self) -> nmp_ilc_config::config::Result<()> {
        self.files.iter().try_for_each(nmp_ilc_config::files::InputFile::check_unchanged)
    }

    /// Whether `other` records the same campaign and shard. A config_toml written by an older version (its keys
    /// under their old names, `peak_to_peak_m`, other comments) is the same config when it reads as the same
    /// setup: both are compared as this version writes them.
    pub(super) fn same_as(&self, other: &Self) -> bool {
        self == other || self.current() == other.current()
    }

    /// This record with its config_toml as this version writes the setup it reads as (unchanged when it does
    /// not read: the comparison then sees the text).
    fn current(&self) -> Self {
        let paper = nmp_ilc_config::config::preset("paper");
        let setup = paper.and_then(|p| nmp_ilc_config::config::load_unchecked(&self.config_toml, "config_toml", &p));
        match setup {
            Ok(setup) => Self { config_toml: nmp_ilc_config::config::to_toml(&setup, &self.name), ..self.clone() },
            Err(_) => self.clone(),
        }
    }

    /// The first setting (key of sweep.json) in which two shards' campaigns differ, with both values; `None`
    /// for shards of one campaign (their config_toml compared as for [`SweepRecord::same_as`]).
    pub(super) fn first_difference(&self, other: &Self) -> Option<String> {
        if self.config_toml == other.config_toml {
            return self.first_difference_as_written(other);
        }
        self.current().first_difference_as_written(&other.current())
    }

    fn first_difference_as_written(&self, other: &Self) -> Option<String> {
        let show = |v: &serde_json::Value| {
            let t = v.to_string();
            if t.chars().count() > 60 { format!("{}...", t.chars().take(60).collect::<String>()) } else { t }
        };
        let (a, b) = (serde_json::to_value(self).ok()?, serde_json::to_value(other).ok()?);
        let keys = ["name", "samples", "spread", "distribution", "seed", "vary_disturbance", "vary_friction", "vary"];
        for key in keys.into_iter().chain(["growth_factor", "config_toml"]) {
            let (x, y) = (&a[key], &b[key]);
            if x == y {
                continue;
            }
            if key == "config_toml" {
                let line = self.config_toml.lines().zip(other.config_toml.lines()).position(|(p, q)| p != q);
                let at = line.map_or_else(|| "its length".to_string(), |n| format!("line {}", n + 1));
                return Some(format!("config_toml (the plant and controller config; first at {at})"));
            }
            return Some(format!("{key} ({} vs {})", show(x), show(y)));
        }
        None
    }
}

/// The draws of a campaign recorded in sweep.json: its spec and its draws, from the stored config.
pub(super) fn recorded_campaign(rec: &SweepRecord) -> Result<(SweepSpec, SweepDraws)> {
    let distribution = Distribution::from_name(&rec.distribution)
        .with_context(|| format!("distribution {:?} is not uniform or normal", rec.distribution))?;
    let spec = SweepSpec { spread: rec.spread, distribution, seed: rec.seed };
    let paper = nmp_ilc_config::config::preset("paper")?;
    let mut setup =
        nmp_ilc_config::config::load_unchecked(&rec.config_toml, "config_toml", &paper).context("config_toml")?;
    setup.simulation.divergence_factor = Some(rec.growth_factor);
    let vary = (!rec.vary.is_empty()).then_some(&rec.vary[..]);
    let draws = SweepDraws::new(setup, vary, rec.vary_disturbance, rec.vary_friction)?;
    Ok((spec, draws))
}

/// One row of `samples.csv`.
#[derive(Debug, Clone)]
pub(super) struct SampleRow {
    pub(super) index: u64,
    /// Its line in samples.csv (the header is line 1).
    pub(super) line: usize,
    pub(super) fields: Vec<String>,
    pub(super) final_error_rms: f64,
    pub(super) diverged: bool,
    /// The x values of the scatter figure's panels (one per drawn parameter).
    pub(super) plotted: Vec<f64>,
}

pub(super) fn sample_row(mut f: Vec<String>, index: u64, plotted: Vec<f64>, o: &Outcome) -> SampleRow {
    f.extend([
        finite(o.final_error_rms),
        finite(o.min_error_rms),
        opt(o.first_below_1e3),
        opt(o.first_below_1e4),
        o.diverged.to_string(),
        o.reason.clone().unwrap_or_default(),
    ]);
    SampleRow { index, line: 0, fields: f, final_error_rms: o.final_error_rms, diverged: o.diverged, plotted }
}

/// Checks a row of a resumed `samples.csv` against the campaign: its index is one of the shard's samples,
/// and its drawn columns equal a re-draw from (seed, index).
pub(super) fn check_resumed_row(
    header: &[String],
    spec: &SweepSpec,
    draws: &SweepDraws,
    samples: u64,
    (shard_index, shard_count): (u64, u64),
    row: &SampleRow,
) -> Result<()> {
    let i = row.index;
    if i >= samples || i % shard_count != shard_index - 1 {
        bail!("row {}: sample {i} is not one of the {samples} samples of shard {shard_index}/{shard_count}", row.line);
    }
    let (expected, _, _) = draws.sample(spec, i)?;
    if row.fields.get(..expected.len()) != Some(&expected[..]) {
        let column = (0..expected.len())
            .find(|&k| row.fields.get(k) != Some(&expected[k]))
            .and_then(|k| header.get(k).map(|h| format!(", column {h}")))
            .unwrap_or_default();
        bail!(
            "row {}{column}: the drawn values of sample {i} are not those of seed {} (row {:?})",
            row.line,
            spec.seed,
            row.fields
        );
    }
    check_result_columns(header, row)
}

/// The result columns of a row read back: final_error_rms and min_error_rms finite numbers (or empty: no
/// iteration completed), first_below_* whole numbers or empty, diverged true or false.
fn check_result_columns(header: &[String], row: &SampleRow) -> Result<()> {
    for (k, name) in header.iter().enumerate() {
        let v = row.fields.get(k).map_or("", String::as_str);
        let ok = match name.as_str() {
            "final_error_rms" | "min_error_rms" => v.is_empty() || v.parse::<f64>().is_ok_and(f64::is_finite),
            "first_below_1e-3" | "first_below_1e-4" => v.is_empty() || v.parse::<usize>().is_ok(),
            "diverged" => matches!(v, "true" | "false"),
            _ => true,
        };
        if !ok {
            let want = match name.as_str() {
                "diverged" => "true or false",
                "final_error_rms" | "min_error_rms" => "a finite number or empty",
                _ => "a whole number or empty",
            };
            bail!("row {}, column {name}: {v:?} is not {want}", row.line);
        }
    }
    Ok(())
}

/// The rows of a `samples.csv`, read one at a time (in constant memory), with the x values of the scatter
/// panels from the columns `plotted`; the header under today's names ([`nmp_ilc_config::names`]), whichever
/// version wrote the file.
pub(super) struct SamplesReader {
    path: PathBuf,
    header: Vec<String>,
    /// Whether the header is written under today's names.
    current: bool,
    reader: csv::Reader<std::io::Take<std::fs::File>>,
    columns: (usize, usize, usize),
    panels: Vec<(usize, f64)>,
    record: csv::StringRecord,
    line: usize,
}

impl SamplesReader {
    /// Opens `path`, reading its first `length` bytes (all of it for `None`), and reads its header.
    pub(super) fn open(path: &Path, plotted: &[ScatterColumn], length: Option<u64>) -> Result<Self> {
        let file = std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
        let mut reader = csv::Reader::from_reader(file.take(length.unwrap_or(u64::MAX)));
        let written: Vec<String> = reader
            .headers()
            .with_context(|| format!("{}: cannot read its header line (not a samples.csv?)", path.display()))?
            .iter()
            .map(str::to_string)
            .collect();
        // The columns under today's names (a folder of an older version has `final_xe_rms_m`, ...).
        let header = nmp_ilc_config::names::current_header(&written.iter().map(String::as_str).collect::<Vec<_>>());
        let col = |name: &str| {
            header.iter().position(|h| h == name).with_context(|| format!("{} has no column {name}", path.display()))
        };
        let columns = (col("sample")?, col("final_error_rms")?, col("diverged")?);
        let panels: Vec<(usize, f64)> =
            plotted.iter().map(|p| Ok((col(&p.column)?, p.scale))).collect::<Result<_>>()?;
        Ok(Self {
            path: path.to_path_buf(),
            current: header == written,
            header,
            reader,
            columns,
            panels,
            record: csv::StringRecord::new(),
            line: 1,
        })
    }

    /// The header, under today's names.
    pub(super) fn header(&self) -> &[String] {
        &self.header
    }

    /// Whether the file's header is written under today's names.
    pub(super) fn header_is_current(&self) -> bool {
        self.current
    }

    /// The next row, `None` at the end.
    pub(super) fn next_row(&mut self) -> Result<Option<SampleRow>> {
        let path = &self.path;
        let more = self
            .reader
            .read_record(&mut self.record)
            .with_context(|| format!("{}: malformed row {} (not a samples.csv?)", path.display(), self.line + 1))?;
        if !more {
            return Ok(None);
        }
        self.line += 1;
        let (line, rec) = (self.line, &self.record);
        let parse = |c: usize| -> Result<f64> {
            match rec.get(c).unwrap_or("") {
                "" => Ok(f64::NAN), // a case that completed no iteration
                field => field.parse::<f64>().with_context(|| format!("{}: bad number in row {line}", path.display())),
            }
        };
        let (ci, cf, cd) = self.columns;
        Ok(Some(SampleRow {
            index: rec
                .get(ci)
                .unwrap_or("")
                .parse()
                .with_context(|| format!("{}: bad sample index in row {line}", path.display()))?,
            line,
            fields: rec.iter().map(str::to_string).collect(),
            final_error_rms: parse(cf)?,
            diverged: rec.get(cd) == Some("true"),
            plotted: self.panels.iter().map(|&(c, scale)| Ok(parse(c)? / scale)).collect::<Result<_>>()?,
        }))
    }
}

/// Writes `sweep.json` into `dir`: the one place that writes it (a sweep before its first sample, a merge).
pub(super) fn write_sweep_record(dir: &Path, record: &SweepRecord) -> Result<()> {
    output::write_json(&dir.join("sweep.json"), record)
}

/// A row as samples.csv holds it: its fields as CSV, with the newline.
pub(super) fn csv_line<I>(fields: I) -> Result<Vec<u8>>
where
    I: IntoIterator,
    I::Item: AsRef<[u8]>,
{
    let mut w = csv::Writer::from_writer(Vec::with_capacity(256));
    w.write_record(fields)?;
    w.into_inner().map_err(|e| anyhow::anyhow!("csv: {e}"))
}
