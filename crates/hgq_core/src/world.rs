//! The world model shared by every level and every baseline: a continuous box
//! `[0, size]` on each axis, discretised into cells of `resolution` metres, with
//! obstacle cells, a start and a goal (paper section 4: a 2D grid; section 5: a
//! 10 x 10 x 10 grid in 3D).
//!
//! 2D and 3D share one representation: a 2D world has `dims == 2`, one layer of
//! cells along z (`shape[2] == 1`) and every point's z is 0.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A point in metres in the `map` frame (ENU). In 2D, `z == 0`.
pub type Point = Vector3<f64>;

/// Errors from building a world.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum WorldError {
    #[error("dims must be 2 or 3, got {0}")]
    Dims(usize),
    #[error("{key}: expected {expected} entries, got {got}")]
    Length {
        key: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{key}: must be positive and finite, got {value}")]
    NotPositive { key: &'static str, value: f64 },
    #[error("{key}: {point:?} is outside the map [0, {size:?}]")]
    OutsideMap {
        key: &'static str,
        point: Vec<f64>,
        size: Vec<f64>,
    },
    #[error("{key}: {point:?} lies inside an obstacle")]
    InsideObstacle { key: &'static str, point: Vec<f64> },
    #[error("{key}: the map has too many cells ({cells})")]
    TooLarge { key: &'static str, cells: usize },
}

/// A cell index triple. In 2D, `z == 0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cell {
    pub x: i32,
    pub y: i32,
    pub z: i32,
}

impl Cell {
    pub const fn new(x: i32, y: i32, z: i32) -> Self {
        Cell { x, y, z }
    }
    pub const fn new2(x: i32, y: i32) -> Self {
        Cell { x, y, z: 0 }
    }
    /// The cell one action `offset` away (may lie outside the grid).
    pub fn offset(self, o: [i32; 3]) -> Cell {
        Cell::new(self.x + o[0], self.y + o[1], self.z + o[2])
    }
    /// Chebyshev distance: 1 for any two neighbours under any connectivity.
    pub fn chebyshev(self, other: Cell) -> i32 {
        (self.x - other.x)
            .abs()
            .max((self.y - other.y).abs())
            .max((self.z - other.z).abs())
    }
}

/// The action set of the grid (paper eq. 4: actions are deterministic moves to a
/// neighbouring cell).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Connectivity {
    /// 2D: up, down, left, right (paper section 4). The 2D default.
    #[default]
    Four,
    /// 2D: the four plus the diagonals.
    Eight,
    /// 3D, the paper's 10 actions (section 5): up, down, right, left, forward,
    /// backward and the four forward/backward diagonals in the horizontal plane.
    /// The 3D default.
    Paper10,
    /// 3D: the six face neighbours.
    Six,
    /// 3D: all 26 neighbours.
    TwentySix,
}

const FOUR: [[i32; 3]; 4] = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]];
const EIGHT: [[i32; 3]; 8] = [
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [1, 1, 0],
    [-1, 1, 0],
    [1, -1, 0],
    [-1, -1, 0],
];
const SIX: [[i32; 3]; 6] = [
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
];
// x = forward/backward, y = left/right, z = up/down.
const PAPER10: [[i32; 3]; 10] = [
    [0, 0, 1],   // up
    [0, 0, -1],  // down
    [0, -1, 0],  // right
    [0, 1, 0],   // left
    [1, 0, 0],   // forward
    [-1, 0, 0],  // backward
    [1, -1, 0],  // right-forward
    [1, 1, 0],   // left-forward
    [-1, -1, 0], // right-backward
    [-1, 1, 0],  // left-backward
];

fn twenty_six() -> &'static [[i32; 3]] {
    use std::sync::OnceLock;
    static T: OnceLock<Vec<[i32; 3]>> = OnceLock::new();
    T.get_or_init(|| {
        let mut v = Vec::with_capacity(26);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if (dx, dy, dz) != (0, 0, 0) {
                        v.push([dx, dy, dz]);
                    }
                }
            }
        }
        v
    })
}

impl Connectivity {
    /// The offsets of the actions, in a fixed order (the action index).
    pub fn offsets(self) -> &'static [[i32; 3]] {
        match self {
            Connectivity::Four => &FOUR,
            Connectivity::Eight => &EIGHT,
            Connectivity::Paper10 => &PAPER10,
            Connectivity::Six => &SIX,
            Connectivity::TwentySix => twenty_six(),
        }
    }
    /// Number of actions.
    pub fn len(self) -> usize {
        self.offsets().len()
    }
    /// Never empty; here for clippy's `len_without_is_empty`.
    pub fn is_empty(self) -> bool {
        false
    }
    /// The default for a world of `dims` dimensions (paper: 4 in 2D, 10 in 3D).
    pub fn default_for(dims: usize) -> Self {
        if dims == 3 {
            Connectivity::Paper10
        } else {
            Connectivity::Four
        }
    }
    /// Whether these actions fit a world of `dims` dimensions.
    pub fn fits(self, dims: usize) -> bool {
        match self {
            Connectivity::Four | Connectivity::Eight => dims == 2,
            _ => dims == 3,
        }
    }
    /// Length in metres of the move `o` on a grid of `resolution`.
    pub fn step_length(o: [i32; 3], resolution: f64) -> f64 {
        ((o[0] * o[0] + o[1] * o[1] + o[2] * o[2]) as f64).sqrt() * resolution
    }
}

/// The grid over the continuous box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub dims: usize,
    /// Metres on each axis; `size[2]` is `resolution` in 2D.
    pub size: [f64; 3],
    pub resolution: f64,
    /// Cells on each axis; `shape[2] == 1` in 2D.
    pub shape: [usize; 3],
}

/// Largest grid we agree to build (a 500 x 500 x 100 cube is 25 M cells).
pub const MAX_CELLS: usize = 50_000_000;

impl Grid {
    /// A grid of `dims` (2 or 3) over `[0, size]` with cells of `resolution` metres.
    pub fn new(dims: usize, size: &[f64], resolution: f64) -> Result<Grid, WorldError> {
        if dims != 2 && dims != 3 {
            return Err(WorldError::Dims(dims));
        }
        if size.len() != dims {
            return Err(WorldError::Length {
                key: "size",
                expected: dims,
                got: size.len(),
            });
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(WorldError::NotPositive {
                key: "resolution",
                value: resolution,
            });
        }
        for &s in size {
            if !(s.is_finite() && s > 0.0) {
                return Err(WorldError::NotPositive {
                    key: "size",
                    value: s,
                });
            }
        }
        let mut sz = [resolution; 3];
        let mut shape = [1usize; 3];
        for i in 0..dims {
            sz[i] = size[i];
            let n = (size[i] / resolution - 1e-9).ceil().max(1.0);
            if n > MAX_CELLS as f64 {
                return Err(WorldError::TooLarge {
                    key: "size",
                    cells: usize::MAX,
                });
            }
            shape[i] = n as usize;
        }
        let cells = shape[0]
            .checked_mul(shape[1])
            .and_then(|v| v.checked_mul(shape[2]))
            .unwrap_or(usize::MAX);
        if cells > MAX_CELLS {
            return Err(WorldError::TooLarge { key: "size", cells });
        }
        Ok(Grid {
            dims,
            size: sz,
            resolution,
            shape,
        })
    }

    /// A 2D grid of `nx` x `ny` unit cells.
    pub fn cells2(nx: usize, ny: usize) -> Grid {
        Grid::new(2, &[nx as f64, ny as f64], 1.0).expect("positive sizes")
    }

    /// A 3D grid of `nx` x `ny` x `nz` unit cells.
    pub fn cells3(nx: usize, ny: usize, nz: usize) -> Grid {
        Grid::new(3, &[nx as f64, ny as f64, nz as f64], 1.0).expect("positive sizes")
    }

    /// Total number of cells.
    pub fn len(&self) -> usize {
        self.shape[0] * self.shape[1] * self.shape[2]
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether `c` lies on the grid.
    pub fn contains(&self, c: Cell) -> bool {
        c.x >= 0
            && c.y >= 0
            && c.z >= 0
            && (c.x as usize) < self.shape[0]
            && (c.y as usize) < self.shape[1]
            && (c.z as usize) < self.shape[2]
    }

    /// Flat index of a cell on the grid (x fastest).
    pub fn index(&self, c: Cell) -> usize {
        debug_assert!(self.contains(c));
        (c.x as usize) + self.shape[0] * ((c.y as usize) + self.shape[1] * (c.z as usize))
    }

    /// The cell of a flat index.
    pub fn cell(&self, i: usize) -> Cell {
        let x = i % self.shape[0];
        let y = (i / self.shape[0]) % self.shape[1];
        let z = i / (self.shape[0] * self.shape[1]);
        Cell::new(x as i32, y as i32, z as i32)
    }

    /// Whether a continuous point lies in the map `[0, size]` (z ignored in 2D).
    pub fn contains_point(&self, p: &Point) -> bool {
        (0..self.dims).all(|i| p[i].is_finite() && p[i] >= 0.0 && p[i] <= self.size[i])
    }

    /// Distance from a point inside the map to the map's edge (the nearest face
    /// of its box), m; negative outside.
    pub fn edge_distance(&self, p: &Point) -> f64 {
        (0..self.dims)
            .map(|i| p[i].min(self.size[i] - p[i]))
            .fold(f64::INFINITY, f64::min)
    }

    /// The cell that holds a continuous point, or `None` outside the map.
    pub fn cell_of(&self, p: &Point) -> Option<Cell> {
        if !self.contains_point(p) {
            return None;
        }
        let mut c = [0i32; 3];
        for i in 0..self.dims {
            let k = (p[i] / self.resolution).floor() as i64;
            c[i] = k.clamp(0, self.shape[i] as i64 - 1) as i32;
        }
        Some(Cell::new(c[0], c[1], c[2]))
    }

    /// The centre of a cell in metres.
    pub fn center(&self, c: Cell) -> Point {
        let r = self.resolution;
        let z = if self.dims == 3 {
            (c.z as f64 + 0.5) * r
        } else {
            0.0
        };
        Point::new((c.x as f64 + 0.5) * r, (c.y as f64 + 0.5) * r, z)
    }

    /// Iterator over every cell.
    pub fn cells(&self) -> impl Iterator<Item = Cell> + '_ {
        (0..self.len()).map(move |i| self.cell(i))
    }

    /// The on-grid neighbours of `c` under `conn`, with their action index.
    pub fn neighbours(
        &self,
        c: Cell,
        conn: Connectivity,
    ) -> impl Iterator<Item = (usize, Cell)> + '_ {
        conn.offsets()
            .iter()
            .enumerate()
            .map(move |(a, o)| (a, c.offset(*o)))
            .filter(move |(_, n)| self.contains(*n))
    }

    /// A point from a slice of `dims` numbers (z = 0 in 2D).
    pub fn point(&self, v: &[f64]) -> Result<Point, WorldError> {
        if v.len() != self.dims {
            return Err(WorldError::Length {
                key: "point",
                expected: self.dims,
                got: v.len(),
            });
        }
        Ok(Point::new(
            v[0],
            v[1],
            if self.dims == 3 { v[2] } else { 0.0 },
        ))
    }

    /// The first `dims` coordinates of a point.
    pub fn coords(&self, p: &Point) -> Vec<f64> {
        (0..self.dims).map(|i| p[i]).collect()
    }
}

/// An obstacle shape in metres or cells (ARCHITECTURE "Files").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// One cell by index.
    Cell(Cell),
    /// A circle in 2D, a sphere in 3D.
    Sphere { center: Point, radius: f64 },
    /// An axis-aligned box.
    Box { min: Point, max: Point },
}

impl Shape {
    /// Whether the point lies inside the shape (on the boundary counts as inside).
    pub fn contains(&self, grid: &Grid, p: &Point) -> bool {
        match self {
            Shape::Cell(c) => grid.cell_of(p) == Some(*c),
            Shape::Sphere { center, radius } => {
                let d: f64 = (0..grid.dims).map(|i| (p[i] - center[i]).powi(2)).sum();
                d <= radius * radius
            }
            Shape::Box { min, max } => (0..grid.dims).all(|i| p[i] >= min[i] && p[i] <= max[i]),
        }
    }

    /// The cells this shape makes obstacles: a cell is an obstacle when its centre
    /// lies inside the shape.
    pub fn cells(&self, grid: &Grid) -> Vec<Cell> {
        match self {
            Shape::Cell(c) => {
                if grid.contains(*c) {
                    vec![*c]
                } else {
                    vec![]
                }
            }
            _ => {
                let (lo, hi) = self.bounds(grid);
                let mut out = Vec::new();
                for z in lo.z..=hi.z {
                    for y in lo.y..=hi.y {
                        for x in lo.x..=hi.x {
                            let c = Cell::new(x, y, z);
                            if grid.contains(c) && self.contains(grid, &grid.center(c)) {
                                out.push(c);
                            }
                        }
                    }
                }
                out
            }
        }
    }

    fn bounds(&self, grid: &Grid) -> (Cell, Cell) {
        let (min, max) = match self {
            Shape::Cell(c) => return (*c, *c),
            Shape::Sphere { center, radius } => (
                center - Point::repeat(*radius),
                center + Point::repeat(*radius),
            ),
            Shape::Box { min, max } => (*min, *max),
        };
        let r = grid.resolution;
        let mut lo = [0i32; 3];
        let mut hi = [0i32; 3];
        for i in 0..grid.dims {
            lo[i] = ((min[i] / r).floor() as i64 - 1).clamp(0, grid.shape[i] as i64 - 1) as i32;
            hi[i] = ((max[i] / r).ceil() as i64 + 1).clamp(0, grid.shape[i] as i64 - 1) as i32;
        }
        (
            Cell::new(lo[0], lo[1], lo[2]),
            Cell::new(hi[0], hi[1], hi[2]),
        )
    }
}

/// A grid with obstacle cells, a start and a goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    pub grid: Grid,
    pub connectivity: Connectivity,
    occupied: Vec<bool>,
    pub start: Point,
    pub goal: Point,
}

impl World {
    /// An empty world (no obstacles) with the default connectivity for its dims.
    pub fn new(grid: Grid, start: Point, goal: Point) -> World {
        let n = grid.len();
        World {
            connectivity: Connectivity::default_for(grid.dims),
            grid,
            occupied: vec![false; n],
            start,
            goal,
        }
    }

    /// A world from shapes, checked: start and goal inside the map and free.
    pub fn from_shapes(
        grid: Grid,
        shapes: &[Shape],
        start: Point,
        goal: Point,
    ) -> Result<World, WorldError> {
        let mut w = World::new(grid, start, goal);
        for s in shapes {
            w.add_shape(s);
        }
        w.validate()?;
        Ok(w)
    }

    /// Checks that start and goal are inside the map and not in an obstacle.
    pub fn validate(&self) -> Result<(), WorldError> {
        for (key, p) in [("start", &self.start), ("goal", &self.goal)] {
            match self.grid.cell_of(p) {
                None => {
                    return Err(WorldError::OutsideMap {
                        key,
                        point: self.grid.coords(p),
                        size: self.grid.size[..self.grid.dims].to_vec(),
                    })
                }
                Some(c) if self.is_obstacle(c) => {
                    return Err(WorldError::InsideObstacle {
                        key,
                        point: self.grid.coords(p),
                    })
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Makes every cell of `shape` an obstacle; returns the cells newly blocked.
    pub fn add_shape(&mut self, shape: &Shape) -> Vec<Cell> {
        let mut new = Vec::new();
        for c in shape.cells(&self.grid) {
            if self.set_obstacle(c, true) {
                new.push(c);
            }
        }
        new
    }

    /// Sets a cell's obstacle flag; returns whether it changed. Off-grid cells are ignored.
    pub fn set_obstacle(&mut self, c: Cell, on: bool) -> bool {
        if !self.grid.contains(c) {
            return false;
        }
        let i = self.grid.index(c);
        let changed = self.occupied[i] != on;
        self.occupied[i] = on;
        changed
    }

    /// Whether the cell is an obstacle. Cells off the grid count as obstacles.
    pub fn is_obstacle(&self, c: Cell) -> bool {
        !self.grid.contains(c) || self.occupied[self.grid.index(c)]
    }

    /// Whether the cell is on the grid and free.
    pub fn is_free(&self, c: Cell) -> bool {
        !self.is_obstacle(c)
    }

    /// Whether a continuous point is in the map and in a free cell.
    pub fn is_free_point(&self, p: &Point) -> bool {
        self.grid.cell_of(p).is_some_and(|c| self.is_free(c))
    }

    /// The occupancy flags, one per cell in flat index order.
    pub fn occupancy(&self) -> &[bool] {
        &self.occupied
    }

    /// Every obstacle cell.
    pub fn obstacle_cells(&self) -> Vec<Cell> {
        self.grid
            .cells()
            .filter(|c| self.occupied[self.grid.index(*c)])
            .collect()
    }

    /// Number of obstacle cells.
    pub fn obstacle_count(&self) -> usize {
        self.occupied.iter().filter(|o| **o).count()
    }

    /// Start cell (validated worlds only; clamps otherwise).
    pub fn start_cell(&self) -> Cell {
        self.grid
            .cell_of(&self.start)
            .unwrap_or_else(|| Cell::new(0, 0, 0))
    }

    /// Goal cell (validated worlds only; clamps otherwise).
    pub fn goal_cell(&self) -> Cell {
        self.grid
            .cell_of(&self.goal)
            .unwrap_or_else(|| Cell::new(0, 0, 0))
    }

    /// Free neighbours of `c` under the world's connectivity, with the move's cost in
    /// metres. Diagonal moves are allowed only when they do not cut an obstacle corner.
    pub fn free_neighbours(&self, c: Cell) -> impl Iterator<Item = (Cell, f64)> + '_ {
        let r = self.grid.resolution;
        self.connectivity.offsets().iter().filter_map(move |o| {
            let n = c.offset(*o);
            if !self.is_free(n) || !self.corner_free(c, *o) {
                return None;
            }
            Some((n, Connectivity::step_length(*o, r)))
        })
    }

    /// For a diagonal move, whether every cell it passes beside is free: the cells of
    /// the move's bounding box other than `c` and `c + o` (the usual no-corner-cutting
    /// rule of grid planners). For a diagonal over two axes these are the two
    /// axis-aligned cells it passes between (2D `eight`, the paper's four horizontal
    /// diagonals of section 5); for one over three axes (`twenty_six`) also the three
    /// two-axis cells whose edges it passes. A move's line then keeps half a cell from
    /// every blocked cell, as an axis move does, and the move can be replaced by axis
    /// moves through free cells. Always true for axis moves. Every planner here
    /// ([`World::free_neighbours`], A*, D* Lite, the Q-learners) uses this rule.
    pub fn corner_free(&self, c: Cell, o: [i32; 3]) -> bool {
        corner_offsets(o).all(|a| !self.is_obstacle(c.offset(a)))
    }
}

/// The offsets (from the move's start) of the cells a move `o` passes beside: the
/// cells of its bounding box other than the start and the end. None for an axis move,
/// 2 for a diagonal over two axes, 6 over three. See [`World::corner_free`].
pub fn corner_offsets(o: [i32; 3]) -> impl Iterator<Item = [i32; 3]> {
    let axes: u8 = (0..3).filter(|i| o[*i] != 0).map(|i| 1u8 << i).sum();
    // Every non-empty proper subset of the move's axes.
    (1u8..7)
        .filter(move |m| m & axes == *m && *m != axes)
        .map(move |m| {
            let mut a = [0; 3];
            for (i, v) in a.iter_mut().enumerate() {
                if m & (1 << i) != 0 {
                    *v = o[i];
                }
            }
            a
        })
}

/// Length in metres of a polyline.
pub fn polyline_length(points: &[Point]) -> f64 {
    points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_shape_and_conversions() {
        let g = Grid::new(2, &[20.0, 10.0], 0.5).unwrap();
        assert_eq!(g.shape, [40, 20, 1]);
        assert_eq!(g.len(), 800);
        let c = g.cell_of(&Point::new(3.2, 4.9, 0.0)).unwrap();
        assert_eq!(c, Cell::new2(6, 9));
        assert_eq!(g.center(c), Point::new(3.25, 4.75, 0.0));
        assert_eq!(g.cell(g.index(c)), c);
        // The far edge belongs to the last cell.
        assert_eq!(
            g.cell_of(&Point::new(20.0, 10.0, 0.0)),
            Some(Cell::new2(39, 19))
        );
        assert_eq!(g.cell_of(&Point::new(-0.1, 1.0, 0.0)), None);
        assert_eq!(g.cell_of(&Point::new(f64::NAN, 1.0, 0.0)), None);
    }

    #[test]
    fn grid_rejects_bad_input() {
        assert_eq!(Grid::new(4, &[1.0; 4], 1.0), Err(WorldError::Dims(4)));
        assert!(matches!(
            Grid::new(2, &[1.0, 2.0, 3.0], 1.0),
            Err(WorldError::Length { key: "size", .. })
        ));
        assert!(matches!(
            Grid::new(2, &[1.0, -2.0], 1.0),
            Err(WorldError::NotPositive { key: "size", .. })
        ));
        assert!(matches!(
            Grid::new(2, &[1.0, 2.0], 0.0),
            Err(WorldError::NotPositive {
                key: "resolution",
                ..
            })
        ));
        assert!(matches!(
            Grid::new(3, &[1e6, 1e6, 1e6], 0.01),
            Err(WorldError::TooLarge { .. })
        ));
    }

    #[test]
    fn connectivity_counts() {
        assert_eq!(Connectivity::Four.len(), 4);
        assert_eq!(Connectivity::Eight.len(), 8);
        assert_eq!(Connectivity::Paper10.len(), 10);
        assert_eq!(Connectivity::Six.len(), 6);
        assert_eq!(Connectivity::TwentySix.len(), 26);
        // The paper's 10 actions never change z and x/y at once.
        for o in Connectivity::Paper10.offsets() {
            assert!(o[2] == 0 || (o[0] == 0 && o[1] == 0));
        }
        assert_eq!(Connectivity::default_for(3), Connectivity::Paper10);
        assert!(!Connectivity::Four.fits(3));
    }

    #[test]
    fn shapes_mark_cells_by_centre() {
        let g = Grid::cells2(10, 10);
        let circle = Shape::Sphere {
            center: Point::new(5.0, 5.0, 0.0),
            radius: 1.0,
        };
        let mut cells = circle.cells(&g);
        cells.sort();
        // Centres (4.5,4.5),(5.5,4.5),(4.5,5.5),(5.5,5.5) are 0.707 m away; others > 1.
        assert_eq!(
            cells,
            vec![
                Cell::new2(4, 4),
                Cell::new2(4, 5),
                Cell::new2(5, 4),
                Cell::new2(5, 5)
            ]
        );
        let b = Shape::Box {
            min: Point::new(2.0, 2.0, 0.0),
            max: Point::new(3.0, 8.0, 0.0),
        };
        assert_eq!(b.cells(&g).len(), 6); // x centre 2.5, y centres 2.5..7.5
    }

    #[test]
    fn world_validation_names_the_key() {
        let g = Grid::cells2(10, 10);
        let shapes = [Shape::Cell(Cell::new2(1, 1))];
        let err = World::from_shapes(
            g.clone(),
            &shapes,
            Point::new(1.5, 1.5, 0.0),
            Point::new(8.0, 8.0, 0.0),
        )
        .unwrap_err();
        assert!(matches!(
            err,
            WorldError::InsideObstacle { key: "start", .. }
        ));
        let err = World::from_shapes(
            g,
            &[],
            Point::new(1.5, 1.5, 0.0),
            Point::new(18.0, 8.0, 0.0),
        )
        .unwrap_err();
        assert!(matches!(err, WorldError::OutsideMap { key: "goal", .. }));
    }

    #[test]
    fn neighbours_respect_obstacles_and_corners() {
        let g = Grid::cells2(3, 3);
        let mut w = World::new(g, Point::new(0.5, 0.5, 0.0), Point::new(2.5, 2.5, 0.0));
        w.connectivity = Connectivity::Eight;
        w.set_obstacle(Cell::new2(1, 0), true);
        let n: Vec<Cell> = w
            .free_neighbours(Cell::new2(0, 0))
            .map(|(c, _)| c)
            .collect();
        // (1,0) blocked; the diagonal (1,1) would cut the corner of (1,0).
        assert_eq!(n, vec![Cell::new2(0, 1)]);
        assert_eq!(w.obstacle_count(), 1);
        assert!(w.is_obstacle(Cell::new2(-1, 0)));
    }

    #[test]
    fn corner_offsets_are_the_bounding_box_cells() {
        assert_eq!(corner_offsets([1, 0, 0]).count(), 0);
        let two: Vec<[i32; 3]> = corner_offsets([1, -1, 0]).collect();
        assert_eq!(two, vec![[1, 0, 0], [0, -1, 0]]);
        let mut three: Vec<[i32; 3]> = corner_offsets([-1, 1, 1]).collect();
        three.sort();
        assert_eq!(
            three,
            vec![
                [-1, 0, 0],
                [-1, 0, 1],
                [-1, 1, 0],
                [0, 0, 1],
                [0, 1, 0],
                [0, 1, 1]
            ]
        );
    }

    #[test]
    fn eight_drops_a_diagonal_past_a_blocked_side_cell() {
        let g = Grid::cells2(3, 3);
        let mut w = World::new(g, Point::new(0.5, 0.5, 0.0), Point::new(2.5, 2.5, 0.0));
        w.connectivity = Connectivity::Eight;
        let c = Cell::new2(1, 1);
        assert_eq!(w.free_neighbours(c).count(), 8);
        // (2, 1) blocked: the diagonals (2, 2) and (2, 0) pass beside it.
        w.set_obstacle(Cell::new2(2, 1), true);
        let n: Vec<Cell> = w.free_neighbours(c).map(|(c, _)| c).collect();
        assert_eq!(n.len(), 5);
        assert!(!n.contains(&Cell::new2(2, 2)) && !n.contains(&Cell::new2(2, 0)));
        assert!(n.contains(&Cell::new2(0, 2)) && n.contains(&Cell::new2(0, 0)));
        assert!(!w.corner_free(c, [1, 1, 0]) && w.corner_free(c, [-1, 1, 0]));
    }

    #[test]
    fn paper10_drops_a_diagonal_past_a_blocked_side_cell() {
        let g = Grid::cells3(3, 3, 3);
        let mut w = World::new(g, Point::new(0.5, 0.5, 0.5), Point::new(2.5, 2.5, 2.5));
        assert_eq!(w.connectivity, Connectivity::Paper10);
        let c = Cell::new(1, 1, 1);
        assert_eq!(w.free_neighbours(c).count(), 10);
        // Block the left cell (y + 1): left-forward and left-backward pass beside it,
        // and left itself is gone: 7 moves remain.
        w.set_obstacle(Cell::new(1, 2, 1), true);
        let n: Vec<Cell> = w.free_neighbours(c).map(|(c, _)| c).collect();
        assert_eq!(n.len(), 7);
        assert!(!n.contains(&Cell::new(2, 2, 1)) && !n.contains(&Cell::new(0, 2, 1)));
        // A cell above or below the plane does not bar a horizontal diagonal.
        let mut w2 = World::new(
            Grid::cells3(3, 3, 3),
            Point::new(0.5, 0.5, 0.5),
            Point::new(2.5, 2.5, 2.5),
        );
        w2.set_obstacle(Cell::new(2, 1, 2), true);
        assert!(w2.free_neighbours(c).any(|(n, _)| n == Cell::new(2, 2, 1)));
    }

    #[test]
    fn twenty_six_checks_the_edge_cells_too() {
        let g = Grid::cells3(3, 3, 3);
        let mut w = World::new(g, Point::new(0.5, 0.5, 0.5), Point::new(2.5, 2.5, 2.5));
        w.connectivity = Connectivity::TwentySix;
        let c = Cell::new(1, 1, 1);
        assert_eq!(w.free_neighbours(c).count(), 26);
        // (2, 2, 1) is beside (passes its edge) only the (1, 1, +-1) and (1, 1, 0) moves.
        w.set_obstacle(Cell::new(2, 2, 1), true);
        let n: Vec<Cell> = w.free_neighbours(c).map(|(c, _)| c).collect();
        assert_eq!(n.len(), 23);
        assert!(!n.contains(&Cell::new(2, 2, 2)) && !n.contains(&Cell::new(2, 2, 0)));
        assert!(n.contains(&Cell::new(2, 1, 2)));
    }

    #[test]
    fn three_d_world() {
        let g = Grid::cells3(10, 10, 10);
        let w = World::new(g, Point::new(0.5, 0.5, 0.5), Point::new(9.5, 9.5, 9.5));
        assert_eq!(w.connectivity, Connectivity::Paper10);
        assert_eq!(w.free_neighbours(Cell::new(5, 5, 5)).count(), 10);
        assert_eq!(w.grid.center(Cell::new(0, 0, 9)).z, 9.5);
    }
}
