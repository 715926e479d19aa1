//! `hgq reproduce --out DIR [--seeds N] [--quick]`: the paper's experiments on
//! the shipped scenarios (embedded in the binary), written to `DIR/results.json`
//! (ARCHITECTURE "Files", plus extras) and the four figures.
//!
//! | key | experiment | figure |
//! |---|---|---|
//! | `convergence` | flat vs hierarchical Q-learning on paper_2d's chart, N seeds (`hgq_core::convergence`, default `ConvergenceParams`); wall time per run measured here | `fig1_convergence.png` |
//! | `paths_2d` | one noise-free HGQ plan on paper_2d's chart: the K paths against A* | `fig3_q_field.png` (its Q field) |
//! | `switching` | one noisy closed-loop mission on paper_2d (seed [`SWITCHING_SEED`]) with its three new obstacles; `over_seeds`: the same for seeds 1..=N | `fig2_paths.png` |
//! | `three_d` | one plan each on paper_3d_300 / paper_3d_800, plus a short noise-free mission | `fig4_3d.png` |

use crate::cmd_plan::plan_scenario;
use crate::cmd_sim::{aggregate_reports, mission_config};
use crate::common::{
    bar, block_json, load_scenario, num, shipped_scenario, write_json, CliError, CliResult,
};
use crate::plots::{fig1_convergence, fig2_paths, fig3_q_field, fig4_3d, Fig2Data, Fig4Panel};
use clap::Args;
use hgq_core::astar::astar_length;
use hgq_core::stats::median;
use hgq_core::{
    flat_convergence, hierarchical_convergence, CandidatePath, ConvergenceParams, ConvergenceRun,
    World,
};
use hgq_sim::mission::{run_mission, MissionReport};
use hgq_sim::Scenario;
use indicatif::ProgressBar;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The seed of the switching mission (Fig. 2): `hgq sim`'s default seed.
pub const SWITCHING_SEED: u64 = 1;
/// Seeds with `--quick` (unless `--seeds` is given).
pub const QUICK_SEEDS: u64 = 3;
/// Simulated-time limit of the missions, s.
const MISSION_MAX_S: f64 = 600.0;
/// Simulated-time limit of the 3D check missions, s.
const MISSION_3D_MAX_S: f64 = 300.0;

/// Arguments of `hgq reproduce`.
#[derive(Debug, Clone, Args)]
pub struct ReproduceArgs {
    /// Output directory (created if missing) for results.json and the figures.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Seeds of the convergence experiment (and of the switching aggregate).
    /// Default 30, or 3 with --quick.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub seeds: Option<u64>,
    /// Fewer seeds (3), for tests and a first look.
    #[arg(long)]
    pub quick: bool,
    /// Directory with paper_2d.yaml, paper_3d_300.yaml, paper_3d_800.yaml to use
    /// instead of the copies built into hgq.
    #[arg(long, value_name = "DIR")]
    pub scenarios: Option<PathBuf>,
}

fn scenario(dir: &Option<PathBuf>, name: &str) -> CliResult<Scenario> {
    match dir {
        Some(d) => load_scenario(&d.join(format!("{name}.yaml"))),
        None => shipped_scenario(name),
    }
}

fn plot_err(fig: &str) -> impl Fn(crate::plots::PlotError) -> CliError + '_ {
    move |e| CliError::failure(format!("drawing {fig}: {e}"))
}

/// One learner's runs with their wall times.
struct Timed {
    runs: Vec<ConvergenceRun>,
    seconds: Vec<f64>,
}

impl Timed {
    fn new() -> Timed {
        Timed {
            runs: vec![],
            seconds: vec![],
        }
    }
    /// Runs `f`, timing it (the library has no clock).
    fn push<E>(&mut self, f: impl FnOnce() -> Result<ConvergenceRun, E>) -> Result<(), E> {
        let t = Instant::now();
        let r = f()?;
        self.seconds.push(t.elapsed().as_secs_f64());
        self.runs.push(r);
        Ok(())
    }
    fn steps_median(&self) -> f64 {
        median(&self.runs.iter().map(|r| r.steps as f64).collect::<Vec<_>>())
    }
    fn json(&self) -> Value {
        let m = |get: fn(&ConvergenceRun) -> f64| {
            num(median(&self.runs.iter().map(get).collect::<Vec<_>>()))
        };
        json!({
            // Rounded to an integer (the median of an even count can end in .5).
            "steps_median": self.steps_median().round() as u64,
            "seconds_median": num(median(&self.seconds)),
            "converged": self.runs.iter().filter(|r| r.converged).count(),
            "episodes_median": m(|r| r.episodes as f64),
            "upper_steps_median": m(|r| r.upper_steps as f64),
            "steps_spent_median": m(|r| r.steps_spent as f64),
            "steps": self.runs.iter().map(|r| r.steps).collect::<Vec<_>>(),
            "seconds": self.seconds.clone(),
        })
    }
    /// Curves in metres for Fig. 1.
    fn curves(&self, resolution: f64) -> Vec<Vec<(u64, f64)>> {
        self.runs
            .iter()
            .map(|r| r.curve.iter().map(|&(s, m)| (s, m * resolution)).collect())
            .collect()
    }
}

fn ratio(a: f64, b: f64) -> Value {
    if b > 0.0 {
        num(a / b)
    } else {
        Value::Null
    }
}

/// The side of a block in cells, rounded (paper_2d: 20 cells / 3 blocks -> 7):
/// what one upper-level block move stands for in cell moves.
pub fn block_side_cells(world: &World, blocks: &[usize]) -> u64 {
    let g = &world.grid;
    let dims = g.dims.min(blocks.len()).max(1);
    let mean: f64 = (0..dims)
        .map(|a| g.shape[a] as f64 / blocks[a].max(1) as f64)
        .sum::<f64>()
        / dims as f64;
    mean.round().max(1.0) as u64
}

fn convergence(sc: &Scenario, seeds: u64, pb: &ProgressBar, out: &Path) -> CliResult<Value> {
    let world = sc.world();
    let cp = ConvergenceParams {
        hgq: sc.site.hgq.clone(),
        ..ConvergenceParams::default()
    };
    let side = block_side_cells(&world, &sc.site.blocks);
    let cp_block = ConvergenceParams {
        upper_step_cost: side,
        ..cp.clone()
    };
    let mut flat = Timed::new();
    let mut hier = Timed::new();
    let mut hier_block = Timed::new();
    let hier_err = |e: hgq_core::PlanError| CliError::failure(format!("hierarchical run: {e}"));
    for s in 0..seeds {
        pb.set_message(format!("convergence: flat, seed {s}"));
        flat.push(|| Ok::<_, CliError>(flat_convergence(&world, &cp, s)))?;
        pb.inc(1);
        pb.set_message(format!("convergence: hierarchical, seed {s}"));
        hier.push(|| hierarchical_convergence(&world, &sc.site.blocks, &cp, s).map_err(hier_err))?;
        hier_block.push(|| {
            hierarchical_convergence(&world, &sc.site.blocks, &cp_block, s).map_err(hier_err)
        })?;
        pb.inc(1);
    }
    let optimum = flat
        .runs
        .first()
        .and_then(|r| r.optimum)
        .map(|o| o as f64 * world.grid.resolution)
        .unwrap_or(f64::NAN);
    fig1_convergence(
        &out.join("fig1_convergence.png"),
        &flat.curves(world.grid.resolution),
        &hier.curves(world.grid.resolution),
        optimum,
    )
    .map_err(plot_err("fig1_convergence.png"))?;
    let (fs, hs, hbs) = (
        flat.steps_median(),
        hier.steps_median(),
        hier_block.steps_median(),
    );
    let (ft, ht, hbt) = (
        median(&flat.seconds),
        median(&hier.seconds),
        median(&hier_block.seconds),
    );
    Ok(json!({
        "flat": flat.json(),
        "hierarchical": hier.json(),
        "ratio_steps": ratio(fs, hs),
        "ratio_seconds": ratio(ft, ht),
        "seeds": seeds,
        "scenario": sc.site.name,
        "optimum_m": num(optimum),
        "upper_step_cost": cp.upper_step_cost,
        "params": serde_json::to_value(&cp).unwrap_or(Value::Null),
        "upper_step_as_block_cells": {
            "upper_step_cost": side,
            "note": "each upper-level block move is charged as the cell moves of one block side",
            "hierarchical": hier_block.json(),
            "ratio_steps": ratio(fs, hbs),
            "ratio_seconds": ratio(ft, hbt),
        },
        "figure": "fig1_convergence.png",
    }))
}

/// Whether consecutive cells of `p` are one action apart.
fn connected(world: &World, p: &CandidatePath) -> bool {
    let offs = world.connectivity.offsets();
    p.cells.windows(2).all(|w| {
        let d = [w[1].x - w[0].x, w[1].y - w[0].y, w[1].z - w[0].z];
        offs.contains(&d)
    })
}

fn paths_2d(sc: &Scenario, out: &Path) -> CliResult<Value> {
    let world = sc.world();
    let planned = plan_scenario(sc)?;
    let pl = &planned.planner;
    let set = pl.path_set();
    let astar = astar_length(&world, world.start_cell(), world.goal_cell());
    let lengths: Vec<f64> = set.paths().iter().map(|p| p.length).collect();
    let best = lengths.iter().copied().fold(f64::INFINITY, f64::min);
    let a = astar.unwrap_or(f64::NAN);
    let touches = set
        .paths()
        .iter()
        .any(|p| p.cells.iter().any(|c| world.is_obstacle(*c)));
    let start_c = world.start_cell();
    let goal_c = world.goal_cell();
    let ends_ok = set
        .paths()
        .iter()
        .all(|p| p.cells.first() == Some(&start_c) && p.cells.last() == Some(&goal_c));
    // Fig. 3: Q(x, y) at every cell centre.
    let g = &world.grid;
    let (nx, ny) = (g.shape[0], g.shape[1]);
    let mut values = Vec::with_capacity(nx * ny);
    for y in 0..ny {
        for x in 0..nx {
            values.push(pl.q_value(&g.center(hgq_core::Cell::new2(x as i32, y as i32))));
        }
    }
    fig3_q_field(
        &out.join("fig3_q_field.png"),
        nx,
        ny,
        g.resolution,
        &values,
        sc.site.goal,
    )
    .map_err(plot_err("fig3_q_field.png"))?;
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let qmax = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let qmin = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let argmax = values
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, _)| g.coords(&g.center(hgq_core::Cell::new2((i % nx) as i32, (i / nx) as i32))));
    Ok(json!({
        "scenario": sc.site.name,
        "reachable": planned.reachable,
        "reason": planned.reason,
        "count": set.len(),
        "lengths": lengths,
        "astar_length": num(a),
        "best_length": num(best),
        "best_ratio": ratio(best, a),
        "mean_ratio": ratio(lengths.iter().sum::<f64>() / lengths.len().max(1) as f64, a),
        "worst_ratio": ratio(lengths.iter().copied().fold(0.0, f64::max), a),
        "diversity_m": num(set.diversity()),
        "touches_obstacle": touches,
        "start_to_goal": ends_ok,
        "steps_are_one_action": set.paths().iter().all(|p| connected(&world, p)),
        "block_route": planned.json["block_route"].clone(),
        "stats": planned.json["stats"].clone(),
        "q_field": {"max": num(qmax), "min": num(qmin), "argmax": argmax},
        "figure": "fig3_q_field.png",
    }))
}

fn mission(
    sc: &Scenario,
    seed: u64,
    noise: bool,
    max_s: f64,
    pb: &ProgressBar,
) -> CliResult<MissionReport> {
    let cfg = mission_config(seed, noise, max_s);
    let msg = format!("mission {} seed {seed}", sc.site.name);
    run_mission(sc, &cfg, &mut |t, _| {
        pb.set_message(format!("{msg}: t {t:.0} s"))
    })
    .map_err(|e| CliError::failure(format!("{msg}: {e}")))
}

fn mission_summary(r: &MissionReport) -> Value {
    json!({
        "seed": r.seed,
        "reached_goal": r.reached_goal,
        "reason": r.reason,
        "new_obstacles": r.new_obstacles,
        "switches": r.switches,
        "relearns": r.relearns,
        "collisions": r.collisions,
        "min_clearance": num(r.min_clearance),
        "path_length": r.path_length,
        "mission_s": r.mission_s,
        "astar_length": r.astar_length.map(num),
    })
}

fn switching(sc: &Scenario, seeds: u64, pb: &ProgressBar, out: &Path) -> CliResult<Value> {
    let r = mission(sc, SWITCHING_SEED, true, MISSION_MAX_S, pb)?;
    pb.inc(1);
    let world = sc.world();
    let d = Fig2Data {
        grid: world.grid.clone(),
        blocks: sc.block_grid(),
        obstacles: world.obstacle_cells(),
        new_obstacles: r.new_obstacle_points.clone(),
        route: r.route.clone(),
        start: sc.site.start,
        goal: sc.site.goal,
        path_set: r.path_set.clone(),
        actual: r.trajectory.clone(),
        followed: r.followed.clone(),
        switches: r.switch_points.clone(),
    };
    fig2_paths(&out.join("fig2_paths.png"), &d).map_err(plot_err("fig2_paths.png"))?;
    let mut runs = vec![];
    for s in 1..=seeds {
        runs.push(mission(sc, s, true, MISSION_MAX_S, pb)?);
        pb.inc(1);
    }
    let mut v = mission_summary(&r);
    v["scenario"] = Value::from(sc.site.name.clone());
    v["followed_paths"] = Value::from(r.followed.len());
    v["path_set"] = Value::from(r.path_set.len());
    v["route"] = r.route.iter().map(|b| block_json(sc.dims(), b)).collect();
    v["over_seeds"] = json!({
        "seeds": format!("1..={seeds}"),
        "aggregate": aggregate_reports(&runs),
        "runs": runs.iter().map(mission_summary).collect::<Vec<_>>(),
    });
    v["figure"] = Value::from("fig2_paths.png");
    Ok(v)
}

fn three_d(
    names: &[&str],
    dir: &Option<PathBuf>,
    pb: &ProgressBar,
    out: &Path,
) -> CliResult<Value> {
    let mut items = vec![];
    let mut panels = vec![];
    for name in names {
        let sc = scenario(dir, name)?;
        pb.set_message(format!("plan {name}"));
        let world = sc.world();
        let planned = plan_scenario(&sc)?;
        let path = planned.planner.current().cloned();
        let reached = planned.reachable && path.is_some();
        let astar = astar_length(&world, world.start_cell(), world.goal_cell());
        let m = mission(&sc, SWITCHING_SEED, false, MISSION_3D_MAX_S, pb)?;
        pb.inc(1);
        // The paper's count (random obstacles as drawn, plus charted cells) and
        // the distinct cells blocked: fewer with `draw: positions` (MATLAB randi).
        let distinct = world.obstacle_count();
        let ro = sc.site.random_obstacles;
        let obstacles = distinct - sc.site.random_cells.len() + ro.count;
        let g = &world.grid;
        panels.push(Fig4Panel {
            // fig4 appends the path's length, or "goal unreachable".
            title: match astar {
                Some(a) if reached => {
                    format!("{obstacles} obstacles, {distinct} cells (A* {a:.1} m)")
                }
                _ => format!("{obstacles} obstacles, {distinct} cells"),
            },
            size: g.size,
            obstacles: world
                .obstacle_cells()
                .iter()
                .map(|c| g.center(*c))
                .collect(),
            path: path
                .as_ref()
                .filter(|_| reached)
                .map(|p| p.samples.to_vec()),
            start: sc.site.start,
            goal: sc.site.goal,
        });
        let mut v = json!({
            "scenario": sc.site.name,
            "obstacles": obstacles,
            "draw": ro.draw,
            "distinct_cells": distinct,
            "reachable": planned.reachable,
            "reached_goal": reached,
            // 0.0 (not null) when unreachable, so the keys keep their types; see "reachable".
            "path_length": path.as_ref().filter(|_| reached).map(|p| p.length).unwrap_or(0.0),
            "astar_length": astar.unwrap_or(0.0),
            "best_ratio": match (&path, astar) {
                (Some(p), Some(a)) if reached && a > 0.0 => num(p.length / a),
                _ => Value::Null,
            },
            "paths": planned.planner.path_set().len(),
            "diversity_m": num(planned.planner.path_set().diversity()),
            "actions": world.connectivity.len(),
            "block_route": planned.json["block_route"].clone(),
            "mission_noise_free": mission_summary(&m),
        });
        if let Some(r) = &planned.reason {
            v["reason"] = Value::from(r.clone());
        }
        items.push(v);
    }
    fig4_3d(&out.join("fig4_3d.png"), &panels).map_err(plot_err("fig4_3d.png"))?;
    Ok(Value::Array(items))
}

/// Runs `hgq reproduce`.
pub fn run(args: &ReproduceArgs) -> CliResult<()> {
    let seeds = args
        .seeds
        .unwrap_or(if args.quick { QUICK_SEEDS } else { 30 });
    // Scenario problems are usage errors; check them all before any long work.
    let p2 = scenario(&args.scenarios, "paper_2d")?;
    let names = ["paper_3d_300", "paper_3d_800"];
    for n in names {
        scenario(&args.scenarios, n)?;
    }
    std::fs::create_dir_all(&args.out).map_err(|e| {
        CliError::failure(format!(
            "creating output directory {}: {e}",
            args.out.display()
        ))
    })?;
    let t0 = Instant::now();
    // Work units: 2 per convergence seed, 1 + seeds missions, 2 3D items.
    let pb = bar(2 * seeds + 1 + seeds + 2, "reproduce");
    let conv = convergence(&p2, seeds, &pb, &args.out)?;
    pb.set_message("paths_2d");
    let paths = paths_2d(&p2, &args.out)?;
    let sw = switching(&p2, seeds, &pb, &args.out)?;
    let td = three_d(&names, &args.scenarios, &pb, &args.out)?;
    pb.finish_and_clear();
    let results = json!({
        "convergence": conv,
        "paths_2d": paths,
        "switching": sw,
        "three_d": td,
        "meta": {
            "hgq_version": env!("CARGO_PKG_VERSION"),
            "seeds": seeds,
            "quick": args.quick,
            "scenarios": match &args.scenarios {
                Some(d) => d.display().to_string(),
                None => "built-in copies of launch_scripts/scenarios".into(),
            },
            "switching_seed": SWITCHING_SEED,
            "elapsed_s": t0.elapsed().as_secs_f64(),
            "figures": ["fig1_convergence.png", "fig2_paths.png", "fig3_q_field.png", "fig4_3d.png"],
        },
    });
    let path = args.out.join("results.json");
    write_json(&path, &results)?;
    crate::common::print_stdout(&summary(&results, &args.out))
}

fn summary(r: &Value, out: &Path) -> String {
    let c = &r["convergence"];
    let p = &r["paths_2d"];
    let s = &r["switching"];
    let mut t = format!(
        "convergence ({} seeds): flat {} steps / {:.3} s, hierarchical {} steps / {:.3} s, ratio {:.2} (upper move = {} cells: ratio {:.2})\n",
        c["seeds"],
        c["flat"]["steps_median"],
        c["flat"]["seconds_median"].as_f64().unwrap_or(f64::NAN),
        c["hierarchical"]["steps_median"],
        c["hierarchical"]["seconds_median"].as_f64().unwrap_or(f64::NAN),
        c["ratio_steps"].as_f64().unwrap_or(f64::NAN),
        c["upper_step_as_block_cells"]["upper_step_cost"],
        c["upper_step_as_block_cells"]["ratio_steps"].as_f64().unwrap_or(f64::NAN),
    );
    t += &format!(
        "paths_2d: {} paths, best {:.2} m, A* {:.2} m, best ratio {:.3}, diversity {:.2} m, touches obstacle {}\n",
        p["count"],
        p["best_length"].as_f64().unwrap_or(f64::NAN),
        p["astar_length"].as_f64().unwrap_or(f64::NAN),
        p["best_ratio"].as_f64().unwrap_or(f64::NAN),
        p["diversity_m"].as_f64().unwrap_or(f64::NAN),
        p["touches_obstacle"],
    );
    t += &format!(
        "switching (seed {}): reached {}, new obstacles {}, switches {}, collisions {}, t {:.1} s; over seeds: success {:.2}, collisions {}\n",
        s["seed"],
        s["reached_goal"],
        s["new_obstacles"],
        s["switches"],
        s["collisions"],
        s["mission_s"].as_f64().unwrap_or(f64::NAN),
        s["over_seeds"]["aggregate"]["success_rate"].as_f64().unwrap_or(f64::NAN),
        s["over_seeds"]["aggregate"]["collisions_total"],
    );
    if let Some(items) = r["three_d"].as_array() {
        for i in items {
            t += &format!(
                "three_d {} obstacles ({} draw, {} distinct cells): reachable {}, path {:.2} m, A* {:.2} m\n",
                i["obstacles"],
                i["draw"].as_str().unwrap_or("?"),
                i["distinct_cells"],
                i["reachable"],
                i["path_length"].as_f64().unwrap_or(f64::NAN),
                i["astar_length"].as_f64().unwrap_or(f64::NAN),
            );
        }
    }
    t += &format!("wrote {}/results.json and the four figures", out.display());
    t
}
