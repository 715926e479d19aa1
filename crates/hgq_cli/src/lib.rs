//! # hgq_cli: the `hgq` command as a library
//!
//! - [`plots`]: the paper's four figures (convergence, 2D paths, Q field, 3D paths) as
//!   pure functions of plain data, each writing one PNG.

pub mod plots;
