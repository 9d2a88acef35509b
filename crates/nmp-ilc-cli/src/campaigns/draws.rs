//! What a sweep draws: named parameters of the true plant, each in its slot of the sample's random stream
//! (the parameters named by `--vary`, or a plant's fixed draws: the cart-pole's m_c, m_p, l and, when asked,
//! its disturbance and friction), each sample's setup from (seed, index) alone, and the drawn columns of
//! samples.csv with the scatter figure's panels: one path for every plant kind, its names and columns the
//! plant's table ([`nmp_ilc_config::config::NamedParameter`]).

use anyhow::{Context, Result, bail};
use nmp_ilc::campaign::SweepSpec;

use crate::output::num;
use nmp_ilc_config::config::{NamedParameter, Setup, SweepDraw};

/// A parameter a sweep draws, and its slot in the sample's random stream.
#[derive(Debug, Clone)]
struct Drawn {
    parameter: NamedParameter,
    slot: usize,
}

/// What a sweep draws, over the setup whose true parameters the draws scale.
#[derive(Debug, Clone)]
pub(super) struct SweepDraws {
    setup: Box<Setup>,
    drawn: Vec<Drawn>,
    /// The drawn parameters of the scatter figure's panels, one per drawn parameter (indices into `drawn`;
    /// a plant's own panel order first, e.g. the cart-pole's l, m_c).
    scatter: Vec<usize>,
}

/// Where a scatter panel's x values are in samples.csv: `column` divided by `scale` (a ratio column with
/// scale 1, or the drawn value over the nominal one).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ScatterColumn {
    pub(super) column: String,
    pub(super) scale: f64,
}

impl SweepDraws {
    /// The draws of a sweep over `setup`: a plant whose table fixes its draws (the cart-pole) draws those in
    /// their slots (its table's rows), with its disturbance and friction parameters when asked; another draws
    /// the parameters `vary` names (else its `[robustness] parameters`), in slots 0, 1, ... in the order named.
    ///
    /// # Errors
    /// `vary` for a plant with fixed draws; the disturbance or friction for a plant without them; no name,
    /// or a name that is not a parameter of the plant.
    pub(super) fn new(setup: Setup, vary: Option<&[String]>, disturbance: bool, friction: bool) -> Result<Self> {
        let table = setup.plant.named_parameters();
        let has = |d: SweepDraw| table.iter().any(|p| p.sweep == d);
        if (disturbance && !has(SweepDraw::Disturbance)) || (friction && !has(SweepDraw::Friction)) {
            bail!(
                "--vary-disturbance and --vary-friction are cart-pole options; for an equations plant name the \
                 parameters to draw with --vary"
            );
        }
        let drawn: Vec<Drawn> = if has(SweepDraw::Always) {
            if vary.is_some() {
                bail!(
                    "--vary names parameters of an equations plant; the cart-pole's sweep draws m_c, m_p, l (add \
                     --vary-disturbance, --vary-friction)"
                );
            }
            let wanted = |d: SweepDraw| match d {
                SweepDraw::Always => true,
                SweepDraw::Disturbance => disturbance,
                SweepDraw::Friction => friction,
                SweepDraw::Named => false,
            };
            table
                .iter()
                .enumerate()
                .filter(|(_, p)| wanted(p.sweep))
                .map(|(slot, p)| Drawn { parameter: p.clone(), slot })
                .collect()
        } else {
            let names = vary.map_or_else(|| setup.robust_parameters(), <[String]>::to_vec);
            if names.is_empty() {
                bail!("--vary names no parameter");
            }
            names
                .iter()
                .enumerate()
                .map(|(slot, n)| {
                    let parameter = table.iter().find(|p| &p.name == n).cloned().with_context(|| {
                        format!(
                            "invalid --vary {n:?}: not a parameter of the plant ({})",
                            table.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ")
                        )
                    })?;
                    Ok(Drawn { parameter, slot })
                })
                .collect::<Result<_>>()?
        };
        let mut scatter: Vec<usize> = (0..drawn.len()).collect();
        scatter.sort_by_key(|&k| drawn[k].parameter.scatter_panel.unwrap_or(usize::MAX));
        Ok(Self { setup: Box::new(setup), drawn, scatter })
    }

    /// The names drawn.
    pub(super) fn names(&self) -> Vec<String> {
        self.drawn.iter().map(|d| d.parameter.name.clone()).collect()
    }

    /// The names `--vary` gave (recorded in sweep.json): none for a plant's fixed draws.
    pub(super) fn vary(&self) -> Vec<String> {
        self.drawn.iter().filter(|d| d.parameter.sweep == SweepDraw::Named).map(|d| d.parameter.name.clone()).collect()
    }

    /// The header of samples.csv: `sample`, the drawn true values, the ratios samples.csv keeps, the results.
    pub(super) fn header(&self) -> Vec<String> {
        let mut h = vec!["sample".to_string()];
        h.extend(self.drawn.iter().map(|d| d.parameter.value_column.clone()));
        h.extend(self.in_samples().map(|d| d.parameter.ratio_column.clone()));
        h.extend(RESULT_COLUMNS.iter().map(|c| c.to_string()));
        h
    }

    /// The drawn fields of sample `i` (a function of (seed, i) alone), its plotted ratios (one per scatter
    /// panel) and its setup.
    ///
    /// # Errors
    /// As [`Setup::with_true_ratios`].
    pub(super) fn sample(&self, spec: &SweepSpec, i: u64) -> Result<(Vec<String>, Vec<f64>, Setup)> {
        let slots = self.drawn.iter().map(|d| d.slot + 1).max().unwrap_or(0);
        let r = spec.draw_ratios(i, slots);
        let ratio = |d: &Drawn| r[d.slot];
        let named: Vec<(String, f64)> = self.drawn.iter().map(|d| (d.parameter.name.clone(), ratio(d))).collect();
        let case = self.setup.with_true_ratios(&named)?;
        let mut f = vec![i.to_string()];
        f.extend(self.drawn.iter().map(|d| num(d.parameter.value * ratio(d))));
        f.extend(self.in_samples().map(|d| num(ratio(d))));
        let plotted = self
            .scatter
            .iter()
            .map(|&k| {
                let d = &self.drawn[k];
                if d.parameter.ratio_in_samples || d.parameter.value != 0.0 { ratio(d) } else { 0.0 }
            })
            .collect();
        Ok((f, plotted, case))
    }

    /// Where samples.csv has the x values of each scatter panel: the ratio column, else the drawn value over
    /// the nominal one (the value itself for a nominal 0, which every draw keeps).
    pub(super) fn scatter_columns(&self) -> Vec<ScatterColumn> {
        self.scatter
            .iter()
            .map(|&k| {
                let p = &self.drawn[k].parameter;
                if p.ratio_in_samples {
                    ScatterColumn { column: p.ratio_column.clone(), scale: 1.0 }
                } else {
                    let scale = if p.value == 0.0 { 1.0 } else { p.value };
                    ScatterColumn { column: p.value_column.clone(), scale }
                }
            })
            .collect()
    }

    /// The unit of the tracking error ||x_e||_T (the tracked output's; empty for a unitless plant).
    pub(super) fn error_unit(&self) -> String {
        self.setup.output_unit()
    }

    /// The scatter panels' captions and axis labels, one per drawn parameter.
    pub(super) fn labels(&self) -> Vec<(String, String)> {
        self.scatter
            .iter()
            .map(|&k| {
                let p = &self.drawn[k].parameter;
                let axis = if p.ratio_in_samples || p.value != 0.0 { p.axis.clone() } else { p.value_column.clone() };
                (p.caption.clone(), axis)
            })
            .collect()
    }

    fn in_samples(&self) -> impl Iterator<Item = &Drawn> {
        self.drawn.iter().filter(|d| d.parameter.ratio_in_samples)
    }
}

/// The result columns of samples.csv, after the drawn ones.
const RESULT_COLUMNS: [&str; 6] =
    ["final_error_rms", "min_error_rms", "first_below_1e-3", "first_below_1e-4", "diverged", "reason"];
