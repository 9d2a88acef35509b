//! What the campaign commands share: their options, the cases of a corner campaign (the nominal case and the
//! corners of the uncertain parameters), the checks of every case before anything is created, and the
//! fields of their tables.

use anyhow::Result;
use clap::Args;
use nmp_ilc::campaign::{self, Outcome};

use crate::output::num;
use nmp_ilc_config::Failure;
use nmp_ilc_config::config::Setup;

/// Options shared by the campaign commands.
#[derive(Debug, Args, Clone)]
pub struct CampaignOptions {
    /// Relative spread of the true uncertain parameters around the config's values, in (0, 1) (default 0.3,
    /// or `[robustness] spread`).
    #[arg(long, allow_negative_numbers = true)]
    pub spread: Option<f64>,
    /// A case diverges when ||x_e||_T exceeds this factor times its best iteration (over `[simulation]
    /// growth_factor`; default 100).
    #[arg(long, value_name = "FACTOR", allow_negative_numbers = true)]
    pub growth_factor: Option<f64>,
    /// Stop a case, converged, once its ||x_e||_T falls below TOL (over `[simulation] stop_below_m`).
    #[arg(long, value_name = "TOL", allow_negative_numbers = true)]
    pub stop_below: Option<f64>,
}

/// The spread used when neither --spread nor `[robustness] spread` gives one.
pub const DEFAULT_SPREAD: f64 = 0.3;

impl CampaignOptions {
    /// The spread: --spread, else `[robustness] spread`, else [`DEFAULT_SPREAD`].
    pub fn spread_for(&self, setup: &Setup) -> f64 {
        self.spread.or(setup.robustness.spread).unwrap_or(DEFAULT_SPREAD)
    }

    /// The growth factor: --growth-factor, else `[simulation] growth_factor` of `setup`, else 100.
    pub fn growth_factor_for(&self, setup: &Setup) -> f64 {
        self.growth_factor
            .or(setup.simulation.divergence_factor)
            .unwrap_or(nmp_ilc_config::config::DEFAULT_GROWTH_FACTOR)
    }

    /// The setup with --stop-below applied.
    pub fn with_stop_below(&self, mut setup: Setup) -> Result<Setup, Failure> {
        nmp_ilc_config::config::set_stop_below(&mut setup, self.stop_below).map_err(Failure::from)?;
        Ok(setup)
    }

    pub fn check(&self) -> Result<(), Failure> {
        if let Some(spread) = self.spread {
            campaign::check_spread(spread).map_err(|e| Failure::BadInput(anyhow::anyhow!("invalid --spread: {e}")))?;
        }
        if let Some(g) = self.growth_factor
            && let Err(requirement) = nmp_ilc_config::config::check_growth_factor(g)
        {
            return Err(Failure::BadInput(anyhow::anyhow!("invalid --growth-factor {g}: {requirement}")));
        }
        Ok(())
    }
}

/// One case of a corner campaign: its name, the ratios of its true parameters and its resolved setup.
#[derive(Debug, Clone)]
pub struct CampaignCase {
    pub name: String,
    pub ratios: Vec<(String, f64)>,
    pub setup: Setup,
}

/// The nominal case and the corners of the setup's uncertain parameters (`[robustness] parameters`; the
/// cart-pole's m_c, m_p, l by default) at +-spread, each with the growth factor set; only the nominal case
/// when `corners` is false. Every case is checked before anything is created.
pub fn campaign_cases(
    setup: &Setup,
    spread: f64,
    corners: bool,
    growth_factor: f64,
) -> Result<Vec<CampaignCase>, Failure> {
    let bad = |e: anyhow::Error| Failure::BadInput(e);
    campaign::check_spread(spread).map_err(|e| bad(anyhow::anyhow!("invalid [robustness] spread: {e}")))?;
    let names = setup.robust_parameters();
    if names.is_empty() && !corners {
        // The nominal case alone needs no uncertain parameters (a plant may have none).
        let mut case_setup = setup.clone();
        case_setup.simulation.divergence_factor = Some(growth_factor);
        check_case(&case_setup).map_err(|e| bad(e.context("the case nominal")))?;
        return Ok(vec![CampaignCase { name: "nominal".into(), ratios: Vec::new(), setup: case_setup }]);
    }
    let cases = campaign::named_corner_cases(&names, spread)
        .map_err(|e| bad(anyhow::anyhow!("invalid [robustness] parameters = {names:?}: {e}")))?;
    let take = if corners { cases.len() } else { 1 };
    let mut out = Vec::with_capacity(take);
    for c in cases.into_iter().take(take) {
        let mut case_setup = setup.with_true_ratios(&c.ratios).map_err(Failure::from)?;
        case_setup.simulation.divergence_factor = Some(growth_factor);
        check_case(&case_setup).map_err(|e| bad(e.context(format!("the case {}", c.name))))?;
        out.push(CampaignCase { name: c.name, ratios: c.ratios, setup: case_setup });
    }
    Ok(out)
}

/// Checks one case's true plant and simulation.
fn check_case(setup: &Setup) -> Result<()> {
    setup.one_experiment()?.validate()?;
    Ok(())
}

/// The ratio columns of the summaries, as the setup's plant names them ([`Setup::ratio_column`]: the
/// cart-pole's `cart_mass_ratio`, `pendulum_mass_ratio`, `pendulum_length_ratio`; `<name>_ratio` otherwise).
pub fn ratio_columns(setup: &Setup, ratios: &[(String, f64)]) -> Vec<String> {
    ratios.iter().map(|(n, _)| setup.ratio_column(n)).collect()
}

/// An optional iteration as a CSV field (empty for none).
pub fn opt(x: Option<usize>) -> String {
    x.map_or(String::new(), |k| k.to_string())
}

/// A number as a CSV field, empty when it does not exist (a case that completed no iteration).
pub fn finite(x: f64) -> String {
    if x.is_finite() { num(x) } else { String::new() }
}

/// What happened to a case, for the printed tables.
pub fn outcome_text(o: &Outcome) -> String {
    match (&o.reason, o.stopped_iteration) {
        (Some(reason), Some(k)) => format!("DIVERGED at iteration {k}: {reason}"),
        _ => match o.converged_iteration {
            Some(k) => format!("converged at iteration {k} (below the --stop-below tolerance)"),
            None => "ran all iterations".to_string(),
        },
    }
}

/// A value of a printed table: `1.234e-5`, or `-` for none (a case that diverged at iteration 0 has no
/// final error).
pub fn table_number(v: f64) -> String {
    if v.is_finite() { format!("{v:.3e}") } else { "-".to_string() }
}
