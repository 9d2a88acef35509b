//! Which shard of a campaign this process runs: `--shard I/N`, or `--shard auto/N` with the index from the
//! scheduler's environment, read through an injected map (the command passes the process environment) so
//! that the rules are a pure function.
//!
//! The rules of `auto/N` (N is always given; a task id always means the same shard):
//! - the index comes from one of [`SCHEDULER_VARIABLES`]: `SLURM_ARRAY_TASK_ID` (Slurm job arrays),
//!   `PARALLEL_SEQ` (GNU parallel, 1-based), `JOB_COMPLETION_INDEX` (Kubernetes indexed jobs, 0-based) or
//!   `NMP_ILC_SHARD_INDEX` (any scheduler, 1-based unless `--shard-base`; HTCondor: `$(Process)` with
//!   `--shard-base 0`); exactly one of them must be set, or `--shard-from NAME` names the one to read (any
//!   variable: one outside the list needs `--shard-base`);
//! - `--shard-base B` is the value of the first shard (shard I has the value B + I - 1). For Slurm it is
//!   inferred only when the array is the whole campaign (`SLURM_ARRAY_TASK_MIN` 0 or 1 and
//!   `SLURM_ARRAY_TASK_COUNT` N); a resubmitted subset (`--array=3,7`) needs `--shard-base`;
//! - the shard must be in 1..=N.
//!
//! Every refusal names the variables read and their values.

use anyhow::{Context, Result, bail};

/// The scheduler variables `--shard auto/N` reads: name, the value of the first shard (`None`: inferred
/// from the array, for Slurm) and the scheduler.
pub const SCHEDULER_VARIABLES: [(&str, Option<u64>, &str); 4] = [
    ("SLURM_ARRAY_TASK_ID", None, "Slurm job arrays"),
    ("PARALLEL_SEQ", Some(1), "GNU parallel"),
    ("JOB_COMPLETION_INDEX", Some(0), "Kubernetes indexed jobs"),
    ("NMP_ILC_SHARD_INDEX", Some(1), "any scheduler (HTCondor: $(Process) with --shard-base 0)"),
];

/// The shard a process runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Shard {
    /// I, 1-based.
    pub index: u64,
    /// N.
    pub count: u64,
    /// Where I came from (`SLURM_ARRAY_TASK_ID=3, first shard 1`); `None` when given on the command line.
    pub source: Option<String>,
}

/// Parses `I/N` with 1 <= I <= N.
pub fn parse_shard(text: &str) -> Result<(u64, u64)> {
    let (i, n) = text.split_once('/').with_context(|| format!("invalid --shard {text:?}: expected I/N, e.g. 2/8"))?;
    let i: u64 = i.trim().parse().with_context(|| format!("invalid --shard {text:?}: I is not a whole number"))?;
    let n: u64 = n.trim().parse().with_context(|| format!("invalid --shard {text:?}: N is not a whole number"))?;
    if n == 0 || i == 0 || i > n {
        bail!("invalid --shard {text:?}: need 1 <= I <= N");
    }
    Ok((i, n))
}

/// The shard of `--shard` (none: the whole campaign, 1/1), `--shard-base` and `--shard-from`, with `env`
/// the environment (a variable's value, `None` when it is not set; an empty value counts as not set).
///
/// # Errors
/// A malformed `--shard`; `--shard-base`/`--shard-from` without `--shard auto/N`; for `auto/N`: no scheduler
/// variable set, several without `--shard-from`, a value that is not a whole number, a Slurm array that is
/// not the whole campaign without `--shard-base`, a shard outside 1..=N.
pub fn resolve_shard(
    shard: Option<&str>,
    base: Option<u64>,
    from: Option<&str>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<Shard> {
    let auto = shard.and_then(|s| s.strip_prefix("auto/"));
    let Some(n_text) = auto else {
        if base.is_some() || from.is_some() {
            bail!("--shard-base and --shard-from go with --shard auto/N (the index read from the scheduler)");
        }
        let (index, count) = shard.map_or(Ok((1, 1)), parse_shard)?;
        return Ok(Shard { index, count, source: None });
    };
    let text = shard.unwrap_or_default();
    let n: u64 = n_text.trim().parse().with_context(|| format!("invalid --shard {text:?}: N is not a whole number"))?;
    if n == 0 {
        bail!("invalid --shard {text:?}: need N >= 1");
    }
    let get = |name: &str| env(name).filter(|v| !v.is_empty());
    let shown = |name: &str| get(name).map_or_else(|| format!("{name} unset"), |v| format!("{name}={v:?}"));
    let mut read: Vec<&str> = match from {
        Some(name) => vec![name],
        None => SCHEDULER_VARIABLES.iter().map(|v| v.0).collect(),
    };
    let set: Vec<&str> = read.iter().copied().filter(|name| get(name).is_some()).collect();
    let name = match (from, set.as_slice()) {
        (Some(name), []) => bail!("--shard {text} --shard-from {name}: {name} is not set"),
        (None, []) => bail!(
            "--shard {text}: no scheduler variable is set (read {}); run it as a task of a job array, set \
             NMP_ILC_SHARD_INDEX, or give --shard I/N",
            read.join(", ")
        ),
        (_, [one]) => *one,
        (_, several) => bail!(
            "--shard {text}: several scheduler variables are set ({}); name the one that numbers the shards with \
             --shard-from NAME",
            several.iter().map(|v| shown(v)).collect::<Vec<_>>().join(", ")
        ),
    };
    let value_text = get(name).unwrap_or_default();
    let value: u64 = value_text
        .trim()
        .parse()
        .with_context(|| format!("--shard {text}: {name}={value_text:?} is not a whole number"))?;
    let known = SCHEDULER_VARIABLES.iter().find(|v| v.0 == name);
    let first = match (base, known) {
        (Some(b), _) => b,
        (None, Some((_, Some(b), _))) => *b,
        (None, Some((_, None, _))) => {
            // Slurm: the base of an array that is the whole campaign (ids 0..N-1 or 1..N).
            read.extend(["SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_COUNT"]);
            let min = get("SLURM_ARRAY_TASK_MIN").and_then(|v| v.trim().parse::<u64>().ok());
            let count = get("SLURM_ARRAY_TASK_COUNT").and_then(|v| v.trim().parse::<u64>().ok());
            match (min, count) {
                (Some(m @ (0 | 1)), Some(c)) if c == n => m,
                _ => bail!(
                    "--shard {text}: {}, {} and {}: the array is not the whole campaign of {n} tasks numbered from \
                     0 or 1 (a resubmitted subset?); give --shard-base 0 or 1, the first task id of the whole \
                     campaign's array, so that a task id always means the same shard",
                    shown(name),
                    shown("SLURM_ARRAY_TASK_MIN"),
                    shown("SLURM_ARRAY_TASK_COUNT")
                ),
            }
        }
        (None, None) => bail!(
            "--shard {text} --shard-from {name}: {name} is not a scheduler variable nmp-ilc knows; give \
             --shard-base, its value for the first shard"
        ),
    };
    let index = value.checked_sub(first).and_then(|k| k.checked_add(1)).filter(|i| (1..=n).contains(i));
    let Some(index) = index else {
        bail!(
            "--shard {text}: {} with the first shard at {first} is not a shard in 1..={n} (read {})",
            shown(name),
            read.iter().map(|v| shown(v)).collect::<Vec<_>>().join(", ")
        );
    };
    Ok(Shard { index, count: n, source: Some(format!("{name}={value}, first shard {first}")) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let map: BTreeMap<String, String> = pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        move |k: &str| map.get(k).cloned()
    }

    fn shard(spec: &str, base: Option<u64>, from: Option<&str>, pairs: &[(&str, &str)]) -> Result<(u64, u64)> {
        resolve_shard(Some(spec), base, from, &env(pairs)).map(|s| (s.index, s.count))
    }

    fn refused(spec: &str, base: Option<u64>, from: Option<&str>, pairs: &[(&str, &str)]) -> String {
        match resolve_shard(Some(spec), base, from, &env(pairs)) {
            Ok(s) => panic!("{spec} {pairs:?}: accepted as {s:?}"),
            Err(e) => format!("{e:#}"),
        }
    }

    #[test]
    fn shards_parse() {
        assert_eq!(parse_shard("2/8").unwrap(), (2, 8));
        for bad in ["3/2", "0/2", "1/0", "a/b", "12", "1/2/3"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
        let none = resolve_shard(None, None, None, &env(&[])).unwrap();
        assert_eq!((none.index, none.count, none.source), (1, 1, None));
        assert!(refused("2/4", Some(0), None, &[]).contains("--shard auto/N"));
    }

    #[test]
    fn each_scheduler_numbers_the_shards_its_way() {
        fn slurm<'a>(id: &'a str, min: &'a str) -> [(&'a str, &'a str); 3] {
            [("SLURM_ARRAY_TASK_ID", id), ("SLURM_ARRAY_TASK_MIN", min), ("SLURM_ARRAY_TASK_COUNT", "4")]
        }
        assert_eq!(shard("auto/4", None, None, &slurm("1", "1")).unwrap(), (1, 4));
        assert_eq!(shard("auto/4", None, None, &slurm("4", "1")).unwrap(), (4, 4));
        assert_eq!(shard("auto/4", None, None, &slurm("0", "0")).unwrap(), (1, 4));
        assert_eq!(shard("auto/4", None, None, &slurm("3", "0")).unwrap(), (4, 4));
        assert_eq!(shard("auto/4", None, None, &[("PARALLEL_SEQ", "1")]).unwrap(), (1, 4));
        assert_eq!(shard("auto/4", None, None, &[("PARALLEL_SEQ", "4")]).unwrap(), (4, 4));
        assert_eq!(shard("auto/4", None, None, &[("JOB_COMPLETION_INDEX", "0")]).unwrap(), (1, 4));
        assert_eq!(shard("auto/4", None, None, &[("JOB_COMPLETION_INDEX", "3")]).unwrap(), (4, 4));
        assert_eq!(shard("auto/4", None, None, &[("NMP_ILC_SHARD_INDEX", "2")]).unwrap(), (2, 4));
        assert_eq!(shard("auto/4", Some(0), None, &[("NMP_ILC_SHARD_INDEX", "0")]).unwrap(), (1, 4));
        // A resubmitted subset of a Slurm array keeps its ids' shards with --shard-base.
        let subset = [("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "3"), ("SLURM_ARRAY_TASK_COUNT", "2")];
        assert_eq!(shard("auto/4", Some(1), None, &subset).unwrap(), (3, 4));
        // GNU parallel inside a Slurm task: the one named.
        let both = [("SLURM_ARRAY_TASK_ID", "2"), ("PARALLEL_SEQ", "3")];
        assert_eq!(shard("auto/4", None, Some("PARALLEL_SEQ"), &both).unwrap(), (3, 4));
        assert_eq!(
            shard("auto/8", Some(0), Some("AWS_BATCH_JOB_ARRAY_INDEX"), &[("AWS_BATCH_JOB_ARRAY_INDEX", "7")]).unwrap(),
            (8, 8)
        );
        let s = resolve_shard(Some("auto/4"), None, None, &env(&[("PARALLEL_SEQ", "2")])).unwrap();
        assert_eq!(s.source.as_deref(), Some("PARALLEL_SEQ=2, first shard 1"));
    }

    #[test]
    fn refusals_name_the_variables_read() {
        let e = refused("auto/4", None, None, &[]);
        for v in ["SLURM_ARRAY_TASK_ID", "PARALLEL_SEQ", "JOB_COMPLETION_INDEX", "NMP_ILC_SHARD_INDEX"] {
            assert!(e.contains(v), "{e}");
        }
        let e = refused("auto/4", None, None, &[("SLURM_ARRAY_TASK_ID", "2"), ("PARALLEL_SEQ", "3")]);
        assert!(
            e.contains("SLURM_ARRAY_TASK_ID=\"2\"") && e.contains("PARALLEL_SEQ=\"3\"") && e.contains("--shard-from"),
            "{e}"
        );
        let subset = [("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_MIN", "3"), ("SLURM_ARRAY_TASK_COUNT", "2")];
        let e = refused("auto/4", None, None, &subset);
        assert!(
            e.contains("--shard-base")
                && e.contains("SLURM_ARRAY_TASK_MIN=\"3\"")
                && e.contains("SLURM_ARRAY_TASK_COUNT=\"2\""),
            "{e}"
        );
        let e = refused("auto/4", None, None, &[("SLURM_ARRAY_TASK_ID", "2")]);
        assert!(e.contains("SLURM_ARRAY_TASK_MIN unset"), "{e}");
        let e = refused("auto/4", None, None, &[("PARALLEL_SEQ", "5")]);
        assert!(e.contains("PARALLEL_SEQ=\"5\"") && e.contains("1..=4"), "{e}");
        let e = refused("auto/4", None, None, &[("PARALLEL_SEQ", "0")]);
        assert!(e.contains("PARALLEL_SEQ=\"0\""), "{e}");
        let e = refused("auto/4", None, None, &[("JOB_COMPLETION_INDEX", "x1")]);
        assert!(e.contains("JOB_COMPLETION_INDEX=\"x1\" is not a whole number"), "{e}");
        let e = refused("auto/4", None, Some("PARALLEL_SEQ"), &[("SLURM_ARRAY_TASK_ID", "2")]);
        assert!(e.contains("PARALLEL_SEQ is not set"), "{e}");
        let e = refused("auto/4", None, Some("MY_INDEX"), &[("MY_INDEX", "2")]);
        assert!(e.contains("MY_INDEX") && e.contains("--shard-base"), "{e}");
        for bad in ["auto/0", "auto/x", "auto/"] {
            assert!(refused(bad, None, None, &[("PARALLEL_SEQ", "1")]).contains("--shard"), "{bad}");
        }
        // An empty value counts as unset.
        assert!(refused("auto/4", None, None, &[("PARALLEL_SEQ", "")]).contains("no scheduler variable"));
    }
}
