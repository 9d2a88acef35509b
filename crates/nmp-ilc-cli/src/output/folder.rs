//! The output folder of a command: locked for the whole command, with a manifest of the files nmp-ilc wrote.
//!
//! - The lock is an OS advisory lock ([`File::try_lock`]) on `DIR/.nmp-ilc.lock`: a second command into the
//!   same folder fails at once (exit 2); the OS releases the lock when the process ends, even by `kill -9`.
//! - `DIR/.nmp-ilc-manifest` lists the files nmp-ilc wrote there. It is updated before each new file appears,
//!   so it always covers every nmp-ilc file in the folder, even after a crash.
//! - [`OutputDir::finish`] (a command that completed, or diverged with its partial results) removes the files
//!   of the earlier command that this one did not write, and leaves the manifest listing exactly this
//!   command's files. Only names from the manifest are ever removed.
//! - A non-empty folder with neither a manifest nor a lock file was not made by nmp-ilc: it is refused.
//! - Temporary files are unique per process (`.NAME.nmp-ilc-PID-N.tmp`); they are removed on errors and on
//!   Ctrl-C, and the next command into the folder removes any left by a killed process.

use std::collections::BTreeSet;
use std::fs::{self, File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

use anyhow::{Context, Result, anyhow};

use nmp_ilc_config::Failure;

/// The lock file in every output folder.
pub const LOCK_FILE: &str = ".nmp-ilc.lock";
/// The manifest in every output folder.
pub const MANIFEST_FILE: &str = ".nmp-ilc-manifest";
/// Marks nmp-ilc's temporary files: `.NAME` + this + `PID-N.tmp[.ext]`.
pub(super) const TEMP_MARK: &str = ".nmp-ilc-";

/// The locked folder of the running command (one per command).
pub(super) struct Session {
    pub(super) dir: PathBuf,
    /// Files of the manifest found when the lock was taken (the earlier command's files).
    previous: BTreeSet<String>,
    /// Files this command wrote.
    pub(super) written: BTreeSet<String>,
    /// What the manifest on disk lists now.
    listed: BTreeSet<String>,
}

pub(super) static SESSION: Mutex<Option<Session>> = Mutex::new(None);
/// Temporary files being written now, removed by Ctrl-C.
pub(super) static TEMPS: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());
pub(super) static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);
/// Ctrl-C only sets [`INTERRUPTED`] (for commands that stop cleanly by themselves, i.e. `sweep`).
static SOFT_INTERRUPT: AtomicBool = AtomicBool::new(false);
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Locks a mutex, ignoring poisoning (the sets stay usable).
pub(super) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// From now on Ctrl-C sets [`interrupted`] instead of ending the process; the command stops by itself.
pub fn finish_on_interrupt() {
    SOFT_INTERRUPT.store(true, Ordering::SeqCst);
}

/// Whether Ctrl-C was pressed (after [`finish_on_interrupt`]).
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

fn remove_temps() {
    for t in lock(&TEMPS).iter() {
        let _ = fs::remove_file(t);
    }
}

/// Whether `name` is one of nmp-ilc's temporary files (of any process).
fn is_temp(name: &str) -> bool {
    name.starts_with('.') && name.contains(TEMP_MARK) && name.contains(".tmp")
}

/// A manifest entry that can safely be removed: a plain file name in the folder, not the lock or manifest.
fn removable_name(name: &str) -> bool {
    !name.is_empty()
        && !name.contains(['/', '\\'])
        && name != "."
        && name != ".."
        && name != LOCK_FILE
        && name != MANIFEST_FILE
}

fn read_manifest(dir: &Path) -> Result<BTreeSet<String>> {
    let path = dir.join(MANIFEST_FILE);
    match fs::read_to_string(&path) {
        Ok(text) => Ok(text
            .lines()
            .map(str::trim)
            .filter(|l| !l.starts_with('#') && removable_name(l))
            .map(str::to_string)
            .collect()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(BTreeSet::new()),
        Err(e) => Err(e).with_context(|| format!("cannot read {}", path.display())),
    }
}

fn write_manifest(dir: &Path, names: &BTreeSet<String>) -> Result<()> {
    let mut text = String::from(
        "# nmp-ilc: the files written into this folder by the last nmp-ilc command; the next command removes\n\
         # those it does not write again. Other files here are never touched.\n",
    );
    for n in names {
        text.push_str(n);
        text.push('\n');
    }
    let path = dir.join(MANIFEST_FILE);
    let tmp = dir.join(format!("{MANIFEST_FILE}{TEMP_MARK}{}.tmp", std::process::id()));
    let result = fs::write(&tmp, text).and_then(|()| fs::rename(&tmp, &path));
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Lists `name` in the manifest of the locked folder before `path` appears (no-op outside it).
pub(super) fn list_in_manifest(path: &Path, name: &str) -> Result<()> {
    let mut session = lock(&SESSION);
    let Some(s) = session.as_mut() else { return Ok(()) };
    if path.parent() != Some(s.dir.as_path()) || s.listed.contains(name) {
        return Ok(());
    }
    let mut listed = s.listed.clone();
    listed.insert(name.to_string());
    write_manifest(&s.dir, &listed)?;
    s.listed = listed;
    Ok(())
}

/// The output folder of a command, locked until this value is dropped.
pub struct OutputDir {
    dir: PathBuf,
    /// Whether this command made the folder (removed again if it ends having written nothing).
    created: bool,
    _lock: File,
}

impl OutputDir {
    /// Creates `dir` if needed and locks it for this command. Bad input (exit 2, nothing written): `dir` is
    /// a non-empty folder that nmp-ilc did not make, cannot be created or written, or another nmp-ilc
    /// command holds its lock. Removes temporary files left there by a killed command.
    pub fn lock(dir: &Path) -> Result<Self, Failure> {
        let bad = |e: anyhow::Error| Failure::BadInput(e);
        if dir.exists() {
            if !dir.is_dir() {
                return Err(bad(anyhow!("output folder {} exists and is not a folder", dir.display())));
            }
            let mut entries = fs::read_dir(dir)
                .with_context(|| format!("cannot read output folder {}", dir.display()))
                .map_err(bad)?;
            let ours = dir.join(MANIFEST_FILE).is_file() || dir.join(LOCK_FILE).is_file();
            if !ours && entries.next().is_some() {
                return Err(bad(anyhow!(
                    "output folder {} is not empty and was not written by nmp-ilc (it has no {MANIFEST_FILE}): \
                     choose a new or empty folder, so that no file of yours is overwritten or removed",
                    dir.display()
                )));
            }
        }
        let created = !dir.exists();
        fs::create_dir_all(dir)
            .with_context(|| format!("cannot create output folder {}", dir.display()))
            .map_err(bad)?;
        let lock_path = dir.join(LOCK_FILE);
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .with_context(|| format!("output folder {} is not writable", dir.display()))
            .map_err(bad)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(bad(anyhow!(
                    "output folder {} is in use: another nmp-ilc command is writing there (it holds {}); wait \
                     for it to end or choose another folder",
                    dir.display(),
                    lock_path.display()
                )));
            }
            Err(TryLockError::Error(e)) => {
                return Err(bad(anyhow::Error::from(e).context(format!("cannot lock {}", lock_path.display()))));
            }
        }
        let previous = read_manifest(dir).map_err(bad)?;
        // Under the lock no other nmp-ilc writes here: temporary files are leftovers of a killed command.
        if let Ok(entries) = fs::read_dir(dir) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if (is_temp(&name) || name == ".nmp-ilc-write-test") && e.path().is_file() {
                    let _ = fs::remove_file(e.path());
                }
            }
        }
        *lock(&SESSION) =
            Some(Session { dir: dir.to_path_buf(), listed: previous.clone(), previous, written: BTreeSet::new() });
        let _ = ctrlc::set_handler(|| {
            if SOFT_INTERRUPT.load(Ordering::SeqCst) {
                INTERRUPTED.store(true, Ordering::SeqCst);
            } else {
                remove_temps();
                std::process::exit(130);
            }
        });
        Ok(Self { dir: dir.to_path_buf(), created, _lock: file })
    }

    /// Removes the earlier command's files that this command has not written (so far).
    pub fn remove_previous(&self) -> Result<()> {
        let mut session = lock(&SESSION);
        let Some(s) = session.as_mut() else { return Ok(()) };
        let stale: Vec<String> = s.previous.difference(&s.written).cloned().collect();
        for name in &stale {
            let path = s.dir.join(name);
            if fs::symlink_metadata(&path).is_ok_and(|m| m.is_file()) {
                fs::remove_file(&path).with_context(|| format!("cannot remove the earlier {}", path.display()))?;
            }
            s.previous.remove(name);
        }
        Ok(())
    }

    /// The command's results are complete (or are what a diverged run computed): removes the earlier
    /// command's files it did not write, and lists exactly its own files in the manifest.
    pub fn finish(self) -> Result<()> {
        self.remove_previous()?;
        let mut session = lock(&SESSION);
        if let Some(s) = session.as_mut() {
            let written = s.written.clone();
            write_manifest(&s.dir, &written)?;
            s.listed = written;
        }
        Ok(())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        remove_temps();
        let session = lock(&SESSION).take();
        // A command that made the folder and wrote nothing (it failed before its first file) leaves none.
        if self.created && session.is_some_and(|s| s.listed.is_empty()) {
            let _ = fs::remove_file(self.dir.join(LOCK_FILE));
            let _ = fs::remove_dir(&self.dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        assert!(is_temp(".samples.csv.nmp-ilc-12-3.tmp"));
        assert!(is_temp(".fig.png.nmp-ilc-12-3.tmp.png"));
        assert!(!is_temp(".my.tmp"));
        assert!(!removable_name("../x"));
        assert!(!removable_name(LOCK_FILE));
        assert!(removable_name("samples.csv"));
    }
}
