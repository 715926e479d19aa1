//! The whole method as one object (paper 3.2, steps 3-11): upper level, lower level
//! per sub-goal leg, the set of K paths and switching. Nodes and the CLI call this;
//! they do not re-implement any of it.
//!
//! # Sub-goal legs (why and how)
//!
//! With gamma = 0.5 a value `R * gamma^d` halves at every step: it is 1e-120 after
//! 400 steps and exactly 0 after 1075, and long before that it cannot be compared
//! with the tail of an obstacle's Gaussian. So, as the paper's section 4 says ("the
//! robot calculates the lower level ... to find optimal policy inside the block.
//! Then it moves to next block"), the lower level learns one problem per block of
//! the route, toward a sub-goal:
//!
//! - The route's blocks are first split into sub-blocks of at most `leg_max_cells`
//!   cells per side (only when a block is larger; the sub-block route is the upper
//!   level's Q-learning again, on the finer block grid, with blocks off the route
//!   made prohibitive). Call the resulting blocks `B_0 .. B_n`.
//! - Leg `j < n` learns on `B_j` grown by `corridor_cells` plus `B_(j+1)`; its
//!   targets are the free cells of `B_(j+1)`, each with bootstrap value
//!   `goal_reward * gamma^(h(c) - h_min)`, `h(c)` the open-space distance in cells
//!   (for the world's moves) from `c` to the goal. Its Q is then
//!   `R * gamma^(steps to c + h(c) - h_min)`: the leg enters the next block where the
//!   rest of the way looks shortest, like a portal, and all its values stay within
//!   `gamma^(2 * leg_max_cells + spread)` of each other.
//! - Leg `n` learns on `B_n` grown by `corridor_cells`, toward the goal cell (the
//!   goal Gaussian's reward, bootstrap 0).
//! - A path follows the greedy policy of leg 0 from the start until it enters `B_1`,
//!   then leg 1, and so on ([`crate::gaussian::GaussianQ::extract`]); loops between
//!   legs are cut out.
//! - If a leg cannot reach its targets inside its corridor it is relearned on the
//!   whole map (same targets); if that fails too, one leg on the whole map toward
//!   the goal finishes the path. The goal is reported unreachable only when a
//!   breadth-first search on the known map cannot reach it.
//!
//! # Switching (steps 8-11)
//!
//! [`HgqPlanner::switch_path`] is the cheap part: it marks the obstacle's cell, deletes
//! every stored path whose remaining samples come within `block_radius_m` of it, and
//! takes, of the other stored paths, the one farthest from the obstacle that can be
//! joined from the vehicle's cell by a short free connection (a breadth-first
//! search in a small window around the vehicle on the known map; the join is at the
//! sample that makes the rest of the way shortest); both questions are lookups in the
//! path set's index of which stored path passes which cell (`path_index`),
//! with the same answers as a scan of the paths. [`HgqPlanner::relearn`] adds the
//! obstacle's negative Gaussian, relearns (warm start) from the vehicle's cell and
//! adds the new policy's path to the set (steps 10, 11). [`HgqPlanner::new_obstacle`]
//! calls both.

use crate::blocks::{Block, BlockGrid};
use crate::gaussian::{
    assign_state, goal_gaussian, obstacle_gaussian, value_field, GaussianQ, Region, RewardField,
};
use crate::grid_search::{cut_loops, open_distance, reachable, LocalBfs};
use crate::obstacle::ObstacleEstimate;
use crate::params::HgqParams;
use crate::pathset::{draw_paths, CandidatePath, PathSet};
use crate::upper::{
    block_stats, check_route, learn_block_route, plan_block_route, BlockRoute, BlockStats,
    PlanError,
};
use crate::world::{Cell, Point, World};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The result of [`HgqPlanner::plan`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum PlanOutcome {
    /// The goal is reachable; the set holds `paths` paths and `current_id` is the
    /// shortest, the one to follow.
    Reachable {
        paths: usize,
        current_id: usize,
        best_length: f64,
        route_blocks: usize,
    },
    /// The goal cannot be reached on the known map.
    Unreachable { reason: String },
}

/// The result of [`HgqPlanner::new_obstacle`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SwitchOutcome {
    /// The obstacle is not near the remaining part of the current path. It is added
    /// to the known map; `deleted` other stored paths it blocks were deleted.
    Unaffected { deleted: usize },
    /// The current path was blocked: it and `deleted - 1` other paths were deleted and
    /// the vehicle switched to stored path `to_id`; the relearned path was added to
    /// the set when `relearned_added`.
    Switched {
        from_id: usize,
        to_id: usize,
        relearned_added: bool,
        deleted: usize,
    },
    /// No stored path was usable; the relearned path `new_id` is followed.
    Relearned { new_id: usize, deleted: usize },
    /// The goal can no longer be reached.
    Unreachable { reason: String, deleted: usize },
}

/// What [`HgqPlanner::switch_path`] chose (the cheap part of switching).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SwitchChoice {
    /// Whether the current path was blocked (or there was none).
    pub affected: bool,
    /// Stored paths deleted.
    pub deleted: usize,
    /// The path followed before.
    pub from_id: Option<usize>,
    /// The stored path switched to, if one could be joined.
    pub to_id: Option<usize>,
    /// Stored paths checked for a join.
    pub checked: usize,
}

/// Work counters (no timings: the library has no clock).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PlannerStats {
    /// Gaussian Q-learning sweeps (eq. 8) over all legs and calls.
    pub sweeps: u64,
    /// Single Q(s, a) updates of the lower level.
    pub updates: u64,
    /// Lower-level learning calls (one leg, one call).
    pub learn_calls: u64,
    /// Learning calls that hit `max_sweeps` before `tolerance`.
    pub unconverged: u64,
    /// Upper-level episodes and environment steps (block transitions).
    pub block_episodes: u64,
    pub block_steps: u64,
    /// Path draws (steps 6, 9), repeats and too long paths dropped.
    pub draws: u64,
    pub duplicates: u64,
    pub too_long: u64,
    /// Legs that had to be relearned on the whole map.
    pub widened: u64,
    /// Paths finished by the whole-map goal leg.
    pub fallbacks: u64,
    /// Switches to a stored path (step 8) and relearns (steps 10, 11).
    pub switches: u64,
    pub relearns: u64,
    /// Stored paths deleted by new obstacles.
    pub deleted: u64,
    /// Block routes this planner learned itself (`learn_routes` without a given
    /// route): on `plan` without the upper level's route, and on a relearn when
    /// the vehicle stands outside the route it was given (steps 10-11). In a
    /// mission, block_planner's route is the one followed otherwise.
    pub own_routes: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LegKey {
    /// From the route blocks of group `group` (an index into
    /// `HgqPlanner::group_table`) into block `to` (fine block index).
    Portal { group: u32, to: usize, wide: bool },
    /// Inside the blocks of group `group` toward the goal; `group == WHOLE_MAP` is
    /// the whole-map fallback.
    Goal { group: u32 },
}

/// [`LegKey::Goal`]'s group of the whole-map fallback leg.
const WHOLE_MAP: u32 = u32::MAX;

#[derive(Debug, Clone)]
struct Leg {
    key: LegKey,
    q: GaussianQ,
    world_gen: u64,
    learned_gen: u64,
}

/// A leg's learned Q and values ([`GaussianQ::snapshot`]).
type QSnapshot = (Vec<f64>, Vec<f64>);

/// Reward added to sub-blocks off the upper route when the route is refined.
const OFF_ROUTE: f64 = -1e9;

/// The whole HGQ-learning pipeline; see the module documentation.
#[derive(Debug, Clone)]
pub struct HgqPlanner {
    params: HgqParams,
    /// The prior map.
    base: World,
    /// The known map: prior cells, estimates' cells, new obstacles' cells.
    world: World,
    bg: BlockGrid,
    fine: BlockGrid,
    estimates: Vec<ObstacleEstimate>,
    new_obstacles: Roomy<ObstacleEstimate>,
    /// New obstacles whose Gaussians are not yet in the field.
    pending: Roomy<ObstacleEstimate>,
    field: RewardField,
    field_valid: bool,
    goal: Option<(Point, Cell)>,
    route: Option<BlockRoute>,
    /// Lower-level route (fine block indices).
    legs_route: Vec<usize>,
    /// The legs of `legs_route`: ranges of its positions learned as one leg each
    /// (one block each unless legs are joined, [`join_legs`]).
    leg_groups: Vec<std::ops::Range<usize>>,
    /// The block lists of every leg group learned since the goal was set; a leg's
    /// key names its group by index here.
    group_table: Vec<Vec<usize>>,
    legs: Vec<Leg>,
    world_gen: u64,
    learn_gen: u64,
    set: PathSet,
    current: Option<usize>,
    stats: PlannerStats,
    rng: ChaCha8Rng,
    /// Display value of each cell (eq. 5 input), NaN where nothing was learned.
    display: Vec<f64>,
    /// Convergence tolerance of the next lower-level learning calls.
    learn_tol: f64,
    /// Scratch of [`crate::grid_search::cut_loops`] (one `u32::MAX` per cell between calls).
    loop_scratch: Vec<u32>,
    /// Close the one-cell passages a new obstacle opens (see
    /// [`HgqPlanner::set_close_new_passages`]).
    close_new_passages: bool,
    /// Cells closed by [`HgqPlanner::set_close_new_passages`] so far.
    passages_closed: usize,
    /// The switch's window search, kept to reuse its vectors.
    window: LocalBfs,
}

impl HgqPlanner {
    /// A planner on `map` (grid, connectivity, prior obstacle cells) split into
    /// `blocks` blocks per axis.
    pub fn new(map: World, blocks: &[usize], params: HgqParams) -> Result<Self, PlanError> {
        params.validate()?;
        if params.cluster_cells != 1 {
            return Err(PlanError::BadInput(
                "hgq.cluster_cells: the lower level learns on clusters of one cell; only 1 is supported"
                    .into(),
            ));
        }
        if !map.connectivity.fits(map.grid.dims) {
            return Err(PlanError::BadInput(format!(
                "connectivity {:?} does not fit a {}D map",
                map.connectivity, map.grid.dims
            )));
        }
        if map.occupancy().len() != map.grid.len() {
            return Err(PlanError::BadInput(
                "map occupancy does not match its grid".into(),
            ));
        }
        let bg =
            BlockGrid::new(&map.grid, blocks).map_err(|e| PlanError::BadInput(e.to_string()))?;
        let mut counts = [1usize; 3];
        for (ax, c) in counts.iter_mut().enumerate().take(map.grid.dims) {
            let n = map.grid.shape[ax];
            let side = n.div_ceil(bg.counts[ax]);
            let m = side.div_ceil(params.leg_max_cells);
            *c = (bg.counts[ax] * m).min((n / 2).max(bg.counts[ax]));
        }
        let fine =
            BlockGrid::new(&map.grid, &counts[..map.grid.dims]).unwrap_or_else(|_| bg.clone());
        let rng = ChaCha8Rng::seed_from_u64(params.seed);
        let field = RewardField::new(&map.grid, params.gaussian_cutoff_sigmas);
        let n = map.grid.len();
        let map_grid = map.grid.clone();
        Ok(HgqPlanner {
            world: map.clone(),
            base: map,
            bg,
            fine,
            estimates: Vec::new(),
            new_obstacles: Roomy(Vec::new()),
            pending: Roomy(Vec::new()),
            field,
            field_valid: false,
            goal: None,
            route: None,
            legs_route: Vec::new(),
            leg_groups: Vec::new(),
            group_table: Vec::new(),
            legs: Vec::new(),
            world_gen: 1,
            close_new_passages: false,
            passages_closed: 0,
            window: LocalBfs::sized(&map_grid, window_radius(&map_grid, &params)),
            learn_gen: 1,
            set: PathSet::new(),
            current: None,
            stats: PlannerStats::default(),
            rng,
            display: vec![f64::NAN; n],
            learn_tol: params.tolerance,
            loop_scratch: Vec::new(),
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &HgqParams {
        &self.params
    }
    /// The known map (prior cells plus the obstacles learned of).
    pub fn world(&self) -> &World {
        &self.world
    }
    /// The upper level's block split.
    pub fn blocks(&self) -> &BlockGrid {
        &self.bg
    }

    /// Replaces the belief's obstacle estimates (confirmed ones), merged with the
    /// map's prior cells: each estimate's cell becomes a known obstacle (except the
    /// cells of the start and goal of the next plan, where the vehicle is or must
    /// go) and gets its negative Gaussian (step 4). Takes effect at the next
    /// [`HgqPlanner::plan`].
    pub fn set_obstacles(&mut self, obs: &[ObstacleEstimate]) {
        self.estimates = obs.iter().copied().filter(|o| o.is_valid()).collect();
        self.field_valid = false;
    }

    fn all_obstacles(&self) -> Vec<ObstacleEstimate> {
        let mut v: Vec<ObstacleEstimate> = self
            .base
            .obstacle_cells()
            .into_iter()
            .map(|c| ObstacleEstimate::exact(self.base.grid.center(c)))
            .collect();
        v.extend(self.estimates.iter().copied());
        v.extend(self.new_obstacles.iter().copied());
        v
    }

    /// Rebuilds the known map and the reward field (goal and every obstacle).
    fn rebuild_knowledge(&mut self, keep_free: &[Cell]) {
        let mut w = self.base.clone();
        for o in self.estimates.iter().chain(self.new_obstacles.iter()) {
            for c in o.cells(&w.grid, self.params.mark_radius_m) {
                if !keep_free.contains(&c) || self.base.is_obstacle(c) {
                    w.set_obstacle(c, true);
                }
            }
        }
        if w.occupancy() != self.world.occupancy() {
            self.world_gen += 1;
        }
        w.start = self.world.start;
        w.goal = self.world.goal;
        self.world = w;
        let grid = &self.world.grid;
        let mut f = RewardField::new(grid, self.params.gaussian_cutoff_sigmas);
        if let Some((g, _)) = &self.goal {
            if let Some(gg) = goal_gaussian(grid, g, &self.params) {
                f.add(grid, &gg);
            }
        }
        for o in self.all_obstacles() {
            if let Some(og) = obstacle_gaussian(grid, &o, &self.params) {
                f.add(grid, &og);
            }
        }
        self.field = f;
        self.field_valid = true;
        self.pending.clear();
        self.learn_gen += 1;
    }

    fn check_point(&self, key: &'static str, p: &Point) -> Result<Cell, PlanError> {
        let grid = &self.world.grid;
        let coords = grid.coords(p);
        let finite = (0..3).all(|i| p[i].is_finite());
        let Some(c) = grid.cell_of(p).filter(|_| finite) else {
            return Err(PlanError::OutsideMap { key, point: coords });
        };
        if self.base.is_obstacle(c) {
            return Err(PlanError::InsideObstacle { key, point: coords });
        }
        Ok(c)
    }

    /// Steps 3-6: block statistics and route (upper level), the lower level per
    /// sub-goal leg and the set of K paths. `Unreachable` when the goal cannot be
    /// reached on the known map.
    pub fn plan(&mut self, start: Point, goal: Point) -> Result<PlanOutcome, PlanError> {
        self.plan_inner(start, goal, None)
    }

    /// Steps 4-6 on a block route given by the upper level (the block_planner
    /// node's /hgq/block_route): like [`HgqPlanner::plan`], but the route is taken
    /// as it is instead of being learned here. The route must be an adjacent
    /// sequence of blocks; when it does not start in the start's block or end in
    /// the goal's block, the planner learns its own route instead (the vehicle or
    /// the goal moved since the route was made).
    pub fn plan_on_route(
        &mut self,
        start: Point,
        goal: Point,
        route: &[Block],
    ) -> Result<PlanOutcome, PlanError> {
        check_route(&self.bg, route).map_err(|e| PlanError::BadInput(format!("route: {e}")))?;
        self.plan_inner(start, goal, Some(route))
    }

    /// Adds an obstacle to the known map without switching (before any plan, or
    /// while not following); its Gaussian enters the field at the next plan.
    pub fn add_obstacle(&mut self, obs: ObstacleEstimate) {
        if obs.is_valid() {
            self.new_obstacles.push(obs);
            self.field_valid = false;
        }
    }

    /// For the peer planners of `hgq sim --planner` (A*, D* Lite): follow `cells`
    /// (start to goal, neighbours) as the only stored path, towards `goal`. The
    /// HGQ set, route and field are not used by those; this keeps one place that
    /// holds "the path being followed" for the lower level. Returns its id.
    pub fn follow_cells(&mut self, goal: Point, cells: Vec<Cell>) -> usize {
        let grid = self.world.grid.clone();
        if let Some(gc) = grid.cell_of(&goal) {
            self.goal = Some((goal, gc));
        }
        self.set.clear();
        let id = self.set.push(&grid, cells);
        self.current = Some(id);
        id
    }

    /// For the peer planners: marks an obstacle's cells on the known map (never
    /// `keep_free`, the vehicle's cell) without switching; returns the cells that
    /// changed.
    pub fn mark_obstacle(&mut self, obs: ObstacleEstimate, keep_free: Option<Cell>) -> Vec<Cell> {
        if !obs.is_valid() {
            return Vec::new();
        }
        let cells = obs.cells(&self.world.grid, self.params.mark_radius_m);
        let changed = self.mark_cells(&cells, keep_free);
        self.new_obstacles.push(obs);
        changed
    }

    /// [`HgqPlanner::mark_cells`] without listing the changed cells (the switch,
    /// step 8, allocates nothing for them). Never the goal's cell either.
    fn mark_cells_only(&mut self, cells: &[Cell], keep_free: Option<Cell>) {
        let gc = self.goal.map(|g| g.1);
        for c in cells {
            if Some(*c) != keep_free && Some(*c) != gc && self.world.set_obstacle(*c, true) {
                self.world_gen += 1;
            }
        }
    }

    /// Marks `cells` as obstacles on the known map, but never `keep_free` (the
    /// vehicle's cell) nor the goal's cell (as [`HgqPlanner::rebuild_knowledge`]
    /// keeps it free: a charted obstacle's return placed there by the position's
    /// drift would make the goal unreachable on the known map; paper_3d_300 seed
    /// 9173); each change moves the map's generation. Returns the cells that
    /// changed.
    fn mark_cells(&mut self, cells: &[Cell], keep_free: Option<Cell>) -> Vec<Cell> {
        let gc = self.goal.map(|g| g.1);
        let mut changed = Vec::new();
        for c in cells {
            if Some(*c) != keep_free && Some(*c) != gc && self.world.set_obstacle(*c, true) {
                self.world_gen += 1;
                changed.push(*c);
            }
        }
        changed
    }

    /// Removes an obstacle taken in earlier (a tentative one that was not seen
    /// again, see [`crate::tentative`]): its cells are free again unless the chart
    /// or another obstacle holds them, and its Gaussian leaves the field at the
    /// next plan. Returns whether it was held. The stored paths are not changed:
    /// replan to take the better path back.
    pub fn remove_obstacle(&mut self, obs: &ObstacleEstimate) -> bool {
        let before = self.new_obstacles.len() + self.estimates.len();
        self.new_obstacles.retain(|o| o != obs);
        self.estimates.retain(|o| o != obs);
        self.pending.retain(|o| o != obs);
        if self.new_obstacles.len() + self.estimates.len() == before {
            return false;
        }
        self.field_valid = false;
        let keep: Vec<Cell> = Vec::new();
        self.rebuild_knowledge(&keep);
        true
    }

    fn plan_inner(
        &mut self,
        start: Point,
        goal: Point,
        given_route: Option<&[Block]>,
    ) -> Result<PlanOutcome, PlanError> {
        let sc = self.check_point("start", &start)?;
        let gc = self.check_point("goal", &goal)?;
        if self.goal.map(|(_, c)| c) != Some(gc) {
            self.legs.clear();
            self.group_table.clear();
        }
        self.goal = Some((goal, gc));
        self.world.start = start;
        self.world.goal = goal;
        self.rebuild_knowledge(&[sc, gc]);
        self.set.clear();
        self.current = None;
        self.route = None;
        self.legs_route.clear();
        self.leg_groups.clear();
        self.display.iter_mut().for_each(|v| *v = f64::NAN);
        if !reachable(&self.world, sc, gc) {
            return Ok(PlanOutcome::Unreachable {
                reason: "the goal cannot be reached on the known map".into(),
            });
        }
        let usable = given_route.filter(|r| {
            r.first() == Some(&self.bg.block_of(sc)) && r.last() == Some(&self.bg.block_of(gc))
        });
        self.learn_routes(sc, usable)?;
        let grid = self.world.grid.clone();
        let mut set = std::mem::take(&mut self.set);
        // The first path is drawn without penalty: its legs' Q is the plain policy's,
        // kept so the shown field (eq. 5) and later warm starts are that policy's
        // without relearning it after the draws. Later draws use `draw_tolerance`.
        let mut plain: Option<Vec<(LegKey, QSnapshot)>> = None;
        let mut attempt = 0usize;
        let st = draw_paths(&grid, &mut set, &self.params.clone(), |pen| {
            self.learn_gen += 1;
            attempt += 1;
            self.learn_tol = if attempt == 1 {
                self.params.tolerance
            } else {
                self.params.draw_tolerance
            };
            let cells = self.build_path(sc, pen);
            if attempt == 1 && pen.iter().all(|k| *k == 0) {
                plain = Some(
                    self.legs
                        .iter()
                        .filter(|l| l.learned_gen == self.learn_gen)
                        .map(|l| (l.key, l.q.snapshot()))
                        .collect(),
                );
            }
            cells
        });
        self.learn_tol = self.params.tolerance;
        self.set = set;
        self.set.sync_obstacles(&self.world, self.world_gen);
        self.stats.draws += st.attempts as u64;
        self.stats.duplicates += st.duplicates as u64;
        self.stats.too_long += st.too_long as u64;
        self.learn_gen += 1;
        match plain {
            Some(snaps) if st.attempts > 1 => {
                for (key, snap) in &snaps {
                    if let Some(l) = self.legs.iter_mut().find(|l| l.key == *key) {
                        l.q.restore(snap);
                        l.learned_gen = self.learn_gen;
                    }
                }
            }
            Some(_) => {
                // Only one draw: the legs still hold the plain policy.
                for l in self.legs.iter_mut() {
                    if l.learned_gen + 1 == self.learn_gen {
                        l.learned_gen = self.learn_gen;
                    }
                }
            }
            None => {
                // Relearn once without penalty so the shown field (eq. 5) and later
                // warm starts are the plain policy's.
                let _ = self.build_path(sc, &[]);
            }
        }
        self.fill_display();
        match self.set.best() {
            Some(b) => {
                self.current = Some(b.id);
                Ok(PlanOutcome::Reachable {
                    paths: self.set.len(),
                    current_id: b.id,
                    best_length: b.length,
                    route_blocks: self.route.as_ref().map_or(0, |r| r.blocks.len()),
                })
            }
            None => Ok(PlanOutcome::Unreachable {
                reason: "no path found (internal)".into(),
            }),
        }
    }

    /// Upper level (step 3) from `from` to the goal, and its refinement into legs.
    /// With `given`, that route is used as the upper level's (it comes from the
    /// block_planner node); otherwise it is learned here.
    fn learn_routes(&mut self, from: Cell, given: Option<&[Block]>) -> Result<(), PlanError> {
        let Some((_, gc)) = self.goal else {
            return Ok(());
        };
        let obs = self.all_obstacles();
        let sb = self.bg.block_of(from);
        let gb = self.bg.block_of(gc);
        let route = match given {
            Some(blocks) => BlockRoute {
                blocks: blocks.to_vec(),
                episodes: 0,
                steps: 0,
                q: Vec::new(),
            },
            None => {
                let (r, _) = plan_block_route(&self.bg, &obs, sb, gb, &self.params, &mut self.rng)?;
                self.stats.own_routes += 1;
                self.stats.block_episodes += r.episodes as u64;
                self.stats.block_steps += r.steps;
                r
            }
        };
        if self.fine.counts == self.bg.counts {
            self.legs_route = route.blocks.iter().map(|b| self.bg.index(*b)).collect();
        } else {
            let mut fstats: Vec<BlockStats> = block_stats(&self.fine, &obs, &self.params);
            for (i, s) in fstats.iter_mut().enumerate() {
                let fb = self.fine.block(i);
                let coarse = self.bg.block_of(self.fine.cell_range(fb).0);
                if !route.blocks.contains(&coarse) {
                    s.reward += OFF_ROUTE;
                }
            }
            let fr = learn_block_route(
                &self.fine,
                &fstats,
                self.fine.block_of(from),
                self.fine.block_of(gc),
                &self.params,
                &mut self.rng,
            )?;
            self.stats.block_episodes += fr.episodes as u64;
            self.stats.block_steps += fr.steps;
            self.legs_route = fr.blocks.iter().map(|b| self.fine.index(*b)).collect();
        }
        self.leg_groups = if self.joins_legs() {
            let fine = &self.fine;
            join_legs(
                &self.legs_route,
                |b| {
                    let (lo, hi) = fine.cell_range(fine.block(b));
                    ((hi.x - lo.x).max(hi.y - lo.y).max(hi.z - lo.z) + 1) as usize
                },
                2 * self.params.leg_max_cells,
            )
        } else {
            (0..self.legs_route.len()).map(|j| j..j + 1).collect()
        };
        self.route = Some(route);
        Ok(())
    }

    /// Whether this plan joins consecutive route blocks into legs
    /// ([`HgqParams::join_legs`]; its `None` decided here).
    fn joins_legs(&self) -> bool {
        self.params.join_legs.unwrap_or_else(|| {
            self.diagonal_actions() || self.leg_block_side() > crate::blocks::DEFAULT_MAX_SIDE_2D
        })
    }

    /// Whether the world's actions include diagonal moves.
    fn diagonal_actions(&self) -> bool {
        self.world
            .connectivity
            .offsets()
            .iter()
            .any(|o| o.iter().filter(|v| **v != 0).count() > 1)
    }

    /// The largest side, in cells, of the lower level's (sub-)blocks.
    fn leg_block_side(&self) -> usize {
        (0..self.world.grid.dims)
            .map(|ax| self.world.grid.shape[ax].div_ceil(self.fine.counts[ax]))
            .max()
            .unwrap_or(1)
    }

    /// The corridor around a leg's blocks (beyond the paper): `corridor_cells` when
    /// legs are not joined; when they are, `joined_corridor_cells`, and with
    /// diagonal actions at least half a block side: where the route turns, the
    /// shortest way with diagonals cuts the corner by up to half a block, which the
    /// route's blocks alone do not hold (measured on 50^3, 17-cell blocks: a
    /// corridor of 2 cells costs 4-6 % of length, of 4 cells 3-4 %, of 8 cells under
    /// 1 %; docs/bench.md, "Where the excess over A* came from").
    fn corridor(&self) -> i32 {
        if !self.joins_legs() {
            return self.params.corridor_cells as i32;
        }
        let j = self.params.joined_corridor_cells;
        if self.diagonal_actions() {
            j.max(self.leg_block_side().div_ceil(2)) as i32
        } else {
            j as i32
        }
    }

    /// The id of the leg group of route positions `r` in `group_table`.
    fn group_id(&mut self, r: std::ops::Range<usize>) -> u32 {
        let blocks = &self.legs_route[r];
        if let Some(i) = self.group_table.iter().position(|g| g == blocks) {
            return i as u32;
        }
        self.group_table.push(blocks.to_vec());
        (self.group_table.len() - 1) as u32
    }

    /// The leg key of leg group `gi` of the current route (`wide`: on the whole map).
    fn group_key(&mut self, gi: usize, wide: bool) -> LegKey {
        let group = self.group_id(self.leg_groups[gi].clone());
        match self.leg_groups.get(gi + 1) {
            Some(next) => LegKey::Portal {
                group,
                to: self.legs_route[next.start],
                wide,
            },
            None => LegKey::Goal { group },
        }
    }

    fn leg_index(&mut self, key: LegKey) -> usize {
        if let Some(i) = self.legs.iter().position(|l| l.key == key) {
            return i;
        }
        let grid = &self.world.grid;
        let (_, gc) = self.goal.expect("goal set before legs");
        let m = self.corridor();
        let grow = |b: Block| {
            let (lo, hi) = self.fine.cell_range(b);
            let mz = if grid.dims == 3 { m } else { 0 };
            (
                Cell::new(lo.x - m, lo.y - m, lo.z - mz),
                Cell::new(hi.x + m, hi.y + m, hi.z + mz),
            )
        };
        let (region, targets) = match key {
            LegKey::Portal { group, to, wide } => {
                let tb = self.fine.block(to);
                let region = if wide {
                    Region::whole(grid)
                } else {
                    let mut boxes: Vec<(Cell, Cell)> = self.group_table[group as usize]
                        .iter()
                        .map(|b| grow(self.fine.block(*b)))
                        .collect();
                    boxes.push(self.fine.cell_range(tb));
                    Region::from_boxes(grid, &boxes)
                };
                let conn = self.world.connectivity;
                let h: Vec<(Cell, f64)> = self
                    .fine
                    .cells_of(tb)
                    .filter(|c| self.world.is_free(*c))
                    .map(|c| (c, open_distance(conn, 1.0, c, gc)))
                    .collect();
                let hmin = h.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
                let targets: Vec<(Cell, f64)> = h
                    .into_iter()
                    .map(|(c, d)| {
                        (
                            c,
                            self.params.goal_reward * self.params.gamma.powf(d - hmin),
                        )
                    })
                    .collect();
                (region, targets)
            }
            LegKey::Goal { group } => {
                let region = if group == WHOLE_MAP {
                    Region::whole(grid)
                } else {
                    let boxes: Vec<(Cell, Cell)> = self.group_table[group as usize]
                        .iter()
                        .map(|b| grow(self.fine.block(*b)))
                        .collect();
                    Region::from_boxes(grid, &boxes)
                };
                (region, vec![(gc, 0.0)])
            }
        };
        let q = GaussianQ::new(&self.world, region, &targets, &self.params);
        self.legs.push(Leg {
            key,
            q,
            world_gen: self.world_gen,
            learned_gen: 0,
        });
        self.legs.len() - 1
    }

    /// Makes sure leg `i` is learned for the current map, field and `pen`.
    fn ensure_learned(&mut self, i: usize, pen: &[u16]) {
        let leg = &mut self.legs[i];
        if leg.world_gen != self.world_gen {
            leg.q.rebuild(&self.world);
            leg.world_gen = self.world_gen;
            leg.learned_gen = 0;
        }
        if leg.learned_gen != self.learn_gen {
            let st = leg
                .q
                .learn_tol(&self.field, pen, &self.params, self.learn_tol);
            leg.learned_gen = self.learn_gen;
            self.stats.sweeps += st.sweeps as u64;
            self.stats.updates += st.updates;
            self.stats.learn_calls += 1;
            if !st.converged {
                self.stats.unconverged += 1;
            }
        }
    }

    /// Learns (as needed) and follows the legs from `from` to the goal (see the module
    /// documentation). Cells from `from` to the goal, loops cut; `None` only when the
    /// goal is unreachable.
    fn build_path(&mut self, from: Cell, pen: &[u16]) -> Option<Vec<Cell>> {
        let (_, gc) = self.goal?;
        let grid = self.world.grid.clone();
        let mut cells = vec![from];
        let mut cur = from;
        let start_pos = self
            .legs_route
            .iter()
            .position(|b| *b == self.fine.index(self.fine.block_of(cur)));
        let mut done = cur == gc;
        if let Some(k0) = start_pos {
            let g0 = self
                .leg_groups
                .iter()
                .position(|r| r.contains(&k0))
                .unwrap_or(self.leg_groups.len());
            for gi in g0..self.leg_groups.len() {
                if done {
                    break;
                }
                let keys: Vec<LegKey> = if gi + 1 < self.leg_groups.len() {
                    vec![self.group_key(gi, false), self.group_key(gi, true)]
                } else {
                    vec![self.group_key(gi, false)]
                };
                let mut seg = None;
                for (n, key) in keys.into_iter().enumerate() {
                    let li = self.leg_index(key);
                    self.ensure_learned(li, pen);
                    seg = self.legs[li].q.extract(&grid, cur);
                    if seg.is_some() {
                        if n > 0 {
                            self.stats.widened += 1;
                        }
                        break;
                    }
                }
                let Some(seg) = seg else { break };
                cells.extend_from_slice(&seg[1..]);
                cur = *cells.last().unwrap();
                if cur == gc {
                    done = true;
                }
            }
        }
        if !done {
            let li = self.leg_index(LegKey::Goal { group: WHOLE_MAP });
            self.ensure_learned(li, pen);
            let seg = self.legs[li].q.extract(&grid, cur)?;
            self.stats.fallbacks += 1;
            cells.extend_from_slice(&seg[1..]);
        }
        Some(cut_loops(&grid, cells, &mut self.loop_scratch))
    }

    fn fill_display(&mut self) {
        self.display.iter_mut().for_each(|v| *v = f64::NAN);
        for gi in 0..self.leg_groups.len() {
            let key = self.group_key(gi, false);
            let Some(leg) = self.legs.iter().find(|l| l.key == key) else {
                continue;
            };
            if !leg.q.is_learned() {
                continue;
            }
            for b in &self.legs_route[self.leg_groups[gi].clone()] {
                for c in self.fine.cells_of(self.fine.block(*b)) {
                    let i = self.world.grid.index(c);
                    if let Some(v) = leg.q.value(i) {
                        self.display[i] = v;
                    }
                }
            }
        }
    }

    /// The upper level's block route of the last plan.
    pub fn route(&self) -> Option<&BlockRoute> {
        self.route.as_ref()
    }
    /// The lower level's route of the last plan: the route's blocks refined into
    /// sub-blocks of at most `leg_max_cells` cells per side, one sub-goal leg each,
    /// and the block grid they are blocks of (the upper level's when no block was
    /// split). For diagnostics (`crates/hgq_cli/tests/quality_diag.rs`).
    pub fn leg_blocks(&self) -> (&BlockGrid, Vec<Block>) {
        (
            &self.fine,
            self.legs_route
                .iter()
                .map(|i| self.fine.block(*i))
                .collect(),
        )
    }
    /// The stored paths.
    pub fn path_set(&self) -> &PathSet {
        &self.set
    }
    /// The path being followed.
    pub fn current(&self) -> Option<&CandidatePath> {
        self.current.and_then(|id| self.set.get(id))
    }

    /// Paper eq. 5: the value field at `x` (Fig. 3, /hgq/q_field), the normalised
    /// Gaussian mixture of the learned `max_a Q` of each cell (see
    /// [`crate::gaussian::value_field`]). Each cell shows the leg of its own route
    /// block, whose values are relative to that leg's sub-goal (`goal_reward` on
    /// entering it). Known obstacles show `obstacle_reward`, cells the lower level did
    /// not learn 0; 0 outside the map.
    pub fn q_value(&self, x: &Point) -> f64 {
        let p = &self.params;
        value_field(
            &self.world.grid,
            p.sigma2,
            p.gaussian_cutoff_sigmas,
            x,
            |i| {
                let c = self.world.grid.cell(i);
                if self.world.is_obstacle(c) {
                    Some(p.obstacle_reward)
                } else if self.display[i].is_nan() {
                    Some(0.0)
                } else {
                    Some(self.display[i])
                }
            },
        )
        .unwrap_or(0.0)
    }

    /// Work counters.
    pub fn stats(&self) -> PlannerStats {
        self.stats
    }

    /// With `true`, a new obstacle also closes the one-cell passages it opens next
    /// to the known ones ([`crate::smoothing::narrow_passages_near`]) while the goal
    /// stays reachable from the vehicle at no more than `passage_length_ratio` times the
    /// A* length through them: the same configuration-space rule the
    /// path_selector applies to the chart at start (`close_narrow_passages`), now
    /// for the map as it changes (step 8). Paths through a closed cell count as
    /// blocked by the obstacle. Default `false`.
    pub fn set_close_new_passages(&mut self, on: bool) {
        self.close_new_passages = on;
    }

    /// Passage cells closed beside new obstacles so far.
    pub fn new_passages_closed(&self) -> usize {
        self.passages_closed
    }

    /// Closes the one-cell passages beside the new obstacle cells `ocs` (never the
    /// vehicle's, the start's or the goal's cell) when the goal stays reachable
    /// from the vehicle's cell without a detour beyond `passage_length_ratio` times
    /// the A* length through them; returns the cells closed.
    fn close_passages_beside(&mut self, ocs: &[Cell], vc: Option<Cell>) -> Vec<Cell> {
        let (s, g) = (self.world.start_cell(), self.world.goal_cell());
        let mut keep = vec![s, g];
        keep.extend(vc);
        let cells = crate::smoothing::narrow_passages_near(&self.world, ocs, &keep);
        if cells.is_empty() {
            return cells;
        }
        let from = vc.unwrap_or(s);
        let open = crate::astar::astar_length(&self.world, from, g);
        for c in &cells {
            self.world.set_obstacle(*c, true);
        }
        let closed = crate::astar::astar_length(&self.world, from, g);
        let ratio = self.params.passage_length_ratio;
        if let (Some(o), Some(c)) = (open, closed) {
            if c <= o * ratio {
                self.world_gen += 1;
                self.passages_closed += cells.len();
                return cells;
            }
        }
        for c in &cells {
            self.world.set_obstacle(*c, false);
        }
        Vec::new()
    }

    /// Steps 8-11 for a newly observed obstacle while the vehicle is at `position`:
    /// [`HgqPlanner::switch_path`], then, when the current path was blocked,
    /// [`HgqPlanner::relearn`].
    pub fn new_obstacle(&mut self, obs: ObstacleEstimate, position: Point) -> SwitchOutcome {
        let choice = self.switch_path(&obs, &position);
        if !choice.affected {
            return SwitchOutcome::Unaffected {
                deleted: choice.deleted,
            };
        }
        let relearned = self.relearn(&position);
        match (choice.to_id, relearned) {
            (_, Err(reason)) => {
                self.current = None;
                SwitchOutcome::Unreachable {
                    reason,
                    deleted: choice.deleted,
                }
            }
            (Some(to), Ok((_, added))) => SwitchOutcome::Switched {
                from_id: choice.from_id.unwrap_or(usize::MAX),
                to_id: to,
                relearned_added: added,
                deleted: choice.deleted,
            },
            (None, Ok((id, _))) => {
                self.current = Some(id);
                SwitchOutcome::Relearned {
                    new_id: id,
                    deleted: choice.deleted,
                }
            }
        }
    }

    /// Steps 8-9, the cheap part of switching (no learning): marks the obstacle's cell
    /// known, deletes every stored path whose samples ahead of the vehicle come within
    /// `block_radius_m` of it (or enter its cell) and, when the current path was among
    /// them, switches to the remaining stored path farthest from the obstacle that can
    /// be joined from the vehicle's cell (see the module documentation). The
    /// obstacle's Gaussian is added by the next [`HgqPlanner::relearn`] or
    /// [`HgqPlanner::plan`].
    ///
    /// Both questions are lookups in the path set's index (`path_index`):
    /// the paths a new obstacle blocks are found from the entries of the cells within
    /// `block_radius_m` of it and of its own cells, then confirmed against the sample
    /// nearest to the vehicle; the join candidates from the entries of the window's
    /// reached cells, with each path's length to its end kept per sample. The cost
    /// depends on the window and the obstacle's neighbourhood, not on the paths'
    /// lengths (besides rewriting the joined path's first cells). The choice is
    /// exactly the one of a scan of every path (same distances, same tie-breaking).
    pub fn switch_path(&mut self, obs: &ObstacleEstimate, position: &Point) -> SwitchChoice {
        let mut choice = SwitchChoice {
            affected: false,
            deleted: 0,
            from_id: self.current,
            to_id: None,
            checked: 0,
        };
        if !obs.is_valid() {
            return choice;
        }
        let grid = self.world.grid.clone();
        // An obstacle placed in the goal's cell (a return drifted there; the goal's
        // cell is free by construction and the vehicle must go there) is not taken
        // in: marked, it made the goal unreachable on the known map, and its
        // negative Gaussian on the goal turned the learned values away from it
        // (paper_3d_300 seed 9173).
        let obs_cell = grid.cell_of(&obs.mean);
        if let Some((_, gc)) = self.goal {
            if obs_cell == Some(gc) {
                return choice;
            }
        }
        let vc = grid.cell_of(position);
        // The index's obstacle samples describe the known map before this obstacle.
        self.set.sync_obstacles(&self.world, self.world_gen);
        // The obstacle's cells (`ObstacleEstimate::cells`); with no marking radius
        // (the default) that is its own cell, kept on the stack.
        let heap: Vec<Cell>;
        let mut one = [Cell::new(0, 0, 0)];
        let own: &[Cell] = if self.params.mark_radius_m <= 0.0 {
            match obs_cell {
                Some(c) => {
                    one[0] = c;
                    &one
                }
                None => &[],
            }
        } else {
            heap = obs.cells(&grid, self.params.mark_radius_m);
            &heap
        };
        self.mark_cells_only(own, vc);
        let with_closed: Vec<Cell>;
        let ocs: &[Cell] = if self.close_new_passages {
            let closed = self.close_passages_beside(own, vc);
            with_closed = own.iter().chain(&closed).copied().collect();
            &with_closed
        } else {
            own
        };
        // Every cell of `ocs` but the vehicle's and the goal's is an obstacle now.
        let gc = self.goal.map(|g| g.1);
        self.set.mark_obstacles(
            ocs.iter()
                .copied()
                .filter(|c| Some(*c) != vc && Some(*c) != gc),
            self.world_gen,
        );
        self.new_obstacles.push(*obs);
        self.pending.push(*obs);
        let r2 = self.params.block_radius_m * self.params.block_radius_m;
        // Blocked (step 8): the last sample near the obstacle (within the radius or
        // in its cells) is not behind the sample nearest to the vehicle (the first
        // of equal distances).
        let (index, paths) = self.set.indexed(&grid);
        let k = paths.len();
        let mut last = Buf::<Option<usize>, 32>::new(k, None);
        index.last_near(
            &obs.mean,
            r2,
            ocs,
            |pos| paths[pos].samples.as_slice(),
            last.as_mut(),
        );
        let mut ids = Buf::<usize, 32>::new(k, usize::MAX);
        let mut deleted = 0;
        for (pos, p) in paths.iter().enumerate() {
            if last.as_mut()[pos].is_some_and(|j| index.ahead(pos, &p.samples, position, j)) {
                ids.as_mut()[deleted] = p.id;
                deleted += 1;
            }
        }
        let ids = &ids.as_mut()[..deleted];
        choice.affected = match self.current {
            None => true,
            Some(id) => ids.contains(&id),
        };
        for id in ids.iter() {
            self.set.retire(*id);
        }
        choice.deleted = deleted;
        self.stats.deleted += deleted as u64;
        if !choice.affected {
            return choice;
        }
        self.current = None;
        let Some(vc) = vc else { return choice };
        // Local window search from the vehicle's cell on the known map.
        let rad = window_radius(&grid, &self.params);
        let (index, paths) = self.set.indexed(&grid);
        choice.checked = paths.len();
        if !index.any_in_window(vc, rad) {
            // No stored path passes the window: none can be joined.
            return choice;
        }
        self.window.search(&self.world, vc, rad);
        let win = &self.window;
        // Per stored path, the join minimising window distance + rest of the path,
        // the first of equal totals (smallest sample index).
        let mut join = Buf::<Option<(f64, usize)>, 32>::new(paths.len(), None);
        let join = join.as_mut();
        for (w, g) in win.reached() {
            let base = win.moves(*w as usize) as f64 * grid.resolution;
            index.for_each_entry(*g as usize, |pos, i, rest, _| {
                let total = base + rest;
                if join[pos].is_none_or(|(t, j)| total < t || (total == t && i < j)) {
                    join[pos] = Some((total, i));
                }
            });
        }
        // Of the joinable paths free of known obstacles, the farthest from the
        // obstacle (clearance), then the shortest; the first in the set's order.
        // Every connection starts in the vehicle's cell; the search entered only
        // free cells after it.
        let mut best: Option<(f64, f64, usize, usize)> = None;
        let root_blocked = self.world.is_obstacle(vc);
        for (pos, p) in paths.iter().enumerate() {
            let Some((total, i)) = join[pos] else {
                continue;
            };
            if root_blocked || index.obstacle_after(pos, i) {
                continue;
            }
            let mut min_d2 = f64::INFINITY;
            let mut w = win
                .idx(p.cells[i])
                .expect("a joined cell lies in the window");
            loop {
                let d2 = (grid.center(win.reached_cell(w)) - obs.mean).norm_squared();
                if d2 < min_d2 {
                    min_d2 = d2;
                }
                match win.parent(w) {
                    Some(up) => w = up,
                    None => break,
                }
            }
            // Once the clearance is surely below the best one by more than the
            // tie tolerance, this path cannot be chosen: stop looking.
            let floor = match &best {
                Some((bc, _, _, _)) if *bc - 1e-9 > 0.0 => {
                    let t = *bc - 1e-9;
                    t * t * (1.0 - 1e-12)
                }
                _ => f64::NEG_INFINITY,
            };
            if min_d2 < floor {
                continue;
            }
            min_d2 = min_d2.min(index.min_d2_after(pos, &p.samples, &obs.mean, i, floor));
            if min_d2 < floor {
                continue;
            }
            let clear = min_d2.sqrt();
            let better = match &best {
                None => true,
                Some((bc, bt, _, _)) => {
                    clear > *bc + 1e-9 || ((clear - bc).abs() <= 1e-9 && total < *bt)
                }
            };
            if better {
                best = Some((clear, total, pos, i));
            }
        }
        if let Some((_, _, pos, i)) = best {
            let id = paths[pos].id;
            let to = paths[pos].cells[i];
            let n = win.path_len(to);
            let mut head = Buf::<Cell, 64>::new(n, to);
            win.path_into(to, head.as_mut());
            let head = head.as_mut();
            if !self.set.join(&self.world, id, i, head) {
                // The connection meets the path again further on: cut the loop.
                let mut cells = head.to_vec();
                if let Some(p) = self.set.get(id) {
                    cells.extend_from_slice(&p.cells[i + 1..]);
                }
                let cells = cut_loops(&grid, cells, &mut self.loop_scratch);
                self.set.replace(&grid, id, cells);
                self.set.sync_obstacles(&self.world, self.world_gen);
            }
            self.current = Some(id);
            choice.to_id = Some(id);
            self.stats.switches += 1;
        }
        choice
    }

    /// The switch as it was before the path index (a scan of every stored path's
    /// samples and a backward pass over every path's cells): the reference the
    /// index-based [`HgqPlanner::switch_path`] must agree with exactly.
    #[cfg(test)]
    pub(crate) fn switch_path_reference(
        &mut self,
        obs: &ObstacleEstimate,
        position: &Point,
    ) -> SwitchChoice {
        let mut choice = SwitchChoice {
            affected: false,
            deleted: 0,
            from_id: self.current,
            to_id: None,
            checked: 0,
        };
        if !obs.is_valid() {
            return choice;
        }
        let grid = self.world.grid.clone();
        let gc = self.goal.map(|g| g.1);
        if gc.is_some() && grid.cell_of(&obs.mean) == gc {
            return choice;
        }
        let vc = grid.cell_of(position);
        let mut ocs = obs.cells(&grid, self.params.mark_radius_m);
        for oc in &ocs {
            if Some(*oc) != vc && Some(*oc) != gc && self.world.set_obstacle(*oc, true) {
                self.world_gen += 1;
            }
        }
        if self.close_new_passages {
            let closed = self.close_passages_beside(&ocs, vc);
            ocs.extend(closed);
        }
        self.new_obstacles.push(*obs);
        self.pending.push(*obs);
        let r2 = self.params.block_radius_m * self.params.block_radius_m;
        // One pass per path: the sample nearest to the vehicle (the first of equal
        // distances) and the last sample that is near the obstacle; blocked when
        // that one is not behind the vehicle.
        let blocked = |p: &CandidatePath| -> bool {
            let mut best = (f64::INFINITY, 0usize);
            let mut last_near: Option<usize> = None;
            for (i, (s, c)) in p.samples.iter().zip(&p.cells).enumerate() {
                let d = (s - position).norm_squared();
                if d < best.0 {
                    best = (d, i);
                }
                if (s - obs.mean).norm_squared() <= r2 || ocs.contains(c) {
                    last_near = Some(i);
                }
            }
            last_near.is_some_and(|j| j >= best.1)
        };
        let ids: Vec<usize> = self
            .set
            .paths()
            .iter()
            .filter(|p| blocked(p))
            .map(|p| p.id)
            .collect();
        choice.affected = match self.current {
            None => true,
            Some(id) => ids.contains(&id),
        };
        for id in &ids {
            self.set.remove(*id);
        }
        choice.deleted = ids.len();
        self.stats.deleted += ids.len() as u64;
        if !choice.affected {
            return choice;
        }
        self.current = None;
        let Some(vc) = vc else { return choice };
        // Local window search from the vehicle's cell on the known map.
        let rad = window_radius(&grid, &self.params);
        let win = LocalBfs::new_reference(&self.world, vc, rad);
        let mut best: Option<(f64, f64, usize, usize, Vec<Cell>)> = None;
        // Move lengths by the number of axes a move changes (cells are neighbours).
        let step = [
            0.0,
            grid.resolution,
            2f64.sqrt() * grid.resolution,
            3f64.sqrt() * grid.resolution,
        ];
        for p in self.set.paths() {
            choice.checked += 1;
            // One backward pass: the cumulative length from each sample to the end
            // and the join minimising window distance + rest (the first of equal
            // totals, as a forward scan with a strict comparison would pick).
            let n = p.cells.len();
            let mut join: Option<(f64, usize)> = None;
            let mut rest = 0.0;
            for i in (0..n).rev() {
                if i + 1 < n {
                    let (a, b) = (p.cells[i], p.cells[i + 1]);
                    let k =
                        usize::from(a.x != b.x) + usize::from(a.y != b.y) + usize::from(a.z != b.z);
                    rest += step[k];
                }
                if let Some(d) = win.dist(p.cells[i]) {
                    let total = d * grid.resolution + rest;
                    if join.is_none_or(|(t, _)| total <= t) {
                        join = Some((total, i));
                    }
                }
            }
            let Some((total, i)) = join else { continue };
            let head = win.path_to(p.cells[i]);
            // One pass over the joined path: any obstacle on it, and its clearance.
            let mut min_d2 = f64::INFINITY;
            let mut hit = false;
            for c in head.iter().chain(&p.cells[i + 1..]) {
                if self.world.is_obstacle(*c) {
                    hit = true;
                    break;
                }
                let d2 = (grid.center(*c) - obs.mean).norm_squared();
                if d2 < min_d2 {
                    min_d2 = d2;
                }
            }
            if hit {
                continue;
            }
            let clear = min_d2.sqrt();
            let better = match &best {
                None => true,
                Some((bc, bt, _, _, _)) => {
                    clear > *bc + 1e-9 || ((clear - bc).abs() <= 1e-9 && total < *bt)
                }
            };
            if better {
                best = Some((clear, total, p.id, i, head));
            }
        }
        if let Some((_, _, id, i, mut cells)) = best {
            if let Some(p) = self.set.get(id) {
                cells.extend_from_slice(&p.cells[i + 1..]);
            }
            let cells = cut_loops(&grid, cells, &mut self.loop_scratch);
            self.set.replace(&grid, id, cells);
            self.current = Some(id);
            choice.to_id = Some(id);
            self.stats.switches += 1;
        }
        choice
    }

    /// Steps 10-11: adds the new obstacles' negative Gaussians, relearns the lower
    /// level from the previous Q (warm start) from the vehicle's cell and adds the new
    /// policy's path to the set. Returns the path's id and whether it was added (it
    /// may repeat a stored path), or why the goal cannot be reached. When no path is
    /// being followed, the relearned one becomes the current path. When the vehicle
    /// stands outside the block route it was given, the lower level cannot wait for
    /// a new one: it learns its own route from the vehicle's block (counted in
    /// [`PlannerStats::own_routes`]) and the path follows that.
    pub fn relearn(&mut self, position: &Point) -> Result<(usize, bool), String> {
        let Some((_, gc)) = self.goal else {
            return Err("no goal: plan first".into());
        };
        let Some(vc) = assign_state(&self.world.grid, 1, position) else {
            return Err("the vehicle's position is outside the map".into());
        };
        self.stats.relearns += 1;
        if !self.field_valid {
            self.rebuild_knowledge(&[vc, gc]);
        } else if !self.pending.is_empty() {
            let grid = self.world.grid.clone();
            for o in std::mem::take(&mut self.pending.0) {
                if let Some(og) = obstacle_gaussian(&grid, &o, &self.params) {
                    self.field.add(&grid, &og);
                }
            }
            self.learn_gen += 1;
        }
        if !reachable(&self.world, vc, gc) {
            return Err("the goal cannot be reached on the known map".into());
        }
        let on_route = self
            .legs_route
            .contains(&self.fine.index(self.fine.block_of(vc)));
        if !on_route {
            self.learn_routes(vc, None).map_err(|e| e.to_string())?;
        }
        self.learn_gen += 1;
        let cells = self
            .build_path(vc, &[])
            .ok_or_else(|| "the goal cannot be reached on the known map".to_string())?;
        self.fill_display();
        let grid = self.world.grid.clone();
        let (id, added) = match self.set.paths().iter().find(|p| p.cells == cells) {
            Some(p) => (p.id, false),
            None => (self.set.push(&grid, cells), true),
        };
        self.set.sync_obstacles(&self.world, self.world_gen);
        if self.current.is_none() {
            self.current = Some(id);
        }
        Ok((id, added))
    }
}

/// Joined legs (beyond the paper; [`HgqParams::join_legs`]): the route positions
/// `0..route.len()` cut into runs of consecutive blocks, each learned as one leg.
/// A run grows while the summed `side` of its blocks stays within `budget` cells (a
/// block wider than `budget` is a run of its own), so each leg's values span about
/// as many steps as the paper's per-block leg over two sub-blocks (section 4, "the
/// robot calculates the lower level ... inside the block. Then it moves to next
/// block"). Why: measured on `hgq bench`'s maps, a hand-over at every block border
/// (the leg ends on the first cell of the next block that looks closest to the
/// goal in open space) cost 6-13 % in 3D and 3-5 % on 2D maps at 30 % obstacles;
/// learning the route's blocks as one region removes it ("Where the excess over A*
/// came from", docs/bench.md).
pub(crate) fn join_legs(
    route: &[usize],
    side: impl Fn(usize) -> usize,
    budget: usize,
) -> Vec<std::ops::Range<usize>> {
    let mut out: Vec<std::ops::Range<usize>> = Vec::new();
    let mut sum = 0usize;
    for (j, b) in route.iter().enumerate() {
        let s = side(*b);
        match out.last_mut() {
            Some(r) if sum + s <= budget => {
                r.end = j + 1;
                sum += s;
            }
            _ => {
                out.push(j..j + 1);
                sum = s;
            }
        }
    }
    out
}

/// `n` values, on the stack when there are at most `N` (the K stored paths).
struct Buf<T: Copy, const N: usize> {
    arr: [T; N],
    heap: Vec<T>,
    n: usize,
}

impl<T: Copy, const N: usize> Buf<T, N> {
    fn new(n: usize, v: T) -> Self {
        Buf {
            arr: [v; N],
            heap: if n > N { vec![v; n] } else { Vec::new() },
            n,
        }
    }
    fn as_mut(&mut self) -> &mut [T] {
        if self.n > N {
            &mut self.heap
        } else {
            &mut self.arr[..self.n]
        }
    }
}

/// A vector whose clone keeps room for [`ROOMY`] more elements, so that the first
/// switch on a copy of the planner (step 8 records the new obstacle twice) does not
/// reallocate, as a long-lived planner's amortised pushes do not.
#[derive(Debug, PartialEq)]
struct Roomy<T>(Vec<T>);

const ROOMY: usize = 16;

impl<T: Clone> Clone for Roomy<T> {
    fn clone(&self) -> Self {
        let mut v = Vec::with_capacity(self.0.len() + ROOMY);
        v.extend_from_slice(&self.0);
        Roomy(v)
    }
}

impl<T> std::ops::Deref for Roomy<T> {
    type Target = Vec<T>;
    fn deref(&self) -> &Vec<T> {
        &self.0
    }
}

impl<T> std::ops::DerefMut for Roomy<T> {
    fn deref_mut(&mut self) -> &mut Vec<T> {
        &mut self.0
    }
}

/// The switch's window radius, cells: twice the block radius plus 2, at least 3.
fn window_radius(grid: &crate::world::Grid, p: &HgqParams) -> i32 {
    ((2.0 * p.block_radius_m / grid.resolution).ceil() as i32 + 2).max(3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid_search::{OpenEntry, TotalF64};
    use crate::world::{Connectivity, Grid, Shape};
    use proptest::prelude::*;
    use std::collections::BinaryHeap;

    /// Reference optimum: Dijkstra on the known map with the world's move costs.
    fn dijkstra(world: &World, from: Cell, to: Cell) -> Option<f64> {
        let g = &world.grid;
        let entry = |d: f64, c: Cell| OpenEntry {
            key: TotalF64(d),
            node: g.index(c) as u32,
        };
        let mut d = vec![f64::INFINITY; g.len()];
        let mut h = BinaryHeap::new();
        d[g.index(from)] = 0.0;
        h.push(entry(0.0, from));
        while let Some(OpenEntry {
            key: TotalF64(dc),
            node,
        }) = h.pop()
        {
            let c = g.cell(node as usize);
            if c == to {
                return Some(dc);
            }
            if dc > d[node as usize] {
                continue;
            }
            for (n, w) in world.free_neighbours(c) {
                let nd = dc + w;
                if nd < d[g.index(n)] {
                    d[g.index(n)] = nd;
                    h.push(entry(nd, n));
                }
            }
        }
        None
    }

    fn p2(x: f64, y: f64) -> Point {
        Point::new(x, y, 0.0)
    }

    /// The shipped `paper_2d.yaml` (launch_scripts/scenarios), fixed obstacles.
    fn paper_map() -> World {
        let bx = |x0: f64, y0: f64, x1: f64, y1: f64| Shape::Box {
            min: p2(x0, y0),
            max: p2(x1, y1),
        };
        let ci = |x: f64, y: f64, r: f64| Shape::Sphere {
            center: p2(x, y),
            radius: r,
        };
        let shapes = [
            bx(4.0, 8.0, 6.0, 12.0),
            bx(8.0, 3.0, 9.0, 7.0),
            ci(10.0, 10.0, 1.5),
            ci(15.0, 6.0, 1.2),
            bx(11.0, 15.0, 13.0, 18.0),
            bx(16.0, 11.0, 19.0, 12.0),
            Shape::Cell(Cell::new2(3, 15)),
            Shape::Cell(Cell::new2(6, 2)),
            Shape::Cell(Cell::new2(13, 8)),
            Shape::Cell(Cell::new2(2, 11)),
            Shape::Cell(Cell::new2(17, 2)),
        ];
        World::from_shapes(Grid::cells2(20, 20), &shapes, p2(1.5, 1.5), p2(15.5, 15.5)).unwrap()
    }

    /// A harder map: long walls that force the route around their ends.
    fn walls_map() -> World {
        let shapes = [
            Shape::Box {
                min: p2(10.0, 2.0),
                max: p2(11.0, 8.0),
            },
            Shape::Sphere {
                center: p2(5.0, 5.0),
                radius: 1.0,
            },
            Shape::Box {
                min: p2(3.0, 12.0),
                max: p2(13.0, 12.9),
            },
            Shape::Box {
                min: p2(14.0, 9.0),
                max: p2(14.9, 17.0),
            },
            Shape::Cell(Cell::new2(7, 3)),
        ];
        World::from_shapes(Grid::cells2(20, 20), &shapes, p2(1.5, 1.5), p2(15.5, 15.5)).unwrap()
    }

    /// Every path: free cells, consecutive samples are moves of the world, from
    /// `from` to `to`, length consistent.
    fn check_path(world: &World, p: &CandidatePath, from: Cell, to: Cell) {
        assert_eq!(p.cells.first(), Some(&from));
        assert_eq!(p.cells.last(), Some(&to));
        assert_eq!(p.cells.len(), p.samples.len());
        for c in &p.cells {
            assert!(world.is_free(*c), "path {} enters obstacle {c:?}", p.id);
        }
        for w in p.cells.windows(2) {
            assert!(
                world.free_neighbours(w[0]).any(|(n, _)| n == w[1]),
                "path {}: {:?} -> {:?} is not a move",
                p.id,
                w[0],
                w[1]
            );
        }
        let len = crate::world::polyline_length(&p.samples);
        assert!((len - p.length).abs() < 1e-9);
    }

    #[test]
    fn paper_2d_paths_are_near_optimal_valid_and_diverse() {
        let w = paper_map();
        let mut pl = HgqPlanner::new(w.clone(), &[3, 3], HgqParams::default()).unwrap();
        let out = pl.plan(w.start, w.goal).unwrap();
        let PlanOutcome::Reachable {
            paths, best_length, ..
        } = out
        else {
            panic!("{out:?}")
        };
        let opt = dijkstra(&w, w.start_cell(), w.goal_cell()).unwrap();
        assert!(best_length <= 1.10 * opt + 1e-9, "{best_length} vs {opt}");
        assert_eq!(paths, pl.path_set().len());
        assert_eq!(paths, 10, "{:?}", pl.stats());
        for p in pl.path_set().paths() {
            check_path(&w, p, w.start_cell(), w.goal_cell());
            assert!(p.length <= 1.5 * best_length + 1e-9);
        }
        assert!(pl.path_set().diversity() > 0.0);
        let route = pl.route().unwrap();
        assert_eq!(route.blocks.first(), Some(&Block::new(0, 0, 0)));
        assert_eq!(route.blocks.last(), Some(&Block::new(2, 2, 0)));
        assert_eq!(pl.current().unwrap().length, best_length);
        let st = pl.stats();
        assert!(
            st.sweeps > 0 && st.updates > 0 && st.block_steps > 0,
            "{st:?}"
        );
        // Eq. 5 surface: obstacles negative, near the goal high.
        assert_eq!(pl.q_value(&p2(8.5, 4.5)), -100.0);
        assert!(pl.q_value(&p2(15.5, 14.5)) > 40.0);
        assert!(pl.q_value(&p2(15.5, 15.5)) >= 100.0);
        // Deterministic.
        let mut pl2 = HgqPlanner::new(w.clone(), &[3, 3], HgqParams::default()).unwrap();
        pl2.plan(w.start, w.goal).unwrap();
        assert_eq!(pl.path_set(), pl2.path_set());
    }

    /// On a map whose walls make the upper level prefer obstacle-free blocks, the
    /// route (the method's block choice, paper 3.1) costs some length; the paths are
    /// still valid and the best stays close to the optimum.
    #[test]
    fn walls_map_paths_are_valid_and_close() {
        let w = walls_map();
        let mut pl = HgqPlanner::new(w.clone(), &[3, 3], HgqParams::default()).unwrap();
        pl.plan(w.start, w.goal).unwrap();
        let opt = dijkstra(&w, w.start_cell(), w.goal_cell()).unwrap();
        let best = pl.path_set().best().unwrap().length;
        assert!(best <= 1.25 * opt, "{best} vs {opt}");
        assert!(pl.path_set().len() >= 5);
        for p in pl.path_set().paths() {
            check_path(&w, p, w.start_cell(), w.goal_cell());
        }
    }

    #[test]
    fn open_300_map_reaches_goal_near_optimally() {
        let g = Grid::cells2(300, 300);
        let w = World::new(g, p2(2.5, 3.5), p2(296.5, 291.5));
        let p = HgqParams {
            paths: 1,
            ..Default::default()
        };
        let mut pl = HgqPlanner::new(w.clone(), &[3, 3], p).unwrap();
        let out = pl.plan(w.start, w.goal).unwrap();
        let PlanOutcome::Reachable { best_length, .. } = out else {
            panic!("{out:?}")
        };
        // Manhattan optimum with 4 moves.
        let opt = (296.0 - 2.0) + (291.0 - 3.0);
        assert!(best_length <= 1.01 * opt, "{best_length} vs {opt}");
        check_path(&w, pl.current().unwrap(), w.start_cell(), w.goal_cell());
        assert_eq!(pl.stats().fallbacks, 0);
        assert_eq!(pl.stats().widened, 0);
    }

    #[test]
    fn large_blocks_are_split_into_sub_goal_legs() {
        let mut w = World::new(Grid::cells2(40, 40), p2(1.5, 1.5), p2(37.5, 38.5));
        w.connectivity = Connectivity::Eight;
        for y in 5..35 {
            w.set_obstacle(Cell::new2(20, y), true);
        }
        let p = HgqParams {
            leg_max_cells: 5,
            paths: 3,
            ..Default::default()
        };
        let mut pl = HgqPlanner::new(w.clone(), &[2, 2], p).unwrap();
        assert_eq!(pl.fine.counts, [8, 8, 1]);
        let PlanOutcome::Reachable { best_length, .. } = pl.plan(w.start, w.goal).unwrap() else {
            panic!()
        };
        let opt = dijkstra(&w, w.start_cell(), w.goal_cell()).unwrap();
        assert!(best_length <= 1.15 * opt, "{best_length} vs {opt}");
        for c in pl.path_set().paths() {
            check_path(&w, c, w.start_cell(), w.goal_cell());
        }
        assert!(pl.legs_route.len() > 4);
    }

    #[test]
    fn obstacle_on_the_path_switches_to_another_stored_path() {
        let w = paper_map();
        let mut pl = HgqPlanner::new(w.clone(), &[3, 3], HgqParams::default()).unwrap();
        pl.plan(w.start, w.goal).unwrap();
        let cur = pl.current().unwrap().clone();
        let pos = cur.samples[2];
        let ob = cur.cells[12];
        let before = pl.path_set().len();
        let out = pl.new_obstacle(ObstacleEstimate::exact(w.grid.center(ob)), pos);
        let SwitchOutcome::Switched {
            from_id,
            to_id,
            relearned_added,
            deleted,
        } = out
        else {
            panic!("{out:?}")
        };
        assert_eq!(from_id, cur.id);
        assert_ne!(to_id, cur.id);
        assert!(deleted >= 1);
        assert!(pl.path_set().get(cur.id).is_none());
        let now = pl.current().unwrap();
        assert_eq!(now.id, to_id);
        assert!(!now.cells.contains(&ob));
        let known = pl.world().clone();
        assert!(known.is_obstacle(ob));
        check_path(&known, now, w.grid.cell_of(&pos).unwrap(), w.goal_cell());
        // The relearned policy's path joined the set (or repeats a stored one).
        assert_eq!(
            pl.path_set().len(),
            before - deleted + usize::from(relearned_added)
        );
        for p in pl.path_set().paths() {
            assert!(!p.cells.contains(&ob));
        }
        assert_eq!(pl.stats().switches, 1);
        assert_eq!(pl.stats().relearns, 1);
        // An obstacle far from the remaining path leaves it alone.
        let out = pl.new_obstacle(ObstacleEstimate::exact(p2(0.5, 19.5)), pos);
        assert!(matches!(out, SwitchOutcome::Unaffected { .. }), "{out:?}");
        assert_eq!(pl.current().unwrap().id, to_id);
    }

    #[test]
    fn a_new_obstacle_closes_the_one_cell_passage_it_opens() {
        // A charted wall x = 8, y = 4..=8 on a 20 x 20 map; a new obstacle at
        // (10, 6) leaves the one-cell passage (9, 6) between them.
        let mut w = World::new(Grid::cells2(20, 20), p2(1.5, 6.5), p2(18.5, 6.5));
        for y in 4..=8 {
            w.set_obstacle(Cell::new2(8, y), true);
        }
        let gap = Cell::new2(9, 6);
        let new = ObstacleEstimate::exact(p2(10.5, 6.5));
        let pos = p2(1.5, 6.5);
        for on in [false, true] {
            let mut pl = HgqPlanner::new(w.clone(), &[2, 2], HgqParams::default()).unwrap();
            pl.set_close_new_passages(on);
            pl.plan(w.start, w.goal).unwrap();
            pl.new_obstacle(new, pos);
            assert_eq!(pl.world().is_obstacle(gap), on, "closing {on}");
            // The gap and the two diagonal squeezes beside it, (9, 5) and (9, 7).
            assert_eq!(pl.new_passages_closed(), if on { 3 } else { 0 });
            for y in [5, 7] {
                assert_eq!(pl.world().is_obstacle(Cell::new2(9, y)), on);
            }
            let cur = pl.current().unwrap();
            assert!(!cur.cells.contains(&Cell::new2(10, 6)));
            if on {
                assert!(!cur.cells.contains(&gap));
                for p in pl.path_set().paths() {
                    assert!(!p.cells.contains(&gap), "path {} uses the closed gap", p.id);
                }
            }
        }
        // A passage that is the only way to the goal stays open.
        let mut w = World::new(Grid::cells2(20, 20), p2(1.5, 6.5), p2(18.5, 6.5));
        for y in 0..20 {
            if y != 6 {
                w.set_obstacle(Cell::new2(8, y), true);
            }
        }
        let mut pl = HgqPlanner::new(w.clone(), &[2, 2], HgqParams::default()).unwrap();
        pl.set_close_new_passages(true);
        pl.plan(w.start, w.goal).unwrap();
        pl.new_obstacle(ObstacleEstimate::exact(p2(10.5, 6.5)), pos);
        assert!(!pl.world().is_obstacle(Cell::new2(8, 6)));
        assert!(!pl.world().is_obstacle(gap));
        assert_eq!(pl.new_passages_closed(), 0);
        assert!(pl.current().is_some());
    }

    #[test]
    fn switch_without_stored_alternative_relearns() {
        let w = paper_map();
        let p = HgqParams {
            paths: 1,
            ..Default::default()
        };
        let mut pl = HgqPlanner::new(w.clone(), &[3, 3], p).unwrap();
        pl.plan(w.start, w.goal).unwrap();
        let cur = pl.current().unwrap().clone();
        let ob = cur.cells[8];
        let out = pl.new_obstacle(ObstacleEstimate::exact(w.grid.center(ob)), cur.samples[1]);
        let SwitchOutcome::Relearned { new_id, deleted } = out else {
            panic!("{out:?}")
        };
        assert_eq!(deleted, 1);
        let now = pl.current().unwrap();
        assert_eq!(now.id, new_id);
        check_path(pl.world(), now, cur.cells[1], w.goal_cell());
    }

    #[test]
    fn walling_off_the_goal_is_unreachable() {
        let w = paper_map();
        let mut pl = HgqPlanner::new(w.clone(), &[3, 3], HgqParams::default()).unwrap();
        pl.plan(w.start, w.goal).unwrap();
        let g = w.goal_cell();
        let pos = w.start;
        let mut last = None;
        for o in [[1, 0], [-1, 0], [0, 1], [0, -1]] {
            let c = g.offset([o[0], o[1], 0]);
            last = Some(pl.new_obstacle(ObstacleEstimate::exact(w.grid.center(c)), pos));
        }
        assert!(
            matches!(last, Some(SwitchOutcome::Unreachable { .. })),
            "{last:?}"
        );
        assert!(pl.current().is_none());
        // Planning again says so too.
        let out = pl.plan(w.start, w.goal).unwrap();
        assert!(matches!(out, PlanOutcome::Unreachable { .. }));
    }

    #[test]
    fn an_obstacle_in_the_goal_cell_is_not_taken_in() {
        // paper_3d_300 seed 9173: a return drifted into the goal's cell was marked,
        // so the relearn found the goal unreachable on the known map (the goal's
        // cell is free by construction; the vehicle must go there).
        let w = World::new(
            Grid::cells3(6, 6, 6),
            Point::new(0.5, 0.5, 0.5),
            Point::new(5.5, 5.5, 5.5),
        );
        let mut pl = HgqPlanner::new(w.clone(), &[2, 2, 2], HgqParams::default()).unwrap();
        pl.plan(w.start, w.goal).unwrap();
        let g = w.goal_cell();
        let near = Point::new(5.4, 5.6, 5.45);
        let out = pl.new_obstacle(ObstacleEstimate::exact(near), w.start);
        assert!(
            matches!(out, SwitchOutcome::Unaffected { deleted: 0 }),
            "{out:?}"
        );
        assert!(!pl.world().is_obstacle(g));
        let (id, _) = pl.relearn(&w.start).unwrap();
        let p = pl.path_set().paths().iter().find(|p| p.id == id).unwrap();
        check_path(pl.world(), p, w.start_cell(), g);
        // A neighbour of the goal is still taken in and avoided.
        let c = g.offset([-1, 0, 0]);
        pl.new_obstacle(ObstacleEstimate::exact(w.grid.center(c)), w.start);
        assert!(pl.world().is_obstacle(c));
        let cur = pl.current().unwrap();
        check_path(pl.world(), cur, w.start_cell(), g);
    }

    #[test]
    fn uncertain_obstacles_from_the_belief_are_avoided_widely() {
        let w = World::new(Grid::cells2(20, 20), p2(1.5, 10.5), p2(18.5, 10.5));
        let mut pl = HgqPlanner::new(w.clone(), &[1, 1], HgqParams::default()).unwrap();
        let est = ObstacleEstimate {
            mean: p2(10.5, 10.5),
            var: 2.0,
            hits: 5,
        };
        pl.set_obstacles(&[est]);
        pl.plan(w.start, w.goal).unwrap();
        let cur = pl.current().unwrap();
        assert!(pl.world().is_obstacle(Cell::new2(10, 10)));
        let clear = cur
            .samples
            .iter()
            .map(|s| (s - est.mean).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(clear >= 2.0, "clearance {clear}");
        // The Gaussian is visible in the value field around the obstacle.
        assert!(pl.q_value(&p2(11.5, 10.5)) < pl.q_value(&p2(11.5, 16.5)));
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let w = paper_map();
        let mut pl = HgqPlanner::new(w.clone(), &[3, 3], HgqParams::default()).unwrap();
        assert!(matches!(
            pl.plan(p2(-1.0, 1.0), w.goal),
            Err(PlanError::OutsideMap { key: "start", .. })
        ));
        assert!(matches!(
            pl.plan(w.start, p2(f64::NAN, 1.0)),
            Err(PlanError::OutsideMap { key: "goal", .. })
        ));
        assert!(matches!(
            pl.plan(p2(8.5, 4.5), w.goal),
            Err(PlanError::InsideObstacle { key: "start", .. })
        ));
        let bad = HgqParams {
            alpha: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            HgqPlanner::new(w.clone(), &[3, 3], bad),
            Err(PlanError::Params(_))
        ));
        assert!(matches!(
            HgqPlanner::new(w.clone(), &[3], HgqParams::default()),
            Err(PlanError::BadInput(_))
        ));
        assert!(matches!(
            HgqPlanner::new(w.clone(), &[30, 3], HgqParams::default()),
            Err(PlanError::BadInput(_))
        ));
        // Nothing planned: no route, no path; obstacles are still accepted.
        assert!(pl.route().is_none() && pl.current().is_none());
        let out = pl.new_obstacle(ObstacleEstimate::exact(p2(3.5, 3.5)), w.start);
        assert!(matches!(out, SwitchOutcome::Unreachable { .. }), "{out:?}");
    }

    #[test]
    fn three_d_plans_with_the_papers_ten_actions() {
        let mut w = World::new(
            Grid::cells3(10, 10, 10),
            Point::new(0.5, 0.5, 0.5),
            Point::new(9.5, 9.5, 9.5),
        );
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        use rand::Rng;
        for _ in 0..300 {
            let c = Cell::new(
                rng.gen_range(0..10),
                rng.gen_range(0..10),
                rng.gen_range(0..10),
            );
            if c != w.start_cell() && c != w.goal_cell() {
                w.set_obstacle(c, true);
            }
        }
        let mut pl = HgqPlanner::new(w.clone(), &[2, 2, 2], HgqParams::default()).unwrap();
        let out = pl.plan(w.start, w.goal).unwrap();
        let reach = reachable(&w, w.start_cell(), w.goal_cell());
        assert_eq!(matches!(out, PlanOutcome::Reachable { .. }), reach);
        if reach {
            let opt = dijkstra(&w, w.start_cell(), w.goal_cell()).unwrap();
            let best = pl.path_set().best().unwrap();
            assert!(best.length <= 1.2 * opt, "{} vs {opt}", best.length);
            for p in pl.path_set().paths() {
                check_path(&w, p, w.start_cell(), w.goal_cell());
            }
        }
    }

    #[test]
    fn join_legs_cuts_the_route_into_greedy_runs_within_the_budget() {
        let side = |b: usize| [5, 5, 5, 12, 3, 3, 20, 1][b];
        let route: Vec<usize> = (0..8).collect();
        let runs = join_legs(&route, side, 10);
        // 5+5 | 5 | 12 (alone: wider than the budget) | 3+3 | 20 | 1
        assert_eq!(runs, vec![0..2, 2..3, 3..4, 4..6, 6..7, 7..8]);
        assert_eq!(join_legs(&route, side, 1000), vec![0..8]);
        assert_eq!(join_legs(&route, side, 0).len(), 8);
        assert!(join_legs(&[], side, 10).is_empty());
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]
        #[test]
        fn join_legs_runs_partition_the_route_and_are_maximal(
            sides in proptest::collection::vec(1usize..30, 0..20), budget in 0usize..80,
        ) {
            let route: Vec<usize> = (0..sides.len()).collect();
            let runs = join_legs(&route, |b| sides[b], budget);
            let flat: Vec<usize> = runs.iter().flat_map(|r| r.clone()).collect();
            prop_assert_eq!(flat, route.clone());
            for (k, r) in runs.iter().enumerate() {
                let sum: usize = sides[r.clone()].iter().sum();
                prop_assert!(r.len() == 1 || sum <= budget);
                if let Some(next) = runs.get(k + 1) {
                    prop_assert!(sum + sides[next.start] > budget);
                }
            }
        }
    }

    /// The auto rule of `join_legs`: not on the paper's 4-connected 20 x 20 map
    /// (7-cell blocks: paper_2d learns block by block as before), on in 3D (paper10)
    /// and on 2D maps whose blocks are wider than 16 cells.
    #[test]
    fn legs_are_joined_in_3d_and_on_wide_blocks_only() {
        let pl = HgqPlanner::new(paper_map(), &[3, 3], HgqParams::default()).unwrap();
        assert!(!pl.joins_legs());
        assert_eq!(pl.corridor(), 2);
        let w3 = World::new(
            Grid::cells3(20, 20, 20),
            Point::new(1.5, 1.5, 1.5),
            Point::new(18.5, 18.5, 18.5),
        );
        let pl = HgqPlanner::new(w3, &[3, 3, 3], HgqParams::default()).unwrap();
        assert!(pl.joins_legs());
        assert_eq!(pl.corridor(), 4);
        let w50 = World::new(Grid::cells2(50, 50), p2(1.5, 1.5), p2(48.5, 48.5));
        let pl = HgqPlanner::new(w50.clone(), &[3, 3], HgqParams::default()).unwrap();
        assert!(pl.joins_legs());
        let off = HgqParams {
            join_legs: Some(false),
            ..Default::default()
        };
        assert!(!HgqPlanner::new(w50, &[3, 3], off).unwrap().joins_legs());
    }

    /// Issue 13 item 4: in 3D with the paper's 10 actions a block route whose
    /// blocks are learned one at a time forces the path through a hand-over cell at
    /// every block border and through the blocks in the route's order (e.g. both x
    /// blocks before the y ones, where the optimum runs diagonally); measured 9-17 %
    /// over the optimum on 20^3 maps. Joined legs come within a few percent on
    /// every seed here, and never do worse than block-by-block legs by more than noise.
    #[test]
    fn joined_legs_come_near_the_optimum_in_3d() {
        use rand::Rng;
        let mut worse = 0;
        let (mut sum_joined, mut sum_single) = (0.0, 0.0);
        let mut n = 0;
        for seed in 0..6u64 {
            let mut w = World::new(
                Grid::cells3(20, 20, 20),
                Point::new(1.5, 1.5, 1.5),
                Point::new(18.5, 18.5, 18.5),
            );
            let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
            for c in w.grid.cells().collect::<Vec<_>>() {
                if rng.gen::<f64>() < 0.2 {
                    w.set_obstacle(c, true);
                }
            }
            w.set_obstacle(w.start_cell(), false);
            w.set_obstacle(w.goal_cell(), false);
            if !reachable(&w, w.start_cell(), w.goal_cell()) {
                continue;
            }
            let opt = dijkstra(&w, w.start_cell(), w.goal_cell()).unwrap();
            let best = |join: bool| {
                let p = HgqParams {
                    join_legs: Some(join),
                    clearance_penalty: 0.0,
                    paths: 3,
                    ..Default::default()
                };
                let mut pl = HgqPlanner::new(w.clone(), &[3, 3, 3], p).unwrap();
                pl.plan(w.start, w.goal).unwrap();
                for c in pl.path_set().paths() {
                    check_path(&w, c, w.start_cell(), w.goal_cell());
                }
                pl.path_set().best().unwrap().length / opt
            };
            let (j, s) = (best(true), best(false));
            assert!(j <= 1.05, "seed {seed}: joined {j}");
            if j > s + 1e-9 {
                worse += 1;
            }
            sum_joined += j;
            sum_single += s;
            n += 1;
        }
        assert!(n >= 4);
        assert!(worse <= 1, "joined legs worse on {worse} of {n} seeds");
        assert!(
            sum_joined / (n as f64) < sum_single / (n as f64) - 0.03,
            "mean joined {} vs single {}",
            sum_joined / n as f64,
            sum_single / n as f64
        );
    }

    fn random_world(n: usize, m: usize, density: f64, seed: u64, eight: bool) -> World {
        use rand::Rng;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut w = World::new(Grid::cells2(n, m), p2(0.5, 0.5), p2(0.5, 0.5));
        if eight {
            w.connectivity = Connectivity::Eight;
        }
        for c in w.grid.cells().collect::<Vec<_>>() {
            if rng.gen::<f64>() < density {
                w.set_obstacle(c, true);
            }
        }
        w
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]
        #[test]
        fn random_worlds_give_valid_paths_iff_reachable(
            n in 6usize..25, m in 6usize..25, density in 0.0f64..0.4, seed in 0u64..10_000,
            bx in 1usize..4, by in 1usize..4, eight in any::<bool>(),
            sx in 0.0f64..1.0, sy in 0.0f64..1.0, gx in 0.0f64..1.0, gy in 0.0f64..1.0,
            join in proptest::option::of(any::<bool>()), leg_max in 2usize..12,
        ) {
            let mut w = random_world(n, m, density, seed, eight);
            let cell = |fx: f64, fy: f64| Cell::new2(((fx * n as f64) as i32).min(n as i32 - 1), ((fy * m as f64) as i32).min(m as i32 - 1));
            let (sc, gc) = (cell(sx, sy), cell(gx, gy));
            w.set_obstacle(sc, false);
            w.set_obstacle(gc, false);
            let bx = bx.min(n / 2);
            let by = by.min(m / 2);
            let p = HgqParams { paths: 4, join_legs: join, leg_max_cells: leg_max, ..Default::default() };
            let mut pl = HgqPlanner::new(w.clone(), &[bx, by], p).unwrap();
            let out = pl.plan(w.grid.center(sc), w.grid.center(gc)).unwrap();
            // The legs cover the lower level's route in order, once each.
            let covered: Vec<usize> = pl.leg_groups.iter().flat_map(|r| r.clone()).collect();
            prop_assert_eq!(covered, (0..pl.legs_route.len()).collect::<Vec<_>>());
            let reach = reachable(&w, sc, gc);
            prop_assert_eq!(matches!(out, PlanOutcome::Reachable { .. }), reach);
            if reach {
                let route = pl.route().unwrap();
                prop_assert_eq!(route.blocks[0], pl.blocks().block_of(sc));
                prop_assert_eq!(*route.blocks.last().unwrap(), pl.blocks().block_of(gc));
                for b in route.blocks.windows(2) {
                    prop_assert!(b[0].is_adjacent(b[1]));
                }
                prop_assert!(!pl.path_set().is_empty());
                for c in pl.path_set().paths() {
                    check_path(&w, c, sc, gc);
                }
                let opt = dijkstra(&w, sc, gc).unwrap();
                prop_assert!(pl.path_set().best().unwrap().length >= opt - 1e-9);
            }
        }
    }

    /// Timing printout, not an assertion: `cargo test --release -p hgq_core timing -- --ignored --nocapture`.
    /// Measurement harness (ignored): `HgqPlanner::plan` and one `switch_path` at
    /// 200 x 200, 20 % obstacles, 4-connected (`HGQ_EIGHT=1`: 8-connected), as in
    /// `timing_200x200_20_percent`; prints the medians of `HGQ_PLAN_REPS` (default 7)
    /// plans and 201 switches, each on a fresh clone (`HGQ_REFERENCE=1`: the scan
    /// the path index replaced). Under callgrind use
    /// `--toggle-collect='*HgqPlanner::plan_inner'` or `'*HgqPlanner::switch_path'`
    /// with `HGQ_PLAN_REPS=1`.
    #[test]
    #[ignore]
    fn bench_plan_switch_200x200_20_percent() {
        use std::time::Instant;
        let mut w = random_world(200, 200, 0.2, 42, false);
        let (sc, gc) = (Cell::new2(2, 2), Cell::new2(196, 197));
        for c in [sc, gc] {
            w.set_obstacle(c, false);
        }
        if std::env::var("HGQ_EIGHT").is_ok() {
            w.connectivity = Connectivity::Eight;
        }
        let reps: usize = std::env::var("HGQ_PLAN_REPS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(7);
        let join = std::env::var("HGQ_JOIN").ok().map(|v| v == "1");
        let params = HgqParams {
            join_legs: join,
            ..Default::default()
        };
        let base = HgqPlanner::new(w.clone(), &[3, 3], params).unwrap();
        let mut plans = Vec::new();
        let mut pl = base.clone();
        for _ in 0..reps {
            pl = base.clone();
            let t = Instant::now();
            pl.plan(w.grid.center(sc), w.grid.center(gc)).unwrap();
            plans.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let cur = pl.current().unwrap().clone();
        // `HGQ_SWITCH_AT_THIRD=1`: `hgq bench`'s geometry (the obstacle at a third of
        // the path, the vehicle 3 cells before it).
        let (vi, oi) = if std::env::var("HGQ_SWITCH_AT_THIRD").is_ok() {
            let oi = cur.cells.len() / 3;
            (oi - 3, oi)
        } else {
            (5, 40)
        };
        let pos = cur.samples[vi];
        let ob = ObstacleEstimate::exact(cur.samples[oi]);
        let mut sw = Vec::new();
        for _ in 0..if reps > 1 { 201 } else { 1 } {
            let mut pl2 = pl.clone();
            let reference = std::env::var("HGQ_REFERENCE").is_ok();
            let t = Instant::now();
            let ch = if reference {
                pl2.switch_path_reference(&ob, &pos)
            } else {
                pl2.switch_path(&ob, &pos)
            };
            sw.push(t.elapsed().as_secs_f64() * 1e6);
            assert!(ch.to_id.is_some());
        }
        println!(
            "plan median {:.1} ms over {reps}; switch_path median {:.1} us; lengths {:?}",
            crate::stats::median(&plans),
            crate::stats::median(&sw),
            pl.path_set()
                .paths()
                .iter()
                .map(|p| p.length)
                .collect::<Vec<_>>()
        );
    }

    #[test]
    #[ignore]
    fn timing_200x200_20_percent() {
        use std::time::Instant;
        let mut w = random_world(200, 200, 0.2, 42, false);
        let (sc, gc) = (Cell::new2(2, 2), Cell::new2(196, 197));
        for c in [sc, gc] {
            w.set_obstacle(c, false);
        }
        for conn in [Connectivity::Four, Connectivity::Eight] {
            w.connectivity = conn;
            let mut pl = HgqPlanner::new(w.clone(), &[3, 3], HgqParams::default()).unwrap();
            let t = Instant::now();
            let out = pl.plan(w.grid.center(sc), w.grid.center(gc)).unwrap();
            let dt = t.elapsed();
            let opt = dijkstra(&w, sc, gc);
            println!(
                "{conn:?}: plan {:?}  {:?}  opt {:?}  stats {:?}",
                dt,
                out,
                opt,
                pl.stats()
            );
            println!(
                "  lengths {:?} diversity {:.2}",
                pl.path_set()
                    .paths()
                    .iter()
                    .map(|p| p.length)
                    .collect::<Vec<_>>(),
                pl.path_set().diversity()
            );
            let cur = pl.current().unwrap().clone();
            let pos = cur.samples[5];
            let ob = ObstacleEstimate::exact(cur.samples[40]);
            let mut pl2 = pl.clone();
            let t = Instant::now();
            let ch = pl2.switch_path(&ob, &pos);
            let dt_switch = t.elapsed();
            let t = Instant::now();
            let rl = pl2.relearn(&pos);
            let dt_relearn = t.elapsed();
            println!(
                "  switch_path {:?} {:?}; relearn {:?} {:?}",
                dt_switch,
                ch,
                dt_relearn,
                rl.map(|r| r.1)
            );
        }
    }
}

/// The index-based switch (steps 8-9) against the scan it replaces, on random worlds,
/// obstacles and vehicle positions, over sequences of switches and relearns.
#[cfg(test)]
mod switch_equivalence {
    use super::*;
    use crate::world::{Connectivity, Grid};
    use proptest::prelude::*;

    #[derive(Debug, Clone)]
    struct Step {
        /// Where on the current path the obstacle goes (fraction of its samples).
        at: f64,
        /// Offset of the obstacle's mean from that sample, m.
        off: [f64; 3],
        /// Samples the vehicle is behind the obstacle, and its offset, m.
        back: usize,
        voff: [f64; 2],
        /// Put the obstacle and the vehicle anywhere on the map instead.
        anywhere: Option<([f64; 3], [f64; 3])>,
        relearn: bool,
    }

    #[derive(Debug, Clone)]
    struct Case {
        dims: usize,
        side: [usize; 3],
        density: f64,
        seed: u64,
        conn: usize,
        paths: usize,
        block_radius_m: f64,
        mark_radius_m: f64,
        resolution: f64,
        close: bool,
        steps: Vec<Step>,
    }

    fn step() -> impl Strategy<Value = Step> {
        (
            0.0f64..1.0,
            prop_oneof![
                3 => (-0.5f64..0.5, -0.5f64..0.5, -0.3f64..0.3),
                1 => (-2.0f64..2.0, -2.0f64..2.0, -1.0f64..1.0),
            ],
            0usize..6,
            (-0.45f64..0.45, -0.45f64..0.45),
            prop::option::weighted(
                0.15,
                (
                    (0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0),
                    (-0.1f64..1.1, 0.0f64..1.0, 0.0f64..1.0),
                ),
            ),
            prop::bool::weighted(0.6),
        )
            .prop_map(|(at, off, back, voff, anywhere, relearn)| Step {
                at,
                off: [off.0, off.1, off.2],
                back,
                voff: [voff.0, voff.1],
                anywhere: anywhere.map(|(o, v)| ([o.0, o.1, o.2], [v.0, v.1, v.2])),
                relearn,
            })
    }

    fn case() -> impl Strategy<Value = Case> {
        case_in(8..26, 5..9)
    }

    /// Cases on maps of `side` cells (2D) or `side3` (3D).
    fn case_in(
        side: std::ops::Range<usize>,
        side3: std::ops::Range<usize>,
    ) -> impl Strategy<Value = Case> {
        (
            prop::bool::weighted(0.25),
            (side.clone(), side, side3),
            0.0f64..0.3,
            any::<u64>(),
            0usize..3,
            1usize..9,
            (0.3f64..2.5, prop::option::weighted(0.3, 0.0f64..1.2)),
            prop::sample::select(vec![1.0, 1.0, 0.5, 2.0]),
            prop::bool::weighted(0.3),
            prop::collection::vec(step(), 1..6),
        )
            .prop_map(
                |(three, (a, b, c), density, seed, conn, paths, (br, mr), res, close, steps)| {
                    let dims = if three { 3 } else { 2 };
                    let side = if three { [c, c + 1, c] } else { [a, b, 1] };
                    Case {
                        dims,
                        side,
                        density,
                        seed,
                        conn,
                        paths,
                        block_radius_m: br,
                        mark_radius_m: mr.unwrap_or(0.0),
                        resolution: res,
                        close,
                        steps,
                    }
                },
            )
    }

    fn world(c: &Case) -> World {
        use rand::Rng;
        let size: Vec<f64> = (0..c.dims)
            .map(|k| c.side[k] as f64 * c.resolution)
            .collect();
        let grid = Grid::new(c.dims, &size, c.resolution).unwrap();
        let z = |k: f64| if c.dims == 3 { k } else { 0.0 };
        let r = c.resolution;
        let start = Point::new(1.5 * r, 1.5 * r, z(1.5 * r));
        let goal = Point::new(
            size[0] - 1.5 * r,
            size[1] - 1.5 * r,
            z(size.get(2).copied().unwrap_or(0.0) - 1.5 * r),
        );
        let mut w = World::new(grid, start, goal);
        w.connectivity = match (c.dims, c.conn) {
            (2, 0) | (2, 2) => Connectivity::Four,
            (2, _) => Connectivity::Eight,
            (_, 0) => Connectivity::Paper10,
            (_, 1) => Connectivity::Six,
            _ => Connectivity::TwentySix,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(c.seed);
        for cell in w.grid.cells().collect::<Vec<_>>() {
            if rng.gen::<f64>() < c.density {
                w.set_obstacle(cell, true);
            }
        }
        let (s, g) = (w.start_cell(), w.goal_cell());
        w.set_obstacle(s, false);
        w.set_obstacle(g, false);
        w
    }

    /// Same observable state: paths, current path, known map, counters.
    fn same(a: &HgqPlanner, b: &HgqPlanner) -> Result<(), TestCaseError> {
        prop_assert_eq!(a.path_set().paths(), b.path_set().paths());
        prop_assert_eq!(a.current, b.current);
        prop_assert_eq!(a.world.occupancy(), b.world.occupancy());
        prop_assert_eq!(a.world_gen, b.world_gen);
        prop_assert_eq!(a.stats, b.stats);
        prop_assert_eq!(&a.new_obstacles, &b.new_obstacles);
        // The index describes the stored paths and the known map.
        let synced = a.set.check_index(Some((&a.world, a.world_gen)));
        prop_assert!(synced.is_ok(), "index: {:?}", synced);
        Ok(())
    }

    /// Runs the case; returns (switches, current path blocked, joins to another
    /// path, deletions).
    fn run(c: &Case) -> Result<(u64, u64, u64, u64), TestCaseError> {
        let w = world(c);
        let blocks = vec![2; c.dims];
        let params = HgqParams {
            paths: c.paths,
            block_radius_m: c.block_radius_m,
            mark_radius_m: c.mark_radius_m,
            ..Default::default()
        };
        let Ok(mut a) = HgqPlanner::new(w.clone(), &blocks, params) else {
            return Ok((0, 0, 0, 0));
        };
        a.set_close_new_passages(c.close);
        if a.plan(w.start, w.goal).is_err() {
            return Ok((0, 0, 0, 0));
        }
        let mut b = a.clone();
        same(&a, &b)?;
        let size = w.grid.size;
        let mut n = (0, 0, 0, 0);
        for st in &c.steps {
            let (mean, pos) = match (a.current().cloned(), st.anywhere) {
                (Some(cur), None) => {
                    let k =
                        ((st.at * cur.samples.len() as f64) as usize).min(cur.samples.len() - 1);
                    let v = k.saturating_sub(st.back);
                    let o = cur.samples[k];
                    let z = if c.dims == 3 { st.off[2] } else { 0.0 };
                    let mean = Point::new(o.x + st.off[0], o.y + st.off[1], o.z + z);
                    let s = cur.samples[v];
                    (mean, Point::new(s.x + st.voff[0], s.y + st.voff[1], s.z))
                }
                (_, any) => {
                    let (o, v) = any.unwrap_or(([0.5; 3], [0.3; 3]));
                    let p = |f: [f64; 3]| {
                        Point::new(
                            f[0] * size[0],
                            f[1] * size[1],
                            if c.dims == 3 { f[2] * size[2] } else { 0.0 },
                        )
                    };
                    (p(o), p(v))
                }
            };
            let ob = ObstacleEstimate::exact(mean);
            let ca = a.switch_path(&ob, &pos);
            let cb = b.switch_path_reference(&ob, &pos);
            prop_assert_eq!(ca, cb, "obstacle {:?} vehicle {:?}", mean, pos);
            same(&a, &b)?;
            n.0 += 1;
            n.1 += u64::from(ca.affected);
            n.2 += u64::from(ca.to_id.is_some());
            n.3 += ca.deleted as u64;
            if st.relearn && ca.affected {
                let ra = a.relearn(&pos);
                let rb = b.relearn(&pos);
                prop_assert_eq!(ra, rb);
                same(&a, &b)?;
            }
        }
        Ok(n)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(
            std::env::var("HGQ_SWITCH_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(96)
        ))]

        /// The switch's choice (deleted paths, path switched to, join point, joined
        /// cells) and the whole path set after it are identical to the scan's.
        #[test]
        fn index_switch_equals_the_scan(c in case()) {
            run(&c)?;
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(
            std::env::var("HGQ_SWITCH_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(96) / 8
        ))]

        /// The same on larger maps, where paths span several chunk boxes.
        #[test]
        fn index_switch_equals_the_scan_on_larger_maps(c in case_in(60..110, 14..22)) {
            run(&c)?;
        }
    }

    /// The proptest's cases do exercise the switch: over fixed seeds, paths are
    /// deleted and joins happen (the equivalence is not vacuous).
    #[test]
    fn the_cases_switch_and_join() {
        use proptest::strategy::ValueTree;
        use proptest::test_runner::{Config, TestRng, TestRunner};
        let mut runner = TestRunner::new_with_rng(
            Config::default(),
            TestRng::from_seed(proptest::test_runner::RngAlgorithm::ChaCha, &[7; 32]),
        );
        let mut total = (0, 0, 0, 0);
        for _ in 0..40 {
            let c = case().new_tree(&mut runner).unwrap().current();
            let n = run(&c).unwrap();
            total = (total.0 + n.0, total.1 + n.1, total.2 + n.2, total.3 + n.3);
        }
        eprintln!("switches, blocked, joins, deletions: {total:?}");
        assert!(total.0 >= 40, "{total:?}");
        assert!(total.2 >= 20, "joins {total:?}");
        assert!(total.3 >= 40, "deletions {total:?}");
    }

    #[test]
    fn the_planner_counts_the_block_routes_it_learns_itself() {
        let w = World::new(
            crate::world::Grid::cells2(12, 12),
            Point::new(0.5, 0.5, 0.0),
            Point::new(10.5, 10.5, 0.0),
        );
        let route = [
            Block::new(0, 0, 0),
            Block::new(0, 1, 0),
            Block::new(1, 1, 0),
        ];
        let mut given = HgqPlanner::new(w.clone(), &[2, 2], HgqParams::default()).unwrap();
        given
            .plan_on_route(w.start, w.goal, &route)
            .expect("planned on the given route");
        assert_eq!(given.stats().own_routes, 0, "the given route is followed");
        let mut own = HgqPlanner::new(w.clone(), &[2, 2], HgqParams::default()).unwrap();
        own.plan(w.start, w.goal).expect("planned");
        assert_eq!(own.stats().own_routes, 1);
        assert!(matches!(
            given.plan_on_route(w.start, w.goal, &[]),
            Err(PlanError::BadInput(_))
        ));
    }
}
