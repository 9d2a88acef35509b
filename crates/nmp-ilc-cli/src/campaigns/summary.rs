//! What a campaign keeps of its samples for `sweep-summary.json` and the figures, instead of the rows: the
//! counts, the final errors of the samples that did not diverge (8 bytes each, up to
//! [`FINALS_IN_MEMORY`]; beyond, the percentiles are an exact selection over samples.csv, read again), and the
//! scatter points of the first [`SCATTER_POINTS`] samples by index.
//!
//! The rows reach a [`Tally`] in index order (they are appended to samples.csv in that order), so what it
//! keeps does not depend on the thread count, the shards or a resume.

use std::path::Path;

use anyhow::Result;
use serde::Serialize;

use super::draws::ScatterColumn;
use super::samples::{SampleRow, SamplesReader};
use crate::output::{self, plots};

/// The most final errors a [`Tally`] keeps in memory (80 MB); a larger campaign's percentiles are selected
/// from samples.csv.
pub(super) const FINALS_IN_MEMORY: usize = 10_000_000;

/// The samples the scatter figure shows: the first ones by index (all of a smaller campaign).
pub(super) const SCATTER_POINTS: usize = 1000;

/// `sweep-summary.json`.
#[derive(Debug, Serialize)]
pub(super) struct SweepSummary {
    pub(super) count: usize,
    #[serde(rename = "fraction_below_1e-3")]
    pub(super) fraction_below_1e3: f64,
    #[serde(rename = "fraction_below_1e-4")]
    pub(super) fraction_below_1e4: f64,
    pub(super) fraction_diverged: f64,
    pub(super) percentiles_of: &'static str,
    pub(super) final_error_rms_p5: Option<f64>,
    pub(super) final_error_rms_p50: Option<f64>,
    pub(super) final_error_rms_p95: Option<f64>,
    pub(super) complete: bool,
    pub(super) samples_expected: u64,
}

/// What the summary and the figures need of the samples seen so far.
#[derive(Debug)]
pub(super) struct Tally {
    count: u64,
    below_1e3: u64,
    below_1e4: u64,
    diverged: u64,
    /// The final errors of the samples that did not diverge (finite ones); `None` once there were more than
    /// `limit` (they are read again from samples.csv).
    finals: Option<Vec<f64>>,
    finals_count: u64,
    limit: usize,
    points: Vec<plots::SweepPoint>,
}

impl Default for Tally {
    fn default() -> Self {
        Self::with_limit(FINALS_IN_MEMORY)
    }
}

impl Tally {
    /// A tally that keeps at most `limit` final errors in memory.
    pub(super) fn with_limit(limit: usize) -> Self {
        Self {
            count: 0,
            below_1e3: 0,
            below_1e4: 0,
            diverged: 0,
            finals: Some(Vec::new()),
            finals_count: 0,
            limit,
            points: Vec::new(),
        }
    }

    /// Counts a row (in index order).
    pub(super) fn add(&mut self, row: &SampleRow) {
        let (e, diverged) = (row.final_error_rms, row.diverged);
        self.count += 1;
        self.diverged += u64::from(diverged);
        self.below_1e3 += u64::from(!diverged && e < 1e-3);
        self.below_1e4 += u64::from(!diverged && e < 1e-4);
        if !diverged && e.is_finite() {
            self.finals_count += 1;
            if self.finals_count > self.limit as u64 {
                self.finals = None;
            } else if let Some(f) = self.finals.as_mut() {
                f.push(e);
            }
        }
        if self.points.len() < SCATTER_POINTS {
            self.points.push(plots::SweepPoint { final_error_rms: e, ratios: row.plotted.clone(), diverged });
        }
    }

    /// The samples counted.
    pub(super) fn count(&self) -> u64 {
        self.count
    }

    /// The summary of a campaign of `expected` samples whose rows are in `file` (read again when the final
    /// errors did not fit in memory).
    pub(super) fn summary(&self, expected: u64, file: &FinalsFile) -> Result<SweepSummary> {
        let n = self.count;
        let frac = |k: u64| if n == 0 { 0.0 } else { k as f64 / n as f64 };
        let ps = [5.0, 50.0, 95.0];
        let values = match &self.finals {
            Some(f) => {
                let mut sorted = f.clone();
                sorted.sort_by(f64::total_cmp);
                ps.map(|p| percentile(&sorted, p))
            }
            None => {
                let len = self.finals_count;
                let ranks: Vec<u64> = ps.iter().flat_map(|&p| rank_pair(len, p)).flat_map(|(a, b)| [a, b]).collect();
                let selected = select_ranks(&|f| file.each_final(f), &ranks)?;
                let at = |r: u64| ranks.iter().position(|&x| x == r).map(|k| selected[k]);
                ps.map(|p| {
                    let (lo, hi) = rank_pair(len, p)?;
                    let pos = p / 100.0 * (len - 1) as f64;
                    let (a, b) = (at(lo)?, at(hi)?);
                    Some(a + (b - a) * (pos - lo as f64))
                })
            }
        };
        Ok(SweepSummary {
            count: n as usize,
            fraction_below_1e3: frac(self.below_1e3),
            fraction_below_1e4: frac(self.below_1e4),
            fraction_diverged: frac(self.diverged),
            percentiles_of: "final_error_rms of the samples that did not diverge",
            final_error_rms_p5: values[0],
            final_error_rms_p50: values[1],
            final_error_rms_p95: values[2],
            complete: n == expected,
            samples_expected: expected,
        })
    }

    /// Writes `sweep-summary.json` and the figures into `dir`, whose samples.csv holds the rows counted.
    pub(super) fn write_outputs(
        &self,
        dir: &Path,
        expected: u64,
        plotted: &[ScatterColumn],
        labels: &[(String, String)],
        error_unit: &str,
    ) -> Result<SweepSummary> {
        let file = FinalsFile { path: dir.join("samples.csv"), plotted: plotted.to_vec() };
        let summary = self.summary(expected, &file)?;
        output::write_json(&dir.join("sweep-summary.json"), &summary)?;
        let each_final = |f: &mut dyn FnMut(f64)| -> Result<()> {
            match &self.finals {
                Some(v) => {
                    v.iter().for_each(|&x| f(x));
                    Ok(())
                }
                None => file.each_final(f),
            }
        };
        let samples = plots::SweepSamples {
            total: self.count,
            diverged: self.diverged,
            finals: &each_final,
            points: &self.points,
        };
        plots::sweep_figures_named(dir, &samples, labels, error_unit)?;
        Ok(summary)
    }
}

/// A samples.csv read again for the final errors of its samples that did not diverge.
pub(super) struct FinalsFile {
    pub(super) path: std::path::PathBuf,
    pub(super) plotted: Vec<ScatterColumn>,
}

impl FinalsFile {
    fn each_final(&self, f: &mut dyn FnMut(f64)) -> Result<()> {
        let mut rows = SamplesReader::open(&self.path, &self.plotted, None)?;
        while let Some(r) = rows.next_row()? {
            if !r.diverged && r.final_error_rms.is_finite() {
                f(r.final_error_rms);
            }
        }
        Ok(())
    }
}

/// The ranks below and above the position of percentile `p` among `len` sorted values.
fn rank_pair(len: u64, p: f64) -> Option<(u64, u64)> {
    if len == 0 {
        return None;
    }
    let pos = p / 100.0 * (len - 1) as f64;
    Some((pos.floor() as u64, pos.ceil() as u64))
}

pub(super) fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let pos = p / 100.0 * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64))
}

/// The values at the 0-based `ranks` of the values `each` walks, sorted by [`f64::total_cmp`], exactly and in
/// constant memory: a radix selection on the 64-bit order-preserving key, 16 bits per walk (four walks).
/// Every rank must be below the number of values.
fn select_ranks(each: &plots::Walk<'_>, ranks: &[u64]) -> Result<Vec<f64>> {
    const SIGN: u64 = 1 << 63;
    let key = |v: f64| {
        let b = v.to_bits();
        if b & SIGN != 0 { !b } else { b | SIGN }
    };
    let value = |k: u64| f64::from_bits(if k & SIGN != 0 { k & !SIGN } else { !k });
    let mut prefix = vec![0u64; ranks.len()];
    let mut rank = ranks.to_vec();
    for pass in 0..4u32 {
        let shift = 48 - 16 * pass;
        let high = if pass == 0 { 0 } else { u64::MAX << (shift + 16) };
        let mut counts = vec![vec![0u64; 1 << 16]; ranks.len()];
        each(&mut |v| {
            let k = key(v);
            for (c, &p) in counts.iter_mut().zip(&prefix) {
                if k & high == p {
                    c[((k >> shift) & 0xffff) as usize] += 1;
                }
            }
        })?;
        for ((c, p), r) in counts.iter().zip(prefix.iter_mut()).zip(rank.iter_mut()) {
            let mut below = 0;
            for (digit, &n) in c.iter().enumerate() {
                if *r < below + n {
                    *p |= (digit as u64) << shift;
                    *r -= below;
                    break;
                }
                below += n;
            }
        }
    }
    Ok(prefix.into_iter().map(value).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile(&v, 50.0), Some(3.0));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert!((percentile(&v, 95.0).unwrap() - 4.8).abs() < 1e-12);
        assert_eq!(percentile(&[], 50.0), None);
    }

    /// The selection over several walks finds the values a sort puts at each rank, bit for bit (negative
    /// values, zeros of both signs, ties, tiny and huge magnitudes).
    #[test]
    fn the_selection_equals_the_sort() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut values: Vec<f64> = (0..5000)
            .map(|i| match i % 7 {
                0 => 0.0,
                1 => -0.0,
                2 => 1.5e-3,
                3 => -(next() as f64) * 1e-300,
                _ => f64::from_bits(next() >> 2) * if next() % 2 == 0 { 1.0 } else { -1.0 },
            })
            .filter(|v| v.is_finite())
            .collect();
        let walk = |f: &mut dyn FnMut(f64)| -> Result<()> {
            values.iter().for_each(|&v| f(v));
            Ok(())
        };
        let n = values.len() as u64;
        let ranks = [0, 1, n / 20, n / 2, n / 2 + 1, n - 2, n - 1];
        let selected = select_ranks(&walk, &ranks).unwrap();
        values.sort_by(f64::total_cmp);
        for (r, s) in ranks.iter().zip(&selected) {
            assert_eq!(values[*r as usize].to_bits(), s.to_bits(), "rank {r}");
        }
    }

    /// A tally whose final errors overflow its memory gives the same summary from the file as one that kept
    /// them.
    #[test]
    fn the_summary_from_the_file_equals_the_one_in_memory() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("samples.csv");
        let mut text = String::from("sample,final_error_rms,diverged\n");
        let (mut small, mut big) = (Tally::with_limit(3), Tally::default());
        for i in 0..101u64 {
            let e = ((i * 37) % 101) as f64 * 1e-5 + 1e-6;
            let diverged = i % 10 == 3;
            text.push_str(&format!("{i},{e:e},{diverged}\n"));
            let row =
                SampleRow { index: i, line: 0, fields: Vec::new(), final_error_rms: e, diverged, plotted: Vec::new() };
            small.add(&row);
            big.add(&row);
        }
        std::fs::write(&path, text).unwrap();
        assert!(small.finals.is_none() && big.finals.is_some());
        let file = FinalsFile { path, plotted: Vec::new() };
        let (a, b) = (small.summary(101, &file).unwrap(), big.summary(101, &file).unwrap());
        assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&b).unwrap());
        assert!(a.final_error_rms_p50.is_some() && a.count == 101);
    }
}
