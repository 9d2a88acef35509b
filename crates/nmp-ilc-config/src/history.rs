//! An observer that keeps what the figures and the time-history CSVs need.

use nmp_ilc::{IterationMetrics, IterationRecord, Observer, PeriodRecord, PeriodicReference, RunReport};

/// One period of the reference, sampled at the simulation step.
#[derive(Debug, Clone, Default)]
pub struct ReferenceSeries {
    /// Time within the period \[s\].
    pub t_s: Vec<f64>,
    /// x_cd \[m\].
    pub position_m: Vec<f64>,
    /// x_cd' [m/s].
    pub velocity_m_s: Vec<f64>,
    /// x_cd'' [m/s^2].
    pub acceleration_m_s2: Vec<f64>,
}

impl ReferenceSeries {
    /// Samples one period of `reference` with step `step_s`.
    pub fn sample(reference: &PeriodicReference, step_s: f64, samples: usize) -> Self {
        let mut s = Self::default();
        for i in 0..=samples {
            let t = i as f64 * step_s;
            let r = reference.sample(t);
            s.t_s.push(t);
            s.position_m.push(r.position);
            s.velocity_m_s.push(r.velocity);
            s.acceleration_m_s2.push(r.acceleration);
        }
        s
    }
}

impl ReferenceSeries {
    /// Samples one period of each of `references` (one per tracked output, the same period) with step
    /// `step_s`, m values per sample, sample-major (m = 1: [`ReferenceSeries::sample`]).
    pub fn sample_many(references: &[PeriodicReference], step_s: f64, samples: usize) -> Self {
        let mut s = Self::default();
        for i in 0..=samples {
            let t = i as f64 * step_s;
            s.t_s.push(t);
            for reference in references {
                let r = reference.sample(t);
                s.position_m.push(r.position);
                s.velocity_m_s.push(r.velocity);
                s.acceleration_m_s2.push(r.acceleration);
            }
        }
        s
    }
}

/// The recorded period of one iteration k (v^k applied).
#[derive(Debug, Clone, Default)]
pub struct IterationTrace {
    /// Its metrics.
    pub metrics: Option<IterationMetrics>,
    /// Time within the period \[s\], 0 .. T - h.
    pub t_s: Vec<f64>,
    /// x_c \[m\].
    pub x_c_m: Vec<f64>,
    /// x_c' [m/s].
    pub x_c_dot_m_s: Vec<f64>,
    /// theta \[rad\].
    pub theta_rad: Vec<f64>,
    /// theta' [rad/s].
    pub theta_dot_rad_s: Vec<f64>,
    /// e_y = y - y_d.
    pub e_y: Vec<f64>,
    /// x_e = x_c - x_cd \[m\].
    pub x_e_m: Vec<f64>,
    /// u \[N\].
    pub u_n: Vec<f64>,
    /// v^k \[N\].
    pub v_n: Vec<f64>,
    /// psi^k.
    pub psi: Vec<f64>,
    /// e_eta1+ (21).
    pub e_eta1: Vec<f64>,
    /// Every state, one vector per state (a general plant's traces and figures).
    pub states: Vec<Vec<f64>>,
    /// The inversion's periodic solution, one vector per component (eps_1 .. eps_k).
    pub eta: Vec<Vec<f64>>,
    /// m: the channels; with m > 1, `e_y`, `x_e_m`, `u_n`, `v_n` and `psi` hold m values per sample,
    /// sample-major.
    pub channels: usize,
}

/// Names and units of a general plant, for the CSV headers and the figures (the cart-pole has its own).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlantLabels {
    /// The state names.
    pub state_names: Vec<String>,
    /// The tracked output (its expression).
    pub output: String,
    /// Its unit.
    pub output_unit: String,
    /// The input's unit.
    pub input_unit: String,
    /// What bounds the design region.
    pub excursion: String,
    /// The tracked outputs' names (one for a single-input plant), for per-output columns and panels.
    pub output_names: Vec<String>,
    /// The inputs' names.
    pub input_names: Vec<String>,
    /// The tracked outputs' units (one per output).
    pub output_units: Vec<String>,
    /// The inputs' units (one per input).
    pub input_units: Vec<String>,
}

impl PlantLabels {
    /// m: the channels (1 for a single-input plant).
    pub fn channels(&self) -> usize {
        self.output_names.len().max(1)
    }
}

/// x_e and e_y at every sample of the whole run (all periods, waiting ones included).
#[derive(Debug, Clone, Default)]
pub struct WholeRun {
    /// Time since the start \[s\].
    pub t_s: Vec<f64>,
    /// x_e \[m\].
    pub x_e_m: Vec<f64>,
    /// e_y.
    pub e_y: Vec<f64>,
    /// m: with m > 1, `x_e_m` and `e_y` hold m values per sample, sample-major.
    pub channels: usize,
}

/// Everything the figures need, filled by the observer during the run.
#[derive(Debug, Clone, Default)]
pub struct RunHistory {
    /// One period of the reference (N + 1 samples, closing the period).
    pub reference: ReferenceSeries,
    /// The recorded period of every iteration.
    pub iterations: Vec<IterationTrace>,
    /// The whole run.
    pub whole_run: WholeRun,
    /// A general plant's names and units (None: the cart-pole of eq. (2)).
    pub labels: Option<PlantLabels>,
}

impl RunHistory {
    /// An empty history for a run of `reference`.
    pub fn new(reference: ReferenceSeries) -> Self {
        Self { reference, ..Self::default() }
    }

    /// Reserves room for `iterations` iterations of `periods` periods of `samples` samples each, so that the
    /// run does not grow (and copy) its histories while it is timed.
    pub fn reserve(&mut self, iterations: usize, periods: usize, samples: usize) {
        let total = iterations.saturating_mul(periods).saturating_mul(samples);
        for v in [&mut self.whole_run.t_s, &mut self.whole_run.x_e_m, &mut self.whole_run.e_y] {
            // Touch the pages now (resize, then clear keeps the capacity), not during the timed run.
            v.resize(v.len() + total, 0.0);
            v.truncate(v.len() - total);
        }
        self.iterations.reserve(iterations);
    }
}

impl Observer for RunHistory {
    fn observe_period(&mut self, _iteration: usize, _period: usize, record: &PeriodRecord) {
        self.whole_run.channels = record.channels;
        self.whole_run.t_s.extend((0..record.len()).map(|i| record.time_s(i)));
        self.whole_run.x_e_m.extend_from_slice(&record.tracking_error);
        self.whole_run.e_y.extend_from_slice(&record.output_error);
    }

    fn observe_iteration(&mut self, record: &IterationRecord<'_>) {
        let p = record.period;
        let n = p.len();
        let mut tr =
            IterationTrace { metrics: Some(record.metrics), channels: p.channels, ..IterationTrace::default() };
        let cart_pole = self.labels.is_none() && p.state_dim == 4;
        tr.t_s = (0..n).map(|i| i as f64 * p.step_s).collect();
        // One column per state (collected whole: no per-sample capacity checks).
        tr.states = (0..p.state_dim).map(|j| (0..n).map(|i| p.state(i)[j]).collect()).collect();
        if cart_pole {
            tr.x_c_m = tr.states[0].clone();
            tr.x_c_dot_m_s = tr.states[1].clone();
            tr.theta_rad = tr.states[2].clone();
            tr.theta_dot_rad_s = tr.states[3].clone();
        }
        let k = record.eta_components.max(1);
        tr.eta = (0..record.eta_components).map(|c| record.eta.iter().skip(c).step_by(k).copied().collect()).collect();
        tr.e_y = p.output_error.clone();
        tr.x_e_m = p.tracking_error.clone();
        tr.u_n = p.control.clone();
        tr.v_n = p.feedforward.clone();
        tr.psi = record.psi.to_vec();
        tr.e_eta1 = tr.eta.first().cloned().unwrap_or_default();
        self.iterations.push(tr);
    }

    fn observe_final(&mut self, _report: &RunReport) {}
}
