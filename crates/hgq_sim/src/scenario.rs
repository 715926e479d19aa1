//! The scenario file (ARCHITECTURE "Files"): the site (the true world at t = 0,
//! blocks, start, goal, method parameters; read by [`hgq_site::Site`]) plus the
//! simulator's keys: the new obstacles that appear during the mission, and the
//! vehicle and sonar models.
//!
//! ```yaml
//! name: paper_2d
//! dims: 2                      # 2 or 3; every vector below has dims entries
//! size: [20.0, 20.0]           # m; the map is [0, size] on each axis
//! resolution: 1.0              # m per cell
//! blocks: [3, 3]               # upper-level blocks per axis (default 3 per axis,
//!                              # fewer where an axis has under 6 cells, more where
//!                              # a block would exceed 16 cells (2D) / 8 (3D) per axis)
//! start: [1.5, 1.5]            # m
//! goal: [15.5, 15.5]           # m
//! obstacles:                   # the true world at t = 0
//!   - cell: [7, 3]             # cell indices
//!   - circle: {center: [5.0, 5.0], radius: 1.0}   # a sphere when dims is 3
//!   - box: {min: [10.0, 2.0], max: [11.0, 8.0]}   # m
//! random_obstacles: {count: 0, seed: 1, draw: cells}  # random free cells (cells: distinct; positions: with repetition, as MATLAB randi), never on start or goal
//! dynamic_obstacles:           # "new obstacles": appear during the mission
//!   - {at_s: 30.0, circle: {center: [9.5, 9.5], radius: 0.8}}
//!   - {near_m: 3.0, cell: [12, 12]}               # appears when the vehicle comes this close
//! connectivity: four           # EXTENSION, optional: four | eight (2D), paper10 | six |
//!                              # twenty_six (3D); default four in 2D, paper10 in 3D
//! vehicle: {}                  # crate::vehicle::VehicleParams
//! sonar: {}                    # crate::sonar::SonarParams
//! hgq: {}                      # hgq_core::HgqParams
//! ```
//!
//! Required keys: `name`, `dims`, `size`, `resolution`, `start`, `goal`. Everything
//! else is optional. A cell is an obstacle when its centre lies inside a circle or
//! box. `near_m` is measured from the vehicle's position to the nearest of the
//! obstacle's cells (their boxes). Every error names the key (`start: expected 2
//! entries, got 3`, `obstacles[1].box: min must not exceed max on axis 0`,
//! `vehicle: unknown field ...`).

use crate::collision::distance_to_cell;
use crate::params::SimParamError;
use crate::sonar::SonarParams;
use crate::vehicle::{Auv, VehicleParams};
use hgq_core::{BlockGrid, Cell, Grid, Point, Shape, World};
use hgq_site::{shape, RawShape, Site, SiteFile};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub use hgq_site::{RandomObstacles, SiteError as ScenarioError};

impl From<SimParamError> for ScenarioError {
    fn from(e: SimParamError) -> Self {
        ScenarioError::invalid(format!("{}.{}", e.section, e.key), e.problem)
    }
}

/// The file as the simulator reads it: the site keys plus its own, typed.
type RawScenario = SiteFile<Vec<RawShape>, VehicleParams, SonarParams>;

/// When a new obstacle appears.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Trigger {
    /// At this mission time, s (`at_s`).
    AtTime(f64),
    /// When the vehicle comes within this distance of the obstacle's cells, m
    /// (`near_m`).
    Near(f64),
}

/// A new obstacle (`dynamic_obstacles` entry).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DynamicObstacle {
    pub trigger: Trigger,
    pub shape: Shape,
}

/// Releases the dynamic obstacles as the mission goes: each appears once.
#[derive(Debug, Clone)]
pub struct DynamicSchedule {
    world: World,
    entries: Vec<(DynamicObstacle, Vec<Cell>, bool)>,
}

impl DynamicSchedule {
    /// A schedule over `obstacles` on `grid`.
    pub fn new(grid: &Grid, obstacles: &[DynamicObstacle]) -> DynamicSchedule {
        let world = World::new(grid.clone(), Point::zeros(), Point::zeros());
        let entries = obstacles
            .iter()
            .map(|o| (o.clone(), o.shape.cells(grid), false))
            .collect();
        DynamicSchedule { world, entries }
    }

    /// The shapes that appear now: every not yet released obstacle whose time has
    /// come (`time >= at_s`) or that the vehicle at `position` is near enough to
    /// (distance to its nearest cell `<= near_m`). Each is returned once, in file
    /// order.
    pub fn poll(&mut self, time: f64, position: &Point) -> Vec<Shape> {
        let mut out = Vec::new();
        for (o, cells, fired) in &mut self.entries {
            if *fired {
                continue;
            }
            let due = match o.trigger {
                Trigger::AtTime(t) => time >= t,
                Trigger::Near(d) => cells
                    .iter()
                    .any(|c| distance_to_cell(&self.world, *c, position) <= d),
            };
            if due {
                *fired = true;
                out.push(o.shape.clone());
            }
        }
        out
    }

    /// Number of obstacles not yet released.
    pub fn pending(&self) -> usize {
        self.entries.iter().filter(|e| !e.2).count()
    }

    /// Number of obstacles already released.
    pub fn released(&self) -> usize {
        self.entries.len() - self.pending()
    }

    /// Number of obstacles in the schedule (the file's `dynamic_obstacles`).
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the schedule holds no obstacle.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The indices (file order) of the obstacles released so far.
    pub fn released_indices(&self) -> Vec<usize> {
        (0..self.entries.len())
            .filter(|&i| self.entries[i].2)
            .collect()
    }

    /// The cells of obstacle `index` (file order), if there is one.
    pub fn cells(&self, index: usize) -> Option<&[Cell]> {
        self.entries.get(index).map(|e| e.1.as_slice())
    }

    /// Marks obstacle `index` released without its trigger (another node of the
    /// same simulation released it already): its shape when it was pending,
    /// `None` when it was released already or there is no such obstacle.
    pub fn mark_released(&mut self, index: usize) -> Option<Shape> {
        let e = self.entries.get_mut(index)?;
        if e.2 {
            return None;
        }
        e.2 = true;
        Some(e.0.shape.clone())
    }
}

// ---------------------------------------------------------------- scenario

/// A parsed, validated scenario: the site and the simulator's parts.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The site keys: map, blocks, start, goal, chart, connectivity, `hgq`.
    pub site: Site,
    pub dynamic_obstacles: Vec<DynamicObstacle>,
    pub vehicle: VehicleParams,
    pub sonar: SonarParams,
}

impl Scenario {
    /// Parses and validates a scenario from YAML text.
    pub fn from_yaml_str(s: &str) -> Result<Scenario, ScenarioError> {
        Scenario::from_raw(RawScenario::from_yaml_str(s)?)
    }

    /// Reads and parses a scenario file (a regular file; see [`hgq_site::load_with`]).
    pub fn load(path: impl AsRef<Path>) -> Result<Scenario, ScenarioError> {
        hgq_site::load_with(path.as_ref(), Scenario::from_yaml_str)
    }

    fn from_raw(raw: RawScenario) -> Result<Scenario, ScenarioError> {
        let site = Site::from_file(&raw)?;
        let dims = site.dims();
        let dynamic_obstacles = dynamic(&site, &raw.dynamic_obstacles)?;
        let vehicle = raw.vehicle.unwrap_or_default();
        vehicle.validate()?;
        if vehicle.current.len() != dims && !(dims == 2 && vehicle.current.len() == 3) {
            return Err(ScenarioError::invalid(
                "vehicle.current",
                format!("expected {dims} entries, got {}", vehicle.current.len()),
            ));
        }
        let sonar = raw.sonar.unwrap_or_default();
        sonar.validate()?;
        Ok(Scenario {
            site,
            dynamic_obstacles,
            vehicle,
            sonar,
        })
    }

    /// 2 or 3.
    pub fn dims(&self) -> usize {
        self.site.dims()
    }

    /// The true world at t = 0 (the site's chart). Dynamic obstacles are not in
    /// it; see [`Scenario::schedule`].
    pub fn world(&self) -> World {
        self.site.world()
    }

    /// The world with every dynamic obstacle added (the end state of a mission
    /// that released them all).
    pub fn final_world(&self) -> World {
        let mut w = self.world();
        for d in &self.dynamic_obstacles {
            w.add_shape(&d.shape);
        }
        w
    }

    /// The upper level's blocks.
    pub fn block_grid(&self) -> BlockGrid {
        self.site.block_grid()
    }

    /// The same scenario with every new obstacle that appears when the vehicle
    /// comes near (`near_m`) appearing at `near_m` m instead (timed ones kept): the
    /// close-appearance variants. `None` when `near_m` is not a positive distance.
    pub fn with_near_m(&self, near_m: f64) -> Option<Scenario> {
        if !(near_m.is_finite() && near_m > 0.0) {
            return None;
        }
        let mut sc = self.clone();
        for o in &mut sc.dynamic_obstacles {
            if let Trigger::Near(d) = &mut o.trigger {
                *d = near_m;
            }
        }
        Some(sc)
    }

    /// A fresh schedule of the dynamic obstacles.
    pub fn schedule(&self) -> DynamicSchedule {
        DynamicSchedule::new(&self.site.grid, &self.dynamic_obstacles)
    }

    /// The simulated vehicle at the start, facing +x, planar in 2D.
    pub fn auv(&self, seed: u64) -> Auv {
        Auv::new(self.vehicle.clone(), self.site.start, seed).with_dims(self.dims())
    }
}

/// The `dynamic_obstacles` entries on the site's grid: each with exactly one
/// trigger, never covering the start or goal cell.
fn dynamic(site: &Site, raw: &[RawShape]) -> Result<Vec<DynamicObstacle>, ScenarioError> {
    let grid = &site.grid;
    let chart = site.world();
    let (start_cell, goal_cell) = (chart.start_cell(), chart.goal_cell());
    let mut out = Vec::new();
    for (i, o) in raw.iter().enumerate() {
        let key = format!("dynamic_obstacles[{i}]");
        let trigger = trigger(&key, o)?;
        let s = shape(&key, o, grid)?;
        let cells = s.cells(grid);
        for (what, c) in [("start", start_cell), ("goal", goal_cell)] {
            if cells.contains(&c) {
                return Err(ScenarioError::invalid(
                    key,
                    format!("covers the {what} cell {c:?}"),
                ));
            }
        }
        out.push(DynamicObstacle { trigger, shape: s });
    }
    Ok(out)
}

/// The entry's trigger: exactly one of `at_s` (finite, >= 0) and `near_m` (> 0).
fn trigger(key: &str, o: &RawShape) -> Result<Trigger, ScenarioError> {
    match (o.at_s, o.near_m) {
        (Some(t), None) if t.is_finite() && t >= 0.0 => Ok(Trigger::AtTime(t)),
        (Some(t), None) => Err(ScenarioError::invalid(
            format!("{key}.at_s"),
            format!("must be finite and not negative, got {t}"),
        )),
        (None, Some(d)) if d.is_finite() && d > 0.0 => Ok(Trigger::Near(d)),
        (None, Some(d)) => Err(ScenarioError::invalid(
            format!("{key}.near_m"),
            format!("must be positive and finite, got {d}"),
        )),
        _ => Err(ScenarioError::invalid(
            key,
            "expected exactly one of at_s, near_m",
        )),
    }
}
