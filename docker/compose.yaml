# The suite plus a service that echoes the followed path. Inside a compose network,
# DDS multicast stays on the bridge network of this project.
services:
  hgq:
    build: {context: .., dockerfile: docker/Dockerfile}
    image: hgq
    command: ["/hgq/launch_scripts/sim.sh", "--forever"]
    environment: {ROS_DOMAIN_ID: "7"}
  echo:
    image: hgq
    depends_on: [hgq]
    environment: {ROS_DOMAIN_ID: "7"}
    command: ["bash", "-c", "source /opt/ros/jazzy/setup.bash && ros2 topic echo /hgq/path nav_msgs/msg/Path"]
