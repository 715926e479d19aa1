//! Finding the project's data files (scenarios, params) from a node, wherever it
//! was started from, and seeding parameters from a file unless the command line
//! set them.

use std::path::{Path, PathBuf};

use crate::{HgqNode, IntoParameterValue, NodeError};

/// The project root: `$HGQ_ROOT` if set, else the first ancestor of the running
/// binary, then of the working directory, that holds `launch_scripts/scenarios`.
pub fn project_root() -> Option<PathBuf> {
    if let Some(r) = std::env::var_os("HGQ_ROOT").filter(|r| !r.is_empty()) {
        return Some(PathBuf::from(r));
    }
    let marker = |d: &Path| d.join("launch_scripts").join("scenarios").is_dir();
    let from_exe = std::env::current_exe()
        .ok()
        .and_then(|e| e.canonicalize().ok());
    let from_cwd = std::env::current_dir().ok();
    for start in [from_exe, from_cwd].into_iter().flatten() {
        if let Some(d) = start.ancestors().find(|d| marker(d)) {
            return Some(d.to_path_buf());
        }
    }
    None
}

/// A data file path as given: absolute paths as they are; relative ones against
/// the working directory when the file exists there, else against
/// [`project_root`].
pub fn resolve_data_path(p: &str) -> PathBuf {
    let path = PathBuf::from(p);
    if path.is_absolute() || path.exists() {
        return path;
    }
    match project_root() {
        Some(root) => root.join(path),
        None => path,
    }
}

/// Names of the parameters the command line (`-p`, `--params-file`) set for
/// this node.
pub fn overridden_params(node: &HgqNode) -> Result<Vec<String>, NodeError> {
    Ok(node
        .ros_args()
        .param_overrides(node.fully_qualified_name())?
        .into_iter()
        .map(|(n, _)| n)
        .collect())
}

/// Sets `name` to `value` unless the command line set it (precedence: command
/// line, then the scenario file, then the declared default).
pub fn seed_param(
    node: &HgqNode,
    overridden: &[String],
    name: &str,
    value: impl IntoParameterValue,
) -> Result<(), NodeError> {
    if overridden.iter().any(|n| n == name) {
        return Ok(());
    }
    node.set_param(name, value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_paths_stay() {
        assert_eq!(resolve_data_path("/x/y.yaml"), PathBuf::from("/x/y.yaml"));
    }

    #[test]
    fn relative_paths_resolve_to_the_root() {
        // Tests run with the crate as working directory, inside the repository.
        let p = resolve_data_path("launch_scripts/scenarios/paper_2d.yaml");
        assert!(p.is_file(), "{}", p.display());
    }
}
