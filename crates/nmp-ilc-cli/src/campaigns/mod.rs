//! `robustness`, `sweep` and `merge`: campaigns of many learning runs, in parallel (rayon) and in shards.
//!
//! The parts, each importing only from the ones before it: `cases` (the options and cases every campaign
//! shares, also `compare`'s and `analyze`'s) <- `robustness`; `shards` (which shard a process runs);
//! `cases` <- `draws` (what a sweep draws) <- `samples` (sweep.json, the rows of samples.csv read and
//! checked) <- `summary` (what the summary and figures keep) <- `checkpoint` (samples.csv appended in order)
//! <- `resume` <- `sweep`, `merge`. This module re-exports their public items.

mod cases;
mod checkpoint;
mod draws;
mod merge;
mod resume;
mod robustness;
mod samples;
mod shards;
mod summary;
mod sweep;

pub use cases::{
    CampaignCase, CampaignOptions, DEFAULT_SPREAD, campaign_cases, finite, opt, outcome_text, ratio_columns,
    table_number,
};
pub use merge::{MergeArgs, merge};
pub use robustness::{ROBUSTNESS_PRESET, RobustnessArgs, robustness, robustness_help};
pub use samples::SweepRecord;
pub use shards::{SCHEDULER_VARIABLES, Shard, parse_shard, resolve_shard};
pub use sweep::{MAX_SAMPLES, SweepArgs, SweepControl, SweepStats, sweep, sweep_with};
