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
}

impl ChartDrift {
    /// An observer with zero bias.
    pub fn new(params: DriftParams) -> ChartDrift {
        ChartDrift {
            params,
            bias: Vector3::zeros(),
            matched: 0,
        }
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
}
