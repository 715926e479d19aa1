//! Runs the benchmark before the `hgq bench` subcommand is wired:
//! `cargo run --release -p hgq_cli --example bench -- [--quick] [--seeds N] [--json FILE]`.

use clap::Parser;
use hgq_cli::cmd_bench::{run, BenchArgs};

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: BenchArgs,
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(&cli.args) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
