//! The path set's index for the switch (paper steps 8-9): which stored path passes
//! which grid cell, at which sample, so that "which stored paths does this new obstacle
//! block" and "which stored path can be joined from the vehicle's window" are lookups
//! at the obstacle's and the window's cells instead of scans of every path's samples.
//! [`crate::pathset::PathSet`] owns one and keeps it in step with every path it adds
//! (step 9), deletes (step 8, a blocked path) or rewrites (step 8, the path switched
//! to, joined from the vehicle's cell).
//!
//! # Layout
//!
//! - Per grid cell, the head of a list of entries `(path slot, sample)`, one entry per
//!   sample of a stored path in that cell (4 bytes per cell, `u32::MAX` for none;
//!   24 bytes per entry, pooled, each with the path's length to its end from that
//!   sample). The sample is counted **from the end of the path**
//!   (0 = the goal), so the switch's rewrite, which replaces a path's first samples by
//!   the connection from the vehicle, leaves the entries of the rest untouched.
//! - Per stored path (a slot), with the same from-the-end numbering: the flat cell
//!   index of each sample, the length to the end along the cells' moves (the join's
//!   "rest", suffix sums in the order the switch adds them), the segment lengths of
//!   the polyline (its `length` without square roots after a rewrite), a bounding box
//!   per chunk of [`CHUNK`] samples (nearest-sample and clearance queries visit the
//!   chunks whose box can beat the best sample so far) and the nearest-to-the-end
//!   sample lying in a known obstacle cell.
//! - Per slot, a small record (alive, no stale entries, samples at cell centres,
//!   position, length) in one array, which is all the entry scans of the switch
//!   (steps 8-9) read besides the entries.
//!
//! Memory: 4 bytes per grid cell plus ~48 bytes per stored sample: 0.16 MB + ~0.2 MB
//! for 10 paths of 400 cells at 200 x 200, 1.0 MB + ~0.5 MB at 500 x 500, 0.5 MB +
//! ~0.25 MB at 50^3.
//!
//! A deleted path's slot is only marked dead (its entries are skipped), and a rewrite
//! does not unlink the entries of the samples it drops: an entry counts only while
//! its path's sample at that index still lies in that cell. Such stale entries are
//! listed with their path and unlinked at the next insertion (a relearned path,
//! step 11), so the switch itself only touches the window's and the obstacle's cells
//! and the joined path's new first samples.
//!
//! Every query returns exactly what a scan of the samples returns (same comparisons
//! on the same floating-point values, the same tie-breaking); the chunk boxes only
//! skip chunks that provably cannot change the result.

use crate::front_vec::FrontVec;
use crate::world::{Cell, Grid, Point, World};

const NONE: u32 = u32::MAX;
/// Samples per chunk bounding box.
const CHUNK: usize = 16;
/// Chunks per super-chunk box.
const SUPER: usize = 8;
/// The granularity (2^-20 m) below which a sum of segment lengths is exact.
const DYADIC: f64 = 1.0 / 1_048_576.0;
/// Sums of multiples of [`DYADIC`] below this (2^33 m) are exact in f64.
const EXACT_SUM: f64 = 8_589_934_592.0;

/// Whether `v` is a multiple of [`DYADIC`] below 2^20 m.
fn dyadic(v: f64) -> bool {
    (0.0..1_048_576.0).contains(&v) && (v / DYADIC).fract() == 0.0
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    slot: u32,
    /// Sample index counted from the path's end.
    from_end: u32,
    next: u32,
    /// The path's `rest` at `from_end` (kept here so the join's scan of the
    /// window's entries reads no per-path vector).
    rest: f64,
}

/// What the entry scans need of a slot, in one small array (a few cache lines
/// for all K paths) instead of the slot's vectors.
#[derive(Debug, Clone, Copy, Default)]
struct Meta {
    alive: bool,
    /// No stale entry of the slot is linked: every entry of a live slot is valid.
    clean: bool,
    /// Every sample on the grid is exactly its cell's centre (`Grid::center`).
    centered: bool,
    /// Position in the set's order.
    pos: u32,
    /// Number of samples.
    len: u32,
}

/// What the index keeps of one stored path; every vector is indexed from the end.
#[derive(Debug, Default)]
struct Slot {
    alive: bool,
    /// Position of the path in the set's order.
    pos: usize,
    /// Flat grid index of each sample's cell, `NONE` off the grid.
    cells: Vec<u32>,
    /// Length from the sample to the end along the moves (axis steps `res`, two-axis
    /// diagonals `sqrt 2 res`, three-axis `sqrt 3 res`), summed from the end.
    rest: Vec<f64>,
    /// `seg[e]`: distance between the samples `e + 1` and `e` from the end.
    seg: Vec<f64>,
    /// `seg_sum[e]`: the segments from sample `e` to the end, summed from the end.
    seg_sum: Vec<f64>,
    /// `seg[..run]` are all multiples of [`DYADIC`] (see [`PathIndex::join`]).
    run: usize,
    /// Bounding box (min xyz, max xyz) of the samples `CHUNK c .. CHUNK (c + 1)`
    /// from the end.
    boxes: Vec<[f64; 6]>,
    /// Bounding box of the chunks `SUPER k .. SUPER (k + 1)`.
    supers: Vec<[f64; 6]>,
    /// From-the-end indices of samples off the grid (normally none).
    outside: Vec<u32>,
    /// Cells of the samples a rewrite dropped (their entries are still linked),
    /// in runs of `(first from-the-end index, count)`.
    stale: Vec<u32>,
    stale_runs: Vec<(u32, u32)>,
    /// No cell occurs twice on the path.
    simple: bool,
    /// Smallest from-the-end index of a sample in a known obstacle cell.
    obstacle: Option<u32>,
    /// Whether `obstacle` was computed against the known map.
    obstacle_synced: bool,
}

/// The stored path a join rewrites in place: its cells, samples and length.
pub(crate) struct JoinedPath<'a> {
    pub cells: &'a mut FrontVec<Cell>,
    pub samples: &'a mut FrontVec<Point>,
    pub length: &'a mut f64,
}

/// The index; see the module documentation.
#[derive(Default)]
pub(crate) struct PathIndex {
    /// The grid it was built for (`None`: not built).
    grid: Option<Grid>,
    head: Vec<u32>,
    pool: Vec<Entry>,
    free: u32,
    slots: Vec<Slot>,
    /// Per slot, what the entry scans read (kept in step with `slots`).
    meta: Vec<Meta>,
    /// Slots of the stored paths in the set's order.
    order: Vec<u32>,
    /// Dead slots whose entries are still linked.
    dead: Vec<u32>,
    /// Slots ready for reuse.
    spare: Vec<u32>,
    /// World generation the obstacle samples were last brought up to date with.
    world_gen: Option<u64>,
    /// Every path's obstacle sample was computed against the known map (no path
    /// was filled since the last [`PathIndex::sync_obstacles`]).
    all_synced: bool,
    /// Some path had a sample off the grid since the index was cleared.
    any_outside: bool,
}

/// Extra capacity a clone keeps in the entry pool and the paths' vectors, so the
/// first switch on a clone (the benchmark switches on fresh clones) does not
/// reallocate them to link the joined path's new samples.
const CLONE_ROOM: usize = 256;

fn roomy<T: Clone>(v: &[T]) -> Vec<T> {
    let mut out = Vec::with_capacity(v.len() + CLONE_ROOM);
    out.extend_from_slice(v);
    out
}

impl Clone for Slot {
    fn clone(&self) -> Self {
        Slot {
            alive: self.alive,
            pos: self.pos,
            cells: roomy(&self.cells),
            rest: roomy(&self.rest),
            seg: roomy(&self.seg),
            seg_sum: roomy(&self.seg_sum),
            run: self.run,
            boxes: roomy(&self.boxes),
            supers: roomy(&self.supers),
            outside: self.outside.clone(),
            stale: roomy(&self.stale),
            stale_runs: roomy(&self.stale_runs),
            simple: self.simple,
            obstacle: self.obstacle,
            obstacle_synced: self.obstacle_synced,
        }
    }
}

impl Clone for PathIndex {
    fn clone(&self) -> Self {
        PathIndex {
            grid: self.grid.clone(),
            head: self.head.clone(),
            pool: roomy(&self.pool),
            free: self.free,
            slots: self.slots.clone(),
            meta: self.meta.clone(),
            order: self.order.clone(),
            dead: roomy(&self.dead),
            spare: self.spare.clone(),
            world_gen: self.world_gen,
            all_synced: self.all_synced,
            any_outside: self.any_outside,
        }
    }
}

impl std::fmt::Debug for PathIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PathIndex")
            .field("cells", &self.head.len())
            .field("entries", &(self.pool.len()))
            .field("paths", &self.order.len())
            .field("dead", &self.dead.len())
            .finish()
    }
}

/// The move lengths by number of axes changed, as the switch adds them.
fn steps(res: f64) -> [f64; 4] {
    [0.0, res, 2f64.sqrt() * res, 3f64.sqrt() * res]
}

fn step_between(step: &[f64; 4], a: Cell, b: Cell) -> f64 {
    let k = usize::from(a.x != b.x) + usize::from(a.y != b.y) + usize::from(a.z != b.z);
    step[k]
}

/// A lower bound of `(s - x).norm_squared()` over the samples `s` in box `b`, made
/// smaller by a relative 1e-12 so rounding can never make it exceed a sample's value.
fn box_bound(b: &[f64; 6], x: &Point) -> f64 {
    let mut s = 0.0;
    for k in 0..3 {
        let e = (b[k] - x[k]).max(x[k] - b[k + 3]).max(0.0);
        s += e * e;
    }
    s * (1.0 - 1e-12) - f64::MIN_POSITIVE
}

fn box_of(samples: &[Point], n: usize, c: usize) -> [f64; 6] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for e in c * CHUNK..((c + 1) * CHUNK).min(n) {
        let s = &samples[n - 1 - e];
        for k in 0..3 {
            b[k] = b[k].min(s[k]);
            b[k + 3] = b[k + 3].max(s[k]);
        }
    }
    b
}

/// A search over a path's samples by chunks ([`PathIndex::visit`]).
trait ChunkQuery {
    /// The query point.
    fn x(&self) -> &Point;
    /// Whether a box of bound `lb` over from-the-end samples below `e1` cannot
    /// change the result.
    fn prune(&self, lb: f64, e1: usize) -> bool;
    /// Scans the from-the-end samples `e0 .. e1`.
    fn scan(&mut self, e0: usize, e1: usize);
    /// Whether the result is settled.
    fn done(&self) -> bool {
        false
    }
}

/// The nearest sample, lexicographic in (squared distance, index).
struct Nearest<'a> {
    samples: &'a [Point],
    x: &'a Point,
    best: (f64, usize),
}

impl ChunkQuery for Nearest<'_> {
    fn x(&self) -> &Point {
        self.x
    }
    fn prune(&self, lb: f64, e1: usize) -> bool {
        // The box's samples have indices from n - e1 on.
        let lowest = self.samples.len() - e1;
        lb > self.best.0 || (lb >= self.best.0 && lowest > self.best.1)
    }
    fn scan(&mut self, e0: usize, e1: usize) {
        let n = self.samples.len();
        for e in e0..e1 {
            let j = n - 1 - e;
            let d = (self.samples[j] - self.x).norm_squared();
            if d < self.best.0 || (d == self.best.0 && j < self.best.1) {
                self.best = (d, j);
            }
        }
    }
}

/// The smallest squared distance, stopping below `floor`.
struct MinAfter<'a> {
    samples: &'a [Point],
    x: &'a Point,
    best: f64,
    floor: f64,
}

impl ChunkQuery for MinAfter<'_> {
    fn x(&self) -> &Point {
        self.x
    }
    fn prune(&self, lb: f64, _e1: usize) -> bool {
        lb >= self.best
    }
    fn scan(&mut self, e0: usize, e1: usize) {
        let n = self.samples.len();
        for e in e0..e1 {
            let d = (self.samples[n - 1 - e] - self.x).norm_squared();
            if d < self.best {
                self.best = d;
            }
        }
    }
    fn done(&self) -> bool {
        self.best < self.floor
    }
}

/// The box with the smallest bound (the first of equal ones), `usize::MAX` for none.
fn argmin_bound(boxes: &[[f64; 6]], x: &Point) -> usize {
    let mut best = (f64::INFINITY, usize::MAX);
    for (k, b) in boxes.iter().enumerate() {
        let lb = box_bound(b, x);
        if lb < best.0 {
            best = (lb, k);
        }
    }
    best.1
}

/// [`PathIndex::visit`] inside super-chunk `k`.
fn visit_super(sl: &Slot, k: usize, below: usize, q: &mut impl ChunkQuery) {
    let chunks = k * SUPER..((k + 1) * SUPER).min(below.div_ceil(CHUNK));
    let range = |c: usize| (c * CHUNK, ((c + 1) * CHUNK).min(below));
    let mut lbs = [0.0; SUPER];
    let mut first = (f64::INFINITY, usize::MAX);
    for (c, lb) in chunks.clone().zip(lbs.iter_mut()) {
        *lb = box_bound(&sl.boxes[c], q.x());
        if *lb < first.0 {
            first = (*lb, c);
        }
    }
    if first.1 != usize::MAX {
        let (e0, e1) = range(first.1);
        q.scan(e0, e1);
    }
    for (c, lb) in chunks.zip(lbs) {
        let (e0, e1) = range(c);
        if c == first.1 || q.done() || q.prune(lb, e1) {
            continue;
        }
        q.scan(e0, e1);
    }
}

/// The bounding box of boxes.
fn union(boxes: &[[f64; 6]]) -> [f64; 6] {
    let mut u = [
        f64::INFINITY,
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for b in boxes {
        for k in 0..3 {
            u[k] = u[k].min(b[k]);
            u[k + 3] = u[k + 3].max(b[k + 3]);
        }
    }
    u
}

impl Slot {
    /// The (cell, from-the-end index) pairs of the stale entries.
    fn stale_entries(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        let mut at = 0usize;
        self.stale_runs.iter().flat_map(move |(e0, k)| {
            let cells = &self.stale[at..at + *k as usize];
            at += *k as usize;
            cells.iter().zip(*e0..).map(|(c, e)| (*c, e))
        })
    }

    /// Recomputes the super-chunk boxes from `supers.len()` on.
    fn extend_supers(&mut self) {
        for k in self.supers.len()..self.boxes.len().div_ceil(SUPER) {
            let b = union(&self.boxes[k * SUPER..((k + 1) * SUPER).min(self.boxes.len())]);
            self.supers.push(b);
        }
    }
}

impl PathIndex {
    /// Whether the index was built for `grid` and holds `n` paths.
    pub(crate) fn is_built_for(&self, grid: &Grid, n: usize) -> bool {
        self.grid.as_ref() == Some(grid) && self.order.len() == n
    }

    /// Whether the index holds `n` paths (built for some grid).
    pub(crate) fn is_built_for_len(&self, n: usize) -> bool {
        self.grid.is_some() && self.order.len() == n
    }

    /// Forgets every path (keeps the grid-sized array).
    pub(crate) fn clear(&mut self) {
        self.head.iter_mut().for_each(|h| *h = NONE);
        self.pool.clear();
        self.free = NONE;
        self.slots.clear();
        self.meta.clear();
        self.order.clear();
        self.dead.clear();
        self.spare.clear();
        self.world_gen = None;
        self.all_synced = false;
        self.any_outside = false;
    }

    /// Rebuilds the index of `paths` (cells and samples) on `grid`.
    pub(crate) fn rebuild<'a>(
        &mut self,
        grid: &Grid,
        paths: impl Iterator<Item = (&'a [Cell], &'a [Point])>,
    ) {
        if self.grid.as_ref() != Some(grid) {
            self.grid = Some(grid.clone());
            self.head = vec![NONE; grid.len()];
        }
        self.clear();
        for (cells, samples) in paths {
            self.insert(cells, samples);
        }
    }

    fn link(&mut self, cell: u32, slot: u32, from_end: u32, rest: f64) {
        let e = Entry {
            slot,
            from_end,
            next: self.head[cell as usize],
            rest,
        };
        let id = if self.free != NONE {
            let id = self.free;
            self.free = self.pool[id as usize].next;
            self.pool[id as usize] = e;
            id
        } else {
            self.pool.push(e);
            (self.pool.len() - 1) as u32
        };
        self.head[cell as usize] = id;
    }

    /// Unlinks the entry `(slot, from_end)` of `cell`, if linked.
    fn unlink(&mut self, cell: u32, slot: u32, from_end: u32) -> bool {
        let mut prev = NONE;
        let mut cur = self.head[cell as usize];
        while cur != NONE {
            let e = self.pool[cur as usize];
            if e.slot == slot && e.from_end == from_end {
                if prev == NONE {
                    self.head[cell as usize] = e.next;
                } else {
                    self.pool[prev as usize].next = e.next;
                }
                self.pool[cur as usize].next = self.free;
                self.free = cur;
                return true;
            }
            prev = cur;
            cur = e.next;
        }
        false
    }

    /// Whether `cell` holds an entry of `slot` (valid or not).
    fn has_any(&self, cell: u32, slot: u32) -> bool {
        let mut cur = self.head[cell as usize];
        while cur != NONE {
            let e = &self.pool[cur as usize];
            if e.slot == slot {
                return true;
            }
            cur = e.next;
        }
        false
    }

    /// The entry `(slot, from_end)` of `cell` (valid or not), if linked.
    fn find_exact(&self, cell: u32, slot: u32, from_end: u32) -> Option<u32> {
        let mut cur = self.head[cell as usize];
        while cur != NONE {
            let e = &self.pool[cur as usize];
            if e.slot == slot && e.from_end == from_end {
                return Some(cur);
            }
            cur = e.next;
        }
        None
    }

    /// Whether the path in `slot` passes `cell` at a from-the-end index below `below`.
    fn passes_below(&self, cell: u32, slot: u32, below: u32) -> bool {
        let sl = &self.slots[slot as usize];
        let mut cur = self.head[cell as usize];
        while cur != NONE {
            let e = &self.pool[cur as usize];
            if e.slot == slot && e.from_end < below && sl.cells[e.from_end as usize] == cell {
                return true;
            }
            cur = e.next;
        }
        false
    }

    /// Unlinks the entries of the deleted paths (making their slots reusable) and
    /// the stale entries of the others.
    fn purge(&mut self) {
        while let Some(s) = self.dead.pop() {
            let mut sl = std::mem::take(&mut self.slots[s as usize]);
            for (e, c) in sl.cells.iter().enumerate() {
                if *c != NONE {
                    self.unlink(*c, s, e as u32);
                }
            }
            for (c, e) in sl.stale_entries() {
                if c != NONE {
                    self.unlink(c, s, e);
                }
            }
            sl.cells.clear();
            sl.stale.clear();
            sl.stale_runs.clear();
            self.slots[s as usize] = sl;
            self.meta[s as usize] = Meta::default();
            self.spare.push(s);
        }
        for k in 0..self.order.len() {
            let s = self.order[k];
            let mut sl = std::mem::take(&mut self.slots[s as usize]);
            for (c, e) in sl.stale_entries() {
                if c != NONE && sl.cells.get(e as usize) != Some(&c) {
                    self.unlink(c, s, e);
                }
            }
            sl.stale.clear();
            sl.stale_runs.clear();
            self.slots[s as usize] = sl;
            self.meta[s as usize].clean = true;
        }
    }

    /// Fills slot `s` (its vectors empty) with the path and links its entries.
    fn fill(&mut self, s: u32, cells: &[Cell], samples: &[Point]) {
        let grid = self.grid.clone().expect("index built");
        let step = steps(grid.resolution);
        let n = cells.len();
        let mut sl = std::mem::take(&mut self.slots[s as usize]);
        sl.cells.clear();
        sl.rest.clear();
        sl.seg.clear();
        sl.seg_sum.clear();
        sl.boxes.clear();
        sl.supers.clear();
        sl.outside.clear();
        sl.stale.clear();
        sl.stale_runs.clear();
        sl.simple = true;
        sl.obstacle = None;
        sl.obstacle_synced = false;
        self.all_synced = false;
        sl.run = 0;
        let mut centered = true;
        for e in 0..n {
            let j = n - 1 - e;
            let c = cells[j];
            if e == 0 {
                sl.rest.push(0.0);
                sl.seg_sum.push(0.0);
            } else {
                sl.rest
                    .push(sl.rest[e - 1] + step_between(&step, c, cells[j + 1]));
                let d = (samples[j + 1] - samples[j]).norm();
                sl.seg.push(d);
                sl.seg_sum.push(sl.seg_sum[e - 1] + d);
                if sl.run == e - 1 && dyadic(d) {
                    sl.run = e;
                }
            }
            if grid.contains(c) {
                let f = grid.index(c) as u32;
                if self.has_any(f, s) {
                    sl.simple = false;
                }
                centered &= samples[j] == grid.center(c);
                self.link(f, s, e as u32, sl.rest[e]);
                sl.cells.push(f);
            } else {
                sl.outside.push(e as u32);
                self.any_outside = true;
                sl.cells.push(NONE);
            }
        }
        for c in 0..n.div_ceil(CHUNK) {
            sl.boxes.push(box_of(samples, n, c));
        }
        sl.extend_supers();
        sl.alive = true;
        self.slots[s as usize] = sl;
        self.meta[s as usize] = Meta {
            alive: true,
            clean: true,
            centered,
            pos: self.meta[s as usize].pos,
            len: n as u32,
        };
    }

    /// Adds a path at the end of the set's order (the index must be built).
    pub(crate) fn insert(&mut self, cells: &[Cell], samples: &[Point]) {
        self.purge();
        let s = match self.spare.pop() {
            Some(s) => s,
            None => {
                self.slots.push(Slot::default());
                self.meta.push(Meta::default());
                (self.slots.len() - 1) as u32
            }
        };
        self.fill(s, cells, samples);
        self.slots[s as usize].pos = self.order.len();
        self.meta[s as usize].pos = self.order.len() as u32;
        self.order.push(s);
    }

    /// Builds the index for `grid` if it is not, then adds a path.
    pub(crate) fn insert_on(&mut self, grid: &Grid, cells: &[Cell], samples: &[Point]) {
        if self.grid.as_ref() != Some(grid) {
            self.grid = Some(grid.clone());
            self.head = vec![NONE; grid.len()];
            self.clear();
        }
        self.insert(cells, samples);
    }

    /// Deletes the path at position `pos` of the set's order (its slot dies; the
    /// entries are unlinked at the next insertion).
    pub(crate) fn remove(&mut self, pos: usize) {
        let s = self.order.remove(pos);
        self.slots[s as usize].alive = false;
        self.meta[s as usize].alive = false;
        self.dead.push(s);
        for (p, s) in self.order.iter().enumerate().skip(pos) {
            self.slots[*s as usize].pos = p;
            self.meta[*s as usize].pos = p as u32;
        }
    }

    /// Replaces the path at `pos` by new cells and samples (every entry rebuilt).
    pub(crate) fn replace(&mut self, pos: usize, cells: &[Cell], samples: &[Point]) {
        let s = self.order[pos];
        let old = std::mem::take(&mut self.slots[s as usize]);
        for (e, c) in old.cells.iter().enumerate() {
            if *c != NONE {
                self.unlink(*c, s, e as u32);
            }
        }
        for (c, e) in old.stale_entries() {
            if c != NONE {
                self.unlink(c, s, e);
            }
        }
        self.slots[s as usize] = old;
        self.fill(s, cells, samples);
        self.slots[s as usize].pos = pos;
        self.meta[s as usize].pos = pos as u32;
    }

    /// Step 8, the join: the path at `pos` (`path`: the stored path's cells,
    /// samples and length, rewritten in place) becomes `head` followed by its cells after
    /// sample `i`, where `head` ends in `cells[i]` and runs through free cells of
    /// `world`. Returns `false` and changes nothing when the result would visit a
    /// cell twice (the caller then cuts the loop and calls [`PathIndex::replace`]),
    /// so the result is always the loop-free sequence.
    pub(crate) fn join(
        &mut self,
        pos: usize,
        world: &World,
        path: JoinedPath<'_>,
        i: usize,
        head: &[Cell],
    ) -> bool {
        let JoinedPath {
            cells,
            samples,
            length,
        } = path;
        let grid = &world.grid;
        let s = self.order[pos];
        let n = cells.len();
        let h = head.len();
        if h == 0 || head[h - 1] != cells[i] || !self.slots[s as usize].simple {
            return false;
        }
        let keep = (n - 1 - i) as u32;
        for c in &head[..h - 1] {
            if !grid.contains(*c) || self.passes_below(grid.index(*c) as u32, s, keep) {
                return false;
            }
        }
        let step = steps(grid.resolution);
        let mut sl = std::mem::take(&mut self.slots[s as usize]);
        let keep = keep as usize;
        if keep + 1 < n {
            sl.stale.extend_from_slice(&sl.cells[keep + 1..n]);
            sl.stale_runs.push((keep as u32 + 1, (n - keep - 1) as u32));
            self.meta[s as usize].clean = false;
        }
        sl.cells.truncate(keep + 1);
        sl.rest.truncate(keep + 1);
        sl.seg.truncate(keep);
        sl.seg_sum.truncate(keep + 1);
        sl.outside.retain(|e| (*e as usize) <= keep);
        sl.boxes.truncate((keep + 1) / CHUNK);
        sl.supers.truncate(sl.boxes.len() / SUPER);
        let mut obstacle = sl.obstacle.filter(|e| (*e as usize) <= keep);
        let tail_exact = keep <= sl.run;
        sl.run = sl.run.min(keep);
        // The head's segments in the path's (forward) order, summed that way.
        // Each segment's length is computed once: pushed from the end first, then
        // summed in the forward order.
        let seg0 = sl.seg.len();
        for k in (0..h - 1).rev() {
            let d = (grid.center(head[k + 1]) - grid.center(head[k])).norm();
            sl.seg.push(d);
        }
        let mut head_sum = 0.0;
        let mut head_exact = true;
        for d in sl.seg[seg0..].iter().rev() {
            head_sum += *d;
            head_exact &= dyadic(*d);
        }
        for k in (0..h - 1).rev() {
            let e = sl.cells.len();
            let f = grid.index(head[k]) as u32;
            let r = sl.rest[e - 1] + step_between(&step, head[k], head[k + 1]);
            match self.find_exact(f, s, e as u32) {
                Some(id) => self.pool[id as usize].rest = r,
                None => self.link(f, s, e as u32, r),
            }
            sl.cells.push(f);
            sl.rest.push(r);
            let d = sl.seg[e - 1];
            let t = sl.seg_sum[e - 1] + d;
            sl.seg_sum.push(t);
            if sl.run == e - 1 && dyadic(d) {
                sl.run = e;
            }
            if obstacle.is_none() && world.is_obstacle(head[k]) {
                obstacle = Some(e as u32);
            }
        }
        sl.obstacle = obstacle;
        cells.replace_prefix(i, head.len(), |k| head[k]);
        samples.replace_prefix(i, head.len(), |k| grid.center(head[k]));
        // `length` is the polyline's length summed from the start (as
        // `polyline_length` sums it). When every segment is a multiple of 2^-20 m
        // and the total is below 2^33 m, every partial sum is exact, so the sum is
        // the same in any order: the head's sum plus the kept part's, summed from
        // the end. Otherwise (diagonal moves, odd resolutions) it is summed again.
        let split = head_sum + sl.seg_sum[keep];
        *length = if tail_exact && head_exact && split < EXACT_SUM {
            split
        } else {
            sl.seg.iter().rev().sum()
        };
        let m = cells.len();
        for c in sl.boxes.len()..m.div_ceil(CHUNK) {
            sl.boxes.push(box_of(samples, m, c));
        }
        sl.extend_supers();
        self.meta[s as usize].len = sl.cells.len() as u32;
        self.slots[s as usize] = sl;
        true
    }

    /// Brings every path's obstacle sample up to date with `world` (generation
    /// `gen`): all paths when the world changed since the last call, else only the
    /// paths added since.
    pub(crate) fn sync_obstacles(&mut self, world: &World, gen: u64) {
        let all = self.world_gen != Some(gen);
        if !all && self.all_synced {
            return;
        }
        let occ = world.occupancy();
        for s in &self.order {
            let sl = &mut self.slots[*s as usize];
            if all || !sl.obstacle_synced {
                sl.obstacle = sl
                    .cells
                    .iter()
                    .position(|c| *c == NONE || occ[*c as usize])
                    .map(|e| e as u32);
                sl.obstacle_synced = true;
            }
        }
        self.world_gen = Some(gen);
        self.all_synced = true;
    }

    /// Records that `cells` became obstacles, the world now at generation `gen`
    /// (the index must have been synced with the world just before the change).
    pub(crate) fn mark_obstacles(&mut self, cells: impl Iterator<Item = Cell>, gen: u64) {
        let Some(grid) = &self.grid else { return };
        for c in cells {
            if !grid.contains(c) {
                continue;
            }
            let f = grid.index(c) as u32;
            let mut cur = self.head[f as usize];
            while cur != NONE {
                let e = self.pool[cur as usize];
                if self.valid(&e, f) {
                    let sl = &mut self.slots[e.slot as usize];
                    if sl.obstacle.is_none_or(|o| e.from_end < o) {
                        sl.obstacle = Some(e.from_end);
                    }
                }
                cur = e.next;
            }
        }
        self.world_gen = Some(gen);
    }

    /// Calls `f(pos, i)` for every sample `i` of a stored path (at position `pos`
    /// of the set's order) in the cell with flat index `cell`.
    #[inline]
    pub(crate) fn for_each_in(&self, cell: usize, mut f: impl FnMut(usize, usize)) {
        self.for_each_entry(cell, |pos, i, _, _| f(pos, i));
    }

    /// Whether entry `e` of cell `f` counts: its slot is alive and, unless the slot
    /// has no stale entries, its path's sample at that index still lies in `f`.
    #[inline]
    fn valid(&self, e: &Entry, f: u32) -> bool {
        let m = &self.meta[e.slot as usize];
        m.alive
            && (m.clean || self.slots[e.slot as usize].cells.get(e.from_end as usize) == Some(&f))
    }

    /// [`PathIndex::for_each_in`] with, per sample, the path's length to its end
    /// from it ([`PathIndex::rest`]) and whether the sample is exactly the cell's
    /// centre: `f(pos, i, rest, centered)`.
    #[inline]
    pub(crate) fn for_each_entry(&self, cell: usize, mut f: impl FnMut(usize, usize, f64, bool)) {
        let mut cur = self.head[cell];
        while cur != NONE {
            let e = &self.pool[cur as usize];
            if self.valid(e, cell as u32) {
                let m = &self.meta[e.slot as usize];
                f(
                    m.pos as usize,
                    (m.len - 1 - e.from_end) as usize,
                    e.rest,
                    m.centered,
                );
            }
            cur = e.next;
        }
    }

    /// Whether a stored path passes a cell within `rad` cells of `c` on every axis
    /// (on the x-y plane in 2D).
    pub(crate) fn any_in_window(&self, c: Cell, rad: i32) -> bool {
        let Some(grid) = &self.grid else { return false };
        let [nx, ny, nz] = grid.shape.map(|v| v as i32);
        let rz = if grid.dims == 3 { rad } else { 0 };
        let range = |v: i32, r: i32, n: i32| (v - r).max(0)..(v + r + 1).min(n);
        for z in range(c.z, rz, nz) {
            for y in range(c.y, rad, ny) {
                let row = (nx as usize) * (y as usize + ny as usize * z as usize);
                for x in range(c.x, rad, nx) {
                    let f = row + x as usize;
                    let mut cur = self.head[f];
                    while cur != NONE {
                        let e = &self.pool[cur as usize];
                        if self.valid(e, f as u32) {
                            return true;
                        }
                        cur = e.next;
                    }
                }
            }
        }
        false
    }

    /// Per axis, the range of grid cells whose centre may lie within `sqrt(r2)` of
    /// `x` (with a margin far above rounding), `None` when none does.
    fn cell_box(&self, x: &Point, r2: f64) -> Option<[(usize, usize); 3]> {
        let grid = self.grid.as_ref()?;
        let r = r2.sqrt() / grid.resolution;
        let mut out = [(0usize, 0usize); 3];
        for k in 0..grid.dims {
            let m = x[k] / grid.resolution - 0.5;
            let eps = 1e-9 * (1.0 + m.abs() + r);
            let lo = (m - r - eps).ceil().max(0.0);
            let hi = (m + r + eps).floor().min(grid.shape[k] as f64 - 1.0);
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return None;
            }
            out[k] = (lo as usize, hi as usize);
        }
        Some(out)
    }

    /// Step 8, which stored paths the obstacle blocks: for each path (by position),
    /// the index of its last sample within `sqrt(r2)` of `x` or in one of `cells`,
    /// `None` for paths with neither; `samples(pos)` gives a path's samples.
    pub(crate) fn last_near<'a>(
        &self,
        x: &Point,
        r2: f64,
        cells: &[Cell],
        samples: impl Fn(usize) -> &'a [Point],
        last: &mut [Option<usize>],
    ) {
        last.iter_mut().for_each(|l| *l = None);
        let Some(grid) = &self.grid else { return };
        let mut note = |pos: usize, i: usize| {
            if last[pos].is_none_or(|l| i > l) {
                last[pos] = Some(i);
            }
        };
        if let Some(b) = self.cell_box(x, r2) {
            let [nx, ny, _] = grid.shape;
            for z in b[2].0..=b[2].1 {
                for y in b[1].0..=b[1].1 {
                    for xx in b[0].0..=b[0].1 {
                        let f = xx + nx * (y + ny * z);
                        // A sample that is its cell's centre (the normal case) needs
                        // no look at the path's samples.
                        let c = grid.center(Cell::new(xx as i32, y as i32, z as i32));
                        let cd2 = (c - x).norm_squared();
                        self.for_each_entry(f, |pos, i, _, centered| {
                            let d2 = if centered {
                                cd2
                            } else {
                                (samples(pos)[i] - x).norm_squared()
                            };
                            if d2 <= r2 {
                                note(pos, i);
                            }
                        });
                    }
                }
            }
        }
        for s in self.order.iter().filter(|_| self.any_outside) {
            let sl = &self.slots[*s as usize];
            for e in &sl.outside {
                let i = sl.cells.len() - 1 - *e as usize;
                if (samples(sl.pos)[i] - x).norm_squared() <= r2 {
                    note(sl.pos, i);
                }
            }
        }
        for c in cells {
            if grid.contains(*c) {
                self.for_each_in(grid.index(*c), &mut note);
            }
        }
    }

    /// The index of the sample of the path at `pos` nearest to `x`, the first of
    /// equal distances (0 when no distance is below infinity), as a forward scan
    /// with a strict comparison finds it.
    pub(crate) fn nearest(&self, pos: usize, samples: &[Point], x: &Point) -> usize {
        let mut q = Nearest {
            samples,
            x,
            best: (f64::INFINITY, 0),
        };
        self.visit(pos, samples.len(), &mut q);
        q.best.1
    }

    /// Step 8, whether the part of the path at `pos` near the obstacle, whose last
    /// sample is `last`, is not behind the vehicle at `x`: whether
    /// [`PathIndex::nearest`] is at most `last`, i.e. no sample after `last` is
    /// strictly nearer to `x` than the nearest up to `last`. Bounds the nearest up to
    /// `last` by the samples just before it, then looks after `last` only for one
    /// strictly nearer than that bound; only then is the nearest sample computed.
    pub(crate) fn ahead(&self, pos: usize, samples: &[Point], x: &Point, last: usize) -> bool {
        let n = samples.len();
        if last + 1 >= n {
            return true;
        }
        let bound = samples[last.saturating_sub(CHUNK)..=last]
            .iter()
            .map(|s| (s - x).norm_squared())
            .fold(f64::INFINITY, f64::min);
        if !self.any_nearer_after(pos, samples, x, last, bound) {
            // Every sample after `last` is at least as far as one up to `last`.
            return true;
        }
        self.nearest(pos, samples, x) <= last
    }

    /// Whether a sample after index `i` of the path at `pos` lies strictly nearer
    /// to `x` than `sqrt(bound)`: `min_d2_after(pos, samples, x, i, bound) < bound`,
    /// skipping every super-chunk and chunk whose box bound is not below `bound`.
    pub(crate) fn any_nearer_after(
        &self,
        pos: usize,
        samples: &[Point],
        x: &Point,
        i: usize,
        bound: f64,
    ) -> bool {
        // A squared distance is never below 0 (nor below NaN).
        if bound.is_nan() || bound <= 0.0 {
            return false;
        }
        let sl = &self.slots[self.order[pos] as usize];
        let n = samples.len();
        let below = n - 1 - i;
        let chunks = below.div_ceil(CHUNK);
        for k in 0..below.div_ceil(SUPER * CHUNK) {
            if box_bound(&sl.supers[k], x) >= bound {
                continue;
            }
            for c in k * SUPER..((k + 1) * SUPER).min(chunks) {
                if box_bound(&sl.boxes[c], x) >= bound {
                    continue;
                }
                for e in c * CHUNK..((c + 1) * CHUNK).min(below) {
                    if (samples[n - 1 - e] - x).norm_squared() < bound {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// The smallest `(s - x).norm_squared()` over the samples after index `i` of the
    /// path at `pos` (infinity when there are none), or, once a value below `floor`
    /// is found, that value (the caller only needs to know it is below `floor`).
    pub(crate) fn min_d2_after(
        &self,
        pos: usize,
        samples: &[Point],
        x: &Point,
        i: usize,
        floor: f64,
    ) -> f64 {
        let mut q = MinAfter {
            samples,
            x,
            best: f64::INFINITY,
            floor,
        };
        self.visit(pos, samples.len() - 1 - i, &mut q);
        q.best
    }

    /// Visits the chunks of the path at `pos` holding from-the-end samples below
    /// `below`: the super-chunk, then the chunk, with the smallest bound first, then
    /// the others in order, each unless `q` prunes it by its bound.
    fn visit(&self, pos: usize, below: usize, q: &mut impl ChunkQuery) {
        let sl = &self.slots[self.order[pos] as usize];
        let supers = below.div_ceil(SUPER * CHUNK);
        let seed = argmin_bound(&sl.supers[..supers], q.x());
        if seed != usize::MAX {
            visit_super(sl, seed, below, q);
        }
        for k in 0..supers {
            if k == seed || q.done() {
                continue;
            }
            let e1 = ((k + 1) * SUPER * CHUNK).min(below);
            if !q.prune(box_bound(&sl.supers[k], q.x()), e1) {
                visit_super(sl, k, below, q);
            }
        }
    }

    /// The join's "rest" of the path at `pos` from sample `i`: the length to its end
    /// along the moves, as the switch sums it from the end.
    #[cfg(test)]
    pub(crate) fn rest(&self, pos: usize, i: usize) -> f64 {
        let sl = &self.slots[self.order[pos] as usize];
        sl.rest[sl.rest.len() - 1 - i]
    }

    /// Whether a sample after index `i` of the path at `pos` lies in a known
    /// obstacle cell (or off the grid).
    pub(crate) fn obstacle_after(&self, pos: usize, i: usize) -> bool {
        let sl = &self.slots[self.order[pos] as usize];
        sl.obstacle
            .is_some_and(|e| (e as usize) < sl.cells.len() - 1 - i)
    }

    /// Test support: the index agrees with a recomputation from `paths` (entries,
    /// suffix sums, segments, boxes) and, when it was last synced with the world at
    /// generation `gen`, with `world` (obstacle samples).
    #[cfg(test)]
    pub(crate) fn check<'a>(
        &self,
        world: Option<(&World, u64)>,
        paths: impl Iterator<Item = (&'a [Cell], &'a [Point])>,
    ) -> Result<(), String> {
        let paths: Vec<_> = paths.collect();
        let Some(grid) = self.grid.clone() else {
            return if paths.is_empty() {
                Ok(())
            } else {
                Err("not built".into())
            };
        };
        let mut fresh = PathIndex::default();
        fresh.rebuild(&grid, paths.iter().copied());
        if fresh.order.len() != self.order.len() {
            return Err("path count".into());
        }
        for (pos, (cells, samples)) in paths.iter().enumerate() {
            let a = &self.slots[self.order[pos] as usize];
            let b = &fresh.slots[fresh.order[pos] as usize];
            if a.pos != pos || !a.alive {
                return Err(format!("slot of {pos}"));
            }
            let m = &self.meta[self.order[pos] as usize];
            let centered = cells
                .iter()
                .zip(samples.iter())
                .all(|(c, x)| !grid.contains(*c) || *x == grid.center(*c));
            if !m.alive
                || m.pos as usize != pos
                || m.len as usize != cells.len()
                || m.centered != centered
                || (m.clean && !a.stale_runs.is_empty())
            {
                return Err(format!("meta of {pos}"));
            }
            if a.cells != b.cells || a.outside != b.outside || a.simple != b.simple {
                return Err(format!("cells of {pos}"));
            }
            if a.rest != b.rest
                || a.seg != b.seg
                || a.seg_sum != b.seg_sum
                || a.run != b.run
                || a.boxes != b.boxes
                || a.supers != b.supers
            {
                return Err(format!("rest / seg / boxes of {pos}"));
            }
            let len: f64 = a.seg.iter().rev().sum();
            if len != crate::world::polyline_length(samples) {
                return Err(format!("length of {pos}"));
            }
            if let Some(w) = world
                .filter(|(_, g)| self.world_gen == Some(*g))
                .map(|w| w.0)
            {
                let ob = cells
                    .iter()
                    .rposition(|c| w.is_obstacle(*c))
                    .map(|j| (cells.len() - 1 - j) as u32);
                if a.obstacle_synced && a.obstacle != ob {
                    return Err(format!("obstacle of {pos}: {:?} vs {:?}", a.obstacle, ob));
                }
            }
            for (i, c) in cells.iter().enumerate() {
                if !grid.contains(*c) {
                    continue;
                }
                let mut n = 0;
                self.for_each_in(grid.index(*c), |p, j| {
                    if p == pos && j == i {
                        n += 1;
                    }
                });
                if n != 1 {
                    return Err(format!("entry of {pos} sample {i}: {n}"));
                }
            }
        }
        let mut live = 0;
        for f in 0..self.head.len() {
            self.for_each_in(f, |_, _| live += 1);
            let mut cur = self.head[f];
            while cur != NONE {
                let e = self.pool[cur as usize];
                let sl = &self.slots[e.slot as usize];
                let valid = sl.alive && sl.cells.get(e.from_end as usize) == Some(&(f as u32));
                if valid && e.rest != sl.rest[e.from_end as usize] {
                    return Err(format!(
                        "rest of entry ({}, {}) in cell {f}",
                        e.slot, e.from_end
                    ));
                }
                if valid != self.valid(&e, f as u32) {
                    return Err(format!(
                        "validity of entry ({}, {}) in cell {f}",
                        e.slot, e.from_end
                    ));
                }
                let listed = !sl.alive || sl.stale_entries().any(|p| p == (f as u32, e.from_end));
                if !valid && !listed {
                    return Err(format!(
                        "entry ({}, {}) in cell {f} is lost",
                        e.slot, e.from_end
                    ));
                }
                cur = e.next;
            }
        }
        let want: usize = paths
            .iter()
            .map(|(c, _)| c.iter().filter(|c| grid.contains(**c)).count())
            .sum();
        if live != want {
            return Err(format!("{live} live entries, {want} samples"));
        }
        Ok(())
    }
}
