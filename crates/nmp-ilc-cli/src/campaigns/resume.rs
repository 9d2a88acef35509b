//! `sweep --resume`: the samples.csv of an interrupted sweep read back, every row checked against the
//! campaign, and opened again for appending.
//!
//! A folder written by this version holds the first samples of its shard in order (its checkpoints append
//! in index order): it is appended to in place, after dropping a last line cut short by a crash (the only
//! damage tolerated; reported on stderr). A folder of an older version (other column names, rows with gaps
//! or out of order) is rewritten once, sorted and under today's names; its rows after the first gap wait in
//! the reorder buffer until the samples before them are done.

use std::collections::BTreeMap;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use nmp_ilc::campaign::SweepSpec;

use super::checkpoint::SamplesFile;
use super::draws::SweepDraws;
use super::samples::{SampleRow, SamplesReader, check_resumed_row};
use super::summary::Tally;
use crate::output;
use nmp_ilc_config::Failure;

/// The campaign a resumed samples.csv must belong to.
pub(super) struct Campaign<'a> {
    pub(super) spec: &'a SweepSpec,
    pub(super) draws: &'a SweepDraws,
    pub(super) samples: u64,
    pub(super) shard: (u64, u64),
}

impl Campaign<'_> {
    /// The position in the shard of sample `index` (one of the shard's).
    fn position(&self, index: u64) -> u64 {
        index.saturating_sub(self.shard.0 - 1) / self.shard.1
    }
}

/// A resumed samples.csv: open for appending, and the rows of an older version's file after its first gap.
pub(super) struct Resumed {
    pub(super) file: SamplesFile,
    /// The rows at positions after the first gap, by position.
    pub(super) pending: BTreeMap<u64, SampleRow>,
}

impl Resumed {
    /// The samples done: in the file and waiting.
    pub(super) fn done(&self) -> u64 {
        self.file.tally().count() + self.pending.len() as u64
    }
}

/// Reads `dir/samples.csv` (checking every row; nothing is changed when one is refused) and opens it to
/// append to; a new one when there is none.
pub(super) fn resume(dir: &Path, header: &[&str], campaign: &Campaign<'_>) -> Result<Resumed, Failure> {
    let bad = |e: anyhow::Error| Failure::BadInput(e);
    let path = dir.join("samples.csv");
    if !path.exists() {
        let file = SamplesFile::create(&path, header).map_err(Failure::Other)?;
        return Ok(Resumed { file, pending: BTreeMap::new() });
    }
    let belongs = |e: anyhow::Error| {
        bad(e.context(format!(
            "--resume {}: samples.csv does not belong to the campaign of sweep.json; start a new sweep (without \
             --resume) or use another folder",
            dir.display()
        )))
    };
    let (length, cut) = whole_lines(&path).map_err(bad)?;
    let plotted = campaign.draws.scatter_columns();
    let open = || -> Result<SamplesReader, Failure> {
        let rows = SamplesReader::open(&path, &plotted, Some(length)).map_err(bad)?;
        if rows.header() != header {
            return Err(bad(anyhow!("--resume {}: samples.csv has other columns", dir.display())));
        }
        Ok(rows)
    };
    // First every row is checked; `in_order`: the rows are the shard's first ones, in order.
    let mut rows = open()?;
    let (mut count, mut in_order) = (0u64, rows.header_is_current());
    while let Some(row) = rows.next_row().map_err(bad)? {
        let h = rows.header();
        check_resumed_row(h, campaign.spec, campaign.draws, campaign.samples, campaign.shard, &row).map_err(belongs)?;
        in_order &= campaign.position(row.index) == count;
        count += 1;
    }
    if let Some(text) = &cut {
        eprintln!(
            "--resume {}: the last line of samples.csv has no newline (a write cut short): dropped, its sample \
             runs again: {text:?}",
            dir.display()
        );
    }
    let mut rows = open()?;
    if in_order {
        let mut tally = Tally::default();
        while let Some(row) = rows.next_row().map_err(bad)? {
            tally.add(&row);
        }
        let file = SamplesFile::continue_at(&path, length, tally, 0).map_err(Failure::Other)?;
        return Ok(Resumed { file, pending: BTreeMap::new() });
    }
    // A file of an older version: sorted here, each sample once.
    let mut all: BTreeMap<u64, SampleRow> = BTreeMap::new();
    while let Some(row) = rows.next_row().map_err(bad)? {
        let index = row.index;
        if all.insert(campaign.position(index), row).is_some() {
            return Err(bad(anyhow!("--resume {}: samples.csv holds sample {index} twice", dir.display())));
        }
    }
    let gap = (0u64..).zip(all.keys()).find(|(k, p)| k != *p).map_or(all.len() as u64, |(k, _)| k);
    let pending = all.split_off(&gap);
    let mut done = None;
    output::write_via_temp(&path, "", |tmp| {
        let mut f = SamplesFile::create_plain(tmp, header)?;
        for row in all.values() {
            f.push(row)?;
        }
        f.checkpoint()?;
        let length = f.length();
        done = Some((f.finish()?, length));
        Ok(())
    })
    .map_err(Failure::Other)?;
    let ((tally, written), length) = done.ok_or_else(|| Failure::Other(anyhow!("{} not rewritten", path.display())))?;
    let file = SamplesFile::continue_at(&path, length, tally, written).map_err(Failure::Other)?;
    Ok(Resumed { file, pending })
}

/// The length of the whole lines of `path` (up to its last newline), and the text after them, if any.
pub(super) fn whole_lines(path: &Path) -> Result<(u64, Option<String>)> {
    let mut f = std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let len = f.metadata().with_context(|| format!("cannot read {}", path.display()))?.len();
    let mut end = len;
    let mut chunk = vec![0u8; 64 * 1024];
    while end > 0 {
        let start = end.saturating_sub(chunk.len() as u64);
        let part = &mut chunk[..(end - start) as usize];
        f.seek(SeekFrom::Start(start))
            .and_then(|_| f.read_exact(part))
            .with_context(|| format!("cannot read {}", path.display()))?;
        if let Some(k) = part.iter().rposition(|&b| b == b'\n') {
            let keep = start + k as u64 + 1;
            if keep == len {
                return Ok((len, None));
            }
            let mut tail = Vec::new();
            f.seek(SeekFrom::Start(keep))
                .and_then(|_| f.take(len - keep).read_to_end(&mut tail))
                .with_context(|| format!("cannot read {}", path.display()))?;
            let text: String = String::from_utf8_lossy(&tail).chars().take(120).collect();
            return Ok((keep, Some(text)));
        }
        end = start;
    }
    if len == 0 {
        return Ok((0, None));
    }
    bail!("{}: no complete line (not even its header): not a samples.csv", path.display())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_last_line_without_newline_is_cut_off() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("samples.csv");
        std::fs::write(&p, "sample,x\n0,1\n1,2").unwrap();
        assert_eq!(whole_lines(&p).unwrap(), (13, Some("1,2".to_string())));
        std::fs::write(&p, "sample,x\n0,1\n").unwrap();
        assert_eq!(whole_lines(&p).unwrap(), (13, None));
        std::fs::write(&p, "sample,x").unwrap();
        assert!(whole_lines(&p).is_err());
        std::fs::write(&p, "").unwrap();
        assert_eq!(whole_lines(&p).unwrap(), (0, None));
    }
}
