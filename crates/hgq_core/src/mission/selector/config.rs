//! The lower level's settings that are not the method's parameters: the
//! follower, the current observer, station keeping, stall recovery, the safety
//! layer, tentative obstacles and the planner (HGQ or a peer).

use crate::drift::DriftParams;
use crate::guidance::GuidanceParams;
use crate::kalman::KalmanParams;
use crate::look::LookParams;
use crate::safety::SafetyParams;
use crate::tentative::TentativeParams;
use serde::{Deserialize, Serialize};

/// The path planner of the lower level. `Hgq` is the method; the others are the
/// peers it is compared with in the same missions (`hgq sim --planner`), with the
/// same vehicle, sonar, follower and safety layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PeerPlanner {
    /// HGQ: the block route, the path set, switching (steps 3-11).
    #[default]
    Hgq,
    /// A* from the vehicle to the goal on the whole known map, again on every
    /// change of the map (as Nav2's planner server replans on a costmap update).
    Astar,
    /// D* Lite: one search, repaired on every change of the map.
    DstarLite,
}

/// Settings of the lower level's node that are not the method's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SelectorConfig {
    pub kalman: KalmanParams,
    pub guidance: GuidanceParams,
    /// The vehicle's radius, m. Default 0.3 (hgq_sim's vehicle).
    pub vehicle_radius_m: f64,
    /// Extra clearance kept from known obstacles beyond the radius, m. Default 0.2,
    /// so the followed line keeps 0.5 m: what a cell-centre path along a wall of a
    /// 1 m grid has, so a shortcut never comes closer than the grid path itself.
    pub clearance_margin_m: f64,
    /// Follow the path string-pulled with that clearance (see
    /// [`crate::smoothing::string_pull`]) and keep the LOS aim point's chord clear
    /// of known obstacles. Default true; false follows the raw cell-centre samples
    /// with plain LOS (which cuts corners).
    pub smooth_path: bool,
    /// Extra clearance a shortcut of the string-pulling must keep beyond
    /// [`SelectorConfig::clearance_m`], m. Default 0.0.
    pub shortcut_margin_m: f64,
    /// Clearance the followed line is pushed out to where open water allows
    /// ([`crate::smoothing::keep_clear`], then
    /// [`crate::smoothing::string_pull_keeping`]), m. Default 1.0; 0, or anything
    /// up to `clearance_m`, turns it off.
    pub desired_clearance_m: f64,
    /// Farthest a path sample is pushed by `desired_clearance_m`, m. Default 0.5
    /// (half a 1 m cell: the pushed line stays in the path's cells or on their edges).
    pub max_push_m: f64,
    /// Farthest the followed line's end (the goal's cell centre) is moved the same
    /// way, away from known obstacles ([`crate::smoothing::clear_arrival`]), m.
    /// The vehicle arrives there and holds station there; the goal still counts as
    /// reached within `guidance.goal_tolerance_m` of the goal or of its cell
    /// centre. Default 0.3 (well inside the 0.5 m tolerance); 0 turns it off.
    pub arrival_push_m: f64,
    /// Plan on the chart with its one-cell passages closed
    /// ([`crate::smoothing::close_narrow_passages`]) when the goal stays reachable
    /// (a 0.6 m vehicle in a 1 m gap has 0.2 m a side). Default true.
    pub close_narrow_passages: bool,
    /// Proximity speed regulation (as Nav2's regulated pure pursuit does): the
    /// guidance's speed is scaled by `(c - vehicle_radius_m) / proximity_slowdown_m`
    /// (within [0.15, 1]), `c` the clearance of the vehicle and of its line of sight
    /// to the aim point from the known obstacles. Default 0.0 (off).
    pub proximity_slowdown_m: f64,
    /// Time constant of the water-current observer, s: the current is estimated as
    /// the low-passed difference between the Kalman filter's velocity over ground and
    /// the commanded velocity passed through the vehicle's lag
    /// (`guidance.vehicle_lag_s`), and fed forward (subtracted from the command),
    /// so LOS does not leave the `lookahead * current / speed` cross-track offset.
    /// Default 3.0 s; 0 disables the feed-forward.
    pub current_observer_s: f64,
    /// Largest current estimate fed forward, m/s. Default 0.5.
    pub max_current_mps: f64,
    /// Yaw rate per radian of heading error toward the velocity command, 1/s, so a
    /// forward-looking sonar looks where the vehicle goes. Default 1.5.
    pub heading_gain: f64,
    /// The bow turns toward the velocity over ground plus this speed towards the
    /// guidance's aim point (on the line, a lookahead ahead), m/s. At cruise the
    /// heading is the velocity's (a bow turned early on a turn drags the lagged
    /// velocity round with it); when the vehicle crawls, and the velocity gives no
    /// heading (under 5 cm/s), it is the aim point's, so the sonar looks along the
    /// path the vehicle is about to take: round the end of a new obstacle, say.
    /// Default 0.15; 0 = the velocity only.
    pub aim_heading_mps: f64,
    /// Largest commanded yaw rate, rad/s. Default 0.8.
    pub max_yaw_rate: f64,
    /// Largest vertical speed the vehicle can make, m/s (3D). A command that asks
    /// for more is scaled down as a whole, keeping its direction (the vehicle stays
    /// on the line). Default 0.5 (hgq_sim's `max_heave_speed`).
    pub max_vertical_speed: f64,
    /// Station keeping once the goal is reached (the vehicle would otherwise drift
    /// off with the current): gain of the pull toward the goal, 1/s. Default 0.5.
    pub station_gain: f64,
    /// Largest station-keeping speed (before the current feed-forward), m/s.
    /// Default 0.3.
    pub station_max_speed: f64,
    /// No pull within this distance of the goal, m. Default 0.1.
    pub station_deadband_m: f64,
    /// Odometry drift seen against the chart ([`crate::drift`]): odometry is
    /// corrected by it before the Kalman filter.
    pub drift: DriftParams,
    /// The upper level's confirmed obstacles are landmarks of the drift observer
    /// too, besides the chart's cells. Default true.
    pub confirmed_landmarks: bool,
    /// Recovery from a stall (as Nav2's recoveries): when the length left on the
    /// followed line has not shrunk by `stall_progress_m` for this long while
    /// following, s, the lower level replans on the route from where the vehicle
    /// is. Default 20.0; 0 = never.
    pub stall_timeout_s: f64,
    /// Progress along the line that counts as not stalled, m. Default 0.5.
    pub stall_progress_m: f64,
    /// The path planner: HGQ, or a peer for comparison. Default `hgq`.
    pub planner: PeerPlanner,
    /// The reactive safety layer ([`crate::safety`]): speed that stops short of
    /// what the vehicle sees.
    pub safety: SafetyParams,
    /// Tentative obstacles ([`crate::tentative`]): the reaction on first sight.
    pub tentative: TentativeParams,
    /// The landmark look ([`crate::look`]): the bow turns (within reach of the
    /// way ahead) towards charted cells when the drift observer has gone
    /// without a return of one.
    pub look: LookParams,
}

impl Default for SelectorConfig {
    fn default() -> Self {
        SelectorConfig {
            kalman: KalmanParams::default(),
            guidance: GuidanceParams::default(),
            vehicle_radius_m: 0.3,
            clearance_margin_m: 0.2,
            smooth_path: true,
            shortcut_margin_m: 0.0,
            desired_clearance_m: 1.0,
            max_push_m: 0.5,
            arrival_push_m: 0.3,
            proximity_slowdown_m: 0.0,
            close_narrow_passages: true,
            current_observer_s: 3.0,
            max_current_mps: 0.5,
            heading_gain: 1.5,
            aim_heading_mps: 0.15,
            max_yaw_rate: 0.8,
            max_vertical_speed: 0.5,
            station_gain: 0.5,
            station_max_speed: 0.3,
            station_deadband_m: 0.1,
            drift: DriftParams::default(),
            confirmed_landmarks: true,
            planner: PeerPlanner::Hgq,
            stall_timeout_s: 20.0,
            stall_progress_m: 0.5,
            safety: SafetyParams::default(),
            tentative: TentativeParams::default(),
            look: LookParams::default(),
        }
    }
}

impl SelectorConfig {
    /// The clearance the followed line keeps from known obstacles, m.
    pub fn clearance_m(&self) -> f64 {
        (self.vehicle_radius_m + self.clearance_margin_m).max(0.0)
    }

    /// The first setting out of range, by name.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("vehicle_radius_m", self.vehicle_radius_m),
            ("clearance_margin_m", self.clearance_margin_m),
            ("desired_clearance_m", self.desired_clearance_m),
            ("arrival_push_m", self.arrival_push_m),
            ("aim_heading_mps", self.aim_heading_mps),
            ("guidance.max_speed", self.guidance.max_speed),
            ("guidance.lookahead_m", self.guidance.lookahead_m),
            ("guidance.goal_tolerance_m", self.guidance.goal_tolerance_m),
            ("guidance.cross_track_gain", self.guidance.cross_track_gain),
            (
                "guidance.cross_track_damping",
                self.guidance.cross_track_damping,
            ),
            (
                "guidance.max_cross_track_speed",
                self.guidance.max_cross_track_speed,
            ),
            ("stall_timeout_s", self.stall_timeout_s),
            ("stall_progress_m", self.stall_progress_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a finite number >= 0, got {v}"));
            }
        }
        self.safety.validate()?;
        self.look.validate()?;
        self.tentative.validate()
    }
}
