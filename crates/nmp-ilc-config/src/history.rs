//! An observer that keeps what the figures and the time-history CSVs need, in one shape for every plant,
//! and the plant's names and units ([`PlantLabels`]) those are labelled with. The columns of reference.csv,
//! traces.csv and whole-run.csv ([`RunHistory::reference_columns`], [`RunHistory::trace_columns`],
//! [`RunHistory::whole_run_columns`]) are named here once, for the CLI's writer and Python alike.

use nmp_ilc::{IterationMetrics, IterationRecord, Observer, PeriodRecord, PeriodicReference, RunReport};

/// One period of the reference of every tracked output, sampled at the simulation step: m values per sample
/// (sample-major) for a plant with m tracked outputs, each about the output's equilibrium value.
#[derive(Debug, Clone, Default)]
pub struct ReferenceSeries {
    /// Time within the period \[s\].
    pub t_s: Vec<f64>,
    /// p_d, in the output's unit.
    pub position: Vec<f64>,
    /// p_d' (the output's unit per second).
    pub velocity: Vec<f64>,
    /// p_d'' (the output's unit per second squared).
    pub acceleration: Vec<f64>,
}

impl ReferenceSeries {
    /// Samples one period of each of `references` (one per tracked output, the same period) with step
    /// `step_s`: `samples + 1` instants (closing the period), m values per instant, sample-major.
    pub fn sample_many(references: &[PeriodicReference], step_s: f64, samples: usize) -> Self {
        let mut s = Self::default();
        for i in 0..=samples {
            let t = i as f64 * step_s;
            s.t_s.push(t);
            for reference in references {
                let r = reference.sample(t);
                s.position.push(r.position);
                s.velocity.push(r.velocity);
                s.acceleration.push(r.acceleration);
            }
        }
        s
    }
}

/// The recorded period of one iteration k (v^k applied). With m > 1 channels, `x_e`, `e_y`, `psi` (one
/// value per output) and `u`, `v` (one per input) hold m values per sample, sample-major.
#[derive(Debug, Clone, Default)]
pub struct IterationTrace {
    /// Its metrics.
    pub metrics: Option<IterationMetrics>,
    /// Time within the period \[s\], 0 .. T - h.
    pub t_s: Vec<f64>,
    /// Every state, one vector per state, in the plant's order.
    pub states: Vec<Vec<f64>>,
    /// x_e = p - p_eq - p_d: the tracking error of each output.
    pub x_e: Vec<f64>,
    /// e_y = y - y_d: the redefined output's error.
    pub e_y: Vec<f64>,
    /// The applied input u = u_eq + u_sf + v.
    pub u: Vec<f64>,
    /// The feedforward v^k.
    pub v: Vec<f64>,
    /// psi^k.
    pub psi: Vec<f64>,
    /// The inversion's periodic solution, one vector per component (eps_1 .. eps_k; the cart-pole's eps_1
    /// is e_eta1+ of (21)).
    pub eps: Vec<Vec<f64>>,
    /// m: the channels.
    pub channels: usize,
}

/// The names and units of a plant, for the CSV headers and the figures: made once from the setup
/// ([`crate::report::plant_labels`]), the only place that knows which kind of plant it is. An empty unit is
/// one the plant does not declare.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlantLabels {
    /// The state names, in order.
    pub state_names: Vec<String>,
    /// The states' units, one per state ("" where unknown).
    pub state_units: Vec<String>,
    /// The tracked outputs, joined (for one line of text).
    pub output: String,
    /// The first output's unit.
    pub output_unit: String,
    /// The first input's unit.
    pub input_unit: String,
    /// What bounds the design region, joined ("" for nothing).
    pub excursion: String,
    /// The excursion's unit ("" where unknown).
    pub excursion_unit: String,
    /// The unit of the redefined output's error e_y ("" where unknown).
    pub redefined_error_unit: String,
    /// The tracked outputs' names (one for a single-input plant), for per-output columns.
    pub output_names: Vec<String>,
    /// The tracked outputs as written (an expression of the states, or a state's name), for the figures.
    pub output_expressions: Vec<String>,
    /// The inputs' names.
    pub input_names: Vec<String>,
    /// The tracked outputs' units (one per output).
    pub output_units: Vec<String>,
    /// The inputs' units (one per input).
    pub input_units: Vec<String>,
    /// Per output: the state it is, if it is one.
    pub output_states: Vec<Option<usize>>,
    /// Per output: the state that is its rate, if there is one.
    pub rate_states: Vec<Option<usize>>,
    /// How the figures are named and titled.
    pub figures: FigureLabels,
}

/// How a plant's figures are named and titled: the two figures of the tracked outputs and of the other
/// states (`fig6-<outputs>`, `fig7-<states>`), and words for the captions.
#[derive(Debug, Clone, PartialEq)]
pub struct FigureLabels {
    /// The name of fig6 after `fig6-`: the tracked outputs (and their rates), with references.
    pub outputs: String,
    /// The name of fig7 after `fig7-`: the other states.
    pub states: String,
    /// fig6's title.
    pub outputs_title: String,
    /// fig7's title.
    pub states_title: String,
    /// What each state is, for its panel's caption ("" : the state's name alone).
    pub state_captions: Vec<String>,
    /// Whether the titles of fig4 .. fig8 carry the paper's numbers ("Fig. 4" ..).
    pub numbered: bool,
    /// Whether the outputs and references are about an equilibrium that may differ from zero (said in the
    /// captions).
    pub about_equilibrium: bool,
}

impl Default for FigureLabels {
    fn default() -> Self {
        Self {
            outputs: "output".into(),
            states: "states".into(),
            outputs_title: "Tracked outputs per iteration".into(),
            states_title: "States per iteration".into(),
            state_captions: Vec::new(),
            numbered: false,
            about_equilibrium: true,
        }
    }
}

impl PlantLabels {
    /// m: the channels (1 for a single-input plant).
    pub fn channels(&self) -> usize {
        self.output_names.len().max(1)
    }

    /// The name of state `j` (`z<j+1>` past the known names).
    pub fn state_name(&self, j: usize) -> String {
        self.state_names.get(j).cloned().unwrap_or_else(|| format!("z{}", j + 1))
    }

    /// The unit of state `j` ("" where unknown).
    pub fn state_unit(&self, j: usize) -> &str {
        self.state_units.get(j).map_or("", String::as_str)
    }

    /// The name of output `j`, for columns (`y<j+1>` past the known names).
    pub fn output_name(&self, j: usize) -> String {
        self.output_names.get(j).cloned().unwrap_or_else(|| format!("y{}", j + 1))
    }

    /// Output `j` as written, for the figures (its name where no expression is known).
    pub fn output_expression(&self, j: usize) -> String {
        self.output_expressions.get(j).cloned().unwrap_or_else(|| self.output_name(j))
    }

    /// The unit of output `j` ("" where unknown).
    pub fn output_unit_of(&self, j: usize) -> &str {
        self.output_units.get(j).map_or("", String::as_str)
    }

    /// The name of input `j` (`u<j+1>` past the known names).
    pub fn input_name(&self, j: usize) -> String {
        self.input_names.get(j).cloned().unwrap_or_else(|| format!("u{}", j + 1))
    }

    /// The unit of input `j` ("" where unknown).
    pub fn input_unit_of(&self, j: usize) -> &str {
        self.input_units.get(j).map_or("", String::as_str)
    }
}

/// x_e and e_y at every sample of the whole run (all periods, waiting ones included).
#[derive(Debug, Clone, Default)]
pub struct WholeRun {
    /// Time since the start \[s\].
    pub t_s: Vec<f64>,
    /// x_e, m values per sample with m > 1.
    pub x_e: Vec<f64>,
    /// e_y, m values per sample with m > 1.
    pub e_y: Vec<f64>,
    /// m: the channels.
    pub channels: usize,
}

/// Everything the figures and time-history CSVs need, filled by the observer during the run.
#[derive(Debug, Clone, Default)]
pub struct RunHistory {
    /// One period of the reference (N + 1 samples, closing the period).
    pub reference: ReferenceSeries,
    /// The recorded period of every iteration.
    pub iterations: Vec<IterationTrace>,
    /// The whole run.
    pub whole_run: WholeRun,
    /// The plant's names and units.
    pub labels: PlantLabels,
    /// Buffers laid out by [`RunHistory::reserve`] (their pages touched), taken by the iterations' traces.
    spare: Vec<Vec<f64>>,
}

/// One named column of a time-history CSV: every `stride`-th value of a series from `offset` (one channel
/// of an interleaved series), borrowed.
#[derive(Debug, Clone)]
pub struct Column<'a> {
    /// The column's name (the CSV header).
    pub name: String,
    values: &'a [f64],
    offset: usize,
    stride: usize,
}

impl<'a> Column<'a> {
    /// All of `values`.
    pub fn whole(name: impl Into<String>, values: &'a [f64]) -> Self {
        Self { name: name.into(), values, offset: 0, stride: 1 }
    }

    /// Channel `j` of `m` interleaved channels of `values`.
    pub fn channel(name: impl Into<String>, values: &'a [f64], j: usize, m: usize) -> Self {
        Self { name: name.into(), values, offset: j, stride: m.max(1) }
    }

    /// The number of values.
    pub fn len(&self) -> usize {
        self.values.len().saturating_sub(self.offset).div_ceil(self.stride)
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Value `i`, if there is one.
    pub fn get(&self, i: usize) -> Option<f64> {
        self.values.get(self.offset + i * self.stride).copied()
    }

    /// The values, copied.
    pub fn to_vec(&self) -> Vec<f64> {
        self.values.iter().skip(self.offset).step_by(self.stride).copied().collect()
    }
}

impl RunHistory {
    /// An empty history for a run of `reference` on the plant `labels` names.
    pub fn new(reference: ReferenceSeries, labels: PlantLabels) -> Self {
        Self { reference, labels, ..Self::default() }
    }

    /// m: the channels (from the labels, else from the records).
    pub fn channels(&self) -> usize {
        if self.labels.output_names.is_empty() {
            self.iterations.first().map_or(self.whole_run.channels, |t| t.channels).max(1)
        } else {
            self.labels.channels()
        }
    }

    /// Reserves room for `iterations` iterations of `periods` periods of `samples` samples each (the whole run
    /// and the traces of the recorded periods: t_s, the states of the labels, x_e, e_y, u, v, psi and one
    /// inversion component each), so that the run neither grows (and copies) its histories nor touches their
    /// pages for the first time while it is timed.
    pub fn reserve(&mut self, iterations: usize, periods: usize, samples: usize) {
        let m = self.channels();
        let total = iterations.saturating_mul(periods).saturating_mul(samples);
        touch(&mut self.whole_run.t_s, total);
        for v in [&mut self.whole_run.x_e, &mut self.whole_run.e_y] {
            touch(v, total.saturating_mul(m));
        }
        self.iterations.reserve(iterations);
        let per_trace = self.labels.state_names.len() + 7;
        let buffers = iterations.saturating_mul(per_trace).min(MAX_SPARE_BUFFERS);
        self.spare.reserve(buffers);
        for _ in 0..buffers {
            let mut v = Vec::new();
            touch(&mut v, samples.saturating_mul(m));
            self.spare.push(v);
        }
    }

    /// An empty buffer for a trace: a reserved one while there are any.
    fn buffer(&mut self) -> Vec<f64> {
        self.spare.pop().unwrap_or_default()
    }

    /// Names per channel: `base` for one channel, `base_<name>` for each of m > 1.
    fn per_channel(&self, base: &str, name: impl Fn(usize) -> String) -> Vec<String> {
        let m = self.channels();
        if m == 1 { vec![base.to_string()] } else { (0..m).map(|j| format!("{base}_{}", name(j))).collect() }
    }

    /// The columns of reference.csv: `t_s`, then per output `p_d`, `p_d_dot`, `p_d_ddot` (with m > 1
    /// outputs suffixed `_<name>`).
    pub fn reference_columns(&self) -> Vec<Column<'_>> {
        let (r, m, l) = (&self.reference, self.channels(), &self.labels);
        let mut cols = vec![Column::whole("t_s", &r.t_s)];
        for j in 0..m {
            let suffix = if m == 1 { String::new() } else { format!("_{}", l.output_name(j)) };
            cols.push(Column::channel(format!("p_d{suffix}"), &r.position, j, m));
            cols.push(Column::channel(format!("p_d_dot{suffix}"), &r.velocity, j, m));
            cols.push(Column::channel(format!("p_d_ddot{suffix}"), &r.acceleration, j, m));
        }
        cols
    }

    /// The number of inversion components any iteration recorded (eps_1 .. eps_k).
    pub fn eps_components(&self) -> usize {
        self.iterations.iter().map(|t| t.eps.len()).max().unwrap_or(0)
    }

    /// The number of states any iteration recorded.
    pub fn state_count(&self) -> usize {
        self.iterations.iter().map(|t| t.states.len()).max().unwrap_or(0)
    }

    /// The columns of traces.csv (without `iteration`) for the recorded period of iteration `k`: `t_s`, the
    /// states by name, `x_e`, `e_y`, `u`, `v`, `psi` (with m > 1 channels one column per output,
    /// `x_e_<output>`, `e_y_<output>`, `psi_<output>`, and per input, `u_<input>`, `v_<input>`), then
    /// `eps_1` .. `eps_k`. Every iteration has the same columns (a missing one is empty). None past the
    /// recorded iterations.
    pub fn trace_columns(&self, k: usize) -> Option<Vec<Column<'_>>> {
        let tr = self.iterations.get(k)?;
        let (m, l) = (self.channels(), &self.labels);
        let mut cols = vec![Column::whole("t_s", &tr.t_s)];
        for j in 0..self.state_count() {
            cols.push(Column::whole(l.state_name(j), tr.states.get(j).map_or(&[][..], Vec::as_slice)));
        }
        let outputs = |base: &str| self.per_channel(base, |j| l.output_name(j));
        let inputs = |base: &str| self.per_channel(base, |j| l.input_name(j));
        for (names, values) in [
            (outputs("x_e"), &tr.x_e),
            (outputs("e_y"), &tr.e_y),
            (inputs("u"), &tr.u),
            (inputs("v"), &tr.v),
            (outputs("psi"), &tr.psi),
        ] {
            cols.extend(names.into_iter().enumerate().map(|(j, name)| Column::channel(name, values, j, m)));
        }
        for c in 0..self.eps_components() {
            cols.push(Column::whole(format!("eps_{}", c + 1), tr.eps.get(c).map_or(&[][..], Vec::as_slice)));
        }
        Some(cols)
    }

    /// The names of traces.csv's columns after `iteration` (those of [`RunHistory::trace_columns`]).
    pub fn trace_column_names(&self) -> Vec<String> {
        match self.trace_columns(0) {
            Some(cols) => cols.into_iter().map(|c| c.name).collect(),
            None => {
                let empty = RunHistory {
                    iterations: vec![IterationTrace::default()],
                    labels: self.labels.clone(),
                    ..RunHistory::default()
                };
                let mut names: Vec<String> = empty.trace_columns(0).into_iter().flatten().map(|c| c.name).collect();
                // No recorded iteration: the states by their names.
                let states = (0..self.labels.state_names.len()).map(|j| self.labels.state_name(j));
                names.splice(1..1, states);
                names
            }
        }
    }

    /// The columns of whole-run.csv: `t_s`, `x_e`, `e_y` (with m > 1 one per output, `x_e_<output>`,
    /// `e_y_<output>`).
    pub fn whole_run_columns(&self) -> Vec<Column<'_>> {
        let (w, m, l) = (&self.whole_run, self.channels(), &self.labels);
        let mut cols = vec![Column::whole("t_s", &w.t_s)];
        for (base, values) in [("x_e", &w.x_e), ("e_y", &w.e_y)] {
            let names = self.per_channel(base, |j| l.output_name(j));
            cols.extend(names.into_iter().enumerate().map(|(j, name)| Column::channel(name, values, j, m)));
        }
        cols
    }
}

/// Most buffers [`RunHistory::reserve`] lays out for the traces (about 16 MB for periods of 2000 samples);
/// the traces of a longer run allocate their own past them.
const MAX_SPARE_BUFFERS: usize = 1024;

/// Grows `v`'s capacity by `extra` values and touches their pages (resize, then truncate keeps the capacity).
fn touch(v: &mut Vec<f64>, extra: usize) {
    v.resize(v.len() + extra, 0.0);
    v.truncate(v.len() - extra);
}

/// `values` into an empty `buffer`.
fn filled(mut buffer: Vec<f64>, values: &[f64]) -> Vec<f64> {
    buffer.extend_from_slice(values);
    buffer
}

impl Observer for RunHistory {
    fn observe_period(&mut self, _iteration: usize, _period: usize, record: &PeriodRecord) {
        self.whole_run.channels = record.channels;
        self.whole_run.t_s.extend((0..record.len()).map(|i| record.time_s(i)));
        self.whole_run.x_e.extend_from_slice(&record.tracking_error);
        self.whole_run.e_y.extend_from_slice(&record.output_error);
    }

    fn observe_iteration(&mut self, record: &IterationRecord<'_>) {
        let p = record.period;
        let n = p.len();
        // One column per state, one per inversion component (the interleaved values taken apart).
        let column = |buffer: Vec<f64>, values: &[f64], j: usize, stride: usize| {
            let mut buffer = buffer;
            buffer.extend(values.chunks_exact(stride).map(|row| row[j]));
            buffer
        };
        let dim = p.state_dim;
        let states = (0..dim).map(|j| column(self.buffer(), &p.states[..n * dim], j, dim)).collect();
        let k = record.eta_components;
        let eps = (0..k).map(|c| column(self.buffer(), record.eta, c, k)).collect();
        let mut t_s = self.buffer();
        t_s.extend((0..n).map(|i| i as f64 * p.step_s));
        let trace = IterationTrace {
            metrics: Some(record.metrics),
            t_s,
            states,
            x_e: filled(self.buffer(), &p.tracking_error),
            e_y: filled(self.buffer(), &p.output_error),
            u: filled(self.buffer(), &p.control),
            v: filled(self.buffer(), &p.feedforward),
            psi: filled(self.buffer(), record.psi),
            eps,
            channels: p.channels,
        };
        self.iterations.push(trace);
    }

    fn observe_final(&mut self, _report: &RunReport) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(m: usize) -> PlantLabels {
        PlantLabels {
            state_names: vec!["a".into(), "b".into()],
            output_names: (1..=m).map(|j| format!("o{j}")).collect(),
            input_names: (1..=m).map(|j| format!("i{j}")).collect(),
            ..PlantLabels::default()
        }
    }

    fn history(m: usize) -> RunHistory {
        let mut h = RunHistory::new(ReferenceSeries::default(), labels(m));
        h.iterations.push(IterationTrace {
            t_s: vec![0.0, 0.1],
            states: vec![vec![1.0, 2.0], vec![3.0, 4.0]],
            x_e: (0..2 * m).map(|i| i as f64).collect(),
            eps: vec![vec![5.0, 6.0]],
            channels: m,
            ..IterationTrace::default()
        });
        h
    }

    #[test]
    fn trace_columns_are_named_from_the_labels() {
        let names = history(1).trace_column_names();
        assert_eq!(names, ["t_s", "a", "b", "x_e", "e_y", "u", "v", "psi", "eps_1"]);
        let h = history(2);
        let names = h.trace_column_names();
        assert_eq!(
            names,
            [
                "t_s", "a", "b", "x_e_o1", "x_e_o2", "e_y_o1", "e_y_o2", "u_i1", "u_i2", "v_i1", "v_i2", "psi_o1",
                "psi_o2", "eps_1"
            ]
        );
        let cols = h.trace_columns(0).unwrap_or_default();
        assert_eq!(cols[4].to_vec(), [1.0, 3.0]);
        assert_eq!((cols[4].len(), cols[4].get(1), cols[4].get(2)), (2, Some(3.0), None));
        assert!(h.trace_columns(1).is_none());
        let none = RunHistory::new(ReferenceSeries::default(), labels(1));
        assert_eq!(none.trace_column_names(), ["t_s", "a", "b", "x_e", "e_y", "u", "v", "psi"]);
    }

    #[test]
    fn reference_and_whole_run_columns() {
        let names = |cols: Vec<Column<'_>>| cols.into_iter().map(|c| c.name).collect::<Vec<_>>();
        assert_eq!(names(history(1).reference_columns()), ["t_s", "p_d", "p_d_dot", "p_d_ddot"]);
        assert_eq!(names(history(2).whole_run_columns()), ["t_s", "x_e_o1", "x_e_o2", "e_y_o1", "e_y_o2"]);
        assert_eq!(names(history(1).whole_run_columns()), ["t_s", "x_e", "e_y"]);
    }
}
