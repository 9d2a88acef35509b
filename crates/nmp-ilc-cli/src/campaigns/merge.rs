//! `nmp-ilc merge`: the folders of sharded sweeps merged into one campaign (every row checked against its
//! campaign's draws, each sample in one folder only).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use nmp_ilc::campaign::SweepSpec;

use super::draws::SweepDraws;
use super::samples::{SampleRow, SweepRecord, check_resumed_row, read_samples, recorded_campaign, write_sweep_outputs};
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

pub fn merge(args: &MergeArgs) -> Result<(), Failure> {
    let bad = |e: anyhow::Error| Failure::BadInput(e);
    let canonical = |p: &Path| std::fs::canonicalize(p).ok();
    if let Some(out) = canonical(&args.out)
        && args.dirs.iter().any(|d| canonical(d).as_ref() == Some(&out))
    {
        return Err(bad(anyhow::anyhow!(
            "--out {} is one of the folders to merge: choose a new folder",
            args.out.display()
        )));
    }
    let mut first: Option<(SweepRecord, Vec<String>)> = None;
    let mut rows: BTreeMap<u64, SampleRow> = BTreeMap::new();
    let mut origin: BTreeMap<u64, &Path> = BTreeMap::new();
    let mut shards = std::collections::BTreeSet::new();
    let mut campaign: Option<(SweepSpec, SweepDraws)> = None;
    for dir in &args.dirs {
        let text = std::fs::read_to_string(dir.join("sweep.json"))
            .with_context(|| format!("{}: no sweep.json (not a sweep folder?)", dir.display()))
            .map_err(bad)?;
        let rec: SweepRecord = serde_json::from_str(&text)
            .with_context(|| format!("{}: unreadable sweep.json", dir.display()))
            .map_err(bad)?;
        rec.check_files().with_context(|| format!("{}/sweep.json", dir.display())).map_err(bad)?;
        if let Some((r0, _)) = &first
            && let Some(key) = r0.first_difference(&rec)
        {
            return Err(bad(anyhow::anyhow!(
                "{}: a different campaign than {}: sweep.json differs in {key}",
                dir.display(),
                args.dirs[0].display()
            )));
        }
        if campaign.is_none() {
            campaign =
                Some(recorded_campaign(&rec).with_context(|| format!("{}/sweep.json", dir.display())).map_err(bad)?);
        }
        let Some((spec, draws)) = campaign.as_ref() else {
            return Err(bad(anyhow::anyhow!("{}: no campaign read", dir.display())));
        };
        let csv_path = dir.join("samples.csv");
        let (header, part) = read_samples(&csv_path, &draws.scatter_columns()).map_err(bad)?;
        match &first {
            None => first = Some((rec.clone(), header.clone())),
            Some((_, h0)) if *h0 != header => {
                return Err(bad(anyhow::anyhow!(
                    "{}: a different campaign than {}: samples.csv has other columns",
                    dir.display(),
                    args.dirs[0].display()
                )));
            }
            Some(_) => {}
        }
        shards.insert((rec.shard_index, rec.shard_count));
        for r in part {
            check_resumed_row(&header, spec, draws, rec.samples, (rec.shard_index, rec.shard_count), &r)
                .with_context(|| format!("{}", csv_path.display()))
                .map_err(bad)?;
            let (index, line) = (r.index, r.line);
            if rows.insert(index, r).is_some() {
                let other = origin.get(&index).map_or_else(|| dir.display().to_string(), |d| d.display().to_string());
                return Err(bad(anyhow::anyhow!(
                    "{}: sample {index} (row {line}) is also in {other}/samples.csv; each sample must be in one folder \
                     only (the same shard given twice?)",
                    csv_path.display()
                )));
            }
            origin.insert(index, dir.as_path());
        }
    }
    let Some((rec, header)) = first else { return Err(bad(anyhow::anyhow!("no folders to merge"))) };
    let folder = output::OutputDir::lock(&args.out)?;
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let Some((_, draws)) = campaign.as_ref() else { return Err(bad(anyhow::anyhow!("no campaign read"))) };
    let labels = draws.labels();
    write_sweep_outputs(&args.out, &header, &rows, rec.samples, &labels, &draws.error_unit())?;
    let merged = SweepRecord { shard_index: 1, shard_count: 1, ..rec.clone() };
    output::write_json(&args.out.join("sweep.json"), &merged)?;
    folder.finish()?;
    println!(
        "merged {} folders ({} shards): {} of {} samples -> {}",
        args.dirs.len(),
        shards.len(),
        rows.len(),
        rec.samples,
        args.out.display()
    );
    if (rows.len() as u64) < rec.samples {
        println!("note: {} samples are missing (shards not run or interrupted)", rec.samples - rows.len() as u64);
    }
    Ok(())
}
