//! The site: what the planners know before a mission, read from the site keys of
//! a scenario file.
//!
//! Required keys: `name`, `dims`, `size`, `resolution`, `start`, `goal`. Optional:
//! `blocks` (default [`hgq_core::blocks::planner_counts`]: 3 per axis, fewer where
//! an axis has under 6 cells, more where a block would exceed 16 cells per axis in
//! 2D or 8 in 3D),
//! `obstacles`, `random_obstacles` (`{count: 0, seed: 1}`), `connectivity`
//! (four in 2D, paper10 in 3D), `hgq` ([`HgqParams`]). The simulator's keys are
//! accepted and not looked at. Every error names the key (`start: expected 2
//! entries, got 3`, `obstacles[1].box: min must not exceed max on axis 0`).

use crate::error::SiteError;
use crate::file::{load_with, SiteFile};
use crate::random::{draw_random, RandomObstacles};
use crate::shape::{shape, vector};
use hgq_core::{
    planner_counts, BlockGrid, Cell, Connectivity, Grid, HgqParams, Point, Shape, World,
};
use std::path::Path;

/// A parsed, validated site.
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    pub name: String,
    /// The grid (`dims`, `size`, `resolution`).
    pub grid: Grid,
    /// Upper-level blocks per axis (`dims` entries; default
    /// [`hgq_core::blocks::planner_counts`] of the grid's cells per axis).
    pub blocks: Vec<usize>,
    /// The action set (top-level `connectivity`, an extension; default four in 2D,
    /// paper10 in 3D).
    pub connectivity: Connectivity,
    pub start: Point,
    pub goal: Point,
    /// The charted obstacles of the file, as written.
    pub obstacles: Vec<Shape>,
    pub random_obstacles: RandomObstacles,
    /// The cells the random draw made obstacles, in draw order.
    pub random_cells: Vec<Cell>,
    /// Charted obstacle cells given cell by cell (a chart from an occupancy
    /// grid, [`Site::from_occupancy`]); empty for a scenario file.
    pub chart_cells: Vec<Cell>,
    /// The method's parameters (`hgq`), the planners' defaults.
    pub hgq: HgqParams,
}

impl Site {
    /// Parses and validates the site keys of scenario YAML text.
    pub fn from_yaml_str(text: &str) -> Result<Site, SiteError> {
        let raw: SiteFile = SiteFile::from_yaml_str(text)?;
        Site::from_file(&raw)
    }

    /// Reads a scenario file and validates its site keys.
    pub fn load(path: impl AsRef<Path>) -> Result<Site, SiteError> {
        load_with(path.as_ref(), Site::from_yaml_str)
    }

    /// Validates the site keys of a parsed file, whatever its simulator keys hold.
    pub fn from_file<D, V, S>(raw: &SiteFile<D, V, S>) -> Result<Site, SiteError> {
        let dims = raw.dims;
        if dims != 2 && dims != 3 {
            return Err(SiteError::invalid(
                "dims",
                format!("must be 2 or 3, got {dims}"),
            ));
        }
        if raw.name.trim().is_empty() {
            return Err(SiteError::invalid("name", "must not be empty"));
        }
        if raw.size.len() != dims {
            return Err(SiteError::invalid(
                "size",
                format!("expected {dims} entries, got {}", raw.size.len()),
            ));
        }
        let grid = Grid::new(dims, &raw.size, raw.resolution)?;
        let blocks = raw
            .blocks
            .clone()
            .unwrap_or_else(|| planner_counts(&grid.shape[..dims]));
        BlockGrid::new(&grid, &blocks)?;
        let start = vector("start", &raw.start, dims)?;
        let goal = vector("goal", &raw.goal, dims)?;
        let connectivity = raw
            .connectivity
            .unwrap_or_else(|| Connectivity::default_for(dims));
        if !connectivity.fits(dims) {
            return Err(SiteError::invalid(
                "connectivity",
                format!("{connectivity:?} does not fit dims {dims}"),
            ));
        }
        let obstacles = charted(raw, &grid)?;
        let mut site = Site {
            name: raw.name.clone(),
            grid,
            blocks,
            connectivity,
            start,
            goal,
            obstacles,
            random_obstacles: raw.random_obstacles.unwrap_or_default(),
            random_cells: Vec::new(),
            chart_cells: Vec::new(),
            hgq: raw.hgq.clone().unwrap_or_default(),
        };
        let fixed = site.world();
        fixed.validate()?;
        site.random_cells = draw_random(&fixed, site.random_obstacles)?;
        site.hgq.validate()?;
        Ok(site)
    }

    /// 2 or 3.
    pub fn dims(&self) -> usize {
        self.grid.dims
    }

    /// The chart: the known world (charted and random obstacles, the site's
    /// connectivity).
    pub fn world(&self) -> World {
        let mut w = World::new(self.grid.clone(), self.start, self.goal);
        w.connectivity = self.connectivity;
        for s in &self.obstacles {
            w.add_shape(s);
        }
        for c in self.random_cells.iter().chain(&self.chart_cells) {
            w.set_obstacle(*c, true);
        }
        w
    }

    /// The upper level's blocks.
    pub fn block_grid(&self) -> BlockGrid {
        BlockGrid::new(&self.grid, &self.blocks).expect("validated when parsed")
    }
}

/// The `obstacles` entries on `grid`; a trigger there is an error.
fn charted<D, V, S>(raw: &SiteFile<D, V, S>, grid: &Grid) -> Result<Vec<Shape>, SiteError> {
    raw.obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let key = format!("obstacles[{i}]");
            if o.at_s.is_some() || o.near_m.is_some() {
                return Err(SiteError::invalid(
                    key,
                    "at_s and near_m belong to dynamic_obstacles entries",
                ));
            }
            shape(&key, o, grid)
        })
        .collect()
}
