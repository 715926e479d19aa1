//! `hgq bench [--quick] [--json FILE]`: runs [`crate::bench`], prints the markdown
//! tables on stdout (progress on stderr) and optionally writes the JSON report.

use crate::bench::{self, BenchOpts};

/// Arguments of `hgq bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// 3 seeds, maps up to 100 x 100 and 20^3 (about a minute).
    #[arg(long)]
    pub quick: bool,
    /// Seeds per map size and density (default 20; 3 with --quick).
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Write the full report as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<std::path::PathBuf>,
}

/// Runs the benchmark; the error names what failed.
pub fn run(args: &BenchArgs) -> Result<(), String> {
    let mut opts = if args.quick {
        BenchOpts::quick()
    } else {
        BenchOpts::full()
    };
    if let Some(s) = args.seeds {
        opts.seeds = s.max(1);
    }
    let report = bench::run(&opts, &mut |stage, done, total| {
        eprintln!("[{done}/{total}] {stage}");
    });
    print!("{}", bench::print_tables(&report));
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}
