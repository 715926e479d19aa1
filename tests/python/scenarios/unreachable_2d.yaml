# A goal that cannot be reached (tests/python/test_suite.py, sim.sh failing case):
# 10 x 10 m, 1 m cells, 2 x 2 blocks; the goal (8.5, 8.5) sits in the north-east
# corner behind an L-shaped wall (cells y = 7, x = 7..9 and x = 7, y = 7..9) that
# meets the map's edges, so no path (4- or 8-connected) leads in.
name: unreachable_2d
dims: 2
size: [10.0, 10.0]
resolution: 1.0
blocks: [2, 2]
start: [1.5, 1.5]
goal: [8.5, 8.5]
obstacles:
  - box: {min: [7.0, 7.0], max: [10.0, 7.9]}   # cells (7..9, 7)
  - box: {min: [7.0, 7.0], max: [7.9, 10.0]}   # cells (7, 7..9)
random_obstacles: {count: 0, seed: 1}
dynamic_obstacles: []
