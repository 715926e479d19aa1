# Paper section 4 (Fig. 2): a 20 x 20 m world, 1 m cells, 3 x 3 upper-level blocks,
# scattered fixed obstacles, goal at (15, 15), and three new obstacles that appear on
# the way during the mission (Fig. 2.e). The goal is reachable with every obstacle in
# place (tested in crates/hgq_sim/tests/scenarios.rs).
name: paper_2d
dims: 2
size: [20.0, 20.0]
resolution: 1.0
blocks: [3, 3]
start: [1.5, 1.5]
goal: [15.5, 15.5]
obstacles:
  - box: {min: [4.0, 8.0], max: [6.0, 12.0]}     # wall west of the centre
  - box: {min: [8.0, 3.0], max: [9.0, 7.0]}      # wall south of the centre
  - circle: {center: [10.0, 10.0], radius: 1.5}  # rock on the diagonal
  - circle: {center: [15.0, 6.0], radius: 1.2}   # rock in the south-east
  - box: {min: [11.0, 15.0], max: [13.0, 18.0]}  # wreck north-west of the goal
  - box: {min: [16.0, 11.0], max: [19.0, 12.0]}  # ridge south-east of the goal
  - cell: [3, 15]
  - cell: [6, 2]
  - cell: [13, 8]
  - cell: [2, 11]
  - cell: [17, 2]
random_obstacles: {count: 0, seed: 1}
dynamic_obstacles:
  # Each appears when the vehicle comes this close to it (m, to the shape), so it
  # lies ahead of the vehicle with time to confirm it (sonar range 8 m, 3 hits at
  # 5 Hz) and to switch before the lag (1 s at up to 1 m/s) carries the vehicle
  # into it; a timed obstacle appeared where the vehicle happened to be.
  # In the gap between the two walls south-west of the centre, on the diagonal.
  - {near_m: 4.5, circle: {center: [7.0, 7.0], radius: 0.8}}
  # On the corridor east of the rock at (10, 10) that the route takes after the
  # first switch (cells (12, 9) and (13, 9)).
  - {near_m: 4.0, box: {min: [12.0, 9.0], max: [14.0, 10.0]}}
  # Across the approach to the goal from the south (cells (15, 14) and (16, 14)).
  # Each of the three lies where nearly every route meets it, so each causes a
  # switch (97 % of 1000 noisy seeds switch three times or more; the earlier
  # placements beside the route gave 51 %).
  - {near_m: 3.0, box: {min: [15.0, 14.0], max: [17.0, 15.0]}}
vehicle: {}
sonar: {}
hgq: {}
