//! Tentative obstacles: the lower level's reaction on first sight.
//!
//! The upper level confirms a new obstacle after [`HgqParams::confirm_hits`]
//! detections (paper step 2: an estimate is trusted once seen enough), and only
//! then does the lower level switch (steps 8-11). For an obstacle that appears
//! close ahead, that wait (three 5 Hz scans, then a message) is most of the
//! distance the vehicle has left. So the lower level also tracks, on its own, the
//! sonar returns that no known obstacle cell explains, and takes a track near the
//! rest of the followed path in as a **tentative** obstacle at once: with the wide
//! Gaussian its one detection deserves (its variance is the detection's, not the
//! shrunken one of many; step 4 widens an obstacle's Gaussian with its variance,
//! the paper's own device for uncertain obstacles), and switching if it blocks the
//! path. A tentative obstacle becomes **certain** when its track reaches
//! `confirm_hits` or the upper level confirms an obstacle there; one that is not
//! seen again where it should be (the belief drops tentative tracks after
//! [`crate::belief::DEFAULT_TENTATIVE_TTL`] silent scans) is **dropped**, and the
//! caller takes the better path back.
//!
//! Pure bookkeeping over an [`ObstacleBelief`]: which tracks were taken in, and
//! which of those are certain or dropped.

use crate::belief::{ObstacleBelief, Track};
use crate::obstacle::ObstacleEstimate;
use crate::params::HgqParams;
use crate::world::Point;
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// Settings of the reaction on first sight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TentativeParams {
    /// React before confirmation at all. Default true.
    pub enabled: bool,
    /// A track is taken in when it lies within this distance of the vehicle, m.
    /// Farther ones wait for confirmation, which comes long before the vehicle is
    /// there (the sonar sees 8 m ahead). Default 4.0: an obstacle that appears
    /// 4 m ahead at 1 m/s leaves 0.6 s of confirmation and a 1 s lag no room to
    /// spare; a smaller range also costs fewer false alarms.
    pub range_m: f64,
    /// Detections a track needs before it is taken in. Default 2: the second
    /// sight, one scan after the first. On first sight (1), the sonar's false
    /// returns (0.2 per scan) cost about 6 switches per paper_2d mission and made
    /// contacts more frequent, not less (1000 noisy seeds, 1001-2000, obstacles
    /// appearing 2 m ahead: 39 runs with a contact against 5); the first return
    /// already slows the vehicle through the safety layer.
    pub min_hits: u32,
    /// A return within this distance of a known obstacle cell (or inside one) is
    /// that cell's, m; capped at two standard deviations of the return. Default
    /// 0.3.
    pub explained_m: f64,
    /// The sonar's range and horizontal field of view (m, degrees), centred on
    /// `base_link`'s x axis: a tentative obstacle outside them at a scan was not
    /// looked at, so that scan does not count towards dropping it. Defaults 8.0
    /// and 120.0 (hgq_sim's sonar).
    pub sonar_range_m: f64,
    pub sonar_fov_deg: f64,
}

impl Default for TentativeParams {
    fn default() -> Self {
        TentativeParams {
            enabled: true,
            range_m: 4.0,
            min_hits: 2,
            explained_m: 0.3,
            sonar_range_m: 8.0,
            sonar_fov_deg: 120.0,
        }
    }
}

impl TentativeParams {
    /// The first parameter out of range, by name.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("range_m", self.range_m),
            ("explained_m", self.explained_m),
            ("sonar_range_m", self.sonar_range_m),
            ("sonar_fov_deg", self.sonar_fov_deg),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "tentative.{name} must be a finite number >= 0, got {v}"
                ));
            }
        }
        Ok(())
    }
}

/// A track the lower level took in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Taken {
    /// The track's id in the tentative belief.
    pub track: u64,
    /// The estimate handed to the planner (the one to remove on a drop).
    pub estimate: ObstacleEstimate,
    /// Confirmed (by the track's own hits or by the upper level): never dropped.
    pub certain: bool,
    /// Whether taking it in switched the followed path.
    pub switched: bool,
}

/// The tracks of unexplained returns and what was taken in.
#[derive(Debug, Clone)]
pub struct TentativeObstacles {
    params: TentativeParams,
    belief: ObstacleBelief,
    confirm_hits: u32,
    gate_m: f64,
    taken: Vec<Taken>,
    taken_total: u64,
    dropped_total: u64,
}

impl TentativeObstacles {
    /// Tracks with the gate and confirmation count of `hgq`.
    pub fn new(hgq: &HgqParams, params: TentativeParams) -> Self {
        TentativeObstacles {
            params,
            belief: ObstacleBelief::new(hgq),
            confirm_hits: hgq.confirm_hits.max(1),
            gate_m: hgq.merge_gate_m,
            taken: Vec::new(),
            taken_total: 0,
            dropped_total: 0,
        }
    }

    pub fn params(&self) -> &TentativeParams {
        &self.params
    }

    /// One scan's unexplained returns (`map`, with their variance per axis, m^2).
    /// `in_view(p)` says whether the scan could have seen a point `p` (the
    /// sonar's field of view and range at the scan's pose): a track it could not
    /// have seen is not counted as missed. Returns the taken tracks that this scan
    /// dropped (not seen again where they should be, not certain): the caller
    /// removes their estimates from the planner.
    pub fn observe_scan(
        &mut self,
        returns: &[(Point, f64)],
        in_view: &dyn Fn(&Point) -> bool,
    ) -> Vec<Taken> {
        self.belief.excuse(|t| !in_view(&t.mean));
        for (p, var) in returns {
            let mut cov = Matrix3::identity() * var.max(1e-9);
            if p.z == 0.0 {
                cov[(2, 2)] = 1e-9;
            }
            let _ = self.belief.observe(*p, cov);
        }
        let gone = self.belief.end_scan();
        let confirm = self.confirm_hits;
        for t in &mut self.taken {
            if let Some(track) = self.belief.track(t.track) {
                if track.hits >= confirm {
                    t.certain = true;
                }
            }
        }
        let mut dropped = Vec::new();
        self.taken.retain(|t| {
            let drop = !t.certain && gone.contains(&t.track);
            if drop {
                dropped.push(*t);
            }
            !drop
        });
        self.dropped_total += dropped.len() as u64;
        dropped
    }

    /// Tracks not taken in yet with at least `min_hits` detections, within
    /// `range_m` of `position`.
    pub fn candidates(&self, position: &Point) -> Vec<Track> {
        self.belief
            .tracks()
            .iter()
            .filter(|t| t.hits >= self.params.min_hits.max(1))
            .filter(|t| (t.mean - position).norm() <= self.params.range_m)
            .filter(|t| self.taken.iter().all(|k| k.track != t.id))
            .cloned()
            .collect()
    }

    /// Records that `track` was taken in as `estimate` (and whether that switched
    /// the followed path).
    pub fn take(&mut self, track: &Track, estimate: ObstacleEstimate, switched: bool) {
        self.taken.push(Taken {
            track: track.id,
            estimate,
            certain: track.hits >= self.confirm_hits,
            switched,
        });
        self.taken_total += 1;
    }

    /// The upper level confirmed an obstacle at `mean`: the taken tracks within
    /// the gate are certain. Returns whether any was.
    pub fn confirm_near(&mut self, mean: &Point) -> bool {
        let mut any = false;
        for t in &mut self.taken {
            if (t.estimate.mean - mean).norm() <= self.gate_m {
                t.certain = true;
                any = true;
            }
        }
        any
    }

    /// The taken tracks still held.
    pub fn taken(&self) -> &[Taken] {
        &self.taken
    }
    /// Tracks taken in so far.
    pub fn taken_total(&self) -> u64 {
        self.taken_total
    }
    /// Taken tracks dropped so far (false alarms).
    pub fn dropped_total(&self) -> u64 {
        self.dropped_total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p2(x: f64, y: f64) -> Point {
        Point::new(x, y, 0.0)
    }

    #[test]
    fn a_track_taken_on_first_sight_is_dropped_when_not_seen_again() {
        let hgq = HgqParams::default();
        let first_sight = TentativeParams {
            min_hits: 1,
            ..TentativeParams::default()
        };
        let mut t = TentativeObstacles::new(&hgq, first_sight);
        assert!(t
            .observe_scan(&[(p2(5.0, 5.0), 0.04)], &|_| true)
            .is_empty());
        let c = t.candidates(&p2(2.0, 5.0));
        assert_eq!(c.len(), 1);
        assert!(t.candidates(&p2(-3.0, 5.0)).is_empty(), "out of range");
        t.take(&c[0], c[0].estimate(), true);
        assert!(t.candidates(&p2(2.0, 5.0)).is_empty(), "taken once");
        // Silent for the belief's three rounds: dropped, and reported once.
        assert!(t.observe_scan(&[], &|_| true).is_empty());
        assert!(t.observe_scan(&[], &|_| true).is_empty());
        let d = t.observe_scan(&[], &|_| true);
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].estimate.mean, p2(5.0, 5.0));
        assert!(d[0].switched);
        assert!(t.taken().is_empty());
        assert_eq!((t.taken_total(), t.dropped_total()), (1, 1));
    }

    #[test]
    fn a_track_seen_confirm_hits_times_or_confirmed_above_is_kept() {
        let hgq = HgqParams::default();
        let mut t = TentativeObstacles::new(&hgq, TentativeParams::default());
        t.observe_scan(&[(p2(5.0, 5.0), 0.04)], &|_| true);
        assert!(t.candidates(&p2(2.0, 5.0)).is_empty(), "one hit: not yet");
        t.observe_scan(&[(p2(5.02, 5.0), 0.04)], &|_| true);
        let c = t.candidates(&p2(2.0, 5.0));
        t.take(&c[0], c[0].estimate(), true);
        assert!(!t.taken()[0].certain);
        t.observe_scan(&[(p2(4.95, 5.0), 0.04)], &|_| true);
        assert!(t.taken()[0].certain, "three hits");
        for _ in 0..5 {
            assert!(t.observe_scan(&[], &|_| true).is_empty());
        }
        // Another, confirmed by the upper level instead.
        t.observe_scan(&[(p2(8.0, 5.0), 0.04)], &|_| true);
        t.observe_scan(&[(p2(8.0, 5.0), 0.04)], &|_| true);
        let c = t.candidates(&p2(6.0, 5.0));
        assert_eq!(c.len(), 1);
        t.take(&c[0], c[0].estimate(), true);
        assert!(!t.confirm_near(&p2(12.0, 5.0)));
        assert!(t.confirm_near(&p2(8.2, 5.0)));
        for _ in 0..5 {
            assert!(t.observe_scan(&[], &|_| true).is_empty());
        }
        assert_eq!(t.taken().len(), 2);
        assert_eq!(t.dropped_total(), 0);
    }

    #[test]
    fn a_track_out_of_view_is_not_dropped_for_being_unseen() {
        let hgq = HgqParams::default();
        let mut t = TentativeObstacles::new(&hgq, TentativeParams::default());
        let all = |_: &Point| true;
        t.observe_scan(&[(p2(5.0, 5.0), 0.04)], &all);
        t.observe_scan(&[(p2(5.0, 5.0), 0.04)], &all);
        let c = t.candidates(&p2(3.0, 5.0));
        t.take(&c[0], c[0].estimate(), true);
        // The vehicle turns away: ten scans that could not see it.
        let away = |p: &Point| p.x > 100.0;
        for _ in 0..10 {
            assert!(t.observe_scan(&[], &away).is_empty());
        }
        assert_eq!(t.taken().len(), 1);
        // Back in view and not there: dropped after three scans.
        let mut dropped = 0;
        for _ in 0..3 {
            dropped += t.observe_scan(&[], &all).len();
        }
        assert_eq!(dropped, 1);
    }
}
