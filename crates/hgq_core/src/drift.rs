//! Odometry drift seen against the chart: sonar returns of charted obstacle cells
//! are landmarks, and where they land when placed with the odometry's pose tells
//! how far that pose has drifted.
//!
//! An INS position drifts as a random walk (hgq_sim: 0.02 m/sqrt(s) per axis),
//! which no filter on odometry alone can see: the Kalman filter of step 12 follows
//! the drift. The planners place sonar returns and follow paths in that drifted
//! frame, while the charted obstacles stay where the chart has them, so after a
//! minute the vehicle passes a charted wall 0.1-0.4 m closer than it thinks (most
//! of the contacts `hgq sim --json` lists on paper_2d). A return placed at
//! `z = (odometry - bias) + R(yaw) d` that falls within `gate_m` of a charted
//! cell's centre is taken as a return of that cell (the sonar returns cell
//! centres: hgq_sim's default `return_point: centre`), and the offset `z - centre`
//! moves the bias estimate by `gain` of it; odometry corrected by the bias is then
//! what both levels use. With a 1 m grid and a gate under half a cell, a return
//! can match at most one charted centre; returns of uncharted (new) obstacles and
//! false positives fall outside every gate unless they lie by a charted cell.
//!
//! Both planners run this observer on the same returns. A planner that starts
//! again (a restart mid-mission) starts from zero while the odometry has
//! drifted, and with a drift near a cell a return of one charted cell lands by
//! its neighbour: re-learning from zero can take minutes. So each planner
//! publishes its estimate (`hgq/odom_drift`) and a fresh one takes its peer's
//! ([`ChartDrift::take_peer`], the rule of when).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::detection::Detection;
use crate::frames::body_to_map;
use crate::world::{Cell, Point, World};

/// Settings of the [`ChartDrift`] observer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriftParams {
    /// Observe the drift at all. Default true.
    pub enabled: bool,
    /// Share of one matched return's offset taken into the bias. Default 0.02:
    /// with 5-15 matched returns per 5 Hz scan the bias follows the drift with a
    /// time constant of about 1-2 s and averages a return's 0.1-0.26 m noise down
    /// to a few centimetres.
    pub gain: f64,
    /// A return matches a charted cell when it lands this close to its centre,
    /// in cells. Default 0.4 (under half a cell, so at most one match).
    pub gate_cells: f64,
    /// Returns with a standard deviation above this are not used, m. Default 0.25.
    pub max_sigma_m: f64,
    /// The bias estimate is kept within this norm, m. Default 2.0.
    pub max_bias_m: f64,
}

impl Default for DriftParams {
    fn default() -> Self {
        DriftParams {
            enabled: true,
            gain: 0.02,
            gate_cells: 0.4,
            max_sigma_m: 0.25,
            max_bias_m: 2.0,
        }
    }
}

/// The odometry-drift observer (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct ChartDrift {
    params: DriftParams,
    bias: Vector3<f64>,
    matched: u64,
    /// Per-axis variance of the bias estimate, m^2 (see [`ChartDrift::variance`]).
    variance: f64,
    /// A peer's estimate was taken since the start: the stamp of the newest
    /// taken, and the own returns matched by the first.
    seeded: Option<Seed>,
}

/// When [`ChartDrift::take_peer`] first took a peer's estimate, and the last.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Seed {
    /// Own returns matched when the first peer estimate was taken.
    matched_at: u64,
    /// The stamp of the newest peer estimate taken, s.
    stamp: f64,
}

/// A peer planner's drift estimate, as `hgq/odom_drift` carries it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeerDrift {
    /// The peer's bias (odometry = truth + bias), m, chart axes.
    pub bias: Vector3<f64>,
    /// Its per-axis variance, m^2.
    pub variance: f64,
    /// The message's stamp, s on the node's clock.
    pub stamp: f64,
}

/// What [`ChartDrift::take_peer`] did with a well-formed peer estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeerUse {
    /// Taken: the own estimate is the peer's now (the first taken since the
    /// start: worth a log line).
    Taken,
    /// Taken again: a newer estimate of the peer followed while the own has
    /// matched too few returns since the first ([`ChartDrift::is_following`]).
    Followed,
    /// Not taken; the own estimate is kept (no news, nothing to log).
    Kept(KeptBecause),
}

/// Why a well-formed peer estimate was not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeptBecause {
    /// The drift observer is off.
    Disabled,
    /// Stamped after now: sent before the clock went back (a restarted
    /// simulator), on a timeline that no longer holds.
    FromTheFuture,
    /// Stamped before the last clock jump back: the drift of an odometry that
    /// has started again since.
    BeforeTimeJump,
    /// A peer's estimate was taken since the start (or the jump), and this node
    /// has matched enough returns of its own since ([`ChartDrift::is_following`]).
    Seeded,
    /// Following the peer, but the sample is not newer than the last taken.
    NotNewer,
    /// The own estimate has enough fixes of its own ([`ChartDrift::is_fresh`]).
    Settled,
    /// The peer's estimate is no more certain than the own (a peer that
    /// started again too, or one that seeded from this node).
    NotBetter,
}

/// Why a peer estimate was refused as malformed (logged once by the node).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PeerRefusal {
    /// A bias, variance or stamp that is not a finite number.
    #[error("drift estimate not finite: bias {bias:?}, variance {variance}, stamp {stamp}")]
    NotFinite {
        /// The bias given.
        bias: [f64; 3],
        /// The variance given.
        variance: f64,
        /// The stamp given, s.
        stamp: f64,
    },
    /// A negative variance.
    #[error("drift estimate with negative variance {0}")]
    NegativeVariance(f64),
    /// A bias beyond the bound this observer keeps its own within.
    #[error("drift estimate of {norm:.3} m beyond the bound of {max:.3} m")]
    TooLarge {
        /// The bias's norm, m.
        norm: f64,
        /// [`DriftParams::max_bias_m`].
        max: f64,
    },
}

/// A peer message stamped up to this far after now is taken as of now (the
/// clocks of two nodes read the same `/clock` a moment apart), s.
pub const FUTURE_TOLERANCE_S: f64 = 1.0;

/// A fresh estimate has fewer matched returns than this many over the gain:
/// with 3 / gain returns, the share `(1 - gain)^n` of the starting error left
/// is under 5 %.
const SETTLED_TIME_CONSTANTS: f64 = 3.0;

impl ChartDrift {
    /// An observer with zero bias.
    pub fn new(params: DriftParams) -> ChartDrift {
        ChartDrift {
            params,
            bias: Vector3::zeros(),
            matched: 0,
            variance: prior_variance(&params),
            seeded: None,
        }
    }

    /// Per-axis variance of the bias estimate, m^2: from the prior (the drift
    /// lies within `max_bias_m`, taken as two standard deviations), each matched
    /// return of standard deviation `sigma` moves it to
    /// `(1 - gain)^2 var + gain^2 sigma^2`, the variance of this running
    /// average for a constant drift. It does not grow with time (the drift's
    /// own walk is not modelled): it orders two estimates, it is no bound.
    pub fn variance(&self) -> f64 {
        self.variance
    }

    /// Whether the estimate is still fresh: fewer than 3 / gain returns matched
    /// since the start (or the last clock jump) and no peer's estimate taken.
    pub fn is_fresh(&self) -> bool {
        self.seeded.is_none() && (self.matched as f64) * self.params.gain < SETTLED_TIME_CONSTANTS
    }

    /// Whether a peer's estimate was taken and this observer still follows it:
    /// fewer than 3 / gain returns of its own matched since the first was taken.
    /// While the drift grows, one sample taken and then learnt from alone trails
    /// the peer by what the running average lags (0.16-0.20 m at 0.05 m/s of
    /// drift, issue 12's restart test); following the peer's newer samples
    /// until the own estimate has settled keeps the hand-over exact.
    pub fn is_following(&self) -> bool {
        self.seeded.is_some_and(|s| {
            (self.matched.saturating_sub(s.matched_at) as f64) * self.params.gain
                < SETTLED_TIME_CONSTANTS
        })
    }

    /// A peer planner's estimate (`hgq/odom_drift`) at time `now` on the
    /// node's clock; `jumped_at`: when the node last saw its clock go back, if
    /// it did. A fresh own estimate ([`ChartDrift::is_fresh`]) becomes the
    /// peer's when the peer's is more certain (`Taken`): a restarted planner
    /// starts from the other's drift instead of zero. Then each newer sample of
    /// the peer is taken too (`Followed`) until this observer has matched 3 / gain
    /// returns of its own ([`ChartDrift::is_following`]). Refused (`Err`, for one logged
    /// error) when malformed: not finite, a negative variance, a bias beyond
    /// `max_bias_m`. Ignored (`Ok(Kept)`) when stamped after now (sent before a
    /// clock jump back) or before the last jump, so a jump's reset to zero is not
    /// undone by a stale sample.
    pub fn take_peer(
        &mut self,
        peer: &PeerDrift,
        now: f64,
        jumped_at: Option<f64>,
    ) -> Result<PeerUse, PeerRefusal> {
        let b = peer.bias;
        if !(b.iter().all(|v| v.is_finite()) && peer.variance.is_finite() && peer.stamp.is_finite())
        {
            return Err(PeerRefusal::NotFinite {
                bias: [b.x, b.y, b.z],
                variance: peer.variance,
                stamp: peer.stamp,
            });
        }
        if peer.variance < 0.0 {
            return Err(PeerRefusal::NegativeVariance(peer.variance));
        }
        let max = self.params.max_bias_m;
        if b.norm() > max {
            return Err(PeerRefusal::TooLarge {
                norm: b.norm(),
                max,
            });
        }
        let kept = if !self.params.enabled {
            Some(KeptBecause::Disabled)
        } else if now.is_finite() && peer.stamp > now + FUTURE_TOLERANCE_S {
            Some(KeptBecause::FromTheFuture)
        } else if jumped_at.is_some_and(|t| peer.stamp < t) {
            Some(KeptBecause::BeforeTimeJump)
        } else if let Some(seed) = self.seeded {
            if !self.is_following() {
                Some(KeptBecause::Seeded)
            } else if peer.stamp <= seed.stamp {
                Some(KeptBecause::NotNewer)
            } else {
                None
            }
        } else if !self.is_fresh() {
            Some(KeptBecause::Settled)
        } else if peer.variance >= self.variance {
            Some(KeptBecause::NotBetter)
        } else {
            None
        };
        if let Some(k) = kept {
            return Ok(PeerUse::Kept(k));
        }
        self.bias = b;
        self.variance = peer.variance;
        Ok(match &mut self.seeded {
            Some(seed) => {
                seed.stamp = peer.stamp;
                PeerUse::Followed
            }
            None => {
                self.seeded = Some(Seed {
                    matched_at: self.matched,
                    stamp: peer.stamp,
                });
                PeerUse::Taken
            }
        })
    }

    /// The estimated drift of the odometry position (odometry = truth + bias), m.
    pub fn bias(&self) -> Vector3<f64> {
        self.bias
    }

    /// Returns matched to charted cells so far.
    pub fn matched(&self) -> u64 {
        self.matched
    }

    /// The odometry position corrected by the bias.
    pub fn correct(&self, odometry: &Point) -> Point {
        odometry - self.bias
    }

    /// One sonar scan taken at the odometry pose (`odometry`, `yaw`): matches each
    /// return to a charted cell of `chart` and moves the bias towards the offsets.
    /// Returns the number of returns matched. Non-finite input is skipped.
    pub fn observe(
        &mut self,
        chart: &World,
        odometry: &Point,
        yaw: f64,
        detections: &[Detection],
    ) -> usize {
        let p = self.params;
        let usable = p.enabled
            && p.gain > 0.0
            && p.gain <= 1.0
            && odometry.iter().all(|v| v.is_finite())
            && yaw.is_finite();
        if !usable {
            return 0;
        }
        let g = &chart.grid;
        let gate = p.gate_cells.clamp(0.0, 0.5) * g.resolution;
        let mut n = 0;
        for d in detections {
            if !(d.point.iter().all(|v| v.is_finite()) && d.sigma.is_finite())
                || d.sigma > p.max_sigma_m
            {
                continue;
            }
            let mut z = body_to_map(&self.correct(odometry), yaw, &d.point);
            if g.dims == 2 {
                z.z = 0.0;
            }
            let Some(c) = charted_cell(chart, &z) else {
                continue;
            };
            let e = z - g.center(c);
            if e.norm() > gate {
                continue;
            }
            self.bias += e * p.gain;
            self.variance = (1.0 - p.gain).powi(2) * self.variance + (p.gain * d.sigma).powi(2);
            n += 1;
        }
        let norm = self.bias.norm();
        if norm > p.max_bias_m {
            self.bias *= p.max_bias_m / norm;
        }
        self.matched += n as u64;
        n
    }
}

/// The variance of the drift before any return: `max_bias_m` taken as two
/// standard deviations.
fn prior_variance(p: &DriftParams) -> f64 {
    (0.5 * p.max_bias_m).powi(2)
}

/// The charted cell a map point falls in, if it is an obstacle of `chart`.
pub fn charted_cell(chart: &World, z: &Point) -> Option<Cell> {
    chart.grid.cell_of(z).filter(|c| chart.is_obstacle(*c))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::map_vector_to_body;
    use crate::world::Grid;
    use rand::{Rng, SeedableRng};

    fn map_to_body(position: &Point, yaw: f64, p: &Point) -> Point {
        map_vector_to_body(yaw, &(p - position))
    }

    /// A standard normal sample (Box-Muller).
    fn normal(rng: &mut impl Rng) -> f64 {
        let (u, v): (f64, f64) = (rng.gen::<f64>().max(1e-12), rng.gen());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    fn chart() -> World {
        let mut w = World::new(
            Grid::cells2(20, 20),
            Point::new(1.5, 1.5, 0.0),
            Point::new(18.5, 18.5, 0.0),
        );
        for c in [(5, 5), (6, 9), (9, 4), (12, 12), (14, 7)] {
            w.set_obstacle(Cell::new2(c.0, c.1), true);
        }
        w
    }

    /// Returns of every charted cell within 8 m, from the true pose, with noise.
    fn scan(w: &World, truth: &Point, yaw: f64, sigma: f64, rng: &mut impl Rng) -> Vec<Detection> {
        w.obstacle_cells()
            .into_iter()
            .filter(|c| (w.grid.center(*c) - truth).norm() < 8.0)
            .map(|c| {
                let mut b = map_to_body(truth, yaw, &w.grid.center(c));
                b.x += sigma * normal(rng);
                b.y += sigma * normal(rng);
                b.z = 0.0;
                Detection { point: b, sigma }
            })
            .collect()
    }

    #[test]
    fn the_bias_converges_to_the_odometry_drift() {
        let w = chart();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let drift = Vector3::new(0.3, -0.2, 0.0);
        let mut obs = ChartDrift::new(DriftParams::default());
        let truth = Point::new(9.0, 8.0, 0.0);
        for k in 0..100 {
            let yaw = 0.05 * k as f64;
            let dets = scan(&w, &truth, yaw, 0.15, &mut rng);
            obs.observe(&w, &(truth + drift), yaw, &dets);
        }
        assert!((obs.bias() - drift).norm() < 0.05, "{:?}", obs.bias());
        assert!(obs.matched() > 100);
        assert!((obs.correct(&(truth + drift)) - truth).norm() < 0.05);
    }

    #[test]
    fn returns_off_the_chart_and_noisy_ones_are_ignored() {
        let w = chart();
        let mut obs = ChartDrift::new(DriftParams::default());
        let at = Point::new(9.5, 8.5, 0.0);
        // A return of a free cell, one 0.45 m off a charted centre (outside the
        // 0.4 gate), one too noisy, one non-finite.
        let dets = [
            Detection {
                point: map_to_body(&at, 0.0, &Point::new(3.5, 3.5, 0.0)),
                sigma: 0.1,
            },
            Detection {
                point: map_to_body(&at, 0.0, &Point::new(5.95, 5.5, 0.0)),
                sigma: 0.1,
            },
            Detection {
                point: map_to_body(&at, 0.0, &Point::new(5.5, 5.5, 0.0)),
                sigma: 0.3,
            },
            Detection {
                point: Point::new(f64::NAN, 0.0, 0.0),
                sigma: 0.1,
            },
        ];
        assert_eq!(obs.observe(&w, &at, 0.0, &dets), 0);
        assert_eq!(obs.bias(), Vector3::zeros());
        // Disabled: nothing, even for a good return.
        let good = [Detection {
            point: map_to_body(&at, 0.0, &Point::new(5.7, 5.4, 0.0)),
            sigma: 0.1,
        }];
        let mut off = ChartDrift::new(DriftParams {
            enabled: false,
            ..Default::default()
        });
        assert_eq!(off.observe(&w, &at, 0.0, &good), 0);
        assert_eq!(obs.observe(&w, &at, 0.0, &good), 1);
        let b = obs.bias();
        assert!(
            (b - Vector3::new(0.2, -0.1, 0.0) * 0.02).norm() < 1e-9,
            "{b:?}"
        );
        assert_eq!(
            charted_cell(&w, &Point::new(5.7, 5.4, 0.0)),
            Some(Cell::new2(5, 5))
        );
        assert_eq!(charted_cell(&w, &Point::new(3.7, 5.4, 0.0)), None);
    }

    #[test]
    fn the_bias_is_bounded() {
        let w = chart();
        let mut obs = ChartDrift::new(DriftParams {
            gain: 1.0,
            max_bias_m: 0.1,
            ..Default::default()
        });
        let at = Point::new(9.5, 8.5, 0.0);
        let d = [Detection {
            point: map_to_body(&at, 0.0, &Point::new(5.75, 5.75, 0.0)),
            sigma: 0.1,
        }];
        assert_eq!(obs.observe(&w, &at, 0.0, &d), 1);
        assert!((obs.bias().norm() - 0.1).abs() < 1e-12);
    }

    fn peer(bias: [f64; 3], variance: f64, stamp: f64) -> PeerDrift {
        PeerDrift {
            bias: Vector3::new(bias[0], bias[1], bias[2]),
            variance,
            stamp,
        }
    }

    /// An observer that has matched `n` returns of 0.15 m at the true pose.
    fn observed(n: usize) -> ChartDrift {
        let w = chart();
        let mut obs = ChartDrift::new(DriftParams::default());
        let at = Point::new(9.5, 8.5, 0.0);
        let d = Detection {
            point: map_to_body(&at, 0.0, &Point::new(5.5, 5.5, 0.0)),
            sigma: 0.15,
        };
        for _ in 0..n {
            assert_eq!(obs.observe(&w, &at, 0.0, &[d]), 1);
        }
        obs
    }

    #[test]
    fn a_fresh_observer_takes_a_settled_peers_estimate_and_follows_it_until_settled() {
        let settled = observed(400);
        assert!(!settled.is_fresh());
        assert!(settled.variance() < 1e-3, "{}", settled.variance());
        let mut fresh = ChartDrift::new(DriftParams::default());
        assert!(fresh.is_fresh());
        assert!(!fresh.is_following());
        assert_eq!(fresh.variance(), 1.0, "max_bias_m 2 as two sigma");
        let p = peer([0.8, -0.6, 0.0], settled.variance(), 100.0);
        assert_eq!(fresh.take_peer(&p, 100.2, None), Ok(PeerUse::Taken));
        assert_eq!(fresh.bias(), Vector3::new(0.8, -0.6, 0.0));
        assert_eq!(fresh.variance(), settled.variance());
        assert!(!fresh.is_fresh());
        assert!(fresh.is_following());
        // A newer sample of the drift growing is followed, even if no more
        // certain; an older or repeated one is not.
        let newer = peer([0.85, -0.6, 0.0], settled.variance(), 100.4);
        assert_eq!(fresh.take_peer(&newer, 100.5, None), Ok(PeerUse::Followed));
        assert_eq!(fresh.bias(), Vector3::new(0.85, -0.6, 0.0));
        let stale = peer([0.8, -0.6, 0.0], settled.variance(), 100.3);
        assert_eq!(
            fresh.take_peer(&stale, 100.5, None),
            Ok(PeerUse::Kept(KeptBecause::NotNewer))
        );
        assert_eq!(fresh.bias(), Vector3::new(0.85, -0.6, 0.0));
        // 3 / gain = 150 returns of its own later it has settled and keeps its own.
        let w = chart();
        let at = Point::new(9.5, 8.5, 0.0);
        let d = Detection {
            point: map_to_body(&at, 0.0, &Point::new(5.5, 5.5, 0.0)),
            sigma: 0.1,
        };
        for k in 0..150 {
            assert!(fresh.is_following(), "after {k} own returns");
            assert_eq!(
                fresh.observe(&w, &(at + Vector3::new(0.85, -0.6, 0.0)), 0.0, &[d]),
                1
            );
        }
        assert!(!fresh.is_following());
        let own = fresh.bias();
        let later = peer([0.1, 0.1, 0.0], 0.0, 101.0);
        assert_eq!(
            fresh.take_peer(&later, 101.0, None),
            Ok(PeerUse::Kept(KeptBecause::Seeded))
        );
        assert_eq!(fresh.bias(), own);
        // A stamp a moment ahead of this node's clock is of now.
        let mut other = ChartDrift::new(DriftParams::default());
        let ahead = peer([0.3, 0.0, 0.0], 1e-4, 100.0 + 0.9 * FUTURE_TOLERANCE_S);
        assert_eq!(other.take_peer(&ahead, 100.0, None), Ok(PeerUse::Taken));
    }

    #[test]
    fn a_settled_or_more_certain_observer_keeps_its_own() {
        // With 3 / gain = 150 returns of its own an estimate is settled.
        let mut own = observed(149);
        assert!(own.is_fresh());
        let mut settled = observed(150);
        assert!(!settled.is_fresh());
        let p = peer([0.5, 0.0, 0.0], 1e-6, 10.0);
        assert_eq!(
            settled.take_peer(&p, 10.0, None),
            Ok(PeerUse::Kept(KeptBecause::Settled))
        );
        assert_eq!(settled.bias(), observed(150).bias());
        // A peer no more certain than this node (one that started again too).
        let unsure = peer([0.5, 0.0, 0.0], own.variance(), 10.0);
        assert_eq!(
            own.take_peer(&unsure, 10.0, None),
            Ok(PeerUse::Kept(KeptBecause::NotBetter))
        );
        let restarted = peer([0.0, 0.0, 0.0], 1.0, 10.0);
        let mut fresh = ChartDrift::new(DriftParams::default());
        assert_eq!(
            fresh.take_peer(&restarted, 10.0, None),
            Ok(PeerUse::Kept(KeptBecause::NotBetter))
        );
        // Off: nothing is taken.
        let mut off = ChartDrift::new(DriftParams {
            enabled: false,
            ..Default::default()
        });
        assert_eq!(
            off.take_peer(&p, 10.0, None),
            Ok(PeerUse::Kept(KeptBecause::Disabled))
        );
        assert_eq!(off.bias(), Vector3::zeros());
    }

    #[test]
    fn a_stale_estimate_does_not_undo_a_clock_jumps_reset() {
        let mut obs = ChartDrift::new(DriftParams::default());
        // The clock went back from 500 s to 0 at 0.0 (seen at 0.05): the peer's
        // latched sample of 499 s is of the old timeline.
        let old = peer([0.9, 0.0, 0.0], 1e-4, 499.0);
        assert_eq!(
            obs.take_peer(&old, 0.05, Some(0.0)),
            Ok(PeerUse::Kept(KeptBecause::FromTheFuture))
        );
        // The clock went back from 5 s to 0 s at 3.0 s: a sample of 2.5 s is
        // from before the jump, though not after now.
        let before = peer([0.9, 0.0, 0.0], 1e-4, 2.5);
        assert_eq!(
            obs.take_peer(&before, 3.5, Some(3.0)),
            Ok(PeerUse::Kept(KeptBecause::BeforeTimeJump))
        );
        assert_eq!(obs.bias(), Vector3::zeros());
        assert!(obs.is_fresh());
        // One sent after the jump is taken.
        let after = peer([0.2, 0.0, 0.0], 1e-4, 3.2);
        assert_eq!(obs.take_peer(&after, 3.5, Some(3.0)), Ok(PeerUse::Taken));
    }

    #[test]
    fn malformed_estimates_are_refused() {
        let mut obs = ChartDrift::new(DriftParams::default());
        for p in [
            peer([f64::NAN, 0.0, 0.0], 1e-4, 1.0),
            peer([0.0, f64::INFINITY, 0.0], 1e-4, 1.0),
            peer([0.1, 0.0, 0.0], f64::NAN, 1.0),
            peer([0.1, 0.0, 0.0], 1e-4, f64::NAN),
        ] {
            assert!(
                matches!(
                    obs.take_peer(&p, 1.0, None),
                    Err(PeerRefusal::NotFinite { .. })
                ),
                "{p:?}"
            );
        }
        assert_eq!(
            obs.take_peer(&peer([0.1, 0.0, 0.0], -1e-4, 1.0), 1.0, None),
            Err(PeerRefusal::NegativeVariance(-1e-4))
        );
        // Beyond max_bias_m (2 m): no odometry this observer believes drifts so far.
        assert!(matches!(
            obs.take_peer(&peer([1.5, 1.5, 0.0], 1e-4, 1.0), 1.0, None),
            Err(PeerRefusal::TooLarge { .. })
        ));
        assert_eq!(obs.bias(), Vector3::zeros());
        assert!(obs.is_fresh());
    }

    #[test]
    fn the_variance_follows_the_running_average() {
        let obs = observed(1);
        let g = 0.02;
        let want = (1.0 - g) * (1.0 - g) * 1.0 + (g * 0.15) * (g * 0.15);
        assert!((obs.variance() - want).abs() < 1e-12);
        // Many returns: near the steady state g sigma^2 / (2 - g).
        let obs = observed(2000);
        let steady = g * 0.15 * 0.15 / (2.0 - g);
        assert!((obs.variance() - steady).abs() < 1e-6, "{}", obs.variance());
    }
}
