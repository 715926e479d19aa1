//! The simulated forward-looking sonar.
//!
//! A scan returns one [`Detection`] per obstacle cell that is
//! - within [`SonarParams::range_m`] of the vehicle,
//! - inside the horizontal field of view [`SonarParams::fov_deg`] centred on the
//!   heading (and, in 3D, the vertical field of view [`SonarParams::vfov_deg`]
//!   centred on the horizontal plane),
//! - in line of sight: the ray from the vehicle to the cell's return point crosses
//!   no other obstacle cell (exact voxel traversal through the grid),
//! - and not missed (probability [`SonarParams::miss_prob`]),
//!
//! with Gaussian position noise whose standard deviation grows with range
//! (`noise_m + noise_per_m * range`), plus a Poisson number of false positives
//! uniform in the field of view. Detections are in `base_link` (REP-103: x forward,
//! y left, z up), as a real sonar reports them; [`base_link_to_map`] and
//! [`map_to_base_link`] convert.

use crate::params::{Checker, SimParamError};
use crate::vehicle::{rotate_z, VehicleState};
use hgq_core::{Cell, Point, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Poisson, StandardNormal};
use serde::{Deserialize, Serialize};

/// Which point of an obstacle cell the sonar returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SonarReturn {
    /// The cell's centre. The default: the planners model obstacles by cell
    /// centres, so a surface return would bias every estimate by up to half a cell
    /// towards the vehicle.
    #[default]
    Centre,
    /// The point of the cell's box nearest the vehicle (what a real echo is).
    Surface,
}

/// The parameters of the simulated sonar: the `sonar:` section of a scenario.
/// Every field has the default documented on it; unknown keys are errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SonarParams {
    /// Maximum range, m. Default 8.0.
    pub range_m: f64,
    /// Horizontal field of view, degrees, centred on the heading. Default 120.
    pub fov_deg: f64,
    /// Vertical field of view in 3D, degrees, centred on the horizontal plane
    /// (ignored in 2D). Default 60.
    pub vfov_deg: f64,
    /// Position noise standard deviation at zero range, m (per axis). Default 0.1.
    pub noise_m: f64,
    /// Growth of the noise standard deviation with range, m per m. Default 0.02
    /// (2 %/m: 0.26 m at 8 m).
    pub noise_per_m: f64,
    /// Probability that a visible cell is not reported in a scan. Default 0.1.
    pub miss_prob: f64,
    /// Mean number of false positives per scan (Poisson), uniform in the field of
    /// view. Default 0.2.
    pub false_positive_rate: f64,
    /// Scans per second (used by the node that runs the sonar). Default 5.0.
    pub rate_hz: f64,
    /// Which point of a cell is returned. Default `centre` (see [`SonarReturn`]).
    pub return_point: SonarReturn,
}

impl Default for SonarParams {
    fn default() -> Self {
        SonarParams {
            range_m: 8.0,
            fov_deg: 120.0,
            vfov_deg: 60.0,
            noise_m: 0.1,
            noise_per_m: 0.02,
            miss_prob: 0.1,
            false_positive_rate: 0.2,
            rate_hz: 5.0,
            return_point: SonarReturn::Centre,
        }
    }
}

impl SonarParams {
    /// The default geometry with no noise, no misses and no false positives: for
    /// tests.
    pub fn noise_free() -> Self {
        SonarParams {
            noise_m: 0.0,
            noise_per_m: 0.0,
            miss_prob: 0.0,
            false_positive_rate: 0.0,
            ..Default::default()
        }
    }

    /// Standard deviation of a detection's position at `range` m.
    pub fn sigma_at(&self, range: f64) -> f64 {
        self.noise_m + self.noise_per_m * range
    }

    /// Checks every range; the error names the key (`sonar.<key>`).
    pub fn validate(&self) -> Result<(), SimParamError> {
        let c = Checker { section: "sonar" };
        c.positive("range_m", self.range_m)?;
        c.within("fov_deg", self.fov_deg, 1e-6, 360.0)?;
        c.within("vfov_deg", self.vfov_deg, 1e-6, 180.0)?;
        c.non_negative("noise_m", self.noise_m)?;
        c.non_negative("noise_per_m", self.noise_per_m)?;
        c.within("miss_prob", self.miss_prob, 0.0, 1.0)?;
        c.non_negative("false_positive_rate", self.false_positive_rate)?;
        if self.false_positive_rate > 1e3 {
            return Err(c.err("false_positive_rate", "must be at most 1000 per scan"));
        }
        c.positive("rate_hz", self.rate_hz)?;
        Ok(())
    }
}

/// One sonar return: the type the upper level consumes (`hgq_core::mission`),
/// so the simulated sonar and a real one feed the same call.
pub use hgq_core::mission::Detection;

/// A point in `base_link` of a vehicle at `position`, `yaw` to the map frame.
pub fn base_link_to_map(position: &Point, yaw: f64, p: &Point) -> Point {
    position + rotate_z(p, yaw)
}

/// A map-frame point to `base_link` of a vehicle at `position`, `yaw`.
pub fn map_to_base_link(position: &Point, yaw: f64, p: &Point) -> Point {
    rotate_z(&(p - position), -yaw)
}

impl VehicleState {
    /// [`base_link_to_map`] for this state.
    pub fn to_map(&self, p: &Point) -> Point {
        base_link_to_map(&self.position, self.yaw, p)
    }
    /// [`map_to_base_link`] for this state.
    pub fn to_base_link(&self, p: &Point) -> Point {
        map_to_base_link(&self.position, self.yaw, p)
    }
}

/// Whether the segment from `from` to the point `to` (which lies in cell `target`)
/// crosses an obstacle cell other than `target` (and other than the cell of
/// `from`). Exact grid traversal (Amanatides & Woo).
pub fn occluded(world: &World, from: &Point, to: &Point, target: Cell) -> bool {
    let g = &world.grid;
    let Some(start) = g.cell_of(from) else {
        return false;
    };
    let r = g.resolution;
    let d = to - from;
    let mut cell = [start.x, start.y, start.z];
    let tgt = [target.x, target.y, target.z];
    let mut step = [0i32; 3];
    let mut t_max = [f64::INFINITY; 3];
    let mut t_delta = [f64::INFINITY; 3];
    for i in 0..g.dims {
        if d[i] > 0.0 {
            step[i] = 1;
            t_max[i] = ((cell[i] + 1) as f64 * r - from[i]) / d[i];
            t_delta[i] = r / d[i];
        } else if d[i] < 0.0 {
            step[i] = -1;
            t_max[i] = (cell[i] as f64 * r - from[i]) / d[i];
            t_delta[i] = -r / d[i];
        }
    }
    // At most the Manhattan cell distance, plus slack for rounding.
    let budget = (0..3).map(|i| (tgt[i] - cell[i]).abs()).sum::<i32>() + 3;
    for _ in 0..budget {
        if cell == tgt {
            return false;
        }
        let i = (0..3)
            .min_by(|a, b| t_max[*a].total_cmp(&t_max[*b]))
            .unwrap_or(0);
        if t_max[i] > 1.0 + 1e-9 {
            // Reached `to` without entering the target cell (rounding at a face):
            // nothing in between blocked the ray.
            return false;
        }
        cell[i] += step[i];
        t_max[i] += t_delta[i];
        let c = Cell::new(cell[0], cell[1], cell[2]);
        if c != target && world.is_obstacle(c) {
            return true;
        }
    }
    false
}

/// The simulated sonar.
#[derive(Debug, Clone)]
pub struct Sonar {
    params: SonarParams,
    rng: ChaCha8Rng,
}

impl Sonar {
    /// A sonar whose every random draw comes from `seed`. Parameters are used as
    /// given; call [`SonarParams::validate`] first on user input.
    pub fn new(params: SonarParams, seed: u64) -> Sonar {
        Sonar {
            params,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &SonarParams {
        &self.params
    }

    /// Seconds between scans (`1 / rate_hz`).
    pub fn period_s(&self) -> f64 {
        1.0 / self.params.rate_hz
    }

    fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// Whether a base_link offset is inside range and field of view.
    pub fn in_view(&self, rel: &Point, dims: usize) -> bool {
        let p = &self.params;
        let range = if dims == 3 {
            rel.norm()
        } else {
            rel.xy().norm()
        };
        if range > p.range_m || range <= 1e-9 {
            return false;
        }
        let bearing = rel.y.atan2(rel.x);
        if bearing.abs() > 0.5 * p.fov_deg.to_radians() + 1e-12 {
            return false;
        }
        if dims == 3 {
            let elev = rel.z.atan2(rel.xy().norm());
            if elev.abs() > 0.5 * p.vfov_deg.to_radians() + 1e-12 {
                return false;
            }
        }
        true
    }

    /// The obstacle cells the sonar sees from `truth` (noise-free; no misses),
    /// with their return points in the map frame. Sorted by cell.
    pub fn visible_cells(&self, world: &World, truth: &VehicleState) -> Vec<(Cell, Point)> {
        let g = &world.grid;
        let dims = g.dims;
        let r = g.resolution;
        let reach = self.params.range_m + r;
        let mut lo = [0i64; 3];
        let mut hi = [0i64; 3];
        for i in 0..dims {
            lo[i] = (((truth.position[i] - reach) / r).floor() as i64).max(0);
            hi[i] = (((truth.position[i] + reach) / r).floor() as i64).min(g.shape[i] as i64 - 1);
            if hi[i] < lo[i] {
                return Vec::new();
            }
        }
        let own = g.cell_of(&truth.position);
        let mut out = Vec::new();
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let c = Cell::new(x as i32, y as i32, z as i32);
                    if Some(c) == own || !world.is_obstacle(c) {
                        continue;
                    }
                    let target = match self.params.return_point {
                        SonarReturn::Centre => g.center(c),
                        SonarReturn::Surface => nearest_in_cell(world, c, &truth.position),
                    };
                    let rel = map_to_base_link(&truth.position, truth.yaw, &target);
                    if !self.in_view(&rel, dims) {
                        continue;
                    }
                    if occluded(world, &truth.position, &target, c) {
                        continue;
                    }
                    out.push((c, target));
                }
            }
        }
        out
    }

    /// One scan of the true `world` from the true vehicle state: detections in
    /// `base_link`.
    pub fn scan(&mut self, world: &World, truth: &VehicleState) -> Vec<Detection> {
        let dims = world.grid.dims;
        let visible = self.visible_cells(world, truth);
        let mut out = Vec::with_capacity(visible.len() + 1);
        for (_, target) in visible {
            if self.params.miss_prob > 0.0 && self.rng.gen::<f64>() < self.params.miss_prob {
                continue;
            }
            let rel = map_to_base_link(&truth.position, truth.yaw, &target);
            let range = if dims == 3 {
                rel.norm()
            } else {
                rel.xy().norm()
            };
            let sigma = self.params.sigma_at(range);
            let mut noisy = rel;
            noisy.x += sigma * self.normal();
            noisy.y += sigma * self.normal();
            let nz = sigma * self.normal();
            if dims == 3 {
                noisy.z += nz;
            } else {
                noisy.z = 0.0;
            }
            out.push(Detection {
                point: noisy,
                sigma,
            });
        }
        if self.params.false_positive_rate > 0.0 {
            let n = Poisson::new(self.params.false_positive_rate)
                .map(|d| d.sample(&mut self.rng) as usize)
                .unwrap_or(0);
            for _ in 0..n {
                let point = self.random_in_view(dims);
                let range = if dims == 3 {
                    point.norm()
                } else {
                    point.xy().norm()
                };
                out.push(Detection {
                    point,
                    sigma: self.params.sigma_at(range),
                });
            }
        }
        out
    }

    /// A point uniform (by area in 2D, by volume in 3D) in the field of view, in
    /// base_link.
    fn random_in_view(&mut self, dims: usize) -> Point {
        let p = self.params.clone();
        let half = 0.5 * p.fov_deg.to_radians();
        let bearing = self.rng.gen_range(-half..=half);
        if dims == 3 {
            let r = p.range_m * self.rng.gen::<f64>().cbrt();
            let hv = 0.5 * p.vfov_deg.to_radians();
            // Uniform in solid angle: sin(elevation) uniform.
            let s = self.rng.gen_range(-hv.sin()..=hv.sin());
            let elev = s.asin();
            Point::new(
                r * elev.cos() * bearing.cos(),
                r * elev.cos() * bearing.sin(),
                r * s,
            )
        } else {
            let r = p.range_m * self.rng.gen::<f64>().sqrt();
            Point::new(r * bearing.cos(), r * bearing.sin(), 0.0)
        }
    }
}

/// The point of cell `c`'s box nearest `p` (z = 0 in 2D).
pub fn nearest_in_cell(world: &World, c: Cell, p: &Point) -> Point {
    let g = &world.grid;
    let r = g.resolution;
    let idx = [c.x, c.y, c.z];
    let mut q = Point::zeros();
    for i in 0..g.dims {
        let lo = idx[i] as f64 * r;
        q[i] = p[i].clamp(lo, lo + r);
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;
    use hgq_core::Grid;

    fn world2(cells: &[(i32, i32)]) -> World {
        let mut w = World::new(
            Grid::cells2(20, 20),
            Point::new(0.5, 0.5, 0.0),
            Point::new(19.5, 19.5, 0.0),
        );
        for (x, y) in cells {
            w.set_obstacle(Cell::new2(*x, *y), true);
        }
        w
    }

    #[test]
    fn defaults_and_validation() {
        let p = SonarParams::default();
        assert_eq!(p.validate(), Ok(()));
        assert_eq!((p.range_m, p.fov_deg, p.rate_hz), (8.0, 120.0, 5.0));
        let bad = SonarParams {
            miss_prob: 1.5,
            ..Default::default()
        };
        let e = bad.validate().unwrap_err();
        assert_eq!(e.key, "miss_prob");
        assert!(e.to_string().starts_with("sonar.miss_prob:"));
        let bad = SonarParams {
            range_m: 0.0,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().key, "range_m");
    }

    #[test]
    fn sees_cell_ahead_in_base_link() {
        let w = world2(&[(15, 10)]);
        let mut s = Sonar::new(SonarParams::noise_free(), 1);
        // Vehicle at (10.5, 10.5) facing +x: the cell centre (15.5, 10.5) is 5 m ahead.
        let st = VehicleState::at(Point::new(10.5, 10.5, 0.0), 0.0);
        let d = s.scan(&w, &st);
        assert_eq!(d.len(), 1);
        assert!((d[0].point - Point::new(5.0, 0.0, 0.0)).norm() < 1e-12);
        // Facing +y (yaw 90 deg): the same cell is 5 m to the right (y = -5)... but
        // outside a 120 deg field of view.
        let st = VehicleState::at(Point::new(10.5, 10.5, 0.0), std::f64::consts::FRAC_PI_2);
        assert!(s.scan(&w, &st).is_empty());
        // Facing +y from below the cell: it is ahead.
        let st = VehicleState::at(Point::new(15.5, 6.5, 0.0), std::f64::consts::FRAC_PI_2);
        let d = s.scan(&w, &st);
        assert_eq!(d.len(), 1);
        assert!((d[0].point - Point::new(4.0, 0.0, 0.0)).norm() < 1e-9);
        assert!((st.to_map(&d[0].point) - Point::new(15.5, 10.5, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn left_is_positive_y() {
        let w = world2(&[(12, 13)]);
        let s = Sonar::new(SonarParams::noise_free(), 1);
        // Facing +x at (8.5, 10.5): the cell (12.5, 13.5) is ahead-left.
        let st = VehicleState::at(Point::new(8.5, 10.5, 0.0), 0.0);
        let v = s.visible_cells(&w, &st);
        assert_eq!(v.len(), 1);
        let rel = st.to_base_link(&v[0].1);
        assert!(rel.x > 0.0 && rel.y > 0.0);
    }

    #[test]
    fn range_and_fov_limits() {
        let w = world2(&[(19, 10), (10, 18)]);
        let s = Sonar::new(SonarParams::noise_free(), 1);
        let st = VehicleState::at(Point::new(10.5, 10.5, 0.0), 0.0);
        // (19.5, 10.5) is 9 m away: out of range; (10.5, 18.5) is 90 deg left.
        assert!(s.visible_cells(&w, &st).is_empty());
        let wide = Sonar::new(
            SonarParams {
                fov_deg: 200.0,
                range_m: 9.5,
                ..SonarParams::noise_free()
            },
            1,
        );
        assert_eq!(wide.visible_cells(&w, &st).len(), 2);
    }

    #[test]
    fn occluded_cells_are_not_seen() {
        // A wall at x = 13 hides x = 15 behind it.
        let w = world2(&[(13, 9), (13, 10), (13, 11), (15, 10)]);
        let s = Sonar::new(SonarParams::noise_free(), 1);
        let st = VehicleState::at(Point::new(10.5, 10.5, 0.0), 0.0);
        let cells: Vec<Cell> = s.visible_cells(&w, &st).into_iter().map(|v| v.0).collect();
        assert!(cells.contains(&Cell::new2(13, 10)));
        assert!(!cells.contains(&Cell::new2(15, 10)));
        // An interior cell of a solid block is never seen.
        let mut block = vec![];
        for x in 13..16 {
            for y in 9..12 {
                block.push((x, y));
            }
        }
        let w = world2(&block);
        let cells: Vec<Cell> = s.visible_cells(&w, &st).into_iter().map(|v| v.0).collect();
        assert!(!cells.contains(&Cell::new2(14, 10)));
        assert!(cells.contains(&Cell::new2(13, 10)));
    }

    #[test]
    fn three_d_vertical_fov() {
        let mut w = World::new(
            Grid::cells3(10, 10, 10),
            Point::new(0.5, 0.5, 0.5),
            Point::new(9.5, 9.5, 9.5),
        );
        w.set_obstacle(Cell::new(5, 1, 1), true); // level ahead
        w.set_obstacle(Cell::new(2, 1, 8), true); // steeply above
        let mut s = Sonar::new(SonarParams::noise_free(), 1);
        let st = VehicleState::at(Point::new(1.5, 1.5, 1.5), 0.0);
        let d = s.scan(&w, &st);
        assert_eq!(d.len(), 1);
        assert!((d[0].point - Point::new(4.0, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn noise_grows_with_range_and_matches_sigma() {
        let w = world2(&[(17, 10)]);
        let p = SonarParams {
            miss_prob: 0.0,
            false_positive_rate: 0.0,
            ..Default::default()
        };
        let mut s = Sonar::new(p.clone(), 3);
        let st = VehicleState::at(Point::new(10.5, 10.5, 0.0), 0.0);
        let (mut s2, mut n) = (0.0, 0.0);
        for _ in 0..4000 {
            let d = s.scan(&w, &st);
            assert_eq!(d.len(), 1);
            assert!((d[0].sigma - (0.1 + 0.02 * 7.0)).abs() < 1e-12);
            s2 += (d[0].point.x - 7.0).powi(2);
            n += 1.0;
        }
        let sd = (s2 / n).sqrt();
        assert!((sd - 0.24).abs() < 0.02, "{sd}");
    }

    #[test]
    fn misses_and_false_positives_have_their_rates() {
        let w = world2(&[(14, 10)]);
        let p = SonarParams {
            miss_prob: 0.3,
            false_positive_rate: 0.5,
            noise_m: 0.0,
            noise_per_m: 0.0,
            ..Default::default()
        };
        let mut s = Sonar::new(p, 11);
        let st = VehicleState::at(Point::new(10.5, 10.5, 0.0), 0.0);
        let (mut hits, mut fps) = (0usize, 0usize);
        let scans = 4000;
        for _ in 0..scans {
            for d in s.scan(&w, &st) {
                if (d.point - Point::new(4.0, 0.0, 0.0)).norm() < 1e-9 {
                    hits += 1;
                } else {
                    fps += 1;
                    assert!(s.in_view(&d.point, 2), "{:?}", d.point);
                }
            }
        }
        let hit_rate = hits as f64 / scans as f64;
        let fp_rate = fps as f64 / scans as f64;
        assert!((hit_rate - 0.7).abs() < 0.03, "{hit_rate}");
        assert!((fp_rate - 0.5).abs() < 0.05, "{fp_rate}");
    }

    #[test]
    fn deterministic_under_seed() {
        let w = world2(&[(14, 10), (13, 12), (12, 8)]);
        let st = VehicleState::at(Point::new(10.5, 10.5, 0.0), 0.3);
        let mut a = Sonar::new(SonarParams::default(), 5);
        let mut b = Sonar::new(SonarParams::default(), 5);
        for _ in 0..20 {
            assert_eq!(a.scan(&w, &st), b.scan(&w, &st));
        }
    }

    #[test]
    fn surface_returns_are_nearer() {
        let w = world2(&[(15, 10)]);
        let s = Sonar::new(
            SonarParams {
                return_point: SonarReturn::Surface,
                ..SonarParams::noise_free()
            },
            1,
        );
        let st = VehicleState::at(Point::new(10.5, 10.5, 0.0), 0.0);
        let v = s.visible_cells(&w, &st);
        assert_eq!(v.len(), 1);
        assert!((v[0].1 - Point::new(15.0, 10.5, 0.0)).norm() < 1e-12);
    }
}
