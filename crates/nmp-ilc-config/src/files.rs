//! Files a front end reads as input (a config today; the reference, feedforward, model, FRF and FMU files the
//! issues to come add), with one table of size caps and one refusal of what is not a regular file.
//!
//! Every input is read only if it is a regular file (a FIFO or a device would block or never end, a directory
//! is not a file) and at most its kind's cap ([`InputKind::max_bytes`]), checked before and while reading.
//! The cap is part of every message that refuses a file.

use std::io::Read;
use std::path::{Path, PathBuf};

use crate::error::{ConfigError, Result};

/// What an input file is, with its size cap.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A TOML config (`--config`, `Config.from_file`): at most 1 MiB.
    Config,
    /// A table of numbers (CSV) or a model description (JSON): at most 64 MiB.
    Data,
    /// A simulator's archive (an FMU, a zip): at most 1 GiB as stored.
    Archive,
}

impl InputKind {
    /// Every kind, in the order of the table.
    pub const ALL: [InputKind; 3] = [InputKind::Config, InputKind::Data, InputKind::Archive];

    /// The largest file of this kind that is read \[bytes\].
    pub const fn max_bytes(self) -> u64 {
        match self {
            InputKind::Config => 1 << 20,
            InputKind::Data => 64 << 20,
            InputKind::Archive => 1 << 30,
        }
    }

    /// How messages name a file of this kind.
    pub const fn noun(self) -> &'static str {
        match self {
            InputKind::Config => "config file",
            InputKind::Data => "data file",
            InputKind::Archive => "archive",
        }
    }
}

/// The cap in words (`1 MiB`, `64 MiB`, `1 GiB`).
fn cap_words(bytes: u64) -> String {
    match bytes {
        b if b >= 1 << 30 && b % (1 << 30) == 0 => format!("{} GiB", b >> 30),
        b if b >= 1 << 20 && b % (1 << 20) == 0 => format!("{} MiB", b >> 20),
        b => format!("{b} bytes"),
    }
}

/// Reads the input file `path` of `kind`: only a regular file, at most `kind.max_bytes()`.
///
/// # Errors
/// A message naming the file and what is wrong: missing or unreadable, not a regular file, over the cap.
pub fn read_input(path: &Path, kind: InputKind) -> Result<Vec<u8>> {
    let (noun, cap) = (kind.noun(), kind.max_bytes());
    let unreadable = |source| ConfigError::Unreadable { noun, path: path.to_path_buf(), source };
    let meta = std::fs::metadata(path).map_err(unreadable)?;
    if !meta.is_file() {
        return Err(ConfigError::NotARegularFile { noun, path: path.to_path_buf() });
    }
    if meta.len() > cap {
        let (bytes, cap_words) = (meta.len(), cap_words(cap));
        return Err(ConfigError::TooLarge { noun, path: path.to_path_buf(), bytes, cap, cap_words });
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path).and_then(|f| f.take(cap + 1).read_to_end(&mut bytes)).map_err(unreadable)?;
    if bytes.len() as u64 > cap {
        return Err(ConfigError::GrewTooLarge { noun, path: path.to_path_buf(), cap, cap_words: cap_words(cap) });
    }
    Ok(bytes)
}

/// A path a config names, resolved against the folder of the config file that names it (`base`; the working
/// folder for a config given as text): absolute paths stay as they are. The output's config.toml writes the
/// result, so that it repeats the run from any folder.
pub fn resolve_relative(base: Option<&Path>, path: &Path) -> PathBuf {
    match base {
        Some(folder) if path.is_relative() => folder.join(path),
        _ => path.to_path_buf(),
    }
}

/// A file a config refers to, as it was read: the key that names it, its absolute path (what the output's
/// config.toml writes) and its SHA-256 (what a campaign's sweep.json keeps, so that `--resume` and `merge`
/// refuse a file that has changed).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct InputFile {
    /// The key, as messages name it (`[controller] initial_feedforward`).
    pub key: String,
    /// The absolute path.
    pub path: PathBuf,
    /// The SHA-256 of its bytes, lowercase hex.
    pub sha256: String,
}

impl InputFile {
    /// Checks that the file still has the bytes it had when it was recorded (hashed as it streams: no cap).
    ///
    /// # Errors
    /// [`ConfigError::ChangedFile`] if its SHA-256 differs or it can no longer be read as a regular file
    /// (`now` then says `unreadable`).
    pub fn check_unchanged(&self) -> Result<()> {
        let now = file_sha256(&self.path).unwrap_or_else(|_| "unreadable".into());
        if now == self.sha256 {
            return Ok(());
        }
        Err(ConfigError::ChangedFile { key: self.key.clone(), path: self.path.clone(), then: self.sha256.clone(), now })
    }
}

/// The SHA-256 of `bytes`, lowercase hex (64 characters).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    hex(&sha2::Sha256::digest(bytes))
}

/// The SHA-256 of the regular file `path`, read in blocks.
fn file_sha256(path: &Path) -> std::io::Result<String> {
    use sha2::Digest;
    if !std::fs::metadata(path)?.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    let (mut hasher, mut file, mut block) = (sha2::Sha256::new(), std::fs::File::open(path)?, vec![0u8; 1 << 16]);
    loop {
        match file.read(&mut block)? {
            0 => return Ok(hex(&hasher.finalize())),
            n => hasher.update(&block[..n]),
        }
    }
}

fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// Reads the file that `[table] key = written` names: `written` resolved against `folder` (the config file's,
/// [`resolve_relative`]) and made absolute, read as an input of `kind` ([`read_input`]); returns the record
/// and the bytes.
///
/// # Errors
/// An empty path ([`ConfigError::InvalidValue`] naming the key); as [`read_input`].
pub fn read_referenced(
    folder: Option<&Path>,
    table: &'static str,
    key: &'static str,
    written: &str,
    kind: InputKind,
) -> Result<(InputFile, Vec<u8>)> {
    if written.trim().is_empty() {
        return Err(ConfigError::invalid(table, key, "\"\"", "the file path is empty"));
    }
    let resolved = resolve_relative(folder, Path::new(written));
    let path = std::path::absolute(&resolved).unwrap_or(resolved);
    let bytes = read_input(&path, kind).map_err(|e| ConfigError::ReferencedFile { table, key, source: Box::new(e) })?;
    let record = InputFile { key: format!("[{table}] {key}"), path, sha256: sha256_hex(&bytes) };
    Ok((record, bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_caps_are_the_table_and_every_refusal_names_the_file() {
        assert_eq!(InputKind::ALL.map(InputKind::max_bytes), [1 << 20, 64 << 20, 1 << 30]);
        assert_eq!(InputKind::ALL.map(|k| cap_words(k.max_bytes())), ["1 MiB", "64 MiB", "1 GiB"].map(String::from));
        let dir = std::env::temp_dir().join(format!("nmp-ilc-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let err = read_input(&dir, InputKind::Data).unwrap_err().to_string();
        assert!(err.contains("data file") && err.contains("not a regular file"), "{err}");
        let missing = dir.join("missing.csv");
        let err = read_input(&missing, InputKind::Data).unwrap_err().message();
        assert!(err.contains("cannot read data file") && err.contains("missing.csv"), "{err}");
        let big = dir.join("big.toml");
        std::fs::write(&big, vec![b'#'; (1 << 20) + 1]).unwrap();
        let err = read_input(&big, InputKind::Config).unwrap_err().to_string();
        assert!(err.contains("1048577 bytes") && err.contains("(1 MiB)"), "{err}");
        assert_eq!(read_input(&big, InputKind::Data).unwrap().len(), (1 << 20) + 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The digest is SHA-256 (the FIPS 180-2 test vector), and a changed file is refused naming both digests.
    #[test]
    fn referenced_files_are_recorded_absolute_with_their_digest() {
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
        let dir = std::env::temp_dir().join(format!("nmp-ilc-referenced-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("v.csv"), "t_s,v\n").unwrap();
        let (record, bytes) = read_referenced(Some(&dir), "controller", "k", "v.csv", InputKind::Data).unwrap();
        assert!(record.path.is_absolute() && record.path.ends_with("v.csv"), "{record:?}");
        assert_eq!((record.key.as_str(), bytes.as_slice()), ("[controller] k", &b"t_s,v\n"[..]));
        record.check_unchanged().unwrap();
        std::fs::write(dir.join("v.csv"), "t_s,v\n0,1\n").unwrap();
        let e = record.check_unchanged().unwrap_err().to_string();
        assert!(e.contains("has changed") && e.contains(&record.sha256) && e.contains("[controller] k"), "{e}");
        let e = read_referenced(Some(&dir), "controller", "k", " ", InputKind::Data).unwrap_err().to_string();
        assert!(e.contains("[controller] k") && e.contains("empty"), "{e}");
        let e = read_referenced(Some(&dir), "controller", "k", "no.csv", InputKind::Data).unwrap_err().message();
        assert!(e.starts_with("[controller] k: cannot read data file") && e.contains("no.csv"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn relative_paths_are_the_config_folders() {
        let folder = Path::new("/work/configs");
        assert_eq!(resolve_relative(Some(folder), Path::new("ref.csv")), Path::new("/work/configs/ref.csv"));
        assert_eq!(resolve_relative(Some(folder), Path::new("/data/ref.csv")), Path::new("/data/ref.csv"));
        assert_eq!(resolve_relative(None, Path::new("ref.csv")), Path::new("ref.csv"));
    }
}
