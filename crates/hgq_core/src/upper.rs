//! The upper level of the hierarchy (paper 3.1): block statistics from the
//! (uncertain) obstacle estimates, the block reward `r = a*h1 + b*(h2 + h3)`, and
//! tabular epsilon-greedy Q-learning over blocks that yields the block route from the
//! start block to the goal block.
//!
//! Also home of [`PlanError`], the error of every planning call in this crate.

use crate::blocks::{Block, BlockGrid};
use crate::obstacle::ObstacleEstimate;
use crate::params::{HgqParams, ParamError};
use crate::world::Point;
use rand::Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a planning call refused its input. Planning never panics and never loops
/// forever; bad input comes back as one of these.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlanError {
    /// A parameter is out of range.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// A point is not finite or lies outside the map.
    #[error("{key}: {point:?} is outside the map or not finite")]
    OutsideMap { key: &'static str, point: Vec<f64> },
    /// A point lies in a known obstacle cell.
    #[error("{key}: {point:?} lies inside a known obstacle")]
    InsideObstacle { key: &'static str, point: Vec<f64> },
    /// A block is not part of the block grid.
    #[error("{key}: block {block:?} is not on the block grid")]
    NoSuchBlock { key: &'static str, block: Block },
    /// The block split or the map does not fit (wrong lengths, too many blocks, ...).
    #[error("bad input: {0}")]
    BadInput(String),
}

/// Statistics of one block (paper 3.1), from the obstacle estimates whose mean lies
/// in it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BlockStats {
    /// Obstacles in the block.
    pub count: usize,
    /// h1: the sum of the obstacles' rewards (`obstacle_reward` each).
    pub h1: f64,
    /// h2: the variance of the obstacles' positions along x (m^2), including each
    /// estimate's own variance.
    pub h2: f64,
    /// h3: the same along y.
    pub h3: f64,
    /// h4: the same along z (3D only; 0 in 2D).
    pub h4: f64,
    /// The block reward r = a*h1 + b*(h2 + h3 (+ h4)).
    pub reward: f64,
}

/// Block statistics and rewards (paper 3.1, `r = a*h1 + b*(h2 + h3)`), one per block
/// in `bg.index` order.
///
/// Each obstacle estimate is counted in the block holding its mean (estimates whose
/// mean is not finite or lies outside the map are ignored). The "variance of rewards"
/// along an axis is the variance of the equal-weight mixture of the block's obstacle
/// estimates: the variance of their means plus the mean of their own variances
/// (`ObstacleEstimate::var` is isotropic, so it adds on each axis). A block with no
/// obstacle has h1 = h2 = h3 = h4 = 0 and reward 0; a block with one exactly known
/// obstacle has variance 0 and reward `a * obstacle_reward`.
pub fn block_stats(
    bg: &BlockGrid,
    obstacles: &[ObstacleEstimate],
    p: &HgqParams,
) -> Vec<BlockStats> {
    let n = bg.len();
    let dims = bg.grid.dims;
    let mut count = vec![0usize; n];
    let mut sum = vec![[0.0f64; 3]; n];
    let mut sum2 = vec![[0.0f64; 3]; n];
    let mut var = vec![0.0f64; n];
    for o in obstacles {
        if !o.is_valid() {
            continue;
        }
        let Some(b) = bg.block_of_point(&o.mean) else {
            continue;
        };
        let i = bg.index(b);
        count[i] += 1;
        var[i] += o.var;
        for ax in 0..dims {
            sum[i][ax] += o.mean[ax];
            sum2[i][ax] += o.mean[ax] * o.mean[ax];
        }
    }
    (0..n)
        .map(|i| {
            let c = count[i];
            if c == 0 {
                return BlockStats::default();
            }
            let cf = c as f64;
            let own = var[i] / cf;
            let mut h = [0.0f64; 3];
            for ax in 0..dims {
                let m = sum[i][ax] / cf;
                h[ax] = (sum2[i][ax] / cf - m * m).max(0.0) + own;
            }
            let h1 = cf * p.obstacle_reward;
            let reward = p.a * h1 + p.b * (h[0] + h[1] + h[2]);
            BlockStats {
                count: c,
                h1,
                h2: h[0],
                h3: h[1],
                h4: h[2],
                reward,
            }
        })
        .collect()
}

/// The result of the upper level: the block route and what learning it cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockRoute {
    /// Face-adjacent blocks from the start block to the goal block, no block twice.
    pub blocks: Vec<Block>,
    /// Episodes of Q-learning run.
    pub episodes: usize,
    /// Environment steps (block transitions) taken while learning.
    pub steps: u64,
    /// The learned Q table, `q[bg.index(b) * bg.action_count() + a]` for action `a`
    /// of `BlockGrid::step`. Entries of actions that leave the block grid stay 0 and
    /// are never used.
    pub q: Vec<f64>,
}

/// Episodes in a row whose largest Q change is below [`UPPER_STABLE_TOL`] (relative
/// to the largest |Q|) after which learning stops early.
pub const UPPER_STABLE_EPISODES: usize = 20;
/// Relative Q change under which an episode counts as stable.
pub const UPPER_STABLE_TOL: f64 = 1e-6;

/// The reward of entering block `to` (paper 3.1 with the project's step and goal
/// rewards): the goal block gives `block_goal_reward` (and ends the episode), any
/// other block its reward `r` plus `block_step_reward`.
fn enter_reward(
    bg: &BlockGrid,
    stats: &[BlockStats],
    to: Block,
    goal: Block,
    p: &HgqParams,
) -> f64 {
    if to == goal {
        p.block_goal_reward
    } else {
        stats[bg.index(to)].reward + p.block_step_reward
    }
}

fn max_q(bg: &BlockGrid, q: &[f64], b: Block) -> f64 {
    let na = bg.action_count();
    let base = bg.index(b) * na;
    (0..na)
        .filter(|a| bg.step(b, *a).is_some())
        .map(|a| q[base + a])
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Tabular epsilon-greedy Q-learning over blocks (paper 3.1, step 3), with the
/// standard update `Q(s,a) += alpha * (r + gamma * max_a' Q(s',a') - Q(s,a))` (the
/// paper's eq. 1 is misprinted). Its `gamma` is [`HgqParams::block_discount`]: the
/// paper's 0.5 on a paper-sized split, 1 (a route of least total block cost) on a
/// finer one.
///
/// Actions are the face neighbours (`BlockGrid::step`). Every episode starts in
/// `start` and ends on entering `goal` (terminal) or after `8 * blocks + 16` steps.
/// Greedy ties are broken at random, so the first episodes are random walks.
/// Learning runs [`HgqParams::block_episode_budget`] episodes (300 on the
/// paper's 3 x 3, 3 per block on a split of more than 100), or stops earlier once the greedy route
/// reaches the goal and [`UPPER_STABLE_EPISODES`] episodes in a row changed no Q by
/// more than [`UPPER_STABLE_TOL`] of the largest |Q|.
///
/// The route is the greedy policy from `start` with a visited set: at each block the
/// unvisited neighbour of highest Q; at a dead end it backtracks (a best-first search
/// ordered by the learned Q), so the route never loops, always consists of adjacent
/// blocks and always ends at `goal` (the block grid is connected). Blocks full of
/// obstacles only have a very low reward: the route is geometric, and whether it can
/// be driven is the lower level's question.
pub fn learn_block_route(
    bg: &BlockGrid,
    stats: &[BlockStats],
    start: Block,
    goal: Block,
    p: &HgqParams,
    rng: &mut impl Rng,
) -> Result<BlockRoute, PlanError> {
    p.validate()?;
    if !bg.contains(start) {
        return Err(PlanError::NoSuchBlock {
            key: "start",
            block: start,
        });
    }
    if !bg.contains(goal) {
        return Err(PlanError::NoSuchBlock {
            key: "goal",
            block: goal,
        });
    }
    if stats.len() != bg.len() {
        return Err(PlanError::BadInput(format!(
            "block stats: expected {} entries, got {}",
            bg.len(),
            stats.len()
        )));
    }
    if stats.iter().any(|s| !s.reward.is_finite()) {
        return Err(PlanError::BadInput("block stats: reward not finite".into()));
    }
    let na = bg.action_count();
    let gamma = p.block_discount(bg);
    let mut q = vec![0.0f64; bg.len() * na];
    let max_steps = 8 * bg.len() + 16;
    let mut steps = 0u64;
    let mut episodes = 0usize;
    let mut stable = 0usize;
    let mut valid: Vec<usize> = Vec::with_capacity(na);
    if start != goal {
        for _ in 0..p.block_episode_budget(bg) {
            episodes += 1;
            let mut s = start;
            let mut max_change = 0.0f64;
            for _ in 0..max_steps {
                valid.clear();
                valid.extend((0..na).filter(|a| bg.step(s, *a).is_some()));
                let base = bg.index(s) * na;
                let a = if rng.gen::<f64>() < p.block_epsilon {
                    valid[rng.gen_range(0..valid.len())]
                } else {
                    let best = valid
                        .iter()
                        .map(|a| q[base + a])
                        .fold(f64::NEG_INFINITY, f64::max);
                    let ties: Vec<usize> = valid
                        .iter()
                        .copied()
                        .filter(|a| q[base + a] == best)
                        .collect();
                    ties[rng.gen_range(0..ties.len())]
                };
                let Some(n) = bg.step(s, a) else { break };
                steps += 1;
                let r = enter_reward(bg, stats, n, goal, p);
                let future = if n == goal { 0.0 } else { max_q(bg, &q, n) };
                let old = q[base + a];
                let new = old + p.alpha * (r + gamma * future - old);
                q[base + a] = new;
                max_change = max_change.max((new - old).abs());
                s = n;
                if s == goal {
                    break;
                }
            }
            let scale = q.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
            if max_change <= UPPER_STABLE_TOL * scale {
                stable += 1;
            } else {
                stable = 0;
            }
            if stable >= UPPER_STABLE_EPISODES && greedy_reaches(bg, &q, start, goal) {
                break;
            }
        }
    }
    let blocks = extract_route(bg, &q, start, goal);
    Ok(BlockRoute {
        blocks,
        episodes,
        steps,
        q,
    })
}

/// Whether the plain greedy policy (no backtracking) reaches `goal` without
/// revisiting a block.
fn greedy_reaches(bg: &BlockGrid, q: &[f64], start: Block, goal: Block) -> bool {
    let na = bg.action_count();
    let mut seen = vec![false; bg.len()];
    let mut s = start;
    while s != goal {
        seen[bg.index(s)] = true;
        let base = bg.index(s) * na;
        let best = (0..na)
            .filter_map(|a| bg.step(s, a).map(|n| (a, n)))
            .max_by(|x, y| q[base + x.0].total_cmp(&q[base + y.0]));
        match best {
            Some((_, n)) if !seen[bg.index(n)] => s = n,
            _ => return false,
        }
    }
    true
}

/// Greedy route with a visited set and backtracking, ordered by Q (see
/// [`learn_block_route`]).
fn extract_route(bg: &BlockGrid, q: &[f64], start: Block, goal: Block) -> Vec<Block> {
    let na = bg.action_count();
    let mut seen = vec![false; bg.len()];
    let mut stack = vec![start];
    seen[bg.index(start)] = true;
    while let Some(&s) = stack.last() {
        if s == goal {
            break;
        }
        let base = bg.index(s) * na;
        let next = (0..na)
            .filter_map(|a| bg.step(s, a).map(|n| (a, n)))
            .filter(|(_, n)| !seen[bg.index(*n)])
            .max_by(|x, y| q[base + x.0].total_cmp(&q[base + y.0]).then(y.0.cmp(&x.0)));
        match next {
            Some((_, n)) => {
                seen[bg.index(n)] = true;
                stack.push(n);
            }
            None => {
                stack.pop();
            }
        }
    }
    stack
}

/// The upper level on what is known (paper step 3): the block statistics of
/// `obstacles` and the block route from `from` to `to` learned on them
/// ([`block_stats`], [`learn_block_route`]). The one upper-level step both the
/// block_planner node's core and the lower level's own route (off the given
/// route, [`crate::planner::HgqPlanner::relearn`]) take. Returns the route and the
/// statistics it was learned on.
pub fn plan_block_route<R: Rng>(
    blocks: &BlockGrid,
    obstacles: &[ObstacleEstimate],
    from: Block,
    to: Block,
    params: &HgqParams,
    rng: &mut R,
) -> Result<(BlockRoute, Vec<BlockStats>), PlanError> {
    let stats = block_stats(blocks, obstacles, params);
    let route = learn_block_route(blocks, &stats, from, to, params, rng)?;
    Ok((route, stats))
}

/// Why a list of points is not a block route.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RouteError {
    #[error("block route is empty")]
    Empty,
    #[error("block {0:?} of the route is not on the map")]
    OffMap(Block),
    #[error("block route point {index} {point:?} is outside the map or not finite")]
    Outside { index: usize, point: [f64; 3] },
    #[error("block route blocks {a:?} and {b:?} are not face neighbours")]
    NotAdjacent { a: Block, b: Block },
}

/// Points (e.g. the poses of `/hgq/block_route`) back to blocks: the block of
/// each point, consecutive repeats merged. Consecutive blocks must share a face.
pub fn route_from_points(blocks: &BlockGrid, points: &[Point]) -> Result<Vec<Block>, RouteError> {
    if points.is_empty() {
        return Err(RouteError::Empty);
    }
    let mut out: Vec<Block> = Vec::with_capacity(points.len());
    for (index, p) in points.iter().enumerate() {
        let mut q = *p;
        if blocks.grid.dims == 2 {
            q.z = 0.0;
        }
        let b = blocks.block_of_point(&q).ok_or(RouteError::Outside {
            index,
            point: [p.x, p.y, p.z],
        })?;
        match out.last() {
            Some(&last) if last == b => {}
            Some(&last) if !last.is_adjacent(b) => {
                return Err(RouteError::NotAdjacent { a: last, b })
            }
            _ => out.push(b),
        }
    }
    Ok(out)
}

/// Whether a block route leads to the block holding `goal` (a route planned for
/// an older goal does not).
pub fn route_ends_at(blocks: &BlockGrid, route: &[Block], goal: &Point) -> bool {
    let mut g = *goal;
    if blocks.grid.dims == 2 {
        g.z = 0.0;
    }
    match (route.last(), blocks.block_of_point(&g)) {
        (Some(last), Some(b)) => *last == b,
        _ => false,
    }
}

/// Whether `route` is a block route of `blocks`: not empty, every block on the
/// map, consecutive blocks face neighbours (the upper level's moves, paper 3.1).
/// The one check of a route, wherever it comes from.
pub fn check_route(blocks: &BlockGrid, route: &[Block]) -> Result<(), RouteError> {
    if route.is_empty() {
        return Err(RouteError::Empty);
    }
    if let Some(b) = route.iter().find(|b| !blocks.contains(**b)) {
        return Err(RouteError::OffMap(*b));
    }
    match route.windows(2).find(|w| !w[0].is_adjacent(w[1])) {
        Some(w) => Err(RouteError::NotAdjacent { a: w[0], b: w[1] }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::viz::route_centres;
    use crate::world::{Grid, Point};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn ob(x: f64, y: f64, var: f64) -> ObstacleEstimate {
        ObstacleEstimate {
            mean: Point::new(x, y, 0.0),
            var,
            hits: 3,
        }
    }

    #[test]
    fn stats_follow_the_paper_formula() {
        let g = Grid::cells2(20, 20);
        let bg = BlockGrid::new(&g, &[3, 3]).unwrap();
        let p = HgqParams::default();
        // Two obstacles in block (0,0) at x = 1 and 3 (var_x = 1), same y, own var 0.5.
        let obs = [ob(1.0, 2.0, 0.5), ob(3.0, 2.0, 0.5), ob(10.0, 10.0, 0.0)];
        let s = block_stats(&bg, &obs, &p);
        assert_eq!(s.len(), 9);
        let b00 = s[bg.index(Block::new(0, 0, 0))];
        assert_eq!(b00.count, 2);
        assert_eq!(b00.h1, -200.0);
        assert!((b00.h2 - 1.5).abs() < 1e-12, "{}", b00.h2);
        assert!((b00.h3 - 0.5).abs() < 1e-12, "{}", b00.h3);
        assert_eq!(b00.h4, 0.0);
        assert!((b00.reward - (-200.0 - 2.0 * 2.0)).abs() < 1e-12);
        let b11 = s[bg.index(Block::new(1, 1, 0))];
        assert_eq!(
            (b11.count, b11.h1, b11.h2, b11.reward),
            (1, -100.0, 0.0, -100.0)
        );
        assert_eq!(s[bg.index(Block::new(2, 2, 0))], BlockStats::default());
        // Invalid and outside estimates are ignored.
        let s2 = block_stats(&bg, &[ob(f64::NAN, 1.0, 0.0), ob(30.0, 1.0, 0.0)], &p);
        assert!(s2.iter().all(|b| b.count == 0));
    }

    /// On a fine split of a map with obstacles everywhere, the discounted upper
    /// level (gamma 0.5) wanders from one light block to the next; the default
    /// (undiscounted beyond 3 x 3) takes a route of the fewest blocks.
    #[test]
    fn fine_splits_get_short_routes() {
        use rand::Rng;
        let g = Grid::cells2(200, 200);
        let bg = BlockGrid::new(&g, &[13, 13]).unwrap();
        let shortest = 13 + 13 - 1;
        let (mut undiscounted, mut discounted) = (0, 0);
        for seed in 0..3u64 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let obs: Vec<ObstacleEstimate> = g
                .cells()
                .filter(|_| rng.gen::<f64>() < 0.2)
                .map(|c| ObstacleEstimate::exact(g.center(c)))
                .collect();
            let (from, to) = (Block::new(0, 0, 0), Block::new(12, 12, 0));
            let p = HgqParams::default();
            let s = block_stats(&bg, &obs, &p);
            let r = learn_block_route(&bg, &s, from, to, &p, &mut rng).unwrap();
            assert_eq!(r.blocks.len(), shortest, "seed {seed}");
            assert!(check_route(&bg, &r.blocks).is_ok());
            undiscounted += r.blocks.len();
            let half = HgqParams {
                block_gamma: Some(0.5),
                ..p
            };
            let r = learn_block_route(&bg, &s, from, to, &half, &mut rng).unwrap();
            discounted += r.blocks.len();
        }
        assert!(
            discounted > undiscounted + 6,
            "{discounted} vs {undiscounted}"
        );
    }

    /// 32 x 32 blocks need more than 300 episodes for a route of fewest blocks.
    #[test]
    fn many_blocks_get_episodes_per_block() {
        use rand::Rng;
        let g = Grid::cells2(320, 320);
        let bg = BlockGrid::new(&g, &[32, 32]).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let obs: Vec<ObstacleEstimate> = g
            .cells()
            .filter(|_| rng.gen::<f64>() < 0.2)
            .map(|c| ObstacleEstimate::exact(g.center(c)))
            .collect();
        let p = HgqParams::default();
        let s = block_stats(&bg, &obs, &p);
        let (from, to) = (Block::new(0, 0, 0), Block::new(31, 31, 0));
        let r = learn_block_route(&bg, &s, from, to, &p, &mut rng).unwrap();
        assert_eq!(r.blocks.len(), 63);
        assert!(r.episodes > 300 && r.episodes <= 3 * 1024, "{}", r.episodes);
        let floor = HgqParams {
            block_episodes_per_block: 0,
            ..p
        };
        let r = learn_block_route(&bg, &s, from, to, &floor, &mut rng).unwrap();
        assert!(r.episodes <= 300);
        assert!(r.blocks.len() > 63, "{}", r.blocks.len());
    }

    #[test]
    fn stats_in_3d_use_h4() {
        let g = Grid::cells3(10, 10, 10);
        let bg = BlockGrid::new(&g, &[2, 2, 2]).unwrap();
        let p = HgqParams::default();
        let obs = [
            ObstacleEstimate::exact(Point::new(1.0, 1.0, 1.0)),
            ObstacleEstimate::exact(Point::new(1.0, 1.0, 3.0)),
        ];
        let s = block_stats(&bg, &obs, &p)[0];
        assert_eq!(s.count, 2);
        assert!((s.h4 - 1.0).abs() < 1e-12);
        assert!((s.reward - (-200.0 - 2.0)).abs() < 1e-12);
    }

    #[test]
    fn route_avoids_the_bad_block() {
        let g = Grid::cells2(30, 30);
        let bg = BlockGrid::new(&g, &[3, 3]).unwrap();
        let p = HgqParams::default();
        // Many obstacles in the centre block and the top-left one.
        let mut obs = Vec::new();
        for k in 0..10 {
            obs.push(ob(12.0 + k as f64 * 0.5, 14.0, 0.1));
            obs.push(ob(2.0 + k as f64 * 0.5, 25.0, 0.1));
        }
        let stats = block_stats(&bg, &obs, &p);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let r = learn_block_route(
            &bg,
            &stats,
            Block::new(0, 0, 0),
            Block::new(2, 2, 0),
            &p,
            &mut rng,
        )
        .unwrap();
        assert_eq!(r.blocks.first(), Some(&Block::new(0, 0, 0)));
        assert_eq!(r.blocks.last(), Some(&Block::new(2, 2, 0)));
        assert_eq!(r.blocks.len(), 5, "{:?}", r.blocks);
        assert!(!r.blocks.contains(&Block::new(1, 1, 0)));
        assert!(!r.blocks.contains(&Block::new(0, 2, 0)));
        for w in r.blocks.windows(2) {
            assert!(w[0].is_adjacent(w[1]));
        }
        assert!(r.steps > 0 && r.episodes > 0 && r.episodes <= p.block_episodes);
        assert_eq!(r.q.len(), 9 * 4);
        // Deterministic under a seed.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let r2 = learn_block_route(
            &bg,
            &stats,
            Block::new(0, 0, 0),
            Block::new(2, 2, 0),
            &p,
            &mut rng,
        )
        .unwrap();
        assert_eq!(r, r2);
    }

    #[test]
    fn route_is_valid_even_with_few_episodes_and_bad_input_is_an_error() {
        let g = Grid::cells2(40, 40);
        let bg = BlockGrid::new(&g, &[5, 5]).unwrap();
        let p = HgqParams {
            block_episodes: 1,
            block_episodes_per_block: 0,
            ..Default::default()
        };
        let stats = vec![BlockStats::default(); 25];
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let r = learn_block_route(
                &bg,
                &stats,
                Block::new(4, 0, 0),
                Block::new(0, 4, 0),
                &p,
                &mut rng,
            )
            .unwrap();
            assert_eq!(r.blocks[0], Block::new(4, 0, 0));
            assert_eq!(*r.blocks.last().unwrap(), Block::new(0, 4, 0));
            let mut seen = std::collections::HashSet::new();
            for w in r.blocks.windows(2) {
                assert!(w[0].is_adjacent(w[1]));
            }
            assert!(r.blocks.iter().all(|b| seen.insert(*b)));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let same = learn_block_route(
            &bg,
            &stats,
            Block::new(1, 1, 0),
            Block::new(1, 1, 0),
            &p,
            &mut rng,
        )
        .unwrap();
        assert_eq!(same.blocks, vec![Block::new(1, 1, 0)]);
        assert!(matches!(
            learn_block_route(
                &bg,
                &stats,
                Block::new(9, 0, 0),
                Block::new(0, 0, 0),
                &p,
                &mut rng
            ),
            Err(PlanError::NoSuchBlock { key: "start", .. })
        ));
        assert!(matches!(
            learn_block_route(
                &bg,
                &stats[..3],
                Block::new(0, 0, 0),
                Block::new(1, 0, 0),
                &p,
                &mut rng
            ),
            Err(PlanError::BadInput(_))
        ));
        let bad = HgqParams {
            gamma: 2.0,
            ..Default::default()
        };
        assert!(matches!(
            learn_block_route(
                &bg,
                &stats,
                Block::new(0, 0, 0),
                Block::new(1, 0, 0),
                &bad,
                &mut rng
            ),
            Err(PlanError::Params(_))
        ));
    }

    #[test]
    fn converged_q_matches_the_bellman_fixed_point() {
        // 1 x 4 blocks, no obstacles, gamma 0.5: Q(enter goal) = 100, one block
        // earlier -1 + 0.5 * 100 = 49, then -1 + 0.5 * 49 = 23.5.
        let g = Grid::cells2(8, 2);
        let bg = BlockGrid::new(&g, &[4, 1]).unwrap();
        let p = HgqParams {
            block_episodes: 3000,
            block_episodes_per_block: 0,
            block_gamma: Some(0.5),
            ..Default::default()
        };
        let stats = vec![BlockStats::default(); 4];
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let r = learn_block_route(
            &bg,
            &stats,
            Block::new(0, 0, 0),
            Block::new(3, 0, 0),
            &p,
            &mut rng,
        )
        .unwrap();
        let right = 0; // FACE2[0] = +x
        let q = |b: i32| r.q[bg.index(Block::new(b, 0, 0)) * 4 + right];
        assert!((q(2) - 100.0).abs() < 1e-3, "{}", q(2));
        assert!((q(1) - 49.0).abs() < 1e-3, "{}", q(1));
        assert!((q(0) - 23.5).abs() < 1e-3, "{}", q(0));
        assert_eq!(r.blocks.len(), 4);
        // The default on 4 blocks per axis (more than the paper's 3) is
        // undiscounted: 100, 100 - 1, 100 - 2.
        let p = HgqParams {
            block_gamma: None,
            ..p
        };
        let r = learn_block_route(
            &bg,
            &stats,
            Block::new(0, 0, 0),
            Block::new(3, 0, 0),
            &p,
            &mut rng,
        )
        .unwrap();
        let q = |b: i32| r.q[bg.index(Block::new(b, 0, 0)) * 4 + right];
        assert!((q(2) - 100.0).abs() < 1e-3, "{}", q(2));
        assert!((q(1) - 99.0).abs() < 1e-3, "{}", q(1));
        assert!((q(0) - 98.0).abs() < 1e-3, "{}", q(0));
    }

    #[test]
    fn route_round_trip() {
        let bg = BlockGrid::new(&crate::world::Grid::cells2(20, 20), &[3, 3]).unwrap();
        let route = vec![
            Block::new(0, 0, 0),
            Block::new(1, 0, 0),
            Block::new(1, 1, 0),
            Block::new(2, 1, 0),
            Block::new(2, 2, 0),
        ];
        let pts = route_centres(&bg, &route);
        assert_eq!(route_from_points(&bg, &pts).unwrap(), route);
        assert!(route_ends_at(&bg, &route, &Point::new(15.5, 15.5, 0.0)));
        assert!(!route_ends_at(&bg, &route, &Point::new(1.5, 15.5, 0.0)));
        assert!(!route_ends_at(&bg, &[], &Point::new(15.5, 15.5, 0.0)));
        // Repeats merge; a z in 2D is ignored.
        let mut dup = pts.clone();
        dup.insert(1, Point::new(1.0, 1.0, 5.0));
        assert_eq!(route_from_points(&bg, &dup).unwrap(), route);
    }

    #[test]
    fn bad_routes_are_refused() {
        let bg = BlockGrid::new(&crate::world::Grid::cells2(20, 20), &[3, 3]).unwrap();
        assert_eq!(route_from_points(&bg, &[]), Err(RouteError::Empty));
        assert!(matches!(
            route_from_points(&bg, &[Point::new(f64::NAN, 1.0, 0.0)]),
            Err(RouteError::Outside { index: 0, .. })
        ));
        assert!(matches!(
            route_from_points(
                &bg,
                &[Point::new(1.0, 1.0, 0.0), Point::new(30.0, 1.0, 0.0)]
            ),
            Err(RouteError::Outside { index: 1, .. })
        ));
        assert!(matches!(
            route_from_points(
                &bg,
                &[Point::new(1.0, 1.0, 0.0), Point::new(18.0, 18.0, 0.0)]
            ),
            Err(RouteError::NotAdjacent { .. })
        ));
    }

    #[test]
    fn check_route_names_the_fault() {
        let bg = BlockGrid::new(&crate::world::Grid::cells2(20, 20), &[3, 3]).unwrap();
        assert_eq!(check_route(&bg, &[]), Err(RouteError::Empty));
        let off = Block::new(5, 0, 0);
        assert_eq!(check_route(&bg, &[off]), Err(RouteError::OffMap(off)));
        let (a, b) = (Block::new(0, 0, 0), Block::new(1, 1, 0));
        assert_eq!(
            check_route(&bg, &[a, b]),
            Err(RouteError::NotAdjacent { a, b })
        );
        assert_eq!(check_route(&bg, &[a, Block::new(1, 0, 0), b]), Ok(()));
    }
}
