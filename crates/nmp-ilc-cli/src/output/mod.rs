//! Files: every output is written whole (to a temporary file in the same folder, then renamed) or not at all,
//! into an output folder locked for the whole command ([`OutputDir`]). The one exception is a sweep's
//! samples.csv, appended in order and fsynced at each checkpoint (`campaigns::checkpoint`; [`adopt`] keeps a
//! resumed one as this command's file).

pub mod figure;
pub mod plots;

mod folder;
mod layout;
mod render;

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

use anyhow::{Context, Result};
use nmp_ilc::RunReport;
use serde::Serialize;

pub use folder::{OutputDir, finish_on_interrupt, interrupted};
use folder::{SESSION, TEMP_COUNTER, TEMP_MARK, TEMPS, list_in_manifest, lock};
use nmp_ilc_config::history::{Column, RunHistory};
pub use nmp_ilc_config::report::{ITERATION_COLUMNS, iteration_row, num};

/// Writes `bytes` to `path` atomically: a temporary sibling file, flushed, then renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_via_temp(path, "", |tmp| {
        let mut f = fs::File::create(tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        Ok(())
    })
}

/// Writes `path` whole or not at all: `write` fills a temporary sibling whose name is unique to this process
/// (`.NAME.nmp-ilc-PID-N.tmp` + `suffix`), which is then renamed over `path`. The temporary file is removed
/// when anything fails, and by Ctrl-C (see [`OutputDir`]); in the locked output folder, `path` is listed in
/// the manifest before it appears.
pub fn write_via_temp(path: &Path, suffix: &str, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().with_context(|| format!("{} has no file name", path.display()))?;
    let name = name.to_string_lossy().into_owned();
    let n = TEMP_COUNTER.fetch_add(1, Ordering::SeqCst);
    let tmp: PathBuf = dir.join(format!(".{name}{TEMP_MARK}{}-{n}.tmp{suffix}", std::process::id()));
    lock(&TEMPS).insert(tmp.clone());
    let result = write(&tmp).and_then(|()| {
        list_in_manifest(path, &name)?;
        fs::rename(&tmp, path).map_err(anyhow::Error::from)
    });
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    } else if let Some(s) = lock(&SESSION).as_mut()
        && path.parent() == Some(s.dir.as_path())
    {
        s.written.insert(name);
    }
    lock(&TEMPS).remove(&tmp);
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Continues `path`, a file already in the locked output folder, in place (a resumed sweep appends to its
/// samples.csv): listed in the manifest and kept as one of this command's files (no-op outside the folder).
pub fn adopt(path: &Path) -> Result<()> {
    let name = path.file_name().with_context(|| format!("{} has no file name", path.display()))?;
    let name = name.to_string_lossy().into_owned();
    list_in_manifest(path, &name)?;
    if let Some(s) = lock(&SESSION).as_mut()
        && path.parent() == Some(s.dir.as_path())
    {
        s.written.insert(name);
    }
    Ok(())
}

/// Builds a CSV in memory from a header and rows, then writes it atomically.
pub fn write_csv<R, I>(path: &Path, header: &[&str], rows: I) -> Result<()>
where
    I: IntoIterator<Item = R>,
    R: IntoIterator,
    R::Item: AsRef<[u8]>,
{
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)?;
    for r in rows {
        w.write_record(r)?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("csv: {e}"))?;
    write_atomic(path, &bytes)
}

/// Writes `iterations.csv`: [`ITERATION_COLUMNS`], and for a plant with m > 1 tracked outputs one column
/// `error_rms_<name>` per output (`output_names`; none for one output).
pub fn write_iterations(dir: &Path, report: &RunReport, output_names: &[String]) -> Result<()> {
    let extra: Vec<String> = if output_names.len() > 1 {
        output_names.iter().map(|n| format!("error_rms_{n}")).collect()
    } else {
        Vec::new()
    };
    let mut header: Vec<&str> = ITERATION_COLUMNS.to_vec();
    header.extend(extra.iter().map(String::as_str));
    let rows = report.iterations.iter().map(|m| {
        let mut row = iteration_row(m);
        row.extend((0..extra.len()).map(|j| num(m.error_rms_output(j))));
        row
    });
    write_csv(&dir.join("iterations.csv"), &header, rows)
}

/// Writes the time histories behind the figures, for every plant, with the columns the history names
/// ([`RunHistory::reference_columns`], [`RunHistory::trace_columns`], [`RunHistory::whole_run_columns`]):
/// `reference.csv` (one period of the reference), `traces.csv` (the recorded period of every iteration, after
/// a column `iteration`), `whole-run.csv` (x_e and e_y at every sample). A value a column lacks is empty.
pub fn write_time_histories(dir: &Path, h: &RunHistory) -> Result<()> {
    write_columns(&dir.join("reference.csv"), &h.reference_columns())?;
    let mut header: Vec<String> = vec!["iteration".into()];
    header.extend(h.trace_column_names());
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&header)?;
    for k in 0..h.iterations.len() {
        let cols = h.trace_columns(k).unwrap_or_default();
        let rows = cols.first().map_or(0, Column::len);
        for i in 0..rows {
            let row = std::iter::once(k.to_string()).chain(cols.iter().map(|c| c.get(i).map_or(String::new(), num)));
            w.write_record(row)?;
        }
    }
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("csv: {e}"))?;
    write_atomic(&dir.join("traces.csv"), &bytes)?;
    write_columns(&dir.join("whole-run.csv"), &h.whole_run_columns())
}

/// Writes `columns` as a CSV, one row per value of the first column.
fn write_columns(path: &Path, columns: &[Column<'_>]) -> Result<()> {
    let header: Vec<&str> = columns.iter().map(|c| c.name.as_str()).collect();
    let rows = columns.first().map_or(0, Column::len);
    write_csv(
        path,
        &header,
        (0..rows).map(|i| columns.iter().map(move |c| c.get(i).map_or(String::new(), num)).collect::<Vec<_>>()),
    )
}

/// Writes a JSON value atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value)?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}
