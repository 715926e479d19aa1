//! # hgq_core: Hierarchical Gaussian Q-learning, pure
//!
//! The method of the paper (`shared/paper`, section 3) as a library: no I/O, no DDS,
//! no clocks; every random choice comes from a caller-supplied seed.
//! - [`world`]: grid, cells, obstacles, actions (2D and 3D).
//! - [`belief`]: obstacle tracks from noisy detections (paper steps 2, 8, 11).
//! - [`blocks`]: the upper level's split of the map into blocks (paper 3.1) and the
//!   default split of a map that does not give one ([`blocks::planner_counts`]; the
//!   bounded split of Fig. 1 at scale, [`blocks::default_counts`]).
//! - [`convergence`]: the Fig. 1 experiment, flat against hierarchical Q-learning.
//! - [`flat_q`]: flat tabular Q-learning, the baseline of Fig. 1.
//! - [`obstacle`]: an obstacle estimate with uncertainty.
//! - [`params`]: every tunable, with the paper's defaults.
//! - [`astar`]: A*, the optimum on a known map (baseline: lower bound of path lengths).
//! - [`dstar_lite`]: D* Lite, incremental replanning (baseline for path switching).
//! - [`front_vec`]: the storage of a stored path's cells and samples (the switch
//!   replaces a path's first part without moving the rest).
//! - [`frames`]: frame transforms of the vehicle's pose (`base_link` <-> `map`).
//! - [`detection`]: one sonar return in `base_link`, the planners' sensor input.
//! - [`kalman`]: Kalman filter tracking the vehicle (paper step 12).
//! - [`mission`]: the two planning nodes' logic as pure state machines.
//! - [`guidance`]: integral line-of-sight path following (path -> velocity command).
//! - [`gaussian`]: the lower level's Gaussians, reward field and Gaussian Q-learning (eq. 2-9).
//! - [`grid_search`]: search on the known grid: reachability, the switch's window
//!   search, loop cutting, the open-space distance, the open-list entry of A* and D* Lite.
//! - [`pathset`]: the set of K diverse stored paths (steps 6, 9), with its index
//!   for the switch (`path_index`: which path passes which cell, steps 8-9).
//! - [`planner`]: the whole pipeline with switching (steps 3-11).
//! - [`viz`]: plain geometry the planning nodes publish (block borders, route, Q-field slice, heading).
//! - [`stats`]: median and percentile of measured figures, one rule for every report.
//! - [`safety`]: the reactive safety layer: speed that fits the free distance ahead.
//! - [`tentative`]: tentative obstacles, the lower level's reaction on first sight.
//! - [`smoothing`]: clearance of segments on the known map, string-pulling paths for following.
//! - [`upper`]: the upper level, block statistics and Q-learning over blocks (paper 3.1).

pub mod acts_on;
pub mod astar;
pub mod belief;
pub mod blocks;
pub mod convergence;
pub mod detection;
pub mod drift;
pub mod dstar_lite;
pub mod flat_q;
pub mod frame_tree;
pub mod frames;
pub mod front_vec;
pub mod gaussian;
pub mod grid_search;
pub mod guidance;
pub mod kalman;
pub mod look;
pub mod mission;
pub mod obstacle;
pub mod params;
mod path_index;
pub mod pathset;
pub mod planner;
pub mod safety;
pub mod smoothing;
pub mod stats;
pub mod tentative;
pub mod upper;
pub mod viz;
pub mod world;

pub use belief::{BeliefError, BeliefEvent, ObstacleBelief, Track};
pub use blocks::{default_counts, planner_counts, Block, BlockError, BlockGrid};
pub use convergence::{
    compare, flat_convergence, hierarchical_convergence, ConvergenceParams, ConvergenceRun,
    ConvergenceSummary, LowerLevel,
};
pub use flat_q::{EpisodeStats, FlatQ, RegionQ};
pub use gaussian::{Gaussian, GaussianQ, LearnStats, Region, RewardField};
pub use obstacle::ObstacleEstimate;
pub use params::{HgqParams, ParamError};
pub use pathset::{CandidatePath, PathSet};
pub use planner::{HgqPlanner, PlanOutcome, PlannerStats, SwitchChoice, SwitchOutcome};
pub use upper::{block_stats, learn_block_route, BlockRoute, BlockStats, PlanError};
pub use world::{Cell, Connectivity, Grid, Point, Shape, World, WorldError};
