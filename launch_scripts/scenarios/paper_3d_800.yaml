# Paper section 5 (Fig. 4.b): a 10 x 10 x 10 world with 800 random obstacle cells.
# With 800 of 1000 cells blocked the goal is NOT reachable from the start under the
# paper's 10 actions (tested in crates/hgq_sim/tests/scenarios.rs); tools are expected
# to report it as unreachable.
name: paper_3d_800
dims: 3
size: [10.0, 10.0, 10.0]
resolution: 1.0
blocks: [2, 2, 2]
start: [0.5, 0.5, 0.5]
goal: [9.5, 9.5, 9.5]
random_obstacles: {count: 800, seed: 800}
vehicle: {}
sonar: {}
hgq: {}
