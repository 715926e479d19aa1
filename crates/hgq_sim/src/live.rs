//! The pieces a running simulation (the `auv_sim` and `obstacle_sensor` nodes, and
//! the one-process [`crate::mission`]) needs besides the vehicle and sonar models,
//! kept here so they are tested without DDS:
//!
//! - [`TrueWorld`]: the scenario's true world as the mission goes: the world at t = 0
//!   plus every dynamic obstacle released so far plus obstacles spawned by users.
//!   Two nodes that poll it with the same sim times and positions hold the same
//!   world.
//! - [`spawn_cells`]: the cells an obstacle spawned at a point blocks.
//! - [`CollisionMonitor`]: counts collision events, tracks the minimum clearance and
//!   names the cell a contact touched.
//! - [`CommandHold`]: the last valid velocity command, zeroed after a timeout.
//! - [`Every`]: a periodic event in sim time (odometry, sonar, diagnostics rates).

use crate::collision::{clearance_within, collides, nearest_obstacle_within};
use crate::scenario::{DynamicSchedule, Scenario};
use crate::vehicle::Twist;
use crate::world_changes::{Taken, WorldChanges};
use hgq_core::{Cell, Grid, Point, Shape, World};
use std::collections::HashMap;

/// Why a spawn request was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpawnError {
    /// A coordinate is NaN or infinite.
    #[error("spawn point has a non-finite coordinate ({0:?})")]
    NotFinite([f64; 3]),
    /// The point lies outside the map `[0, size]`.
    #[error("spawn point ({0:?}) is outside the map [0, {1:?}]")]
    OutsideMap([f64; 3], Vec<f64>),
    /// The radius is NaN, infinite or negative.
    #[error("spawn radius {0} must be finite and >= 0")]
    BadRadius(f64),
    /// The request's frame is empty or not the map's.
    #[error("spawn frame {0:?} is not map (header.frame_id must say map, or odom, which is map in the simulation)")]
    Frame(String),
}

/// A spawn request must say its frame: `map`, or `odom` (auv_sim's odom frame is
/// map). An empty frame is refused: a zero-filled sample has one, and it would
/// spawn an obstacle at the origin.
pub fn spawn_frame(frame: &str) -> Result<(), SpawnError> {
    match frame.trim_start_matches('/') {
        "map" | "odom" => Ok(()),
        _ => Err(SpawnError::Frame(frame.to_string())),
    }
}

/// The cells an obstacle spawned at `point` with `radius` m blocks: every cell whose
/// centre lies within `radius` (a circle in 2D, a sphere in 3D), and always the cell
/// holding the point itself, so a small radius still blocks something. In 2D z is
/// ignored.
pub fn spawn_cells(grid: &Grid, point: &Point, radius: f64) -> Result<Vec<Cell>, SpawnError> {
    let arr = [point.x, point.y, point.z];
    let used = &arr[..grid.dims];
    if !used.iter().all(|v| v.is_finite()) {
        return Err(SpawnError::NotFinite(arr));
    }
    if !(radius.is_finite() && radius >= 0.0) {
        return Err(SpawnError::BadRadius(radius));
    }
    let mut p = *point;
    if grid.dims == 2 {
        p.z = 0.0;
    }
    let Some(own) = grid.cell_of(&p) else {
        return Err(SpawnError::OutsideMap(arr, grid.size[..grid.dims].to_vec()));
    };
    let mut cells = Shape::Sphere { center: p, radius }.cells(grid);
    if !cells.contains(&own) {
        cells.push(own);
    }
    Ok(cells)
}

/// The true world during a mission.
#[derive(Debug, Clone)]
pub struct TrueWorld {
    world: World,
    schedule: DynamicSchedule,
    version: u64,
    /// When each released dynamic obstacle's cells became obstacles (poll time).
    appeared: HashMap<Cell, f64>,
    /// The cells that became obstacles by a spawn, in order.
    spawned: Vec<Cell>,
}

impl TrueWorld {
    /// The scenario's world at t = 0 with its dynamic obstacles pending.
    pub fn new(scenario: &Scenario) -> TrueWorld {
        TrueWorld {
            world: scenario.world(),
            schedule: scenario.schedule(),
            version: 0,
            appeared: HashMap::new(),
            spawned: Vec::new(),
        }
    }

    /// The current true world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Incremented whenever a cell becomes an obstacle.
    pub fn version(&self) -> u64 {
        self.version
    }

    /// Dynamic obstacles not released yet.
    pub fn pending(&self) -> usize {
        self.schedule.pending()
    }

    /// Releases the dynamic obstacles due at mission time `time` s with the vehicle
    /// at `position`; returns the cells that became obstacles.
    pub fn poll(&mut self, time: f64, position: &Point) -> Vec<Cell> {
        self.poll_obstacles(time, position).concat()
    }

    /// As [`TrueWorld::poll`], one entry per released obstacle, in file order: the
    /// cells it newly blocked (empty when all were blocked already).
    pub fn poll_obstacles(&mut self, time: f64, position: &Point) -> Vec<Vec<Cell>> {
        let released: Vec<Vec<Cell>> = self
            .schedule
            .poll(time, position)
            .iter()
            .map(|shape| self.world.add_shape(shape))
            .collect();
        for c in released.iter().flatten() {
            self.appeared.entry(*c).or_insert(time);
        }
        if released.iter().any(|cells| !cells.is_empty()) {
            self.version += 1;
        }
        released
    }

    /// The mission time a released dynamic obstacle's cell appeared (None: charted
    /// from the start, spawned, or not an obstacle).
    pub fn appeared_at(&self, cell: Cell) -> Option<f64> {
        self.appeared.get(&cell).copied()
    }

    /// Adds an obstacle of `radius` m at `point` (see [`spawn_cells`]); returns the
    /// cells that became obstacles (possibly none, if already blocked).
    pub fn spawn(&mut self, point: &Point, radius: f64) -> Result<Vec<Cell>, SpawnError> {
        let cells = spawn_cells(&self.world.grid, point, radius)?;
        let new: Vec<Cell> = cells
            .into_iter()
            .filter(|c| self.world.set_obstacle(*c, true))
            .collect();
        if !new.is_empty() {
            self.version += 1;
        }
        self.spawned.extend(&new);
        Ok(new)
    }

    /// What this world gained since t = 0: the dynamic obstacles released and
    /// the cells spawned ([`crate::world_changes`]).
    pub fn changes(&self) -> WorldChanges {
        WorldChanges {
            released: self.schedule.released_indices(),
            spawned: self.spawned.clone(),
        }
    }

    /// Another node's [`TrueWorld::changes`] of the same scenario taken in
    /// (a restarted node: its schedule starts again at its start): each
    /// obstacle released there is released here without its trigger, so it is
    /// never released (announced) a second time, and each spawned cell becomes
    /// an obstacle. What this world holds already is left as it is, so taking a
    /// record again, or an older one, changes nothing. Returns what was added.
    /// A record of another scenario is refused earlier, by
    /// [`WorldChanges::from_rows`] with [`TrueWorld::dynamic_cells`].
    pub fn take_changes(&mut self, changes: &WorldChanges) -> Taken {
        let mut taken = Taken::default();
        for &i in &changes.released {
            if let Some(shape) = self.schedule.mark_released(i) {
                self.world.add_shape(&shape);
                taken.released += 1;
            }
        }
        for &c in &changes.spawned {
            if self.world.set_obstacle(c, true) {
                self.spawned.push(c);
                taken.spawned += 1;
            }
        }
        if taken != Taken::default() {
            self.version += 1;
        }
        taken
    }

    /// The cells of dynamic obstacle `index` (file order), if there is one.
    pub fn dynamic_cells(&self, index: usize) -> Option<&[Cell]> {
        self.schedule.cells(index)
    }

    /// A spawn request as `/sim/spawn_obstacle` gives it, in frame `frame`
    /// ([`spawn_frame`]), then [`TrueWorld::spawn`]. One rule for auv_sim and
    /// obstacle_sensor.
    pub fn spawn_in(
        &mut self,
        frame: &str,
        point: &Point,
        radius: f64,
    ) -> Result<Vec<Cell>, SpawnError> {
        spawn_frame(frame)?;
        self.spawn(point, radius)
    }

    /// Centres of every obstacle cell, m.
    pub fn obstacle_centres(&self) -> Vec<Point> {
        self.world
            .obstacle_cells()
            .into_iter()
            .map(|c| self.world.grid.center(c))
            .collect()
    }
}

/// Counts collisions of a vehicle of `radius` m with the true world and tracks the
/// smallest clearance seen.
///
/// A collision is an EVENT: the vehicle going from not colliding to colliding (see
/// [`collides`]); staying in contact does not count again.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionMonitor {
    radius: f64,
    horizon: f64,
    colliding: bool,
    collisions: u64,
    min_clearance: f64,
}

impl CollisionMonitor {
    /// Clearances are measured up to this many metres (beyond, the horizon is
    /// reported): a bound on the per-step cost.
    pub const DEFAULT_HORIZON_M: f64 = 10.0;

    /// A monitor for a vehicle of `radius` m.
    pub fn new(radius: f64) -> CollisionMonitor {
        CollisionMonitor::with_horizon(radius, Self::DEFAULT_HORIZON_M)
    }

    /// A monitor measuring clearances up to `horizon` m.
    pub fn with_horizon(radius: f64, horizon: f64) -> CollisionMonitor {
        CollisionMonitor {
            radius: radius.max(0.0),
            horizon,
            colliding: false,
            collisions: 0,
            min_clearance: f64::INFINITY,
        }
    }

    /// Checks the vehicle at `position`; returns true when a new collision began.
    pub fn update(&mut self, world: &World, position: &Point) -> bool {
        let c = clearance_within(world, position, self.horizon);
        if c < self.min_clearance {
            self.min_clearance = c;
        }
        let now = collides(world, position, self.radius);
        let started = now && !self.colliding;
        if started {
            self.collisions += 1;
        }
        self.colliding = now;
        started
    }

    /// Collision events so far.
    pub fn collisions(&self) -> u64 {
        self.collisions
    }

    /// Whether the vehicle is in collision now.
    pub fn colliding(&self) -> bool {
        self.colliding
    }

    /// The smallest distance from the vehicle's centre to an obstacle cell seen
    /// (capped at the horizon, by default 10 m; infinite before the first
    /// [`CollisionMonitor::update`]), m.
    pub fn min_clearance(&self) -> f64 {
        self.min_clearance
    }

    /// The cell a contact of the vehicle at `position` touches: the nearest true
    /// obstacle cell within its radius or, when there is none (the disc across the
    /// map's edge), the cell index just outside the map it reaches into.
    pub fn touched_cell(&self, world: &World, position: &Point) -> Cell {
        let radius = self.radius;
        let edge_cell = || {
            let g = &world.grid;
            let mut q = *position;
            for i in 0..g.dims {
                if q[i] - radius < 0.0 {
                    q[i] = -0.5 * g.resolution;
                } else if q[i] + radius > g.size[i] {
                    q[i] = g.size[i] + 0.5 * g.resolution;
                }
            }
            let k = |i: usize| (q[i] / g.resolution).floor() as i32;
            Cell::new(k(0), k(1), if g.dims == 3 { k(2) } else { 0 })
        };
        nearest_obstacle_within(world, position, radius + 1e-6)
            .map(|(c, _)| c)
            .unwrap_or_else(edge_cell)
    }
}

/// The last valid velocity command and when it came (sim time); zero once it is
/// older than the timeout, so a vehicle stops when its commander goes quiet.
/// It also keeps how quiet the commander was: the longest silence between two
/// valid commands and how many of them outlasted the timeout (a lossy link shows
/// there, see `auv_sim`'s diagnostics).
#[derive(Debug, Clone, PartialEq)]
pub struct CommandHold {
    timeout_s: f64,
    cmd: Twist,
    at: Option<f64>,
    max_gap_s: f64,
    timeouts: u64,
    refused: u64,
}

impl CommandHold {
    /// A hold with `timeout_s` sim seconds (non-positive or non-finite: never expire).
    pub fn new(timeout_s: f64) -> CommandHold {
        CommandHold {
            timeout_s,
            cmd: Twist::default(),
            at: None,
            max_gap_s: 0.0,
            timeouts: 0,
            refused: 0,
        }
    }

    /// Whether a silence of `gap` s zeroes the command.
    fn expired(&self, gap: f64) -> bool {
        self.timeout_s.is_finite() && self.timeout_s > 0.0 && gap > self.timeout_s
    }

    /// The longest silence between two valid commands so far, sim s (0 before
    /// the second one).
    pub fn max_gap_s(&self) -> f64 {
        self.max_gap_s
    }

    /// How many silences between two valid commands outlasted the timeout (each
    /// zeroed the command until the next one came).
    pub fn timeouts(&self) -> u64 {
        self.timeouts
    }

    /// How many commands were refused (a NaN or infinite component).
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// Changes the timeout.
    pub fn set_timeout(&mut self, timeout_s: f64) {
        self.timeout_s = timeout_s;
    }

    /// Takes a command received at sim time `now`. A command with a NaN or infinite
    /// component is refused (the previous one stays) and false is returned.
    pub fn set(&mut self, cmd: Twist, now: f64) -> bool {
        let finite = cmd.linear.iter().all(|v| v.is_finite()) && cmd.angular_z.is_finite();
        if finite {
            // A gap back in time (a restarted clock) is no silence.
            if let Some(gap) = self.at.map(|at| now - at).filter(|g| *g >= 0.0) {
                self.max_gap_s = self.max_gap_s.max(gap);
                if self.expired(gap) {
                    self.timeouts += 1;
                }
            }
            self.cmd = cmd;
            self.at = Some(now);
        } else {
            self.refused += 1;
        }
        finite
    }

    /// The command to apply at sim time `now`.
    pub fn current(&self, now: f64) -> Twist {
        match self.at {
            None => Twist::default(),
            Some(at) => {
                if self.expired(now - at) {
                    Twist::default()
                } else {
                    self.cmd
                }
            }
        }
    }
}

/// A periodic event in sim time: `due(t)` is true at most once per period, the first
/// time at or after each multiple of the period (no drift, no burst after a pause:
/// the next event is the first multiple after `t`).
#[derive(Debug, Clone, PartialEq)]
pub struct Every {
    period: f64,
    next: f64,
}

impl Every {
    /// Every `period` s, the first event at t = 0. A non-positive or non-finite
    /// period is due on every call.
    pub fn new(period: f64) -> Every {
        Every { period, next: 0.0 }
    }

    /// Every 1 / `hz` s.
    pub fn hz(hz: f64) -> Every {
        Every::new(1.0 / hz)
    }

    /// Whether the event is due at `t`; if so the next one is scheduled.
    pub fn due(&mut self, t: f64) -> bool {
        if !(self.period.is_finite() && self.period > 0.0) {
            return true;
        }
        // A clock that went back by more than two periods (a restarted
        // simulator) starts the schedule again from it.
        if t + 2.0 * self.period < self.next - self.period {
            self.next = 0.0;
        }
        // A tiny tolerance so that t = k * dt lands on the multiple it means.
        if t + 1e-9 < self.next {
            return false;
        }
        let k = ((t + 1e-9) / self.period).floor() + 1.0;
        self.next = k * self.period;
        true
    }
}

/// Keeps sim time at `real_time_factor` times wall time: asked at any wall time, it
/// says how many steps of `dt` to take now so that sim time catches up with
/// `rtf * wall elapsed`. When the simulation cannot keep up (more than `max_steps`
/// behind) it takes `max_steps` and forgets the rest of the backlog, so sim time
/// runs slower rather than in bursts.
#[derive(Debug, Clone, PartialEq)]
pub struct Pacer {
    rtf: f64,
    wall0: f64,
    sim0: f64,
    max_steps: usize,
}

impl Pacer {
    /// A pacer at `rtf` starting at wall time `wall_now` s and sim time `sim_now` s.
    pub fn new(rtf: f64, wall_now: f64, sim_now: f64, max_steps: usize) -> Pacer {
        Pacer {
            rtf,
            wall0: wall_now,
            sim0: sim_now,
            max_steps: max_steps.max(1),
        }
    }

    /// The real-time factor.
    pub fn rtf(&self) -> f64 {
        self.rtf
    }

    /// Changes the factor from now on.
    pub fn set_rtf(&mut self, rtf: f64, wall_now: f64, sim_now: f64) {
        *self = Pacer::new(rtf, wall_now, sim_now, self.max_steps);
    }

    /// Steps of `dt` to take at wall time `wall_now` with the sim at `sim_now`.
    pub fn steps(&mut self, wall_now: f64, sim_now: f64, dt: f64) -> usize {
        let target = self.sim0 + (wall_now - self.wall0) * self.rtf;
        let behind = target - sim_now;
        if !(behind.is_finite() && dt > 0.0) || behind < dt - 1e-9 {
            return 0;
        }
        let n = ((behind + 1e-9) / dt).floor() as usize;
        if n > self.max_steps {
            let m = self.max_steps;
            self.wall0 = wall_now;
            self.sim0 = sim_now + m as f64 * dt;
            return m;
        }
        n
    }
}

/// The pace of an auv_sim that publishes no `/clock` of its own but runs under
/// `use_sim_time` (`sim.sh --no-clock`, a second vehicle on a shared clock): its
/// simulation follows the `/clock` another auv_sim publishes. Its sim time 0 is
/// the clock's time when the first clock arrived (`offset_s`); the stamps it
/// sends are clock time (`offset_s + t`).
#[derive(Debug, Clone, PartialEq)]
pub struct ClockFollower {
    start: Option<f64>,
    max_steps: usize,
}

impl ClockFollower {
    pub fn new(max_steps: usize) -> Self {
        ClockFollower {
            start: None,
            max_steps: max_steps.max(1),
        }
    }

    /// Steps of `dt` to take so that sim time `sim_now` catches up with the clock
    /// at `clock_now` (s); 0 before any clock (`clock_now` <= 0). More than
    /// `max_steps` behind (a clock that jumped ahead), it takes `max_steps` and
    /// lets the rest go, as [`Pacer::steps`] does.
    pub fn steps(&mut self, clock_now: f64, sim_now: f64, dt: f64) -> usize {
        if !(clock_now.is_finite() && clock_now > 0.0 && dt > 0.0) {
            return 0;
        }
        let start = *self.start.get_or_insert(clock_now);
        let behind = clock_now - start - sim_now;
        if behind < dt - 1e-9 {
            return 0;
        }
        let n = ((behind + 1e-9) / dt).floor() as usize;
        if n > self.max_steps {
            let m = self.max_steps;
            self.start = Some(clock_now - sim_now - m as f64 * dt);
            return m;
        }
        n
    }

    /// The clock's time at this simulation's sim time 0, s (0 before any clock).
    pub fn offset_s(&self) -> f64 {
        self.start.unwrap_or(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clock_follower_starts_at_the_first_clock_and_keeps_pace_with_it() {
        let mut f = ClockFollower::new(10);
        assert_eq!(f.steps(0.0, 0.0, 0.02), 0, "no clock yet");
        assert_eq!(f.steps(30.0, 0.0, 0.02), 0, "the first clock is sim time 0");
        assert_eq!(f.offset_s(), 30.0);
        assert_eq!(f.steps(30.1, 0.0, 0.02), 5);
        assert_eq!(f.steps(30.1, 0.1, 0.02), 0);
        // A jump far ahead: at most max_steps, and the rest is let go.
        assert_eq!(f.steps(40.0, 0.1, 0.02), 10);
        assert_eq!(f.steps(40.0, 0.3, 0.02), 0);
        assert_eq!(f.steps(40.04, 0.3, 0.02), 2);
    }

    fn scenario() -> Scenario {
        Scenario::from_yaml_str(
            r#"
name: t
dims: 2
size: [10.0, 10.0]
resolution: 1.0
blocks: [2, 2]
start: [0.5, 0.5]
goal: [9.5, 9.5]
obstacles:
  - cell: [5, 0]
dynamic_obstacles:
  - {at_s: 2.0, cell: [3, 3]}
  - {near_m: 1.0, cell: [7, 7]}
"#,
        )
        .unwrap()
    }

    #[test]
    fn spawn_always_blocks_the_point_cell() {
        let g = Grid::cells2(10, 10);
        // On a cell corner no centre is within 0.5 m, but its own cell is taken.
        let c = spawn_cells(&g, &Point::new(7.0, 7.0, 0.0), 0.5).unwrap();
        assert_eq!(c, vec![Cell::new2(7, 7)]);
        // A radius of 1 around a centre takes the 4-neighbourhood too.
        let mut c = spawn_cells(&g, &Point::new(4.5, 4.5, 3.0), 1.0).unwrap();
        c.sort_by_key(|c| (c.x, c.y));
        assert_eq!(c.len(), 5);
        assert!(c.contains(&Cell::new2(4, 4)) && c.contains(&Cell::new2(3, 4)));
    }

    #[test]
    fn spawn_refuses_bad_points() {
        let g = Grid::cells2(10, 10);
        assert!(matches!(
            spawn_cells(&g, &Point::new(f64::NAN, 1.0, 0.0), 0.5),
            Err(SpawnError::NotFinite(_))
        ));
        assert!(matches!(
            spawn_cells(&g, &Point::new(11.0, 1.0, 0.0), 0.5),
            Err(SpawnError::OutsideMap(..))
        ));
        assert!(matches!(
            spawn_cells(&g, &Point::new(-0.1, 1.0, 0.0), 0.5),
            Err(SpawnError::OutsideMap(..))
        ));
        assert!(matches!(
            spawn_cells(&g, &Point::new(1.0, 1.0, 0.0), -1.0),
            Err(SpawnError::BadRadius(_))
        ));
        // z does not matter in 2D, even NaN.
        assert!(spawn_cells(&g, &Point::new(1.0, 1.0, f64::NAN), 0.5).is_ok());
    }

    #[test]
    fn true_world_releases_and_spawns_identically_in_two_copies() {
        let s = scenario();
        let (mut a, mut b) = (TrueWorld::new(&s), TrueWorld::new(&s));
        assert_eq!(a.world().obstacle_count(), 1);
        let far = Point::new(0.5, 0.5, 0.0);
        assert!(a.poll(1.9, &far).is_empty());
        assert_eq!(a.poll(2.0, &far), vec![Cell::new2(3, 3)]);
        assert!(a.poll(2.1, &far).is_empty(), "released once");
        assert_eq!(a.version(), 1);
        assert_eq!(
            a.poll(3.0, &Point::new(6.5, 7.5, 0.0)),
            vec![Cell::new2(7, 7)]
        );
        assert_eq!(a.pending(), 0);
        // The other copy, polled at other times but the same events, agrees.
        b.poll(2.5, &Point::new(6.5, 7.5, 0.0));
        assert_eq!(a.world(), b.world());
        let new = a.spawn(&Point::new(1.5, 8.5, 0.0), 0.5).unwrap();
        assert_eq!(new, vec![Cell::new2(1, 8)]);
        assert!(a.spawn(&Point::new(1.5, 8.5, 0.0), 0.5).unwrap().is_empty());
        assert_eq!(a.version(), 3);
        assert!(a.spawn(&Point::new(1.5, f64::INFINITY, 0.0), 0.5).is_err());
        // The frame: a zero-filled request (empty frame, origin) spawns nothing.
        let before = a.world().obstacle_count();
        assert_eq!(
            a.spawn_in("", &Point::zeros(), 0.5),
            Err(SpawnError::Frame(String::new()))
        );
        assert!(a
            .spawn_in("base_link", &Point::new(2.5, 2.5, 0.0), 0.5)
            .is_err());
        assert_eq!(a.world().obstacle_count(), before);
        assert_eq!(a.obstacle_centres().len(), 4);
        assert!(a.obstacle_centres().contains(&Point::new(1.5, 8.5, 0.0)));
        assert!(!a
            .spawn_in("map", &Point::new(0.5, 0.5, 0.0), 0.0)
            .unwrap()
            .is_empty());
        assert!(a.spawn_in("/odom", &Point::new(1.5, 0.5, 0.0), 0.0).is_ok());
        assert_eq!(a.obstacle_centres().len(), 6);
    }

    #[test]
    fn collisions_are_counted_as_events() {
        let mut w = World::new(Grid::cells2(10, 10), Point::zeros(), Point::zeros());
        w.set_obstacle(Cell::new2(5, 5), true);
        let mut m = CollisionMonitor::new(0.3);
        assert!(!m.update(&w, &Point::new(2.0, 5.5, 0.0)));
        assert!((m.min_clearance() - 3.0).abs() < 1e-9);
        assert!(m.update(&w, &Point::new(4.8, 5.5, 0.0)), "0.2 m < radius");
        assert!(
            !m.update(&w, &Point::new(4.9, 5.5, 0.0)),
            "still the same contact"
        );
        assert!(m.colliding());
        assert!(!m.update(&w, &Point::new(4.0, 5.5, 0.0)));
        assert!(m.update(&w, &Point::new(5.5, 5.5, 0.0)));
        assert_eq!(m.collisions(), 2);
        assert_eq!(m.min_clearance(), 0.0);
        // Leaving the map is a collision too.
        let mut m = CollisionMonitor::new(0.3);
        assert!(m.update(&w, &Point::new(-1.0, 1.0, 0.0)));
    }

    #[test]
    fn released_obstacles_are_reported_one_by_one_with_their_time() {
        let s = scenario();
        let mut w = TrueWorld::new(&s);
        let near = Point::new(6.5, 7.5, 0.0);
        assert_eq!(
            w.poll_obstacles(2.0, &near),
            vec![vec![Cell::new2(3, 3)], vec![Cell::new2(7, 7)]]
        );
        assert_eq!(w.appeared_at(Cell::new2(7, 7)), Some(2.0));
        assert_eq!(w.appeared_at(Cell::new2(5, 0)), None, "charted");
        assert!(w.poll_obstacles(3.0, &near).is_empty());
    }

    #[test]
    fn the_touched_cell_is_the_nearest_or_the_one_past_the_edge() {
        let mut w = World::new(Grid::cells2(10, 10), Point::zeros(), Point::zeros());
        w.set_obstacle(Cell::new2(5, 5), true);
        let mut m = CollisionMonitor::with_horizon(0.3, 5.0);
        assert_eq!(m.min_clearance(), f64::INFINITY, "nothing measured yet");
        assert!(!m.update(&w, &Point::new(0.5, 9.5, 0.0)));
        assert_eq!(m.min_clearance(), 5.0, "capped at the horizon");
        let p = Point::new(4.8, 5.5, 0.0);
        assert_eq!(m.touched_cell(&w, &p), Cell::new2(5, 5));
        let edge = Point::new(0.2, 2.5, 0.0);
        assert_eq!(m.touched_cell(&w, &edge), Cell::new2(-1, 2));
    }

    #[test]
    fn command_hold_times_out_and_refuses_non_finite() {
        let mut h = CommandHold::new(0.5);
        assert_eq!(h.current(0.0), Twist::default());
        let fwd = Twist::new(0.5, 0.0, 0.0, 0.1);
        assert!(h.set(fwd, 1.0));
        assert_eq!(h.current(1.5), fwd);
        assert_eq!(h.current(1.51), Twist::default());
        assert!(h.set(fwd, 2.0));
        assert!(!h.set(Twist::new(f64::NAN, 0.0, 0.0, 0.0), 2.1));
        assert!(!h.set(Twist::new(0.0, 0.0, 0.0, f64::INFINITY), 2.1));
        assert_eq!(
            h.current(2.4),
            fwd,
            "a bad command neither replaces nor refreshes"
        );
        assert_eq!(h.current(2.6), Twist::default());
        let mut never = CommandHold::new(0.0);
        never.set(fwd, 0.0);
        assert_eq!(never.current(1e6), fwd);
    }

    #[test]
    fn command_hold_counts_the_silences_past_the_timeout() {
        let mut h = CommandHold::new(0.5);
        let fwd = Twist::new(0.5, 0.0, 0.0, 0.1);
        assert!(h.set(fwd, 1.0));
        assert_eq!(
            (h.max_gap_s(), h.timeouts()),
            (0.0, 0),
            "one command, no gap"
        );
        assert!(h.set(fwd, 1.5));
        assert_eq!(
            (h.max_gap_s(), h.timeouts()),
            (0.5, 0),
            "at the timeout: held"
        );
        assert!(h.set(fwd, 2.25));
        assert_eq!(h.timeouts(), 1);
        assert!((h.max_gap_s() - 0.75).abs() < 1e-12);
        // A refused command is no command: the silence goes on.
        assert!(!h.set(Twist::new(f64::NAN, 0.0, 0.0, 0.0), 2.5));
        assert_eq!(h.refused(), 1);
        assert!(h.set(fwd, 3.0));
        assert_eq!(h.timeouts(), 2);
        // A clock that went back is no silence.
        assert!(h.set(fwd, 0.1));
        assert!(h.set(fwd, 0.2));
        assert_eq!(h.timeouts(), 2);
        assert!((h.max_gap_s() - 0.75).abs() < 1e-12);
        // Without a timeout nothing times out; the gap is still measured.
        let mut never = CommandHold::new(0.0);
        never.set(fwd, 0.0);
        never.set(fwd, 9.0);
        assert_eq!((never.max_gap_s(), never.timeouts()), (9.0, 0));
    }

    #[test]
    fn pacer_tracks_rtf_times_wall_time() {
        let dt = 0.02;
        let mut p = Pacer::new(5.0, 100.0, 0.0, 50);
        let mut sim = 0.0;
        // Ticks every 3 ms of wall time for 2 s: sim time ends at 10 s (+- one step).
        let mut wall = 100.0;
        while wall < 102.0 {
            wall += 0.003;
            sim += p.steps(wall, sim, dt) as f64 * dt;
        }
        assert!((sim - 10.0).abs() <= dt + 1e-9, "{sim}");
        // A 1 s stall: at most 50 steps, then the backlog is forgotten.
        assert_eq!(p.steps(wall + 1.0, sim, dt), 50);
        sim += 50.0 * dt;
        assert_eq!(p.steps(wall + 1.0, sim, dt), 0);
        assert_eq!(p.steps(wall + 1.01, sim, dt), 2);
        sim += 2.0 * dt;
        p.set_rtf(1.0, wall + 1.01, sim);
        assert_eq!(p.rtf(), 1.0);
        assert_eq!(p.steps(wall + 1.02, sim, dt), 0);
        assert_eq!(p.steps(wall + 1.03, sim, dt), 1);
    }

    #[test]
    fn every_fires_once_per_period_without_drift() {
        let mut e = Every::hz(20.0);
        let dt = 1.0 / 50.0;
        let fired = (0..500).filter(|k| e.due(*k as f64 * dt)).count();
        assert_eq!(fired, 200, "10 s at 20 Hz, stepped at 50 Hz");
        let mut e = Every::new(1.0);
        assert!(e.due(0.0));
        assert!(!e.due(0.99));
        assert!(e.due(5.3), "after a pause: one event, no burst");
        assert!(!e.due(5.9));
        assert!(e.due(6.0));
        let mut always = Every::new(0.0);
        assert!(always.due(1.0) && always.due(1.0));
        // A restarted simulator: the clock goes back from 30 s to 0; the
        // schedule starts again instead of waiting for 30 s to come round.
        let mut e = Every::hz(5.0);
        assert!(e.due(30.0));
        assert!(e.due(0.0), "after the jump back");
        assert!(!e.due(0.1));
        assert!(e.due(0.2));
        // Jitter smaller than that is no jump.
        assert!(!e.due(0.15));
    }
}
