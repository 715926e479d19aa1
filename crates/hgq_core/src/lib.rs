//! # hgq_core: Hierarchical Gaussian Q-learning, pure
//!
//! The method of the paper (`shared/paper`, section 3) as a library: no I/O, no DDS,
//! no clocks; every random choice comes from a caller-supplied seed.
//!
//! - [`world`]: grid, cells, obstacles, actions (2D and 3D).
//! - [`blocks`]: the upper level's split of the map into blocks (paper 3.1).
//! - [`obstacle`]: an obstacle estimate with uncertainty.
//! - [`params`]: every tunable, with the paper's defaults.
//! - [`gaussian`]: the lower level's Gaussians, reward field and Gaussian Q-learning (eq. 2-9).
//! - [`pathset`]: the set of K diverse stored paths (steps 6, 9).
//! - [`planner`]: the whole pipeline with switching (steps 3-11).
//! - [`upper`]: the upper level, block statistics and Q-learning over blocks (paper 3.1).

pub mod blocks;
pub mod gaussian;
pub mod obstacle;
pub mod params;
pub mod pathset;
pub mod planner;
pub mod upper;
pub mod world;

pub use blocks::{Block, BlockError, BlockGrid};
pub use gaussian::{Gaussian, GaussianQ, LearnStats, Region, RewardField};
pub use obstacle::ObstacleEstimate;
pub use params::{HgqParams, ParamError};
pub use pathset::{CandidatePath, PathSet};
pub use planner::{HgqPlanner, PlanOutcome, PlannerStats, SwitchChoice, SwitchOutcome};
pub use upper::{block_stats, learn_block_route, BlockRoute, BlockStats, PlanError};
pub use world::{Cell, Connectivity, Grid, Point, Shape, World, WorldError};
