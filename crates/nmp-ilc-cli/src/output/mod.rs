//! Files: every output is written whole (to a temporary file in the same folder, then renamed) or not at all,
//! into an output folder locked for the whole command ([`OutputDir`]).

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
use nmp_ilc_config::history::{self, RunHistory};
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

/// Writes the time histories behind the figures: `reference.csv`, `traces.csv` (the recorded period of
/// every iteration), `whole-run.csv` (x_e and e_y at every sample).
pub fn write_time_histories(dir: &Path, h: &RunHistory) -> Result<()> {
    let cart_pole_traces = h.iterations.iter().all(|t| t.x_c_m.len() == t.t_s.len());
    match &h.labels {
        Some(labels) => return write_general_time_histories(dir, h, labels),
        None if !cart_pole_traces => {
            let names = (1..=h.iterations.first().map_or(0, |t| t.states.len())).map(|i| format!("z{i}")).collect();
            let labels = history::PlantLabels { state_names: names, ..history::PlantLabels::default() };
            return write_general_time_histories(dir, h, &labels);
        }
        None => {}
    }
    let r = &h.reference;
    write_csv(
        &dir.join("reference.csv"),
        &["t_s", "x_cd_m", "x_cd_dot_m_s", "x_cd_ddot_m_s2"],
        (0..r.t_s.len())
            .map(|i| [num(r.t_s[i]), num(r.position_m[i]), num(r.velocity_m_s[i]), num(r.acceleration_m_s2[i])]),
    )?;
    let header = [
        "iteration",
        "t_s",
        "x_c_m",
        "x_c_dot_m_s",
        "theta_rad",
        "theta_dot_rad_s",
        "x_e_m",
        "e_y",
        "u_n",
        "v_n",
        "psi",
        "e_eta1",
    ];
    let rows = h.iterations.iter().enumerate().flat_map(|(k, tr)| {
        (0..tr.t_s.len()).map(move |i| {
            [
                k.to_string(),
                num(tr.t_s[i]),
                num(tr.x_c_m[i]),
                num(tr.x_c_dot_m_s[i]),
                num(tr.theta_rad[i]),
                num(tr.theta_dot_rad_s[i]),
                num(tr.x_e_m[i]),
                num(tr.e_y[i]),
                num(tr.u_n[i]),
                num(tr.v_n[i]),
                num(tr.psi[i]),
                num(tr.e_eta1[i]),
            ]
        })
    });
    write_csv(&dir.join("traces.csv"), &header, rows)?;
    let w = &h.whole_run;
    write_csv(
        &dir.join("whole-run.csv"),
        &["t_s", "x_e_m", "e_y"],
        (0..w.t_s.len()).map(|i| [num(w.t_s[i]), num(w.x_e_m[i]), num(w.e_y[i])]),
    )
}

/// [`write_time_histories`] for a general plant: the states by name, eps_1 .. eps_k; with m > 1 channels one
/// column per output (`x_e_<name>`, `e_y_<name>`, `psi_<name>`) and per input (`u_<input>`, `v_<input>`).
fn write_general_time_histories(dir: &Path, h: &RunHistory, labels: &history::PlantLabels) -> Result<()> {
    let r = &h.reference;
    let m = labels.channels();
    if m > 1 {
        let mut header: Vec<String> = vec!["t_s".into()];
        for name in &labels.output_names {
            header.extend([format!("p_d_{name}"), format!("p_d_dot_{name}"), format!("p_d_ddot_{name}")]);
        }
        let header_refs: Vec<&str> = header.iter().map(String::as_str).collect();
        let rows = (0..r.t_s.len()).map(|i| {
            let mut row = vec![num(r.t_s[i])];
            for j in 0..m {
                let at = |v: &Vec<f64>| v.get(i * m + j).map_or(String::new(), |x| num(*x));
                row.extend([at(&r.position_m), at(&r.velocity_m_s), at(&r.acceleration_m_s2)]);
            }
            row
        });
        write_csv(&dir.join("reference.csv"), &header_refs, rows)?;
    } else {
        write_csv(
            &dir.join("reference.csv"),
            &["t_s", "p_d", "p_d_dot", "p_d_ddot"],
            (0..r.t_s.len())
                .map(|i| [num(r.t_s[i]), num(r.position_m[i]), num(r.velocity_m_s[i]), num(r.acceleration_m_s2[i])]),
        )?;
    }
    let components = h.iterations.iter().map(|t| t.eta.len()).max().unwrap_or(0);
    let mut header: Vec<String> = vec!["iteration".into(), "t_s".into()];
    header.extend(labels.state_names.iter().cloned());
    if m > 1 {
        header.extend(labels.output_names.iter().map(|n| format!("x_e_{n}")));
        header.extend(labels.output_names.iter().map(|n| format!("e_y_{n}")));
        header.extend(labels.input_names.iter().map(|n| format!("u_{n}")));
        header.extend(labels.input_names.iter().map(|n| format!("v_{n}")));
        header.extend(labels.output_names.iter().map(|n| format!("psi_{n}")));
    } else {
        header.extend(["x_e", "e_y", "u", "v", "psi"].map(String::from));
    }
    header.extend((1..=components).map(|c| format!("eps_{c}")));
    let header_refs: Vec<&str> = header.iter().map(String::as_str).collect();
    let rows = h.iterations.iter().enumerate().flat_map(|(k, tr)| {
        (0..tr.t_s.len()).map(move |i| {
            let mut row = vec![k.to_string(), num(tr.t_s[i])];
            row.extend(tr.states.iter().map(|s| num(s[i])));
            for signal in [&tr.x_e_m, &tr.e_y, &tr.u_n, &tr.v_n, &tr.psi] {
                row.extend((0..m).map(|j| signal.get(i * m + j).map_or(String::new(), |x| num(*x))));
            }
            row.extend((0..components).map(|c| tr.eta.get(c).map_or(String::new(), |e| num(e[i]))));
            row
        })
    });
    write_csv(&dir.join("traces.csv"), &header_refs, rows)?;
    let w = &h.whole_run;
    let mut header: Vec<String> = vec!["t_s".into()];
    if m > 1 {
        header.extend(labels.output_names.iter().map(|n| format!("x_e_{n}")));
        header.extend(labels.output_names.iter().map(|n| format!("e_y_{n}")));
    } else {
        header.extend(["x_e", "e_y"].map(String::from));
    }
    let header_refs: Vec<&str> = header.iter().map(String::as_str).collect();
    let rows = (0..w.t_s.len()).map(|i| {
        let mut row = vec![num(w.t_s[i])];
        for signal in [&w.x_e_m, &w.e_y] {
            row.extend((0..m).map(|j| signal.get(i * m + j).map_or(String::new(), |x| num(*x))));
        }
        row
    });
    write_csv(&dir.join("whole-run.csv"), &header_refs, rows)
}

/// Writes a JSON value atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value)?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}
