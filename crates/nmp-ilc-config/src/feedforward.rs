//! A feedforward from a file: `[controller] initial_feedforward = { file = "v.csv" }` starts the learning from
//! v^0 given as one period of samples (a feedforward learned before, or designed elsewhere).
//!
//! The file is CSV with a header row: `t_s` and `v` (one input) or `v_<input>` for each input (`v_thrust`,
//! `v_moment`), in the input's unit; other columns are ignored, so a run's traces.csv can be given as it is:
//! where the file has an `iteration` column, the rows of its last iteration are taken (the feedforward v^k
//! that iteration applied). The rows are the N = T / h samples of one period at the control step h:
//! `t_s = k h` for k = 0 .. N - 1 (to 1e-6 h), each value held over its step, as the run applies v.

use std::path::Path;

use crate::error::{ConfigError, Result};

/// How close `t_s` must be to `k h` \[in steps\].
const TIME_TOLERANCE_STEPS: f64 = 1e-6;

/// Where a file's problems are reported: the key that names the file and the file.
struct Origin<'a> {
    table: &'static str,
    key: &'static str,
    path: &'a Path,
}

impl Origin<'_> {
    fn error(&self, row: Option<usize>, column: Option<&str>, problem: impl Into<String>) -> ConfigError {
        ConfigError::BadDataFile {
            table: self.table,
            key: self.key,
            path: self.path.to_path_buf(),
            row: row.map(|r| u32::try_from(r).unwrap_or(u32::MAX)),
            column: column.map(str::to_string),
            problem: problem.into(),
        }
    }
}

/// The columns of v the file must have for the inputs `inputs`: `v` for one, `v_<input>` for more.
pub fn feedforward_columns(inputs: &[String]) -> Vec<String> {
    match inputs {
        [_] => vec!["v".to_string()],
        many => many.iter().map(|name| format!("v_{name}")).collect(),
    }
}

/// v^0 from the CSV `bytes` of the file `path` (named by `[table] key`): `samples` rows at the step `step_s`
/// \[s\], one column per input of `inputs`; returned sample-major (`v[k m + j]`, as
/// [`nmp_ilc::InitialFeedforward::Samples`] holds it).
///
/// # Errors
/// [`ConfigError::BadDataFile`] naming the file, and the row and column where known: not CSV, no header, a
/// missing `t_s` or v column, a value that is not a finite number, an `iteration` that is not a whole number,
/// another row count than `samples`, a `t_s` off the grid `k h`.
pub fn read_feedforward(
    bytes: &[u8],
    (table, key, path): (&'static str, &'static str, &Path),
    inputs: &[String],
    samples: usize,
    step_s: f64,
) -> Result<Vec<f64>> {
    let at = Origin { table, key, path };
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(bytes);
    let header = reader.headers().map_err(|e| at.error(Some(1), None, format!("not CSV: {e}")))?.clone();
    if header.is_empty() || header.iter().all(str::is_empty) {
        return Err(at.error(Some(1), None, "has no header row (expected t_s and the feedforward's columns)"));
    }
    let wanted = feedforward_columns(inputs);
    let index = |name: &str| header.iter().position(|h| h == name);
    let missing: Vec<&str> =
        std::iter::once("t_s").chain(wanted.iter().map(String::as_str)).filter(|c| index(c).is_none()).collect();
    if !missing.is_empty() {
        let found = header.iter().collect::<Vec<_>>().join(", ");
        return Err(at.error(
            Some(1),
            None,
            format!("has no column {} (its columns: {found}; expected t_s, {})", missing.join(", "), wanted.join(", ")),
        ));
    }
    let t_column = index("t_s").unwrap_or_default();
    let v_columns: Vec<usize> = wanted.iter().filter_map(|c| index(c)).collect();
    let iteration_column = index("iteration");
    // Every row: (its row number, its iteration, t_s, its v values).
    let mut rows: Vec<(usize, u64, f64, Vec<f64>)> = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let row = i + 2;
        let record = record.map_err(|e| at.error(Some(row), None, format!("not CSV: {e}")))?;
        let number = |column: usize| -> Result<f64> {
            let name = &header[column];
            let text = record.get(column).unwrap_or("");
            match text.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(at.error(Some(row), Some(name), format!("{text:?} is not a finite number"))),
            }
        };
        let iteration = match iteration_column {
            Some(c) => {
                let text = record.get(c).unwrap_or("");
                text.parse::<u64>().map_err(|_| {
                    at.error(Some(row), Some("iteration"), format!("{text:?} is not an iteration number"))
                })?
            }
            None => 0,
        };
        let values = v_columns.iter().map(|&c| number(c)).collect::<Result<Vec<f64>>>()?;
        rows.push((row, iteration, number(t_column)?, values));
    }
    let last = rows.iter().map(|r| r.1).max().unwrap_or(0);
    let period: Vec<_> = rows.into_iter().filter(|r| r.1 == last).collect();
    let of_iteration = if iteration_column.is_some() { format!(" of iteration {last}") } else { String::new() };
    if period.len() != samples {
        return Err(at.error(
            None,
            None,
            format!(
                "has {} rows{of_iteration}, expected one period of {samples} samples at the step h = {step_s} s",
                period.len()
            ),
        ));
    }
    let mut v = Vec::with_capacity(samples * inputs.len());
    for (k, (row, _, t_s, values)) in period.into_iter().enumerate() {
        let expected = k as f64 * step_s;
        if (t_s - expected).abs() > TIME_TOLERANCE_STEPS * step_s {
            return Err(at.error(
                Some(row),
                Some("t_s"),
                format!("t_s = {t_s} is not sample {k}'s time k h = {expected} s (the rows are t_s = 0, h, 2h, ..)"),
            ));
        }
        v.extend(values);
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str, inputs: &[&str], samples: usize) -> Result<Vec<f64>> {
        let inputs: Vec<String> = inputs.iter().map(|s| s.to_string()).collect();
        read_feedforward(
            text.as_bytes(),
            ("controller", "initial_feedforward", Path::new("/d/v.csv")),
            &inputs,
            samples,
            0.5,
        )
    }

    #[test]
    fn one_period_by_column_name_and_the_last_iteration_of_traces() {
        assert_eq!(read("t_s,v\n0,1\n0.5,2\n1.0,3\n", &["u"], 3).unwrap(), [1.0, 2.0, 3.0]);
        // Columns in any order, extra ones ignored; several inputs sample-major.
        let two = "x, v_b ,t_s,v_a\n9,10,0,1\n9,20,0.5,2\n";
        assert_eq!(read(two, &["a", "b"], 2).unwrap(), [1.0, 10.0, 2.0, 20.0]);
        let traces = "iteration,t_s,v\n0,0,1\n0,0.5,2\n1,0,3\n1,0.5,4\n";
        assert_eq!(read(traces, &["u"], 2).unwrap(), [3.0, 4.0]);
    }

    #[test]
    fn bad_files_name_the_file_row_and_column() {
        let e = |text: &str, samples| read(text, &["u"], samples).unwrap_err().to_string();
        let msg = e("", 1);
        assert!(msg.contains("/d/v.csv") && msg.contains("no header"), "{msg}");
        let msg = e("t_s,w\n0,1\n", 1);
        assert!(msg.contains("no column v") && msg.contains("its columns: t_s, w"), "{msg}");
        let msg = e("t_s,v\n0,1\n0.5,NaN\n", 2);
        assert!(msg.contains("row 3, column v") && msg.contains("\"NaN\" is not a finite number"), "{msg}");
        let msg = e("t_s,v\n0,1\n0.5,2\n", 3);
        assert!(msg.contains("has 2 rows, expected one period of 3 samples"), "{msg}");
        let msg = e("t_s,v\n0,1\n0.6,2\n", 2);
        assert!(msg.contains("row 3, column t_s") && msg.contains("k h = 0.5"), "{msg}");
        let msg = e("iteration,t_s,v\nfirst,0,1\n", 1);
        assert!(msg.contains("row 2, column iteration"), "{msg}");
        let msg = e("t_s,v\n0,1,7\n", 1);
        assert!(msg.contains("row 2") && msg.contains("not CSV"), "{msg}");
        let two = read("t_s,v\n0,1\n", &["a", "b"], 1).unwrap_err().to_string();
        assert!(two.contains("no column v_a, v_b"), "{two}");
        assert!(msg.starts_with("[controller] initial_feedforward: data file /d/v.csv"), "{msg}");
    }
}
