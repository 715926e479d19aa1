//! The obstacle belief: what the planners know of the obstacles, built from noisy
//! sonar detections (paper step 2: "taking sensors observations into consideration
//! to know the initial (uncertain) positions of obstacles"; section 4: "by using
//! sensors with noisy information, the robot can determine uncertainly the
//! positions of obstacles"; steps 8 and 11: a *new* obstacle seen during the
//! mission).
//!
//! Each obstacle is a *track*: a Gaussian position estimate (mean, 3 x 3
//! covariance) in the `map` frame and the number of detections merged into it.
//!
//! - **Gate.** A detection merges into the track whose mean is nearest to it, if
//!   that mean lies within [`HgqParams::merge_gate_m`] metres (a *Euclidean* gate).
//!   Euclidean rather than Mahalanobis because a track's covariance shrinks with
//!   every hit: a Mahalanobis gate on a well-observed obstacle would reject its own
//!   later, noisier detections and split one obstacle into several tracks. The
//!   gate in metres is also what the parameter's name and unit promise. Outside
//!   every gate, a detection starts a new *tentative* track.
//! - **Update.** The merge is the information-weighted (Kalman) fusion of two
//!   Gaussians: with track `(m, P)` and detection `(z, R)`,
//!   `K = P (P + R)^-1`, `m' = m + K (z - m)`, `P' = (I - K) P` (symmetrised).
//!   For a static obstacle this is the recursive form of the inverse-covariance
//!   weighted mean of all detections; equal covariances give the plain mean and
//!   `P / n`.
//! - **Confirmation.** A track is *confirmed* once it holds
//!   [`HgqParams::confirm_hits`] detections. The observation that confirms it
//!   returns [`BeliefEvent::Confirmed`], exactly once per track: this is the "new
//!   obstacle" event on which the lower level switches paths (steps 8-11).
//! - **False positives.** [`ObstacleBelief::end_scan`] closes one observation round
//!   (one sonar sweep). A tentative track not re-observed within the last
//!   [`ObstacleBelief::tentative_ttl`] rounds is dropped (default
//!   [`DEFAULT_TENTATIVE_TTL`]): a false positive is rarely seen twice in the same
//!   place. Confirmed tracks are never dropped (obstacles are static; a vanished
//!   obstacle only costs a detour).
//! - **Variance.** [`ObstacleBelief::confirmed`] reports each track as an
//!   [`ObstacleEstimate`] whose isotropic `var` is the *largest eigenvalue* of its
//!   covariance: the conservative choice, so the obstacle's negative Gaussian
//!   (step 4) is never narrower than the estimate's worst axis.
//!
//! In 2D every point has `z == 0` and covariances may have a zero z row/column:
//! the fusion adds a tiny regulariser ([`REGULARISER`]) to `P + R` before
//! inverting, which leaves such an axis at gain 0 and changes nothing else
//! measurably.
//!
//! Observations with a non-finite coordinate or covariance entry, or with a
//! covariance that is not positive semi-definite, are rejected with an error and
//! never touch a track. Everything is deterministic: tracks are kept in creation
//! order and ties in the gate go to the older track.

use crate::obstacle::ObstacleEstimate;
use crate::params::HgqParams;
use crate::world::Point;
use nalgebra::{Matrix3, SymmetricEigen};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Rounds a tentative track may go unobserved before it is dropped as a false
/// positive. Default 3: a real obstacle in view is seen in nearly every sweep, so
/// three silent sweeps in a row mean it was noise (or has left the field of view,
/// in which case it will start again when it comes back).
pub const DEFAULT_TENTATIVE_TTL: u64 = 3;

/// Added to the diagonal of `P + R` before inverting (m^2).
pub const REGULARISER: f64 = 1e-12;

/// Tolerance (m^2) for a covariance's symmetry and for its smallest eigenvalue.
const PSD_TOL: f64 = 1e-9;

/// Why an observation was rejected.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BeliefError {
    #[error("observation position is not finite: {0:?}")]
    NonFinitePosition([f64; 3]),
    #[error("observation covariance has a non-finite entry")]
    NonFiniteCovariance,
    #[error("observation covariance is not symmetric")]
    Asymmetric,
    #[error("observation covariance is not positive semi-definite (eigenvalue {0})")]
    NotPsd(f64),
}

/// What one observation did to the belief.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BeliefEvent {
    /// The detection started a new tentative track.
    New { id: u64 },
    /// The detection merged into an existing track (tentative or confirmed).
    Updated { id: u64 },
    /// The detection merged into (or started, when `confirm_hits == 1`) a track
    /// that thereby became confirmed: a new obstacle (paper steps 8, 11).
    /// Reported once per track.
    Confirmed { id: u64 },
}

impl BeliefEvent {
    /// The track the event concerns.
    pub fn id(&self) -> u64 {
        match *self {
            BeliefEvent::New { id }
            | BeliefEvent::Updated { id }
            | BeliefEvent::Confirmed { id } => id,
        }
    }
}

/// One obstacle track.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Track {
    /// Unique, increasing from 0 in creation order.
    pub id: u64,
    /// Mean position in the `map` frame, m.
    pub mean: Point,
    /// Position covariance, m^2.
    pub cov: Matrix3<f64>,
    /// Detections merged into this track.
    pub hits: u32,
    /// Whether the track reached `confirm_hits`.
    pub confirmed: bool,
    /// The observation round (see [`ObstacleBelief::end_scan`]) of the last detection.
    pub last_seen: u64,
}

impl Track {
    /// The isotropic variance: the largest eigenvalue of the covariance (m^2).
    pub fn var(&self) -> f64 {
        max_eigenvalue(&self.cov)
    }
    /// The track as the planners see it.
    pub fn estimate(&self) -> ObstacleEstimate {
        ObstacleEstimate {
            mean: self.mean,
            var: self.var(),
            hits: self.hits,
        }
    }
}

fn max_eigenvalue(m: &Matrix3<f64>) -> f64 {
    SymmetricEigen::new(*m)
        .eigenvalues
        .iter()
        .fold(0.0f64, |a, &b| a.max(b))
}

/// The set of obstacle tracks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObstacleBelief {
    tracks: Vec<Track>,
    next_id: u64,
    round: u64,
    gate_m: f64,
    confirm_hits: u32,
    /// Rounds a tentative track may go unobserved (see [`DEFAULT_TENTATIVE_TTL`]).
    pub tentative_ttl: u64,
}

impl ObstacleBelief {
    /// An empty belief with the gate and confirmation count of `params`
    /// (`merge_gate_m`, `confirm_hits`; a `confirm_hits` of 0 is treated as 1).
    pub fn new(params: &HgqParams) -> Self {
        ObstacleBelief {
            tracks: Vec::new(),
            next_id: 0,
            round: 0,
            gate_m: params.merge_gate_m,
            confirm_hits: params.confirm_hits.max(1),
            tentative_ttl: DEFAULT_TENTATIVE_TTL,
        }
    }

    /// The same tracks under the gate and confirmation count of `params` (a
    /// parameter change keeps what has been seen). A tentative track with enough
    /// hits for the new count is confirmed at its next observation.
    pub fn with_params(&self, params: &HgqParams) -> Self {
        ObstacleBelief {
            gate_m: params.merge_gate_m,
            confirm_hits: params.confirm_hits.max(1),
            ..self.clone()
        }
    }

    /// The same belief with another tentative-track lifetime in rounds.
    pub fn with_tentative_ttl(mut self, rounds: u64) -> Self {
        self.tentative_ttl = rounds;
        self
    }

    /// Merges one detection at `p_map` (map frame, m) with covariance `cov` (m^2)
    /// into the belief. Errors leave the belief unchanged.
    pub fn observe(&mut self, p_map: Point, cov: Matrix3<f64>) -> Result<BeliefEvent, BeliefError> {
        if !p_map.iter().all(|v| v.is_finite()) {
            return Err(BeliefError::NonFinitePosition([p_map.x, p_map.y, p_map.z]));
        }
        if !cov.iter().all(|v| v.is_finite()) {
            return Err(BeliefError::NonFiniteCovariance);
        }
        if (cov - cov.transpose()).abs().max() > PSD_TOL * (1.0 + cov.abs().max()) {
            return Err(BeliefError::Asymmetric);
        }
        let cov = (cov + cov.transpose()) * 0.5;
        let min_eig = SymmetricEigen::new(cov)
            .eigenvalues
            .iter()
            .fold(f64::INFINITY, |a, &b| a.min(b));
        if min_eig < -PSD_TOL {
            return Err(BeliefError::NotPsd(min_eig));
        }

        // Nearest track inside the gate; ties go to the older track.
        let mut best: Option<(usize, f64)> = None;
        for (i, t) in self.tracks.iter().enumerate() {
            let d = (t.mean - p_map).norm();
            if d <= self.gate_m && best.is_none_or(|(_, bd)| d < bd) {
                best = Some((i, d));
            }
        }

        let round = self.round;
        let confirm_hits = self.confirm_hits;
        match best {
            None => {
                let id = self.next_id;
                self.next_id += 1;
                let confirmed = confirm_hits <= 1;
                self.tracks.push(Track {
                    id,
                    mean: p_map,
                    cov,
                    hits: 1,
                    confirmed,
                    last_seen: round,
                });
                Ok(if confirmed {
                    BeliefEvent::Confirmed { id }
                } else {
                    BeliefEvent::New { id }
                })
            }
            Some((i, _)) => {
                let t = &mut self.tracks[i];
                let s = t.cov + cov + Matrix3::identity() * REGULARISER;
                // s is symmetric positive definite (sum of PSD + regulariser).
                let s_inv = s.try_inverse().unwrap_or_else(Matrix3::zeros);
                let k = t.cov * s_inv;
                let mean = t.mean + k * (p_map - t.mean);
                let p = (Matrix3::identity() - k) * t.cov;
                let p = (p + p.transpose()) * 0.5;
                if !(mean.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())) {
                    // Cannot happen for finite, PSD inputs; never poison a track.
                    return Err(BeliefError::NonFiniteCovariance);
                }
                t.mean = mean;
                t.cov = p;
                t.hits = t.hits.saturating_add(1);
                t.last_seen = round;
                let id = t.id;
                if !t.confirmed && t.hits >= confirm_hits {
                    t.confirmed = true;
                    Ok(BeliefEvent::Confirmed { id })
                } else {
                    Ok(BeliefEvent::Updated { id })
                }
            }
        }
    }

    /// Takes in an obstacle confirmed elsewhere (a planner's own confirmations,
    /// handed back after a restart) as a confirmed track: its mean, an isotropic
    /// covariance of its `var` (in 2D, `planar`, the z axis is left at the
    /// observations' 1e-9 m^2) and its hits, at least `confirm_hits` (it was
    /// confirmed). Later detections merge into it as into any track. Not taken
    /// (`None`) when it is not valid ([`ObstacleEstimate::is_valid`]). Tentative
    /// tracks within the gate are dropped (their returns are this obstacle's);
    /// confirmed ones are the caller's to weigh (two confirmed tracks of one
    /// planner may lie nearer than the gate: they started apart and moved).
    /// Returns the new track's id.
    pub fn adopt(&mut self, est: &ObstacleEstimate, planar: bool) -> Option<u64> {
        if !est.is_valid() {
            return None;
        }
        let mut mean = est.mean;
        if planar {
            mean.z = 0.0;
        }
        let gate = self.gate_m;
        self.tracks
            .retain(|t| t.confirmed || (t.mean - mean).norm() > gate);
        let mut cov = Matrix3::identity() * est.var.max(1e-9);
        if planar {
            cov[(2, 2)] = 1e-9;
        }
        let id = self.next_id;
        self.next_id += 1;
        self.tracks.push(Track {
            id,
            mean,
            cov,
            hits: est.hits.max(self.confirm_hits),
            confirmed: true,
            last_seen: self.round,
        });
        Some(id)
    }

    /// Closes the current observation round (one sonar sweep) and drops every
    /// tentative track that has now gone `tentative_ttl` closed rounds in a row
    /// without a detection (a track seen in round `r` survives the closing of
    /// rounds `r .. r + ttl - 1` and is dropped when round `r + ttl` closes).
    /// Returns the ids of the dropped tracks.
    pub fn end_scan(&mut self) -> Vec<u64> {
        let closed = self.round;
        self.round += 1;
        let ttl = self.tentative_ttl;
        let mut dropped = Vec::new();
        self.tracks.retain(|t| {
            // Rounds closed since the last detection, the closed one included.
            let silent = closed.saturating_sub(t.last_seen);
            let keep = t.confirmed || silent < ttl;
            if !keep {
                dropped.push(t.id);
            }
            keep
        });
        dropped
    }

    /// Counts the current round as a sighting of every track `unseen` says the
    /// sensor could not have seen (out of its field of view or range): a track is
    /// dropped for going unobserved only over rounds that looked at it.
    pub fn excuse(&mut self, unseen: impl Fn(&Track) -> bool) {
        let round = self.round;
        for t in &mut self.tracks {
            if unseen(t) {
                t.last_seen = round;
            }
        }
    }

    /// The current observation round (number of `end_scan` calls so far).
    pub fn round(&self) -> u64 {
        self.round
    }

    /// The confirmed obstacles, in creation order.
    pub fn confirmed(&self) -> Vec<ObstacleEstimate> {
        self.tracks
            .iter()
            .filter(|t| t.confirmed)
            .map(Track::estimate)
            .collect()
    }

    /// Every track, tentative and confirmed, in creation order.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// A track by id.
    pub fn track(&self, id: u64) -> Option<&Track> {
        self.tracks.iter().find(|t| t.id == id)
    }

    /// Number of tracks, tentative and confirmed.
    pub fn len(&self) -> usize {
        self.tracks.len()
    }

    /// Whether there are no tracks.
    pub fn is_empty(&self) -> bool {
        self.tracks.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// These tests were written for a 1 m gate (noise up to 0.5 m per axis).
    fn gate_1m() -> HgqParams {
        HgqParams {
            merge_gate_m: 1.0,
            ..Default::default()
        }
    }
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn iso(s2: f64) -> Matrix3<f64> {
        Matrix3::from_diagonal(&nalgebra::Vector3::new(s2, s2, 0.0))
    }

    /// Approximately normal noise (sum of 12 uniforms) without rand_distr.
    fn gauss(rng: &mut ChaCha8Rng) -> f64 {
        (0..12).map(|_| rng.gen::<f64>()).sum::<f64>() - 6.0
    }

    fn noisy(rng: &mut ChaCha8Rng, truth: Point, sigma: f64) -> Point {
        Point::new(
            truth.x + sigma * gauss(rng),
            truth.y + sigma * gauss(rng),
            0.0,
        )
    }

    #[test]
    fn repeated_detections_converge_with_shrinking_var() {
        let p = gate_1m();
        let mut b = ObstacleBelief::new(&p);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let truth = Point::new(5.0, 7.0, 0.0);
        let sigma = 0.3;
        let mut vars = Vec::new();
        let mut errs = Vec::new();
        for _ in 0..50 {
            b.observe(noisy(&mut rng, truth, sigma), iso(sigma * sigma))
                .unwrap();
            b.end_scan();
            assert_eq!(b.len(), 1, "one obstacle, one track");
            let t = &b.tracks()[0];
            vars.push(t.var());
            errs.push((t.mean - truth).norm());
        }
        assert!(
            vars.windows(2).all(|w| w[1] < w[0]),
            "var shrinks every hit"
        );
        // 50 equal-covariance hits: P = R / 50.
        assert!(
            (vars[49] - sigma * sigma / 50.0).abs() < 1e-9,
            "{}",
            vars[49]
        );
        assert!(errs[49] < 0.15, "mean within 0.15 m of truth: {}", errs[49]);
        assert!(errs[49] < errs[0].max(0.05));
        let c = b.confirmed();
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].hits, 50);
        assert_eq!(c[0].mean.z, 0.0, "2D stays 2D");
    }

    #[test]
    fn information_weighting_prefers_the_sharper_detection() {
        let mut b = ObstacleBelief::new(&gate_1m());
        b.observe(Point::new(0.0, 0.0, 0.0), iso(1.0)).unwrap();
        b.observe(Point::new(0.9, 0.0, 0.0), iso(0.01)).unwrap();
        let t = &b.tracks()[0];
        // Weighted mean (0*1 + 0.9*100) / 101.
        assert!((t.mean.x - 0.9 * 100.0 / 101.0).abs() < 1e-9);
        assert!((t.var() - 1.0 / 101.0).abs() < 1e-9);
    }

    #[test]
    fn two_obstacles_three_metres_apart_stay_separate() {
        let mut b = ObstacleBelief::new(&gate_1m());
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let a = Point::new(4.0, 4.0, 0.0);
        let c = Point::new(7.0, 4.0, 0.0);
        for _ in 0..20 {
            b.observe(noisy(&mut rng, a, 0.2), iso(0.04)).unwrap();
            b.observe(noisy(&mut rng, c, 0.2), iso(0.04)).unwrap();
            b.end_scan();
        }
        let conf = b.confirmed();
        assert_eq!(conf.len(), 2);
        assert!((conf[0].mean - a).norm() < 0.2);
        assert!((conf[1].mean - c).norm() < 0.2);
        assert_eq!(conf[0].hits + conf[1].hits, 40);
    }

    #[test]
    fn single_false_positive_is_dropped_never_confirmed() {
        let mut b = ObstacleBelief::new(&gate_1m());
        let real = Point::new(2.0, 2.0, 0.0);
        let ghost = Point::new(10.0, 10.0, 0.0);
        let ev = b.observe(ghost, iso(0.04)).unwrap();
        assert_eq!(ev, BeliefEvent::New { id: 0 });
        let mut dropped = Vec::new();
        for _ in 0..10 {
            b.observe(real, iso(0.04)).unwrap();
            dropped.extend(b.end_scan());
            assert!(b.confirmed().iter().all(|o| (o.mean - ghost).norm() > 1.0));
        }
        assert_eq!(dropped, vec![0], "the ghost is dropped exactly once");
        assert_eq!(b.len(), 1);
        assert!(b.track(0).is_none());
        // Seen in round 0, then dropped when the ttl-th silent round closes.
        let mut b = ObstacleBelief::new(&gate_1m());
        b.observe(ghost, iso(0.04)).unwrap();
        for r in 0..=DEFAULT_TENTATIVE_TTL {
            let d = b.end_scan();
            assert_eq!(d.is_empty(), r < DEFAULT_TENTATIVE_TTL, "round {r}");
        }
        assert!(b.is_empty());
    }

    #[test]
    fn confirmed_is_reported_exactly_once() {
        let p = gate_1m();
        let mut b = ObstacleBelief::new(&p);
        let x = Point::new(3.0, 3.0, 0.0);
        let events: Vec<BeliefEvent> = (0..8).map(|_| b.observe(x, iso(0.1)).unwrap()).collect();
        let confirmations: Vec<usize> = events
            .iter()
            .enumerate()
            .filter(|(_, e)| matches!(e, BeliefEvent::Confirmed { .. }))
            .map(|(i, _)| i)
            .collect();
        assert_eq!(confirmations, vec![p.confirm_hits as usize - 1]);
        assert_eq!(events[0], BeliefEvent::New { id: 0 });
        assert!(events.iter().all(|e| e.id() == 0));
        // Confirmed tracks survive any number of silent rounds.
        for _ in 0..20 {
            assert!(b.end_scan().is_empty());
        }
        assert_eq!(b.confirmed().len(), 1);
        // confirm_hits == 1 confirms on the first detection.
        let mut b1 = ObstacleBelief::new(&HgqParams {
            confirm_hits: 1,
            ..p
        });
        assert_eq!(
            b1.observe(x, iso(0.1)).unwrap(),
            BeliefEvent::Confirmed { id: 0 }
        );
        assert_eq!(
            b1.observe(x, iso(0.1)).unwrap(),
            BeliefEvent::Updated { id: 0 }
        );
    }

    #[test]
    fn bad_observations_are_rejected_and_never_poison_a_track() {
        let mut b = ObstacleBelief::new(&gate_1m());
        let x = Point::new(3.0, 3.0, 0.0);
        b.observe(x, iso(0.1)).unwrap();
        let before = b.clone();
        assert!(matches!(
            b.observe(Point::new(f64::NAN, 3.0, 0.0), iso(0.1)),
            Err(BeliefError::NonFinitePosition(_))
        ));
        assert!(b
            .observe(Point::new(3.0, f64::INFINITY, 0.0), iso(0.1))
            .is_err());
        let mut c = iso(0.1);
        c[(0, 0)] = f64::NAN;
        assert_eq!(b.observe(x, c), Err(BeliefError::NonFiniteCovariance));
        assert!(matches!(
            b.observe(x, iso(-1.0)),
            Err(BeliefError::NotPsd(_))
        ));
        let mut asym = iso(0.1);
        asym[(0, 1)] = 0.05;
        assert_eq!(b.observe(x, asym), Err(BeliefError::Asymmetric));
        assert_eq!(b, before);
        assert!(b.tracks()[0].estimate().is_valid());
    }

    #[test]
    fn zero_covariance_and_3d_are_finite() {
        let mut b = ObstacleBelief::new(&gate_1m());
        let x = Point::new(1.0, 2.0, 3.0);
        b.observe(x, Matrix3::zeros()).unwrap();
        b.observe(x + Point::new(0.1, 0.0, 0.0), Matrix3::zeros())
            .unwrap();
        b.observe(x, Matrix3::identity() * 0.2).unwrap();
        assert!(b.tracks()[0].estimate().is_valid());
        assert_eq!(b.len(), 1);
    }

    #[test]
    fn deterministic() {
        let run = || {
            let mut b = ObstacleBelief::new(&gate_1m());
            let mut rng = ChaCha8Rng::seed_from_u64(11);
            let mut ev = Vec::new();
            for i in 0..30 {
                let truth = Point::new((i % 3) as f64 * 2.5, 1.0, 0.0);
                ev.push(b.observe(noisy(&mut rng, truth, 0.3), iso(0.09)));
                if i % 4 == 3 {
                    b.end_scan();
                }
            }
            (b, ev)
        };
        assert_eq!(run(), run());
    }
}
