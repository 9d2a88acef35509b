//! Placeholder until the figures land.
use std::path::Path;

pub fn write_all(_dir: &Path, _h: &super::history::RunHistory) -> anyhow::Result<()> {
    Ok(())
}
