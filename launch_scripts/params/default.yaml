# Parameters of the hgq node suite in the ROS 2 params-file layout. sim.sh and
# hgq.launch.py pass this file to every node with `--ros-args --params-file`;
# later `-p name:=value` on the command line override it. Each value here is the
# node's built-in default, so the file documents them; change a copy, not the code.

/**:
  ros__parameters:
    # Scenario file (launch_scripts/scenarios/*.yaml); relative paths resolve under
    # the working directory, $HGQ_ROOT, then the repository.
    scenario: launch_scripts/scenarios/paper_2d.yaml
    # Every node follows auv_sim's /clock (sim time starts at 0).
    use_sim_time: true

auv_sim:
  ros__parameters:
    seed: 1                  # vehicle process and odometry noise
    rate_hz: 50.0            # simulation step rate, sim time [Hz]
    real_time_factor: 1.0    # sim seconds per wall second
    cmd_timeout_s: 0.5       # zero the command when /auv/cmd_vel is silent this long [sim s]
    publish_clock: true      # /clock with sim time
    odom_rate_hz: 20.0       # /auv/odom, /auv/ground_truth, /tf [Hz, sim time]
    spawn_radius_m: 0.5      # obstacles requested on /sim/spawn_obstacle [m]

obstacle_sensor:
  ros__parameters:
    seed: 1                  # sonar noise, misses, false positives
    spawn_radius_m: 0.5      # must equal auv_sim's, so both hold the same true world
    rate_hz: 0.0             # scan rate [Hz, sim time]; 0 = the scenario's sonar.rate_hz

# The planners. The method's parameters (a, b, gamma, alpha, sigma2, paths) default
# to the scenario's `hgq:` section (the paper's values when it leaves them out); set
# them here or with `-p name:=value` only to override the scenario.
block_planner:
  ros__parameters:
    exploration_s: 0.0       # exploration phase (paper step 2) before the first route [s]
    replan_threshold: 0.25   # replan when a block reward moves by this share of the scale
    publish_rate_hz: 2.0     # planning / publishing rate [Hz]
    chart_drift: true        # correct odometry drift with sonar returns of charted cells
    extent_share: 0.25       # another cell holding this share of a confirmed track's returns is marked too

path_selector:
  ros__parameters:
    control_rate_hz: 10.0    # /auv/cmd_vel rate [Hz]
    max_speed: 1.0           # largest commanded speed [m/s]
    lookahead_m: 2.0         # line-of-sight lookahead [m]
    goal_tolerance_m: 0.5    # goal reached within this distance [m]
    heading_gain: 1.5        # yaw rate per rad of heading error [1/s]
    aim_heading_mps: 0.15    # the bow turns toward velocity + this x the aim point's direction [m/s]
    cross_track_gain: 2.0    # pull to the line >= gain x cross-track error + damping x its rate [1/s]
    cross_track_damping: 1.0 # ... from the Kalman velocity; both 0 = LOS only
    max_yaw_rate: 0.8        # largest commanded yaw rate [rad/s]
    vehicle_radius_m: 0.3    # the vehicle's radius [m]
    clearance_margin_m: 0.2  # kept from known obstacles beyond the radius [m]
    desired_clearance_m: 1.0 # the followed line is pushed out to this where water allows [m]
    arrival_push_m: 0.3      # the line's end moves this far from known obstacles, within the goal tolerance [m]
    chart_drift: true        # correct odometry drift with sonar returns of charted cells
    confirmed_landmarks: true # ... and of the obstacles block_planner confirmed
    landmark_look: true      # 3D: turn the bow towards charted cells after 1 s without one (needs sway)
