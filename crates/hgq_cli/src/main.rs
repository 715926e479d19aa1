//! `hgq`: HGQ-learning offline, without DDS. See `docs/cli.md`.
//!
//! Exit status: 0 on success (an unreachable goal included), 2 for bad arguments or
//! a bad scenario file, 1 for other failures.

use clap::{Parser, Subcommand};
use hgq_cli::{
    cmd_bench, cmd_merge, cmd_plan, cmd_replay, cmd_report, cmd_reproduce, cmd_sim,
    common::CliResult,
};

#[derive(Debug, Parser)]
#[command(
    name = "hgq",
    version,
    about = "Hierarchical Gaussian Q-learning path planning, offline (no DDS)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// One variant per subcommand, each handled by its own module.
#[derive(Debug, Subcommand)]
enum Command {
    /// Plan once on a scenario's chart at t = 0 and print the result as JSON.
    Plan(cmd_plan::PlanArgs),
    /// Run closed-loop missions (simulated AUV, sonar and both planning levels).
    Sim(cmd_sim::SimArgs),
    /// Reproduce the paper's experiments: DIR/results.json and the four figures.
    Reproduce(cmd_reproduce::ReproduceArgs),
    /// Replay a recording's inputs through the planner cores (no DDS), in the order
    /// of the planners' input journals, and compare block routes, obstacle sets,
    /// paths, switches and commands with the recorded ones, bit for bit.
    Replay(cmd_replay::ReplayArgs),
    /// Draw a recorded run (mission map like Fig. 2 (c), speed, cross-track error,
    /// clearance, estimate error) and write a summary JSON.
    Report(cmd_report::ReportArgs),
    /// Benchmark HGQ against A*, D* Lite and flat Q-learning as maps grow.
    Bench(cmd_bench::BenchArgs),
    /// Merge `hgq sim --seeds N --json` files of several seed ranges into one.
    Merge(cmd_merge::MergeArgs),
}

fn dispatch(cli: &Cli) -> CliResult<()> {
    match &cli.command {
        Command::Plan(a) => cmd_plan::run(a),
        Command::Sim(a) => cmd_sim::run(a),
        Command::Reproduce(a) => cmd_reproduce::run(a),
        Command::Bench(a) => cmd_bench::run(a),
        Command::Merge(a) => cmd_merge::run(a),
        Command::Replay(a) => cmd_replay::run(a),
        Command::Report(a) => cmd_report::run(a),
    }
}

fn main() {
    // A panic is a bug in hgq; say so in one line instead of a bare backtrace hint.
    std::panic::set_hook(Box::new(|info| {
        eprintln!("hgq: internal error (please report): {info}");
    }));
    // clap prints usage errors to stderr and exits with status 2 (0 for --help).
    let cli = Cli::parse();
    if let Err(e) = dispatch(&cli) {
        eprintln!("hgq: error: {}", e.message);
        std::process::exit(e.code);
    }
}
