//! `hgq plan --scenario FILE [--json-out FILE]`: one HGQ plan on the scenario's
//! chart at t = 0 (`Scenario::world()`: fixed and random obstacles, no dynamic
//! ones), printed as JSON (ARCHITECTURE "Files").
//!
//! Exit status 0 whether or not the goal is reachable (`"reachable": false` with a
//! `"reason"`); 2 for a bad scenario file or arguments.

use crate::common::{
    block_json, load_scenario, num, point_json, points_json, print_stdout, spinner, write_json,
    CliError, CliResult,
};
use clap::Args;
use hgq_core::astar::astar_length;
use hgq_core::{HgqPlanner, PlanOutcome};
use hgq_sim::Scenario;
use serde_json::{json, Value};
use std::path::PathBuf;

/// Arguments of `hgq plan`.
#[derive(Debug, Clone, Args)]
pub struct PlanArgs {
    /// Scenario YAML (ARCHITECTURE "Files"), e.g. launch_scripts/scenarios/paper_2d.yaml.
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,
    /// Also write the JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json_out: Option<PathBuf>,
}

/// One plan: the planner after `plan` (None when it could not be built) and its
/// JSON.
pub struct Planned {
    pub planner: HgqPlanner,
    pub reachable: bool,
    pub reason: Option<String>,
    pub json: Value,
}

/// Plans on `sc.world()` from the scenario's start to its goal.
///
/// Errors (exit 2) only for a scenario the planner rejects (e.g. a block split
/// that does not fit the map); an unreachable goal is a normal outcome.
pub fn plan_scenario(sc: &Scenario) -> CliResult<Planned> {
    let world = sc.world();
    let grid = world.grid.clone();
    let dims = grid.dims;
    let astar = astar_length(&world, world.start_cell(), world.goal_cell());
    let mut planner = HgqPlanner::new(world.clone(), &sc.site.blocks, sc.site.hgq.clone())
        .map_err(|e| CliError::usage(format!("scenario {}: {e}", sc.site.name)))?;
    let outcome = planner
        .plan(sc.site.start, sc.site.goal)
        .map_err(|e| CliError::usage(format!("scenario {}: {e}", sc.site.name)))?;
    let (reachable, reason, current_id) = match &outcome {
        PlanOutcome::Reachable { current_id, .. } => (true, None, Some(*current_id)),
        PlanOutcome::Unreachable { reason } => (false, Some(reason.clone()), None),
    };
    let block_route: Vec<Value> = planner
        .route()
        .map(|r| r.blocks.iter().map(|b| block_json(dims, b)).collect())
        .unwrap_or_default();
    let set = planner.path_set();
    let paths: Vec<Value> = set
        .paths()
        .iter()
        .map(|p| {
            json!({
                "id": p.id,
                "length": p.length,
                "points": points_json(&grid, &p.samples),
            })
        })
        .collect();
    let best = set.best().map(|p| p.length);
    let mut v = json!({
        "scenario": sc.site.name,
        "dims": dims,
        "reachable": reachable,
        "start": point_json(&grid, &sc.site.start),
        "goal": point_json(&grid, &sc.site.goal),
        "blocks": sc.site.blocks,
        "block_route": block_route,
        "paths": paths,
        "current_id": current_id,
        "best_length": best.map(num),
        "astar_length": astar.map(num),
        "best_ratio": match (best, astar) {
            (Some(b), Some(a)) if a > 0.0 => num(b / a),
            _ => Value::Null,
        },
        "diversity_m": num(set.diversity()),
        "known_obstacle_cells": world.obstacle_count(),
        // `random_obstacles` as drawn: `draw: positions` repeats cells, so the
        // distinct cells it blocked may be fewer than `drawn`.
        "random_obstacles": {
            "draw": sc.site.random_obstacles.draw,
            "drawn": sc.site.random_obstacles.count,
            "distinct_cells": sc.site.random_cells.len(),
        },
        "stats": serde_json::to_value(planner.stats()).unwrap_or(Value::Null),
    });
    if let Some(r) = &reason {
        v["reason"] = Value::from(r.clone());
    }
    Ok(Planned {
        planner,
        reachable,
        reason,
        json: v,
    })
}

/// Runs `hgq plan`.
pub fn run(args: &PlanArgs) -> CliResult<()> {
    let sc = load_scenario(&args.scenario)?;
    let pb = spinner("plan");
    pb.set_message(format!("{} ({} cells)", sc.site.name, sc.site.grid.len()));
    let planned = plan_scenario(&sc);
    pb.finish_and_clear();
    let planned = planned?;
    if let Some(out) = &args.json_out {
        write_json(out, &planned.json)?;
    }
    let text = serde_json::to_string_pretty(&planned.json)
        .map_err(|e| CliError::failure(format!("encoding JSON: {e}")))?;
    print_stdout(&text)
}
