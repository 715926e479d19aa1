# small_2d with four obstacles the chart does not hold (tests/python/test_restart.py):
# 10 x 10 m, 1 m cells, 2 x 2 blocks, the charted wall x = 4..5, y = 2..7. Off the
# way to (8.5, 4.5) around the wall's south end, in the sonar's view from it.
name: small_2d_new
dims: 2
size: [10.0, 10.0]
resolution: 1.0
blocks: [2, 2]
start: [1.5, 1.5]
goal: [8.5, 8.5]
obstacles:
  - box: {min: [4.0, 2.0], max: [5.0, 7.0]}
random_obstacles: {count: 0, seed: 1}
dynamic_obstacles:
  # Ahead of the start (7 m east), south-east of the diagonal to (8.5, 4.5).
  - {at_s: 0.5, box: {min: [8.0, 0.0], max: [9.0, 1.0]}}
  # North of that diagonal, in view once the vehicle turns north-east.
  - {at_s: 0.5, box: {min: [6.0, 8.0], max: [7.0, 9.0]}}
  # Released by the vehicle's nearness (at once: it starts within 9 m).
  - {near_m: 9.0, box: {min: [0.0, 7.0], max: [1.0, 8.0]}}
  # Late, in the north-east corner: released after test_restart's sensor restart.
  - {at_s: 25.0, box: {min: [9.0, 9.0], max: [10.0, 10.0]}}
