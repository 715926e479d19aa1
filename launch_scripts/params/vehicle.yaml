# Parameters for the two planners on a real vehicle, in the ROS 2 params-file layout:
# wall time (a real vehicle has no /clock), everything else at the nodes' built-in
# defaults (the values default.yaml lists). Give your site's scenario file after it
# (later values win):
#
#   target/release/block_planner --ros-args --params-file launch_scripts/params/vehicle.yaml -p scenario:=my_site.yaml
#   target/release/path_selector --ros-args --params-file launch_scripts/params/vehicle.yaml -p scenario:=my_site.yaml

/**:
  ros__parameters:
    # default.yaml says true for the simulated suite; with no /clock the planners'
    # timers would never tick.
    use_sim_time: false
