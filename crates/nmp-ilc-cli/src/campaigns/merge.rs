//! `nmp-ilc merge`: the folders of sharded sweeps merged into one campaign, streamed: each shard's sorted
//! samples.csv is read one row at a time and the rows are merged by sample index (every row checked against
//! its campaign's draws, each sample in one folder only), so the memory does not grow with the samples.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow};
use clap::Args;

use super::checkpoint::SamplesFile;
use super::resume::whole_lines;
use super::samples::{SampleRow, SamplesReader, SweepRecord, check_resumed_row, recorded_campaign, write_sweep_record};
use crate::output;
use nmp_ilc_config::Failure;

/// `nmp-ilc merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard folders (each with samples.csv and sweep.json).
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Output folder for the merged campaign.
    #[arg(long, value_name = "DIR", default_value = "results/merged-sweep")]
    pub out: PathBuf,
}

/// A shard folder being merged: its campaign and its rows, read in order.
struct ShardRows<'a> {
    dir: &'a Path,
    csv: PathBuf,
    record: SweepRecord,
    rows: SamplesReader,
    /// The index of the last row read.
    last: Option<u64>,
}

pub fn merge(args: &MergeArgs) -> Result<(), Failure> {
    let bad = |e: anyhow::Error| Failure::BadInput(e);
    let canonical = |p: &Path| std::fs::canonicalize(p).ok();
    if let Some(out) = canonical(&args.out)
        && args.dirs.iter().any(|d| canonical(d).as_ref() == Some(&out))
    {
        return Err(bad(anyhow!("--out {} is one of the folders to merge: choose a new folder", args.out.display())));
    }
    // Every folder's sweep.json and the header of its samples.csv, before anything is written.
    let mut shards: Vec<ShardRows<'_>> = Vec::with_capacity(args.dirs.len());
    let mut campaign = None;
    for dir in &args.dirs {
        let text = std::fs::read_to_string(dir.join("sweep.json"))
            .with_context(|| format!("{}: no sweep.json (not a sweep folder?)", dir.display()))
            .map_err(bad)?;
        let record: SweepRecord = serde_json::from_str(&text)
            .with_context(|| format!("{}: unreadable sweep.json", dir.display()))
            .map_err(bad)?;
        record.check_files().with_context(|| format!("{}/sweep.json", dir.display())).map_err(bad)?;
        if let Some(s0) = shards.first()
            && let Some(key) = s0.record.first_difference(&record)
        {
            return Err(bad(anyhow!(
                "{}: a different campaign than {}: sweep.json differs in {key}",
                dir.display(),
                args.dirs[0].display()
            )));
        }
        if campaign.is_none() {
            campaign =
                Some(recorded_campaign(&record).with_context(|| format!("{}/sweep.json", dir.display())).map_err(bad)?);
        }
        let Some((_, draws)) = campaign.as_ref() else {
            return Err(bad(anyhow!("{}: no campaign read", dir.display())));
        };
        let csv = dir.join("samples.csv");
        let rows = SamplesReader::open(&csv, &draws.scatter_columns(), None).map_err(bad)?;
        if let (_, Some(text)) = whole_lines(&csv).map_err(bad)? {
            return Err(bad(anyhow!(
                "{}: its last line has no newline (a write cut short: {text:?}); complete the shard with `nmp-ilc \
                 sweep ... --resume {}` first",
                csv.display(),
                dir.display()
            )));
        }
        if let Some(s0) = shards.first()
            && s0.rows.header() != rows.header()
        {
            return Err(bad(anyhow!(
                "{}: a different campaign than {}: samples.csv has other columns",
                dir.display(),
                args.dirs[0].display()
            )));
        }
        shards.push(ShardRows { dir, csv, record, rows, last: None });
    }
    let (Some((spec, draws)), Some(s0)) = (campaign.as_ref(), shards.first()) else {
        return Err(bad(anyhow!("no folders to merge")));
    };
    let (rec, header_owned) = (s0.record.clone(), s0.rows.header().to_vec());
    let header: Vec<&str> = header_owned.iter().map(String::as_str).collect();
    let folder = output::OutputDir::lock(&args.out)?;
    // The rows, merged by index into samples.csv (written whole: a refused row leaves no file).
    let mut refused: Option<anyhow::Error> = None;
    let mut merged = None;
    let written = output::write_via_temp(&args.out.join("samples.csv"), "", |tmp| {
        let mut file = SamplesFile::create_plain(tmp, &header)?;
        let mut next: Vec<Option<SampleRow>> = Vec::with_capacity(shards.len());
        let mut heap = BinaryHeap::new();
        let pull = |s: &mut ShardRows<'_>| -> Result<Option<SampleRow>> {
            let Some(row) = s.rows.next_row()? else { return Ok(None) };
            let (h, r) = (s.rows.header(), &s.record);
            check_resumed_row(h, spec, draws, r.samples, (r.shard_index, r.shard_count), &row)
                .with_context(|| s.csv.display().to_string())?;
            if let Some(last) = s.last
                && row.index <= last
            {
                let what = if row.index == last {
                    format!("holds sample {last} twice")
                } else {
                    format!(
                        "is not sorted by sample (a folder of an older version?): `nmp-ilc sweep ... --resume {}` \
                         with its command rewrites it in order",
                        s.dir.display()
                    )
                };
                return Err(anyhow!(
                    "{}: row {}: sample {} after sample {last}: it {what}",
                    s.csv.display(),
                    row.line,
                    row.index
                ));
            }
            s.last = Some(row.index);
            Ok(Some(row))
        };
        let mut step = || -> Result<()> {
            for (k, s) in shards.iter_mut().enumerate() {
                let row = pull(s)?;
                if let Some(r) = &row {
                    heap.push(Reverse((r.index, k)));
                }
                next.push(row);
            }
            while let Some(Reverse((index, k))) = heap.pop() {
                let Some(row) = next[k].take() else { continue };
                if let Some(&Reverse((other_index, k2))) = heap.peek()
                    && other_index == index
                {
                    let line = next[k2].as_ref().map_or(0, |r| r.line);
                    return Err(anyhow!(
                        "{}: sample {index} (row {line}) is also in {}/samples.csv; each sample must be in one \
                         folder only (the same shard given twice?)",
                        shards[k2].csv.display(),
                        shards[k].dir.display()
                    ));
                }
                file.push(&row)?;
                next[k] = pull(&mut shards[k])?;
                if let Some(r) = &next[k] {
                    heap.push(Reverse((r.index, k)));
                }
            }
            Ok(())
        };
        if let Err(e) = step() {
            refused = Some(e);
            return Err(anyhow!("merge refused"));
        }
        merged = Some(file.finish()?.0);
        Ok(())
    });
    if let Some(e) = refused {
        return Err(bad(e));
    }
    written.map_err(Failure::Other)?;
    let tally = merged.ok_or_else(|| Failure::Other(anyhow!("{}: nothing merged", args.out.display())))?;
    tally
        .write_outputs(&args.out, rec.samples, &draws.scatter_columns(), &draws.labels(), &draws.error_unit())
        .map_err(Failure::Other)?;
    write_sweep_record(&args.out, &SweepRecord { shard_index: 1, shard_count: 1, ..rec.clone() })?;
    folder.finish()?;
    let distinct: std::collections::BTreeSet<(u64, u64)> =
        shards.iter().map(|s| (s.record.shard_index, s.record.shard_count)).collect();
    say!(
        "merged {} folders ({} shards): {} of {} samples -> {}",
        args.dirs.len(),
        distinct.len(),
        tally.count(),
        rec.samples,
        args.out.display()
    );
    if tally.count() < rec.samples {
        say!("note: {} samples are missing (shards not run or interrupted)", rec.samples - tally.count());
    }
    Ok(())
}
