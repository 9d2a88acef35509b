//! samples.csv as a sweep or a merge writes it: rows appended in index order and made durable at each
//! checkpoint, through a bounded reorder buffer.
//!
//! Guarantees:
//! - The file is sorted by sample at every moment: a row is appended only once every row before it in the
//!   shard is (rows finished early wait in the [`Reorder`] buffer, at most [`Window`]'s capacity positions
//!   ahead; the workers wait before taking a sample further ahead).
//! - A row reaches the file in one write, so a crash can cut only the last line (which `--resume` drops).
//! - [`SamplesFile::checkpoint`] flushes and fsyncs the rows so far, and fails when samples.csv is no longer
//!   this file (removed or replaced): the sweep then stops.
//! - Each byte is written once: the bytes written over a campaign are the final file's (plus one rewrite of
//!   a folder of an older version on `--resume`), not one copy per checkpoint.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

use anyhow::{Context, Result, bail};

use super::samples::{SampleRow, csv_line};
use super::summary::Tally;
use crate::output;

/// The buffer between the rows and the file: flushed when full, at each checkpoint and at the end.
const BUFFER_BYTES: usize = 64 * 1024;

/// A writer that counts the bytes it passes on.
struct Counted<W> {
    inner: W,
    bytes: u64,
}

impl<W: Write> Write for Counted<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.bytes += n as u64;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// samples.csv open for appending, with the [`Tally`] of its rows.
pub(super) struct SamplesFile {
    path: PathBuf,
    out: BufWriter<Counted<File>>,
    /// The file's length once the buffer is written.
    length: u64,
    /// Bytes written before this file was opened for appending (its header, a rewrite).
    earlier: u64,
    tally: Tally,
}

impl SamplesFile {
    /// A new samples.csv holding only `header`, written whole (atomically), then opened for appending.
    pub(super) fn create(path: &Path, header: &[&str]) -> Result<Self> {
        let bytes = csv_line(header)?;
        output::write_atomic(path, &bytes)?;
        Self::continue_at(path, bytes.len() as u64, Tally::default(), bytes.len() as u64)
    }

    /// A new file at `path` (a temporary file of the caller's) holding `header`, open for appending.
    pub(super) fn create_plain(path: &Path, header: &[&str]) -> Result<Self> {
        let bytes = csv_line(header)?;
        let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let mut f = Self::over(path, file, 0, Tally::default(), 0);
        f.out.write_all(&bytes).with_context(|| format!("cannot write {}", path.display()))?;
        f.length = bytes.len() as u64;
        Ok(f)
    }

    /// Continues the samples.csv at `path`, whose first `length` bytes are whole rows counted in `tally`
    /// (anything after them is cut off), in place; `earlier` bytes were written into it already.
    pub(super) fn continue_at(path: &Path, length: u64, tally: Tally, earlier: u64) -> Result<Self> {
        let open = || -> Result<File> {
            let mut file = OpenOptions::new().write(true).open(path)?;
            file.set_len(length)?;
            file.seek(SeekFrom::Start(length))?;
            Ok(file)
        };
        let file = open().with_context(|| format!("cannot open {} to append to it", path.display()))?;
        output::adopt(path)?;
        Ok(Self::over(path, file, length, tally, earlier))
    }

    fn over(path: &Path, file: File, length: u64, tally: Tally, earlier: u64) -> Self {
        let out = BufWriter::with_capacity(BUFFER_BYTES, Counted { inner: file, bytes: 0 });
        Self { path: path.to_path_buf(), out, length, earlier, tally }
    }

    /// Appends `row`, the next in index order.
    pub(super) fn push(&mut self, row: &SampleRow) -> Result<()> {
        let line = csv_line(&row.fields)?;
        self.out.write_all(&line).with_context(|| format!("cannot write {}", self.path.display()))?;
        self.length += line.len() as u64;
        self.tally.add(row);
        Ok(())
    }

    /// Makes the rows so far durable (flushed and fsynced), and checks that samples.csv is still this file.
    pub(super) fn checkpoint(&mut self) -> Result<()> {
        let path = &self.path;
        self.out.flush().with_context(|| format!("cannot write {}", path.display()))?;
        self.out.get_ref().inner.sync_data().with_context(|| format!("cannot sync {}", path.display()))?;
        let meta = std::fs::metadata(path).with_context(|| format!("{} is gone", path.display()))?;
        if !meta.is_file() || meta.len() != self.length {
            bail!("{} was removed or replaced while the sweep wrote it", path.display());
        }
        Ok(())
    }

    /// The rows counted so far.
    pub(super) fn tally(&self) -> &Tally {
        &self.tally
    }

    /// The bytes written into the file so far (its header, a rewrite, the rows appended).
    pub(super) fn bytes_written(&self) -> u64 {
        self.earlier + self.out.get_ref().bytes
    }

    /// The file's length.
    pub(super) fn length(&self) -> u64 {
        self.length
    }

    /// The last checkpoint, then the tally and the bytes written.
    pub(super) fn finish(mut self) -> Result<(Tally, u64)> {
        self.checkpoint()?;
        let written = self.bytes_written();
        Ok((self.tally, written))
    }
}

/// The rows finished ahead of the next one to write, by position in the shard.
#[derive(Debug, Default)]
pub(super) struct Reorder {
    next: u64,
    pending: BTreeMap<u64, SampleRow>,
}

impl Reorder {
    /// A buffer whose next row to write is at `next`, holding `pending` (rows of a resumed file after a gap).
    pub(super) fn new(next: u64, pending: BTreeMap<u64, SampleRow>) -> Self {
        Self { next, pending }
    }

    pub(super) fn insert(&mut self, position: u64, row: SampleRow) {
        self.pending.insert(position, row);
    }

    /// The row at the next position, when it is finished.
    pub(super) fn pop_ready(&mut self) -> Option<SampleRow> {
        let row = self.pending.remove(&self.next)?;
        self.next += 1;
        Some(row)
    }

    /// The next position to write.
    pub(super) fn next(&self) -> u64 {
        self.next
    }

    /// The rows waiting.
    pub(super) fn waiting(&self) -> usize {
        self.pending.len()
    }
}

/// How far ahead of the next row to write the workers may take samples: a worker waits before a position
/// `capacity` or more ahead, so the reorder buffer holds fewer than `capacity` rows.
pub(super) struct Window {
    next: Mutex<u64>,
    moved: Condvar,
    capacity: u64,
}

impl Window {
    pub(super) fn new(next: u64, capacity: u64) -> Self {
        Self { next: Mutex::new(next), moved: Condvar::new(), capacity: capacity.max(1) }
    }

    /// Waits until `position` is inside the window; false when `halted()` said stop first (checked at least
    /// every 50 ms: a signal cannot wake the wait).
    pub(super) fn enter(&self, position: u64, halted: &dyn Fn() -> bool) -> bool {
        let mut next = self.next.lock().unwrap_or_else(|e| e.into_inner());
        while position >= next.saturating_add(self.capacity) {
            if halted() {
                return false;
            }
            next = match self.moved.wait_timeout(next, Duration::from_millis(50)) {
                Ok((n, _)) => n,
                Err(e) => e.into_inner().0,
            };
        }
        true
    }

    /// The next row to write is now at `next`.
    pub(super) fn advance(&self, next: u64) {
        *self.next.lock().unwrap_or_else(|e| e.into_inner()) = next;
        self.moved.notify_all();
    }

    /// Wakes every waiting worker (to see a halt).
    pub(super) fn wake(&self) {
        self.moved.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(index: u64) -> SampleRow {
        SampleRow {
            index,
            line: 0,
            fields: vec![index.to_string(), "x,y".into()],
            final_error_rms: 1e-3,
            diverged: false,
            plotted: Vec::new(),
        }
    }

    #[test]
    fn rows_leave_the_buffer_in_order() {
        let mut r = Reorder::new(0, BTreeMap::new());
        r.insert(2, row(2));
        r.insert(1, row(1));
        assert!(r.pop_ready().is_none(), "0 is not finished");
        r.insert(0, row(0));
        let order: Vec<u64> = std::iter::from_fn(|| r.pop_ready()).map(|x| x.index).collect();
        assert_eq!(order, [0, 1, 2]);
        assert_eq!((r.next(), r.waiting()), (3, 0));
    }

    /// A worker ahead of the window waits for the writer, and a halt lets it go without its sample.
    #[test]
    fn the_window_holds_workers_back_until_the_writer_moves() {
        let w = Window::new(0, 2);
        assert!(w.enter(1, &|| false));
        assert!(!w.enter(2, &|| true), "halted while outside the window");
        std::thread::scope(|s| {
            let waiting = s.spawn(|| w.enter(5, &|| false));
            w.advance(4);
            assert!(waiting.join().unwrap());
        });
    }

    /// Appended rows are counted, made durable, and a replaced file fails the checkpoint.
    #[test]
    fn appends_count_their_bytes_and_a_replaced_file_fails_the_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("samples.csv");
        let mut f = SamplesFile::create_plain(&path, &["sample", "note"]).unwrap();
        f.push(&row(0)).unwrap();
        f.push(&row(1)).unwrap();
        f.checkpoint().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, "sample,note\n0,\"x,y\"\n1,\"x,y\"\n");
        assert_eq!(f.bytes_written(), text.len() as u64);
        assert_eq!(f.tally().count(), 2);
        std::fs::remove_file(&path).unwrap();
        std::fs::create_dir(&path).unwrap();
        f.push(&row(2)).unwrap();
        let e = f.checkpoint().unwrap_err();
        assert!(format!("{e:#}").contains("samples.csv"), "{e:#}");
    }
}
