//! What the lower level answers without moving the vehicle: the distance left to
//! the goal, whether a goal can be reached, and a plan preview (the
//! `hgq/get_plan` service), each on the current chart and belief.

use super::{PathSelectorCore, Phase};
use crate::grid_search::reachable;
use crate::mission::messages::{clamp_into, free_start, goal_in_map};
use crate::mission::MissionError;
use crate::planner::PlanOutcome;
use crate::safety::line_ahead;
use crate::world::Point;

impl PathSelectorCore {
    /// The distance still to go, m: along the rest of the followed line while
    /// following, else straight to the goal from the estimate; 0 once reached.
    /// `None` before the first odometry.
    pub fn distance_remaining(&mut self) -> Option<f64> {
        let pos = self.kalman.as_ref().map(|k| k.position())?;
        match self.phase {
            Phase::Reached => Some(0.0),
            Phase::Following if self.planner.current().is_some() => {
                let ahead = line_ahead(self.followed_line(), &pos);
                Some(ahead.windows(2).map(|w| (w[1] - w[0]).norm()).sum())
            }
            _ => Some((self.goal - pos).norm()),
        }
    }

    /// Whether `goal` can be reached from `from` on the known map (the chart, the
    /// obstacles taken in, and the narrow passages closed beside them). When the
    /// closed passages alone cut it off, the chart decides: the core reopens
    /// passages before it gives a goal up (`reopen_passages`).
    pub fn goal_reachable(&self, from: &Point, goal: &Point) -> bool {
        let world = self.planner.world();
        let from = free_start(world, &clamp_into(&self.map, from));
        let (Some(a), Some(b)) = (world.grid.cell_of(&from), world.grid.cell_of(goal)) else {
            return false;
        };
        if reachable(world, a, b) {
            return true;
        }
        self.passages_closed && reachable(&self.map, a, b)
    }

    /// Paper steps 3-6 on a copy of the lower level: the best path of a fresh path
    /// set from `start` (the vehicle's estimate when `None`) to `goal`, in frame
    /// `frame_id`, on the current chart and belief. The vehicle's own plan and
    /// state are not touched. A start inside an obstacle cell starts from the
    /// nearest free cell, as the vehicle's own plans do. `Err` names why there is
    /// no plan: a goal refused like every goal ([`goal_in_map`]), no estimate yet,
    /// a start outside the map, or no way there.
    pub fn preview_plan(
        &self,
        frame_id: &str,
        start: Option<Point>,
        goal: Point,
    ) -> Result<Vec<Point>, MissionError> {
        let goal = goal_in_map(&self.map, frame_id, goal)?;
        let start = match start {
            Some(s) => {
                let s = if self.map.grid.dims == 2 {
                    Point::new(s.x, s.y, 0.0)
                } else {
                    s
                };
                if !s.iter().all(|v| v.is_finite()) || self.map.grid.cell_of(&s).is_none() {
                    return Err(MissionError::StartRefused(format!(
                        "{:?} is not a point of the map [0, {:?}]",
                        [s.x, s.y, s.z],
                        &self.map.grid.size[..self.map.grid.dims]
                    )));
                }
                s
            }
            None => self
                .kalman
                .as_ref()
                .map(|k| k.position())
                .ok_or(MissionError::NoEstimate)?,
        };
        let mut planner = self.planner.clone();
        let start = free_start(planner.world(), &clamp_into(&self.map, &start));
        match planner.plan(start, goal)? {
            PlanOutcome::Reachable { .. } => Ok(planner
                .current()
                .map(|p| p.samples.to_vec())
                .unwrap_or_default()),
            PlanOutcome::Unreachable { reason } => Err(MissionError::Unreachable(reason)),
        }
    }
}
