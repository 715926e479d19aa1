//! The lower level's reaction to new obstacles (paper steps 8-11): a sonar scan's
//! unexplained returns as tentative obstacles, the upper level's confirmed ones,
//! the switch to another stored path or the relearn, and the peers' replans.

use super::super::messages::{clamp_into, free_start};
use super::*;
use crate::detection::Detection;
use crate::drift::charted_cell;
use crate::frames::{body_to_map, map_vector_to_body};
use crate::planner::PlanOutcome;
use crate::safety::line_ahead;
use crate::smoothing::segment_clearance;

impl PathSelectorCore {
    /// One sonar scan in `base_link` taken at time `t` at the odometry pose
    /// (`position`, `yaw`) with `position_var` (m^2, [`position_variance`]) of pose
    /// uncertainty:
    /// - its returns of charted cells update the odometry drift estimate
    ///   ([`crate::drift::ChartDrift`]);
    /// - the returns that no known obstacle cell explains feed the safety layer
    ///   ([`crate::safety`]) and the tentative tracks ([`crate::tentative`]);
    /// - a tentative track within reach and near the rest of the followed line is
    ///   taken in as a new obstacle at once (steps 8-11 on first sight); a taken
    ///   one that is not seen again is removed, and when it had switched the path
    ///   the lower level replans on the route (the better path back).
    pub fn on_scan(
        &mut self,
        t: f64,
        position: &Point,
        yaw: f64,
        position_var: f64,
        detections: &[Detection],
    ) -> ScanOutcome {
        let mut out = ScanOutcome {
            drift_matched: self
                .drift
                .observe(&self.landmarks, position, yaw, detections),
            ..ScanOutcome::default()
        };
        if !(t.is_finite() && yaw.is_finite() && position.iter().all(|v| v.is_finite())) {
            return out;
        }
        if out.drift_matched > 0 {
            self.landmark_seen_t = Some(t);
        }
        let pv = if position_var.is_finite() && position_var >= 0.0 {
            position_var
        } else {
            0.0
        };
        let pose = self.drift.correct(position);
        let world = self.planner.world();
        let mut unexplained = Vec::new();
        // Returns of a tentative obstacle taken in lie in its own (now known) cell:
        // they still count for its track, or it would never be confirmed.
        let mut of_tentative = Vec::new();
        let gate = self.gate_m;
        for d in detections {
            if !(d.point.iter().all(|v| v.is_finite()) && d.sigma.is_finite()) {
                continue;
            }
            let mut p = body_to_map(&pose, yaw, &d.point);
            if self.map.grid.dims == 2 {
                p.z = 0.0;
            }
            if !self.map.grid.contains_point(&p) {
                continue;
            }
            let var = d.sigma * d.sigma + pv;
            let lim = self.cfg.tentative.explained_m.min(2.0 * var.sqrt());
            let inside = world.grid.cell_of(&p).is_some_and(|c| world.is_obstacle(c));
            if inside || segment_clearance(world, &p, &p, lim + 1e-9) <= lim {
                let pending = self.tentative.taken().iter();
                if pending
                    .filter(|k| !k.certain)
                    .any(|k| (k.estimate.mean - p).norm() <= gate)
                {
                    of_tentative.push((p, var));
                }
                continue; // a known cell's return
            }
            unexplained.push((p, var));
        }
        let memory = self.cfg.safety.return_memory_s;
        self.returns.retain(|r| t - r.t <= memory && r.t <= t);
        self.returns
            .extend(unexplained.iter().map(|(p, _)| SeenReturn { t, point: *p }));
        if !self.cfg.tentative.enabled {
            return out;
        }
        // Drops first: a false alarm's path comes back before new ones are weighed.
        of_tentative.extend_from_slice(&unexplained);
        let (range, half_fov) = (
            self.cfg.tentative.sonar_range_m,
            0.5 * self.cfg.tentative.sonar_fov_deg.to_radians(),
        );
        let in_view = |q: &Point| {
            let b = map_vector_to_body(yaw, &(q - pose));
            b.norm() <= range && b.y.atan2(b.x).abs() <= half_fov
        };
        for taken in self.tentative.observe_scan(&of_tentative, &in_view) {
            out.dropped += 1;
            self.reaction.tentative_dropped += 1;
            self.known.retain(|k| *k != taken.estimate);
            self.planner.remove_obstacle(&taken.estimate);
            self.dstar = None; // a peer's repaired search holds the old cell
            self.followed_key = (u64::MAX, 0);
            if taken.switched {
                self.reaction.false_alarm_switches += 1;
                if matches!(self.phase, Phase::Following) && self.replan().is_ok() {
                    out.replanned = true;
                }
            }
        }
        let Some(here) = self
            .kalman
            .as_ref()
            .map(|k| clamp_into(&self.map, &k.position()))
        else {
            return out;
        };
        if !matches!(self.phase, Phase::Following) {
            return out;
        }
        let radius = self.planner.params().block_radius_m;
        for track in self.tentative.candidates(&here) {
            let line = self.followed_line().to_vec();
            let ahead = line_ahead(&line, &here);
            if crate::guidance::distance_to_path(&ahead, &track.mean) > radius {
                continue;
            }
            let est = track.estimate();
            self.known.push(est);
            let outcome = self.switch_for(est, here);
            let switched = matches!(
                outcome,
                SwitchOutcome::Switched { .. } | SwitchOutcome::Relearned { .. }
            );
            self.tentative.take(&track, est, switched);
            self.reaction.tentative_taken += 1;
            out.taken.push(outcome);
            if !matches!(self.phase, Phase::Following) {
                break;
            }
        }
        out
    }

    /// When the planner runs on the chart with its narrow passages closed, rebuilds
    /// it on the chart itself (with every obstacle taken in so far) and returns true;
    /// false when the passages were open already.
    fn reopen_passages(&mut self) -> Result<bool, MissionError> {
        if !self.passages_closed && self.planner.new_passages_closed() == 0 {
            return Ok(false);
        }
        self.passages_closed = false;
        let params = self.planner.params().clone();
        let counts = self.planner.blocks().counts;
        let mut planner = HgqPlanner::new(self.map.clone(), &counts[..self.map.grid.dims], params)?;
        for o in &self.known {
            planner.add_obstacle(*o);
        }
        self.planner = planner;
        Ok(true)
    }

    /// The peer planners' path from the vehicle to the goal on the known map
    /// (A* afresh, or D* Lite's repaired search), followed; `false` when the goal
    /// cannot be reached.
    fn peer_plan(&mut self, start: Point) -> Result<bool, MissionError> {
        let world = self.planner.world();
        let grid = &world.grid;
        let (Some(sc), Some(gc)) = (grid.cell_of(&start), grid.cell_of(&self.goal)) else {
            return Err(MissionError::Setup("start or goal outside the map".into()));
        };
        let path = match self.cfg.planner {
            PeerPlanner::Astar | PeerPlanner::Hgq => crate::astar::astar(world, sc, gc),
            PeerPlanner::DstarLite => {
                let d = self.dstar.get_or_insert_with(|| {
                    crate::dstar_lite::DStarLite::new(world.clone(), sc, gc)
                });
                if d.goal() != gc {
                    *d = crate::dstar_lite::DStarLite::new(world.clone(), sc, gc);
                }
                d.move_start(sc);
                d.compute()
            }
        };
        let Some(path) = path else {
            return Ok(false);
        };
        self.peer_expanded += path.expanded as u64;
        let goal = self.goal;
        self.planner.follow_cells(goal, path.cells);
        Ok(true)
    }

    pub(super) fn replan(&mut self) -> Result<(), MissionError> {
        if self.cfg.planner != PeerPlanner::Hgq {
            let Some(k) = &self.kalman else {
                return Ok(());
            };
            if self.route.is_none() {
                return Ok(());
            }
            let start = free_start(self.planner.world(), &clamp_into(&self.map, &k.position()));
            if self.peer_plan(start)? {
                self.phase = Phase::Following;
                self.guidance.reset();
            } else {
                self.phase =
                    Phase::Unreachable("the goal cannot be reached on the known map".into());
            }
            self.path_version += 1;
            self.planned_version = self.path_version;
            return Ok(());
        }
        let (Some(k), Some(route)) = (&self.kalman, &self.route) else {
            return Ok(());
        };
        let start = free_start(self.planner.world(), &clamp_into(&self.map, &k.position()));
        match self.planner.plan_on_route(start, self.goal, route)? {
            PlanOutcome::Reachable { .. } => {
                self.phase = Phase::Following;
                self.guidance.reset();
                self.path_version += 1;
                self.planned_version = self.path_version;
            }
            PlanOutcome::Unreachable { .. } if self.reopen_passages()? => {
                return self.replan();
            }
            PlanOutcome::Unreachable { reason } => {
                self.phase = Phase::Unreachable(reason);
                self.path_version += 1;
            }
        }
        Ok(())
    }

    /// The drift observer's landmarks: the chart's cells and, with
    /// [`SelectorConfig::confirmed_landmarks`], the cell of each obstacle in the
    /// upper level's (complete) list of confirmed ones. A confirmed obstacle was
    /// placed with the estimate of its time, half a cell's error at most or it
    /// would have been marked in another cell; its returns then hold the estimate
    /// to that error instead of letting it drift on where no charted cell is in
    /// view (paper_2d's goal approach, beside its third new obstacle).
    fn update_landmarks(&mut self, obstacles: &[ObstacleEstimate]) {
        if !self.cfg.confirmed_landmarks {
            return;
        }
        let mut w = self.map.clone();
        for o in obstacles.iter().filter(|o| o.is_valid()) {
            if let Some(c) = w.grid.cell_of(&o.mean) {
                w.set_obstacle(c, true);
            }
        }
        if w.occupancy() != self.landmarks.occupancy() {
            self.landmarks = w;
        }
    }

    /// The upper level's obstacle list: those not yet known are new obstacles
    /// (steps 8-11) and may switch the followed path. An obstacle is known when
    /// one taken in before (confirmed or tentative) lies within the merge gate in
    /// the same cell; a tentative one there becomes certain. Returns what each new
    /// one did.
    pub fn on_obstacles(&mut self, obstacles: &[ObstacleEstimate]) -> Vec<SwitchOutcome> {
        self.held.merge(obstacles, self.gate_m);
        self.update_landmarks(obstacles);
        let mut out = Vec::new();
        for o in obstacles {
            if !o.is_valid() {
                continue;
            }
            let known_cell = charted_cell(&self.map, &o.mean).is_some();
            self.tentative.confirm_near(&o.mean);
            let grid = &self.map.grid;
            let cell = grid.cell_of(&o.mean);
            let seen = self
                .known
                .iter()
                .any(|k| (k.mean - o.mean).norm() <= self.gate_m && grid.cell_of(&k.mean) == cell);
            if known_cell || seen {
                continue;
            }
            self.known.push(*o);
            let position = self
                .kalman
                .as_ref()
                .map(|k| clamp_into(&self.map, &k.position()));
            let Some(position) = position else {
                self.planner.add_obstacle(*o);
                continue;
            };
            out.push(self.switch_for(*o, position));
        }
        out
    }

    /// A new obstacle for a peer planner: mark its cells; when the map changed,
    /// A* replans from the vehicle (D* Lite repairs its search) and the new path is
    /// followed if it differs (counted as a switch).
    fn peer_switch(&mut self, o: ObstacleEstimate, position: Point) -> SwitchOutcome {
        let vc = self.planner.world().grid.cell_of(&position);
        let changed = self.planner.mark_obstacle(o, vc);
        self.followed_key = (u64::MAX, 0);
        if changed.is_empty() || !matches!(self.phase, Phase::Following) {
            return SwitchOutcome::Unaffected { deleted: 0 };
        }
        let start = free_start(self.planner.world(), &position);
        if let Some(d) = &mut self.dstar {
            // The move first, then the changed edges (D* Lite's km follows the move).
            if let Some(sc) = self.planner.world().grid.cell_of(&start) {
                d.move_start(sc);
            }
            let ch: Vec<(crate::world::Cell, bool)> = changed.iter().map(|c| (*c, true)).collect();
            d.set_obstacles(&ch);
        }
        let before = self.planner.current().map(|p| p.cells.clone());
        match self.peer_plan(start) {
            Ok(true) => {
                let after = self.planner.current().map(|p| p.cells.clone());
                let id = self.planner.current().map(|p| p.id).unwrap_or(0);
                self.path_version += 1;
                if after != before {
                    self.switches += 1;
                    self.guidance.reset();
                }
                SwitchOutcome::Switched {
                    from_id: id,
                    to_id: id,
                    relearned_added: false,
                    deleted: 0,
                }
            }
            Ok(false) | Err(_) => {
                let reason = "the goal cannot be reached on the known map".to_string();
                self.phase = Phase::Unreachable(reason.clone());
                self.path_version += 1;
                SwitchOutcome::Unreachable { reason, deleted: 0 }
            }
        }
    }

    /// Steps 8-11 for one new obstacle `o` (already in `known`) with the vehicle
    /// at `position`: switch, relearn or give up, and count it.
    fn switch_for(&mut self, o: ObstacleEstimate, position: Point) -> SwitchOutcome {
        if self.cfg.planner != PeerPlanner::Hgq {
            return self.peer_switch(o, position);
        }
        if !matches!(self.phase, Phase::Following) {
            self.planner.add_obstacle(o);
            return SwitchOutcome::Unaffected { deleted: 0 };
        }
        let outcome = self.planner.new_obstacle(o, position);
        match &outcome {
            SwitchOutcome::Unaffected { .. } => {}
            SwitchOutcome::Switched { .. } => {
                self.switches += 1;
                self.path_version += 1;
                self.guidance.reset();
            }
            SwitchOutcome::Relearned { .. } => {
                self.relearns += 1;
                self.switches += 1;
                self.path_version += 1;
                self.guidance.reset();
            }
            SwitchOutcome::Unreachable { reason, .. } => match self.reopen_passages() {
                Ok(true) => {
                    // Without the closed passages the goal may still be reachable.
                    if let Err(e) = self.replan() {
                        self.phase = Phase::Unreachable(format!("replanning failed: {e}"));
                    }
                    self.switches += 1;
                    self.relearns += 1;
                }
                Ok(false) => {
                    self.phase = Phase::Unreachable(reason.clone());
                    self.path_version += 1;
                }
                Err(e) => {
                    self.phase = Phase::Unreachable(format!("{reason}; reopening passages: {e}"));
                    self.path_version += 1;
                }
            },
        }
        // The known map changed: the followed line is remade.
        self.followed_key = (u64::MAX, 0);
        outcome
    }
}
