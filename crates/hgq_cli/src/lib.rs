//! # hgq_cli: the `hgq` command as a library
//!
//! - [`bench`]: `hgq bench`, HGQ against A*, D* Lite and flat Q-learning as maps grow.
//! - [`cmd_bench`]: the `hgq bench` subcommand's arguments and entry point.
//! - [`plots`]: the paper's four figures (convergence, 2D paths, Q field, 3D paths) as
//!   pure functions of plain data, each writing one PNG.

pub mod bench;
pub mod cmd_bench;
pub mod plots;
