# small_2d with the goal in the south-east corner (8.5, 1.5): the second vehicle of
# tests/python/test_vehicles.py. 10 x 10 m, 1 m cells, 2 x 2 blocks, one wall.
name: small_2d_east
dims: 2
size: [10.0, 10.0]
resolution: 1.0
blocks: [2, 2]
start: [1.5, 1.5]
goal: [8.5, 1.5]
obstacles:
  - box: {min: [4.0, 2.0], max: [5.0, 7.0]}
random_obstacles: {count: 0, seed: 1}
dynamic_obstacles: []
