# Parameters for the two planners on a real vehicle, in the ROS 2 params-file layout:
# wall time (a real vehicle has no /clock), the chart from /map (no scenario file),
# everything else at the nodes' built-in defaults (the values default.yaml lists):
#
#   target/release/block_planner --ros-args --params-file launch_scripts/params/vehicle.yaml
#   target/release/path_selector --ros-args --params-file launch_scripts/params/vehicle.yaml
#
# The chart: a nav_msgs/OccupancyGrid on /map (transient local, as Nav2's map_server
# publishes it), origin [0, 0, 0]; cells >= occupied_threshold are obstacles. The
# planners wait for it, then for a goal (navigate_to_pose or /goal_pose). A site
# file instead (later values win):  ... --params-file vehicle.yaml -p scenario:=my_site.yaml

/**:
  ros__parameters:
    # default.yaml says true for the simulated suite; with no /clock the planners'
    # timers would never tick.
    use_sim_time: false
    # Empty: the chart comes from map_topic.
    scenario: ""
    map_topic: /map
    occupied_threshold: 65
    unknown_is_obstacle: false
