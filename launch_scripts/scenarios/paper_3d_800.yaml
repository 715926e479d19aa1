# Paper section 5 (Fig. 4.b): a 10 x 10 x 10 world with 800 random obstacles, drawn
# as MATLAB's randi draws them: 800 positions with repetition block about 550
# distinct cells, and the paper's figure shows a path (tested in
# crates/hgq_sim/tests/scenarios.rs). With `draw: cells` (800 distinct cells, 80 %
# of the world) the goal is not reachable under the paper's 10 actions.
name: paper_3d_800
dims: 3
size: [10.0, 10.0, 10.0]
resolution: 1.0
blocks: [2, 2, 2]
start: [0.5, 0.5, 0.5]
goal: [9.5, 9.5, 9.5]
random_obstacles: {count: 800, seed: 800, draw: positions}
vehicle: {}
sonar: {}
hgq: {}
