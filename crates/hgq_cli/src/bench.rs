//! `hgq bench`: HGQ-learning against A*, D* Lite and flat Q-learning as maps grow.
//!
//! One run measures, side by side on the same worlds:
//!
//! - the initial plan: [`HgqPlanner::plan`] (upper level, every lower-level leg and
//!   all K paths) against one A* search and one D* Lite search (construction plus the
//!   first `compute`);
//! - path quality: the best and the mean HGQ path length over A*'s optimum, with the
//!   default `clearance_penalty` and with 0 (the penalty trades length for clearance
//!   next to obstacles), the number K of paths actually produced and the set's
//!   diversity;
//! - one switch: a new obstacle placed ON the followed path at 1/3 of its length,
//!   the vehicle 3 cells before it. [`HgqPlanner::switch_path`] (the stored-path
//!   switch, steps 8-9, the whole call) and, separately, [`HgqPlanner::relearn`]
//!   (steps 10-11) against an A* replan from scratch from the vehicle's cell and a
//!   D* Lite update (`move_start` + `set_obstacle` + `compute`) for the same
//!   obstacle. The switch and the D* Lite update change their state, so each repeat
//!   makes two fresh clones and times the call on both: the first call right after
//!   the clones ("after a clone": copying the planner's megabytes displaces the
//!   call's code and branch history from the caches), then the second, on the clone
//!   copied last ("warm": code, branch history and state in cache, as for A*'s
//!   repeated searches on one map, whose median is warm too). Ratios and targets
//!   compare the warm figures; the after-a-clone ones are reported beside them;
//! - flat against hierarchical Q-learning convergence (paper Fig. 1,
//!   [`hgq_core::convergence`]) in environment steps and seconds, within budgets:
//!   on paper_2d as `hgq reproduce` runs it (its 3 x 3 blocks, the paper's lower
//!   level) and on generated maps with the default blocks
//!   ([`hgq_core::blocks::default_counts`]) and the lookahead lower level for
//!   every size (also paper_2d once more), in two accountings (an upper-level
//!   block move as one step, and as the block side in cell moves), with a control
//!   (flat Q-learning from the lookahead's optimistic initial Q);
//! - the growth exponent of each cost against the number of cells (least squares
//!   of log cost against log cells over the 2D sizes; for convergence over the
//!   generated maps where most seeds converged).
//!
//! Maps: the paper's scenario (`paper_2d.yaml`, its own blocks), random 2D maps
//! (4-connected) and random 3D maps (the paper's 10 actions) with the default
//! blocks unless `blocks` fixes them, obstacle cells drawn independently with
//! the given density from a seeded generator; the start and goal corner cells are
//! kept free, and a seed whose goal cannot be reached is replaced by the next one
//! (counted as `resampled`). Wall time is measured with `std::time::Instant` around
//! each call only (world generation, cloning and checks are outside the timed
//! regions); sub-millisecond operations are repeated `repeats` times per seed (the
//! switch and the D* Lite update on fresh clones, two timed calls per repeat, see
//! above) and the median is kept. Tables give medians and 95th percentiles over
//! seeds.

use crate::cmd_reproduce::block_side_cells;
use hgq_core::astar::astar;
use hgq_core::blocks::{default_counts, planner_counts};
use hgq_core::convergence::{
    flat_convergence, hierarchical_convergence, ConvergenceParams, LowerLevel,
};
use hgq_core::dstar_lite::DStarLite;
use hgq_core::grid_search::reachable;
use hgq_core::stats::{median, median_sorted, percentile_sorted};
use hgq_core::{
    BlockGrid, Connectivity, Grid, HgqParams, HgqPlanner, ObstacleEstimate, PlanOutcome, Point,
    World,
};
use hgq_sim::Scenario;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::fmt::Write as _;
use std::time::Instant;

/// The paper's scenario, compiled in so the benchmark runs from any directory.
const PAPER_2D: &str = include_str!("../../../launch_scripts/scenarios/paper_2d.yaml");

/// What to run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchOpts {
    /// The quick preset's meaning: fewer seeds and small maps only.
    pub quick: bool,
    /// Seeds per (map size, density).
    pub seeds: usize,
    /// Seeds on the maps with more than `big_cells` cells (500 x 500, 50^3): they
    /// dominate the run time.
    pub big_seeds: usize,
    pub big_cells: usize,
    /// Sides of the square 2D maps, cells.
    pub sizes_2d: Vec<usize>,
    /// Sides of the cubic 3D maps, cells.
    pub sizes_3d: Vec<usize>,
    /// Obstacle densities (fraction of cells).
    pub densities: Vec<f64>,
    /// Upper-level blocks per axis of the generated maps; `None`: the planner's
    /// default ([`hgq_core::blocks::planner_counts`]).
    pub blocks: Option<usize>,
    /// Repeats per seed of the sub-millisecond operations (switch, D* Lite update,
    /// A* replan); the median is kept.
    pub repeats: usize,
    /// Convergence experiment: sides of the generated maps (besides paper_2d),
    /// seeds, density and the budgets (both learners).
    pub conv_sizes: Vec<usize>,
    pub conv_seeds: usize,
    pub conv_density: f64,
    pub conv_max_steps: u64,
    pub conv_max_episodes: usize,
    /// Blocks per axis of the hierarchical learner on the generated maps; `None`:
    /// the default ([`hgq_core::blocks::default_counts`], 3 x 3 up to 48 cells per
    /// axis, blocks of at most 16 cells beyond). With 3 x 3 blocks it converged on
    /// 2 of 10 seeds at 50 x 50 and on none from 100 x 100.
    pub conv_blocks: Option<usize>,
    /// The control (flat Q-learning from the lookahead's optimistic initial Q)
    /// runs on generated maps of at most this side, with this step budget (it
    /// locks onto a detour on 100 x 100 and would spend any budget).
    pub conv_control_max_side: usize,
    pub conv_control_max_steps: u64,
    /// Seeds of flat Q-learning on generated maps of more than `conv_big_cells`
    /// cells (200 x 200: about 25 s per seed).
    pub conv_flat_big_seeds: usize,
    pub conv_big_cells: usize,
}

impl Default for BenchOpts {
    fn default() -> Self {
        BenchOpts::full()
    }
}

impl BenchOpts {
    /// The full benchmark (20 seeds; 500 x 500 and 50^3 with `big_seeds`).
    pub fn full() -> BenchOpts {
        BenchOpts {
            quick: false,
            seeds: 20,
            big_seeds: 5,
            big_cells: 100_000,
            sizes_2d: vec![50, 100, 200, 500],
            sizes_3d: vec![20, 50],
            densities: vec![0.1, 0.2, 0.3],
            blocks: None,
            repeats: 5,
            conv_sizes: vec![20, 50, 100, 200],
            conv_seeds: 10,
            conv_density: 0.2,
            conv_max_steps: 1_000_000_000,
            conv_max_episodes: 1_000_000,
            conv_blocks: None,
            conv_control_max_side: 100,
            conv_control_max_steps: 100_000_000,
            conv_flat_big_seeds: 3,
            conv_big_cells: 10_000,
        }
    }

    /// `--quick`: 3 seeds, sizes up to 100 and 20^3 (convergence up to 100 x 100,
    /// budgets 50 M steps).
    pub fn quick() -> BenchOpts {
        BenchOpts {
            quick: true,
            seeds: 3,
            big_seeds: 3,
            sizes_2d: vec![50, 100],
            sizes_3d: vec![20],
            repeats: 3,
            conv_sizes: vec![20, 50, 100],
            conv_seeds: 3,
            conv_max_steps: 50_000_000,
            conv_control_max_side: 50,
            conv_control_max_steps: 50_000_000,
            ..BenchOpts::full()
        }
    }
}

/// Order statistics of one measured quantity over seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Summary {
    pub n: usize,
    pub median: f64,
    pub p95: f64,
    pub mean: f64,
    pub min: f64,
    pub max: f64,
}

impl Summary {
    /// Summary of the finite values of `v` (NaN fields when there are none).
    pub fn of(v: &[f64]) -> Summary {
        let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        if s.is_empty() {
            return Summary {
                n: 0,
                median: f64::NAN,
                p95: f64::NAN,
                mean: f64::NAN,
                min: f64::NAN,
                max: f64::NAN,
            };
        }
        s.sort_by(|a, b| a.total_cmp(b));
        let n = s.len();
        Summary {
            n,
            median: median_sorted(&s),
            p95: percentile_sorted(&s, 0.95),
            mean: s.iter().sum::<f64>() / n as f64,
            min: s[0],
            max: s[n - 1],
        }
    }
}

/// How the switching experiment's `switch_path` calls ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct SwitchCounts {
    /// Switched to a stored path.
    pub switched: usize,
    /// No stored path could be joined (relearn needed).
    pub no_stored_path: usize,
    /// The obstacle did not affect the current path (should not happen: it is on it).
    pub unaffected: usize,
    /// Seeds where no obstacle could be placed (path too short).
    pub skipped: usize,
}

/// One map configuration (size, density), over seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapResult {
    pub name: String,
    pub dims: usize,
    pub side: usize,
    pub cells: usize,
    pub density: f64,
    pub connectivity: String,
    pub blocks: Vec<usize>,
    /// Seeds measured.
    pub seeds: usize,
    /// Seeds replaced because the goal was unreachable.
    pub resampled: usize,
    /// Initial search / plan, ms.
    pub astar_ms: Summary,
    pub dstar_ms: Summary,
    pub hgq_plan_ms: Summary,
    /// HGQ plan with `clearance_penalty = 0`, ms.
    pub hgq_plan_nc_ms: Summary,
    /// Best / mean HGQ path length over A*'s optimum (default parameters).
    pub best_ratio: Summary,
    pub mean_ratio: Summary,
    /// The same with `clearance_penalty = 0`.
    pub best_ratio_nc: Summary,
    pub mean_ratio_nc: Summary,
    /// Paths in the set and its diversity (mean pairwise distance, m).
    pub paths: Summary,
    pub diversity_m: Summary,
    /// Lower-level sweeps and learning calls of one plan.
    pub sweeps: Summary,
    pub learn_calls: Summary,
    /// One switch (see the module documentation): `switch_path`, us (warm, and the
    /// first call after a clone); `relearn`, ms; A* from scratch, ms; D* Lite update,
    /// ms (warm, and the first call after a clone).
    pub switch_us: Summary,
    pub switch_cold_us: Summary,
    pub relearn_ms: Summary,
    pub astar_replan_ms: Summary,
    pub dstar_update_ms: Summary,
    pub dstar_update_cold_ms: Summary,
    /// Length of the path switched to (from the vehicle) over A*'s replan.
    pub switch_ratio: Summary,
    pub switch_counts: SwitchCounts,
}

/// Flat against hierarchical convergence on one map, over seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvResult {
    pub name: String,
    /// A generated map (the growth series), not paper_2d.
    pub generated: bool,
    pub cells: usize,
    pub blocks: Vec<usize>,
    /// The hierarchical learner's lower level ("block" or "lookahead").
    pub lower: String,
    pub seeds: usize,
    /// Seeds of the flat learner (fewer on big maps).
    pub flat_seeds: usize,
    /// Flat learner not run (a smaller map already exhausted its budget).
    pub flat_skipped: bool,
    pub flat_converged: usize,
    pub hier_converged: usize,
    /// Medians of environment steps (non-converged runs count with every step spent:
    /// a lower bound) and of wall seconds.
    pub flat_steps: f64,
    pub hier_steps: f64,
    pub flat_s: f64,
    pub hier_s: f64,
    /// flat / hierarchical medians; a lower bound when flat did not converge.
    pub ratio_steps: f64,
    pub ratio_s: f64,
    /// Median of the hierarchical runs' upper-level steps (one per block move,
    /// included in `hier_steps`).
    pub hier_upper_steps: f64,
    /// The block side in cells (rounded mean over the axes): what one block move
    /// stands for in cell moves.
    pub block_side: u64,
    /// The hierarchical runs again with each block move charged as `block_side`
    /// steps: converged runs, median steps, flat / hierarchical.
    pub hier_block_converged: usize,
    pub hier_steps_block: f64,
    pub ratio_steps_block: f64,
    /// Median over converged hierarchical runs of the path's moves over the BFS
    /// optimum.
    pub hier_path_ratio: f64,
    /// The control: flat Q-learning from the lookahead's optimistic initial Q
    /// (`flat_open_space_init`); not run: `control_run == false`.
    pub control_run: bool,
    pub control_converged: usize,
    pub control_steps: f64,
    /// control / hierarchical medians.
    pub control_ratio_steps: f64,
    pub control_budget_steps: u64,
    pub budget_steps: u64,
}

/// A least-squares growth exponent: cost ~ cells^exponent.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Exponent {
    pub metric: String,
    pub density: f64,
    pub exponent: f64,
    /// Number of (cells, median cost) points fitted.
    pub points: usize,
}

/// A target of the issue, with the measured figure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Target {
    pub target: String,
    pub measured: String,
    pub met: bool,
}

/// Everything one run measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    pub opts: BenchOpts,
    pub paper_2d: Option<MapResult>,
    pub maps: Vec<MapResult>,
    pub convergence: Vec<ConvResult>,
    pub exponents: Vec<Exponent>,
    pub targets: Vec<Target>,
    pub notes: Vec<String>,
    pub total_s: f64,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// A random map: `side` cells per axis, each cell an obstacle with probability
/// `density`, the start (cell 1 on every axis) and goal (side - 2) kept free.
pub fn random_world(dims: usize, side: usize, density: f64, seed: u64) -> World {
    let grid = if dims == 3 {
        Grid::cells3(side, side, side)
    } else {
        Grid::cells2(side, side)
    };
    let z = if dims == 3 { 1.5 } else { 0.0 };
    let zg = if dims == 3 { side as f64 - 1.5 } else { 0.0 };
    let start = Point::new(1.5, 1.5, z);
    let goal = Point::new(side as f64 - 1.5, side as f64 - 1.5, zg);
    let mut w = World::new(grid, start, goal);
    w.connectivity = Connectivity::default_for(dims);
    let mut rng = ChaCha8Rng::seed_from_u64(
        seed ^ ((side as u64) << 32) ^ (((density * 1000.0) as u64) << 48) ^ ((dims as u64) << 60),
    );
    for c in w.grid.cells().collect::<Vec<_>>() {
        if rng.gen::<f64>() < density {
            w.set_obstacle(c, true);
        }
    }
    let (s, g) = (w.start_cell(), w.goal_cell());
    w.set_obstacle(s, false);
    w.set_obstacle(g, false);
    w
}

/// A median picked from a map result.
type Metric = fn(&MapResult) -> f64;
/// A figure picked from a convergence result, or a condition on it.
type Metric2 = fn(&ConvResult) -> f64;
type Cond = fn(&ConvResult) -> bool;

/// Per-seed measurements of one world.
#[derive(Debug, Default, Clone)]
struct SeedRun {
    astar_ms: f64,
    dstar_ms: f64,
    plan_ms: f64,
    plan_nc_ms: f64,
    best_ratio: f64,
    mean_ratio: f64,
    best_ratio_nc: f64,
    mean_ratio_nc: f64,
    paths: f64,
    diversity: f64,
    sweeps: f64,
    learn_calls: f64,
    switch_us: f64,
    switch_cold_us: f64,
    relearn_ms: f64,
    astar_replan_ms: f64,
    dstar_update_ms: f64,
    dstar_update_cold_ms: f64,
    switch_ratio: f64,
}

enum SwitchEnd {
    Switched,
    NoStored,
    Unaffected,
    Skipped,
}

fn plan_once(
    w: &World,
    blocks: &[usize],
    params: HgqParams,
    opt: f64,
) -> Option<(HgqPlanner, f64, f64, f64)> {
    let mut pl = HgqPlanner::new(w.clone(), blocks, params).ok()?;
    let t = Instant::now();
    let out = pl.plan(w.start, w.goal).ok()?;
    let dt = ms(t);
    if !matches!(out, PlanOutcome::Reachable { .. }) {
        return None;
    }
    let set = pl.path_set();
    let best = set.best()?.length / opt;
    let mean = set.paths().iter().map(|p| p.length).sum::<f64>() / set.len() as f64 / opt;
    Some((pl, dt, best, mean))
}

fn measure_world(w: &World, blocks: &[usize], repeats: usize) -> Option<(SeedRun, SwitchEnd)> {
    let (sc, gc) = (w.start_cell(), w.goal_cell());
    let mut r = SeedRun::default();

    let t = Instant::now();
    let a = astar(w, sc, gc);
    r.astar_ms = ms(t);
    let opt = a?.length;

    let t = Instant::now();
    let mut ds = DStarLite::new(w.clone(), sc, gc);
    ds.compute()?;
    r.dstar_ms = ms(t);

    let (pl, dt, best, mean) = plan_once(w, blocks, HgqParams::default(), opt)?;
    r.plan_ms = dt;
    r.best_ratio = best;
    r.mean_ratio = mean;
    r.paths = pl.path_set().len() as f64;
    r.diversity = pl.path_set().diversity();
    r.sweeps = pl.stats().sweeps as f64;
    r.learn_calls = pl.stats().learn_calls as f64;
    let nc = HgqParams {
        clearance_penalty: 0.0,
        ..Default::default()
    };
    if let Some((_, dt, best, mean)) = plan_once(w, blocks, nc, opt) {
        r.plan_nc_ms = dt;
        r.best_ratio_nc = best;
        r.mean_ratio_nc = mean;
    } else {
        r.plan_nc_ms = f64::NAN;
        r.best_ratio_nc = f64::NAN;
        r.mean_ratio_nc = f64::NAN;
    }

    // The switch: obstacle on the followed path at 1/3, vehicle 3 cells before it.
    let nan = |r: &mut SeedRun| {
        r.switch_us = f64::NAN;
        r.switch_cold_us = f64::NAN;
        r.relearn_ms = f64::NAN;
        r.astar_replan_ms = f64::NAN;
        r.dstar_update_ms = f64::NAN;
        r.dstar_update_cold_ms = f64::NAN;
        r.switch_ratio = f64::NAN;
    };
    let cur = pl.current()?.clone();
    let len = cur.cells.len();
    let oi = len / 3;
    if len < 8 || oi < 4 {
        nan(&mut r);
        return Some((r, SwitchEnd::Skipped));
    }
    let vi = oi - 3;
    let (oc, vc) = (cur.cells[oi], cur.cells[vi]);
    if oc == gc || oc == sc {
        nan(&mut r);
        return Some((r, SwitchEnd::Skipped));
    }
    let pos = cur.samples[vi];
    let ob = ObstacleEstimate::exact(cur.samples[oi]);
    let mut w2 = w.clone();
    w2.set_obstacle(oc, true);

    let mut sw = Vec::new();
    let mut sw_cold = Vec::new();
    let mut after = None;
    let mut choice = None;
    for _ in 0..repeats.max(1) {
        // The whole `switch_path` call, on two fresh clones: right after them, then
        // again (warm) on the second, copied last.
        let mut p1 = pl.clone();
        let mut p2 = pl.clone();
        let t = Instant::now();
        let first = p1.switch_path(&ob, &pos);
        sw_cold.push(t.elapsed().as_secs_f64() * 1e6);
        let t = Instant::now();
        let ch = p2.switch_path(&ob, &pos);
        sw.push(t.elapsed().as_secs_f64() * 1e6);
        debug_assert_eq!(first, ch);
        choice = Some(ch);
        after = Some(p2);
    }
    r.switch_us = median(&sw);
    r.switch_cold_us = median(&sw_cold);
    let mut p2 = after?;
    let ch = choice?;
    let switched_len = p2.current().map(|p| p.length);
    let t = Instant::now();
    let _ = p2.relearn(&pos);
    r.relearn_ms = ms(t);

    let mut ar = Vec::new();
    let mut replan_len = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let p = astar(&w2, vc, gc);
        ar.push(ms(t));
        replan_len = p.map(|p| p.length);
    }
    r.astar_replan_ms = median(&ar);

    let mut du = Vec::new();
    let mut du_cold = Vec::new();
    for _ in 0..repeats.max(1) {
        // As the switch: right after two fresh clones, then again (warm).
        let mut d1 = ds.clone();
        let mut d2 = ds.clone();
        for (d, out) in [(&mut d1, &mut du_cold), (&mut d2, &mut du)] {
            let t = Instant::now();
            d.move_start(vc);
            d.set_obstacle(oc, true);
            let _ = d.compute();
            out.push(ms(t));
        }
    }
    r.dstar_update_ms = median(&du);
    r.dstar_update_cold_ms = median(&du_cold);
    r.switch_ratio = match (switched_len, replan_len) {
        (Some(a), Some(b)) if b > 0.0 && ch.to_id.is_some() => a / b,
        _ => f64::NAN,
    };
    let end = if !ch.affected {
        SwitchEnd::Unaffected
    } else if ch.to_id.is_some() {
        SwitchEnd::Switched
    } else {
        SwitchEnd::NoStored
    };
    Some((r, end))
}

fn summarise(
    name: String,
    w0: &World,
    side: usize,
    density: f64,
    blocks: Vec<usize>,
    runs: &[(SeedRun, SwitchEnd)],
    resampled: usize,
) -> MapResult {
    let col =
        |f: fn(&SeedRun) -> f64| Summary::of(&runs.iter().map(|(r, _)| f(r)).collect::<Vec<_>>());
    let mut counts = SwitchCounts::default();
    for (_, e) in runs {
        match e {
            SwitchEnd::Switched => counts.switched += 1,
            SwitchEnd::NoStored => counts.no_stored_path += 1,
            SwitchEnd::Unaffected => counts.unaffected += 1,
            SwitchEnd::Skipped => counts.skipped += 1,
        }
    }
    MapResult {
        name,
        dims: w0.grid.dims,
        side,
        cells: w0.grid.len(),
        density,
        connectivity: format!("{:?}", w0.connectivity),
        blocks,
        seeds: runs.len(),
        resampled,
        astar_ms: col(|r| r.astar_ms),
        dstar_ms: col(|r| r.dstar_ms),
        hgq_plan_ms: col(|r| r.plan_ms),
        hgq_plan_nc_ms: col(|r| r.plan_nc_ms),
        best_ratio: col(|r| r.best_ratio),
        mean_ratio: col(|r| r.mean_ratio),
        best_ratio_nc: col(|r| r.best_ratio_nc),
        mean_ratio_nc: col(|r| r.mean_ratio_nc),
        paths: col(|r| r.paths),
        diversity_m: col(|r| r.diversity),
        sweeps: col(|r| r.sweeps),
        learn_calls: col(|r| r.learn_calls),
        switch_us: col(|r| r.switch_us),
        switch_cold_us: col(|r| r.switch_cold_us),
        relearn_ms: col(|r| r.relearn_ms),
        astar_replan_ms: col(|r| r.astar_replan_ms),
        dstar_update_ms: col(|r| r.dstar_update_ms),
        dstar_update_cold_ms: col(|r| r.dstar_update_cold_ms),
        switch_ratio: col(|r| r.switch_ratio),
        switch_counts: counts,
    }
}

fn map_name(dims: usize, side: usize) -> String {
    if dims == 3 {
        format!("{side}^3")
    } else {
        format!("{side}x{side}")
    }
}

/// Least-squares slope of `ln y` against `ln x` (NaN with fewer than 2 points).
pub fn fit_exponent(points: &[(f64, f64)]) -> f64 {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if p.len() < 2 {
        return f64::NAN;
    }
    let n = p.len() as f64;
    let mx = p.iter().map(|a| a.0).sum::<f64>() / n;
    let my = p.iter().map(|a| a.1).sum::<f64>() / n;
    let sxy: f64 = p.iter().map(|a| (a.0 - mx) * (a.1 - my)).sum();
    let sxx: f64 = p.iter().map(|a| (a.0 - mx) * (a.0 - mx)).sum();
    sxy / sxx
}

/// What to run on one convergence map.
struct ConvJob<'a> {
    name: String,
    generated: bool,
    world: &'a World,
    blocks: Vec<usize>,
    cp: ConvergenceParams,
    seeds: usize,
    flat_seeds: usize,
    run_flat: bool,
    run_control: bool,
    control_max_steps: u64,
}

fn conv_run(job: ConvJob) -> ConvResult {
    let ConvJob {
        name,
        generated,
        world: w,
        blocks,
        cp,
        seeds,
        flat_seeds,
        run_flat,
        run_control,
        control_max_steps,
    } = job;
    let side = block_side_cells(w, &blocks);
    let cp_block = ConvergenceParams {
        upper_step_cost: side,
        ..cp.clone()
    };
    let cp_control = ConvergenceParams {
        flat_open_space_init: true,
        max_steps: control_max_steps,
        ..cp.clone()
    };
    let (mut fs, mut ft, mut hs, mut ht) = (vec![], vec![], vec![], vec![]);
    let (mut hu, mut hb, mut hp, mut cs) = (vec![], vec![], vec![], vec![]);
    let (mut fc, mut hc, mut hbc, mut cc) = (0, 0, 0, 0);
    let lower = BlockGrid::new(&w.grid, &blocks)
        .map(|bg| cp.lower.resolve(&bg))
        .unwrap_or(cp.lower);
    for s in 0..seeds as u64 {
        if run_flat && s < flat_seeds as u64 {
            let t = Instant::now();
            let f = flat_convergence(w, &cp, s);
            ft.push(t.elapsed().as_secs_f64());
            fs.push(f.steps as f64);
            fc += usize::from(f.converged);
        }
        if run_control {
            let f = flat_convergence(w, &cp_control, s);
            cs.push(f.steps as f64);
            cc += usize::from(f.converged);
        }
        let t = Instant::now();
        if let Ok(h) = hierarchical_convergence(w, &blocks, &cp, s) {
            ht.push(t.elapsed().as_secs_f64());
            hs.push(h.steps as f64);
            hu.push(h.upper_steps as f64);
            hc += usize::from(h.converged);
            if let (true, Some(p), Some(o)) = (h.converged, &h.path, h.optimum) {
                hp.push((p.len() - 1) as f64 / o.max(1) as f64);
            }
        }
        if let Ok(h) = hierarchical_convergence(w, &blocks, &cp_block, s) {
            hb.push(h.steps as f64);
            hbc += usize::from(h.converged);
        }
    }
    let (flat_steps, flat_s) = if run_flat {
        (median(&fs), median(&ft))
    } else {
        (f64::NAN, f64::NAN)
    };
    let (hier_steps, hier_s) = (median(&hs), median(&ht));
    let hier_steps_block = median(&hb);
    let control_steps = if run_control { median(&cs) } else { f64::NAN };
    ConvResult {
        name,
        generated,
        cells: w.grid.len(),
        blocks,
        lower: format!("{lower:?}").to_lowercase(),
        seeds,
        flat_seeds: if run_flat { flat_seeds.min(seeds) } else { 0 },
        flat_skipped: !run_flat,
        flat_converged: fc,
        hier_converged: hc,
        flat_steps,
        hier_steps,
        flat_s,
        hier_s,
        ratio_steps: flat_steps / hier_steps,
        ratio_s: flat_s / hier_s,
        hier_upper_steps: median(&hu),
        block_side: side,
        hier_block_converged: hbc,
        hier_steps_block,
        ratio_steps_block: flat_steps / hier_steps_block,
        hier_path_ratio: median(&hp),
        control_run: run_control,
        control_converged: cc,
        control_steps,
        control_ratio_steps: control_steps / hier_steps,
        control_budget_steps: control_max_steps,
        budget_steps: cp.max_steps,
    }
}

/// Runs the benchmark. `progress(stage, done, total)` is called before each unit of
/// work (one map configuration or one convergence map).
pub fn run(opts: &BenchOpts, progress: &mut dyn FnMut(&str, u64, u64)) -> BenchReport {
    let t0 = Instant::now();
    let mut configs: Vec<(usize, usize, f64)> = Vec::new();
    for &n in &opts.sizes_2d {
        for &d in &opts.densities {
            configs.push((2, n, d));
        }
    }
    for &n in &opts.sizes_3d {
        for &d in &opts.densities {
            configs.push((3, n, d));
        }
    }
    let total = (configs.len() + 1 + opts.conv_sizes.len() + 2) as u64;
    let mut done = 0u64;
    let mut notes = Vec::new();

    // paper_2d: one world (its seeds are the planner's; timings repeat).
    progress("paper_2d", done, total);
    let sc = Scenario::from_yaml_str(PAPER_2D).expect("paper_2d.yaml parses");
    let pw = sc.world();
    let paper_runs: Vec<(SeedRun, SwitchEnd)> = (0..opts.seeds)
        .filter_map(|_| measure_world(&pw, &sc.site.blocks, opts.repeats))
        .collect();
    let paper = summarise(
        "paper_2d".into(),
        &pw,
        20,
        pw.obstacle_count() as f64 / pw.grid.len() as f64,
        sc.site.blocks.clone(),
        &paper_runs,
        0,
    );
    done += 1;

    let mut maps = Vec::new();
    for (dims, side, density) in configs {
        let name = map_name(dims, side);
        progress(&format!("{name} {:.0}%", density * 100.0), done, total);
        let cells = side.pow(dims as u32);
        let seeds = if cells > opts.big_cells {
            opts.big_seeds.min(opts.seeds)
        } else {
            opts.seeds
        };
        let blocks = match opts.blocks {
            Some(b) => vec![b.max(1); dims],
            None => planner_counts(&vec![side; dims]),
        };
        let mut runs = Vec::new();
        let mut resampled = 0;
        let mut seed = 0u64;
        let mut w0 = None;
        while runs.len() < seeds && seed < 10 * seeds as u64 + 100 {
            let w = random_world(dims, side, density, seed);
            seed += 1;
            if !reachable(&w, w.start_cell(), w.goal_cell()) {
                resampled += 1;
                continue;
            }
            if let Some(r) = measure_world(&w, &blocks, opts.repeats) {
                runs.push(r);
            }
            w0.get_or_insert(w);
        }
        let Some(w0) = w0 else {
            notes.push(format!(
                "{name} at {:.0}%: no reachable seed found",
                density * 100.0
            ));
            done += 1;
            continue;
        };
        maps.push(summarise(
            name, &w0, side, density, blocks, &runs, resampled,
        ));
        done += 1;
    }

    // Convergence.
    let mut convergence = Vec::new();
    let cp = ConvergenceParams {
        max_steps: opts.conv_max_steps,
        max_episodes: opts.conv_max_episodes,
        ..Default::default()
    };
    let look = ConvergenceParams {
        lower: LowerLevel::Lookahead,
        ..cp.clone()
    };
    // paper_2d as `hgq reproduce` runs it (3 x 3: the paper's lower level), then
    // with the lookahead lower level of the generated series.
    for (label, p) in [("paper_2d", &cp), ("paper_2d, lookahead", &look)] {
        progress(&format!("convergence {label}"), done, total);
        convergence.push(conv_run(ConvJob {
            name: label.into(),
            generated: false,
            world: &pw,
            blocks: sc.site.blocks.clone(),
            cp: p.clone(),
            seeds: opts.conv_seeds,
            flat_seeds: opts.conv_seeds,
            run_flat: true,
            run_control: true,
            control_max_steps: opts.conv_control_max_steps,
        }));
        done += 1;
    }
    let mut flat_ok = true;
    for &n in &opts.conv_sizes {
        let name = map_name(2, n);
        progress(&format!("convergence {name}"), done, total);
        let mut seed = 0;
        let w = loop {
            let w = random_world(2, n, opts.conv_density, seed);
            if reachable(&w, w.start_cell(), w.goal_cell()) {
                break w;
            }
            seed += 1;
        };
        let blocks = match opts.conv_blocks {
            Some(b) => vec![b.max(1); 2],
            None => default_counts(&[n, n]),
        };
        let r = conv_run(ConvJob {
            name: format!("{name} {:.0}%", opts.conv_density * 100.0),
            generated: true,
            world: &w,
            blocks,
            cp: look.clone(),
            seeds: opts.conv_seeds,
            flat_seeds: if n * n > opts.conv_big_cells {
                opts.conv_flat_big_seeds.max(1)
            } else {
                opts.conv_seeds
            },
            run_flat: flat_ok,
            run_control: n <= opts.conv_control_max_side,
            control_max_steps: opts.conv_control_max_steps,
        });
        if r.flat_converged == 0 && !r.flat_skipped {
            flat_ok = false;
        }
        convergence.push(r);
        done += 1;
    }
    progress("done", done, total);

    // Growth exponents over the 2D sizes.
    let metrics: [(&str, Metric); 9] = [
        ("A* initial", |m| m.astar_ms.median),
        ("D* Lite initial", |m| m.dstar_ms.median),
        ("HGQ plan", |m| m.hgq_plan_ms.median),
        ("HGQ switch_path", |m| m.switch_us.median),
        ("HGQ switch_path, after a clone", |m| {
            m.switch_cold_us.median
        }),
        ("HGQ relearn", |m| m.relearn_ms.median),
        ("A* replan", |m| m.astar_replan_ms.median),
        ("D* Lite update", |m| m.dstar_update_ms.median),
        ("HGQ best/A*", |m| m.best_ratio.median),
    ];
    let mut exponents = Vec::new();
    for &d in &opts.densities {
        for (metric, f) in metrics {
            let pts: Vec<(f64, f64)> = maps
                .iter()
                .filter(|m| m.dims == 2 && (m.density - d).abs() < 1e-9)
                .map(|m| (m.cells as f64, f(m)))
                .collect();
            exponents.push(Exponent {
                metric: metric.into(),
                density: d,
                exponent: fit_exponent(&pts),
                points: pts.len(),
            });
        }
    }
    // Convergence: the generated maps where most seeds converged.
    let conv_fits: [(&str, Metric2, Cond); 4] = [
        (
            "flat Q steps to converge",
            |c| c.flat_steps,
            |c| !c.flat_skipped && c.flat_converged * 2 > c.flat_seeds,
        ),
        (
            "hierarchical Q steps to converge",
            |c| c.hier_steps,
            |c| c.hier_converged * 2 > c.seeds,
        ),
        (
            "hierarchical Q steps to converge, block move = block side",
            |c| c.hier_steps_block,
            |c| c.hier_block_converged * 2 > c.seeds,
        ),
        (
            "flat Q steps to converge, open-space initial Q (control)",
            |c| c.control_steps,
            |c| c.control_run && c.control_converged * 2 > c.seeds,
        ),
    ];
    for (metric, f, ok) in conv_fits {
        let pts: Vec<(f64, f64)> = convergence
            .iter()
            .filter(|c| c.generated && ok(c))
            .map(|c| (c.cells as f64, f(c)))
            .collect();
        exponents.push(Exponent {
            metric: metric.into(),
            density: opts.conv_density,
            exponent: fit_exponent(&pts),
            points: pts.len(),
        });
    }

    let targets = targets(&paper, &maps, &convergence);
    notes.push(
        "gamma = 0.5: a value R * gamma^d underflows f64 after ~1075 steps and stops being \
         comparable with an obstacle Gaussian's tail long before; the planner learns one \
         sub-goal leg per (sub-)block of at most leg_max_cells = 100 cells per side, so every \
         leg's values stay within gamma^(2 * 100 + spread). The best/A* ratios on 500x500 and \
         50^3 show the method still finds near-optimal paths there."
            .into(),
    );
    notes.push(format!(
        "Maps with more than {} cells ran {} seeds (the others {}).",
        opts.big_cells,
        opts.big_seeds.min(opts.seeds),
        opts.seeds
    ));
    notes.push(format!(
        "Blocks of the generated maps: {}. Convergence: learner seeds 0..{} on one map per \
         size (the first generator seed from 0 whose goal is reachable); the lookahead \
         lower level was designed on generator seeds 0, 10 and 20 with learner seeds 0-2 \
         at 50x50 to 200x200.",
        match opts.blocks {
            Some(b) => format!("{b} per axis"),
            None => "the planner's default, hgq_core::blocks::planner_counts (3 per axis); \
                     the convergence series: hgq_core::blocks::default_counts"
                .into(),
        },
        opts.conv_seeds
    ));
    if !flat_ok {
        notes.push(
            "Flat Q-learning did not converge within its budget on a generated map; larger \
             maps were not run for it (\"> budget\")."
                .into(),
        );
    }
    BenchReport {
        opts: opts.clone(),
        paper_2d: Some(paper),
        maps,
        convergence,
        exponents,
        targets,
        notes,
        total_s: t0.elapsed().as_secs_f64(),
    }
}

fn targets(paper: &MapResult, maps: &[MapResult], conv: &[ConvResult]) -> Vec<Target> {
    let mut t = Vec::new();
    let at200: Vec<&MapResult> = maps
        .iter()
        .filter(|m| m.dims == 2 && m.side == 200)
        .collect();
    if at200.is_empty() {
        t.push(Target {
            target: "200x200 targets".into(),
            measured: "not run (--quick)".into(),
            met: false,
        });
    }
    for m in &at200 {
        let d = m.density * 100.0;
        let speed = m.astar_replan_ms.median * 1e3 / m.switch_us.median;
        let cold = m.astar_replan_ms.median * 1e3 / m.switch_cold_us.median;
        t.push(Target {
            target: format!("switch >= 100x faster than A* replan, 200x200 {d:.0}%"),
            measured: format!(
                "{speed:.0}x (switch {:.1} us, A* {:.2} ms; first call after a clone {:.1} us, {cold:.0}x)",
                m.switch_us.median, m.astar_replan_ms.median, m.switch_cold_us.median
            ),
            met: speed >= 100.0,
        });
        let dsp = m.dstar_update_ms.median * 1e3 / m.switch_us.median;
        let dcold = m.dstar_update_cold_ms.median / m.switch_cold_us.median * 1e3;
        t.push(Target {
            target: format!("switch faster than D* Lite update, 200x200 {d:.0}%"),
            measured: format!(
                "{dsp:.1}x (switch {:.1} us, D* Lite {:.1} us; after a clone {:.1} vs {:.1} us, {dcold:.1}x)",
                m.switch_us.median,
                m.dstar_update_ms.median * 1e3,
                m.switch_cold_us.median,
                m.dstar_update_cold_ms.median * 1e3
            ),
            met: dsp > 1.0,
        });
        t.push(Target {
            target: format!("HGQ initial plan < 100 ms, 200x200 {d:.0}%"),
            measured: format!(
                "median {:.1} ms, p95 {:.1} ms",
                m.hgq_plan_ms.median, m.hgq_plan_ms.p95
            ),
            met: m.hgq_plan_ms.median < 100.0,
        });
    }
    let all: Vec<&MapResult> = std::iter::once(paper).chain(maps.iter()).collect();
    let worst = |f: fn(&MapResult) -> f64| {
        all.iter()
            .map(|m| (f(m), m.name.clone(), m.density))
            .filter(|x| x.0.is_finite())
            .fold((f64::NEG_INFINITY, String::new(), 0.0), |a, b| {
                if b.0 > a.0 {
                    b
                } else {
                    a
                }
            })
    };
    for (label, f) in [
        (
            "clearance_penalty 0",
            (|m: &MapResult| m.best_ratio_nc.mean) as fn(&MapResult) -> f64,
        ),
        ("default clearance_penalty 1.0", |m: &MapResult| {
            m.best_ratio.mean
        }),
    ] {
        let (v, name, d) = worst(f);
        t.push(Target {
            target: format!("best HGQ path <= 1.05x A* ({label}), every map, mean over seeds"),
            measured: format!("worst {v:.3} ({name} {:.0}%)", d * 100.0),
            met: v <= 1.05,
        });
    }
    if let Some(c) = conv.first() {
        t.push(Target {
            target: "flat / hierarchical convergence >= 5x at paper_2d".into(),
            measured: format!(
                "{:.1}x steps, {:.1}x seconds ({} / {} flat, {} / {} hierarchical converged)",
                c.ratio_steps, c.ratio_s, c.flat_converged, c.seeds, c.hier_converged, c.seeds
            ),
            met: c.ratio_steps >= 5.0,
        });
    }
    let generated: Vec<&ConvResult> = conv.iter().filter(|c| c.generated).collect();
    let all_seeds = |label: &str, sides: &[&str], hier: bool| {
        let rows: Vec<&&ConvResult> = generated
            .iter()
            .filter(|c| sides.iter().any(|s| c.name.starts_with(s)))
            .collect();
        let measured: Vec<String> = rows
            .iter()
            .map(|c| {
                let (k, n, run) = if hier {
                    (c.hier_converged, c.seeds, true)
                } else {
                    (c.flat_converged, c.flat_seeds, !c.flat_skipped)
                };
                if run {
                    format!("{}: {k} / {n}", c.name)
                } else {
                    format!("{}: not run", c.name)
                }
            })
            .collect();
        let met = rows.len() == sides.len()
            && rows.iter().all(|c| {
                if hier {
                    c.hier_converged == c.seeds
                } else {
                    !c.flat_skipped && c.flat_converged == c.flat_seeds
                }
            });
        Target {
            target: label.into(),
            measured: if measured.is_empty() {
                "not run".into()
            } else {
                measured.join(", ")
            },
            met,
        }
    };
    t.push(all_seeds(
        "hierarchical Q-learning converges on every seed, 100x100 and 200x200",
        &["100x100", "200x200"],
        true,
    ));
    t.push(all_seeds(
        "flat Q-learning converges on every seed, 50x50 and 100x100",
        &["50x50", "100x100"],
        false,
    ));
    // A ratio counts only where the hierarchical learner converged on most seeds
    // (otherwise both are lower bounds and their quotient means nothing); a flat
    // learner over its budget gives a lower bound, which may only grow.
    for (label, ratio, hier_ok) in [
        (
            "flat / hierarchical ratio grows with the map (generated maps)",
            (|c: &ConvResult| c.ratio_steps) as fn(&ConvResult) -> f64,
            (|c: &ConvResult| c.hier_converged * 2 > c.seeds) as fn(&ConvResult) -> bool,
        ),
        (
            "the same, a block move charged as the block side in cells",
            |c: &ConvResult| c.ratio_steps_block,
            |c: &ConvResult| c.hier_block_converged * 2 > c.seeds,
        ),
    ] {
        let ratios: Vec<String> = generated
            .iter()
            .map(|c| {
                let lb = if c.flat_converged * 2 <= c.flat_seeds {
                    "> "
                } else {
                    ""
                };
                if c.flat_skipped {
                    format!("{}: > budget", c.name)
                } else {
                    format!("{}: {lb}{:.1}x", c.name, ratio(c))
                }
            })
            .collect();
        let growing = generated
            .windows(2)
            .all(|w| hier_ok(w[1]) && (w[1].flat_skipped || ratio(w[1]) >= ratio(w[0])));
        t.push(Target {
            target: label.into(),
            measured: ratios.join(", "),
            met: growing && generated.len() > 1,
        });
    }
    t
}

fn f(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "-".into()
    }
}

fn mp(s: &Summary, digits: usize) -> String {
    format!("{} / {}", f(s.median, digits), f(s.p95, digits))
}

/// The report as markdown tables.
pub fn print_tables(r: &BenchReport) -> String {
    let mut o = String::new();
    let all: Vec<&MapResult> = r.paper_2d.iter().chain(r.maps.iter()).collect();
    let _ = writeln!(
        o,
        "### Initial plan (ms, median / p95 over seeds)\n\n\
         | map | obstacles | seeds (resampled) | A* | D* Lite | HGQ plan | HGQ plan, clearance 0 | HGQ / A* time |\n\
         |---|---|---|---|---|---|---|---|"
    );
    for m in &all {
        let _ = writeln!(
            o,
            "| {} | {:.0}% | {} ({}) | {} | {} | {} | {} | {:.0}x |",
            m.name,
            m.density * 100.0,
            m.seeds,
            m.resampled,
            mp(&m.astar_ms, 3),
            mp(&m.dstar_ms, 3),
            mp(&m.hgq_plan_ms, 1),
            mp(&m.hgq_plan_nc_ms, 1),
            m.hgq_plan_ms.median / m.astar_ms.median
        );
    }
    let _ = writeln!(
        o,
        "\n### Path quality (HGQ length / A* optimum; median / p95 over seeds, mean in brackets)\n\n\
         | map | obstacles | best | best, clearance 0 | set mean | set mean, clearance 0 | K | diversity (m) | sweeps / learn calls |\n\
         |---|---|---|---|---|---|---|---|---|"
    );
    for m in &all {
        let _ = writeln!(
            o,
            "| {} | {:.0}% | {} ({}) | {} ({}) | {} | {} | {} (min {}) | {} | {} / {} |",
            m.name,
            m.density * 100.0,
            mp(&m.best_ratio, 3),
            f(m.best_ratio.mean, 3),
            mp(&m.best_ratio_nc, 3),
            f(m.best_ratio_nc.mean, 3),
            mp(&m.mean_ratio, 3),
            mp(&m.mean_ratio_nc, 3),
            f(m.paths.median, 0),
            f(m.paths.min, 0),
            f(m.diversity_m.median, 2),
            f(m.sweeps.median, 0),
            f(m.learn_calls.median, 0),
        );
    }
    let _ = writeln!(
        o,
        "\n### One switch: new obstacle on the path at 1/3, vehicle 3 cells before it (median / p95)\n\n\
         Warm calls; \"after a clone\": the first call on a fresh clone of the state.\n\n\
         | map | obstacles | HGQ switch_path (us) | switch_path after a clone (us) | HGQ relearn (ms) | A* replan (ms) | D* Lite update (ms) | D* Lite after a clone (ms) | A* / switch | D* / switch | switched / no stored path | switched length / A* |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for m in &all {
        let _ = writeln!(
            o,
            "| {} | {:.0}% | {} | {} | {} | {} | {} | {} | {:.0}x | {:.1}x | {} / {} | {} |",
            m.name,
            m.density * 100.0,
            mp(&m.switch_us, 1),
            mp(&m.switch_cold_us, 1),
            mp(&m.relearn_ms, 2),
            mp(&m.astar_replan_ms, 3),
            mp(&m.dstar_update_ms, 3),
            mp(&m.dstar_update_cold_ms, 3),
            m.astar_replan_ms.median * 1e3 / m.switch_us.median,
            m.dstar_update_ms.median * 1e3 / m.switch_us.median,
            m.switch_counts.switched,
            m.switch_counts.no_stored_path,
            mp(&m.switch_ratio, 3),
        );
    }
    let _ = writeln!(
        o,
        "\n### Flat vs hierarchical Q-learning convergence (environment steps and seconds, medians)\n\n\
         Hierarchical steps include the upper level's block moves, one step each; \
         \"block move = side\" charges each as the block side in cell moves. \
         \"> \": the flat learner did not converge on most seeds (a lower bound).\n\n\
         | map | blocks | lower level | seeds flat / hier. | flat steps | hier. steps (upper) | ratio | hier. steps, block move = side | ratio | flat s | hier. s | ratio (s) | converged flat / hier. / hier. (side) | hier. path / optimum |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for c in &r.convergence {
        let budget = format!("> {}", c.budget_steps);
        let lb = c.flat_converged * 2 <= c.flat_seeds;
        let fmt_ratio = |v: f64| {
            if c.flat_skipped {
                "-".to_string()
            } else if lb {
                format!("> {}", f(v, 1))
            } else {
                f(v, 1)
            }
        };
        let fs = if c.flat_skipped {
            budget.clone()
        } else if lb {
            format!("{budget} ({})", f(c.flat_steps, 0))
        } else {
            f(c.flat_steps, 0)
        };
        let _ = writeln!(
            o,
            "| {} | {:?} | {} | {} / {} | {} | {} ({}) | {} | {} ({}) | {} | {} | {} | {} | {} / {} / {} | {} |",
            c.name,
            c.blocks,
            c.lower,
            c.flat_seeds,
            c.seeds,
            fs,
            f(c.hier_steps, 0),
            f(c.hier_upper_steps, 0),
            fmt_ratio(c.ratio_steps),
            f(c.hier_steps_block, 0),
            c.block_side,
            fmt_ratio(c.ratio_steps_block),
            if c.flat_skipped { "-".into() } else { f(c.flat_s, 3) },
            f(c.hier_s, 3),
            fmt_ratio(c.ratio_s),
            if c.flat_skipped {
                "-".to_string()
            } else {
                c.flat_converged.to_string()
            },
            c.hier_converged,
            c.hier_block_converged,
            f(c.hier_path_ratio, 3),
        );
    }
    let _ = writeln!(
        o,
        "\nControl: flat Q-learning from the lookahead's optimistic initial Q \
         (`flat_open_space_init`), budget {} M steps.\n\n\
         | map | converged | steps | control / hier. |\n|---|---|---|---|",
        r.opts.conv_control_max_steps / 1_000_000
    );
    for c in r.convergence.iter().filter(|c| c.control_run) {
        let lb = if c.control_converged * 2 <= c.seeds {
            "> "
        } else {
            ""
        };
        let _ = writeln!(
            o,
            "| {} | {} / {} | {lb}{} | {lb}{} |",
            c.name,
            c.control_converged,
            c.seeds,
            f(c.control_steps, 0),
            f(c.control_ratio_steps, 2),
        );
    }
    let dens: Vec<f64> = r.opts.densities.clone();
    let _ = write!(
        o,
        "\n### Growth exponent against the number of cells (2D maps, least squares of log median)\n\n| cost |"
    );
    for d in &dens {
        let _ = write!(o, " {:.0}% |", d * 100.0);
    }
    let _ = writeln!(o, "\n|---|{}", "---|".repeat(dens.len()));
    let mut seen: Vec<&str> = Vec::new();
    for e in &r.exponents {
        if seen.contains(&e.metric.as_str()) || e.metric.contains("converge") {
            continue;
        }
        seen.push(&e.metric);
        let _ = write!(o, "| {} |", e.metric);
        for d in &dens {
            let v = r
                .exponents
                .iter()
                .find(|x| x.metric == e.metric && (x.density - d).abs() < 1e-9)
                .map(|x| x.exponent)
                .unwrap_or(f64::NAN);
            let _ = write!(o, " {} |", f(v, 2));
        }
        let _ = writeln!(o);
    }
    for e in r.exponents.iter().filter(|e| e.metric.contains("converge")) {
        let _ = writeln!(
            o,
            "\n{} (generated {:.0}% maps, {} points): exponent {}",
            e.metric,
            e.density * 100.0,
            e.points,
            f(e.exponent, 2)
        );
    }
    let _ = writeln!(
        o,
        "\n### Targets\n\n| target | measured | met |\n|---|---|---|"
    );
    for t in &r.targets {
        let _ = writeln!(
            o,
            "| {} | {} | {} |",
            t.target,
            t.measured,
            if t.met { "yes" } else { "no" }
        );
    }
    let _ = writeln!(o, "\n### Notes\n");
    for n in &r.notes {
        let _ = writeln!(o, "- {n}");
    }
    let _ = writeln!(o, "\nTotal run time: {:.0} s.", r.total_s);
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_and_fit() {
        let s = Summary::of(&[3.0, 1.0, 2.0, f64::NAN]);
        assert_eq!(
            (s.n, s.median, s.p95, s.min, s.max),
            (3, 2.0, 3.0, 1.0, 3.0)
        );
        let pts: Vec<(f64, f64)> = [10.0, 100.0, 1000.0]
            .iter()
            .map(|x: &f64| (*x, 3.0 * x.powf(1.5)))
            .collect();
        assert!((fit_exponent(&pts) - 1.5).abs() < 1e-9);
    }

    #[test]
    fn tiny_run_produces_every_table() {
        let opts = BenchOpts {
            seeds: 1,
            sizes_2d: vec![50],
            sizes_3d: vec![],
            densities: vec![0.1],
            repeats: 1,
            conv_sizes: vec![20],
            conv_seeds: 1,
            conv_max_steps: 1_000_000,
            ..BenchOpts::quick()
        };
        let mut calls = 0;
        let r = run(&opts, &mut |_, _, _| calls += 1);
        assert!(calls >= 3);
        assert_eq!(r.maps.len(), 1);
        // The generated map's blocks are the planner's default: 3 per axis.
        assert_eq!(r.maps[0].blocks, vec![3, 3]);
        // paper_2d twice (the paper's lower level, then the lookahead), then the
        // generated 20 x 20 with the lookahead on the default 3 x 3.
        let c = &r.convergence;
        assert_eq!(c.len(), 3);
        assert_eq!((c[0].lower.as_str(), c[0].generated), ("block", false));
        assert_eq!((c[1].lower.as_str(), c[1].generated), ("lookahead", false));
        assert_eq!((c[2].lower.as_str(), c[2].generated), ("lookahead", true));
        assert_eq!(c[2].blocks, vec![3, 3]);
        for row in c {
            assert_eq!(
                (row.hier_converged, row.hier_block_converged),
                (1, 1),
                "{row:?}"
            );
            assert_eq!(row.block_side, 7);
            // Charging a block move as 7 cells adds 6 steps per move.
            assert_eq!(
                row.hier_steps_block,
                row.hier_steps + 6.0 * row.hier_upper_steps,
                "{row:?}"
            );
            assert!(row.hier_path_ratio >= 1.0 && row.hier_path_ratio <= 1.1);
            assert!(row.control_run && row.control_converged == 1);
        }
        assert!(r
            .exponents
            .iter()
            .any(|e| e.metric == "hierarchical Q steps to converge" && e.points == 1));
        assert!(r.maps[0].best_ratio.median >= 1.0 - 1e-9);
        let t = print_tables(&r);
        assert!(t.contains("| paper_2d |") && t.contains("### Targets"));
        assert!(t.contains("switch_path after a clone (us)"));
        let m = &r.maps[0];
        assert_eq!(m.switch_us.n, m.switch_cold_us.n);
        assert_eq!(m.dstar_update_ms.n, m.dstar_update_cold_ms.n);
        if m.switch_us.n > 0 {
            assert!(m.switch_us.median > 0.0 && m.switch_cold_us.median > 0.0);
        }
        assert!(r
            .exponents
            .iter()
            .any(|e| e.metric == "HGQ switch_path" && e.points == 1));
        serde_json::to_string(&r).unwrap();
    }
}
