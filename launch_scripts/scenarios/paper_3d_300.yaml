# Paper section 5 (Fig. 4.a): a 10 x 10 x 10 world with 300 random obstacles, drawn
# as MATLAB's randi draws them (300 positions with repetition, so fewer distinct
# cells; `draw: cells` gives 300 distinct cells), the paper's 10 actions
# (connectivity paper10, the 3D default), 2 x 2 x 2 blocks. The goal is reachable (tested).
name: paper_3d_300
dims: 3
size: [10.0, 10.0, 10.0]
resolution: 1.0
blocks: [2, 2, 2]
start: [0.5, 0.5, 0.5]
goal: [9.5, 9.5, 9.5]
random_obstacles: {count: 300, seed: 300, draw: positions}
vehicle: {}
sonar: {}
hgq: {}
