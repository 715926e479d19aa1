//! Every tunable of the method, with the paper's values where it gives them
//! (section 4: gamma = 0.5, alpha = 0.7, sigma^2 = 0.1, rewards +100 / -100 / 0,
//! 10 paths) and, for each choice the paper leaves open, a documented default and
//! the reason for it.
//!
//! This is the `hgq:` section of a scenario file and the planners' ROS parameters.
//! Every field has a default, so a file may leave any of them out; unknown keys are
//! errors.

use crate::blocks::BlockGrid;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The parameters of HGQ-learning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HgqParams {
    // ---- both levels (paper section 4) ----
    /// Discount factor gamma (paper: 0.5).
    pub gamma: f64,
    /// Learning rate alpha (paper: 0.7).
    pub alpha: f64,
    /// Variance sigma^2 of every Gaussian, in cells^2 (paper eq. 7: 0.1).
    pub sigma2: f64,
    /// Reward of the goal Gaussian, R_max (paper: +100).
    pub goal_reward: f64,
    /// Reward of an obstacle Gaussian (paper: -100).
    pub obstacle_reward: f64,

    // ---- upper level (paper 3.1) ----
    /// Weight `a` of h1 (sum of rewards in a block) in r = a*h1 + b*(h2 + h3).
    /// Default 1.0: one obstacle (-100) costs a block 100.
    pub a: f64,
    /// Weight `b` of h2 + h3 (variances of the obstacles' positions along each axis,
    /// m^2) in r = a*h1 + b*(h2 + h3). Default -2.0 per obstacle-weighted m^2:
    /// obstacles scattered over a block block more of it than the same number
    /// clustered in one corner, so scattering lowers the reward.
    pub b: f64,
    /// Reward of one step between blocks, so the route is short when blocks are
    /// equal. Default -1.0 (small against one obstacle's -100).
    pub block_step_reward: f64,
    /// Reward of entering the goal block. Default +100 (the goal's R_max).
    pub block_goal_reward: f64,
    /// Q-learning episodes over blocks, at least. Default 300: a 3 x 3 map
    /// converges in far fewer; larger block grids need more (see
    /// `block_episodes_per_block`).
    pub block_episodes: usize,
    /// Episodes over blocks per block of the split: the upper level runs
    /// `max(block_episodes, block_episodes_per_block * blocks)` episodes at most
    /// ([`HgqParams::block_episode_budget`]). Default 3 (more than 300 from 101
    /// blocks on): on 500 x 500 maps with 32 x 32 blocks, 300 episodes left routes
    /// of 93-123 blocks where 63 suffice (planner best/A* 1.81), 3000 gave 63
    /// (1.09). 0: `block_episodes` alone.
    pub block_episodes_per_block: usize,
    /// Exploration rate of the upper level's epsilon-greedy episodes. Default 0.3.
    pub block_epsilon: f64,
    /// Discount of the upper level's Q-learning over blocks. Default (`None`,
    /// [`HgqParams::block_discount`]): `gamma` (the paper's 0.5) on a paper-sized
    /// split (at most 3 blocks per axis), 1.0 (undiscounted) on a finer one. With
    /// 0.5 the goal block's +100 is worth `100 * 0.5^d` `d` block moves away
    /// (6e-6 across a 13 x 13 split) while each block costs 100 per obstacle, so
    /// the route only avoids the next dense block and wanders: on 200 x 200 maps
    /// with 20 % obstacles and 13 x 13 blocks the planner's best path was 1.96 x
    /// A*'s (1.07 x undiscounted). Undiscounted, the route is the one of least
    /// total block cost (obstacles and steps), as on the paper's 3 x 3.
    pub block_gamma: Option<f64>,

    // ---- lower level (paper 3.2) ----
    /// Cells per cluster along each axis (paper step 1: "divide the environment
    /// into clusters"). Default 1: one Gaussian per cell, the resolution at which the
    /// paper's figures are drawn.
    pub cluster_cells: usize,
    /// How the width of an obstacle's Gaussian grows with the observation's
    /// uncertainty: sigma_obs^2 = sigma2 + width_gain * var(observation) (cells^2).
    /// Default 1.0: one standard deviation of position uncertainty widens the
    /// Gaussian by the same amount.
    pub width_gain: f64,
    /// Cells of margin around the route's blocks that the lower level may also use
    /// (a corridor, so a path may round an obstacle on a block border). Default 2.
    pub corridor_cells: usize,
    /// Sweeps of Gaussian Q-learning (eq. 8) at most. Default 2000; sweeps stop
    /// earlier at `tolerance`. The prioritised solver (`GaussianQ::learn_tol`) stops
    /// after `max_sweeps` x states visits (reported as sweeps = visits / states).
    pub max_sweeps: usize,
    /// Convergence: stop when no Q changes by more than this relative amount in a
    /// sweep (prioritised solver: a change below it is not passed on). Default 1e-9.
    pub tolerance: f64,

    // ---- the path set (steps 6, 9) ----
    /// Number K of paths in the set (paper: "for example 10").
    pub paths: usize,
    /// Extra cost, per metre of overlap, of reusing the cells of a path already in
    /// the set when the next one is drawn: larger gives more diverse, longer paths.
    /// Default 0.5.
    pub diversity_penalty: f64,
    /// Extra cost, per metre, of moving through a cell that touches a known
    /// obstacle: with 1.0 such a cell costs twice its length, so paths keep a cell of
    /// clearance where that costs little and still squeeze through narrow passages.
    /// Default 1.0: a vehicle of 0.3 m radius following a path along an obstacle's
    /// edge has only 0.2 m for cross-track error and odometry drift. 0 gives the
    /// shortest paths (A*'s lengths). In 3D it is scaled by 0.35
    /// (`gaussian::clearance_scale`): a cell there has 26 neighbours that can make it
    /// near, against 8 in 2D, so the same weight cost 3D paths far more length.
    pub clearance_penalty: f64,
    /// Paths longer than this factor times the best path are dropped from the set.
    /// Default 1.5.
    pub max_length_ratio: f64,
    /// A one-cell passage a new obstacle opens is closed unless that makes the
    /// way from the vehicle to the goal more than this factor times longer.
    /// Default 3.0: a 0.6 m vehicle in a 1 m gap keeps 0.2 m a side, less than
    /// its tracking error on the turn into the gap; with 1.5 (the path set's
    /// ratio) the gap beside paper_2d's second new obstacle stayed open in most
    /// runs and held 11 of 33 runs with a contact over 1000 noisy seeds
    /// (1001-2000) with new obstacles appearing 2 m ahead.
    pub passage_length_ratio: f64,

    // ---- switching (steps 8-11) ----
    /// A new obstacle blocks a path when it lies within this distance (m) of any of
    /// the path's remaining samples. Default 1.0 (one cell at 1 m resolution).
    pub block_radius_m: f64,

    // ---- obstacle belief ----
    /// Detections this close (m) to an estimate merge into it. Default 0.5: half a
    /// cell at 1 m resolution, so the returns of two neighbouring obstacle cells stay
    /// two estimates while the same cell's returns (sonar noise 0.1-0.26 m) merge.
    pub merge_gate_m: f64,
    /// An obstacle estimate marks, besides its mean's cell, every cell whose box
    /// lies within this distance of the mean (m;
    /// [`crate::obstacle::ObstacleEstimate::cells`]): a track that merged two
    /// neighbouring cells' returns sits on their shared face, and 0.3 marks both.
    /// Default 0.0 (the mean's cell alone): on paper_2d over 300 noisy seeds 0.3
    /// gave more disc contacts (72 against about 54), the extra cells crowding
    /// the paths against other obstacles.
    pub mark_radius_m: f64,
    /// Detections needed before an estimate is trusted (false positives are rarely
    /// seen twice in the same place). Default 3.
    pub confirm_hits: u32,

    /// Seed of every random choice of the method.
    pub seed: u64,

    // ---- lower level numerics (added with gaussian.rs) ----
    /// Every Gaussian (reward, eq. 3; value kernel, eq. 5) is cut to 0 beyond this
    /// many standard deviations. Default 3.0: there a Gaussian has fallen to
    /// e^-4.5 = 1.1 % of its amplitude. With the paper's sigma^2 = 0.1 cell^2 an
    /// exactly known obstacle then touches only its own cell (so a path may pass next
    /// to a known wall, as the optimum does), while an uncertain one (var 1 m^2 at
    /// 1 m cells: sigma^2 = 1.1 cell^2, radius 3.1 cells) repels paths around it.
    pub gaussian_cutoff_sigmas: f64,
    /// Largest block side, in cells, on which the lower level learns one sub-goal
    /// leg. Route blocks with a longer side are split into sub-blocks for the lower
    /// level. Default 100: a leg then spans at most two sub-blocks (about 200 steps
    /// plus the spread of its sub-goal values), so gamma^steps = 0.5^400 ~ 1e-120
    /// stays far from f64 underflow (0.5^1075 = 0).
    pub leg_max_cells: usize,
    /// Whether consecutive (sub-)blocks of the route are learned as one leg while
    /// their summed sides stay within `2 * leg_max_cells` (the span one leg of two
    /// sub-blocks has anyway), so the path is not forced through a hand-over cell
    /// (sub-goal) at every block border. Beyond the paper, which learns one block at a
    /// time (section 4); see `planner` ("Joined legs") for why. `None` (default):
    /// joined when the world's actions include diagonals (the route's order of
    /// blocks then changes the length: 3D's paper10, 2D `eight`) or a route block is
    /// wider than `blocks::DEFAULT_MAX_SIDE_2D` (16) cells; so the paper's 4-connected
    /// paper_2d (7-cell blocks) learns block by block as before.
    pub join_legs: Option<bool>,
    /// Corridor, in cells, around the blocks of a joined leg (`corridor_cells` when
    /// legs are not joined). Default 4: in 3D a corridor of 2 cells costs 3 % of
    /// length, of 4 under 1 % (docs/bench.md, "Where the excess over A* came from").
    pub joined_corridor_cells: usize,
    /// Applications of eq. 8 per visit of a (state, action) in a lower-level sweep.
    /// Actions are deterministic (eq. 4), so every application uses the same
    /// transition and `m` of them have the closed form
    /// `Q += (1 - (1 - alpha)^m) * (target - Q)`; they count as `m` updates. With
    /// `alpha = 0.7` and one application a value `d` steps from the sub-goal needs
    /// about `0.43 d` extra sweeps to converge (each visit moves it only 70 % of the
    /// way); default 12 leaves 0.3^12 = 5e-7 per visit (measured: 9-12 sweeps from
    /// scratch, 4-6 warm on a 200 x 200 map; 6 needed about 2x the sweeps). 1 gives
    /// plain single updates. Used by the reference sweep solver
    /// (`GaussianQ::learn_sweeps_tol`); the prioritised solver applies the limit
    /// `m -> infinity` (`Q = target`), which has the same fixed point.
    pub lower_repeats: usize,
    /// Convergence tolerance of the relearning that draws the 2nd..K-th path of the
    /// set (steps 6, 9; `tolerance` is used for the first path, for relearning after
    /// a new obstacle and for the field shown). Default 1e-6: a drawn path is only the
    /// greedy policy, and Q is `R * gamma^cost`, so two moves whose costs differ by
    /// `dc` cells differ in Q by the factor `gamma^dc` (0.5 m of cost difference:
    /// 29 %), far above 1e-6; it lets a sweep that only shrinks the closed-form
    /// residual `(1 - alpha)^lower_repeats = 5e-7` end the learning (measured: the
    /// same paths with about a third fewer sweeps on 200 x 200 maps).
    pub draw_tolerance: f64,
}

impl Default for HgqParams {
    fn default() -> Self {
        HgqParams {
            gamma: 0.5,
            alpha: 0.7,
            sigma2: 0.1,
            goal_reward: 100.0,
            obstacle_reward: -100.0,
            a: 1.0,
            b: -2.0,
            block_step_reward: -1.0,
            block_goal_reward: 100.0,
            block_episodes: 300,
            block_episodes_per_block: 3,
            block_epsilon: 0.3,
            block_gamma: None,
            cluster_cells: 1,
            width_gain: 1.0,
            corridor_cells: 2,
            max_sweeps: 2000,
            tolerance: 1e-9,
            paths: 10,
            diversity_penalty: 0.5,
            clearance_penalty: 1.0,
            max_length_ratio: 1.5,
            passage_length_ratio: 3.0,
            block_radius_m: 1.0,
            merge_gate_m: 0.5,
            mark_radius_m: 0.0,
            confirm_hits: 3,
            seed: 1,
            gaussian_cutoff_sigmas: 3.0,
            leg_max_cells: 100,
            join_legs: None,
            joined_corridor_cells: 4,
            lower_repeats: 12,
            draw_tolerance: 1e-6,
        }
    }
}

/// A parameter out of its range.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("hgq.{key}: {problem}")]
pub struct ParamError {
    pub key: &'static str,
    pub problem: String,
}

impl HgqParams {
    /// The upper level's discount on the split `blocks` (paper 3.1, step 3; see
    /// [`HgqParams::block_gamma`]): `block_gamma` when given, else `gamma` on a
    /// paper-sized split and 1.0 on a finer one.
    pub fn block_discount(&self, blocks: &BlockGrid) -> f64 {
        self.block_gamma.unwrap_or(if blocks.is_paper_sized() {
            self.gamma
        } else {
            1.0
        })
    }

    /// The most episodes the upper level runs on the split `blocks` (paper 3.1,
    /// step 3): `max(block_episodes, block_episodes_per_block * blocks)`.
    pub fn block_episode_budget(&self, blocks: &BlockGrid) -> usize {
        self.block_episodes
            .max(self.block_episodes_per_block.saturating_mul(blocks.len()))
    }

    /// Checks every range; the error names the key.
    pub fn validate(&self) -> Result<(), ParamError> {
        fn err(key: &'static str, problem: impl Into<String>) -> Result<(), ParamError> {
            Err(ParamError {
                key,
                problem: problem.into(),
            })
        }
        let finite = [
            ("gamma", self.gamma),
            ("alpha", self.alpha),
            ("sigma2", self.sigma2),
            ("goal_reward", self.goal_reward),
            ("obstacle_reward", self.obstacle_reward),
            ("a", self.a),
            ("b", self.b),
            ("block_step_reward", self.block_step_reward),
            ("block_goal_reward", self.block_goal_reward),
            ("block_epsilon", self.block_epsilon),
            ("width_gain", self.width_gain),
            ("tolerance", self.tolerance),
            ("draw_tolerance", self.draw_tolerance),
            ("diversity_penalty", self.diversity_penalty),
            ("clearance_penalty", self.clearance_penalty),
            ("max_length_ratio", self.max_length_ratio),
            ("passage_length_ratio", self.passage_length_ratio),
            ("block_radius_m", self.block_radius_m),
            ("merge_gate_m", self.merge_gate_m),
            ("mark_radius_m", self.mark_radius_m),
            ("gaussian_cutoff_sigmas", self.gaussian_cutoff_sigmas),
        ];
        for (k, v) in finite {
            if !v.is_finite() {
                return err(k, format!("must be finite, got {v}"));
            }
        }
        if !(self.gamma > 0.0 && self.gamma < 1.0) {
            return err("gamma", format!("must be in (0, 1), got {}", self.gamma));
        }
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return err("alpha", format!("must be in (0, 1], got {}", self.alpha));
        }
        if self.sigma2 <= 0.0 {
            return err("sigma2", format!("must be positive, got {}", self.sigma2));
        }
        if self.goal_reward <= 0.0 {
            return err("goal_reward", "must be positive");
        }
        if self.obstacle_reward >= 0.0 {
            return err("obstacle_reward", "must be negative");
        }
        if !(0.0..=1.0).contains(&self.block_epsilon) {
            return err("block_epsilon", "must be in [0, 1]");
        }
        if let Some(g) = self.block_gamma {
            if !(g > 0.0 && g <= 1.0) {
                return err("block_gamma", format!("must be in (0, 1], got {g}"));
            }
        }
        if self.block_episodes == 0 {
            return err("block_episodes", "must be at least 1");
        }
        if self.cluster_cells == 0 {
            return err("cluster_cells", "must be at least 1");
        }
        if self.width_gain < 0.0 {
            return err("width_gain", "must not be negative");
        }
        if self.max_sweeps == 0 {
            return err("max_sweeps", "must be at least 1");
        }
        if self.tolerance <= 0.0 {
            return err("tolerance", "must be positive");
        }
        if self.draw_tolerance <= 0.0 {
            return err("draw_tolerance", "must be positive");
        }
        if self.paths == 0 {
            return err("paths", "must be at least 1");
        }
        if self.diversity_penalty < 0.0 {
            return err("diversity_penalty", "must not be negative");
        }
        if self.clearance_penalty < 0.0 {
            return err("clearance_penalty", "must not be negative");
        }
        if self.max_length_ratio < 1.0 {
            return err("max_length_ratio", "must be at least 1");
        }
        if self.passage_length_ratio < 1.0 {
            return err("passage_length_ratio", "must be at least 1");
        }
        if self.block_radius_m <= 0.0 {
            return err("block_radius_m", "must be positive");
        }
        if self.mark_radius_m < 0.0 {
            return err("mark_radius_m", "must not be negative");
        }
        if self.merge_gate_m <= 0.0 {
            return err("merge_gate_m", "must be positive");
        }
        if self.confirm_hits == 0 {
            return err("confirm_hits", "must be at least 1");
        }
        if self.gaussian_cutoff_sigmas <= 0.0 {
            return err("gaussian_cutoff_sigmas", "must be positive");
        }
        if self.lower_repeats == 0 || self.lower_repeats > 64 {
            return err("lower_repeats", "must be in 1..=64");
        }
        if self.leg_max_cells < 2 {
            return err("leg_max_cells", "must be at least 2");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_and_valid() {
        let p = HgqParams::default();
        assert_eq!((p.gamma, p.alpha, p.sigma2), (0.5, 0.7, 0.1));
        assert_eq!(
            (p.goal_reward, p.obstacle_reward, p.paths),
            (100.0, -100.0, 10)
        );
        assert_eq!(p.validate(), Ok(()));
    }

    #[test]
    fn validation_names_the_key() {
        let p = HgqParams {
            gamma: 1.0,
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().key, "gamma");
        let p = HgqParams {
            sigma2: f64::NAN,
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().key, "sigma2");
        let p = HgqParams {
            paths: 0,
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().key, "paths");
        for bad in [0.0, 1.5, f64::NAN] {
            let p = HgqParams {
                block_gamma: Some(bad),
                ..Default::default()
            };
            assert_eq!(p.validate().unwrap_err().key, "block_gamma");
        }
    }

    #[test]
    fn the_upper_discount_is_the_papers_on_paper_sized_splits() {
        use crate::world::Grid;
        let g = Grid::cells2(200, 200);
        let p = HgqParams::default();
        let paper = BlockGrid::new(&g, &[3, 3]).unwrap();
        let fine = BlockGrid::new(&g, &[13, 13]).unwrap();
        assert_eq!(p.block_discount(&paper), 0.5);
        assert_eq!(p.block_discount(&fine), 1.0);
        assert_eq!(p.block_episode_budget(&paper), 300);
        assert_eq!(p.block_episode_budget(&fine), 3 * 169);
        let floor = HgqParams {
            block_episodes_per_block: 0,
            ..Default::default()
        };
        assert_eq!(floor.block_episode_budget(&fine), 300);
        let fixed = HgqParams {
            block_gamma: Some(0.9),
            ..Default::default()
        };
        assert_eq!(fixed.block_discount(&paper), 0.9);
        assert_eq!(fixed.block_discount(&fine), 0.9);
    }
}
