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

    #[test]
    fn relative_paths_are_the_config_folders() {
        let folder = Path::new("/work/configs");
        assert_eq!(resolve_relative(Some(folder), Path::new("ref.csv")), Path::new("/work/configs/ref.csv"));
        assert_eq!(resolve_relative(Some(folder), Path::new("/data/ref.csv")), Path::new("/data/ref.csv"));
        assert_eq!(resolve_relative(None, Path::new("ref.csv")), Path::new("ref.csv"));
    }
}
