//! The chart's random obstacles (`random_obstacles: {count, seed, draw}`): a seeded
//! draw of free cells, identical for every reader of the file.
//!
//! Two readings of "N random obstacles" (paper section 5, Fig. 4: 300 and 800
//! obstacles in a 10 x 10 x 10 world):
//! - `draw: positions`: `count` random positions drawn with repetition, as MATLAB's
//!   `randi` gives, so fewer distinct cells are blocked (800 draws over 998 cells
//!   block about 550). This reading matches the paper's Fig. 4.b, which shows a path.
//! - `draw: cells` (the default, for files that say nothing): `count` distinct cells.

use crate::error::SiteError;
use hgq_core::{Cell, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How `count` random obstacles are drawn (`random_obstacles.draw`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Draw {
    /// `count` distinct free cells (a uniform sample without repetition). The default.
    #[default]
    Cells,
    /// `count` random positions with repetition (MATLAB `randi`): a cell drawn twice
    /// is blocked once, so at most `count` distinct cells are blocked.
    Positions,
}

/// `random_obstacles: {count, seed, draw}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomObstacles {
    /// Number of random obstacles (never the start or goal cell): distinct cells
    /// with `draw: cells`, positions drawn with repetition with `draw: positions`.
    #[serde(default)]
    pub count: usize,
    /// Seed of the draw. Default 1.
    #[serde(default = "one")]
    pub seed: u64,
    /// `cells` (default) or `positions`.
    #[serde(default)]
    pub draw: Draw,
}

fn one() -> u64 {
    1
}

impl Default for RandomObstacles {
    fn default() -> Self {
        RandomObstacles {
            count: 0,
            seed: 1,
            draw: Draw::Cells,
        }
    }
}

/// The distinct cells `spec` makes obstacles in `world` (its free cells, start and
/// goal excluded), in the order they were first drawn.
pub fn draw_random(world: &World, spec: RandomObstacles) -> Result<Vec<Cell>, SiteError> {
    if spec.count == 0 {
        return Ok(Vec::new());
    }
    let (s, g) = (world.start_cell(), world.goal_cell());
    let mut free: Vec<Cell> = world
        .grid
        .cells()
        .filter(|c| world.is_free(*c) && *c != s && *c != g)
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    if spec.draw == Draw::Positions {
        // Each draw is a uniform free cell (start and goal excluded, which is
        // `randi` over the grid with draws on them redrawn); repeats block nothing new.
        if free.is_empty() {
            return Ok(Vec::new());
        }
        let mut taken = vec![false; free.len()];
        let mut out = Vec::new();
        for _ in 0..spec.count {
            let j = rng.gen_range(0..free.len());
            if !taken[j] {
                taken[j] = true;
                out.push(free[j]);
            }
        }
        return Ok(out);
    }
    if spec.count > free.len() {
        return Err(SiteError::invalid(
            "random_obstacles.count",
            format!(
                "{} exceeds the {} free cells (start and goal excluded)",
                spec.count,
                free.len()
            ),
        ));
    }
    // Partial Fisher-Yates: the first `count` entries are a uniform sample.
    for i in 0..spec.count {
        let j = rng.gen_range(i..free.len());
        free.swap(i, j);
    }
    free.truncate(spec.count);
    Ok(free)
}
