//! The block_planner node's logic as a pure state machine (paper 3.1, steps 2-3):
//! the obstacle belief from sonar detections, the exploration phase, block
//! statistics and the block route, replanned when the statistics or the goal change.

use super::held::{self, HeldObstacles, HeldRefusal, HeldUse};
use super::messages::{check_goal, clamp_into, goal_in_map};
use super::MissionError;
use crate::belief::{BeliefEvent, ObstacleBelief};
use crate::blocks::BlockGrid;
use crate::detection::Detection;
use crate::drift::{charted_cell, ChartDrift, DriftParams, PeerDrift, PeerRefusal, PeerUse};
use crate::frames::body_to_map;
use crate::obstacle::ObstacleEstimate;
use crate::params::HgqParams;
use crate::upper::{block_stats, plan_block_route, BlockRoute, BlockStats, PlanError};
use crate::world::{Cell, Point, World};
use nalgebra::Matrix3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Settings of the upper level's node that are not the method's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UpperConfig {
    /// Exploration phase (paper step 2) before the first route, s. Default 0: with a
    /// prior chart the route can be planned at once; set it for an unknown map.
    pub exploration_s: f64,
    /// Replan the route when any block's reward changes by more than this fraction
    /// of the largest block reward magnitude (or by one obstacle's reward when all
    /// are 0). Default 0.25.
    pub replan_threshold: f64,
    /// Odometry drift seen against the chart ([`crate::drift`]); sonar returns are
    /// placed with the corrected pose.
    #[serde(default)]
    pub drift: DriftParams,
    /// A confirmed track whose returns fell in several cells reports, besides
    /// its mean, the centre of every other cell that holds at least this share of
    /// its returns (and `confirm_hits` of them): an obstacle of two cells whose
    /// returns merged into one track is marked whole, not only in the cell of the
    /// mean. Default 0.25; 0 turns it off.
    pub extent_share: f64,
}

impl Default for UpperConfig {
    fn default() -> Self {
        UpperConfig {
            exploration_s: 0.0,
            replan_threshold: 0.25,
            drift: DriftParams::default(),
            extent_share: 0.25,
        }
    }
}

/// The upper level's phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum UpperPhase {
    /// No vehicle position yet.
    WaitingForPosition,
    /// Exploring (paper step 2) for this many more seconds.
    Exploring { remaining_s: f64 },
    /// A route is published.
    Routed,
}

/// The block_planner node's logic (paper 3.1, steps 2-3).
#[derive(Debug, Clone)]
pub struct BlockPlannerCore {
    map: World,
    blocks: BlockGrid,
    params: HgqParams,
    cfg: UpperConfig,
    belief: ObstacleBelief,
    goal: Point,
    position: Option<Point>,
    t_first: Option<f64>,
    route: Option<BlockRoute>,
    route_stats: Vec<BlockStats>,
    route_goal: Option<Point>,
    rng: ChaCha8Rng,
    routes_planned: u64,
    drift: ChartDrift,
    /// Returns per cell of each track, by track id ([`UpperConfig::extent_share`]).
    track_cells: BTreeMap<u64, Vec<(Cell, u32)>>,
    /// False until a goal is given to a core made without one.
    has_goal: bool,
    /// When path_selector's held obstacles were first taken (`-inf`: the chart
    /// changed since they were placed, or the clock went back after the take):
    /// [`BlockPlannerCore::take_held_obstacles`].
    held_taken: Option<f64>,
}

impl BlockPlannerCore {
    /// `map` holds the prior chart (its obstacle cells) and the goal.
    pub fn new(
        map: World,
        block_counts: &[usize],
        params: HgqParams,
        cfg: UpperConfig,
    ) -> Result<Self, MissionError> {
        params.validate().map_err(PlanError::from)?;
        let blocks = BlockGrid::new(&map.grid, block_counts)
            .map_err(|e| MissionError::Setup(e.to_string()))?;
        let goal = map.goal;
        check_goal(&map, &goal)?;
        let drift = ChartDrift::new(cfg.drift);
        Ok(BlockPlannerCore {
            belief: ObstacleBelief::new(&params),
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            map,
            blocks,
            params,
            cfg,
            goal,
            position: None,
            t_first: None,
            route: None,
            route_stats: Vec::new(),
            route_goal: None,
            routes_planned: 0,
            drift,
            track_cells: BTreeMap::new(),
            has_goal: true,
            held_taken: None,
        })
    }

    /// The block split.
    pub fn blocks(&self) -> &BlockGrid {
        &self.blocks
    }
    /// The current goal.
    /// The prior chart.
    pub fn map(&self) -> &World {
        &self.map
    }
    pub fn goal(&self) -> Point {
        self.goal
    }
    /// The current route, if planned.
    pub fn route(&self) -> Option<&BlockRoute> {
        self.route.as_ref()
    }
    /// Routes planned so far.
    pub fn routes_planned(&self) -> u64 {
        self.routes_planned
    }
    /// The obstacle belief.
    pub fn belief(&self) -> &ObstacleBelief {
        &self.belief
    }

    /// A new goal (RViz "2D Goal Pose"); refused when outside the map, not finite or
    /// inside a known obstacle, and then the mission carries on with the old goal.
    pub fn set_goal(&mut self, goal: Point) -> Result<(), MissionError> {
        check_goal(&self.map, &goal)?;
        self.goal = goal;
        self.has_goal = true;
        Ok(())
    }

    /// The same core with no goal yet: it keeps its belief but plans no route
    /// until a goal comes. For a chart that carries no goal (`/map`).
    pub fn without_goal(mut self) -> Self {
        self.has_goal = false;
        self
    }

    /// The clock went back (a restarted simulator): the exploration clock and
    /// the vehicle's position and the drift estimate start again, and the route is
    /// planned anew at the next [`BlockPlannerCore::update`] after a position. The
    /// belief is kept: the obstacles are of the sea, not of the clock (see
    /// [`crate::mission::held`]).
    pub fn on_time_jump(&mut self) {
        self.t_first = None;
        // A clock that starts again is a simulator (or an INS) that started again:
        // its odometry has not drifted yet, and the old drift would misplace every
        // return.
        self.drift = ChartDrift::new(self.cfg.drift);
        self.position = None;
        self.route = None;
        self.route_goal = None;
        // The sets of the old run were taken; the belief keeps them.
        if self.held_taken.is_some() {
            self.held_taken = Some(f64::NEG_INFINITY);
        }
    }

    /// Whether a goal was given.
    pub fn has_goal(&self) -> bool {
        self.has_goal
    }

    /// The same upper level on a new chart `map` split into `block_counts` (a new
    /// `/map`): the method's parameters and settings are kept, and the goal when
    /// one was given and the new chart allows it; the belief starts again (its
    /// obstacles were placed against the old chart). The route is planned anew.
    pub fn on_new_chart(&self, map: World, block_counts: &[usize]) -> Result<Self, MissionError> {
        let next = BlockPlannerCore::new(map, block_counts, self.params.clone(), self.cfg.clone())?;
        let mut next = next.without_goal();
        if self.has_goal {
            let _ = next.set_goal(self.goal);
        }
        next.position = self.position;
        next.t_first = self.t_first;
        // path_selector's held set was placed against the old chart.
        next.held_taken = Some(f64::NEG_INFINITY);
        Ok(next)
    }

    /// A goal as a message gives it (`/goal_pose`), in frame `frame_id`: see
    /// [`goal_in_map`].
    pub fn set_goal_pose(&mut self, frame_id: &str, goal: Point) -> Result<Point, MissionError> {
        let g = goal_in_map(&self.map, frame_id, goal)?;
        self.set_goal(g)?;
        Ok(g)
    }

    /// The same upper level with new parameters (a node parameter change): the
    /// obstacle belief, the observed drift, the goal, the vehicle's position and
    /// the exploration clock are kept; the belief's gate and confirmation count
    /// become the new ones, and the route is planned again at the next
    /// [`BlockPlannerCore::update`]. The new seed restarts the random choices.
    /// `Err` (and `self` unchanged) when the parameters are refused.
    pub fn with_params(&self, params: HgqParams, cfg: UpperConfig) -> Result<Self, MissionError> {
        let mut next = BlockPlannerCore::new(
            self.map.clone(),
            &self.blocks.counts[..self.map.grid.dims],
            params,
            cfg,
        )?;
        next.belief = self.belief.with_params(&next.params);
        if next.cfg.drift == self.cfg.drift {
            next.drift = self.drift.clone();
        }
        next.set_goal(self.goal)?;
        next.has_goal = self.has_goal;
        next.position = self.position;
        next.t_first = self.t_first;
        next.routes_planned = self.routes_planned;
        next.held_taken = self.held_taken;
        Ok(next)
    }

    /// The odometry drift observed so far (odometry = truth + drift).
    pub fn drift(&self) -> &ChartDrift {
        &self.drift
    }

    /// path_selector's drift estimate (`hgq/odom_drift`) at time `now`, the
    /// clock last gone back at `jumped_at`: a fresh estimate (this node started
    /// again) becomes path_selector's ([`ChartDrift::take_peer`]). The position
    /// held is corrected anew at the next odometry.
    pub fn take_peer_drift(
        &mut self,
        peer: &PeerDrift,
        now: f64,
        jumped_at: Option<f64>,
    ) -> Result<PeerUse, PeerRefusal> {
        self.drift.take_peer(peer, now, jumped_at)
    }

    /// The obstacles path_selector holds (`hgq/held_obstacles`: every one this
    /// level published before, [`crate::mission::held`]) at time `now`, the clock
    /// last gone back at `jumped_at`: a restarted upper level gets back what it
    /// had confirmed instead of confirming it again from zero (issue 12, item 3;
    /// paper step 2's belief). Taken by a core that took none yet (the first
    /// non-empty set of this clock's run), and then every set stamped before
    /// that first take (a latched topic may deliver older samples of the old
    /// run first, or after); a set stamped after it is path_selector's copy of
    /// this core's own obstacles, no news. Each obstacle becomes a confirmed track as it was
    /// published ([`ObstacleBelief::adopt`]: its variance and hits), unless it
    /// lies in a charted cell or within the gate of a confirmed track (the
    /// obstacles this core confirmed itself before the set came are kept). Not
    /// "only while nothing is confirmed": a restarted planner in view of a rock
    /// confirms it within a few scans, before the latched set has passed the
    /// trust gate. Refused whole (`Err`) when malformed: a non-finite number, a
    /// negative variance, an obstacle outside the map. The route is planned
    /// again when the block statistics moved ([`BlockPlannerCore::update`]).
    pub fn take_held_obstacles(
        &mut self,
        set: &HeldObstacles,
        now: f64,
        jumped_at: Option<f64>,
    ) -> Result<HeldUse, HeldRefusal> {
        let grid = &self.map.grid;
        held::check(set, |o| grid.contains_point(&o.mean))?;
        if let Some(k) = held::kept(set, now, jumped_at, self.held_taken) {
            return Ok(HeldUse::Kept(k));
        }
        self.held_taken.get_or_insert(now);
        let planar = self.map.grid.dims == 2;
        // The obstacles this core confirmed itself; the set's own obstacles may
        // lie nearer each other than the gate (tracks that moved), and all stay.
        let own: Vec<Point> = self.belief.confirmed().iter().map(|t| t.mean).collect();
        let gate = self.params.merge_gate_m;
        let (mut added, mut known) = (0, 0);
        for o in &set.obstacles {
            let mut o = *o;
            if planar {
                o.mean.z = 0.0;
            }
            let is_known = charted_cell(&self.map, &o.mean).is_some()
                || own.iter().any(|m| (m - o.mean).norm() <= gate);
            if !is_known && self.belief.adopt(&o, planar).is_some() {
                added += 1;
            } else {
                known += 1;
            }
        }
        Ok(HeldUse::Taken { added, known })
    }

    /// The vehicle's position from odometry (corrected by the observed drift).
    pub fn on_position(&mut self, t: f64, position: Point) -> Result<(), MissionError> {
        let position = self.drift.correct(&position);
        if !position.iter().all(|v| v.is_finite()) || !t.is_finite() {
            return Err(MissionError::OdometryNotFinite(format!(
                "t {t}, position {:?}",
                [position.x, position.y, position.z]
            )));
        }
        self.t_first.get_or_insert(t);
        self.position = Some(position);
        Ok(())
    }

    /// One sonar scan in `base_link`, taken at the vehicle pose (`position`, `yaw`)
    /// with `position_var` (m^2) of pose uncertainty. Detections are moved to `map`
    /// and merged into the belief (paper step 2). Returns the tracks confirmed by
    /// this scan that are new obstacles (not in a charted cell: returns from the
    /// chart's rocks confirm tracks too, but they are no news, as in
    /// [`BlockPlannerCore::obstacles`]). Non-finite detections are skipped and
    /// counted in the error, the rest are used.
    pub fn on_detections(
        &mut self,
        position: &Point,
        yaw: f64,
        position_var: f64,
        detections: &[Detection],
    ) -> (Vec<u64>, Option<MissionError>) {
        let mut confirmed = Vec::new();
        let mut error = None;
        if !position.iter().all(|v| v.is_finite()) || !yaw.is_finite() {
            return (
                confirmed,
                Some(MissionError::OdometryNotFinite(format!(
                    "pose {:?} yaw {yaw}",
                    [position.x, position.y, position.z]
                ))),
            );
        }
        let pv = if position_var.is_finite() && position_var >= 0.0 {
            position_var
        } else {
            0.0
        };
        // The chart's cells among the returns show the odometry's drift: observe it,
        // then place every return with the corrected pose.
        self.drift.observe(&self.map, position, yaw, detections);
        let position = &self.drift.correct(position);
        for d in detections {
            if !d.point.iter().all(|v| v.is_finite()) || !d.sigma.is_finite() {
                error = Some(MissionError::DetectionNotFinite([
                    d.point.x, d.point.y, d.point.z,
                ]));
                continue;
            }
            let p = body_to_map(position, yaw, &d.point);
            let mut var = d.sigma * d.sigma + pv;
            if self.map.grid.dims == 2 {
                var = var.max(1e-9);
            }
            let mut cov = Matrix3::identity() * var.max(1e-9);
            if self.map.grid.dims == 2 {
                cov[(2, 2)] = 1e-9;
            }
            let p = if self.map.grid.dims == 2 {
                Point::new(p.x, p.y, 0.0)
            } else {
                p
            };
            if !self.map.grid.contains_point(&p) {
                continue; // beyond the map: nothing to plan around
            }
            let event = self.belief.observe(p, cov);
            if let (Ok(e), Some(c)) = (&event, self.map.grid.cell_of(&p)) {
                count_cell(self.track_cells.entry(e.id()).or_default(), c);
            }
            if let Ok(BeliefEvent::Confirmed { id }) = event {
                let charted = self
                    .belief
                    .track(id)
                    .is_some_and(|t| charted_cell(&self.map, &t.estimate().mean).is_some());
                if !charted {
                    confirmed.push(id);
                }
            }
        }
        for id in self.belief.end_scan() {
            self.track_cells.remove(&id);
        }
        (confirmed, error)
    }

    /// Confirmed obstacles of the belief that the prior chart does not already
    /// hold (a detection of a charted rock is no news to the planners).
    ///
    /// Each confirmed track is its mean; with [`UpperConfig::extent_share`], a
    /// track whose returns fell in several cells also gives the centre of each
    /// other cell that holds that share of them ([`extent_cells`]).
    pub fn obstacles(&self) -> Vec<ObstacleEstimate> {
        let mut out = Vec::new();
        for t in self.belief.tracks().iter().filter(|t| t.confirmed) {
            let est = t.estimate();
            if charted_cell(&self.map, &est.mean).is_none() {
                out.push(est);
            }
            let Some(cells) = self.track_cells.get(&t.id) else {
                continue;
            };
            let own = self.map.grid.cell_of(&est.mean);
            let min_hits = self.params.confirm_hits.max(1);
            for (c, hits) in extent_cells(cells, t.hits, self.cfg.extent_share, min_hits) {
                if Some(c) != own && !self.map.is_obstacle(c) {
                    out.push(ObstacleEstimate {
                        mean: self.map.grid.center(c),
                        var: est.var,
                        hits,
                    });
                }
            }
        }
        out
    }

    /// Every obstacle the upper level weighs: the chart's cells and the belief's.
    fn all_obstacles(&self) -> Vec<ObstacleEstimate> {
        let mut v: Vec<ObstacleEstimate> = self
            .map
            .obstacle_cells()
            .into_iter()
            .map(|c| ObstacleEstimate::exact(self.map.grid.center(c)))
            .collect();
        v.extend(self.obstacles());
        v
    }

    /// The phase at time `t`.
    pub fn phase(&self, t: f64) -> UpperPhase {
        match (self.position, self.t_first) {
            (Some(_), Some(t0)) if t - t0 < self.cfg.exploration_s => UpperPhase::Exploring {
                remaining_s: self.cfg.exploration_s - (t - t0),
            },
            (Some(_), Some(_)) if self.route.is_some() => UpperPhase::Routed,
            (Some(_), Some(_)) => UpperPhase::Exploring { remaining_s: 0.0 },
            _ => UpperPhase::WaitingForPosition,
        }
    }

    /// Plans the block route (paper step 3) when due: after exploration, on a new
    /// goal, or when block statistics changed past the threshold. Returns the new
    /// route when one was planned.
    pub fn update(&mut self, t: f64) -> Result<Option<&BlockRoute>, MissionError> {
        let Some(position) = self.position else {
            return Ok(None);
        };
        if !self.has_goal {
            return Ok(None);
        }
        if matches!(self.phase(t), UpperPhase::Exploring { remaining_s } if remaining_s > 0.0) {
            return Ok(None);
        }
        let stats = block_stats(&self.blocks, &self.all_obstacles(), &self.params);
        let due = self.route.is_none()
            || self.route_goal != Some(self.goal)
            || stats_changed(
                &self.route_stats,
                &stats,
                self.cfg.replan_threshold,
                &self.params,
            );
        if !due {
            return Ok(None);
        }
        let start = self
            .blocks
            .block_of_point(&clamp_into(&self.map, &position))
            .ok_or_else(|| MissionError::Setup("vehicle outside the map".into()))?;
        let goal = self
            .blocks
            .block_of_point(&self.goal)
            .ok_or_else(|| MissionError::Setup("goal outside the map".into()))?;
        let obstacles = self.all_obstacles();
        let (route, stats) = plan_block_route(
            &self.blocks,
            &obstacles,
            start,
            goal,
            &self.params,
            &mut self.rng,
        )?;
        self.route = Some(route);
        self.route_stats = stats;
        self.route_goal = Some(self.goal);
        self.routes_planned += 1;
        Ok(self.route.as_ref())
    }
}

/// Whether any block reward moved by more than `threshold` of the scale.
/// One more return of a track in cell `c`.
fn count_cell(cells: &mut Vec<(Cell, u32)>, c: Cell) {
    match cells.iter_mut().find(|(k, _)| *k == c) {
        Some((_, n)) => *n = n.saturating_add(1),
        None => cells.push((c, 1)),
    }
}

/// The cells of a track of `hits` returns (counted per cell in `cells`) that
/// hold at least `share` of them and `min_hits`: the cells an obstacle of more
/// than one cell covers, when its returns merged into one track (the track's
/// mean then lies between them, in one of them or on their border). A single
/// cell's returns spill into a neighbour only by their noise, a few per cent
/// of them at hgq_sim's 0.1-0.26 m, well under a share of 0.25. None when
/// `share` is not in (0, 1].
pub fn extent_cells(
    cells: &[(Cell, u32)],
    hits: u32,
    share: f64,
    min_hits: u32,
) -> impl Iterator<Item = (Cell, u32)> + '_ {
    let on = share > 0.0 && share <= 1.0;
    cells
        .iter()
        .copied()
        .filter(move |&(_, n)| on && n >= min_hits && n as f64 >= share * hits as f64)
}

fn stats_changed(old: &[BlockStats], new: &[BlockStats], threshold: f64, p: &HgqParams) -> bool {
    if old.len() != new.len() {
        return true;
    }
    let scale = old
        .iter()
        .chain(new)
        .map(|s| s.reward.abs())
        .fold(p.obstacle_reward.abs(), f64::max);
    old.iter()
        .zip(new)
        .any(|(a, b)| (a.reward - b.reward).abs() > threshold * scale)
}
