//! Quick check of the paper's Fig. 1 claim ("flat RL needs about three times more
//! time to converge than hierarchical RL") on a paper-like map: 20 x 20 cells of
//! 1 m, 3 x 3 blocks, start (1.5, 1.5), goal (15.5, 15.5), scattered obstacles.
//!
//! The obstacles are this example's own (25 cells: the ARCHITECTURE example
//! shapes plus a few more), not the shipped `paper_2d.yaml`.
//!
//! `cargo run --release -p hgq_core --example fig1_quick -- seeds=30 [cost=N]
//! [tol=X] [eps0=X] [eps1=X] [decay=X] [cap=N] [window=N] [margin=N] [qinit=X]`
//!
//! Measured at commit 467ea8c, seeds 0..30, default ConvergenceParams
//! (steps = environment steps to convergence, medians):
//!
//! | setting                  | flat   | hier (upper) | ratio |
//! |--------------------------|--------|--------------|-------|
//! | defaults (cost 1)        | 29 937 | 5 228 (1 235)| 5.73  |
//! | cost=7 (upper step = block side) | 29 937 | 12 661 (8 645) | 2.36 |
//! | qinit=100 (optimistic)   | 44 751 | 10 663       | 4.20  |
//! | decay=0.95               | 35 982 | 13 291       | 2.71  |
//! | eps0=0.2 eps1=0.01 decay=0.95 | 41 508 | 7/30 converged | (0.29) |

use hgq_core::{compare, ConvergenceParams, Grid, Point, Shape, World};

fn paper_like() -> World {
    let g = Grid::cells2(20, 20);
    let shapes = [
        Shape::Cell(hgq_core::Cell::new2(7, 3)),
        Shape::Sphere {
            center: Point::new(5.0, 5.0, 0.0),
            radius: 1.0,
        },
        Shape::Box {
            min: Point::new(10.0, 2.0, 0.0),
            max: Point::new(11.0, 8.0, 0.0),
        },
        Shape::Box {
            min: Point::new(3.0, 11.0, 0.0),
            max: Point::new(8.0, 12.0, 0.0),
        },
        Shape::Sphere {
            center: Point::new(13.0, 13.0, 0.0),
            radius: 1.2,
        },
        Shape::Box {
            min: Point::new(15.0, 9.0, 0.0),
            max: Point::new(18.0, 10.0, 0.0),
        },
        Shape::Cell(hgq_core::Cell::new2(9, 15)),
        Shape::Cell(hgq_core::Cell::new2(16, 4)),
    ];
    World::from_shapes(
        g,
        &shapes,
        Point::new(1.5, 1.5, 0.0),
        Point::new(15.5, 15.5, 0.0),
    )
    .expect("valid map")
}

fn main() {
    // Arguments: key=value overrides of ConvergenceParams (seeds=N too).
    let mut cp = ConvergenceParams::default();
    let mut seeds = 30u64;
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').expect("key=value");
        let f = || v.parse::<f64>().expect("number");
        match k {
            "seeds" => seeds = f() as u64,
            "cost" => cp.upper_step_cost = f() as u64,
            "tol" => cp.tol = f(),
            "eps0" => cp.epsilon_start = f(),
            "eps1" => cp.epsilon_end = f(),
            "decay" => cp.epsilon_decay = f(),
            "cap" => cp.max_episode_steps = f() as usize,
            "window" => cp.window = f() as usize,
            "margin" => cp.margin_cells = f() as usize,
            "qinit" => cp.q_init = f(),
            _ => panic!("unknown key {k}"),
        }
    }
    let (cost, tol) = (cp.upper_step_cost, cp.tol);
    let w = paper_like();
    println!("obstacle cells: {}  {:?}", w.obstacle_count(), cp);
    let s = compare(&w, &[3, 3], &cp, 0..seeds).expect("compare");
    println!(
        "seeds {}  upper_step_cost {}  tol {}\nflat: converged {}/{}  median steps {}  median episodes {}\nhier: converged {}/{}  median steps {} (upper {})  median episodes {}\nratio flat/hier = {:.2}",
        s.seeds,
        cost,
        tol,
        s.flat_converged,
        s.seeds,
        s.flat_steps_median,
        s.flat_episodes_median,
        s.hier_converged,
        s.seeds,
        s.hier_steps_median,
        s.hier_upper_steps_median,
        s.hier_episodes_median,
        s.ratio
    );
    println!(
        "flat steps: {:?}\nhier steps: {:?}",
        s.flat_steps, s.hier_steps
    );
}
