//! The paper's Fig. 1 experiment as a library function: how many environment steps
//! flat Q-learning and hierarchical Q-learning need to converge on the same world
//! (paper 3.1: "flat RL needs about three times more time to converge than
//! hierarchical RL"). `hgq reproduce` and `hgq bench` only call [`compare`] /
//! [`flat_convergence`] / [`hierarchical_convergence`]; wall-clock seconds are
//! measured by the caller (hgq_core has no clocks).
//!
//! # The two learners
//!
//! Both are the same tabular learner, [`RegionQ`] (standard update
//! `Q(s,a) += alpha (r + gamma max Q(s',a') - Q(s,a))`, rewards +100 goal /
//! -100 blocked move (stay in place) / 0, Q initialised to 0, see
//! [`crate::flat_q`]), with the SAME alpha, gamma, rewards, epsilon schedule,
//! per-episode step cap, convergence criterion and budgets, all from one
//! [`ConvergenceParams`].
//!
//! - **Flat** ([`flat_convergence`]): one learner over every cell, episodes from the
//!   world's start to its goal.
//! - **Hierarchical** ([`hierarchical_convergence`], paper 3.1 and section 4: "after
//!   calculating the proper blocks ... the robot start from the first block to the
//!   next one ... calculates the lower level of HQ-learning to find optimal policy
//!   inside the block. Then it moves to next block"):
//!   1. *Upper level.* The obstacles of the world, as exact estimates (the map the
//!      paper's step 2 gathers with its sensors; the cost of that exploration is
//!      **not** counted for the hierarchical learner, and flat Q-learning gets no
//!      such map: this is the information advantage the paper's method assumes),
//!      give the block statistics ([`block_stats`]); [`learn_block_route`] learns the
//!      block route. Each of its block transitions is costed as
//!      [`ConvergenceParams::upper_step_cost`] environment steps (default 1, i.e.
//!      one upper-level step counts like one cell move; the upper level learns on
//!      the block model, so this is a cost of computation rather than of driving;
//!      set it to the block side in cells to charge an upper step like the cell
//!      moves it stands for).
//!   2. *Lower level* ([`LowerLevel`]; `Auto`, the default, takes `Block` on a
//!      paper-sized split of at most 3 blocks per axis and `Lookahead` on a finer
//!      one). `Block`, the paper's: for each route block in turn a fresh `RegionQ` learns from
//!      the block's entry cell (the start, then the cell where the previous block's
//!      greedy sub-path ended) to a sub-goal: any free cell of the next route block
//!      (for the last block: the goal cell). Moves are restricted to the block plus
//!      [`ConvergenceParams::margin_cells`] cells around it (and the sub-goal cells);
//!      leaving the region is a blocked move (-100, stay). The epsilon schedule
//!      restarts for each block (each is a fresh learning problem). A block is done
//!      when its greedy sub-path meets the criterion below against the BFS optimum
//!      *inside its region*; then the next block starts.
//!
//!      `Lookahead`, for many small blocks (measured on 50 x 50 to 200 x 200 maps
//!      with 20 % obstacles and 16-cell blocks, where `Block` converged on few
//!      seeds): the learner of route block `k` uses blocks `k` and `k + 1` (each
//!      grown by the margin) and learns toward any free cell of block `k + 2`
//!      (the goal when block `k + 1` is the last); its greedy path is kept up to
//!      its first cell in a later route block, where the next learner starts, so
//!      each block is left at a cell from which the next block can be crossed
//!      well. Its Q starts optimistic from the map's geometry, `Q(c, a) =
//!      goal_reward * gamma^h(c + a)` with `h` the fewest moves from the cell `a`
//!      leads to into the targets' box on an obstacle-free grid (the value the
//!      move would have without obstacles; untried detours then look better
//!      than a known longer way, so a learner does not lock onto the first way
//!      it found). Each problem is learned to its optimum (tolerance 0, the
//!      global check below keeps `tol`); one whose targets cannot be reached
//!      inside its region ends the run at once, not converged. The learner whose
//!      targets are the goal keeps its whole path and is the last.
//!   3. The per-block greedy sub-paths are chained into one path from start to goal,
//!      and the chained path is checked once more with the same criterion against
//!      the *global* BFS optimum (the policies are frozen by then, so one check
//!      suffices). A route that forces a detour longer than the tolerance is an
//!      honest `converged == false`.
//!
//! # Convergence criterion (both learners)
//!
//! After every episode the greedy policy (ties to the lowest action index) is
//! rolled out from the start *on the Q table* (no environment steps are counted for
//! this evaluation) and stopped at the first revisited cell. The check **passes**
//! when the rollout enters the goal with `moves <= (1 + tol) * optimum`, where
//! `optimum` is the BFS fewest moves over the same action set. The learner has
//! **converged at episode E** when the checks after episodes `E, E+1, ...,
//! E+window-1` all pass; its `steps` (`episodes`) are the environment steps
//! (episodes) taken up to and including episode E. The `window - 1` confirming
//! episodes are spent but not counted (reported in `steps_spent`). For the
//! hierarchical learner `steps` is the upper level's cost plus the sum over route
//! blocks of each block's steps up to its own E.
//!
//! The hierarchical learner thus uses what it knows and flat Q-learning does not:
//! the obstacle map (upper level) and, with `Lookahead`, the goal's position and
//! the grid's geometry (the initial Q). Flat Q-learning with the same initial Q
//! is not part of the paper's comparison; it is a control
//! ([`ConvergenceParams::flat_open_space_init`]), run by `hgq bench`.
//!
//! # Budgets
//!
//! Learning stops, not converged, when `max_episodes` episodes or `max_steps`
//! environment steps have been spent (for the hierarchical learner: lower-level
//! episodes summed over blocks; steps including the upper level's). An unreachable
//! goal therefore ends with `converged == false` after at most the budget. An
//! episode ends after `max(max_episode_steps, episode_steps_per_cell * cells of
//! the learner's region)` steps (1000 on the paper's 20 x 20 map for both
//! learners; 25 000 for flat Q-learning on 100 x 100).

use crate::blocks::{Block, BlockGrid};
use crate::flat_q::RegionQ;
use crate::obstacle::ObstacleEstimate;
use crate::params::HgqParams;
use crate::stats::median;
use crate::upper::{block_stats, learn_block_route, PlanError};
use crate::world::{Cell, Connectivity, World};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// The settings shared by both learners of the Fig. 1 experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ConvergenceParams {
    /// alpha, gamma, the rewards and the upper level's settings (paper section 4:
    /// alpha 0.7, gamma 0.5, +100 / -100 / 0). With gamma 0.5 the goal's value
    /// `d` moves away is `100 * 0.5^d`: tiny, but ordered in f64 up to d ~ 1000.
    /// Q starts at 0 (no optimistic initial values).
    pub hgq: HgqParams,
    /// Epsilon of the first episode of a learning problem. Default 1.0: nothing is
    /// known yet, so the first episode is a random walk.
    pub epsilon_start: f64,
    /// Floor the epsilon decays to. Default 0.1, the textbook epsilon-greedy rate
    /// (Sutton and Barto). A floor must stay well above 0: a lower-level block
    /// has many sub-goal cells, and with a floor of 0.01 (and start 0.2, decay
    /// 0.95) the learner locks onto the first sub-goal cell it happened to find
    /// and, on the paper-like map, 8 of 10 hierarchical runs never reached the
    /// block's optimum within 20 000 episodes.
    pub epsilon_end: f64,
    /// Per-episode decay: `eps(e) = end + (start - end) * decay^e`, `e` from 0.
    /// Default 0.99 (epsilon is about 0.43 after 100 episodes). Greedy ties
    /// (untried actions are all at 0) are broken at random on top of this.
    pub epsilon_decay: f64,
    /// Steps after which an episode ends without reaching its goal. Default 1000
    /// (2.5 x the 400 cells of the paper's map: an early random walk usually finds
    /// the goal or the values around it within one episode).
    pub max_episode_steps: usize,
    /// Relative tolerance on the greedy path's length against the BFS optimum.
    /// Default 0.1 (on the paper's map, about one 2-move detour on a 28-move path).
    pub tol: f64,
    /// Consecutive passing checks needed. Default 3.
    pub window: usize,
    /// Budget of episodes. Default 20 000.
    pub max_episodes: usize,
    /// Budget of environment steps. Default 5 000 000.
    pub max_steps: u64,
    /// Cells of margin around a route block that its lower-level learner may also
    /// use. Default 1: lets a sub-path round an obstacle on a block border while
    /// keeping each sub-problem small.
    pub margin_cells: usize,
    /// Environment steps charged per upper-level block transition. Default 1.
    pub upper_step_cost: u64,
    /// Initial value of every Q entry of both learners. Default 0 (no optimism):
    /// the paper's rewards stay the only signal. A positive value (e.g. 100)
    /// makes both learners try every state-action pair before exploiting.
    /// (`LowerLevel::Lookahead` sets its own initial Q, see the module doc.)
    pub q_init: f64,
    /// Per-episode step cap per cell of the learner's region: an episode ends
    /// after `max(max_episode_steps, episode_steps_per_cell * cells)` steps.
    /// Default 2.5, the ratio of the default cap to the paper's 400 cells, so
    /// paper_2d keeps 1000 for both learners while a random walk that has to
    /// find the goal on a bigger map gets a longer episode (with 1000 steps, flat
    /// Q-learning on 50 x 50 maps never converged within 5 M steps; with 6250 it
    /// needs about 2 M).
    pub episode_steps_per_cell: f64,
    /// The hierarchical learner's lower level (see the module doc). Default
    /// `Auto`.
    pub lower: LowerLevel,
    /// Flat Q-learning starts from the same optimistic Q as
    /// `LowerLevel::Lookahead` (toward the goal cell) instead of `q_init`. Default
    /// false (the paper's flat learner knows nothing of the goal); true is a
    /// control that separates what the hierarchy gains from what the initial Q
    /// gains.
    pub flat_open_space_init: bool,
}

/// How the hierarchical learner learns its route blocks (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LowerLevel {
    /// `Block` on a paper-sized split (at most 3 blocks per axis), `Lookahead`
    /// on a finer one.
    #[default]
    Auto,
    /// One learner per route block toward the next block, Q from `q_init`,
    /// checked against the block's optimum with `tol` (paper 3.1, section 4).
    Block,
    /// One learner per route block over it and the next, toward the block after,
    /// optimistic initial Q, learned to its optimum.
    Lookahead,
}

impl LowerLevel {
    /// `Block` or `Lookahead` for the split `bg` (`Auto` resolved).
    pub fn resolve(self, bg: &BlockGrid) -> LowerLevel {
        match self {
            LowerLevel::Auto if bg.is_paper_sized() => LowerLevel::Block,
            LowerLevel::Auto => LowerLevel::Lookahead,
            other => other,
        }
    }
}

impl Default for ConvergenceParams {
    fn default() -> Self {
        ConvergenceParams {
            hgq: HgqParams::default(),
            epsilon_start: 1.0,
            epsilon_end: 0.1,
            epsilon_decay: 0.99,
            max_episode_steps: 1000,
            tol: 0.1,
            window: 3,
            max_episodes: 20_000,
            max_steps: 5_000_000,
            margin_cells: 1,
            upper_step_cost: 1,
            q_init: 0.0,
            episode_steps_per_cell: 2.5,
            lower: LowerLevel::Auto,
            flat_open_space_init: false,
        }
    }
}

impl ConvergenceParams {
    /// Epsilon of episode `e` (0-based) of one learning problem.
    pub fn epsilon(&self, e: usize) -> f64 {
        let d = self.epsilon_decay.powi(e.min(i32::MAX as usize) as i32);
        self.epsilon_end + (self.epsilon_start - self.epsilon_end) * d
    }

    /// The step cap of one episode of a learner whose region has `cells` cells.
    pub fn episode_cap(&self, cells: usize) -> usize {
        let per = (self.episode_steps_per_cell * cells as f64).ceil();
        if per > self.max_episode_steps as f64 {
            per as usize
        } else {
            self.max_episode_steps
        }
    }

    /// Checks the ranges; errors name the key.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.hgq.validate()?;
        let bad = |k: &str| Err(PlanError::BadInput(format!("convergence.{k} out of range")));
        let unit = |v: f64| v.is_finite() && (0.0..=1.0).contains(&v);
        if !unit(self.epsilon_start) {
            return bad("epsilon_start");
        }
        if !unit(self.epsilon_end) {
            return bad("epsilon_end");
        }
        if !unit(self.epsilon_decay) {
            return bad("epsilon_decay");
        }
        if self.max_episode_steps == 0 {
            return bad("max_episode_steps");
        }
        if !(self.tol.is_finite() && self.tol >= 0.0) {
            return bad("tol");
        }
        if self.window == 0 {
            return bad("window");
        }
        if !self.q_init.is_finite() {
            return bad("q_init");
        }
        if !(self.episode_steps_per_cell.is_finite() && self.episode_steps_per_cell >= 0.0) {
            return bad("episode_steps_per_cell");
        }
        Ok(())
    }
}

/// One learner's run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceRun {
    /// Whether the criterion was met within the budgets.
    pub converged: bool,
    /// Environment steps to convergence (see the module doc); all steps spent when
    /// not converged.
    pub steps: u64,
    /// Episodes to convergence (hierarchical: upper + lower); all spent when not
    /// converged.
    pub episodes: usize,
    /// `(environment steps so far, greedy path moves or NaN)` after every
    /// (lower-level) episode, for plotting Fig. 1. NaN when the greedy (chained)
    /// path does not reach the goal; for the hierarchical learner that is every
    /// point before the last route block is learned.
    pub curve: Vec<(u64, f64)>,
    /// Steps of every (lower-level) episode in order: the classic learning curve.
    pub episode_steps: Vec<u64>,
    /// Every environment step spent, confirming episodes included.
    pub steps_spent: u64,
    /// Every episode spent.
    pub episodes_spent: usize,
    /// The BFS optimum from start to goal in moves (`None`: unreachable).
    pub optimum: Option<usize>,
    /// The final greedy (chained) path, start and goal included, if it reaches the goal.
    pub path: Option<Vec<Cell>>,
    /// Hierarchical only: the block route (empty for flat).
    pub route: Vec<Block>,
    /// Hierarchical only: the upper level's steps as charged (`route steps *
    /// upper_step_cost`), included in `steps`.
    pub upper_steps: u64,
    /// Hierarchical only: the upper level's episodes, included in `episodes`.
    pub upper_episodes: usize,
}

fn passes(path: &Option<Vec<Cell>>, optimum: Option<usize>, tol: f64) -> bool {
    match (path, optimum) {
        (Some(p), Some(o)) => ((p.len() - 1) as f64) <= (1.0 + tol) * o as f64 + 1e-9,
        _ => false,
    }
}

fn moves(path: &Option<Vec<Cell>>) -> f64 {
    path.as_ref()
        .map(|p| (p.len() - 1) as f64)
        .unwrap_or(f64::NAN)
}

/// What learning one `RegionQ` problem to the criterion gave.
struct Solved {
    converged: bool,
    /// Steps / episodes up to and including the first episode of the passing window.
    steps: u64,
    episodes: usize,
    path: Option<Vec<Cell>>,
}

/// Runs episodes of `learner` until the greedy path is within `tol` of `optimum`
/// for `window` checks in a row or the budgets (already used: `used_steps`,
/// `used_episodes`) run out. The learner's step cap and initial Q must be set.
/// `on_episode(steps_so_far_of_this_learner, episode_steps, greedy_path)` sees
/// every episode.
#[allow(clippy::too_many_arguments)]
fn solve(
    learner: &mut RegionQ,
    optimum: Option<usize>,
    tol: f64,
    cp: &ConvergenceParams,
    rng: &mut ChaCha8Rng,
    used_steps: u64,
    used_episodes: usize,
    mut on_episode: impl FnMut(u64, u64, &Option<Vec<Cell>>),
) -> Solved {
    let start = learner.start();
    let mut run = 0usize;
    let mut first: Option<(u64, usize)> = None;
    let mut e = 0usize;
    loop {
        if used_episodes + e >= cp.max_episodes
            || used_steps + learner.total_steps() >= cp.max_steps
        {
            return Solved {
                converged: false,
                steps: learner.total_steps(),
                episodes: e,
                path: learner.greedy_path(start),
            };
        }
        learner.epsilon = cp.epsilon(e);
        let st = learner.run_episode(rng);
        e += 1;
        let path = learner.greedy_path(start);
        on_episode(learner.total_steps(), st.steps, &path);
        if passes(&path, optimum, tol) {
            if run == 0 {
                first = Some((learner.total_steps(), e));
            }
            run += 1;
            if run >= cp.window {
                let (steps, episodes) = first.unwrap_or((learner.total_steps(), e));
                return Solved {
                    converged: true,
                    steps,
                    episodes,
                    path,
                };
            }
        } else {
            run = 0;
            first = None;
        }
    }
}

/// Flat Q-learning on `world` from its start to its goal until the criterion of
/// the module doc holds (paper Fig. 1, "FRL"). Deterministic under `seed`.
/// Parameters out of range give a run that is not converged and took no steps.
pub fn flat_convergence(world: &World, cp: &ConvergenceParams, seed: u64) -> ConvergenceRun {
    let n = world.grid.len();
    let mut goal = vec![false; n];
    goal[world.grid.index(world.goal_cell())] = true;
    let mut learner = RegionQ::new(world, vec![true; n], goal, world.start_cell(), &cp.hgq);
    let optimum = learner.optimum_steps(world.start_cell());
    let mut out = ConvergenceRun {
        converged: false,
        steps: 0,
        episodes: 0,
        curve: Vec::new(),
        episode_steps: Vec::new(),
        steps_spent: 0,
        episodes_spent: 0,
        optimum,
        path: None,
        route: Vec::new(),
        upper_steps: 0,
        upper_episodes: 0,
    };
    if cp.validate().is_err() {
        return out;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut curve = Vec::new();
    let mut ep_steps = Vec::new();
    learner.max_episode_steps = cp.episode_cap(learner.region_cells());
    if cp.flat_open_space_init {
        let gc = world.goal_cell();
        open_space_init(&mut learner, world, cp, gc, gc);
    } else {
        learner.fill_q(cp.q_init);
    }
    let solved = solve(
        &mut learner,
        optimum,
        cp.tol,
        cp,
        &mut rng,
        0,
        0,
        |total, st, path| {
            curve.push((total, moves(path)));
            ep_steps.push(st);
        },
    );
    out.converged = solved.converged;
    out.steps = if solved.converged {
        solved.steps
    } else {
        learner.total_steps()
    };
    out.episodes = if solved.converged {
        solved.episodes
    } else {
        learner.episodes()
    };
    out.curve = curve;
    out.episode_steps = ep_steps;
    out.steps_spent = learner.total_steps();
    out.episodes_spent = learner.episodes();
    out.path = solved.path;
    out
}

/// The cells a route block's lower-level learner may use: the block grown by
/// `margin` cells on every axis (clipped to the map).
fn region_mask(bg: &BlockGrid, b: Block, margin: usize) -> Vec<bool> {
    let g = &bg.grid;
    let (lo, hi) = bg.cell_range(b);
    let m = margin as i32;
    let mz = if g.dims == 3 { m } else { 0 };
    g.cells()
        .map(|c| {
            c.x >= lo.x - m
                && c.x <= hi.x + m
                && c.y >= lo.y - m
                && c.y <= hi.y + m
                && c.z >= lo.z - mz
                && c.z <= hi.z + mz
        })
        .collect()
}

/// Hierarchical Q-learning (paper 3.1, Fig. 1 "HRL") on `world` split into
/// `block_counts` blocks per axis: the upper level learns the block route, then the
/// lower level learns each route block in turn; see the module doc for the exact
/// procedure, costing and criterion. Deterministic under `seed`.
///
/// Errors: a block split that does not fit the grid, parameters out of range, or
/// the upper level refusing its input.
pub fn hierarchical_convergence(
    world: &World,
    block_counts: &[usize],
    cp: &ConvergenceParams,
    seed: u64,
) -> Result<ConvergenceRun, PlanError> {
    cp.validate()?;
    let bg = BlockGrid::new(&world.grid, block_counts)
        .map_err(|e| PlanError::BadInput(e.to_string()))?;
    let g = &world.grid;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);

    // Upper level.
    let obstacles: Vec<ObstacleEstimate> = world
        .obstacle_cells()
        .into_iter()
        .map(|c| ObstacleEstimate::exact(g.center(c)))
        .collect();
    let stats = block_stats(&bg, &obstacles, &cp.hgq);
    let (start, goal) = (world.start_cell(), world.goal_cell());
    let route = learn_block_route(
        &bg,
        &stats,
        bg.block_of(start),
        bg.block_of(goal),
        &cp.hgq,
        &mut rng,
    )?;
    let upper_steps = route.steps.saturating_mul(cp.upper_step_cost);

    let n = g.len();
    let mut global_goal = vec![false; n];
    global_goal[g.index(goal)] = true;
    let optimum =
        RegionQ::new(world, vec![true; n], global_goal, start, &cp.hgq).optimum_steps(start);

    let mut out = ConvergenceRun {
        converged: false,
        steps: upper_steps,
        episodes: route.episodes,
        curve: vec![(upper_steps, f64::NAN)],
        episode_steps: Vec::new(),
        steps_spent: upper_steps,
        episodes_spent: route.episodes,
        optimum,
        path: None,
        route: route.blocks.clone(),
        upper_steps,
        upper_episodes: route.episodes,
    };

    let lower = if cp.lower.resolve(&bg) == LowerLevel::Lookahead {
        lookahead_lower(world, &bg, &route.blocks, cp, &mut rng, &mut out)
    } else {
        block_lower(world, &bg, &route.blocks, cp, &mut rng, &mut out)
    };
    if let Some(chain) = lower {
        if chain.last() == Some(&goal) {
            let path = Some(chain);
            out.converged = passes(&path, optimum, cp.tol);
            out.path = path;
        }
    }
    if !out.converged {
        out.steps = out.steps_spent;
        out.episodes = out.episodes_spent;
    }
    Ok(out)
}

/// The paper's lower level ([`LowerLevel::Block`], paper section 4: "calculates
/// the lower level of HQ-learning to find optimal policy inside the block. Then
/// it moves to next block"): one learner per route block toward any free cell
/// of the next one. Adds its steps, episodes and curve to `out`; the chained
/// path, or `None` when a block did not converge.
fn block_lower(
    world: &World,
    bg: &BlockGrid,
    route: &[Block],
    cp: &ConvergenceParams,
    rng: &mut ChaCha8Rng,
    out: &mut ConvergenceRun,
) -> Option<Vec<Cell>> {
    let g = &world.grid;
    let (start, goal) = (world.start_cell(), world.goal_cell());
    let mut global_goal = vec![false; g.len()];
    global_goal[g.index(goal)] = true;
    let mut chain: Vec<Cell> = vec![start];
    let mut entry = start;
    let mut lower_episodes = 0usize;
    for (k, &b) in route.iter().enumerate() {
        let last = k + 1 == route.len();
        let mut allowed = region_mask(bg, b, cp.margin_cells);
        let sub_goal: Vec<bool> = if last {
            global_goal.clone()
        } else {
            let next = route[k + 1];
            g.cells()
                .map(|c| bg.block_of(c) == next && world.is_free(c))
                .collect()
        };
        for (a, s) in allowed.iter_mut().zip(&sub_goal) {
            *a |= *s;
        }
        let mut learner = RegionQ::new(world, allowed, sub_goal, entry, &cp.hgq);
        learner.max_episode_steps = cp.episode_cap(learner.region_cells());
        learner.fill_q(cp.q_init);
        let local_opt = learner.optimum_steps(entry);
        let base_spent = out.steps_spent;
        let curve = &mut out.curve;
        let ep_steps = &mut out.episode_steps;
        let prefix_moves = (chain.len() - 1) as f64;
        let solved = solve(
            &mut learner,
            local_opt,
            cp.tol,
            cp,
            rng,
            base_spent,
            lower_episodes,
            |total, st, path| {
                let len = if last {
                    moves(path) + prefix_moves
                } else {
                    f64::NAN
                };
                curve.push((base_spent + total, len));
                ep_steps.push(st);
            },
        );
        out.steps_spent += learner.total_steps();
        out.episodes_spent += learner.episodes();
        lower_episodes += learner.episodes();
        out.steps += solved.steps;
        out.episodes += solved.episodes;
        match (solved.converged, solved.path) {
            (true, Some(p)) => {
                entry = *p.last().unwrap_or(&entry);
                chain.extend_from_slice(&p[1..]);
            }
            _ => return None,
        }
    }
    Some(chain)
}

/// Fewest moves from `c` into the box `lo..=hi` on an obstacle-free grid with
/// `conn`'s moves (a lower bound of the moves on the real map).
fn open_moves_to_box(conn: Connectivity, c: Cell, lo: Cell, hi: Cell) -> u32 {
    let d = |v: i32, a: i32, b: i32| (a - v).max(v - b).max(0) as u32;
    let (dx, dy, dz) = (d(c.x, lo.x, hi.x), d(c.y, lo.y, hi.y), d(c.z, lo.z, hi.z));
    match conn {
        Connectivity::Four | Connectivity::Six => dx + dy + dz,
        Connectivity::Eight => dx.max(dy),
        Connectivity::Paper10 => dx.max(dy) + dz,
        Connectivity::TwentySix => dx.max(dy).max(dz),
    }
}

/// Optimistic initial Q toward the targets' box `lo..=hi`: `Q(c, a) =
/// goal_reward * gamma^h`, `h` the fewest moves from the cell action `a` leads to
/// into the box on an obstacle-free grid (the move's value without obstacles).
fn open_space_init(
    learner: &mut RegionQ,
    world: &World,
    cp: &ConvergenceParams,
    lo: Cell,
    hi: Cell,
) {
    let conn = world.connectivity;
    let offsets = conn.offsets();
    let (r, gamma) = (cp.hgq.goal_reward, cp.hgq.gamma);
    let pow: Vec<f64> = (0..=world.grid.shape.iter().sum::<usize>() + 2)
        .map(|d| r * gamma.powi(d as i32))
        .collect();
    learner.init_q(|c, a| {
        let h = open_moves_to_box(conn, c.offset(offsets[a]), lo, hi) as usize;
        pow[h.min(pow.len() - 1)]
    });
}

/// The lower level for fine splits ([`LowerLevel::Lookahead`], see the module
/// doc; paper 3.1: "Increasing the number of blocks in upper level results in
/// decreasing the time convergence"). Adds its steps, episodes and curve to
/// `out`; the chained path, or `None` when a learning problem did not converge.
fn lookahead_lower(
    world: &World,
    bg: &BlockGrid,
    route: &[Block],
    cp: &ConvergenceParams,
    rng: &mut ChaCha8Rng,
    out: &mut ConvergenceRun,
) -> Option<Vec<Cell>> {
    let g = &world.grid;
    let (start, goal) = (world.start_cell(), world.goal_cell());
    let last = route.len().checked_sub(1)?;
    let mut chain: Vec<Cell> = vec![start];
    let mut lower_episodes = 0usize;
    let mut k = 0usize;
    loop {
        let entry = *chain.last().expect("the chain holds the start");
        let to_goal = k + 1 >= last;
        let mut allowed = region_mask(bg, route[k], cp.margin_cells);
        if k < last {
            let next = region_mask(bg, route[k + 1], cp.margin_cells);
            for (a, n) in allowed.iter_mut().zip(next) {
                *a |= n;
            }
        }
        let (targets, lo, hi): (Vec<bool>, Cell, Cell) = if to_goal {
            (g.cells().map(|c| c == goal).collect(), goal, goal)
        } else {
            let after = route[k + 2];
            let (lo, hi) = bg.cell_range(after);
            let t = g
                .cells()
                .map(|c| bg.block_of(c) == after && world.is_free(c))
                .collect();
            (t, lo, hi)
        };
        for (a, t) in allowed.iter_mut().zip(&targets) {
            *a |= *t;
        }
        let mut learner = RegionQ::new(world, allowed, targets, entry, &cp.hgq);
        learner.max_episode_steps = cp.episode_cap(learner.region_cells());
        let local_opt = learner.optimum_steps(entry)?;
        open_space_init(&mut learner, world, cp, lo, hi);
        let base_spent = out.steps_spent;
        let curve = &mut out.curve;
        let ep_steps = &mut out.episode_steps;
        let prefix_moves = (chain.len() - 1) as f64;
        let solved = solve(
            &mut learner,
            Some(local_opt),
            0.0,
            cp,
            rng,
            base_spent,
            lower_episodes,
            |total, st, path| {
                let len = if to_goal {
                    moves(path) + prefix_moves
                } else {
                    f64::NAN
                };
                curve.push((base_spent + total, len));
                ep_steps.push(st);
            },
        );
        out.steps_spent += learner.total_steps();
        out.episodes_spent += learner.episodes();
        lower_episodes += learner.episodes();
        out.steps += solved.steps;
        out.episodes += solved.episodes;
        let p = match (solved.converged, solved.path) {
            (true, Some(p)) => p,
            _ => return None,
        };
        if to_goal {
            chain.extend_from_slice(&p[1..]);
            return Some(chain);
        }
        // Keep the path up to its first cell in a later route block.
        let later = |c: &Cell| {
            let b = bg.block_of(*c);
            (b == route[k + 1])
                .then_some(k + 1)
                .or((b == route[k + 2]).then_some(k + 2))
        };
        let (cut, next) = p
            .iter()
            .enumerate()
            .skip(1)
            .find_map(|(i, c)| later(c).map(|j| (i, j)))
            .unwrap_or((p.len() - 1, k + 2));
        chain.extend_from_slice(&p[1..=cut]);
        k = next;
    }
}

/// Flat against hierarchical over a range of seeds (paper Fig. 1, 3.1: "flat RL
/// needs about three times more time to converge").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceSummary {
    /// Number of seeds run (each seed is used for both learners).
    pub seeds: usize,
    /// Runs that converged within the budgets.
    pub flat_converged: usize,
    pub hier_converged: usize,
    /// Medians of `ConvergenceRun::steps` over all seeds (a run that did not
    /// converge counts with every step it spent: a lower bound on its true value).
    pub flat_steps_median: f64,
    pub hier_steps_median: f64,
    /// `flat_steps_median / hier_steps_median` (the paper claims about 3).
    pub ratio: f64,
    /// Medians of `ConvergenceRun::episodes`.
    pub flat_episodes_median: f64,
    pub hier_episodes_median: f64,
    /// Median of the hierarchical runs' upper-level steps (included in hier steps).
    pub hier_upper_steps_median: f64,
    /// Per-seed steps, in seed order.
    pub flat_steps: Vec<u64>,
    pub hier_steps: Vec<u64>,
}

/// Runs [`flat_convergence`] and [`hierarchical_convergence`] for every seed of
/// `seeds` and summarises them.
pub fn compare(
    world: &World,
    block_counts: &[usize],
    cp: &ConvergenceParams,
    seeds: Range<u64>,
) -> Result<ConvergenceSummary, PlanError> {
    cp.validate()?;
    let mut flat = Vec::new();
    let mut hier = Vec::new();
    for s in seeds {
        flat.push(flat_convergence(world, cp, s));
        hier.push(hierarchical_convergence(world, block_counts, cp, s)?);
    }
    let f = |runs: &[ConvergenceRun], get: fn(&ConvergenceRun) -> f64| {
        median(&runs.iter().map(get).collect::<Vec<_>>())
    };
    let flat_steps_median = f(&flat, |r| r.steps as f64);
    let hier_steps_median = f(&hier, |r| r.steps as f64);
    Ok(ConvergenceSummary {
        seeds: flat.len(),
        flat_converged: flat.iter().filter(|r| r.converged).count(),
        hier_converged: hier.iter().filter(|r| r.converged).count(),
        flat_steps_median,
        hier_steps_median,
        ratio: flat_steps_median / hier_steps_median,
        flat_episodes_median: f(&flat, |r| r.episodes as f64),
        hier_episodes_median: f(&hier, |r| r.episodes as f64),
        hier_upper_steps_median: f(&hier, |r| r.upper_steps as f64),
        flat_steps: flat.iter().map(|r| r.steps).collect(),
        hier_steps: hier.iter().map(|r| r.steps).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{Grid, Point, Shape};
    use rand::SeedableRng;

    fn open(n: usize) -> World {
        World::new(
            Grid::cells2(n, n),
            Point::new(0.5, 0.5, 0.0),
            Point::new(n as f64 - 0.5, n as f64 - 0.5, 0.0),
        )
    }

    fn small_budget() -> ConvergenceParams {
        ConvergenceParams {
            max_episodes: 300,
            max_steps: 50_000,
            ..Default::default()
        }
    }

    fn assert_adjacent_free(w: &World, path: &[Cell]) {
        assert_eq!(path.first(), Some(&w.start_cell()));
        assert_eq!(path.last(), Some(&w.goal_cell()));
        for c in path {
            assert!(w.is_free(*c), "{c:?} not free");
        }
        for p in path.windows(2) {
            let d = (p[0].x - p[1].x).abs() + (p[0].y - p[1].y).abs() + (p[0].z - p[1].z).abs();
            assert_eq!(d, 1, "{:?} -> {:?} not a 4-neighbour move", p[0], p[1]);
        }
    }

    /// A map of `n` x `n` (or `n`^3) cells with obstacles at `density`, start at
    /// cell 1 and goal at `n - 2` on every axis, the first seed from `seed` on whose
    /// goal can be reached.
    fn random(dims: usize, n: usize, density: f64, seed: u64) -> World {
        use rand::Rng;
        for s in seed.. {
            let grid = if dims == 3 {
                Grid::cells3(n, n, n)
            } else {
                Grid::cells2(n, n)
            };
            let (z0, z1) = if dims == 3 {
                (1.5, n as f64 - 1.5)
            } else {
                (0.0, 0.0)
            };
            let mut w = World::new(
                grid,
                Point::new(1.5, 1.5, z0),
                Point::new(n as f64 - 1.5, n as f64 - 1.5, z1),
            );
            w.connectivity = Connectivity::default_for(dims);
            let mut rng = ChaCha8Rng::seed_from_u64(s);
            for c in w.grid.cells().collect::<Vec<_>>() {
                if rng.gen::<f64>() < density && c != w.start_cell() && c != w.goal_cell() {
                    w.set_obstacle(c, true);
                }
            }
            if flat_convergence(&w, &ConvergenceParams::default(), 0)
                .optimum
                .is_some()
            {
                return w;
            }
        }
        unreachable!()
    }

    #[test]
    fn episode_cap_scales_with_the_region_and_keeps_the_papers() {
        let cp = ConvergenceParams::default();
        assert_eq!(cp.episode_cap(400), 1000);
        assert_eq!(cp.episode_cap(81), 1000);
        assert_eq!(cp.episode_cap(2500), 6250);
        assert_eq!(cp.episode_cap(10_000), 25_000);
        let fixed = ConvergenceParams {
            episode_steps_per_cell: 0.0,
            ..cp
        };
        assert_eq!(fixed.episode_cap(10_000), 1000);
        let bad = ConvergenceParams {
            episode_steps_per_cell: f64::NAN,
            ..Default::default()
        };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn auto_lower_level_is_the_papers_on_paper_sized_splits() {
        let g = Grid::cells2(60, 60);
        let paper = BlockGrid::new(&g, &[3, 3]).unwrap();
        let fine = BlockGrid::new(&g, &[4, 4]).unwrap();
        assert_eq!(LowerLevel::Auto.resolve(&paper), LowerLevel::Block);
        assert_eq!(LowerLevel::Auto.resolve(&fine), LowerLevel::Lookahead);
        assert_eq!(LowerLevel::Block.resolve(&fine), LowerLevel::Block);
        assert_eq!(LowerLevel::Lookahead.resolve(&paper), LowerLevel::Lookahead);
    }

    #[test]
    fn lookahead_converges_on_fine_splits_in_2d_and_3d() {
        // In 3D the face-adjacent block route costs the paper's diagonal moves
        // more (see `three_d_with_the_papers_ten_actions`): 28 moves against 23
        // on this map, so the check there is looser.
        for (dims, n, blocks, tol) in [(2, 60, vec![4, 4], 0.1), (3, 14, vec![4, 4, 4], 0.3)] {
            let w = random(dims, n, 0.2, 3);
            let cp = ConvergenceParams {
                tol,
                ..Default::default()
            };
            for seed in 0..2 {
                let r = hierarchical_convergence(&w, &blocks, &cp, seed).unwrap();
                assert!(r.converged, "{dims}D seed {seed}: {r:?}");
                let p = r.path.clone().unwrap();
                assert_eq!(p.first(), Some(&w.start_cell()));
                assert_eq!(p.last(), Some(&w.goal_cell()));
                assert!(p.iter().all(|c| w.is_free(*c)));
                assert!(p.windows(2).all(|s| s[0].chebyshev(s[1]) == 1));
                let opt = r.optimum.unwrap() as f64;
                assert!((p.len() - 1) as f64 <= (1.0 + tol) * opt);
                assert!(r.upper_steps > 0 && r.steps > r.upper_steps);
                assert!(r.steps <= r.steps_spent && r.episodes <= r.episodes_spent);
                assert_eq!(
                    r.episode_steps.iter().sum::<u64>() + r.upper_steps,
                    r.steps_spent
                );
                // The route is one of fewest blocks (undiscounted upper level).
                let shortest = blocks.iter().map(|k| k - 1).sum::<usize>() + 1;
                assert_eq!(r.route.len(), shortest);
                assert_eq!(r.curve.last().unwrap().1, (p.len() - 1) as f64);
                let again = hierarchical_convergence(&w, &blocks, &cp, seed).unwrap();
                assert_eq!((again.steps, again.path), (r.steps, r.path));
            }
        }
    }

    #[test]
    fn flat_with_open_space_init_starts_on_the_shortest_open_path() {
        let w = open(10);
        let cp = ConvergenceParams {
            flat_open_space_init: true,
            ..small_budget()
        };
        // Without obstacles the initial greedy path is already a shortest one:
        // the first check passes, so convergence is at the first episode.
        let r = flat_convergence(&w, &cp, 1);
        assert!(r.converged);
        assert_eq!(r.episodes, 1);
        assert_eq!(r.path.unwrap().len() - 1, 18);
        let plain = flat_convergence(&w, &small_budget(), 1);
        assert!(plain.episodes > 1);
    }

    #[test]
    fn lookahead_stops_at_once_when_its_targets_cannot_be_reached() {
        let mut w = open(12);
        for c in [Cell::new2(10, 11), Cell::new2(10, 10), Cell::new2(11, 10)] {
            w.set_obstacle(c, true);
        }
        let cp = ConvergenceParams {
            lower: LowerLevel::Lookahead,
            ..Default::default()
        };
        let h = hierarchical_convergence(&w, &[4, 4], &cp, 1).unwrap();
        assert!(!h.converged && h.path.is_none());
        // The last learner's goal is walled off: no episode is run for it, far
        // from the 5 M-step budget.
        assert!(h.steps_spent < 20_000, "{}", h.steps_spent);
        assert_eq!(h.steps, h.steps_spent);
    }

    #[test]
    fn epsilon_schedule_decays_to_the_floor() {
        let cp = ConvergenceParams::default();
        assert!((cp.epsilon(0) - 1.0).abs() < 1e-12);
        assert!(cp.epsilon(10) < cp.epsilon(1));
        assert!((cp.epsilon(100) - (0.1 + 0.9 * 0.99f64.powi(100))).abs() < 1e-12);
        assert!((cp.epsilon(100_000) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn flat_converges_on_open_grid_with_manhattan_path() {
        let w = open(5);
        let r = flat_convergence(&w, &small_budget(), 1);
        assert!(r.converged);
        assert_eq!(r.optimum, Some(8));
        let p = r.path.clone().unwrap();
        assert_adjacent_free(&w, &p);
        // tol 0.1 allows 8.8 moves: on a 4-grid an 8-move path is the only option.
        assert_eq!(p.len() - 1, 8);
        assert!(r.steps <= r.steps_spent && r.episodes <= r.episodes_spent);
        assert_eq!(r.curve.len(), r.episodes_spent);
        assert_eq!(r.curve.last().unwrap().0, r.steps_spent);
        assert_eq!(r.episode_steps.iter().sum::<u64>(), r.steps_spent);
        // The window: the last `window` curve points all pass.
        assert!(r.curve[r.curve.len() - 3..].iter().all(|(_, l)| *l == 8.0));
    }

    #[test]
    fn hierarchical_chained_path_is_adjacent_free_cells() {
        let mut w = open(12);
        w.add_shape(&Shape::Box {
            min: Point::new(3.0, 2.0, 0.0),
            max: Point::new(4.0, 9.0, 0.0),
        });
        w.add_shape(&Shape::Cell(Cell::new2(8, 8)));
        let r = hierarchical_convergence(&w, &[3, 3], &small_budget(), 4).unwrap();
        assert!(r.converged, "{r:?}");
        assert_adjacent_free(&w, r.path.as_ref().unwrap());
        assert_eq!(r.route.first(), Some(&Block::new(0, 0, 0)));
        assert_eq!(r.route.last(), Some(&Block::new(2, 2, 0)));
        assert!(r.upper_steps > 0 && r.steps > r.upper_steps);
        assert!(r.steps <= r.steps_spent);
        let len = (r.path.as_ref().unwrap().len() - 1) as f64;
        assert!(len <= 1.1 * r.optimum.unwrap() as f64);
        assert_eq!(r.curve.last().unwrap().1, len);
    }

    #[test]
    fn both_learners_are_deterministic_under_a_seed() {
        let w = open(8);
        let cp = small_budget();
        let a = flat_convergence(&w, &cp, 5);
        let b = flat_convergence(&w, &cp, 5);
        assert_eq!(
            (a.steps, a.episodes, &a.path),
            (b.steps, b.episodes, &b.path)
        );
        assert_eq!(a.episode_steps, b.episode_steps);
        let h1 = hierarchical_convergence(&w, &[2, 2], &cp, 5).unwrap();
        let h2 = hierarchical_convergence(&w, &[2, 2], &cp, 5).unwrap();
        assert_eq!(h1.steps, h2.steps);
        assert_eq!(h1.episode_steps, h2.episode_steps);
        assert_eq!(h1.route, h2.route);
        let s1 = compare(&w, &[2, 2], &cp, 0..3).unwrap();
        let s2 = compare(&w, &[2, 2], &cp, 0..3).unwrap();
        assert_eq!(s1, s2);
        assert_eq!(s1.seeds, 3);
        assert_eq!(s1.flat_converged, 3);
        assert_eq!(s1.hier_converged, 3);
        assert!(s1.ratio.is_finite() && s1.ratio > 0.0);
    }

    #[test]
    fn unreachable_goal_stops_at_the_budget() {
        let mut w = open(8);
        for c in [Cell::new2(6, 7), Cell::new2(6, 6), Cell::new2(7, 6)] {
            w.set_obstacle(c, true);
        }
        let cp = ConvergenceParams {
            max_episodes: 40,
            max_steps: 20_000,
            max_episode_steps: 200,
            ..Default::default()
        };
        let f = flat_convergence(&w, &cp, 1);
        assert!(!f.converged);
        assert_eq!(f.optimum, None);
        assert!(f.episodes_spent <= 40 && f.steps_spent <= 20_000 + 200);
        assert_eq!(f.steps, f.steps_spent);
        let h = hierarchical_convergence(&w, &[2, 2], &cp, 1).unwrap();
        assert!(!h.converged);
        assert!(h.path.is_none());
        assert!(h.steps_spent <= 20_000 + 200 + h.upper_steps);
        // A step budget alone also stops it.
        let cp = ConvergenceParams {
            max_episodes: usize::MAX,
            max_steps: 5_000,
            ..cp
        };
        let f = flat_convergence(&w, &cp, 2);
        assert!(!f.converged && f.steps_spent < 5_000 + 200);
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let w = open(5);
        assert!(matches!(
            hierarchical_convergence(&w, &[3, 3], &ConvergenceParams::default(), 1),
            Err(PlanError::BadInput(_))
        ));
        let cp = ConvergenceParams {
            window: 0,
            ..Default::default()
        };
        assert!(hierarchical_convergence(&w, &[2, 2], &cp, 1).is_err());
        let f = flat_convergence(&w, &cp, 1);
        assert!(!f.converged && f.steps_spent == 0);
    }

    #[test]
    fn three_d_with_the_papers_ten_actions() {
        let w = World::new(
            Grid::cells3(4, 4, 4),
            Point::new(0.5, 0.5, 0.5),
            Point::new(3.5, 3.5, 3.5),
        );
        let cp = small_budget();
        let f = flat_convergence(&w, &cp, 3);
        assert!(f.converged);
        // Paper10: horizontal diagonals, vertical straight: 3 + 3 moves.
        assert_eq!(f.optimum, Some(6));
        let h = hierarchical_convergence(&w, &[2, 2, 2], &cp, 3).unwrap();
        // Every block is learned; the chained path exists and is valid ...
        let p = h.path.clone().expect("chained path");
        // ... but the face-adjacent block route costs a detour here (diagonal
        // moves cannot span two route blocks), and the global check says so.
        let len = (p.len() - 1) as f64;
        assert_eq!(h.converged, len <= 1.1 * 6.0, "{len} {:?}", h.route);
        let loose = ConvergenceParams { tol: 0.5, ..cp };
        assert!(
            hierarchical_convergence(&w, &[2, 2, 2], &loose, 3)
                .unwrap()
                .converged
        );
        assert_eq!(p.last(), Some(&w.goal_cell()));
        assert!(p.windows(2).all(|s| s[0].chebyshev(s[1]) == 1));
        assert!(p.iter().all(|c| w.is_free(*c)));
    }
}
