# Generated 3D map for the contact targets (issue 13): 20 x 20 x 20 m, 1 m cells,
# 20 % of the cells (1600 distinct cells, draw: cells) blocked at random, the paper's
# 10 actions, 4 x 4 x 4 blocks. The goal is reachable (hgq plan).
name: gen_3d_20_20
dims: 3
size: [20.0, 20.0, 20.0]
resolution: 1.0
blocks: [4, 4, 4]
start: [0.5, 0.5, 0.5]
goal: [19.5, 19.5, 19.5]
random_obstacles: {count: 1600, seed: 20, draw: cells}
vehicle: {}
sonar: {}
hgq: {}
