//! # hgq_core: Hierarchical Gaussian Q-learning, pure
//!
//! The method of the paper (`shared/paper`, section 3) as a library: no I/O, no DDS,
//! no clocks; every random choice comes from a caller-supplied seed.
//!
//! - [`world`]: grid, cells, obstacles, actions (2D and 3D).
//! - [`blocks`]: the upper level's split of the map into blocks (paper 3.1).
//! - [`obstacle`]: an obstacle estimate with uncertainty.
//! - [`params`]: every tunable, with the paper's defaults.
//! - [`astar`]: A*, the optimum on a known map (baseline: lower bound of path lengths).
//! - [`dstar_lite`]: D* Lite, incremental replanning (baseline for path switching).
//! - [`kalman`]: Kalman filter tracking the vehicle (paper step 12).
//! - [`guidance`]: integral line-of-sight path following (path -> velocity command).

pub mod astar;
pub mod blocks;
pub mod dstar_lite;
pub mod guidance;
pub mod kalman;
pub mod obstacle;
pub mod params;
pub mod world;

pub use blocks::{Block, BlockError, BlockGrid};
pub use obstacle::ObstacleEstimate;
pub use params::{HgqParams, ParamError};
pub use world::{Cell, Connectivity, Grid, Point, Shape, World, WorldError};
