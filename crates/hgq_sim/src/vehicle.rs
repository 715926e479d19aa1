//! The simulated AUV (paper section 5: 4 degrees of freedom, surge, sway, heave and
//! yaw; section 2.3: water currents, thrusters that "don't always give accurate
//! actions", and an INS whose position drifts).
//!
//! Model, per [`Auv::step`] of `dt` seconds:
//!
//! 1. The command (body frame, like ROS `cmd_vel`: x forward, y left, z up,
//!    `angular_z` yaw rate, counter-clockwise positive) is clamped to
//!    [`VehicleParams::max_speed`] (horizontal), [`VehicleParams::max_heave_speed`]
//!    and [`VehicleParams::max_yaw_rate`].
//! 2. The thrusters realise it imperfectly: the horizontal command is rotated by a
//!    heading bias and every linear component is scaled by a thrust gain. Gain and
//!    bias follow slow, bounded random walks (wear, temperature, trim).
//! 3. The water-relative body velocity and the yaw rate follow the realised command
//!    with first-order lags ([`VehicleParams::time_constant_s`],
//!    [`VehicleParams::yaw_time_constant_s`]; exact discretisation).
//! 4. The water moves: a constant current plus first-order Gauss-Markov gusts per
//!    axis (world frame).
//! 5. The pose is integrated exactly for the (constant over the step) body velocity
//!    and yaw rate (an arc), plus the water's displacement.
//!
//! [`Auv::odometry`] reports what an INS would: the true pose plus a random-walk
//! position drift that grows with time and white noise, with the covariance of
//! exactly that noise. In 2D ([`Auv::with_dims`]) z, heave and z current are zero.

use crate::params::{Checker, SimParamError};
use hgq_core::Point;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A velocity command in the body frame `base_link`, as in ROS `geometry_msgs/Twist`
/// on `cmd_vel`: `linear` x forward, y left, z up (m/s); `angular_z` yaw rate (rad/s,
/// counter-clockwise seen from above).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3<f64>,
    pub angular_z: f64,
}

impl Twist {
    /// A twist from its four used components.
    pub fn new(surge: f64, sway: f64, heave: f64, yaw_rate: f64) -> Twist {
        Twist {
            linear: Vector3::new(surge, sway, heave),
            angular_z: yaw_rate,
        }
    }
}

/// The parameters of the simulated vehicle: the `vehicle:` section of a scenario.
/// Every field has the default documented on it; unknown keys are errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleParams {
    // ---- dynamics ----
    /// Largest horizontal (surge-sway) speed through the water, m/s. Default 1.0
    /// (a small survey AUV cruises at 1-2 m/s).
    pub max_speed: f64,
    /// Largest heave speed, m/s. Default 0.5.
    pub max_heave_speed: f64,
    /// Largest yaw rate, rad/s. Default 0.5 (about 29 deg/s).
    pub max_yaw_rate: f64,
    /// Time constant of the surge, sway and heave response, s; 0 makes it
    /// instantaneous. Default 1.0.
    pub time_constant_s: f64,
    /// Time constant of the yaw-rate response, s; 0 makes it instantaneous.
    /// Default 0.5.
    pub yaw_time_constant_s: f64,
    /// Radius of the vehicle for collision checks, m. Default 0.3.
    pub radius_m: f64,

    // ---- water ----
    /// Constant water current in the map frame (ENU), m/s; 2 or 3 entries (a
    /// missing z is 0; z is ignored in 2D). Default [0.1, 0.05, 0.0].
    pub current: Vec<f64>,
    /// Stationary standard deviation of the gusts on each horizontal axis, m/s.
    /// Default 0.05.
    pub gust_sigma: f64,
    /// Stationary standard deviation of the vertical gusts, m/s. Default 0.0.
    pub gust_sigma_z: f64,
    /// Correlation time of the gusts (first-order Gauss-Markov), s. Default 10.0.
    pub gust_tau_s: f64,

    // ---- thrust drift ----
    /// Random-walk intensity of the thrust gain (starts at 1), per sqrt(s).
    /// Default 0.005 (about 0.05 after 100 s).
    pub thrust_gain_walk_sigma: f64,
    /// The gain stays within 1 +- this bound (reflected). Default 0.2.
    pub thrust_gain_bound: f64,
    /// Random-walk intensity of the heading bias of the thrust (starts at 0),
    /// rad/sqrt(s). Default 0.002 (about 0.02 rad after 100 s).
    pub heading_bias_walk_sigma: f64,
    /// The heading bias stays within +- this bound, rad (reflected). Default 0.1.
    pub heading_bias_bound: f64,

    // ---- odometry (INS) noise ----
    /// Random-walk intensity of the odometry position drift per axis, m/sqrt(s):
    /// the drift's variance after t seconds is `odom_drift_sigma^2 * t`.
    /// Default 0.02 (0.2 m standard deviation after 100 s).
    pub odom_drift_sigma: f64,
    /// White position noise per axis, m. Default 0.05.
    pub odom_position_sigma: f64,
    /// White yaw noise, rad. Default 0.01.
    pub odom_yaw_sigma: f64,
    /// White noise of each linear velocity component, m/s. Default 0.02.
    pub odom_velocity_sigma: f64,
    /// White yaw-rate noise, rad/s. Default 0.005.
    pub odom_yaw_rate_sigma: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehicleParams {
            max_speed: 1.0,
            max_heave_speed: 0.5,
            max_yaw_rate: 0.5,
            time_constant_s: 1.0,
            yaw_time_constant_s: 0.5,
            radius_m: 0.3,
            current: vec![0.1, 0.05, 0.0],
            gust_sigma: 0.05,
            gust_sigma_z: 0.0,
            gust_tau_s: 10.0,
            thrust_gain_walk_sigma: 0.005,
            thrust_gain_bound: 0.2,
            heading_bias_walk_sigma: 0.002,
            heading_bias_bound: 0.1,
            odom_drift_sigma: 0.02,
            odom_position_sigma: 0.05,
            odom_yaw_sigma: 0.01,
            odom_velocity_sigma: 0.02,
            odom_yaw_rate_sigma: 0.005,
        }
    }
}

impl VehicleParams {
    /// The default dynamics with no current, no gusts, no thrust drift and no
    /// odometry noise: for tests.
    pub fn noise_free() -> Self {
        VehicleParams {
            current: vec![0.0, 0.0, 0.0],
            gust_sigma: 0.0,
            gust_sigma_z: 0.0,
            thrust_gain_walk_sigma: 0.0,
            heading_bias_walk_sigma: 0.0,
            odom_drift_sigma: 0.0,
            odom_position_sigma: 0.0,
            odom_yaw_sigma: 0.0,
            odom_velocity_sigma: 0.0,
            odom_yaw_rate_sigma: 0.0,
            ..Default::default()
        }
    }

    /// The current as a vector (a missing z is 0).
    pub fn current_vector(&self) -> Vector3<f64> {
        let g = |i: usize| self.current.get(i).copied().unwrap_or(0.0);
        Vector3::new(g(0), g(1), g(2))
    }

    /// Checks every range; the error names the key (`vehicle.<key>`).
    pub fn validate(&self) -> Result<(), SimParamError> {
        let c = Checker { section: "vehicle" };
        c.positive("max_speed", self.max_speed)?;
        c.positive("max_heave_speed", self.max_heave_speed)?;
        c.positive("max_yaw_rate", self.max_yaw_rate)?;
        c.non_negative("time_constant_s", self.time_constant_s)?;
        c.non_negative("yaw_time_constant_s", self.yaw_time_constant_s)?;
        c.positive("radius_m", self.radius_m)?;
        if !(2..=3).contains(&self.current.len()) {
            return Err(c.err(
                "current",
                format!("expected 2 or 3 entries, got {}", self.current.len()),
            ));
        }
        if self.current.iter().any(|v| !v.is_finite()) {
            return Err(c.err("current", "must be finite"));
        }
        c.non_negative("gust_sigma", self.gust_sigma)?;
        c.non_negative("gust_sigma_z", self.gust_sigma_z)?;
        c.positive("gust_tau_s", self.gust_tau_s)?;
        c.non_negative("thrust_gain_walk_sigma", self.thrust_gain_walk_sigma)?;
        c.within("thrust_gain_bound", self.thrust_gain_bound, 0.0, 0.9)?;
        c.non_negative("heading_bias_walk_sigma", self.heading_bias_walk_sigma)?;
        c.within("heading_bias_bound", self.heading_bias_bound, 0.0, PI / 2.0)?;
        c.non_negative("odom_drift_sigma", self.odom_drift_sigma)?;
        c.non_negative("odom_position_sigma", self.odom_position_sigma)?;
        c.non_negative("odom_yaw_sigma", self.odom_yaw_sigma)?;
        c.non_negative("odom_velocity_sigma", self.odom_velocity_sigma)?;
        c.non_negative("odom_yaw_rate_sigma", self.odom_yaw_rate_sigma)?;
        Ok(())
    }
}

/// The true state of the vehicle, map frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleState {
    /// Position, m (z = 0 in 2D).
    pub position: Point,
    /// Heading, rad in (-pi, pi]; 0 faces +x (east), counter-clockwise positive.
    pub yaw: f64,
    /// Velocity over ground in the map frame, m/s (water-relative motion plus current).
    pub velocity: Vector3<f64>,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

impl VehicleState {
    /// A state at rest.
    pub fn at(position: Point, yaw: f64) -> VehicleState {
        VehicleState {
            position,
            yaw,
            velocity: Vector3::zeros(),
            yaw_rate: 0.0,
        }
    }
}

/// Variance reported for quantities the model holds exactly (roll, pitch, and z in
/// 2D): small but positive, so a filter may invert the matrix.
pub const EXACT_VARIANCE: f64 = 1e-9;

/// What the vehicle's navigation reports (maps to `nav_msgs/Odometry`, frame `odom`
/// = `map` here, child frame `base_link`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Odometry {
    /// Time since the vehicle was created, s.
    pub time: f64,
    /// Noisy position, map frame, m.
    pub position: Point,
    /// Noisy yaw, rad in (-pi, pi].
    pub yaw: f64,
    /// Noisy velocity over ground in the BODY frame `base_link` (x forward, y left,
    /// z up), as `nav_msgs/Odometry.twist` is expressed in the child frame.
    pub velocity_body: Vector3<f64>,
    /// Noisy yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Pose covariance, 6 x 6 row-major in ROS order (x, y, z, roll, pitch, yaw).
    pub cov_pose: [f64; 36],
    /// Twist covariance, 6 x 6 row-major (vx, vy, vz, wx, wy, wz), body frame.
    pub cov_twist: [f64; 36],
}

impl Odometry {
    /// The reported velocity rotated into the map frame.
    pub fn velocity_map(&self) -> Vector3<f64> {
        rotate_z(&self.velocity_body, self.yaw)
    }
}

/// Rotates a vector about z by `yaw` (body -> map for a vehicle at heading `yaw`).
pub fn rotate_z(v: &Vector3<f64>, yaw: f64) -> Vector3<f64> {
    let (s, c) = yaw.sin_cos();
    Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

/// Wraps an angle into (-pi, pi] (the core's, so the simulator and the planners
/// agree on every angle).
pub use hgq_core::frames::wrap_angle;

fn diag6(d: [f64; 6]) -> [f64; 36] {
    let mut m = [0.0; 36];
    for (i, v) in d.iter().enumerate() {
        m[i * 6 + i] = *v;
    }
    m
}

/// Reflects `v` into `[lo, hi]`.
fn reflect(mut v: f64, lo: f64, hi: f64) -> f64 {
    if hi <= lo {
        return lo;
    }
    for _ in 0..8 {
        if v > hi {
            v = 2.0 * hi - v;
        } else if v < lo {
            v = 2.0 * lo - v;
        } else {
            return v;
        }
    }
    v.clamp(lo, hi)
}

/// `sin(x) / x`, stable near 0.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-6 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// The simulated AUV.
#[derive(Debug, Clone)]
pub struct Auv {
    params: VehicleParams,
    planar: bool,
    time: f64,
    position: Point,
    yaw: f64,
    /// Water-relative velocity in the body frame.
    v_body: Vector3<f64>,
    yaw_rate: f64,
    thrust_gain: f64,
    heading_bias: f64,
    gust: Vector3<f64>,
    drift: Vector3<f64>,
    /// Process noise (truth); independent of how often odometry is read.
    rng: ChaCha8Rng,
    /// Measurement noise (odometry drift and white noise).
    odom_rng: ChaCha8Rng,
}

impl Auv {
    /// A 3D vehicle at rest at `start`, facing +x, with every random draw from
    /// `seed`. Use [`Auv::with_dims`] for a 2D one. Parameters are used as given;
    /// call [`VehicleParams::validate`] first on user input.
    pub fn new(params: VehicleParams, start: Point, seed: u64) -> Auv {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(0);
        let mut odom_rng = ChaCha8Rng::seed_from_u64(seed);
        odom_rng.set_stream(1);
        let mut auv = Auv {
            params,
            planar: false,
            time: 0.0,
            position: start,
            yaw: 0.0,
            v_body: Vector3::zeros(),
            yaw_rate: 0.0,
            thrust_gain: 1.0,
            heading_bias: 0.0,
            gust: Vector3::zeros(),
            drift: Vector3::zeros(),
            rng,
            odom_rng,
        };
        // Gusts start from their stationary distribution.
        let (sh, sz) = (auv.params.gust_sigma, auv.params.gust_sigma_z);
        auv.gust = Vector3::new(sh * auv.normal(), sh * auv.normal(), sz * auv.normal());
        auv
    }

    /// Makes the vehicle planar when `dims == 2`: z, heave, vertical current and z
    /// noise are zero.
    pub fn with_dims(mut self, dims: usize) -> Auv {
        self.planar = dims == 2;
        if self.planar {
            self.position.z = 0.0;
            self.gust.z = 0.0;
        }
        self
    }

    /// Sets the initial heading, rad.
    pub fn with_yaw(mut self, yaw: f64) -> Auv {
        self.yaw = wrap_angle(yaw);
        self
    }

    /// The parameters.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// Whether the vehicle is 2D.
    pub fn is_planar(&self) -> bool {
        self.planar
    }

    /// Simulated time since creation, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Current thrust gain (1 = exact).
    pub fn thrust_gain(&self) -> f64 {
        self.thrust_gain
    }

    /// Current heading bias of the thrust, rad.
    pub fn heading_bias(&self) -> f64 {
        self.heading_bias
    }

    /// Current water velocity (constant current plus gust), map frame, m/s.
    pub fn water_velocity(&self) -> Vector3<f64> {
        let mut w = self.params.current_vector() + self.gust;
        if self.planar {
            w.z = 0.0;
        }
        w
    }

    /// Current odometry position drift (odometry error minus white noise), m.
    pub fn odometry_drift(&self) -> Vector3<f64> {
        self.drift
    }

    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    fn odom_normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.odom_rng)
    }

    /// Teleports the vehicle (tests, resets); velocities are kept.
    pub fn set_pose(&mut self, position: Point, yaw: f64) {
        self.position = position;
        if self.planar {
            self.position.z = 0.0;
        }
        self.yaw = wrap_angle(yaw);
    }

    /// The command as the vehicle can execute it: clamped to the speed and yaw-rate
    /// limits (no thrust errors).
    pub fn clamp_command(&self, cmd: &Twist) -> Twist {
        let p = &self.params;
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        let (mut vx, mut vy) = (finite(cmd.linear.x), finite(cmd.linear.y));
        let h = vx.hypot(vy);
        if h > p.max_speed {
            vx *= p.max_speed / h;
            vy *= p.max_speed / h;
        }
        let vz = if self.planar {
            0.0
        } else {
            finite(cmd.linear.z).clamp(-p.max_heave_speed, p.max_heave_speed)
        };
        let wz = finite(cmd.angular_z).clamp(-p.max_yaw_rate, p.max_yaw_rate);
        Twist::new(vx, vy, vz, wz)
    }

    /// Advances the simulation by `dt` seconds under the body-frame command `cmd`.
    /// A non-positive or non-finite `dt` does nothing.
    pub fn step(&mut self, cmd: &Twist, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let sq = dt.sqrt();
        // Thrust drift: bounded random walks.
        let gb = self.params.thrust_gain_bound;
        let gw = self.params.thrust_gain_walk_sigma * sq * self.normal();
        self.thrust_gain = reflect(self.thrust_gain + gw, 1.0 - gb, 1.0 + gb);
        let hb = self.params.heading_bias_bound;
        let hw = self.params.heading_bias_walk_sigma * sq * self.normal();
        self.heading_bias = reflect(self.heading_bias + hw, -hb, hb);

        // Gusts: first-order Gauss-Markov, exact discretisation.
        let phi = (-dt / self.params.gust_tau_s).exp();
        let q = (1.0 - phi * phi).max(0.0).sqrt();
        let (sh, sz) = (self.params.gust_sigma, self.params.gust_sigma_z);
        let n = [self.normal(), self.normal(), self.normal()];
        self.gust.x = phi * self.gust.x + sh * q * n[0];
        self.gust.y = phi * self.gust.y + sh * q * n[1];
        self.gust.z = if self.planar {
            0.0
        } else {
            phi * self.gust.z + sz * q * n[2]
        };

        // Realised command: clamp, thrust gain and heading bias, clamp again (the
        // thrusters cannot exceed the physical maximum either).
        let c = self.clamp_command(cmd);
        let horiz = rotate_z(
            &Vector3::new(c.linear.x, c.linear.y, 0.0),
            self.heading_bias,
        ) * self.thrust_gain;
        let realised = self.clamp_command(&Twist::new(
            horiz.x,
            horiz.y,
            c.linear.z * self.thrust_gain,
            c.angular_z,
        ));

        // First-order response.
        let lag = |tau: f64| {
            if tau <= 0.0 {
                1.0
            } else {
                1.0 - (-dt / tau).exp()
            }
        };
        let a = lag(self.params.time_constant_s);
        let ay = lag(self.params.yaw_time_constant_s);
        self.v_body += (realised.linear - self.v_body) * a;
        self.yaw_rate += (realised.angular_z - self.yaw_rate) * ay;
        self.yaw_rate = self
            .yaw_rate
            .clamp(-self.params.max_yaw_rate, self.params.max_yaw_rate);
        if self.planar {
            self.v_body.z = 0.0;
        }

        // Exact arc for constant body velocity and yaw rate over the step.
        let half = 0.5 * self.yaw_rate * dt;
        let k = dt * sinc(half);
        let (s, co) = (self.yaw + half).sin_cos();
        let (vx, vy) = (self.v_body.x, self.v_body.y);
        let disp = Vector3::new(
            k * (co * vx - s * vy),
            k * (s * vx + co * vy),
            dt * self.v_body.z,
        );
        self.position += disp + self.water_velocity() * dt;
        if self.planar {
            self.position.z = 0.0;
        }
        self.yaw = wrap_angle(self.yaw + self.yaw_rate * dt);

        // INS drift: random walk in the map frame.
        let sd = self.params.odom_drift_sigma * sq;
        let d = [self.odom_normal(), self.odom_normal(), self.odom_normal()];
        self.drift.x += sd * d[0];
        self.drift.y += sd * d[1];
        if !self.planar {
            self.drift.z += sd * d[2];
        }
        self.time += dt;
    }

    /// The true state.
    pub fn truth(&self) -> VehicleState {
        VehicleState {
            position: self.position,
            yaw: self.yaw,
            velocity: rotate_z(&self.v_body, self.yaw) + self.water_velocity(),
            yaw_rate: self.yaw_rate,
        }
    }

    /// The variance of the reported position on each horizontal axis now:
    /// `odom_drift_sigma^2 * time + odom_position_sigma^2`.
    pub fn position_variance(&self) -> f64 {
        let p = &self.params;
        p.odom_drift_sigma.powi(2) * self.time + p.odom_position_sigma.powi(2)
    }

    /// A noisy odometry reading: truth plus drift plus white noise, with the
    /// covariance of exactly that noise. Draws from the measurement stream only, so
    /// reading odometry never changes the truth.
    pub fn odometry(&mut self) -> Odometry {
        let truth = self.truth();
        let p = self.params.clone();
        let planar = self.planar;
        let mut white = Vector3::new(
            p.odom_position_sigma * self.odom_normal(),
            p.odom_position_sigma * self.odom_normal(),
            p.odom_position_sigma * self.odom_normal(),
        );
        if planar {
            white.z = 0.0;
        }
        let mut position = truth.position + self.drift + white;
        if planar {
            position.z = 0.0;
        }
        let yaw = wrap_angle(truth.yaw + p.odom_yaw_sigma * self.odom_normal());
        let mut v = rotate_z(&truth.velocity, -truth.yaw);
        v.x += p.odom_velocity_sigma * self.odom_normal();
        v.y += p.odom_velocity_sigma * self.odom_normal();
        let vz_noise = p.odom_velocity_sigma * self.odom_normal();
        if planar {
            v.z = 0.0;
        } else {
            v.z += vz_noise;
        }
        let yaw_rate = truth.yaw_rate + p.odom_yaw_rate_sigma * self.odom_normal();

        let var_xy = self.position_variance().max(EXACT_VARIANCE);
        let var_z = if planar { EXACT_VARIANCE } else { var_xy };
        let var_yaw = p.odom_yaw_sigma.powi(2).max(EXACT_VARIANCE);
        let var_v = p.odom_velocity_sigma.powi(2).max(EXACT_VARIANCE);
        let var_vz = if planar { EXACT_VARIANCE } else { var_v };
        let var_w = p.odom_yaw_rate_sigma.powi(2).max(EXACT_VARIANCE);
        Odometry {
            time: self.time,
            position,
            yaw,
            velocity_body: v,
            yaw_rate,
            cov_pose: diag6([
                var_xy,
                var_xy,
                var_z,
                EXACT_VARIANCE,
                EXACT_VARIANCE,
                var_yaw,
            ]),
            cov_twist: diag6([var_v, var_v, var_vz, EXACT_VARIANCE, EXACT_VARIANCE, var_w]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ideal() -> VehicleParams {
        VehicleParams {
            time_constant_s: 0.0,
            yaw_time_constant_s: 0.0,
            ..VehicleParams::noise_free()
        }
    }

    #[test]
    fn defaults_are_valid_and_documented_values() {
        let p = VehicleParams::default();
        assert_eq!(p.validate(), Ok(()));
        assert_eq!(p.max_speed, 1.0);
        assert_eq!(p.current, vec![0.1, 0.05, 0.0]);
        assert_eq!(p.gust_sigma, 0.05);
        assert_eq!(VehicleParams::noise_free().validate(), Ok(()));
    }

    #[test]
    fn validation_names_the_key() {
        let p = VehicleParams {
            max_speed: -1.0,
            ..Default::default()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(e.key, "max_speed");
        assert!(e.to_string().starts_with("vehicle.max_speed:"));
        let p = VehicleParams {
            current: vec![0.1],
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().key, "current");
        let p = VehicleParams {
            gust_tau_s: 0.0,
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().key, "gust_tau_s");
    }

    #[test]
    fn first_order_response_and_speed_limit() {
        let mut auv = Auv::new(VehicleParams::noise_free(), Point::zeros(), 1).with_dims(2);
        let cmd = Twist::new(5.0, 0.0, 0.0, 0.0); // above max_speed
        auv.step(&cmd, 1.0); // one time constant
        let v = auv.truth().velocity.x;
        assert!((v - (1.0 - (-1.0f64).exp())).abs() < 1e-12, "{v}");
        for _ in 0..200 {
            auv.step(&cmd, 0.1);
        }
        assert!((auv.truth().velocity.norm() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn yaw_rate_is_limited() {
        let mut auv = Auv::new(ideal(), Point::zeros(), 1).with_dims(2);
        auv.step(&Twist::new(0.0, 0.0, 0.0, 10.0), 1.0);
        assert!((auv.truth().yaw - 0.5).abs() < 1e-12);
        assert_eq!(auv.truth().yaw_rate, 0.5);
    }

    #[test]
    fn planar_vehicle_stays_at_z_zero() {
        let mut auv = Auv::new(VehicleParams::default(), Point::zeros(), 3).with_dims(2);
        for _ in 0..100 {
            auv.step(&Twist::new(1.0, 0.2, 1.0, 0.1), 0.1);
        }
        let t = auv.truth();
        assert_eq!(t.position.z, 0.0);
        assert_eq!(t.velocity.z, 0.0);
        assert_eq!(auv.odometry().position.z, 0.0);
    }

    #[test]
    fn heave_in_3d() {
        let mut auv = Auv::new(ideal(), Point::zeros(), 3);
        auv.step(&Twist::new(0.0, 0.0, 0.4, 0.0), 2.0);
        assert!((auv.truth().position.z - 0.8).abs() < 1e-12);
        auv.step(&Twist::new(0.0, 0.0, 9.0, 0.0), 1.0);
        assert!((auv.truth().position.z - 1.3).abs() < 1e-12); // max_heave_speed 0.5
    }

    #[test]
    fn current_moves_a_vehicle_at_rest() {
        let p = VehicleParams {
            current: vec![0.1, 0.05, 0.0],
            ..VehicleParams::noise_free()
        };
        let mut auv = Auv::new(p, Point::zeros(), 1).with_dims(2);
        for _ in 0..100 {
            auv.step(&Twist::default(), 0.1);
        }
        let pos = auv.truth().position;
        assert!((pos - Point::new(1.0, 0.5, 0.0)).norm() < 1e-9, "{pos}");
    }

    #[test]
    fn gusts_have_their_stationary_sigma() {
        let p = VehicleParams {
            current: vec![0.0, 0.0],
            gust_sigma: 0.05,
            gust_tau_s: 2.0,
            ..VehicleParams::noise_free()
        };
        let mut auv = Auv::new(p, Point::zeros(), 7).with_dims(2);
        let (mut s2, mut n) = (0.0, 0.0);
        for i in 0..40_000 {
            auv.step(&Twist::default(), 0.1);
            if i % 10 == 0 {
                s2 += auv.water_velocity().x.powi(2);
                n += 1.0;
            }
        }
        let sd = (s2 / n).sqrt();
        assert!((sd - 0.05).abs() < 0.01, "gust sd {sd}");
    }

    #[test]
    fn thrust_drift_is_bounded_and_moves() {
        let p = VehicleParams {
            thrust_gain_walk_sigma: 0.1,
            heading_bias_walk_sigma: 0.05,
            ..VehicleParams::default()
        };
        let mut auv = Auv::new(p, Point::zeros(), 5);
        let mut moved = false;
        for _ in 0..5000 {
            auv.step(&Twist::new(1.0, 0.0, 0.0, 0.0), 0.1);
            let (g, b) = (auv.thrust_gain(), auv.heading_bias());
            assert!((0.8..=1.2).contains(&g), "{g}");
            assert!((-0.1..=0.1).contains(&b), "{b}");
            moved |= (g - 1.0).abs() > 0.05;
        }
        assert!(moved);
    }

    #[test]
    fn heading_bias_deflects_the_track() {
        let p = VehicleParams {
            time_constant_s: 0.0,
            heading_bias_bound: 0.1,
            ..VehicleParams::noise_free()
        };
        let mut auv = Auv::new(p, Point::zeros(), 1).with_dims(2);
        auv.heading_bias = 0.1;
        auv.step(&Twist::new(1.0, 0.0, 0.0, 0.0), 1.0);
        let pos = auv.truth().position;
        assert!((pos.y - 0.1f64.sin()).abs() < 1e-12);
    }

    #[test]
    fn same_seed_same_run_and_odometry_does_not_disturb_truth() {
        let run = |read_odom: bool| {
            let mut auv =
                Auv::new(VehicleParams::default(), Point::new(1.0, 1.0, 0.0), 42).with_dims(2);
            for _ in 0..300 {
                auv.step(&Twist::new(0.8, 0.1, 0.0, 0.05), 0.1);
                if read_odom {
                    auv.odometry();
                }
            }
            auv.truth()
        };
        assert_eq!(run(false), run(true));
        let mut a = Auv::new(VehicleParams::default(), Point::zeros(), 9);
        let mut b = Auv::new(VehicleParams::default(), Point::zeros(), 9);
        for _ in 0..50 {
            a.step(&Twist::new(1.0, 0.0, 0.1, 0.1), 0.1);
            b.step(&Twist::new(1.0, 0.0, 0.1, 0.1), 0.1);
        }
        assert_eq!(a.odometry(), b.odometry());
    }

    #[test]
    fn odometry_error_matches_reported_covariance() {
        // Empirical variance of the odometry error over many seeds, at two times,
        // against the reported covariance: within a factor of 2.
        let p = VehicleParams::default();
        for (steps, dims) in [(50usize, 2usize), (1000, 2), (400, 3)] {
            let (mut ex, mut ey, mut ez, mut eyaw, mut evx, mut ewz) =
                (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
            let mut last = None;
            let n = 400;
            for seed in 0..n {
                let mut auv = Auv::new(p.clone(), Point::new(5.0, 5.0, 5.0), seed).with_dims(dims);
                for _ in 0..steps {
                    auv.step(&Twist::new(0.5, 0.0, 0.0, 0.02), 0.1);
                }
                let t = auv.truth();
                let o = auv.odometry();
                let e = o.position - t.position;
                ex += e.x * e.x;
                ey += e.y * e.y;
                ez += e.z * e.z;
                eyaw += wrap_angle(o.yaw - t.yaw).powi(2);
                let vb = rotate_z(&t.velocity, -t.yaw);
                evx += (o.velocity_body.x - vb.x).powi(2);
                ewz += (o.yaw_rate - t.yaw_rate).powi(2);
                last = Some(o);
            }
            let o = last.unwrap();
            let nf = n as f64;
            let within = |emp: f64, rep: f64, what: &str| {
                let r = emp / rep;
                assert!(
                    (0.5..=2.0).contains(&r),
                    "{what}: empirical {emp} reported {rep}"
                );
            };
            within(ex / nf, o.cov_pose[0], "x");
            within(ey / nf, o.cov_pose[7], "y");
            if dims == 3 {
                within(ez / nf, o.cov_pose[14], "z");
            } else {
                assert_eq!(ez, 0.0);
                assert_eq!(o.cov_pose[14], EXACT_VARIANCE);
            }
            within(eyaw / nf, o.cov_pose[35], "yaw");
            within(evx / nf, o.cov_twist[0], "vx");
            within(ewz / nf, o.cov_twist[35], "wz");
            // The drift grows: later readings report more variance.
            assert!(o.cov_pose[0] > p.odom_position_sigma.powi(2));
        }
    }

    #[test]
    fn covariance_is_symmetric_positive_diagonal() {
        let mut auv = Auv::new(VehicleParams::noise_free(), Point::zeros(), 1);
        let o = auv.odometry();
        for i in 0..6 {
            assert!(o.cov_pose[i * 7] > 0.0 && o.cov_twist[i * 7] > 0.0);
            for j in 0..6 {
                assert_eq!(o.cov_pose[i * 6 + j], o.cov_pose[j * 6 + i]);
            }
        }
    }

    #[test]
    fn bad_dt_and_nan_commands_are_ignored() {
        let mut auv = Auv::new(VehicleParams::noise_free(), Point::zeros(), 1);
        auv.step(&Twist::new(1.0, 0.0, 0.0, 0.0), f64::NAN);
        auv.step(&Twist::new(1.0, 0.0, 0.0, 0.0), -1.0);
        assert_eq!(auv.time(), 0.0);
        auv.step(&Twist::new(f64::NAN, f64::INFINITY, 0.0, f64::NAN), 0.1);
        assert!(auv.truth().position.iter().all(|v| v.is_finite()));
    }
}
