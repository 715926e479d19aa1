//! # hgq_site: the site a mission runs in, as the planners know it
//!
//! The site keys of a scenario file (ARCHITECTURE "Files"): the map (`dims`,
//! `size`, `resolution`), the upper level's `blocks`, `start`, `goal`,
//! `connectivity`, the chart of known obstacles (`obstacles`, `random_obstacles`)
//! and the method's defaults (`hgq`). The simulator's keys (`dynamic_obstacles`,
//! `vehicle`, `sonar`) are accepted and ignored here; `hgq_sim::Scenario` reads
//! them on top of a [`Site`], through the same [`SiteFile`], so the site keys have
//! one parser. The planner nodes depend on this crate, not on the simulator.
//!
//! - [`site`]: the validated [`Site`] and its loader.
//! - [`file`](mod@file): the file's raw top-level keys and reading a file safely.
//! - [`shape`](mod@shape): validating an obstacle entry (`cell`, `circle`, `box`).
//! - [`random`]: the seeded random obstacles of the chart.
//! - [`occupancy`]: a site from an occupancy grid (`/map`).
//! - [`error`]: [`SiteError`], naming the key at fault.

pub mod error;
pub mod file;
pub mod occupancy;
pub mod random;
pub mod shape;
pub mod site;

pub use error::SiteError;
pub use file::{load_with, RawBox, RawCircle, RawShape, SiteFile};
pub use occupancy::{ChartRules, OccupancyGrid};
pub use random::{Draw, RandomObstacles};
pub use shape::shape;
pub use site::Site;
