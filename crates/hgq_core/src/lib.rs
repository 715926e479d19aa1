//! # hgq_core: Hierarchical Gaussian Q-learning, pure
//!
//! The method of the paper (`shared/paper`, section 3) as a library: no I/O, no DDS,
//! no clocks; every random choice comes from a caller-supplied seed.
//!
//! - [`world`]: grid, cells, obstacles, actions (2D and 3D).
//! - [`astar`]: A*, the optimum on a known map (baseline: lower bound of path lengths).
//! - [`dstar_lite`]: D* Lite, incremental replanning (baseline for path switching).
//! - [`kalman`]: Kalman filter tracking the vehicle (paper step 12).
//! - [`guidance`]: integral line-of-sight path following (path -> velocity command).

pub mod astar;
pub mod dstar_lite;
pub mod guidance;
pub mod kalman;
pub mod world;

pub use world::{Cell, Connectivity, Grid, Point, Shape, World, WorldError};
