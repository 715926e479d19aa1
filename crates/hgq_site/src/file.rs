//! The scenario file as read, before validation, and reading it from disk.
//!
//! [`SiteFile`] holds every top-level key of the file. The site's keys are typed
//! here; the simulator's (`dynamic_obstacles`, `vehicle`, `sonar`) are typed by the
//! reader: ignored by default (the planners), parsed by `hgq_sim::Scenario`. Being
//! one struct, both readers refuse the same unknown keys with the same message.

use crate::error::SiteError;
use crate::random::RandomObstacles;
use hgq_core::{Connectivity, HgqParams};
use serde::de::{DeserializeOwned, IgnoredAny};
use serde::Deserialize;
use std::io::Read;
use std::path::Path;

/// `circle: {center, radius}` (a sphere in 3D), as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCircle {
    pub center: Vec<f64>,
    pub radius: f64,
}

/// `box: {min, max}`, m, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBox {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

/// An `obstacles` or `dynamic_obstacles` entry, as written: one of `cell`,
/// `circle`, `box`, and for a dynamic obstacle its trigger (`at_s` or `near_m`,
/// which [`crate::Site`] refuses in `obstacles`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawShape {
    pub cell: Option<Vec<i64>>,
    pub circle: Option<RawCircle>,
    #[serde(rename = "box")]
    pub box_: Option<RawBox>,
    pub at_s: Option<f64>,
    pub near_m: Option<f64>,
}

/// Every top-level key of a scenario file, unvalidated. `D`, `V`, `S` are what the
/// reader makes of `dynamic_obstacles`, `vehicle` and `sonar`; the defaults ignore
/// them. Validate the site keys with [`crate::Site::from_file`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteFile<D = IgnoredAny, V = IgnoredAny, S = IgnoredAny> {
    pub(crate) name: String,
    pub(crate) dims: usize,
    pub(crate) size: Vec<f64>,
    pub(crate) resolution: f64,
    pub(crate) blocks: Option<Vec<usize>>,
    pub(crate) start: Vec<f64>,
    pub(crate) goal: Vec<f64>,
    #[serde(default)]
    pub(crate) obstacles: Vec<RawShape>,
    pub(crate) random_obstacles: Option<RandomObstacles>,
    /// The simulator's new obstacles.
    #[serde(default)]
    pub dynamic_obstacles: D,
    pub(crate) connectivity: Option<Connectivity>,
    /// The simulator's vehicle model.
    pub vehicle: Option<V>,
    /// The simulator's sonar model.
    pub sonar: Option<S>,
    pub(crate) hgq: Option<HgqParams>,
}

impl<D, V, S> SiteFile<D, V, S>
where
    SiteFile<D, V, S>: DeserializeOwned,
{
    /// Parses YAML text (no validation beyond the keys and their types).
    pub fn from_yaml_str(text: &str) -> Result<Self, SiteError> {
        serde_yaml::from_str(text).map_err(|e| SiteError::Parse(e.to_string()))
    }
}

/// Reads the file at `path` and hands its text to `parse`. The path must be a
/// regular file (checked before opening, so a FIFO or device never blocks); a
/// parse error is prefixed with the path.
pub fn load_with<T>(
    path: &Path,
    parse: impl FnOnce(&str) -> Result<T, SiteError>,
) -> Result<T, SiteError> {
    let io = |source| SiteError::Io {
        path: path.display().to_string(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        let what = if meta.is_dir() {
            "a directory"
        } else {
            "a FIFO, socket or device"
        };
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("not a regular file ({what})"),
        )));
    }
    let mut text = String::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_string(&mut text))
        .map_err(io)?;
    parse(&text).map_err(|e| match e {
        SiteError::Parse(m) => SiteError::Parse(format!("{}: {m}", path.display())),
        other => other,
    })
}
