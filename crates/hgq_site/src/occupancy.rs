//! A site from an occupancy grid (`nav_msgs/OccupancyGrid`, as Nav2's map_server
//! publishes it on `/map`): the grid's size and resolution, its occupied cells as
//! the chart, and the blocks given or chosen from the size. No I/O: the planner
//! nodes hand the message's fields over.

use crate::error::SiteError;
use crate::site::Site;
use crate::RandomObstacles;
use hgq_core::{planner_counts, BlockGrid, Cell, Connectivity, Grid, HgqParams, Point};

/// An occupancy grid's fields: `width` x `height` cells of `resolution` m, row-major
/// from cell (0, 0) (values 0..=100, -1 unknown), with its origin (the pose of
/// cell (0, 0)'s corner in the map frame).
#[derive(Debug, Clone, Copy)]
pub struct OccupancyGrid<'a> {
    pub width: u32,
    pub height: u32,
    pub resolution: f64,
    /// Origin position (x, y, z) and orientation quaternion (x, y, z, w).
    pub origin: [f64; 3],
    pub orientation: [f64; 4],
    pub data: &'a [i8],
}

/// How cells become obstacles, and the upper split.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartRules {
    /// A cell at or above this is an obstacle (map_server's `occupied_thresh`
    /// 0.65 is 65).
    pub occupied_threshold: i8,
    /// Whether unknown cells (-1) are obstacles.
    pub unknown_is_obstacle: bool,
    /// Blocks per axis; `None` = [`planner_counts`] of the grid's size.
    pub blocks: Option<Vec<usize>>,
}

impl Default for ChartRules {
    fn default() -> Self {
        ChartRules {
            occupied_threshold: 65,
            unknown_is_obstacle: false,
            blocks: None,
        }
    }
}

/// At most this many cells in a chart from ROS (4096 x 4096).
pub const MAX_GRID_CELLS: usize = 1 << 24;

impl Site {
    /// The 2D site of an occupancy grid, named `name`, with the method's `hgq`
    /// defaults. Refused with one error naming what is wrong: a zero or
    /// non-finite resolution, an empty or oversized grid, `data` whose length is
    /// not `width * height`, blocks that do not fit, or a rotated origin (a
    /// map_server YAML's yaw must be 0). The site is in chart coordinates, from
    /// cell (0, 0)'s corner; the grid's origin position is where that corner lies
    /// in the global frame, which the planner nodes add and subtract at their
    /// boundary. Start and goal are the first free cell's centre until a goal is
    /// given.
    pub fn from_occupancy(
        name: &str,
        g: &OccupancyGrid,
        rules: &ChartRules,
        hgq: HgqParams,
    ) -> Result<Site, SiteError> {
        if !(g.resolution.is_finite() && g.resolution > 0.0) {
            return Err(SiteError::invalid(
                "map.info.resolution",
                format!("must be a positive number, got {}", g.resolution),
            ));
        }
        let cells = g.width as usize * g.height as usize;
        if cells == 0 || cells > MAX_GRID_CELLS {
            return Err(SiteError::invalid(
                "map.info",
                format!(
                    "{} x {} cells: must be 1..={MAX_GRID_CELLS} cells",
                    g.width, g.height
                ),
            ));
        }
        if g.data.len() != cells {
            return Err(SiteError::invalid(
                "map.data",
                format!(
                    "{} values for {} x {} = {cells} cells",
                    g.data.len(),
                    g.width,
                    g.height
                ),
            ));
        }
        let [ox, oy, oz] = g.origin;
        let [qx, qy, qz, qw] = g.orientation;
        let rotated = qx.abs() > 1e-9 || qy.abs() > 1e-9 || qz.abs() > 1e-9;
        if !(ox.is_finite() && oy.is_finite() && oz.is_finite()) {
            return Err(SiteError::invalid(
                "map.info.origin",
                format!("position [{ox}, {oy}, {oz}] is not finite"),
            ));
        }
        if rotated || qw.is_nan() || qw <= 0.0 {
            return Err(SiteError::invalid(
                "map.info.origin",
                format!(
                    "hgq takes a map whose axes are the global frame's (no rotation), got orientation [{qx}, {qy}, {qz}, {qw}]; rotate the map (map_server YAML origin: [x, y, 0.0])"
                ),
            ));
        }
        let size = [
            g.width as f64 * g.resolution,
            g.height as f64 * g.resolution,
        ];
        let grid = Grid::new(2, &size, g.resolution)?;
        let blocks = rules
            .blocks
            .clone()
            .unwrap_or_else(|| planner_counts(&grid.shape[..2]));
        BlockGrid::new(&grid, &blocks)?;
        let occupied = |v: i8| {
            if v < 0 {
                rules.unknown_is_obstacle
            } else {
                v >= rules.occupied_threshold
            }
        };
        let chart_cells: Vec<Cell> = g
            .data
            .iter()
            .enumerate()
            .filter(|(_, v)| occupied(**v))
            .map(|(i, _)| {
                Cell::new(
                    (i % g.width as usize) as i32,
                    (i / g.width as usize) as i32,
                    0,
                )
            })
            .collect();
        let free = g
            .data
            .iter()
            .position(|v| !occupied(*v))
            .ok_or_else(|| SiteError::invalid("map.data", "every cell is an obstacle"))?;
        let anchor = grid.center(Cell::new(
            (free % g.width as usize) as i32,
            (free / g.width as usize) as i32,
            0,
        ));
        hgq.validate()?;
        Ok(Site {
            name: name.to_string(),
            grid,
            blocks,
            connectivity: Connectivity::default_for(2),
            start: anchor,
            goal: Point::new(anchor.x, anchor.y, 0.0),
            obstacles: Vec::new(),
            random_obstacles: RandomObstacles::default(),
            random_cells: Vec::new(),
            chart_cells,
            hgq,
        })
    }
}
