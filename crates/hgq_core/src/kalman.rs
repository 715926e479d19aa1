//! Linear Kalman filter on `[position (3), velocity (3)]` that tracks the vehicle from
//! noisy odometry (paper section 3.2, step 12: "Kalman filter can be added to track the
//! path results from policy in noisy and uncertain observations"). Its estimate is what
//! `path_selector` publishes on `/hgq/estimate` and uses to decide where the vehicle is.
//!
//! Motion model, per axis, between measurements:
//!
//! - without a command, constant velocity: `p' = p + v dt`, `v' = v`;
//! - with a commanded velocity `u`, a first-order lag that pulls the velocity towards `u`
//!   with time constant `tau`: `dv/dt = (u - v) / tau`, discretised exactly
//!   (`a = exp(-dt/tau)`: `v' = a v + (1 - a) u`, `p' = p + tau (1 - a) v + (dt - tau (1 - a)) u`).
//!
//! Process noise is white acceleration of spectral density `accel_noise^2` (the standard
//! `q [dt^3/3, dt^2/2; dt^2/2, dt]` block per axis), which covers currents, thrust drift and
//! the lag model being only a model.
//!
//! In 2D (`dims == 2`) the z position and velocity are pinned to 0 with zero variance, and
//! the z entries of measurements and commands are ignored; the same code serves 2D and 3D.
//!
//! Every input is checked before anything is changed: a NaN, an infinity, a non-positive
//! `dt` or a covariance that is not symmetric positive semi-definite returns an error and
//! leaves the state and covariance exactly as they were.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use thiserror::Error;

use crate::world::Point;

/// Errors from the Kalman filter. The filter's state is unchanged whenever one is returned.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum KalmanError {
    #[error("dims must be 2 or 3, got {0}")]
    Dims(usize),
    #[error("{0} is not finite")]
    NonFinite(&'static str),
    #[error("{key} must be positive and finite, got {value}")]
    NotPositive { key: &'static str, value: f64 },
    #[error("{0} is not a symmetric positive semi-definite covariance")]
    BadCovariance(&'static str),
    #[error("the innovation covariance is singular")]
    Singular,
}

/// Tunables of [`KalmanFilter`]. The defaults suit the paper's setting (1 m cells, an AUV
/// at up to about 1 m/s, odometry updates at a few Hz).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KalmanParams {
    /// Standard deviation of the initial position, m. Default 1.0: one cell of the
    /// paper's 1 m grid, the uncertainty of "which cell am I in" at start.
    pub initial_position_std: f64,
    /// Standard deviation of the initial velocity, m/s. Default 1.0: the vehicle's top
    /// speed, i.e. nothing is known about the initial motion.
    pub initial_velocity_std: f64,
    /// Square root of the white-acceleration spectral density, m/s^2/sqrt(Hz). Default
    /// 0.2: an AUV at ~1 m/s changes velocity by a few tenths of a m/s per second under
    /// currents and thrust drift; larger values follow manoeuvres faster but smooth less.
    pub accel_noise: f64,
    /// Time constant `tau` in s with which a commanded velocity pulls the velocity state
    /// (first-order lag). Default 2.0: slower than a small AUV's real response (~1 s), so
    /// the filter trusts the command less than the measurements when a current or a thrust
    /// gain error makes the real velocity differ from the command.
    pub velocity_time_constant: f64,
}

impl Default for KalmanParams {
    fn default() -> Self {
        KalmanParams {
            initial_position_std: 1.0,
            initial_velocity_std: 1.0,
            accel_noise: 0.2,
            velocity_time_constant: 2.0,
        }
    }
}

impl KalmanParams {
    /// Checks that every field is positive and finite.
    pub fn validate(&self) -> Result<(), KalmanError> {
        for (key, value) in [
            ("initial_position_std", self.initial_position_std),
            ("initial_velocity_std", self.initial_velocity_std),
            ("accel_noise", self.accel_noise),
            ("velocity_time_constant", self.velocity_time_constant),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(KalmanError::NotPositive { key, value });
            }
        }
        Ok(())
    }
}

/// The filter (paper step 12). See the module documentation for the model.
#[derive(Debug, Clone, PartialEq)]
pub struct KalmanFilter {
    dims: usize,
    params: KalmanParams,
    x: Vector6<f64>,
    p: Matrix6<f64>,
}

impl KalmanFilter {
    /// A filter at `position` with zero velocity and the initial uncertainties of
    /// `params`; `dims` is 2 (z pinned to 0) or 3.
    pub fn new(dims: usize, position: Point, params: KalmanParams) -> Result<Self, KalmanError> {
        if dims != 2 && dims != 3 {
            return Err(KalmanError::Dims(dims));
        }
        params.validate()?;
        if !all_finite(position.iter()) {
            return Err(KalmanError::NonFinite("position"));
        }
        let mut x = Vector6::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&position);
        let mut p = Matrix6::zeros();
        for i in 0..3 {
            p[(i, i)] = params.initial_position_std.powi(2);
            p[(i + 3, i + 3)] = params.initial_velocity_std.powi(2);
        }
        let mut f = KalmanFilter { dims, params, x, p };
        f.pin();
        Ok(f)
    }

    /// 2 or 3.
    pub fn dims(&self) -> usize {
        self.dims
    }
    /// The parameters in use.
    pub fn params(&self) -> &KalmanParams {
        &self.params
    }
    /// The state `[x, y, z, vx, vy, vz]` (z entries 0 in 2D).
    pub fn state(&self) -> Vector6<f64> {
        self.x
    }
    /// Estimated position, m.
    pub fn position(&self) -> Point {
        self.x.fixed_rows::<3>(0).into_owned()
    }
    /// Estimated velocity, m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.x.fixed_rows::<3>(3).into_owned()
    }
    /// The 6 x 6 state covariance (rows/columns 2 and 5 are 0 in 2D).
    pub fn covariance(&self) -> &Matrix6<f64> {
        &self.p
    }
    /// The 3 x 3 position block of the covariance (for `nav_msgs/Odometry`).
    pub fn position_covariance(&self) -> Matrix3<f64> {
        self.p.fixed_view::<3, 3>(0, 0).into_owned()
    }
    /// The 3 x 3 velocity block of the covariance.
    pub fn velocity_covariance(&self) -> Matrix3<f64> {
        self.p.fixed_view::<3, 3>(3, 3).into_owned()
    }

    /// Time update over `dt` seconds (> 0). With `commanded_velocity`, the velocity state
    /// relaxes towards it with time constant `velocity_time_constant`; without, the
    /// velocity is held (constant-velocity model). Adds white-acceleration process noise.
    pub fn predict(
        &mut self,
        dt: f64,
        commanded_velocity: Option<Vector3<f64>>,
    ) -> Result<(), KalmanError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(KalmanError::NotPositive {
                key: "dt",
                value: dt,
            });
        }
        if let Some(u) = &commanded_velocity {
            if !all_finite(u.iter()) {
                return Err(KalmanError::NonFinite("commanded_velocity"));
            }
        }
        // Per-axis transition: [p; v]' = [1 fpv; 0 fvv] [p; v] + [bp; bv] u.
        let (fpv, fvv, bp, bv) = match commanded_velocity {
            None => (dt, 1.0, 0.0, 0.0),
            Some(_) => {
                let tau = self.params.velocity_time_constant;
                let a = (-dt / tau).exp();
                let d = tau * (1.0 - a);
                (d, a, dt - d, 1.0 - a)
            }
        };
        let u = commanded_velocity.unwrap_or_else(Vector3::zeros);
        let mut f = Matrix6::identity();
        let q = self.params.accel_noise.powi(2);
        let mut qm = Matrix6::zeros();
        for i in 0..3 {
            f[(i, i + 3)] = fpv;
            f[(i + 3, i + 3)] = fvv;
            qm[(i, i)] = q * dt.powi(3) / 3.0;
            qm[(i, i + 3)] = q * dt.powi(2) / 2.0;
            qm[(i + 3, i)] = q * dt.powi(2) / 2.0;
            qm[(i + 3, i + 3)] = q * dt;
        }
        let mut x = f * self.x;
        for i in 0..3 {
            x[i] += bp * u[i];
            x[i + 3] += bv * u[i];
        }
        let p = f * self.p * f.transpose() + qm;
        if !all_finite(x.iter()) || !all_finite(p.iter()) {
            return Err(KalmanError::NonFinite("predicted state"));
        }
        self.x = x;
        self.p = symmetrize(p);
        self.pin();
        Ok(())
    }

    /// Measurement update with a position `z` (m, `map` frame) of covariance `cov`
    /// (from `nav_msgs/Odometry.pose.covariance`). Returns the normalised innovation
    /// squared (NIS, chi-square with `dims` degrees of freedom when the filter is
    /// consistent), which a caller may use to gate outliers.
    pub fn update_position(&mut self, z: Point, cov: Matrix3<f64>) -> Result<f64, KalmanError> {
        self.update(0, z, cov, "position measurement", "position covariance")
    }

    /// Measurement update with a velocity `z` (m/s) of covariance `cov` (e.g. a DVL, or
    /// `nav_msgs/Odometry.twist`). Returns the NIS as [`update_position`](Self::update_position).
    pub fn update_velocity(
        &mut self,
        z: Vector3<f64>,
        cov: Matrix3<f64>,
    ) -> Result<f64, KalmanError> {
        self.update(3, z, cov, "velocity measurement", "velocity covariance")
    }

    fn update(
        &mut self,
        off: usize,
        z: Vector3<f64>,
        cov: Matrix3<f64>,
        zname: &'static str,
        cname: &'static str,
    ) -> Result<f64, KalmanError> {
        if !all_finite(z.iter()) {
            return Err(KalmanError::NonFinite(zname));
        }
        if !all_finite(cov.iter()) {
            return Err(KalmanError::NonFinite(cname));
        }
        let mut r = cov;
        if self.dims == 2 {
            for i in 0..3 {
                r[(2, i)] = 0.0;
                r[(i, 2)] = 0.0;
            }
        }
        let scale = r.abs().max().max(1e-300);
        if (r - r.transpose()).abs().max() > 1e-9 * scale {
            return Err(KalmanError::BadCovariance(cname));
        }
        let r = symmetrize3(r);
        if r.symmetric_eigenvalues().min() < -1e-9 * scale {
            return Err(KalmanError::BadCovariance(cname));
        }
        let mut y = z - self.x.fixed_rows::<3>(off);
        let mut s = self.p.fixed_view::<3, 3>(off, off).into_owned() + r;
        if self.dims == 2 {
            y[2] = 0.0;
            for i in 0..3 {
                s[(2, i)] = 0.0;
                s[(i, 2)] = 0.0;
            }
            s[(2, 2)] = 1.0; // decouples the pinned axis; its gain is 0
        }
        let chol = s.cholesky().ok_or(KalmanError::Singular)?;
        let s_inv = chol.inverse();
        // K = P H^T S^-1, H selects rows off..off+3.
        let pht = self.p.fixed_view::<6, 3>(0, off).into_owned();
        let k = pht * s_inv;
        let x = self.x + k * y;
        let mut h = nalgebra::Matrix3x6::zeros();
        for i in 0..3 {
            h[(i, off + i)] = 1.0;
        }
        // Joseph form: stays symmetric positive semi-definite under rounding.
        let ikh = Matrix6::identity() - k * h;
        let p = ikh * self.p * ikh.transpose() + k * r * k.transpose();
        let nis = (y.transpose() * s_inv * y)[(0, 0)];
        if !all_finite(x.iter()) || !all_finite(p.iter()) || !nis.is_finite() {
            return Err(KalmanError::Singular);
        }
        self.x = x;
        self.p = symmetrize(p);
        self.pin();
        Ok(nis)
    }

    /// In 2D, forces the z position/velocity and their covariance rows/columns to 0.
    /// Moves the position estimate by `delta` (velocity and covariance kept):
    /// the measurements it was built from were corrected by a drift estimate
    /// that was replaced, and the same measurements corrected anew lie `delta`
    /// away. Non-finite `delta` is ignored.
    pub fn shift(&mut self, delta: &Vector3<f64>) {
        if !all_finite(delta.iter()) {
            return;
        }
        let mut pos = self.x.fixed_rows_mut::<3>(0);
        pos += delta;
        self.pin();
    }

    fn pin(&mut self) {
        if self.dims == 2 {
            for i in [2usize, 5] {
                self.x[i] = 0.0;
                for j in 0..6 {
                    self.p[(i, j)] = 0.0;
                    self.p[(j, i)] = 0.0;
                }
            }
        }
    }
}

fn all_finite<'a>(mut it: impl Iterator<Item = &'a f64>) -> bool {
    it.all(|v| v.is_finite())
}

fn symmetrize(p: Matrix6<f64>) -> Matrix6<f64> {
    (p + p.transpose()) * 0.5
}

fn symmetrize3(p: Matrix3<f64>) -> Matrix3<f64> {
    (p + p.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn normal(rng: &mut ChaCha8Rng) -> f64 {
        // Box-Muller.
        let u1: f64 = rng.gen_range(f64::EPSILON..1.0);
        let u2: f64 = rng.gen();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// Tracks a constant-velocity truth from noisy positions; returns
    /// (rms position error, rms raw measurement error, rms velocity error) over the last 2/3.
    fn track(dims: usize, seed: u64) -> (f64, f64, f64, KalmanFilter) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let sigma = 0.5;
        let dt = 0.1;
        let v = if dims == 3 {
            Vector3::new(0.5, -0.3, 0.2)
        } else {
            Vector3::new(0.5, -0.3, 0.0)
        };
        let mut truth = Point::new(2.0, 8.0, if dims == 3 { 3.0 } else { 0.0 });
        let mut kf = KalmanFilter::new(dims, truth, KalmanParams::default()).unwrap();
        let cov = Matrix3::identity() * sigma * sigma;
        let (mut se, mut sr, mut sv, mut n) = (0.0, 0.0, 0.0, 0);
        let steps = 600;
        for k in 0..steps {
            truth += v * dt;
            kf.predict(dt, None).unwrap();
            let mut z = truth;
            for i in 0..dims {
                z[i] += sigma * normal(&mut rng);
            }
            kf.update_position(z, cov).unwrap();
            if k >= steps / 3 {
                se += (kf.position() - truth).norm_squared();
                sr += (z - truth).norm_squared();
                sv += (kf.velocity() - v).norm_squared();
                n += 1;
            }
        }
        let ve = (sv / n as f64).sqrt();
        ((se / n as f64).sqrt(), (sr / n as f64).sqrt(), ve, kf)
    }

    #[test]
    fn converges_on_a_noisy_constant_velocity_track_2d() {
        let (est, raw, ve, kf) = track(2, 7);
        // Raw noise is 0.5 m per axis: rms ~0.71 m in 2D.
        assert!((raw - 0.707).abs() < 0.05, "raw {raw}");
        assert!(est < 0.4 * raw, "estimate rms {est} vs raw {raw}");
        assert!(ve < 0.15 * 2f64.sqrt(), "velocity rms {ve}");
        assert_consistent(&kf, est, ve, 2);
        assert_eq!(kf.position().z, 0.0);
        assert_eq!(kf.covariance()[(2, 2)], 0.0);
    }

    #[test]
    fn converges_on_a_noisy_constant_velocity_track_3d() {
        let (est, raw, ve, kf) = track(3, 11);
        assert!((raw - 0.866).abs() < 0.05, "raw {raw}");
        assert!(est < 0.4 * raw, "estimate rms {est} vs raw {raw}");
        assert!(ve < 0.15 * 3f64.sqrt(), "velocity rms {ve}");
        assert_consistent(&kf, est, ve, 3);
    }

    /// The filter is not over-confident: its reported standard deviations cover the
    /// actual per-axis rms errors.
    fn assert_consistent(kf: &KalmanFilter, pos_rms: f64, vel_rms: f64, dims: usize) {
        let d = dims as f64;
        let sp = (kf.position_covariance().trace() / d).sqrt();
        let sv = (kf.velocity_covariance().trace() / d).sqrt();
        assert!(pos_rms / d.sqrt() < 1.2 * sp, "pos {pos_rms} vs sigma {sp}");
        assert!(vel_rms / d.sqrt() < 1.2 * sv, "vel {vel_rms} vs sigma {sv}");
    }

    #[test]
    fn covariance_shrinks_and_stays_positive() {
        let mut kf = KalmanFilter::new(3, Point::zeros(), KalmanParams::default()).unwrap();
        let p0 = kf.position_covariance().trace();
        let v0 = kf.velocity_covariance().trace();
        let r = Matrix3::identity() * 0.25;
        for _ in 0..50 {
            kf.predict(0.1, None).unwrap();
            kf.update_position(Point::zeros(), r).unwrap();
        }
        let p1 = kf.position_covariance().trace();
        let v1 = kf.velocity_covariance().trace();
        assert!(p1 < p0 / 10.0, "{p0} -> {p1}");
        assert!(v1 < v0 / 10.0, "{v0} -> {v1}");
        // Below the measurement variance, but not collapsed.
        assert!(p1 < 3.0 * 0.25 && p1 > 1e-3);
        assert!(kf.covariance().symmetric_eigenvalues().min() > 0.0);
        // Prediction alone grows it again.
        kf.predict(5.0, None).unwrap();
        assert!(kf.position_covariance().trace() > p1);
    }

    #[test]
    fn commanded_velocity_follows_the_exact_lag() {
        let params = KalmanParams::default();
        let tau = params.velocity_time_constant;
        let mut kf = KalmanFilter::new(2, Point::zeros(), params).unwrap();
        let u = Vector3::new(1.0, -0.5, 7.0); // z ignored in 2D
        let dt = 0.05;
        for _ in 0..200 {
            kf.predict(dt, Some(u)).unwrap();
        }
        let t = 200.0 * dt;
        let frac = 1.0 - (-t / tau).exp();
        assert!((kf.velocity().x - frac).abs() < 1e-9);
        assert!((kf.velocity().y + 0.5 * frac).abs() < 1e-9);
        assert_eq!(kf.velocity().z, 0.0);
        let px = t - tau * frac;
        assert!((kf.position().x - px).abs() < 1e-9, "{}", kf.position().x);
        // Without a command the velocity is held.
        let v = kf.velocity();
        kf.predict(1.0, None).unwrap();
        assert_eq!(kf.velocity(), v);
    }

    #[test]
    fn velocity_update_pulls_velocity() {
        let mut kf = KalmanFilter::new(3, Point::zeros(), KalmanParams::default()).unwrap();
        let v0 = kf.velocity_covariance().trace();
        let nis = kf
            .update_velocity(Vector3::new(1.0, 0.0, 0.0), Matrix3::identity() * 0.01)
            .unwrap();
        // Prior variance 1, measurement 0.01: gain 1/1.01, NIS = 1 / 1.01.
        assert!((kf.velocity().x - 1.0 / 1.01).abs() < 1e-12);
        assert!((nis - 1.0 / 1.01).abs() < 1e-12);
        assert!(kf.velocity_covariance().trace() < v0 / 50.0);
    }

    #[test]
    fn bad_inputs_are_rejected_and_leave_the_state_alone() {
        let mut kf =
            KalmanFilter::new(2, Point::new(1.0, 2.0, 0.0), KalmanParams::default()).unwrap();
        kf.predict(0.1, None).unwrap();
        kf.update_position(Point::new(1.1, 2.1, 0.0), Matrix3::identity() * 0.1)
            .unwrap();
        let before = kf.clone();
        let r = Matrix3::identity() * 0.1;
        let nan = f64::NAN;
        assert_eq!(
            kf.update_position(Point::new(nan, 2.0, 0.0), r),
            Err(KalmanError::NonFinite("position measurement"))
        );
        assert_eq!(
            kf.update_position(Point::new(1.0, f64::INFINITY, 0.0), r),
            Err(KalmanError::NonFinite("position measurement"))
        );
        let mut rn = r;
        rn[(0, 1)] = nan;
        assert_eq!(
            kf.update_position(Point::new(1.0, 2.0, 0.0), rn),
            Err(KalmanError::NonFinite("position covariance"))
        );
        let mut asym = r;
        asym[(0, 1)] = 0.05;
        assert!(matches!(
            kf.update_position(Point::new(1.0, 2.0, 0.0), asym),
            Err(KalmanError::BadCovariance(_))
        ));
        assert!(matches!(
            kf.update_position(Point::new(1.0, 2.0, 0.0), -r),
            Err(KalmanError::BadCovariance(_))
        ));
        assert!(kf.update_velocity(Vector3::new(nan, 0.0, 0.0), r).is_err());
        assert!(kf.predict(nan, None).is_err());
        assert!(kf.predict(0.0, None).is_err());
        assert!(kf.predict(-0.1, None).is_err());
        assert!(kf.predict(f64::INFINITY, None).is_err());
        assert!(kf.predict(0.1, Some(Vector3::new(0.0, nan, 0.0))).is_err());
        assert_eq!(kf, before, "state changed by a rejected input");
        // Still works afterwards.
        kf.predict(0.1, None).unwrap();
        assert!(all_finite(kf.state().iter()));
    }

    #[test]
    fn constructor_checks() {
        let p = KalmanParams::default();
        assert_eq!(
            KalmanFilter::new(4, Point::zeros(), p).unwrap_err(),
            KalmanError::Dims(4)
        );
        assert!(KalmanFilter::new(3, Point::new(f64::NAN, 0.0, 0.0), p).is_err());
        let bad = KalmanParams {
            velocity_time_constant: 0.0,
            ..p
        };
        assert!(matches!(
            KalmanFilter::new(3, Point::zeros(), bad),
            Err(KalmanError::NotPositive {
                key: "velocity_time_constant",
                ..
            })
        ));
        // 2D: the measurement's z is ignored and a zero z variance is fine.
        let mut kf = KalmanFilter::new(2, Point::zeros(), p).unwrap();
        let mut r = Matrix3::identity() * 0.1;
        r[(2, 2)] = 0.0;
        kf.update_position(Point::new(0.0, 0.0, 50.0), r).unwrap();
        assert_eq!(kf.position(), Point::zeros());
    }
}
