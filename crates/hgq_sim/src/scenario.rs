//! The scenario file (ARCHITECTURE "Files"): the true world at t = 0, the new
//! obstacles that appear during the mission, and the vehicle, sonar and method
//! parameters.
//!
//! ```yaml
//! name: paper_2d
//! dims: 2                      # 2 or 3; every vector below has dims entries
//! size: [20.0, 20.0]           # m; the map is [0, size] on each axis
//! resolution: 1.0              # m per cell
//! blocks: [3, 3]               # upper-level blocks per axis (default 3 per axis,
//!                              # fewer where an axis has under 6 cells)
//! start: [1.5, 1.5]            # m
//! goal: [15.5, 15.5]           # m
//! obstacles:                   # the true world at t = 0
//!   - cell: [7, 3]             # cell indices
//!   - circle: {center: [5.0, 5.0], radius: 1.0}   # a sphere when dims is 3
//!   - box: {min: [10.0, 2.0], max: [11.0, 8.0]}   # m
//! random_obstacles: {count: 0, seed: 1}           # random free cells, never on start or goal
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
use hgq_core::{
    BlockError, BlockGrid, Cell, Connectivity, Grid, HgqParams, ParamError, Point, Shape, World,
    WorldError,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// A scenario that cannot be used; every variant names the key.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// Not YAML, an unknown key, a missing key or a value of the wrong type. The
    /// message is the parser's, which names the key path (`vehicle: unknown field
    /// `max_sped``, `missing field `dims``) and the line.
    #[error("{0}")]
    Parse(String),
    /// A value out of its range.
    #[error("{key}: {problem}")]
    Invalid { key: String, problem: String },
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

impl ScenarioError {
    /// The key at fault, for [`ScenarioError::Invalid`].
    pub fn key(&self) -> Option<&str> {
        match self {
            ScenarioError::Invalid { key, .. } => Some(key),
            _ => None,
        }
    }
}

fn invalid(key: impl Into<String>, problem: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        key: key.into(),
        problem: problem.into(),
    }
}

fn strip(key: &str, msg: String) -> String {
    msg.strip_prefix(&format!("{key}: "))
        .map(str::to_string)
        .unwrap_or(msg)
}

impl From<WorldError> for ScenarioError {
    fn from(e: WorldError) -> Self {
        let key = match &e {
            WorldError::Dims(_) => "dims",
            WorldError::Length { key, .. }
            | WorldError::NotPositive { key, .. }
            | WorldError::OutsideMap { key, .. }
            | WorldError::InsideObstacle { key, .. }
            | WorldError::TooLarge { key, .. } => key,
        };
        invalid(key, strip(key, e.to_string()))
    }
}

impl From<BlockError> for ScenarioError {
    fn from(e: BlockError) -> Self {
        invalid("blocks", strip("blocks", e.to_string()))
    }
}

impl From<ParamError> for ScenarioError {
    fn from(e: ParamError) -> Self {
        invalid(format!("hgq.{}", e.key), e.problem)
    }
}

impl From<SimParamError> for ScenarioError {
    fn from(e: SimParamError) -> Self {
        invalid(format!("{}.{}", e.section, e.key), e.problem)
    }
}

/// `random_obstacles: {count, seed}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomObstacles {
    /// Number of random free cells made obstacles (never the start or goal cell).
    #[serde(default)]
    pub count: usize,
    /// Seed of the draw. Default 1.
    #[serde(default = "one")]
    pub seed: u64,
}

fn one() -> u64 {
    1
}

impl Default for RandomObstacles {
    fn default() -> Self {
        RandomObstacles { count: 0, seed: 1 }
    }
}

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
}

// ---------------------------------------------------------------- raw file

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCircle {
    center: Vec<f64>,
    radius: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBox {
    min: Vec<f64>,
    max: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShape {
    cell: Option<Vec<i64>>,
    circle: Option<RawCircle>,
    #[serde(rename = "box")]
    box_: Option<RawBox>,
    at_s: Option<f64>,
    near_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    dims: usize,
    size: Vec<f64>,
    resolution: f64,
    blocks: Option<Vec<usize>>,
    start: Vec<f64>,
    goal: Vec<f64>,
    #[serde(default)]
    obstacles: Vec<RawShape>,
    random_obstacles: Option<RandomObstacles>,
    #[serde(default)]
    dynamic_obstacles: Vec<RawShape>,
    connectivity: Option<Connectivity>,
    vehicle: Option<VehicleParams>,
    sonar: Option<SonarParams>,
    hgq: Option<HgqParams>,
}

fn vector(key: &str, v: &[f64], dims: usize) -> Result<Point, ScenarioError> {
    if v.len() != dims {
        return Err(invalid(
            key,
            format!("expected {dims} entries, got {}", v.len()),
        ));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(invalid(key, format!("must be finite, got {x}")));
    }
    Ok(Point::new(v[0], v[1], if dims == 3 { v[2] } else { 0.0 }))
}

fn shape(key: &str, raw: &RawShape, grid: &Grid) -> Result<Shape, ScenarioError> {
    let dims = grid.dims;
    let n =
        raw.cell.is_some() as usize + raw.circle.is_some() as usize + raw.box_.is_some() as usize;
    if n != 1 {
        return Err(invalid(
            key,
            format!("expected exactly one of cell, circle, box; got {n}"),
        ));
    }
    let s = if let Some(c) = &raw.cell {
        let k = format!("{key}.cell");
        if c.len() != dims {
            return Err(invalid(
                k,
                format!("expected {dims} entries, got {}", c.len()),
            ));
        }
        let mut idx = [0i32; 3];
        for i in 0..dims {
            if c[i] < 0 || c[i] >= grid.shape[i] as i64 {
                return Err(invalid(
                    k,
                    format!(
                        "{c:?} is outside the grid of {:?} cells",
                        &grid.shape[..dims]
                    ),
                ));
            }
            idx[i] = c[i] as i32;
        }
        Shape::Cell(Cell::new(idx[0], idx[1], idx[2]))
    } else if let Some(c) = &raw.circle {
        let center = vector(&format!("{key}.circle.center"), &c.center, dims)?;
        if !(c.radius.is_finite() && c.radius > 0.0) {
            return Err(invalid(
                format!("{key}.circle.radius"),
                format!("must be positive and finite, got {}", c.radius),
            ));
        }
        Shape::Sphere {
            center,
            radius: c.radius,
        }
    } else if let Some(b) = &raw.box_ {
        let min = vector(&format!("{key}.box.min"), &b.min, dims)?;
        let max = vector(&format!("{key}.box.max"), &b.max, dims)?;
        if let Some(i) = (0..dims).find(|i| min[*i] > max[*i]) {
            return Err(invalid(
                format!("{key}.box"),
                format!("min must not exceed max on axis {i}"),
            ));
        }
        Shape::Box { min, max }
    } else {
        unreachable!("exactly one shape")
    };
    if s.cells(grid).is_empty() {
        return Err(invalid(
            key,
            "covers no cell centre of the map (a cell is an obstacle when its centre lies inside)",
        ));
    }
    Ok(s)
}

// ---------------------------------------------------------------- scenario

/// A parsed, validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: String,
    /// The grid (`dims`, `size`, `resolution`).
    pub grid: Grid,
    /// Upper-level blocks per axis (`dims` entries; default 3 per axis, fewer on an
    /// axis of under 6 cells so each block keeps at least 2 cells).
    pub blocks: Vec<usize>,
    /// The action set (top-level `connectivity`, an extension; default four in 2D,
    /// paper10 in 3D).
    pub connectivity: Connectivity,
    pub start: Point,
    pub goal: Point,
    /// The fixed obstacles of the file, as written.
    pub obstacles: Vec<Shape>,
    pub random_obstacles: RandomObstacles,
    /// The cells the random draw made obstacles, in draw order.
    pub random_cells: Vec<Cell>,
    pub dynamic_obstacles: Vec<DynamicObstacle>,
    pub vehicle: VehicleParams,
    pub sonar: SonarParams,
    pub hgq: HgqParams,
}

impl Scenario {
    /// Parses and validates a scenario from YAML text.
    pub fn from_yaml_str(s: &str) -> Result<Scenario, ScenarioError> {
        let raw: RawScenario =
            serde_yaml::from_str(s).map_err(|e| ScenarioError::Parse(e.to_string()))?;
        Scenario::from_raw(raw)
    }

    /// Reads and parses a scenario file.
    pub fn load(path: impl AsRef<Path>) -> Result<Scenario, ScenarioError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Scenario::from_yaml_str(&text).map_err(|e| match e {
            ScenarioError::Parse(m) => ScenarioError::Parse(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    fn from_raw(raw: RawScenario) -> Result<Scenario, ScenarioError> {
        let dims = raw.dims;
        if dims != 2 && dims != 3 {
            return Err(invalid("dims", format!("must be 2 or 3, got {dims}")));
        }
        if raw.name.trim().is_empty() {
            return Err(invalid("name", "must not be empty"));
        }
        if raw.size.len() != dims {
            return Err(invalid(
                "size",
                format!("expected {dims} entries, got {}", raw.size.len()),
            ));
        }
        let grid = Grid::new(dims, &raw.size, raw.resolution)?;
        // Default: 3 per axis (the paper's 3 x 3), fewer on axes too short for 3
        // blocks of at least 2 cells.
        let blocks = raw
            .blocks
            .unwrap_or_else(|| (0..dims).map(|i| (grid.shape[i] / 2).clamp(1, 3)).collect());
        BlockGrid::new(&grid, &blocks)?;
        let start = vector("start", &raw.start, dims)?;
        let goal = vector("goal", &raw.goal, dims)?;
        let connectivity = raw
            .connectivity
            .unwrap_or_else(|| Connectivity::default_for(dims));
        if !connectivity.fits(dims) {
            return Err(invalid(
                "connectivity",
                format!("{connectivity:?} does not fit dims {dims}"),
            ));
        }
        let obstacles = raw
            .obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let key = format!("obstacles[{i}]");
                if o.at_s.is_some() || o.near_m.is_some() {
                    return Err(invalid(
                        key,
                        "at_s and near_m belong to dynamic_obstacles entries",
                    ));
                }
                shape(&key, o, &grid)
            })
            .collect::<Result<Vec<_>, _>>()?;

        let mut world = World::new(grid.clone(), start, goal);
        world.connectivity = connectivity;
        for s in &obstacles {
            world.add_shape(s);
        }
        world.validate()?;

        let random_obstacles = raw.random_obstacles.unwrap_or_default();
        let random_cells = draw_random(&world, random_obstacles)?;

        let start_cell = world.start_cell();
        let goal_cell = world.goal_cell();
        let mut dynamic_obstacles = Vec::new();
        for (i, o) in raw.dynamic_obstacles.iter().enumerate() {
            let key = format!("dynamic_obstacles[{i}]");
            let trigger = match (o.at_s, o.near_m) {
                (Some(t), None) => {
                    if !(t.is_finite() && t >= 0.0) {
                        return Err(invalid(
                            format!("{key}.at_s"),
                            format!("must be finite and not negative, got {t}"),
                        ));
                    }
                    Trigger::AtTime(t)
                }
                (None, Some(d)) => {
                    if !(d.is_finite() && d > 0.0) {
                        return Err(invalid(
                            format!("{key}.near_m"),
                            format!("must be positive and finite, got {d}"),
                        ));
                    }
                    Trigger::Near(d)
                }
                _ => {
                    return Err(invalid(key, "expected exactly one of at_s, near_m"));
                }
            };
            let s = shape(&key, o, &grid)?;
            let cells = s.cells(&grid);
            for (what, c) in [("start", start_cell), ("goal", goal_cell)] {
                if cells.contains(&c) {
                    return Err(invalid(key, format!("covers the {what} cell {c:?}")));
                }
            }
            dynamic_obstacles.push(DynamicObstacle { trigger, shape: s });
        }

        let vehicle = raw.vehicle.unwrap_or_default();
        vehicle.validate()?;
        if vehicle.current.len() != dims && !(dims == 2 && vehicle.current.len() == 3) {
            return Err(invalid(
                "vehicle.current",
                format!("expected {dims} entries, got {}", vehicle.current.len()),
            ));
        }
        let sonar = raw.sonar.unwrap_or_default();
        sonar.validate()?;
        let hgq = raw.hgq.unwrap_or_default();
        hgq.validate()?;

        Ok(Scenario {
            name: raw.name,
            grid,
            blocks,
            connectivity,
            start,
            goal,
            obstacles,
            random_obstacles,
            random_cells,
            dynamic_obstacles,
            vehicle,
            sonar,
            hgq,
        })
    }

    /// 2 or 3.
    pub fn dims(&self) -> usize {
        self.grid.dims
    }

    /// The true world at t = 0 (fixed and random obstacles, the scenario's
    /// connectivity). Dynamic obstacles are not in it; see [`Scenario::schedule`].
    pub fn world(&self) -> World {
        let mut w = World::new(self.grid.clone(), self.start, self.goal);
        w.connectivity = self.connectivity;
        for s in &self.obstacles {
            w.add_shape(s);
        }
        for c in &self.random_cells {
            w.set_obstacle(*c, true);
        }
        w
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
        BlockGrid::new(&self.grid, &self.blocks).expect("validated when parsed")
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
        DynamicSchedule::new(&self.grid, &self.dynamic_obstacles)
    }

    /// The simulated vehicle at the start, facing +x, planar in 2D.
    pub fn auv(&self, seed: u64) -> Auv {
        Auv::new(self.vehicle.clone(), self.start, seed).with_dims(self.dims())
    }
}

fn draw_random(world: &World, spec: RandomObstacles) -> Result<Vec<Cell>, ScenarioError> {
    if spec.count == 0 {
        return Ok(Vec::new());
    }
    let (s, g) = (world.start_cell(), world.goal_cell());
    let mut free: Vec<Cell> = world
        .grid
        .cells()
        .filter(|c| world.is_free(*c) && *c != s && *c != g)
        .collect();
    if spec.count > free.len() {
        return Err(invalid(
            "random_obstacles.count",
            format!(
                "{} exceeds the {} free cells (start and goal excluded)",
                spec.count,
                free.len()
            ),
        ));
    }
    // Partial Fisher-Yates: the first `count` entries are a uniform sample.
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    for i in 0..spec.count {
        let j = rng.gen_range(i..free.len());
        free.swap(i, j);
    }
    free.truncate(spec.count);
    Ok(free)
}
