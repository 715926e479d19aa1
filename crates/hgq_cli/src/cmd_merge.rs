//! `hgq merge FILE... [--json OUT]`: the runs of several `hgq sim --seeds N
//! --json` files in one, with the aggregate recomputed over all of them, for a
//! Monte Carlo campaign whose seed ranges ran on several machines (README,
//! "Big evaluations"). The files must be of one scenario and one noise setting,
//! and no seed may appear twice.

use crate::cmd_sim::{summary_json, RunSummary};
use crate::common::{print_stdout, write_json, CliError, CliResult};
use clap::Args;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `hgq merge`.
#[derive(Debug, Clone, Args)]
pub struct MergeArgs {
    /// `hgq sim --seeds N --json` files (with `--brief` or without).
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Write the merged file here (`-`: stdout).
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// One input file: its scenario, noise setting and runs.
struct Part {
    scenario: String,
    noise: bool,
    runs: Vec<Value>,
}

fn read_part(path: &PathBuf) -> CliResult<Part> {
    let bad = |why: String| CliError::usage(format!("{}: {why}", path.display()));
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let v: Value = serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let runs = v["runs"]
        .as_array()
        .ok_or_else(|| bad("no \"runs\" list (write it with hgq sim --seeds N --json)".into()))?
        .clone();
    Ok(Part {
        scenario: v["scenario"]
            .as_str()
            .ok_or_else(|| bad("no \"scenario\"".into()))?
            .to_string(),
        noise: v["noise"]
            .as_bool()
            .ok_or_else(|| bad("no \"noise\"".into()))?,
        runs,
    })
}

/// The merged file: the summary keys of `hgq sim --seeds` over every run, and
/// the runs in seed order.
pub fn merge(files: &[PathBuf]) -> CliResult<Value> {
    let mut scenario_noise: Option<(String, bool, &PathBuf)> = None;
    let mut by_seed: BTreeMap<u64, (RunSummary, Value, &PathBuf)> = BTreeMap::new();
    for path in files {
        let part = read_part(path)?;
        match &scenario_noise {
            None => scenario_noise = Some((part.scenario.clone(), part.noise, path)),
            Some((s, n, first)) if *s != part.scenario || *n != part.noise => {
                return Err(CliError::usage(format!(
                    "{} is scenario {:?} with noise {}, {} is scenario {:?} with noise {}",
                    first.display(),
                    s,
                    n,
                    path.display(),
                    part.scenario,
                    part.noise
                )))
            }
            Some(_) => {}
        }
        for (i, run) in part.runs.into_iter().enumerate() {
            let summary = RunSummary::from_json(&run)
                .map_err(|e| CliError::usage(format!("{} run {i}: {e}", path.display())))?;
            if let Some((_, _, other)) = by_seed.get(&summary.seed) {
                return Err(CliError::usage(format!(
                    "seed {} is in {} and in {}: seed ranges overlap",
                    summary.seed,
                    other.display(),
                    path.display()
                )));
            }
            by_seed.insert(summary.seed, (summary, run, path));
        }
    }
    let (scenario, noise, _) = scenario_noise.expect("clap requires a file");
    let summaries: Vec<RunSummary> = by_seed.values().map(|(s, _, _)| s.clone()).collect();
    let mut v = summary_json(&scenario, noise, &summaries);
    v["runs"] = by_seed.into_values().map(|(_, run, _)| run).collect();
    Ok(v)
}

/// `hgq merge`: prints the merged summary line and writes the file.
pub fn run(args: &MergeArgs) -> CliResult<()> {
    let v = merge(&args.files)?;
    let a = &v["aggregate"];
    print_stdout(&format!(
        "merged {} file(s): reached goal {}/{}, collisions {} in total, runs with a collision {}",
        args.files.len(),
        a["reached"],
        a["runs"],
        a["collisions_total"],
        a["runs_with_collisions"],
    ))?;
    if let Some(path) = &args.json {
        write_json(path, &v)?;
    }
    Ok(())
}
