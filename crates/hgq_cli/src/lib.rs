//! # hgq_cli: the `hgq` command as a library
//!
//! One module per subcommand, each with its clap `Args` and a `run` returning a
//! [`common::CliError`] (message and exit status) instead of exiting:
//!
//! - [`cmd_plan`]: `hgq plan`, one plan on a scenario's chart, as JSON.
//! - [`cmd_sim`]: `hgq sim`, closed-loop missions with `hgq_sim::mission`.
//! - [`cmd_merge`]: `hgq merge`, `hgq sim` JSON files of several seed ranges in one.
//! - [`cmd_reproduce`]: `hgq reproduce`, the paper's experiments, `results.json`
//!   and the four figures.
//! - [`cmd_bench`]: `hgq bench`, the arguments and entry point of [`bench`]: HGQ
//!   against A*, D* Lite and flat Q-learning as maps grow.
//! - [`cmd_report`]: `hgq report`, a recording drawn (mission map, time series) and
//!   summarised as JSON.
//! - [`plots`]: the paper's four figures (convergence, 2D paths, Q field, 3D paths) as
//!   pure functions of plain data, each writing one PNG.
//! - [`common`]: errors and exit codes, scenario loading, progress bars, JSON helpers.

pub mod bench;
pub mod cmd_bench;
pub mod cmd_merge;
pub mod cmd_plan;
pub mod cmd_replay;
pub mod cmd_report;
pub mod cmd_reproduce;
pub mod cmd_sim;
pub mod common;
pub mod plots;
pub mod replay_journal;
