//! `hgq bench [--quick] [--seeds N] [--blocks N] [--json FILE]`: runs [`crate::bench`], prints the markdown
//! tables on stdout (progress on stderr) and optionally writes the JSON report.

use crate::bench::{self, BenchOpts};
use crate::common::{bar, CliError, CliResult};

/// Arguments of `hgq bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// 3 seeds, maps up to 100 x 100 and 20^3 (about 10 seconds).
    #[arg(long)]
    pub quick: bool,
    /// Seeds per map size and density (default 20; 3 with --quick).
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Upper-level blocks per axis on the generated maps of the planner tables
    /// (default: the planner's, hgq_core::blocks::planner_counts, 3 per axis).
    #[arg(long, value_name = "N")]
    pub blocks: Option<usize>,
    /// Write the full report as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<std::path::PathBuf>,
}

/// Runs the benchmark; the error names what failed.
pub fn run(args: &BenchArgs) -> CliResult<()> {
    let mut opts = if args.quick {
        BenchOpts::quick()
    } else {
        BenchOpts::full()
    };
    if let Some(s) = args.seeds {
        opts.seeds = s.max(1);
    }
    if let Some(b) = args.blocks {
        opts.blocks = Some(b.max(1));
    }
    let pb = bar(0, "bench");
    let report = bench::run(&opts, &mut |stage, done, total| {
        pb.set_length(total);
        pb.set_position(done);
        pb.set_message(stage.to_string());
    });
    pb.finish_and_clear();
    print!("{}", bench::print_tables(&report));
    if let Some(path) = &args.json {
        let text =
            serde_json::to_string_pretty(&report).map_err(|e| CliError::failure(e.to_string()))?;
        std::fs::write(path, text)
            .map_err(|e| CliError::failure(format!("{}: {e}", path.display())))?;
    }
    Ok(())
}
