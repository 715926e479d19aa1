//! The obstacles a restarted block_planner gets back (issue 12, item 3): the
//! upper level's belief (paper step 2: the obstacles "taking sensors
//! observations into consideration") lives in one process, and a restart used to
//! start it from zero, so every obstacle was confirmed again, one by one, and each
//! re-confirmation changed the block route under the lower level. path_selector
//! keeps every obstacle block_planner published ([`HeldSet`]: the latest
//! estimate of each) and latches that set on `hgq/held_obstacles`; a
//! restarted block_planner takes the sets sent before it started
//! ([`crate::mission::BlockPlannerCore::take_held_obstacles`]).
//!
//! What the set is taken as: each obstacle as it was published, mean, variance and
//! hits, a confirmed track ([`crate::belief::ObstacleBelief::adopt`]). The
//! variance is the fused estimate's and is kept as it is: the obstacles are
//! static, time does not widen them, and the same variances give the same block
//! statistics (paper 3.1, `r = a*h1 + b*(h2 + h3)`), so the restarted planner weighs its blocks
//! as before. The hits are at least `confirm_hits` (they were confirmed).
//!
//! Time jumps: a clock that goes back is a restarted simulator. Its odometry has
//! not drifted yet, so the drift estimate is reset ([`crate::drift`]); the
//! obstacles are of the sea, not of the clock, and both planners keep theirs
//! across a jump (`on_time_jump` keeps the belief and the known obstacles; the
//! simulated sonar, obstacle_sensor, keeps its world too). So the hand-over
//! gives a block_planner started after a jump what it would have kept had it
//! not restarted: path_selector re-sends its set, stamped anew, when it sees the
//! jump, and a set stamped in the run before the jump (after now, or before the
//! jump this node saw) is left for the re-sent one.

use crate::drift::FUTURE_TOLERANCE_S;
use crate::obstacle::ObstacleEstimate;

/// Every obstacle the upper level published (`/hgq/obstacles`), the latest
/// estimate of each: a published obstacle replaces the held one nearest to it
/// within the merge gate (the same obstacle, refined by more returns), else it
/// is added; none is removed. So a restart of block_planner, whose first sets
/// are empty or partial, takes nothing away, and the set handed back is what
/// the planner had published last, not its first, coarser estimates.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HeldSet {
    obstacles: Vec<ObstacleEstimate>,
    version: u64,
}

impl HeldSet {
    /// An empty set.
    pub fn new() -> HeldSet {
        HeldSet::default()
    }

    /// One `/hgq/obstacles` set (chart frame) merged in with the merge gate
    /// `gate_m` (m); invalid estimates are skipped. Each held obstacle is
    /// replaced by one published obstacle at most, the nearest pairs first;
    /// published ones left over are added. Returns whether the set changed.
    pub fn merge(&mut self, published: &[ObstacleEstimate], gate_m: f64) -> bool {
        let valid: Vec<&ObstacleEstimate> = published.iter().filter(|o| o.is_valid()).collect();
        // Pairs within the gate, nearest first: each held obstacle goes to the
        // published one nearest it, each published one to one held at most.
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (j, o) in valid.iter().enumerate() {
            for (i, h) in self.obstacles.iter().enumerate() {
                let d = (h.mean - o.mean).norm();
                if d <= gate_m {
                    pairs.push((d, i, j));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut held_to = vec![None; self.obstacles.len()];
        let mut matched = vec![false; valid.len()];
        for (_, i, j) in pairs {
            if held_to[i].is_none() && !matched[j] {
                held_to[i] = Some(j);
                matched[j] = true;
            }
        }
        let mut changed = false;
        for (i, j) in held_to.iter().enumerate() {
            if let Some(j) = *j {
                if self.obstacles[i] != *valid[j] {
                    self.obstacles[i] = *valid[j];
                    changed = true;
                }
            }
        }
        for (j, o) in valid.iter().enumerate() {
            if !matched[j] {
                self.obstacles.push(**o);
                changed = true;
            }
        }
        if changed {
            self.version += 1;
        }
        changed
    }

    /// The obstacles held, in the order first published.
    pub fn obstacles(&self) -> &[ObstacleEstimate] {
        &self.obstacles
    }

    /// Incremented at every change.
    pub fn version(&self) -> u64 {
        self.version
    }
}

/// The set path_selector holds, as `hgq/held_obstacles` carries it.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldObstacles {
    /// The obstacles, chart frame.
    pub obstacles: Vec<ObstacleEstimate>,
    /// The message's stamp, s on the node's clock.
    pub stamp: f64,
}

/// What became of a well-formed set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeldUse {
    /// Merged into the belief: `added` obstacles became confirmed tracks,
    /// `known` were known already (within the gate of a confirmed track, or in
    /// a charted cell).
    Taken {
        /// Obstacles added.
        added: usize,
        /// Obstacles known already.
        known: usize,
    },
    /// Not taken; the belief is as it was (no news, nothing to log).
    Kept(HeldKept),
}

/// Why a well-formed set was not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeldKept {
    /// No obstacle in it (path_selector has not heard of any yet).
    Empty,
    /// Stamped after now: sent before the clock went back; path_selector
    /// re-sends it after the jump.
    FromTheFuture,
    /// Stamped before the last clock jump back this node saw.
    BeforeTimeJump,
    /// Stamped after the first set was taken since this core was made: the
    /// copy of this core's own obstacles (or a new chart came since).
    Taken,
}

/// Why a set was refused as malformed (logged once by the node).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HeldRefusal {
    /// The stamp is not a finite number.
    #[error("held obstacles stamped {0}: not a finite time")]
    Stamp(f64),
    /// An obstacle with a non-finite number or a negative variance.
    #[error("held obstacle {index} not finite or with a negative variance: {mean:?}, var {var}")]
    NotValid {
        /// Its place in the set.
        index: usize,
        /// Its mean.
        mean: [f64; 3],
        /// Its variance.
        var: f64,
    },
    /// An obstacle outside the map.
    #[error("held obstacle {index} at {mean:?} is outside the map")]
    OutsideMap {
        /// Its place in the set.
        index: usize,
        /// Its mean.
        mean: [f64; 3],
    },
}

/// The checks of a set before any obstacle is taken: a malformed set is
/// refused whole (it is not path_selector's). `inside` says whether a point
/// lies in the map.
pub fn check(
    held: &HeldObstacles,
    inside: impl Fn(&ObstacleEstimate) -> bool,
) -> Result<(), HeldRefusal> {
    if !held.stamp.is_finite() {
        return Err(HeldRefusal::Stamp(held.stamp));
    }
    for (index, o) in held.obstacles.iter().enumerate() {
        let mean = [o.mean.x, o.mean.y, o.mean.z];
        if !o.is_valid() {
            return Err(HeldRefusal::NotValid {
                index,
                mean,
                var: o.var,
            });
        }
        if !inside(o) {
            return Err(HeldRefusal::OutsideMap { index, mean });
        }
    }
    Ok(())
}

/// Why a well-formed set is not taken at `now` (the clock last gone back at
/// `jumped_at`) by a core that took its first set at `taken_at`, if it is not.
pub fn kept(
    held: &HeldObstacles,
    now: f64,
    jumped_at: Option<f64>,
    taken_at: Option<f64>,
) -> Option<HeldKept> {
    if taken_at.is_some_and(|t| held.stamp > t) {
        Some(HeldKept::Taken)
    } else if held.obstacles.is_empty() {
        Some(HeldKept::Empty)
    } else if now.is_finite() && held.stamp > now + FUTURE_TOLERANCE_S {
        Some(HeldKept::FromTheFuture)
    } else if jumped_at.is_some_and(|t| held.stamp < t) {
        Some(HeldKept::BeforeTimeJump)
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Point;

    fn est(x: f64, y: f64, var: f64, hits: u32) -> ObstacleEstimate {
        ObstacleEstimate {
            mean: Point::new(x, y, 0.0),
            var,
            hits,
        }
    }

    #[test]
    fn the_held_set_keeps_the_latest_estimate_of_every_obstacle_ever_published() {
        let mut h = HeldSet::new();
        assert!(h.merge(&[est(4.6, 3.4, 0.02, 3), est(4.5, 9.5, 0.02, 3)], 0.5));
        // Refined: the same obstacles, more hits; plus a new one.
        assert!(h.merge(
            &[
                est(4.52, 3.48, 0.005, 12),
                est(4.5, 9.5, 0.02, 3),
                est(8.5, 1.5, 0.02, 3)
            ],
            0.5
        ));
        assert_eq!(
            h.obstacles(),
            &[
                est(4.52, 3.48, 0.005, 12),
                est(4.5, 9.5, 0.02, 3),
                est(8.5, 1.5, 0.02, 3)
            ]
        );
        let v = h.version();
        // The same set again is no change; an empty or partial one (a
        // restarted block_planner) takes nothing away.
        assert!(!h.merge(&[est(8.5, 1.5, 0.02, 3)], 0.5));
        assert!(!h.merge(&[], 0.5));
        assert_eq!(h.version(), v);
        assert_eq!(h.obstacles().len(), 3);
        // Two published obstacles near one held one: the nearer replaces it,
        // the other is added (one held obstacle is replaced once per set),
        // whatever their order.
        assert!(h.merge(&[est(8.9, 1.5, 0.02, 4), est(8.6, 1.5, 0.02, 4)], 0.5));
        assert_eq!(h.obstacles().len(), 4);
        assert_eq!(h.obstacles()[2], est(8.6, 1.5, 0.02, 4));
        assert_eq!(h.obstacles()[3], est(8.9, 1.5, 0.02, 4));
        // Not valid: skipped.
        assert!(!h.merge(&[est(f64::NAN, 1.0, 0.1, 3)], 0.5));
    }
}
