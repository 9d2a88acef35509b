//! `robustness`, `sweep` and `merge`: campaigns of many learning runs, in parallel (rayon) and in shards.
//!
//! The parts, each importing only from the ones before it: `cases` (the options and cases every campaign
//! shares, also `compare`'s and `analyze`'s) <- `robustness`; `cases` <- `draws` (what a sweep draws) <-
//! `samples` (sweep.json, samples.csv, the summary) <- `sweep`, `merge`. This module re-exports their public
//! items.

mod cases;
mod draws;
mod merge;
mod robustness;
mod samples;
mod sweep;

pub use cases::{
    CampaignCase, CampaignOptions, DEFAULT_SPREAD, campaign_cases, finite, opt, outcome_text, ratio_columns,
    table_number,
};
pub use merge::{MergeArgs, merge};
pub use robustness::{ROBUSTNESS_PRESET, RobustnessArgs, robustness, robustness_help};
pub use samples::SweepRecord;
pub use sweep::{MAX_SAMPLES, SweepArgs, parse_shard, sweep};
