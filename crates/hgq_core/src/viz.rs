//! Plain geometry the planning nodes publish, as pure functions returning plain
//! numbers: block borders and boxes (`/hgq/blocks`), the block route as block
//! centres and back (`/hgq/block_route`), the Q field as a 0..100 grid
//! (`/hgq/q_field`), and the heading command that turns the vehicle towards its
//! velocity (`/auv/cmd_vel`). The nodes only wrap these numbers into messages.

use crate::blocks::{Block, BlockGrid};
use crate::world::{Grid, Point};
use nalgebra::Vector3;

/// The lines between blocks and around the map, as segments (start, end) in
/// metres. In 2D the lines lie at z = 0: one line per block boundary along each
/// axis, each spanning the whole map. In 3D the twelve edges of every block box
/// (shared edges appear more than once; a viewer does not mind).
pub fn block_border_segments(blocks: &BlockGrid) -> Vec<(Point, Point)> {
    let g = &blocks.grid;
    let mut out = Vec::new();
    if g.dims == 2 {
        let xs = boundaries(blocks, 0);
        let ys = boundaries(blocks, 1);
        let (x_max, y_max) = (g.size[0], g.size[1]);
        for &x in &xs {
            out.push((Point::new(x, 0.0, 0.0), Point::new(x, y_max, 0.0)));
        }
        for &y in &ys {
            out.push((Point::new(0.0, y, 0.0), Point::new(x_max, y, 0.0)));
        }
        return out;
    }
    for b in blocks.blocks() {
        let (lo, hi) = block_bounds(blocks, b);
        let corner = |i: usize| {
            Point::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        };
        for i in 0..8usize {
            for bit in [1usize, 2, 4] {
                if i & bit == 0 {
                    out.push((corner(i), corner(i | bit)));
                }
            }
        }
    }
    out
}

/// Metre positions of the block boundaries along `axis`, including 0 and the
/// map's size.
fn boundaries(blocks: &BlockGrid, axis: usize) -> Vec<f64> {
    let g = &blocks.grid;
    let mut v = vec![0.0];
    for k in 0..blocks.counts[axis] {
        let mut b = [0i32; 3];
        b[axis] = k as i32;
        let (_, hi) = blocks.cell_range(Block::new(b[0], b[1], b[2]));
        let h = [hi.x, hi.y, hi.z][axis];
        v.push(((h + 1) as f64 * g.resolution).min(g.size[axis]));
    }
    v
}

/// The lower and upper corner of a block in metres (2D: z from 0 to 0).
pub fn block_bounds(blocks: &BlockGrid, b: Block) -> (Point, Point) {
    let g = &blocks.grid;
    let (lo, hi) = blocks.cell_range(b);
    let r = g.resolution;
    let up = |i: i32, axis: usize| ((i + 1) as f64 * r).min(g.size[axis]);
    if g.dims == 2 {
        (
            Point::new(lo.x as f64 * r, lo.y as f64 * r, 0.0),
            Point::new(up(hi.x, 0), up(hi.y, 1), 0.0),
        )
    } else {
        (
            Point::new(lo.x as f64 * r, lo.y as f64 * r, lo.z as f64 * r),
            Point::new(up(hi.x, 0), up(hi.y, 1), up(hi.z, 2)),
        )
    }
}

/// Centre and size of a block's box, for a cube marker. In 2D the box is
/// `thickness_2d` m thick and centred on z = 0.
pub fn block_box(blocks: &BlockGrid, b: Block, thickness_2d: f64) -> (Point, Vector3<f64>) {
    let (lo, hi) = block_bounds(blocks, b);
    let mut size = hi - lo;
    if blocks.grid.dims == 2 {
        size.z = thickness_2d;
    }
    ((lo + hi) / 2.0, size)
}

/// The route as block centres in metres (what `/hgq/block_route` carries).
pub fn route_centres(blocks: &BlockGrid, route: &[Block]) -> Vec<Point> {
    route.iter().map(|b| blocks.center(*b)).collect()
}

/// A 2D slice of a scalar field on the grid, scaled to 0..=100 (`-1` where the
/// field is not finite), row-major from cell (0, 0) with x fastest, as
/// `nav_msgs/OccupancyGrid` wants.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldSlice {
    pub width: usize,
    pub height: usize,
    pub resolution: f64,
    /// z of the slice, m (0 in 2D).
    pub z: f64,
    /// Field value that maps to 0 and to 100.
    pub min: f64,
    pub max: f64,
    pub data: Vec<i8>,
}

/// Samples `field` at every cell centre of the slice of `grid` holding depth
/// `z` (ignored in 2D; clamped into the map in 3D) and scales linearly so the
/// smallest finite value is 0 and the largest 100 (all 50 when flat).
pub fn field_slice(grid: &Grid, z: f64, field: impl Fn(&Point) -> f64) -> FieldSlice {
    let (w, h) = (grid.shape[0], grid.shape[1]);
    let zc = if grid.dims == 3 {
        let k = if z.is_finite() {
            (z / grid.resolution).floor() as i64
        } else {
            0
        };
        let k = k.clamp(0, grid.shape[2] as i64 - 1);
        (k as f64 + 0.5) * grid.resolution
    } else {
        0.0
    };
    let mut values = Vec::with_capacity(w * h);
    for j in 0..h {
        for i in 0..w {
            let p = Point::new(
                (i as f64 + 0.5) * grid.resolution,
                (j as f64 + 0.5) * grid.resolution,
                zc,
            );
            values.push(field(&p));
        }
    }
    let (min, max) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let data = values
        .iter()
        .map(|&v| {
            if !v.is_finite() {
                -1
            } else if max - min <= f64::EPSILON * max.abs().max(1.0) {
                50
            } else {
                (((v - min) / (max - min)) * 100.0)
                    .round()
                    .clamp(0.0, 100.0) as i8
            }
        })
        .collect();
    FieldSlice {
        width: w,
        height: h,
        resolution: grid.resolution,
        z: zc,
        min,
        max,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bg2() -> BlockGrid {
        BlockGrid::new(&Grid::cells2(20, 20), &[3, 3]).unwrap()
    }

    #[test]
    fn borders_2d_span_the_map() {
        let segs = block_border_segments(&bg2());
        // 4 vertical + 4 horizontal lines (two inner per axis plus the map's edges).
        assert_eq!(segs.len(), 8);
        let xs: Vec<f64> = segs.iter().take(4).map(|s| s.0.x).collect();
        assert_eq!(xs, vec![0.0, 7.0, 14.0, 20.0]);
        for (a, b) in &segs {
            assert!(a.z == 0.0 && b.z == 0.0);
            assert!(((a - b).norm() - 20.0).abs() < 1e-12);
        }
    }

    #[test]
    fn borders_3d_are_box_edges() {
        let bg = BlockGrid::new(&Grid::cells3(10, 10, 10), &[2, 2, 2]).unwrap();
        let segs = block_border_segments(&bg);
        assert_eq!(segs.len(), 8 * 12);
        for (a, b) in &segs {
            assert!(((a - b).norm() - 5.0).abs() < 1e-12);
        }
    }

    #[test]
    fn block_boxes_tile_the_map() {
        let bg = bg2();
        let (c, s) = block_box(&bg, Block::new(0, 0, 0), 0.1);
        assert_eq!(c, Point::new(3.5, 3.5, 0.0));
        assert_eq!(s, Vector3::new(7.0, 7.0, 0.1));
        let (c, s) = block_box(&bg, Block::new(2, 1, 0), 0.1);
        assert_eq!(c, Point::new(17.0, 10.5, 0.0));
        assert_eq!(s, Vector3::new(6.0, 7.0, 0.1));
    }

    #[test]
    fn field_slice_scales_to_0_100() {
        let g = Grid::cells2(4, 3);
        let s = field_slice(&g, 0.0, |p| p.x + 10.0 * p.y);
        assert_eq!((s.width, s.height, s.data.len()), (4, 3, 12));
        assert_eq!(s.data[0], 0);
        assert_eq!(s.data[11], 100);
        assert_eq!((s.min, s.max), (0.5 + 5.0, 3.5 + 25.0));
        // x fastest: cell (1, 0) is index 1 and below cell (0, 1).
        assert!(s.data[1] < s.data[4]);
        let flat = field_slice(&g, 0.0, |_| 3.0);
        assert!(flat.data.iter().all(|&v| v == 50));
        let holes = field_slice(&g, 0.0, |p| if p.x < 1.0 { f64::NAN } else { p.x });
        assert_eq!(holes.data[0], -1);
        assert_eq!(holes.data[1], 0);
        assert_eq!(holes.data[3], 100);
    }

    #[test]
    fn field_slice_3d_takes_the_depth_slice() {
        let g = Grid::cells3(3, 3, 4);
        let s = field_slice(&g, 2.7, |p| p.z);
        assert_eq!(s.z, 2.5);
        assert!(s.data.iter().all(|&v| v == 50));
        assert_eq!(field_slice(&g, 99.0, |p| p.z).z, 3.5);
        assert_eq!(field_slice(&g, f64::NAN, |p| p.z).z, 0.5);
    }
}
