//! The chart's random obstacles (`random_obstacles: {count, seed}`): a seeded draw
//! of free cells, identical for every reader of the file.

use crate::error::SiteError;
use hgq_core::{Cell, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// `random_obstacles: {count, seed}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomObstacles {
    /// Number of random free cells made obstacles (never the start or goal cell).
    #[serde(default)]
    pub count: usize,
    /// Seed of the draw. Default 1.
    #[serde(default = "one")]
    pub seed: u64,
}

fn one() -> u64 {
    1
}

impl Default for RandomObstacles {
    fn default() -> Self {
        RandomObstacles { count: 0, seed: 1 }
    }
}

/// The cells `spec` makes obstacles in `world` (its free cells, start and goal
/// excluded), in draw order.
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
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    for i in 0..spec.count {
        let j = rng.gen_range(i..free.len());
        free.swap(i, j);
    }
    free.truncate(spec.count);
    Ok(free)
}
