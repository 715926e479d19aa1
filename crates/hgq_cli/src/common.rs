//! What every subcommand shares: the error type with its exit code, loading a
//! scenario, progress bars, JSON output and small helpers (medians, points as
//! JSON arrays).

use hgq_core::{Block, Grid, Point};
use hgq_sim::Scenario;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;
use std::io::Write;
use std::path::Path;
use std::time::Duration;

/// Exit status for bad arguments or a bad scenario file (clap uses 2 for usage
/// errors too).
pub const EXIT_USAGE: i32 = 2;
/// Exit status for a failure while running (an output that cannot be written, ...).
pub const EXIT_FAILURE: i32 = 1;

/// An error of a subcommand: the message for stderr and the exit status.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CliError {
    pub code: i32,
    pub message: String,
}

impl CliError {
    /// Bad arguments or a bad scenario file: exit status 2.
    pub fn usage(message: impl Into<String>) -> CliError {
        CliError {
            code: EXIT_USAGE,
            message: message.into(),
        }
    }
    /// A failure while running: exit status 1.
    pub fn failure(message: impl Into<String>) -> CliError {
        CliError {
            code: EXIT_FAILURE,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for CliError {}

pub type CliResult<T> = Result<T, CliError>;

/// Loads a scenario file; every problem (missing file, YAML, unknown key, value
/// out of range) is a usage error that names the file and, where known, the key.
pub fn load_scenario(path: &Path) -> CliResult<Scenario> {
    Scenario::load(path).map_err(|e| {
        let msg = e.to_string();
        // Io and Parse messages already start with the path.
        let p = path.display().to_string();
        if msg.starts_with(&p) {
            CliError::usage(format!("bad scenario file: {msg}"))
        } else {
            CliError::usage(format!("bad scenario file {p}: {msg}"))
        }
    })
}

/// A scenario shipped with hgq (embedded at build time), by name.
pub fn shipped_scenario(name: &str) -> CliResult<Scenario> {
    let text = match name {
        "paper_2d" => include_str!("../../../launch_scripts/scenarios/paper_2d.yaml"),
        "paper_3d_300" => include_str!("../../../launch_scripts/scenarios/paper_3d_300.yaml"),
        "paper_3d_800" => include_str!("../../../launch_scripts/scenarios/paper_3d_800.yaml"),
        _ => return Err(CliError::usage(format!("no shipped scenario `{name}`"))),
    };
    Scenario::from_yaml_str(text)
        .map_err(|e| CliError::failure(format!("shipped scenario {name} is invalid: {e}")))
}

/// A progress bar on stderr over `len` units (hidden when stderr is not a
/// terminal, as indicatif does by default).
pub fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(
            "{spinner} {prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_prefix(what.to_string());
    pb.enable_steady_tick(Duration::from_millis(200));
    pb
}

/// A spinner on stderr for work of unknown length.
pub fn spinner(what: &str) -> ProgressBar {
    let pb = ProgressBar::new_spinner();
    pb.set_style(
        ProgressStyle::with_template("{spinner} {prefix} [{elapsed_precise}] {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    pb.set_prefix(what.to_string());
    pb.enable_steady_tick(Duration::from_millis(150));
    pb
}

/// Writes `text` and a newline to stdout; a closed pipe (`hgq plan ... | head`) is
/// not an error.
pub fn print_stdout(text: &str) -> CliResult<()> {
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(CliError::failure(format!("writing stdout: {e}"))),
    }
}

/// Pretty JSON to `path` (`-`: stdout).
pub fn write_json(path: &Path, v: &Value) -> CliResult<()> {
    let text = serde_json::to_string_pretty(v)
        .map_err(|e| CliError::failure(format!("encoding JSON: {e}")))?;
    if path.as_os_str() == "-" {
        return print_stdout(&text);
    }
    std::fs::write(path, text + "\n")
        .map_err(|e| CliError::failure(format!("writing {}: {e}", path.display())))
}

/// A point as a JSON array with the grid's number of coordinates.
pub fn point_json(grid: &Grid, p: &Point) -> Value {
    Value::from(grid.coords(p))
}

/// Points as a JSON array of arrays.
pub fn points_json(grid: &Grid, ps: &[Point]) -> Value {
    Value::Array(ps.iter().map(|p| point_json(grid, p)).collect())
}

/// A block as `[i, j]` (2D) or `[i, j, k]` (3D).
pub fn block_json(dims: usize, b: &Block) -> Value {
    let v = [b.x, b.y, b.z];
    Value::from(v[..dims.clamp(1, 3)].to_vec())
}

/// A finite f64, or null (JSON has no NaN or infinity).
pub fn num(x: f64) -> Value {
    if x.is_finite() {
        Value::from(x)
    } else {
        Value::Null
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_have_dims_entries() {
        let b = Block::new(1, 2, 3);
        assert_eq!(block_json(2, &b), serde_json::json!([1, 2]));
        assert_eq!(block_json(3, &b), serde_json::json!([1, 2, 3]));
    }

    #[test]
    fn shipped_scenarios_parse() {
        for n in ["paper_2d", "paper_3d_300", "paper_3d_800"] {
            shipped_scenario(n).unwrap();
        }
        assert_eq!(shipped_scenario("nope").unwrap_err().code, EXIT_USAGE);
    }

    #[test]
    fn non_finite_numbers_are_null() {
        assert_eq!(num(f64::INFINITY), Value::Null);
        assert_eq!(num(1.5), Value::from(1.5));
    }
}
