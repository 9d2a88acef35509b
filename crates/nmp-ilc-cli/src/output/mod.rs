//! Files: every output is written whole (to a temporary file in the same folder, then renamed) or not at all,
//! into an output folder locked for the whole command ([`OutputDir`]).

pub mod figure;
pub mod history;
pub mod plots;

mod folder;

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

use anyhow::{Context, Result};
use nmp_ilc::{IterationMetrics, RunReport};
use serde::Serialize;

pub use folder::{OutputDir, finish_on_interrupt, interrupted};
use folder::{SESSION, TEMP_COUNTER, TEMP_MARK, TEMPS, list_in_manifest, lock};
use history::RunHistory;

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

/// A float in CSV: shortest round-trip representation.
pub fn num(x: f64) -> String {
    format!("{x:e}")
}

/// The columns of `iterations.csv`, shared with the robustness and compare tables.
pub const ITERATION_COLUMNS: [&str; 9] = [
    "iteration",
    "xe_rms_m",
    "ye_rms",
    "xe_max_m",
    "theta_max_rad",
    "u_max_n",
    "v_rms_n",
    "psi_rms",
    "saturated_fraction",
];

/// The values of one row of [`ITERATION_COLUMNS`].
pub fn iteration_row(m: &IterationMetrics) -> Vec<String> {
    vec![
        m.iteration.to_string(),
        num(m.xe_rms_m),
        num(m.ye_rms),
        num(m.xe_max_m),
        num(m.theta_max_rad),
        num(m.u_max_n),
        num(m.v_rms_n),
        num(m.psi_rms),
        num(m.saturated_fraction),
    ]
}

/// `summary.json` of a run.
#[derive(Debug, Serialize)]
pub struct Summary {
    pub preset: String,
    pub law: String,
    pub iterations: usize,
    pub iterations_requested: usize,
    pub final_xe_rms_m: Option<f64>,
    pub final_ye_rms: Option<f64>,
    /// The last iteration's fraction of samples whose demanded |u| exceeded `[rig] input_limit` (0 without).
    pub final_saturated_fraction: Option<f64>,
    pub min_xe_rms_m: Option<f64>,
    pub min_iteration: Option<usize>,
    pub diverged: bool,
    pub reason: Option<String>,
    /// Why learning stopped: `budget`, `converged`, `left-design-region`, `plant-failed`, `diverged`,
    /// `law-failed`, `requested`.
    pub stop_reason: Option<&'static str>,
    pub stopped_iteration: Option<usize>,
    /// Whether the run stopped early because ||x_e||_T fell below `stop_below_m` (not an error).
    pub converged: bool,
    pub converged_iteration: Option<usize>,
    #[serde(rename = "first_iteration_below_1e-3")]
    pub first_below_1e3: Option<usize>,
    #[serde(rename = "first_iteration_below_1e-4")]
    pub first_below_1e4: Option<usize>,
    #[serde(rename = "first_iteration_below_1e-5")]
    pub first_below_1e5: Option<usize>,
    pub compute_s: f64,
    pub design: DesignSummary,
}

/// The design's numbers, for the record. The cart-pole keeps its fields (q1, K on the normal-form state x,
/// s1_bar, p1_bar); every plant gets the general ones (zeros, K on the plant state z, b0, rho).
#[derive(Debug, Serialize, Default)]
pub struct DesignSummary {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub q1_rad_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub b0_per_kg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feedback_gain_k: Option<Vec<f64>>,
    pub closed_loop_eigenvalues_re: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub s1_bar: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p1_bar: Option<f64>,
    /// b0 = C_y B, the input gain of y [output unit / (s^(r) input unit)].
    pub b0: f64,
    /// rho [1/s].
    pub rho: f64,
    /// Relative degree r of the tracked output.
    pub relative_degree: usize,
    /// K on the plant state z (u = u_eq + K (z - z_eq) + v).
    pub feedback_gain_on_state: Vec<f64>,
    /// The state names, in the order of K.
    pub state_names: Vec<String>,
    /// All zeros of (A, B, C_y) as [re, im].
    pub zeros: Vec<[f64; 2]>,
    /// The unstable ones.
    pub unstable_zeros: Vec<[f64; 2]>,
    /// The tracked output and units.
    pub output: String,
    pub output_unit: String,
    pub input_unit: String,
    /// A square plant with m > 1 inputs: the decoupling matrix D = C_y B (rows: outputs), the relative
    /// degree of each output, K (m x n, row j the feedback of input j), and the names.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub decoupling_matrix: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relative_degrees: Option<Vec<usize>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feedback_gain_matrix: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub output_names: Option<Vec<String>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_names: Option<Vec<String>>,
}

impl Summary {
    /// From a run's report.
    pub fn new(
        preset: &str,
        law: &str,
        requested: usize,
        report: &RunReport,
        compute_s: f64,
        design: DesignSummary,
    ) -> Self {
        let best = report.best();
        Self {
            preset: preset.to_string(),
            law: law.to_string(),
            iterations: report.iterations.len(),
            iterations_requested: requested,
            final_xe_rms_m: report.final_xe_rms_m(),
            final_ye_rms: report.iterations.last().map(|m| m.ye_rms),
            final_saturated_fraction: report.iterations.last().map(|m| m.saturated_fraction),
            min_xe_rms_m: best.map(|m| m.xe_rms_m),
            min_iteration: best.map(|m| m.iteration),
            diverged: report.diverged(),
            reason: report.stop.as_ref().map(|s| s.error.to_string()),
            stop_reason: report.reason.as_ref().map(|r| r.name()),
            stopped_iteration: report.stop.as_ref().map(|s| s.iteration),
            converged: report.converged.is_some(),
            converged_iteration: report.converged.map(|c| c.iteration),
            first_below_1e3: report.first_iteration_below(1e-3),
            first_below_1e4: report.first_iteration_below(1e-4),
            first_below_1e5: report.first_iteration_below(1e-5),
            compute_s,
            design,
        }
    }
}

/// Writes `iterations.csv`: [`ITERATION_COLUMNS`], and for a plant with m > 1 tracked outputs one column
/// `xe_rms_<name>` per output (`output_names`; none for one output).
pub fn write_iterations(dir: &Path, report: &RunReport, output_names: &[String]) -> Result<()> {
    let extra: Vec<String> =
        if output_names.len() > 1 { output_names.iter().map(|n| format!("xe_rms_{n}")).collect() } else { Vec::new() };
    let mut header: Vec<&str> = ITERATION_COLUMNS.to_vec();
    header.extend(extra.iter().map(String::as_str));
    let rows = report.iterations.iter().map(|m| {
        let mut row = iteration_row(m);
        row.extend((0..extra.len()).map(|j| num(m.xe_rms_output(j))));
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
