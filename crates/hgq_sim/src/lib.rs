//! # hgq_sim: the simulated AUV, its sonar, collision checks and the scenario file
//!
//! No DDS, no clocks, no I/O except [`Scenario::load`]; every random draw comes from
//! a caller-supplied seed, so a run is reproducible.
//!
//! - [`vehicle`]: the 4-DOF AUV (surge, sway, heave, yaw; paper section 5) with
//!   current, gusts, drifting thrust and INS-like odometry.
//! - [`sonar`]: range / field-of-view / line-of-sight sonar with noise, misses and
//!   false positives; detections in `base_link`.
//! - [`collision`]: collision and clearance against the true world.
//! - [`live`]: the running mission's true world, collision counting, command
//!   timeout and sim-time rates, shared by the simulation nodes and [`mission`].
//! - [`mission`]: a closed-loop mission in one process (`hgq sim`).
//! - [`scenario`]: the scenario YAML format of ARCHITECTURE "Files": a
//!   [`hgq_site::Site`] (what the planners know) plus the simulator's keys.

pub mod collision;
mod harness;
pub mod live;
pub mod mission;
pub mod params;
pub mod scenario;
pub mod sonar;
pub mod vehicle;
pub mod world_changes;

pub use collision::{clearance, clearance_within, collides};
pub use hgq_site::Site;
pub use live::{
    spawn_cells, ClockFollower, CollisionMonitor, CommandHold, Every, Pacer, SpawnError, TrueWorld,
};
pub use params::SimParamError;
pub use scenario::{
    DynamicObstacle, DynamicSchedule, RandomObstacles, Scenario, ScenarioError, Trigger,
};
pub use sonar::{base_link_to_map, map_to_base_link, Detection, Sonar, SonarParams, SonarReturn};
pub use vehicle::{Auv, Odometry, Twist, VehicleParams, VehicleState};
