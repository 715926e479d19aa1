//! Block geometry of the upper level (paper 3.1: "Q-learning method is used to
//! divide the environment to multiple blocks"; section 4: 3 x 3 blocks).
//!
//! The map's cells are split into `counts[0] x counts[1] (x counts[2])` blocks.
//! Cell `i` on an axis with `n` cells and `k` blocks belongs to block
//! `floor(i * k / n)`, so block sizes differ by at most one cell.

use crate::world::{Cell, Grid, Point};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Largest block side, in cells, that [`default_counts`] aims for on a 2D map:
/// a block of at most 16 x 16 = 256 cells.
pub const DEFAULT_MAX_SIDE_2D: usize = 16;
/// Largest block side, in cells, that [`default_counts`] aims for on a 3D map:
/// a block of at most 8 x 8 x 8 = 512 cells (twice the 2D block's cells, with the
/// paper's 10 actions per cell instead of 4).
pub const DEFAULT_MAX_SIDE_3D: usize = 8;

/// The bounded number of upper-level blocks per axis for a map of
/// `cells_per_axis` cells (one entry per axis, 2 or 3 entries): the split of
/// Fig. 1's experiment at scale (`hgq bench`'s convergence series). The planner's
/// own default is [`planner_counts`].
///
/// Paper 3.1: "the time convergence ... depends on number of blocks in upper
/// level. Increasing the number of blocks in upper level results in decreasing
/// the time convergence"; section 4 splits its 20 x 20 world into 3 x 3 blocks.
/// The rule keeps that split on small maps and adds blocks as the map grows, so
/// each block holds a bounded number of cells:
///
/// `k = max(clamp(n / 2, 1, 3), ceil(n / max_side))` on an axis of `n` cells, with
/// `max_side` = [`DEFAULT_MAX_SIDE_2D`] (16) in 2D and [`DEFAULT_MAX_SIDE_3D`] (8)
/// in 3D (and for any other number of axes).
///
/// The first term is the earlier default (the paper's 3 per axis, fewer on an
/// axis of under 6 cells so each block keeps at least 2 cells); it alone decides
/// up to 48 cells per axis in 2D and 24 in 3D, so the paper's maps keep their
/// blocks. Beyond, a block has at most `max_side` cells per axis (e.g. 50 -> 4,
/// 100 -> 7, 200 -> 13, 500 -> 32 blocks in 2D). Every count fits
/// [`BlockGrid::new`]: at least 1, and at least 2 cells per block when above 1.
/// An axis of 0 cells gets 1 block (the grid itself rejects it).
pub fn default_counts(cells_per_axis: &[usize]) -> Vec<usize> {
    let max_side = if cells_per_axis.len() == 2 {
        DEFAULT_MAX_SIDE_2D
    } else {
        DEFAULT_MAX_SIDE_3D
    };
    cells_per_axis
        .iter()
        .map(|&n| (n / 2).clamp(1, 3).max(n.div_ceil(max_side)))
        .collect()
}

/// The planner's split when a site gives no `blocks`: the paper's 3 per axis
/// (section 4), fewer on an axis of under 6 cells so each block keeps at least 2.
/// The bounded split of [`default_counts`] is what Fig. 1's experiment needs to
/// converge at scale; on the planner it lengthens paths (200 x 200: best / A*
/// 1.04-1.18 against 1.007-1.048 on 3 x 3, docs/bench.md), so the planner keeps
/// this one until short legs join better (issue 13, item 4).
pub fn planner_counts(cells_per_axis: &[usize]) -> Vec<usize> {
    cells_per_axis
        .iter()
        .map(|&n| (n / 2).clamp(1, 3))
        .collect()
}

/// Blocks per axis of the paper's split (section 4: "The environment is divided
/// to 3*3 blocks"). A split with at most this many blocks on every axis is
/// "paper-sized" ([`BlockGrid::is_paper_sized`]); some defaults of the upper and
/// lower levels differ beyond it, so the paper's experiments run as before.
pub const PAPER_BLOCKS_PER_AXIS: usize = 3;

/// A block index triple; `z == 0` in 2D.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Block {
    pub x: i32,
    pub y: i32,
    pub z: i32,
}

impl Block {
    pub const fn new(x: i32, y: i32, z: i32) -> Self {
        Block { x, y, z }
    }
    /// Whether two blocks share a face (one step along one axis).
    pub fn is_adjacent(self, o: Block) -> bool {
        (self.x - o.x).abs() + (self.y - o.y).abs() + (self.z - o.z).abs() == 1
    }
}

/// Errors from splitting a map into blocks.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BlockError {
    #[error("blocks: expected {expected} entries, got {got}")]
    Length { expected: usize, got: usize },
    #[error("blocks: axis {axis} has {blocks} blocks but only {cells} cells; each block needs at least 2 cells")]
    TooMany {
        axis: usize,
        blocks: usize,
        cells: usize,
    },
    #[error("blocks: axis {axis} needs at least one block")]
    Zero { axis: usize },
}

/// The split of a grid into blocks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockGrid {
    pub grid: Grid,
    /// Blocks per axis; `counts[2] == 1` in 2D.
    pub counts: [usize; 3],
}

const FACE2: [[i32; 3]; 4] = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]];
const FACE3: [[i32; 3]; 6] = [
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
];

impl BlockGrid {
    /// Splits `grid` into `counts` blocks per axis (`counts.len() == grid.dims`).
    /// Each block must hold at least 2 cells per axis, or the split is not sensible.
    pub fn new(grid: &Grid, counts: &[usize]) -> Result<BlockGrid, BlockError> {
        if counts.len() != grid.dims {
            return Err(BlockError::Length {
                expected: grid.dims,
                got: counts.len(),
            });
        }
        let mut c = [1usize; 3];
        for (axis, &k) in counts.iter().enumerate() {
            if k == 0 {
                return Err(BlockError::Zero { axis });
            }
            if k > 1 && grid.shape[axis] < 2 * k {
                return Err(BlockError::TooMany {
                    axis,
                    blocks: k,
                    cells: grid.shape[axis],
                });
            }
            c[axis] = k;
        }
        Ok(BlockGrid {
            grid: grid.clone(),
            counts: c,
        })
    }

    /// Whether no axis has more than [`PAPER_BLOCKS_PER_AXIS`] blocks (the paper's
    /// 3 x 3 and anything coarser).
    pub fn is_paper_sized(&self) -> bool {
        self.counts.iter().all(|k| *k <= PAPER_BLOCKS_PER_AXIS)
    }

    /// Number of blocks.
    pub fn len(&self) -> usize {
        self.counts[0] * self.counts[1] * self.counts[2]
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether `b` is a block of this split.
    pub fn contains(&self, b: Block) -> bool {
        b.x >= 0
            && b.y >= 0
            && b.z >= 0
            && (b.x as usize) < self.counts[0]
            && (b.y as usize) < self.counts[1]
            && (b.z as usize) < self.counts[2]
    }

    /// Flat index of a block (x fastest).
    pub fn index(&self, b: Block) -> usize {
        (b.x as usize) + self.counts[0] * ((b.y as usize) + self.counts[1] * (b.z as usize))
    }

    /// The block of a flat index.
    pub fn block(&self, i: usize) -> Block {
        let x = i % self.counts[0];
        let y = (i / self.counts[0]) % self.counts[1];
        let z = i / (self.counts[0] * self.counts[1]);
        Block::new(x as i32, y as i32, z as i32)
    }

    /// Every block.
    pub fn blocks(&self) -> impl Iterator<Item = Block> + '_ {
        (0..self.len()).map(move |i| self.block(i))
    }

    fn axis_block(&self, axis: usize, i: i32) -> i32 {
        ((i as usize * self.counts[axis]) / self.grid.shape[axis]) as i32
    }

    /// The block that holds a cell.
    pub fn block_of(&self, c: Cell) -> Block {
        Block::new(
            self.axis_block(0, c.x),
            self.axis_block(1, c.y),
            self.axis_block(2, c.z),
        )
    }

    /// The block that holds a point, or `None` outside the map.
    pub fn block_of_point(&self, p: &Point) -> Option<Block> {
        self.grid.cell_of(p).map(|c| self.block_of(c))
    }

    fn axis_range(&self, axis: usize, b: i32) -> (i32, i32) {
        let n = self.grid.shape[axis];
        let k = self.counts[axis];
        // First cell i with floor(i*k/n) >= b is ceil(b*n/k).
        let lo = (b as usize * n).div_ceil(k);
        let hi = ((b as usize + 1) * n).div_ceil(k) - 1;
        (lo as i32, hi as i32)
    }

    /// The first and last cell (inclusive) of a block.
    pub fn cell_range(&self, b: Block) -> (Cell, Cell) {
        let (x0, x1) = self.axis_range(0, b.x);
        let (y0, y1) = self.axis_range(1, b.y);
        let (z0, z1) = self.axis_range(2, b.z);
        (Cell::new(x0, y0, z0), Cell::new(x1, y1, z1))
    }

    /// Every cell of a block.
    pub fn cells_of(&self, b: Block) -> impl Iterator<Item = Cell> {
        let (lo, hi) = self.cell_range(b);
        (lo.z..=hi.z).flat_map(move |z| {
            (lo.y..=hi.y).flat_map(move |y| (lo.x..=hi.x).map(move |x| Cell::new(x, y, z)))
        })
    }

    /// The centre of a block in metres.
    pub fn center(&self, b: Block) -> Point {
        let (lo, hi) = self.cell_range(b);
        (self.grid.center(lo) + self.grid.center(hi)) / 2.0
    }

    /// Face neighbours of a block (the upper level's actions: 4 in 2D, 6 in 3D).
    pub fn neighbours(&self, b: Block) -> impl Iterator<Item = Block> + '_ {
        let offs: &[[i32; 3]] = if self.grid.dims == 3 { &FACE3 } else { &FACE2 };
        offs.iter()
            .map(move |o| Block::new(b.x + o[0], b.y + o[1], b.z + o[2]))
            .filter(move |n| self.contains(*n))
    }

    /// Number of upper-level actions (4 in 2D, 6 in 3D).
    pub fn action_count(&self) -> usize {
        if self.grid.dims == 3 {
            6
        } else {
            4
        }
    }

    /// The block reached by action `a` from `b`, if it exists.
    pub fn step(&self, b: Block, a: usize) -> Option<Block> {
        let offs: &[[i32; 3]] = if self.grid.dims == 3 { &FACE3 } else { &FACE2 };
        let o = offs.get(a)?;
        let n = Block::new(b.x + o[0], b.y + o[1], b.z + o[2]);
        self.contains(n).then_some(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_split_is_even_enough() {
        let g = Grid::cells2(20, 20);
        let bg = BlockGrid::new(&g, &[3, 3]).unwrap();
        assert_eq!(bg.len(), 9);
        let sizes: Vec<i32> = (0..3)
            .map(|b| {
                let (lo, hi) = bg.cell_range(Block::new(b, 0, 0));
                hi.x - lo.x + 1
            })
            .collect();
        assert_eq!(sizes.iter().sum::<i32>(), 20);
        assert!(sizes.iter().all(|s| *s == 6 || *s == 7));
        // Every cell's block range contains it.
        for c in g.cells() {
            let b = bg.block_of(c);
            let (lo, hi) = bg.cell_range(b);
            assert!(
                lo.x <= c.x && c.x <= hi.x && lo.y <= c.y && c.y <= hi.y,
                "{c:?}"
            );
        }
        assert_eq!(bg.block_of(Cell::new2(15, 15)), Block::new(2, 2, 0));
        assert!(bg.is_paper_sized());
        assert!(!BlockGrid::new(&g, &[4, 3]).unwrap().is_paper_sized());
        assert!(BlockGrid::new(&g, &[1, 2]).unwrap().is_paper_sized());
        assert_eq!(bg.cells_of(Block::new(1, 1, 0)).count(), 49);
    }

    #[test]
    fn default_counts_keep_small_maps_and_bound_big_blocks() {
        // The earlier rule on small maps: the paper's 20 x 20 -> 3 x 3, fewer on
        // axes of under 6 cells.
        assert_eq!(default_counts(&[20, 20]), vec![3, 3]);
        assert_eq!(default_counts(&[10, 10, 10]), vec![3, 3, 3]);
        assert_eq!(default_counts(&[1, 3, 5]), vec![1, 1, 2]);
        assert_eq!(default_counts(&[0, 2]), vec![1, 1]);
        assert_eq!(default_counts(&[48, 48]), vec![3, 3]);
        assert_eq!(default_counts(&[24, 24, 24]), vec![3, 3, 3]);
        // Bigger maps: at most 16 (2D) / 8 (3D) cells per block side.
        assert_eq!(default_counts(&[49, 49]), vec![4, 4]);
        assert_eq!(default_counts(&[50, 100]), vec![4, 7]);
        assert_eq!(default_counts(&[200, 200]), vec![13, 13]);
        assert_eq!(default_counts(&[500, 500]), vec![32, 32]);
        assert_eq!(default_counts(&[25, 25, 25]), vec![4, 4, 4]);
        assert_eq!(default_counts(&[50, 50, 50]), vec![7, 7, 7]);
        assert_eq!(default_counts(&[200, 200, 10]), vec![25, 25, 3]);
        for dims in [2usize, 3] {
            let max_side = if dims == 2 { 16 } else { 8 };
            for n in 1..300usize {
                let k = default_counts(&vec![n; dims]);
                assert_eq!(k.len(), dims);
                let old = (n / 2).clamp(1, 3);
                assert!(k[0] >= old, "{dims}D {n}: {k:?} below the earlier rule");
                assert!(k.iter().all(|c| *c == k[0]));
                let g = if dims == 2 {
                    Grid::cells2(n, n)
                } else {
                    Grid::cells3(n, n, n)
                };
                let bg = BlockGrid::new(&g, &k).expect("default counts fit the grid");
                let (lo, hi) = bg.cell_range(Block::new(0, 0, 0));
                let side = (hi.x - lo.x + 1) as usize;
                // Where the earlier rule's blocks already fit, nothing changes;
                // elsewhere the block side stays within the bound.
                if n.div_ceil(old) <= max_side {
                    assert_eq!(k[0], old, "{dims}D {n}");
                } else {
                    assert!(side <= max_side, "{dims}D {n}: side {side}");
                    // ... and no more blocks than the bound needs.
                    assert!(n.div_ceil(k[0] - 1) > max_side, "{dims}D {n}: {k:?}");
                }
            }
        }
    }

    #[test]
    fn bad_splits_are_errors() {
        let g = Grid::cells2(5, 5);
        assert_eq!(
            BlockGrid::new(&g, &[3]),
            Err(BlockError::Length {
                expected: 2,
                got: 1
            })
        );
        assert_eq!(
            BlockGrid::new(&g, &[0, 1]),
            Err(BlockError::Zero { axis: 0 })
        );
        assert_eq!(
            BlockGrid::new(&g, &[3, 1]),
            Err(BlockError::TooMany {
                axis: 0,
                blocks: 3,
                cells: 5
            })
        );
    }

    #[test]
    fn neighbours_and_steps_3d() {
        let g = Grid::cells3(10, 10, 10);
        let bg = BlockGrid::new(&g, &[2, 2, 2]).unwrap();
        let b = Block::new(0, 0, 0);
        assert_eq!(bg.neighbours(b).count(), 3);
        assert_eq!(bg.action_count(), 6);
        assert_eq!(bg.step(b, 4), Some(Block::new(0, 0, 1)));
        assert_eq!(bg.step(b, 1), None);
        assert!(b.is_adjacent(Block::new(0, 1, 0)));
        assert!(!b.is_adjacent(Block::new(1, 1, 0)));
        assert_eq!(bg.center(Block::new(1, 1, 1)), Point::new(7.5, 7.5, 7.5));
    }
}
