# small_2d with an odometry that drifts five times as fast as hgq_sim's default
# (0.1 m/sqrt(s) per axis: about 0.5 m after 25 s), for the drift hand-over
# between restarted planners (tests/python/test_restart.py).
name: small_2d_drift
dims: 2
size: [10.0, 10.0]
resolution: 1.0
blocks: [2, 2]
start: [1.5, 1.5]
goal: [8.5, 8.5]
obstacles:
  - box: {min: [4.0, 2.0], max: [5.0, 7.0]}
random_obstacles: {count: 0, seed: 1}
dynamic_obstacles: []
vehicle: {odom_drift_sigma: 0.1}
