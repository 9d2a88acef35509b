//! Python bindings of `nmp-ilc`: configs and presets (`Config`), whole runs (`run`, `RunResult`) and the step
//! API (`Controller`). The numbers are those of the `nmp-ilc` tool: `run` produces what `nmp-ilc run` writes
//! (iterations.csv, summary.json, traces.csv) as Python objects.

use std::path::PathBuf;
use std::sync::Mutex;

use ilc_config::config::{self, DynController, Setup};
use ilc_config::history::RunHistory;
use ilc_config::report as output;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyIndexError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

pyo3::create_exception!(
    nmp_ilc,
    DivergedError,
    pyo3::exceptions::PyRuntimeError,
    "The run (or a step) left the design region, became non-finite or diverged. `.result` is the partial \
     RunResult of `run` (None when raised by `Controller.step`)."
);

/// Bad input as a ValueError: the message with its source chain (`{:#}`), e.g. a config error's.
fn value_error(e: impl Into<anyhow::Error>) -> PyErr {
    PyValueError::new_err(format!("{:#}", e.into()))
}

/// A front end's failure as a Python exception: bad input is a ValueError, anything else a RuntimeError.
fn failure_error(f: ilc_config::Failure) -> PyErr {
    match f {
        ilc_config::Failure::BadInput(e) => value_error(e),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// One experiment: a preset, or a TOML config over a preset (as `nmp-ilc run --config`).
#[pyclass(name = "Config", module = "nmp_ilc")]
struct Config {
    setup: Setup,
    name: String,
}

impl Config {
    fn from_text(text: &str, origin: &str, preset: &str, name: String) -> PyResult<Self> {
        let base = config::preset(preset).map_err(value_error)?;
        let setup = config::load(text, origin, &base).map_err(value_error)?;
        Ok(Self { setup, name })
    }
}

#[pymethods]
impl Config {
    /// A named preset (see `Config.presets()`).
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        let setup = config::preset(name).map_err(value_error)?;
        config::validate(&setup).map_err(value_error)?;
        Ok(Self { setup, name: name.to_string() })
    }

    /// The names of the presets.
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        config::PRESETS.to_vec()
    }

    /// A TOML config (the text of a config file); its keys override `preset`. File paths in it are relative to
    /// the working folder.
    #[staticmethod]
    #[pyo3(signature = (text, preset = "paper"))]
    fn from_toml(text: &str, preset: &str) -> PyResult<Self> {
        Self::from_text(text, "<toml>", preset, preset.to_string())
    }

    /// A TOML config file; its keys override `preset`. File paths in it are relative to its folder.
    #[staticmethod]
    #[pyo3(signature = (path, preset = "paper"))]
    fn from_file(path: PathBuf, preset: &str) -> PyResult<Self> {
        let name = path.file_stem().map_or_else(|| preset.to_string(), |s| s.to_string_lossy().into_owned());
        let base = config::preset(preset).map_err(value_error)?;
        // Relative file paths in the config are its folder's.
        let setup = config::load_file_unchecked(&path, &base).map_err(value_error)?;
        config::validate(&setup).map_err(value_error)?;
        Ok(Self { setup, name })
    }

    /// The complete config as TOML (what `nmp-ilc config` prints; `Config.from_toml` reads it back).
    fn to_toml(&self) -> String {
        config::to_toml(&self.setup, &self.name)
    }

    /// The preset's or the config file's name (`preset` in summary.json).
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// The learning law.
    #[getter]
    fn law(&self) -> &'static str {
        self.setup.law
    }

    /// `[simulation] iterations`, the iteration budget (settable, 1 ..= 1000000, within the 4 GiB history guard).
    #[getter]
    fn iterations(&self) -> usize {
        self.setup.simulation.iterations
    }

    #[setter]
    fn set_iterations(&mut self, n: usize) -> PyResult<()> {
        if !(1..=1_000_000).contains(&n) {
            return Err(PyValueError::new_err(format!(
                "invalid [simulation] iterations = {n}: must be in 1 ..= 1000000"
            )));
        }
        // Validated as a config's value is (the history guard among the checks).
        let mut setup = self.setup.clone();
        setup.simulation.iterations = n;
        config::validate(&setup).map_err(value_error)?;
        self.setup = setup;
        Ok(())
    }

    /// The names of the measured state, in the order `Controller.step` takes it.
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.setup.state_names()
    }

    /// What `nmp-ilc run` would warn about on this config (an empty list for the presets).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        config::warnings(&self.setup)
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.setup == other.setup
    }

    fn __repr__(&self) -> String {
        format!(
            "Config(name={:?}, law={:?}, iterations={}, states={:?})",
            self.name,
            self.setup.law,
            self.setup.simulation.iterations,
            self.setup.state_names()
        )
    }
}

/// A float column, or an integer one if every value is an integer (`iteration`).
fn column<'py>(py: Python<'py>, values: &[String]) -> Bound<'py, PyAny> {
    if let Ok(ints) = values.iter().map(|s| s.parse::<i64>()).collect::<Result<Vec<_>, _>>()
        && !ints.is_empty()
    {
        return PyArray1::from_vec(py, ints).into_any();
    }
    let floats: Vec<f64> = values.iter().map(|s| s.parse::<f64>().unwrap_or(f64::NAN)).collect();
    PyArray1::from_vec(py, floats).into_any()
}

/// One iterations.csv row as a dict of Python numbers.
fn iteration_dict<'py>(py: Python<'py>, m: &ilc::IterationMetrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, value) in output::ITERATION_COLUMNS.iter().zip(output::iteration_row(m)) {
        match value.parse::<i64>() {
            Ok(i) => d.set_item(name, i)?,
            Err(_) => d.set_item(name, value.parse::<f64>().unwrap_or(f64::NAN))?,
        }
    }
    Ok(d)
}

/// The columns of traces.csv (without `iteration`) for the recorded period of iteration `k`, named as
/// traces.csv names them ([`RunHistory::trace_columns`]).
fn trace_columns(h: &RunHistory, k: usize) -> Vec<(String, Vec<f64>)> {
    h.trace_columns(k)
        .unwrap_or_default()
        .into_iter()
        .map(|c| {
            let v = c.to_vec();
            (c.name, v)
        })
        .collect()
}

/// What `nmp_ilc.run` returns: what `nmp-ilc run` writes, as Python objects.
#[pyclass(name = "RunResult", module = "nmp_ilc", frozen)]
struct RunResult {
    report: ilc::RunReport,
    history: RunHistory,
    summary_json: String,
}

#[pymethods]
impl RunResult {
    /// iterations.csv: column -> 1-D numpy array (one entry per completed iteration).
    #[getter]
    fn iterations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let rows: Vec<Vec<String>> = self.report.iterations.iter().map(output::iteration_row).collect();
        let d = PyDict::new(py);
        for (c, name) in output::ITERATION_COLUMNS.iter().enumerate() {
            let values: Vec<String> = rows.iter().map(|r| r[c].clone()).collect();
            d.set_item(name, column(py, &values))?;
        }
        // A square plant: error_rms_<name> per tracked output, as iterations.csv.
        let names = &self.history.labels.output_names;
        if names.len() > 1 {
            for (j, name) in names.iter().enumerate() {
                let values: Vec<f64> = self.report.iterations.iter().map(|m| m.error_rms_output(j)).collect();
                d.set_item(format!("error_rms_{name}"), PyArray1::from_vec(py, values))?;
            }
        }
        Ok(d)
    }

    /// summary.json, as a dict.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?.call_method1("loads", (&self.summary_json,))
    }

    /// The recorded period of iteration `k` (negative counts from the last): traces.csv's columns -> 1-D
    /// numpy arrays. IndexError outside the completed iterations.
    fn traces<'py>(&self, py: Python<'py>, k: isize) -> PyResult<Bound<'py, PyDict>> {
        let n = self.history.iterations.len();
        let index = if k < 0 { k + n as isize } else { k };
        if index < 0 || index as usize >= n {
            return Err(PyIndexError::new_err(format!("iteration {k} out of range: {n} iterations were recorded")));
        }
        let d = PyDict::new(py);
        for (name, v) in trace_columns(&self.history, index as usize) {
            d.set_item(name, PyArray1::from_vec(py, v))?;
        }
        Ok(d)
    }

    /// The final feedforward v^K, one value per sample of the period (m values per sample, sample-major, for a
    /// plant with m inputs).
    #[getter]
    fn final_feedforward<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.report.final_feedforward)
    }

    /// Why learning stopped: "budget", "converged", "left-design-region", "diverged", "law-failed", ...
    #[getter]
    fn stop_reason(&self) -> Option<&'static str> {
        self.report.reason.as_ref().map(|r| r.name())
    }

    fn __len__(&self) -> usize {
        self.report.iterations.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "RunResult(iterations={}, final_error_rms={}, stop_reason={})",
            self.report.iterations.len(),
            self.report.final_error_rms().map_or("None".to_string(), |x| format!("{x:e}")),
            self.report.reason.as_ref().map_or("None".to_string(), |r| format!("{:?}", r.name())),
        )
    }
}

/// Why `run(cfg)` refuses a config whose plant is external, in words: where the plant is and what to do.
fn external_message(external: &ilc_config::external::ExternalSpec) -> String {
    let (key, value) = match &external.source {
        ilc_config::external::PlantSource::Command(_) => ("command", external.describe()),
        ilc_config::external::PlantSource::Connect(addr) => ("connect", addr.clone()),
    };
    format!(
        "run(cfg) cannot use this config: its plant is external ([plant] model = \"external\", {key} = {value:?}), \
         a separate process that run() does not start or talk to (it only simulates a config's plant). Drive the \
         external plant from Python with Controller(cfg).step, run it with `nmp-ilc run --config FILE`, or give \
         the config a simulated [plant]"
    )
}

/// Runs the config's experiment as `nmp-ilc run` does (without writing files), with the GIL released.
/// Raises DivergedError (with the partial result as `.result`) if the run left the design region.
#[pyfunction]
fn run(py: Python<'_>, cfg: PyRef<'_, Config>) -> PyResult<Py<RunResult>> {
    let setup = cfg.setup.clone();
    let name = cfg.name.clone();
    drop(cfg);
    if let Some(external) = &setup.external {
        return Err(PyValueError::new_err(external_message(external)));
    }
    // `nmp-ilc run`'s own function, without the files.
    let output = py.detach(move || ilc_config::run(&setup, &name, &mut ilc::NoObserver));
    let ilc_config::RunOutput { report, history, summary, .. } = output.map_err(failure_error)?;
    let summary_json = serde_json::to_string(&summary).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let stop = report.stop.as_ref().map(|s| format!("iteration {}: {}", s.iteration, s.error));
    let result = Py::new(py, RunResult { report, history, summary_json })?;
    match stop {
        None => Ok(result),
        Some(message) => {
            let err = DivergedError::new_err(message);
            err.value(py).setattr("result", result)?;
            Err(err)
        }
    }
}

/// The step API: the learning controller of a config, fed one measurement per control period by the caller's
/// loop. `step(z)` returns the input to hold until the next call. Synchronous updates (computed in the step
/// that closes the recorded period), or with `realtime=True` on a worker thread (needs wait_periods >= 1).
#[pyclass(name = "Controller", module = "nmp_ilc", frozen)]
struct Controller {
    inner: Mutex<DynController>,
    realtime: bool,
}

impl Controller {
    fn with<T>(&self, f: impl FnOnce(&mut DynController) -> T) -> PyResult<T> {
        let mut guard = self
            .inner
            .try_lock()
            .map_err(|_| PyRuntimeError::new_err("the Controller is in use by another thread (or a step panicked)"))?;
        Ok(f(&mut guard))
    }
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (cfg, realtime = false))]
    fn new(cfg: &Config, realtime: bool) -> PyResult<Self> {
        let mut c = cfg.setup.learning_controller().map_err(value_error)?;
        if realtime {
            c = c.real_time().map_err(value_error)?;
        }
        Ok(Self { inner: Mutex::new(c), realtime })
    }

    /// One control period: `z` (a sequence or 1-D numpy array of `state_dim` floats) is the measured state
    /// now; returns the input to hold until the next call (a float; a list of m floats for a plant with
    /// m > 1 inputs). ValueError for a wrong length (nothing changes); DivergedError (`.result` None) if z
    /// left the design region or is not finite: learning stops then.
    fn step(&self, py: Python<'_>, z: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let owned: Vec<f64>;
        let array: PyReadonlyArray1<'_, f64>;
        let measurement: &[f64] = match z.extract::<PyReadonlyArray1<'_, f64>>() {
            Ok(a) => {
                array = a;
                match array.as_slice() {
                    Ok(s) => s,
                    Err(_) => {
                        owned = array.as_array().iter().copied().collect();
                        &owned
                    }
                }
            }
            Err(_) => {
                owned = z.extract::<Vec<f64>>()?;
                &owned
            }
        };
        let result = self.with(|c| {
            if measurement.len() != c.state_dim() {
                return Err(ilc::InputError::LengthMismatch {
                    what: "z",
                    expected: c.state_dim(),
                    got: measurement.len(),
                }
                .into());
            }
            // The step that closes a period runs the update (synchronous mode): without the GIL.
            let closing = !self.realtime && (c.samples_done() + 1) % c.samples_per_period() as u64 == 0;
            if closing {
                py.detach(|| c.step(measurement).map(<[f64]>::to_vec))
            } else {
                c.step(measurement).map(<[f64]>::to_vec)
            }
        })?;
        let inputs = result.map_err(|e| match e {
            ilc::Error::Input(ilc::InputError::LengthMismatch { expected, got, .. }) => {
                PyValueError::new_err(format!("z has {got} values, expected state_dim = {expected}"))
            }
            other => {
                let err = DivergedError::new_err(other.to_string());
                let _ = err.value(py).setattr("result", py.None());
                err
            }
        })?;
        Ok(match inputs.as_slice() {
            [one] => one.into_pyobject(py)?.into_any().unbind(),
            many => many.into_pyobject(py)?.unbind(),
        })
    }

    /// Control period h [s].
    #[getter]
    fn control_period_s(&self) -> PyResult<f64> {
        self.with(|c| c.control_period_s())
    }

    /// Samples per period N.
    #[getter]
    fn samples_per_period(&self) -> PyResult<usize> {
        self.with(|c| c.samples_per_period())
    }

    /// Size of the measurement.
    #[getter]
    fn state_dim(&self) -> PyResult<usize> {
        self.with(|c| c.state_dim())
    }

    /// Completed learning iterations.
    #[getter]
    fn iteration(&self) -> PyResult<usize> {
        self.with(|c| c.iteration())
    }

    /// Samples stepped so far.
    #[getter]
    fn samples_done(&self) -> PyResult<u64> {
        self.with(|c| c.samples_done())
    }

    /// Whether learning goes on (after it stops, `step` keeps applying the last v).
    #[getter]
    fn is_learning(&self) -> PyResult<bool> {
        self.with(|c| c.is_learning())
    }

    /// Whether the update runs on a worker thread.
    #[getter]
    fn realtime(&self) -> bool {
        self.realtime
    }

    /// Why learning stopped (None while it goes on): "budget", "converged", "left-design-region", ...
    #[getter]
    fn stop_reason(&self) -> PyResult<Option<&'static str>> {
        self.with(|c| c.stop_reason().map(|r| r.name()))
    }

    /// The feedforward v^k applied now, one value per sample of the period.
    #[getter]
    fn feedforward<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.with(|c| PyArray1::from_slice(py, c.core().feedforward()))
    }

    /// Asks learning to stop at the next iteration boundary (the controller goes on applying v).
    fn request_stop(&self) -> PyResult<()> {
        self.with(|c| c.request_stop())
    }

    /// The completed iterations: one dict per iteration with the iterations.csv keys.
    fn history<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let rows = self.with(|c| c.core().report().iterations.clone())?;
        let list = PyList::empty(py);
        for m in &rows {
            list.append(iteration_dict(py, m)?)?;
        }
        Ok(list)
    }

    fn __repr__(&self) -> PyResult<String> {
        let realtime = self.realtime;
        self.with(|c| {
            format!(
                "Controller(state_dim={}, samples_per_period={}, control_period_s={}, iteration={}, realtime={})",
                c.state_dim(),
                c.samples_per_period(),
                c.control_period_s(),
                c.iteration(),
                if realtime { "True" } else { "False" }
            )
        })
    }
}

/// Iterative learning control of non-minimum-phase plants with stable inversion.
/// Today's name of a column or summary key written before issue 17 (`xe_rms_m` -> `error_rms`,
/// `xe_rms_h1` -> `error_rms_h1`); any other name unchanged. The one rename table of the tool
/// (`nmp_ilc_config::names`), for reading older files.
#[pyfunction]
fn current_name(name: &str) -> String {
    ilc_config::names::current_name(name).into_owned()
}

#[pymodule]
mod nmp_ilc {
    #[pymodule_export]
    use super::{Config, Controller, DivergedError, RunResult, current_name, run};

    use pyo3::prelude::*;
    use pyo3::types::PyDict;

    /// `RENAMED_COLUMNS`: old name -> new name of every renamed column and summary key (issue 17).
    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        let renamed = PyDict::new(m.py());
        for (old, new) in ilc_config::names::RENAMED_COLUMNS {
            renamed.set_item(*old, *new)?;
        }
        m.add("RENAMED_COLUMNS", renamed)
    }
}
