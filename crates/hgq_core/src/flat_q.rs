//! Flat tabular Q-learning over the cells of a [`World`]: the baseline of the
//! paper's Fig. 1 ("the convergence difference between flat (FRL) and
//! hierarchical (HRL)").
//!
//! The update is the standard one (ARCHITECTURE: the paper's eq. 1 is misprinted):
//!
//! `Q(s,a) += alpha * (r + gamma * max_a' Q(s',a') - Q(s,a))`, with
//! `max_a' Q(s',a')` taken as 0 when `s'` is terminal.
//!
//! The environment (paper section 4: "the reward is 100 in target state, -100 in
//! obstacles states and zero in other states"; 4 actions in 2D):
//!
//! - the actions are the world's [`Connectivity`](crate::world::Connectivity)
//!   moves, deterministic (eq. 4);
//! - entering a goal cell: reward `+goal_reward` (+100), the episode ends;
//! - a move into an obstacle, off the grid, outside the learner's region, or
//!   diagonally across an obstacle corner: reward `obstacle_reward` (-100) and the
//!   agent **stays in place**, the episode goes on. Staying rather than ending
//!   the episode is the usual grid-world convention; it lets one episode explore
//!   past its first collision instead of restarting from the start;
//! - any other move: reward 0.
//!
//! Q starts at 0 everywhere (no optimism): the only signal is the goal's +100
//! and the collisions' -100. With gamma = 0.5 the goal's value `d` moves away is
//! `100 * 0.5^d`, which stays ordered in f64 up to d ~ 1000, so the greedy policy
//! still tells a shorter path from a longer one on any map this project plans on.
//!
//! Behaviour policy: epsilon-greedy; the greedy choice breaks ties uniformly at
//! random (so untried actions, all at 0, are tried in random order). Evaluation
//! ([`RegionQ::greedy_path`]) breaks ties by the lowest action index, so it is a
//! pure function of Q.
//!
//! The learner is [`RegionQ`], tabular Q restricted to a set of allowed cells with
//! a set of goal cells. [`FlatQ`] is the whole map with the world's goal; the
//! hierarchical lower level of [`crate::convergence`] uses the same `RegionQ` on a
//! block plus a margin, so both learners share every setting and every line of
//! the update.

use crate::params::HgqParams;
use crate::world::{Cell, World};
use rand::Rng;
use std::collections::VecDeque;

/// Default exploration rate of a fresh learner.
pub const DEFAULT_EPSILON: f64 = 0.1;
/// Default cap on the steps of one episode.
pub const DEFAULT_EPISODE_STEPS: usize = 1000;

/// What one episode did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeStats {
    /// Environment steps (actions taken) in the episode.
    pub steps: u64,
    /// Whether the episode entered a goal cell (else it hit the step cap).
    pub reached: bool,
}

/// Tabular Q-learning on a region of a world's cells with a set of goal cells.
#[derive(Debug, Clone)]
pub struct RegionQ {
    world: World,
    allowed: Vec<bool>,
    goal: Vec<bool>,
    start: Cell,
    q: Vec<f64>,
    actions: usize,
    /// Learning rate alpha (paper: 0.7).
    pub alpha: f64,
    /// Discount gamma (paper: 0.5).
    pub gamma: f64,
    /// Reward of entering a goal cell (paper: +100).
    pub goal_reward: f64,
    /// Reward of a blocked move (paper: -100).
    pub obstacle_reward: f64,
    /// Exploration rate of the epsilon-greedy behaviour policy.
    pub epsilon: f64,
    /// Episodes end after this many steps if no goal was entered.
    pub max_episode_steps: usize,
    total_steps: u64,
    episodes: usize,
}

impl RegionQ {
    /// A learner on the cells with `allowed[grid.index(c)]`, ending episodes on
    /// entering a cell with `goal[grid.index(c)]` (goal cells are allowed
    /// implicitly), starting episodes at `start`. Alpha, gamma and the rewards come
    /// from `params`; epsilon and the step cap are the module defaults.
    ///
    /// # Panics
    /// If `allowed` or `goal` is not one flag per grid cell.
    pub fn new(
        world: &World,
        allowed: Vec<bool>,
        goal: Vec<bool>,
        start: Cell,
        params: &HgqParams,
    ) -> RegionQ {
        let n = world.grid.len();
        assert_eq!(allowed.len(), n, "one allowed flag per cell");
        assert_eq!(goal.len(), n, "one goal flag per cell");
        let actions = world.connectivity.len();
        RegionQ {
            world: world.clone(),
            allowed,
            goal,
            start,
            q: vec![0.0; n * actions],
            actions,
            alpha: params.alpha,
            gamma: params.gamma,
            goal_reward: params.goal_reward,
            obstacle_reward: params.obstacle_reward,
            epsilon: DEFAULT_EPSILON,
            max_episode_steps: DEFAULT_EPISODE_STEPS,
            total_steps: 0,
            episodes: 0,
        }
    }

    /// Sets every Q value to `v` (the initial value before learning; 0 by default,
    /// a positive `v` is optimistic and drives systematic exploration).
    pub fn fill_q(&mut self, v: f64) {
        self.q.iter_mut().for_each(|q| *q = v);
    }

    /// Sets every `Q(c, a)` to `f(c, a)` (initial values before learning, e.g. an
    /// optimistic estimate from the distance to the goal).
    pub fn init_q(&mut self, f: impl Fn(Cell, usize) -> f64) {
        let actions = self.actions;
        for (i, c) in self.world.grid.cells().enumerate() {
            for a in 0..actions {
                self.q[i * actions + a] = f(c, a);
            }
        }
    }

    /// Cells the learner can be in or end in: the allowed cells and the goal cells.
    pub fn region_cells(&self) -> usize {
        self.allowed
            .iter()
            .zip(&self.goal)
            .filter(|(a, g)| **a || **g)
            .count()
    }

    /// The world learned on.
    pub fn world(&self) -> &World {
        &self.world
    }
    /// The start cell of episodes.
    pub fn start(&self) -> Cell {
        self.start
    }
    /// Environment steps taken so far, over all episodes.
    pub fn total_steps(&self) -> u64 {
        self.total_steps
    }
    /// Episodes run so far.
    pub fn episodes(&self) -> usize {
        self.episodes
    }
    /// Number of actions per state.
    pub fn action_count(&self) -> usize {
        self.actions
    }
    /// Q(c, a); 0 for cells off the grid.
    pub fn q(&self, c: Cell, a: usize) -> f64 {
        if !self.world.grid.contains(c) || a >= self.actions {
            return 0.0;
        }
        self.q[self.world.grid.index(c) * self.actions + a]
    }
    /// max_a Q(c, a).
    pub fn value(&self, c: Cell) -> f64 {
        (0..self.actions)
            .map(|a| self.q(c, a))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Whether `c` is a goal cell of this learner.
    pub fn is_goal(&self, c: Cell) -> bool {
        self.world.grid.contains(c) && self.goal[self.world.grid.index(c)]
    }

    fn enterable(&self, c: Cell) -> bool {
        if self.world.is_obstacle(c) {
            return false;
        }
        let i = self.world.grid.index(c);
        self.allowed[i] || self.goal[i]
    }

    /// The deterministic environment: from `c` take action `a`; returns
    /// `(next cell, reward, terminal)`.
    pub fn transition(&self, c: Cell, a: usize) -> (Cell, f64, bool) {
        let o = self.world.connectivity.offsets()[a];
        let n = c.offset(o);
        if !self.enterable(n) || !self.world.corner_free(c, o) {
            return (c, self.obstacle_reward, false);
        }
        if self.is_goal(n) {
            (n, self.goal_reward, true)
        } else {
            (n, 0.0, false)
        }
    }

    fn greedy_random<R: Rng + ?Sized>(&self, c: Cell, rng: &mut R) -> usize {
        let base = self.world.grid.index(c) * self.actions;
        let qs = &self.q[base..base + self.actions];
        let best = qs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let ties = qs.iter().filter(|v| **v == best).count();
        let mut k = rng.gen_range(0..ties);
        for (a, v) in qs.iter().enumerate() {
            if *v == best {
                if k == 0 {
                    return a;
                }
                k -= 1;
            }
        }
        0
    }

    /// The greedy action at `c`, ties to the lowest index.
    pub fn greedy_action(&self, c: Cell) -> usize {
        let mut best = 0;
        for a in 1..self.actions {
            if self.q(c, a) > self.q(c, best) {
                best = a;
            }
        }
        best
    }

    /// One episode from the learner's start cell.
    pub fn run_episode<R: Rng + ?Sized>(&mut self, rng: &mut R) -> EpisodeStats {
        self.run_episode_from(self.start, rng)
    }

    /// One epsilon-greedy episode from `start`, updating Q after every step, until
    /// a goal cell is entered or `max_episode_steps` steps were taken.
    pub fn run_episode_from<R: Rng + ?Sized>(&mut self, start: Cell, rng: &mut R) -> EpisodeStats {
        self.episodes += 1;
        let mut s = start;
        if self.is_goal(s) {
            return EpisodeStats {
                steps: 0,
                reached: true,
            };
        }
        let mut steps = 0u64;
        let mut reached = false;
        while (steps as usize) < self.max_episode_steps {
            let a = if rng.gen::<f64>() < self.epsilon {
                rng.gen_range(0..self.actions)
            } else {
                self.greedy_random(s, rng)
            };
            let (n, r, terminal) = self.transition(s, a);
            let target = if terminal {
                r
            } else {
                r + self.gamma * self.value(n)
            };
            let i = self.world.grid.index(s) * self.actions + a;
            self.q[i] += self.alpha * (target - self.q[i]);
            steps += 1;
            s = n;
            if terminal {
                reached = true;
                break;
            }
        }
        self.total_steps += steps;
        EpisodeStats { steps, reached }
    }

    /// The greedy path from `start` (ties to the lowest action index), start and
    /// final goal cell included; `None` if it does not enter a goal cell before it
    /// revisits a cell (a blocked greedy move is a revisit: the agent stays put).
    /// Loop-free by construction.
    pub fn greedy_path(&self, start: Cell) -> Option<Vec<Cell>> {
        if !self.world.grid.contains(start) {
            return None;
        }
        let mut seen = vec![false; self.world.grid.len()];
        let mut path = vec![start];
        let mut s = start;
        seen[self.world.grid.index(s)] = true;
        loop {
            if self.is_goal(s) {
                return Some(path);
            }
            let (n, _, _) = self.transition(s, self.greedy_action(s));
            let i = self.world.grid.index(n);
            if seen[i] {
                return None;
            }
            seen[i] = true;
            path.push(n);
            s = n;
        }
    }

    /// The fewest steps from `start` to a goal cell inside the region (BFS over the
    /// same moves as the learner), `None` if no goal cell is reachable.
    pub fn optimum_steps(&self, start: Cell) -> Option<usize> {
        let g = &self.world.grid;
        if !g.contains(start) {
            return None;
        }
        if self.is_goal(start) {
            return Some(0);
        }
        let mut dist = vec![usize::MAX; g.len()];
        dist[g.index(start)] = 0;
        let mut queue = VecDeque::from([start]);
        while let Some(c) = queue.pop_front() {
            let d = dist[g.index(c)];
            for a in 0..self.actions {
                let (n, _, terminal) = self.transition(c, a);
                if n == c {
                    continue;
                }
                if terminal {
                    return Some(d + 1);
                }
                let i = g.index(n);
                if dist[i] == usize::MAX {
                    dist[i] = d + 1;
                    queue.push_back(n);
                }
            }
        }
        None
    }
}

/// Flat Q-learning over every cell of a world, from its start to its goal cell
/// (paper Fig. 1, "FRL").
#[derive(Debug, Clone)]
pub struct FlatQ {
    inner: RegionQ,
}

impl FlatQ {
    /// A learner on the whole map of `world`, from `start_cell()` to
    /// `goal_cell()`, with alpha, gamma and the rewards of `params`.
    pub fn new(world: &World, params: &HgqParams) -> FlatQ {
        let n = world.grid.len();
        let mut goal = vec![false; n];
        goal[world.grid.index(world.goal_cell())] = true;
        FlatQ {
            inner: RegionQ::new(world, vec![true; n], goal, world.start_cell(), params),
        }
    }
    /// One epsilon-greedy episode from the world's start.
    pub fn run_episode<R: Rng + ?Sized>(&mut self, rng: &mut R) -> EpisodeStats {
        self.inner.run_episode(rng)
    }
    /// The loop-free greedy path from `start` to the goal, if the policy gets there.
    pub fn greedy_path(&self, start: Cell) -> Option<Vec<Cell>> {
        self.inner.greedy_path(start)
    }
    /// Environment steps over all episodes.
    pub fn total_steps(&self) -> u64 {
        self.inner.total_steps()
    }
    /// Episodes so far.
    pub fn episodes(&self) -> usize {
        self.inner.episodes()
    }
    /// Sets the exploration rate for the next episodes.
    pub fn set_epsilon(&mut self, epsilon: f64) {
        self.inner.epsilon = epsilon;
    }
    /// Sets the per-episode step cap.
    pub fn set_max_episode_steps(&mut self, steps: usize) {
        self.inner.max_episode_steps = steps;
    }
    /// Fewest steps from the world's start to its goal (BFS), the optimum the
    /// greedy path is measured against.
    pub fn optimum_steps(&self) -> Option<usize> {
        self.inner.optimum_steps(self.inner.start())
    }
    /// The underlying learner.
    pub fn learner(&self) -> &RegionQ {
        &self.inner
    }
    /// The underlying learner, mutable.
    pub fn learner_mut(&mut self) -> &mut RegionQ {
        &mut self.inner
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{Grid, Point};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn open5() -> World {
        World::new(
            Grid::cells2(5, 5),
            Point::new(0.5, 0.5, 0.0),
            Point::new(4.5, 4.5, 0.0),
        )
    }

    fn train(w: &World, seed: u64, episodes: usize) -> FlatQ {
        let mut f = FlatQ::new(w, &HgqParams::default());
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for _ in 0..episodes {
            f.run_episode(&mut rng);
        }
        f
    }

    #[test]
    fn open_5x5_greedy_path_is_manhattan() {
        let w = open5();
        let f = train(&w, 1, 200);
        let path = f.greedy_path(w.start_cell()).expect("reaches the goal");
        assert_eq!(path.len() - 1, 8, "Manhattan distance (0,0)->(4,4)");
        assert_eq!(f.optimum_steps(), Some(8));
        assert_eq!(*path.first().unwrap(), w.start_cell());
        assert_eq!(*path.last().unwrap(), w.goal_cell());
        for p in path.windows(2) {
            assert_eq!((p[0].x - p[1].x).abs() + (p[0].y - p[1].y).abs(), 1);
        }
        assert!(f.total_steps() >= 200 * 8);
        assert_eq!(f.episodes(), 200);
        // The goal's value decays by gamma per step: Q(next to goal) ~ 100.
        let l = f.learner();
        assert!((l.value(Cell::new2(4, 3)) - 100.0).abs() < 1e-6);
        assert!((l.value(Cell::new2(3, 3)) - 50.0).abs() < 1e-3);
    }

    #[test]
    fn collisions_cost_and_stay() {
        let mut w = open5();
        w.set_obstacle(Cell::new2(1, 0), true);
        let f = FlatQ::new(&w, &HgqParams::default());
        let l = f.learner();
        // Action 0 is +x into the obstacle; action 1 is -x off the grid.
        assert_eq!(
            l.transition(Cell::new2(0, 0), 0),
            (Cell::new2(0, 0), -100.0, false)
        );
        assert_eq!(
            l.transition(Cell::new2(0, 0), 1),
            (Cell::new2(0, 0), -100.0, false)
        );
        assert_eq!(
            l.transition(Cell::new2(3, 4), 0),
            (Cell::new2(4, 4), 100.0, true)
        );
        assert_eq!(
            l.transition(Cell::new2(0, 0), 2),
            (Cell::new2(0, 1), 0.0, false)
        );
        // Untrained: the greedy path goes +x into the obstacle, a revisit.
        assert_eq!(f.greedy_path(w.start_cell()), None);
    }

    #[test]
    fn deterministic_under_a_seed() {
        let w = open5();
        let a = train(&w, 9, 50);
        let b = train(&w, 9, 50);
        assert_eq!(a.total_steps(), b.total_steps());
        assert_eq!(a.learner().q, b.learner().q);
        let c = train(&w, 10, 50);
        assert_ne!(a.learner().q, c.learner().q);
    }

    #[test]
    fn walled_goal_hits_the_step_cap() {
        let mut w = open5();
        for c in [Cell::new2(3, 4), Cell::new2(4, 3)] {
            w.set_obstacle(c, true);
        }
        let mut f = FlatQ::new(&w, &HgqParams::default());
        f.set_max_episode_steps(100);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let s = f.run_episode(&mut rng);
        assert_eq!(
            s,
            EpisodeStats {
                steps: 100,
                reached: false
            }
        );
        assert_eq!(f.optimum_steps(), None);
        assert_eq!(f.greedy_path(w.start_cell()), None);
    }

    #[test]
    fn initial_values_and_region_size() {
        let w = open5();
        let allowed: Vec<bool> = w.grid.cells().map(|c| c.y <= 1).collect();
        let goal: Vec<bool> = w.grid.cells().map(|c| c == Cell::new2(4, 4)).collect();
        let mut r = RegionQ::new(&w, allowed, goal, Cell::new2(0, 0), &HgqParams::default());
        assert_eq!(r.region_cells(), 11);
        r.init_q(|c, a| (c.x * 10 + c.y) as f64 + a as f64 / 10.0);
        assert!((r.q(Cell::new2(3, 2), 1) - 32.1).abs() < 1e-12);
        assert!((r.value(Cell::new2(4, 0)) - 40.3).abs() < 1e-12);
        // Cell enumeration order and the Q table's index agree.
        for c in w.grid.cells() {
            assert_eq!(r.q(c, 0), (c.x * 10 + c.y) as f64);
        }
    }

    #[test]
    fn region_restricts_moves() {
        let w = open5();
        let g = &w.grid;
        // Only row y = 0 allowed, goal at (4, 0).
        let allowed: Vec<bool> = g.cells().map(|c| c.y == 0).collect();
        let goal: Vec<bool> = g.cells().map(|c| c == Cell::new2(4, 0)).collect();
        let mut r = RegionQ::new(&w, allowed, goal, Cell::new2(0, 0), &HgqParams::default());
        assert_eq!(
            r.transition(Cell::new2(0, 0), 2).1,
            -100.0,
            "y = 1 is outside"
        );
        assert_eq!(r.optimum_steps(Cell::new2(0, 0)), Some(4));
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..30 {
            r.run_episode(&mut rng);
        }
        assert_eq!(r.greedy_path(Cell::new2(0, 0)).map(|p| p.len()), Some(5));
    }
}
