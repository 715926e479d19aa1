//! Clearance geometry on the known map, for following a grid path with a vehicle of
//! non-zero size: the distance from a straight segment to the known obstacle cells,
//! and string-pulling (line-of-sight shortcutting) of a path's samples that never
//! brings a shortcut closer to a known obstacle than a required clearance.
//!
//! Why: the lower level's paths are chains of cell centres (4-connected in 2D), so
//! they turn by 90 degrees at every step of a staircase. A path follower that rounds
//! those corners (any LOS law with a lookahead does) cuts the inside of the corner,
//! and next to an obstacle's corner that is a collision. Shortcutting the staircase
//! only where the straight line keeps its clearance, and limiting the follower's aim
//! point the same way ([`crate::guidance::LosGuidance::command_with`]), keeps the
//! followed line at least `clearance` from every known obstacle cell.
//!
//! An obstacle cell is a solid axis-aligned box of `resolution` metres (as in
//! `hgq_sim::collision`); the map's edge is not a wall.

use crate::grid_search::reachable;
use crate::world::{Cell, Point, World};

/// Distance from `p` to the box of cell `c` (0 inside), over the world's dims.
pub fn point_box_distance(world: &World, c: Cell, p: &Point) -> f64 {
    let g = &world.grid;
    let r = g.resolution;
    let idx = [c.x, c.y, c.z];
    let mut d2 = 0.0;
    for i in 0..g.dims {
        let lo = idx[i] as f64 * r;
        let hi = lo + r;
        let e = if p[i] < lo {
            lo - p[i]
        } else if p[i] > hi {
            p[i] - hi
        } else {
            0.0
        };
        d2 += e * e;
    }
    d2.sqrt()
}

/// Distance from the segment `a -> b` to the box of cell `c`. The distance from a
/// point moving linearly to a convex set is convex in the parameter, so a golden
/// section search finds the minimum (to about 1e-9 of the segment's length).
pub fn segment_box_distance(world: &World, c: Cell, a: &Point, b: &Point) -> f64 {
    let f = |t: f64| point_box_distance(world, c, &(a + (b - a) * t));
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let phi = 0.618_033_988_749_895;
    let mut x1 = hi - phi * (hi - lo);
    let mut x2 = lo + phi * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..48 {
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - phi * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + phi * (hi - lo);
            f2 = f(x2);
        }
        if f1 == 0.0 || f2 == 0.0 {
            return 0.0;
        }
    }
    f(0.0).min(f(1.0)).min(f1).min(f2)
}

/// The smallest distance from the segment `a -> b` to a known obstacle cell of
/// `world`, looking no farther than `max_m`: returns `min(clearance, max_m)`.
/// Non-finite input gives 0.
pub fn segment_clearance(world: &World, a: &Point, b: &Point, max_m: f64) -> f64 {
    if !(a.iter().chain(b.iter()).all(|v| v.is_finite()) && max_m.is_finite()) {
        return 0.0;
    }
    let g = &world.grid;
    let r = g.resolution;
    let mut lo = [0i32; 3];
    let mut hi = [0i32; 3];
    for i in 0..g.dims {
        let (mn, mx) = (a[i].min(b[i]) - max_m, a[i].max(b[i]) + max_m);
        lo[i] = ((mn / r).floor() as i64).clamp(0, g.shape[i] as i64 - 1) as i32;
        hi[i] = ((mx / r).floor() as i64).clamp(0, g.shape[i] as i64 - 1) as i32;
    }
    let mut best = max_m;
    for z in lo[2]..=hi[2] {
        for y in lo[1]..=hi[1] {
            for x in lo[0]..=hi[0] {
                let c = Cell::new(x, y, z);
                if !world.is_obstacle(c) {
                    continue;
                }
                best = best.min(segment_box_distance(world, c, a, b));
                if best <= 0.0 {
                    return 0.0;
                }
            }
        }
    }
    best
}

/// Whether the segment `a -> b` keeps at least `clearance` m from every known
/// obstacle cell (1e-9 m of rounding allowed, so a line along cell centres next to
/// a wall passes a clearance of half a cell).
pub fn segment_is_clear(world: &World, a: &Point, b: &Point, clearance: f64) -> bool {
    segment_clearance(world, a, b, clearance) >= clearance - 1e-9
}

/// String-pulls `samples`: from each kept point, the farthest following sample that
/// can be reached in a straight line keeping `clearance` from the known obstacles
/// (extending one sample at a time, so it never shortcuts past a sample it could not
/// see) becomes the next kept point. Consecutive samples are always kept connected,
/// so the result is never worse than the input; first and last points are kept.
pub fn string_pull(world: &World, samples: &[Point], clearance: f64) -> Vec<Point> {
    if samples.len() <= 2 {
        return samples.to_vec();
    }
    let mut out = vec![samples[0]];
    let mut i = 0;
    while i + 1 < samples.len() {
        let mut j = i + 1;
        while j + 1 < samples.len()
            && segment_is_clear(world, &samples[i], &samples[j + 1], clearance)
        {
            j += 1;
        }
        out.push(samples[j]);
        i = j;
    }
    out
}

/// Moves each interior sample of `samples` away from the known obstacles, towards
/// `desired` m of clearance, by at most `max_shift` m: steps of a tenth of a cell
/// up the gradient of the sample's clearance (its distance to the nearest known
/// obstacle cell, capped at `desired`), each accepted only when it raises that
/// clearance and leaves the segments to both neighbours at least as clear as the
/// input's were. A sample between two obstacles
/// stops where they are equally near; a sample with `desired` already stays put.
/// First and last samples never move, no sample is moved nearer to the map's
/// edge than half a cell (or than it was), and the result is never less clear
/// than the input, point by point and segment by segment.
///
/// Why: the lower level's paths (eq. 9's greedy policy on cells) run along cell
/// centres, half a cell from an obstacle they pass. For a vehicle of radius `r`
/// that leaves `0.5 * resolution - r` for odometry drift and tracking error (0.2 m
/// for hgq_sim's vehicle on the paper's grid), which an INS drifting at
/// 0.02 m/sqrt(s) uses up within a minute. Open water beside the path is free
/// margin: this uses it.
pub fn keep_clear(world: &World, samples: &[Point], desired: f64, max_shift: f64) -> Vec<Point> {
    let mut out = samples.to_vec();
    if samples.len() <= 2 || !(desired > 0.0 && max_shift > 0.0) {
        return out;
    }
    for k in 1..samples.len() - 1 {
        out[k] = push_clear(
            world,
            &out[k - 1],
            &samples[k - 1],
            &samples[k],
            Some(&samples[k + 1]),
            desired,
            max_shift,
        );
    }
    out
}

/// Moves the last sample of `line` (the goal's cell centre) like
/// [`keep_clear`] moves an interior one: up its clearance's gradient towards
/// `desired` m, by at most `max_shift` m, never leaving the last segment less
/// clear than it was nor the sample nearer the map's edge than half a cell.
/// Returns the moved point (the sample itself when it is clear already, or for
/// a line of fewer than two samples).
///
/// Why: a goal half a cell from an obstacle (paper_2d's goal beside its third
/// new obstacle, Fig. 2.e) leaves the vehicle `0.5 * resolution - r` of margin
/// on the whole approach, and the goal counts as reached anywhere within the
/// guidance's tolerance of it: the vehicle may arrive, and hold station, on the
/// side that is clear.
pub fn clear_arrival(world: &World, line: &[Point], desired: f64, max_shift: f64) -> Option<Point> {
    let n = line.len();
    if n < 2 {
        return line.last().copied();
    }
    if !(desired > 0.0 && max_shift > 0.0) {
        return Some(line[n - 1]);
    }
    Some(push_clear(
        world,
        &line[n - 2],
        &line[n - 2],
        &line[n - 1],
        None,
        desired,
        max_shift,
    ))
}

/// One sample `origin` of [`keep_clear`] pushed towards `desired` m of clearance
/// by at most `max_shift` m: steps of a tenth of a cell up the clearance's
/// gradient, each kept only while it raises the sample's clearance and leaves the
/// segment from `prev` (the moved neighbour; `prev_in` before it moved) and to
/// `next` (when there is one) no less clear than the input's were.
fn push_clear(
    world: &World,
    prev: &Point,
    prev_in: &Point,
    origin: &Point,
    next: Option<&Point>,
    desired: f64,
    max_shift: f64,
) -> Point {
    let dims = world.grid.dims;
    let step = (0.1 * world.grid.resolution).min(max_shift);
    let at = |p: &Point| segment_clearance(world, p, p, desired);
    // The segments to the neighbours may not end up less clear than the
    // input's were (capped at `desired`).
    let need_prev = segment_clearance(world, prev_in, origin, desired);
    let need_next = next.map(|n| segment_clearance(world, origin, n, desired));
    let mut p = *origin;
    let mut c = at(&p);
    for _ in 0..((max_shift / step).ceil() as usize * 2) {
        if c >= desired - 1e-9 {
            break;
        }
        // The clearance's gradient by central differences over the map's axes.
        let mut g = Point::zeros();
        for i in 0..dims {
            let (mut a, mut b) = (p, p);
            a[i] += 0.25 * step;
            b[i] -= 0.25 * step;
            g[i] = at(&a) - at(&b);
        }
        let n = g.norm();
        if n < 1e-12 {
            break;
        }
        let mut q = p + g * (step / n);
        let shift = q - origin;
        if shift.norm() > max_shift {
            q = origin + shift * (max_shift / shift.norm());
        }
        // Never nearer to the map's edge than half a cell (a cell centre's
        // distance) or than the sample was: the chart ends there, and a
        // vehicle beyond it has left the charted water.
        let edge = (0.5 * world.grid.resolution).min(world.grid.edge_distance(origin));
        if !world.grid.contains_point(&q) || world.grid.edge_distance(&q) < edge - 1e-9 {
            break;
        }
        let cq = at(&q);
        if cq <= c + 1e-9
            || segment_clearance(world, prev, &q, desired) < need_prev - 1e-9
            || matches!((next, need_next), (Some(n), Some(need)) if segment_clearance(world, &q, n, desired) < need - 1e-9)
        {
            break;
        }
        p = q;
        c = cq;
    }
    p
}

/// String-pulls `samples` like [`string_pull`] but never lets a shortcut come
/// closer to the known obstacles than the part of the polyline it removes: the
/// shortcut from sample `i` to sample `j` must keep `min(desired, c)` (and at least
/// `floor`), `c` the clearance of the dropped samples `i+1 .. j-1`, of the segments
/// between them, and of the halves of the two end segments next to them. The kept
/// endpoints themselves do not count: a path that starts where the vehicle was
/// switched, half a cell from a rock, must not license a shortcut along the rock
/// (the whole first segment's clearance is the start's). Run after
/// [`keep_clear`], it keeps the margin that one bought.
pub fn string_pull_keeping(
    world: &World,
    samples: &[Point],
    desired: f64,
    floor: f64,
) -> Vec<Point> {
    let n = samples.len();
    if n <= 2 {
        return samples.to_vec();
    }
    let clear = |a: &Point, b: &Point| segment_clearance(world, a, b, desired);
    let point: Vec<f64> = samples.iter().map(|p| clear(p, p)).collect();
    let seg: Vec<f64> = samples.windows(2).map(|w| clear(&w[0], &w[1])).collect();
    // Segment k's halves: from its midpoint to sample k + 1, and from sample k to
    // its midpoint.
    let mid = |k: usize| (samples[k] + samples[k + 1]) * 0.5;
    let head: Vec<f64> = (0..n - 1)
        .map(|k| clear(&mid(k), &samples[k + 1]))
        .collect();
    let tail: Vec<f64> = (0..n - 1).map(|k| clear(&samples[k], &mid(k))).collect();
    let mut out = vec![samples[0]];
    let mut i = 0;
    while i + 1 < n {
        let mut j = i + 1;
        // What the shortcut i -> j + 1 removes, but for the first half of the
        // segment j -> j + 1 (added per candidate).
        let mut inner = head[i].min(point[j]);
        while j + 1 < n {
            let need = inner.min(tail[j]).min(desired).max(floor);
            if !segment_is_clear(world, &samples[i], &samples[j + 1], need) {
                break;
            }
            inner = inner.min(seg[j]);
            j += 1;
            inner = inner.min(point[j]);
        }
        out.push(samples[j]);
        i = j;
    }
    out
}

/// Free cells that are one-cell passages: two obstacle cells of the cell's
/// neighbourhood (26 in 3D, 8 in 2D) lie on opposite sides of it (their offsets
/// point away from each other, `o1 . o2 < 0`) with at most one cell of water
/// between their boxes. A vehicle of `2 r` passing there has `0.5 - r` m on each
/// side (0.2 m for hgq_sim's 0.3 m vehicle on the 1 m grid), which odometry drift
/// alone can use up; the diagonal squeeze between the paper map's (13, 8) and the
/// rock at (15, 6) is one. Cells of `keep` (start, goal) are never reported.
pub fn narrow_passages(world: &World, keep: &[Cell]) -> Vec<Cell> {
    narrow_passages_among(world, world.grid.cells(), keep)
}

/// [`narrow_passages`] among the free cells next to (within one cell of) `around`:
/// the passages a new obstacle of those cells opens beside the charted ones.
pub fn narrow_passages_near(world: &World, around: &[Cell], keep: &[Cell]) -> Vec<Cell> {
    let g = &world.grid;
    let zr = if g.dims == 3 { 1 } else { 0 };
    let mut cand: Vec<Cell> = Vec::new();
    for a in around {
        for dz in -zr..=zr {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let n = a.offset([dx, dy, dz]);
                    if g.contains(n) && !cand.contains(&n) {
                        cand.push(n);
                    }
                }
            }
        }
    }
    narrow_passages_among(world, cand.into_iter(), keep)
}

fn narrow_passages_among(
    world: &World,
    cells: impl Iterator<Item = Cell>,
    keep: &[Cell],
) -> Vec<Cell> {
    let g = &world.grid;
    let zr = if g.dims == 3 { 1 } else { 0 };
    let mut offs = Vec::new();
    for dz in -zr..=zr {
        for dy in -1..=1 {
            for dx in -1..=1 {
                if (dx, dy, dz) != (0, 0, 0) {
                    offs.push([dx, dy, dz]);
                }
            }
        }
    }
    let mut out = Vec::new();
    for c in cells {
        if world.is_obstacle(c) || keep.contains(&c) {
            continue;
        }
        let occ: Vec<[i32; 3]> = offs
            .iter()
            .copied()
            .filter(|o| {
                let n = c.offset(*o);
                g.contains(n) && world.is_obstacle(n)
            })
            .collect();
        let narrow = occ.iter().enumerate().any(|(i, a)| {
            occ[i + 1..].iter().any(|b| {
                let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
                // Gap between the boxes, in cells, per axis: |a - b| - 1.
                let gap2: i32 = (0..3)
                    .map(|k| ((a[k] - b[k]).abs() - 1).max(0).pow(2))
                    .sum();
                dot < 0 && gap2 <= 1
            })
        });
        if narrow {
            out.push(c);
        }
    }
    out
}

/// The map with its one-cell passages ([`narrow_passages`]) closed, when the goal
/// stays reachable from the start that way; otherwise the map itself. What a path
/// planner for a vehicle of non-zero size should plan on (configuration-space
/// inflation, as a costmap's inscribed radius does, at the grid's resolution).
pub fn close_narrow_passages(world: &World) -> World {
    let (s, g) = (world.start_cell(), world.goal_cell());
    let cells = narrow_passages(world, &[s, g]);
    if cells.is_empty() {
        return world.clone();
    }
    let mut w = world.clone();
    for c in &cells {
        w.set_obstacle(*c, true);
    }
    if reachable(&w, s, g) {
        w
    } else {
        world.clone()
    }
}

/// Drops the second point of a followed line that starts at the vehicle when the
/// line turns back there (by more than 90°): the centre of the cell the vehicle is
/// in, pushed off a rock beside it ([`keep_clear`]) to a point behind the vehicle
/// or across its way. Followed, that point is a spur the vehicle crawls into
/// under the corner slowdown, and the stall watch's replan from the same cell
/// makes it again (noisy paper_2d seed 31048 at 2.0 m with velocity feedback:
/// 370 s in the spur beside the rock's cell (9, 9), 12 contacts). Without it the
/// line runs from the vehicle to the path's next cell centre, as the path does.
pub fn drop_back_turn(line: &mut Vec<Point>) {
    if line.len() >= 3 && (line[1] - line[0]).dot(&(line[2] - line[1])) < 0.0 {
        line.remove(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Grid;

    fn world_with(cells: &[(i32, i32)]) -> World {
        let grid = Grid::cells2(10, 10);
        let mut w = World::new(grid, Point::new(0.5, 0.5, 0.0), Point::new(9.5, 9.5, 0.0));
        for &(x, y) in cells {
            w.set_obstacle(Cell::new(x, y, 0), true);
        }
        w
    }

    #[test]
    fn segment_clearance_is_the_exact_distance_to_the_nearest_box() {
        let w = world_with(&[(5, 5)]);
        // Horizontal line at y = 4.5, the box spans y in [5, 6]: 0.5 m.
        let d = segment_clearance(
            &w,
            &Point::new(0.5, 4.5, 0.0),
            &Point::new(9.5, 4.5, 0.0),
            5.0,
        );
        assert!((d - 0.5).abs() < 1e-6, "{d}");
        // The diagonal through the box's corner (5, 5): 0.
        let d = segment_clearance(
            &w,
            &Point::new(4.5, 4.5, 0.0),
            &Point::new(5.5, 5.5, 0.0),
            5.0,
        );
        assert_eq!(d, 0.0);
        // Toward the corner from below-left, stopping 1 m short along x and y.
        let d = segment_clearance(
            &w,
            &Point::new(1.0, 1.0, 0.0),
            &Point::new(4.0, 4.0, 0.0),
            5.0,
        );
        assert!((d - 2f64.sqrt()).abs() < 1e-6, "{d}");
        // Capped at max_m, and no obstacle gives max_m.
        let far = segment_clearance(
            &w,
            &Point::new(0.5, 0.5, 0.0),
            &Point::new(1.5, 0.5, 0.0),
            1.0,
        );
        assert_eq!(far, 1.0);
        assert_eq!(
            segment_clearance(
                &world_with(&[]),
                &Point::zeros(),
                &Point::new(3.0, 3.0, 0.0),
                2.0
            ),
            2.0
        );
        let nan = Point::new(f64::NAN, 0.0, 0.0);
        assert_eq!(segment_clearance(&w, &nan, &Point::zeros(), 2.0), 0.0);
    }

    #[test]
    fn string_pull_shortcuts_open_staircases_but_not_obstacle_corners() {
        let c = |x: f64, y: f64| Point::new(x + 0.5, y + 0.5, 0.0);
        // A staircase in open water becomes one straight line.
        let stair = vec![
            c(0., 0.),
            c(1., 0.),
            c(1., 1.),
            c(2., 1.),
            c(2., 2.),
            c(3., 2.),
            c(3., 3.),
        ];
        let open = string_pull(&world_with(&[]), &stair, 0.5);
        assert_eq!(open, vec![c(0., 0.), c(3., 3.)]);
        // (13,7) -> (14,7) -> (14,8) around the obstacle cell (13,8) (here (3,7) ->
        // (4,7) -> (4,8) around (3,8)): the corner stays, the straight runs merge.
        let w = world_with(&[(3, 8)]);
        let l = vec![
            c(1., 7.),
            c(2., 7.),
            c(3., 7.),
            c(4., 7.),
            c(4., 8.),
            c(4., 9.),
        ];
        let pulled = string_pull(&w, &l, 0.5);
        assert_eq!(pulled, vec![c(1., 7.), c(4., 7.), c(4., 9.)]);
        for s in pulled.windows(2) {
            assert!(segment_is_clear(&w, &s[0], &s[1], 0.5));
        }
        // With a small clearance the corner may be cut, but never through the box.
        let loose = string_pull(&w, &l, 0.2);
        for s in loose.windows(2) {
            assert!(segment_clearance(&w, &s[0], &s[1], 1.0) >= 0.2 - 1e-9);
        }
        assert!(loose.len() <= pulled.len());
        // Too few points: unchanged.
        assert_eq!(string_pull(&w, &l[..2], 0.5), l[..2].to_vec());
    }

    #[test]
    fn keep_clear_moves_samples_into_open_water_and_never_closer() {
        // A lone obstacle cell at (5, 5); a path along the row y = 4 passes it at 0.5 m.
        let w = world_with(&[(5, 5)]);
        let samples: Vec<Point> = (0..10)
            .map(|x| Point::new(x as f64 + 0.5, 4.5, 0.0))
            .collect();
        let out = keep_clear(&w, &samples, 0.8, 0.5);
        assert_eq!(out.len(), samples.len());
        assert_eq!(out[0], samples[0]);
        assert_eq!(out[9], samples[9]);
        // The sample beside the obstacle moved away (down), by at most 0.5 m, and
        // keeps at least 0.75 m now; no sample is less clear than before.
        let before = segment_clearance(&w, &samples[5], &samples[5], 5.0);
        let after = segment_clearance(&w, &out[5], &out[5], 5.0);
        assert!((before - 0.5).abs() < 1e-9);
        assert!(after >= 0.75, "{after}");
        assert!(out[5].y < 4.5 && (out[5] - samples[5]).norm() <= 0.5 + 1e-9);
        for (a, b) in samples.iter().zip(&out) {
            let (ca, cb) = (
                segment_clearance(&w, a, a, 0.8),
                segment_clearance(&w, b, b, 0.8),
            );
            assert!(cb >= ca - 1e-9, "{a:?} -> {b:?}: {ca} -> {cb}");
        }
        // Samples far from the obstacle do not move.
        assert_eq!(out[1], samples[1]);
    }

    #[test]
    fn keep_clear_does_not_push_a_path_off_the_charts_edge() {
        // A rock at (5, 1) above a path along the first row (y = 0.5): the push
        // away from it points off the map, and the map's edge is not an obstacle
        // cell. The samples stay half a cell inside the edge, where they were.
        let w = world_with(&[(5, 1)]);
        let samples: Vec<Point> = (0..10)
            .map(|x| Point::new(x as f64 + 0.5, 0.5, 0.0))
            .collect();
        let out = keep_clear(&w, &samples, 1.0, 0.5);
        for (a, b) in samples.iter().zip(&out) {
            assert!(w.grid.edge_distance(b) >= 0.5 - 1e-9, "{a:?} -> {b:?}");
        }
        // A path along the second row beside the same rock may still move down to
        // half a cell from the edge, and no further.
        let w2 = world_with(&[(5, 2)]);
        let s2: Vec<Point> = (0..10)
            .map(|x| Point::new(x as f64 + 0.5, 1.5, 0.0))
            .collect();
        let o2 = keep_clear(&w2, &s2, 1.0, 0.5);
        assert!(o2[5].y < 1.5 - 0.2, "{:?}", o2[5]);
        assert!(o2.iter().all(|p| w2.grid.edge_distance(p) >= 0.5 - 1e-9));
    }

    #[test]
    fn clear_arrival_moves_a_goal_beside_an_obstacle_to_the_clear_side() {
        // The goal (5.5, 5.5) half a cell above a rock in cell (5, 4) (y in
        // [4, 5]), reached from the west along y = 5.5: its end moves up, by
        // no more than it may, and the last segment gets no less clear.
        let w = world_with(&[(5, 4)]);
        let line = vec![Point::new(1.5, 5.5, 0.0), Point::new(5.5, 5.5, 0.0)];
        let end = clear_arrival(&w, &line, 1.0, 0.3).unwrap();
        let moved = (end - line[1]).norm();
        assert!((0.25..=0.3 + 1e-9).contains(&moved), "{end:?}");
        let before = segment_clearance(&w, &line[1], &line[1], 1.0);
        let after = segment_clearance(&w, &end, &end, 1.0);
        assert!((before - 0.5).abs() < 1e-9);
        assert!(after >= 0.75, "{after}");
        assert!(end.y > 5.7, "{end:?}");
        assert!(
            segment_clearance(&w, &line[0], &end, 1.0)
                >= segment_clearance(&w, &line[0], &line[1], 1.0) - 1e-9
        );
        // Off, or with nothing near, the end stays where it was.
        assert_eq!(clear_arrival(&w, &line, 1.0, 0.0), Some(line[1]));
        let open = world_with(&[]);
        assert_eq!(clear_arrival(&open, &line, 1.0, 0.3), Some(line[1]));
        // Never off the chart: a goal in the corner cell beside a rock stays
        // half a cell inside the edge.
        let corner = world_with(&[(9, 8)]);
        let l2 = vec![Point::new(5.5, 9.5, 0.0), Point::new(9.5, 9.5, 0.0)];
        let e2 = clear_arrival(&corner, &l2, 1.0, 0.3).unwrap();
        assert!(corner.grid.edge_distance(&e2) >= 0.5 - 1e-9, "{e2:?}");
        assert_eq!(clear_arrival(&w, &line[..1], 1.0, 0.3), Some(line[0]));
        assert_eq!(clear_arrival(&w, &[], 1.0, 0.3), None);
    }

    #[test]
    fn keep_clear_stops_between_two_walls() {
        // Walls at y = 3 and y = 6 (rows of cells); a path along y = 4.5 in the
        // two-cell corridor between them is pushed to the middle (y = 5.0 keeps 1 m
        // from both), never beyond it.
        let mut cells = Vec::new();
        for x in 0..10 {
            cells.push((x, 3));
            cells.push((x, 6));
        }
        let w = world_with(&cells);
        let samples: Vec<Point> = (0..10)
            .map(|x| Point::new(x as f64 + 0.5, 4.5, 0.0))
            .collect();
        let out = keep_clear(&w, &samples, 1.2, 0.5);
        for p in &out[1..9] {
            let c = segment_clearance(&w, p, p, 5.0);
            assert!((0.5 - 1e-9..=1.0 + 1e-9).contains(&c), "{p:?} {c}");
            assert!(p.y >= 4.5 - 1e-9 && p.y <= 5.0 + 0.05, "{p:?}");
        }
        assert!(out[5].y > 4.7, "{:?}", out[5]);
    }

    #[test]
    fn a_start_beside_a_rock_does_not_license_a_shortcut_along_it() {
        // hgq sim paper_2d seed 5002 with new obstacles at 2 m: the path switched to
        // starts at (10.5, 8.5), half a cell below the rock's cells (9, 9) and
        // (10, 9), and turns north between them and the new obstacle at (7, 7).
        // The pushed samples keep about 1 m; the line must not go back to the
        // start's 0.5 m along the rock (the vehicle touched (9, 9) there).
        let mut w = World::new(
            Grid::cells2(20, 20),
            Point::new(0.5, 0.5, 0.0),
            Point::new(19.5, 19.5, 0.0),
        );
        for (x, y) in [(9, 9), (10, 9), (9, 10), (7, 7)] {
            w.set_obstacle(Cell::new(x, y, 0), true);
        }
        let samples: Vec<Point> = [(10.5, 8.5), (9.5, 8.5), (8.5, 8.5), (8.5, 9.5), (8.5, 10.5)]
            .iter()
            .map(|&(x, y)| Point::new(x, y, 0.0))
            .collect();
        let pushed = keep_clear(&w, &samples, 1.0, 0.5);
        let kept = string_pull_keeping(&w, &pushed, 1.0, 0.5);
        let start = samples[0];
        let mut worst = f64::INFINITY;
        for s in kept.windows(2) {
            for k in 0..=50 {
                let q = s[0] + (s[1] - s[0]) * (k as f64 / 50.0);
                if (q - start).norm() > 0.6 && (q - samples[4]).norm() > 0.6 {
                    worst = worst.min(segment_clearance(&w, &q, &q, 5.0));
                }
            }
        }
        assert!(worst >= 0.65, "clearance {worst} along {kept:?}");
        assert_eq!(kept.first(), Some(&start));
        assert_eq!(kept.last(), samples.last());
    }

    #[test]
    fn string_pull_keeping_does_not_cut_back_to_the_obstacle() {
        let w = world_with(&[(5, 5)]);
        let samples: Vec<Point> = (0..10)
            .map(|x| Point::new(x as f64 + 0.5, 4.5, 0.0))
            .collect();
        let pushed = keep_clear(&w, &samples, 0.8, 0.5);
        let plain = string_pull(&w, &pushed, 0.5);
        let kept = string_pull_keeping(&w, &pushed, 0.8, 0.5);
        let clear = |line: &[Point]| {
            line.windows(2)
                .map(|s| segment_clearance(&w, &s[0], &s[1], 5.0))
                .fold(f64::INFINITY, f64::min)
        };
        // The plain pull straightens the line back to 0.5 m; the keeping one holds
        // the pushed margin and still drops the collinear samples.
        assert!(clear(&plain) < 0.55, "{}", clear(&plain));
        assert!(clear(&kept) >= 0.74, "{}", clear(&kept));
        assert!(
            kept.len() < pushed.len(),
            "{} of {}",
            kept.len(),
            pushed.len()
        );
        assert_eq!(kept.first(), pushed.first());
        assert_eq!(kept.last(), pushed.last());
    }

    #[test]
    fn narrow_passages_are_one_cell_gaps_between_opposite_obstacles() {
        // (3, 7) is between (3, 8) above and (4, 6) below-right: 1 m of water.
        let w = world_with(&[(3, 8), (4, 6)]);
        let n = narrow_passages(&w, &[]);
        assert!(n.contains(&Cell::new(3, 7, 0)));
        assert!(n.contains(&Cell::new(4, 7, 0)));
        // An L corner (obstacles at right angles) is not a passage, nor open water.
        let l = world_with(&[(3, 8), (4, 7)]);
        assert!(!narrow_passages(&l, &[]).contains(&Cell::new(3, 7, 0)));
        assert!(!n.contains(&Cell::new(0, 0, 0)));
        // A diagonal gap (1.41 m between the boxes' corners) stays open.
        let d = world_with(&[(4, 4), (6, 6)]);
        assert!(!narrow_passages(&d, &[]).contains(&Cell::new(5, 5, 0)));
        // Kept cells are never closed, and a wall with a one-cell door stays open
        // when the door is the only way.
        assert!(!narrow_passages(&w, &[Cell::new(3, 7, 0)]).contains(&Cell::new(3, 7, 0)));
        let mut wall: Vec<(i32, i32)> = (0..10).filter(|y| *y != 5).map(|y| (5, y)).collect();
        wall.push((4, 9));
        let door = world_with(&wall);
        assert!(narrow_passages(&door, &[]).contains(&Cell::new(5, 5, 0)));
        let closed = close_narrow_passages(&door);
        assert!(closed.is_free(Cell::new(5, 5, 0)));
        let shut = close_narrow_passages(&w);
        assert!(shut.is_obstacle(Cell::new(3, 7, 0)));
    }

    #[test]
    fn a_line_that_turns_back_at_its_second_point_loses_it_and_no_other_does() {
        let p = |x, y| Point::new(x, y, 0.0);
        // The vehicle west of its cell's centre, the centre pushed south off a rock,
        // the path going on west: the spur goes.
        let mut spur = vec![p(9.44, 8.5), p(9.5, 8.0), p(8.5, 8.5), p(8.0, 9.5)];
        drop_back_turn(&mut spur);
        assert_eq!(spur, vec![p(9.44, 8.5), p(8.5, 8.5), p(8.0, 9.5)]);
        // A line going on, or turning by 90 degrees at most, keeps its points; a
        // back turn further on is a path's own (a corner), not this one's.
        for line in [
            vec![p(1.0, 1.0), p(2.0, 1.0), p(3.0, 1.0)],
            vec![p(1.0, 1.0), p(2.0, 1.0), p(2.0, 2.0)],
            vec![p(1.0, 1.0), p(2.0, 1.0), p(3.0, 1.0), p(1.0, 1.5)],
            vec![p(1.0, 1.0), p(2.0, 1.0)],
        ] {
            let mut l = line.clone();
            drop_back_turn(&mut l);
            assert_eq!(l, line);
        }
    }
}
